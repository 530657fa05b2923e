#!/usr/bin/env python3
"""Rewrite the cells of the status tables of validation/paper/README.md
("mu X +- E (N strain)", or the run's status when it is not done; a
note written into a cell, such as ", drift: phi", stays while the run's
numbers do not change) from
grid/runs.csv, so that the tables say what the committed runs say.

    python3 validation/paper/status_tables.py validation/paper/README.md validation/paper/grid/runs.csv

A table is one aspect ratio (the last line before it that starts with
"alpha = A"), its rows mu_p, its columns I. Other text is left alone; the
file is written to a temporary file and renamed (atomic).
"""
import csv
import os
import re
import sys


def key(alpha, mup, i):
    return (float(alpha), float(mup), float(i))


def cell(row):
    if row["status"] != "done":
        return row["status"]
    return f"mu {float(row['mu']):.4f} +- {float(row['mu_err']):.4f} ({float(row['strain']):.0f} strain)"


def keep(old, new):
    """The old cell where it says the same with a note added (e.g.
    ", drift: phi" before the closing parenthesis), else the new one."""
    if new.endswith(")") and old.startswith(new[:-1]):
        return old
    return new


def main():
    readme, runs = sys.argv[1:3]
    rows = {}
    for r in csv.DictReader(open(runs)):
        rows[key(r["particles.aspect_ratio"], r["contact.friction"], r["shear.inertial_number"])] = r
    lines = open(readme).read().split("\n")
    alpha, columns, changed = None, None, 0
    for n, line in enumerate(lines):
        m = re.match(r"alpha = ([0-9.]+)\b", line)
        if m:
            alpha = m.group(1).rstrip(".")
        if line.startswith("| mu_p \\ I |"):
            columns = [c.strip() for c in line.strip("|").split("|")[1:]]
            continue
        if columns and line.startswith("|---"):
            continue
        if columns and line.startswith("| "):
            parts = [c.strip() for c in line.strip("|").split("|")]
            mup = parts[0]
            new = [mup] + [
                keep(old, cell(rows[key(alpha, mup, i)])) for old, i in zip(parts[1:], columns)
            ]
            text = "| " + " | ".join(new) + " |"
            if text != line:
                lines[n] = text
                changed += 1
            continue
        columns = None
    tmp = readme + ".tmp"
    open(tmp, "w").write("\n".join(lines))
    os.replace(tmp, readme)
    print(f"{changed} table rows rewritten in {readme}")


if __name__ == "__main__":
    main()
