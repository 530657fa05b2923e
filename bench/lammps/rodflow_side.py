#!/usr/bin/env python3
"""The rodflow side of a LAMMPS cross-check case alone, with any binary and
extra settings: for discriminating runs (a variant build, a shorter time
step) against the LAMMPS results already in a cases/ directory.

    python3 bench/lammps/rodflow_side.py --rodflow /tmp/rodflow-variant \\
        --friction 1 --inertial 0.01 --seeds 1-9 --out /tmp/variant \\
        [--law hertz_mindlin] [--set run.steps_per_collision=100 ...]

Each seed runs `rodflow run` exactly as `crosscheck.py` does (1000 spheres,
strain 8, the same `--set`s, then the extra ones) and is estimated the same
way (block averages from strain 3); OUT/seedK.json holds its estimates
(finished seeds are kept), and the mean over the seeds is printed with the
seeds' scatter as its error. validation/lammps/README.md ("The damping's
velocity") is what it was written for.
"""

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import types

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import crosscheck  # noqa: E402


def seeds_of(text):
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rodflow", required=True)
    ap.add_argument("--friction", type=float, required=True)
    ap.add_argument("--inertial", type=float, required=True)
    ap.add_argument("--seeds", default="1-3", help="e.g. 1-9 or 1,4,5")
    ap.add_argument("--out", required=True)
    ap.add_argument("--law", choices=("linear", "hertz_mindlin"), default="linear")
    ap.add_argument("--set", dest="sets", action="append", default=[],
                    help="an extra KEY=VALUE for rodflow (after the crosscheck's own)")
    args = ap.parse_args()
    extra = [a for kv in args.sets for a in ("--set", kv)]
    real_run = subprocess.run

    def run(cmd, **kw):
        if cmd and cmd[0] == args.rodflow:
            cmd = list(cmd) + extra
        return real_run(cmd, **kw)

    crosscheck.subprocess.run = run
    case_args = types.SimpleNamespace(
        particles=1000, strain=8.0, start=3.0, pressure=1e-3, rodflow=args.rodflow,
        law=args.law, youngs=100.0, poisson=0.3, tangential_damping=1.0)
    os.makedirs(args.out, exist_ok=True)
    found = {}
    for seed in seeds_of(args.seeds):
        path = os.path.join(args.out, f"seed{seed}.json")
        if not os.path.exists(path):
            work = tempfile.mkdtemp(prefix="rodflow-side-")
            try:
                est, _ = crosscheck.rodflow_case(
                    case_args, args.friction, args.inertial, seed, work)
            finally:
                shutil.rmtree(work, ignore_errors=True)
            with open(path + ".tmp", "w") as f:
                json.dump(est, f)
            os.replace(path + ".tmp", path)
        with open(path) as f:
            found[seed] = json.load(f)
        print(f"seed {seed}: " + ", ".join(
            f"{q} {v[0]:.4f}" for q, v in found[seed].items()), flush=True)
    n = len(found)
    for q in crosscheck.QUANTITIES:
        v = [found[s][q][0] for s in found]
        mean = sum(v) / n
        err = math.sqrt(sum((x - mean) ** 2 for x in v) / (n - 1) / n) if n > 1 else math.nan
        print(f"{q}: {mean:.4f} +- {err:.4f} over {n} seeds (their scatter)")


if __name__ == "__main__":
    main()
