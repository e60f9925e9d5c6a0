"""Sensors that turn a world into the occupied points ``Q`` the laws read (docs/method.md §7).

Only the perfect-map sensor of the paper's study so far: every wall sampled
densely, seen from everywhere at once, no occlusion, no noise.

The sampling is bounded: :func:`sample_walls` refuses to make more than
:data:`MAX_SAMPLES` (3·10⁶) points, about 48 MiB, and says so before it allocates
anything. Every world that loads fits at the default 1 cm spacing: its walls total
at most ``vsrc.sim.world.MAX_WALL_LENGTH`` = 20 km (2·10⁶ gaps of 1 cm) in at most
``MAX_WALL_POINTS`` = 10⁵ vertices (one extra point per segment at most).

Examples
--------
>>> from vsrc.sim.world import Target, World
>>> world = World("wall", "", [0, 1], [[[0, 0], [0.025, 0]]], [[1, 0], [1, 1]], [Target([0, 2])])
>>> sample_walls(world, spacing=0.01).tolist()  # 2.5 cm at <= 1 cm: 3 gaps of 0.8333 cm
[[0.0, 0.0], [0.008333333333333333, 0.0], [0.016666666666666666, 0.0], [0.025, 0.0]]
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from vsrc.sim.world import World

__all__ = ["DEFAULT_SPACING", "MAX_SAMPLES", "sample_walls"]

DEFAULT_SPACING: float = 0.01
"""Largest gap [m] between neighbouring wall samples of the perfect-map sensor
(docs/method.md §7)."""

MAX_SAMPLES: int = 3_000_000
"""Most points :func:`sample_walls` returns: 20 km of wall at 1 cm, with room to spare."""


def _gaps(vertices: np.ndarray, spacing: float) -> np.ndarray:
    """Pieces per segment (float, so that a huge count cannot overflow): ceil(len / spacing)."""
    d = np.diff(vertices, axis=0)
    with np.errstate(over="ignore", invalid="ignore"):
        return np.maximum(1.0, np.ceil(np.hypot(d[:, 0], d[:, 1]) / spacing))


def _sample_polyline(vertices: np.ndarray, gaps: np.ndarray) -> np.ndarray:
    parts = []
    for a, b, n in zip(vertices[:-1], vertices[1:], gaps.astype(np.int64).tolist(), strict=True):
        t = np.arange(n)[:, None] / n
        parts.append(a + t * (b - a))  # a included, b left to the next segment
    parts.append(vertices[-1:])
    return np.vstack(parts)


def sample_walls(world: World, spacing: float = DEFAULT_SPACING) -> np.ndarray:
    """Return points along every wall, no further apart than ``spacing``.

    Each wall segment is cut into the fewest equal pieces no longer than
    ``spacing``; the cut points and both segment ends are returned. A point shared
    by two segments or walls (a polyline vertex, a closed loop's first point, a
    wall that ends on another wall's vertex) appears once.

    Parameters
    ----------
    world : World
        The world whose ``walls`` are sampled.
    spacing : float
        Largest distance [m] between consecutive samples along a segment, ``> 0``.

    Returns
    -------
    ndarray, shape (N, 2)
        The occupied points ``Q`` [m], wall by wall and along each wall in order;
        ``N = 0`` for a world without walls.

    Raises
    ------
    ValueError
        If ``spacing`` is not a finite number > 0, a wall vertex is not finite, or
        the samples would number more than :data:`MAX_SAMPLES`; the message gives
        the walls' total length, the spacing and the count, and nothing is
        allocated beyond the per-segment counts.

    Notes
    -----
    With spacing ``s`` the walls' points miss the true wall by at most
    ``R − sqrt(R² − (s/2)²)`` for a robot disk of radius ``R`` (0.0625 mm for
    ``R = 0.2 m``, ``s = 1 cm``), inside the 1 mm contact allowance of docs/method.md §7.
    """
    if isinstance(spacing, bool) or not isinstance(spacing, int | float):
        raise ValueError(f"spacing must be a number [m], got {spacing!r}")
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing must be finite and > 0 [m], got {spacing!r}")
    if not world.walls:
        return np.empty((0, 2))
    walls = [np.asarray(w, dtype=float).reshape(-1, 2) for w in world.walls]
    for j, w in enumerate(walls):
        if not np.isfinite(w).all():
            raise ValueError(f"walls[{j}] has a vertex that is not finite; cannot sample it")
    spacing = float(spacing)
    gaps = [_gaps(w, spacing) for w in walls]
    count = sum(float(g.sum()) + 1.0 for g in gaps)  # float: no overflow, inf stays inf
    if not count <= MAX_SAMPLES:
        length = sum(float(np.hypot(*np.diff(w, axis=0).T).sum()) for w in walls)
        raise ValueError(
            f"sampling walls of total length {length:.6g} m every {spacing:g} m would make "
            f"{count:.3g} points, more than the {MAX_SAMPLES} this sensor makes; "
            "use a larger spacing or shorter walls"
        )
    points = np.vstack([_sample_polyline(w, g) for w, g in zip(walls, gaps, strict=True)])
    _, first = np.unique(points, axis=0, return_index=True)
    return points[np.sort(first)]
