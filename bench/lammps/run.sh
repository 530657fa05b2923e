#!/usr/bin/env bash
# rodflow against LAMMPS on the same sheared frictional sphere packing, one
# thread each, in one invocation; prints both costs per particle-step and
# their ratio (medians of REPEATS runs).
#
#   bench/lammps/run.sh [N] [STEPS] [REPEATS]      defaults: 1000 5000 3
#
# rodflow prepares the packing (compression, then shear), writes it as a
# LAMMPS data file with the same parameters (bench/lammps/shear.in reads
# them) and times itself; LAMMPS then shears the same packing for the same
# number of steps, with and without a y barostat. Installs Debian's lammps
# package when `lmp` is missing.
set -euo pipefail
N=${1:-1000}
STEPS=${2:-5000}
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
(cd "$root" && cargo build --release --quiet)
rodflow="$root/target/release/rodflow"

median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }

echo "workload: $N spheres, polydispersity 0.1, mu_p = 0.4, e = 0.5, I = 0.1, p_y = 1e-3, $STEPS steps, 1 thread" >&2
"$rodflow" bench --particles "$N" --aspect-ratio 1 --friction 0.4 --steps "$STEPS" \
  --threads 1 --repeats "$REPEATS" --json --lammps-data "$work/packing.data" > "$work/rodflow.json"
ours=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['microseconds_per_particle_step'])" "$work/rodflow.json")

lammps_cost() { # barostat flag -> median microseconds per particle-step
  for _ in $(seq "$REPEATS"); do
    OMP_NUM_THREADS=1 lmp -nocite -log none -screen "$work/lmp.out" -in "$here/shear.in" \
      -var data "$work/packing.data" -var params "$work/packing.params" \
      -var steps "$STEPS" -var barostat "$1" > /dev/null
    # "Loop time of T on 1 procs for S steps with N atoms"
    awk -v n="$N" -v s="$STEPS" '/^Loop time of/ {print $4 / (n * s) * 1e6}' "$work/lmp.out" | tail -1
  done | median
}
plain=$(lammps_cost 0)
baro=$(lammps_cost 1)

printf '%-44s %10s\n' "cost per particle-step (us)" "median"
printf '%-44s %10.4f\n' "rodflow (y barostat, 1 thread)" "$ours"
printf '%-44s %10.4f\n' "LAMMPS gran/hooke/history (1 thread)" "$plain"
printf '%-44s %10.4f\n' "LAMMPS + fix nph/sphere y (1 thread)" "$baro"
python3 - "$ours" "$plain" "$baro" <<'PY'
import sys
ours, plain, baro = map(float, sys.argv[1:])
print(f"ratio rodflow / LAMMPS: {ours / plain:.3f} (no barostat), {ours / baro:.3f} (y barostat); target <= 0.5")
PY
