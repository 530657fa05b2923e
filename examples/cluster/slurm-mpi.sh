#!/usr/bin/env bash
# A rodflow sweep as one MPI job: rank 0 hands the runs out, longest first,
# to the ranks as they become free (itself included); each rank runs one
# run at a time with the sweep file's threads_per_run threads.
#
# Needs rodflow built with MPI:  cargo install --path . --features mpi
# (Debian/Ubuntu: apt-get install libopenmpi-dev clang libclang-dev), and the
# same MPI at run time (module load openmpi, on most clusters).
#
#   sbatch examples/cluster/slurm-mpi.sh
#   SWEEP=my-sweep.toml OUT=/scratch/$USER/my-sweep sbatch --ntasks=128 examples/cluster/slurm-mpi.sh
#
# Resuming: at the end of the allocation Slurm sends SIGTERM; every rank
# checkpoints its run and exits (130, and mpirun with it). Submit the same
# script again: the runs go on from their checkpoints. Job arrays
# (slurm-array.sh), MPI jobs and plain `rodflow sweep` workers can share
# one sweep directory: runs are claimed one by one, never run twice.
#
# Following it: `rodflow sweep "$OUT" --status`.
# Collecting the results: `rodflow fit "$OUT" && rodflow plot "$OUT"`.
#
#SBATCH --job-name=rodflow-mpi
#SBATCH --ntasks=32
#SBATCH --cpus-per-task=1
#SBATCH --mem-per-cpu=1G
#SBATCH --time=24:00:00
# SIGTERM to the launcher (through exec), which passes it to every rank,
# 120 s before the time limit:
#SBATCH --signal=B:TERM@120
#SBATCH --output=rodflow-mpi-%j.log

set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
SWEEP=${SWEEP:-examples/paper-sweep.toml}
OUT=${OUT:-sweeps/$(basename "$SWEEP" .toml)}
RODFLOW=${RODFLOW:-rodflow}
# srun starts the ranks through Slurm's PMIx plugin (`srun --mpi=list`
# shows what your Slurm has; SRUN_MPI=--mpi=pmi2, say, picks another). With
# no MPI plugin the ranks would not see each other: each would work as an
# independent worker (claims keep that correct, just without rank 0's
# longest-first dispatch). mpirun works inside the allocation as well:
#   mpirun -n "$SLURM_NTASKS" "$RODFLOW" sweep "$SWEEP" --out "$OUT"
LAUNCH=${LAUNCH:-srun}
if [ "$LAUNCH" = srun ]; then
    exec srun ${SRUN_MPI:---mpi=pmix} "$RODFLOW" sweep "$SWEEP" --out "$OUT"
else
    exec mpirun -n "${SLURM_NTASKS:-2}" ${MPIRUN_FLAGS:-} "$RODFLOW" sweep "$SWEEP" --out "$OUT"
fi
