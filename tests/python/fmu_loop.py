"""A small FMI 2.0 co-simulation master on fmpy's low-level API, for the FMU tests.

`Slave` wraps one FMU instance (fmpy's FMU2Slave) with a logger callback that records every
message the FMU logs, so a test can check both the status of a call and what the FMU said.
`ClosedLoop` is the loop of the issue: at each communication point the controller gets r and
y (= the plant's F), its output u is read at once (u has direct feedthrough from r and y, so no
delay is added), the plant gets V = u, and both FMUs step.

`jacobi=True` instead reads u before giving the controller the new y, as a master does that
steps all FMUs and then copies every output to its inputs (libcosim's fixed-step algorithm):
the plant's V over [t_k, t_k+1] is then u computed with y = F(t_k-1), one communication step
late in the feedthrough path only. It reproduces such a master sample by sample.

Run as a script it prints the closed-loop force trace as JSON:
    python fmu_loop.py QftController.fmu ActuatorLinear.fmu [--amplitude 1000] [--t-end 3] [--dt 1e-3]
"""

import atexit
import json
import math
import shutil
import sys
import time
from ctypes import byref
from pathlib import Path

import fmpy
from fmpy.fmi1 import FMICallException, calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

import cosim_scripts

FMI2_OK, FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL = range(5)

_extracted = {}


def extracted(fmu_path):
    """The folder the FMU is unpacked in (once per path and process)."""
    key = str(Path(fmu_path).resolve())
    if key not in _extracted:
        _extracted[key] = fmpy.extract(key)
        atexit.register(shutil.rmtree, _extracted[key], ignore_errors=True)
    return _extracted[key]


class Slave:
    """One co-simulation instance of an FMU, with its log messages recorded in `messages`
    as (status, category, message) tuples."""

    def __init__(self, fmu_path, instance_name=None, guid=None, logging_on=False, instantiate=True):
        self.path = Path(fmu_path)
        self.md = fmpy.read_model_description(str(self.path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages = []
        self._callbacks = make_callbacks(self._log)
        self.fmu = FMU2Slave(
            guid=self.md.guid if guid is None else guid,
            unzipDirectory=extracted(self.path),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=instance_name or self.md.modelName,
        )
        self.time = 0.0
        if instantiate:
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)

    def _log(self, env, instance_name, status, category, message):
        self.messages.append((status, category.decode("utf-8", "replace"), message.decode("utf-8", "replace")))

    def log_text(self):
        return "\n".join(f"[{s}] {c}: {m}" for s, c, m in self.messages)

    def errors(self):
        """The messages logged with status fmi2Error or worse."""
        return [m for s, _, m in self.messages if s >= FMI2_ERROR]

    def initialize(self, start=0.0, stop=None, values=None):
        """setupExperiment, initialization mode with `values` ({name: value}) set in it."""
        self.fmu.setupExperiment(startTime=start, stopTime=stop)
        self.fmu.enterInitializationMode()
        if values:
            self.set(**values)
        self.fmu.exitInitializationMode()
        self.time = start

    def set(self, **values):
        names = list(values)
        self.fmu.setReal([self.vr[n] for n in names], [float(values[n]) for n in names])

    def get(self, *names):
        out = self.fmu.getReal([self.vr[n] for n in names])
        return out[0] if len(names) == 1 else out

    def step(self, h):
        self.fmu.doStep(self.time, h)
        self.time += h

    def free(self):
        """fmi2Terminate (its error, if any, is raised) and always fmi2FreeInstance."""
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()


def make_callbacks(log):
    """fmi2CallbackFunctions whose logger calls `log(env, instance, status, category, message)`
    with the message already formatted (fmpy's native proxy does the printf)."""
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(callbacks))
    return callbacks


class ClosedLoop:
    """controller.u -> plant.V, plant.F -> controller.y, r = amplitude from t = 0.

    `records` holds one dict per communication point from t = 0: t, F (the plant's force
    there), u (the controller output applied over the step that ends there; None at t = 0)
    and any `extra` plant outputs. Every step reads the plant's outputs from the FMU, so a
    loop whose FMUs were set back to a saved state goes on from that state (set `k` too).
    """

    def __init__(self, controller, plant, amplitude, dt=1e-3, t_end=3.0, jacobi=False, extra=()):
        self.c, self.p = controller, plant
        self.amplitude, self.dt, self.t_end = float(amplitude), float(dt), float(t_end)
        self.jacobi = jacobi
        self.extra = tuple(extra)
        self.k = 0
        self.records = []

    def initialize(self):
        self.c.initialize(0.0, self.t_end, {"r": self.amplitude, "y": 0.0})
        self.p.initialize(0.0, self.t_end, {"V": 0.0})
        self.k = 0
        self.records = [self._record(None)]
        return self

    def _record(self, u):
        rec = {"t": self.k * self.dt, "F": self.p.get("F"), "u": u}
        for name in self.extra:
            rec[name] = self.p.get(name)
        return rec

    def step(self):
        """One communication step; appends and returns the record at its end."""
        t = self.k * self.dt
        y = self.p.get("F")
        if self.jacobi:
            u = self.c.get("u")  # computed with the y of the previous communication point
            self.c.set(r=self.amplitude, y=y)
        else:
            self.c.set(r=self.amplitude, y=y)
            u = self.c.get("u")  # feedthrough: reflects the r and y just set
        self.p.set(V=u)
        self.c.fmu.doStep(t, self.dt)
        self.p.fmu.doStep(t, self.dt)
        self.k += 1
        self.c.time = self.p.time = self.k * self.dt
        rec = self._record(u)
        self.records.append(rec)
        return rec

    def run(self, until):
        """Steps until t = `until` (a multiple of dt); returns the records of those steps."""
        n = round(until / self.dt) - self.k
        return [self.step() for _ in range(n)]

    def trace(self, key="F"):
        return [r[key] for r in self.records]


def closed_loop(controller_fmu, plant_fmu, amplitude=1000.0, t_end=3.0, dt=1e-3, jacobi=False, extra=()):
    """Runs the whole loop with fresh instances; returns (t, F, records, wall seconds)."""
    c, p = Slave(controller_fmu), Slave(plant_fmu)
    try:
        start = time.perf_counter()
        loop = ClosedLoop(c, p, amplitude, dt, t_end, jacobi=jacobi, extra=extra).initialize()
        loop.run(t_end)
        wall = time.perf_counter() - start
    finally:
        for s in (c, p):
            try:
                s.free()
            except FMICallException:
                pass
    return loop.trace("t"), loop.trace("F"), loop.records, wall


def main(argv=None):
    ap = cosim_scripts.closed_loop_parser(__doc__.splitlines()[0])
    ap.add_argument("--jacobi", action="store_true", help="read u before setting y (as libcosim)")
    a = ap.parse_args(argv)
    t, f, _, wall = closed_loop(a.controller, a.plant, a.amplitude, a.t_end, a.dt, a.jacobi)
    assert all(math.isfinite(v) for v in f)
    print(json.dumps({"t": t, "F": f, "wall_s": wall}))


if __name__ == "__main__":
    sys.exit(main())
