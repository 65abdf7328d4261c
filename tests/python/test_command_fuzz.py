"""Extreme numbers in every numeric field of a design file, run through the whole commands that
read it: `qft design --specs`, `qft analyze --design` and `qft export report --design` (issue 23).
A value the reader lets through can still panic three layers down (the templates, the prefilter
fit's grid, the report's plots), so the reader alone is not enough: each command must end in a
classified outcome, exit status 0, 1 (no design) or 2 (one line naming the field), never a panic
(101), a crash or a hang.

The file is the paper's design with one weighted spec of each kind, so every kind of numeric
field is there: coefficients of K, F, the tracking bounds and the weights, the design
frequencies, M, and the weighted specs' ranges. Each field gets an extreme value per command
(seeded), from `design_fuzz.EXTREMES`: zeros of both signs, subnormals, the edges of the reader's ranges
and past them, the largest double, frequencies out of range.
"""

import json
import random
import subprocess

import pytest

import fmu_support as fs
from design_fuzz import EXTREMES, numeric_paths, weighted_design, with_value
import hydraulic_qft as h


# Each command with the flags that keep an accepted file's work small (a coarse grid, a small
# budget): the point is where a value ends up, not the design's quality.
COMMANDS = {
    "design": ["design", "--grid", "2", "--budget", "2000", "--structure", "pdd2", "--specs"],
    "analyze": ["analyze", "--points", "2", "--dense", "200", "--design"],
    "report": ["export", "report", "--design"],
}


def owner(path):
    """The JSON path an error about `path` must name at least: its transfer function or spec."""
    keys = [k for k in path if isinstance(k, str)]
    return f"specs.{keys[1]}" if keys[0] == "specs" else keys[0]


def run(command, file, out):
    args = [str(fs.qft_path()), *COMMANDS[command], str(file)]
    if command == "report":
        args += ["--out", str(out)]
    elif command == "design":
        args += ["--out", str(out / "design.json")]
    try:
        return subprocess.run(args, capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{' '.join(args)} ran past 120 s")


def test_the_design_file_of_issue_23_is_refused_naming_the_frequencies(tmp_path):
    d = h.Design.paper().data
    d["specs"]["frequencies"] = [1e-300, 1e300]
    file = tmp_path / "bad.json"
    file.write_text(json.dumps(d))
    for command in COMMANDS:
        p = run(command, file, tmp_path / command)
        assert p.returncode == 2, (command, p.returncode, p.stderr)
        assert "`specs.frequencies[0]` is 1e-300" in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert subprocess.run([str(fs.qft_path()), "all", "--design", str(file), "--out", str(tmp_path / "all")],
                          capture_output=True, text=True, timeout=120).returncode == 2


def test_extreme_numbers_in_every_field_end_in_a_classified_outcome(tmp_path):
    rng = random.Random(23)
    base = weighted_design()
    outcomes = {command: set() for command in COMMANDS}
    for n, path in enumerate(numeric_paths(base)):
        for command in COMMANDS:
            value = rng.choice(EXTREMES)
            file = tmp_path / f"case{n}-{command}.json"
            file.write_text(json.dumps(with_value(base, path, value)))
            p = run(command, file, tmp_path / f"out{n}-{command}")
            case = (command, path, value, p.returncode, p.stderr[-2000:])
            assert p.returncode in (0, 1, 2), case
            if p.returncode == 2:
                lines = p.stderr.strip().splitlines()
                assert len(lines) == 1 and lines[0].startswith("qft: error:"), case
                assert owner(path) in lines[0].split(": design file")[-1], case
            outcomes[command].add(p.returncode)
    # Both refusals and runs were exercised by every command.
    for command, seen in outcomes.items():
        assert 2 in seen and (0 in seen or 1 in seen), (command, seen)
