"""`qft campaign` throughput: closed-loop step responses (3 s, 1 ms communication step) through the
FMUs per second, with the linear and with the nonlinear plant, on every core. Target: 10,000 linear
runs (8976 Latin hypercube samples and the 1024 vertices) in under 60 s on this machine.

    python bench/campaign.py
"""

import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
QFT = ROOT / "target" / "release" / "qft"

# (plant, Latin hypercube samples): each campaign also runs the 1024 vertices.
CASES = [("linear", 8976), ("nonlinear", 976)]


def campaign(out, samples, nonlinear):
    args = [str(QFT), "campaign", "--samples", str(samples), "--out", str(out)]
    if nonlinear:
        args.append("--nonlinear")
    start = time.perf_counter()
    result = subprocess.run(args, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if result.returncode != 0:
        sys.exit(f"qft campaign failed: {result.stderr}")
    runs, seconds = re.search(r"(\d+) closed-loop runs in ([\d.]+) s", result.stdout).groups()
    return int(runs), float(seconds), wall


def main():
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "exporter"], cwd=ROOT, check=True)
    rows = []
    with tempfile.TemporaryDirectory(prefix="qft-bench-campaign-") as out:
        campaign(out, 1, False)  # builds the FMU binaries if needed
        for plant, samples in CASES:
            rows.append((plant, *campaign(out, samples, plant == "nonlinear")))
    print("| plant     |   runs | simulation (s) | runs/s | wall with export (s) |")
    print("|-----------|--------|----------------|--------|----------------------|")
    for plant, runs, seconds, wall in rows:
        print(f"| {plant:<9} | {runs:6} | {seconds:14.2f} | {runs / seconds:6.0f} | {wall:20.2f} |")
    linear = next(r for r in rows if r[0] == "linear")
    print(f"target: 10,000 linear runs under 60 s: {'met' if linear[1] == 10000 and linear[3] < 60 else 'NOT MET'}")


if __name__ == "__main__":
    main()
