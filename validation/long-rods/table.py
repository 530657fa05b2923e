#!/usr/bin/env python3
"""The stability table of validation/long-rods/README.md, from a sweep
directory (default validation/long-rods/stability):

    python3 validation/long-rods/table.py [DIR]

One row per run: aspect ratio, friction, I, grains, status (and the
blow-up's step and kind when it failed), the strain reached, the range of
the time-series rows' p_yy / p_y after strain 1 (how well the barostat
held the pressure once the start-up was past), the steady means of mu,
phi, z and S with their errors, and the cost per particle-step with the
neighbour rebuilds' share of the shear's wall time.
"""

import csv
import json
import os
import sys
import tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
DIR = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "stability")


def value(s, key):
    q = s.get(key) or {}
    m, e = q.get("mean"), q.get("stderr")
    if m is None:
        return "-"
    return f"{m:.4g} +- {e:.2g}" if e is not None else f"{m:.4g} +- ?"


def main():
    runs = os.path.join(DIR, "runs")
    out = [
        "| alpha | mu_p | I | N | status | strain | p_yy/p_y after strain 1 | mu | phi | z | S | us per particle-step | rebuilds' share |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    rows = []
    for name in sorted(os.listdir(runs)):
        d = os.path.join(runs, name)
        if not os.path.exists(os.path.join(d, "sweep_status.json")):
            continue  # not run (or not finished) yet
        cfg_text = open(os.path.join(d, "config.toml")).read()
        cfg = tomllib.loads(cfg_text)
        alpha = cfg["particles"]["aspect_ratio"]
        mu_p = cfg["contact"]["friction"]
        inertial = cfg["shear"]["inertial_number"]
        n = cfg["particles"]["count"]
        p_y = cfg["shear"]["pressure"]
        status = json.load(open(os.path.join(d, "sweep_status.json")))
        # The time series is not committed (.gitignore): without it the
        # pressure's range and a failed run's strain are not known here.
        series = os.path.join(d, "timeseries.csv")
        ts = list(csv.DictReader(open(series))) if os.path.exists(series) else []
        strain = float(ts[-1]["strain"]) if ts else None
        late = [float(r["p_yy"]) / p_y for r in ts if float(r["strain"]) >= 1.0]
        prange = f"{min(late):.2f}-{max(late):.2f}" if late else "-"
        kind = status["status"]
        if kind == "failed":
            err = status.get("error") or ""
            step = err.split("blow-up at step ")[1].split(":")[0] if "blow-up at step" in err else "?"
            why = "half a diameter" if "half the smaller diameter" in err else (
                "outlier" if "times the mean overlap" in err else "blow-up")
            kind = f"blow-up ({why}, step {step})"
        summary_path = os.path.join(d, "summary.json")
        if os.path.exists(summary_path):
            s = json.load(open(summary_path))
            session = s["run"]["this_session"]
            stages = session["stage_seconds"]
            share = stages["neighbours"] / session["shear_wall_time_s"]
            cost = 1e6 / s["particle_steps_per_second"]
            cells = [value(s, k) for k in ("mu", "phi", "z", "S")] + [f"{cost:.2f}", f"{share:.0%}"]
            strain = s["run"]["strain"] if strain is None else strain
        else:
            cells = ["-"] * 6
        rows.append(((inertial, mu_p, alpha),
                     [f"{alpha:g}", f"{mu_p:g}", f"{inertial:g}", str(n), kind, "-" if strain is None else f"{strain:.2f}", prange] + cells))
    for _, r in sorted(rows):
        out.append("| " + " | ".join(r) + " |")
    print("\n".join(out))


if __name__ == "__main__":
    main()
