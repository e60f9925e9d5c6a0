r"""A control-barrier-function safety filter for teleoperation ("CBF"), one tick.

Sources
-------
A. D. Ames, S. Coogan, M. Egerstedt, G. Notomista, K. Sreenath, P. Tabuada,
"Control barrier functions: theory and applications", ECC 2019 (the safety-filter
QP ``min |u − u_des|²`` s.t. ``ḣ ≥ −α(h)``, α an extended class-K function); B. Xu
and K. Sreenath, "Safe teleoperation of dynamic UAVs through control barrier
functions", ICRA 2018 (the braking-distance barrier for an acceleration-limited
vehicle, ``h = sqrt(2·a_max·(‖Δp‖ − D_s)) + Δpᵀ Δv / ‖Δp‖``). No code is shipped
with either paper; this is a transcription of the formulas, not of a program.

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
``min ½|u|² − V_Hᵀu`` s.t. ``G u ≤ h`` (2 variables), solved with DAQP (Arnström,
Bemporad, Axehill 2022; ``daqp`` 0.11 on PyPI), a dual active-set solver for small
dense QPs. Measured per solve on this problem (2 variables, 24 constraints, this
machine, Python call included): DAQP 5 µs, quadprog 10 µs, OSQP 29 µs (warm, with
``update``; 320 µs with setup), proxsuite dense 87 µs (update), Clarabel 65 µs.
DAQP is the fastest and, being an active-set method, returns the exact optimum of
its active set (agreement with an exact enumeration to 1e-9 in the tests; DAQP's
primal feasibility tolerance is 1e-6, the bound we state).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import daqp
import numpy as np
from numba import njit

from vsrc.core.baselines._common import (
    Diagnostics,
    boundary_vectors,
    check_fields,
    prepare,
    quadrant_bin,
    speed_scale,
)

__all__ = ["CBFParams", "Filter", "constraints", "step"]

SOLVER_TOL = 1e-6
"""Agreement with the exact QP solution we promise [m/s] (DAQP's primal tolerance)."""


@dataclass(frozen=True, slots=True)
class CBFParams:
    """Parameters of the braking-distance CBF filter.

    Parameters
    ----------
    robot_radius : float
        Disk radius ``R`` [m] (0.2).
    a_max : float
        Robot acceleration limit [m/s²] (35).
    alpha_brake : float
        Fraction of ``a_max`` the barrier budgets for braking, in (0, 1) (0.5).
    tau : float
        Tracking lag: one control tick [s] (0.01).
    delta : float
        Discretisation margin [m], ``>= a_max·dt²`` (0.005).
    n_sectors : int
        Angular sectors for the reduction, a multiple of 4 (16).
    S_c : float
        Stick gain [m/s per unit stick] (5).
    """

    robot_radius: float = 0.2
    a_max: float = 35.0
    alpha_brake: float = 0.5
    tau: float = 0.01
    delta: float = 0.005
    n_sectors: int = 16
    S_c: float = 5.0

    def __post_init__(self) -> None:
        n = self.n_sectors
        if isinstance(n, bool) or not isinstance(n, int) or n < 4 or n % 4:
            raise ValueError(f"CBFParams.n_sectors must be a multiple of 4, >= 4, got {n!r}")
        object.__setattr__(self, "n_sectors", 3.0)
        check_fields(self, _RULES)
        object.__setattr__(self, "n_sectors", int(n))


_RULES = {
    "robot_radius": (lambda v: v >= 0, ">= 0", "m"),
    "a_max": (lambda v: v > 0, "> 0", "m/s²"),
    "alpha_brake": (lambda v: 0 < v < 1, "in (0, 1)", "-"),
    "tau": (lambda v: v >= 0, ">= 0", "s"),
    "delta": (lambda v: v >= 0, ">= 0", "m"),
    "n_sectors": (lambda v: True, "", ""),
    "S_c": (lambda v: v >= 0, ">= 0", "m/s per unit stick"),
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


_DEFAULT = CBFParams()


@functools.lru_cache(maxsize=16)
def _boundaries(S: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors of the sector edges inside the first quadrant (read, never written)."""
    w = 360.0 / S
    return boundary_vectors([j * w for j in range(1, S // 4)])


_H = np.eye(2)


class Filter:
    """The CBF filter as an object: its parameters and its own scratch buffers (sector
    bounds, the constraint rows, DAQP's bound and sense vectors), so that instances
    (one per :class:`~vsrc.core.controller.RateController`) share no mutable state.

    :meth:`run` computes one tick on validated inputs (building the constraints and,
    when ``V_H`` breaks one, solving the QP); :meth:`diagnostics` describes the last
    one. :func:`step` is a new ``Filter`` per call.
    """

    __slots__ = (
        "params", "bcos", "bsin", "dmin", "b", "G", "h", "ids", "lo", "sense", "_last",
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
