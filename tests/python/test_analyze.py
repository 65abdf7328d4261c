"""Second-tool check of `qft analyze`: the Rust program against the independent numpy reference
(numpy_analysis.py) and against the paper's Table 3.

The program must be built beforehand (`cargo build --release -p exporter`); it is found as
$QFT_BIN or else <repo>/target/release/qft. A missing binary is a test failure, not a skip.
"""

import json
import math
import subprocess

import numpy as np
import pytest

import fmu_support as fs
import numpy_analysis as na

TIMEOUT = 900  # seconds per run of the program

PER_FREQUENCY = ("cl_max_db", "cl_min_db", "spread_db", "allowed_db", "pf_max_db", "pf_min_db")
BOOLEANS = ("tracking_met", "within_bounds", "m_bound_met")
REQUIRED = PER_FREQUENCY + BOOLEANS + (
    "worst_m",
    "worst_m_frequency",
    "unstable_plants",
    "crossover_rad_s",
    "bandwidth_rad_s",
    "plants",
    "frequencies",
)
ALLOWED_NAMES = ("ke", "Ks", "Kp", "C", "d", "ma", "Ai", "Ao", "ksp", "tau")


@pytest.fixture(scope="session")
def qft():
    return fs.qft_path()


def run(qft, *args):
    return subprocess.run([str(qft), *map(str, args)], capture_output=True, text=True, timeout=TIMEOUT)


def analyze_json(qft, *args):
    """Runs `qft analyze --json ARGS`, checks it succeeded and printed exactly one JSON object."""
    p = run(qft, "analyze", "--json", *args)
    assert p.returncode == 0, f"qft analyze --json {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}"
    try:
        out = json.loads(p.stdout)  # one JSON document, nothing else on stdout
    except json.JSONDecodeError as e:
        pytest.fail(f"stdout is not one JSON object ({e}):\n{p.stdout[:2000]}")
    assert isinstance(out, dict), f"stdout is JSON but not an object: {type(out).__name__}"
    missing = [k for k in REQUIRED if k not in out]
    assert not missing, f"keys missing from the JSON output: {missing}"
    return out


def assert_matches_reference(rust, ref, db_tol=1e-6):
    """The comparison of test (a): Rust output against the numpy reference."""
    np.testing.assert_allclose(rust["frequencies"], ref["frequencies"], rtol=1e-15, atol=0)
    assert rust["plants"] == ref["plants"]
    for key in PER_FREQUENCY:
        got = np.asarray(rust[key], dtype=float)
        assert got.shape == (10,), f"{key}: expected 10 values, got {got.shape}"
        diff = np.abs(got - np.asarray(ref[key]))
        assert diff.max() <= db_tol, (
            f"{key}: max |rust - numpy| = {diff.max():.3e} dB at w = {ref['frequencies'][int(diff.argmax())]}\n"
            f"rust  {got.tolist()}\nnumpy {ref[key]}"
        )
    assert rust["worst_m"] == pytest.approx(ref["worst_m"], rel=1e-9, abs=0)
    # Same dense grid point; rel 1e-12 only allows last-bit differences in computing the log grid.
    assert rust["worst_m_frequency"] == pytest.approx(ref["worst_m_frequency"], rel=1e-12, abs=0)
    for key in BOOLEANS:
        assert rust[key] is ref[key], f"{key}: rust {rust[key]!r}, numpy {ref[key]!r}"
    assert rust["unstable_plants"] == ref["unstable_plants"]
    for key in ("crossover_rad_s", "bandwidth_rad_s"):
        if ref[key] is None:
            assert rust[key] is None, f"{key}: rust {rust[key]}, numpy found no crossing"
        else:
            assert rust[key] is not None, f"{key}: rust gave null, numpy {ref[key]}"
            assert abs(rust[key] - ref[key]) <= 1e-3, f"{key}: rust {rust[key]}, numpy {ref[key]}"


# ------------------------------------------------------------------------------------------
# (a) full default grid: 3^10 = 59049 plants, 2000 dense frequencies
# ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def full_rust(qft):
    return analyze_json(qft)


@pytest.fixture(scope="module")
def full_numpy():
    return na.analyze()


def test_full_grid_matches_numpy(full_rust, full_numpy):
    assert full_rust["plants"] == 59049
    assert_matches_reference(full_rust, full_numpy)


def test_full_grid_design_frequencies(full_rust):
    assert full_rust["frequencies"] == na.DESIGN_FREQUENCIES


def test_full_grid_bounds_reproduce_table2(full_rust):
    bu_minus_bl = np.array(na.PAPER_TABLE2_BU_DB) - np.array(na.PAPER_TABLE2_BL_DB)
    # two four-decimal roundings: 1e-4 dB
    np.testing.assert_allclose(full_rust["allowed_db"], bu_minus_bl, rtol=0, atol=1e-4)


# ------------------------------------------------------------------------------------------
# (b) the paper's five varied parameters: Table 3
# ------------------------------------------------------------------------------------------
TABLE3_VARY = ",".join(na.PAPER_TABLE3_VARY)

# Table 3 of the paper, typed in from the text (an independent reference, not computed).
TABLE3_MAX_DB = [0.0000, 0.0008, 0.0032, 0.0777, 0.2796, 2.2479, 2.7065, -4.7396, -8.3369, -7.1198]
TABLE3_MIN_DB = [0.0000, 0.0002, 0.0007, 0.0177, 0.0631, 0.5656, 1.3864, -17.7778, -21.1456, -23.9876]


@pytest.fixture(scope="module")
def table3_rust(qft):
    return analyze_json(qft, "--vary", TABLE3_VARY)


def test_table3_against_paper(table3_rust):
    assert table3_rust["plants"] == 243
    np.testing.assert_allclose(table3_rust["cl_max_db"], TABLE3_MAX_DB, rtol=0, atol=0.01)
    np.testing.assert_allclose(table3_rust["cl_min_db"], TABLE3_MIN_DB, rtol=0, atol=0.01)


def test_table3_against_numpy(table3_rust):
    assert_matches_reference(table3_rust, na.analyze(vary=na.PAPER_TABLE3_VARY))


# ------------------------------------------------------------------------------------------
# other options, each against numpy
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("vary,points", [("ke,C", 5), ("C,tau,Kp", 4), ("d", 1)])
def test_points(qft, vary, points):
    rust = analyze_json(qft, "--vary", vary, "--points", points)
    assert_matches_reference(rust, na.analyze(vary=vary.split(","), points=points))


def test_dense(qft):
    rust = analyze_json(qft, "--vary", "ke,Ks,C,tau", "--dense", 500)
    assert_matches_reference(rust, na.analyze(vary=["ke", "Ks", "C", "tau"], dense=500))


def test_design_paper_keyword_and_file(qft, tmp_path, table3_rust):
    by_name = analyze_json(qft, "--vary", TABLE3_VARY, "--design", "paper")
    f = tmp_path / "paper.json"
    f.write_text(json.dumps(na.paper_design()))
    by_file = analyze_json(qft, "--vary", TABLE3_VARY, "--design", f)
    ref = na.analyze(vary=na.PAPER_TABLE3_VARY)
    assert_matches_reference(by_name, ref)
    assert_matches_reference(by_file, ref)


def test_design_file_other_controller(qft, tmp_path):
    """A design that is not the paper's: K scaled by 0.5, looser m, different frequencies."""
    d = na.paper_design()
    d["controller"]["num"] = [0.5 * c for c in d["controller"]["num"]]
    d["specs"]["frequencies"] = [0.02, 0.2, 0.7, 2.0, 3.0, 6.0, 12.0, 30.0, 60.0, 200.0]
    d["specs"]["m"] = 1.6
    f = tmp_path / "half.json"
    f.write_text(json.dumps(d))
    rust = analyze_json(qft, "--vary", "ke,Ks,C,tau", "--design", f)
    assert_matches_reference(rust, na.analyze(vary=["ke", "Ks", "C", "tau"], design=d))


def test_plant_file(qft, tmp_path):
    f = tmp_path / "paper.toml"
    f.write_text(na.plant_toml())
    same = analyze_json(qft, "--vary", TABLE3_VARY, "--plant", f)
    assert_matches_reference(same, na.analyze(vary=na.PAPER_TABLE3_VARY))

    narrow = dict(na.PAPER_PLANT, ke=(80e3, 60e3, 90e3), C=(2e-11, 1.2e-11, 2.5e-11), tau=(0.03, 0.025, 0.045))
    g = tmp_path / "narrow.toml"
    g.write_text(na.plant_toml(narrow))
    rust = analyze_json(qft, "--vary", "ke,C,tau,d", "--plant", g)
    assert_matches_reference(rust, na.analyze(vary=["ke", "C", "tau", "d"], plant=narrow))


# ------------------------------------------------------------------------------------------
# (c) bad input: exit status 2, a message naming the problem, never a panic
# ------------------------------------------------------------------------------------------
def assert_clean_error(p, *words):
    assert p.returncode == 2, f"exit status {p.returncode}, expected 2\nstdout: {p.stdout}\nstderr: {p.stderr}"
    for bad in ("panicked", "RUST_BACKTRACE"):
        assert bad not in p.stderr, f"stderr shows a panic:\n{p.stderr}"
    for w in words:
        assert w in p.stderr, f"stderr does not name {w!r}:\n{p.stderr}"


def test_unknown_parameter(qft):
    p = run(qft, "analyze", "--json", "--vary", "ke,foo")
    assert_clean_error(p, "foo")
    missing = [n for n in ALLOWED_NAMES if n not in p.stderr]
    assert not missing, f"stderr does not list the allowed names {missing}:\n{p.stderr}"


def test_plant_min_above_max(qft, tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(na.plant_toml(ke=(75e3, 100e3, 50e3)))
    assert_clean_error(run(qft, "analyze", "--json", "--plant", f), "ke", "min")


def test_plant_nominal_outside_range(qft, tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(na.plant_toml(d=(900.0, 600.0, 800.0)))
    assert_clean_error(run(qft, "analyze", "--json", "--plant", f), "d", "nominal")


def test_plant_unknown_key(qft, tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(na.plant_toml().replace('[tau]\n', '[tau]\nnomnal = 0.035\n'))
    assert_clean_error(run(qft, "analyze", "--json", "--plant", f), "tau", "nomnal")


def test_plant_missing_table(qft, tmp_path):
    text = na.plant_toml()
    start = text.index("[ma]")
    end = text.index("[Ai]")
    f = tmp_path / "bad.toml"
    f.write_text(text[:start] + text[end:])
    assert_clean_error(run(qft, "analyze", "--json", "--plant", f), "ma")


def test_improper_controller(qft, tmp_path):
    d = na.paper_design()
    d["controller"] = {"num": [1, 0, 0], "den": [1, 0]}
    f = tmp_path / "improper.json"
    f.write_text(json.dumps(d))
    p = run(qft, "analyze", "--json", "--design", f)
    assert_clean_error(p, "improper")


def test_design_unknown_key(qft, tmp_path):
    d = na.paper_design()
    d["specs"]["mm"] = 1.4
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(d))
    assert_clean_error(run(qft, "analyze", "--json", "--design", f), "mm")


def test_missing_design_file(qft, tmp_path):
    missing = tmp_path / "nope.json"
    assert_clean_error(run(qft, "analyze", "--json", "--design", missing), "nope.json")


def test_reference_sanity():
    """Guards the reference itself, so a failure above is not blamed on a broken numpy side."""
    r = na.analyze(vary=na.PAPER_TABLE3_VARY, dense=200)
    np.testing.assert_allclose(r["cl_max_db"], TABLE3_MAX_DB, rtol=0, atol=0.01)
    assert math.isclose(r["crossover_rad_s"], 17.15, abs_tol=0.01)
