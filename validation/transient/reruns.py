#!/usr/bin/env python3
"""Committed grid runs against their reruns with the transient-aware
window and stop rule: per run, the old and the new length, window start
and values, and the change in units of the two stated errors combined
(the reruns repeat the old runs' first strain units bit for bit, so the
two are correlated and |z| understates the change's significance).

    python3 validation/transient/reruns.py OLD NEW [--markdown]

OLD and NEW are runs.csv files (or sweep directories holding one), e.g.
validation/transient/replaced.csv (the grid's rows before the reruns
replaced them) and validation/paper/grid; runs done in both are listed.
"""
import csv
import math
import os
import sys

Q = ["mu", "phi", "z", "N1_over_p", "N2_over_p", "S", "theta"]


def rows(path):
    if os.path.isdir(path):
        path = os.path.join(path, "runs.csv")
    return {r["run"]: r for r in csv.DictReader(open(path)) if r["status"] == "done"}


def num(r, k):
    v = r.get(k, "")
    return float(v) if v not in ("", None) else None


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    md = "--markdown" in sys.argv
    old, new = rows(args[0]), rows(args[1])
    names = [n for n in old if n in new and old[n] != new[n]]
    head = ["run", "strain old / new", "window from old / new"] + [f"{q}: old -> new (z)" for q in Q]
    if md:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
    zs = {q: [] for q in Q}
    for n in names:
        o, w = old[n], new[n]
        cells = [n, f"{num(o, 'strain'):.0f} / {num(w, 'strain'):.0f}",
                 f"{num(o, 'steady_from_strain'):.1f} / {num(w, 'steady_from_strain'):.1f}"]
        for q in Q:
            a, b = num(o, q), num(w, q)
            ea, eb = num(o, q + "_err"), num(w, q + "_err")
            if a is None or b is None:
                cells.append("-")
                continue
            fmt = ".1f" if q == "theta" else (".3f" if q in ("z", "S") else ".4f")
            cell = f"{a:{fmt}} -> {b:{fmt}}"
            if ea and eb:
                z = (b - a) / math.hypot(ea, eb)
                zs[q].append(z)
                cell += f" ({z:+.1f})"
            cells.append(cell)
        print(("| " + " | ".join(cells) + " |") if md else "  ".join(cells))
    print()
    for q in Q:
        if zs[q]:
            m = sum(zs[q]) / len(zs[q])
            print(f"{q}: {len(zs[q])} runs, mean z {m:+.2f}, mean z^2 {sum(z * z for z in zs[q]) / len(zs[q]):.2f}"
                  + ("  " if md else ""))


if __name__ == "__main__":
    main()
