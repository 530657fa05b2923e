#!/usr/bin/env bash
# rodflow against LAMMPS on the same sheared frictional packing, one thread
# each, in one invocation; prints both costs per particle-step and their
# ratios. The codes are timed in REPEATS alternated rounds (each round times
# every code once), so that a slow spell of the machine hits all of them
# alike; the ratios are of the minima over the rounds (the quiet machine),
# with those of the medians beside them.
#
#   bench/lammps/run.sh [N] [STEPS] [REPEATS]        spheres; defaults 1000 5000 3
#   bench/lammps/run.sh rods [N] [STEPS] [REPEATS]   rods;    defaults 1000 1000 3
#
# Spheres: rodflow prepares the packing (compression, then shear), writes it
# as a LAMMPS data file with the same parameters (bench/lammps/shear.in reads
# them) and times itself; LAMMPS then shears the same packing for the same
# number of steps, with and without a y barostat.
#
# Rods (alpha = 2, mu_p = 0.4): `rodflow run` prepares and shears the
# packing (to strain RODS_STRAIN, default 0.5) into the work directory;
# bench/lammps/rods.py turns its last trajectory frame into a LAMMPS BODY
# data file (atom_style body rounded/polyhedron) plus the model's variables;
# LAMMPS times STEPS steps of it with bench/lammps/rods.in (fix nve/body,
# constant volume: see rods.in for what differs from rodflow's model, in
# particular the contacts that LAMMPS's pair style does not see), and
# `rodflow bench --state` times the same checkpointed state (y barostat).
# Needs python3 with numpy and gsd.
#
# RODFLOW=/path/to/rodflow uses that binary and skips the cargo build.
# Installs Debian's lammps package when `lmp` is missing.
set -euo pipefail
mode=spheres
if [ "${1:-}" = rods ]; then
  mode=rods
  shift
fi
N=${1:-1000}
if [ "$mode" = rods ]; then STEPS=${2:-1000}; else STEPS=${2:-5000}; fi
REPEATS=${3:-3}
here="$(cd "$(dirname "$0")" && pwd)"
root="$here/../.."
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

if ! command -v lmp > /dev/null; then
  echo "installing Debian's lammps package" >&2
  if [ "$(id -u)" = 0 ]; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q lammps > "$work/apt.log"
  else
    sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -q lammps > "$work/apt.log"
  fi
fi
if [ -n "${RODFLOW:-}" ]; then
  rodflow="$RODFLOW"
else
  (cd "$root" && cargo build --release --quiet)
  rodflow="$root/target/release/rodflow"
fi

# The timing table: a header, then "LABEL FILE" pairs, one row each with the
# minimum and median of the numbers in FILE.
table() {
  printf '%-44s %10s %10s   (%s alternated rounds)\n' "$1" "min" "median" "$REPEATS"
  shift
  while [ $# -gt 0 ]; do
    sort -g "$2" | awk -v l="$1" '{a[NR]=$1} END {printf "%-44s %10.4f %10.4f\n", l, a[1], a[int((NR+1)/2)]}'
    shift 2
  done
}
# Python: minimum and (lower) median of the rounds in a file, as the table.
rounds_py='
import sys
def rounds(path):
    v = sorted(float(x) for x in open(path))
    return v[0], v[(len(v) - 1) // 2]
'
json_cost() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['microseconds_per_particle_step'])" "$1"; }
# "Loop time of T on 1 procs for S steps with N atoms" -> microseconds per particle-step
loop_cost() { awk -v n="$N" -v s="$STEPS" '/^Loop time of/ {print $4 / (n * s) * 1e6}' "$1" | tail -1; }

if [ "$mode" = rods ]; then
  strain=${RODS_STRAIN:-0.5}
  echo "workload: $N rods, alpha = 2, polydispersity 0.1, mu_p = 0.4, e = 0.5, I = 0.1, p_y = 1e-3, $STEPS steps, 1 thread" >&2
  "$rodflow" run --out "$work/rods" --quiet \
    --set particles.count="$N" --set particles.aspect_ratio=2 --set contact.friction=0.4 \
    --set run.strain="$strain" --set run.threads=1 \
    --set trajectory.enabled=true --set trajectory.every_strain="$strain" > "$work/run.log" 2>&1 \
    || { cat "$work/run.log" >&2; exit 1; }
  python3 "$here/rods.py" "$work/rods/trajectory.gsd" "$work/rods.data" "$work/rods.params"
  # The same N of spheres, sheared as far, for the cost of rods relative to
  # our own spheres.
  "$rodflow" run --out "$work/spheres" --quiet \
    --set particles.count="$N" --set particles.aspect_ratio=1 --set contact.friction=0.4 \
    --set run.strain="$strain" --set run.threads=1 --set trajectory.enabled=false \
    > "$work/run-spheres.log" 2>&1 || { cat "$work/run-spheres.log" >&2; exit 1; }
  : > "$work/ours.t"; : > "$work/spheres.t"; : > "$work/lammps.t"
  for _ in $(seq "$REPEATS"); do
    "$rodflow" bench --state "$work/rods" --steps "$STEPS" --threads 1 --repeats 1 \
      --json > "$work/rodflow.json" 2> "$work/bench.log" || { cat "$work/bench.log" >&2; exit 1; }
    json_cost "$work/rodflow.json" >> "$work/ours.t"
    "$rodflow" bench --state "$work/spheres" --steps 3000 --threads 1 --repeats 1 \
      --json > "$work/spheres.json" 2>> "$work/bench.log" || { cat "$work/bench.log" >&2; exit 1; }
    json_cost "$work/spheres.json" >> "$work/spheres.t"
    OMP_NUM_THREADS=1 lmp -nocite -log none -screen "$work/lmp.out" -in "$here/rods.in" \
      -var data "$work/rods.data" -var params "$work/rods.params" -var steps "$STEPS" > /dev/null
    loop_cost "$work/lmp.out" >> "$work/lammps.t"
  done
  # Sanity: the thermo lines of the last LAMMPS run (atoms, L_y, tilt, virial p_yy, sigma_xy, pe).
  awk '/^ *Step/ {on=1} /^Loop time/ {on=0} on' "$work/lmp.out" | sed 's/^/  LAMMPS: /' >&2
  table "cost per rod-step (us)" "rodflow (y barostat, 1 thread)" "$work/ours.t" \
    "rodflow spheres, same N (1 thread)" "$work/spheres.t" \
    "LAMMPS BODY rounded/polyhedron (1 thread)" "$work/lammps.t"
  python3 -c "$rounds_py"'
(ours, om), (spheres, sm), (lammps, lm) = map(rounds, sys.argv[1:])
print(f"rods / own spheres cost: {ours / spheres:.2f} from the minima, {om / sm:.2f} from the medians (target <= 1.5)")
print(f"rodflow rate / LAMMPS BODY rate: {lammps / ours:.2f} ({lm / om:.2f} from the medians; LAMMPS at constant volume; its pair style misses cap contacts)")
' "$work/ours.t" "$work/spheres.t" "$work/lammps.t"
  exit 0
fi

echo "workload: $N spheres, polydispersity 0.1, mu_p = 0.4, e = 0.5, I = 0.1, p_y = 1e-3, $STEPS steps, 1 thread" >&2
lammps_once() { # barostat flag -> microseconds per particle-step of one LAMMPS run
  OMP_NUM_THREADS=1 lmp -nocite -log none -screen "$work/lmp.out" -in "$here/shear.in" \
    -var data "$work/packing.data" -var params "$work/packing.params" \
    -var steps "$STEPS" -var barostat "$1" > /dev/null
  loop_cost "$work/lmp.out"
}
: > "$work/ours.t"; : > "$work/plain"; : > "$work/baro"
for _ in $(seq "$REPEATS"); do
  # The preparation is deterministic: every round times the same packing,
  # and writes the same data file for LAMMPS.
  "$rodflow" bench --particles "$N" --aspect-ratio 1 --friction 0.4 --steps "$STEPS" \
    --threads 1 --repeats 1 --json --lammps-data "$work/packing.data" > "$work/rodflow.json"
  json_cost "$work/rodflow.json" >> "$work/ours.t"
  lammps_once 0 >> "$work/plain"
  lammps_once 1 >> "$work/baro"
done
table "cost per particle-step (us)" "rodflow (y barostat, 1 thread)" "$work/ours.t" \
  "LAMMPS gran/hooke/history (1 thread)" "$work/plain" \
  "LAMMPS + fix nph/sphere y (1 thread)" "$work/baro"
python3 -c "$rounds_py"'
(ours, om), (plain, pm), (baro, bm) = map(rounds, sys.argv[1:])
print(f"rodflow rate / LAMMPS rate: {plain / ours:.2f} (LAMMPS without barostat), {baro / ours:.2f} (LAMMPS with nph/sphere y) from the minima; "
      f"{pm / om:.2f}, {bm / om:.2f} from the medians; target >= 2")
' "$work/ours.t" "$work/plain" "$work/baro"
