"""FMU state through fmpy's low-level API: fmi2GetFMUstate / fmi2SetFMUstate /
fmi2SerializeFMUstate / fmi2DeSerializeFMUstate / fmi2FreeFMUstate, in the closed loop.

Run the loop to t1 = 1 s, save both FMUs' states, run to 2 s recording every output, set the
states back and run again: the outputs are identical (exact equality), also through bytes and
into fresh instances. A corrupted, truncated or foreign buffer is refused with fmi2Error and
leaves the instance working exactly as before.
"""

import pytest

import fmu_support as fs

DT, T1, T2, T_END = 1e-3, 1.0, 2.0, 3.0
EXTRA = {"ActuatorLinear": ("x",), "ActuatorNonlinear": ("x", "xsp", "Pi", "Po", "F_contact")}


@pytest.fixture(params=fs.PLANTS)
def plant(request):
    return request.param


def new_loop(loop, fmus, plant, instantiate=True, initialize=True):
    c = loop.Slave(fmus["QftController"], instantiate=instantiate)
    p = loop.Slave(fmus[plant], instantiate=instantiate)
    cl = loop.ClosedLoop(c, p, 1000.0, DT, T_END, extra=EXTRA[plant])
    if initialize:
        cl.initialize()
    return cl


def free(cl):
    for s in (cl.c, cl.p):
        s.fmu.fmi2FreeInstance(s.fmu.component)


def outputs(records):
    """Everything recorded, as exact tuples: t, F, u, and the extra plant outputs."""
    return [tuple(r.values()) for r in records]


def resume(cl, k):
    """Puts the master's bookkeeping back at communication point k (the FMUs were restored)."""
    cl.k = k
    cl.records = cl.records[: k + 1]


def test_get_and_set_state_repeats_the_run_exactly(loop, fmus, plant):
    cl = new_loop(loop, fmus, plant)
    cl.run(T1)
    k1 = cl.k
    sc, sp = cl.c.fmu.getFMUstate(), cl.p.fmu.getFMUstate()
    first = outputs(cl.run(T2))
    assert len(first) == round((T2 - T1) / DT) and len(set(r[1] for r in first)) > 1
    cl.c.fmu.setFMUstate(sc)
    cl.p.fmu.setFMUstate(sp)
    resume(cl, k1)
    second = outputs(cl.run(T2))
    assert second == first, "the run after fmi2SetFMUstate differs from the first run"
    # set back once more (a state can be set any number of times), then free it
    cl.c.fmu.setFMUstate(sc)
    cl.p.fmu.setFMUstate(sp)
    resume(cl, k1)
    assert outputs(cl.run(T2)) == first
    cl.c.fmu.freeFMUstate(sc)
    cl.p.fmu.freeFMUstate(sp)
    free(cl)


def test_serialized_state_repeats_the_run_exactly(loop, fmus, plant):
    cl = new_loop(loop, fmus, plant)
    cl.run(T1)
    k1 = cl.k
    states = [s.fmu.getFMUstate() for s in (cl.c, cl.p)]
    blobs = [s.fmu.serializeFMUstate(st) for s, st in zip((cl.c, cl.p), states)]
    for s, st in zip((cl.c, cl.p), states):
        s.fmu.freeFMUstate(st)
    assert all(isinstance(b, bytes) and len(b) > 0 for b in blobs)
    first = outputs(cl.run(T2))

    # back into the same instances
    for s, b in zip((cl.c, cl.p), blobs):
        s.fmu.setFMUstate(s.fmu.deSerializeFMUstate(b))
    resume(cl, k1)
    assert outputs(cl.run(T2)) == first, "the run after deserializing into the same instances differs"
    free(cl)

    # into fresh instances, never initialized: the bytes carry everything
    fresh = new_loop(loop, fmus, plant, initialize=False)
    for s, b in zip((fresh.c, fresh.p), blobs):
        st = s.fmu.deSerializeFMUstate(b)
        s.fmu.setFMUstate(st)
        s.fmu.freeFMUstate(st)
    fresh.k = k1
    fresh.records = [None] * (k1 + 1)
    again = outputs(fresh.run(T2))
    assert again == first, "fresh instances given the serialized state do not repeat the run"
    free(fresh)


def corrupted_buffers(blob, foreign):
    middle = bytearray(blob)
    middle[len(blob) // 2] ^= 0xFF
    magic = bytearray(blob)
    magic[0] ^= 0x01
    return {
        "a byte flipped in the middle": bytes(middle),
        "a byte of the header flipped": bytes(magic),
        "truncated by 8 bytes": blob[:-8],
        "truncated to half": blob[: len(blob) // 2],
        "empty": b"",
        "longer by 8 bytes": blob + bytes(8),
        **{f"saved by {name}": b for name, b in foreign.items()},
    }


def test_corrupted_or_foreign_buffer_is_refused(loop, fmus, plant):
    # the foreign buffers: the controller's, and the other plant's (same binary, other GUID)
    other = "ActuatorNonlinear" if plant == "ActuatorLinear" else "ActuatorLinear"
    foreign = {}
    for name in ("QftController", other):
        s = loop.Slave(fmus[name])
        s.initialize(0.0, None)
        s.step(DT)
        st = s.fmu.getFMUstate()
        foreign[name] = s.fmu.serializeFMUstate(st)
        s.fmu.freeFMUstate(st)
        s.free()

    reference = new_loop(loop, fmus, plant)
    reference.run(T2 + 0.1)
    expected = outputs(reference.records[round(T2 / DT) + 1 :])
    free(reference)

    cl = new_loop(loop, fmus, plant)
    cl.run(T1)
    st = cl.p.fmu.getFMUstate()
    blob = cl.p.fmu.serializeFMUstate(st)
    cl.p.fmu.freeFMUstate(st)
    cl.run(T2)
    fmu_call_exception = loop.FMICallException
    for what, bad in corrupted_buffers(blob, foreign).items():
        before = len(cl.p.messages)
        with pytest.raises(fmu_call_exception) as e:
            cl.p.fmu.deSerializeFMUstate(bad)
        assert e.value.status == loop.FMI2_ERROR, f"{what}: status {e.value.status}, expected fmi2Error (3)"
        said = [m for s, _, m in cl.p.messages[before:] if s == loop.FMI2_ERROR]
        assert said and all("fmi2DeSerializeFMUstate" in m for m in said), f"{what}: logged {said}"
        why = ("another FMU",) if what.startswith("saved by") else ("corrupt", "checksum", "magic", "short", "length")
        assert any(w in m for m in said for w in why), f"{what}: the message does not say why: {said}"
    # the instance goes on as if nothing had happened
    rest = outputs(cl.run(T2 + 0.1))
    assert rest == expected, "after the refused buffers the run departs from an undisturbed one"
    # and the good buffer still restores
    cl.p.fmu.setFMUstate(cl.p.fmu.deSerializeFMUstate(blob))
    cl.p.fmu.doStep(T1, DT)
    free(cl)


def test_a_freed_state_cannot_be_set(loop, fmus, plant):
    """fmi2FreeFMUstate sets the host's handle to NULL; setting a freed or unknown handle is an
    fmi2Error with a message, and the instance goes on."""
    s = loop.Slave(fmus[plant])
    s.initialize(0.0, None)
    st = s.fmu.getFMUstate()
    handle = st.value
    s.fmu.freeFMUstate(st)
    assert not st.value, "fmi2FreeFMUstate must set *FMUstate to NULL"
    s.fmu.freeFMUstate(st)  # freeing NULL does nothing
    stale = type(st)(handle)
    with pytest.raises(loop.FMICallException) as e:
        s.fmu.setFMUstate(stale)
    assert e.value.status == loop.FMI2_ERROR
    assert any("fmi2SetFMUstate" in m for m in s.errors()), s.log_text()
    s.step(DT)
    s.free()


def test_reset_repeats_the_run_exactly(loop, fmus, plant):
    cl = new_loop(loop, fmus, plant)
    first = outputs(cl.run(T1))
    for s in (cl.c, cl.p):
        s.fmu.reset()
    cl.initialize()
    assert outputs(cl.run(T1)) == first, "after fmi2Reset and a new initialization the run differs"
    for s in (cl.c, cl.p):
        assert s.fmu.getRealStatus(2) == pytest.approx(T1)  # fmi2LastSuccessfulTime
    free(cl)


@pytest.fixture(params=fs.FMU_NAMES)
def name(request):
    return request.param


OUT = {"ActuatorLinear": ("F", "x"), "ActuatorNonlinear": ("F", "x", "Pi"), "QftController": ("u",)}
INPUTS = {"ActuatorLinear": {"V": 2e-3}, "ActuatorNonlinear": {"V": 2e-2}, "QftController": {"r": 800.0, "y": 10.0}}
PARAM = {"ActuatorLinear": {"ke": 60e3}, "ActuatorNonlinear": {"ke": 60e3}, "QftController": {"u_max": 0.5}}


def short_run(s, n=300):
    s.set(**INPUTS[s.md.modelName])
    out = []
    for _ in range(n):
        s.fmu.doStep(s.time, DT)
        s.time += DT
        out.append(tuple(s.fmu.getReal([s.vr[n] for n in OUT[s.md.modelName]])))
    return out


@pytest.mark.parametrize("mode", ["Instantiated", "InitializationMode"])
def test_state_saved_before_initialization_can_be_set_back(loop, fmus, name, mode):
    """FMI 2.0 allows fmi2GetFMUstate/fmi2SetFMUstate in every state but fatal, Instantiated
    and InitializationMode included: setting such a state back returns the instance to that
    state, from which it initializes and runs as a fresh one does."""
    fresh = loop.Slave(fmus[name])
    fresh.initialize(0.0, None, PARAM[name])
    expected = short_run(fresh)
    fresh.free()

    s = loop.Slave(fmus[name])
    if mode == "InitializationMode":  # saved after a parameter was set there
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.set(**PARAM[name])
        st = s.fmu.getFMUstate()
        s.fmu.exitInitializationMode()
    else:
        st = s.fmu.getFMUstate()
        s.initialize(0.0, None)
    short_run(s, 50)
    status = loop.FMI2_OK
    try:
        s.fmu.setFMUstate(st)
    except loop.FMICallException as e:
        status = e.status
    assert status == loop.FMI2_OK, f"fmi2SetFMUstate of a state saved in {mode} returned {status}: {s.errors()}"
    with pytest.raises(loop.FMICallException):
        s.fmu.doStep(s.time, DT)  # back before initialization: stepping is not allowed yet
    if mode == "InitializationMode":
        s.fmu.exitInitializationMode()
        s.time = 0.0
    else:
        s.initialize(0.0, None, PARAM[name])
    assert short_run(s) == expected, f"after setting back the {mode} state the run differs from a fresh one"
    s.free()
