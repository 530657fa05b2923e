#!/usr/bin/env python3
"""How long the start-up transient lasts, per run: from a run's timeseries.csv,
the strain after which mu, theta and S have settled (every later mean over
2 strain units lies within max(3 standard deviations of those means in the
second half, 10 % of the relaxation) of the second half's mean), and where
rodflow's steady
window starts (`rodflow summary`: MSER on mu, p_yy, phi, z, then for rods the
first cut after which S and theta no longer drift).

    python3 validation/transient/table.py RUN_DIR [RUN_DIR ...]

Needs numpy and the rodflow binary (target/release/rodflow, or $RODFLOW).
"""
import json
import os
import subprocess
import sys

import numpy as np

BIN = os.environ.get("RODFLOW", os.path.join(os.path.dirname(__file__), "..", "..", "target", "release", "rodflow"))


BLOCK = 2.0


def settled(strain, x):
    """The start of the first block of BLOCK strain units from which on every
    block mean lies within max(3 sigma, 10 % of the relaxation) of the mean of
    the second half of the run, sigma the spread of the second half's block
    means: the end of the transient as the data can resolve it."""
    k = (strain // BLOCK).astype(int)
    blocks = np.array([x[k == b].mean() for b in range(k.max() + 1) if (k == b).sum() > 0])
    if len(blocks) < 6:
        return float("nan")
    half = len(blocks) // 2
    end = blocks[half:].mean()
    tol = max(3.0 * blocks[half:].std(ddof=1), 0.1 * abs(blocks[0] - end))
    outside = np.nonzero(np.abs(blocks - end) > tol)[0]
    return 0.0 if len(outside) == 0 else BLOCK * (outside[-1] + 1)


def main():
    print("| run | strain | mu: settled at, first, steady | theta: settled at, first, steady | S: settled at | window from | mu from the window |")
    print("|---|---|---|---|---|---|---|")
    for d in sys.argv[1:]:
        t = np.genfromtxt(os.path.join(d, "timeseries.csv"), delimiter=",", names=True)
        st = t["strain"]
        s = json.loads(subprocess.run([BIN, "summary", d, "--json"], capture_output=True, text=True, check=True).stdout)
        first = st < 1.0
        cells = []
        for q in ("mu", "theta"):
            x = t[q]
            cells.append(f"{settled(st, x):.1f}, {x[first].mean():.3f}, {x[len(x) // 2:].mean():.3f}")
        cells.append(f"{settled(st, t['S']):.1f}")
        w = s["steady_window"]
        mu = s["mu"]
        err = mu["stderr"]
        cells.append(f"{w['from_strain']:.1f}{' (cut at half)' if w['cut_at_half_the_run'] else ''}")
        cells.append(f"{mu['mean']:.4f} ± {err:.4f}" if err is not None else f"{mu['mean']:.4f}")
        print(f"| {os.path.basename(d.rstrip('/'))} | {st[-1]:.0f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
