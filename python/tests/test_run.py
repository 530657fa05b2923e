"""rodflow.run / resume / read_run / sweep: the command line's runs."""

import json
import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pandas as pd
import pytest

import rodflow
from conftest import SMALL

# What differs between two runs of the same configuration: the clock.
TIMING = ("particle_steps_per_second",)


def untimed_summary(path):
    s = json.loads((path / "summary.json").read_text())
    for k in TIMING:
        s.pop(k)
    s["run"].pop("this_session")
    return s


def files(d):
    return sorted(p.relative_to(d) for p in d.rglob("*") if p.is_file())


def test_run_writes_the_files_of_the_command_line(tmp_path, cli, small):
    # The same directory name: the figures' titles carry it.
    a, b = tmp_path / "cli" / "run", tmp_path / "py" / "run"
    sets = sum((["--set", s] for s in SMALL), [])
    subprocess.run([cli, "run", *sets, "--out", str(a), "--quiet"], check=True)
    run = rodflow.run(small, out=b, quiet=True)
    assert run.path == b
    assert files(a) == files(b)
    compared = 0
    for f in files(a):
        if f.name == "summary.json":
            assert untimed_summary(a) == untimed_summary(b)
            continue
        assert (a / f).read_bytes() == (b / f).read_bytes(), f
        compared += 1
    # config, time series, trajectory, distributions, maps, checkpoints, figures
    assert compared >= 15
    names = {f.name for f in files(a)}
    for must in ("config.toml", "timeseries.csv", "trajectory.gsd", "surface_map.csv"):
        assert must in names


def test_read_run_tables(tmp_path, small):
    run = rodflow.run(small, out=tmp_path / "r", quiet=True)
    ts = run.timeseries
    assert isinstance(ts, pd.DataFrame)
    assert list(ts.columns) == rodflow.timeseries_columns()
    assert len(ts) > 10 and ts["strain"].iloc[-1] == pytest.approx(1.0, abs=0.02)
    assert run.config["particles"]["count"] == 300
    mu = run.summary["mu"]
    assert 0.2 < mu["mean"] < 0.8 and mu["stderr"] > 0
    assert run.mean("mu") == mu["mean"] and run.stderr("mu") == mu["stderr"]
    assert "velocity_autocorrelation" in run.tables
    assert isinstance(run.tables["surface_map"], pd.DataFrame)
    assert "mu =" in repr(run)
    # Without pandas: numpy record arrays with the same numbers.
    plain = rodflow.read_run(run.path, pandas=False)
    assert isinstance(plain.timeseries, np.recarray)
    np.testing.assert_array_equal(plain.timeseries["mu"], ts["mu"].to_numpy())
    assert plain.summary == run.summary
    with pytest.raises(FileNotFoundError):
        rodflow.read_run(tmp_path)


def test_run_refuses_a_used_directory(tmp_path, small):
    rodflow.run(small, out=tmp_path / "r", quiet=True)
    with pytest.raises(rodflow.RunError, match="checkpoint"):
        rodflow.run(small, out=tmp_path / "r", quiet=True)


def test_resume_extends_a_finished_run(tmp_path, cli):
    cfg = rodflow.Config(None, ["particles.count=300", "run.strain=0.5"])
    rodflow.run(cfg, out=tmp_path / "r", quiet=True)
    run = rodflow.resume(tmp_path / "r", set=["run.strain=1.0"], quiet=True)
    assert run.timeseries["strain"].iloc[-1] == pytest.approx(1.0, abs=0.02)
    # The same files as the command line's run and resume (the finished
    # run's last, shorter row stays in the extended series).
    c = tmp_path / "c"
    subprocess.run(
        [cli, "run", "--set", "particles.count=300", "--set", "run.strain=0.5", "--out", str(c), "--quiet"],
        check=True,
    )
    subprocess.run([cli, "resume", str(c), "--set", "run.strain=1.0", "--quiet"], check=True)
    for f in ("timeseries.csv", "trajectory.gsd", "config.toml"):
        assert (tmp_path / "r" / f).read_bytes() == (c / f).read_bytes(), f
    assert untimed_summary(tmp_path / "r") == untimed_summary(c)


INTERRUPTED = textwrap.dedent(
    """
    import signal, sys, rodflow
    # As in a terminal: a process started in the background (CI) inherits
    # SIGINT ignored, and Python then installs no handler.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    cfg = rodflow.Config(None, ["particles.count=300", "run.strain=6.0"])
    try:
        rodflow.run(cfg, out=sys.argv[1], quiet=True)
    except KeyboardInterrupt as e:
        print("KeyboardInterrupt:", e, flush=True)
        sys.exit(3)
    print("finished", flush=True)
    """
)


def test_ctrl_c_checkpoints_and_raises_keyboard_interrupt(tmp_path, cli):
    out = tmp_path / "r"
    p = subprocess.Popen(
        [sys.executable, "-c", INTERRUPTED, str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Wait until the shear has started (the first rows), then interrupt.
    deadline = time.time() + 60
    ts = out / "timeseries.csv"
    while time.time() < deadline and not (ts.exists() and ts.read_text().count("\n") > 5):
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 3, (stdout, stderr)
    assert "KeyboardInterrupt" in stdout and "rodflow.resume(" in stdout
    assert list((out / "checkpoints").glob("*.ckpt"))
    assert not (out / "summary.json").exists()
    # Resumed, it ends as the uninterrupted run of the command line.
    rodflow.resume(out, quiet=True)
    ref = tmp_path / "c"
    subprocess.run(
        [cli, "run", "--set", "particles.count=300", "--set", "run.strain=6.0", "--out", str(ref), "--quiet"],
        check=True,
    )
    assert (out / "timeseries.csv").read_bytes() == (ref / "timeseries.csv").read_bytes()
    assert untimed_summary(out) == untimed_summary(ref)


SWEEP = """
[sweep]
jobs = 2
threads_per_run = 1

[sweep.vary]
contact.friction = [0.1, 1.0]

[particles]
count = 100

[shear]
inertial_number = 0.2

[run]
strain = 0.4

[trajectory]
enabled = false
"""


def test_sweep_and_only(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(SWEEP)
    runs = rodflow.sweep(spec, out=tmp_path / "s", only="contact.friction=1.0", quiet=True)
    done = runs[runs["status"] == "done"]
    assert len(done) == 1 and float(done["contact.friction"].iloc[0]) == 1.0
    runs = rodflow.sweep(spec, out=tmp_path / "s", quiet=True)
    assert (runs["status"] == "done").all() and len(runs) == 2
    assert (tmp_path / "s" / "runs.csv").exists()
    with pytest.raises(rodflow.ConfigError, match="only"):
        rodflow.sweep(spec, out=tmp_path / "s", only="contact.restitution=0.5", quiet=True)
    # Fitted from the files, as `rodflow fit` does; a directory that is no
    # sweep says which file it looked for.
    fits = rodflow.fit(tmp_path / "s")
    assert "quantity" in fits.columns and (tmp_path / "s" / "fits.csv").exists()
    with pytest.raises(FileNotFoundError, match="runs.csv.*a sweep directory"):
        rodflow.fit(tmp_path)
