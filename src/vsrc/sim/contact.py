"""Solid walls: the simulator's contact rule, for any vehicle (docs/method.md §6).

A vehicle (:class:`~vsrc.sim.plants.Plant`) proposes where one tick takes it; the
walls decide where it goes. :func:`resolve_contact` is the rule every trial loop
applies after a plant's step: the move is swept against the walls
(:func:`solid_move`: continuous collision, the centre kept at distance ``>= r_s = R −
CONTACT_TOLERANCE`` from every wall segment, sliding along the walls it touches), and
the plant is told the corrected state when the walls changed it.
:func:`nearest_distance` gives the distance to the walls behind a log's ``contact``
and ``clearance``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "SOLID_CONTACT",
    "nearest_distance",
    "resolve_contact",
    "slide",
    "solid_move",
]


@njit(cache=True)
def nearest_distance(points, segs):
    """Distance [m] from each point (N, 2) to the nearest segment (S, 4) ``ax, ay, bx, by``.

    ``vsrc.sim.geometry.distance_to_segments`` in one pass, with the same arithmetic
    element by element (a test ties the two); inf without segments.
    """
    n = points.shape[0]
    out = np.full(n, np.inf)
    ns = segs.shape[0]
    if ns == 0:
        return out
    ax = segs[:, 0].copy()
    ay = segs[:, 1].copy()
    dx = segs[:, 2] - ax
    dy = segs[:, 3] - ay
    dd = np.maximum(dx * dx + dy * dy, 1e-300)
    for i in range(n):
        qx = points[i, 0]
        qy = points[i, 1]
        best = np.inf
        for j in range(ns):
            wx = qx - ax[j]
            wy = qy - ay[j]
            t = min(max((wx * dx[j] + wy * dy[j]) / dd[j], 0.0), 1.0)
            ex = wx - t * dx[j]
            ey = wy - t * dy[j]
            d2 = ex * ex + ey * ey
            if d2 < best:
                best = d2
        out[i] = math.sqrt(best)
    return out


# Solid walls (docs/method.md §6): the swept move of the robot centre, kept at distance
# >= r_s = R - CONTACT_TOLERANCE from every wall segment.

SOLID_PASSES = 4
"""Most move-and-slide passes of one tick; a move still blocked after them stops."""
SOLID_SKIN = 1e-9
"""Depth [m] a move must reach inside the ``r_s`` capsule of a segment to count as a
hit: shallower grazes (rounding, a slide of ~1e-17 m/s into the wall) are left to the
final projection."""
SOLID_CONTACT = 1e-9
"""A segment is touched (its constraint active, the log's ``contact``) when the centre
is within ``r_s + SOLID_CONTACT`` [m] of it."""
SOLID_VEL_EPS = 1e-12
"""Normal velocity [m/s] below which a touched wall counts as pushed into."""
SOLID_MARGIN = 1e-3
"""Margin [m] of the broad phase's box around the move."""


@njit(cache=True)
def _nearest_on(qx, qy, ax, ay, bx, by):
    """(ex, ey, d): the vector from the segment's nearest point to q, and its length."""
    dx = bx - ax
    dy = by - ay
    dd = max(dx * dx + dy * dy, 1e-300)
    t = min(max(((qx - ax) * dx + (qy - ay) * dy) / dd, 0.0), 1.0)
    ex = qx - (ax + t * dx)
    ey = qy - (ay + t * dy)
    return ex, ey, math.sqrt(ex * ex + ey * ey)


@njit(cache=True)
def _disk_interval(wx, wy, mx, my, a, r):
    """(s_in, s_out) of the line ``w + s·m`` (``a = m·m > 0``) inside the open disk of
    radius r at the origin; (inf, -inf) when it misses or only grazes."""
    b = wx * mx + wy * my
    c = wx * wx + wy * wy - r * r
    disc = b * b - a * c
    if disc <= 0.0:
        return math.inf, -math.inf
    sq = math.sqrt(disc)
    return (-b - sq) / a, (-b + sq) / a


@njit(cache=True)
def _capsule_interval(qx, qy, mx, my, ax, ay, bx, by, r):
    """(s_in, s_out) of the line ``q + s·m`` inside the open capsule of radius r around
    the segment a–b (points closer than r to it): the capsule is convex and the union
    of the two end disks and the rectangle, so its interval runs from the smallest
    entry to the largest exit of the three. (inf, -inf) when the line misses it."""
    a = mx * mx + my * my
    s_in = math.inf
    s_out = -math.inf
    i0, o0 = _disk_interval(qx - ax, qy - ay, mx, my, a, r)
    if i0 < o0:
        s_in = min(s_in, i0)
        s_out = max(s_out, o0)
    i1, o1 = _disk_interval(qx - bx, qy - by, mx, my, a, r)
    if i1 < o1:
        s_in = min(s_in, i1)
        s_out = max(s_out, o1)
    ex = bx - ax
    ey = by - ay
    length = math.sqrt(ex * ex + ey * ey)
    if length > 0.0:
        ux = ex / length
        uy = ey / length
        x0 = (qx - ax) * ux + (qy - ay) * uy
        y0 = (qy - ay) * ux - (qx - ax) * uy
        mu = mx * ux + my * uy
        mv = my * ux - mx * uy
        lo = -math.inf
        hi = math.inf
        if mu == 0.0:
            if not (0.0 < x0 < length):
                hi = -math.inf
        else:
            t1 = -x0 / mu
            t2 = (length - x0) / mu
            lo = max(lo, min(t1, t2))
            hi = min(hi, max(t1, t2))
        if mv == 0.0:
            if not (-r < y0 < r):
                hi = -math.inf
        else:
            t1 = (-r - y0) / mv
            t2 = (r - y0) / mv
            lo = max(lo, min(t1, t2))
            hi = min(hi, max(t1, t2))
        if lo < hi:
            s_in = min(s_in, lo)
            s_out = max(s_out, hi)
    return s_in, s_out


@njit(cache=True)
def _slide(qx, qy, wx, wy, segs, cand, nc, r_s):
    """The velocity with its component into every touched segment removed; (0, 0) if
    it still pushes into one after SOLID_PASSES sweeps (an acute corner)."""
    for _ in range(SOLID_PASSES):
        changed = False
        for c in range(nc):
            j = cand[c]
            ex, ey, d = _nearest_on(qx, qy, segs[j, 0], segs[j, 1], segs[j, 2], segs[j, 3])
            if d > r_s + SOLID_CONTACT or d == 0.0:
                continue
            nx = ex / d
            ny = ey / d
            vn = wx * nx + wy * ny
            if vn < -SOLID_VEL_EPS:
                wx -= vn * nx
                wy -= vn * ny
                changed = True
        if not changed:
            return wx, wy
    return 0.0, 0.0


@njit(cache=True)
def solid_move(px, py, vx, vy, dt, segs, r_s):
    """One tick's move of the robot centre among solid walls; returns ``(x, y, vx, vy)``.

    The rule (docs/method.md §6): from ``p`` with velocity ``v`` (after the
    acceleration limit), the fraction ``f`` = 1 of the move ``v·dt`` remains. Each
    pass (at most :data:`SOLID_PASSES`): (1) for every segment the centre touches
    (within ``r_s + 1e-9`` m), with ``n`` the unit vector from the segment's nearest
    point to the centre (radial at an end point), remove the velocity's component into
    it, ``v ← v − min(0, v·n)·n``, sweeping over the touched segments until none is
    pushed into (a corner: two; ``v`` = 0 if one still is after SOLID_PASSES sweeps);
    (2) sweep the centre along ``f·v·dt`` (continuous collision: the line of the move
    against every segment's capsule of radius ``r_s``); a move that reaches deeper
    than 1e-9 m into a capsule is a hit, and the centre moves to the earliest point
    where it reaches distance ``r_s`` (fraction ``τ`` of the move), leaving
    ``f ← f·(1 − τ)`` for the next pass; without a hit it moves the whole way and the
    tick ends. If the last pass still hits, ``v`` = 0 there. Finally a centre left
    closer than ``r_s`` (rounding, grazes under 1e-9 m) is pushed out along ``n`` to
    ``r_s`` exactly. The velocity kept is the slid one: no bounce, no friction. A move
    never crosses a segment (it would pass at distance 0 < r_s).

    Broad phase: only segments whose bounding box meets the box of half-side
    ``|v|·dt + r_s + 1 mm`` around ``p`` are tested. Without a hit the move is
    ``p + v·dt`` computed as the ghost walls compute it.
    """
    x, y, wx, wy, _touched = _sweep(px, py, vx, vy, dt, segs, r_s)
    return x, y, wx, wy


@njit(cache=True)
def _sweep(px, py, vx, vy, dt, segs, r_s):
    """:func:`solid_move`, and whether a wall changed the move (a slide, a hit or the
    final projection): ``(x, y, vx, vy, touched)``."""
    ns = segs.shape[0]
    reach = math.sqrt(vx * vx + vy * vy) * dt + r_s + SOLID_MARGIN
    cand = np.empty(ns, dtype=np.int64)
    nc = 0
    for j in range(ns):
        if (
            min(segs[j, 0], segs[j, 2]) <= px + reach
            and max(segs[j, 0], segs[j, 2]) >= px - reach
            and min(segs[j, 1], segs[j, 3]) <= py + reach
            and max(segs[j, 1], segs[j, 3]) >= py - reach
        ):
            cand[nc] = j
            nc += 1
    if nc == 0:
        return px + vx * dt, py + vy * dt, vx, vy, False
    qx = px
    qy = py
    wx = vx
    wy = vy
    f = 1.0
    r_in = r_s - SOLID_SKIN
    blocked = True
    touched = False
    for _ in range(SOLID_PASSES):
        sx, sy = _slide(qx, qy, wx, wy, segs, cand, nc, r_s)
        touched = touched or sx != wx or sy != wy
        wx, wy = sx, sy
        mx = wx * dt if f == 1.0 else wx * (dt * f)
        my = wy * dt if f == 1.0 else wy * (dt * f)
        if mx * mx + my * my == 0.0:  # no move, or one whose square underflows (< 1e-154 m)
            blocked = False
            break
        tau = math.inf
        for c in range(nc):
            j = cand[c]
            ax, ay, bx, by = segs[j, 0], segs[j, 1], segs[j, 2], segs[j, 3]
            s_in, s_out = _capsule_interval(qx, qy, mx, my, ax, ay, bx, by, r_in)
            if s_in < 1.0 and s_out > 0.0:
                e_in, _e = _capsule_interval(qx, qy, mx, my, ax, ay, bx, by, r_s)
                tau = min(tau, max(0.0, e_in))
        if tau == math.inf:
            qx = qx + mx
            qy = qy + my
            blocked = False
            break
        touched = True
        qx = qx + tau * mx
        qy = qy + tau * my
        f = f * (1.0 - tau)
    if blocked:
        wx = 0.0
        wy = 0.0
    for _ in range(2):  # the projection out to r_s (a corner: two segments)
        for c in range(nc):
            j = cand[c]
            ex, ey, d = _nearest_on(qx, qy, segs[j, 0], segs[j, 1], segs[j, 2], segs[j, 3])
            if 0.0 < d < r_s:
                qx = qx - ex + ex / d * r_s
                qy = qy - ey + ey / d * r_s
                touched = True
    return qx, qy, wx, wy, touched


@njit(cache=True)
def slide(qx, qy, vx, vy, segs, r_s):
    """The velocity ``(vx, vy)`` at ``q`` with its component into every wall segment
    the centre touches removed (the slide of :func:`solid_move`, from a standing
    start); (0, 0) in a corner it still pushes into after :data:`SOLID_PASSES` sweeps."""
    ns = segs.shape[0]
    reach = r_s + SOLID_MARGIN
    cand = np.empty(ns, dtype=np.int64)
    nc = 0
    for j in range(ns):
        if (
            min(segs[j, 0], segs[j, 2]) <= qx + reach
            and max(segs[j, 0], segs[j, 2]) >= qx - reach
            and min(segs[j, 1], segs[j, 3]) <= qy + reach
            and max(segs[j, 1], segs[j, 3]) >= qy - reach
        ):
            cand[nc] = j
            nc += 1
    if nc == 0:
        return vx, vy
    return _slide(qx, qy, vx, vy, segs, cand, nc, r_s)


@njit(cache=True, inline="always")
def resolve_contact(px, py, p1x, p1y, v1x, v1y, dt, segs, r_s):
    """Where a plant's step from ``p`` to ``(p1, v1)`` ends among solid walls:
    ``(x, y, vx, vy, changed)``.

    The rule (docs/method.md §6). The move swept is the plant's own: for a plant whose
    step ends with ``p1 = p + v1·dt`` exactly (semi-implicit Euler, as the point mass
    and every compiled plant), :func:`solid_move` of ``p`` with ``v1``; for any other,
    :func:`solid_move` of ``p`` with the mean velocity ``(p1 − p)/dt``, and the
    velocity kept is ``v1`` slid at the end point (:func:`slide`). ``changed`` is
    whether the walls moved the state the plant proposed: then the caller tells the
    plant (``Plant.reset``). Without a wall in reach nothing changes.
    """
    if p1x == px + v1x * dt and p1y == py + v1y * dt:
        x, y, vx, vy, touched = _sweep(px, py, v1x, v1y, dt, segs, r_s)
        return x, y, vx, vy, touched
    x, y, _mx, _my, touched = _sweep(px, py, (p1x - px) / dt, (p1y - py) / dt, dt, segs, r_s)
    if not touched:
        return p1x, p1y, v1x, v1y, False
    vx, vy = slide(x, y, v1x, v1y, segs, r_s)
    return x, y, vx, vy, True
