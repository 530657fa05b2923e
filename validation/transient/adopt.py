#!/usr/bin/env python3
"""Put finished reruns in the place of the grid's runs they repeat: for
each run done in RERUNS (a sweep directory made from the same sweep file,
so the same configuration and the same first strain units), its
committed files replace GRID/runs/NAME and its row replaces the grid's row
in GRID/runs.csv; the grid's old rows are appended to REPLACED (a
runs.csv with the same columns), so the comparison stays on record.

    python3 validation/transient/adopt.py validation/paper/grid validation/paper/reruns validation/transient/replaced.csv

Runs whose grid row is already the rerun's are left alone. The grid's
runs.csv is written to a temporary file and renamed (atomic).
"""
import csv
import os
import shutil
import sys

# What a run directory in the repository holds (the rest is ignored by git).
KEPT = ["summary.json", "config.toml", "log.txt", "observables.json", "local_deformation.csv",
        "orientation_histograms.csv", "surface_map.csv", "velocity_autocorrelation.csv",
        "velocity_distribution.csv"]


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
        if open(os.path.join(grid, "runs", n, "config.toml")).read() != open(os.path.join(reruns, "runs", n, "config.toml")).read():
            sys.exit(f"{n}: the rerun's config.toml differs from the grid's: not the same run")
        old_kept.append(r)
        src, dst = os.path.join(reruns, "runs", n), os.path.join(grid, "runs", n)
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
    print(f"{moved} runs adopted; their old rows appended to {replaced}")


if __name__ == "__main__":
    main()
