#!/usr/bin/env python3
"""Means over strain intervals of runs that differ only in their seed (or
control), averaged over the runs, with the runs' scatter: how a quantity
relaxes after the start of the shear, seen over several runs at once.

    python3 validation/transient/blocks.py RUN_DIR... [--csv OUT]

Reads each run's timeseries.csv (not committed: rerun or resume to get
it). With --csv, also writes every run's means over each 0.5 strain to
OUT, which `--from-csv OUT` reads again in place of the run directories.
"""
import csv
import math
import sys

Q = ["mu", "phi", "z", "theta", "S", "N2_over_p"]
EDGES = [0, 1, 2, 3, 4, 6, 8, 10, 12, 14, 16, 18, 20, 24]


def series_of(run):
    rows = list(csv.DictReader(open(f"{run}/timeseries.csv")))
    return [{k: float(r[k]) for k in ["strain"] + Q} for r in rows]


def fine_means(rows, width=0.5):
    """Means over every `width` of strain: the committed form of a series."""
    out, k = [], 0
    while True:
        s = [r for r in rows if k * width <= r["strain"] < (k + 1) * width]
        if not s:
            return out
        out.append({"strain": (k + 0.5) * width, **{q: sum(r[q] for r in s) / len(s) for q in Q}})
        k += 1


def main():
    args = sys.argv[1:]
    out = None
    if "--csv" in args:
        i = args.index("--csv")
        out = args[i + 1]
        del args[i:i + 2]
    if args and args[0] == "--from-csv":
        runs = {}
        for r in csv.DictReader(open(args[1])):
            runs.setdefault(r["run"], []).append({k: float(r[k]) for k in ["strain"] + Q})
    else:
        runs = {a.rstrip("/").split("/")[-1]: fine_means(series_of(a)) for a in args}
    if out:
        with open(out, "w", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(["run", "strain"] + Q)
            for name, rows in runs.items():
                for r in rows:
                    w.writerow([name, f"{r['strain']:.2f}"] + [f"{r[q]:.6g}" for q in Q])
    print(f"{len(runs)} runs: " + ", ".join(runs))
    print("| strain | " + " | ".join(Q) + " |")
    print("|---|" + "---|" * len(Q))
    for a, b in zip(EDGES, EDGES[1:]):
        per_run = []
        for rows in runs.values():
            s = [r for r in rows if a <= r["strain"] < b]
            if s:
                per_run.append({q: sum(r[q] for r in s) / len(s) for q in Q})
        if len(per_run) < len(runs):
            break
        cells = []
        for q in Q:
            xs = [p[q] for p in per_run]
            m = sum(xs) / len(xs)
            e = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1) / len(xs)) if len(xs) > 1 else 0
            fmt = ".1f" if q == "theta" else ".3f" if q in ("z", "S") else ".4f"
            cells.append(f"{m:{fmt}} ± {e:{fmt}}")
        print(f"| {a}-{b} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
