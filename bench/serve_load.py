"""`qft serve` under load on 127.0.0.1: N analysis requests (`POST /api/analyze` of the paper's
design: 3^10 plants, 2000 dense frequencies each) from C concurrent clients, then the server is
stopped with Ctrl-C. Prints a table: requests, errors, wall time, requests per second and the
latency percentiles. The target of issue 15: an edit re-analysed within 0.5 s on 2 cores (the
one-client median).

    python bench/serve_load.py [--requests 2000] [--clients 8]
"""

import argparse
import http.client
import json
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# The paper's design is read through the installed Python package (scripts/test installs it).
QFT = ROOT / "target" / "release" / "qft"


def start(out):
    p = subprocess.Popen([str(QFT), "serve", "--port", "0", "--out", str(out)], stdout=subprocess.PIPE, text=True)
    host, port, token = re.search(r"http://([\d.]+):(\d+)/\?token=(\w+)", p.stdout.readline()).groups()
    return p, host, int(port), token


def clients(host, port, token, body, requests, count):
    """Latencies (s) of `requests` POSTs shared among `count` keep-alive clients, and the errors."""
    latencies, errors, lock = [], [], threading.Lock()
    left = [requests]

    def client():
        conn = http.client.HTTPConnection(host, port, timeout=600)
        while True:
            with lock:
                if left[0] == 0:
                    return
                left[0] -= 1
            start = time.perf_counter()
            conn.request("POST", "/api/analyze", body=body, headers={"Content-Type": "application/json", "X-Qft-Token": token})
            r = conn.getresponse()
            answer = r.read()
            elapsed = time.perf_counter() - start
            with lock:
                latencies.append(elapsed)
                if r.status != 200 or b'"worst_m"' not in answer:
                    errors.append((r.status, answer[:200]))

    threads = [threading.Thread(target=client) for _ in range(count)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return latencies, errors


def percentile(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q / 100 * (len(xs) - 1))))]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=2000)
    ap.add_argument("--clients", type=int, default=8)
    args = ap.parse_args()
    import hydraulic_qft as h

    with tempfile.TemporaryDirectory() as out:
        server, host, port, token = start(Path(out))
        try:
            body = json.dumps(h.Design.paper().data)
            alone, _ = clients(host, port, token, body, 10, 1)
            t0 = time.perf_counter()
            latencies, errors = clients(host, port, token, body, args.requests, args.clients)
            wall = time.perf_counter() - t0
        finally:
            server.send_signal(signal.SIGINT)
            code = server.wait(timeout=60)
    rows = [
        ("requests", f"{len(latencies)}"),
        ("concurrent clients", f"{args.clients}"),
        ("errors", f"{len(errors)}"),
        ("wall time s", f"{wall:.1f}"),
        ("requests per second", f"{len(latencies) / wall:.2f}"),
        ("latency median s", f"{statistics.median(latencies):.3f}"),
        ("latency p99 s", f"{percentile(latencies, 99):.3f}"),
        ("latency max s", f"{max(latencies):.3f}"),
        ("one client, median of 10 s (target < 0.5)", f"{statistics.median(alone):.3f}"),
        ("server exit status after Ctrl-C", f"{code}"),
    ]
    width = max(len(r[0]) for r in rows)
    for name, value in rows:
        print(f"{name:<{width}}  {value}")
    if errors:
        print("first errors:", errors[:3])
    return 1 if errors or code != 0 else 0


if __name__ == "__main__":
    raise SystemExit(main())
