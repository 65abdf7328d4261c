"""Weighted specs of the design JSON (sensitivity, input disturbance, control effort): `qft
analyze --json` against the independent numpy reference (numpy_analysis.py), and `qft design`
meeting each spec by that reference.

Every check is on the full 3^10 grid of the paper's actuator with 2000 dense frequencies, as the
default analysis. The weights asked of `qft design` are constants just below what the default
design (`qft design` with no spec added) gives, so that the default design violates each and the
spec is what changes the design:

    default design, numpy       worst |S| 1.7105 at 43.33 rad/s (0.01..1000 rad/s)
                                worst |G S| 922.7 N/V at 10 rad/s (0.01..10 rad/s)
                                worst |K S| 0.003091 V/N at 101.6 rad/s (0.01..1000 rad/s)

The program must be built beforehand (`cargo build --release -p exporter`); it is found as
$QFT_BIN or else <repo>/target/release/qft. A missing binary is a test failure, not a skip.
"""

import copy
import json
import re

import numpy as np
import pytest

import design_checks as dc
import fmu_support as fs
import numpy_analysis as na


def constant(value, lo, hi):
    """A weighted spec with the constant weight `value` on lo..hi rad/s."""
    return {"weight": {"num": [value], "den": [1.0]}, "from": lo, "to": hi}


# |S| <= 1.7: below the default design's 1.7105 (a gain margin of at least 2.43, phase margin 34 deg).
# The Ms = 2.0 leaves the default design unchanged (1.7105 already meets it).
MS = 1.7
# |G S| <= 700 N/V on 0.01..10 rad/s: 24 % below the default design's 922.7 N/V at 10 rad/s.
WD = constant(700.0, 0.01, 10.0)
# |K S| <= 0.003 V/N on 0.01..1000 rad/s: 2.9 % below the default design's 0.003091 V/N at 101.6
# rad/s. Designed (pdd2-2-lead-lags, 1.929e-3 V/N) since the search scores every shape against the
# nominal loop's stabilizing gains too; before, shapes that missed the Wu bound by 1e-7 dB at gains
# that destabilized the nominal loop drew every search to them, and no design was found.
WU = constant(0.003, 0.01, 1000.0)
# The specs the default design is checked against: each violated.
CONSTANT = {"sensitivity": constant(MS, 0.01, 1000.0), "input_disturbance": WD, "control_effort": WU}
# Frequency-dependent weights for the agreement on the paper's design, each range starting or
# ending on a design frequency (0.05, 10) to check that the range includes its ends: the paper's
# design meets the control effort spec and violates the other two.
SHAPED = {
    "sensitivity": {"weight": {"num": [1.9, 0.19], "den": [1.0, 5.0]}, "from": 0.01, "to": 1000.0},
    "input_disturbance": {"weight": {"num": [1000.0], "den": [0.05, 1.0]}, "from": 0.01, "to": 10.0},
    "control_effort": {"weight": {"num": [0.0005, 0.005], "den": [0.01, 1.0]}, "from": 0.05, "to": 500.0},
}


def with_specs(design, specs):
    """A copy of `design` with the weighted `specs` added to its specs."""
    out = copy.deepcopy(design)
    out["specs"].update(copy.deepcopy(specs))
    return out


def write_json(path, obj):
    path.write_text(json.dumps(obj))
    return path


def qft_analyze(path):
    """`qft analyze --design PATH --json` (full grid, 2000 dense frequencies): its JSON object."""
    p = fs.run_qft("analyze", "--design", path, "--json")
    assert p.returncode == 0, f"qft analyze --design {path} --json exited {p.returncode}:\n{p.stderr}"
    return json.loads(p.stdout)


@pytest.fixture(scope="module")
def default_design(tmp_path_factory):
    """The design `qft design` writes with no option (the paper's plant and specs)."""
    return dc.design(tmp_path_factory.mktemp("default"))[1]


@pytest.fixture(scope="module")
def default_checked(default_design, tmp_path_factory):
    """The default design with the CONSTANT specs added: (its file, the numpy analysis of it)."""
    d = with_specs(default_design, CONSTANT)
    path = write_json(tmp_path_factory.mktemp("default-checked") / "design.json", d)
    return path, dc.analyze("the default design with the constant weighted specs", d)


def assert_agrees(rust, ref, keys):
    """qft's and numpy's results of each weighted spec in `keys`: the same checked frequencies
    (to 1e-14 relative: the two log grids differ in the last bits), worst to 1e-9 relative, the
    same frequency (the same point of the checked grid), limit there and verdict."""
    for key in keys:
        assert key in rust, f"qft analyze --json has no {key!r}: keys {sorted(rust)}"
        q, n = rust[key], ref[key]
        fs.report(f"{key}: worst qft / numpy", f"{q['worst']!r} / {n['worst']!r} at {q['frequency']} rad/s")
        assert (q["from"], q["to"]) == (n["from"], n["to"]), key
        assert len(q["frequencies"]) == len(n["frequencies"]), key
        np.testing.assert_allclose(q["frequencies"], n["frequencies"], rtol=1e-14, atol=0, err_msg=key)
        np.testing.assert_allclose(q["max"], n["max"], rtol=1e-9, atol=0, err_msg=key)
        np.testing.assert_allclose(q["limit"], n["limit"], rtol=1e-9, atol=0, err_msg=key)
        assert q["worst"] == pytest.approx(n["worst"], rel=1e-9, abs=0), key
        assert q["frequencies"].index(q["frequency"]) == n["frequencies"].index(n["frequency"]), (
            f"{key}: worst at {q['frequency']} rad/s by qft, {n['frequency']} rad/s by numpy"
        )
        assert q["limit_at_worst"] == pytest.approx(n["limit_at_worst"], rel=1e-9, abs=0), key
        assert q["met"] is n["met"], f"{key}: met {q['met']} by qft, {n['met']} by numpy"


def test_checked_frequencies_are_the_dense_and_design_ones_in_range():
    """The reference's checked frequencies are np.logspace(-2, 3, dense) with the design ones,
    from..to inclusive, and the range's own ends, sorted without repeats (0.01 is both a dense and
    a design frequency)."""
    specs = {**SHAPED, "sensitivity": constant(1.9, 0.02, 12.5)}
    d = with_specs(na.paper_design(), specs)
    ref = na.analyze(vary=["ke"], design=d, dense=50)
    w_all = np.union1d(np.logspace(-2, 3, 50), na.DESIGN_FREQUENCIES)
    for key, spec in specs.items():
        want = np.union1d(w_all[(w_all >= spec["from"]) & (w_all <= spec["to"])], [spec["from"], spec["to"]])
        assert ref[key]["frequencies"] == want.tolist(), key
    # The sensitivity spec's ends are checked, and no other spec's.
    assert ref["sensitivity"]["frequencies"][0] == 0.02 and ref["sensitivity"]["frequencies"][-1] == 12.5
    assert 12.5 not in ref["control_effort"]["frequencies"]
    assert ref["control_effort"]["frequencies"][0] == 0.05
    assert ref["input_disturbance"]["frequencies"][-1] == 10.0


def test_paper_design_with_shaped_weights_agrees_with_numpy(tmp_path):
    """The paper's K and F with the SHAPED specs: qft analyze against the numpy reference."""
    d = with_specs(na.paper_design(), SHAPED)
    ref = dc.analyze("the paper's design with the shaped weighted specs", d)
    assert [ref[k]["met"] for k in SHAPED] == [False, False, True]
    assert_agrees(qft_analyze(write_json(tmp_path / "paper.json", d)), ref, SHAPED)


def test_default_design_with_constant_weights_agrees_with_numpy(default_checked):
    """The default design with the CONSTANT specs: qft analyze against the numpy reference."""
    path, ref = default_checked
    assert_agrees(qft_analyze(path), ref, CONSTANT)


def test_default_design_violates_each_constant_weight(default_checked):
    """By numpy, the default design violates MS, WD and WU: a design meeting them is one the
    spec changed."""
    ref = default_checked[1]
    for key, spec in CONSTANT.items():
        worst, limit = ref[key]["worst"], spec["weight"]["num"][0]
        fs.report(f"default design, numpy worst {key}", f"{worst!r} at {ref[key]['frequency']} rad/s (limit {limit})")
        assert not ref[key]["met"] and worst > limit, f"{key}: the default design meets it ({worst} <= {limit})"


def assert_designed_for(tmp_path, key, spec, *options):
    """`qft design OPTIONS` writes a design with `spec` under `key`, which the numpy reference
    finds met on the full grid, as well as tracking, |T| <= 1.4 and closed-loop stability."""
    _, written = dc.design(tmp_path, *options)
    assert written["specs"][key] == spec
    limit = spec["weight"]["num"][0]
    ref = dc.analyze(f"the design for {key} <= {limit}", written)
    x = ref[key]
    fs.report(f"designed for {key} <= {limit}: numpy worst", f"{x['worst']!r} at {x['frequency']} rad/s")
    assert x["met"], f"{key}: worst {x['worst']} at {x['frequency']} rad/s above the limit {x['limit_at_worst']}"
    dc.assert_tracking_and_stability(ref)


@pytest.mark.parametrize("ms", [2.0, MS], ids=["issue-2.0", "below-default-1.7"])
def test_design_for_ms_meets_it(ms, tmp_path):
    """`qft design --ms MS`: worst |S| <= MS by numpy, and every spec of the default design. 2.0 is
    the issue's figure (the default design already meets it); 1.7 is one the default violates."""
    assert_designed_for(tmp_path, "sensitivity", constant(ms, 0.01, 1000.0), "--ms", ms)


@pytest.mark.parametrize("key", ["input_disturbance", "control_effort"])
def test_design_for_a_weighted_spec_file_meets_it(key, default_design, tmp_path):
    """`qft design --specs FILE` with the paper's specs and WD or WU: met by numpy, and every spec
    of the default design."""
    specs = write_json(tmp_path / "specs.json", with_specs(default_design, {key: CONSTANT[key]}))
    assert_designed_for(tmp_path, key, CONSTANT[key], "--specs", specs)


def test_infeasible_ms_is_reported_as_a_spec_no_controller_meets(tmp_path):
    """`qft design --ms 0.5 --m 0.4` exits 1 with one line on stderr naming a frequency and the
    sensitivity spec as one no controller of any structure meets, and writes no design.

    S + T = 1, so |S| + |T| >= 1 for every plant at every frequency: with Ms + M < 1 no loop value
    meets both anywhere, which is what the engine's check proves at a design frequency. The
    issue's example, Ms = 1.05, is not of that kind: each frequency alone admits a loop value
    with |S| <= 1.05 and |T| <= 1.4 (a large |L|), and for a minimum-phase plant any Ms > 1 can be
    met at a cost; `qft design --ms 1.05` ends in "no design found" from the structure library.
    """
    out = tmp_path / "never.json"
    p = fs.run_qft("design", "--ms", 0.5, "--m", 0.4, "--out", out)
    fs.report("qft design --ms 0.5 --m 0.4: stderr", p.stderr.strip())
    assert p.returncode == 1, f"exit {p.returncode}:\n{p.stderr}"
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert re.search(r"at \d[\d.e+-]* rad/s", p.stderr), p.stderr
    assert "sensitivity" in p.stderr and "no controller of any structure" in p.stderr, p.stderr
    assert not out.exists()
