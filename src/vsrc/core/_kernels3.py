"""Compiled kernel of the five laws in 3D (docs/method.md §15): one call per tick.

The 2D kernel's law with vectors in ℝ³ (SPEC §13): the robot is a sphere of radius
``R``, the critical region the capsule around the spine ``p → e`` in space, and R2/R3
use the paper's frame: ``x̂`` toward the riskiest point, ``ŷ`` the part of the stick
orthogonal to ``x̂``. A point belongs to ``Q_x`` when the line through it along ``x̂``
meets the capsule, i.e. its projection on the plane orthogonal to ``x̂`` lies within
``R`` of the projected spine (likewise ``Q_y``).

Two passes. Pass 1 gives the overall risk and the riskiest point (the order of the 2D
kernel: highest ``C``, then smallest ``d_o``, then lowest index); pass 2 (R2, R3) the
directional risks. The arithmetic of each decision follows
``tests/core/reference3d.py``, and the kernel is tested against it (also on scans of
thousands of points, and at the cases below). ``fastmath`` is never used.

Pass 1, and why it is exact
---------------------------
Every point's squared distance ``d2`` to the spine is computed in the reference's
arithmetic (with its division), in a loop without branches or reductions over 1-D
chunks of the points' memory, which LLVM vectorises. The reference's ``d_o =
fl(fl(sqrt(d2)) - R)`` is non-decreasing and ``C`` non-increasing in ``d2`` (each step
is monotone, and so is rounding), so the least ``d_o`` is that of the least ``d2``
(found by an integer reduction on the bit patterns: ``d2 >= +0``, and NaN sorts above
inf), and the order "highest ``C``, then smallest
``d_o``" is "smallest ``d_o``". The reference then takes the lowest index among the
points of that ``d_o``, and points of *different* ``d2`` can tie in ``d_o`` (deep
inside the capsule ``fl(|q - c| - R)`` is ``-R`` for a whole range of distances). With
``s = fl(sqrt(m))`` for the least ``d2`` ``m``, a point with ``d2 > (s + δ)²``, ``δ =
2^-40 (s + R)``, has a strictly greater ``d_o`` (the 2D kernel's note, "ties inside a
chunk", item 4); the kernel looks, in index order, among the points with ``d2 <=
(s + δ)²(1 + 2^-40)`` only, for the first whose ``d_o`` equals the least, in the
reference's arithmetic. A non-finite ``d2`` (a non-finite point, reported, or one
beyond 1e154 m, whose ``C`` is 0) is never selected.

The pass-2 radius, and why pruning there is exact
-------------------------------------------------
Let ``q`` be in ``Q_x`` and outside the capsule, ``b(q)`` its closest boundary point
and ``w = q - b(q)``. The line through ``q`` along ``x̂`` meets the capsule, so ``q``'s
projection on the plane orthogonal to ``x̂`` lies in the capsule's projection, and so
does ``b(q)``'s: the part of ``w`` orthogonal to ``x̂`` joins two points of that
projection, a 2D capsule of length at most ``L`` and radius ``R``, so it is at most its
diameter ``L + 2R`` long. If ``C_x(q) > 0`` then ``|w·x̂| < d``, so ``d_o² < d² + (L +
2R)²`` and ``q`` is within ``R + sqrt(d² + (L + 2R)²)`` of the spine
(likewise for ``Q_y``; points inside the capsule are within ``R``). The bound is needed:
such a point can have ``d_o`` well beyond ``d`` (SPEC §5.4; a test pins one). Pass 2
visits only the points whose ``d2`` is within that radius, grown by ``2^-40`` relative
and ``1e-9·(1 + |p| + L + R + d)`` m, far above the rounding of ``d2``; and of those,
only the points whose projections on ``ẑ`` and on ``ŷ`` (for ``Q_x``) or ``x̂`` (for
``Q_y``) lie within the projected spine's box grown by ``R`` and that margin — a
necessary condition of membership, computed with the exact membership test's own
projections — or that may be inside (``d2 <= R²`` with the slack). These cheap tests
run branch-free over chunks (vectorised); the exact membership and risks run on the
few left. Points skipped add only zeros to the maxima.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vsrc.core._kernels import C_CODE, H_CODE, R1_CODE, R2_CODE, R3_CODE, _clip01

__all__ = ["N_OUT3", "evaluate3"]

_PARALLEL = 1e-12
"""The stick's part orthogonal to x̂ shorter than this times |P| is rounding: the stick
is along x̂, and ŷ is the fallback (SPEC §13)."""

VX, VY, VZ = 0, 1, 2
SCALE_X, SCALE_Y = 3, 4
RISK, RISK_X, RISK_Y = 5, 6, 7
XAX, YAX, ZAX, QSTAR = 8, 11, 14, 17  # three slots each
HAS_QSTAR = 20
BAD_ROW = 21
N_OUT3 = 22


@njit(cache=True, inline="always", error_model="numpy")
def _spine_t(qx, qy, qz, px, py, pz, sx, sy, sz, L2):
    """Where on the spine ``p + t·s`` (t in [0, 1]) the point nearest ``q`` lies."""
    t = 0.0
    if L2 > 0.0:
        t = ((qx - px) * sx + (qy - py) * sy + (qz - pz) * sz) / L2
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
    return t


@njit(cache=True, inline="always", error_model="numpy")
def _seg_dist2(qa, qb, pa, pb, ea, eb):
    """Squared distance in a plane from (qa, qb) to the segment (pa, pb)-(ea, eb)."""
    sa = ea - pa
    sb = eb - pb
    L2 = sa * sa + sb * sb
    t = 0.0
    if L2 > 0.0:
        t = ((qa - pa) * sa + (qb - pb) * sb) / L2
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
    da = qa - (pa + t * sa)
    db = qb - (pb + t * sb)
    return da * da + db * db


@njit(cache=True, error_model="numpy")
def evaluate3(out, code, S_c, P_c, R, a_max, d_c, s_d, latency, P, p, V, Q):
    """The law ``code`` in 3D into ``out`` (length :data:`N_OUT3`); ``out[BAD_ROW]``
    is the first non-finite point's row, else -1."""
    for i in range(N_OUT3):
        out[i] = 0.0
    out[BAD_ROW] = -1.0
    Px = min(max(P[0], -1.0), 1.0)
    Py = min(max(P[1], -1.0), 1.0)
    Pz = min(max(P[2], -1.0), 1.0)
    px, py, pz = p[0], p[1], p[2]
    speed = math.sqrt(V[0] * V[0] + V[1] * V[1] + V[2] * V[2])
    b = speed * speed / (2.0 * a_max) + speed * latency
    if speed > 0.0:
        ex = px + b * (V[0] / speed)
        ey = py + b * (V[1] / speed)
        ez = pz + b * (V[2] / speed)
    else:
        ex, ey, ez = px, py, pz
    sx, sy, sz = ex - px, ey - py, ez - pz
    L2 = sx * sx + sy * sy + sz * sz
    d = d_c + s_d * speed
    n = Q.shape[0]

    # pass 1 (module notes, "pass 1"): every point's squared distance to the spine in
    # the reference's arithmetic (a loop without branches or reductions, which LLVM
    # vectorises), its least by an integer reduction, then the riskiest point among the
    # few whose d_o can tie the least.
    d2s = np.empty(n)
    div = L2 if L2 > 0.0 else 1.0  # L2 = 0: s = 0, so t = 0 (the reference's t)
    flat = Q.reshape(3 * n)  # x0, y0, z0, x1, ...: a 1-D view
    for c0 in range(0, n, _CHUNK):  # 1-D chunks: LLVM vectorises their strided loads
        m = min(c0 + _CHUNK, n) - c0
        g = flat[3 * c0 : 3 * (c0 + m)]
        h = d2s[c0 : c0 + m]
        for j in range(m):
            qx, qy, qz = g[3 * j], g[3 * j + 1], g[3 * j + 2]
            t = min(max(((qx - px) * sx + (qy - py) * sy + (qz - pz) * sz) / div, 0.0), 1.0)
            dx, dy, dz = qx - (px + t * sx), qy - (py + t * sy), qz - (pz + t * sz)
            h[j] = dx * dx + dy * dy + dz * dz
    bits = d2s.view(np.int64)
    lo_b = _INF_BITS
    hi_b = np.int64(0)
    for i in range(n):  # an integer min/max: vectorised (d2 >= +0; NaN sorts above inf)
        b_i = bits[i] & _ABS_MASK
        lo_b = min(lo_b, b_i)
        hi_b = max(hi_b, b_i)
    if hi_b >= _INF_BITS:  # a non-finite point, or one beyond 1e154 m (C = 0)
        for i in range(n):
            if not (math.isfinite(Q[i, 0]) and math.isfinite(Q[i, 1]) and math.isfinite(Q[i, 2])):
                out[BAD_ROW] = float(i)
                return
    k = -1
    best_c = 0.0
    if lo_b < _INF_BITS:
        m = _as_float(lo_b)
        s_m = math.sqrt(m)
        best_do = s_m - R
        best_c = _clip01(1.0 - best_do / d)
        if best_c > 0.0:
            # The first point of least d_o (the reference's q*): d_o is a non-decreasing
            # function of d2, and a point with d2 above the band has a greater d_o.
            z = s_m + _TIE * (s_m + R)
            band = z * z * (1.0 + _TIE)
            for i in range(n):
                if d2s[i] <= band and math.sqrt(d2s[i]) - R == best_do:
                    k = i
                    break
        else:
            best_c = 0.0

    S_h = min(1.0, math.sqrt(Px * Px + Py * Py + Pz * Pz) / P_c)
    out[RISK] = best_c
    out[XAX], out[YAX + 1], out[ZAX + 2] = 1.0, 1.0, 1.0
    if code == C_CODE:
        s_x = s_y = 1.0
        vx, vy, vz = S_c * Px, S_c * Py, S_c * Pz
    elif code == H_CODE or (code != R1_CODE and best_c == 0.0):
        s_x = s_y = S_h
        vx, vy, vz = S_c * S_h * Px, S_c * S_h * Py, S_c * S_h * Pz
    elif code == R1_CODE:
        f = S_h * (1.0 - best_c)
        s_x = s_y = f
        out[RISK_X] = out[RISK_Y] = best_c
        vx, vy, vz = S_c * f * Px, S_c * f * Py, S_c * f * Pz
    else:
        vx, vy, vz, s_x, s_y = _directional3(
            out, code, S_c, S_h, R, d, Px, Py, Pz, px, py, pz, ex, ey, ez, sx, sy, sz, L2,
            Q, k, d2s,
        )  # fmt: skip
    if k >= 0:
        out[QSTAR], out[QSTAR + 1], out[QSTAR + 2] = Q[k, 0], Q[k, 1], Q[k, 2]
        out[HAS_QSTAR] = 1.0
    out[VX], out[VY], out[VZ] = vx, vy, vz
    out[SCALE_X], out[SCALE_Y] = s_x, s_y


@njit(cache=True, error_model="numpy")
def _directional3(out, code, S_c, S_h, R, d, Px, Py, Pz, px, py, pz, ex, ey, ez, sx, sy, sz,
                  L2, Q, k, d2s):  # fmt: skip
    """R2/R3: the frame, pass 2 and the command (module notes)."""
    qx, qy, qz = Q[k, 0], Q[k, 1], Q[k, 2]
    t = _spine_t(qx, qy, qz, px, py, pz, sx, sy, sz, L2)
    ax, ay, az = qx - (px + t * sx), qy - (py + t * sy), qz - (pz + t * sz)
    if math.sqrt(ax * ax + ay * ay + az * az) == 0.0:
        ax, ay, az = qx - px, qy - py, qz - pz
    if math.sqrt(ax * ax + ay * ay + az * az) == 0.0:
        ax, ay, az = Px, Py, Pz
    if math.sqrt(ax * ax + ay * ay + az * az) == 0.0:
        ax, ay, az = 1.0, 0.0, 0.0
    n = math.sqrt(ax * ax + ay * ay + az * az)
    xx, xy, xz = ax / n, ay / n, az / n
    dot = Px * xx + Py * xy + Pz * xz
    bx, by, bz = Px - dot * xx, Py - dot * xy, Pz - dot * xz
    dot = bx * xx + by * xy + bz * xz  # again: what rounding left along x̂
    bx, by, bz = bx - dot * xx, by - dot * xy, bz - dot * xz
    m = math.sqrt(bx * bx + by * by + bz * bz)
    if m > _PARALLEL * math.sqrt(Px * Px + Py * Py + Pz * Pz):
        yx, yy, yz = bx / m, by / m, bz / m
    else:
        h = math.sqrt(xx * xx + xy * xy)
        if h > 0.0:
            yx, yy, yz = -xy / h, xx / h, 0.0
        else:
            yx, yy, yz = 0.0, 1.0, 0.0
    zx, zy, zz = xy * yz - xz * yy, xz * yx - xx * yz, xx * yy - xy * yx
    P_x = Px * xx + Py * xy + Pz * xz
    P_y = Px * yx + Py * yy + Pz * yz
    # the spine's ends in the planes orthogonal to x̂ (coordinates along ŷ, ẑ) and to
    # ŷ (along x̂, ẑ)
    p_y, p_z, e_y, e_z = (px * yx + py * yy + pz * yz, px * zx + py * zy + pz * zz,
                          ex * yx + ey * yy + ez * yz, ex * zx + ey * zy + ez * zz)  # fmt: skip
    p_x, e_x = px * xx + py * xy + pz * xz, ex * xx + ey * xy + ez * xz
    RR = R * R
    c_rx = 0.0
    c_ry = 0.0
    r3 = code == R3_CODE
    want_x = not r3 or P_x != 0.0
    want_y = not r3 or P_y != 0.0
    # Only points within lim of the spine can be inside or have C_x > 0 or C_y > 0
    # (module notes, "the pass-2 radius"); the margin is far above the rounding.
    L = math.sqrt(L2)
    E = _TIE
    M = 1e-9 * (1.0 + abs(px) + abs(py) + abs(pz) + L + R + d)
    lim = (R + math.sqrt(d * d + (L + 2.0 * R) ** 2)) * (1.0 + E) + M
    lim2 = lim * lim * (1.0 + E)
    # A point of Q_x projects within R of the projected spine, so within its box grown
    # by R (and the margin, which covers the rounding of the projections): a cheap test
    # before the exact one (likewise Q_y).
    g = R * (1.0 + E) + M
    ylo, yhi = min(p_y, e_y) - g, max(p_y, e_y) + g
    zlo, zhi = min(p_z, e_z) - g, max(p_z, e_z) + g
    xlo, xhi = min(p_x, e_x) - g, max(p_x, e_x) + g
    n = Q.shape[0]
    flat = Q.reshape(3 * n)
    near = np.empty(n, dtype=np.uint8)
    RRi = R * R * (1.0 + E) + M  # inside needs d2 <= R² (rounded): a superset
    for c0 in range(0, n, _CHUNK):  # the cheap tests, branch-free: vectorised
        m = min(c0 + _CHUNK, n) - c0
        g = flat[3 * c0 : 3 * (c0 + m)]
        f = d2s[c0 : c0 + m]
        o = near[c0 : c0 + m]
        for j in range(m):
            qx, qy, qz = g[3 * j], g[3 * j + 1], g[3 * j + 2]
            q_z = qx * zx + qy * zy + qz * zz
            q_y = qx * yx + qy * yy + qz * yz
            q_x = qx * xx + qy * xy + qz * xz
            boxed = (
                (zlo <= q_z)
                & (q_z <= zhi)
                & (((ylo <= q_y) & (q_y <= yhi)) | ((xlo <= q_x) & (q_x <= xhi)))
            )
            o[j] = (f[j] <= lim2) & (boxed | (f[j] <= RRi))
    for i in range(n):
        if not near[i]:
            continue  # in neither set, not inside, or too far to count (notes above)
        qx, qy, qz = Q[i, 0], Q[i, 1], Q[i, 2]
        q_z = qx * zx + qy * zy + qz * zz
        inside = math.sqrt(d2s[i]) - R <= 0.0
        q_y = qx * yx + qy * yy + qz * yz
        q_x = qx * xx + qy * xy + qz * xz
        in_x = want_x and (
            inside or (ylo <= q_y <= yhi and _seg_dist2(q_y, q_z, p_y, p_z, e_y, e_z) <= RR)
        )
        in_y = want_y and (
            inside or (xlo <= q_x <= xhi and _seg_dist2(q_x, q_z, p_x, p_z, e_x, e_z) <= RR)
        )
        if not (in_x or in_y):
            continue
        if inside:  # counts on both axes and both sides
            c_rx = 1.0 if in_x else c_rx
            c_ry = 1.0 if in_y else c_ry
            continue
        t = _spine_t(qx, qy, qz, px, py, pz, sx, sy, sz, L2)
        cx, cy, cz = px + t * sx, py + t * sy, pz + t * sz
        dx, dy, dz = qx - cx, qy - cy, qz - cz
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        wx = qx - (cx + R * dx / dist)
        wy = qy - (cy + R * dy / dist)
        wz = qz - (cz + R * dz / dist)
        if in_x:
            w_l = wx * xx + wy * xy + wz * xz
            if not r3 or ((P_x > 0.0) == (w_l > 0.0)):
                c = _clip01(1.0 - abs(w_l) / d)
                if c > c_rx:
                    c_rx = c
        if in_y:
            w_l = wx * yx + wy * yy + wz * yz
            if not r3 or ((P_y > 0.0) == (w_l > 0.0)):
                c = _clip01(1.0 - abs(w_l) / d)
                if c > c_ry:
                    c_ry = c
    out[RISK_X], out[RISK_Y] = c_rx, c_ry
    out[XAX], out[XAX + 1], out[XAX + 2] = xx, xy, xz
    out[YAX], out[YAX + 1], out[YAX + 2] = yx, yy, yz
    out[ZAX], out[ZAX + 1], out[ZAX + 2] = zx, zy, zz
    fx = S_c * S_h * (1.0 - c_rx) * P_x
    fy = S_c * S_h * (1.0 - c_ry) * P_y
    return (fx * xx + fy * yx, fx * xy + fy * yy, fx * xz + fy * yz,
            S_h * (1.0 - c_rx), S_h * (1.0 - c_ry))  # fmt: skip


_ = (R2_CODE, np)  # the codes this kernel reads besides those named above

_CHUNK = 256
"""Points per vectorised block of pass 1."""
_TIE = 2.0**-40
"""Relative slack of the band of possible ties in d_o and of the pass-2 radius."""
_ABS_MASK = np.int64(0x7FFFFFFFFFFFFFFF)
_INF_BITS = np.int64(0x7FF0000000000000)


@njit(cache=True, inline="always", error_model="numpy")
def _as_float(b):
    """The float whose bit pattern is the int64 ``b``."""
    return np.array([b], dtype=np.int64).view(np.float64)[0]
