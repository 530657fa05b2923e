#!/usr/bin/env python3
"""rodflow against LAMMPS on the same frictional sphere model, case by case.

    python3 bench/lammps/crosscheck.py [--quick] [--out DIR] [--jobs J]
        [--rodflow BIN] [--lmp LMP] [--write-reference FILE]

For each case (mu_p, I, seed) rodflow prepares a polydisperse sphere
packing at p_y (its own compression) and shears it; LAMMPS
(bench/lammps/crosscheck.in, `pair granular` with a restitution per pair)
shears the same packing, from the same positions and velocities, for the
same strain. Both time series go through one estimator here: the mean over
strain >= `--from` (3 by default) and its error by block averaging
(Flyvbjerg-Petersen, the levels with at least 16 blocks, the largest
error), for mu = sigma_xy / p_yy, p_yy / p_y, phi and z.

Each finished case is kept in DIR/cases/ (JSON), so the suite can be
stopped and run again without redoing them (a case kept from before a
quantity was compared lacks it: the tables and the reference leave it out); cases go cheapest (highest I)
first, `--inertial I` and `--friction MU` restrict them.

Printed and written to DIR (default validation/lammps/last): runs.csv (one
row per case, code and quantity), table.md (per (mu_p, I): the mean over
seeds of each code, the error of that mean from the seeds' stated errors,
their difference in sigma and in %). `--write-reference FILE` also writes
the LAMMPS rows as the reference that `rodflow validate` compares against
(validation/lammps/reference.csv in the repository).

LAMMPS: the `lmp` of the PyPI wheel (`pip install lammps`, >= 2024, for
`damping coeff_restitution`, `fix deform/pressure` and `erate/rescale`). It
is linked against MPICH's libmpi.so.12: Debian's libmpich12 ships it as
libmpich.so.12, so this script puts a link of that name on
LD_LIBRARY_PATH when `lmp` cannot start without it (--mpich-lib).

Needs python3 with numpy and gsd.
"""

import argparse
import concurrent.futures as cf
import csv
import math
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))

# The cases: (mu_p, I) for every seed. Full: mu_p in {0, 0.1, 0.5, 1} at
# I in {0.01, 0.03, 0.1}, and mu_p = 10 at I = 0.01 and 0.1 (where the
# tensile damping force and the cap on |F_n| matter most); quick: two
# cases at I = 0.1.
FULL = [(mu, i) for mu in (0.0, 0.1, 0.5, 1.0) for i in (0.01, 0.03, 0.1)] + [
    (10.0, 0.01),
    (10.0, 0.1),
]
QUICK = [(0.1, 0.1), (0.5, 0.1)]
# Hertz-Mindlin (`--law hertz_mindlin`): frictionless and mu_p = 0.5, in the
# quasistatic and the collisional regime.
HERTZ = [(mu, i) for mu in (0.0, 0.5) for i in (0.01, 0.1)]
# N1 and N2 are over the imposed p_y (row by row, (sigma_xx - sigma_yy) / p_y
# and (sigma_yy - sigma_zz) / p_y): means of linear quantities, so that an
# interval average (rodflow's rows) and an instantaneous value (LAMMPS's
# thermo lines) estimate the same thing.
QUANTITIES = ("mu", "p_yy_over_p", "phi", "z", "N1_over_p_y", "N2_over_p_y")


def block_error(x):
    """Mean and Flyvbjerg-Petersen standard error of a correlated series."""
    x = np.asarray(x, dtype=float)
    mean = float(np.mean(x))
    best = float(np.std(x, ddof=1) / math.sqrt(len(x))) if len(x) > 1 else math.nan
    while len(x) >= 32:
        n = len(x) // 2
        x = 0.5 * (x[: 2 * n : 2] + x[1 : 2 * n : 2])
        best = max(best, float(np.std(x, ddof=1) / math.sqrt(len(x))))
    return mean, best


def estimate(strain, series, start):
    keep = np.asarray(strain) >= start
    return {q: block_error(np.asarray(series[q])[keep]) for q in QUANTITIES}


def rodflow_case(args, mu_p, inertial, seed, work):
    """Prepare and shear with rodflow; return (estimates, run directory)."""
    out = os.path.join(work, "rodflow")
    sets = {
        "particles.count": args.particles,
        "particles.aspect_ratio": 1,
        "contact.friction": mu_p,
        "shear.inertial_number": inertial,
        "run.seed": seed,
        "run.strain": args.strain,
        "run.threads": 1,
        "trajectory.enabled": "true",
        "trajectory.every_strain": args.strain,
    }
    if args.law == "hertz_mindlin":
        sets.update({
            "contact.law": "hertz_mindlin",
            "contact.youngs_modulus": args.youngs,
            "contact.poisson_ratio": args.poisson,
            "contact.tangential_damping": args.tangential_damping,
        })
    cmd = [args.rodflow, "run", "--out", out, "--quiet"]
    for k, v in sets.items():
        cmd += ["--set", f"{k}={v}"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    with open(os.path.join(out, "timeseries.csv")) as f:
        rows = list(csv.DictReader(f))
    p = args.pressure
    series = {
        "mu": [float(r["mu"]) for r in rows],
        "p_yy_over_p": [float(r["p_yy"]) / p for r in rows],
        "phi": [float(r["phi"]) for r in rows],
        "z": [float(r["z"]) for r in rows],
        "N1_over_p_y": [(float(r["sigma_xx"]) - float(r["sigma_yy"])) / p for r in rows],
        "N2_over_p_y": [(float(r["sigma_yy"]) - float(r["sigma_zz"])) / p for r in rows],
    }
    strain = [float(r["strain"]) for r in rows]
    return estimate(strain, series, args.start), out


def write_lammps_input(run_dir, work, args):
    """The first trajectory frame (the start of the shear) as a LAMMPS data
    file, and the model's variables; returns (data, params, steps, every)."""
    import gsd.hoomd
    import json
    import tomllib

    with gsd.hoomd.open(os.path.join(run_dir, "trajectory.gsd"), "r") as traj:
        frame = traj[0]
    with open(os.path.join(run_dir, "summary.json")) as f:
        summary = json.load(f)
    with open(os.path.join(run_dir, "config.toml"), "rb") as f:
        config = tomllib.load(f)
    p = frame.particles
    lx, ly, lz, xy = (float(v) for v in frame.configuration.box[:4])
    tilt = xy * ly
    pos = np.asarray(p.position, dtype=float)
    vel = np.asarray(p.velocity, dtype=float)
    omega = np.asarray(frame.log["particles/angular_velocity"], dtype=float)
    diameter = np.asarray(p.diameter, dtype=float)
    density = config["particles"]["density"]
    data = os.path.join(work, "packing.data")
    with open(data, "w") as out:
        out.write("rodflow sphere packing at the start of shear\n\n")
        out.write(f"{len(pos)} atoms\n1 atom types\n\n")
        out.write(f"{-0.5 * lx - 0.5 * tilt:.17g} {0.5 * lx - 0.5 * tilt:.17g} xlo xhi\n")
        out.write(f"{-0.5 * ly:.17g} {0.5 * ly:.17g} ylo yhi\n")
        out.write(f"{-0.5 * lz:.17g} {0.5 * lz:.17g} zlo zhi\n")
        out.write(f"{tilt:.17g} 0 0 xy xz yz\n\nAtoms # sphere\n\n")
        for k, (x, d) in enumerate(zip(pos, diameter)):
            out.write(f"{k + 1} 1 {d:.17g} {density:.17g} {x[0]:.17g} {x[1]:.17g} {x[2]:.17g}\n")
        out.write("\nVelocities\n\n")
        for k, (v, w) in enumerate(zip(vel, omega)):
            out.write(
                f"{k + 1} {v[0]:.17g} {v[1]:.17g} {v[2]:.17g} {w[0]:.17g} {w[1]:.17g} {w[2]:.17g}\n"
            )
    run = summary["run"]
    dt = run["dt"]
    rate = run["shear_rate"]
    contact = config["contact"]
    shear = config["shear"]
    # rodflow's barostat: d ln L_y/dt = g (p_yy - p_y) d / (k t_c), t_c the
    # collision time of the lightest pair = dt * steps_per_collision, k the
    # law's stiffness scale (Hertz-Mindlin: `run.contact_stiffness`).
    t_c = dt * config["run"]["steps_per_collision"]
    k = run.get("contact_stiffness", contact["stiffness"])
    gain = shear["barostat_gain"] * config["particles"]["diameter"] / (k * t_c)
    every = max(1, round(config["output"]["sample_strain"] / (rate * dt)))
    steps = math.ceil(args.strain / (rate * dt))
    params = os.path.join(work, "params.lmp")
    with open(params, "w") as out:
        for name, value in [
            ("dt", dt),
            ("erate", rate),
            ("kn", contact["stiffness"]),
            ("kt", contact["stiffness"]),
            ("e", contact["restitution"]),
            ("xmu", contact["friction"]),
            ("pyy", shear["pressure"]),
            ("gain", gain),
            ("skin", config["neighbour"]["skin"]),
            ("every", every),
            ("steps", steps),
        ] + ([
            ("law", "hertz"),
            ("youngs", contact["youngs_modulus"]),
            ("poisson", contact["poisson_ratio"]),
            ("xt", contact["tangential_damping"]),
        ] if contact.get("law") == "hertz_mindlin" else []):
            out.write(f"variable {name} index {value!r}\n")
    return data, params, rate * dt


def lammps_case(args, run_dir, work):
    data, params, strain_per_step = write_lammps_input(run_dir, work, args)
    screen = os.path.join(work, "lmp.out")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    if args.mpich_lib:
        env["LD_LIBRARY_PATH"] = args.mpich_lib + ":" + env.get("LD_LIBRARY_PATH", "")
    subprocess.run(
        [args.lmp, "-nocite", "-log", "none", "-screen", screen,
         "-in", os.path.join(HERE, "crosscheck.in"), "-var", "data", data, "-var", "params", params],
        check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=work,
    )
    rows = []
    on = False
    with open(screen) as f:
        for line in f:
            words = line.split()
            if words[:2] == ["Step", "Ly"]:
                on = True
                continue
            if on and words and words[0] == "Loop":
                break
            if on and len(words) == 8:
                try:
                    rows.append([float(w) for w in words])
                except ValueError:
                    pass
    rows = np.asarray(rows)
    if len(rows) < 10:
        raise RuntimeError(f"LAMMPS gave {len(rows)} thermo rows; see {screen}")
    step, _ly, sxy, pyy, z, phi, pxx, pzz = rows.T
    strain = step * strain_per_step
    p = args.pressure
    series = {
        "mu": sxy / pyy,
        "p_yy_over_p": pyy / p,
        "phi": phi,
        "z": z,
        # sigma = -P: N1 = sigma_xx - sigma_yy = P_yy - P_xx, N2 = P_zz - P_yy.
        "N1_over_p_y": (pyy - pxx) / p,
        "N2_over_p_y": (pzz - pyy) / p,
    }
    return estimate(strain, series, args.start)


def cache_path(args, case):
    mu_p, inertial, seed = case
    law = "" if args.law == "linear" else f"{args.law}_E{args.youngs:g}_nu{args.poisson:g}_xt{args.tangential_damping:g}_"
    return os.path.join(
        args.out, "cases",
        f"{law}n{args.particles}_strain{args.strain:g}_from{args.start:g}_mup{mu_p:g}_I{inertial:g}_seed{seed}.json",
    )


def one_case(args, case):
    """A case's estimates, from its cache file in DIR/cases when an earlier
    call finished it (so a long suite can be stopped and run again)."""
    import json

    path = cache_path(args, case)
    if os.path.exists(path):
        with open(path) as f:
            c = json.load(f)
        return case, c["rodflow"], c["lammps"]
    case, ours, theirs = run_case(args, case)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path + ".tmp", "w") as f:
        json.dump({"rodflow": ours, "lammps": theirs}, f)
    os.replace(path + ".tmp", path)
    return case, ours, theirs


def run_case(args, case):
    mu_p, inertial, seed = case
    work = tempfile.mkdtemp(prefix="crosscheck-")
    try:
        ours, run_dir = rodflow_case(args, mu_p, inertial, seed, work)
        theirs = lammps_case(args, run_dir, work)
        return case, ours, theirs
    except subprocess.CalledProcessError as e:
        sys.exit(f"crosscheck: {' '.join(map(str, e.cmd))} failed:\n{e.stderr.decode(errors='replace')}")
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
        else:
            print(f"kept {work}", file=sys.stderr)


def combine(values):
    """Mean over seeds and its error from the stated errors: (mean, err, n)."""
    means = np.array([m for m, _ in values])
    errs = np.array([e for _, e in values])
    n = len(means)
    return float(means.mean()), float(math.sqrt((errs**2).sum()) / n), n


def table(results):
    groups = {}
    for (mu_p, inertial, seed), ours, theirs in results:
        g = groups.setdefault((mu_p, inertial), {"rodflow": {}, "lammps": {}})
        for q in QUANTITIES:
            # A case cached before a quantity was compared lacks it.
            if q in ours and q in theirs:
                g["rodflow"].setdefault(q, []).append(ours[q])
                g["lammps"].setdefault(q, []).append(theirs[q])
    lines = [
        "| mu_p | I | quantity | rodflow | LAMMPS | diff (sigma) | diff (%) | seeds |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (mu_p, inertial), g in sorted(groups.items()):
        for q in QUANTITIES:
            if q not in g["rodflow"]:
                continue
            a, ea, n = combine(g["rodflow"][q])
            b, eb, _ = combine(g["lammps"][q])
            sig = (a - b) / math.hypot(ea, eb)
            lines.append(
                f"| {mu_p:g} | {inertial:g} | {q} | {a:.4f} +- {ea:.4f} | {b:.4f} +- {eb:.4f} "
                f"| {sig:+.1f} | {100 * (a - b) / b:+.2f} | {n} |"
            )
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="two cases at I = 0.1, one seed")
    ap.add_argument("--seeds", type=int, default=None, help="seeds per case (3; quick: 1)")
    ap.add_argument("--particles", type=int, default=1000)
    ap.add_argument("--strain", type=float, default=None, help="strain of each run (8; quick: 6)")
    ap.add_argument("--from", dest="start", type=float, default=3.0, help="strain where averages start")
    ap.add_argument("--pressure", type=float, default=1e-3)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", default=None,
                    help="default validation/lammps/last (hertz_mindlin: validation/hertz/last)")
    ap.add_argument("--rodflow", default=os.environ.get("RODFLOW"))
    ap.add_argument("--lmp", default=os.environ.get("LMP", shutil.which("lmp") or "lmp"))
    ap.add_argument("--mpich-lib", default=os.environ.get("MPICH_LIB"),
                    help="a folder holding libmpi.so.12 (made if absent and libmpich.so.12 exists)")
    ap.add_argument("--write-reference", default=None)
    ap.add_argument("--keep", action="store_true", help="keep the work directories")
    ap.add_argument("--inertial", type=float, action="append",
                    help="only the cases at this I (repeatable)")
    ap.add_argument("--friction", type=float, action="append",
                    help="only the cases at this mu_p (repeatable)")
    ap.add_argument("--cached-only", action="store_true",
                    help="run nothing: tables and reference from the cases already in DIR/cases")
    ap.add_argument("--law", choices=("linear", "hertz_mindlin"), default="linear",
                    help="the contact law (hertz_mindlin: LAMMPS's hertz/material with "
                         "tangential mindlin, its own suite of 4 cases)")
    ap.add_argument("--youngs", type=float, default=100.0, help="hertz_mindlin: E (k/d units)")
    ap.add_argument("--poisson", type=float, default=0.3, help="hertz_mindlin: nu")
    ap.add_argument("--tangential-damping", type=float, default=1.0,
                    help="hertz_mindlin: x_t, the tangential dashpot over the normal one")
    args = ap.parse_args()
    if args.out is None:
        sub = "hertz" if args.law == "hertz_mindlin" else "lammps"
        args.out = os.path.join(ROOT, "validation", sub, "last")
    if args.quick and args.law != "linear":
        ap.error("--quick is the linear law's suite")
    args.seeds = args.seeds or (1 if args.quick else 3)
    args.strain = args.strain or (6.0 if args.quick else 8.0)
    if not args.rodflow:
        subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
        args.rodflow = os.path.join(ROOT, "target", "release", "rodflow")
    if args.mpich_lib is None and os.path.exists("/usr/lib/x86_64-linux-gnu/libmpich.so.12"):
        args.mpich_lib = os.path.join(tempfile.gettempdir(), "rodflow-mpich-link")
        os.makedirs(args.mpich_lib, exist_ok=True)
        link = os.path.join(args.mpich_lib, "libmpi.so.12")
        if not os.path.exists(link):
            os.symlink("/usr/lib/x86_64-linux-gnu/libmpich.so.12", link)
    suite = HERTZ if args.law == "hertz_mindlin" else QUICK if args.quick else FULL
    if args.inertial:
        suite = [(mu, i) for (mu, i) in suite if any(math.isclose(i, x) for x in args.inertial)]
    if args.friction:
        suite = [(mu, i) for (mu, i) in suite if any(math.isclose(mu, x) for x in args.friction)]
    cases = [(mu, i, s) for (mu, i) in suite for s in range(1, args.seeds + 1)]
    # Cheapest (highest I) first: a suite stopped part-way has whole cases.
    cases.sort(key=lambda c: (-c[1], c[0], c[2]))
    if args.cached_only:
        cases = [c for c in cases if os.path.exists(cache_path(args, c))]
    print(f"{len(cases)} cases of {args.particles} spheres, strain {args.strain}, "
          f"averaged from {args.start}, {args.jobs} at a time", file=sys.stderr)
    results = []
    os.makedirs(args.out, exist_ok=True)
    with cf.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        for case, ours, theirs in pool.map(lambda c: one_case(args, c), cases):
            results.append((case, ours, theirs))
            print(f"  mu_p {case[0]:g} I {case[1]:g} seed {case[2]}: mu {ours['mu'][0]:.4f} "
                  f"(rodflow) vs {theirs['mu'][0]:.4f} (LAMMPS)", file=sys.stderr)
    with open(os.path.join(args.out, "runs.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["mu_p", "I", "seed", "code", "quantity", "mean", "stderr"])
        for (mu_p, inertial, seed), ours, theirs in sorted(results):
            for code, est in (("rodflow", ours), ("lammps", theirs)):
                for q in QUANTITIES:
                    if q in est:
                        w.writerow([mu_p, inertial, seed, code, q, repr(est[q][0]), repr(est[q][1])])
    text = table(results)
    with open(os.path.join(args.out, "table.md"), "w") as f:
        f.write(text)
    if args.write_reference:
        with open(args.write_reference, "w", newline="") as f:
            w = csv.writer(f)
            law = [] if args.law == "linear" else ["law", "youngs_modulus", "poisson_ratio",
                                                    "tangential_damping"]
            w.writerow(["particles", "strain", "from", "mu_p", "I", "seed", "quantity", "mean",
                        "stderr"] + law)
            extra = [] if args.law == "linear" else [args.law, args.youngs, args.poisson,
                                                     args.tangential_damping]
            for (mu_p, inertial, seed), _, theirs in sorted(results):
                for q in QUANTITIES:
                    if q in theirs:
                        w.writerow([args.particles, args.strain, args.start, mu_p, inertial, seed, q,
                                    repr(theirs[q][0]), repr(theirs[q][1])] + extra)
    print(text)


if __name__ == "__main__":
    main()
