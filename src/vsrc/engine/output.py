"""Saving a trial to a directory: its log, its metrics and a picture of its path.

:func:`save_trial` writes three files into one directory::

    DIR/log.parquet       the 100 Hz log, columns vsrc.engine.trial.LOG_COLUMNS
    DIR/trajectory.png    the path in its world (vsrc.sim.graphics.trajectory_figure)
    DIR/metrics.json      the four metrics and what produced them, written last

``log.parquet`` (pyarrow) holds one row per tick with the dtypes of
:data:`LOG_DTYPES`; ``status`` is categorical and :func:`load_trial_log` gives it
back as such. ``metrics.json`` is one object::

    {
      "schema_version": 1,
      "t_trial": 14.8,          # [s]      (null when the log is empty: NaN)
      "d_total": 24.1,          # [m]
      "t_collision": 0.0,       # [s]
      "d_overshoot": 0.0,       # [m]
      "completed": true,        # the last target was reached before max_time
      "world": "hallway-1",     # World.name
      "method": "R3",
      "seed": 0,                # null when none was given
      "params": {"S_c": 5.0, "P_c": 0.5, "robot_radius": 0.2, "a_max": 35.0,
                 "d_c": 0.3, "s_d": 1.0, "latency": 0.0, "margin": 0.0},   # the law's
      "vehicle": "point-mass:a_max=35.0",   # the vehicle flown (vsrc.sim.plants)
      "vsrc_version": "0.2.0"
    }

Every file is written atomically (a temporary file in the same directory, then
:func:`os.replace`), and ``metrics.json`` comes last: when it exists, the log and
figure beside it are complete.

Examples
--------
>>> from vsrc.pilots import ReplayPilot
>>> from vsrc.engine.trial import run_trial
>>> trial = run_trial("hallway-1", "R3", ReplayPilot([(1.0, 0.0)] * 50), max_time=1.0)
>>> paths = save_trial(trial, "runs/demo", figure=False)  # doctest: +SKIP
>>> sorted(paths)  # doctest: +SKIP
['log', 'metrics']
>>> load_trial_log(paths["log"]).equals(trial.log)  # doctest: +SKIP
True
"""

from __future__ import annotations

import io
import json
import math
import os
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vsrc.engine.trial import LOG_COLUMNS, Trial
from vsrc.files import write_atomic

__all__ = [
    "FIGURE_FILE",
    "LOG_DTYPES",
    "log_parquet_bytes",
    "LOG_FILE",
    "METRICS_FILE",
    "METRICS_SCHEMA_VERSION",
    "load_trial_log",
    "save_trial",
    "trial_record",
]

LOG_FILE = "log.parquet"
METRICS_FILE = "metrics.json"
FIGURE_FILE = "trajectory.png"

METRICS_SCHEMA_VERSION: int = 1
"""The ``schema_version`` written into ``metrics.json``."""

LOG_DTYPES: dict[str, str] = {
    **{c: "float64" for c in LOG_COLUMNS},
    "contact": "bool",
    "target": "int64",
    "button": "bool",
    "status": "category",
}
"""The dtype of each log column, as :func:`~vsrc.engine.trial.run_trial` makes them."""

FIGURE_DPI = 150
"""Resolution of ``trajectory.png`` [dots per inch]."""


def trial_record(trial: Trial) -> dict[str, Any]:
    """What ``metrics.json`` holds for a trial, as JSON-ready values (NaN → None).

    Parameters
    ----------
    trial : Trial
        A result of :func:`~vsrc.engine.trial.run_trial`.

    Returns
    -------
    dict
        The keys of the module docstring, in that order.
    """
    record: dict[str, Any] = {"schema_version": METRICS_SCHEMA_VERSION}
    record.update({k: _finite_or_none(v) for k, v in trial.metrics.as_dict().items()})
    from vsrc import __version__

    record.update(
        completed=bool(trial.completed),
        world=trial.world.name,
        method=trial.method,
        seed=None if trial.seed is None else int(trial.seed),
        params={f.name: float(getattr(trial.params, f.name)) for f in fields(trial.params)},
        vehicle=trial.vehicle,
        vsrc_version=__version__,
    )
    return record


def save_trial(trial: Trial, out_dir: str | os.PathLike, *, figure: bool = True) -> dict[str, Path]:
    """Write a trial's log, metrics and (optionally) trajectory figure into a directory.

    The directory is created if needed; files already there with these names are
    replaced. Each file is written atomically, the log first and ``metrics.json``
    last. The figure is drawn before anything is written, so a missing matplotlib
    fails without leaving a partial result.

    Parameters
    ----------
    trial : Trial
        A result of :func:`~vsrc.engine.trial.run_trial`.
    out_dir : str or path-like
        The directory to write into.
    figure : bool
        Also write ``trajectory.png`` (needs matplotlib).

    Returns
    -------
    dict of str to Path
        ``{"log": DIR/log.parquet, "metrics": DIR/metrics.json}``, plus
        ``"figure": DIR/trajectory.png`` when ``figure`` is true.

    Raises
    ------
    ImportError
        If ``figure`` is true and matplotlib is not installed.
    OSError
        If the directory or a file cannot be written.
    """
    out = Path(out_dir)
    png = _figure_png(trial) if figure else None
    log_bytes = log_parquet_bytes(trial.log)
    record = trial_record(trial)
    text = json.dumps(record, indent=2, allow_nan=False) + "\n"
    out.mkdir(parents=True, exist_ok=True)
    paths = {"log": out / LOG_FILE}
    write_atomic(paths["log"], log_bytes)
    if png is not None:
        paths["figure"] = out / FIGURE_FILE
        write_atomic(paths["figure"], png)
    paths["metrics"] = out / METRICS_FILE
    write_atomic(paths["metrics"], text)
    return {k: paths[k] for k in ("log", "metrics", "figure") if k in paths}


def load_trial_log(path: str | os.PathLike) -> pd.DataFrame:
    """Read a ``log.parquet`` written by :func:`save_trial`.

    Parameters
    ----------
    path : str or path-like
        The parquet file, or the directory holding ``log.parquet``.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`~vsrc.engine.trial.LOG_COLUMNS` in order, with the dtypes
        of :data:`LOG_DTYPES` (``status`` categorical, also for an empty log);
        the same frame as ``trial.log``.

    Raises
    ------
    ValueError
        If the file is not a parquet file or lacks a log column; the message
        names the file and the columns.
    OSError
        If the file cannot be read (``FileNotFoundError`` when it is missing).
    """
    path = Path(path)
    if path.is_dir():
        path = path / LOG_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such trial log")
    try:
        frame = pd.read_parquet(path, engine="pyarrow")
    except OSError:
        raise
    except Exception as exc:  # pyarrow's errors for a file that is not parquet
        raise ValueError(f"{path}: cannot read a trial log: {exc}") from None
    missing = [c for c in LOG_COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"{path}: not a trial log, missing column(s) {', '.join(missing)}")
    frame = frame[list(LOG_COLUMNS)]
    # As Flight.log makes it: a categorical with sorted categories (parquet gives them
    # in order of appearance, or plain strings for an empty log).
    frame = frame.assign(status=pd.Categorical(frame["status"].astype(str).tolist()))
    try:
        return frame.astype(LOG_DTYPES)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: a column has the wrong type for a trial log: {exc}") from None


def log_parquet_bytes(log) -> bytes:
    """A trial log (a DataFrame, or a :class:`~vsrc.engine.trial.Trial`'s ``columns``) as
    the bytes of a Parquet file (read back by :func:`load_trial_log`).

    Built straight from the columns' arrays (``status`` as a dictionary column, which
    reads back as a categorical) and written with snappy but without dictionary
    pages or statistics: a 100 Hz log of floats gains nothing from either, and this
    takes about a quarter of the time of ``DataFrame.to_parquet``.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns = {}
    for name in log.columns if isinstance(log, pd.DataFrame) else log:
        values = log[name]
        if isinstance(values.dtype, pd.CategoricalDtype):
            columns[name] = pa.DictionaryArray.from_pandas(values)
        else:
            columns[name] = pa.array(np.asarray(values))
    buffer = io.BytesIO()
    pq.write_table(pa.table(columns), buffer, use_dictionary=False, write_statistics=False)
    return buffer.getvalue()


def _figure_png(trial: Trial) -> bytes:
    from vsrc.sim.graphics import trajectory_figure

    m = trial.metrics
    outcome = "completed" if trial.completed else "not completed"
    seed = "" if trial.seed is None else f", seed {trial.seed}"
    title = (
        f"{trial.world.name}, method {trial.method}{seed}: {outcome}\n"
        rf"$t_\mathrm{{trial}}$ = {_fmt(m.t_trial, 's')},  "
        rf"$d_\mathrm{{total}}$ = {_fmt(m.d_total, 'm')},  "
        rf"$t_\mathrm{{collision}}$ = {_fmt(m.t_collision, 's')},  "
        rf"$d_\mathrm{{overshoot}}$ = {_fmt(m.d_overshoot, 'm')}"
    )
    fig = trajectory_figure(
        trial.world,
        trial.log,
        title=title,
        robot_radius=trial.params.robot_radius,
        vmax=trial.params.S_c,  # one colour scale for every trial with the same S_c
    )
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=FIGURE_DPI)
    return buffer.getvalue()


def _fmt(value: float, unit: str) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:.2f} {unit}"


def _finite_or_none(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None
