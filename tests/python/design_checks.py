"""`qft design` as the tests run it, and the checks of a written design by the independent numpy
reference (numpy_analysis.py) that every designed controller must pass: used by
test_design_plants.py and test_weighted_specs.py.

The program must be built beforehand (`cargo build --release -p exporter`); it is found as
$QFT_BIN or else <repo>/target/release/qft. A missing binary is a test failure, not a skip.
"""

import json
import time

import numpy as np
import pytest

import fmu_support as fs
import numpy_analysis as na

M = 1.4  # the paper's robust stability bound, the specs `qft design` designs for by default
GRID_PLANTS = 3**10
DENSE = 2000


def design(out_dir, *options):
    """`qft design --json OPTIONS --out OUT_DIR/design.json`: (summary, written design)."""
    out = out_dir / "design.json"
    args = ["design", "--json", *options, "--out", out]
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


def analyze(what, design, plant=None):
    """numpy_analysis.analyze of `design` on the full 3^10 grid of `plant` (default: the paper's)
    with DENSE dense frequencies, its wall time reported under `what`."""
    start = time.perf_counter()
    ref = na.analyze(plant=plant, design=design, dense=DENSE)
    fs.report(f"numpy analysis of {what} (3^10 plants, {DENSE} dense) s", f"{time.perf_counter() - start:.2f}")
    assert ref["plants"] == GRID_PLANTS
    assert ref["dense"] == DENSE
    return ref


def at_frequencies(frequencies, mask, *columns):
    """The rows of `columns` (name, values) where `mask` holds, readable."""
    return "; ".join(
        f"w = {w} rad/s: " + ", ".join(f"{name} {values[i]:.6g}" for name, values in columns)
        for i, w in enumerate(frequencies)
        if mask[i]
    )


def assert_tracking_and_stability(ref, m=M):
    """The numpy analysis `ref` of a design meets the specs every design must: the tracking
    spread within the allowed one and |F T| within [|Bl|, |Bu|] at every design frequency,
    worst |T| <= m over the dense frequencies, and every closed loop of the grid stable."""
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

    assert ref["worst_m"] <= m, f"worst |T| = {ref['worst_m']:.6f} at {ref['worst_m_frequency']:.4g} rad/s > {m}"
    assert ref["unstable_plants"] == 0, (
        f"{ref['unstable_plants']} of {ref['plants']} closed loops unstable (largest pole real part {ref['max_pole_real']:.3e})"
    )
