"""The points of a static map that can move a baseline filter, found in a tree.

A baseline filter (:mod:`vsrc.baselines`) reads every obstacle point it is
given, and a wall map is dense (hallway-1: 11,398 points at the simulator's 1 cm
spacing) while PX4-CP and AP-AVOID look 8 m around. A :class:`MapTree` (built once
per map) finds the few points that decide the command, and the filter then runs on
those, followed by the held scan; it returns what it would return on the whole map.

*The tree.* The points are sorted by the Morton code of a fine grid cell; a node is
a run of points sharing a code prefix (the leaves: one cell; each level up, 2×2
cells), with the bounding box of its points. Nodes are searched depth first,
nearest child first, and skipped by the two rules below; a leaf's points are read.

*Nearest per bearing* (:func:`nearest_per_bin`). PX4-CP, AP-AVOID, SERVO and the
CBF depend on the map only through, for each of their angular bins (PX4's 10° map,
ArduPilot's 45° sectors, the CBF's 22.5° sectors, Servo's one bin), the nearest
distance among the points they accept (``min_d < r < max_d``, ``r = sqrt(dx² +
dy²)``: their own test) and whether there is one. So the nearest accepted point of
each bin — the same bin function, :func:`bin_of`, and the same distance — is all
they need: they return on those points what they return on the map. A node is
skipped when its box lies outside ``(min_d, max_d)``, or when in every bin of the
box's bearings a point already read is no farther than the box: none of its points
can lower a bin's minimum (a tie leaves it, also in PX4's whole centimetres) or
fill an empty bin. A box that does not hold the robot is seen within an arc of at
most 180° from its clockwise-most to its counter-clockwise-most corner; its points'
bins lie on that arc. In a leaf only the points nearer than the farthest minimum
among its open bins are binned, and a leaf within one bin gives only its nearest
point. The last call's answers are read first (the robot has moved little since):
they bound the search from the start, and any start gives the same minima. A filter
whose command this tick cannot depend on some bins (PX4-CP) searches only the others.

*A region* (:func:`in_region`). NAV2-CM counts the points inside polygons around the
robot and inside its footprint swept along the command; it needs every point of
that region (a disc, and a capsule around the sweep), and nodes whose box is
outside both are skipped.

``tests/baselines/test_gather.py`` checks both against reading every point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from vsrc.baselines._common import first_quadrant

__all__ = ["MapTree", "TreeArgs", "bin_of", "in_region", "nearest_per_bin"]

_LEAF_POINTS = 32.0  # points a leaf cell aims for
_MIN_CELL = 0.02  # smallest leaf cell [m]
_BITS = 21  # Morton bits per axis
_STACK = 4 * 3 * 24 + 8  # deep enough: 3 siblings waiting per level, 22 levels at most


def _spread(v: np.ndarray) -> np.ndarray:
    """Bits of ``v`` (< 2**32) moved to the even positions of a 64-bit word."""
    v = v.astype(np.uint64) & np.uint64(0xFFFFFFFF)
    for shift, mask in (
        (16, 0x0000FFFF0000FFFF),
        (8, 0x00FF00FF00FF00FF),
        (4, 0x0F0F0F0F0F0F0F0F),
        (2, 0x3333333333333333),
        (1, 0x5555555555555555),
    ):
        v = (v | (v << np.uint64(shift))) & np.uint64(mask)
    return v


class TreeArgs(NamedTuple):
    """A :class:`MapTree`'s arrays as the compiled kernels read them (:attr:`MapTree.args`):
    the sorted points [m], each node's first and last point, its box [m], its two
    children, and the number of roots."""

    points: np.ndarray
    start: np.ndarray
    end: np.ndarray
    box: np.ndarray
    child0: np.ndarray
    child1: np.ndarray
    n_roots: int


@dataclass(frozen=True, eq=False)
class MapTree:
    """A static map's points in a Morton-ordered tree of boxes (see the module).

    Attributes
    ----------
    points : ndarray, shape (N, 2)
        The points, sorted by leaf cell [m].
    start, end : ndarray of int64, shape (K,)
        Node ``k`` holds ``points[start[k]:end[k]]``.
    box : ndarray, shape (K, 4)
        Its points' bounding box ``(x0, x1, y0, y1)`` [m].
    child0, child1 : ndarray of int64, shape (K,)
        Its children are nodes ``child0[k]:child1[k]`` (none for a leaf: equal).
    n_roots : int
        Nodes ``0:n_roots`` are the top level.
    """

    points: np.ndarray
    start: np.ndarray
    end: np.ndarray
    box: np.ndarray
    child0: np.ndarray
    child1: np.ndarray
    n_roots: int

    @classmethod
    def build(cls, points: np.ndarray) -> MapTree:
        """The tree of finite points of shape (N, 2) [m]."""
        points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
        n = points.shape[0]
        if n == 0:
            empty = np.zeros(0, dtype=np.int64)
            return cls(np.zeros((0, 2)), empty, empty, np.zeros((0, 4)), empty, empty, 0)
        lo = points.min(axis=0)
        span = float((points.max(axis=0) - lo).max())
        # the leaf cell: halved until its occupied cells hold ~_LEAF_POINTS points each
        # (a wall map fills a line of cells, not an area)
        floor = max(_MIN_CELL, span / (2**_BITS - 1))
        cell = max(floor, span * math.sqrt(_LEAF_POINTS / n))
        while True:
            ij = np.clip(np.floor((points - lo) / cell), 0, 2**_BITS - 1).astype(np.uint64)
            occupied = np.unique(ij[:, 0] * np.uint64(2**_BITS) + ij[:, 1]).shape[0]
            if n / occupied <= _LEAF_POINTS or cell / 2 < floor:
                break
            cell /= 2
        code = _spread(ij[:, 0]) | (_spread(ij[:, 1]) << np.uint64(1))
        order = np.argsort(code, kind="stable")
        pts = np.ascontiguousarray(points[order])
        code = code[order]
        # level 0: one node per occupied cell
        first = np.flatnonzero(np.r_[True, code[1:] != code[:-1]])
        levels = []  # (key, start, end, box, child0, child1), bottom up
        key = code[first]
        start = first.astype(np.int64)
        end = np.r_[first[1:], n].astype(np.int64)
        box = np.column_stack([
            np.minimum.reduceat(pts[:, 0], first), np.maximum.reduceat(pts[:, 0], first),
            np.minimum.reduceat(pts[:, 1], first), np.maximum.reduceat(pts[:, 1], first),
        ])  # fmt: skip
        none = np.zeros(key.shape[0], dtype=np.int64)
        levels.append([key, start, end, box, none, none.copy()])
        while key.shape[0] > 4:
            up = key >> np.uint64(2)
            f = np.flatnonzero(np.r_[True, up[1:] != up[:-1]])
            box = np.column_stack([
                np.minimum.reduceat(box[:, 0], f), np.maximum.reduceat(box[:, 1], f),
                np.minimum.reduceat(box[:, 2], f), np.maximum.reduceat(box[:, 3], f),
            ])  # fmt: skip
            c1 = np.r_[f[1:], key.shape[0]].astype(np.int64)
            start = start[f]
            end = end[c1 - 1]
            key = up[f]
            levels.append([key, start, end, box, f.astype(np.int64), c1])
        # flatten top down; child indices into the flat arrays
        levels.reverse()
        offsets = np.cumsum([0] + [lv[0].shape[0] for lv in levels])
        for depth, lv in enumerate(levels[:-1]):
            lv[4] = lv[4] + offsets[depth + 1]
            lv[5] = lv[5] + offsets[depth + 1]
        leaf = levels[-1]
        leaf[4] = leaf[5] = np.full(leaf[0].shape[0], offsets[-1], dtype=np.int64)
        cat = [np.concatenate([lv[i] for lv in levels]) for i in range(1, 6)]
        return cls(
            points=pts,
            start=cat[0],
            end=cat[1],
            box=np.ascontiguousarray(cat[2]),
            child0=cat[3],
            child1=cat[4],
            n_roots=int(levels[0][0].shape[0]),
        )

    def __len__(self) -> int:
        return self.points.shape[0]

    @property
    def args(self) -> TreeArgs:
        """The tree as :func:`nearest_per_bin` and :func:`in_region` take it (unpacked)."""
        return TreeArgs(self.points, self.start, self.end, self.box, self.child0, self.child1,
                        int(self.n_roots))  # fmt: skip


@njit(cache=True, inline="always")
def bin_of(dx, dy, bcos, bsin, per_q, nb):
    """The filter's bin of the direction (dx, dy): ``(q·per_q + c) % nb``, with the
    quadrant ``q`` and count ``c`` of :func:`~vsrc.baselines._common.quadrant_bin`
    (the same sign tests and cross products; ``c`` found by bisection, as the
    boundaries are sorted by angle)."""
    q, x, y = first_quadrant(dx, dy)
    if q < 0:
        return 0
    lo = 0
    hi = bcos.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if bcos[mid] * y - bsin[mid] * x >= 0.0:
            lo = mid + 1
        else:
            hi = mid
    b = q * per_q + lo  # in [0, nb]: nb only where the last bin wraps (ArduPilot's)
    return b - nb if b >= nb else b


@njit(cache=True, inline="always")
def _near2(box, k, px, py):
    """Squared distance [m²] from (px, py) to node ``k``'s box (0 inside)."""
    ex = max(box[k, 0] - px, 0.0, px - box[k, 1])
    ey = max(box[k, 2] - py, 0.0, py - box[k, 3])
    return ex * ex + ey * ey


@njit(cache=True, inline="always")
def _far(box, k, px, py):
    """Distance [m] from (px, py) to node ``k``'s box's farthest corner."""
    fx = max(abs(box[k, 0] - px), abs(box[k, 1] - px))
    fy = max(abs(box[k, 2] - py), abs(box[k, 3] - py))
    return math.sqrt(fx * fx + fy * fy)


@njit(cache=True, inline="always")
def _box_bins(tbox, k, px, py, bcos, bsin, per_q, nb):
    """The bins of box ``k``, which does not hold the robot: ``(b0, span)``, the bins
    ``b0 … b0 + span`` (mod nb) from its clockwise-most corner counter-clockwise to its
    counter-clockwise-most (its bearings: an arc of at most 180°)."""
    x0 = tbox[k, 0]
    x1 = tbox[k, 1]
    y0 = tbox[k, 2]
    y1 = tbox[k, 3]
    if px < x0:
        if py < y0:
            ax, ay, bx, by = x1, y0, x0, y1
        elif py > y1:
            ax, ay, bx, by = x0, y0, x1, y1
        else:
            ax, ay, bx, by = x0, y0, x0, y1
    elif px > x1:
        if py < y0:
            ax, ay, bx, by = x1, y1, x0, y0
        elif py > y1:
            ax, ay, bx, by = x0, y1, x1, y0
        else:
            ax, ay, bx, by = x1, y1, x1, y0
    elif py < y0:
        ax, ay, bx, by = x1, y0, x0, y0
    else:
        ax, ay, bx, by = x0, y1, x1, y1
    b0 = bin_of(ax - px, ay - py, bcos, bsin, per_q, nb)
    span = bin_of(bx - px, by - py, bcos, bsin, per_q, nb) - b0
    return b0, span + nb if span < 0 else span


@njit(cache=True, inline="always")
def _offer(tpts, m, px, py, min_d, max_d, bcos, bsin, per_q, nb, bmin, best2, barg):
    """Read point ``m``: the new nearest of its bin if accepted and nearer."""
    dx = tpts[m, 0] - px
    dy = tpts[m, 1] - py
    d2 = dx * dx + dy * dy
    r = math.sqrt(d2)
    if r > min_d and r < max_d:
        b = bin_of(dx, dy, bcos, bsin, per_q, nb)
        if d2 < best2[b]:
            bmin[b] = r
            best2[b] = d2
            barg[b] = m


@njit(cache=True, inline="always")
def _square_bound(d):
    """A bound on squared distances [m²] below which a point may be nearer than ``d``
    (a hair above ``d²``; positive when ``d`` is, however small)."""
    if not (d > 0.0):
        return 0.0
    return max((d * (1.0 + 1e-9)) ** 2, 5e-324)


@njit(cache=True)
def nearest_per_bin(
    buf, bmin, barg, active, bcos, bsin, per_q, tpts, tstart, tend, tbox, tc0, tc1, n_roots,
    px, py, min_d, max_d,
):  # fmt: skip
    """Write into ``buf`` the nearest accepted map point of each of the filter's bins
    (see the module); return how many (at most ``nb = bmin.shape[0]``), in bin order.

    ``bcos, bsin`` are the filter's bin boundaries in the first quadrant and ``per_q``
    its bins a quadrant (:func:`bin_of`); ``tpts … n_roots`` the tree
    (:attr:`MapTree.args`); ``bmin`` (nb,) is scratch. Only the bins with ``active``
    (nb,) true are searched (a filter whose command this tick cannot depend on the
    others; a point of another bin may still be given). ``barg`` (nb,) receives the
    answer's indices into ``tpts`` and, on entry, holds the last call's (-1: none):
    those points are read first, which prunes most of the search when the robot has
    moved little; any values give the same minima (they are map points, read like
    the others).
    """
    nb = bmin.shape[0]
    seeds = barg.copy()  # the last call's answers: read first, to prune the search
    best2 = np.empty(nb)  # per bin, the squared distance of its nearest point
    for b in range(nb):
        bmin[b] = math.inf
        best2[b] = math.inf
        barg[b] = -1
    for b in range(nb):
        m = seeds[b]
        if m >= 0:
            _offer(tpts, m, px, py, min_d, max_d, bcos, bsin, per_q, nb, bmin, best2, barg)
    max2 = _square_bound(max_d)
    stack = np.empty(_STACK, dtype=np.int64)
    dist = np.empty(_STACK)  # each stacked node's squared distance
    top = 0
    for root in range(n_roots - 1, -1, -1):
        stack[top] = root
        dist[top] = _near2(tbox, root, px, py)
        top += 1
    while top > 0:
        top -= 1
        k = stack[top]
        near2 = dist[top]
        if not (near2 < max2) or (min_d > 0.0 and not (_far(tbox, k, px, py) > min_d)):
            continue
        c0 = tc0[k]
        c1 = tc1[k]
        # cap2: the largest squared minimum among the box's bins that a point of it
        # could lower ("open": minimum farther than the box); none open: skip the box
        b0 = 0
        span = nb - 1
        if near2 > 0.0:
            b0, span = _box_bins(tbox, k, px, py, bcos, bsin, per_q, nb)
        cap2 = -1.0
        for o in range(span + 1):
            b = b0 + o
            if b >= nb:
                b -= nb
            if active[b] and best2[b] > near2:  # (bmin[b] > near, or a hair wider)
                cap2 = max(cap2, best2[b])
        if cap2 < 0.0:
            continue  # no point of the box can lower a bin's minimum
        if c0 == c1:  # a leaf: read its points
            if span == 0 and near2 > 0.0 and min_d <= 0.0:
                # all in bin b0 and at r > 0: only the nearest can count
                arg = tstart[k]
                d2min = math.inf
                for m in range(tstart[k], tend[k]):
                    dx = tpts[m, 0] - px
                    dy = tpts[m, 1] - py
                    d2 = dx * dx + dy * dy
                    if d2 < d2min:
                        d2min = d2
                        arg = m
                _offer(tpts, arg, px, py, min_d, max_d, bcos, bsin, per_q, nb, bmin, best2, barg)
                continue
            cap2 = min(cap2, max2)
            for m in range(tstart[k], tend[k]):
                dx = tpts[m, 0] - px
                dy = tpts[m, 1] - py
                d2 = dx * dx + dy * dy
                if d2 < cap2:  # else it lowers no open bin, and a closed one it cannot
                    b = bin_of(dx, dy, bcos, bsin, per_q, nb)
                    if d2 < best2[b] and active[b]:  # (then r <= bmin[b]: sqrt is monotone)
                        r = math.sqrt(d2)
                        if r > min_d and r < max_d:
                            bmin[b] = r
                            best2[b] = d2
                            barg[b] = m
            continue
        # children, the nearest on top of the stack (popped first)
        base = top
        for c in range(c0, c1):
            d = _near2(tbox, c, px, py)
            j = top
            while j > base and dist[j - 1] < d:
                stack[j] = stack[j - 1]
                dist[j] = dist[j - 1]
                j -= 1
            stack[j] = c
            dist[j] = d
            top += 1
    n = 0
    for b in range(nb):
        m = barg[b]
        if m >= 0:
            buf[n, 0] = tpts[m, 0]
            buf[n, 1] = tpts[m, 1]
            n += 1
    return n


@njit(cache=True, inline="always")
def _segment_meets_box(px, py, sx, sy, x0, x1, y0, y1):
    """Whether the segment (px, py) + t·(sx, sy), t in [0, 1], meets the box (slabs)."""
    t0 = 0.0
    t1 = 1.0
    if sx == 0.0:
        if px < x0 or px > x1:
            return False
    else:
        ta = (x0 - px) / sx
        tb = (x1 - px) / sx
        t0 = max(t0, min(ta, tb))
        t1 = min(t1, max(ta, tb))
    if sy == 0.0:
        if py < y0 or py > y1:
            return False
    else:
        ta = (y0 - py) / sy
        tb = (y1 - py) / sy
        t0 = max(t0, min(ta, tb))
        t1 = min(t1, max(ta, tb))
    return t0 <= t1


@njit(cache=True)
def in_region(buf, tpts, tstart, tend, tbox, tc0, tc1, n_roots, px, py, radius, ex, ey, width):
    """Write into ``buf`` every map point within ``radius`` [m] of (px, py) or within
    ``width`` [m] of the segment from (px, py) to (ex, ey) — and possibly a few more:
    the points of every leaf whose box, grown by ``width``, meets the segment or
    whose box comes within ``radius``; return how many (tree order)."""
    n = 0
    r2 = radius * radius
    sx = ex - px
    sy = ey - py
    stack = np.empty(_STACK, dtype=np.int64)
    top = 0
    for r in range(n_roots - 1, -1, -1):
        stack[top] = r
        top += 1
    while top > 0:
        top -= 1
        k = stack[top]
        if not (
            _near2(tbox, k, px, py) <= r2
            or _segment_meets_box(
                px, py, sx, sy, tbox[k, 0] - width, tbox[k, 1] + width,
                tbox[k, 2] - width, tbox[k, 3] + width,
            )
        ):  # fmt: skip
            continue
        c0 = tc0[k]
        c1 = tc1[k]
        if c0 == c1:
            for m in range(tstart[k], tend[k]):
                buf[n, 0] = tpts[m, 0]
                buf[n, 1] = tpts[m, 1]
                n += 1
            continue
        for c in range(c1 - 1, c0 - 1, -1):
            stack[top] = c
            top += 1
    return n
