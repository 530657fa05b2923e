#!/usr/bin/env python3
"""The gain scan's table: per (alpha, mu_p, I, control), the mean over seeds
of mu, phi, z, N1/p, N2/p, p_yy/p_y, with the error of that mean (the larger
of the seeds' stated errors combined and their scatter, as `rodflow fit`
combines seeds), and each one's difference from the smallest gain's.

    python3 validation/barostat/table.py validation/barostat/gain-scan validation/barostat/volume

(sweep directories, or directories of runs under DIR/runs without a
runs.csv: the imposed-volume runs, listed as gain "volume").
"""
import csv
import json
import math
import os
import sys
import tomllib

Q = ["mu", "phi", "z", "N1_over_p", "N2_over_p", "p_yy"]
P_Y = 1e-3


def combined(values):
    """Mean over seeds and the larger of the stated and the scatter error."""
    xs = [v for v, _ in values]
    n = len(xs)
    mean = sum(xs) / n
    stated = math.sqrt(sum(e * e for _, e in values)) / n
    scatter = (math.sqrt(sum((x - mean) ** 2 for x in xs) / (n - 1)) / math.sqrt(n)) if n > 1 else 0.0
    return mean, max(stated, scatter), n


def rows_of(d):
    """The rows of a sweep's runs.csv, or of the run directories under
    d/runs without one (their summary.json and config.toml)."""
    if os.path.exists(f"{d}/runs.csv"):
        return list(csv.DictReader(open(f"{d}/runs.csv")))
    out = []
    for name in sorted(os.listdir(f"{d}/runs")):
        run = f"{d}/runs/{name}"
        if not os.path.exists(f"{run}/summary.json"):
            continue
        s = json.load(open(f"{run}/summary.json"))
        c = tomllib.load(open(f"{run}/config.toml", "rb"))
        r = {"status": "done",
             "particles.aspect_ratio": str(c["particles"]["aspect_ratio"]),
             "contact.friction": str(c["contact"]["friction"]),
             "shear.inertial_number": str(c["shear"]["inertial_number"]),
             "shear.barostat_gain": str(c["shear"]["barostat_gain"]),
             "shear.control": c["shear"].get("control", "pressure")}
        for q in Q:
            r[q] = "" if s[q]["mean"] is None else str(s[q]["mean"])
            r[q + "_err"] = "" if s[q]["stderr"] is None else str(s[q]["stderr"])
        out.append(r)
    return out


def main():
    groups = {}
    for d in sys.argv[1:]:
        for r in rows_of(d):
            if r["status"] != "done":
                continue
            control = r.get("shear.control") or "pressure"
            gain = float(r.get("shear.barostat_gain") or 1.0) if control == "pressure" else 0.0
            key = (float(r["particles.aspect_ratio"]), float(r["contact.friction"]),
                   float(r.get("shear.inertial_number") or 0.1), gain)
            g = groups.setdefault(key, {q: [] for q in Q})
            for q in Q:
                if r[q] and r[q + "_err"]:
                    scale = 1 / P_Y if q == "p_yy" else 1.0
                    g[q].append((float(r[q]) * scale, float(r[q + "_err"]) * scale))
    print("| alpha | mu_p | I | gain | seeds | " + " | ".join(Q) + " |")
    print("|---|---|---|---|---|" + "---|" * len(Q))
    base = {}
    for key in sorted(groups):
        a, m, i, gain = key
        g = groups[key]
        cells = []
        seeds = 0
        ref_key = (a, m, i)
        for q in Q:
            if not g[q]:
                cells.append("-")
                continue
            mean, err, n = combined(g[q])
            seeds = max(seeds, n)
            cell = f"{mean:.4f} ± {err:.4f}"
            if gain > 0 and (ref_key, q) in base:
                b, eb = base[(ref_key, q)]
                cell += f" ({mean - b:+.4f})"
            elif gain > 0 or (ref_key, q) not in base:
                base.setdefault((ref_key, q), (mean, err))
            cells.append(cell)
        label = "volume" if gain == 0 else f"{gain:g}"
        print(f"| {a:g} | {m:g} | {i:g} | {label} | {seeds} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
