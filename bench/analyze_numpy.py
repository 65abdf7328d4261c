#!/usr/bin/env python3
"""Times the numpy reference analysis (tests/python/numpy_analysis.py) on the full grid.

3^10 = 59049 plants, 2000 dense frequencies; one warm-up run, then the best of 3. Prints one
line of JSON on stdout:
    {"numpy_seconds": ..., "plants": 59049, "dense": 2000, "numpy_version": ..., ...}
BLAS thread-pool information (threadpoolctl, if installed) and the OPENBLAS_* environment go to
stderr. The analysis is elementwise numpy plus small batched eigenvalue problems, so BLAS
threading hardly matters; OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE are left as the machine sets them.

Usage: python bench/analyze_numpy.py [--runs 3] [--dense 2000] [--chunk 256]
"""

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))

import numpy as np  # noqa: E402

import numpy_analysis as na  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--dense", type=int, default=2000)
    ap.add_argument("--chunk", type=int, default=256)
    a = ap.parse_args()

    env = {k: v for k, v in os.environ.items() if k.startswith(("OPENBLAS", "OMP_", "MKL_"))}
    print(f"environment: {env}", file=sys.stderr)
    try:
        from threadpoolctl import threadpool_info

        for pool in threadpool_info():
            print(f"threadpool: {pool}", file=sys.stderr)
    except ImportError:
        print("threadpoolctl not installed", file=sys.stderr)

    na.analyze(dense=a.dense, chunk=a.chunk)  # warm-up
    times = []
    for _ in range(a.runs):
        t0 = time.perf_counter()
        r = na.analyze(dense=a.dense, chunk=a.chunk)
        times.append(time.perf_counter() - t0)
    print(f"runs: {[round(t, 3) for t in times]}", file=sys.stderr)
    print(
        json.dumps(
            {
                "numpy_seconds": round(min(times), 4),
                "plants": r["plants"],
                "dense": a.dense,
                "numpy_version": np.__version__,
                "python_version": platform.python_version(),
                "chunk": a.chunk,
                "runs": a.runs,
                "worst_m": r["worst_m"],
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
