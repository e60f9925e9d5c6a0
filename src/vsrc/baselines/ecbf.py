r"""The published exponential control barrier function at acceleration level ("CBF-ECBF").

Sources
-------
A. D. Ames, S. Coogan, M. Egerstedt, G. Notomista, K. Sreenath, P. Tabuada, "Control
barrier functions: theory and applications", ECC 2019 (the safety-filter QP ``min |u −
u_des|²`` s.t. ``ḣ(x, u) ≥ −α(h(x))`` on a control-affine system, here with the linear
class-K function ``α(h) = γ·h``: the exponential CBF condition ``ḣ + γh ≥ 0``); B. Xu and
K. Sreenath, "Safe teleoperation of dynamic UAVs through control barrier functions",
ICRA 2018 (for a double integrator ``ṗ = v, v̇ = a`` with braking acceleration
``a_max``, the barrier of each obstacle ``h = sqrt(2·a_max·(‖Δp‖ − D_s)) + Δpᵀ Δv /
‖Δp‖``, ``Δp = p − p_obs``, imposed on the *acceleration*). No code ships with either
paper; this is a transcription of the formulas. Unlike :mod:`vsrc.baselines.cbf` (vsrc's
own first-order barrier on the velocity command, derived for vsrc's plant), this one is
the published construction: the input is an acceleration and the barrier has the
braking distance built in. When no barrier condition binds, ``V_H`` itself is sent.

How it runs on vsrc's velocity-commanded plant
----------------------------------------------
vsrc's robot takes a velocity command ``u`` and moves its velocity toward it by at most
``a_max·dt`` per tick (``vsrc.sim.dynamics.step_robot``): a double integrator whose
acceleration is ``(u − v)/dt`` limited to ``a_max``. So the filter's input is that
acceleration: the operator's command becomes the acceleration the plant would take
toward ``V_H``, ``a_des = (V_H − v)/dt`` limited to ``|a_des| ≤ a_max``; the QP returns
``a*`` closest to it meeting every barrier condition; ``|a*|`` is limited to ``a_max``
(the plant's bound) and integrated over one tick into the velocity command ``u = v +
a*·dt`` that is sent.

Per obstacle (the nearest point of each of ``n_sectors`` angular sectors, as the other
filters reduce a scan), with ``Δp = p̂ − q``, ``d = |Δp|``, ``n̂ = Δp/d``, ``ḋ = n̂·v``,
``D_s = R + δ``, ``a_b = alpha_brake·a_max`` and ``s = sqrt(2·a_b·(d − D_s))``::

    h    = s + ḋ
    ḣ    = a_b·ḋ/s + n̂·a
    ḣ + γh ≥ 0   ⇔   −n̂·a ≤ γ·h + a_b·ḋ/s,

a half-plane in ``a``. ``ḣ`` is that of the obstacle *plane* through ``q`` normal to
``n̂`` (for which ``d̈ = n̂·a``): the nearest point of a wall is the foot of its
perpendicular, and a wall's distance has no curvature term. The published point
obstacle's ``ḣ`` carries ``+ (|v|² − ḋ²)/d`` (a point moves out of the way of a robot
passing it); on walls sampled as points that term lets the robot accelerate toward a
wall it slides along (``|v|²/d`` = 119 m/s² at 5 m/s and 0.21 m): flown so, the attack
touched walls in 24 of 152 trials on the perfect map. Dropping it is conservative for a
point too (the term is ``≥ 0``): the one change to the published construction.
``p̂ = p + τ·v`` is the position ``τ`` later at the measured velocity (``tau``: the
latency compensation, 0.01 s, one tick, by default; the delay condition of ``make
baselines`` gives it the study's latency). ``d − D_s`` is kept
``≥ 1e-6`` m (at and inside the margin the barrier's root has no slope to offer).

The QP ``min |a − a_des|²`` s.t. the half-planes is a Euclidean projection onto a
polygon, solved exactly by :func:`vsrc.baselines.cbf.qp2`. The half-planes need not
contain ``a = 0`` (the barrier may demand braking), and two obstacles may ask opposite
accelerations: when no feasible point is found the filter brakes at ``a_max`` along
``−v`` (reason ``infeasible``).

What it promises: with the continuous-time double integrator and an exact
solution, ``h ≥ 0`` is forward invariant (the closing speed to each obstacle stays
below the speed from which ``a_b`` stops it at ``D_s``), as long as the QP is feasible
with ``|a| ≤ a_max``; the discretisation (one tick of ``dt``) and the sector reduction
are not covered by the theorem.

Not in the compiled trial loop: :class:`~vsrc.baselines.BaselineController` runs it
through its Python step (``compiled_loop`` False), on every point of the map and scan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from vsrc.baselines._common import (
    Diagnostics,
    check_fields,
    prepare,
    quadrant_bin,
    speed_scale,
)
from vsrc.baselines.cbf import _boundaries, _feasible, qp2

__all__ = ["ECBFParams", "Filter", "step"]

_REASONS = ("free", "barrier", "infeasible", "zero-stick")


@dataclass(frozen=True, slots=True)
class ECBFParams:
    """Parameters of the exponential CBF at acceleration level (module docstring).

    Parameters
    ----------
    robot_radius : float
        Disk radius ``R`` [m] (0.2).
    a_max : float
        The plant's acceleration limit, the bound on the input [m/s²] (35).
    alpha_brake : float
        Fraction of ``a_max`` in the barrier's braking distance, in (0, 1] (0.5, as
        :class:`~vsrc.baselines.CBFParams`: half is left for turning).
    gamma : float
        The exponential rate ``γ`` of ``ḣ + γh ≥ 0`` [1/s] (10).
    delta : float
        Margin added to ``R`` in ``D_s`` [m] (0.005).
    tau : float
        Latency compensation: the barrier is evaluated at ``p + τ·v`` [s] (0.01).
    dt : float
        The plant's tick: the acceleration is integrated over it [s] (0.01).
    n_sectors : int
        Angular sectors whose nearest point is an obstacle, a multiple of 4 (16).
    sensor_max_distance : float
        Points at this distance or farther are not obstacles [m] (8).
    S_c : float
        Stick gain [m/s per unit stick] (5).
    """

    robot_radius: float = 0.2
    a_max: float = 35.0
    alpha_brake: float = 0.5
    gamma: float = 10.0
    delta: float = 0.005
    tau: float = 0.01
    dt: float = 0.01
    n_sectors: int = 16
    sensor_max_distance: float = 8.0
    S_c: float = 5.0

    def __post_init__(self) -> None:
        n = self.n_sectors
        if isinstance(n, bool) or not isinstance(n, int) or n < 4 or n % 4:
            raise ValueError(f"ECBFParams.n_sectors must be a multiple of 4, >= 4, got {n!r}")
        object.__setattr__(self, "n_sectors", 4.0)
        check_fields(self, _RULES)
        object.__setattr__(self, "n_sectors", int(n))


_RULES = {
    "robot_radius": (lambda v: v >= 0, ">= 0", "m"),
    "a_max": (lambda v: v > 0, "> 0", "m/s²"),
    "alpha_brake": (lambda v: 0 < v <= 1, "in (0, 1]", "-"),
    "gamma": (lambda v: v > 0, "> 0", "1/s"),
    "delta": (lambda v: v >= 0, ">= 0", "m"),
    "tau": (lambda v: v >= 0, ">= 0", "s"),
    "dt": (lambda v: v > 0, "> 0", "s"),
    "n_sectors": (lambda v: True, "", ""),
    "sensor_max_distance": (lambda v: v > 0, "> 0", "m"),
    "S_c": (lambda v: v >= 0, ">= 0", "m/s per unit stick"),
}


@njit(cache=True, error_model="numpy")
def kernel(out, G, h, qx, qy, act, bcos, bsin, vhx, vhy, px, py, vx, vy, pts, R, a_max, a_b,
           gamma, delta, tau, dt, max_d):  # fmt: skip
    """One tick: writes ``out[0:2]`` the velocity command, ``out[2]`` the reason index,
    ``out[3]`` the number of rows, ``out[4:6]`` the acceleration; returns the command.
    ``qx, qy`` (S,) receive the sectors' obstacles (NaN: none)."""
    S = qx.shape[0]
    best = np.empty(S)
    for k in range(S):
        best[k] = math.inf
        qx[k] = np.nan
        qy[k] = np.nan
    ppx = px + tau * vx
    ppy = py + tau * vy
    for i in range(pts.shape[0]):
        dx = pts[i, 0] - ppx
        dy = pts[i, 1] - ppy
        r = math.sqrt(dx * dx + dy * dy)
        if not (r < max_d) or r == 0.0:  # NaN, too far, or at the centre: not an obstacle
            continue
        q, c = quadrant_bin(dx, dy, bcos, bsin)
        k = q * (S // 4) + c
        if r < best[k] or (
            r == best[k] and (pts[i, 0] < qx[k] or (pts[i, 0] == qx[k] and pts[i, 1] < qy[k]))
        ):  # ties: the lexicographically smallest point
            best[k] = r
            qx[k] = pts[i, 0]
            qy[k] = pts[i, 1]
    # a_des: the plant's own acceleration toward V_H
    ax = (vhx - vx) / dt
    ay = (vhy - vy) / dt
    an = math.sqrt(ax * ax + ay * ay)
    if an > a_max:
        ax *= a_max / an
        ay *= a_max / an
    m = 0
    vv = vx * vx + vy * vy
    Ds = R + delta
    for k in range(S):
        if not (best[k] < math.inf):
            continue
        d = best[k]
        nx = (ppx - qx[k]) / d  # from the obstacle to the robot
        ny = (ppy - qy[k]) / d
        dd = nx * vx + ny * vy  # ḋ
        s = math.sqrt(2.0 * a_b * max(d - Ds, 1e-6))
        hb = s + dd
        G[m, 0] = -nx
        G[m, 1] = -ny
        h[m] = gamma * hb + a_b * dd / s  # the plane through q (no curvature term)
        m += 1
    reason = 0
    if vhx == 0.0 and vhy == 0.0 and m == 0:
        reason = 3
    ux, uy, n_act = qp2(G, h, m, ax, ay, act)
    if n_act > 0:
        reason = 1
    if m > 0 and not _feasible(G, h, m, ux, uy, 1e-9):
        sp = math.sqrt(vv)  # no feasible acceleration: brake along −v
        lim = min(a_max, sp / dt)
        ux = -vx / sp * lim if sp > 0.0 else 0.0
        uy = -vy / sp * lim if sp > 0.0 else 0.0
        reason = 2
    un = math.sqrt(ux * ux + uy * uy)
    if un > a_max:  # the plant's bound
        ux *= a_max / un
        uy *= a_max / un
    if reason == 0 or reason == 3:  # a_des itself: send V_H (the plant takes a_des to it)
        cx = vhx
        cy = vhy
    else:
        cx = vx + ux * dt
        cy = vy + uy * dt
    if vhx == 0.0 and vhy == 0.0 and reason == 0:
        reason = 3
    out[0] = cx
    out[1] = cy
    out[2] = reason
    out[3] = m
    out[4] = ux
    out[5] = uy
    return cx, cy


_DEFAULT = ECBFParams()


class Filter:
    """The exponential CBF as an object: its parameters and scratch buffers (rows, the
    sectors' obstacles, the QP's active set). No memory across ticks (it reads the
    measured velocity). :meth:`run` computes one tick on validated inputs,
    :meth:`diagnostics` describes the last one; :func:`step` is a new ``Filter``."""

    __slots__ = ("params", "bcos", "bsin", "G", "h", "qx", "qy", "act", "out", "_vh")

    def __init__(self, params: ECBFParams | None = None):
        p = _DEFAULT if params is None else params
        if not isinstance(p, ECBFParams):
            raise ValueError(f"params must be an ECBFParams, got {type(p).__name__}")
        self.params = p
        S = p.n_sectors
        self.bcos, self.bsin = _boundaries(S)
        self.G = np.empty((S, 2))
        self.h = np.empty(S)
        self.qx = np.empty(S)
        self.qy = np.empty(S)
        self.act = np.zeros(2, dtype=np.int64)
        self.out = np.zeros(6)
        self._vh = (0.0, 0.0)

    def run(self, sx, sy, px, py, vx, vy, q) -> tuple[float, float, float]:
        """One tick on checked inputs (stick clipped to [-1, 1], floats, ``q`` a float64
        (N, 2) array): the command [m/s] and ``Diagnostics.scale``."""
        p = self.params
        vhx, vhy = p.S_c * sx, p.S_c * sy
        self._vh = (vhx, vhy)
        cx, cy = kernel(self.out, self.G, self.h, self.qx, self.qy, self.act, self.bcos,
                        self.bsin, vhx, vhy, px, py, vx, vy, q, p.robot_radius, p.a_max,
                        p.alpha_brake * p.a_max, p.gamma, p.delta, p.tau, p.dt,
                        p.sensor_max_distance)  # fmt: skip
        return cx, cy, speed_scale(cx, cy, vhx, vhy)

    def diagnostics(self) -> Diagnostics:
        """The :class:`Diagnostics` of the last :meth:`run`."""
        out = self.out
        vhx, vhy = self._vh
        return Diagnostics(
            scale=speed_scale(float(out[0]), float(out[1]), vhx, vhy),
            reason=_REASONS[int(out[2])],
            extra={
                "n_constraints": int(out[3]),
                "acceleration": (float(out[4]), float(out[5])),
                "obstacles": np.column_stack([self.qx, self.qy]).copy(),
            },
        )


def step(stick, position, velocity, points, params: ECBFParams | None = None):
    """One tick of the exponential CBF: ``(command [m/s, world], Diagnostics)``.

    Examples
    --------
    Free space: no barrier acts, the plant's own acceleration ``a_des`` toward ``V_H``
    is kept, and ``V_H`` itself is sent (the plant takes exactly ``a_des`` toward it).
    A wall 0.5 m ahead at 3 m/s toward it: ``d − D_s`` = 0.295 m, ``s = sqrt(35·0.295)``
    = 3.213 m/s, ``ḋ = −3``, ``h = 0.213``; the condition asks ``a_x ≤ 10·0.213 −
    17.5·3/3.213`` = −14.21 m/s²:

    >>> cmd, diag = step((1, 0), (0, 0), (0, 0), [])
    >>> cmd.tolist(), diag.reason
    ([5.0, 0.0], 'free')
    >>> wall = [(0.5, y / 100) for y in range(-300, 301)]
    >>> p = ECBFParams(tau=0.0)
    >>> cmd, diag = step((1, 0), (0, 0), (3, 0), wall, p)
    >>> diag.reason, round(diag.extra["acceleration"][0], 2)
    ('barrier', -14.21)
    """
    f = Filter(params)
    cx, cy, _ = f.run(*prepare(stick, position, velocity, points))
    return np.array([cx, cy]), f.diagnostics()
