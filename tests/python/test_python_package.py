"""The Python package `hydraulic_qft` (python/, PyO3 on the same Rust core; scripts/test installs
it into .venv with `pip install ./python`) against the `qft` program: the same analysis key by
key, the same design bit for bit, the same step response, and errors as ValueError naming the
field.
"""

import json

import numpy as np
import pytest

import design_checks as dc
import fmu_support as fs

import hydraulic_qft as h  # noqa: E402  (a missing package is a failure, not a skip)

PLANT = fs.REPO / "plants" / "stiff-fluid.toml"


def qft_json(*args):
    p = fs.run_qft(*args)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_the_paper_design_misses_m_by_the_figure_the_readme_gives():
    assert round(h.analyze()["worst_m"], 4) == 1.4523


@pytest.mark.parametrize("plant", [None, PLANT], ids=["default", "stiff-fluid"])
def test_analyze_equals_qft_analyze_key_by_key(plant):
    ours = h.analyze(plant=plant)
    args = ["analyze", "--json"] + ([] if plant is None else ["--plant", plant])
    theirs = qft_json(*args)
    assert ours.keys() == theirs.keys()
    for key in theirs:
        assert ours[key] == theirs[key], key


def test_design_equals_qft_design_bit_for_bit(tmp_path):
    summary, written = dc.design(tmp_path)
    ours = h.design()
    for key in ("controller", "prefilter", "specs"):
        assert ours[key] == written[key], key
    assert ours["outcome"]["structure"] == summary["structure"]
    assert ours["outcome"]["cost"] == summary["cost"]


@pytest.mark.parametrize("nonlinear", [False, True], ids=["linear", "nonlinear"])
def test_step_equals_qft_step(nonlinear):
    t, force = h.step(nonlinear=nonlinear)
    theirs = qft_json("step", "--json", *(["--nonlinear"] if nonlinear else []))
    assert np.array_equal(t, theirs["t"]) and np.array_equal(force, theirs["F"])


def test_bad_input_is_a_value_error_naming_the_field(tmp_path):
    with pytest.raises(ValueError, match="dense"):
        h.analyze(dense=1)
    with pytest.raises(ValueError, match="structure"):
        h.design(structure="pid")
    with pytest.raises(ValueError, match="t_end"):
        h.step(t_end=-1.0)
    bad = tmp_path / "bad.toml"
    bad.write_text(PLANT.read_text().replace("[ma]", "[mass]"))
    with pytest.raises(ValueError, match="mass"):
        h.analyze(plant=bad)
    with pytest.raises(h.DesignError, match="no controller of any structure"):
        h.design(ms=0.5, m=0.4)


def test_plant_reads_the_file_as_qft_does_and_gives_its_template():
    p = h.Plant(PLANT)
    assert p.parameters["C"]["unit"] == "m^3/Pa"
    assert h.Plant.paper().parameters["ke"] == {"nominal": 75000.0, "min": 50000.0, "max": 100000.0, "unit": "N/m"}
    phase, gain = h.Plant.paper().template(5.0)
    assert phase.shape == gain.shape == (3**10,)
    # The numpy reference's template at 5 rad/s over the same grid: the same extremes.
    ref = fs.require("numpy_analysis").analyze(dense=2)["template"]
    assert np.isclose(gain.min(), ref["gain_db_min"]) and np.isclose(gain.max(), ref["gain_db_max"]), ref
    assert h.analyze(plant=p) == h.analyze(plant=PLANT)


def test_design_controller_is_ready_for_python_control_and_a_design_dict_is_accepted():
    d = h.Design.paper()
    num, den = d.controller
    assert den[-1] == 0.0 and len(num) == 4 and len(den) == 4  # integral action, order 3
    assert h.Design(d.data).data == d.data
    t, force = h.step(d)
    assert np.array_equal(force, h.step("paper")[1])


def test_export_writes_fmus_that_fmpy_validates(tmp_path):
    paths = h.export(tmp_path, what=("fmu", "ssp"))
    names = sorted(p.rsplit("/", 1)[-1] for p in paths)
    assert names == sorted([f"{n}.fmu" for n in fs.ALL_FMU_NAMES] + ["ClosedLoop.ssp", "ClosedLoopNonlinear.ssp"])
    validation = fs.require("fmpy.validation")
    for p in paths:
        if p.endswith(".fmu"):
            assert validation.validate_fmu(p) == [], p
    with pytest.raises(ValueError, match="what"):
        h.export(tmp_path / "none", what=("fmu", "pdf"))
    assert not (tmp_path / "none").exists()
