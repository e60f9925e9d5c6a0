"""The speed a vehicle may be sent if the next set-point may never come.

An autopilot that stops hearing its companion keeps flying the last velocity
set-point for a while (PX4's ``COM_OF_LOSS_T``, ArduPilot's guided-mode timeout), then
brakes. A set-point is safe to send only if the vehicle can fly it for that long and
still brake short of every known obstacle. :func:`hold_speed` gives the largest speed
along a direction for which that holds: flying ``v`` for ``hold`` seconds and then
braking at ``a_max`` covers ``v·hold + v²/(2·a_max)``, and a disc of ``radius`` swept
that far along the direction must touch no obstacle point.

Used by the MAVLink bridge (:class:`vsrc.adapters.mavlink.Bridge`, ``link_timeout``);
docs/mavlink.md, "When the bridge dies".
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["hold_speed", "reach"]


def reach(speed: float, hold: float, a_max: float) -> float:
    """How far [m] a vehicle goes flying ``speed`` [m/s] for ``hold`` [s], then braking
    at ``a_max`` [m/s²] to rest."""
    return speed * hold + speed * speed / (2.0 * a_max)


def hold_speed(position, direction, points, *, hold: float, a_max: float, radius: float) -> float:
    """The largest speed [m/s] along ``direction`` that the vehicle at ``position`` may
    fly for ``hold`` seconds and then brake from at ``a_max`` with its disc of ``radius``
    [m] touching none of ``points`` (an ``(n, 2)`` array, world frame; in 3D a
    3-vector ``direction`` and ``(n, 3)`` points, and a sphere).

    ``inf`` when no point lies in the disc's path; 0 when one is already inside the
    disc, or ahead of its centre within it. ``direction`` need not be a unit vector
    (a zero direction gives ``inf``: nothing moves).
    """
    e = np.asarray(direction, dtype=np.float64)
    k = e.shape[0]  # 2 or 3: a disc in the plane, a sphere in space
    norm = math.hypot(*(float(c) for c in e))
    pts = np.asarray(points, dtype=np.float64).reshape(-1, k)
    if norm == 0.0 or len(pts) == 0:
        return math.inf
    e = e / norm
    rel = pts - np.asarray(position, dtype=np.float64)
    along = rel @ e
    if k == 2:
        side = np.abs(rel[:, 0] * e[1] - rel[:, 1] * e[0])
    else:  # the distance from the line: |rel × e|
        side = np.linalg.norm(np.cross(rel, e), axis=1)
    # the disc's centre at s along e is within radius of a point for s in
    # [along - h, along + h], h = sqrt(radius² - side²): a point counts if that interval
    # reaches past s = 0 (a point beside and behind, whose interval lies before 0, is
    # never reached: the disc moves away from it)
    h = np.sqrt(np.maximum(radius * radius - side * side, 0.0))
    ahead = (side < radius) & (along + h > 0.0)
    if not ahead.any():
        return math.inf
    # the centre may travel until the disc first touches the point
    free = along[ahead] - h[ahead]
    room = float(free.min())
    if room <= 0.0:
        return 0.0
    # the positive root of v·hold + v²/(2·a_max) = room, in the form that does not
    # cancel when hold is long
    return 2.0 * room / (hold + math.sqrt(hold * hold + 2.0 * room / a_max))
