r"""vsrc's velocity-level, first-order CBF safety filter for teleoperation ("CBF"), one tick.

What it is
----------
A safety filter of vsrc's own, derived for vsrc's plant (a velocity command the robot
tracks at ``a_max``): the barrier is the clearance ``h = d`` and the condition
``ḣ ≥ −α(h)`` with ``α(h) = sqrt(2·a_b·h)`` is imposed on the *velocity command*, so the
filter is the projection of ``V_H`` onto a polygon of velocities (a first-order CBF: the
input is the velocity). It borrows its pieces from the literature — the safety-filter
QP of Ames et al. (2019) and the braking-distance idea of Xu & Sreenath (2018) — but it
is **not** their construction: Xu & Sreenath's barrier ``h = sqrt(2·a_max·(‖Δp‖ − D_s))
+ Δpᵀ Δv/‖Δp‖`` is imposed on the acceleration of a double integrator. That published
exponential CBF is :mod:`vsrc.baselines.ecbf` (``CBF-ECBF``). The method name ``CBF``
(kept since 0.2) is this velocity-level filter.

Sources
-------
A. D. Ames, S. Coogan, M. Egerstedt, G. Notomista, K. Sreenath, P. Tabuada,
"Control barrier functions: theory and applications", ECC 2019 (the safety-filter
QP ``min |u − u_des|²`` s.t. ``ḣ ≥ −α(h)``, α an extended class-K function); B. Xu
and K. Sreenath, "Safe teleoperation of dynamic UAVs through control barrier
functions", ICRA 2018 (the braking distance of an acceleration-limited vehicle, used
here as the class-K function ``α``). No code is shipped with either paper; the
derivation below is vsrc's.

The barrier, for this robot
---------------------------
The robot is a double integrator whose velocity tracks the command ``u`` with at
most ``a_max`` = 35 m/s² (``vsrc.sim.dynamics.step_robot``: the velocity moves
toward ``u`` by at most ``a_max·dt`` per tick). For an obstacle point ``q`` let
``d = |q − p| − R`` (clearance), ``n̂ = (q − p)/|q − p|`` and ``v_n = v·n̂``. Xu &
Sreenath's barrier says the closing speed ``v_n`` must not exceed the speed
``sqrt(2·a_b·d)`` from which a deceleration ``a_b`` stops within ``d``. Imposed on
the *command* it reads, per point,

    n̂·u ≤ b(q) = sqrt(2·a_b·max(0, d − τ·max(v_n, 0) − δ)),

i.e. ``ḣ ≥ −α(h)`` for the kinematic barrier ``h = d`` (``ḣ = −n̂·u``) with the
extended class-K function ``α(h) = sqrt(2·a_b·h)``, tightened by the distance
``τ·v_n⁺`` flown during one tick of tracking lag (``τ = dt``) and by ``δ ≥
a_max·dt²`` for the discretisation. Why it is safe (one point, straight
approach): while ``v_n ≤ sqrt(2·a_b·d)`` the bound falls at ``d/dt sqrt(2a_b d) =
−a_b·v_n/sqrt(2a_b d) ≥ −a_b``, and the tracking can decelerate at ``a_max >
a_b``, so the velocity keeps up with the falling bound and ``d`` never reaches 0
(it reaches 0 only with ``v_n = 0``); the tick's lag and the Euler step are
covered by ``τ·v_n⁺`` and ``δ``. ``a_b = alpha_brake·a_max`` with ``alpha_brake``
= 0.5 leaves half the acceleration for the direction change that several active
constraints ask at once (the tracking slews ``v`` along ``u − v``, not along
``n̂``). The operator's command is ``V_H = S_c·stick``; the filter returns the
command closest to it that meets every point's constraint.

Reduction to a few constraints, and why it is conservative
----------------------------------------------------------
The points are sorted into ``n_sectors`` = 16 angular sectors of ``Δ`` = 22.5°
around the robot (sector ``k`` holds bearings in ``[kΔ, (k+1)Δ)``). Per non-empty
sector take the nearest clearance ``d_k`` and the largest lag over the sector's
directions, ``lag_k = τ·max_{n̂ in arc} (v·n̂)⁺``, and set ``b_k = sqrt(2a_b·max(0,
d_k − lag_k − δ))``; then ``b_k ≤ b(q)`` for every point ``q`` of the sector (``b``
grows with ``d`` and falls with the lag). The sector gets three half-planes:
``e_k·u ≤ b_k``, ``e_{k+1}·u ≤ b_k`` (its edge directions; an edge shared by two
sectors takes the smaller bound) and ``c_k·u ≤ b_k·cos(Δ/2)`` (its centre).
*Lemma*: these imply ``n̂·u ≤ b_k`` for every unit ``n̂`` in the arc. Write ``n̂``
at angle ``φ ∈ [0, Δ/2]`` from ``c_k`` toward ``e_{k+1}`` as ``μ c_k + λ e_{k+1}``
with ``μ = sin(Δ/2 − φ)/sin(Δ/2)``, ``λ = sin φ/sin(Δ/2)`` (both ≥ 0); then
``n̂·u ≤ b_k·f(φ)`` with ``f = μ cos(Δ/2) + λ``, which is concave in φ with
``f(0) = cos(Δ/2)``, ``f(Δ/2) = 1`` and ``f'(Δ/2) = 0``, so ``f ≤ 1``. Hence every
point's constraint holds: the reduction only removes commands, never admits an
unsafe one; it costs at most a factor ``cos(Δ/2)`` = 0.981 on the bound toward a
sector centre. All bounds are ≥ 0, so ``u = 0`` is always feasible.
Then a constraint with bound ``≥ |V_H|`` is dropped: the QP's solution is the
Euclidean projection of ``V_H`` onto a convex set that contains 0, and projection
is 1-Lipschitz, so ``|u*| = |P(V_H) − P(0)| ≤ |V_H|``; such a constraint holds at
the solution of the problem without it (which is then also the solution with it)
— dropping it changes nothing. At most ``2·n_sectors`` = 32
constraints remain, usually far fewer.

The QP solver
-------------
``min ½|u|² − V_Hᵀu`` s.t. ``G u ≤ h`` (2 variables), i.e. the projection of ``V_H``
onto a convex polygon, is solved in closed form by :func:`qp2` (``solver="exact"``,
the default): ``V_H`` if feasible, else the projection onto a single violated line,
else a vertex of two lines, each candidate taken only with a KKT certificate (method
and proof in its docstring). It is the default because a simulated trial runs in
compiled code, from where a library call per tick cannot be made; ``qp2`` is a numba
function with no allocation. DAQP (Arnström, Bemporad, Axehill 2022; ``daqp`` 0.11
on PyPI), a dual active-set solver for small dense QPs, remains selectable
(``CBFParams(solver="daqp")``) and is the reference ``qp2`` is tested against, with
the exact enumeration of the tests. Agreement measured: on 1,298 random scenes where
``V_H`` breaks a constraint (the filter's own rows, m up to 31), ``qp2`` differs
from the enumeration by at most 4e-15 m/s and from DAQP by 7e-15 m/s; on 10,000
random polygons (m = 1–32, a fifth of the lines through the origin) by 2e-15 and
5e-10 (DAQP stops within its primal tolerance, 1e-6). Cost per solve, called from
Python (best of 5 × 20,000, shared 2-core machine): ``qp2`` 0.6–1.0 µs for m = 5,
13, 22 and 32 (mostly the 0.35–0.6 µs call overhead; 2.3–2.5 µs median, 4.6–5.3 µs max on
random 32-row polygons with a vertex optimum), ``daqp.solve`` 3.6–5.9 µs on the same
rows; inside a compiled loop ``qp2`` takes 0.08 µs (m = 5) to 0.22 µs (m = 32). For
the choice of DAQP among libraries, measured earlier per solve (24 constraints,
Python call included): DAQP 5 µs, quadprog 10 µs, OSQP 29 µs (warm, with
``update``; 320 µs with setup), proxsuite dense 87 µs (update), Clarabel 65 µs.
``SOLVER_TOL`` (1e-6, DAQP's primal tolerance) is the agreement promised for either
solver; ``qp2`` alone is feasible to ``1e-9·(1 + |h|)``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import daqp
import numpy as np
from numba import njit

from vsrc.baselines._common import (
    Diagnostics,
    boundary_vectors,
    check_fields,
    prepare,
    quadrant_bin,
    speed_scale,
)

__all__ = ["CBFParams", "Filter", "constraints", "qp2", "step"]

SOLVERS = ("exact", "daqp")
"""The values of :attr:`CBFParams.solver`."""

SOLVER_TOL = 1e-6
"""Agreement with the exact QP solution we promise [m/s], for either solver (DAQP's
primal tolerance; :func:`qp2` agrees with the exact enumeration to 1e-9 relative)."""


@dataclass(frozen=True, slots=True)
class CBFParams:
    """Parameters of vsrc's velocity-level CBF filter.

    Parameters
    ----------
    robot_radius : float
        Disk radius ``R`` [m] (0.2).
    a_max : float
        Robot acceleration limit [m/s²] (35).
    alpha_brake : float
        Fraction of ``a_max`` the barrier budgets for braking, in (0, 1) (0.5).
    tau : float
        Tracking lag and latency compensation: the distance ``τ·v_n⁺`` flown before the
        command acts [s] (0.01, one control tick; the delay condition of ``make
        baselines`` gives it the study's ``latency``, 0.1 s).
    delta : float
        Discretisation margin [m], ``>= a_max·dt²`` (0.005).
    n_sectors : int
        Angular sectors for the reduction, a multiple of 4 (16).
    S_c : float
        Stick gain [m/s per unit stick] (5).
    solver : str
        The QP solver: ``"exact"`` (:func:`qp2`, closed form, callable from compiled
        code; the default) or ``"daqp"`` (``daqp.solve``, the reference).
    """

    robot_radius: float = 0.2
    a_max: float = 35.0
    alpha_brake: float = 0.5
    tau: float = 0.01
    delta: float = 0.005
    n_sectors: int = 16
    S_c: float = 5.0
    solver: str = "exact"

    def __post_init__(self) -> None:
        if not (isinstance(self.solver, str) and self.solver in SOLVERS):
            raise ValueError(f"CBFParams.solver must be 'exact' or 'daqp', got {self.solver!r}")
        n = self.n_sectors
        if isinstance(n, bool) or not isinstance(n, int) or n < 4 or n % 4:
            raise ValueError(f"CBFParams.n_sectors must be a multiple of 4, >= 4, got {n!r}")
        object.__setattr__(self, "n_sectors", 3.0)
        solver = self.solver
        object.__setattr__(self, "solver", 0.0)
        check_fields(self, _RULES)
        object.__setattr__(self, "n_sectors", int(n))
        object.__setattr__(self, "solver", solver)


_RULES = {
    "robot_radius": (lambda v: v >= 0, ">= 0", "m"),
    "a_max": (lambda v: v > 0, "> 0", "m/s²"),
    "alpha_brake": (lambda v: 0 < v < 1, "in (0, 1)", "-"),
    "tau": (lambda v: v >= 0, ">= 0", "s"),
    "delta": (lambda v: v >= 0, ">= 0", "m"),
    "n_sectors": (lambda v: True, "", ""),
    "S_c": (lambda v: v >= 0, ">= 0", "m/s per unit stick"),
    "solver": (lambda v: True, "", ""),
}


@njit(cache=True, error_model="numpy")
def sector_bounds(dmin, px, py, vx, vy, pts, bcos, bsin, R, a_b, tau, delta, b):
    """Per-sector nearest clearance ``dmin`` and bound ``b`` (inf: empty sector).

    The sector of a point is ``floor(θ / Δ)``, found without atan2 by
    :func:`quadrant_bin` (exact but for bearings within rounding of an edge).
    """
    S = dmin.shape[0]
    width = 2.0 * math.pi / S
    for k in range(S):
        dmin[k] = math.inf
    for i in range(pts.shape[0]):
        dx = pts[i, 0] - px
        dy = pts[i, 1] - py
        r = math.sqrt(dx * dx + dy * dy)
        if not (r < math.inf):  # NaN or inf: not seen
            continue
        q, c = quadrant_bin(dx, dy, bcos, bsin)
        k = q * (S // 4) + c
        d = r - R
        if d < dmin[k]:
            dmin[k] = d
    speed = math.sqrt(vx * vx + vy * vy)
    vang = math.atan2(vy, vx)
    if vang < 0.0:
        vang += 2.0 * math.pi
    for k in range(S):
        if dmin[k] == math.inf:
            b[k] = math.inf
            continue
        a0 = k * width
        a1 = (k + 1) * width
        if speed > 0.0 and a0 <= vang < a1:
            vn = speed
        else:
            vn = max(vx * math.cos(a0) + vy * math.sin(a0), vx * math.cos(a1) + vy * math.sin(a1))
        vn = max(vn, 0.0)
        b[k] = math.sqrt(2.0 * a_b * max(0.0, dmin[k] - tau * vn - delta))


@njit(cache=True, error_model="numpy")
def assemble(G, h, ids, b, U):
    """Half-planes of the non-empty sectors with bound < U; returns their number."""
    S = b.shape[0]
    width = 2.0 * math.pi / S
    ch = math.cos(width / 2.0)
    m = 0
    for k in range(S):  # edge k, between sector k-1 and sector k
        bk = min(b[k], b[(k - 1) % S])
        if bk < U:
            a = k * width
            G[m, 0] = math.cos(a)
            G[m, 1] = math.sin(a)
            h[m] = bk
            ids[m] = k
            m += 1
    for k in range(S):  # centre of sector k
        bk = b[k] * ch
        if bk < U:
            a = (k + 0.5) * width
            G[m, 0] = math.cos(a)
            G[m, 1] = math.sin(a)
            h[m] = bk
            ids[m] = S + k
            m += 1
    return m


@njit(cache=True, error_model="numpy")
def build(G, h, ids, dmin, b, px, py, vx, vy, pts, bcos, bsin, R, a_b, tau, delta, vhx, vhy, U):
    """Sector bounds, the pruned half-planes, and whether ``V_H`` already meets them."""
    sector_bounds(dmin, px, py, vx, vy, pts, bcos, bsin, R, a_b, tau, delta, b)
    m = assemble(G, h, ids, b, U)
    free = True
    for i in range(m):
        if G[i, 0] * vhx + G[i, 1] * vhy > h[i]:
            free = False
            break
    return m, free


_ROW_EPS = 1e-24
"""A row ``g`` with ``|g|² <= _ROW_EPS`` is a zero row and is skipped."""
_TOL = 1e-12
"""Steps 0–2 of :func:`qp2` take ``g·u <= h + _TOL·(|g|_∞ + |h|)`` for feasible."""
_TOL_SAFE = 1e-9
"""The feasibility :func:`qp2` promises, ``g·u <= h + _TOL_SAFE·(|g|_∞ + |h|)``."""
_PAR_TOL = 1e-14
"""Rows with ``|g_i × g_j| <= _PAR_TOL·|g_i|·|g_j|`` are parallel: no vertex."""


@njit(cache=True, error_model="numpy")
def _feasible(G, h, m, ux, uy, tol):
    """Whether ``G[:m] u <= h[:m]`` within ``tol·(|g|_∞ + |h|)`` (zero rows skipped;
    NaN fails: the test is written so that it compares false)."""
    for k in range(m):
        gx = G[k, 0]
        gy = G[k, 1]
        if gx * gx + gy * gy <= _ROW_EPS:
            continue
        if not (gx * ux + gy * uy <= h[k] + tol * (max(abs(gx), abs(gy)) + abs(h[k]))):
            return False
    return True


@njit(cache=True, error_model="numpy")
def qp2(G, h, m, vhx, vhy, act):
    r"""The exact solution of ``min ½|u|² − V_Hᵀu`` s.t. ``G[:m] u ≤ h[:m]`` (2 variables).

    Equivalently ``u* = argmin |u − V_H|`` over the polygon ``P = {u : G u ≤ h}``:
    the Euclidean projection of ``V_H`` onto ``P``. Returns ``(ux, uy, n_act)`` and
    writes into ``act[:n_act]`` the row indices (into ``G[:m]``) of the active
    constraints with a positive multiplier (``n_act`` = 0, 1 or 2). No allocation,
    callable from compiled code.

    Method (candidate enumeration with a KKT certificate, closed form)
    ------------------------------------------------------------------
    Rows with ``|g|² ≤ 1e-24`` are skipped (zero rows). Let ``viol`` be the rows that
    ``V_H`` breaks (``g·V_H > h``).

    0. ``viol`` empty (within the tolerance): return ``V_H`` (``n_act`` = 0).
    1. For each ``i`` in ``viol``: ``u = V_H − λ g_i`` with ``λ = (g_i·V_H − h_i)/|g_i|²
       > 0`` (the projection onto the line ``g_i·u = h_i``). The first such ``u``
       feasible for every row is returned, ``act = [i]``.
    2. For each pair ``i < j`` of non-parallel rows (``|g_i × g_j| > 1e-14·|g_i||g_j|``;
       below that the angle between them, and so their vertex, is rounding noise — a
       row and its negation built from ``cos``/``sin`` of ``a`` and ``a + π``) with
       ``i`` or ``j`` in ``viol``: the vertex ``u`` with ``g_i·u = h_i``,
       ``g_j·u = h_j`` (Cramer's rule) and the multipliers of ``V_H − u = λ_i g_i +
       λ_j g_j``. The first vertex with ``λ_i, λ_j ≥ 0`` that is feasible for every row
       is returned, ``act`` = the rows of the pair with ``λ > 0``.
    3. Only if rounding defeated 1–2 (never seen in the tests): the feasible candidate
       of 1–2 nearest ``V_H``, signs not required; if none is feasible, ``(0, 0)``
       (feasible because ``h ≥ 0``: the fail-safe), ``n_act`` = 0.

    "Feasible" means ``g_k·u ≤ h_k + t·(|g_k|_∞ + |h_k|)`` for every row ``k`` (a
    tolerance invariant to scaling a row), with ``t`` = 1e-12 in steps 0–2 and 1e-9
    in step 3, so the result is never infeasible by more than ``1e-9·(1 + |h|)`` on
    rows with ``|g| ≤ 1`` (the filter's rows are unit vectors); the tight ``t`` of
    steps 0–2 keeps a candidate that only nearly meets a row from being taken for the
    optimum (its error is about ``t/sin θ``, θ the angle between the rows).

    Proof of correctness. ``P`` is closed, convex and non-empty (``0 ∈ P``), so the
    projection ``u*`` exists and is unique (the objective is strictly convex). The
    constraints are linear, so the KKT conditions are necessary and sufficient
    without any constraint qualification: ``u`` is optimal iff ``u ∈ P`` and ``V_H −
    u = Σ λ_k g_k`` with ``λ_k ≥ 0`` only on rows active at ``u``. (Sufficiency: for
    any ``w ∈ P``, ``(V_H − u)·(w − u) = Σ λ_k (g_k·w − h_k) ≤ 0``, hence ``|V_H − w|²
    = |V_H − u|² − 2(V_H − u)·(w − u) + |w − u|² ≥ |V_H − u|²``.) Every candidate
    returned by 0–2 carries such a certificate — in 1, ``λ > 0`` because ``i`` is
    violated; in 2 the signs are checked — so it *is* ``u*``; the order of the search
    only matters for speed. Conversely the search cannot come up empty: at ``u*`` the
    vector ``V_H − u*`` lies in the cone of the active rows' normals, and by
    Carathéodory's theorem for cones it lies in the cone of a linearly independent
    subset of them, in the plane of size 0, 1 or 2. Size 0: ``u* = V_H`` (step 0).
    Size 1, ``V_H − u* = λ g_i``, ``λ > 0``: ``u*`` is the projection onto line ``i``,
    and ``g_i·V_H − h_i = λ|g_i|² > 0``, so ``i ∈ viol`` (step 1). Size 2: ``u*`` is the
    vertex of two independent lines with ``λ_i, λ_j > 0``, and ``0 < |V_H − u*|² =
    λ_i g_i·(V_H − u*) + λ_j g_j·(V_H − u*)`` forces ``g_i·V_H > h_i`` or ``g_j·V_H >
    h_j``, so the pair has a violated row (step 2). Step 3 is correct in the same
    terms: ``u*`` is among the candidates and no feasible point is nearer ``V_H``.

    Degeneracies: duplicate or parallel rows give the same (or a dominated) line in
    step 1 and no vertex in step 2; lines through the origin (``h = 0``) need nothing
    special; ``V_H = 0`` is feasible (step 0); a vertex of nearly parallel lines is
    computed by Cramer's rule and kept only if it passes the feasibility test on every
    row, its own two included (a far or inaccurate one fails it; an overflow to inf or
    NaN fails every test, written so that NaN compares false). A skipped zero row
    (``|g| ≤ 1e-12``) can be violated by at most ``1e-12·|u|``. Cost: ``O(m)`` when
    ``V_H`` is feasible, ``O(|viol|·m)`` for step 1 (the usual case), ``O(m³)`` worst
    case for step 2 (early exits make it much less in practice).
    """
    # step 0: which rows V_H breaks
    nviol = 0
    for k in range(m):
        gx = G[k, 0]
        gy = G[k, 1]
        if gx * gx + gy * gy <= _ROW_EPS:
            continue
        if gx * vhx + gy * vhy > h[k] + _TOL * (max(abs(gx), abs(gy)) + abs(h[k])):
            nviol += 1
    if nviol == 0:
        return vhx, vhy, 0
    # step 1: projections onto single violated lines
    for i in range(m):
        gx = G[i, 0]
        gy = G[i, 1]
        gg = gx * gx + gy * gy
        if gg <= _ROW_EPS:
            continue
        r = gx * vhx + gy * vhy - h[i]
        if r <= 0.0:
            continue
        lam = r / gg
        ux = vhx - lam * gx
        uy = vhy - lam * gy
        if _feasible(G, h, m, ux, uy, _TOL):
            act[0] = i
            return ux, uy, 1
    # step 2: vertices of pairs with a violated row and non-negative multipliers
    for i in range(m):
        gix = G[i, 0]
        giy = G[i, 1]
        gii = gix * gix + giy * giy
        if gii <= _ROW_EPS:
            continue
        vi = gix * vhx + giy * vhy > h[i]
        for j in range(i + 1, m):
            gjx = G[j, 0]
            gjy = G[j, 1]
            gjj = gjx * gjx + gjy * gjy
            if gjj <= _ROW_EPS:
                continue
            if not vi and not (gjx * vhx + gjy * vhy > h[j]):
                continue
            D = gix * gjy - giy * gjx
            if abs(D) <= _PAR_TOL * math.sqrt(gii * gjj):  # parallel, to rounding
                continue
            ux = (h[i] * gjy - h[j] * giy) / D
            uy = (gix * h[j] - gjx * h[i]) / D
            rx = vhx - ux
            ry = vhy - uy
            li = (rx * gjy - ry * gjx) / D
            lj = (gix * ry - giy * rx) / D
            if not (li >= 0.0 and lj >= 0.0):  # also rejects NaN
                continue
            if _feasible(G, h, m, ux, uy, _TOL):
                n = 0
                if li > 0.0:
                    act[n] = i
                    n += 1
                if lj > 0.0:
                    act[n] = j
                    n += 1
                return ux, uy, n
    # step 3 (rounding only): the feasible candidate nearest V_H, else the origin
    bx, by, bcost, bi, bj = 0.0, 0.0, vhx * vhx + vhy * vhy, -1, -1
    for i in range(m):
        gix = G[i, 0]
        giy = G[i, 1]
        gii = gix * gix + giy * giy
        if gii <= _ROW_EPS:
            continue
        lam = (gix * vhx + giy * vhy - h[i]) / gii
        ux = vhx - lam * gix
        uy = vhy - lam * giy
        cost = lam * lam * gii
        if cost < bcost and lam > 0.0 and _feasible(G, h, m, ux, uy, _TOL_SAFE):
            bx, by, bcost, bi, bj = ux, uy, cost, i, -1
        for j in range(i + 1, m):
            gjx = G[j, 0]
            gjy = G[j, 1]
            gjj = gjx * gjx + gjy * gjy
            if gjj <= _ROW_EPS:
                continue
            D = gix * gjy - giy * gjx
            if abs(D) <= _PAR_TOL * math.sqrt(gii * gjj):
                continue
            ux = (h[i] * gjy - h[j] * giy) / D
            uy = (gix * h[j] - gjx * h[i]) / D
            cost = (vhx - ux) ** 2 + (vhy - uy) ** 2
            if cost < bcost and _feasible(G, h, m, ux, uy, _TOL_SAFE):
                bx, by, bcost, bi, bj = ux, uy, cost, i, j
    if bi < 0:
        return 0.0, 0.0, 0
    act[0] = bi
    if bj < 0:
        return bx, by, 1
    rx = vhx - bx
    ry = vhy - by
    D = G[bi, 0] * G[bj, 1] - G[bi, 1] * G[bj, 0]
    li = (rx * G[bj, 1] - ry * G[bj, 0]) / D
    lj = (G[bi, 0] * ry - G[bi, 1] * rx) / D
    n = 0
    if li > 0.0:
        act[n] = bi
        n += 1
    if lj > 0.0:
        act[n] = bj
        n += 1
    return bx, by, n


_DEFAULT = CBFParams()


@functools.lru_cache(maxsize=16)
def _boundaries(S: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors of the sector edges inside the first quadrant (read, never written)."""
    w = 360.0 / S
    return boundary_vectors([j * w for j in range(1, S // 4)])


_H = np.eye(2)


class Filter:
    """The CBF filter as an object: its parameters and its own scratch buffers (sector
    bounds, the constraint rows, DAQP's bound and sense vectors, :func:`qp2`'s active
    set), so that instances
    (one per :class:`~vsrc.core.controller.RateController`) share no mutable state.

    :meth:`run` computes one tick on validated inputs (building the constraints and,
    when ``V_H`` breaks one, solving the QP with :func:`qp2` or DAQP, as
    ``params.solver`` says); :meth:`diagnostics` describes the last
    one. :func:`step` is a new ``Filter`` per call.
    """

    __slots__ = (
        "params", "bcos", "bsin", "dmin", "b", "G", "h", "ids", "lo", "sense", "act", "_last",
    )  # fmt: skip

    def __init__(self, params: CBFParams | None = None):
        p = _DEFAULT if params is None else params
        if not isinstance(p, CBFParams):
            raise ValueError(f"params must be a CBFParams, got {type(p).__name__}")
        self.params = p
        S = p.n_sectors
        self.bcos, self.bsin = _boundaries(S)
        self.dmin = np.empty(S)
        self.b = np.empty(S)
        self.G = np.empty((2 * S, 2))
        self.h = np.empty(2 * S)
        self.ids = np.empty(2 * S, dtype=np.int64)
        self.lo = np.full(2 * S, -1e30)
        self.sense = np.zeros(2 * S, dtype=np.intc)
        self.act = np.zeros(2, dtype=np.int64)
        self._last: tuple = (0.0, 0.0, 0.0, 0.0, 0, "zero-stick", [], None)

    def run(self, sx, sy, px, py, vx, vy, q) -> tuple[float, float, float]:
        """One tick on checked inputs (stick clipped to [-1, 1], floats, ``q`` a float64
        (N, 2) array): the command [m/s] and ``Diagnostics.scale``."""
        p = self.params
        vhx, vhy = p.S_c * sx, p.S_c * sy
        U = math.hypot(vhx, vhy)
        G, h, ids = self.G, self.h, self.ids
        m, free = build(
            G,
            h,
            ids,
            self.dmin,
            self.b,
            px,
            py,
            vx,
            vy,
            q,
            self.bcos,
            self.bsin,
            p.robot_radius,
            p.alpha_brake * p.a_max,
            p.tau,
            p.delta,
            vhx,
            vhy,
            U,
        )
        active: list[int] = []
        rows = None
        if U == 0.0:
            cx, cy = 0.0, 0.0
            reason = "zero-stick"
        elif free:
            cx, cy = vhx, vhy
            reason = "free"
        elif p.solver == "exact":
            cx, cy, n_act = qp2(G, h, m, vhx, vhy, self.act)
            reason = "barrier"
            rows = self.act[:n_act].copy()
            active = [int(ids[i]) for i in rows]
        else:
            x, _fval, flag, info = daqp.solve(
                _H, np.array([-vhx, -vhy]), G[:m], h[:m], self.lo[:m], self.sense[:m]
            )
            if flag < 1:  # cannot happen (u = 0 is feasible); fail safe
                cx, cy = 0.0, 0.0
                reason = "solver-failed"
            else:
                u = np.asarray(x, dtype=np.float64)
                cx, cy = float(u[0]), float(u[1])
                reason = "barrier"
                lam = np.asarray(info.get("lam", np.zeros(m)))
                rows = np.nonzero(lam[:m] > 0.0)[0]
                active = [int(ids[i]) for i in rows]
        self._last = (cx, cy, vhx, vhy, m, reason, active, rows)
        return cx, cy, speed_scale(cx, cy, vhx, vhy)

    def diagnostics(self) -> Diagnostics:
        """The :class:`Diagnostics` of the last :meth:`run`."""
        p = self.params
        S = p.n_sectors
        cx, cy, vhx, vhy, m, reason, active, rows = self._last
        dmin = self.dmin
        if active:  # report the sector of the tightest active row
            k = int(self.ids[rows[np.argmin(self.h[:m][rows])]]) % S
        else:
            k = int(np.argmin(dmin)) if reason == "barrier" else -1
        if k >= 0 and math.isfinite(dmin[k]):
            ang = (k + 0.5) * 2.0 * math.pi / S
            ldist, ldir = float(dmin[k] + p.robot_radius), (math.cos(ang), math.sin(ang))
        else:
            ldist, ldir = math.inf, (0.0, 0.0)
        return Diagnostics(
            scale=speed_scale(cx, cy, vhx, vhy),
            limiting_distance=ldist if reason == "barrier" else math.inf,
            limiting_direction=ldir if reason == "barrier" else (0.0, 0.0),
            reason=reason,
            extra={"n_constraints": int(m), "active": active, "sector_bounds": self.b.copy()},
        )


def constraints(stick, position, velocity, points, params: CBFParams | None = None):
    """The reduced constraint set ``(V_H, G, h, ids, dmin, b)`` of one tick (``G u ≤ h``).

    ``ids`` name each row: ``k`` the edge at ``k·Δ``, ``S + k`` the centre of sector
    ``k``. ``dmin`` [m] and ``b`` [m/s] are per sector (inf when empty).
    """
    f = Filter(params)
    p = f.params
    sx, sy, px, py, vx, vy, q = prepare(stick, position, velocity, points)
    a_b = p.alpha_brake * p.a_max
    sector_bounds(
        f.dmin, px, py, vx, vy, q, f.bcos, f.bsin, p.robot_radius, a_b, p.tau, p.delta, f.b
    )
    vh = np.array([p.S_c * sx, p.S_c * sy])
    U = math.hypot(vh[0], vh[1])
    m = assemble(f.G, f.h, f.ids, f.b, U)
    return vh, f.G[:m].copy(), f.h[:m].copy(), f.ids[:m].copy(), f.dmin.copy(), f.b.copy()


def step(stick, position, velocity, points, params: CBFParams | None = None):
    """One tick of the CBF filter: ``(command [m/s, world], Diagnostics)``.

    Examples
    --------
    A wall 0.5 m ahead, at rest: the bound on the edge at 0° (the wall's nearest
    point lies on it) is ``sqrt(2·17.5·(0.3 − 0.005))`` = 3.2133 m/s.

    >>> wall = [(0.5, y / 100) for y in range(-300, 301)]
    >>> cmd, diag = step((1, 0), (0, 0), (0, 0), wall)
    >>> round(float(cmd[0]) - math.sqrt(2 * 17.5 * 0.295), 9), abs(round(float(cmd[1]), 9))
    (0.0, 0.0)
    """
    f = Filter(params)
    cx, cy, _ = f.run(*prepare(stick, position, velocity, points))
    return np.array([cx, cy]), f.diagnostics()
