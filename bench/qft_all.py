"""`qft all` for the default plant, from nothing to every file: the time of each stage and the
total, after a first run that builds the FMU binaries. Target: under 20 s on this machine.

    python bench/qft_all.py
"""

import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
QFT = ROOT / "target" / "release" / "qft"


def run(out):
    start = time.perf_counter()
    result = subprocess.run([str(QFT), "all", "--out", str(out)], capture_output=True, text=True)
    wall = time.perf_counter() - start
    if result.returncode != 0:
        sys.exit(f"qft all failed: {result.stderr}")
    stages = re.findall(r"\[\d/\d\] (.+?)\s+([\d.]+) s", result.stderr)
    return wall, [(name.strip(), float(t)) for name, t in stages]


def main():
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "exporter"], cwd=ROOT, check=True)
    with tempfile.TemporaryDirectory(prefix="qft-bench-all-") as out:
        run(out)  # builds the cdylibs if needed
        wall, stages = run(out)
    print("| qft all stage                       | seconds |")
    print("|-------------------------------------|---------|")
    for name, t in stages:
        print(f"| {name:<35} | {t:7.2f} |")
    print(f"| total (wall, from nothing)          | {wall:7.2f} |")
    print(f"target: under 20 s: {'met' if wall < 20 else 'NOT MET'}")


if __name__ == "__main__":
    main()
