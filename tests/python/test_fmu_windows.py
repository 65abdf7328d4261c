"""The FMUs' win64 binaries as a Windows tool runs them, under wine: one small C host
(tests/c/fmi2_plan_host.c) built twice, with gcc for the linux64 .so and with mingw-w64 for the
win64 .dll, runs the same plan through both, and the two transcripts (every output as a C99 hex
float, every status) must be identical: the Windows binaries give the Linux results bit for bit.

- each FMU alone: instantiated with the resource URI a Windows tool sends (`file:///Z:/...`,
  wine's drive Z: is /), its parameters and inputs set, 200 steps of 1 ms, every output recorded;
- the resource URI in the other forms Windows tools send (`file:/Z:/...`, `file://localhost/Z:/...`,
  `file:///Z|/...`, a folder with a space and a non-ASCII letter %-escaped);
- ClosedLoop.ssp's three FMUs (from the SSP, with its parameter sets and connections) for 3 s;
- misuse: a wrong GUID (no instance), a step before initialisation, NaN and infinite inputs,
  a negative step, a step after fmi2Terminate: fmi2Error (3) on both, and a valid input and step
  fmi2OK after them.

Wine 8.0 lacks bcryptprimitives.dll (ProcessPrng, on Windows 10 and later, imported by Rust's
standard library); the test-only shim tests/c/process_prng_shim.c beside the host provides it.
"""

import os
import shutil
import subprocess
import urllib.parse
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

import fmu_support as fs

C = fs.REPO / "tests" / "c"
STEPS = 200
DT = 1e-3


def _need(tool, package):
    path = shutil.which(tool)
    if path is None:
        pytest.fail(f"{tool} is missing: install the Debian package {package} (scripts/test does)", pytrace=False)
    return path


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    """(run on linux64, run on win64): each takes a plan (lines) and returns the transcript."""
    folder = tmp_path_factory.mktemp("hosts")
    gcc, mingw = _need("gcc", "gcc"), _need("x86_64-w64-mingw32-gcc", "gcc-mingw-w64-x86-64")
    wine = _need("wine", "wine")
    source = C / "fmi2_plan_host.c"
    subprocess.run([gcc, "-O1", "-Wall", "-Werror", "-o", folder / "host", source, "-ldl"], check=True)
    subprocess.run([mingw, "-O1", "-Wall", "-Werror", "-o", folder / "host.exe", source], check=True)
    subprocess.run([mingw, "-shared", "-o", folder / "bcryptprimitives.dll", C / "process_prng_shim.c", "-lbcrypt"],
                   check=True)
    env = {**os.environ, "WINEPREFIX": str(folder / "wineprefix"), "WINEDEBUG": "-all",
           "WINEDLLOVERRIDES": "mscoree,mshtml="}  # no Mono or Gecko installer at the first start

    def run(command, plan):
        p = subprocess.run(command, input="\n".join(plan) + "\n", capture_output=True, text=True, env=env, timeout=300)
        assert p.returncode == 0, f"{command[0]} exited {p.returncode}:\n{p.stderr[-3000:]}"
        return p.stdout.splitlines()

    return (lambda plan: run([str(folder / "host")], plan)), (lambda plan: run([wine, str(folder / "host.exe")], plan))


def windows_path(path):
    """`path` as wine names it: drive Z: is the Linux root."""
    return "Z:" + str(path).replace("/", "\\")


def resource_uri(path, platform):
    """The resource URI a tool on `platform` sends for the folder `path`: `file:///Z:/...` on
    Windows (wine's Z: drive), `file:///...` on Linux, with %-escapes."""
    return ("file:///Z:" if platform == "win64" else "file://") + urllib.parse.quote(str(path))


class Unpacked:
    """An FMU unpacked into a folder: its GUID, variables and both binaries."""

    def __init__(self, fmu, folder):
        folder.mkdir(parents=True)
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folder)
        self.folder = folder
        root = ET.parse(folder / "modelDescription.xml").getroot()
        self.guid = root.get("guid")
        self.identifier = root.find("CoSimulation").get("modelIdentifier")
        self.variables = {v.get("name"): v for v in root.iter("ScalarVariable")}
        self.vr = {n: int(v.get("valueReference")) for n, v in self.variables.items()}

    def named(self, causality):
        return [n for n, v in self.variables.items() if v.get("causality") == causality]

    def library(self, platform):
        ext = {"linux64": "so", "win64": "dll"}[platform]
        path = self.folder / "binaries" / platform / f"{self.identifier}.{ext}"
        assert path.is_file(), f"{path.name} is not in {self.identifier}.fmu: built without scripts/fmu-binaries?"
        return str(path) if platform == "linux64" else windows_path(path)

    def load(self, name, platform, uri=None, guid=None):
        return f"load {name} {self.library(platform)} {guid or self.guid} {uri or resource_uri(self.folder / 'resources', platform)}"


@pytest.fixture(scope="module")
def unpacked(tmp_path_factory):
    fmus = fs.exported(tmp_path_factory)
    base = tmp_path_factory.mktemp("unpacked")
    return {n: Unpacked(fmus[n], base / n) for n in fs.ALL_FMU_NAMES}


def run_alone(fmu, platform):
    """Parameters at their starts, every input 0.37 (a value the models respond to), STEPS steps."""
    plan = [fmu.load("M", platform)]
    plan += [f"set M {fmu.vr[n]} {fmu.variables[n].find('Real').get('start')}" for n in fmu.named("parameter")
             if fmu.variables[n].find("Real") is not None and fmu.variables[n].find("Real").get("start")]
    plan.append("init M 0")
    plan += [f"set M {fmu.vr[n]} 0.37" for n in fmu.named("input")]
    plan += [f"record M {fmu.vr[n]}" for n in fmu.named("output")]
    plan += [f"run {DT} {STEPS}", "terminate M", "free M"]
    return plan


def on_both(hosts, plan):
    """The transcripts of `plan(platform)` run on linux64 and on win64 (under wine)."""
    linux, windows = hosts
    return linux(plan("linux64")), windows(plan("win64"))


@pytest.mark.parametrize("name", fs.ALL_FMU_NAMES)
def test_each_fmu_gives_the_linux_results_bit_for_bit_under_wine(hosts, unpacked, name):
    on_linux, on_windows = on_both(hosts, lambda platform: run_alone(unpacked[name], platform))
    assert on_linux[0] == "load M ok", on_linux[:3]
    rows = [line.split() for line in on_linux if line.startswith(("0x", "-0x"))]
    assert len(rows) == STEPS, on_linux[:5]
    assert any(float.fromhex(v) != 0.0 for v in rows[-1]), f"{name}: every output is 0 after {STEPS} steps"
    assert on_windows == on_linux
    fs.report(f"{name} under wine: outputs x steps identical to linux64", f"{len(rows[0])} x {STEPS}")


@pytest.mark.parametrize("form", ["file:/Z:{}", "file://localhost/Z:{}", "file:///Z:{}", "file:///z:{}", "file:///Z|{}"])
def test_windows_forms_of_the_resource_uri(hosts, unpacked, form):
    _, windows = hosts
    fmu = unpacked["ActuatorLinear"]
    # The resources in a folder with a space and a non-ASCII letter, %-escaped as tools write them.
    folder = fmu.folder.parent / "Müller a b" / "resources"
    if not folder.exists():
        shutil.copytree(fmu.folder / "resources", folder)
    given = form.format(urllib.parse.quote(str(folder)))
    out = windows([fmu.load("M", "win64", uri=given), "init M 0", "free M"])
    assert out == ["load M ok", "init M 0 0 0", "free M"], (given, out)


def closed_loop_plan(ssp_folder, platform):
    """ClosedLoop.ssp's components, parameter sets and connections as a plan; records plant.F and controller.u."""
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    root = ET.parse(ssp_folder / "SystemStructure.ssd").getroot()
    fmus, plan = {}, []
    for c in root.iter(f"{{{ns['ssd']}}}Component"):
        name = c.get("name")
        fmus[name] = Unpacked(ssp_folder / c.get("source"), ssp_folder / f"unpacked-{platform}" / name)
        plan.append(fmus[name].load(name, platform))
        for binding in c.iter(f"{{{ns['ssd']}}}ParameterBinding"):
            for p in ET.parse(ssp_folder / binding.get("source")).getroot().iter(f"{{{ns['ssv']}}}Parameter"):
                plan.append(f"set {name} {fmus[name].vr[p.get('name')]} {p.find('ssv:Real', ns).get('value')}")
    plan += [f"init {name} 0" for name in fmus]
    for k in root.iter(f"{{{ns['ssd']}}}Connection"):
        a, b = k.get("startElement"), k.get("endElement")
        plan.append(f"connect {a} {fmus[a].vr[k.get('startConnector')]} {b} {fmus[b].vr[k.get('endConnector')]}")
    plan += [f"record plant {fmus['plant'].vr['F']}", f"record controller {fmus['controller'].vr['u']}"]
    plan.append(f"run {DT} 3000")
    return plan


def test_closed_loop_ssp_under_wine_equals_the_linux_loop(hosts, tmp_path_factory):
    folder = tmp_path_factory.mktemp("ssp")
    with zipfile.ZipFile(fs.export_once(tmp_path_factory, "ssp") / "ClosedLoop.ssp") as z:
        z.extractall(folder)
    on_linux, on_windows = on_both(hosts, lambda platform: closed_loop_plan(folder, platform))
    rows = [line.split() for line in on_linux if line.startswith(("0x", "-0x"))]
    assert len(rows) == 3000, on_linux[:6]
    force = [float.fromhex(r[0]) for r in rows]
    # The loop tracks the reference: the force reaches hundreds of newtons within 3 s.
    assert max(abs(f) for f in force) > 100.0, max(force)
    assert on_windows == on_linux
    fs.report("ClosedLoop.ssp under wine: 3000 steps of plant.F and controller.u identical to linux64", True)


def misuse_plan(fmu, platform):
    first_input = fmu.vr[fmu.named("input")[0]] if fmu.named("input") else None
    output = fmu.vr[fmu.named("output")[0]]
    plan = [fmu.load("Bad", platform, guid="{00000000-0000-0000-0000-000000000000}"),
            fmu.load("M", platform), "step M 0 0.001", f"get M {output}", "init M 0"]
    if first_input is not None:
        plan += [f"set M {first_input} nan", f"set M {first_input} inf", f"set M {first_input} 0.5"]
    plan += ["step M 0 -1", "step M 0 0.001", f"get M {output}", "terminate M", "step M 0.001 0.001", "free M"]
    return plan


@pytest.mark.parametrize("name", fs.ALL_FMU_NAMES)
def test_misuse_under_wine_is_classified_as_on_linux(hosts, unpacked, name):
    on_linux, on_windows = on_both(hosts, lambda platform: misuse_plan(unpacked[name], platform))
    assert on_windows == on_linux
    said = dict(zip(misuse_plan(unpacked[name], "linux64"), on_linux))
    assert on_linux[0] == "load Bad null"
    assert on_linux[2] == "step M 3", "a step before initialisation is fmi2Error"
    assert said["step M 0 -1"] == "step M 3", "a negative step is fmi2Error"
    # Each error leaves the instance usable: a valid input and a valid step are fmi2OK after it.
    assert said["step M 0 0.001"] == "step M 0"
    assert on_linux[-2] == "step M 3", "a step after fmi2Terminate is fmi2Error"
    for plan_line, answer in said.items():
        if plan_line.endswith((" nan", " inf")):
            assert answer.endswith(" 3"), f"{plan_line}: {answer}"
        if plan_line.endswith(" 0.5"):
            assert answer.endswith(" 0"), f"{plan_line}: {answer}"
