"""Closed loops of the exported FMUs against the Rust continuous-time closed loop `qft step`:
in fmpy (the master of fmu_loop.py), in libcosim (fmu_cosim_libcosim.py, in a subprocess), and
with the nonlinear plant. Also: the plants' results do not depend on the communication step.

The loop: the controller with the paper design, a reference step r at t = 0, communication
step 1 ms, 3 s; at each communication point the controller gets r and y = plant.F, u is read
at once (it has direct feedthrough), the plant gets V = u, and both step.
"""

import math
import subprocess
import sys

import numpy as np
import pytest

import cosim_scripts
import fmu_support as fs
import ssp_inputs

STEP = 1000.0  # N, the reference step
BOUND = 0.005 * STEP  # 0.5% of the step, at every sample
T_END, DT = 3.0, 1e-3


def run_loop(loop, fmus, plant="ActuatorLinear", amplitude=STEP, jacobi=False, extra=()):
    t, f, records, wall = loop.closed_loop(
        fmus["QftController"], fmus[plant], amplitude, T_END, DT, jacobi=jacobi, extra=extra
    )
    assert len(f) == round(T_END / DT) + 1 and all(math.isfinite(x) for x in f)
    return np.array(t), np.array(f), records, wall


def rust(amplitude):
    t, f = fs.rust_step(amplitude, T_END, DT)
    assert len(f) == round(T_END / DT) + 1, f"qft step gave {len(f)} samples"
    return np.array(t), np.array(f)


def test_fmpy_closed_loop_matches_rust(loop, fmus):
    t, f, records, wall = run_loop(loop, fmus)
    tr, fr = rust(STEP)
    np.testing.assert_allclose(t, tr, rtol=0, atol=1e-12)
    diff = np.abs(f - fr)
    k = int(diff.argmax())
    fs.report("fmpy closed loop vs qft step: max |dF| N", f"{diff[k]:.4f} ({100 * diff[k] / STEP:.3f}% of the step) at t = {t[k]:.3f} s")
    fs.report("fmpy closed loop 3 s wall time s", f"{wall:.4f}")
    assert diff[k] <= BOUND, f"max |F_fmpy - F_rust| = {diff[k]:.4f} N at t = {t[k]} s (bound {BOUND} N)"
    # A meaningful loop: it tracks the step (the Rust reference is near 1000 N at 3 s).
    assert abs(f[-1] - STEP) <= 0.01 * STEP and abs(fr[-1] - STEP) <= 0.01 * STEP
    # u is the controller output as last set: at t = 0 with y = 0 it is the feedthrough only.
    assert records[1]["u"] != 0.0


def libcosim_trace(fmus, plant="ActuatorLinear", amplitude=STEP):
    fs.require("libcosimpy")
    script = fs.HERE / "fmu_cosim_libcosim.py"
    args = [sys.executable, str(script), str(fmus["QftController"]), str(fmus[plant]),
            "--amplitude", str(amplitude), "--t-end", str(T_END), "--dt", str(DT)]
    p = subprocess.run(args, capture_output=True, text=True, timeout=600)
    lines = cosim_scripts.results(p.stdout)
    assert p.returncode == 0 and len(lines) == 1, (
        f"{' '.join(args)} exited {p.returncode} (negative: killed by that signal):\n{p.stdout[-4000:]}\n{p.stderr[-4000:]}"
    )
    return lines[0], p.stdout


def test_libcosim_closed_loop(loop, fmus):
    """libcosim's fixed-step master steps both FMUs and then copies every output to its
    input: the plant's V over a step is the u computed before the controller got the newest
    y, one communication step late in the feedthrough path. This is checked, not assumed:
    libcosim's F equals, sample by sample, the fmpy master that reads u before setting y
    (jacobi=True); and both stay within the 0.5% bound of the continuous loop."""
    out, log = libcosim_trace(fmus)
    n = round(T_END / DT)
    assert len(out["F"]) == n, f"libcosim gave {len(out['F'])} samples, expected {n}"
    np.testing.assert_allclose(out["t"], np.arange(1, n + 1) * DT, rtol=0, atol=1e-9)
    f_lc = np.array(out["F"])  # t = dt .. T_END
    _, f_ideal, _, _ = run_loop(loop, fmus)
    _, f_jacobi, _, _ = run_loop(loop, fmus, jacobi=True)
    _, fr = rust(STEP)
    same_scheme = np.max(np.abs(f_lc - f_jacobi[1:]))
    vs_rust = np.abs(f_lc - fr[1:])
    vs_ideal = np.max(np.abs(f_lc - f_ideal[1:]))
    k = int(vs_rust.argmax())
    fs.report("libcosim vs fmpy master with the same (Jacobi) ordering: max |dF| N", f"{same_scheme:.3e}")
    fs.report("libcosim vs qft step: max |dF| N", f"{vs_rust[k]:.4f} ({100 * vs_rust[k] / STEP:.3f}%) at t = {(k + 1) * DT:.3f} s")
    fs.report("libcosim vs fmpy (no delay): max |dF| N", f"{vs_ideal:.4f} (the one-step delay of u on y)")
    fs.report("libcosim 3 s loop wall time s", f"{out['wall_s']:.4f}")
    # the delay, seen in the exchanged values: V over step k+1 is u read after step k
    np.testing.assert_array_equal(out["V"][1:], out["u"][:-1])
    np.testing.assert_array_equal(out["y"][1:], out["F"][:-1])
    assert same_scheme <= 1e-6 * STEP, f"libcosim differs from the equivalent fmpy master by {same_scheme} N"
    assert vs_rust[k] <= BOUND, f"max |F_libcosim - F_rust| = {vs_rust[k]:.4f} N (bound {BOUND} N)"
    assert "error" not in log.lower(), f"libcosim logged errors:\n{log[-4000:]}"


def test_nonlinear_plant_small_step_follows_the_linear_loop(loop, fmus):
    amp = 100.0
    t, f_nl, rec, wall = run_loop(loop, fmus, "ActuatorNonlinear", amp, extra=("Pi", "Po", "xsp"))
    _, f_lin, _, _ = run_loop(loop, fmus, "ActuatorLinear", amp)
    _, fr = rust(amp)
    diff = np.abs(f_nl - f_lin)
    k = int(diff.argmax())
    fs.report("nonlinear vs linear loop, 100 N step: max |dF| N", f"{diff[k]:.4f} ({100 * diff[k] / amp:.2f}% of the step) at t = {t[k]:.3f} s")
    fs.report("nonlinear vs qft step, 100 N step: max |dF| N", f"{np.max(np.abs(f_nl - fr)):.4f}")
    fs.report("nonlinear plant 3 s loop wall time s", f"{wall:.4f}")
    assert diff[k] <= 0.05 * amp, f"nonlinear F departs from the linear loop by {diff[k]:.3f} N at t = {t[k]} s"
    assert all(r["Pi"] > 0 and r["Po"] > 0 for r in rec)


def test_nonlinear_plant_large_step_settles(loop, fmus):
    amp = 1000.0
    t, f, _, _ = run_loop(loop, fmus, "ActuatorNonlinear", amp)
    _, f_lin, _, _ = run_loop(loop, fmus, "ActuatorLinear", amp)
    fs.report("nonlinear loop, 1000 N step: F(3 s) N", f"{f[-1]:.4f} (|F - 1000| = {abs(f[-1] - amp):.4f}; linear {f_lin[-1]:.4f})")
    fs.report("nonlinear vs linear loop, 1000 N step: max |dF| N", f"{np.max(np.abs(f - f_lin)):.4f}")
    assert abs(f[-1] - amp) <= 0.01 * amp, f"F(3 s) = {f[-1]:.3f} N, not within 1% of {amp} N"


def open_loop(loop, fmu, steps, v=lambda t: 2e-3 * math.sin(7 * t) + 1e-3):
    """Runs a plant alone over the given communication steps, V from `v` at each point."""
    s = loop.Slave(fmu)
    s.initialize(0.0, None, {"V": v(0.0)})
    t, out = 0.0, {0.0: s.get("F")}
    for h in steps:
        s.set(V=v(t))
        s.fmu.doStep(t, h)
        t += h
        out[round(t, 9)] = s.get("F")
    s.free()
    return out


def test_linear_plant_result_does_not_depend_on_the_communication_step(loop, fmus):
    """With V held over 10 ms, one 10 ms step, ten 1 ms steps and uneven steps agree."""
    v = lambda t: 2e-3 * math.sin(7 * math.floor(t / 0.01 + 1e-9) * 0.01) + 1e-3
    coarse = open_loop(loop, fmus["ActuatorLinear"], [0.01] * 100, v)
    fine = open_loop(loop, fmus["ActuatorLinear"], [0.001] * 1000, v)
    uneven = open_loop(loop, fmus["ActuatorLinear"], [0.003, 0.007] * 100, v)
    scale = max(abs(x) for x in fine.values())
    for name, other in (("1 ms", fine), ("3 ms + 7 ms", uneven)):
        err = max(abs(coarse[t] - other[t]) for t in coarse)
        assert err <= 1e-9 * scale, f"10 ms steps vs {name} steps differ by {err} N (scale {scale} N)"


def test_nonlinear_plant_result_does_not_depend_on_the_communication_step(loop, fmus):
    v = lambda t: 0.02 * math.sin(7 * math.floor(t / 0.01 + 1e-9) * 0.01) + 0.01
    coarse = open_loop(loop, fmus["ActuatorNonlinear"], [0.01] * 100, v)
    fine = open_loop(loop, fmus["ActuatorNonlinear"], [0.001] * 1000, v)
    scale = max(abs(x) for x in fine.values())
    err = max(abs(coarse[t] - fine[t]) for t in coarse)
    fs.report("nonlinear plant, 10 ms vs 1 ms communication steps: max |dF| N", f"{err:.3e} (scale {scale:.1f} N)")
    assert err <= 1e-4 * scale, f"10 ms vs 1 ms steps differ by {err} N (scale {scale} N)"


def start_values(fmu):
    fmpy = fs.require("fmpy")
    md = fmpy.read_model_description(str(fmu))
    return {v.name: float(v.start) for v in md.modelVariables if v.start is not None}


@pytest.fixture(scope="module")
def custom(tmp_path_factory):
    """A design file (the paper's K scaled by 0.8) and a plant file (ke nominal 60e3 N/m),
    made from the resources of the paper export, and `qft export fmu` of them."""
    inputs = ssp_inputs.custom_inputs(tmp_path_factory)
    out = tmp_path_factory.mktemp("custom") / "fmus"
    p = fs.run_qft("export", "fmu", "--out", out, "--design", inputs["design"], "--plant", inputs["plant"])
    assert p.returncode == 0, f"qft export fmu --design --plant exited {p.returncode}:\n{p.stderr}"
    return {**inputs, "fmus": {n: out / f"{n}.fmu" for n in fs.FMU_NAMES}}


def test_export_of_a_design_and_plant_file_matches_rust(loop, custom):
    c, p = start_values(custom["fmus"]["QftController"]), start_values(custom["fmus"]["ActuatorLinear"])
    k_num = [c[f"K_num[{i + 1}]"] for i in range(len(custom["design_data"]["controller"]["num"]))]
    np.testing.assert_allclose(k_num, custom["design_data"]["controller"]["num"], rtol=1e-15)
    assert p["ke"] == 6e4 and start_values(custom["fmus"]["ActuatorNonlinear"])["ke"] == 6e4
    t, f, _, _ = run_loop(loop, custom["fmus"])
    _, fr = fs.rust_step(STEP, T_END, DT, design=custom["design"], plant=custom["plant"])
    _, paper = rust(STEP)
    diff = np.abs(f - np.array(fr))
    fs.report("custom design/plant export, fmpy loop vs qft step: max |dF| N", f"{diff.max():.4f}")
    assert np.max(np.abs(np.array(fr) - paper)) > 10 * BOUND, "the custom design should change the response"
    assert diff.max() <= BOUND, f"max |F_fmpy - F_rust| = {diff.max():.4f} N at t = {t[diff.argmax()]} s"


def test_design_and_plant_parameters_set_by_the_importer(loop, fmus, custom):
    """The paper export, with the custom design's coefficients and ke set by the importer
    before initialization, runs exactly the loop of the custom export."""
    c_custom, p_custom = start_values(custom["fmus"]["QftController"]), start_values(custom["fmus"]["ActuatorLinear"])
    coeffs = {n: v for n, v in c_custom.items() if n.startswith(("K_", "F_"))}
    assert coeffs != {n: v for n, v in start_values(fmus["QftController"]).items() if n in coeffs}

    def run(controller_fmu, plant_fmu, c_values, p_values):
        c, p = loop.Slave(controller_fmu), loop.Slave(plant_fmu)
        cl = loop.ClosedLoop(c, p, STEP, DT, T_END)
        c.initialize(0.0, T_END, {"r": STEP, "y": 0.0, **c_values})
        p.initialize(0.0, T_END, {"V": 0.0, **p_values})
        cl.records = [cl._record(None)]
        cl.run(T_END)
        c.free()
        p.free()
        return cl.trace("F")

    set_by_importer = run(fmus["QftController"], fmus["ActuatorLinear"], coeffs, {"ke": p_custom["ke"]})
    exported = run(custom["fmus"]["QftController"], custom["fmus"]["ActuatorLinear"], {}, {})
    assert set_by_importer == exported, (
        f"max difference {max(abs(a - b) for a, b in zip(set_by_importer, exported))} N"
    )


def test_sampled_controller(loop, fmus):
    """Ts > 0: u changes only at multiples of Ts; with Ts equal to the 1 ms communication step
    the exactly integrated continuous controller (inputs held over each step) is the same
    sampled-data system, so the two loops agree; a 5 ms sample time stays within a few % of it."""
    def run(ts):
        c, p = loop.Slave(fmus["QftController"]), loop.Slave(fmus["ActuatorLinear"])
        cl = loop.ClosedLoop(c, p, STEP, DT, T_END)
        c.initialize(0.0, T_END, {"r": STEP, "y": 0.0, "Ts": ts})
        p.initialize(0.0, T_END, {"V": 0.0})
        cl.records = [cl._record(None)]
        cl.run(T_END)
        c.free()
        p.free()
        return np.array(cl.trace("F")), np.array([r["u"] for r in cl.records[1:]])

    f0, _ = run(0.0)
    f1, _ = run(DT)
    f5, u5 = run(5 * DT)
    np.testing.assert_allclose(f1, f0, rtol=0, atol=1e-9 * STEP)
    changes = np.flatnonzero(np.diff(u5) != 0) + 1  # step indices where u takes a new value
    assert len(changes) > 100 and np.all(changes % 5 == 0), f"u changes at steps {changes[:20]}"
    fs.report("Ts = 5 ms vs continuous controller loop: max |dF| N", f"{np.max(np.abs(f5 - f0)):.4f}")
    assert np.max(np.abs(f5 - f0)) <= 0.05 * STEP and abs(f5[-1] - STEP) <= 0.01 * STEP


def test_controller_output_follows_its_inputs_without_a_step(loop, fmus):
    """u = K (F r - y) is biproper: fmi2GetReal(u) right after fmi2SetReal(y) or (r) shows the
    new input at once, with the feedthrough K(inf) = 3.1e-3 V/N on y and K(inf) F(inf) on r."""
    k_inf = 4.9778e-5 * 0.0623 / ((1 / 130) * 0.1295)  # the paper's K(s) as s -> inf
    z, p = 20.08 + 145.74j, 4.52 + 2.09j
    f_inf = (104.36 * abs(p) ** 2) / (16.25 * abs(z) ** 2)  # the paper's F(s) as s -> inf
    c = loop.Slave(fmus["QftController"])
    c.initialize(0.0, None, {"r": 0.0, "y": 0.0})
    for _ in range(100):
        c.set(r=1000.0, y=200.0)
        c.step(DT)
    u0 = c.get("u")
    c.set(y=300.0)
    u1 = c.get("u")
    assert (u0 - u1) / 100.0 == pytest.approx(k_inf, rel=1e-4), f"du/dy = {(u1 - u0) / 100} V/N"
    assert k_inf == pytest.approx(3.1e-3, rel=0.01)
    c.set(r=1100.0)
    u2 = c.get("u")
    assert (u2 - u1) / 100.0 == pytest.approx(k_inf * f_inf, rel=1e-4), f"du/dr = {(u2 - u1) / 100} V/N"
    c.free()
