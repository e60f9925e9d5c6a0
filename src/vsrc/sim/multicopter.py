"""The ``px4-like`` vehicle: a multicopter in the horizontal plane under a velocity
controller after PX4's ``mc_pos_control`` (v1.14), compiled (docs/vehicles.md).

The chain, each tick of ``dt`` under the commanded velocity ``c``:

1. **Set-point smoothing** (the stick's velocity set-point in Position mode,
   ``ManualVelocitySmoothingXY``: one ``VelocitySmoothing`` filter per axis): on each
   axis the set-point moves toward ``c`` with acceleration at most ``MPC_ACC_HOR`` and
   jerk at most ``MPC_JERK_MAX``; the acceleration it asks for is the largest from
   which it can still stop at ``c`` within the jerk limit, ``min(MPC_ACC_HOR,
   √(2·MPC_JERK_MAX·|e|), |e|/dt)`` toward ``e = c − v_s``. This is a jerk-limited
   filter in the spirit of PX4's time-optimal ``VelocitySmoothing``, not a
   transcription of it, and without its time synchronisation of the two axes.
   ``inf`` for both turns it off (an Offboard velocity set-point goes to the
   controller as is).
2. **Velocity control** (``PositionControl::_velocityControl``): the acceleration
   set-point is the smoothing's acceleration (feed-forward) plus
   ``MPC_XY_VEL_P_ACC·(v_s − v) + ∫ MPC_XY_VEL_I_ACC·(v_s − v) − MPC_XY_VEL_D_ACC·v̇``.
3. **Tilt limit** (``PositionControl::_accelerationControl``, ``ControlMath::limitTilt``):
   the thrust may tilt at most ``MPC_TILTMAX_AIR`` from vertical at hover thrust, so the
   horizontal acceleration set-point is cut to ``g·tan(MPC_TILTMAX_AIR)``; the
   integrator is held to the same bound (anti-windup).
4. **Attitude** (``mc_att_control``): the tilt follows its set-point with the
   proportional gain ``MC_ROLL_P`` (= ``MC_PITCH_P``) and the rate limit
   ``MC_ROLLRATE_MAX``; the rate loop is taken as ideal.
5. **Rigid body**: at hover thrust a tilt ``θ`` accelerates the vehicle by
   ``g·tan|θ|`` along the tilt, less drag ``k₁·v + k₂·|v|·v``; then ``v ← v + a·dt``,
   ``p ← p + v·dt``.

Sources: PX4-Autopilot v1.14 ``src/modules/mc_pos_control/PositionControl/
PositionControl.cpp``, ``mc_pos_control_params.c`` (the ``MPC_*`` defaults),
``src/modules/mc_att_control/mc_att_control_params.c`` (``MC_ROLL_P``,
``MC_ROLLRATE_MAX``), ``src/lib/motion_planning/VelocitySmoothing.cpp``. Drag: rotorpy's
port of PX4's simulated quadrotor (``px4_sihsim_quadx_params.py``): parasitic drag
``c_D/m`` = 0.01 1/m, no rotor drag.

A reset puts the vehicle in steady flight at the given velocity (the set-point equal
to it, the tilt and the integrator holding the drag). A correction by the walls
(:func:`~vsrc.sim.plants.correct_twin`) sets the position and velocity and keeps the
controller's state.

The kernels' state: ``px, py, vx, vy``, the set-point ``sx, sy``, its acceleration
``sax, say``, the integrator ``ix, iy``, the tilt ``tx, ty`` [rad] and the last
acceleration ``ux, uy``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from vsrc.sim.motion import integrate, set_motion
from vsrc.sim.vparams import check_number

__all__ = [
    "GRAVITY",
    "N_PX4_STATE",
    "Px4LikeParams",
    "px4_control",
    "px4_reset",
    "px4_step",
]

GRAVITY = 9.80665  # [m/s²]
N_PX4_STATE = 14


@dataclass(frozen=True)
class Px4LikeParams:
    """The ``px4-like`` vehicle's parameters: PX4 v1.14's shipped defaults, and the
    rotorpy Hummingbird's drag.

    Attributes
    ----------
    vel_p, vel_i, vel_d : float
        ``MPC_XY_VEL_P_ACC`` 1.8 [1/s], ``MPC_XY_VEL_I_ACC`` 0.4 [1/s²],
        ``MPC_XY_VEL_D_ACC`` 0.2 [–].
    acc_hor : float
        ``MPC_ACC_HOR`` 3.0 m/s²: the set-point's acceleration limit (``inf``: none).
    jerk : float
        ``MPC_JERK_MAX`` 8.0 m/s³: the set-point's jerk limit (``inf``: none).
    tilt_max : float
        ``MPC_TILTMAX_AIR`` 45° [deg], 0–89.
    att_p : float
        ``MC_ROLL_P`` = ``MC_PITCH_P`` 6.5 [1/s].
    rate_max : float
        ``MC_ROLLRATE_MAX`` 220 °/s [deg/s].
    drag_lin, drag_quad : float
        Drag per unit mass: 0 [1/s] and 0.01 [1/m], as rotorpy's port of PX4's own
        simulated quadrotor (SIH quadx, ``px4_sihsim_quadx_params.py``: 1 kg,
        ``c_D`` = 0.01 N/(m/s)², no rotor drag).
    """

    vel_p: float = 1.8
    vel_i: float = 0.4
    vel_d: float = 0.2
    acc_hor: float = 3.0
    jerk: float = 8.0
    tilt_max: float = 45.0
    att_p: float = 6.5
    rate_max: float = 220.0
    drag_lin: float = 0.0
    drag_quad: float = 0.01

    def __post_init__(self):
        v = "px4-like"
        s = object.__setattr__
        s(self, "vel_p", check_number(v, "vel_p", self.vel_p, "1/s"))
        s(self, "vel_i", check_number(v, "vel_i", self.vel_i, "1/s²", inclusive=True))
        s(self, "vel_d", check_number(v, "vel_d", self.vel_d, "-", inclusive=True))
        s(self, "acc_hor", check_number(v, "acc_hor", self.acc_hor, "m/s²", infinite=True))
        s(self, "jerk", check_number(v, "jerk", self.jerk, "m/s³", infinite=True))
        s(self, "tilt_max", check_number(v, "tilt_max", self.tilt_max, "deg", maximum=89.0))
        s(self, "att_p", check_number(v, "att_p", self.att_p, "1/s"))
        s(self, "rate_max", check_number(v, "rate_max", self.rate_max, "deg/s"))
        s(self, "drag_lin", check_number(v, "drag_lin", self.drag_lin, "1/s", inclusive=True))
        s(self, "drag_quad", check_number(v, "drag_quad", self.drag_quad, "1/m", inclusive=True))

    def kernel_params(self) -> np.ndarray:
        """The parameters in the order :func:`px4_step` reads them (angles in rad)."""
        return np.array([
            self.vel_p, self.vel_i, self.vel_d, self.acc_hor, self.jerk,
            math.radians(self.tilt_max), self.att_p, math.radians(self.rate_max),
            self.drag_lin, self.drag_quad,
        ])  # fmt: skip


@njit(cache=True)
def _cut(x, y, limit):
    """The vector ``(x, y)`` cut to length ``limit``."""
    n = math.sqrt(x * x + y * y)
    if n > limit:
        return x * limit / n, y * limit / n
    return x, y


@njit(cache=True)
def _smooth_axis(s, a, c, acc, jerk, dt):
    """One axis of the set-point filter: the set-point ``s`` and its acceleration ``a``
    one step toward ``c``."""
    e = c - s
    want = 0.0
    if e != 0.0:
        want = math.copysign(min(acc, math.sqrt(2.0 * jerk * abs(e)), abs(e) / dt), e)
    a += min(max(want - a, -jerk * dt), jerk * dt)
    a = min(max(a, -acc), acc)
    return s + a * dt, a


@njit(cache=True)
def _drag(params, vx, vy):
    """The drag deceleration per unit mass at ``(vx, vy)`` [m/s²]."""
    speed = math.sqrt(vx * vx + vy * vy)
    k = params[8] + params[9] * speed
    return k * vx, k * vy


@njit(cache=True)
def px4_reset(params, state, px, py, vx, vy):
    """Steady flight at ``(vx, vy)`` from ``(px, py)``: the set-point there, the tilt
    and the integrator holding the drag."""
    for i in range(state.shape[0]):
        state[i] = 0.0
    set_motion(state, px, py, vx, vy)
    state[4] = vx
    state[5] = vy
    dx, dy = _drag(params, vx, vy)
    dx, dy = _cut(dx, dy, GRAVITY * math.tan(params[5]))
    state[8] = dx
    state[9] = dy
    n = math.sqrt(dx * dx + dy * dy)
    if n > 0.0:
        tilt = math.atan(n / GRAVITY)
        state[10] = tilt * dx / n
        state[11] = tilt * dy / n


@njit(cache=True)
def px4_control(params, state, cx, cy, vx, vy, dt):
    """Steps 1–3 of the chain (the set-point, velocity control, the tilt limit) for a
    vehicle at ``(vx, vy)`` [m/s] under the command ``(cx, cy)``: the horizontal
    acceleration set-point ``(ux, uy)`` [m/s²]. Updates the set-point and the
    integrator in ``state``; reads the vehicle's last acceleration from
    ``state[12:14]`` (for the D term), which the caller keeps."""
    vel_p = params[0]
    vel_i = params[1]
    vel_d = params[2]
    acc_hor = params[3]
    jerk = params[4]
    a_tilt = GRAVITY * math.tan(params[5])
    sx = state[4]
    sy = state[5]
    sax = state[6]
    say = state[7]
    if math.isinf(acc_hor) and math.isinf(jerk):
        sx = cx
        sy = cy
        sax = 0.0
        say = 0.0
    else:  # per axis, as ManualVelocitySmoothingXY's two VelocitySmoothing filters
        sx, sax = _smooth_axis(sx, sax, cx, acc_hor, jerk, dt)
        sy, say = _smooth_axis(sy, say, cy, acc_hor, jerk, dt)
    evx = sx - vx
    evy = sy - vy
    ix, iy = _cut(state[8] + vel_i * evx * dt, state[9] + vel_i * evy * dt, a_tilt)
    ux = sax + vel_p * evx + ix - vel_d * state[12]
    uy = say + vel_p * evy + iy - vel_d * state[13]
    state[4] = sx
    state[5] = sy
    state[6] = sax
    state[7] = say
    state[8] = ix
    state[9] = iy
    return _cut(ux, uy, a_tilt)


@njit(cache=True)
def px4_step(params, state, cx, cy, dt):
    """One tick of ``dt`` [s] under the command ``(cx, cy)`` [m/s]: the new ``(px, py,
    vx, vy)``, also written to ``state``."""
    vx = state[2]
    vy = state[3]
    ux, uy = px4_control(params, state, cx, cy, vx, vy, dt)
    # 4. attitude: P on the tilt with a rate limit
    un = math.sqrt(ux * ux + uy * uy)
    tsx = 0.0
    tsy = 0.0
    if un > 0.0:
        t = math.atan(un / GRAVITY)
        tsx = t * ux / un
        tsy = t * uy / un
    rx, ry = _cut(params[6] * (tsx - state[10]), params[6] * (tsy - state[11]), params[7])
    tx = state[10] + rx * dt
    ty = state[11] + ry * dt
    # 5. the rigid body
    tn = math.sqrt(tx * tx + ty * ty)
    ax = 0.0
    ay = 0.0
    if tn > 0.0:
        g = GRAVITY * math.tan(tn) / tn
        ax = g * tx
        ay = g * ty
    dx, dy = _drag(params, vx, vy)
    ax -= dx
    ay -= dy
    state[10] = tx
    state[11] = ty
    state[12] = ax
    state[13] = ay
    return integrate(state, ax, ay, dt)
