"""`qft export ssp`: ClosedLoop.ssp and ClosedLoopNonlinear.ssp (SSP 1.0).

The SSD and the parameter sets (SSV files under resources/) it binds are read and checked by
pyssp-standard (connections, connectors, units, its SSP 1.0 XSDs, no warning) and by fmpy's SSD
schema; fmpy's `simulate_ssp` and libcosim's `from_ssp_file` (in a subprocess, ssp_libcosim.py)
run the systems, and their force traces are compared with `qft step --json`. libcosim applies
the parameter sets (a value changed in an SSV changes its run) and runs at the step size of the
SSD's Open Simulation Platform annotation; OMSimulator's annotation is checked by its content
(element and attribute names as OMSimulator 3.0.0 reads them). The geometry is test_ssp_gui.py's.

Both masters step Jacobi-style: every FMU steps, then outputs are copied to inputs, so the
controller's feedthrough from y sees the force of the previous communication point (one step of
delay; the FMU tests measured 0.438% of the step for libcosim at 1 ms). fmpy's `simulate_ssp` in
addition starts every connector at 0 and reads no output before the first step, so the
controller sees the reference step one step late, and it labels each row with the time the step
started although the values are those at its end: row k is compared with the Rust sample k + 1.
"""

import json
import subprocess
import sys
import warnings
import zipfile

import numpy as np
import pytest

import cosim_scripts
import fmu_support as fs

STEP = 1000.0
DT = 1e-3
T_END = 3.0
BOUND = 0.005 * STEP  # 0.5% of the step, at every sample
COMPONENTS = {
    "reference": "resources/ForceReference.fmu",
    "controller": "resources/QftController.fmu",
    "plant": None,  # per system
}
PLANT_FMU = {"ClosedLoop": "resources/ActuatorLinear.fmu", "ClosedLoopNonlinear": "resources/ActuatorNonlinear.fmu"}
CONNECTIONS = {("reference", "r", "controller", "r"), ("controller", "u", "plant", "V"), ("plant", "F", "controller", "y")}
SSD = "SystemStructure.ssd"
# The parameter set of each component, bound by its ParameterBinding's source.
SSVS = {c: f"resources/{c}.ssv" for c in COMPONENTS}

@pytest.fixture(scope="session")
def ssps(tmp_path_factory):
    """`qft export ssp --out DIR` once: {"ClosedLoop": path, "ClosedLoopNonlinear": path}."""
    out = fs.export_once(tmp_path_factory, "ssp")
    return {name: out / f"{name}.ssp" for name in PLANT_FMU}


def unpacked(ssp, tmp_path):
    folder = tmp_path / ssp.stem
    with zipfile.ZipFile(ssp) as z:
        z.extractall(folder)
    return folder


def rust(nonlinear=False):
    """`qft step --json` (or `--nonlinear`): samples at 0, dt, ..., 3 s."""
    t, f = fs.rust_step(STEP, T_END, DT, nonlinear=nonlinear)
    return np.array(t), np.array(f)


def fmpy_run(ssp, step_size=DT):
    simulate_ssp = fs.require("fmpy.ssp.simulation").simulate_ssp
    result = simulate_ssp(str(ssp), stop_time=T_END, step_size=step_size)
    # Row k holds the values at the end of the step that starts at result["time"][k].
    return result["time"] + step_size, result


def libcosim_run(ssp, dt=DT, ssp_step=False, t_end=T_END):
    """libcosim's run of `ssp` at dt, or at the SSD's step size with ssp_step (then dt only sets
    how many steps are taken)."""
    fs.require("libcosimpy")
    script = fs.HERE / "ssp_libcosim.py"
    p = subprocess.run(
        [sys.executable, str(script), str(ssp), "--t-end", str(t_end), "--dt", str(dt)] + (["--ssp-step"] if ssp_step else []),
        capture_output=True, text=True, timeout=600,
    )
    log = p.stdout + p.stderr
    assert p.returncode == 0, f"libcosim run of {ssp.name} exited {p.returncode}:\n{log[-4000:]}"
    lines = cosim_scripts.results(p.stdout)
    assert lines, f"no result line from ssp_libcosim.py:\n{log[-4000:]}"
    out = lines[-1]
    return {k: np.array(v) if isinstance(v, list) else v for k, v in out.items()}, log


def worst(a, b):
    diff = np.abs(np.asarray(a) - np.asarray(b))
    k = int(np.argmax(diff))
    return diff[k], k


def test_archives_hold_the_ssd_and_only_the_fmus_their_system_runs(ssps):
    for name, ssp in ssps.items():
        with zipfile.ZipFile(ssp) as z:
            names = z.namelist()
            assert names[0] == SSD, f"{ssp.name}: entries {names}"
            runs = ["resources/ForceReference.fmu", "resources/QftController.fmu", PLANT_FMU[name]]
            assert sorted(names[1:]) == sorted(runs + list(SSVS.values())), names
            assert not any(n.startswith("./") or n.startswith("/") for n in names)
            assert z.testzip() is None, f"{ssp.name} has a corrupt entry"
    out = next(iter(ssps.values())).parent
    leftovers = sorted(p.name for p in out.iterdir() if p.suffix != ".ssp")
    assert leftovers == [], f"the export left {leftovers} in the output folder"


def test_pyssp_standard_reads_and_checks_the_ssd(ssps, tmp_path):
    SSDFile = fs.require("pyssp_standard.ssd").SSD
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _read_ssds(SSDFile, ssps, tmp_path)
    assert [str(w.message) for w in caught] == [], "pyssp-standard warned reading the SSDs"
    fs.report("pyssp-standard", "both SSDs read, connections checked, SSP 1.0 XSD valid, no warning")


def _read_ssds(SSDFile, ssps, tmp_path):
    for name, ssp in ssps.items():
        folder = unpacked(ssp, tmp_path)
        with SSDFile(folder / SSD) as ssd:
            assert (ssd.name, ssd.version) == (name, "1.0")
            assert (ssd.default_experiment.start_time, ssd.default_experiment.stop_time) == (0.0, 3.0)
            sources = {e.name: e.source for e in ssd.system.elements}
            assert sources == {**COMPONENTS, "plant": PLANT_FMU[name]}, sources
            for source in sources.values():
                assert (folder / source).is_file(), f"{name}: {source} is not in the archive"
            got = {(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in ssd.connections()}
            assert got == CONNECTIONS, got
            warnings = ssd.check_connections(unconnected_inputs=True, connector_not_in_system=True)
            assert warnings == [], warnings
            connectors = {(e.name, c.name): (c.kind, c.type_.unit) for e in ssd.system.elements for c in e.connectors}
            for key, want in {
                ("reference", "r"): ("output", "N"),
                ("controller", "r"): ("input", "N"),
                ("controller", "y"): ("input", "N"),
                ("controller", "u"): ("output", "V"),
                ("plant", "V"): ("input", "V"),
                ("plant", "F"): ("output", "N"),
            }.items():
                assert connectors.get(key) == want, f"{name}: connector {key} is {connectors.get(key)}, want {want}"
            bound = {e.name: [(b.type, b.source, b.ssv) for b in e.parameter_bindings] for e in ssd.system.elements}
            want = {c: [("application/x-ssp-parameter-set", SSVS[c], None)] for c in COMPONENTS}
            assert bound == want, f"{name}: parameter bindings {bound}"
            # The SSP 1.0 schema that pyssp-standard ships (raises on any violation).
            ssd.__check_compliance__()
        units = {u.get("name") for u in _xml(folder / SSD).iterfind(".//ssd:Units/ssc:Unit", NS)}
        assert {"N", "V", "s"} <= units, units


def test_pyssp_standard_reads_and_checks_the_parameter_sets(ssps, tmp_path):
    """Each SSV: pyssp-standard reads it without a warning, it is valid against the SSP 1.0 SSV
    schema, names its set, and declares in its ssv:Units every unit its values use."""
    SSVFile = fs.require("pyssp_standard.ssv").SSV
    for name, ssp in ssps.items():
        folder = unpacked(ssp, tmp_path)
        for component, source in SSVS.items():
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                with SSVFile(folder / source) as ssv:
                    # One name for every set of a system (some engines apply sets by name).
                    assert (ssv.name, ssv.version) == (name, "1.0")
                    real = {p["name"]: p["type_value"].parameter for p in ssv.parameters if p["type_name"] == "Real"}
                    read = {k: (float(v["value"]), v["unit"]) for k, v in real.items()}
                    count = len(ssv.parameters)
                    ssv.__check_compliance__()
            assert [str(w.message) for w in caught] == [], f"{name}: pyssp-standard warned reading {source}"
            assert count == len(read) and read == bindings(folder, component), f"{name}: {source} as pyssp-standard reads it"
            root = _xml(folder / source)
            used = {r.get("unit") for r in root.iterfind("ssv:Parameters/ssv:Parameter/ssv:Real", NS)} - {None}
            declared = {u.get("name") for u in root.iterfind("ssv:Units/ssc:Unit", NS)}
            assert used and used == declared, f"{name}: {source} uses units {used}, declares {declared}"
    fs.report("pyssp-standard", "the 3 parameter sets of both SSPs read, SSP 1.0 SSV XSD valid, no warning")


NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}


def _xml(path):
    etree = fs.require("lxml.etree")
    return etree.parse(str(path)).getroot()


def binding_source(root, component):
    """The `source` of a component's one ParameterBinding, which holds no inline values."""
    (binding,) = root.findall(f".//ssd:Component[@name='{component}']/ssd:ParameterBindings/ssd:ParameterBinding", NS)
    assert len(binding) == 0, f"{component}'s ParameterBinding has content: {[c.tag for c in binding]}"
    assert binding.get("type") == "application/x-ssp-parameter-set", binding.attrib
    return binding.get("source")


def bindings(folder, component):
    """{parameter: (value, unit)} of the parameter set a component's binding references, in the
    unpacked SSP `folder`."""
    out = {}
    for p in _xml(folder / binding_source(_xml(folder / SSD), component)).iterfind("ssv:Parameters/ssv:Parameter", NS):
        (real,) = p.findall("ssv:Real", NS)
        out[p.get("name")] = (float(real.get("value")), real.get("unit"))
    return out


def test_parameter_bindings_reference_the_parameter_sets(ssps, tmp_path):
    """Each component's ParameterBinding references its SSV under resources/ and carries no
    values of its own; the SSD holds no parameter value at all."""
    for name, ssp in ssps.items():
        folder = unpacked(ssp, tmp_path)
        root = _xml(folder / SSD)
        assert {c: binding_source(root, c) for c in COMPONENTS} == SSVS
        assert root.find(".//ssd:ParameterValues", NS) is None and root.find(".//ssv:Parameter", NS) is None
        for source in SSVS.values():
            assert _xml(folder / source).tag == f"{{{NS['ssv']}}}ParameterSet", f"{name}: {source}"


def test_parameter_bindings_carry_the_design(ssps, tmp_path):
    """The bindings equal the design in the controller FMU's design.json and the FMUs' start values."""
    fmpy = fs.require("fmpy")
    folder = unpacked(ssps["ClosedLoop"], tmp_path)
    with zipfile.ZipFile(folder / "resources/QftController.fmu") as z:
        design = json.loads(z.read("resources/design.json"))
    controller = bindings(folder, "controller")
    for array, coeffs in (
        ("K_num", design["controller"]["num"]),
        ("K_den", design["controller"]["den"]),
        ("F_num", design["prefilter"]["num"]),
        ("F_den", design["prefilter"]["den"]),
    ):
        for i, c in enumerate(coeffs, start=1):
            assert controller[f"{array}[{i}]"][0] == c, f"{array}[{i}] = {controller[f'{array}[{i}]']} vs {c}"
    assert controller["u_min"] == (-10.0, "V") and controller["u_max"] == (10.0, "V")
    reference = bindings(folder, "reference")
    assert reference["step_height"] == (STEP, "N") and reference["step_time"] == (0.0, "s")
    plant = bindings(folder, "plant")
    for name, (value, unit) in fs.TABLE1.items():
        assert plant[name] == (value, unit), f"plant.{name} = {plant[name]}"
    for component, source in (("controller", "QftController"), ("plant", "ActuatorLinear"), ("reference", "ForceReference")):
        md = fmpy.read_model_description(str(folder / f"resources/{source}.fmu"))
        starts = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
        bound = {k: v for k, (v, _) in bindings(folder, component).items()}
        assert bound == starts, f"{component}: bindings differ from the FMU start values"


def test_fmpy_validates_and_runs_closed_loop(ssps):
    read_ssd = fs.require("fmpy.ssp.ssd").read_ssd
    for ssp in ssps.values():
        read_ssd(str(ssp), validate=True)  # fmpy's copy of the SSP 1.0 schema
    t, result = fmpy_run(ssps["ClosedLoop"])
    t_rust, f_rust = rust()
    n = len(f_rust) - 1
    assert np.allclose(t[:n], t_rust[1:], atol=1e-9), "fmpy's time grid is not the 1 ms grid"
    assert np.all(result["reference.r"][:n] == STEP)
    dev, k = worst(result["plant.F"][:n], f_rust[1:])
    fs.report("fmpy simulate_ssp ClosedLoop vs qft step (1 ms): max |dF| N", f"{dev:.4f} ({100 * dev / STEP:.3f}%) at t = {t[k]:.3f} s")
    assert dev <= BOUND, f"fmpy's ClosedLoop.ssp differs from qft step by {dev:.3f} N at t = {t[k]:.3f} s (bound {BOUND} N)"


def test_libcosim_runs_closed_loop(ssps):
    out, log = libcosim_run(ssps["ClosedLoop"])
    t_rust, f_rust = rust()
    assert len(out["F"]) == len(f_rust) - 1 and np.allclose(out["t"], t_rust[1:], atol=1e-9)
    assert np.all(out["r"] == STEP)
    dev, k = worst(out["F"], f_rust[1:])
    fs.report("libcosim from_ssp_file ClosedLoop vs qft step (1 ms): max |dF| N", f"{dev:.4f} ({100 * dev / STEP:.3f}%) at t = {out['t'][k]:.3f} s")
    fs.report("libcosim ClosedLoop.ssp 3 s wall time s", f"{out['wall_s']:.3f}")
    assert dev <= BOUND, f"libcosim's ClosedLoop.ssp differs from qft step by {dev:.3f} N (bound {BOUND} N)"
    assert "error" not in log.lower(), log[-4000:]


def rezipped(ssp, target, edits):
    """A copy of `ssp` with `edits` ({entry: function of its text returning the new text}) applied."""
    with zipfile.ZipFile(ssp) as z, zipfile.ZipFile(target, "w") as out:
        for info in z.infolist():
            data = z.read(info)
            if info.filename in edits:
                data = edits[info.filename](data.decode()).encode()
            out.writestr(info, data)
    return target


def with_binding(ssp, target, component, parameter, value):
    """A copy of `ssp` whose parameter set of `component` (the SSV its binding references, the SSD
    untouched) binds `parameter` to value."""
    etree = fs.require("lxml.etree")
    with zipfile.ZipFile(ssp) as z:
        source = binding_source(etree.fromstring(z.read(SSD)), component)

    def edit(text):
        root = etree.fromstring(text.encode())
        (real,) = root.findall(f"ssv:Parameters/ssv:Parameter[@name='{parameter}']/ssv:Real", NS)
        real.set("value", repr(float(value)))
        return etree.tostring(root, xml_declaration=True, encoding="UTF-8").decode()

    return rezipped(ssp, target, {source: edit})


def test_libcosim_applies_the_parameter_bindings(ssps, tmp_path):
    """Halving the reference step in the reference's SSV alone halves libcosim's whole force trace
    (the loop is linear, and the SSD and the FMU start values still say 1000 N): to 1e-6 of
    libcosim's own run of the system as shipped."""
    half = with_binding(ssps["ClosedLoop"], tmp_path / "Half.ssp", "reference", "step_height", STEP / 2)
    out, _ = libcosim_run(half)
    full, _ = libcosim_run(ssps["ClosedLoop"])
    _, f_rust = rust()
    assert np.all(out["r"] == STEP / 2), f"libcosim did not apply step_height: r = {out['r'][:3]}"
    ratio = out["F"][-1] / full["F"][-1]
    fs.report("libcosim, step_height 500 N in the SSV: F(3 s) / F(3 s) as shipped", f"{ratio:.9f}")
    assert abs(ratio - 0.5) <= 1e-6, f"F(3 s) with a 500 N step is {ratio} of the 1000 N run's"
    assert np.allclose(out["F"], 0.5 * full["F"], rtol=1e-6, atol=1e-9), "the trace does not scale with the step"
    dev, k = worst(out["F"], 0.5 * f_rust[1:])
    fs.report("libcosim, step_height bound to 500 N: F(3 s) N, max |dF| vs 0.5 qft step", f"{out['F'][-1]:.3f}, {dev:.4f}")
    assert dev <= 0.005 * STEP / 2, f"with a 500 N step libcosim differs from half the Rust trace by {dev:.3f} N"
    # A controller binding too: u_max = 0.05 V caps the voltage (the loop runs up to 0.18 V).
    capped = with_binding(ssps["ClosedLoop"], tmp_path / "Capped.ssp", "controller", "u_max", 0.05)
    out, _ = libcosim_run(capped)
    assert np.max(out["u"]) <= 0.05 + 1e-12, f"u_max binding ignored: max u = {np.max(out['u'])}"
    assert np.max(np.abs(out["F"] - f_rust[1:])) > 10.0, "capping u changed nothing"


def test_nonlinear_ssp_runs_and_settles(ssps):
    t_rust, f_rust = rust(nonlinear=True)
    t, result = fmpy_run(ssps["ClosedLoopNonlinear"])
    n = len(f_rust) - 1
    f_fmpy = result["plant.F"][:n]
    out, _ = libcosim_run(ssps["ClosedLoopNonlinear"])
    for master, f in (("fmpy", f_fmpy), ("libcosim", out["F"])):
        dev, k = worst(f, f_rust[1:])
        fs.report(
            f"{master} ClosedLoopNonlinear.ssp: F(3 s) N, max |dF| vs qft step --nonlinear",
            f"{f[-1]:.3f}, {dev:.4f} ({100 * dev / STEP:.3f}%) at t = {t_rust[k + 1]:.3f} s",
        )
        assert abs(f[-1] - STEP) <= 0.01 * STEP, f"{master}: nonlinear loop at {f[-1]:.2f} N after 3 s"
        assert np.all(np.abs(f[t_rust[1:] >= 2.0] - STEP) <= 0.01 * STEP), f"{master}: not within 1% from 2 s on"
        assert dev <= 0.01 * STEP, f"{master}: nonlinear SSP differs from qft step --nonlinear by {dev:.3f} N"


def test_a_failed_export_leaves_nothing_half_written(tmp_path):
    """ClosedLoop.ssp's place is taken by a folder: the export fails naming it, and leaves no
    staging folder, no temporary file and no ClosedLoopNonlinear.ssp behind."""
    out = tmp_path / "out"
    (out / "ClosedLoop.ssp").mkdir(parents=True)
    (out / "ClosedLoop.ssp" / "keep").write_text("x")
    p = fs.run_qft("export", "ssp", "--out", out)
    assert p.returncode == 2, p.stderr
    assert str(out / "ClosedLoop.ssp") in p.stderr, p.stderr
    assert sorted(x.name for x in out.iterdir()) == ["ClosedLoop.ssp"], sorted(out.iterdir())
    assert (out / "ClosedLoop.ssp" / "keep").read_text() == "x"


def test_the_nonlinear_reference_is_the_fmu_loop(tmp_path_factory):
    """`qft step --nonlinear` is, sample by sample, the controller and nonlinear plant FMUs in
    fmpy with no delay (fmu_loop.py's master): the same Rust models at the same 1 ms step."""
    from fmu_loop import closed_loop

    fmus = fs.exported(tmp_path_factory)
    _, f_fmu, _, _ = closed_loop(fmus["QftController"], fmus["ActuatorNonlinear"], amplitude=STEP)
    _, f_rust = rust(nonlinear=True)
    dev, k = worst(f_fmu, f_rust)
    fs.report("qft step --nonlinear vs FMU loop (fmpy, no delay): max |dF| N", f"{dev:.3e}")
    assert dev <= 1e-6 * STEP, f"qft step --nonlinear differs from the FMU loop by {dev} N at sample {k}"


def test_export_of_a_design_and_plant_file_matches_rust(tmp_path, tmp_path_factory):
    """--design FILE --plant FILE: the bindings carry that design and plant, and libcosim's run
    of the system follows `qft step` with the same files."""
    from ssp_inputs import custom_inputs

    c = custom_inputs(tmp_path_factory)
    p = fs.run_qft("export", "ssp", "--out", tmp_path, "--design", c["design"], "--plant", c["plant"])
    assert p.returncode == 0, p.stderr
    folder = unpacked(tmp_path / "ClosedLoop.ssp", tmp_path / "unpacked")
    assert bindings(folder, "plant")["ke"] == (6e4, "N/m")
    num = c["design_data"]["controller"]["num"]
    assert [bindings(folder, "controller")[f"K_num[{i}]"][0] for i in range(1, len(num) + 1)] == num
    out, _ = libcosim_run(tmp_path / "ClosedLoop.ssp")
    step = fs.run_qft("step", "--json", "--design", c["design"], "--plant", c["plant"])
    assert step.returncode == 0, step.stderr
    f_rust = np.array(json.loads(step.stdout)["F"])
    dev, k = worst(out["F"], f_rust[1:])
    fs.report("libcosim ClosedLoop.ssp, custom design and plant, vs qft step: max |dF| N", f"{dev:.4f}")
    assert np.max(np.abs(f_rust - rust()[1])) > 10.0, "the custom design should change the response"
    assert dev <= BOUND


# The step-size annotations, as the masters read them (names matched literally, prefixes included):
# OMSimulator 3.0.0 (src/OMSimulatorLib/Model.cpp getSystemType, SystemWC.cpp
# importFromSSD_SimulationInformation) reads the first ssc:Annotation of the ssd:System's
# ssd:Annotations; libcosim (src/cosim/ssp/ssp_parser.cpp) the default experiment's.
OMS_MASTER = "ssd:System/ssd:Annotations/ssc:Annotation/oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster"
OSP_ALGORITHM = "ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm"
ANNOTATION_NS = {
    **NS,
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}


def test_the_masters_step_size_annotations_say_one_millisecond(ssps, tmp_path):
    for name, ssp in ssps.items():
        root = _xml(unpacked(ssp, tmp_path) / SSD)
        (system_annotation,) = root.findall("ssd:System/ssd:Annotations/ssc:Annotation", NS)
        assert system_annotation.get("type") == "org.openmodelica"
        (master,) = root.findall(OMS_MASTER, ANNOTATION_NS)
        assert dict(master.attrib) == {
            "description": "oms-ma", "stepSize": "0.001", "absoluteTolerance": "0.0001", "relativeTolerance": "0.0001",
        }, f"{name}: {master.attrib}"
        assert root.find("ssd:System", NS).prefix == "ssd" and master.prefix == "oms"
        (experiment_annotation,) = root.findall("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation", NS)
        assert experiment_annotation.get("type") == "com.opensimulationplatform"
        (algorithm,) = root.findall(OSP_ALGORITHM, ANNOTATION_NS)
        assert dict(algorithm.attrib) == {"baseStepSize": "0.001"} and algorithm.prefix == "osp", algorithm.attrib
        # libcosim takes every child of osp:Algorithm, attributes too, for an algorithm.
        assert dict(algorithm.getparent().attrib) == {} and len(algorithm.getparent()) == 1
        experiment = root.find("ssd:DefaultExperiment", NS)
        assert (float(experiment.get("startTime")), float(experiment.get("stopTime"))) == (0.0, T_END)


def test_libcosim_runs_at_the_step_size_of_the_ssd(ssps, tmp_path):
    """Given no step size, libcosim runs ClosedLoop.ssp at the 1 ms of the SSD's annotation and
    gives the same trace as when told 1 ms; with the annotation changed to 2 ms, at 2 ms."""
    told, _ = libcosim_run(ssps["ClosedLoop"], t_end=0.5)
    own, log = libcosim_run(ssps["ClosedLoop"], ssp_step=True, t_end=0.5)
    assert np.allclose(own["t"], np.arange(1, 501) * DT, rtol=0, atol=1e-12), own["t"][:3]
    assert np.array_equal(own["F"], told["F"]), "the SSD's step gives another trace than dt = 1 ms"
    assert "error" not in log.lower(), log[-4000:]
    fs.report("libcosim ClosedLoop.ssp without a step size: first step s", f"{own['t'][0]:.4f} (annotation 0.001)")
    edit = {SSD: lambda text: text.replace('baseStepSize="0.001"', 'baseStepSize="0.002"')}
    out, _ = libcosim_run(rezipped(ssps["ClosedLoop"], tmp_path / "Two.ssp", edit), ssp_step=True, t_end=0.5)
    assert np.allclose(out["t"], np.arange(1, 501) * 2 * DT, rtol=0, atol=1e-12), out["t"][:3]
