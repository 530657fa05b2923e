#!/usr/bin/env python3
"""A rodflow trajectory frame as a LAMMPS data file of BODY rods.

    python3 bench/lammps/rods.py RUN_DIR/trajectory.gsd OUT.data [OUT.params]
        [--frame -1] [--dt DT] [--erate GAMMA_DOT]

Writes OUT.data for `atom_style body rounded/polyhedron` (bench/lammps/rods.in
reads it) and, optionally, OUT.params: the LAMMPS variables of the same model
(`variable NAME index VALUE`, so that `-var NAME VALUE` on the lmp command
line still wins), taken from RUN_DIR/summary.json (run.dt, run.shear_rate)
and RUN_DIR/config.toml next to the trajectory.

The frame (HOOMD schema as written by src/io/trajectory.rs): box
[L_x, L_y, L_z, xy, 0, 0] centred on the origin with the dimensionless tilt
xy (the x shift of the image above is xy L_y, the Lees-Edwards offset);
positions wrapped so that x - xy y lies in [-L_x/2, L_x/2); orientation
(w, x, y, z) taking the body z axis to the rod axis; one ConvexPolyhedron
type per size bin with vertices (0, 0, +-h) and rounding_radius R, where
h / R = alpha - 1 for every bin; each particle's true diameter 2 R in
particles/diameter; mass, body-frame moments of inertia (I_perp, I_perp,
I_par); lab-frame velocities and world-frame angular velocities (log).

Each rod becomes a body with 2 vertices at +-h_i a_i (h_i = R_i (alpha - 1),
a_i the rod axis) and rounded diameter 2 R_i, its inertia tensor in the box
frame I_perp (1 - a a^T) + I_par a a^T, its velocity, and its angular
momentum I omega (the Velocities section of atom_style body).

The Bodies entry of a rod (LAMMPS doc/src/Howto_body.rst, rounded/polyhedron,
and BodyRoundedPolyhedron::data_body): "ID 3 13", then the integers "2 1 0"
(vertices, edges, faces; edges and faces are ignored for 2 vertices), then
13 doubles: ixx iyy izz ixy ixz iyz, the 2 vertex displacements from the
centre of mass in box axes, the rounded diameter.
"""

import argparse
import json
import math
import os
import sys

import numpy as np


def rotate(q, v):
    """Rotate the vectors v (n, 3) by the unit quaternions q (n, 4) = (w, x, y, z)."""
    w = q[:, :1]
    u = q[:, 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def damping_per_sqrt_mass(k, e):
    """rodflow's b / sqrt(m_eff) = 2 sqrt(k) (-ln e) / sqrt(pi^2 + ln^2 e)."""
    ln_e = math.log(e)
    return 2.0 * math.sqrt(k) * (-ln_e) / math.sqrt(math.pi**2 + ln_e**2)


def read_frame(path, index):
    import gsd.hoomd

    with gsd.hoomd.open(path, "r") as traj:
        frame = traj[index]
        first = traj[0]
    p = frame.particles
    # Constant data (types, shapes, masses, ...) are only in frame 0; the gsd
    # reader falls back to frame 0 for chunks a frame lacks, but be explicit.
    def const(name):
        value = getattr(p, name)
        return value if value is not None else getattr(first.particles, name)

    shapes = const("type_shapes")
    ratios = []
    for s in shapes:
        if s.get("type") != "ConvexPolyhedron" or len(s["vertices"]) != 2:
            sys.exit(f"rods.py: type shape {s} is not a rod (2-vertex ConvexPolyhedron)")
        h = max(abs(v[2]) for v in s["vertices"])
        ratios.append(h / s["rounding_radius"])
    if max(ratios) - min(ratios) > 1e-5 * max(ratios):
        sys.exit(f"rods.py: the bins do not share one aspect ratio: {ratios}")
    log = frame.log or {}
    omega = log.get("particles/angular_velocity")
    return {
        "box": np.asarray(frame.configuration.box, dtype=float),
        "step": int(frame.configuration.step),
        "n": int(p.N),
        "pos": np.asarray(p.position, dtype=float),
        "q": np.asarray(p.orientation, dtype=float),
        "vel": np.asarray(p.velocity, dtype=float) if p.velocity is not None else None,
        "omega": np.asarray(omega, dtype=float) if omega is not None else None,
        "typeid": np.asarray(const("typeid"), dtype=int),
        "ntypes": len(const("types")),
        "diameter": np.asarray(const("diameter"), dtype=float),
        "mass": np.asarray(const("mass"), dtype=float),
        "inertia": np.asarray(const("moment_inertia"), dtype=float),
        "h_over_r": float(np.mean(ratios)),
    }


def write_data(f, path, source):
    n = f["n"]
    lx, ly, lz, xy_h = f["box"][:4]
    tilt = xy_h * ly  # LAMMPS tilt factor is a length
    q = f["q"] / np.linalg.norm(f["q"], axis=1, keepdims=True)
    axis = rotate(q, np.tile([0.0, 0.0, 1.0], (n, 1)))
    radius = 0.5 * f["diameter"]
    half = radius * f["h_over_r"]
    iperp, ipar = f["inertia"][:, 0], f["inertia"][:, 2]
    eye = np.eye(3)
    aa = axis[:, :, None] * axis[:, None, :]
    tensor = iperp[:, None, None] * (eye - aa) + ipar[:, None, None] * aa
    fmt = lambda xs: " ".join(f"{x:.10g}" for x in xs)
    with open(path, "w") as out:
        out.write(
            f"LAMMPS BODY rods from {source} (rodflow shear step {f['step']}, "
            f"alpha = {1.0 + f['h_over_r']:.6g})\n\n"
        )
        out.write(f"{n} atoms\n{n} bodies\n{f['ntypes']} atom types\n\n")
        # Origin (xlo, ylo, zlo) = the lower corner of the tilted cell: at
        # y = -L_y/2, x - xy y in [-L_x/2, L_x/2) means x in [-L_x/2 - tilt/2, ...).
        out.write(f"{-0.5 * lx - 0.5 * tilt:.12g} {0.5 * lx - 0.5 * tilt:.12g} xlo xhi\n")
        out.write(f"{-0.5 * ly:.12g} {0.5 * ly:.12g} ylo yhi\n")
        out.write(f"{-0.5 * lz:.12g} {0.5 * lz:.12g} zlo zhi\n")
        out.write(f"{tilt:.12g} 0 0 xy xz yz\n\n")
        # atom_style body: atom-ID atom-type bodyflag mass x y z
        out.write("Atoms # body\n\n")
        for i in range(n):
            out.write(f"{i + 1} {f['typeid'][i] + 1} 1 {f['mass'][i]:.10g} {fmt(f['pos'][i])}\n")
        if f["vel"] is not None:
            # atom_style body: atom-ID vx vy vz lx ly lz (angular momentum)
            if f["omega"] is not None:
                a_dot_w = np.einsum("ij,ij->i", axis, f["omega"])
                angmom = iperp[:, None] * f["omega"] + (ipar - iperp)[:, None] * a_dot_w[:, None] * axis
            else:
                angmom = np.zeros((n, 3))
            out.write("\nVelocities\n\n")
            for i in range(n):
                out.write(f"{i + 1} {fmt(f['vel'][i])} {fmt(angmom[i])}\n")
        out.write("\nBodies\n\n")
        for i in range(n):
            t = tensor[i]
            v = half[i] * axis[i]
            out.write(f"{i + 1} 3 13\n2 1 0\n")
            out.write(fmt([t[0, 0], t[1, 1], t[2, 2], t[0, 1], t[0, 2], t[1, 2]]) + "\n")
            out.write(fmt(v) + "\n" + fmt(-v) + "\n")
            out.write(f"{f['diameter'][i]:.10g}\n")
    return {"dmax": float(f["diameter"].max()), "hmax": float(half.max()), "mmean": float(f["mass"].mean())}


def write_params(path, run_dir, geometry, dt, erate):
    """The LAMMPS variables of rodflow's model, as far as the pair style has them."""
    cfg = {}
    toml_path = os.path.join(run_dir, "config.toml")
    if os.path.exists(toml_path):
        import tomllib

        with open(toml_path, "rb") as fh:
            cfg = tomllib.load(fh)
    summary = {}
    summary_path = os.path.join(run_dir, "summary.json")
    if os.path.exists(summary_path):
        with open(summary_path) as fh:
            summary = json.load(fh).get("run", {})
    contact = cfg.get("contact", {})
    shear = cfg.get("shear", {})
    k = float(contact.get("stiffness", 1.0))
    e = float(contact.get("restitution", 0.5))
    mu_p = float(contact.get("friction", 0.4))
    p_y = float(shear.get("pressure", 1e-3))
    d = float(cfg.get("particles", {}).get("diameter", 1.0))
    skin = float(cfg.get("neighbour", {}).get("skin", 0.2)) * d
    dt = dt if dt is not None else summary.get("dt")
    erate = erate if erate is not None else summary.get("shear_rate")
    if dt is None or erate is None:
        sys.exit(f"rods.py: no run.dt / run.shear_rate in {summary_path}: pass --dt and --erate")
    m_eff = 0.5 * geometry["mmean"]
    c = damping_per_sqrt_mass(k, e)
    cn = c * math.sqrt(m_eff)
    # No Coulomb friction in this pair style: a viscous tangential force
    # c_t v_t with c_t chosen to equal mu_p F at the typical contact force
    # F ~ p_y d^2 and sliding speed v ~ gamma_dot d.
    ct = mu_p * p_y * d / erate
    t_c = math.pi / math.sqrt(k / m_eff - (cn / (2.0 * m_eff)) ** 2)
    with open(path, "w") as out:
        out.write(f"# rodflow model of {run_dir} for bench/lammps/rods.in\n")
        out.write(f"variable dt index {dt!r}\n")
        out.write(f"variable erate index {erate!r}\n")
        out.write(f"variable kn index {k!r}\n")
        out.write(f"variable cn index {cn!r}   # b of the mean pair, m_eff = {m_eff:.6g}, e = {e}\n")
        out.write(f"variable ct index {ct!r}   # mu_p p_y d / gamma_dot, mu_p = {mu_p}\n")
        out.write(f"variable cutinner index {geometry['dmax']!r}   # largest rounded diameter\n")
        out.write(
            f"variable rc index {2.0 * geometry['hmax'] + geometry['dmax']!r}   # largest contact distance of two centres\n"
        )
        out.write(f"variable skin index {skin!r}\n")
        out.write(f"variable pyy index {p_y!r}\n")
        out.write(f"variable pdamp index {10.0 * t_c!r}\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("gsd")
    ap.add_argument("data")
    ap.add_argument("params", nargs="?")
    ap.add_argument("--frame", type=int, default=-1, help="frame index (default: the last)")
    ap.add_argument("--dt", type=float, help="time step (default: run.dt of summary.json)")
    ap.add_argument("--erate", type=float, help="shear rate (default: run.shear_rate of summary.json)")
    args = ap.parse_args()
    frame = read_frame(args.gsd, args.frame)
    geometry = write_data(frame, args.data, args.gsd)
    if args.params:
        write_params(args.params, os.path.dirname(os.path.abspath(args.gsd)), geometry, args.dt, args.erate)
    print(
        f"{frame['n']} rods, alpha = {1.0 + frame['h_over_r']:.4g}, shear step {frame['step']} -> {args.data}",
        file=sys.stderr,
    )


if __name__ == "__main__":
    main()
