"""Filtering for a real vehicle: the command shaper and the region's speed
(docs/method.md §14, "A filter that knows its vehicle").

The paper's guarantee assumes the vehicle's velocity follows the command at once,
braking at up to ``a_max``. A real vehicle follows late (a delay, a time constant) and
with limited acceleration and jerk. Two options of :class:`~vsrc.RateController` make
the law's model of the vehicle true again:

* **the command shaper** (:class:`Shaper`): the command sent is not the law's output
  but a velocity that follows it with acceleration at most ``accel`` and jerk at most
  ``jerk``, the largest acceleration from which it can still settle on the law's output
  within the jerk limit (:func:`shape_step`). A vehicle that can track such a command
  stays close to it, and the law's model (braking at ``Params.a_max`` = ``accel``)
  holds for the command the vehicle follows;
* **the region's speed** ``region_speed="max"``: the critical region is built on the
  larger of the vehicle's velocity and the command last sent (by speed), so that
  neither a vehicle still moving after the command fell, nor a command that ran ahead
  of a vehicle still at rest, is read as "slow, no risk".

With ``Params.latency`` covering the vehicle's lag behind the shaped command (its
delay, its time constant and the shaper's jerk ramp ``accel/jerk``), these restore the
guarantee on the vehicles vsrc ships (:mod:`vsrc.sim.vehicle_options`, measured under
the attack programs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["REGION_SPEEDS", "Shaper", "aware_args", "region_velocity", "shape_step"]

REGION_SPEEDS = ("current", "max")
"""``region_speed`` values: the paper's (the vehicle's velocity), or the larger of it and
the command last sent."""


@dataclass(frozen=True)
class Shaper:
    """The command shaper's limits.

    Attributes
    ----------
    accel : float
        Largest acceleration of the command [m/s²], ``> 0``: at most what the vehicle
        can track; the law's ``Params.a_max`` should not exceed it.
    jerk : float
        Largest jerk of the command [m/s³], ``> 0`` (``inf``: no jerk limit).
    """

    accel: float
    jerk: float = math.inf

    def __post_init__(self):
        for name, unit, inf_ok in (("accel", "m/s²", False), ("jerk", "m/s³", True)):
            v = getattr(self, name)
            ok = not isinstance(v, bool) and isinstance(v, int | float)
            if ok:
                ok = v > 0 and (math.isfinite(v) or (inf_ok and v == math.inf))
            if not ok:
                extra = " (inf: none)" if inf_ok else ""
                raise ValueError(f"shaper {name} must be a number > 0{extra} [{unit}], got {v!r}")
            object.__setattr__(self, name, float(v))


def aware_args(shaper: Shaper | None, region_speed: str) -> np.ndarray:
    """The options as the compiled loop reads them: ``[accel, jerk, region_max]``,
    ``accel`` = -1 without a shaper."""
    if shaper is None:
        return np.array([-1.0, -1.0, float(region_speed == "max")])
    return np.array([shaper.accel, shaper.jerk, float(region_speed == "max")])


@njit(cache=True)
def shape_step(accel, jerk, state, cx, cy, dt):
    """One step of the shaper toward the law's output ``(cx, cy)`` [m/s] over ``dt``
    [s]: the shaped command ``(ux, uy)``. ``state`` holds ``ux, uy, ax, ay`` (the
    command and its acceleration) and is updated.

    The acceleration asked for points at the law's output with magnitude
    ``min(accel, √(2·jerk·|e|), |e|/dt)`` (``e`` the remaining change: the most from
    which the jerk limit can still bring the acceleration to zero on arrival, and no
    overshoot within one step); the acceleration moves toward it by at most
    ``jerk·dt`` and is cut to ``accel``."""
    ux = state[0]
    uy = state[1]
    ax = state[2]
    ay = state[3]
    ex = cx - ux
    ey = cy - uy
    e = math.sqrt(ex * ex + ey * ey)
    wx = 0.0
    wy = 0.0
    if e > 0.0:
        want = min(accel, math.sqrt(2.0 * jerk * e), e / dt)
        wx = want * ex / e
        wy = want * ey / e
    jx = wx - ax
    jy = wy - ay
    jn = math.sqrt(jx * jx + jy * jy)
    if jn > jerk * dt:
        jx *= jerk * dt / jn
        jy *= jerk * dt / jn
    ax += jx
    ay += jy
    an = math.sqrt(ax * ax + ay * ay)
    if an > accel:
        ax *= accel / an
        ay *= accel / an
    ux += ax * dt
    uy += ay * dt
    state[0] = ux
    state[1] = uy
    state[2] = ax
    state[3] = ay
    return ux, uy


@njit(cache=True)
def region_velocity(vx, vy, ux, uy):
    """The velocity the critical region is built on under ``region_speed="max"``: the
    vehicle's ``(vx, vy)`` or the command last sent ``(ux, uy)``, whichever is faster
    (the vehicle's on a tie)."""
    if ux * ux + uy * uy > vx * vx + vy * vy:
        return ux, uy
    return vx, vy
