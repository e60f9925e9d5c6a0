"""The ``px4-like`` vehicle in 3D: :mod:`vsrc.sim.multicopter`'s multicopter with PX4's
vertical chain, compiled (docs/vehicles.md, "In 3D").

PX4 treats the vertical apart from the horizontal. Each tick of ``dt`` under the
commanded velocity ``c = (cx, cy, cz)`` (world frame, z up):

1. **Horizontal set-point and velocity control**: the 2D vehicle's chain as it is
   (:func:`~vsrc.sim.multicopter.px4_control`: ``ManualVelocitySmoothingXY``'s per-axis
   acceleration and jerk limits ``MPC_ACC_HOR``, ``MPC_JERK_MAX``; the velocity PID
   ``MPC_XY_VEL_*_ACC``; the tilt limit ``MPC_TILTMAX_AIR``): the horizontal
   acceleration set-point ``a_xy``.
2. **Vertical set-point** (``ManualVelocitySmoothingZ``, as
   ``FlightTaskManualAltitudeSmoothVel`` drives it, in Position mode 3 and 4 alike): the
   target ``cz`` is cut to ``[−MPC_Z_VEL_MAX_DN, MPC_Z_VEL_MAX_UP]`` (and so is the
   velocity set-point the PID is given, as ``_positionControl`` does); the set-point
   moves toward it with the jerk limit ``MPC_JERK_MAX`` and the acceleration limit
   ``MPC_ACC_UP_MAX`` for a target upward, ``MPC_ACC_DOWN_MAX`` otherwise (PX4 picks it
   by the target's sign, not by the direction of the change; the filter is the 2D
   one, ``_smooth_axis``). **Altitude lock** (``checkPositionLock``): while the
   target is 0 and the set-point is below 0.1 m/s and 0.2 m/s², the altitude set-point
   is held (taken at the vehicle's height when the lock starts, then moved by the
   set-point's remaining velocity, as the trajectory integrates it) and the position
   loop ``MPC_Z_P·(z_lock − z)`` adds to the velocity set-point; when the target
   leaves 0 the set-point restarts from the velocity set-point last used.
3. **Vertical velocity control** (``PositionControl::_velocityControl``): ``a_z`` =
   the set-point's acceleration + ``MPC_Z_VEL_P_ACC·e + ∫ MPC_Z_VEL_I_ACC·e −
   MPC_Z_VEL_D_ACC·v̇_z``, the integral held to ±g before use; integration stops while
   the thrust is at its minimum and the error asks for less, or at its maximum and
   the error asks for more (PX4's vertical anti-windup).
4. **Thrust and tilt** (``PositionControl::_accelerationControl`` and the saturation in
   ``_velocityControl``), in specific force ``F = thrust·g/MPC_THR_HOVER``: the
   attitude is planned from ``(−a_xy, g)`` (the tilt ``atan(|a_xy|/g)``, as in 2D),
   the collective thrust gives the vertical ``g + a_z`` through that tilt, at least
   ``MPC_THR_MIN``; the vertical thrust comes first, up to ``MPC_THR_MAX`` less a
   horizontal margin ``MPC_THR_XY_MARG``, and the horizontal gets what is left; the
   attitude set-point is that of the thrust vector. So the horizontal thrust is
   ``F_z·tan(tilt)``: climbing (``F_z > g``) the vehicle accelerates harder
   horizontally than the set-point asks, descending less: PX4's coupling.
5. **Attitude**: the tilt follows its set-point as in 2D (P ``MC_ROLL_P``, rate limit
   ``MC_ROLLRATE_MAX``).
6. **Rigid body**: the thrust holds its vertical part ``F_z`` at the body's actual
   tilt ``θ`` (the 2D model's "at hover thrust", generalised), so the vehicle
   accelerates by ``F_z·tan|θ|`` along the tilt and by ``F_z − g`` up, less drag
   ``(k₁ + k₂·|v|)·v`` on the 3D velocity; semi-implicit Euler.

With ``cz = 0`` and the vehicle level at a steady height, ``a_z`` is 0, ``F_z`` is g
to the bit, and every horizontal step is the 2D kernel's (tested to 1e-12 against
:class:`~vsrc.sim.plants.Px4Like`). Not modelled: PX4's horizontal tracking
anti-windup (the 2D model's integrator bound is kept), the horizontal position lock,
the hover-thrust estimator (the hover thrust is known).

Sources: PX4-Autopilot v1.14 ``src/modules/mc_pos_control/PositionControl/
PositionControl.cpp`` (``_velocityControl``, ``_accelerationControl``: the v1.13–v1.14
form, before ``MPC_ACC_DECOUPLE``), ``src/lib/motion_planning/
ManualVelocitySmoothingZ.cpp`` (``updateTrajConstraints``, ``checkPositionLock``),
``src/modules/flight_mode_manager/tasks/ManualAltitudeSmoothVel/
FlightTaskManualAltitudeSmoothVel.cpp`` (which limits it uses), and the v1.14.3
``mc_pos_control_params.c`` for the defaults: ``MPC_Z_VEL_P_ACC`` 4, ``MPC_Z_VEL_I_ACC``
2, ``MPC_Z_VEL_D_ACC`` 0, ``MPC_ACC_UP_MAX`` 4 m/s², ``MPC_ACC_DOWN_MAX`` 3 m/s²,
``MPC_Z_VEL_MAX_UP`` 3 m/s, ``MPC_Z_VEL_MAX_DN`` 1.5 m/s, ``MPC_Z_P`` 1,
``MPC_THR_HOVER`` 0.5, ``MPC_THR_MIN`` 0.12, ``MPC_THR_MAX`` 1, ``MPC_THR_XY_MARG``
0.3. Read from stored copies of the upstream files and of a v1.14.3 tree; that they
are the v1.14.0 tag's line for line was not checked.

The kernels' state: the 2D kernel's 14 slots (``px, py, vx, vy``, the set-point, its
acceleration, the integrator, the tilt, the last acceleration), then ``pz, vz``, the
vertical set-point ``sz`` and its acceleration ``saz``, the integrator ``iz``, the last
vertical acceleration, the lock (1/0), the locked altitude and the last vertical
velocity set-point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from vsrc.sim.multicopter import (
    GRAVITY,
    N_PX4_STATE,
    Px4LikeParams,
    _cut,
    _smooth_axis,
    px4_control,
)
from vsrc.sim.vparams import check_number

__all__ = [
    "N_PX4_3D_STATE",
    "Px4Like3D",
    "Px4Like3DParams",
    "px4_3d_control",
    "px4_3d_reset",
    "px4_3d_step",
    "px4_thrust",
    "px4_vertical",
]

N_PX4_3D_STATE = N_PX4_STATE + 9

_PZ = N_PX4_STATE
_VZ = _PZ + 1
_SZ = _PZ + 2
_SAZ = _PZ + 3
_IZ = _PZ + 4
_UZ = _PZ + 5
_LOCK = _PZ + 6
_ZLOCK = _PZ + 7
_VZSP = _PZ + 8

_LOCK_SPEED = 0.1  # [m/s] ManualVelocitySmoothingZ::checkPositionLock
_LOCK_ACCEL = 0.2  # [m/s²]


@dataclass(frozen=True)
class Px4Like3DParams(Px4LikeParams):
    """The 3D ``px4-like`` vehicle's parameters: the 2D vehicle's
    (:class:`~vsrc.sim.multicopter.Px4LikeParams`) and PX4 v1.14's vertical ones, at
    their shipped defaults.

    Attributes
    ----------
    z_vel_p, z_vel_i, z_vel_d : float
        ``MPC_Z_VEL_P_ACC`` 4 [1/s], ``MPC_Z_VEL_I_ACC`` 2 [1/s²], ``MPC_Z_VEL_D_ACC`` 0.
    acc_up, acc_down : float
        ``MPC_ACC_UP_MAX`` 4 m/s², ``MPC_ACC_DOWN_MAX`` 3 m/s²: the vertical set-point's
        acceleration limit for a target up, and for one down or 0 (``inf`` with
        ``jerk=inf``: no smoothing).
    z_vel_up, z_vel_dn : float
        ``MPC_Z_VEL_MAX_UP`` 3 m/s, ``MPC_Z_VEL_MAX_DN`` 1.5 m/s: the vertical
        velocity set-point's limits.
    z_p : float
        ``MPC_Z_P`` 1 [1/s]: the altitude lock's position gain (0: no lock).
    thr_hover, thr_min, thr_max, thr_xy_marg : float
        ``MPC_THR_HOVER`` 0.5, ``MPC_THR_MIN`` 0.12, ``MPC_THR_MAX`` 1,
        ``MPC_THR_XY_MARG`` 0.3 (normalised thrust; ``thr_min < thr_hover < thr_max
        <= 1``, the margin at most 0.5).
    """

    z_vel_p: float = 4.0
    z_vel_i: float = 2.0
    z_vel_d: float = 0.0
    acc_up: float = 4.0
    acc_down: float = 3.0
    z_vel_up: float = 3.0
    z_vel_dn: float = 1.5
    z_p: float = 1.0
    thr_hover: float = 0.5
    thr_min: float = 0.12
    thr_max: float = 1.0
    thr_xy_marg: float = 0.3

    def __post_init__(self):
        super().__post_init__()
        v = "px4-like"
        s = object.__setattr__
        s(self, "z_vel_p", check_number(v, "z_vel_p", self.z_vel_p, "1/s"))
        s(self, "z_vel_i", check_number(v, "z_vel_i", self.z_vel_i, "1/s²", inclusive=True))
        s(self, "z_vel_d", check_number(v, "z_vel_d", self.z_vel_d, "-", inclusive=True))
        s(self, "acc_up", check_number(v, "acc_up", self.acc_up, "m/s²", infinite=True))
        s(self, "acc_down", check_number(v, "acc_down", self.acc_down, "m/s²", infinite=True))
        s(self, "z_vel_up", check_number(v, "z_vel_up", self.z_vel_up, "m/s"))
        s(self, "z_vel_dn", check_number(v, "z_vel_dn", self.z_vel_dn, "m/s"))
        s(self, "z_p", check_number(v, "z_p", self.z_p, "1/s", inclusive=True))
        s(self, "thr_hover", check_number(v, "thr_hover", self.thr_hover, "-", maximum=0.9))
        s(self, "thr_min", check_number(v, "thr_min", self.thr_min, "-", inclusive=True,
                                        maximum=self.thr_hover))  # fmt: skip
        s(self, "thr_max", check_number(v, "thr_max", self.thr_max, "-", minimum=self.thr_hover,
                                        maximum=1.0))  # fmt: skip
        s(self, "thr_xy_marg", check_number(v, "thr_xy_marg", self.thr_xy_marg, "-",
                                            inclusive=True, maximum=0.5))  # fmt: skip

    def kernel_params3(self) -> np.ndarray:
        """The parameters in the order :func:`px4_3d_step` reads them: the 2D kernel's
        (:meth:`kernel_params`), then the vertical gains and limits, and the thrust
        limits as specific forces [m/s²] (``thrust·g/thr_hover``)."""
        f = GRAVITY / self.thr_hover
        return np.concatenate((self.kernel_params(), [
            self.z_vel_p, self.z_vel_i, self.z_vel_d, self.acc_up, self.acc_down,
            self.z_vel_up, self.z_vel_dn, self.z_p, self.thr_min * f, self.thr_max * f,
            self.thr_xy_marg * f,
        ]))  # fmt: skip


@njit(cache=True)
def px4_vertical(params, state, cz, pz, vz, dt):
    """Steps 2–3 of the chain (the vertical set-point with its altitude lock, the
    vertical velocity PID) for a vehicle at height ``pz`` [m] climbing at ``vz`` [m/s]
    under the vertical command ``cz`` [m/s]: the vertical acceleration set-point [m/s²]
    and the vertical velocity error the integrator would take (the caller applies the
    anti-windup: :func:`px4_thrust`). Updates the set-point, the lock and reads the
    integrator and the last vertical acceleration from ``state``."""
    jerk = params[4]
    z_vel_up = params[15]
    z_vel_dn = params[16]
    z_p = params[17]
    target = min(max(cz, -z_vel_dn), z_vel_up)
    acc = params[13] if target > 0.0 else params[14]
    sz = state[_SZ]
    saz = state[_SAZ]
    if math.isinf(acc) and math.isinf(jerk):
        sz = target
        saz = 0.0
    else:
        sz, saz = _smooth_axis(sz, saz, target, acc, jerk, dt)
    vz_sp = sz
    if z_p > 0.0 and target == 0.0 and abs(sz) < _LOCK_SPEED and abs(saz) < _LOCK_ACCEL:
        if state[_LOCK] == 0.0:
            state[_LOCK] = 1.0
            state[_ZLOCK] = pz
        else:  # the trajectory integrates its remaining velocity
            state[_ZLOCK] += sz * dt
        vz_sp = sz + z_p * (state[_ZLOCK] - pz)
    elif state[_LOCK] != 0.0:  # unlock: restart from the velocity set-point last used
        state[_LOCK] = 0.0
        sz = state[_VZSP]
        vz_sp = sz
    vz_sp = min(max(vz_sp, -z_vel_dn), z_vel_up)  # PositionControl::_positionControl
    state[_SZ] = sz
    state[_SAZ] = saz
    state[_VZSP] = vz_sp
    iz = min(max(state[_IZ], -GRAVITY), GRAVITY)
    ez = vz_sp - vz
    az = saz + params[10] * ez + iz - params[12] * state[_UZ]
    state[_IZ] = iz
    return az, ez


@njit(cache=True)
def px4_thrust(params, ux, uy, az):
    """Step 4 (thrust and tilt) for the horizontal acceleration set-point ``(ux, uy)``
    (tilt-limited) and the vertical one ``az`` [m/s²]: ``(fz, fxy, tilt, saturated,
    at_min, at_max)``: the thrust's vertical and horizontal parts as specific forces
    [m/s²], the tilt set-point [rad] along ``(ux, uy)``, whether the saturation changed
    the thrust's direction, and whether the vertical thrust is at its minimum or its
    maximum (for the anti-windup)."""
    f_min = params[18]
    f_max = params[19]
    f_marg = params[20]
    un = math.sqrt(ux * ux + uy * uy)
    # _accelerationControl: body z from (-u, g); the collective gives g + az vertically
    fz = GRAVITY + az
    cos_t = GRAVITY / math.sqrt(un * un + GRAVITY * GRAVITY)
    if fz / cos_t < f_min:  # the collective at least MPC_THR_MIN
        fz = f_min * cos_t
    fxy = fz * un / GRAVITY
    at_min = fz <= f_min
    at_max = fz >= f_max
    # vertical first, keeping a horizontal margin; then what is left for the horizontal
    saturated = False
    alloc = min(fxy, f_marg)
    fz_max = math.sqrt(f_max * f_max - alloc * alloc)
    if fz > fz_max:
        fz = fz_max
        saturated = True
    left = f_max * f_max - fz * fz
    fxy_max = math.sqrt(left) if left > 0.0 else 0.0
    if fxy > fxy_max:
        fxy = fxy_max
        saturated = True
    tilt = math.atan2(fxy, fz) if saturated else math.atan(un / GRAVITY)
    return fz, fxy, tilt, saturated, at_min, at_max


@njit(cache=True)
def px4_3d_reset(params, state, px, py, pz, vx, vy, vz):
    """Steady flight at ``(vx, vy, vz)`` from ``(px, py, pz)``: the set-points there,
    the tilt and the integrators holding the drag (the 2D reset's arithmetic when
    ``vz`` is 0)."""
    for i in range(state.shape[0]):
        state[i] = 0.0
    state[0] = px
    state[1] = py
    state[2] = vx
    state[3] = vy
    state[4] = vx
    state[5] = vy
    state[_PZ] = pz
    state[_VZ] = vz
    state[_SZ] = vz
    state[_VZSP] = vz
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    k = params[8] + params[9] * speed
    dx, dy = _cut(k * vx, k * vy, GRAVITY * math.tan(params[5]))
    dz = k * vz
    state[_IZ] = min(max(dz, -GRAVITY), GRAVITY)
    fz = GRAVITY + state[_IZ]
    if dz != 0.0:  # the horizontal thrust is fz·u/g: hold the drag with it
        dx *= GRAVITY / fz
        dy *= GRAVITY / fz
    state[8] = dx
    state[9] = dy
    n = math.sqrt(dx * dx + dy * dy)
    if n > 0.0:
        tilt = math.atan(n / GRAVITY)
        state[10] = tilt * dx / n
        state[11] = tilt * dy / n


@njit(cache=True)
def px4_3d_control(params, state, cx, cy, cz, vx, vy, pz, vz, dt):
    """Steps 1–4 of the chain for a vehicle at height ``pz`` [m] moving at ``(vx, vy,
    vz)`` [m/s] under the command ``(cx, cy, cz)``: ``(ux, uy, fz, fxy, tilt)``, the
    horizontal acceleration set-point [m/s²] (its direction is the thrust's), the
    thrust's vertical and horizontal parts as specific forces [m/s²] and the tilt
    set-point [rad]. Updates the set-points, the lock and the integrators in
    ``state``; reads the last accelerations from it (the D terms), which the caller
    keeps."""
    ux, uy = px4_control(params, state, cx, cy, vx, vy, dt)
    az, ez = px4_vertical(params, state, cz, pz, vz, dt)
    fz, fxy, tilt, saturated, at_min, at_max = px4_thrust(params, ux, uy, az)
    if (at_min and ez <= 0.0) or (at_max and ez >= 0.0):  # vertical anti-windup
        ez = 0.0
    state[_IZ] += params[11] * ez * dt
    return ux, uy, fz, fxy, tilt


@njit(cache=True)
def px4_3d_step(params, state, cx, cy, cz, dt):
    """One tick of ``dt`` [s] under the command ``(cx, cy, cz)`` [m/s]: the new ``(px,
    py, pz, vx, vy, vz)``, also written to ``state``."""
    vx = state[2]
    vy = state[3]
    vz = state[_VZ]
    ux, uy, fz, fxy, t = px4_3d_control(params, state, cx, cy, cz, vx, vy, state[_PZ], vz, dt)
    un = math.sqrt(ux * ux + uy * uy)
    tsx = 0.0
    tsy = 0.0
    if un > 0.0:
        tsx = t * ux / un
        tsy = t * uy / un
    # 5. attitude: P on the tilt with a rate limit (the 2D kernel's)
    rx, ry = _cut(params[6] * (tsx - state[10]), params[6] * (tsy - state[11]), params[7])
    tx = state[10] + rx * dt
    ty = state[11] + ry * dt
    # 6. the rigid body: the vertical thrust fz at the actual tilt
    tn = math.sqrt(tx * tx + ty * ty)
    ax = 0.0
    ay = 0.0
    if tn > 0.0:
        g = fz * math.tan(tn) / tn
        ax = g * tx
        ay = g * ty
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    k = params[8] + params[9] * speed
    ax -= k * vx
    ay -= k * vy
    a_up = (fz - GRAVITY) - k * vz
    state[10] = tx
    state[11] = ty
    state[12] = ax
    state[13] = ay
    state[_UZ] = a_up
    vx = state[2] + ax * dt
    vy = state[3] + ay * dt
    vz = vz + a_up * dt
    px = state[0] + vx * dt
    py = state[1] + vy * dt
    pz = state[_PZ] + vz * dt
    state[0] = px
    state[1] = py
    state[2] = vx
    state[3] = vy
    state[_PZ] = pz
    state[_VZ] = vz
    return px, py, pz, vx, vy, vz


class Px4Like3D:
    """The ``px4-like`` multicopter in space (module notes), for
    :class:`~vsrc.engine.flight3d.Flight3D`.

    Parameters
    ----------
    params : Px4Like3DParams, optional
        PX4 v1.14's shipped defaults.
    """

    name = "px4-like"

    def __init__(self, params: Px4Like3DParams | None = None):
        self.params = Px4Like3DParams() if params is None else params
        if not isinstance(self.params, Px4Like3DParams):
            raise ValueError(
                f"px4-like: params must be a Px4Like3DParams, got {type(self.params).__name__}"
            )
        self._params = self.params.kernel_params3()
        self.state = np.zeros(N_PX4_3D_STATE)
        self.reset(np.zeros(3), np.zeros(3))

    def __repr__(self) -> str:
        return f"Px4Like3D({self.params!r})"

    @property
    def spec(self) -> str:
        """The spec that builds this vehicle (:func:`vsrc.sim.vehicles3d.make_vehicle3`)."""
        items = ",".join(f"{f.name}={getattr(self.params, f.name)!r}" for f in fields(self.params))
        return f"px4-like:{items}"

    @property
    def position(self) -> np.ndarray:
        """The position [m]."""
        return np.array((self.state[0], self.state[1], self.state[_PZ]))

    @property
    def velocity(self) -> np.ndarray:
        """The velocity [m/s]."""
        return np.array((self.state[2], self.state[3], self.state[_VZ]))

    def reset(self, position, velocity) -> None:
        """Steady flight at ``velocity`` [m/s] from ``position`` [m]."""
        p = [float(x) for x in position]
        v = [float(x) for x in velocity]
        px4_3d_reset(self._params, self.state, p[0], p[1], p[2], v[0], v[1], v[2])

    def correct(self, position, velocity) -> None:
        """Solid surfaces moved the vehicle: its position and velocity are set, and the
        rest of its state (the set-point smoothing, the altitude lock, the integrators)
        stays, as the 2D plant's ``correct_twin``."""
        p = [float(x) for x in position]
        v = [float(x) for x in velocity]
        self.state[0], self.state[1], self.state[_PZ] = p
        self.state[2], self.state[3], self.state[_VZ] = v

    def step(self, command, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """One tick of ``dt`` [s] under ``command`` [m/s]: the new position and velocity."""
        c = [float(x) for x in command]
        px, py, pz, vx, vy, vz = px4_3d_step(self._params, self.state, c[0], c[1], c[2],
                                             float(dt))  # fmt: skip
        return np.array((px, py, pz)), np.array((vx, vy, vz))
