#!/usr/bin/env bash
# Every test: the Rust unit and integration tests, the physics tests, the
# trajectory check against the `gsd` Python reader, `rodflow validate
# --quick`, the Python bindings (built with maturin, tested with pytest
# against the command line), and the MPI sweep test (built with
# `--features mpi`, when OpenMPI is installed).
#
#   scripts/test-all.sh            # what .ci/run runs
#
# Needs: python3 with its venv module (Debian/Ubuntu: `apt-get install
# python3-venv`). The Python packages the tests use (`gsd`, the reference
# reader of trajectory.gsd; `maturin`, `pytest`, `numpy`, `pandas` and
# rodflow's bindings themselves) go into a virtual environment of the
# tests' own, target/test-venv (RODFLOW_TEST_VENV to put it elsewhere),
# made on the first run: the Python you use is left as it was.
# For the MPI test, OpenMPI and libclang (Debian/Ubuntu:
# `apt-get install libopenmpi-dev openmpi-bin clang libclang-dev`).
set -euo pipefail
cd "$(dirname "$0")/.."

venv="${RODFLOW_TEST_VENV:-$PWD/target/test-venv}"
if [ ! -x "$venv/bin/python3" ]; then
    mkdir -p "$(dirname "$venv")"
    python3 -m venv "$venv" || {
        echo "error: could not make the tests' virtual environment $venv" \
             "(Debian/Ubuntu: apt-get install python3-venv)" >&2
        exit 1
    }
fi
pip_install() { "$venv/bin/python3" -m pip install --quiet --disable-pip-version-check "$@"; }
if ! "$venv/bin/python3" -c "import gsd, maturin, pytest, numpy, pandas" 2>/dev/null; then
    pip_install gsd maturin pytest numpy pandas
fi
# Every `python3` below, and the one the Rust trajectory test starts, is
# the environment's.
export PATH="$venv/bin:$PATH"

# Everything with the default features first (the test-only dependencies
# change the features some dependencies are built with, so this is a second
# build of those and of the library, then one test binary, tests/suite/).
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
