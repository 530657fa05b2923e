#!/usr/bin/env bash
# Every test: the Rust unit and integration tests, the physics tests, the
# trajectory check against the `gsd` Python reader, `rodflow validate
# --quick`, the Python bindings (built with maturin, tested with pytest
# against the command line), and the MPI sweep test (built with
# `--features mpi`, when OpenMPI is installed).
#
#   scripts/test-all.sh            # what .ci/run runs
#
# Needs: python3 with pip (it installs `gsd`, and for the bindings
# `maturin`, `pytest`, `numpy`, `pandas`, when missing);
# for the MPI test, OpenMPI and libclang (Debian/Ubuntu:
# `apt-get install libopenmpi-dev openmpi-bin clang libclang-dev`).
set -euo pipefail
cd "$(dirname "$0")/.."

pip_install() { python3 -m pip install --quiet --disable-pip-version-check "$@"; }
if ! python3 -c "import gsd" 2>/dev/null; then
    pip_install gsd
fi

# Everything with the default features first: the same build as `cargo
# run --release`, so after the quick start this compiles only the tests
# (one test binary, tests/suite/).
cargo test --release

# The quick validation: two sphere cases against LAMMPS's committed
# numbers, and the published checks on the committed paper campaign
# (about a minute on 2 cores). A failed LAMMPS or literature check fails
# the tests (exit code 2); the paper's findings are reported, not
# enforced: where the campaign's data disagree with the paper, that is a
# result, written up in validation/paper/README.md.
./target/release/rodflow validate --quick --out target/validate-quick --fail-on lammps,literature

# The Python bindings: `pip install ./python` builds them (maturin, a
# release build of the engine without its command line), then pytest
# compares them with the binary built above.
if ! python3 -c "import maturin, pytest, numpy, pandas" 2>/dev/null; then
    pip_install maturin pytest numpy pandas
fi
pip_install ./python
RODFLOW_BIN="$PWD/target/release/rodflow" python3 -m pytest -q python/tests

# OpenMPI with its headers (`mpicc` alone may come without them, e.g. with
# Debian's lammps package) and libclang itself (not only libclang-cpp).
has_libclang() {
    [ -n "${LIBCLANG_PATH:-}" ] && return 0
    local f
    for f in /usr/lib/llvm-*/lib/libclang.so* /usr/lib/llvm-*/lib/libclang-[0-9]*.so* \
             /usr/lib/x86_64-linux-gnu/libclang.so* /usr/lib/x86_64-linux-gnu/libclang-[0-9]*.so*; do
        [ -e "$f" ] && return 0
    done
    return 1
}
if command -v mpirun >/dev/null && command -v mpicc >/dev/null \
    && echo '#include <mpi.h>' | mpicc -E -x c - >/dev/null 2>&1 && has_libclang; then
    # The MPI sweep test needs the binary built with MPI (a second build of
    # the library, with the `mpi` feature).
    cargo test --release --features mpi --test suite -- sweep::cluster_mpirun
else
    echo "note: OpenMPI (with mpi.h) or libclang not found: the MPI sweep test is skipped" \
         "(apt-get install libopenmpi-dev openmpi-bin clang libclang-dev)" >&2
fi
