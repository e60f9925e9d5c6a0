"""The risk scale on the last leg of a trial: does it jump at the hallway exit?

The paper saw subjects overshoot the last target just past the hallway exit and
blamed the risk scale, which jumps up as the hallway opens (§IV). This module
measures that jump from the trial logs, for any method:

- :func:`risk_scale` — per tick, ``σ = |V| / |V_0|``: the commanded speed as a
  share of what the same law would command with no risk for the same stick, ``V_0``
  (H's ``S_c·S_h·P`` for every law but C, ``S_c·P`` for C). C and H give σ = 1, R1
  its ``1 − C_r``, a rate-limited law the limited scale.
- :func:`exit_profile` — the last leg of one trial, tick by tick: distance past the
  exit ``s`` [m], ``sigma`` [1], ``speed`` [m/s] and the operator's ``stick``
  deflection ``|P|`` [1] (a risk law's low σ met by a stick held at its stop is what
  surges the robot when σ recovers).
- :func:`binned_profile` — many trials pooled and binned by ``s``: medians and
  quartiles per bin (an :class:`ExitProfile`); :func:`exit_profiles` does it for
  each method of a study.

Computing only; :func:`vsrc.analysis.figures.exit_profile_figure` draws the result.

Examples
--------
>>> import numpy as np
>>> risk_scale([[1.0, 0.0], [0.2, 0.0]], [[2.5, 0.0], [0.4, 0.0]]).round(3).tolist()
[0.5, 1.0]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from vsrc.core.params import Params

if TYPE_CHECKING:
    from vsrc.sim.world import World

__all__ = [
    "DEFAULT_BINS",
    "MIN_HUMAN_SPEED",
    "PROFILE_COLUMNS",
    "ExitProfile",
    "binned_profile",
    "exit_axis",
    "exit_profile",
    "exit_profiles",
    "risk_scale",
    "target_span",
]

MIN_HUMAN_SPEED: float = 0.05
"""[m/s] Below this ``|V_H|`` (stick near centre) σ is NaN: a ratio of two near-zero
speeds says nothing about the scale."""

DEFAULT_BINS: np.ndarray = np.linspace(-3.0, 1.5, 19)
"""Bin edges in ``s`` [m]: every 0.25 m from 3 m inside the hallway to 1.5 m past the exit."""

PROFILE_COLUMNS: tuple[str, ...] = (
    "x", "y", "vx", "vy", "stick_x", "stick_y", "cmd_x", "cmd_y", "target",
)  # fmt: skip
"""The log columns :func:`exit_profile` reads (a subset of ``vsrc.engine.trial.LOG_COLUMNS``)."""


def _pairs(value, name: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.ndim == 0 or a.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (..., 2), got shape {a.shape}")
    return a


def risk_scale(stick, cmd, params: Params | None = None, method: str | None = None) -> np.ndarray:
    """The commanded speed as a share of the risk-free law's: ``σ = |cmd| / |V_0(stick)|``.

    Parameters
    ----------
    stick : array_like, shape (..., 2)
        Stick deflection; each axis is clipped to [-1, 1] as the laws do.
    cmd : array_like, shape (..., 2)
        Commanded velocity [m/s] for that stick, under any method.
    params : Params, optional
        The laws' parameters (``S_c``, ``P_c`` are used); Table I defaults if omitted.
    method : str, optional
        The law that made ``cmd``. ``"C"`` has no human scale, so its risk-free
        command is ``V_0 = S_c·P``; every other law (H, R1–R3 and their ``-RL``
        forms, and None) builds on H's ``V_0 = V_H = S_c·S_h·P``.

    Returns
    -------
    ndarray, shape (...)
        σ [1]; NaN where ``|V_0| <`` :data:`MIN_HUMAN_SPEED` or an input is NaN.

    Raises
    ------
    ValueError
        If an input's last axis is not 2 or the two shapes do not broadcast.

    Notes
    -----
    Method H's law (docs/method.md §5, ``vsrc.command("H", …)``): ``P`` = the stick
    clipped per axis, ``S_h = min(1, |P| / P_c)``, ``V_H = S_c·S_h·P``, so
    ``|V_H| = S_c·min(1, |P| / P_c)·|P|``.

    Examples
    --------
    >>> risk_scale([0.0, 0.01], [0.0, 0.0]).tolist()  # stick near centre: no meaning
    nan
    >>> float(risk_scale([2.0, 0.0], [5.0, 0.0]))  # clipped to 1: |V_H| = 5 m/s
    1.0
    """
    params = Params() if params is None else params
    p = np.clip(_pairs(stick, "stick"), -1.0, 1.0)
    v = _pairs(cmd, "cmd")
    try:
        np.broadcast_shapes(p.shape, v.shape)
    except ValueError:
        raise ValueError(
            f"stick and cmd must have matching shapes, got {p.shape} and {v.shape}"
        ) from None
    p_norm = np.hypot(p[..., 0], p[..., 1])
    s_h = 1.0 if method == "C" else np.minimum(1.0, p_norm / params.P_c)
    v_h = params.S_c * s_h * p_norm
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma = np.hypot(v[..., 0], v[..., 1]) / v_h
    return np.where(v_h >= MIN_HUMAN_SPEED, sigma, np.nan)


def exit_axis(world: World) -> tuple[np.ndarray, np.ndarray]:
    """The exit's midpoint ``m`` [m] and the unit vector ``ê`` from it to the last target.

    The same ``ê`` as :func:`vsrc.sim.metrics.overshoot`.

    Examples
    --------
    >>> from vsrc.sim.world import load_world
    >>> m, e = exit_axis(load_world("hallway-1"))
    >>> m.tolist(), e.tolist()
    ([17.0, 7.0], [1.0, 0.0])
    """
    a, b = world.exit
    m = (a + b) / 2.0
    e = world.targets[-1].center - m
    return m, e / np.linalg.norm(e)


def target_span(world: World) -> tuple[float, float]:
    """Where the last target lies along ``s``: its centre ± its radius [m].

    Examples
    --------
    >>> from vsrc.sim.world import load_world
    >>> [round(v, 6) for v in target_span(load_world("hallway-1"))]
    [0.8, 1.2]
    """
    m, e = exit_axis(world)
    target = world.targets[-1]
    centre = float((target.center - m) @ e)
    return centre - target.radius, centre + target.radius


def exit_profile(
    log: pd.DataFrame, world: World, params: Params | None = None, method: str | None = None
) -> pd.DataFrame:
    """The last leg of one trial: distance past the exit, risk scale and speed per tick.

    Parameters
    ----------
    log : pandas.DataFrame
        A trial log with (at least) the columns :data:`PROFILE_COLUMNS`.
    world : World
        The trial's world.
    params : Params, optional
        The laws' parameters of the study (for :func:`risk_scale`); Table I
        defaults if omitted.
    method : str, optional
        The trial's method (for :func:`risk_scale`).

    Returns
    -------
    pandas.DataFrame
        One row per tick with ``target == len(world.targets) - 1`` (on the way to the
        last target), in log order, columns:

        ``s`` [m]
            ``(p − m)·ê`` with ``m``, ``ê`` from :func:`exit_axis`: negative inside
            the hallway, 0 on the exit line.
        ``sigma`` [1]
            :func:`risk_scale` of the tick's stick and command.
        ``speed`` [m/s]
            ``|(vx, vy)|``, the robot's actual speed.
        ``stick`` [1]
            ``|P|``, the stick's deflection with each axis clipped to [-1, 1] as the
            laws do (up to √2 on a diagonal).

    Raises
    ------
    ValueError
        If the log lacks a needed column (the message names it).
    """
    missing = [c for c in PROFILE_COLUMNS if c not in log.columns]
    if missing:
        raise ValueError(
            f"log is missing column(s) {', '.join(missing)} (exit_profile needs "
            f"{', '.join(PROFILE_COLUMNS)})"
        )
    leg = log["target"].to_numpy() == len(world.targets) - 1

    def col(name: str) -> np.ndarray:
        return log[name].to_numpy(dtype=float)[leg]

    m, e = exit_axis(world)
    s = (col("x") - m[0]) * e[0] + (col("y") - m[1]) * e[1]
    stick = np.column_stack([col("stick_x"), col("stick_y")])
    cmd = np.column_stack([col("cmd_x"), col("cmd_y")])
    clipped = np.clip(stick, -1.0, 1.0)
    return pd.DataFrame(
        {
            "s": s,
            "sigma": risk_scale(stick, cmd, params, method),
            "speed": np.hypot(col("vx"), col("vy")),
            "stick": np.hypot(clipped[:, 0], clipped[:, 1]),
        }
    )


@dataclass(frozen=True)
class ExitProfile:
    """Risk scale and speed against distance past the exit, pooled over trials.

    Every array has one value per bin; NaN where a bin holds no (finite) value.

    Attributes
    ----------
    edges : ndarray, shape (B + 1,)
        Bin edges in ``s`` [m]; bin ``i`` is ``[edges[i], edges[i + 1])``.
    s : ndarray, shape (B,)
        Bin centres [m].
    sigma_median, sigma_q1, sigma_q3 : ndarray, shape (B,)
        Median and quartiles of σ [1] over the bin's ticks, NaN ticks left out.
    speed_median, speed_q1, speed_q3 : ndarray, shape (B,)
        Median and quartiles of the speed [m/s] over the bin's ticks.
    stick_median, stick_q1, stick_q3 : ndarray, shape (B,)
        Median and quartiles of the stick deflection ``|P|`` [1] over the bin's
        ticks (NaN where the frames have no ``stick`` column).
    n : ndarray of int, shape (B,)
        Ticks in the bin.
    n_sigma : ndarray of int, shape (B,)
        Ticks in the bin with a finite σ.
    n_trials : ndarray of int, shape (B,)
        Trials with at least one tick in the bin.
    trials : int
        Trials with at least one tick in some bin.
    """

    edges: np.ndarray
    s: np.ndarray
    sigma_median: np.ndarray
    sigma_q1: np.ndarray
    sigma_q3: np.ndarray
    speed_median: np.ndarray
    speed_q1: np.ndarray
    speed_q3: np.ndarray
    stick_median: np.ndarray
    stick_q1: np.ndarray
    stick_q3: np.ndarray
    n: np.ndarray
    n_sigma: np.ndarray
    n_trials: np.ndarray
    trials: int

    def to_dict(self) -> dict[str, list]:
        """The profile as JSON values: lists per bin, NaN as None (``edges`` and
        ``trials`` left out)."""

        def floats(a: np.ndarray) -> list[float | None]:
            return [float(v) if math.isfinite(v) else None for v in a]

        out: dict[str, list] = {"s": floats(self.s)}
        for name in ("sigma_median", "sigma_q1", "sigma_q3", "speed_median", "speed_q1",
                     "speed_q3", "stick_median", "stick_q1", "stick_q3"):  # fmt: skip
            out[name] = floats(getattr(self, name))
        for name in ("n", "n_sigma", "n_trials"):
            out[name] = [int(v) for v in getattr(self, name)]
        return out


def _quartiles(values: np.ndarray) -> tuple[float, float, float]:
    values = values[np.isfinite(values)]
    if not values.size:
        return math.nan, math.nan, math.nan
    q1, q2, q3 = np.percentile(values, [25.0, 50.0, 75.0])
    return float(q2), float(q1), float(q3)


def binned_profile(profiles: Sequence[pd.DataFrame], bins=DEFAULT_BINS) -> ExitProfile:
    """Pool trials' :func:`exit_profile` frames and bin them by ``s``.

    Parameters
    ----------
    profiles : sequence of pandas.DataFrame
        One frame per trial, columns ``s``, ``sigma``, ``speed`` and, optionally,
        ``stick`` (NaN when absent); may be empty.
    bins : array_like, shape (B + 1,)
        Increasing bin edges in ``s`` [m]; default :data:`DEFAULT_BINS`. Ticks
        outside ``[bins[0], bins[-1])`` are left out.

    Returns
    -------
    ExitProfile
        Medians and quartiles over all ticks of all trials in each bin (a slow
        trial puts more ticks in a bin than a fast one).

    Raises
    ------
    ValueError
        If ``bins`` is not increasing with at least two edges, or a frame lacks a
        column.

    Examples
    --------
    >>> frame = pd.DataFrame({"s": [0.1, 0.2, 0.6], "sigma": [0.5, np.nan, 1.0],
    ...                       "speed": [1.0, 2.0, 3.0]})
    >>> p = binned_profile([frame], bins=[0.0, 0.5, 1.0])
    >>> p.s.tolist(), p.sigma_median.tolist(), p.speed_median.tolist(), p.n.tolist()
    ([0.25, 0.75], [0.5, 1.0], [1.5, 3.0], [2, 1])
    """
    edges = np.asarray(bins, dtype=float)
    if edges.ndim != 1 or edges.size < 2 or not np.all(np.diff(edges) > 0):
        raise ValueError(f"bins must be at least two increasing edges [m], got {edges.tolist()}")
    for i, frame in enumerate(profiles):
        missing = [c for c in ("s", "sigma", "speed") if c not in frame.columns]
        if missing:
            raise ValueError(f"profiles[{i}] is missing column(s) {', '.join(missing)}")
    n_bins = edges.size - 1
    frames = [f for f in profiles if len(f)]
    if frames:
        s = np.concatenate([f["s"].to_numpy(dtype=float) for f in frames])
        sigma = np.concatenate([f["sigma"].to_numpy(dtype=float) for f in frames])
        speed = np.concatenate([f["speed"].to_numpy(dtype=float) for f in frames])
        stick = np.concatenate([f["stick"].to_numpy(dtype=float) if "stick" in f.columns
                                else np.full(len(f), np.nan) for f in frames])  # fmt: skip
        trial = np.repeat(np.arange(len(frames)), [len(f) for f in frames])
    else:
        s = sigma = speed = stick = np.zeros(0)
        trial = np.zeros(0, dtype=int)
    idx = np.searchsorted(edges, s, side="right") - 1
    inside = (idx >= 0) & (idx < n_bins) & np.isfinite(s)
    stats = np.full((9, n_bins), np.nan)
    counts = np.zeros((3, n_bins), dtype=int)
    for b in range(n_bins):
        sel = inside & (idx == b)
        stats[:3, b] = _quartiles(sigma[sel])
        stats[3:6, b] = _quartiles(speed[sel])
        stats[6:, b] = _quartiles(stick[sel])
        counts[:, b] = sel.sum(), np.isfinite(sigma[sel]).sum(), np.unique(trial[sel]).size
    centres = (edges[:-1] + edges[1:]) / 2.0
    return ExitProfile(edges, centres, *stats, *counts, int(np.unique(trial[inside]).size))


def exit_profiles(
    profiles: dict[tuple[str, str], list[pd.DataFrame]], methods: Sequence[str]
) -> dict[str, ExitProfile]:
    """Each method's trials, pooled over the worlds and binned (default bins).

    Parameters
    ----------
    profiles : dict of (world, method) to list of pandas.DataFrame
        :attr:`vsrc.analysis.reading.TrialLogs.profiles`.
    methods : sequence of str
        The order of the result; methods without a profile are left out.

    Returns
    -------
    dict of str to ExitProfile
        From :func:`binned_profile`.
    """
    out = {}
    for m in methods:
        frames = [f for (_, method), fs in profiles.items() if method == m for f in fs]
        if frames:
            out[m] = binned_profile(frames)
    return out
