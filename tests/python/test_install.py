"""`qft` as a user installs it: `cargo install --path exporter --root ROOT`, then `ROOT/bin/qft all`
run from another folder with no cargo on the PATH. The FMUs it writes carry the binaries embedded
at build time; fmpy validates them, and the closed loop `ClosedLoop.ssp` gives, under fmpy's
`simulate_ssp`, the force and valve voltage that the FMUs built by cargo at run time gave before
(data/closed_loop_before_dist.json, written at commit 022f447), within 1e-9.

The install reuses the workspace's build (`--target-dir target`), so it costs seconds after the
suite's build; QFT_FMU_BINARIES, when set (scripts/test), is the binaries it embeds.
"""

import json
import os
import subprocess
from pathlib import Path

import numpy as np

import fmu_support as fs

REFERENCE = Path(__file__).parent / "data" / "closed_loop_before_dist.json"


def install(root):
    """`cargo install` of the exporter into `root`; the path of its `qft`."""
    subprocess.run(
        ["cargo", "install", "--quiet", "--locked", "--path", str(fs.REPO / "exporter"), "--root", str(root),
         "--target-dir", str(fs.REPO / "target")],
        check=True,
        timeout=1800,
    )
    return root / "bin" / "qft"


def test_installed_qft_exports_working_fmus_from_anywhere_without_cargo(tmp_path):
    qft = install(tmp_path / "root")
    reference = json.loads(REFERENCE.read_text())
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "design.json").write_text(json.dumps(reference["design"]))
    # A PATH with no program at all: no cargo, no rustc (Debian's cargo-web, which the win64
    # build installs, puts one in /usr/bin), nothing qft could call.
    empty = tmp_path / "no-programs"
    empty.mkdir()
    env = {**os.environ, "PATH": str(empty)}
    p = subprocess.run([str(qft), "all", "--design", "design.json", "--out", "out"], cwd=elsewhere, env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    out = elsewhere / "out"
    validation = fs.require("fmpy.validation")
    for fmu in sorted(out.glob("*.fmu")):
        assert validation.validate_fmu(str(fmu)) == [], fmu.name
    simulate_ssp = fs.require("fmpy.ssp.simulation").simulate_ssp
    r = simulate_ssp(str(out / "ClosedLoop.ssp"), stop_time=reference["stop_time"], step_size=reference["step_size"])
    for key in ("plant.F", "controller.u"):
        want = np.asarray(reference[key])
        diff = float(np.max(np.abs(r[key] - want)))
        fs.report(f"installed qft, ClosedLoop.ssp {key}: max difference from before", diff)
        assert diff <= 1e-9, f"{key} differs by {diff}"
