r"""The exact projection onto a polyhedron in ℝ³ (:func:`qp3`), for the baselines' 3D forms.

:func:`vsrc.baselines.cbf.qp2` in three variables: ``min ½|u|² − aᵀu`` s.t. ``G[:m] u ≤
h[:m]``, i.e. ``u* = argmin |u − a|`` over ``P = {u : G u ≤ h}``, by candidate
enumeration with a KKT certificate. Method (the proof of :func:`qp2`'s docstring, with
Carathéodory's theorem for cones in ℝ³: at ``u*``, ``a − u*`` lies in the cone of at
most three linearly independent active normals, and a support of one, two or three
rows has a row that ``a`` breaks):

0. ``a`` feasible (within the tolerance): ``a``.
1. For each violated row ``i``: the projection onto its plane, ``u = a − λ g_i``,
   ``λ = (g_i·a − h_i)/|g_i|² > 0``; the first feasible one.
2. For each pair ``i < j`` with a violated row and independent normals (``|g_i ×
   g_j|² > 1e-28·|g_i|²|g_j|²``, :func:`qp2`'s parallel test squared): the projection
   onto the line ``g_i·u = h_i, g_j·u = h_j``, ``u = a − λ_i g_i − λ_j g_j`` with
   ``(λ_i, λ_j)`` from the 2×2 Gram system; the first with ``λ ≥ 0`` that is feasible.
3. For each triple ``i < j < k`` with a violated row and ``|det| > 1e-14·|g_i||g_j||g_k|``:
   the vertex (Cramer's rule) and its multipliers ``λ = G₃⁻ᵀ (a − u)``; the first with
   ``λ ≥ 0`` that is feasible.
4. Only if rounding defeated 1–3: the feasible candidate of 1–3 nearest ``a``, signs
   not required (``act`` names one row of it), else ``(0, 0, 0)`` and 0 rows (which
   may be infeasible when ``h`` has a negative entry: the caller checks, as
   :func:`vsrc.baselines.ecbf.kernel` does).

"Feasible" is :func:`qp2`'s test, ``g·u ≤ h + t·(|g|_∞ + |h|)``, ``t`` = 1e-12 in steps
0–3 and 1e-9 in step 4; zero rows (``|g|² ≤ 1e-24``) are skipped. With every row's and
``a``'s z equal to 0 the candidates are :func:`qp2`'s (a pair's line is vertical through
its 2D vertex; no triple is independent), so the answer is :func:`qp2`'s to rounding
(tested). Cost: ``O(m)`` when ``a`` is feasible, ``O(|viol|·m)`` for step 1,
``O(m⁴)`` worst case (steps 2–3 exit early in practice). No allocation; callable from
compiled code. Tested against DAQP on random polyhedra (``tests/baselines``).
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["feasible3", "qp3"]

_ROW_EPS = 1e-24
_TOL = 1e-12
_TOL_SAFE = 1e-9
_PAR_TOL = 1e-14


@njit(cache=True, error_model="numpy")
def feasible3(G, h, m, ux, uy, uz, tol):
    """Whether ``G[:m] u <= h[:m]`` within ``tol·(|g|_∞ + |h|)`` (zero rows skipped; NaN
    fails)."""
    for k in range(m):
        gx = G[k, 0]
        gy = G[k, 1]
        gz = G[k, 2]
        if gx * gx + gy * gy + gz * gz <= _ROW_EPS:
            continue
        lim = h[k] + tol * (max(abs(gx), abs(gy), abs(gz)) + abs(h[k]))
        if not (gx * ux + gy * uy + gz * uz <= lim):
            return False
    return True


@njit(cache=True, error_model="numpy")
def _pair(G, h, i, j, ax, ay, az):
    """The projection of ``a`` onto the line of rows ``i``, ``j`` and its multipliers;
    ``ok`` False for (nearly) parallel normals."""
    gix, giy, giz = G[i, 0], G[i, 1], G[i, 2]
    gjx, gjy, gjz = G[j, 0], G[j, 1], G[j, 2]
    gii = gix * gix + giy * giy + giz * giz
    gjj = gjx * gjx + gjy * gjy + gjz * gjz
    gij = gix * gjx + giy * gjy + giz * gjz
    det = gii * gjj - gij * gij
    if not (det > _PAR_TOL * _PAR_TOL * gii * gjj):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0
    ri = gix * ax + giy * ay + giz * az - h[i]
    rj = gjx * ax + gjy * ay + gjz * az - h[j]
    li = (ri * gjj - rj * gij) / det
    lj = (rj * gii - ri * gij) / det
    return (True, ax - li * gix - lj * gjx, ay - li * giy - lj * gjy, az - li * giz - lj * gjz,
            li, lj)  # fmt: skip


@njit(cache=True, error_model="numpy")
def _triple(G, h, i, j, k, ax, ay, az):
    """The vertex of rows ``i``, ``j``, ``k`` and its multipliers; ``ok`` False when the
    normals are (nearly) dependent."""
    a1, a2, a3 = G[i, 0], G[i, 1], G[i, 2]
    b1, b2, b3 = G[j, 0], G[j, 1], G[j, 2]
    c1, c2, c3 = G[k, 0], G[k, 1], G[k, 2]
    det = a1 * (b2 * c3 - b3 * c2) - a2 * (b1 * c3 - b3 * c1) + a3 * (b1 * c2 - b2 * c1)
    na = math.sqrt(a1 * a1 + a2 * a2 + a3 * a3)
    nb = math.sqrt(b1 * b1 + b2 * b2 + b3 * b3)
    nc = math.sqrt(c1 * c1 + c2 * c2 + c3 * c3)
    if not (abs(det) > _PAR_TOL * na * nb * nc):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    hi, hj, hk = h[i], h[j], h[k]
    # u = G3⁻¹ h3 (Cramer), rows of G3 the three normals
    ux = (hi * (b2 * c3 - b3 * c2) - a2 * (hj * c3 - b3 * hk) + a3 * (hj * c2 - b2 * hk)) / det
    uy = (a1 * (hj * c3 - b3 * hk) - hi * (b1 * c3 - b3 * c1) + a3 * (b1 * hk - hj * c1)) / det
    uz = (a1 * (b2 * hk - hj * c2) - a2 * (b1 * hk - hj * c1) + hi * (b1 * c2 - b2 * c1)) / det
    # a − u = G3ᵀ λ: columns of G3ᵀ the normals; Cramer on G3ᵀ (same determinant)
    rx, ry, rz = ax - ux, ay - uy, az - uz
    li = (rx * (b2 * c3 - b3 * c2) - b1 * (ry * c3 - c2 * rz) + c1 * (ry * b3 - b2 * rz)) / det
    lj = (a1 * (ry * c3 - c2 * rz) - rx * (a2 * c3 - a3 * c2) + c1 * (a2 * rz - ry * a3)) / det
    lk = (a1 * (b2 * rz - ry * b3) - b1 * (a2 * rz - ry * a3) + rx * (a2 * b3 - a3 * b2)) / det
    return True, ux, uy, uz, li, lj, lk


@njit(cache=True, error_model="numpy")
def qp3(G, h, m, ax, ay, az, act):
    """The exact solution ``(ux, uy, uz, n_act)`` of ``min ½|u|² − aᵀu`` s.t. ``G[:m] u ≤
    h[:m]`` (module docstring); ``act[:n_act]`` (``act`` of length >= 3) receives the
    rows with a positive multiplier."""
    nviol = 0
    for k in range(m):
        gx, gy, gz = G[k, 0], G[k, 1], G[k, 2]
        if gx * gx + gy * gy + gz * gz <= _ROW_EPS:
            continue
        lim = h[k] + _TOL * (max(abs(gx), abs(gy), abs(gz)) + abs(h[k]))
        if gx * ax + gy * ay + gz * az > lim:
            nviol += 1
    if nviol == 0:
        return ax, ay, az, 0
    # step 1: single planes
    for i in range(m):
        gx, gy, gz = G[i, 0], G[i, 1], G[i, 2]
        gg = gx * gx + gy * gy + gz * gz
        if gg <= _ROW_EPS:
            continue
        r = gx * ax + gy * ay + gz * az - h[i]
        if r <= 0.0:
            continue
        lam = r / gg
        ux, uy, uz = ax - lam * gx, ay - lam * gy, az - lam * gz
        if feasible3(G, h, m, ux, uy, uz, _TOL):
            act[0] = i
            return ux, uy, uz, 1
    # step 2: lines of two planes
    for i in range(m):
        if G[i, 0] ** 2 + G[i, 1] ** 2 + G[i, 2] ** 2 <= _ROW_EPS:
            continue
        vi = G[i, 0] * ax + G[i, 1] * ay + G[i, 2] * az > h[i]
        for j in range(i + 1, m):
            if G[j, 0] ** 2 + G[j, 1] ** 2 + G[j, 2] ** 2 <= _ROW_EPS:
                continue
            if not vi and not (G[j, 0] * ax + G[j, 1] * ay + G[j, 2] * az > h[j]):
                continue
            ok, ux, uy, uz, li, lj = _pair(G, h, i, j, ax, ay, az)
            if not ok or not (li >= 0.0 and lj >= 0.0):
                continue
            if feasible3(G, h, m, ux, uy, uz, _TOL):
                n = 0
                if li > 0.0:
                    act[n] = i
                    n += 1
                if lj > 0.0:
                    act[n] = j
                    n += 1
                return ux, uy, uz, n
    # step 3: vertices of three planes
    for i in range(m):
        if G[i, 0] ** 2 + G[i, 1] ** 2 + G[i, 2] ** 2 <= _ROW_EPS:
            continue
        vi = G[i, 0] * ax + G[i, 1] * ay + G[i, 2] * az > h[i]
        for j in range(i + 1, m):
            if G[j, 0] ** 2 + G[j, 1] ** 2 + G[j, 2] ** 2 <= _ROW_EPS:
                continue
            vj = vi or G[j, 0] * ax + G[j, 1] * ay + G[j, 2] * az > h[j]
            for k in range(j + 1, m):
                if G[k, 0] ** 2 + G[k, 1] ** 2 + G[k, 2] ** 2 <= _ROW_EPS:
                    continue
                if not vj and not (G[k, 0] * ax + G[k, 1] * ay + G[k, 2] * az > h[k]):
                    continue
                ok, ux, uy, uz, li, lj, lk = _triple(G, h, i, j, k, ax, ay, az)
                if not ok or not (li >= 0.0 and lj >= 0.0 and lk >= 0.0):
                    continue
                if feasible3(G, h, m, ux, uy, uz, _TOL):
                    n = 0
                    if li > 0.0:
                        act[n] = i
                        n += 1
                    if lj > 0.0:
                        act[n] = j
                        n += 1
                    if lk > 0.0:
                        act[n] = k
                        n += 1
                    return ux, uy, uz, n
    # step 4 (rounding only): the feasible candidate nearest a, signs not required
    bx, by, bz = 0.0, 0.0, 0.0
    best = math.inf
    found = False
    bi = -1
    for i in range(m):
        gx, gy, gz = G[i, 0], G[i, 1], G[i, 2]
        gg = gx * gx + gy * gy + gz * gz
        if gg <= _ROW_EPS:
            continue
        lam = (gx * ax + gy * ay + gz * az - h[i]) / gg
        ux, uy, uz = ax - lam * gx, ay - lam * gy, az - lam * gz
        cost = (ux - ax) ** 2 + (uy - ay) ** 2 + (uz - az) ** 2
        if cost < best and feasible3(G, h, m, ux, uy, uz, _TOL_SAFE):
            bx, by, bz, best, found, bi = ux, uy, uz, cost, True, i
        for j in range(i + 1, m):
            ok, ux, uy, uz, li, lj = _pair(G, h, i, j, ax, ay, az)
            if ok:
                cost = (ux - ax) ** 2 + (uy - ay) ** 2 + (uz - az) ** 2
                if cost < best and feasible3(G, h, m, ux, uy, uz, _TOL_SAFE):
                    bx, by, bz, best, found, bi = ux, uy, uz, cost, True, i
            for k in range(j + 1, m):
                ok, ux, uy, uz, li, lj, lk = _triple(G, h, i, j, k, ax, ay, az)
                if ok:
                    cost = (ux - ax) ** 2 + (uy - ay) ** 2 + (uz - az) ** 2
                    if cost < best and feasible3(G, h, m, ux, uy, uz, _TOL_SAFE):
                        bx, by, bz, best, found, bi = ux, uy, uz, cost, True, i
    if not found:
        return 0.0, 0.0, 0.0, 0
    act[0] = bi
    return bx, by, bz, 1
