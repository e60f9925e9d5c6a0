"""Sensors that turn a world into the occupied points ``Q`` the laws read (SPEC §7).

Only the perfect-map sensor of the paper's study so far: every wall sampled
densely, seen from everywhere at once, no occlusion, no noise.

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

__all__ = ["DEFAULT_SPACING", "sample_walls"]

DEFAULT_SPACING: float = 0.01
"""Largest gap [m] between neighbouring wall samples of the perfect-map sensor (SPEC §7)."""


def _sample_polyline(vertices: np.ndarray, spacing: float) -> np.ndarray:
    parts = []
    for a, b in zip(vertices[:-1], vertices[1:], strict=True):
        n = max(1, math.ceil(float(np.hypot(*(b - a))) / spacing))  # gaps on this segment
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
        If ``spacing`` is not a finite number > 0.

    Notes
    -----
    With spacing ``s`` the walls' points miss the true wall by at most
    ``R − sqrt(R² − (s/2)²)`` for a robot disk of radius ``R`` (0.0625 mm for
    ``R = 0.2 m``, ``s = 1 cm``), inside the 1 mm contact allowance of SPEC §7.
    """
    if isinstance(spacing, bool) or not isinstance(spacing, int | float):
        raise ValueError(f"spacing must be a number [m], got {spacing!r}")
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing must be finite and > 0 [m], got {spacing!r}")
    if not world.walls:
        return np.empty((0, 2))
    points = np.vstack([_sample_polyline(w, float(spacing)) for w in world.walls])
    _, first = np.unique(points, axis=0, return_index=True)
    return points[np.sort(first)]
