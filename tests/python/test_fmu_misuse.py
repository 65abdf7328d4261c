"""Misuse of the FMUs from a host (fmpy, in this process): each returns fmi2Error (3) with a
message through the logger callback naming the problem, and the host goes on (the test process
itself is the host: a crash would end the run). After each error the instance can still be
freed, and a new instance of the same FMU runs normally.
"""

import math

import pytest

import fmu_support as fs

DT = 1e-3
WRONG_GUID = "{00000000-0000-0000-0000-000000000000}"


@pytest.fixture(params=fs.FMU_NAMES)
def name(request):
    return request.param


INPUT = {"ActuatorLinear": "V", "ActuatorNonlinear": "V", "QftController": "y"}
OUTPUT = {"ActuatorLinear": "F", "ActuatorNonlinear": "F", "QftController": "u"}
FIXED = {"ActuatorLinear": "ke", "ActuatorNonlinear": "ke", "QftController": "K_num[1]"}


def expect_error(loop, slave, call, *args, words=()):
    """Calls slave.fmu.<call>(*args), expects fmi2Error and a logged error naming `words`."""
    before = len(slave.messages)
    with pytest.raises(loop.FMICallException) as e:
        getattr(slave.fmu, call)(*args)
    assert e.value.status == loop.FMI2_ERROR, f"{call}{args}: status {e.value.status}, expected fmi2Error (3)"
    said = [m for s, _, m in slave.messages[before:] if s >= loop.FMI2_ERROR]
    assert said, f"{call}{args} returned fmi2Error but logged nothing with status error; log:\n{slave.log_text()}"
    text = "\n".join(said)
    for w in words:
        assert w in text, f"{call}{args}: the logged message does not name `{w}`:\n{text}"
    return text


def free(slave):
    slave.fmu.fmi2FreeInstance(slave.fmu.component)


def still_works(loop, fmu):
    """A new instance of the FMU initializes and steps."""
    s = loop.Slave(fmu)
    s.initialize(0.0, None)
    s.step(DT)
    assert math.isfinite(s.get(OUTPUT[s.md.modelName]))
    s.free()


def test_do_step_before_initialization(loop, fmus, name):
    s = loop.Slave(fmus[name])
    expect_error(loop, s, "doStep", 0.0, DT, words=("fmi2DoStep", "Instantiated"))
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    expect_error(loop, s, "doStep", 0.0, DT, words=("fmi2DoStep", "InitializationMode"))
    s.fmu.exitInitializationMode()
    s.step(DT)  # now it is allowed
    s.free()


def test_calls_in_the_wrong_state(loop, fmus, name):
    s = loop.Slave(fmus[name])
    expect_error(loop, s, "exitInitializationMode", words=("fmi2ExitInitializationMode", "Instantiated"))
    expect_error(loop, s, "terminate", words=("fmi2Terminate", "Instantiated"))
    expect_error(loop, s, "getReal", [s.vr[OUTPUT[name]]], words=("fmi2GetReal", "Instantiated"))
    s.initialize(0.0, None)
    expect_error(loop, s, "enterInitializationMode", words=("fmi2EnterInitializationMode", "StepComplete"))
    expect_error(loop, s, "setupExperiment", None, 0.0, None, words=("fmi2SetupExperiment", "StepComplete"))
    s.step(DT)
    s.fmu.terminate()
    expect_error(loop, s, "doStep", DT, DT, words=("fmi2DoStep", "Terminated"))
    expect_error(loop, s, "setReal", [s.vr[INPUT[name]]], [1.0], words=("fmi2SetReal", "Terminated"))
    s.fmu.reset()  # back to Instantiated: a full run again
    s.initialize(0.0, None)
    s.step(DT)
    s.free()


def test_set_fixed_parameter_after_initialization(loop, fmus, name):
    s = loop.Slave(fmus[name])
    s.initialize(0.0, None)
    param = FIXED[name]
    before = s.get(param)
    expect_error(loop, s, "setReal", [s.vr[param]], [before * 1.5], words=("fmi2SetReal", param, "fixed"))
    assert s.get(param) == before, "a refused setReal must not change the value"
    s.step(DT)
    s.free()


def test_set_output_is_refused(loop, fmus, name):
    s = loop.Slave(fmus[name])
    s.initialize(0.0, None)
    out = OUTPUT[name]
    expect_error(loop, s, "setReal", [s.vr[out]], [1.0], words=("fmi2SetReal", out, "output"))
    s.free()


def test_wrong_guid(loop, fmus, name):
    s = loop.Slave(fmus[name], guid=WRONG_GUID, instantiate=False)
    with pytest.raises(Exception, match="Failed to instantiate"):
        s.fmu.instantiate(callbacks=s._callbacks)
    said = "\n".join(m for st, _, m in s.messages if st >= loop.FMI2_ERROR)
    assert "GUID" in said and WRONG_GUID in said, f"fmi2Instantiate with a wrong GUID logged:\n{s.log_text()}"
    still_works(loop, fmus[name])


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
def test_non_finite_input(loop, fmus, name, value):
    s = loop.Slave(fmus[name])
    s.initialize(0.0, None)
    inp = INPUT[name]
    good = s.get(inp)
    expect_error(loop, s, "setReal", [s.vr[inp]], [value], words=("fmi2SetReal", inp, "finite"))
    assert s.get(inp) == good, "a refused value must not be stored"
    s.step(DT)
    assert math.isfinite(s.get(OUTPUT[name]))
    s.free()


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan, math.inf])
def test_bad_step_size(loop, fmus, name, h):
    s = loop.Slave(fmus[name])
    s.initialize(0.0, None)
    expect_error(loop, s, "doStep", 0.0, h, words=("fmi2DoStep", "communicationStepSize"))
    s.step(DT)  # the instance is unharmed: a good step follows
    s.free()


def test_step_from_the_wrong_communication_point(loop, fmus, name):
    s = loop.Slave(fmus[name])
    s.initialize(0.0, None)
    s.step(DT)
    expect_error(loop, s, "doStep", 5 * DT, DT, words=("fmi2DoStep", "currentCommunicationPoint"))
    s.step(DT)
    s.free()


@pytest.mark.parametrize("plant", fs.PLANTS)
@pytest.mark.parametrize("param,value", [("ma", 0.0), ("ke", 0.0)])
def test_invalid_parameter_is_refused_at_exit_initialization(loop, fmus, plant, param, value):
    """Zero is the declared minimum of every plant parameter (FMI's `min` is inclusive), so
    fmi2SetReal takes it; a mass or stiffness must be above it, which the FMU checks with the
    other parameters at the end of initialization."""
    s = loop.Slave(fmus[plant])
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(**{param: value})  # accepted here: parameters are checked together at the end
    text = expect_error(loop, s, "exitInitializationMode", words=("fmi2ExitInitializationMode", param))
    assert f"`{param}`" in text or f" {param} " in text or f"{param} =" in text, f"the message must name `{param}`: {text}"
    free(s)
    still_works(loop, fmus[plant])


@pytest.mark.parametrize("plant", fs.PLANTS)
@pytest.mark.parametrize("param,value", [("ma", -20.0), ("tau", -0.01)])
def test_a_parameter_below_its_declared_minimum_is_refused_when_set(loop, fmus, plant, param, value):
    """A negative mass or time constant is below the `min = 0` the model description declares
    (so a tool refuses it first); fmi2SetReal refuses it too, naming the variable."""
    s = loop.Slave(fmus[plant])
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    expect_error(loop, s, "setReal", [s.vr[param]], [value], words=("fmi2SetReal", f"`{param}`", "minimum 0"))
    free(s)
    still_works(loop, fmus[plant])


def test_invalid_controller_limits_are_refused(loop, fmus):
    s = loop.Slave(fmus["QftController"])
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(u_min=5.0, u_max=-5.0)
    expect_error(loop, s, "exitInitializationMode", words=("u_min", "u_max"))
    free(s)
    still_works(loop, fmus["QftController"])


def test_messages_go_through_the_callback_with_categories(loop, fmus, name):
    """With logging on, events are logged in their category; errors are always logged, in
    logStatusError; an unknown category for fmi2SetDebugLogging is an error."""
    s = loop.Slave(fmus[name], logging_on=True)
    s.initialize(0.0, None)
    s.step(DT)
    categories = {c for _, c, _ in s.messages}
    assert "logEvents" in categories, f"no logEvents message with logging on:\n{s.log_text()}"
    expect_error(loop, s, "doStep", 0.0, -1.0)
    assert s.messages[-1][1] == "logStatusError"
    expect_error(loop, s, "setDebugLogging", True, ["noSuchCategory"], words=("noSuchCategory",))
    s.fmu.setDebugLogging(False, [])
    n = len(s.messages)
    s.step(DT)
    assert len(s.messages) == n, "logging off: a good step logs nothing"
    s.free()


def test_a_failed_step_leaves_a_recoverable_error_state(loop, fmus):
    """A step the nonlinear plant cannot integrate (10^6 s at once) is fmi2Error with a message;
    the instance is then in Error, where stepping is refused but fmi2SetFMUstate and fmi2Reset
    bring it back, and it runs as before."""
    s = loop.Slave(fmus["ActuatorNonlinear"])
    s.initialize(0.0, None, {"V": 0.02})
    s.step(DT)
    st = s.fmu.getFMUstate()
    s.step(DT)
    expected = s.get("F", "x", "Pi", "Po")
    expect_error(loop, s, "doStep", 2 * DT, 1e6, words=("fmi2DoStep",))
    expect_error(loop, s, "doStep", 2 * DT, DT, words=("fmi2DoStep", "Error"))
    s.fmu.setFMUstate(st)
    s.fmu.doStep(DT, DT)
    assert s.get("F", "x", "Pi", "Po") == expected, "after setting back the saved state the step differs"
    expect_error(loop, s, "doStep", 2 * DT, 1e6, words=("fmi2DoStep",))
    s.fmu.reset()
    s.initialize(0.0, None, {"V": 0.02})
    s.step(DT)
    s.step(DT)
    assert s.get("F", "x", "Pi", "Po") == expected, "after fmi2Reset the run differs"
    s.free()
