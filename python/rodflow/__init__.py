"""rodflow from Python: sheared dense flows of frictional spherocylinders.

The engine is the compiled ``rodflow._rodflow`` module (the Rust library the
``rodflow`` command line is built on); this package adds the entry points a
script or notebook wants and readers that turn a run directory into numpy
and pandas objects.

Quick start::

    import rodflow
    cfg = rodflow.Config({"particles": {"count": 300}, "run": {"strain": 2.0}})
    run = rodflow.run(cfg, out="runs/small")      # same files as `rodflow run`
    run.summary["mu"]["mean"], run.summary["mu"]["stderr"]
    run.timeseries[["strain", "mu", "p_yy"]]       # a pandas DataFrame

    sim = rodflow.Simulation(cfg)                  # placed grains
    sim.prepare()                                  # compressed, shear started
    sim.step(1000)
    sim.positions, sim.stress(), sim.contacts()["normal_forces"]

Units and conventions (``docs/MODEL.md`` of the repository): lengths in
mean grain diameters ``d``, stiffness ``k = 1``, density ``rho = 1``; shear
flow along ``x``, gradient along ``y``, vorticity along ``z``; stresses
negative in compression (``p_yy = -sigma_yy``); ``mu = sigma_xy / p_yy``.
"""

from __future__ import annotations

import csv
import json
import os
import pathlib
from typing import Any, Dict, Iterable, Mapping, Optional, Sequence, Union

import numpy as np

from . import _rodflow
from ._rodflow import (
    Config,
    ConfigError,
    RunError,
    Simulation,
    default_toml,
    timeseries_columns,
)

__all__ = [
    "Config",
    "ConfigError",
    "RunError",
    "Simulation",
    "Run",
    "run",
    "resume",
    "sweep",
    "fit",
    "read_run",
    "read_runs",
    "read_csv",
    "default_toml",
    "timeseries_columns",
]

__version__ = _rodflow.__version__


def __dir__():
    # What `dir(rodflow)` and tab completion show: the API, not the modules
    # this file imports (numpy, os, json, typing).
    return sorted(__all__ + ["__version__"])

PathLike = Union[str, "os.PathLike[str]"]
ConfigLike = Union[Config, Mapping[str, Any], PathLike, None]


def _config(config: ConfigLike, set: Optional[Sequence[str]]) -> Config:
    sets = list(set or [])
    if isinstance(config, Config):
        return config.with_set(sets) if sets else config
    if isinstance(config, Mapping):
        return Config.from_dict(dict(config), sets)
    return Config(config, sets)


def _fresh(base: pathlib.Path, stem: str) -> pathlib.Path:
    """``base/stem-NNN``, the first that does not exist (as ``rodflow run``)."""
    k = 1
    while (base / f"{stem}-{k:03d}").exists():
        k += 1
    return base / f"{stem}-{k:03d}"


def read_csv(path: PathLike, pandas: Optional[bool] = None):
    """A CSV file of a run or sweep as a pandas DataFrame, or, without
    pandas (or with ``pandas=False``), a numpy record array (numeric
    columns as float64, others as str)."""
    path = pathlib.Path(path)
    if pandas is None or pandas:
        try:
            import pandas as pd
        except ImportError:
            if pandas:
                raise
        else:
            return pd.read_csv(path)
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return np.rec.array(np.zeros(0))
    header, body = rows[0], rows[1:]
    columns = []
    for k in range(len(header)):
        values = [r[k] if k < len(r) else "" for r in body]
        try:
            columns.append(np.array([float(v) if v != "" else np.nan for v in values]))
        except ValueError:
            columns.append(np.array(values, dtype=str))
    return np.rec.fromarrays(columns, names=[h or f"column_{k}" for k, h in enumerate(header)])


class Run:
    """A run directory read back: ``summary`` (dict, ``summary.json``),
    ``config`` (dict of the run's ``config.toml``), ``timeseries`` (one row
    per sampling interval), ``tables`` (the other CSV files by name:
    ``velocity_autocorrelation``, ``orientation_histograms``,
    ``surface_map``, ...), ``observables`` (``observables.json``) and
    ``path``. Tables are pandas DataFrames, or numpy record arrays without
    pandas."""

    def __init__(self, path: PathLike, pandas: Optional[bool] = None):
        self.path = pathlib.Path(path)
        if not (self.path / "timeseries.csv").exists():
            raise FileNotFoundError(f"{self.path} is not a run directory (no timeseries.csv)")
        self._pandas = pandas
        try:
            import tomllib  # Python >= 3.11
        except ImportError:  # pragma: no cover
            tomllib = None
        cfg = self.path / "config.toml"
        self.config: Dict[str, Any] = {}
        if tomllib is not None and cfg.exists():
            with open(cfg, "rb") as f:
                self.config = tomllib.load(f)
        s = self.path / "summary.json"
        self.summary: Dict[str, Any] = json.loads(s.read_text()) if s.exists() else {}
        o = self.path / "observables.json"
        self.observables: Dict[str, Any] = json.loads(o.read_text()) if o.exists() else {}
        self.timeseries = read_csv(self.path / "timeseries.csv", pandas)
        self.tables = {
            p.stem: read_csv(p, pandas)
            for p in sorted(self.path.glob("*.csv"))
            if p.name != "timeseries.csv"
        }

    @property
    def finished(self) -> bool:
        """Whether the run wrote its steady-state summary."""
        return bool(self.summary)

    def mean(self, quantity: str) -> float:
        """Steady-state mean of a time-series quantity (``summary.json``)."""
        return float(self.summary[quantity]["mean"])

    def stderr(self, quantity: str) -> float:
        """Its standard error (the larger of block averaging and the
        integrated autocorrelation time)."""
        return float(self.summary[quantity]["stderr"])

    def __repr__(self) -> str:
        if self.finished and "mu" in self.summary:
            return (
                f"rodflow.Run({str(self.path)!r}: mu = {self.mean('mu'):.4f} "
                f"+- {self.stderr('mu'):.4f}, {len(self.timeseries)} rows)"
            )
        return f"rodflow.Run({str(self.path)!r}: unfinished, {len(self.timeseries)} rows)"


def read_run(path: PathLike, pandas: Optional[bool] = None) -> Run:
    """Read a run directory (finished or not): see :class:`Run`."""
    return Run(path, pandas)


def read_runs(path: PathLike, pandas: Optional[bool] = None):
    """A sweep directory's ``runs.csv``: one row per run with its
    parameters, status and steady-state means and errors."""
    return read_csv(pathlib.Path(path) / "runs.csv", pandas)


def run(
    config: ConfigLike = None,
    out: Optional[PathLike] = None,
    *,
    set: Optional[Sequence[str]] = None,
    quiet: bool = False,
) -> Run:
    """Run one shear simulation, exactly as ``rodflow run`` does (the same
    files, byte for byte but for the timings in ``summary.json``), and
    read it back.

    ``config``: a :class:`Config`, a dict of sections, a TOML file or text,
    or ``None`` for the built-in default; ``set``: ``KEY=VALUE`` overrides;
    ``out``: the run directory (default ``runs/<name>-NNN``). Progress goes
    to stderr (``quiet=True``: warnings only). The GIL is released while
    the run goes; Ctrl-C writes a checkpoint and raises
    ``KeyboardInterrupt``, and :func:`resume` goes on from it.
    """
    cfg = _config(config, set)
    if out is None:
        stem = "default"
        if isinstance(config, (str, os.PathLike)) and pathlib.Path(config).is_file():
            stem = pathlib.Path(config).stem
        out = _fresh(pathlib.Path("runs"), stem)
    return read_run(_rodflow.run(cfg, pathlib.Path(out), quiet))


def resume(path: PathLike, *, set: Optional[Sequence[str]] = None, quiet: bool = False) -> Run:
    """Continue an interrupted run from its newest intact checkpoint, or
    extend a finished one (``set=["run.strain=20"]``), as ``rodflow
    resume`` does; the files end as those of an uninterrupted run."""
    return read_run(_rodflow.resume(pathlib.Path(path), list(set or []), quiet))


def sweep(
    file: PathLike,
    out: Optional[PathLike] = None,
    *,
    jobs: int = 0,
    only: Union[str, Iterable[str], None] = None,
    retry_failed: bool = False,
    quiet: bool = False,
    pandas: Optional[bool] = None,
):
    """Run (or go on with) a sweep file as ``rodflow sweep FILE`` does:
    ``jobs`` concurrent runs (0: the file's ``sweep.jobs``, else cores /
    threads per run), ``only="alpha=2"`` (or a list) for a slice of the
    grid. The directory is the command line's: both can work on it.
    Returns the sweep's ``runs.csv`` as a table."""
    if isinstance(only, str):
        only = [only]
    done = _rodflow.run_sweep(
        pathlib.Path(file),
        None if out is None else pathlib.Path(out),
        jobs,
        list(only or []),
        retry_failed,
        quiet,
    )
    return read_runs(done, pandas)


def fit(path: PathLike, pandas: Optional[bool] = None):
    """The mu(I) fits of a sweep directory (``rodflow fit DIR``: writes
    ``fits.csv``), as a table."""
    return read_csv(_rodflow.fit(pathlib.Path(path)), pandas)
