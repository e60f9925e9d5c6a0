"""MoveIt Servo's collision-proximity velocity scaling ("SERVO"), one tick.

Source
------
moveit/moveit2 at commit ``8fcb5d2327767af3c764b1348a69a9b74c5efd18``
(``moveit_servo`` 2.15.0): ``moveit_ros/moveit_servo/src/collision_monitor.cpp``,
``CollisionMonitor::checkCollisions``; the scale is applied in
``src/servo.cpp`` (``Servo::getNextJointState``: ``target_state.positions =
current + collision_velocity_scale_·(target − current)``, i.e. to the whole
command, and a scale of exactly 0 halts, ``HALT_FOR_COLLISION``). Defaults from
``config/servo_parameters.yaml`` (``check_collisions`` true,
``scene_collision_proximity_threshold`` 0.02 m, ``self_collision_proximity_threshold``
0.01 m, ``collision_check_rate`` 10 Hz).

What it does (transcribed)
--------------------------
With ``d`` the distance between the robot and the scene (here: nearest point minus
the robot radius, the disk's surface distance):

* in collision (``d <= 0``): scale 0;
* ``d < scene_collision_proximity_threshold``: scale ``exp(k·(d − threshold))``
  with ``k = −ln(0.001) / threshold`` (1 at the threshold, 0.001 at contact);
* otherwise 1.

The command is ``scale·V_H``: the whole velocity, toward or away from the
obstacle alike (Servo does not look at the direction). There is no self-collision
for a disk. Servo updates the scale in its own thread at ``collision_check_rate``;
here it is computed every tick (fresher than Servo).

Sizing to this robot
--------------------
``scene_collision_proximity_threshold`` (shipped 0.02 m, sized for an arm's
centimetre-scale motions) = 0.36 m: the braking distance of this robot at full
stick, ``S_c²/(2·a_max) = 25/70 = 0.357`` m, rounded up. ``robot_radius`` 0.2 m.

What it promises: only that speed falls exponentially as the clearance shrinks
below the threshold and is zero in contact. It does not account for the speed, so
at full stick it cannot stop before contact; and it also slows motion away from
an obstacle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from vsrc.baselines._common import Diagnostics, check_fields, prepare, speed_scale

__all__ = ["Filter", "ServoParams", "step"]

LOG_VAL = -math.log(0.001)


@dataclass(frozen=True, slots=True)
class ServoParams:
    """MoveIt Servo's collision parameters, Servo's names (see the module docstring).

    Parameters
    ----------
    check_collisions : bool
        Scale at all (True).
    scene_collision_proximity_threshold : float
        Clearance at which slowing starts [m] [shipped 0.02]. 0.36 here.
    robot_radius : float
        Disk radius [m] (0.2).
    S_c : float
        Stick gain [m/s per unit stick] (5).
    """

    check_collisions: bool = True
    scene_collision_proximity_threshold: float = 0.36
    robot_radius: float = 0.2
    S_c: float = 5.0

    def __post_init__(self) -> None:
        check_fields(self, _RULES)


_RULES = {
    "check_collisions": (bool, "", ""),
    "scene_collision_proximity_threshold": (lambda v: v > 0, "> 0", "m"),
    "robot_radius": (lambda v: v >= 0, ">= 0", "m"),
    "S_c": (lambda v: v >= 0, ">= 0", "m/s per unit stick"),
}


@njit(cache=True, error_model="numpy")
def kernel(px, py, pts, radius, threshold):
    """(scale, clearance [m], index of the nearest point or -1)."""
    best = math.inf
    bi = -1
    for k in range(pts.shape[0]):
        dx = pts[k, 0] - px
        dy = pts[k, 1] - py
        d2 = dx * dx + dy * dy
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


_DEFAULT = ServoParams()


class Filter:
    """MoveIt Servo's collision scaling as an object (its parameters and the last
    tick's result; no buffers), with the interface of the other filters: :meth:`run`
    computes one tick on validated inputs, :meth:`diagnostics` describes the last one.
    :func:`step` is a new ``Filter`` per call.
    """

    __slots__ = ("params", "_last")

    def __init__(self, params: ServoParams | None = None):
        p = _DEFAULT if params is None else params
        if not isinstance(p, ServoParams):
            raise ValueError(f"params must be a ServoParams, got {type(p).__name__}")
        self.params = p
        self._last: tuple = (0.0, 0.0, 0.0, 0.0, 1.0, math.inf, (0.0, 0.0), math.inf)

    def run(self, sx, sy, px, py, vx, vy, q) -> tuple[float, float, float]:
        """One tick on checked inputs (stick clipped to [-1, 1], floats, ``q`` a float64
        (N, 2) array): the command [m/s] and ``Diagnostics.scale``. ``vx, vy`` unused."""
        p = self.params
        vhx, vhy = p.S_c * sx, p.S_c * sy
        if p.check_collisions:
            scale, d, bi = kernel(px, py, q, p.robot_radius, p.scene_collision_proximity_threshold)
        else:
            scale, d, bi = 1.0, math.inf, -1
        cx, cy = scale * vhx, scale * vhy
        if bi >= 0:
            dx, dy = float(q[bi, 0]) - px, float(q[bi, 1]) - py
            n = math.hypot(dx, dy)
            ldir = (dx / n, dy / n) if n > 0 else (0.0, 0.0)
            ldist = n
        else:
            ldir, ldist = (0.0, 0.0), math.inf
        self._last = (cx, cy, vhx, vhy, scale, d, ldir, ldist)
        return cx, cy, speed_scale(cx, cy, vhx, vhy) if (vhx or vhy) else scale

    def diagnostics(self) -> Diagnostics:
        """The :class:`Diagnostics` of the last :meth:`run`."""
        cx, cy, vhx, vhy, scale, d, ldir, ldist = self._last
        reason = "halt" if scale == 0.0 else ("slowdown" if scale < 1.0 else "free")
        return Diagnostics(
            scale=speed_scale(cx, cy, vhx, vhy) if (vhx or vhy) else scale,
            limiting_distance=ldist if scale < 1.0 else math.inf,
            limiting_direction=ldir if scale < 1.0 else (0.0, 0.0),
            reason=reason,
            extra={"collision_velocity_scale": float(scale), "clearance": float(d)},
        )


def step(stick, position, velocity, points, params: ServoParams | None = None):
    """One tick of Servo's collision scaling: ``(command [m/s, world], Diagnostics)``.

    Examples
    --------
    A wall 0.38 m from the centre: clearance 0.18 m, half the threshold, so the
    scale is ``exp(−ln(1000)/2) = 1/sqrt(1000)``.

    >>> cmd, diag = step((1, 0), (0, 0), (0, 0), [(0.38, 0.0)])
    >>> round(diag.scale * math.sqrt(1000), 9), diag.reason
    (1.0, 'slowdown')
    """
    f = Filter(params)
    cx, cy, _ = f.run(*prepare(stick, position, velocity, points))
    return np.array([cx, cy]), f.diagnostics()
