"""A plain reference of the laws in 3D (docs/method.md §15, SPEC §13): a full scan.

Written to be read beside the docs, with no pruning and no compiled code; the
compiled 3D kernel (:mod:`vsrc.core._kernels3`) is tested against it. Vectors are
3-vectors, points (N, 3); the robot is a sphere and the critical region a capsule in
space; R2 and R3 use the paper's two-axis frame (``ŷ`` the part of the stick
orthogonal to ``x̂``).
"""

from __future__ import annotations

import math

import numpy as np

from vsrc import Params


def _norm(v):
    """|v|, summed in the kernel's order."""
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def reference_command3(method, stick, position, velocity, obstacles, params=None):
    """Return (V_d, diagnostics) for one 3D situation, by full scan."""
    params = params or Params()
    S_c, P_c = params.S_c, params.P_c
    R = params.robot_radius + params.margin
    P = np.clip(np.asarray(stick, dtype=float), -1.0, 1.0)
    p = np.asarray(position, dtype=float)
    V = np.asarray(velocity, dtype=float)
    Q = np.asarray(obstacles, dtype=float).reshape(-1, 3)

    speed = _norm(V)
    b = speed * speed / (2.0 * params.a_max) + speed * params.latency
    e = p + b * (V / speed) if speed > 0 else p.copy()
    s = e - p
    L2 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2]
    rel = Q - p
    dots = rel[:, 0] * s[0] + rel[:, 1] * s[1] + rel[:, 2] * s[2]
    t = np.clip(dots / L2, 0.0, 1.0) if L2 > 0 else np.zeros(len(Q))
    c = p + t[:, None] * s
    diff = Q - c
    dist = np.sqrt(diff[:, 0] * diff[:, 0] + diff[:, 1] * diff[:, 1] + diff[:, 2] * diff[:, 2])
    d_o = dist - R
    d = params.d_c + params.s_d * speed
    C = np.clip(1.0 - d_o / d, 0.0, 1.0)
    C_r = float(C.max()) if len(Q) else 0.0

    S_h = min(1.0, _norm(P) / P_c)
    diag = {"risk": C_r}
    if method == "C":
        return S_c * P, diag
    if method == "H":
        return S_c * S_h * P, diag
    if method == "R1":
        return S_c * S_h * (1.0 - C_r) * P, diag
    if C_r == 0.0:
        return S_c * S_h * P, diag

    order = np.lexsort((np.arange(len(Q)), d_o, -C))
    k = int(order[0])
    x = Q[k] - c[k]
    if _norm(x) == 0.0:
        x = Q[k] - p
    if _norm(x) == 0.0:
        x = P.copy()
    if _norm(x) == 0.0:
        x = np.array([1.0, 0.0, 0.0])
    x_hat = x / _norm(x)
    dot = P[0] * x_hat[0] + P[1] * x_hat[1] + P[2] * x_hat[2]
    y = P - dot * x_hat
    dot = y[0] * x_hat[0] + y[1] * x_hat[1] + y[2] * x_hat[2]
    y = y - dot * x_hat  # twice: what rounding left along x̂
    if _norm(y) > 1e-12 * _norm(P):  # else rounding: P is along x̂
        y_hat = y / _norm(y)
    else:  # P along x̂: the 2D frame's ŷ when x̂ is horizontal, else a fixed one
        h = math.hypot(x_hat[0], x_hat[1])
        y_hat = np.array([-x_hat[1], x_hat[0], 0.0]) / h if h > 0 else np.array([0.0, 1.0, 0.0])
    z_hat = np.array([x_hat[1] * y_hat[2] - x_hat[2] * y_hat[1],
                      x_hat[2] * y_hat[0] - x_hat[0] * y_hat[2],
                      x_hat[0] * y_hat[1] - x_hat[1] * y_hat[0]])  # fmt: skip

    inside = d_o <= 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        bq = c + R * diff / dist[:, None]
        w = Q - bq

    def dot(v, a):  # v·a for rows of v, summed in the kernel's order (no FMA, no BLAS)
        v = np.atleast_2d(v)
        return v[:, 0] * a[0] + v[:, 1] * a[1] + v[:, 2] * a[2]

    def seg_dist2(qa, qb, pa, pb, ea, eb):
        """Squared distance in a plane from (qa, qb) to the segment (pa, pb)-(ea, eb)."""
        sa, sb = ea - pa, eb - pb
        L2 = sa * sa + sb * sb
        t = np.clip(((qa - pa) * sa + (qb - pb) * sb) / L2, 0.0, 1.0) if L2 > 0 else 0.0
        da, db = qa - (pa + t * sa), qb - (pb + t * sb)
        return da * da + db * db

    def directional(axis, u, v):
        """C along ``axis`` and membership of the set whose lines run along it: the line
        {q + t·axis} meets the capsule iff q's projection on the plane orthogonal to
        ``axis`` (coordinates along u, v) lies within R of the spine's projection."""
        w_a = dot(w, axis)
        C_a = np.where(inside, 1.0, np.clip(1.0 - np.abs(w_a) / d, 0.0, 1.0))
        d2 = seg_dist2(dot(Q, u), dot(Q, v), dot(p, u)[0], dot(p, v)[0], dot(e, u)[0],
                       dot(e, v)[0])  # fmt: skip
        return C_a, inside | (d2 <= R * R), w_a

    P_x, P_y = float(dot(P, x_hat)[0]), float(dot(P, y_hat)[0])

    def side_max(values, members, w_l, push):
        if method == "R2":
            sel = members
        elif push > 0:
            sel = members & (inside | (w_l > 0))
        elif push < 0:
            sel = members & (inside | ~(w_l > 0))
        else:
            return 0.0
        return float(values[sel].max()) if sel.any() else 0.0

    with np.errstate(invalid="ignore"):  # w is NaN for a point on the spine: inside, unused
        C_x, in_x, w_x = directional(x_hat, y_hat, z_hat)
        C_y, in_y, w_y = directional(y_hat, x_hat, z_hat)
    C_rx = side_max(C_x, in_x, w_x, P_x)
    C_ry = side_max(C_y, in_y, w_y, P_y)
    diag.update(risk_x=C_rx, risk_y=C_ry, x_axis=x_hat, y_axis=y_hat, z_axis=z_hat,
                riskiest_point=Q[k])  # fmt: skip
    V_d = S_c * S_h * ((1.0 - C_rx) * P_x * x_hat + (1.0 - C_ry) * P_y * y_hat)
    return V_d, diag
