"""The whole trial in compiled code: pilot, safety filter, sensor, vehicle, walls, rules
and log, with no Python in the loop.

:func:`fly` is a line-by-line transcription of what :func:`vsrc.engine.trial.run_trial`
does with the Python :class:`~vsrc.engine.trial.Flight` stepper — ``Flight.tick``,
``Controller.step_into`` (clock, scan hand-over, stale-data stop, law or baseline,
rate limiter), the plant's step and the walls' contact rule — dispatching by code on
the three parts a trial is made of:

* the **pilot** (:class:`~vsrc.pilots.compiled.PilotArgs`): the synthetic human or a
  replay of sticks and buttons (:func:`vsrc.pilots.compiled.pilot_act`);
* the **filter** (:class:`~vsrc.core.controller.LoopFilter`): a law
  (:func:`vsrc.core._kernels.evaluate`) or a baseline (:func:`vsrc.baselines._tick.tick`);
* the **vehicle** (:class:`~vsrc.sim.plants.PlantArgs`): a plant's compiled twin
  (:func:`vsrc.sim.plants.plant_step`).

The Python path calls the same kernels, so ``tests/engine/test_loop.py`` can pin that
both paths fly the same trial to the bit, for every method, world, sensor and vehicle.
Everything else here is a transcription with the same floating-point operations in the
same order (``docs/develop.md``).

(Why one loop and not one per pilot: numba caches a compiled function only when the
functions it calls are globals; a pilot or plant passed in as a function would be
compiled anew in every process. So the loop calls every kernel by name and picks by
code.)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from vsrc.baselines._tick import fill_out, tick
from vsrc.core import _kernels as K
from vsrc.core.shaper import region_velocity, shape_step
from vsrc.core.status import INTERNAL_CODE, OK_CODE, STALE_CODE
from vsrc.engine.columns import KERNEL_SLOTS, N_STATE
from vsrc.pilots._kernel import act
from vsrc.pilots.compiled import REPLAY
from vsrc.sim.contact import resolve_contact
from vsrc.sim.lidar import scan_points
from vsrc.sim.plants import correct_twin, reset_twin, step_twin

__all__ = [
    "LogArrays",
    "SensorArgs",
    "TaskArgs",
    "advance",
    "fly",
    "kernels_cached",
]


class TaskArgs(NamedTuple):
    """The trial's world and rules as :func:`fly` takes them.

    ``start`` (2,) [m], ``centers`` (T, 2) [m] and ``radii`` (T,) [m] of the targets,
    ``n_ticks`` the time limit [ticks], ``solid`` whether ``walls`` (S, 4) segments
    ``[ax, ay, bx, by]`` [m] stop the vehicle, its centre kept ``>= r_s`` [m] from them.
    """

    start: np.ndarray
    centers: np.ndarray
    radii: np.ndarray
    n_ticks: int
    solid: bool
    walls: np.ndarray
    r_s: float


class SensorArgs(NamedTuple):
    """The simulated LIDAR (:class:`~vsrc.sim.lidar.Lidar`), or none (``on`` False).

    A scan every ``period`` ticks from the walls' ``segs`` (S, 4) along the beams'
    ``cos``/``sin``, out to ``max_range`` [m], with ``noise`` [m] and ``dropout``.
    """

    on: bool
    segs: np.ndarray
    cos: np.ndarray
    sin: np.ndarray
    max_range: float
    noise: float
    dropout: float
    period: int


class LogArrays(NamedTuple):
    """Where :func:`fly` writes the log: ``rows`` (n_ticks, len(ROW_COLUMNS)) float64,
    ``targets`` int64, ``buttons`` bool and ``statuses`` int8 (n_ticks,)."""

    rows: np.ndarray
    targets: np.ndarray
    buttons: np.ndarray
    statuses: np.ndarray


@njit(cache=True)
def _fail_safe(out):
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
def advance(code, params, state, px, py, cx, cy, dt, solid, walls, r_s):
    """One tick of the vehicle and the walls from position ``(px, py)`` [m] (the
    plant's): the compiled plant's step under the command ``(cx, cy)`` [m/s], then the
    contact rule (:func:`~vsrc.sim.contact.resolve_contact`), the plant told of a
    correction. Returns ``(px, py, vx, vy)`` [m, m/s]. The plant is its
    :class:`~vsrc.sim.plants.PlantArgs` unpacked (``code, params, state``). The Python
    ``Flight`` calls it for a plant with a compiled twin, the compiled loop too: one
    implementation."""
    x, y, ux, uy = step_twin(code, params, state, cx, cy, dt)
    if solid:
        x, y, ux, uy, changed = resolve_contact(px, py, x, y, ux, uy, dt, walls, r_s)
        if changed:
            correct_twin(code, params, state, x, y, ux, uy)
    return x, y, ux, uy


@njit(cache=True)
def fly(pilot, pilot_rng, filt, scratch, plant, task, sensor, sensor_rng, log):
    """Fly up to ``task.n_ticks`` ticks; return ``(n_rows, k, completed)``.

    ``pilot`` a :class:`~vsrc.pilots.compiled.PilotArgs` and ``pilot_rng`` the trial's
    pilot generator;
    ``filt`` the controller's :class:`~vsrc.core.controller.LoopFilter` and ``scratch``
    a baseline's :class:`~vsrc.baselines._tick.ScratchArgs` (with ``filt.baseline.code
    >= 0`` the baseline runs instead of the law, as ``BaselineController.step_into``
    does); ``plant`` the vehicle's :class:`~vsrc.sim.plants.PlantArgs`; ``task`` a
    :class:`TaskArgs`; ``sensor`` a :class:`SensorArgs` with ``sensor_rng``; ``log`` a
    :class:`LogArrays` that receives one row per tick from the first command. ``k`` is
    the number of ticks simulated.
    """
    return _fly(
        pilot.code, pilot.state, pilot.sticks, pilot.buttons, pilot.k, pilot_rng, filt.law,
        filt.baseline, filt.scale_rate, filt.max_data_age, filt.dt, filt.aware, scratch, plant.code,
        plant.params, plant.state, task.start, task.centers, task.radii, task.n_ticks, task.solid,
        task.walls, task.r_s, sensor.on, sensor.segs, sensor.cos, sensor.sin, sensor.max_range,
        sensor.noise, sensor.dropout, sensor.period, sensor_rng, log.rows, log.targets,
        log.buttons, log.statuses,
    )  # fmt: skip


@njit(cache=True)
def _fly(
    pilot_code, pilot_state, sticks, pushes, row, pilot_rng, law, baseline, scale_rate,
    max_data_age, ctl_dt, aware, scratch, plant_code, plant_params, plant_state, start,
    centers, radii, n_ticks, solid, walls, r_s, lidar, segs, cos, sin, max_range, noise,
    dropout, period, sensor_rng, rows, targets, buttons, statuses,
):  # fmt: skip
    """:func:`fly` with its bundles unpacked, compiled apart (a loop compiled with tuple
    arguments runs ~15 % slower)."""
    code = law.code
    S_c, P_c, R, kp_a_max, d_c, s_d, latency = law.params
    gpts, gidx, gstart, gbox, gx0, gy0, gh, gnx, gny = law.grid
    px = start[0]
    py = start[1]
    vx = 0.0
    vy = 0.0
    reset_twin(plant_code, plant_params, plant_state, px, py, vx, vy)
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
    shaping = aware[0] >= 0.0  # the command shaper (vsrc.core.shaper)
    region_max = aware[2] > 0.0
    shape = np.zeros(4)  # the command last sent (shaped) and its acceleration
    out = np.empty(K.N_OUT)
    n_kernel = KERNEL_SLOTS.shape[0]
    n = 0
    k = 0
    while k < n_ticks:
        t = k * 0.01
        kk = k
        k += 1
        if lidar and kk % period == 0:
            pend = scan_points(px, py, segs, cos, sin, max_range, noise, dropout, sensor_rng)
            pending = True
            stamp = kk * 0.01
        # The pilot's tick (vsrc.pilots.compiled: a replay reads its next row).
        if pilot_code == REPLAY:
            j = row[0]
            row[0] = j + 1
            if j < sticks.shape[0]:
                sx, sy, button = sticks[j, 0], sticks[j, 1], pushes[j]
            else:
                sx, sy, button = 0.0, 0.0, False
        else:
            sx, sy, button = act(t, px, py, vx, vy, target, pilot_state, pilot_rng)
        if not started:
            if sx == 0 and sy == 0:
                was_down = button
                continue
            started = True
            k0 = kk
        # The controller's step (Controller.step_into with override off).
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
            _fail_safe(out)
            status = STALE_CODE
        elif baseline.code >= 0:  # a baseline filter (BaselineController._step)
            bsx = min(max(sx, -1.0), 1.0)
            bsy = min(max(sy, -1.0), 1.0)
            age = now - held_time if has_held else 0.0  # the held scan's age (PX4-CP)
            cx, cy, scale, _ = tick(baseline, scratch, held, age, bsx, bsy, px, py, vx, vy)
            if cx - cx == 0.0 and cy - cy == 0.0 and 0.0 <= scale <= 1.0:
                fill_out(out, cx, cy, scale)
            else:
                _fail_safe(out)
                status = INTERNAL_CODE
        else:
            lvx = vx
            lvy = vy
            if region_max:
                lvx, lvy = region_velocity(vx, vy, shape[0], shape[1])
            K.evaluate_args(out, code, sx, sy, px, py, lvx, lvy, S_c, P_c, R, kp_a_max, d_c,
                            s_d, latency, held, gpts, gidx, gstart, gbox, gx0, gy0, gh, gnx,
                            gny)  # fmt: skip
            if scale_rate >= 0.0:
                sigma = _limit(out, sx, sy, S_c, P_c, sigma, scale_rate * elapsed)
        if shaping or region_max:  # RateController._step_vehicle
            if status != OK_CODE:
                shape[:] = 0.0
            elif shaping:
                if elapsed > 0.0:
                    out[K.VX], out[K.VY] = shape_step(aware[0], aware[1], shape, out[K.VX],
                                                      out[K.VY], elapsed)  # fmt: skip
                else:
                    out[K.VX] = shape[0]
                    out[K.VY] = shape[1]
            else:
                shape[0] = out[K.VX]
                shape[1] = out[K.VY]
        # The log row: the state at the start of the tick, the stick, the law's output.
        rows[n, 0] = (kk - k0) * 0.01
        rows[n, 1] = px
        rows[n, 2] = py
        rows[n, 3] = vx
        rows[n, 4] = vy
        rows[n, 5] = sx
        rows[n, 6] = sy
        for j in range(n_kernel):
            rows[n, N_STATE + j] = out[KERNEL_SLOTS[j]]
        targets[n] = target
        buttons[n] = button
        statuses[n] = status
        n += 1
        cmd_x = out[K.VX]
        cmd_y = out[K.VY]
        if button and not was_down:
            dx = px - centers[target, 0]
            dy = py - centers[target, 1]
            if math.sqrt(dx * dx + dy * dy) <= radii[target]:
                target += 1
                if target == n_targets:
                    completed = True
                    break
        was_down = button
        px, py, vx, vy = advance(plant_code, plant_params, plant_state, px, py, cmd_x, cmd_y,
                                 0.01, solid, walls, r_s)  # fmt: skip
    return n, k, completed


def kernels_cached() -> bool:
    """Whether numba's on-disk cache holds the compiled loop (a warm start: about a
    second to load instead of about a minute to compile everything). Reads numba's
    cache index; any doubt counts as not cached."""
    try:
        return bool(fly._cache._cache_file._load_index())
    except Exception:
        return False
