"""The whole trial compiled: pilot, safety filter, sensor, dynamics, rules and log.

:func:`vsrc.sim.trial.run_trial` flies a trial here when its pilot offers a compiled
tick (the :class:`CompiledPilot` protocol, which the synthetic pilot implements) and
the law is a built-in :class:`~vsrc.core.controller.RateController`; everything else
(custom pilots, the replay pilot, the app) goes through the Python
:class:`~vsrc.sim.trial.Flight` stepper. Both paths are the same trial: the same
pilot arithmetic (one compiled implementation, :mod:`vsrc.pilots._kernel`), the same
law kernel (:func:`vsrc.core._kernels.evaluate`), and here a line-by-line
transcription of ``Flight.tick``, ``RateController.step_into`` (clock, scan,
stale-data stop, rate limiter), ``Lidar.scan`` and ``step_robot``, with the same
floating-point operations in the same order and the same draws from the same
generators. ``tests/sim/test_fastloop.py`` pins that they agree to the bit.

One call of :func:`fly` runs up to ``n_ticks`` ticks and fills preallocated column
arrays; there is no Python in the loop.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numba import njit

from vsrc.core import _kernels as K
from vsrc.sim.lidar import _cast

__all__ = ["CompiledPilot", "N_FLOAT_COLUMNS", "STATUS_CODES", "fly", "nearest_distance"]

N_FLOAT_COLUMNS = 14
"""Float columns of a row: t, x, y, vx, vy, stick_x, stick_y and the kernel's seven
logged slots (see ``vsrc.sim.trial``)."""

STATUS_CODES = ("ok", "override", "stale-data", "invalid-input", "internal-error")
"""The controller status of a logged tick, by code (the values of ``Status``)."""
_OK, _STALE = 0, 2


class CompiledPilot(Protocol):
    """A pilot whose tick can run inside the compiled loop.

    ``compiled_step(t, px, py, vx, vy, target, state, rng) -> (stick_x, stick_y,
    button)`` is a numba-compiled function, ``state`` what it reads and updates and
    ``rng`` the trial's generator (both valid after ``reset``). Its Python ``act``
    must be the same function on the same state, so that the two paths fly the same
    trial.
    """

    compiled_step: object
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
def _scan(px, py, segs, cos, sin, max_range, noise, dropout, rng):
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
def _fail_safe(out):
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
def _limit(out, stick_x, stick_y, S_c, P_c, sigma, rise):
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


@njit(cache=True)
def fly(
    pilot_step, pilot_state, pilot_rng, code, kp, gpts, gidx, gstart, gbox, gx0, gy0, gh, gnx, gny,
    scale_rate, max_data_age, ctl_dt, start, centers, radii, lidar, segs, cos, sin,
    max_range, noise, dropout, period, sensor_rng, a_max, n_ticks,
    rows, targets, buttons, statuses,
):  # fmt: skip
    """Fly up to ``n_ticks`` ticks; return ``(n_rows, k, completed)``.

    ``pilot_step(t, px, py, vx, vy, target, pilot_state, pilot_rng)`` is the pilot's
    compiled tick (:class:`CompiledPilot`).
    ``code`` and ``kp`` are the law's kernel code and parameters, ``gpts … gny`` the
    static map's index (``GridIndex.args``), ``scale_rate`` and ``max_data_age`` the
    controller's (negative: none), ``ctl_dt`` its ``dt``. ``start`` (2,) [m],
    ``centers`` (T, 2) [m], ``radii`` (T,) [m]. With ``lidar`` true a scan is taken
    every ``period`` ticks from ``segs`` (the walls' segments) with the beams'
    ``cos``/``sin``, ``max_range`` [m], ``noise`` [m], ``dropout`` and ``sensor_rng``.
    ``rows`` (n_ticks, 14), ``targets``, ``buttons``, ``statuses`` (n_ticks,) receive
    the log; ``k`` is the number of ticks simulated.
    """
    S_c, P_c, R, kp_a_max, d_c, s_d, latency = kp
    px = start[0]
    py = start[1]
    vx = 0.0
    vy = 0.0
    target = 0
    n_targets = centers.shape[0]
    started = False
    completed = False
    k0 = 0
    was_down = False
    pending = False  # a scan taken and not yet handed to the controller
    pend = np.zeros((0, 2))
    held = np.zeros((0, 2))  # the controller's held scan
    stamp = 0.0  # the latest scan's time [s]
    held_time = 0.0  # the controller's held scan's time
    has_held = False
    now = 0.0
    has_now = False
    sigma = 1.0
    out = np.empty(K.N_OUT)
    n = 0
    limit = a_max * 0.01
    k = 0
    while k < n_ticks:
        t = k * 0.01
        kk = k
        k += 1
        if lidar and kk % period == 0:
            pend = _scan(px, py, segs, cos, sin, max_range, noise, dropout, sensor_rng)
            pending = True
            stamp = kk * 0.01
        sx, sy, button = pilot_step(t, px, py, vx, vy, target, pilot_state, pilot_rng)
        if not started:
            if sx == 0 and sy == 0:
                was_down = button
                continue
            started = True
            k0 = kk
        # The controller's step (RateController.step_into with override off).
        elapsed = t - now if has_now else ctl_dt
        now = t
        has_now = True
        if pending:
            held = pend.copy()
            held_time = stamp
            has_held = True
            pending = False
        status = _OK
        if max_data_age >= 0.0 and (not has_held or now - held_time > max_data_age):
            _fail_safe(out)
            status = _STALE
        else:
            K.evaluate(out, code, sx, sy, px, py, vx, vy, S_c, P_c, R, kp_a_max, d_c, s_d,
                       latency, held, gpts, gidx, gstart, gbox, gx0, gy0, gh, gnx, gny)  # fmt: skip
            if scale_rate >= 0.0:
                sigma = _limit(out, sx, sy, S_c, P_c, sigma, scale_rate * elapsed)
        # The log row: the state at the start of the tick, the stick, the law's output.
        rows[n, 0] = (kk - k0) * 0.01
        rows[n, 1] = px
        rows[n, 2] = py
        rows[n, 3] = vx
        rows[n, 4] = vy
        rows[n, 5] = sx
        rows[n, 6] = sy
        rows[n, 7] = out[K.VX]
        rows[n, 8] = out[K.VY]
        rows[n, 9] = out[K.SCALE_X]
        rows[n, 10] = out[K.SCALE_Y]
        rows[n, 11] = out[K.RISK]
        rows[n, 12] = out[K.RISK_X]
        rows[n, 13] = out[K.RISK_Y]
        targets[n] = target
        buttons[n] = button
        statuses[n] = status
        n += 1
        cmd_x = out[K.VX]
        cmd_y = out[K.VY]
        if button and not was_down:
            cx = centers[target, 0]
            cy = centers[target, 1]
            dx = px - cx
            dy = py - cy
            if math.sqrt(dx * dx + dy * dy) <= radii[target]:
                target += 1
                if target == n_targets:
                    completed = True
                    break
        was_down = button
        # step_robot
        dvx = cmd_x - vx
        dvy = cmd_y - vy
        dn = math.sqrt(dvx * dvx + dvy * dvy)
        if dn > limit:
            dvx *= limit / dn
            dvy *= limit / dn
        vx = vx + dvx
        vy = vy + dvy
        px = px + vx * 0.01
        py = py + vy * 0.01
    return n, k, completed
