"""The synthetic pilot's whole trial compiled: pilot, safety filter, sensor, dynamics,
rules and log, with no Python in the loop (the ``CompiledPilot`` protocol of
:mod:`vsrc.sim.fastloop`).

A line-by-line transcription of what :func:`vsrc.sim.trial.run_trial` does with the
Python :class:`~vsrc.sim.trial.Flight` stepper — ``Flight.tick`` and
``RateController.step_into`` (clock, scan hand-over, stale-data stop, law, rate
limiter), ``step_robot`` — calling the same compiled pilot tick
(:func:`vsrc.pilots._kernel.act`), the same law kernel
(:func:`vsrc.core._kernels.evaluate`) or baseline filter
(:func:`vsrc.core.baselines._tick.tick`) and the simulator's compiled pieces
(:mod:`vsrc.sim.fastloop`). ``tests/sim/test_fastloop.py`` pins that both paths fly the
same trial to the bit, for every method, world and sensor.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vsrc.core import _kernels as K
from vsrc.core.baselines._tick import fill_out, tick
from vsrc.pilots._kernel import act
from vsrc.sim.fastloop import (
    INTERNAL_CODE,
    OK_CODE,
    STALE_CODE,
    fail_safe,
    limit,
    scan,
    solid_move,
)

__all__ = ["fly", "kernels_cached"]


@njit(cache=True)
def fly(
    pilot_state, pilot_rng, code, kp, gpts, gidx, gstart, gbox, gx0, gy0, gh, gnx, gny,
    scale_rate, max_data_age, ctl_dt, fa, sa, start, centers, radii, lidar, segs, cos, sin,
    max_range, noise, dropout, period, sensor_rng, a_max, n_ticks,
    rows, targets, buttons, statuses, solid, walls, r_s,
):  # fmt: skip
    """Fly up to ``n_ticks`` ticks; return ``(n_rows, k, completed)``.

    ``pilot_state`` and ``pilot_rng`` are the synthetic pilot's state and generator
    (:class:`~vsrc.pilots._kernel.PilotState`, from ``SyntheticPilot.reset``).
    ``code`` and ``kp`` are the law's kernel code and parameters, ``gpts … gny`` the
    static map's index (``GridIndex.args``), ``scale_rate`` and ``max_data_age`` the
    controller's (negative: none), ``ctl_dt`` its ``dt``. ``fa`` is the controller's
    ``filter_arguments()`` and ``sa`` a baseline's scratch (``Scratch(...).args``):
    with ``fa[0] >= 0`` the baseline filter runs instead of the law
    (:func:`vsrc.core.baselines._tick.tick`, as ``BaselineController.step_into``
    does). ``start`` (2,) [m],
    ``centers`` (T, 2) [m], ``radii`` (T,) [m]. With ``lidar`` true a scan is taken
    every ``period`` ticks from ``segs`` (the walls' segments) with the beams'
    ``cos``/``sin``, ``max_range`` [m], ``noise`` [m], ``dropout`` and ``sensor_rng``.
    ``rows`` (n_ticks, 14), ``targets``, ``buttons``, ``statuses`` (n_ticks,) receive
    the log; ``k`` is the number of ticks simulated. With ``solid`` true the walls
    ``walls`` (S, 4) are solid, the centre kept ``>= r_s`` [m] from them
    (:func:`~vsrc.sim.fastloop.solid_move`); else they are ghosts.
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
    dv_limit = a_max * 0.01
    k = 0
    while k < n_ticks:
        t = k * 0.01
        kk = k
        k += 1
        if lidar and kk % period == 0:
            pend = scan(px, py, segs, cos, sin, max_range, noise, dropout, sensor_rng)
            pending = True
            stamp = kk * 0.01
        sx, sy, button = act(t, px, py, vx, vy, target, pilot_state, pilot_rng)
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
        status = OK_CODE
        if max_data_age >= 0.0 and (not has_held or now - held_time > max_data_age):
            fail_safe(out)
            status = STALE_CODE
        elif fa[0] >= 0:  # a baseline filter (BaselineController._step)
            bsx = min(max(sx, -1.0), 1.0)
            bsy = min(max(sy, -1.0), 1.0)
            age = now - held_time if has_held else 0.0  # the held scan's age (PX4-CP)
            cx, cy, scale, _ = tick(*fa, *sa, held, age, bsx, bsy, px, py, vx, vy)
            if cx - cx == 0.0 and cy - cy == 0.0 and 0.0 <= scale <= 1.0:
                fill_out(out, cx, cy, scale)
            else:
                fail_safe(out)
                status = INTERNAL_CODE
        else:
            K.evaluate(out, code, sx, sy, px, py, vx, vy, S_c, P_c, R, kp_a_max, d_c, s_d,
                       latency, held, gpts, gidx, gstart, gbox, gx0, gy0, gh, gnx, gny)  # fmt: skip
            if scale_rate >= 0.0:
                sigma = limit(out, sx, sy, S_c, P_c, sigma, scale_rate * elapsed)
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
        if dn > dv_limit:
            dvx *= dv_limit / dn
            dvy *= dv_limit / dn
        vx = vx + dvx
        vy = vy + dvy
        if solid:
            px, py, vx, vy = solid_move(px, py, vx, vy, 0.01, walls, r_s)
        else:
            px = px + vx * 0.01
            py = py + vy * 0.01
    return n, k, completed


def kernels_cached() -> bool:
    """Whether numba's on-disk cache holds the compiled loop (a warm start: about a
    second to load instead of about a minute to compile everything). Reads numba's
    cache index; any doubt counts as not cached."""
    try:
        return bool(fly._cache._cache_file._load_index())
    except Exception:
        return False
