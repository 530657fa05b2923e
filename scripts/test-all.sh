#!/usr/bin/env bash
# Every test: the Rust unit and integration tests, the physics tests, the
# trajectory check against the `gsd` Python reader, and the MPI sweep test
# (`--features mpi`, when OpenMPI is installed).
#
#   scripts/test-all.sh            # what .ci/run runs
#
# Needs: python3 with the `gsd` package (`python3 -m pip install gsd`);
# for the MPI test, OpenMPI and libclang (Debian/Ubuntu:
# `apt-get install libopenmpi-dev openmpi-bin clang libclang-dev`).
set -euo pipefail
cd "$(dirname "$0")/.."

if ! python3 -c "import gsd" 2>/dev/null; then
    python3 -m pip install --quiet --disable-pip-version-check gsd
fi

features=()
if command -v mpirun >/dev/null && command -v mpicc >/dev/null \
    && { [ -n "${LIBCLANG_PATH:-}" ] || ls /usr/lib/llvm-*/lib/libclang*.so* >/dev/null 2>&1 \
         || ls /usr/lib/x86_64-linux-gnu/libclang*.so* >/dev/null 2>&1; }; then
    features=(--features mpi)
else
    echo "note: OpenMPI or libclang not found: testing without the mpi feature" \
         "(apt-get install libopenmpi-dev openmpi-bin clang libclang-dev for the MPI test)" >&2
fi

cargo test --release "${features[@]}"
