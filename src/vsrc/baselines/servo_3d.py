"""MoveIt Servo's collision velocity scaling ("SERVO") in 3D.

MoveIt Servo's collision check is three-dimensional already: ``CollisionMonitor::
checkCollisions`` (moveit/moveit2 ``moveit_ros/moveit_servo/src/collision_monitor.cpp``,
at ``8fcb5d2327767af3c764b1348a69a9b74c5efd18``, the commit :mod:`vsrc.baselines.servo`
transcribes; also stored at ``0a276091``) asks the planning scene's collision
environment (FCL) for ``checkRobotCollision`` with distance, so
``scene_collision_result_.distance`` is the least distance in space between the
robot's links and the scene's objects (meshes, boxes, an octomap). For this robot, a
sphere of radius ``R``, that distance is ``min_q |q − p| − R`` over the obstacle
points in 3D. Nothing else changes: the scale ``exp(k·(d − threshold))`` (0 in
collision, 1 beyond the threshold) every ``1/collision_check_rate`` seconds, applied
to the whole command (``collision_velocity_scale_·(target − current)`` in
``Servo::getNextJointState``), and the Butterworth smoothing
(``ButterworthFilter::filter``) on every joint, here on each of the three axes. So
the 3D form is the 2D one with 3-vectors (:func:`tick3`); with every z equal, and
``stick_z`` 0, it is the 2D filter to the bit (tested), and its z is 0.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vsrc.baselines._common import Diagnostics, prepare3, speed_scale3
from vsrc.baselines.servo import LOG_VAL, ServoParams

__all__ = ["STATE3_LEN", "Filter3D", "step3", "tick3"]

STATE3_LEN = 14
"""Length of the 3D filter's ``state``: ``[scale, ticks since the check, checked once,
u_prev x, y, z, v_prev x, y, z, clearance, limiting direction x, y, z, limiting
distance]`` (zeros = fresh)."""
_SCALE, _SINCE, _HAS = 0, 1, 2
_U, _V = 3, 6  # three slots each
_D, _L, _LD = 9, 10, 13


@njit(cache=True, error_model="numpy")
def kernel3(px, py, pz, pts, radius, threshold):
    """(scale, clearance [m], index of the nearest point or -1), in 3D."""
    best = math.inf
    bi = -1
    for k in range(pts.shape[0]):
        dx = pts[k, 0] - px
        dy = pts[k, 1] - py
        dz = pts[k, 2] - pz
        d2 = dx * dx + dy * dy + dz * dz
        if d2 < best:  # NaN compares false: skipped
            best = d2
            bi = k
    if bi < 0:
        return 1.0, math.inf, -1
    d = math.sqrt(best) - radius
    if d <= 0.0:
        return 0.0, d, bi
    if d < threshold:
        coeff = LOG_VAL / threshold
        return math.exp(coeff * (d - threshold)), d, bi
    return 1.0, d, bi


@njit(cache=True, error_model="numpy")
def tick3(state, cmd, vh, p, pts, radius, threshold, check, period, smooth, coeff):
    """:func:`vsrc.baselines.servo.tick` in 3D: one Servo tick with its memory ``state``
    (:data:`STATE3_LEN`); writes the command [m/s] into ``cmd`` (3,). ``vh`` and ``p``
    are 3-arrays."""
    if state[_HAS] == 0.0 or state[_SINCE] + 1.0 >= period:
        if check:
            scale, d, bi = kernel3(p[0], p[1], p[2], pts, radius, threshold)
        else:
            scale, d, bi = 1.0, math.inf, -1
        state[_SCALE] = scale
        state[_D] = math.inf
        for j in range(3):
            state[_L + j] = 0.0
        state[_LD] = math.inf
        if bi >= 0 and scale < 1.0:
            state[_D] = d
            n2 = 0.0
            for j in range(3):
                e = pts[bi, j] - p[j]
                n2 += e * e
            n = math.sqrt(n2)
            state[_LD] = n
            if n > 0.0:
                for j in range(3):
                    state[_L + j] = (pts[bi, j] - p[j]) / n
        state[_SINCE] = 0.0
        state[_HAS] = 1.0
    else:
        state[_SINCE] += 1.0
    scale = state[_SCALE]
    if scale == 0.0:  # HALT_FOR_COLLISION: no new command, the smoothing reset
        for j in range(6):
            state[_U + j] = 0.0
        for j in range(3):
            cmd[j] = 0.0
        return
    for j in range(3):
        u = scale * vh[j]
        if not smooth:
            cmd[j] = u
            continue
        c = (u + state[_U + j] - state[_V + j]) / (1.0 + coeff)
        state[_U + j] = u
        state[_V + j] = c
        cmd[j] = c


class Filter3D:
    """MoveIt Servo's collision scaling in 3D: :class:`vsrc.baselines.servo.Filter`'s
    rules with 3-vectors (module docstring). Successive :meth:`run` calls are
    successive ticks of ``publish_period``; :meth:`reset` is a fresh Servo."""

    __slots__ = ("params", "state", "_cmd", "_vh", "_p")

    def __init__(self, params: ServoParams | None = None):
        p = ServoParams() if params is None else params
        if not isinstance(p, ServoParams):
            raise ValueError(f"params must be a ServoParams, got {type(p).__name__}")
        self.params = p
        self.state = np.zeros(STATE3_LEN)
        self._cmd = np.zeros(3)
        self._vh = np.zeros(3)
        self._p = np.zeros(3)

    def reset(self) -> None:
        """Forget the last check and the smoothing (a fresh Servo)."""
        self.state[:] = 0.0

    def run(self, stick, position, velocity, q, data_age=0.0):
        """One tick on checked inputs (3-tuples, ``q`` a float64 (N, 3) array):
        ``(command (3-tuple) [m/s], Diagnostics.scale)``; ``velocity`` and ``data_age``
        unused."""
        p = self.params
        for j in range(3):
            self._vh[j] = p.S_c * stick[j]
            self._p[j] = position[j]
        tick3(self.state, self._cmd, self._vh, self._p, q, p.robot_radius,
              p.scene_collision_proximity_threshold, p.check_collisions, p.check_period_ticks,
              p.use_smoothing, p.butterworth_filter_coeff)  # fmt: skip
        cmd = (float(self._cmd[0]), float(self._cmd[1]), float(self._cmd[2]))
        return cmd, self._scale(cmd)

    def _scale(self, cmd) -> float:
        vh = self._vh
        if vh[0] or vh[1] or vh[2]:
            return speed_scale3(cmd, vh)
        return float(self.state[_SCALE])

    def diagnostics(self) -> Diagnostics:
        """The :class:`Diagnostics` of the last :meth:`run` (directions in 3D)."""
        st = self.state
        scale = float(st[_SCALE])
        reason = "halt" if scale == 0.0 else ("slowdown" if scale < 1.0 else "free")
        ldir = (float(st[_L]), float(st[_L + 1]), float(st[_L + 2]))
        cmd = tuple(float(c) for c in self._cmd)
        return Diagnostics(
            scale=self._scale(cmd),
            limiting_distance=float(st[_LD]) if scale < 1.0 else math.inf,
            limiting_direction=ldir if scale < 1.0 else (0.0, 0.0, 0.0),
            reason=reason,
            extra={
                "collision_velocity_scale": scale,
                "clearance": float(st[_D]),
                "ticks_since_check": int(st[_SINCE]),
                "smoothed": bool(self.params.use_smoothing),
            },
        )


def step3(stick, position, velocity, points, params: ServoParams | None = None):
    """One tick of Servo's collision scaling in 3D: ``(command [m/s], Diagnostics)``.

    Examples
    --------
    A ceiling 0.56 m above the centre: clearance 0.36 m, half the threshold, so the
    scale is ``1/sqrt(1000)``, for the climb and the level flight alike:

    >>> cmd, diag = step3((1, 0, 1), (0, 0, 0), (0, 0, 0), [(0.0, 0.0, 0.56)])
    >>> round(diag.extra["collision_velocity_scale"] * math.sqrt(1000), 9)
    1.0
    >>> [round(float(c) * math.sqrt(1000) / 5 * 2.5, 9) for c in cmd]
    [1.0, 0.0, 1.0]
    """
    f = Filter3D(params)
    cmd, _ = f.run(*prepare3(stick, position, velocity, points))
    return np.array(cmd), f.diagnostics()
