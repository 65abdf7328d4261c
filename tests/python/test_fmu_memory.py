"""Memory and independence of instances: 10,000 fmi2Instantiate/fmi2FreeInstance cycles of each
FMU in this process keep the resident set flat, also when each instance is initialized,
stepped and holds saved FMU states when it is freed; instances stepped alternately give the same
outputs as each one alone (no state shared between instances).
"""

import gc
import math
from ctypes import byref, c_void_p
from pathlib import Path

import pytest

import fmu_support as fs

CYCLES = 10_000
GROWTH_LIMIT = 2 * 1024 * 1024  # bytes of RSS growth allowed over the cycles (200 B per cycle)
WARMUP = 200


def rss():
    psutil = fs.require("psutil")
    gc.collect()
    return psutil.Process().memory_info().rss


def cycles(loop, s, n, full):
    """n instantiate/free cycles on the binary `s` (a Slave not instantiated) has loaded;
    with `full`, each instance also runs setup, initialization, 10 steps and keeps two saved
    FMU states (left for fmi2FreeInstance to release)."""
    fmpy_fmi2 = fs.require("fmpy.fmi2")
    f = s.fmu
    name, guid = b"cycle", s.md.guid.encode()
    resources = Path(loop.extracted(s.path), "resources").as_uri().encode()
    callbacks = byref(s._callbacks)
    cosim = fmpy_fmi2.fmi2CoSimulation
    for _ in range(n):
        c = f.fmi2Instantiate(name, cosim, guid, resources, callbacks, 0, 0)
        assert c, f"fmi2Instantiate returned NULL:\n{s.log_text()}"
        if full:
            f.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
            f.fmi2EnterInitializationMode(c)
            f.fmi2ExitInitializationMode(c)
            t = 0.0
            for _ in range(10):
                f.fmi2DoStep(c, t, 1e-3, 1)
                t += 1e-3
            for _ in range(2):
                f.fmi2GetFMUstate(c, byref(c_void_p()))
        f.fmi2FreeInstance(c)
    assert not s.errors(), s.log_text()


@pytest.mark.parametrize("full", [False, True], ids=["instantiate-free", "instantiate-run-free"])
@pytest.mark.parametrize("name", fs.FMU_NAMES)
def test_instantiate_free_cycles_keep_memory_flat(loop, fmus, name, full):
    s = loop.Slave(fmus[name], instantiate=False)  # loads the binary once
    cycles(loop, s, WARMUP, full)  # allocator warm-up
    before = rss()
    cycles(loop, s, CYCLES, full)
    growth = rss() - before
    s.fmu.freeLibrary()
    what = "instantiate/run/free" if full else "instantiate/free"
    fs.report(f"{name} {CYCLES} {what} cycles: RSS growth", f"{growth / 1024:.0f} KiB")
    assert growth < GROWTH_LIMIT, f"RSS grew by {growth / 1024:.0f} KiB over {CYCLES} cycles (limit {GROWTH_LIMIT // 1024} KiB)"


def run_alone(loop, fmu, params, v, n):
    s = loop.Slave(fmu)
    s.initialize(0.0, None, params)
    out = []
    for k in range(n):
        s.set(V=v(k))
        s.step(1e-3)
        out.append(tuple(s.get("F", "x")))
    s.free()
    return out


def test_two_plant_instances_stepped_alternately_match_each_alone(loop, fmus):
    fmu = fmus["ActuatorLinear"]
    n = 1000
    a_params, a_v = {}, lambda k: 1e-3 * math.sin(0.01 * k)
    b_params, b_v = {"ke": 60e3, "tau": 0.03}, lambda k: -2e-3 + 1e-3 * math.cos(0.02 * k)
    a_alone = run_alone(loop, fmu, a_params, a_v, n)
    b_alone = run_alone(loop, fmu, b_params, b_v, n)
    a, b = loop.Slave(fmu, instance_name="a"), loop.Slave(fmu, instance_name="b")
    a.initialize(0.0, None, a_params)
    b.initialize(0.0, None, b_params)
    a_out, b_out = [], []
    for k in range(n):
        a.set(V=a_v(k))
        b.set(V=b_v(k))
        a.step(1e-3)
        b.step(1e-3)
        a_out.append(tuple(a.get("F", "x")))
        b_out.append(tuple(b.get("F", "x")))
    a.free()
    b.free()
    assert a_out != b_out
    assert a_out == a_alone, "instance a, stepped alternately with b, differs from a alone"
    assert b_out == b_alone, "instance b, stepped alternately with a, differs from b alone"


def test_two_closed_loops_interleaved_match_each_alone(loop, fmus):
    """Two controller instances and a linear and a nonlinear plant, all in one process."""
    alone = {}
    for plant in fs.PLANTS:
        _, f, _, _ = loop.closed_loop(fmus["QftController"], fmus[plant], 500.0, 1.0)
        alone[plant] = f
    loops = {
        plant: loop.ClosedLoop(loop.Slave(fmus["QftController"]), loop.Slave(fmus[plant]), 500.0, 1e-3, 1.0).initialize()
        for plant in fs.PLANTS
    }
    for _ in range(1000):
        for cl in loops.values():
            cl.step()
    for plant, cl in loops.items():
        assert cl.trace("F") == alone[plant], f"the {plant} loop, interleaved with the other, differs from it alone"
        cl.c.free()
        cl.p.free()


def test_instances_in_parallel_threads_match_serial_runs(loop, fmus):
    """Four closed loops (two with each plant), each in its own thread: ctypes releases the GIL
    during every FMI call, so calls into the same binaries overlap; the results equal serial
    runs of the same loops."""
    import threading

    cases = [(plant, amp) for plant in fs.PLANTS for amp in (300.0, 900.0)]
    serial = {case: loop.closed_loop(fmus["QftController"], fmus[case[0]], case[1], 1.0)[1] for case in cases}
    results, errors = {}, []

    def work(case):
        try:
            for _ in range(3):
                results[case] = loop.closed_loop(fmus["QftController"], fmus[case[0]], case[1], 1.0)[1]
                if results[case] != serial[case]:
                    return
        except Exception as e:  # reported below, in the test's thread
            errors.append(f"{case}: {e!r}")

    threads = [threading.Thread(target=work, args=(case,)) for case in cases]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert not errors, errors
    for case in cases:
        assert results.get(case) == serial[case], f"{case}: the loop run in a thread differs from the serial run"
