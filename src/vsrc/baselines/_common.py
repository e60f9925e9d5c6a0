"""What the five baseline filters share: input handling, parameter checks, diagnostics."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
from numba import njit

from vsrc.core.index import as_points
from vsrc.core.law import as_vector

__all__ = [
    "Diagnostics",
    "boundary_vectors",
    "check_fields",
    "first_quadrant",
    "mirror_points",
    "prepare",
    "prepare3",
    "quadrant_bin",
    "speed_scale3",
]

S_C_DEFAULT = 5.0
"""The stick gain of this robot [m/s per unit stick] (paper Table I, ``Params().S_c``)."""


@dataclass(frozen=True, slots=True)
class Diagnostics:
    """How much a baseline filter cut the operator's command this tick.

    Attributes
    ----------
    scale : float
        ``|command| / |V_H|`` clipped to [0, 1]; 1 when ``V_H`` is zero. For a
        filter that changes the direction (PX4's guidance, ArduPilot's slide, the
        CBF) it is the speed ratio, not a projection.
    limiting_distance : float
        Distance [m] from the robot centre to the obstacle (bin, sector, point,
        polygon trigger) that set the limit; ``inf`` when nothing limited.
    limiting_direction : tuple of float
        Unit vector (world frame) toward that obstacle; (0, 0) when none (three
        components from a filter's 3D form, ``vsrc.baselines.FILTERS3``).
    reason : str
        The filter's own name for what happened (``"free"``, ``"braking"``,
        ``"no-data"``, ``"stop"``, ``"slowdown"``, ``"approach"``, ...).
    extra : dict
        Filter-specific values (bin index, collision time, active constraints, ...).
    """

    scale: float
    limiting_distance: float = math.inf
    limiting_direction: tuple[float, ...] = (0.0, 0.0)
    reason: str = "free"
    extra: dict = field(default_factory=dict)


def speed_scale(cmd_x: float, cmd_y: float, vh_x: float, vh_y: float) -> float:
    """``|cmd| / |V_H|`` clipped to [0, 1] (1 when ``V_H`` is zero)."""
    n = math.hypot(vh_x, vh_y)
    if n == 0.0:
        return 1.0
    return min(1.0, max(0.0, math.hypot(cmd_x, cmd_y) / n))


def speed_scale3(cmd, vh) -> float:
    """``|cmd| / |V_H|`` of 3-vectors clipped to [0, 1] (1 when ``V_H`` is zero)."""
    n = math.hypot(vh[0], vh[1], vh[2])
    if n == 0.0:
        return 1.0
    return min(1.0, max(0.0, math.hypot(cmd[0], cmd[1], cmd[2]) / n))


Vec3 = tuple[float, float, float]


def prepare3(stick, position, velocity, points) -> tuple[Vec3, Vec3, Vec3, np.ndarray]:
    """:func:`prepare` in 3D: the stick clipped per axis to [-1, 1] and the position and
    velocity as float tuples of three, the points a C-contiguous float64 (N, 3) array
    (non-finite points kept: the kernels skip them); ``ValueError`` naming the input."""
    from vsrc.core.law3d import as_points3, as_vector3

    s = as_vector3(stick, "stick")
    p = as_vector3(position, "position")
    v = as_vector3(velocity, "velocity")
    stick3 = (_clip1(float(s[0])), _clip1(float(s[1])), _clip1(float(s[2])))
    q = np.ascontiguousarray(as_points3(points, "points"), dtype=np.float64)
    return (
        stick3,
        (float(p[0]), float(p[1]), float(p[2])),
        (float(v[0]), float(v[1]), float(v[2])),
        q,
    )


def _clip1(x: float) -> float:
    return min(1.0, max(-1.0, x))


def prepare(stick, position, velocity, points):
    """Validate one tick's inputs: stick clipped to [-1, 1], floats, an (N, 2) array.

    Non-finite stick, position or velocity raise ``ValueError`` (the controller's
    job is to not pass them); non-finite *points* are kept here and skipped by
    the kernels (a bad LIDAR return is not seen).
    """
    sx, sy = as_vector(stick, "stick")
    sx = min(1.0, max(-1.0, sx))
    sy = min(1.0, max(-1.0, sy))
    px, py = as_vector(position, "position")
    vx, vy = as_vector(velocity, "velocity")
    q = as_points(points, "points")
    return sx, sy, px, py, vx, vy, q


def boundary_vectors(angles_deg) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (cos, sin) of bin boundaries inside the first quadrant [deg]."""
    a = np.array([math.radians(x) for x in angles_deg], dtype=np.float64)
    return np.array([math.cos(x) for x in a]), np.array([math.sin(x) for x in a])


@njit(cache=True, inline="always")
def first_quadrant(dx, dy):
    """``(q, x, y)``: the quadrant of the direction (dx, dy) by its signs (0 for
    ``dx > 0, dy >= 0``, then counter-clockwise) and the direction turned into the
    first quadrant by an exact swap and sign change; ``q`` -1 for (0, 0)."""
    if dx > 0.0 and dy >= 0.0:
        return 0, dx, dy
    if dx <= 0.0 and dy > 0.0:
        return 1, dy, -dx
    if dx < 0.0 and dy <= 0.0:
        return 2, -dx, -dy
    if dx >= 0.0 and dy < 0.0:
        return 3, -dy, dx
    return -1, 0.0, 0.0


@njit(cache=True, inline="always")
def quadrant_bin(dx, dy, bcos, bsin):
    """Angular bin of the direction (dx, dy) without atan2: ``(quadrant, c)``.

    The quadrant is exact (signs): 0 for ``dx > 0, dy >= 0``, then counter-clockwise
    (the direction (0, 0) gives quadrant 0). The direction is turned into the first
    quadrant by an exact swap and sign change, and ``c`` counts the boundary
    vectors ``(bcos[j], bsin[j])`` it is counter-clockwise of or on (``cross >= 0``).
    The bin of angle θ is then ``quadrant·per_quadrant + c``: the same as
    ``floor(θ / width)`` except for directions within rounding of a boundary.
    """
    q, x, y = first_quadrant(dx, dy)
    if q < 0:
        return 0, 0
    c = 0
    for j in range(bcos.shape[0]):
        c += bcos[j] * y - bsin[j] * x >= 0.0
    return q, c


def check_fields(obj, rules: dict) -> None:
    """Check a frozen params dataclass: every field a finite number obeying its rule.

    ``rules`` maps a field name to ``(predicate, "rule in words", "unit")``;
    boolean and integer fields are given as ``(bool, ...)`` / ``(int, ...)`` types.
    """
    for f in fields(obj):
        value = getattr(obj, f.name)
        rule, text, unit = rules[f.name]
        cls = type(obj).__name__
        if rule is bool:
            if not isinstance(value, bool | int) or value not in (0, 1):
                raise ValueError(f"{cls}.{f.name} must be 0 or 1, got {value!r}")
            object.__setattr__(obj, f.name, bool(value))
            continue
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if not ok or not math.isfinite(value):
            raise ValueError(f"{cls}.{f.name} must be a finite number [{unit}], got {value!r}")
        if not rule(value):
            raise ValueError(f"{cls}.{f.name} must be {text} [{unit}], got {value!r}")
        object.__setattr__(obj, f.name, float(value))


def mirror_points(points) -> np.ndarray:
    """A copy of ``points`` (N, 2) mirrored in the x axis (y -> -y), C-contiguous float64.

    PX4-CP and AP-AVOID compute in their vehicle's body frame, FRD (x forward, y to the
    right: bearings and bin numbers run clockwise, as in their sources); with the
    vehicle facing world +x that frame is the world mirrored in the x axis
    (docs/baselines.md, "Body frames")."""
    out = np.array(points, dtype=np.float64, order="C").reshape(-1, 2)
    out[:, 1] = -out[:, 1]
    return out
