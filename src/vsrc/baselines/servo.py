"""MoveIt Servo's collision-proximity velocity scaling ("SERVO"), one tick.

Source
------
moveit/moveit2 at commit ``8fcb5d2327767af3c764b1348a69a9b74c5efd18``
(``moveit_servo`` 2.15.0): ``moveit_ros/moveit_servo/src/collision_monitor.cpp``,
``CollisionMonitor::checkCollisions`` (its thread runs at ``collision_check_rate``,
``rclcpp::WallRate rate(servo_params_.collision_check_rate)``, and writes
``collision_velocity_scale_``); the scale is applied in ``src/servo.cpp``
(``Servo::getNextJointState``: ``target_state.positions = current +
collision_velocity_scale_·(target − current)``, i.e. to the whole command, then
``doSmoothing(target_state)``; a scale of exactly 0 is ``HALT_FOR_COLLISION``, and
``ServoNode::servoLoop`` then publishes no new command and calls
``resetSmoothing(current_state)``). The smoothing plugin is
``online_signal_smoothing::ButterworthFilterPlugin``
(``moveit_core/online_signal_smoothing/src/butterworth_filter.cpp``,
``ButterworthFilter::filter``: ``y = (x + x_prev − (1 − C)·y_prev)/(1 + C)`` on each
joint *position*, ``C`` = ``butterworth_filter_coeff``, default 1.5 in
``butterworth_parameters.yaml``). Defaults from ``config/servo_parameters.yaml``
(``check_collisions`` true, ``scene_collision_proximity_threshold`` 0.02 m,
``collision_check_rate`` 10 Hz, ``publish_period`` 0.01 s, ``use_smoothing`` true,
``smoothing_filter_plugin_name`` the Butterworth plugin, ``command_out_type``
``trajectory_msgs/JointTrajectory``).

What it does (transcribed)
--------------------------
With ``d`` the distance between the robot and the scene (here: nearest point minus
the robot radius, the disk's surface distance), every ``1/collision_check_rate``
seconds (every 10th tick of 0.01 s; the first tick of a fresh filter checks):

* in collision (``d <= 0``): scale 0;
* ``d < scene_collision_proximity_threshold``: scale ``exp(k·(d − threshold))``
  with ``k = −ln(0.001) / threshold`` (1 at the threshold, 0.001 at contact);
* otherwise 1.

Between checks the last scale is used (it is up to 0.09 s old). The command is
``u = scale·V_H``: the whole velocity, toward or away from the obstacle alike.

*Smoothing.* The Butterworth filter runs on the target joint positions ``x_k =
current_k + u_k·dt``. With the default ``command_out_type`` (a trajectory) Servo takes
``current`` from its last command (the rolling window), so ``current_k = y_{k−1}``, and
in velocities ``v_k = (y_k − y_{k−1})/dt`` the filter is exactly

    v_k = (u_k + u_{k−1} − v_{k−1}) / (1 + C),

from rest (``resetSmoothing``: ``u_{k−1} = v_{k−1} = 0``). Its steady-state gain is
``2/(2 + C)`` = 0.571 at ``C`` = 1.5: a constant command is flown at 57 % of its
speed (the first tick at ``1/(1 + C)`` = 40 %). That is what the source computes for a
velocity-commanded point (each axis a joint); ``use_smoothing=False`` leaves it out.
A halt (scale 0) sends zero and resets the filter. There is no self-collision for a
disk.

Sizing to this robot
--------------------
``scene_collision_proximity_threshold`` (shipped 0.02 m, sized for an arm's
centimetre-scale motions) = 0.72 m: the braking distance of this robot at the largest
speed the stick can command, ``|V_H|`` = ``S_c·√2`` = 7.07 m/s on a diagonal (the
stick is kept per axis in [-1, 1] for every method, docs/baselines.md "Fairness"):
``(S_c·√2)²/(2·a_max) = 50/70 = 0.714`` m, rounded up (0.36 m before 0.3: the
braking distance at 5 m/s). ``robot_radius`` 0.2 m. ``publish_period`` 0.01 s, this
loop (shipped 0.01).

What it promises: only that speed falls exponentially as the clearance shrinks
below the threshold and is zero in contact. It does not account for the speed, so
at full stick it cannot stop before contact; its scale is up to 0.1 s old; and it
also slows motion away from an obstacle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from vsrc.baselines._common import Diagnostics, check_fields, prepare, speed_scale

__all__ = ["STATE_LEN", "Filter", "ServoParams", "step"]

LOG_VAL = -math.log(0.001)
STATE_LEN = 11
"""Length of the filter's ``state``: ``[scale, ticks since the check, checked once,
u_prev x, y, v_prev x, y, clearance, limiting direction x, y, limiting distance]``
(zeros = fresh)."""
_S_SCALE, _S_SINCE, _S_HAS, _S_UX, _S_UY, _S_VX, _S_VY, _S_D, _S_LX, _S_LY, _S_LD = range(11)


@dataclass(frozen=True, slots=True)
class ServoParams:
    """MoveIt Servo's collision parameters, Servo's names (see the module docstring).

    Parameters
    ----------
    check_collisions : bool
        Scale at all (True).
    scene_collision_proximity_threshold : float
        Clearance at which slowing starts [m] [shipped 0.02]. 0.72 here (the braking
        distance at the largest commanded speed, 7.07 m/s).
    robot_radius : float
        Disk radius [m] (0.2).
    S_c : float
        Stick gain [m/s per unit stick] (5).
    collision_check_rate : float
        How often the scale is recomputed [Hz] (10, shipped).
    publish_period : float
        Servo's loop period [s] (0.01, shipped; this loop).
    use_smoothing : bool
        The Butterworth smoothing plugin (True, shipped).
    butterworth_filter_coeff : float
        Its coefficient ``C`` > 1 (1.5, shipped).
    """

    check_collisions: bool = True
    scene_collision_proximity_threshold: float = 0.72
    robot_radius: float = 0.2
    S_c: float = 5.0
    collision_check_rate: float = 10.0
    publish_period: float = 0.01
    use_smoothing: bool = True
    butterworth_filter_coeff: float = 1.5

    def __post_init__(self) -> None:
        check_fields(self, _RULES)

    @property
    def check_period_ticks(self) -> int:
        """Ticks of ``publish_period`` between two collision checks (at least 1)."""
        return max(1, int(round(1.0 / (self.collision_check_rate * self.publish_period))))


_RULES = {
    "check_collisions": (bool, "", ""),
    "scene_collision_proximity_threshold": (lambda v: v > 0, "> 0", "m"),
    "robot_radius": (lambda v: v >= 0, ">= 0", "m"),
    "S_c": (lambda v: v >= 0, ">= 0", "m/s per unit stick"),
    "collision_check_rate": (lambda v: v > 0, "> 0", "Hz"),
    "publish_period": (lambda v: v > 0, "> 0", "s"),
    "use_smoothing": (bool, "", ""),
    "butterworth_filter_coeff": (lambda v: v > 1, "> 1 (butterworth_parameters.yaml)", "-"),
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


@njit(cache=True, error_model="numpy")
def tick(state, vhx, vhy, px, py, pts, radius, threshold, check, period, smooth, coeff):
    """One Servo loop tick with its memory ``state`` (:data:`STATE_LEN`): the collision
    check every ``period`` ticks (the first tick of a fresh state checks), the scale
    applied to ``V_H``, then the Butterworth smoothing; returns the command [m/s]."""
    if state[_S_HAS] == 0.0 or state[_S_SINCE] + 1.0 >= period:
        if check:
            scale, d, bi = kernel(px, py, pts, radius, threshold)
        else:
            scale, d, bi = 1.0, math.inf, -1
        state[_S_SCALE] = scale
        state[_S_D] = math.inf  # the clearance, known within the threshold only
        state[_S_LX] = 0.0
        state[_S_LY] = 0.0
        state[_S_LD] = math.inf
        if bi >= 0 and scale < 1.0:
            state[_S_D] = d
            dx = pts[bi, 0] - px
            dy = pts[bi, 1] - py
            n = math.sqrt(dx * dx + dy * dy)
            state[_S_LD] = n
            if n > 0.0:
                state[_S_LX] = dx / n
                state[_S_LY] = dy / n
        state[_S_SINCE] = 0.0
        state[_S_HAS] = 1.0
    else:
        state[_S_SINCE] += 1.0
    scale = state[_S_SCALE]
    if scale == 0.0:  # HALT_FOR_COLLISION: no new command, the smoothing reset
        for j in (_S_UX, _S_UY, _S_VX, _S_VY):
            state[j] = 0.0
        return 0.0, 0.0
    ux = scale * vhx
    uy = scale * vhy
    if not smooth:
        return ux, uy
    cx = (ux + state[_S_UX] - state[_S_VX]) / (1.0 + coeff)
    cy = (uy + state[_S_UY] - state[_S_VY]) / (1.0 + coeff)
    state[_S_UX] = ux
    state[_S_UY] = uy
    state[_S_VX] = cx
    state[_S_VY] = cy
    return cx, cy


_DEFAULT = ServoParams()


class Filter:
    """MoveIt Servo's collision scaling as an object: its parameters and its memory
    ``state`` (:data:`STATE_LEN` floats: the last check's scale and its age, the
    smoothing's previous input and output), with the interface of the other filters:
    successive :meth:`run` calls are successive ticks of ``publish_period``;
    :meth:`reset` is a fresh Servo (checks at the next tick, smoothing from rest);
    :meth:`diagnostics` describes the last tick. :func:`step` is a new ``Filter`` per
    call (one tick from rest).
    """

    __slots__ = ("params", "state", "_last")

    def __init__(self, params: ServoParams | None = None):
        p = _DEFAULT if params is None else params
        if not isinstance(p, ServoParams):
            raise ValueError(f"params must be a ServoParams, got {type(p).__name__}")
        self.params = p
        self.state = np.zeros(STATE_LEN)
        self._last: tuple = (0.0, 0.0, 0.0, 0.0)

    def reset(self) -> None:
        """Forget the last check and the smoothing (a fresh Servo)."""
        self.state[:] = 0.0

    def run(self, sx, sy, px, py, vx, vy, q) -> tuple[float, float, float]:
        """One tick on checked inputs (stick clipped to [-1, 1], floats, ``q`` a float64
        (N, 2) array): the command [m/s] and ``Diagnostics.scale``. ``vx, vy`` unused."""
        p = self.params
        vhx, vhy = p.S_c * sx, p.S_c * sy
        thr, coeff = p.scene_collision_proximity_threshold, p.butterworth_filter_coeff
        cx, cy = tick(self.state, vhx, vhy, px, py, q, p.robot_radius, thr, p.check_collisions,
                      p.check_period_ticks, p.use_smoothing, coeff)  # fmt: skip
        self._last = (cx, cy, vhx, vhy)
        return cx, cy, self._scale()

    def _scale(self) -> float:
        cx, cy, vhx, vhy = self._last
        return speed_scale(cx, cy, vhx, vhy) if (vhx or vhy) else float(self.state[_S_SCALE])

    def diagnostics(self) -> Diagnostics:
        """The :class:`Diagnostics` of the last :meth:`run`."""
        st = self.state
        scale = float(st[_S_SCALE])
        reason = "halt" if scale == 0.0 else ("slowdown" if scale < 1.0 else "free")
        ldir = (float(st[_S_LX]), float(st[_S_LY]))
        return Diagnostics(
            scale=self._scale(),
            limiting_distance=float(st[_S_LD]) if scale < 1.0 else math.inf,
            limiting_direction=ldir if scale < 1.0 else (0.0, 0.0),
            reason=reason,
            extra={
                "collision_velocity_scale": scale,
                "clearance": float(st[_S_D]),  # inf beyond the threshold
                "ticks_since_check": int(st[_S_SINCE]),
                "smoothed": bool(self.params.use_smoothing),
            },
        )


def step(stick, position, velocity, points, params: ServoParams | None = None):
    """One tick of Servo's collision scaling: ``(command [m/s, world], Diagnostics)``.

    Examples
    --------
    A wall 0.56 m from the centre: clearance 0.36 m, half the threshold, so the
    collision scale is ``exp(−ln(1000)/2) = 1/sqrt(1000)``; the first smoothed tick
    from rest sends ``1/(1 + 1.5)`` = 40 % of it:

    >>> cmd, diag = step((1, 0), (0, 0), (0, 0), [(0.56, 0.0)])
    >>> round(diag.extra["collision_velocity_scale"] * math.sqrt(1000), 9), diag.reason
    (1.0, 'slowdown')
    >>> round(diag.scale * math.sqrt(1000), 9)
    0.4
    """
    f = Filter(params)
    cx, cy, _ = f.run(*prepare(stick, position, velocity, points))
    return np.array([cx, cy]), f.diagnostics()
