"""A uniform grid over a static obstacle map, built once and queried every tick."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

__all__ = ["GridArgs", "GridIndex", "as_points"]

# Cells per point the grid aims for (about 4 points a cell in a uniform map),
# and the smallest cell [m]: finer cells only add loop overhead.
_CELLS_PER_POINT = 0.25
_MIN_CELL = 0.05
_MAX_CELLS = 1 << 22
_NO_POINTS = np.zeros((0, 2))
_NO_POINTS.flags.writeable = False


def as_points(obstacles, name: str = "obstacles") -> np.ndarray:
    """Return ``obstacles`` as a C-contiguous float64 array of shape (N, 2).

    ``None`` and empty inputs give shape (0, 2). Raises ``ValueError`` naming
    ``name`` for any other shape. Finiteness is not checked here.
    """
    if obstacles is None:
        return _NO_POINTS
    if (
        type(obstacles) is np.ndarray
        and obstacles.dtype == np.float64
        and obstacles.ndim == 2
        and obstacles.shape[1] == 2
        and obstacles.flags.c_contiguous
    ):
        return obstacles  # already in the kernel's layout: no copy
    try:
        q = np.asarray(obstacles, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numbers of shape (N, 2) [m]: {exc}") from None
    if q.size == 0:
        return _NO_POINTS
    if q.ndim != 2 or q.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2) [m], got shape {q.shape}")
    return np.ascontiguousarray(q)


class GridArgs(NamedTuple):
    """A :class:`GridIndex` as the compiled law reads it (:attr:`GridIndex.args`): the
    sorted points [m], their original indices, the cell offsets, the cells' boxes [m],
    the grid's origin [m], cell size [m] and cells along x and y."""

    points: np.ndarray
    ids: np.ndarray
    start: np.ndarray
    box: np.ndarray
    x0: float
    y0: float
    cell: float
    nx: int
    ny: int


@dataclass(frozen=True, eq=False)
class GridIndex:
    """Points bucketed in a uniform grid of square cells (CSR layout).

    Attributes
    ----------
    points : ndarray, shape (N, 2)
        The points sorted by cell [m].
    ids : ndarray of int64, shape (N,)
        Each sorted point's index in the original array (kept for the tie-break).
    start : ndarray of int64, shape (nx·ny + 1,)
        ``points[start[c]:start[c + 1]]`` lie in cell ``c = iy·nx + ix``.
    box : ndarray, shape (nx·ny, 4)
        Bounding box ``(x0, x1, y0, y1)`` of each cell's points [m] (empty cells:
        ``(inf, -inf, inf, -inf)``); the kernel's cell bounds use it.
    x0, y0 : float
        Grid origin [m]. ``cell`` : float — cell side [m]. ``nx, ny`` : int.
    """

    points: np.ndarray
    ids: np.ndarray
    start: np.ndarray
    box: np.ndarray
    x0: float
    y0: float
    cell: float
    nx: int
    ny: int

    @classmethod
    def build(cls, points: np.ndarray) -> GridIndex:
        """Index finite points of shape (N, 2) [m]."""
        n = points.shape[0]
        if n == 0:
            return cls.empty()
        lo = points.min(axis=0)
        hi = points.max(axis=0)
        w, h = float(hi[0] - lo[0]), float(hi[1] - lo[1])
        target_cells = max(1.0, min(_MAX_CELLS, _CELLS_PER_POINT * n))
        cell = max(_MIN_CELL, math.sqrt(max(w * h, 1e-12) / target_cells))
        # Thin maps (a single wall): cap the cells along the long side too.
        while (math.floor(w / cell) + 1) * (math.floor(h / cell) + 1) > _MAX_CELLS:
            cell *= 2.0
        x0, y0 = float(lo[0]), float(lo[1])
        nx = math.floor(w / cell) + 1
        ny = math.floor(h / cell) + 1
        # Same cell formula as the kernel's query (floor((x - x0) / cell)), so a
        # point inside a query box always falls in a queried cell.
        ix = np.clip(np.floor((points[:, 0] - x0) / cell).astype(np.int64), 0, nx - 1)
        iy = np.clip(np.floor((points[:, 1] - y0) / cell).astype(np.int64), 0, ny - 1)
        key = iy * nx + ix
        order = np.argsort(key, kind="stable")
        counts = np.bincount(key, minlength=nx * ny)
        start = np.zeros(nx * ny + 1, dtype=np.int64)
        np.cumsum(counts, out=start[1:])
        sorted_points = np.ascontiguousarray(points[order])
        box = np.empty((nx * ny, 4))
        box[:, 0::2] = np.inf
        box[:, 1::2] = -np.inf
        full = np.flatnonzero(counts)
        firsts = start[full]
        for col, (axis, reduce) in enumerate(
            [(0, np.minimum), (0, np.maximum), (1, np.minimum), (1, np.maximum)]
        ):
            box[full, col] = reduce.reduceat(sorted_points[:, axis], firsts)
        return cls(
            points=sorted_points,
            ids=order.astype(np.int64),
            start=start,
            box=box,
            x0=x0,
            y0=y0,
            cell=cell,
            nx=nx,
            ny=ny,
        )

    @classmethod
    def empty(cls) -> GridIndex:
        """An index of no points."""
        return cls(
            points=np.zeros((0, 2)),
            ids=np.zeros(0, dtype=np.int64),
            start=np.zeros(1, dtype=np.int64),
            box=np.zeros((0, 4)),
            x0=0.0,
            y0=0.0,
            cell=1.0,
            nx=0,
            ny=0,
        )

    def __len__(self) -> int:
        return self.points.shape[0]

    @functools.cached_property
    def args(self) -> GridArgs:
        """The map as :func:`vsrc.core._kernels.evaluate` takes it (a :class:`GridArgs`)."""
        return GridArgs(
            self.points, self.ids, self.start, self.box, float(self.x0), float(self.y0),
            float(self.cell), int(self.nx), int(self.ny),
        )  # fmt: skip
