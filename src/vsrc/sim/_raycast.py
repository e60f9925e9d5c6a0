"""Compiled geometry of 3D worlds (docs/worlds3d.md): rays, closest points, samples, free cells.

Every solid of a 3D world (:class:`vsrc.sim.world3d.World3D`) is one *primitive*: a
box turned about the vertical by a yaw, with half-sizes that may be 0 (a flat
rectangle: a piece of wall, a floor) or infinite (a wall of a schema-1 world, a
floor). A primitive is one row of a float64 array ``prims`` of shape (P, 9)::

    cx, cy, cz,  cos(yaw), sin(yaw),  hx, hy, hz,  flat

``(cx, cy, cz)`` is the centre [m], ``hx, hy, hz`` the half-sizes [m] along the
primitive's own axes (x turned by the yaw, y, and the vertical z), and ``flat`` the
axis along which the primitive has no thickness (0, 1 or 2), or -1 for a solid box.
A point ``q`` has local coordinates ``lx = c·(qx − cx) + s·(qy − cy)``, ``ly =
−s·(qx − cx) + c·(qy − cy)``, ``lz = qz − cz``; the primitive is the closed set
``|lx| <= hx, |ly| <= hy, |lz| <= hz`` and its *surface* is the boundary of that set
(for a flat primitive: the set itself). An infinite half-size is IEEE ``inf``; every
kernel here is written so that ``inf`` never meets ``0`` in a product.

The kernels:

* :func:`cast` — the range of each ray to the first surface it meets (``inf``: none
  within ``max_range``), and which primitive it hit. A ray that starts inside a solid
  box hits the box's surface from within; one that starts on a flat primitive, at 0.
* :func:`closest_point` and :func:`closest_to_segment` — the exact closest point of
  one primitive's surface to a point, and to a segment (the law's spine).
* :func:`sample` — points on every surface within a ball, on a lattice fixed in the
  primitive (so the points do not move as the ball does), edges included.
* :func:`signed_distance` — every point's distance to the nearest surface, negative
  inside a solid box.
* :func:`blocked_cells` and :func:`flood` — the free cells of a grid for a sphere,
  and those a sphere can reach from a start (the worlds' feasibility check).

All are ``numba.njit(cache=True)`` without ``fastmath``, so they may be called from
other compiled code (a simulator's loop) with the same arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "N_COLS",
    "blocked_cells",
    "cast",
    "closest_point",
    "closest_points",
    "closest_to_segment",
    "flood",
    "rotate",
    "sample",
    "segment_clearance",
    "signed_distance",
]

N_COLS = 9
"""Columns of a primitive row (module docstring)."""

CX, CY, CZ, COS, SIN, HX, HY, HZ, FLAT = range(N_COLS)


@njit(cache=True, inline="always")
def _to_local(prims, j, qx, qy, qz):
    dx = qx - prims[j, CX]
    dy = qy - prims[j, CY]
    c = prims[j, COS]
    s = prims[j, SIN]
    return c * dx + s * dy, -s * dx + c * dy, qz - prims[j, CZ]


@njit(cache=True, inline="always")
def _to_world(prims, j, lx, ly, lz):
    c = prims[j, COS]
    s = prims[j, SIN]
    return prims[j, CX] + c * lx - s * ly, prims[j, CY] + s * lx + c * ly, prims[j, CZ] + lz


@njit(cache=True, inline="always")
def _dir_local(prims, j, dx, dy, dz):
    c = prims[j, COS]
    s = prims[j, SIN]
    return c * dx + s * dy, -s * dx + c * dy, dz


@njit(cache=True, inline="always")
def _slab(o, d, h, t_near, t_far):
    """One axis of the slab test: the interval of t with |o + t·d| <= h, intersected
    with (t_near, t_far). Returns (t_near, t_far, miss)."""
    if d == 0.0:
        if o < -h or o > h:
            return t_near, t_far, True
        return t_near, t_far, False
    t1 = (-h - o) / d
    t2 = (h - o) / d
    if t1 > t2:
        t1, t2 = t2, t1
    if t1 > t_near:
        t_near = t1
    if t2 < t_far:
        t_far = t2
    return t_near, t_far, t_near > t_far


@njit(cache=True)
def _hit(prims, j, ox, oy, oz, dx, dy, dz):
    """Distance along the ray (unit direction) to primitive ``j``'s surface; inf if none."""
    lx, ly, lz = _to_local(prims, j, ox, oy, oz)
    ex, ey, ez = _dir_local(prims, j, dx, dy, dz)
    t_near = -np.inf
    t_far = np.inf
    t_near, t_far, miss = _slab(lx, ex, prims[j, HX], t_near, t_far)
    if miss:
        return np.inf
    t_near, t_far, miss = _slab(ly, ey, prims[j, HY], t_near, t_far)
    if miss:
        return np.inf
    t_near, t_far, miss = _slab(lz, ez, prims[j, HZ], t_near, t_far)
    if miss or t_far < 0.0:
        return np.inf
    if t_near >= 0.0:
        return t_near  # entering from outside
    if prims[j, FLAT] >= 0.0:
        return 0.0  # the ray starts on a flat primitive
    return t_far  # starts inside a solid box: its surface from within


@njit(cache=True)
def cast(origin, dirs, prims, max_range):
    """Cast rays from one origin; return (ranges, hit primitive index).

    Parameters
    ----------
    origin : ndarray, shape (3,)
        The rays' common origin [m].
    dirs : ndarray, shape (N, 3)
        Unit directions.
    prims : ndarray, shape (P, 9)
        The primitives (module docstring).
    max_range : float
        Surfaces beyond this distance [m] are not seen.

    Returns
    -------
    ranges : ndarray, shape (N,)
        Distance [m] to the first surface along each ray, ``inf`` when there is none
        within ``max_range``.
    index : ndarray of int64, shape (N,)
        The primitive hit (the first in ``prims`` order at equal range), -1 for none.
    """
    n = dirs.shape[0]
    ranges = np.full(n, np.inf)
    index = np.full(n, -1, dtype=np.int64)
    ox = origin[0]
    oy = origin[1]
    oz = origin[2]
    for i in range(n):
        dx = dirs[i, 0]
        dy = dirs[i, 1]
        dz = dirs[i, 2]
        best = max_range
        hit = -1
        for j in range(prims.shape[0]):
            t = _hit(prims, j, ox, oy, oz, dx, dy, dz)
            if t <= best and (hit < 0 or t < best):
                best = t
                hit = j
        if hit >= 0:
            ranges[i] = best
            index[i] = hit
    return ranges, index


@njit(cache=True)
def _clamp(v, h):
    if v < -h:
        return -h
    if v > h:
        return h
    return v


@njit(cache=True)
def closest_point(prims, j, qx, qy, qz):
    """The point of primitive ``j``'s surface closest to q, and the signed distance
    (negative when q is inside a solid box). Returns (x, y, z, distance)."""
    lx, ly, lz = _to_local(prims, j, qx, qy, qz)
    hx = prims[j, HX]
    hy = prims[j, HY]
    hz = prims[j, HZ]
    cx = _clamp(lx, hx)
    cy = _clamp(ly, hy)
    cz = _clamp(lz, hz)
    if cx != lx or cy != ly or cz != lz or prims[j, FLAT] >= 0.0:
        ddx = lx - cx
        ddy = ly - cy
        ddz = lz - cz
        x, y, z = _to_world(prims, j, cx, cy, cz)
        return x, y, z, math.sqrt(ddx * ddx + ddy * ddy + ddz * ddz)
    # Inside a solid box: push the nearest finite face out.
    gx = hx - abs(lx)
    gy = hy - abs(ly)
    gz = hz - abs(lz)
    if gx <= gy and gx <= gz:
        cx = hx if lx >= 0.0 else -hx
        gap = gx
    elif gy <= gz:
        cy = hy if ly >= 0.0 else -hy
        gap = gy
    else:
        cz = hz if lz >= 0.0 else -hz
        gap = gz
    x, y, z = _to_world(prims, j, cx, cy, cz)
    return x, y, z, -gap


@njit(cache=True)
def _axis_term(a, b, h, t):
    """(alpha, beta) of the axis's distance-beyond-the-slab at t, linear in t on a piece
    (0, 0 inside): the coordinate is a + t·b."""
    v = a + t * b
    if v > h:
        return a - h, b
    if v < -h:
        return a + h, b
    return 0.0, 0.0


@njit(cache=True)
def closest_to_segment(prims, j, ax, ay, az, bx, by, bz):
    """The point of primitive ``j``'s surface closest to the segment a-b, exactly.

    If the segment meets the primitive, the point where it first does (from a); if a
    is inside a solid box, the surface point closest to a. Otherwise the distance
    along the segment, ``f(t)² = Σ_axes max(0, |a_i + t·(b − a)_i| − h_i)²``, is a
    convex piecewise quadratic whose pieces end where a coordinate crosses ``±h``:
    each piece is minimised in closed form. Returns (x, y, z, distance), the distance
    negative inside a solid box.
    """
    la = _to_local(prims, j, ax, ay, az)
    lb = _to_local(prims, j, bx, by, bz)
    h = (prims[j, HX], prims[j, HY], prims[j, HZ])
    a0, a1, a2 = la
    d0 = lb[0] - a0
    d1 = lb[1] - a1
    d2 = lb[2] - a2
    inside_a = abs(a0) <= h[0] and abs(a1) <= h[1] and abs(a2) <= h[2]
    if inside_a:
        return closest_point(prims, j, ax, ay, az)
    # Does the segment enter the primitive? (a is outside: the entry is on the surface.)
    t_near = -np.inf
    t_far = np.inf
    t_near, t_far, m0 = _slab(a0, d0, h[0], t_near, t_far)
    t_near, t_far, m1 = _slab(a1, d1, h[1], t_near, t_far)
    t_near, t_far, m2 = _slab(a2, d2, h[2], t_near, t_far)
    if not (m0 or m1 or m2) and 0.0 <= t_near <= 1.0 and t_near <= t_far:
        px = _clamp(a0 + t_near * d0, h[0])
        py = _clamp(a1 + t_near * d1, h[1])
        pz = _clamp(a2 + t_near * d2, h[2])
        x, y, z = _to_world(prims, j, px, py, pz)
        return x, y, z, 0.0
    # Breakpoints of the piecewise quadratic in (0, 1).
    br = np.empty(8)
    br[0] = 0.0
    n = 1
    for a, d, hh in ((a0, d0, h[0]), (a1, d1, h[1]), (a2, d2, h[2])):
        if d != 0.0 and hh < np.inf:
            for bound in (-hh, hh):
                t = (bound - a) / d
                if 0.0 < t < 1.0:
                    br[n] = t
                    n += 1
    br[n] = 1.0
    n += 1
    br[:n].sort()
    best_t = 0.0
    best_f = np.inf
    for k in range(n - 1):
        t0 = br[k]
        t1 = br[k + 1]
        tm = 0.5 * (t0 + t1)
        num = 0.0
        den = 0.0
        for a, d, hh in ((a0, d0, h[0]), (a1, d1, h[1]), (a2, d2, h[2])):
            al, be = _axis_term(a, d, hh, tm)
            num += al * be
            den += be * be
        t = t0
        if den > 0.0:
            t = -num / den
            if t < t0:
                t = t0
            elif t > t1:
                t = t1
        f = 0.0
        for a, d, hh in ((a0, d0, h[0]), (a1, d1, h[1]), (a2, d2, h[2])):
            v = a + t * d
            e = abs(v) - hh
            if e > 0.0:
                f += e * e
        if f < best_f:
            best_f = f
            best_t = t
    px = _clamp(a0 + best_t * d0, h[0])
    py = _clamp(a1 + best_t * d1, h[1])
    pz = _clamp(a2 + best_t * d2, h[2])
    x, y, z = _to_world(prims, j, px, py, pz)
    return x, y, z, math.sqrt(best_f)


@njit(cache=True)
def signed_distance(points, prims):
    """Distance [m] of each point to the nearest surface (negative inside a solid box),
    and which primitive it is; ``inf`` and -1 with no primitive."""
    n = points.shape[0]
    out = np.full(n, np.inf)
    which = np.full(n, -1, dtype=np.int64)
    for i in range(n):
        for j in range(prims.shape[0]):
            _, _, _, d = closest_point(prims, j, points[i, 0], points[i, 1], points[i, 2])
            if d < out[i]:
                out[i] = d
                which[i] = j
    return out, which


@njit(cache=True)
def _lattice(h, spacing):
    """(first coordinate, step, number of steps) of a primitive's lattice along one axis:
    the fewest equal steps no longer than ``spacing`` from −h to h; an infinite axis is
    the multiples of ``spacing`` (n = -1)."""
    if h == np.inf:
        return 0.0, spacing, -1
    if h == 0.0:
        return 0.0, 1.0, 0
    n = max(1, int(math.ceil(2.0 * h / spacing)))
    return -h, 2.0 * h / n, n


@njit(cache=True)
def _index_range(first, step, n, lo, hi):
    """Indices m of the lattice points first + m·step within [lo, hi] (and [0, n] when
    the lattice is finite); (m0, m1) with m0 > m1 when none."""
    m0 = int(math.ceil((lo - first) / step))
    m1 = int(math.floor((hi - first) / step))
    if n >= 0:
        m0 = max(m0, 0)
        m1 = min(m1, n)
    return m0, m1


@njit(cache=True)
def _face_axes(axis):
    if axis == 0:
        return 1, 2
    if axis == 1:
        return 0, 2
    return 0, 1


@njit(cache=True)
def _sample_pass(prims, px, py, pz, reach, spacing, out, write):
    """One pass of :func:`sample`: count (write False) or fill ``out``; returns the count."""
    count = 0
    r2 = reach * reach
    for j in range(prims.shape[0]):
        pl = _to_local(prims, j, px, py, pz)
        h = (prims[j, HX], prims[j, HY], prims[j, HZ])
        flat = int(prims[j, FLAT])
        for axis in range(3):
            if flat >= 0 and axis != flat:
                continue
            ja, ka = _face_axes(axis)
            fj, sj, nj = _lattice(h[ja], spacing)
            fk, sk, nk = _lattice(h[ka], spacing)
            for side in (-1.0, 1.0):
                if flat >= 0 and side < 0.0:
                    continue  # a flat primitive has one face
                w = side * h[axis]
                delta = pl[axis] - w
                rest = r2 - delta * delta
                if rest < 0.0:
                    continue
                rho = math.sqrt(rest)
                mj0, mj1 = _index_range(fj, sj, nj, pl[ja] - rho, pl[ja] + rho)
                mk0, mk1 = _index_range(fk, sk, nk, pl[ka] - rho, pl[ka] + rho)
                for mj in range(mj0, mj1 + 1):
                    # A box's edges belong to the face of the lowest axis only (no repeats).
                    if flat < 0 and ja < axis and (mj == 0 or mj == nj):
                        continue
                    vj = fj + mj * sj
                    if nj >= 0 and mj == nj:
                        vj = h[ja]  # the far edge exactly
                    dj = vj - pl[ja]
                    for mk in range(mk0, mk1 + 1):
                        if flat < 0 and ka < axis and (mk == 0 or mk == nk):
                            continue
                        vk = fk + mk * sk
                        if nk >= 0 and mk == nk:
                            vk = h[ka]
                        dk = vk - pl[ka]
                        if dj * dj + dk * dk > rest:
                            continue
                        if write:
                            if axis == 0:
                                x, y, z = _to_world(prims, j, w, vj, vk)
                            elif axis == 1:
                                x, y, z = _to_world(prims, j, vj, w, vk)
                            else:
                                x, y, z = _to_world(prims, j, vj, vk, w)
                            out[count, 0] = x
                            out[count, 1] = y
                            out[count, 2] = z
                        count += 1
    return count


@njit(cache=True)
def sample(prims, position, reach, spacing):
    """Points on every surface within ``reach`` of ``position``, on each face's lattice.

    Each face of a primitive carries a lattice of the fewest equal steps no longer than
    ``spacing`` along each of its two axes, from edge to edge (an infinite axis: the
    multiples of ``spacing``); the lattice is fixed in the primitive, so a point stays
    put as ``position`` moves. The points of a face's lattice within ``reach`` of
    ``position`` are returned, face by face. A solid box's edges and corners are
    returned once; pieces of different primitives that touch may repeat a point.
    Returns an (N, 3) array.
    """
    px = position[0]
    py = position[1]
    pz = position[2]
    empty = np.empty((0, 3))
    n = _sample_pass(prims, px, py, pz, reach, spacing, empty, False)
    out = np.empty((n, 3))
    _sample_pass(prims, px, py, pz, reach, spacing, out, True)
    return out


# --- the feasibility grid ---------------------------------------------------------------------


@njit(cache=True, inline="always")
def _term(coef, h):
    """``coef·h`` with ``0·inf = 0`` (a half-size along an axis the world axis misses)."""
    return 0.0 if coef == 0.0 else coef * h


@njit(cache=True)
def blocked_cells(prims, lo, h, shape, grow, floor, ceiling):
    """Which cells of a grid a sphere's centre may not fill.

    Cell (i, j, k) has centre ``lo + (i + ½, j + ½, k + ½)·h``; it is *blocked* when its
    centre is closer than ``grow`` to a surface (or inside a solid box), below
    ``floor + grow`` or above ``ceiling − grow`` (nan: no floor, no ceiling). With
    ``grow = R + h·√3/2`` a free cell lies wholly in the free space of a sphere of
    radius R. Only the cells near each primitive are visited. Returns a uint8 array of
    ``shape``, 1 where blocked.
    """
    nx, ny, nz = shape[0], shape[1], shape[2]
    out = np.zeros((nx, ny, nz), dtype=np.uint8)
    for k in range(nz):
        z = lo[2] + (k + 0.5) * h
        if (floor == floor and z < floor + grow) or (ceiling == ceiling and z > ceiling - grow):
            out[:, :, k] = 1
    for j in range(prims.shape[0]):
        c = abs(prims[j, COS])
        s = abs(prims[j, SIN])
        hx = prims[j, HX]
        hy = prims[j, HY]
        hz = prims[j, HZ]
        # The primitive's bounding box (world axes), grown; an infinite extent: the grid.
        ex = _term(c, hx) + _term(s, hy)
        ey = _term(s, hx) + _term(c, hy)
        bounds = np.empty(6, dtype=np.int64)
        for axis, centre, ext, n in (
            (0, prims[j, CX], ex, nx),
            (1, prims[j, CY], ey, ny),
            (2, prims[j, CZ], hz, nz),
        ):
            if ext == np.inf:
                bounds[2 * axis] = 0
                bounds[2 * axis + 1] = n - 1
            else:
                a = int(math.floor((centre - ext - grow - lo[axis]) / h - 0.5))
                b = int(math.ceil((centre + ext + grow - lo[axis]) / h - 0.5))
                bounds[2 * axis] = max(0, a)
                bounds[2 * axis + 1] = min(n - 1, b)
        for i in range(bounds[0], bounds[1] + 1):
            x = lo[0] + (i + 0.5) * h
            for jj in range(bounds[2], bounds[3] + 1):
                y = lo[1] + (jj + 0.5) * h
                for k in range(bounds[4], bounds[5] + 1):
                    if out[i, jj, k]:
                        continue
                    z = lo[2] + (k + 0.5) * h
                    _, _, _, d = closest_point(prims, j, x, y, z)
                    if d < grow:
                        out[i, jj, k] = 1
    return out


@njit(cache=True)
def flood(blocked, seeds):
    """The cells reachable from ``seeds`` (flat indices) through free cells that share
    a face; returns a uint8 array like ``blocked``, 1 where reached."""
    nx, ny, nz = blocked.shape
    reached = np.zeros((nx, ny, nz), dtype=np.uint8)
    flat_blocked = blocked.reshape(-1)
    flat_reached = reached.reshape(-1)
    queue = np.empty(nx * ny * nz, dtype=np.int64)
    head = 0
    tail = 0
    for s in seeds:
        if not flat_blocked[s] and not flat_reached[s]:
            flat_reached[s] = 1
            queue[tail] = s
            tail += 1
    plane = ny * nz
    while head < tail:
        cell = queue[head]
        head += 1
        i = cell // plane
        rest = cell - i * plane
        jj = rest // nz
        k = rest - jj * nz
        for di, dj, dk in ((-1, 0, 0), (1, 0, 0), (0, -1, 0), (0, 1, 0), (0, 0, -1), (0, 0, 1)):
            a = i + di
            b = jj + dj
            c = k + dk
            if a < 0 or a >= nx or b < 0 or b >= ny or c < 0 or c >= nz:
                continue
            other = (a * ny + b) * nz + c
            if not flat_blocked[other] and not flat_reached[other]:
                flat_reached[other] = 1
                queue[tail] = other
                tail += 1
    return reached


@njit(cache=True)
def segment_clearance(prims, a, b):
    """Least distance [m] from the segment a-b to any primitive's surface (0 if it
    meets one, negative if a is inside a solid box); inf with no primitive."""
    best = np.inf
    for j in range(prims.shape[0]):
        _, _, _, d = closest_to_segment(prims, j, a[0], a[1], a[2], b[0], b[1], b[2])
        if d < best:
            best = d
    return best


@njit(cache=True)
def closest_points(prims, a, b):
    """Each primitive's surface point closest to the segment a-b (a point when a = b):
    (P, 3) points and (P,) distances (negative inside a solid box)."""
    n = prims.shape[0]
    out = np.empty((n, 3))
    dist = np.empty(n)
    for j in range(n):
        x, y, z, d = closest_to_segment(prims, j, a[0], a[1], a[2], b[0], b[1], b[2])
        out[j, 0] = x
        out[j, 1] = y
        out[j, 2] = z
        dist[j] = d
    return out, dist


@njit(cache=True)
def rotate(rays, rot):
    """Each row of ``rays`` (N, 3) turned by the 3 × 3 matrix ``rot``: ``rays @ rot.T``,
    in one compiled pass (numpy's matmul with an inner size of 3 is slow)."""
    n = rays.shape[0]
    out = np.empty((n, 3))
    for i in range(n):
        x = rays[i, 0]
        y = rays[i, 1]
        z = rays[i, 2]
        for k in range(3):
            out[i, k] = rot[k, 0] * x + rot[k, 1] * y + rot[k, 2] * z
    return out
