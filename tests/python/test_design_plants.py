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

import re

import pytest

import design_checks as dc
import fmu_support as fs
import numpy_analysis as na

PLANT_DIR = fs.REPO / "plants"
PLANT_FILES = sorted(PLANT_DIR.glob("*.toml"))


def test_every_benchmark_plant_of_the_readme_is_designed_here():
    """The parametrization below is the glob of plants/: it must be the README's table, so that
    a plant file missing or not listed is noticed (an empty glob would test the default alone)."""
    listed = sorted(set(re.findall(r"`([\w.-]+\.toml)`", (PLANT_DIR / "README.md").read_text())))
    assert listed, "plants/README.md lists no plant file"
    assert [p.name for p in PLANT_FILES] == listed


@pytest.mark.parametrize("plant", [pytest.param(None, id="default"), *(pytest.param(p, id=p.stem) for p in PLANT_FILES)])
def test_design_meets_every_spec_by_the_numpy_reference(plant, tmp_path):
    summary, written = dc.design(tmp_path, *(["--plant", plant] if plant is not None else []))
    specs = written["specs"]
    assert specs["m"] == dc.M, f"the design is for M = {specs['m']}, not the paper's {dc.M}"
    assert specs["frequencies"] == na.DESIGN_FREQUENCIES

    what = f"the {plant.stem if plant else 'default'} design"
    ref = dc.analyze(what, written, plant=na.load_plant(str(plant)) if plant is not None else None)
    dc.assert_tracking_and_stability(ref)

    # The program's own verification (its summary) is the same analysis.
    rust = summary["analysis"]
    assert rust["plants"] == dc.GRID_PLANTS
    assert rust["worst_m"] == pytest.approx(ref["worst_m"], rel=1e-6, abs=0), (
        f"worst |T|: qft {rust['worst_m']!r} at {rust['worst_m_frequency']} rad/s, "
        f"numpy {ref['worst_m']!r} at {ref['worst_m_frequency']} rad/s"
    )


def test_a_design_a_restart_finds_climbs_on_to_the_richer_structures(tmp_path):
    """Box 24 of the zoo (seed 1) scaled by 0.95 (`qft plant --scale`): no structure gives a
    design on the first pass; a restart of `pdd2-lead-lag-low-pass` does, and the climb goes on
    from it to `pdd2-lead-lag-notch`. The climb used to extend the last structure tried (the
    notch) with the low-pass design's values, one too few, and panicked there."""
    zoo = tmp_path / "zoo"
    assert fs.run_qft("plant", "--zoo", "50", "--seed", "1", "--out", zoo).returncode == 0
    plant = tmp_path / "scaled.toml"
    p = fs.run_qft("plant", "--scale", "0.95", "--plant", zoo / "zoo-1-024.toml", "--out", plant)
    assert p.returncode == 0, p.stderr
    summary, written = dc.design(tmp_path, "--plant", plant)
    tried = {t["structure"]: t for t in summary["tried"]}
    low_pass = tried["pdd2-lead-lag-low-pass"]
    assert low_pass["searches"] > 1 and low_pass["cost"] == summary["cost"], summary["tried"]
    assert tried["pdd2-lead-lag-notch"]["searches"] > 1, "the climb did not go on to the notch"
    ref = dc.analyze("the scaled zoo box's design", written, plant=na.load_plant(str(plant)))
    dc.assert_tracking_and_stability(ref)
