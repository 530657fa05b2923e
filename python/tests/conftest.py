"""Shared fixtures: the command-line binary the bindings are compared with,
and a small configuration (300 grains, a short shear)."""

import os
import pathlib
import shutil

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]

# 300 rods (alpha = 2), strain 1: about two seconds.
SMALL = ["particles.count=300", "run.strain=1.0"]


@pytest.fixture(scope="session")
def cli():
    """The `rodflow` binary built from the same sources (RODFLOW_BIN, else
    target/release/rodflow: `cargo build --release` builds it)."""
    path = os.environ.get("RODFLOW_BIN") or str(REPO / "target" / "release" / "rodflow")
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        found = shutil.which("rodflow")
        if found is None:
            pytest.fail(f"no rodflow binary at {path}: run `cargo build --release` first")
        path = found
    return path


@pytest.fixture
def small():
    import rodflow

    return rodflow.Config(None, SMALL)
