"""The closed loop of the FMU tests through libcosim (libcosimpy), run as a subprocess because
libcosim ends the process on an FMU it cannot load.

    python fmu_cosim_libcosim.py QftController.fmu ActuatorLinear.fmu [--amplitude 1000] [--t-end 3] [--dt 1e-3]

Builds an execution with a fixed step of dt, adds the two FMUs as local slaves, connects
controller.u -> plant.V and plant.F -> controller.y, gives the controller's input r the
initial value `amplitude` (nothing is connected to it, so it keeps it), steps to t-end one
step at a time and prints one JSON object:
    {"t": [...], "F": [...], "u": [...], "V": [...], "y": [...], "wall_s": ...}
with the plant's F, the controller's u and the inputs V (plant) and y (controller) after
each step (t = dt, 2 dt, ...), as libcosim's last-value observer reports them, on the line
that starts with "LIBCOSIM_RESULT " (libcosim writes its own log lines on stdout too). Any
failure is a message on stderr and exit status 1.
"""

import sys
import time

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

import cosim_scripts

NS = 1_000_000_000  # libcosim's time unit is the nanosecond


def fail(message):
    cosim_scripts.fail("fmu_cosim_libcosim", message)


def value_references(execution, index):
    return {v.name.decode(): v.reference for v in execution.slave_variables(index)}


def main(argv=None):
    a = cosim_scripts.closed_loop_parser(__doc__.splitlines()[0]).parse_args(argv)

    # libcosim logs on stdout; warnings and errors stay visible, the JSON is on its own line.
    log_output_level(CosimLogLevel.WARNING)
    step_ns = round(a.dt * NS)
    steps = round(a.t_end / a.dt)
    execution = CosimExecution.from_step_size(step_size=step_ns)
    c = execution.add_local_slave(CosimLocalSlave(fmu_path=a.controller, instance_name="controller"))
    p = execution.add_local_slave(CosimLocalSlave(fmu_path=a.plant, instance_name="plant"))
    if c < 0 or p < 0:
        fail(f"cannot add the FMUs as slaves (indices {c}, {p})")
    cv, pv = value_references(execution, c), value_references(execution, p)
    for name, vrs in (("controller", (cv, "r", "y", "u")), ("plant", (pv, "V", "F"))):
        missing = [n for n in vrs[1:] if n not in vrs[0]]
        if missing:
            fail(f"{name} has no variable(s) {missing}; it has {sorted(vrs[0])}")

    if execution.connect_real_variables(c, cv["u"], p, pv["V"]) != 0:
        fail("cannot connect controller.u -> plant.V")
    if execution.connect_real_variables(p, pv["F"], c, cv["y"]) != 0:
        fail("cannot connect plant.F -> controller.y")
    if not execution.real_initial_value(c, cv["r"], a.amplitude):
        fail("cannot set the controller's initial r")
    if not execution.real_initial_value(p, pv["V"], 0.0):
        fail("cannot set the plant's initial V")

    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)

    out = {"t": [], "F": [], "u": [], "V": [], "y": []}
    start = time.perf_counter()
    for k in range(1, steps + 1):
        if not execution.step():
            fail(f"step {k} (to t = {k * a.dt} s) failed: {execution.status()}")
        (f,) = observer.last_real_values(p, [pv["F"]])
        (v,) = observer.last_real_values(p, [pv["V"]])
        u, y = observer.last_real_values(c, [cv["u"], cv["y"]])
        status = execution.status()
        out["t"].append(status.current_time / NS)
        for key, value in (("F", f), ("u", u), ("V", v), ("y", y)):
            out[key].append(value)
    out["wall_s"] = time.perf_counter() - start
    cosim_scripts.emit("fmu_cosim_libcosim", out, ("F", "u"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
