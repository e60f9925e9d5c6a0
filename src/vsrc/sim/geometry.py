"""Plane geometry of walls: segments, distances, contact, crossings and offsets.

Every function is vectorised with numpy and documents the shapes it broadcasts
over. Wall segments travel as one array ``segs`` of shape (S, 4), each row
``[ax, ay, bx, by]`` [m, world frame]; :func:`segments` builds it from a world.

Contact follows docs/method.md §7: the robot disk of radius ``R`` overlaps a wall when the
distance from its centre to the nearest wall segment is below ``R − 1 mm``.

Examples
--------
>>> segs = np.array([[0.0, 0.0, 2.0, 0.0]])  # one wall along the x axis
>>> distance_to_segments([[1.0, 0.5], [3.0, 0.0]], segs).tolist()
[0.5, 1.0]
>>> clearance([1.0, 0.5], segs, robot_radius=0.2).round(12).item()
0.3
>>> bool(in_contact([1.0, 0.1995], segs, robot_radius=0.2))  # within the 1 mm allowance
False
>>> crossed_segment([1.0, -0.1], [1.0, 0.1], [0.0, 0.0], [2.0, 0.0])
True
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vsrc.core.params import ROBOT_RADIUS

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from vsrc.sim.world import World

__all__ = [
    "CONTACT_TOLERANCE",
    "clearance",
    "crossed_segment",
    "distance_to_segments",
    "in_contact",
    "offset_polyline",
    "segments",
    "signed_side",
]

CONTACT_TOLERANCE: float = 1e-3
"""Allowance [m] below the robot radius before a wall counts as touched (docs/method.md §7)."""

_CHUNK = 1 << 18  # points × segments evaluated at once [elements]; bounds the memory used


def segments(world: World) -> np.ndarray:
    """Return every wall segment of a world as one array.

    Parameters
    ----------
    world : World
        The world whose ``walls`` polylines are split into segments.

    Returns
    -------
    ndarray, shape (S, 4)
        Rows ``[ax, ay, bx, by]`` [m], one per pair of consecutive polyline
        vertices, in the order of ``world.walls``. ``S = 0`` for a world without
        walls.
    """
    parts = [np.hstack([w[:-1], w[1:]]) for w in world.walls]
    if not parts:
        return np.empty((0, 4))
    return np.vstack(parts)


def _as_segments(segs: ArrayLike) -> np.ndarray:
    s = np.asarray(segs, dtype=float)
    if s.ndim != 2 or s.shape[1] != 4:
        raise ValueError(f"segs must have shape (S, 4) [m], got shape {s.shape}")
    return s


def _as_points(points: ArrayLike, name: str = "points") -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim == 0 or p.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (..., 2) [m], got shape {p.shape}")
    return p


def distance_to_segments(points: ArrayLike, segs: ArrayLike) -> np.ndarray:
    """Return the distance from each point to the nearest segment.

    Parameters
    ----------
    points : array_like, shape (..., 2)
        Query points [m].
    segs : array_like, shape (S, 4)
        Segments ``[ax, ay, bx, by]`` [m]; zero-length segments act as points.

    Returns
    -------
    ndarray, shape (...)
        Exact Euclidean distance [m] from each point to the closest point of any
        segment; ``inf`` where there are no segments (``S = 0``).

    Examples
    --------
    >>> segs = [[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 1.0, 1.0]]
    >>> distance_to_segments([2.0, 2.0], segs).round(12).item()  # nearest: the end (1, 1)
    1.414213562373
    >>> distance_to_segments(np.empty((0, 2)), segs).shape
    (0,)
    >>> distance_to_segments([0.0, 0.0], np.empty((0, 4))).item()
    inf
    """
    p = _as_points(points)
    s = _as_segments(segs)
    shape = p.shape[:-1]
    q = p.reshape(-1, 2)
    n_points, n_segs = q.shape[0], s.shape[0]
    if n_segs == 0:
        return np.full(shape, np.inf)
    ax, ay = s[:, 0], s[:, 1]
    dx, dy = s[:, 2] - ax, s[:, 3] - ay
    # A zero-length segment has dx = dy = 0, so t = 0 / tiny = 0: its point a.
    dd = np.maximum(dx * dx + dy * dy, 1e-300)
    step = max(1, _CHUNK // n_segs)
    if n_points <= step:  # one pass: the per-tick case
        return np.sqrt(_min_squared_distance(q, ax, ay, dx, dy, dd)).reshape(shape)
    out = np.empty(n_points)
    for i in range(0, n_points, step):
        out[i : i + step] = _min_squared_distance(q[i : i + step], ax, ay, dx, dy, dd)
    return np.sqrt(out).reshape(shape)


def _min_squared_distance(q, ax, ay, dx, dy, dd):
    """Squared distance (N,) from points q (N, 2) to the nearest of the segments (S,)."""
    wx = q[:, 0:1] - ax
    wy = q[:, 1:2] - ay
    t = np.minimum(np.maximum((wx * dx + wy * dy) / dd, 0.0), 1.0)
    ex = wx - t * dx
    ey = wy - t * dy
    return np.minimum.reduce(ex * ex + ey * ey, axis=1)


def clearance(points: ArrayLike, segs: ArrayLike, robot_radius: float = ROBOT_RADIUS) -> np.ndarray:
    """Return the gap between the robot disk and the nearest wall.

    Parameters
    ----------
    points : array_like, shape (..., 2)
        Robot centres [m].
    segs : array_like, shape (S, 4)
        Wall segments [m].
    robot_radius : float
        Robot radius ``R`` [m].

    Returns
    -------
    ndarray, shape (...)
        ``distance − R`` [m]; negative where the disk overlaps a wall.
    """
    return distance_to_segments(points, segs) - robot_radius


def in_contact(
    points: ArrayLike, segs: ArrayLike, robot_radius: float = ROBOT_RADIUS
) -> np.ndarray:
    """Return whether the robot disk touches a wall (docs/method.md §7).

    Parameters
    ----------
    points : array_like, shape (..., 2)
        Robot centres [m].
    segs : array_like, shape (S, 4)
        Wall segments [m].
    robot_radius : float
        Robot radius ``R`` [m].

    Returns
    -------
    ndarray of bool, shape (...)
        True where the distance to the nearest segment is below
        ``R − CONTACT_TOLERANCE`` (``R − 1 mm``).
    """
    return distance_to_segments(points, segs) < robot_radius - CONTACT_TOLERANCE


def signed_side(p: ArrayLike, a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Return the signed distance from points to the line through ``a`` and ``b``.

    Parameters
    ----------
    p : array_like, shape (..., 2)
        Points [m].
    a, b : array_like, shape (2,)
        Two distinct points on the line [m]; ``a → b`` fixes its direction.

    Returns
    -------
    ndarray, shape (...)
        Distance [m] from each point to the line, positive on the left of
        ``a → b`` (counter-clockwise side), negative on the right, 0 on it.

    Raises
    ------
    ValueError
        If ``a`` and ``b`` coincide.

    Examples
    --------
    >>> signed_side([[0.0, 2.0], [0.0, -1.0]], [0.0, 0.0], [1.0, 0.0]).tolist()
    [2.0, -1.0]
    """
    q = _as_points(p, "p")
    a = _as_points(a, "a").reshape(2)
    b = _as_points(b, "b").reshape(2)
    d = b - a
    length = float(np.hypot(d[0], d[1]))
    if not length > 0:
        raise ValueError(f"a and b must be distinct points [m], got a = b = {a.tolist()}")
    return (d[0] * (q[..., 1] - a[1]) - d[1] * (q[..., 0] - a[0])) / length


def crossed_segment(p0: ArrayLike, p1: ArrayLike, a: ArrayLike, b: ArrayLike) -> bool | np.ndarray:
    """Return whether the move ``p0 → p1`` crosses the segment ``a–b``.

    The move crosses when its ends lie on different sides of the line ``a b``,
    counting a point on the line as being on the right (half-open: side > 0
    versus side ≤ 0), and the line ``p0 p1`` meets the line ``a b`` within the
    segment ``a–b`` (its ends included). A path that touches the line and turns
    back therefore crosses zero or two times, never once, and a path that passes
    through crosses exactly once. ``signed_side(p1, a, b) > 0`` tells the
    direction: the move ended on the left of ``a → b``.

    Parameters
    ----------
    p0, p1 : array_like, shape (..., 2)
        Start and end of each move [m]; broadcast against each other.
    a, b : array_like, shape (2,)
        Ends of the segment [m], distinct.

    Returns
    -------
    bool or ndarray of bool, shape (...)
        A plain ``bool`` for a single move, else one value per move.

    Raises
    ------
    ValueError
        If ``a`` and ``b`` coincide.

    Examples
    --------
    >>> a, b = [0.0, 0.0], [2.0, 0.0]
    >>> crossed_segment([1.0, -1.0], [1.0, 1.0], a, b)
    True
    >>> crossed_segment([3.0, -1.0], [3.0, 1.0], a, b)  # passes beyond the end b
    False
    >>> crossed_segment([1.0, -1.0], [1.0, 0.0], a, b)  # stops on the segment: not yet across
    False
    >>> crossed_segment([1.0, 0.0], [1.0, 1.0], a, b)  # leaves it to the left: across
    True
    >>> crossed_segment([[1.0, -1.0], [5.0, -1.0]], [[1.0, 1.0], [5.0, 1.0]], a, b).tolist()
    [True, False]
    """
    q0 = _as_points(p0, "p0")
    q1 = _as_points(p1, "p1")
    a = _as_points(a, "a").reshape(2)
    b = _as_points(b, "b").reshape(2)
    s0 = signed_side(q0, a, b)
    s1 = signed_side(q1, a, b)
    changes = (s0 > 0) != (s1 > 0)
    denom = np.where(changes, s0 - s1, 1.0)  # nonzero wherever the sides differ
    t = s0 / denom
    c = q0 + t[..., None] * (q1 - q0)  # where the move meets the line
    d = b - a
    u = ((c[..., 0] - a[0]) * d[0] + (c[..., 1] - a[1]) * d[1]) / (d[0] * d[0] + d[1] * d[1])
    out = changes & (u >= 0.0) & (u <= 1.0)
    if out.ndim == 0:
        return bool(out)
    return out


def offset_polyline(points: ArrayLike, offset: float) -> np.ndarray:
    """Return the polyline shifted sideways by ``offset``, with mitre joints.

    Each segment moves by ``offset`` along its left normal; consecutive shifted
    segments are extended or cut to meet at one vertex (a mitre joint), so the
    result stays exactly ``|offset|`` from the input along every segment. Two
    offsets ``±w/2`` of a centreline are the walls of a corridor of width ``w``.

    Parameters
    ----------
    points : array_like, shape (K, 2)
        Polyline vertices [m], ``K ≥ 2``, no zero-length segment and no turn of
        180°.
    offset : float
        Sideways shift [m], positive to the left of the direction of travel.

    Returns
    -------
    ndarray, shape (K, 2)
        The offset vertices [m]: the ends are shifted along the end segments'
        normals, each inner vertex ``v`` becomes
        ``v + offset·(n₀ + n₁)/(1 + n₀·n₁)`` for the unit normals ``n₀, n₁`` of the
        segments meeting there.

    Raises
    ------
    ValueError
        If the polyline has fewer than 2 points, a zero-length segment, or
        reverses direction at a vertex (the mitre is undefined).

    Examples
    --------
    >>> offset_polyline([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]], 0.5).tolist()  # left turn
    [[0.0, 0.5], [1.5, 0.5], [1.5, 2.0]]
    """
    v = np.asarray(points, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 2:
        raise ValueError(f"points must have shape (K, 2) with K >= 2 [m], got shape {v.shape}")
    d = np.diff(v, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    if np.any(length == 0):
        i = int(np.argmax(length == 0))
        raise ValueError(f"points[{i}] and points[{i + 1}] coincide (zero-length segment)")
    u = d / length[:, None]
    n = np.column_stack([-u[:, 1], u[:, 0]])  # left normals
    out = np.empty_like(v)
    out[0] = v[0] + offset * n[0]
    out[-1] = v[-1] + offset * n[-1]
    cos = np.sum(n[:-1] * n[1:], axis=1)
    if np.any(cos <= -1.0 + 1e-12):
        i = int(np.argmax(cos <= -1.0 + 1e-12)) + 1
        raise ValueError(f"the polyline reverses at points[{i}]; the mitre is undefined")
    out[1:-1] = v[1:-1] + offset * (n[:-1] + n[1:]) / (1.0 + cos)[:, None]
    return out
