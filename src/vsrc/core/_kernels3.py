"""Compiled kernel of the five laws in 3D (docs/method.md §15): one call per tick.

The 2D kernel's law with vectors in ℝ³ (SPEC §13): the robot is a sphere of radius
``R``, the critical region the capsule around the spine ``p → e`` in space, and R2/R3
use the paper's frame: ``x̂`` toward the riskiest point, ``ŷ`` the part of the stick
orthogonal to ``x̂``. A point belongs to ``Q_x`` when the line through it along ``x̂``
meets the capsule, i.e. its projection on the plane orthogonal to ``x̂`` lies within
``R`` of the projected spine (likewise ``Q_y``).

A full scan in two passes, with no prefilter: pass 1 gives every point's risk, the
overall risk and the riskiest point (the order of the 2D kernel: highest ``C``, then
smallest ``d_o``, then lowest index); pass 2 (R2, R3) the directional risks. The
arithmetic of each decision follows ``tests/core/reference3d.py``, and the kernel is
tested against it. ``fastmath`` is never used.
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

    # pass 1: every point's d_o (a loop without branches, which LLVM vectorises), then
    # the riskiest point. C is a monotone function of d_o, so the order "highest C,
    # then smallest d_o, then lowest index" is "smallest d_o, then lowest index"; the
    # point is the riskiest if its C is above 0.
    dos = np.empty(n)  # every point's d_o, also for pass 2's "inside"
    div = L2 if L2 > 0.0 else 1.0  # L2 = 0: s = 0, so t = 0 (the reference's t)
    total = 0.0
    for i in range(n):
        qx, qy, qz = Q[i, 0], Q[i, 1], Q[i, 2]
        total += qx + qy + qz
        t = min(max(((qx - px) * sx + (qy - py) * sy + (qz - pz) * sz) / div, 0.0), 1.0)
        dx, dy, dz = qx - (px + t * sx), qy - (py + t * sy), qz - (pz + t * sz)
        dos[i] = math.sqrt(dx * dx + dy * dy + dz * dz) - R
    if not math.isfinite(total):
        for i in range(n):
            if not (math.isfinite(Q[i, 0]) and math.isfinite(Q[i, 1]) and math.isfinite(Q[i, 2])):
                out[BAD_ROW] = float(i)
                return
    k = -1
    best = math.inf
    for i in range(n):
        if dos[i] < best:
            best = dos[i]
            k = i
    best_c = 0.0
    if k >= 0:
        best_c = _clip01(1.0 - dos[k] / d)
        if best_c == 0.0:
            k = -1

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
            Q, k, dos,
        )  # fmt: skip
    if k >= 0:
        out[QSTAR], out[QSTAR + 1], out[QSTAR + 2] = Q[k, 0], Q[k, 1], Q[k, 2]
        out[HAS_QSTAR] = 1.0
    out[VX], out[VY], out[VZ] = vx, vy, vz
    out[SCALE_X], out[SCALE_Y] = s_x, s_y


@njit(cache=True, error_model="numpy")
def _directional3(out, code, S_c, S_h, R, d, Px, Py, Pz, px, py, pz, ex, ey, ez, sx, sy, sz,
                  L2, Q, k, dos):  # fmt: skip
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
    for i in range(Q.shape[0]):
        qx, qy, qz = Q[i, 0], Q[i, 1], Q[i, 2]
        q_y = qx * yx + qy * yy + qz * yz
        q_z = qx * zx + qy * zy + qz * zz
        q_x = qx * xx + qy * xy + qz * xz
        inside = dos[i] <= 0.0
        in_x = want_x and (inside or _seg_dist2(q_y, q_z, p_y, p_z, e_y, e_z) <= RR)
        in_y = want_y and (inside or _seg_dist2(q_x, q_z, p_x, p_z, e_x, e_z) <= RR)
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
