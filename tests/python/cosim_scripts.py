"""What the co-simulation scripts that the tests run share: the closed loop's command line
(fmu_loop.py, fmu_cosim_libcosim.py) and the result line of the libcosim scripts
(fmu_cosim_libcosim.py, ssp_libcosim.py), which run in a subprocess because libcosim ends the
process on an FMU it cannot load, and which print their JSON result on a line of its own that
starts with MARKER, since libcosim writes its own log lines on stdout too.
"""

import argparse
import json
import math
import sys

MARKER = "LIBCOSIM_RESULT "  # starts the line with the JSON result


def closed_loop_parser(description):
    """The closed loop's arguments: the controller and plant FMUs, the reference step, the time."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("controller")
    ap.add_argument("plant")
    ap.add_argument("--amplitude", type=float, default=1000.0)
    ap.add_argument("--t-end", type=float, default=3.0)
    ap.add_argument("--dt", type=float, default=1e-3)
    return ap


def fail(script, message):
    """Ends the script with `message` on stderr and exit status 1."""
    print(f"{script}: {message}", file=sys.stderr)
    sys.exit(1)


def emit(script, out, finite):
    """Prints `out` as the result line, after checking that the traces `finite` are finite."""
    bad = [key for key in finite if not all(math.isfinite(x) for x in out[key])]
    if bad:
        fail(script, f"non-finite values in {bad}")
    print(MARKER + json.dumps(out), flush=True)


def results(stdout):
    """The JSON results of a script's standard output, in order."""
    return [json.loads(line[len(MARKER):]) for line in stdout.splitlines() if line.startswith(MARKER)]
