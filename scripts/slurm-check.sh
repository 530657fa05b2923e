#!/usr/bin/env bash
# The cluster examples under a real Slurm: starts a private single-node
# Slurm (Debian's slurm-wlm: munged, slurmctld, slurmd, configured in a
# temporary directory), then submits examples/cluster/slurm-array.sh
# (3 tasks; once more with a SIGTERM to a task and a resubmission) and,
# when rodflow is built with MPI, examples/cluster/slurm-mpi.sh (2 ranks
# through srun --mpi=pmix), and compares each sweep's runs.csv with a
# single process's. Needs root (it starts the daemons). Run after a build:
#
#   scripts/slurm-check.sh                 # RODFLOW=path/to/rodflow to pick the binary
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD
RODFLOW=${RODFLOW:-$repo/target/release/rodflow}
[ -x "$RODFLOW" ] || { echo "no rodflow binary at $RODFLOW: build first" >&2; exit 1; }
[ "$(id -u)" = 0 ] || { echo "slurm-check needs root (it starts munged, slurmctld, slurmd)" >&2; exit 1; }
if ! command -v slurmctld >/dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm >/dev/null
fi

work=$(mktemp -d)
host=$(hostname)
cleanup() {
    [ -f "$work/slurmd.pid" ] && kill "$(cat "$work/slurmd.pid")" 2>/dev/null || true
    [ -f "$work/slurmctld.pid" ] && kill "$(cat "$work/slurmctld.pid")" 2>/dev/null || true
}
trap cleanup EXIT
mkdir -p "$work/ctld" "$work/d" /run/munge
cat > "$work/slurm.conf" <<CONF
ClusterName=check
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$work/ctld
SlurmdSpoolDir=$work/d
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
NodeName=$host CPUs=$(nproc) RealMemory=2000 State=UNKNOWN
PartitionName=check Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
pgrep -x munged >/dev/null || munged --force 2>/dev/null
if pgrep -r R,S,D -x slurmctld >/dev/null || pgrep -r R,S,D -x slurmd >/dev/null; then
    echo "a Slurm daemon runs already on this machine: stop it first (this check starts its own)" >&2
    exit 1
fi
slurmctld
slurmd
for _ in $(seq 60); do
    sinfo -h -o %t 2>/dev/null | grep -q idle && break
    sleep 0.5
done
sinfo -h -o %t | grep -q idle || { echo "slurm did not come up"; cat "$work"/*.log; exit 1; }
echo "slurm: single node $host up"

cat > "$work/grid.toml" <<'SPEC'
[sweep]
threads_per_run = 1
[sweep.vary]
particles.aspect_ratio = [1.0, 2.0]
shear.inertial_number = [0.1, 0.2, 0.3]
[particles]
count = 300
[run]
strain = 4.0
[checkpoint]
every_steps = 300
wall_minutes = 0
[trajectory]
enabled = false
[deformation]
region_fraction = 0.5
[velocity]
acf_window = 0.3
SPEC
cd "$work"
"$RODFLOW" sweep grid.toml --out reference --quiet >/dev/null 2>&1
same() {
    cmp -s reference/runs.csv "$1/runs.csv" || { echo "FAIL: $1/runs.csv differs"; diff reference/runs.csv "$1/runs.csv" | head; exit 1; }
    echo "ok: $1/runs.csv is byte-identical to a single process's"
}
submit() { sbatch --parsable --export=ALL,SWEEP=grid.toml,OUT="$1",RODFLOW="$RODFLOW" "${@:2}"; }
# (sbatch --wait polls with a growing back-off: this is quicker.)
wait_for() { while squeue -h -j "$1" 2>/dev/null | grep -q .; do sleep 0.2; done; }

wait_for "$(submit array --array=0-2 "$repo/examples/cluster/slurm-array.sh")"
grep -q "from SLURM_ARRAY_TASK_\*" rodflow-sweep-*_2.log
same array

# The end of an allocation: SIGTERM to a task's batch shell, then resubmit.
job=$(submit stopped --array=0-1 "$repo/examples/cluster/slurm-array.sh")
for _ in $(seq 200); do
    ls stopped/runs/*/checkpoints/*.ckpt >/dev/null 2>&1 && break
    sleep 0.1
done
scancel -b -s TERM "$job"
wait_for "$job"
grep -q "interrupted: every running run wrote a checkpoint" rodflow-sweep-"$job"_*.log
echo "ok: SIGTERM checkpointed the running runs"
wait_for "$(submit stopped --array=0-1 "$repo/examples/cluster/slurm-array.sh")"
same stopped

if ldd "$RODFLOW" | grep -q libmpi; then
    job=$(submit mpi --ntasks=2 "$repo/examples/cluster/slurm-mpi.sh")
    wait_for "$job"
    grep -q "handed out over MPI by rank 0" rodflow-mpi-"$job".log
    same mpi
else
    echo "skipped: $RODFLOW is built without MPI (cargo build --release --features mpi)"
fi
echo "slurm-check: all passed"
