r"""vsrc's velocity-level CBF filter ("CBF") in 3D: the same barrier per point, in ℝ³.

The barrier of :mod:`vsrc.baselines.cbf` is dimension-free. For an obstacle point ``q``
with ``d = |q − p| − R``, ``n̂ = (q − p)/|q − p|`` and ``v_n = v·n̂``, the condition on
the velocity command ``u`` is

    n̂·u ≤ b(q) = sqrt(2·a_b·max(0, d − τ·max(v_n, 0) − δ)),

the safety-filter QP (Ames et al. 2019) ``min ½|u|² − V_Hᵀu`` over these half-spaces;
the argument for its safety (the closing speed toward each point stays below the speed
from which ``a_b`` stops within ``d``, the tick's lag and the Euler step covered by
``τ·v_n⁺`` and ``δ``) does not use the dimension. What is 2D in :mod:`~vsrc.baselines.cbf`
is its reduction of the points to 16 angular sectors with three rows each (a lemma on
arcs of the circle) and its closed-form solver :func:`~vsrc.baselines.cbf.qp2`. The 3D
form keeps the barrier and drops the reduction: **one row per point**, each with its own
direction and its own lag ``τ·(v·n̂)⁺`` (no sector bound to prove: the constraint set is
exactly the barrier's), the rows with ``b(q) ≥ |V_H|`` dropped (they cannot bind: the
projection onto a convex set containing 0 has ``|u*| ≤ |V_H|``; the proof of the 2D
module), and the QP solved by DAQP (``daqp.solve``, the 2D module's reference solver,
its primal tolerance 1e-6 m/s), a dual active-set method fit for the thousands of rows
a dense 3D map gives (0.1 ms for 4,000 rows, measured on the shaft world). ``V_H`` that
meets every row is returned as it is; a point at the robot's centre (no direction)
gives a zero command (reason ``contact``); DAQP failing (it cannot: ``u = 0`` is
feasible) gives zero (``solver-failed``). ``CBFParams.n_sectors`` and ``solver`` are
the 2D reduction's and are not read in 3D.

Because the 2D filter's rows are a conservative subset-cover of the per-point
constraints, the 3D form with every z equal is *not* the 2D filter: it is the exact
per-point filter, never more restrictive (its command is at least as close to
``V_H`` as the 2D command, which is feasible for it; tested), and its z is 0.
"""

from __future__ import annotations

import math

import daqp
import numpy as np
from numba import njit

from vsrc.baselines._common import Diagnostics, prepare3, speed_scale3
from vsrc.baselines.cbf import CBFParams

__all__ = ["Filter3D", "rows3", "step3"]

_NONE = np.zeros(0)  # no nearest point


@njit(cache=True, error_model="numpy")
def rows3(G, h, p, v, pts, R, a_b, tau, delta, U):
    """The per-point rows ``n̂·u ≤ b(q)`` with ``b(q) < U`` into ``G`` (N, 3), ``h`` (N,);
    returns ``(m, contact, nearest)``: their number, whether a point lies at the centre,
    and the index of the point of least clearance (−1: none; NaN points skipped)."""
    m = 0
    contact = False
    nearest = -1
    dmin = math.inf
    for i in range(pts.shape[0]):
        dx = pts[i, 0] - p[0]
        dy = pts[i, 1] - p[1]
        dz = pts[i, 2] - p[2]
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if not (r < math.inf):
            continue
        if r == 0.0:
            contact = True
            continue
        d = r - R
        if d < dmin:
            dmin = d
            nearest = i
        nx = dx / r
        ny = dy / r
        nz = dz / r
        vn = max(v[0] * nx + v[1] * ny + v[2] * nz, 0.0)
        b = math.sqrt(2.0 * a_b * max(0.0, d - tau * vn - delta))
        if b < U:
            G[m, 0] = nx
            G[m, 1] = ny
            G[m, 2] = nz
            h[m] = b
            m += 1
    return m, contact, nearest


class Filter3D:
    """The CBF filter in 3D (module docstring): its parameters and scratch rows (grown to
    the largest scan seen); no memory across ticks."""

    __slots__ = ("params", "G", "h", "lo", "sense", "_p", "_v", "_last")

    def __init__(self, params: CBFParams | None = None):
        p = CBFParams() if params is None else params
        if not isinstance(p, CBFParams):
            raise ValueError(f"params must be a CBFParams, got {type(p).__name__}")
        self.params = p
        self._grow(64)
        self._p = np.zeros(3)
        self._v = np.zeros(3)
        self._last: tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0, "zero-stick", [], _NONE)

    def _grow(self, n: int) -> None:
        self.G = np.empty((n, 3))
        self.h = np.empty(n)
        self.lo = np.full(n, -1e30)
        self.sense = np.zeros(n, dtype=np.intc)

    def reset(self) -> None:
        """Nothing to forget: the filter has no memory across ticks."""

    def run(self, stick, position, velocity, q, data_age=0.0):
        """One tick on checked inputs (3-tuples, ``q`` a float64 (N, 3) array):
        ``(command (3-tuple) [m/s], Diagnostics.scale)``."""
        p = self.params
        vh = (p.S_c * stick[0], p.S_c * stick[1], p.S_c * stick[2])
        U = math.sqrt(vh[0] * vh[0] + vh[1] * vh[1] + vh[2] * vh[2])
        n = q.shape[0]
        if self.G.shape[0] < n:
            self._grow(n + n // 4)
        for j in range(3):
            self._p[j] = position[j]
            self._v[j] = velocity[j]
        G, h = self.G, self.h
        m, contact, nearest = rows3(G, h, self._p, self._v, q, p.robot_radius,
                                    p.alpha_brake * p.a_max, p.tau, p.delta, U)  # fmt: skip
        active: list[int] = []
        cmd = (0.0, 0.0, 0.0)
        if U == 0.0:
            reason = "zero-stick"
        elif contact:
            reason = "contact"
        elif m == 0 or bool(np.all(G[:m] @ np.asarray(vh) <= h[:m])):
            cmd, reason = vh, "free"
        else:
            x, _f, flag, info = daqp.solve(np.eye(3), -np.asarray(vh), G[:m], h[:m],
                                           self.lo[:m], self.sense[:m])  # fmt: skip
            if flag < 1:
                reason = "solver-failed"
            else:
                u = np.asarray(x, dtype=np.float64)
                cmd = (float(u[0]), float(u[1]), float(u[2]))
                reason = "barrier"
                lam = np.asarray(info.get("lam", np.zeros(m)))
                active = [int(i) for i in np.nonzero(lam[:m] > 0.0)[0]]
        near = q[nearest].copy() if nearest >= 0 else _NONE
        self._last = (cmd, vh, m, reason, active, near)
        return cmd, speed_scale3(cmd, vh)

    def diagnostics(self) -> Diagnostics:
        """The :class:`Diagnostics` of the last :meth:`run`: the limiting point is the
        nearest one (clearance ``d``) when the barrier acted."""
        cmd, vh, m, reason, active, near = self._last
        ldist, ldir = math.inf, (0.0, 0.0, 0.0)
        if reason == "barrier" and near.shape == (3,):
            e = near - self._p
            r = float(np.linalg.norm(e))
            if r > 0.0:
                ldist, ldir = r, (float(e[0] / r), float(e[1] / r), float(e[2] / r))
        return Diagnostics(
            scale=speed_scale3(cmd, vh),
            limiting_distance=ldist,
            limiting_direction=ldir,
            reason=reason,
            extra={"n_constraints": int(m), "active": active},
        )


def step3(stick, position, velocity, points, params: CBFParams | None = None):
    """One tick of the CBF filter in 3D: ``(command [m/s], Diagnostics)``.

    Examples
    --------
    The 2D example turned on its side: a ceiling 0.5 m above, at rest, stick up: the
    bound is ``sqrt(2·17.5·(0.3 − 0.005))`` = 3.2133 m/s:

    >>> ceiling = [(x / 10, y / 10, 0.5) for x in range(-30, 31) for y in range(-30, 31)]
    >>> cmd, diag = step3((0, 0, 1), (0, 0, 0), (0, 0, 0), ceiling)
    >>> round(float(cmd[2]) - math.sqrt(2 * 17.5 * 0.295), 6), diag.reason
    (0.0, 'barrier')
    """
    f = Filter3D(params)
    cmd, _ = f.run(*prepare3(stick, position, velocity, points))
    return np.array(cmd), f.diagnostics()
