"""Metrics for comparing safety filters, per trial.

Four metrics beside the paper's four (:data:`~vsrc.analysis.stats.METRICS`), each from one
trial's log (:data:`vsrc.engine.trial.LOG_COLUMNS`) and the constant scale factor ``S_c``
(5 m/s per unit stick by default, ``Params().S_c``); ``dt`` is the log's tick (0.01 s):

``min_clearance`` [m]
    ``min_k clearance_k``: the smallest distance from the robot's disk to a wall
    (negative: inside one; ghost walls only).
``intent_fidelity`` [1]
    ``mean_k |V_k − V_H,k| / |V_H,k|`` over the ticks with the stick deflected,
    ``|stick_k| > DEFLECTED`` (0.05, Euclidean norm of the two axes), where
    ``V_k = (cmd_x, cmd_y)`` is the command sent and ``V_H,k = S_c·stick_k`` the
    operator's intent. 0: the command is the intent; 1: a zero command (or one as far
    from the intent as the intent is long); it may exceed 1 (e.g. a command opposed
    to the intent). NaN when the stick is never deflected.
``time_blocked`` [s]
    ``dt · #{k : |stick_k| > BLOCKED_STICK and |v_k| < BLOCKED_SPEED}``: time with the
    stick pushed beyond 0.3 while the robot (its measured velocity ``vx, vy``) moves
    slower than 0.05 m/s.
``jerk_rms`` [m/s³]
    ``sqrt(mean_k |V_{k+1} − 2 V_k + V_{k−1}|² / dt⁴)`` for ``k = 1 … n−2``: the RMS of
    the second difference of the command (a velocity) divided by ``dt²``, the
    Euclidean norm over both axes. NaN for fewer than three ticks. A step of the
    command by ``Δ`` m/s contributes two terms of ``Δ/dt²``.

Every trial counts, completed or not (the metrics describe what happened at each
tick, not the whole task). :func:`study_comparison` computes them for every logged
trial of a study; :func:`comparison_stats` gives their ``stats.json`` entries, per
method (subject means, rANOVA and Tukey as for the paper's metrics) and per world.

The adversarial stick sequences that attack the filters are
:mod:`vsrc.pilots.adversarial`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "BLOCKED_SPEED",
    "BLOCKED_STICK",
    "COMPARISON_METRICS",
    "COMPARISON_NAMES",
    "COMPARISON_UNITS",
    "DEFLECTED",
    "LOG_NEEDS",
    "comparison_metrics",
    "comparison_stats",
    "study_comparison",
]

COMPARISON_METRICS: tuple[str, ...] = (
    "min_clearance",
    "intent_fidelity",
    "time_blocked",
    "jerk_rms",
)
"""The four comparison metrics, in their order in ``stats.json`` and the tables."""

COMPARISON_NAMES: dict[str, str] = {
    "min_clearance": "smallest clearance",
    "intent_fidelity": "intent deviation |V − V_H|/|V_H|",
    "time_blocked": "time blocked",
    "jerk_rms": "command jerk (RMS)",
}
COMPARISON_UNITS: dict[str, str] = {
    "min_clearance": "m",
    "intent_fidelity": "1",
    "time_blocked": "s",
    "jerk_rms": "m/s³",
}

DEFLECTED: float = 0.05
"""Stick deflection (Euclidean norm) above which a tick counts for ``intent_fidelity``."""
BLOCKED_STICK: float = 0.3
"""Stick deflection above which a slow robot counts as blocked."""
BLOCKED_SPEED: float = 0.05
"""Robot speed [m/s] below which a robot with the stick pushed counts as blocked."""

LOG_NEEDS: tuple[str, ...] = (
    "t", "vx", "vy", "stick_x", "stick_y", "cmd_x", "cmd_y", "clearance",
)  # fmt: skip
"""The log columns :func:`comparison_metrics` reads."""

_DT = 0.01


def comparison_metrics(
    log: Mapping[str, Any] | pd.DataFrame, *, S_c: float = 5.0, dt: float | None = None
) -> dict[str, float]:
    """The four comparison metrics of one trial's log (see the module docstring).

    Parameters
    ----------
    log : pandas.DataFrame or mapping of column name to array
        At least :data:`LOG_NEEDS` but ``t`` (``t`` gives ``dt`` when ``dt`` is None).
    S_c : float
        Constant scale factor [m/s per unit stick]: ``V_H = S_c·stick``.
    dt : float, optional
        The tick [s]; default the median step of ``t``, else 0.01 s.

    Returns
    -------
    dict of str to float
        ``min_clearance, intent_fidelity, time_blocked, jerk_rms``; NaN where a metric
        is undefined (an empty log, no deflected tick, fewer than three ticks).

    Examples
    --------
    >>> n = 100
    >>> log = {"vx": np.zeros(n), "vy": np.zeros(n), "stick_x": np.full(n, 0.5),
    ...        "stick_y": np.zeros(n), "cmd_x": np.zeros(n), "cmd_y": np.zeros(n),
    ...        "clearance": np.linspace(1, 0.1, n)}
    >>> {k: round(v, 3) for k, v in comparison_metrics(log, dt=0.01).items()}
    {'min_clearance': 0.1, 'intent_fidelity': 1.0, 'time_blocked': 1.0, 'jerk_rms': 0.0}
    """

    def col(name: str) -> np.ndarray:
        return np.asarray(log[name], dtype=np.float64)

    if dt is None:
        dt = _DT
        if "t" in log:
            t = col("t")
            if t.size >= 2:
                step = float(np.median(np.diff(t)))
                dt = step if math.isfinite(step) and step > 0 else _DT
    clearance = col("clearance")
    sx, sy = col("stick_x"), col("stick_y")
    cx, cy = col("cmd_x"), col("cmd_y")
    stick = np.hypot(sx, sy)
    speed = np.hypot(col("vx"), col("vy"))
    out = {name: math.nan for name in COMPARISON_METRICS}
    if clearance.size:
        out["min_clearance"] = (
            float(np.nanmin(clearance)) if np.isfinite(clearance).any() else math.nan
        )
    on = stick > DEFLECTED
    if on.any():
        hx, hy = S_c * sx[on], S_c * sy[on]
        out["intent_fidelity"] = float(
            np.mean(np.hypot(cx[on] - hx, cy[on] - hy) / np.hypot(hx, hy))
        )
    out["time_blocked"] = float(
        dt * np.count_nonzero((stick > BLOCKED_STICK) & (speed < BLOCKED_SPEED))
    )
    if cx.size >= 3:
        jx = (cx[2:] - 2 * cx[1:-1] + cx[:-2]) / dt**2
        jy = (cy[2:] - 2 * cy[1:-1] + cy[:-2]) / dt**2
        out["jerk_rms"] = float(np.sqrt(np.mean(jx * jx + jy * jy)))
    return out


def study_comparison(
    study, S_c: float | None = None, *, progress: bool = False
) -> tuple[pd.DataFrame, list[str]]:
    """The comparison metrics of every logged trial of a study.

    Parameters
    ----------
    study : vsrc.analysis.reading.Study
    S_c : float, optional
        Default: the study's recorded ``S_c`` (:func:`~vsrc.analysis.reading.study_params`).
    progress : bool
        A progress bar while reading.

    Returns
    -------
    frame : pandas.DataFrame
        One row per trial with a readable log: ``subject, method, world, completed`` and
        :data:`COMPARISON_METRICS`; empty (same columns) when no log could be read.
    notes : list of str
        Why trials are missing from it, counted.
    """
    from vsrc.analysis.reading import _read_log, study_params

    columns = ["subject", "method", "world", "completed", *COMPARISON_METRICS]
    trials = study.trials
    if "log" not in trials.columns:
        return pd.DataFrame(columns=columns), [
            "no trial logs (no log column in trials.csv): the comparison metrics "
            f"({', '.join(COMPARISON_METRICS)}) are absent"
        ]
    if S_c is None:
        S_c = study_params(study)[0].S_c
    rows_all = trials[trials["log"].notna()]
    iterator: Any = rows_all.itertuples(index=False)
    if progress:
        from tqdm import tqdm

        iterator = tqdm(iterator, total=len(rows_all), desc="comparison metrics", unit="log")
    rows, missing, bad = [], 0, 0
    for row in iterator:
        path = Path(study.directory) / str(row.log)
        if not path.is_file():
            missing += 1
            continue
        try:
            log = _read_log(path, LOG_NEEDS)
            metrics = comparison_metrics(log, S_c=S_c)
        except Exception:  # noqa: BLE001 - any unreadable or bare log is counted
            bad += 1
            continue
        world = getattr(row, "world", "")
        rows.append({"subject": row.subject, "method": str(row.method), "world": str(world),
                     "completed": row.completed, **metrics})  # fmt: skip
    notes = []
    if not rows:
        notes.append(
            "no readable trial log with the columns "
            f"{', '.join(c for c in LOG_NEEDS if c != 't')}: the comparison metrics are absent"
        )
    if missing:
        notes.append(f"{missing} trial log(s) missing: not in the comparison metrics")
    if bad:
        notes.append(
            f"{bad} trial log(s) unreadable or without the columns "
            f"{', '.join(c for c in LOG_NEEDS if c != 't')}: not in the comparison metrics"
        )
    if len(rows_all) < len(trials):
        notes.append(
            f"{len(trials) - len(rows_all)} trial(s) without a log: not in the comparison metrics"
        )
    return pd.DataFrame(rows, columns=columns), notes


def comparison_subject_means(frame: pd.DataFrame, by: Sequence[str] = ()) -> pd.DataFrame:
    """Each subject's mean of each comparison metric per method (and ``by`` columns),
    over every trial (completed or not), NaN values skipped."""
    keys = ["subject", *by, "method"]
    values = frame[list(COMPARISON_METRICS)].apply(pd.to_numeric, errors="coerce")
    means = pd.concat([frame[keys], values], axis=1).groupby(keys, sort=False).mean()
    return means.reset_index()


def comparison_stats(frame: pd.DataFrame, methods: Sequence[str]) -> tuple[dict, dict]:
    """The ``stats.json`` entries of the comparison metrics.

    Parameters
    ----------
    frame : pandas.DataFrame
        :func:`study_comparison`'s table.
    methods : sequence of str
        The study's methods in order (those without a row are reported absent).

    Returns
    -------
    metrics : dict of str to dict
        Per metric, the shape of the paper's metric entries
        (:meth:`~vsrc.analysis.stats.MetricStats.as_dict`): means, sds, medians, n,
        n_positive of the subject means per method, the rANOVA and Tukey pairs over
        every method, ``completed_only`` (False) and notes.
    by_world : dict of str to dict of str to dict of str to float
        ``{world: {method: {metric: mean over subjects of the subject means}}}``.
    """
    from vsrc.analysis.stats import jsonable, metric_stats

    methods = tuple(methods)
    means = comparison_subject_means(frame)
    metrics = {}
    for metric in COMPARISON_METRICS:
        note = "from the trial logs (vsrc.analysis.comparison); every trial, completed or not"
        metrics[metric] = metric_stats(means, metric, methods, notes=(note,)).as_dict()
    by_world: dict[str, dict] = {}
    if len(frame):
        world_means = comparison_subject_means(frame, by=("world",))
        grouped = world_means.groupby(["world", "method"], sort=False)[list(COMPARISON_METRICS)]
        table = grouped.mean()
        for (world, method), row in table.iterrows():
            by_world.setdefault(str(world), {})[str(method)] = row.to_dict()
        for world in by_world:
            by_world[world] = {m: by_world[world][m] for m in methods if m in by_world[world]}
    return jsonable(metrics), jsonable(by_world)
