#!/usr/bin/env python3
"""Rewrite the tables of validation/paper/README.md from the data: the
cells of the status tables
("mu X +- E (N strain)", or the run's status when it is not done; a
note written into a cell, such as ", drift: phi", stays while the run's
numbers do not change) from
grid/runs.csv, so that the tables say what the committed runs say.

    python3 validation/paper/status_tables.py validation/paper/README.md validation/paper/grid/runs.csv validation/paper/grid/fits.csv

and, with fits.csv, the "Quasistatic limits" table (one row per mu_p of
the aspect ratio named by the last "All numbers are alpha = A" before it:
X_c +- its error for mu, phi, z, N1/p, N2/p, beta and chi2/dof of mu;
"n.d. (X_c)" where the fit marks itself not determined).

A table is one aspect ratio (the last line before it that starts with
"alpha = A"), its rows mu_p, its columns I. Other text is left alone; the
file is written to a temporary file and renamed (atomic).
"""
import csv
import math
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


def rounded(value, err):
    """`value +- err` to the error's first digit (at least 2 decimals)."""
    decimals = max(2, -math.floor(math.log10(err))) if err > 0 else 4
    return f"{value:.{decimals}f} +- {err:.{decimals}f}"


def limit(fit):
    x, e = float(fit["X_c"]), float(fit["X_c_err"])
    if fit["determined"] != "true" or not math.isfinite(e):
        return f"n.d. ({x:.3f})"
    return rounded(x, e)


def rewrite(lines, context, header, row):
    """Rewrite the body rows of every table of `lines` whose header starts
    with `header`: `row(ctx, header_line, cells)` gives a row's new cells,
    `ctx` the value of the last match of the regex `context` before it.
    Returns how many rows changed."""
    ctx, head, changed = None, None, 0
    for n, line in enumerate(lines):
        m = re.search(context, line)
        if m:
            ctx = m.group(1).rstrip(".")
        if line.startswith(header):
            head = line
            continue
        if head and line.startswith("|---"):
            continue
        if head and line.startswith("| "):
            text = "| " + " | ".join(row(ctx, head, [c.strip() for c in line.strip("|").split("|")])) + " |"
            if text != line:
                lines[n] = text
                changed += 1
            continue
        head = None
    return changed


def quasistatic(lines, fits_path):
    fits = {}
    for r in csv.DictReader(open(fits_path)):
        fits[(float(r["particles.aspect_ratio"]), float(r["contact.friction"]), r["quantity"])] = r

    def row(alpha, _head, cells):
        mup = cells[0]
        f = lambda q: fits[(float(alpha), float(mup), q)]
        mu = f("mu")
        beta = rounded(float(mu["beta"]), float(mu["beta_err"])) if mu["determined"] == "true" else "n.d."
        chi = f"{float(mu['chi2']):.1f}/{mu['dof']}"
        return [mup, limit(mu), beta, chi] + [limit(f(q)) for q in ("phi", "z", "N1_over_p", "N2_over_p")]

    return rewrite(lines, r"All numbers are alpha = ([0-9.]+)", "| mu_p | mu_c | beta (mu) |", row)


def main():
    readme, runs = sys.argv[1:3]
    rows = {}
    for r in csv.DictReader(open(runs)):
        rows[key(r["particles.aspect_ratio"], r["contact.friction"], r["shear.inertial_number"])] = r

    def row(alpha, head, cells):
        columns = [c.strip() for c in head.strip("|").split("|")[1:]]
        return [cells[0]] + [keep(old, cell(rows[key(alpha, cells[0], i)])) for old, i in zip(cells[1:], columns)]

    lines = open(readme).read().split("\n")
    changed = rewrite(lines, r"^alpha = ([0-9.]+)\b", "| mu_p \\ I |", row)
    if len(sys.argv) > 3:
        changed += quasistatic(lines, sys.argv[3])
    tmp = readme + ".tmp"
    open(tmp, "w").write("\n".join(lines))
    os.replace(tmp, readme)
    print(f"{changed} table rows rewritten in {readme}")


if __name__ == "__main__":
    main()
