#!/usr/bin/env bash
# Thread and size scaling of rods (alpha = 2, mu_p = 0.4, I = 0.1), in one
# invocation: prepares steady packings of 1e3, 1e4 and LARGE grains with
# `rodflow run`, times each with `rodflow bench --state` on 1 and 2 threads
# in REPEATS alternated rounds (minimum and median of each), and prints the
# two ratios of BENCHMARKS.md:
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

once() { # N threads -> microseconds per particle-step of one timing
  local n=$1 t=$2 steps=3000
  [ "$n" -ge 10000 ] && steps=1000
  [ "$n" -ge 100000 ] && steps=200
  "$rodflow" bench --state "$(packing "$n")" --steps "$steps" --threads "$t" \
    --repeats 1 --json 2> /dev/null |
    python3 -c "import json,sys; print(json.load(sys.stdin)['microseconds_per_particle_step'])"
}

# Rounds: each times every configuration once, so that a slow spell of the
# machine hits all of them alike; each configuration's minimum over the
# rounds is its cost on the quiet machine, the median says how noisy it was.
for n in 1000 10000 "$LARGE"; do packing "$n" > /dev/null; done
: > "$work/times"
for round in $(seq "$REPEATS"); do
  for cfg in "1000 1" "10000 1" "10000 2" "$LARGE 1"; do
    # shellcheck disable=SC2086
    echo "$cfg $(once $cfg)" >> "$work/times"
  done
done
python3 - "$work/times" "$LARGE" <<'PY'
import statistics, sys
times = {}
for line in open(sys.argv[1]):
    n, t, c = line.split()
    times.setdefault((int(n), int(t)), []).append(float(c))
large = int(sys.argv[2])
rows = [(1000, 1), (10000, 1), (10000, 2), (large, 1)]
print(f"{'rods alpha = 2, cost (us)':<36} {'min':>8} {'median':>8}   ({len(times[rows[0]])} alternated rounds)")
for n, t in rows:
    v = times[(n, t)]
    print(f"{f'N = {n}, {t} thread' + ('s' if t > 1 else ''):<36} {min(v):8.4f} {statistics.median(v):8.4f}")
m = {k: min(v) for k, v in times.items()}
md = {k: statistics.median(v) for k, v in times.items()}
print(f"2 threads / 1 thread at N = 1e4 (rate): {m[(10000, 1)] / m[(10000, 2)]:.2f} from the minima, "
      f"{md[(10000, 1)] / md[(10000, 2)]:.2f} from the medians (target >= 1.85)")
print(f"1-thread cost at N = {large} / at 1e3: {m[(large, 1)] / m[(1000, 1)]:.2f} from the minima, "
      f"{md[(large, 1)] / md[(1000, 1)]:.2f} from the medians (target <= 1.15)")
PY
