"""`qft design` on every benchmark plant, each design re-checked by the independent numpy reference.

For the paper's actuator (the default plant) and every plant file of plants/ (the benchmark
plants, see plants/README.md), `qft design --json --plant P --out DIR/design.json`; then
numpy_analysis.analyze of the written design on that plant's full 3^10 grid with 2000 dense
frequencies: the tracking spread within the allowed spread at every design frequency, |F T|
within [|Bl|, |Bu|] there, worst |T| <= 1.4 and no unstable closed loop, and the numpy worst |T|
equal to the one of the program's own summary. A plant the engine finds no design for fails its
test with the program's message: every plant there admits a design (plants/README.md), so a
failure is the engine's.

The program must be built beforehand (`cargo build --release -p exporter`); it is found as
$QFT_BIN or else <repo>/target/release/qft. A missing binary is a test failure, not a skip.
"""

import json
import re
import time

import numpy as np
import pytest

import fmu_support as fs
import numpy_analysis as na

PLANT_DIR = fs.REPO / "plants"
PLANT_FILES = sorted(PLANT_DIR.glob("*.toml"))
M = 1.4  # the paper's robust stability bound, the specs `qft design` designs for by default
GRID_PLANTS = 3**10
DENSE = 2000


def test_every_benchmark_plant_of_the_readme_is_designed_here():
    """The parametrization below is the glob of plants/: it must be the README's table, so that
    a plant file missing or not listed is noticed (an empty glob would test the default alone)."""
    listed = sorted(set(re.findall(r"`([\w.-]+\.toml)`", (PLANT_DIR / "README.md").read_text())))
    assert listed, "plants/README.md lists no plant file"
    assert [p.name for p in PLANT_FILES] == listed


def design(plant, tmp_path):
    """`qft design --json [--plant PLANT] --out TMP/design.json`: (summary, written design)."""
    out = tmp_path / "design.json"
    args = ["design", "--json", "--out", out]
    if plant is not None:
        args += ["--plant", plant]
    start = time.perf_counter()
    p = fs.run_qft(*args)
    wall = time.perf_counter() - start
    command = "qft " + " ".join(map(str, args))
    assert p.returncode == 0, f"{command} exited {p.returncode} after {wall:.1f} s:\n{p.stderr}"
    fs.report(f"{command}: wall time s", f"{wall:.2f}")
    try:
        summary = json.loads(p.stdout)
    except json.JSONDecodeError as e:
        pytest.fail(f"{command} printed no single JSON object ({e}):\n{p.stdout[:2000]}")
    assert out.is_file(), f"{command} succeeded but wrote no {out}"
    return summary, na.load_design(str(out))


def at_frequencies(frequencies, mask, *columns):
    """The rows of `columns` (name, values) where `mask` holds, readable."""
    return "; ".join(
        f"w = {w} rad/s: " + ", ".join(f"{name} {values[i]:.6g}" for name, values in columns)
        for i, w in enumerate(frequencies)
        if mask[i]
    )


@pytest.mark.parametrize("plant", [pytest.param(None, id="default"), *(pytest.param(p, id=p.stem) for p in PLANT_FILES)])
def test_design_meets_every_spec_by_the_numpy_reference(plant, tmp_path):
    summary, written = design(plant, tmp_path)
    specs = written["specs"]
    assert specs["m"] == M, f"the design is for M = {specs['m']}, not the paper's {M}"
    assert specs["frequencies"] == na.DESIGN_FREQUENCIES

    start = time.perf_counter()
    ref = na.analyze(plant=na.load_plant(str(plant)) if plant is not None else None, design=written, dense=DENSE)
    fs.report(f"numpy analysis of the {plant.stem if plant else 'default'} design (3^10 plants, {DENSE} dense) s",
              f"{time.perf_counter() - start:.2f}")
    assert ref["plants"] == GRID_PLANTS
    assert ref["dense"] == DENSE
    w = ref["frequencies"]

    spread, allowed = np.asarray(ref["spread_db"]), np.asarray(ref["allowed_db"])
    over = spread > allowed
    assert not over.any(), "tracking spread above the allowed: " + at_frequencies(
        w, over, ("spread dB", spread), ("allowed dB", allowed)
    )

    bu, bl = np.asarray(ref["bu_db"]), np.asarray(ref["bl_db"])
    pf_max, pf_min = np.asarray(ref["pf_max_db"]), np.asarray(ref["pf_min_db"])
    above, below = pf_max > bu, pf_min < bl
    assert not above.any(), "max |F T| above |Bu|: " + at_frequencies(w, above, ("|FT|max dB", pf_max), ("|Bu| dB", bu))
    assert not below.any(), "min |F T| below |Bl|: " + at_frequencies(w, below, ("|FT|min dB", pf_min), ("|Bl| dB", bl))

    assert ref["worst_m"] <= M, f"worst |T| = {ref['worst_m']:.6f} at {ref['worst_m_frequency']:.4g} rad/s > {M}"
    assert ref["unstable"] == 0, (
        f"{ref['unstable']} of {GRID_PLANTS} closed loops unstable (largest pole real part {ref['max_pole_real']:.3e})"
    )

    # The program's own verification (its summary) is the same analysis.
    rust = summary["analysis"]
    assert rust["plants"] == GRID_PLANTS
    assert rust["worst_m"] == pytest.approx(ref["worst_m"], rel=1e-6, abs=0), (
        f"worst |T|: qft {rust['worst_m']!r} at {rust['worst_m_frequency']} rad/s, "
        f"numpy {ref['worst_m']!r} at {ref['worst_m_frequency']} rad/s"
    )
