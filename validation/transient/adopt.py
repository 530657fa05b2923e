#!/usr/bin/env python3
"""Put finished reruns in the place of the grid's runs they repeat: for
each run done in RERUNS (a sweep directory made from the same sweep file,
so the same configuration and the same first strain units), its
committed files replace GRID/runs/NAME and its row replaces the grid's row
in GRID/runs.csv; the grid's old rows are appended to REPLACED (a
runs.csv with the same columns), so the comparison stays on record.

    python3 validation/transient/adopt.py validation/paper/grid validation/paper/reruns validation/transient/replaced.csv

The configurations must agree in every key of the grid's config.toml
(a newer version may add keys). Runs whose grid row is already the
rerun's are left alone. The grid's
runs.csv is written to a temporary file and renamed (atomic).
"""
import csv
import os
import shutil
import sys
import tomllib

# What a run directory in the repository holds (the rest is ignored by git).
KEPT = ["summary.json", "config.toml", "log.txt", "observables.json", "local_deformation.csv",
        "orientation_histograms.csv", "surface_map.csv", "velocity_autocorrelation.csv",
        "velocity_distribution.csv", "sweep_status.json"]


def flat(path):
    """The keys and values of a config.toml, `section.key` -> value."""
    out = {}
    for section, keys in tomllib.load(open(path, "rb")).items():
        for k, v in keys.items():
            out[f"{section}.{k}"] = v
    return out


def same_run(old, new):
    """Whether the rerun's configuration is the old run's: every key of
    the old config.toml has the same value in the new one (keys a newer
    version added are allowed: their defaults keep the old behaviour)."""
    a, b = flat(old), flat(new)
    return [k for k in a if a[k] != b.get(k)]


def main():
    grid, reruns, replaced = sys.argv[1:4]
    with open(os.path.join(grid, "runs.csv")) as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames
        grid_rows = list(reader)
    new = {r["run"]: r for r in csv.DictReader(open(os.path.join(reruns, "runs.csv"))) if r["status"] == "done"}
    old_kept = []
    moved = 0
    for i, r in enumerate(grid_rows):
        n = r["run"]
        if n not in new or new[n] == r:
            continue
        src, dst = os.path.join(reruns, "runs", n), os.path.join(grid, "runs", n)
        if r["status"] == "done":
            differ = same_run(os.path.join(dst, "config.toml"), os.path.join(src, "config.toml"))
            if differ:
                sys.exit(f"{n}: the rerun's configuration differs from the grid's in {', '.join(differ)}: not the same run")
            old_kept.append(r)
        elif r["status"] != "pending":
            print(f"{n}: {r['status']} in the grid (a worker may hold it): left alone")
            continue
        os.makedirs(dst, exist_ok=True)
        for name in os.listdir(dst):
            p = os.path.join(dst, name)
            if os.path.isfile(p) and name in KEPT:
                os.remove(p)
        for name in KEPT:
            if os.path.exists(os.path.join(src, name)):
                shutil.copy2(os.path.join(src, name), os.path.join(dst, name))
        grid_rows[i] = new[n]
        moved += 1
    if not moved:
        print("nothing to adopt")
        return
    tmp = os.path.join(grid, "runs.csv.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=header, lineterminator="\n")
        w.writeheader()
        w.writerows(grid_rows)
    os.replace(tmp, os.path.join(grid, "runs.csv"))
    exists = os.path.exists(replaced)
    with open(replaced, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=header, lineterminator="\n")
        if not exists:
            w.writeheader()
        w.writerows(old_kept)
    print(f"{moved} runs adopted; {len(old_kept)} old rows appended to {replaced}")


if __name__ == "__main__":
    main()
