"""The design engine on the plant zoo: `qft plant --zoo N --seed S` boxes (small to large
actuators, tight to wide spreads, models/src/plant/zoo.rs), each designed with `qft design
--json` and every design re-checked by the independent numpy reference (tests/python/
numpy_analysis.py, the full 3^10 grid and 2000 dense frequencies). Prints one row per box (size,
spread, structure, cost over the paper-scaled reference, time, numpy verdict) and the summary:
the success rate over the boxes not proven spec-infeasible, the costs, the times, and every
failure with its outcome.

    python bench/zoo.py [--n 50] [--seed 1] [--budget EVALUATIONS] [--jobs 1] [--out DIR]
    python bench/zoo.py --benchmark [--seeds 5]   # the default and every plants/ file, seeds 0..4

Needs the release build (`cargo build --release -p exporter`) and numpy (the .venv of
scripts/test). Takes about 30 s to a minute per box on 2 cores.
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
QFT = ROOT / "target" / "release" / "qft"
sys.path.insert(0, str(ROOT / "tests" / "python"))

import numpy_analysis as na  # noqa: E402


def numpy_verdict(design_file, plant_file, m):
    """The numpy reference's check of a written design: None when it meets every spec, else why."""
    plant = na.load_plant(str(plant_file)) if plant_file else None
    ref = na.analyze(plant=plant, design=na.load_design(str(design_file)), dense=2000)
    misses = []
    if any(s > a for s, a in zip(ref["spread_db"], ref["allowed_db"])):
        misses.append("tracking spread")
    if any(hi > u for hi, u in zip(ref["pf_max_db"], ref["bu_db"])) or any(
        lo < b for lo, b in zip(ref["pf_min_db"], ref["bl_db"])
    ):
        misses.append("|F T| outside [Bl, Bu]")
    if ref["worst_m"] > m:
        misses.append(f"worst |T| {ref['worst_m']:.4f} > {m}")
    if ref["unstable_plants"]:
        misses.append(f"{ref['unstable_plants']} unstable")
    return ("; ".join(misses) or None), ref["worst_m"]


def design_one(entry, folder, args):
    plant = folder / entry["file"] if entry["file"] else None
    name = f"{plant.stem if plant else 'default'}-seed{entry['seed']}"
    out = folder / (name + ".design.json")
    command = [str(QFT), "design", "--json", "--out", str(out), "--seed", str(entry["seed"])]
    if plant:
        command += ["--plant", str(plant)]
    if args.budget:
        command += ["--budget", str(args.budget)]
    if args.jobs > 1:
        command += ["--threads", "1"]
    start = time.perf_counter()
    p = subprocess.run(command, capture_output=True, text=True)
    wall = time.perf_counter() - start
    row = {**entry, "name": name, "wall": wall, "status": p.returncode}
    try:
        answer = json.loads(p.stdout)
    except json.JSONDecodeError:
        row["outcome"] = {"kind": "crash", "message": p.stderr.strip()[-300:]}
        return row
    if p.returncode == 0:
        row["feedback"] = answer["feedback_up_to"]
        row["structure"], row["cost"] = answer["structure"], answer["cost"]
        row["reference"] = answer["reference_cost"]
        row["evaluations"] = answer["evaluations"]
        row["numpy"], row["worst_m"] = numpy_verdict(out, plant, answer["analysis"]["m_bound"])
        row["tried"] = ", ".join(f"{t['structure']} {t['cost']:.3e}" for t in answer["tried"] if t["cost"])
    else:
        row["outcome"] = answer["error"]
        row["feedback"] = answer["error"].get("feedback_up_to")
    return row


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=50)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--budget", type=int, default=0, help="qft design --budget (default: its own)")
    parser.add_argument("--jobs", type=int, default=1, help="boxes designed at once (each on one thread)")
    parser.add_argument("--out", type=Path, help="keep the plant files and designs here")
    parser.add_argument("--benchmark", action="store_true", help="the default and plants/*.toml instead of the zoo")
    parser.add_argument("--seeds", type=int, default=5, help="with --benchmark: seeds 0 .. SEEDS-1 of each plant")
    parser.add_argument("--boxes", help="only these boxes of the zoo, by index (comma separated): a rerun")
    parser.add_argument("--only", nargs="*", help="with --benchmark: only the plant files with these names")
    args = parser.parse_args()
    folder = args.out or Path(tempfile.mkdtemp(prefix="qft-zoo-"))
    if args.benchmark:
        files = [None, *sorted((ROOT / "plants").glob("*.toml"))]
        if args.only:
            files = [f for f in files if (f.stem if f else "default") in args.only]
        entries = [{"file": f, "size": 1.0, "spread": 1.0, "seed": s} for f in files for s in range(args.seeds)]
        names = ", ".join(f.stem if f else "default" for f in files)
        what = f"{names}: seeds 0 to {args.seeds - 1}"
    else:
        command = [str(QFT), "plant", "--zoo", str(args.n), "--seed", str(args.seed), "--out", str(folder)]
        subprocess.run(command, check=True)
        entries = [{**e, "seed": 0} for e in json.loads((folder / "zoo.json").read_text())]
        if args.boxes:
            entries = [entries[int(i)] for i in args.boxes.split(",")]
        what = f"{args.n} zoo boxes (seed {args.seed})"
    folder.mkdir(parents=True, exist_ok=True)
    print(f"qft design on {what}, each design re-checked by numpy on 3^10 plants x 2000 frequencies")
    extra = (" structures with a design and their cost |", "---|") if args.benchmark else ("", "")
    print("| box | size | spread | feedback to rad/s | structure | cost V/N | cost / reference | evaluations | time s "
          "| numpy |" + extra[0])
    print("|---|---|---|---|---|---|---|---|---|---|" + extra[1])
    rows = []
    with ThreadPoolExecutor(args.jobs) as pool:
        for row in pool.map(lambda e: design_one(e, folder, args), entries):
            rows.append(row)
            name = row["name"]
            box = f"| {name} | {row['size']:.2f} | {row['spread']:.2f} | {feedback_text(row.get('feedback'))} |"
            if "cost" in row:
                verdict = "verified" if row["numpy"] is None else f"FAILS: {row['numpy']}"
                print(
                    f"{box} {row['structure']} | {row['cost']:.3e} "
                    f"| {row['cost'] / row['reference']:.3g} | {row['evaluations']} | {row['wall']:.1f} | {verdict} |"
                    + (f" {row['tried']} |" if args.benchmark else ""),
                    flush=True,
                )
            else:
                kind = row["outcome"].get("kind")
                print(f"{box} {kind} | | | | {row['wall']:.1f} | |", flush=True)
    summarize(rows)
    print(f"plant files and designs in {folder}")


def feedback_text(w):
    """Up to where the tracking spec asks for feedback (`feedback_up_to`), rad/s."""
    return "" if w is None else f"{w:.1f}"


# Bands of `feedback_up_to` (rad/s) the summary counts the boxes of: how hard a box is before any
# search (the paper's actuator: 18.9).
FEEDBACK_BANDS = [(0.0, 20.0), (20.0, 40.0), (40.0, float("inf"))]


def summarize(rows):
    infeasible = [r for r in rows if r.get("outcome", {}).get("kind") in ("spec_infeasible", "empty_bound")]
    designed = [r for r in rows if "cost" in r]
    verified = [r for r in designed if r["numpy"] is None]
    others = len(rows) - len(infeasible)
    ratios = sorted(r["cost"] / r["reference"] for r in verified)
    walls = sorted(r["wall"] for r in rows)
    print()
    print(f"boxes: {len(rows)}; proven spec-infeasible: {len(infeasible)}; of the other {others}: "
          f"{len(verified)} designed and verified ({100 * len(verified) / max(others, 1):.1f} %)")
    if ratios:
        print(f"cost / paper-scaled reference: median {ratios[len(ratios) // 2]:.2f}, "
              f"90th percentile {ratios[int(0.9 * (len(ratios) - 1))]:.2f}, worst {ratios[-1]:.2f}")
    print(f"time per box s: median {walls[len(walls) // 2]:.1f}, worst {walls[-1]:.1f}")
    for lo, hi in FEEDBACK_BANDS:
        band = [r for r in rows if lo <= (r.get("feedback") or 0.0) < hi]
        done = [r for r in band if "cost" in r and r["numpy"] is None]
        print(f"feedback asked up to {lo:g} - {hi:g} rad/s: {len(done)} of {len(band)} designed and verified")
    for r in rows:
        if "cost" not in r or r["numpy"] is not None:
            what = r.get("outcome", {}).get("message") or f"numpy: {r['numpy']}"
            print(f"- {r['name']} (size {r['size']:.2f}, spread {r['spread']:.2f}): {what}")


if __name__ == "__main__":
    main()
