"""Wall time of the 3 s closed loop (QftController + ActuatorLinear, 1 ms steps, 3000
communication steps) in fmpy, and how much of it is spent inside our FMU code.

The share comes from a profile, not a guess: the loop runs under valgrind's callgrind twice,
for 3000 steps and for none; the difference is the loop's instruction count, and the inclusive
counts of our FMI entry points (`models::fmi2::abi::*`, both binaries) are what our code took.

    python bench/fmpy_loop.py [DIR with the exported FMUs]   (default: exports into a temp dir)
"""

import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))

from fmu_loop import closed_loop  # noqa: E402

STEPS = 3000


def export(out):
    qft = ROOT / "target" / "release" / "qft"
    subprocess.run([str(qft), "export", "fmu", "--out", str(out)], check=True, stdout=subprocess.DEVNULL)
    return Path(out)


def profile(out, t_end):
    """(total instructions, instructions inside our FMI entry points) of one loop run."""
    script = (
        f"import sys; sys.path.insert(0, {str(ROOT / 'tests' / 'python')!r}); from fmu_loop import closed_loop; "
        f"closed_loop({str(out / 'QftController.fmu')!r}, {str(out / 'ActuatorLinear.fmu')!r}, t_end={t_end})"
    )
    data = Path(tempfile.mkdtemp(prefix="qft-cg-")) / "cg.out"
    subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={data}", sys.executable, "-c", script],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    text = subprocess.run(
        ["callgrind_annotate", "--inclusive=yes", "--threshold=100", str(data)], check=True, capture_output=True, text=True
    ).stdout
    shutil.rmtree(data.parent, ignore_errors=True)
    total = int(re.search(r"^\s*([\d,]+) .*PROGRAM TOTALS", text, re.M).group(1).replace(",", ""))
    ours = sum(
        int(m.group(1).replace(",", ""))
        for m in re.finditer(r"^\s*([\d,]+) \([^)]*\)\s+\?\?\?:models::fmi2::abi::\w+ \[", text, re.M)
    )
    return total, ours


def main():
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else export(tempfile.mkdtemp(prefix="qft-bench-"))
    wall = min(closed_loop(str(out / "QftController.fmu"), str(out / "ActuatorLinear.fmu"))[3] for _ in range(5))
    print("| fmpy closed loop, 3 s at 1 ms (3000 steps)     | value |")
    print("|------------------------------------------------|-------|")
    print(f"| wall time, best of 5                           | {wall * 1e3:.1f} ms |")
    print(f"| per communication step                         | {wall / STEPS * 1e6:.1f} us |")
    result = {"wall_s": wall}
    if shutil.which("valgrind") and shutil.which("callgrind_annotate"):
        (full, ours_full), (empty, ours_empty) = profile(out, 3.0), profile(out, 0.0)
        loop, ours = full - empty, ours_full - ours_empty
        print(f"| instructions of the loop (callgrind)           | {loop / STEPS:,.0f} per step |")
        print(f"| of which inside our FMU code                   | {ours / STEPS:,.0f} per step |")
        print(f"| share of the loop spent in our code            | {100 * ours / loop:.1f} % |")
        result.update(loop_instructions=loop, ours_instructions=ours, share=ours / loop)
    else:
        print("| profile                                        | not run: valgrind missing |")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
