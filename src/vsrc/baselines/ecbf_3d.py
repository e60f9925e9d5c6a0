"""The published exponential CBF at acceleration level ("CBF-ECBF") in 3D.

The construction of :mod:`vsrc.baselines.ecbf` is dimension-free: Xu & Sreenath's
barrier ``h = sqrt(2·a_b·(d − D_s)) + ḋ`` per obstacle, its condition ``ḣ + γh ≥ 0``
a half-space in the acceleration ``a``, the QP ``min |a − a_des|²`` over those
half-spaces, the plant's bound ``|a| ≤ a_max`` and the tick's integration ``u = v + a·dt``
— every one of them holds with vectors in ℝ³ as written (``Δp = p̂ − q``, ``n̂ = Δp/d``,
``ḋ = n̂·v``, the row ``−n̂·a ≤ γh + a_b·ḋ/s``; the plane through ``q``, no curvature
term, as in 2D). What the 2D filter adds is its reduction of a scan to obstacles: the
nearest point of each of ``n_sectors`` azimuth sectors. In 3D the directions are cells
of azimuth sector × elevation band: ``n_sectors`` sectors as in 2D (the same bin rule,
on the horizontal part of ``q − p̂``) and ``n_elevation`` bands of ``180/n_elevation``
degrees (an odd number, so that one band is centred on the horizontal; a point straight
above or below the robot falls in the top or bottom band, sector 0). The nearest point
of each non-empty cell is an obstacle (ties: the lexicographically smallest point).
The QP in three variables is solved exactly by :func:`vsrc.baselines._qp3.qp3` (the
closed form :func:`~vsrc.baselines.cbf.qp2` extended; tested against DAQP); no feasible
acceleration: brake at ``a_max`` along ``−v`` (reason ``infeasible``).

With every z equal (points, position, velocity) and ``stick_z`` 0, every point lies in
the centre band, the cells are the 2D sectors, the rows are the 2D rows with z = 0, and
the command is the 2D filter's to rounding (tested to 1e-12); its z is 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from vsrc.baselines._common import Diagnostics, check_fields, prepare3, quadrant_bin, speed_scale3
from vsrc.baselines._qp3 import feasible3, qp3
from vsrc.baselines.cbf import _boundaries
from vsrc.baselines.ecbf import _REASONS, ECBFParams
from vsrc.baselines.ecbf import _RULES as _RULES2

__all__ = ["ECBFParams3D", "Filter3D", "elevation_boundaries", "step3"]


@dataclass(frozen=True, slots=True)
class ECBFParams3D(ECBFParams):
    """:class:`~vsrc.baselines.ECBFParams` and the 3D cells' elevation bands.

    Parameters
    ----------
    n_elevation : int
        Elevation bands of ``180/n_elevation`` degrees, odd, >= 1 (7: 25.7°, about the
        2D sectors' 22.5°; 1: one band, cells by azimuth alone).
    """

    n_elevation: int = 7

    def __post_init__(self) -> None:
        n = self.n_sectors
        if isinstance(n, bool) or not isinstance(n, int) or n < 4 or n % 4:
            raise ValueError(f"ECBFParams3D.n_sectors must be a multiple of 4, >= 4, got {n!r}")
        e = self.n_elevation
        if isinstance(e, bool) or not isinstance(e, int) or e < 1 or e % 2 == 0:
            raise ValueError(f"ECBFParams3D.n_elevation must be an odd integer >= 1, got {e!r}")
        object.__setattr__(self, "n_sectors", 4.0)
        object.__setattr__(self, "n_elevation", 1.0)
        check_fields(self, _RULES)
        object.__setattr__(self, "n_sectors", int(n))
        object.__setattr__(self, "n_elevation", int(e))


_RULES = {**_RULES2, "n_elevation": (lambda v: True, "", "")}


def elevation_boundaries(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(cos b, sin b)`` of the ``n − 1`` band boundaries ``b_k = −90° + k·180°/n``: a
    direction of elevation ε lies in band ``#{k : ε ≥ b_k}`` (``dz·cos b ≥ h·sin b``)."""
    b = [math.radians(-90.0 + k * 180.0 / n) for k in range(1, n)]
    return np.array([math.cos(x) for x in b]), np.array([math.sin(x) for x in b])


@njit(cache=True, error_model="numpy")
def kernel3(out, G, h, qx, qy, qz, act, bcos, bsin, ecos, esin, vh, p, v, pts, R, a_max, a_b,
            gamma, delta, tau, dt, max_d):  # fmt: skip
    """One tick: ``out[0:3]`` the velocity command, ``out[3]`` the reason index,
    ``out[4]`` the number of rows, ``out[5:8]`` the acceleration. ``qx, qy, qz`` (cells,)
    receive the cells' obstacles (NaN: none); cell ``band·n_sectors + sector``."""
    C = qx.shape[0]
    S = C // (ecos.shape[0] + 1)
    best = np.empty(C)
    for c in range(C):
        best[c] = math.inf
        qx[c] = np.nan
        qy[c] = np.nan
        qz[c] = np.nan
    ppx = p[0] + tau * v[0]
    ppy = p[1] + tau * v[1]
    ppz = p[2] + tau * v[2]
    for i in range(pts.shape[0]):
        dx = pts[i, 0] - ppx
        dy = pts[i, 1] - ppy
        dz = pts[i, 2] - ppz
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if not (r < max_d) or r == 0.0:  # NaN, too far, or at the centre: not an obstacle
            continue
        q, c = quadrant_bin(dx, dy, bcos, bsin)
        hz = math.sqrt(dx * dx + dy * dy)
        band = 0
        for j in range(ecos.shape[0]):
            band += dz * ecos[j] >= hz * esin[j]
        k = band * S + q * (S // 4) + c
        if r < best[k] or (
            r == best[k]
            and (pts[i, 0] < qx[k] or (pts[i, 0] == qx[k] and (pts[i, 1] < qy[k] or (
                pts[i, 1] == qy[k] and pts[i, 2] < qz[k]))))
        ):  # ties: the lexicographically smallest point  # fmt: skip
            best[k] = r
            qx[k] = pts[i, 0]
            qy[k] = pts[i, 1]
            qz[k] = pts[i, 2]
    ax = (vh[0] - v[0]) / dt
    ay = (vh[1] - v[1]) / dt
    az = (vh[2] - v[2]) / dt
    an = math.sqrt(ax * ax + ay * ay + az * az)
    if an > a_max:
        ax *= a_max / an
        ay *= a_max / an
        az *= a_max / an
    m = 0
    Ds = R + delta
    for k in range(C):
        if not (best[k] < math.inf):
            continue
        d = best[k]
        nx = (ppx - qx[k]) / d
        ny = (ppy - qy[k]) / d
        nz = (ppz - qz[k]) / d
        dd = nx * v[0] + ny * v[1] + nz * v[2]
        s = math.sqrt(2.0 * a_b * max(d - Ds, 1e-6))
        hb = s + dd
        G[m, 0] = -nx
        G[m, 1] = -ny
        G[m, 2] = -nz
        h[m] = gamma * hb + a_b * dd / s
        m += 1
    reason = 0
    zero_vh = vh[0] == 0.0 and vh[1] == 0.0 and vh[2] == 0.0
    if zero_vh and m == 0:
        reason = 3
    ux, uy, uz, n_act = qp3(G, h, m, ax, ay, az, act)
    if n_act > 0:
        reason = 1
    if m > 0 and not feasible3(G, h, m, ux, uy, uz, 1e-9):
        sp = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        lim = min(a_max, sp / dt)
        ux = -v[0] / sp * lim if sp > 0.0 else 0.0
        uy = -v[1] / sp * lim if sp > 0.0 else 0.0
        uz = -v[2] / sp * lim if sp > 0.0 else 0.0
        reason = 2
    un = math.sqrt(ux * ux + uy * uy + uz * uz)
    if un > a_max:
        ux *= a_max / un
        uy *= a_max / un
        uz *= a_max / un
    if reason == 0 or reason == 3:
        cx, cy, cz = vh[0], vh[1], vh[2]
    else:
        cx = v[0] + ux * dt
        cy = v[1] + uy * dt
        cz = v[2] + uz * dt
    if zero_vh and reason == 0:
        reason = 3
    out[0] = cx
    out[1] = cy
    out[2] = cz
    out[3] = reason
    out[4] = m
    out[5] = ux
    out[6] = uy
    out[7] = uz


class Filter3D:
    """The exponential CBF in 3D (module docstring): parameters and scratch buffers;
    no memory across ticks."""

    __slots__ = ("params", "bcos", "bsin", "ecos", "esin", "G", "h", "qx", "qy", "qz", "act",
                 "out", "_vh", "_p", "_v")  # fmt: skip

    def __init__(self, params: ECBFParams | None = None):
        p = ECBFParams3D() if params is None else params
        if not isinstance(p, ECBFParams):
            raise ValueError(f"params must be an ECBFParams3D (or ECBFParams), got "
                             f"{type(p).__name__}")  # fmt: skip
        if not isinstance(p, ECBFParams3D):
            from dataclasses import fields

            p = ECBFParams3D(**{f.name: getattr(p, f.name) for f in fields(ECBFParams)})
        self.params: ECBFParams3D = p
        S, E = p.n_sectors, p.n_elevation
        self.bcos, self.bsin = _boundaries(S)
        self.ecos, self.esin = elevation_boundaries(E)
        self.G = np.empty((S * E, 3))
        self.h = np.empty(S * E)
        self.qx = np.empty(S * E)
        self.qy = np.empty(S * E)
        self.qz = np.empty(S * E)
        self.act = np.zeros(3, dtype=np.int64)
        self.out = np.zeros(8)
        self._vh = np.zeros(3)
        self._p = np.zeros(3)
        self._v = np.zeros(3)

    def reset(self) -> None:
        """Nothing to forget (the filter reads the measured velocity)."""

    def run(self, stick, position, velocity, q, data_age=0.0):
        """One tick on checked inputs (3-tuples, ``q`` a float64 (N, 3) array):
        ``(command (3-tuple) [m/s], Diagnostics.scale)``."""
        p = self.params
        for j in range(3):
            self._vh[j] = p.S_c * stick[j]
            self._p[j] = position[j]
            self._v[j] = velocity[j]
        kernel3(self.out, self.G, self.h, self.qx, self.qy, self.qz, self.act, self.bcos,
                self.bsin, self.ecos, self.esin, self._vh, self._p, self._v, q,
                p.robot_radius, p.a_max, p.alpha_brake * p.a_max, p.gamma, p.delta, p.tau,
                p.dt, p.sensor_max_distance)  # fmt: skip
        cmd = (float(self.out[0]), float(self.out[1]), float(self.out[2]))
        return cmd, speed_scale3(cmd, self._vh)

    def diagnostics(self) -> Diagnostics:
        """The :class:`Diagnostics` of the last :meth:`run`."""
        out = self.out
        return Diagnostics(
            scale=speed_scale3(out[:3], self._vh),
            reason=_REASONS[int(out[3])],
            extra={
                "n_constraints": int(out[4]),
                "acceleration": (float(out[5]), float(out[6]), float(out[7])),
                "obstacles": np.column_stack([self.qx, self.qy, self.qz]).copy(),
            },
        )


def step3(stick, position, velocity, points, params: ECBFParams | None = None):
    """One tick of the exponential CBF in 3D: ``(command [m/s], Diagnostics)``.

    Examples
    --------
    The 2D example turned on its side: a ceiling 0.5 m above at 3 m/s up, the condition
    asks ``a_z ≤ −14.21`` m/s²:

    >>> ceiling = [(x / 100, 0.0, 0.5) for x in range(-300, 301)]
    >>> cmd, diag = step3((0, 0, 1), (0, 0, 0), (0, 0, 3), ceiling, ECBFParams3D(tau=0.0))
    >>> diag.reason, round(diag.extra["acceleration"][2], 2)
    ('barrier', -14.21)
    """
    f = Filter3D(params)
    cmd, _ = f.run(*prepare3(stick, position, velocity, points))
    return np.array(cmd), f.diagnostics()
