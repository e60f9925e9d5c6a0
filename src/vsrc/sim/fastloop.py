"""The simulator's pieces compiled, for a trial loop that runs without Python.

:func:`vsrc.sim.trial.run_trial` flies a trial in compiled code when its pilot offers
a compiled loop (the :class:`CompiledPilot` protocol; the synthetic pilot's is
:func:`vsrc.pilots.fastloop.fly`) and the law is a built-in
:class:`~vsrc.core.controller.RateController`; everything else (custom pilots, the
replay pilot, the app) goes through the Python :class:`~vsrc.sim.trial.Flight`
stepper. This module holds what such a loop needs from the simulator, each a
line-by-line transcription of its Python original with the same floating-point
operations in the same order and the same draws from the same generators:
``Lidar.scan`` (:func:`scan`), the rate limiter and fail-safe of
``RateController.step_into`` (:func:`limit`, :func:`fail_safe`), and the distance to
the walls behind ``contact`` and ``clearance`` (:func:`nearest_distance`, which both
paths use). ``tests/sim/test_fastloop.py`` pins that the two paths agree to the bit.

(Why the loop is not here: numba caches a compiled function only when the functions
it calls are globals; a pilot passed in as an argument, or captured by a closure, is
compiled anew in every process, ~2 s. So each compiled pilot owns its loop.)
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numba import njit

from vsrc.core import _kernels as K
from vsrc.sim.lidar import _cast

__all__ = [
    "CompiledPilot",
    "STATUS_CODES",
    "fail_safe",
    "limit",
    "nearest_distance",
    "scan",
]

STATUS_CODES = ("ok", "override", "stale-data", "invalid-input", "internal-error")
"""The controller status of a logged tick, by code (the values of ``Status``)."""
OK_CODE, STALE_CODE = 0, 2


class CompiledPilot(Protocol):
    """A pilot that can fly a whole trial in compiled code.

    ``compiled_fly(state, rng, *loop_args) -> (n_rows, n_ticks, completed)`` is a
    numba-compiled trial loop with the arguments of
    :func:`vsrc.pilots.fastloop.fly` after its first two; ``state`` is what the
    pilot's tick reads and updates and ``rng`` the trial's generator (both valid after
    ``reset``). Its Python ``act`` must run the same tick on the same state, so that
    the two paths fly the same trial.
    """

    compiled_fly: object
    state: object
    rng: object


@njit(cache=True)
def nearest_distance(points, segs):
    """Distance [m] from each point (N, 2) to the nearest segment (S, 4) ``ax, ay, bx, by``.

    ``vsrc.sim.geometry.distance_to_segments`` in one pass, with the same arithmetic
    element by element (a test ties the two); inf without segments.
    """
    n = points.shape[0]
    out = np.full(n, np.inf)
    ns = segs.shape[0]
    if ns == 0:
        return out
    ax = segs[:, 0].copy()
    ay = segs[:, 1].copy()
    dx = segs[:, 2] - ax
    dy = segs[:, 3] - ay
    dd = np.maximum(dx * dx + dy * dy, 1e-300)
    for i in range(n):
        qx = points[i, 0]
        qy = points[i, 1]
        best = np.inf
        for j in range(ns):
            wx = qx - ax[j]
            wy = qy - ay[j]
            t = min(max((wx * dx[j] + wy * dy[j]) / dd[j], 0.0), 1.0)
            ex = wx - t * dx[j]
            ey = wy - t * dy[j]
            d2 = ex * ex + ey * ey
            if d2 < best:
                best = d2
        out[i] = math.sqrt(best)
    return out


@njit(cache=True)
def scan(px, py, segs, cos, sin, max_range, noise, dropout, rng):
    """``Lidar.scan`` transcribed: the returns seen from (px, py) as world points."""
    r = _cast(px, py, cos, sin, segs, max_range)
    n = r.shape[0]
    seen = np.empty(n, dtype=np.bool_)
    for b in range(n):
        seen[b] = math.isfinite(r[b])
    if dropout > 0:
        u = rng.random(n)
        for b in range(n):
            seen[b] = seen[b] and u[b] >= dropout
    idx = np.flatnonzero(seen)
    rs = r[idx]
    if noise > 0:
        rs = rs + rng.normal(0.0, noise, rs.shape[0])
    keep = np.flatnonzero((rs > 0) & (rs <= max_range))
    out = np.empty((keep.shape[0], 2))
    for m in range(keep.shape[0]):
        b = idx[keep[m]]
        out[m, 0] = px + rs[keep[m]] * cos[b]
        out[m, 1] = py + rs[keep[m]] * sin[b]
    return out


@njit(cache=True)
def fail_safe(out):
    """``vsrc.core.controller.fail_safe`` transcribed: zero command, full risk."""
    out[:] = 0.0
    out[K.RISK] = 1.0
    out[K.RISK_X] = 1.0
    out[K.RISK_Y] = 1.0
    out[K.XAX] = 1.0
    out[K.YAX + 1] = 1.0
    out[K.QSTAR] = np.nan
    out[K.QSTAR + 1] = np.nan
    out[K.LIMIT] = 1.0


@njit(cache=True)
def limit(out, stick_x, stick_y, S_c, P_c, sigma, rise):
    """``RateController._limit`` transcribed; returns the limiter's new scale."""
    px = min(max(stick_x, -1.0), 1.0)
    py = min(max(stick_y, -1.0), 1.0)
    p_norm = math.sqrt(px * px + py * py)
    h = S_c * min(1.0, p_norm / P_c) * p_norm  # |V_H|
    law = math.sqrt(out[K.VX] * out[K.VX] + out[K.VY] * out[K.VY])
    sigma_law = min(1.0, law / h) if h > 0.0 else 1.0
    sigma = min(sigma_law, sigma + rise)
    if sigma < sigma_law:
        factor = sigma / sigma_law
        out[K.VX] *= factor
        out[K.VY] *= factor
        out[K.SCALE_X] *= factor
        out[K.SCALE_Y] *= factor
        out[K.LIMIT] = factor
    return sigma
