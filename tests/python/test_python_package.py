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


def test_step_equals_qft_step():
    t, force = h.step()
    theirs = qft_json("step", "--json")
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
