#!/usr/bin/env bash
# Thread and size scaling of rods (alpha = 2, mu_p = 0.4, I = 0.1), in one
# invocation: prepares steady packings of 1e3, 1e4 and LARGE grains with
# `rodflow run`, times each with `rodflow bench --state` on 1 and 2 threads
# (medians of REPEATS), and prints the two ratios of BENCHMARKS.md:
#   2 threads / 1 thread at N = 1e4 (rate ratio; target >= 1.85)
#   1-thread cost at N = LARGE / at N = 1e3 (target <= 1.15)
#
#   bench/scaling.sh [LARGE] [REPEATS]     defaults 100000 3
#
# The 1e5 packing takes ~8 minutes to prepare on 2 cores (mostly the
# compression); LARGE = 10000 gives a quick look. Packings are kept in
# $RODFLOW_BENCH_DIR (default: a temporary directory) and reused when present.
# RODFLOW=/path/to/rodflow uses that binary and skips the cargo build.
set -euo pipefail
LARGE=${1:-100000}
REPEATS=${2:-3}
here="$(cd "$(dirname "$0")" && pwd)"
root="$here/.."
if [ -n "${RODFLOW_BENCH_DIR:-}" ]; then
  work="$RODFLOW_BENCH_DIR"
  mkdir -p "$work"
else
  work="$(mktemp -d)"
  trap 'rm -rf "$work"' EXIT
fi
if [ -n "${RODFLOW:-}" ]; then
  rodflow="$RODFLOW"
else
  (cd "$root" && cargo build --release --quiet)
  rodflow="$root/target/release/rodflow"
fi

packing() { # N -> run directory with a steady sheared packing
  local n=$1 dir="$work/rods-$1"
  # Long enough to shear past the start-up at 1e3; shorter for larger N
  # (the compression dominates; the structure at strain 0.005 is already
  # that of a sheared packing for timing purposes).
  local strain=0.5
  [ "$n" -ge 10000 ] && strain=0.05
  [ "$n" -ge 100000 ] && strain=0.005
  if [ ! -d "$dir/checkpoints" ]; then
    echo "preparing $n rods (strain $strain)" >&2
    "$rodflow" run --out "$dir" --quiet --set particles.count="$n" \
      --set particles.aspect_ratio=2 --set contact.friction=0.4 \
      --set run.strain="$strain" --set trajectory.enabled=false > "$work/run-$n.log" 2>&1 \
      || { cat "$work/run-$n.log" >&2; exit 1; }
  fi
  echo "$dir"
}

cost() { # N threads -> microseconds per particle-step (median of REPEATS)
  local n=$1 t=$2 steps=3000
  [ "$n" -ge 10000 ] && steps=1000
  [ "$n" -ge 100000 ] && steps=200
  "$rodflow" bench --state "$(packing "$n")" --steps "$steps" --threads "$t" \
    --repeats "$REPEATS" --json 2> /dev/null |
    python3 -c "import json,sys; print(json.load(sys.stdin)['microseconds_per_particle_step'])"
}

c3_1=$(cost 1000 1)
c4_1=$(cost 10000 1)
c4_2=$(cost 10000 2)
cl_1=$(cost "$LARGE" 1)
printf '%-36s %10s\n' "rods alpha = 2, cost (us)" "median"
printf '%-36s %10.4f\n' "N = 1000, 1 thread" "$c3_1"
printf '%-36s %10.4f\n' "N = 10000, 1 thread" "$c4_1"
printf '%-36s %10.4f\n' "N = 10000, 2 threads" "$c4_2"
printf '%-36s %10.4f\n' "N = $LARGE, 1 thread" "$cl_1"
python3 - "$c3_1" "$c4_1" "$c4_2" "$cl_1" "$LARGE" <<'PY'
import sys
c3, c4, c4_2, cl = map(float, sys.argv[1:5])
print(f"2 threads / 1 thread at N = 1e4 (rate): {c4 / c4_2:.2f} (target >= 1.85)")
print(f"1-thread cost at N = {sys.argv[5]} / at 1e3: {cl / c3:.2f} (target <= 1.15)")
PY
