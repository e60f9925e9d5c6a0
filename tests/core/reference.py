"""A plain reference implementation of docs/method.md §3–5: a full scan of every point.

Written to be read beside docs/method.md, line by line, with no pruning and no compiled
code. Every fast path in vsrc is tested against it (docs/method.md §5.4). The arithmetic of
each decision (``C(q) > 0``, the argmax, set membership, sides) is written in the
same order as the kernel so that near-ties resolve the same way in both.
"""

from __future__ import annotations

import math

import numpy as np

from vsrc import Params


def reference_command(method, stick, position, velocity, obstacles, params=None):
    """Return (V_d, diagnostics dict) for one situation, by full scan (docs/method.md §3–5)."""
    params = params or Params()
    S_c, P_c = params.S_c, params.P_c
    R = params.robot_radius + params.margin  # the region's radius, enlarged for sensor error
    P = np.clip(np.asarray(stick, dtype=float), -1.0, 1.0)  # docs/method.md §2: clipped
    p = np.asarray(position, dtype=float)
    V = np.asarray(velocity, dtype=float)
    Q = np.asarray(obstacles, dtype=float).reshape(-1, 2)

    # §3 the critical region: spine p -> e, radius R, field width d.
    speed = math.sqrt(V[0] * V[0] + V[1] * V[1])
    b = speed * speed / (2.0 * params.a_max) + speed * params.latency  # + flown in the delay
    e = p + b * (V / speed) if speed > 0 else p.copy()
    s = e - p
    L2 = s[0] * s[0] + s[1] * s[1]
    if L2 > 0:
        t = np.clip(((Q[:, 0] - p[0]) * s[0] + (Q[:, 1] - p[1]) * s[1]) / L2, 0.0, 1.0)
    else:
        t = np.zeros(len(Q))
    c = p + t[:, None] * s  # c(q): closest spine point
    diff = Q - c
    dist = np.sqrt(diff[:, 0] * diff[:, 0] + diff[:, 1] * diff[:, 1])
    d_o = dist - R  # signed distance to the capsule
    d = params.d_c + params.s_d * speed

    # §4 point risk.
    C = np.clip(1.0 - d_o / d, 0.0, 1.0)
    C_r = float(C.max()) if len(Q) else 0.0

    # §5 the laws.
    S_h = min(1.0, math.sqrt(P[0] * P[0] + P[1] * P[1]) / P_c)
    diag = {"risk": C_r, "x_axis": np.array([1.0, 0.0]), "y_axis": np.array([0.0, 1.0])}
    if method == "C":
        return S_c * P, diag
    if method == "H":
        return S_c * S_h * P, diag
    if method == "R1":
        return S_c * S_h * (1.0 - C_r) * P, diag
    if method not in ("R2", "R3"):
        raise ValueError(method)
    if C_r == 0.0:
        return S_c * S_h * P, diag

    # §5.1 riskiest point: highest C, then smallest d_o, then lowest index.
    order = np.lexsort((np.arange(len(Q)), d_o, -C))
    k = int(order[0])
    q_star = Q[k]
    x = q_star - c[k]
    if math.sqrt(x[0] * x[0] + x[1] * x[1]) == 0.0:
        x = q_star - p
    if math.sqrt(x[0] * x[0] + x[1] * x[1]) == 0.0:
        x = P.copy()
    if math.sqrt(x[0] * x[0] + x[1] * x[1]) == 0.0:
        x = np.array([1.0, 0.0])
    x_hat = x / math.sqrt(x[0] * x[0] + x[1] * x[1])
    y_hat = np.array([-x_hat[1], x_hat[0]])

    # §5.2 directional risks.
    inside = d_o <= 0.0
    with np.errstate(invalid="ignore", divide="ignore"):  # inside points: not used
        bq = c + R * diff / dist[:, None]  # closest boundary point (outside points)
        w = Q - bq
        w_x = w[:, 0] * x_hat[0] + w[:, 1] * x_hat[1]
        w_y = w[:, 0] * y_hat[0] + w[:, 1] * y_hat[1]
    C_x = np.where(inside, 1.0, np.clip(1.0 - np.abs(w_x) / d, 0.0, 1.0))
    C_y = np.where(inside, 1.0, np.clip(1.0 - np.abs(w_y) / d, 0.0, 1.0))
    on_y = Q[:, 0] * y_hat[0] + Q[:, 1] * y_hat[1]
    ends_y = (p[0] * y_hat[0] + p[1] * y_hat[1], e[0] * y_hat[0] + e[1] * y_hat[1])
    in_Qx = inside | ((on_y >= min(ends_y) - R) & (on_y <= max(ends_y) + R))
    on_x = Q[:, 0] * x_hat[0] + Q[:, 1] * x_hat[1]
    ends_x = (p[0] * x_hat[0] + p[1] * x_hat[1], e[0] * x_hat[0] + e[1] * x_hat[1])
    in_Qy = inside | ((on_x >= min(ends_x) - R) & (on_x <= max(ends_x) + R))

    P_x = P[0] * x_hat[0] + P[1] * x_hat[1]
    P_y = P[0] * y_hat[0] + P[1] * y_hat[1]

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

    C_rx = side_max(C_x, in_Qx, w_x, P_x)
    C_ry = side_max(C_y, in_Qy, w_y, P_y)
    diag.update(risk_x=C_rx, risk_y=C_ry, x_axis=x_hat, y_axis=y_hat, riskiest_point=q_star)
    V_d = S_c * S_h * ((1.0 - C_rx) * P_x * x_hat + (1.0 - C_ry) * P_y * y_hat)
    return V_d, diag
