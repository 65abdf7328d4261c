"""`qft campaign` (the Rust robustness campaign) against its Dask twin,
exporter/python/qft_campaign_dask.py (fmpy on dask.distributed workers, metrics in Python).

Two small campaigns run both ways: the linear actuator with 12 Latin hypercube samples at the
default settings, the nonlinear one with 4 samples at other settings (amplitude, t_end, dt), so
campaign.json is seen to carry them. The Dask runner runs on a LocalCluster of its own (2
workers) and, from the command line, on the scheduler of a LocalCluster this file starts; every
row, kind and parameter must be identical to the Rust campaign.csv and every metric agree to
1e-9 relative (NaN == NaN).

Checks that do not compare the two runners with each other:
- plan.csv is a Latin hypercube of the paper's actuator box (DESIGN.md's Table 1, written down
  here and checked against the plant file inside the FMU): for every parameter the N values fall
  one per equal-width stratum of [min, max];
- with the vertices on, plan.csv holds the 1024 distinct min/max corners;
- each linear sample's metrics against `qft step --json --plant` with the sample as nominal
  plant (the Rust continuous closed loop), within brackets derived from test_fmu_loop's bound
  on the co-simulation error (see `bracket_metrics`);
- each nonlinear sample's metrics against `qft step --nonlinear --plant`, the Rust loop of the
  same compensator and actuator at the same communication step: the same to 1e-9.
"""

import csv
import json
import math
import subprocess
import sys
import tomllib
import zipfile

import pytest

import fmu_support as fs

RUNNER = fs.REPO / "exporter" / "python" / "qft_campaign_dask.py"
PARAMS = ("ke", "Ks", "Kp", "C", "d", "ma", "Ai", "Ao", "ksp", "tau")
PLAN_HEADER = ("sample", "kind") + PARAMS
METRICS = ("overshoot_pct", "rise_time_s", "settling_time_s", "steady_state_error_N")
HEADER = PLAN_HEADER + METRICS
# The paper's actuator box (DESIGN.md, Table 1, SI units): (min, max).
BOX = {
    "ke": (50e3, 100e3),
    "Ks": (0.25, 0.5),
    "Kp": (0.0, 5e-12),
    "C": (1e-11, 3e-11),
    "d": (600.0, 800.0),
    "ma": (19.9, 20.1),
    "Ai": (0.00193, 0.00213),
    "Ao": (0.00144, 0.00160),
    "ksp": (0.0011, 0.0013),
    "tau": (0.030, 0.040),
}
LINEAR = {"args": ("--samples", 12, "--no-vertices"), "settings": {
    "plant_fmu": "ActuatorLinear", "amplitude": 1000.0, "t_end": 3.0, "dt": 0.001, "samples": 12, "vertices": False}}
NONLINEAR = {"args": ("--nonlinear", "--samples", 4, "--no-vertices", "--amplitude", 500, "--t-end", 2, "--dt", 0.002),
             "settings": {"plant_fmu": "ActuatorNonlinear", "amplitude": 500.0, "t_end": 2.0, "dt": 0.002,
                          "samples": 4, "vertices": False}}
# A negative step: both runners measure it as its mirror image.
NEGATIVE = {"args": ("--samples", 3, "--no-vertices", "--amplitude", -800, "--seed", 5), "settings": {
    "plant_fmu": "ActuatorLinear", "amplitude": -800.0, "t_end": 3.0, "dt": 0.001, "samples": 3, "vertices": False}}
CASES = {"linear": LINEAR, "nonlinear": NONLINEAR, "negative": NEGATIVE}
# test_fmu_loop.py bounds |F_fmpy - F_rust| of the linear loop by 0.5% of the step at every
# sample (it measures about 0.1% for the nominal plant, 0.14% at box corners).
COSIM_BOUND = 0.005

_cache = {}


def runner():
    fs.require("dask", "distributed", "fmpy")
    if "runner" not in _cache:
        sys.path.insert(0, str(RUNNER.parent))
        import qft_campaign_dask

        _cache["runner"] = qft_campaign_dask
    return _cache["runner"]


def run_rust_campaign(out, *args):
    p = fs.run_qft("campaign", *args, "--out", out)
    assert p.returncode == 0, f"qft campaign {' '.join(map(str, args))} --out {out} exited {p.returncode}:\n{p.stderr}{p.stdout}"
    return out


def read_csv(path, header):
    with open(path, newline="", encoding="utf-8") as f:
        r = csv.reader(f)
        head = next(r)
        assert tuple(head) == header, f"{path}: header {head}, expected {list(header)}"
        rows = [cells for cells in r if cells]
    for cells in rows:
        assert len(cells) == len(header), f"{path}: row {cells} has {len(cells)} fields"
    return [{k: (c if k == "kind" else int(c) if k == "sample" else float(c)) for k, c in zip(header, cells)}
            for cells in rows]


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory):
    """The two Rust campaigns: {case: folder}."""
    if "campaigns" not in _cache:
        _cache["campaigns"] = {
            name: run_rust_campaign(tmp_path_factory.mktemp(f"campaign-{name}"), *case["args"])
            for name, case in CASES.items()
        }
    return _cache["campaigns"]


@pytest.fixture(scope="module")
def scheduler():
    """A LocalCluster started here (2 single-threaded worker processes): its address."""
    distributed = fs.require("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def same(a, b):
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=0.0)


def assert_agree(rust_rows, dask_rows, what):
    assert len(dask_rows) == len(rust_rows), f"{what}: {len(dask_rows)} rows, Rust campaign.csv has {len(rust_rows)}"
    bad = []
    for r, d in zip(rust_rows, dask_rows):
        for k in PLAN_HEADER:
            if r[k] != d[k]:
                bad.append(f"sample {r['sample']}: {k} Rust {r[k]!r} vs Dask {d[k]!r}")
        for k in METRICS:
            if not same(r[k], d[k]):
                rel = abs(r[k] - d[k]) / max(abs(r[k]), abs(d[k]), 1e-300)
                bad.append(f"sample {r['sample']}: {k} Rust {r[k]!r} vs Dask {d[k]!r} (relative {rel:.3g})")
    assert not bad, f"{what}: {len(bad)} disagreements:\n" + "\n".join(bad[:40])


def test_rust_campaign_files(campaigns):
    """campaign.json holds the settings given, plan.csv one row per sample, campaign.csv the
    plan's rows in order with finite metrics; the FMUs and the HTML report are there."""
    for name, folder in campaigns.items():
        doc = json.loads((folder / "campaign.json").read_text())
        for k, v in CASES[name]["settings"].items():
            assert doc.get(k) == v, f"{name}: campaign.json field {k} is {doc.get(k)!r}, expected {v!r}"
        for fmu in fs.FMU_NAMES:
            assert (folder / "fmus" / f"{fmu}.fmu").is_file(), f"{name}: no fmus/{fmu}.fmu"
        assert (folder / "campaign.html").is_file(), f"{name}: no campaign.html"
        plan = read_csv(folder / "plan.csv", PLAN_HEADER)
        results = read_csv(folder / "campaign.csv", HEADER)
        n = CASES[name]["settings"]["samples"]
        assert [p["kind"] for p in plan] == ["lhs"] * n
        assert sorted(p["sample"] for p in plan) == [p["sample"] for p in results]
        assert len({p["sample"] for p in plan}) == n
        by_sample = {p["sample"]: p for p in plan}
        for row in results:
            assert {k: row[k] for k in PLAN_HEADER} == by_sample[row["sample"]]
            # every sample of the paper's box settles within the run: all metrics are finite
            assert all(math.isfinite(row[k]) for k in METRICS), f"{name}: sample {row['sample']}: {row}"


def test_latin_hypercube(campaigns):
    """For every parameter the N values of plan.csv fall one in each of the N equal-width
    strata of the box [min, max] (a rounding-level slack at the stratum edges), and the
    parameters are not all drawn in the same order."""
    for name, folder in campaigns.items():
        with zipfile.ZipFile(folder / "fmus" / f"{CASES[name]['settings']['plant_fmu']}.fmu") as z:
            plant = tomllib.loads(z.read("resources/plant.toml").decode())
        assert {k: (plant[k]["min"], plant[k]["max"]) for k in PARAMS} == BOX, "the FMU's plant file is not Table 1"
        plan = read_csv(folder / "plan.csv", PLAN_HEADER)
        n = len(plan)
        orders = set()
        for k in PARAMS:
            lo, hi = BOX[k]
            values = [p[k] for p in plan]
            assert all(lo <= v <= hi for v in values), f"{name}: {k} outside [{lo}, {hi}]: {values}"
            pos = sorted((v - lo) / (hi - lo) * n for v in values)
            off = [(i, x) for i, x in enumerate(pos) if not (i - 1e-9 <= x <= i + 1 + 1e-9)]
            assert not off, f"{name}: {k}: the {n} values are not one per stratum (sorted stratum positions {pos})"
            orders.add(tuple(sorted(range(n), key=lambda i: values[i])))
        assert len(orders) > 1, f"{name}: every parameter has the same rank order over the samples"


def test_vertices_plan(tmp_path):
    """With the vertices on, plan.csv holds all 2^10 min/max corners of the box, once each."""
    folder, samples = run_rust_campaign(tmp_path / "v0", "--samples", 0, "--plan-only"), 0
    assert not (folder / "campaign.csv").exists(), "--plan-only wrote campaign.csv"
    doc = json.loads((folder / "campaign.json").read_text())
    assert doc.get("vertices") is True and doc.get("samples") == samples, doc
    plan = read_csv(folder / "plan.csv", PLAN_HEADER)
    vertices = [p for p in plan if p["kind"] == "vertex"]
    assert len(plan) == 1024 + samples and len(vertices) == 1024
    assert len({p["sample"] for p in plan}) == len(plan), "sample numbers repeat"
    corners = set()
    for p in vertices:
        corner = tuple(p[k] for k in PARAMS)
        bad = [k for k in PARAMS if p[k] not in BOX[k]]
        assert not bad, f"vertex sample {p['sample']}: {bad} not at min or max: {p}"
        corners.add(corner)
    assert len(corners) == 1024, f"{1024 - len(corners)} repeated corners"


@pytest.fixture(scope="module")
def dask_results(campaigns, scheduler, tmp_path_factory):
    """Both campaigns through the Dask runner, twice: run_campaign on its own LocalCluster (2
    workers), and the command line with --scheduler. {(case, how): rows}."""
    q = runner()
    out = {}
    for name, folder in campaigns.items():
        path = q.run_campaign(folder, workers=2, progress=False)
        assert path == folder / "campaign_dask.csv"
        out[(name, "local")] = read_csv(path, HEADER)
        target = tmp_path_factory.mktemp(f"dask-{name}") / "scheduled.csv"
        p = subprocess.run([sys.executable, str(RUNNER), str(folder), "--scheduler", scheduler, "--out", str(target)],
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, f"{RUNNER.name} {folder} --scheduler {scheduler} exited {p.returncode}:\n{p.stderr}"
        assert p.stdout.strip() == f"wrote {target}"
        assert "done: " in p.stderr, f"no progress lines:\n{p.stderr}"
        out[(name, "scheduler")] = read_csv(target, HEADER)
    return out


@pytest.mark.parametrize("how", ["local", "scheduler"])
@pytest.mark.parametrize("name", list(CASES))
def test_dask_matches_rust(campaigns, dask_results, name, how):
    rust_rows = read_csv(campaigns[name] / "campaign.csv", HEADER)
    assert_agree(rust_rows, dask_results[(name, how)], f"{name} campaign, Dask ({how}) vs Rust")


def plant_toml(values):
    """A plant file whose nominal plant is the sample (ranges: the paper's box)."""
    return "".join(f"[{k}]\nnominal = {values[k]!r}\nmin = {BOX[k][0]!r}\nmax = {BOX[k][1]!r}\n"
                   f"unit = \"{fs.TABLE1[k][1]}\"\n\n" for k in PARAMS)


def rust_step_of(values, settings, tmp_path, nonlinear=False):
    toml = tmp_path / "sample.toml"
    toml.write_text(plant_toml(values))
    args = ["step", "--json", "--plant", toml, "--amplitude", settings["amplitude"], "--t-end", settings["t_end"],
            "--dt", settings["dt"]] + (["--nonlinear"] if nonlinear else [])
    p = fs.run_qft(*args)
    assert p.returncode == 0, f"qft {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}"
    f = json.loads(p.stdout)["F"]
    assert len(f) == round(settings["t_end"] / settings["dt"]) + 1
    return f


def first(y, pred):
    return next((k for k, v in enumerate(y) if pred(v)), None)


def last(y, pred):
    return next((k for k in range(len(y) - 1, -1, -1) if pred(y[k])), None)


def bracket_metrics(f, r, dt, delta):
    """What each metric of a sampled trace y with |y_k - f_k| <= delta at every k can be:
    {metric: (low, high)} (None: that end may be NaN, i.e. the threshold is never reached or the
    trace is never settled). Derived from the definitions, e.g. the first k with y_k >= 0.9 r
    lies between the first k with f_k >= 0.9 r - delta and the first with f_k >= 0.9 r + delta."""
    n = len(f) - 1
    out = {
        "overshoot_pct": (max(0.0, max(f) - delta - r) / r * 100, max(0.0, max(f) + delta - r) / r * 100),
        "steady_state_error_N": (r - f[n] - delta, r - f[n] + delta),
    }
    k = {}
    for level in (0.1, 0.9):
        k[level] = (first(f, lambda v: v >= level * r - delta), first(f, lambda v: v >= level * r + delta))
    (a10, b10), (a90, b90) = k[0.1], k[0.9]
    out["rise_time_s"] = (a90 * dt - b10 * dt if a90 is not None and b10 is not None else None,
                          b90 * dt - a10 * dt if b90 is not None else None)
    band = 0.02 * r
    j_lo = last(f, lambda v: abs(v - r) > band + delta)  # j is at least this
    j_hi = last(f, lambda v: abs(v - r) > band - delta)  # and at most this
    settle = lambda j: 0.0 if j is None else None if j == n else (j + 1) * dt  # noqa: E731
    out["settling_time_s"] = (settle(j_lo), settle(j_hi))
    return out


def test_linear_samples_against_continuous_loop(campaigns, tmp_path):
    """Each linear sample's metrics (Rust campaign.csv, which the Dask runs equal) lie within
    the brackets of `qft step --plant` (the continuous closed loop of that very plant) widened
    by the co-simulation bound; the sample nearest the nominal plant is reported."""
    folder = campaigns["linear"]
    settings = LINEAR["settings"]
    r, dt = settings["amplitude"], settings["dt"]
    nominal = {k: v[0] for k, v in fs.TABLE1.items()}
    rows = read_csv(folder / "campaign.csv", HEADER)
    bad = []
    nearest = min(rows, key=lambda row: sum(((row[k] - nominal[k]) / (BOX[k][1] - BOX[k][0])) ** 2 for k in PARAMS))
    for row in rows:
        f = rust_step_of(row, settings, tmp_path)
        br = bracket_metrics(f, r, dt, COSIM_BOUND * r)
        cont = runner().metrics(f, r, dt)
        for name, c in zip(METRICS, cont):
            lo, hi = br[name]
            v = row[name]
            ok = (lo is None or v >= lo - 1e-12) and (hi is None or v <= hi + 1e-12) and math.isfinite(v)
            if not ok:
                bad.append(f"sample {row['sample']}: {name} = {v!r}, continuous loop {c!r}, allowed [{lo}, {hi}]")
        if row is nearest:
            fs.report(f"campaign sample {row['sample']} (nearest nominal) metrics, co-simulation vs continuous",
                      ", ".join(f"{n} {row[n]:.6g} vs {c:.6g}" for n, c in zip(METRICS, cont)))
    assert not bad, "\n".join(bad)


def test_nonlinear_samples_against_rust_loop(campaigns, tmp_path):
    """`qft step --nonlinear --plant` runs the same compensator around the same nonlinear
    actuator at the same communication step inside Rust: each nonlinear sample's metrics are
    those of that loop to 1e-9 relative (they came out identical when this test was written)."""
    folder = campaigns["nonlinear"]
    settings = NONLINEAR["settings"]
    bad = []
    for row in read_csv(folder / "campaign.csv", HEADER):
        f = rust_step_of(row, settings, tmp_path, nonlinear=True)
        for name, c in zip(METRICS, runner().metrics(f, settings["amplitude"], settings["dt"])):
            if not same(row[name], c):
                bad.append(f"sample {row['sample']}: {name} campaign {row[name]!r}, qft step --nonlinear {c!r}")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize(
    "files, message",
    [
        ({}, "campaign.json: missing"),
        ({"campaign.json": "{"}, "campaign.json: not valid JSON"),
        ({"campaign.json": '{"plant_fmu": "Foo", "amplitude": 1, "t_end": 1, "dt": 0.1}'}, "field `plant_fmu`"),
        ({"campaign.json": '{"plant_fmu": "ActuatorLinear", "amplitude": 1, "t_end": 1}'}, "field `dt` is missing"),
        ({"campaign.json": '{"plant_fmu": "ActuatorLinear", "amplitude": 1, "t_end": 1, "dt": 0.1}',
          "plan.csv": "sample,kind,ke\n"}, "plan.csv: line 1: header"),
        ({"campaign.json": '{"plant_fmu": "ActuatorLinear", "amplitude": 1, "t_end": 1, "dt": 0.1}',
          "plan.csv": ",".join(PLAN_HEADER) + "\n0,lhs,1,2,x,4,5,6,7,8,9,10\n"}, "line 2: field `Kp` is 'x'"),
    ],
)
def test_runner_input_errors(tmp_path, files, message):
    """A missing or malformed campaign folder: exit status 2, one line naming file and field."""
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    p = subprocess.run([sys.executable, str(RUNNER), str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, f"exit {p.returncode}:\n{p.stderr}"
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and str(tmp_path) in lines[0], p.stderr
