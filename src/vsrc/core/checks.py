"""Input checks shared by every controller (the laws' and the baselines'): one clear
``ValueError`` naming the argument, as the controllers report it (docs/develop.md)."""

from __future__ import annotations

import math

import numpy as np

from vsrc.core.index import as_points
from vsrc.core.law import as_vector

__all__ = [
    "MAX_COORDINATE",
    "check_scan_time",
    "check_time",
    "map_points",
    "optional_number",
    "vectors",
]

MAX_COORDINATE: float = 1e9
"""Largest absolute map coordinate [m] a controller accepts (a million kilometres)."""


def vectors(stick, position, velocity):
    """The three input vectors as pairs of finite floats (:func:`~vsrc.core.law.as_vector`,
    with the common case, three tuples of floats, checked in one expression)."""
    if (
        type(stick) is tuple
        and type(position) is tuple
        and type(velocity) is tuple
        and len(stick) == 2
        and len(position) == 2
        and len(velocity) == 2
    ):
        a, b = stick
        c, d = position
        e, f = velocity
        if (
            type(a) is type(b) is type(c) is type(d) is type(e) is type(f) is float
            # x - x is 0.0 for a finite x, NaN for inf or NaN
            and (a - a) + (b - b) + (c - c) + (d - d) + (e - e) + (f - f) == 0.0
        ):
            return stick, position, velocity
    return (
        as_vector(stick, "stick"),
        as_vector(position, "position"),
        as_vector(velocity, "velocity"),
    )


def optional_number(name: str, value, unit: str) -> float | None:
    """``value`` as a float ``>= 0`` (None stays None); ``ValueError`` naming ``name``."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{name} must be a finite number >= 0 [{unit}], got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a finite number >= 0 [{unit}], got {value!r}")
    return value


def check_time(name: str, value) -> float:
    """A finite time [s] from a plain number; ``ValueError`` naming ``name`` otherwise."""
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.integer | np.floating
    ):
        raise ValueError(f"{name} must be a finite number [s], got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite [s], got {value!r}")
    return value


def check_scan_time(scan_time, now: float | None) -> float:
    """A scan's time [s]: finite and not after the step's own time ``now``."""
    stamp = check_time("scan_time", scan_time)
    if now is not None and stamp > now:
        raise ValueError(f"scan_time must not be after t: {stamp!r} s > {now!r} s")
    return stamp


def map_points(obstacles, parse=as_points, columns: int = 2) -> np.ndarray:
    """The static map as (N, ``columns``) finite points within ``MAX_COORDINATE``
    (``parse(obstacles, name)`` reads the array: :func:`~vsrc.core.index.as_points` for
    2D); ``ValueError``."""
    try:
        points = parse(obstacles, "obstacles (static map)")
    except ValueError:
        raise
    except Exception as exc:  # e.g. OverflowError from a huge integer
        raise ValueError(
            f"obstacles (static map) must be numbers of shape (N, {columns}) [m]: {exc}"
        ) from None
    bad = ~(np.isfinite(points).all(axis=1) & (np.abs(points) <= MAX_COORDINATE).all(axis=1))
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"obstacles (static map) must be finite and within ±{MAX_COORDINATE:g} m, "
            f"got {points[row].tolist()} at row {row}"
        )
    return points
