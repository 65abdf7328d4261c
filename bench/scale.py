"""What a box's corners cost: each plant's box scaled about its nominal (`qft plant --scale S`),
designed with `qft design --json` at several seeds, every design re-checked by the numpy reference
(as bench/zoo.py does). Prints one row per design, then for each plant and scale the cheapest
verified cost and how many seeds gave one. A cost that climbs steeply as the scale nears 1 is
the price of the box's outermost plants, not a search that stopped short.

    python bench/scale.py worn-valve [default valve-gain-25pct FILE.toml ...]
        [--scales 0.85,0.9,0.95,0.975,0.99,1] [--seeds 3] [--budget EVALUATIONS] [--jobs 1] [--out DIR]

A name is a file of plants/ without `.toml`, `default` the paper's actuator. Needs the release
build and numpy (the .venv of scripts/test); about 30 s a design on 2 cores.
"""

import argparse
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from zoo import QFT, ROOT, design_one


def plant_source(name):
    """The `--plant` file of a name (None for the paper's actuator) and the name rows carry."""
    if name == "default":
        return None, name
    path = Path(name) if name.endswith(".toml") else ROOT / "plants" / f"{name}.toml"
    return path, path.stem


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("plants", nargs="+", help="names in plants/, `default`, or plant files")
    parser.add_argument("--scales", default="0.85,0.9,0.95,0.975,0.99,1")
    parser.add_argument("--seeds", type=int, default=3, help="seeds 0 .. SEEDS-1 at every scale")
    parser.add_argument("--budget", type=int, default=0, help="qft design --budget (default: its own)")
    parser.add_argument("--jobs", type=int, default=1, help="designs at once (each on one thread)")
    parser.add_argument("--out", type=Path, help="keep the plant files and designs here")
    args = parser.parse_args()
    folder = args.out or Path(tempfile.mkdtemp(prefix="qft-scale-"))
    folder.mkdir(parents=True, exist_ok=True)
    scales = [float(s) for s in args.scales.split(",")]
    entries = []
    for name in args.plants:
        source, stem = plant_source(name)
        for scale in scales:
            file = f"{stem}-scale{scale:g}.toml"
            command = [str(QFT), "plant", "--scale", str(scale), "--out", str(folder / file)]
            subprocess.run(command + (["--plant", str(source)] if source else []), check=True)
            entries += [{"file": file, "plant": stem, "scale": scale, "seed": s} for s in range(args.seeds)]
    print(f"qft design on {', '.join(args.plants)} scaled by {args.scales} about the nominal, seeds 0 to "
          f"{args.seeds - 1}; each design re-checked by numpy on 3^10 plants x 2000 frequencies")
    print("| plant | scale | seed | structure | cost V/N | cost / reference | evaluations | time s | numpy |")
    print("|---|---|---|---|---|---|---|---|---|")
    rows = []
    with ThreadPoolExecutor(args.jobs) as pool:
        for row in pool.map(lambda e: design_one(e, folder, args), entries):
            rows.append(row)
            head = f"| {row['plant']} | {row['scale']:g} | {row['seed']} |"
            if "cost" in row:
                verdict = "verified" if row["numpy"] is None else f"FAILS: {row['numpy']}"
                print(f"{head} {row['structure']} | {row['cost']:.3e} | {row['cost'] / row['reference']:.3g} "
                      f"| {row['evaluations']} | {row['wall']:.1f} | {verdict} |", flush=True)
            else:
                print(f"{head} {row['outcome'].get('kind')} | | | | {row['wall']:.1f} | |", flush=True)
    print()
    print("| plant | scale | cheapest verified cost V/N | cost / reference | seeds with a verified design |")
    print("|---|---|---|---|---|")
    for name in args.plants:
        stem = plant_source(name)[1]
        for scale in scales:
            these = [r for r in rows if r["plant"] == stem and r["scale"] == scale]
            verified = [r for r in these if "cost" in r and r["numpy"] is None]
            best = min(verified, key=lambda r: r["cost"], default=None)
            cost = f"{best['cost']:.3e} | {best['cost'] / best['reference']:.3g}" if best else "none | "
            print(f"| {stem} | {scale:g} | {cost} | {len(verified)} of {len(these)} |")
    print(f"plant files and designs in {folder}")


if __name__ == "__main__":
    main()
