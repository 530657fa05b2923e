#!/usr/bin/env bash
# A rodflow sweep as a Slurm job array: each array task runs its shard of
# the grid (balanced by estimated cost) in one shared sweep directory.
#
#   sbatch examples/cluster/slurm-array.sh                # the paper's grid
#   SWEEP=my-sweep.toml OUT=/scratch/$USER/my-sweep sbatch examples/cluster/slurm-array.sh
#
# rodflow reads the shard from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT
# (0-based, --array=0-15 and --array=1-16 alike), so the same script serves any
# array size: change --array (and nothing else) to use more or fewer tasks.
#
# Resuming: when the allocation ends (time limit, preemption) Slurm sends
# SIGTERM: every running run writes a checkpoint and the task exits (130).
# Submit the same script again, with the same --array: each task skips what
# is done and resumes its runs from their checkpoints. A run whose worker
# was killed outright (SIGKILL, node failure) is taken over by the next
# worker once its claim is stale (--stale-after, 120 s by default).
#
# Following it: `rodflow sweep "$OUT" --status` (from any node, any time).
# Collecting the results, once every run is done (runs.csv is rebuilt by
# every task as its runs end):
#   rodflow fit "$OUT" && rodflow plot "$OUT"
#
#SBATCH --job-name=rodflow-sweep
#SBATCH --array=0-15
#SBATCH --cpus-per-task=1
#SBATCH --mem-per-cpu=1G
#SBATCH --time=24:00:00
# SIGTERM to the batch shell (rodflow, through exec) 120 s before the time
# limit: time for the checkpoints. (At the limit itself Slurm sends SIGTERM
# too, and SIGKILL KillWait seconds later, 30 by default.)
#SBATCH --signal=B:TERM@120
#SBATCH --output=rodflow-sweep-%A_%a.log

set -euo pipefail
# Under sbatch the script runs from a copy: name the files from the
# submission directory.
cd "${SLURM_SUBMIT_DIR:-.}"
SWEEP=${SWEEP:-examples/paper-sweep.toml}
OUT=${OUT:-sweeps/$(basename "$SWEEP" .toml)}
RODFLOW=${RODFLOW:-rodflow}

# One run at a time per task, with the sweep file's threads_per_run threads
# (ask for that many --cpus-per-task).
exec "$RODFLOW" sweep "$SWEEP" --out "$OUT" --jobs 1
