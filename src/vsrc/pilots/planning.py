"""Route planning for worlds without a ``route``: start → each target in order, clear of walls.

A subject in the paper was told the order of the targets and saw the whole map; a
synthetic pilot needs the same instruction as a path. Built-in worlds ship one
(``World.route``); for any other world :func:`plan_route` makes one:

1. an occupancy grid over the map (``resolution`` [m] cells) whose free cells are
   at least ``clearance`` [m] from every wall segment (exact segment distances);
2. for each leg (start → target 1, target 1 → target 2, …) a shortest path on the
   8-connected grid of free cells, each step costing its length times
   ``1 + 3·max(0, preferred − d)/preferred`` where ``d`` is the cells' distance to
   the nearest wall [m] — so the path keeps to the middle of a corridor narrower
   than ``2·preferred`` and to ``preferred`` from walls elsewhere;
3. shortcut smoothing ("string pulling"): from each kept vertex, jump to the
   farthest later grid vertex that a straight segment reaches while staying at
   least ``min(preferred, least distance of the skipped grid vertices)`` from the
   walls (checked densely with exact distances); the result is a few straight
   segments.

Every vertex of the grid path, and every point of the smoothed segments, is then at
least ``clearance`` from the walls, except where the leg's own end points (start or a
target) are closer than that: a leg always starts and ends exactly at them.

Examples
--------
>>> from vsrc.sim.world import Target, World
>>> room = World(name="room", description="", start=[0.5, 0.5],
...              walls=[[[0, 0], [4, 0], [4, 3], [0, 3], [0, 0]], [[2, 0], [2, 2]]],
...              exit=[[2, 2], [2, 3]], targets=[Target([3.5, 0.5])])
>>> path = plan_route(room)
>>> path[0].tolist(), path[-1].tolist()
([0.5, 0.5], [3.5, 0.5])
>>> bool(route_clearance(path, room).min() >= 0.3)
True
"""

from __future__ import annotations

import math

import numpy as np

from vsrc.sim.geometry import distance_to_segments, segments
from vsrc.sim.world import World

__all__ = ["plan_route", "route_clearance"]

_MAX_CELLS = 2_000_000  # grid size limit; the resolution is coarsened to stay below it
_PENALTY = 3.0  # extra cost per metre at the clearance limit, relative to open space [1]


def route_clearance(path: np.ndarray, world: World, spacing: float = 0.01) -> np.ndarray:
    """Return the distance from densely sampled points of a polyline to the nearest wall.

    Parameters
    ----------
    path : array_like, shape (M, 2)
        Polyline vertices [m], ``M ≥ 1``.
    world : World
        The walls.
    spacing : float
        Largest gap between samples along each segment [m]; the vertices are included.

    Returns
    -------
    ndarray, shape (K,)
        Distance [m] from each sample to the nearest wall segment (``inf`` without walls).
    """
    samples = _densify(np.asarray(path, dtype=float).reshape(-1, 2), spacing)
    return distance_to_segments(samples, segments(world))


def plan_route(
    world: World,
    *,
    clearance: float = 0.3,
    preferred: float = 0.5,
    resolution: float = 0.05,
    margin: float = 1.0,
) -> np.ndarray:
    """Plan a path from ``world.start`` through every target in order, clear of the walls.

    Parameters
    ----------
    world : World
        Walls, start and targets; ``world.route`` is ignored.
    clearance : float
        Least distance from the path to any wall segment [m], ``> 0``. The default
        0.3 m is the robot radius (0.2 m) plus 0.1 m; a 1 m hallway leaves a band of
        ±0.2 m around its centreline.
    preferred : float
        Distance from the walls the path keeps to where it can [m], ``≥ clearance``.
    resolution : float
        Grid cell size [m], ``> 0``; coarsened if the grid would exceed 2·10⁶ cells.
    margin : float
        Grid extent beyond the walls, start and targets [m], ``≥ 0``.

    Returns
    -------
    ndarray, shape (M, 2)
        Polyline vertices [m]: ``world.start`` first, each target centre as a vertex,
        in order, the last target last.

    Raises
    ------
    ValueError
        For a bad argument, or when no free path joins two consecutive points (the
        message names the leg).

    Notes
    -----
    See the module docstring for the method (grid, weighted shortest paths, shortcut
    smoothing). Cost: a few tenths of a second for a 25 m × 12 m world at 5 cm.
    """
    for name, value, ok in (
        ("clearance", clearance, clearance > 0),
        ("preferred", preferred, preferred >= clearance),
        ("resolution", resolution, resolution > 0),
        ("margin", margin, margin >= 0),
    ):
        if not (math.isfinite(value) and ok):
            rule = "≥ clearance" if name == "preferred" else "> 0" if name != "margin" else "≥ 0"
            raise ValueError(
                f"plan_route: {name} must be a finite number {rule} [m], got {value!r}"
            )
    segs = segments(world)
    stops = np.vstack([world.start[None, :], *(t.center[None, :] for t in world.targets)])
    pts = np.vstack([stops, *world.walls]) if world.walls else stops
    lo = pts.min(axis=0) - margin - resolution
    hi = pts.max(axis=0) + margin + resolution
    area = float(np.prod(hi - lo))
    h = max(resolution, math.sqrt(area / _MAX_CELLS))
    nx = int(math.ceil((hi[0] - lo[0]) / h)) + 1
    ny = int(math.ceil((hi[1] - lo[1]) / h)) + 1
    gx = lo[0] + h * np.arange(nx)
    gy = lo[1] + h * np.arange(ny)
    cells = np.stack(np.meshgrid(gx, gy), axis=-1).reshape(-1, 2)  # row-major: index = iy·nx + ix
    dist = distance_to_segments(cells, segs)
    free = dist >= clearance
    graph = _grid_graph(free, dist, nx, ny, h, preferred)

    free_idx = np.flatnonzero(free)
    if free_idx.size == 0:
        raise ValueError(f"plan_route: no point of the map is {clearance} m from the walls")
    ends = [int(free_idx[np.argmin(np.sum((cells[free_idx] - p) ** 2, axis=1))]) for p in stops]
    from scipy.sparse.csgraph import dijkstra  # here: ~0.15 s to import, rarely needed

    _, pred = dijkstra(graph, directed=False, indices=ends[:-1], return_predecessors=True)

    path = [stops[0]]
    for leg in range(len(stops) - 1):
        chain = [ends[leg + 1]]
        while chain[-1] != ends[leg]:
            prev = int(pred[leg, chain[-1]])
            if prev < 0:
                what = "start" if leg == 0 else f"targets[{leg - 1}]"
                raise ValueError(
                    f"plan_route: no path from {what} to targets[{leg}] keeping {clearance} m "
                    "from the walls"
                )
            chain.append(prev)
        chain.reverse()
        raw = np.vstack([stops[leg][None, :], cells[chain], stops[leg + 1][None, :]])
        d_ends = (_dist_at(stops[leg], segs), _dist_at(stops[leg + 1], segs))
        raw_d = np.concatenate([[d_ends[0]], dist[chain], [d_ends[1]]])
        smooth = _shortcut(raw, raw_d, segs, preferred, h)
        path.extend(smooth[1:])
    return _drop_repeats(np.array(path))


def _dist_at(p: np.ndarray, segs: np.ndarray) -> float:
    """Distance [m] from one point to the nearest wall segment."""
    return float(distance_to_segments(p, segs))


def _grid_graph(free, dist, nx, ny, h, preferred):
    """Sparse undirected graph of 8-connected free cells; weights = length × mean cost."""
    cost = 1.0 + _PENALTY * np.clip(preferred - dist, 0.0, None) / preferred
    grid_free = free.reshape(ny, nx)
    grid_cost = cost.reshape(ny, nx)
    index = np.arange(nx * ny).reshape(ny, nx)
    rows, cols, weights = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        y0, y1 = 0, ny - dy
        x0, x1 = max(0, -dx), nx - max(0, dx)
        a = (slice(y0, y1), slice(x0, x1))
        b = (slice(y0 + dy, y1 + dy), slice(x0 + dx, x1 + dx))
        ok = grid_free[a] & grid_free[b]
        rows.append(index[a][ok])
        cols.append(index[b][ok])
        weights.append(h * math.hypot(dx, dy) * 0.5 * (grid_cost[a][ok] + grid_cost[b][ok]))
    n = nx * ny
    from scipy.sparse import coo_matrix

    return coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    ).tocsr()


def _densify(path: np.ndarray, spacing: float) -> np.ndarray:
    """Points along a polyline at most ``spacing`` apart [m], vertices included."""
    if len(path) < 2:
        return path.copy()
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, int(math.ceil(float(np.hypot(*(b - a))) / spacing)))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.vstack(out)


def _segment_ok(a, b, need, segs, spacing) -> bool:
    """Whether every point of segment a–b is at least ``need`` [m] from the walls."""
    return bool(distance_to_segments(_densify(np.array([a, b]), spacing), segs).min() >= need)


def _shortcut(raw: np.ndarray, raw_d: np.ndarray, segs: np.ndarray, preferred, h) -> np.ndarray:
    """Greedy string pulling with a galloping search; every kept jump is checked."""
    spacing = h / 2
    out = [raw[0]]
    i, m = 0, len(raw) - 1
    while i < m:
        good, step = i + 1, 1

        def ok(j: int, i: int = i) -> bool:
            need = min(preferred, float(raw_d[i : j + 1].min())) - 1e-9
            return _segment_ok(raw[i], raw[j], need, segs, spacing)

        while good + step <= m and ok(good + step):
            good += step
            step *= 2
        bad = min(good + step, m + 1)
        while bad - good > 1:  # ok(good) holds; ok(bad) fails or is past the end
            mid = (good + bad) // 2
            if ok(mid):
                good = mid
            else:
                bad = mid
        out.append(raw[good])
        i = good
    return np.array(out)


def _drop_repeats(path: np.ndarray) -> np.ndarray:
    """Remove vertices equal (within 1 µm) to the previous one."""
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.hypot(*(np.diff(path, axis=0).T)) > 1e-6
    return path[keep]
