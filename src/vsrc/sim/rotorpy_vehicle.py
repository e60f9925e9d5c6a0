"""``rotorpy:SET``: the quadrotor of the multirotor simulator rotorpy (UPenn; PyPI
``rotorpy``, the ``[vehicles]`` extra) as a vsrc vehicle (docs/vehicles.md).

rotorpy's ``Multirotor`` integrates the rigid body with rotor dynamics, rotor drag and
parasitic drag (``scipy.integrate.solve_ivp`` over each tick). ``SET`` names one of its
parameter sets: ``hummingbird`` (AscTec Hummingbird, 0.5 kg), ``crazyflie`` (30 g),
``crazyfliebrushless``, ``px4_sihsim_quadx`` (PX4's simulated 1 kg quadrotor), i.e. the
module ``rotorpy.vehicles.SET_params``.

**The velocity loop** (``loop``). rotorpy's own ``cmd_vel`` abstraction is a P loop on
velocity (gain ``k_v`` of the parameter set, 10 1/s for the Hummingbird) with no tilt or
acceleration limit, which no autopilot flies: commanded 5 m/s at rest it tilts past
55°. vsrc flies the quadrotor through ``cmd_acc`` (a mass-normalised thrust vector,
rotorpy's SE(3) attitude loop under it) with an altitude hold at the start's height
(PD on z: 4 1/s and 8 1/s²) and one of:

* ``loop="p"`` (default): rotorpy's P loop on velocity (``k_v``) with the limit every
  multicopter autopilot has, the tilt: the horizontal acceleration is cut to
  ``g·tan(tilt_max)``, ``tilt_max`` = 45° (PX4's ``MPC_TILTMAX_AIR``; ArduPilot's
  ``ANGLE_MAX`` is 30°–45°);
* ``loop="px4"``: the velocity controller of ``px4-like``
  (:func:`vsrc.sim.multicopter.px4_control`: PX4 v1.14's Position-mode set-point
  smoothing ``MPC_ACC_HOR``/``MPC_JERK_MAX``, velocity PID ``MPC_XY_VEL_*_ACC``, the
  tilt limit, shipped defaults). On the Hummingbird's rotor drag (0.45 1/s) PX4's
  default integrator (0.4 1/s²) winds up: after a stop from cruise it creeps on at
  ~0.2 m/s for seconds, so no filter can stop it at a wall; a real airframe would be
  tuned;
* ``loop="cmd_vel"``: rotorpy's own loop, unlimited (to reproduce it).

Constant wind (``wind_x``, ``wind_y`` [m/s], world frame) enters rotorpy's
aerodynamics as the air's velocity.

**In 3D** (:class:`Rotorpy3D`, for :class:`~vsrc.engine.flight3d.Flight3D`) the vehicle
starts at the height it is reset at and flies a commanded vertical velocity ``cz``
instead of holding :data:`ALTITUDE`, through the same loops:

* ``loop="p"``: the altitude hold's velocity loop takes ``cz`` (``8·(vz_sp − vz)``);
  while ``cz`` is 0 it holds the height where the climb rate fell below 0.1 m/s
  (``vz_sp = 4·(z_lock − z)``, the 2D hold's P loop, and PX4's stick-centred altitude
  lock), so that with ``cz = 0`` from a start at 1 m it flies as the 2D vehicle
  (tested to 1e-12). The vertical thrust is kept at least 0.24 g (PX4's
  ``MPC_THR_MIN``/``MPC_THR_HOVER``, 0.12/0.5): asked to stop a fast climb, the P
  loop would otherwise ask for a thrust pointing down, and rotorpy's attitude loop
  turns the vehicle over to give it;
* ``loop="px4"``: PX4's vertical chain and thrust of the 3D ``px4-like``
  (:func:`vsrc.sim.px4like3d.px4_3d_control`: ``ManualVelocitySmoothingZ``'s limits
  ``MPC_ACC_UP_MAX``/``MPC_ACC_DOWN_MAX``/``MPC_Z_VEL_MAX_UP``/``MPC_Z_VEL_MAX_DN``,
  the altitude lock, the vertical PID ``MPC_Z_VEL_*_ACC``, the tilt planned from
  ``(−a_xy, g)`` and the thrust's saturation): rotorpy is given PX4's thrust vector;
* ``loop="cmd_vel"``: rotorpy's own loop on ``(cx, cy, cz)``.

Its steps take milliseconds (an ODE solve each), so it flies on the Python path.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass, fields

import numpy as np

from vsrc.sim.multicopter import GRAVITY, N_PX4_STATE, Px4LikeParams, px4_control, px4_reset
from vsrc.sim.vparams import check_number

__all__ = ["ALTITUDE", "LOOPS", "Rotorpy3D", "RotorpyParams", "RotorpyVehicle", "rotorpy_sets"]

ALTITUDE = 1.0
"""[m]: the height the quadrotor holds (vsrc's worlds are 2D)."""

_Z_P = 4.0  # [1/s] altitude: velocity from height error
_Z_D = 8.0  # [1/s²] altitude: acceleration from vertical velocity error
_Z_LOCK = 0.1  # [m/s] 3D: the height is locked once the climb rate is below this
_F_MIN = 0.12 / 0.5 * GRAVITY  # [m/s²] 3D: the least vertical thrust (PX4's defaults)


def rotorpy_sets() -> tuple[str, ...]:
    """The parameter sets this rotorpy ships (``rotorpy.vehicles.*_params``)."""
    import pkgutil

    import rotorpy.vehicles as vehicles

    return tuple(
        sorted(
            m.name[: -len("_params")]
            for m in pkgutil.iter_modules(vehicles.__path__)
            if m.name.endswith("_params")
        )
    )


LOOPS = ("p", "px4", "cmd_vel")
"""The velocity loops a ``rotorpy:SET`` vehicle can fly (module notes)."""


@dataclass(frozen=True)
class RotorpyParams:
    """A ``rotorpy:SET`` vehicle's parameters.

    Attributes
    ----------
    loop : {"p", "px4", "cmd_vel"}
        The velocity loop (module notes).
    tilt_max : float
        The tilt limit [deg] of the ``p`` and ``px4`` loops, 0–89 (45: PX4's
        ``MPC_TILTMAX_AIR``).
    vel_p, vel_i, vel_d, acc_hor, jerk : float
        The ``px4`` loop's gains and set-point limits (PX4 v1.14's defaults, as
        :class:`~vsrc.sim.multicopter.Px4LikeParams`).
    wind_x, wind_y : float
        Constant wind [m/s], world frame, ±50.
    """

    loop: str = "p"
    tilt_max: float = 45.0
    vel_p: float = 1.8
    vel_i: float = 0.4
    vel_d: float = 0.2
    acc_hor: float = 3.0
    jerk: float = 8.0
    wind_x: float = 0.0
    wind_y: float = 0.0

    def __post_init__(self):
        v = "rotorpy"
        s = object.__setattr__
        if self.loop not in LOOPS:
            raise ValueError(f"rotorpy: loop must be one of {', '.join(LOOPS)}, got {self.loop!r}")
        loop = Px4LikeParams(self.vel_p, self.vel_i, self.vel_d, self.acc_hor, self.jerk,
                             self.tilt_max)  # fmt: skip
        for f in ("vel_p", "vel_i", "vel_d", "acc_hor", "jerk", "tilt_max"):
            s(self, f, getattr(loop, f))
        for f in ("wind_x", "wind_y"):
            s(self, f, check_number(v, f, getattr(self, f), "m/s", minimum=-50.0, maximum=50.0,
                                    inclusive=True))  # fmt: skip

    def px4(self) -> np.ndarray:
        """The ``px4`` loop's parameters for :func:`px4_control`."""
        return Px4LikeParams(
            self.vel_p, self.vel_i, self.vel_d, self.acc_hor, self.jerk, self.tilt_max
        ).kernel_params()


class RotorpyVehicle:
    """rotorpy's ``Multirotor`` of parameter set ``name`` as a :class:`~vsrc.sim.Plant`.

    Parameters
    ----------
    name : str
        The parameter set (:func:`rotorpy_sets`), e.g. ``"hummingbird"``.
    params : RotorpyParams, optional

    Raises
    ------
    ValueError
        One line if rotorpy is not installed (``pip install 'vsrc[vehicles]'``) or has no
        such parameter set.
    """

    def __init__(self, name: str = "hummingbird", params: RotorpyParams | None = None):
        self.name = name
        self.params = RotorpyParams() if params is None else params
        try:
            from rotorpy.vehicles.multirotor import Multirotor
        except ImportError:
            raise ValueError(
                "vehicle rotorpy needs the rotorpy package: pip install 'vsrc[vehicles]'"
            ) from None
        try:
            quad = importlib.import_module(f"rotorpy.vehicles.{name}_params").quad_params
        except (ImportError, AttributeError):
            raise ValueError(
                f"vehicle rotorpy: unknown parameter set {name!r}; known: "
                + ", ".join(rotorpy_sets())
            ) from None
        abstraction = "cmd_vel" if self.params.loop == "cmd_vel" else "cmd_acc"
        self._quad = Multirotor(quad, control_abstraction=abstraction)
        self._k_v = float(quad.get("k_v", 10.0))
        self._tan_tilt = math.tan(math.radians(self.params.tilt_max))
        self._hover = math.sqrt(quad["mass"] * GRAVITY / (quad["num_rotors"] * quad["k_eta"]))
        self._rotors = int(quad["num_rotors"])
        self._loop = self.params.px4()
        self._ctl = np.zeros(N_PX4_STATE)
        self._wind = np.array([self.params.wind_x, self.params.wind_y, 0.0])
        self.state: dict = {}
        self.reset(np.zeros(2), np.zeros(2))

    def __repr__(self) -> str:
        return f"RotorpyVehicle({self.name!r}, {self.params!r})"

    @property
    def spec(self) -> str:
        """The ``--vehicle`` spec that builds this vehicle."""
        items = ",".join(f"{f.name}={getattr(self.params, f.name)}" for f in fields(self.params))
        return f"rotorpy:{self.name}:{items}"

    def reset(self, position, velocity) -> None:
        """Hover at ``position`` [m] (at :data:`ALTITUDE`), level, moving at ``velocity``
        [m/s], the controller in steady flight there."""
        self.state = {
            "x": np.array([float(position[0]), float(position[1]), ALTITUDE]),
            "v": np.array([float(velocity[0]), float(velocity[1]), 0.0]),
            "q": np.array([0.0, 0.0, 0.0, 1.0]),
            "w": np.zeros(3),
            "wind": self._wind.copy(),
            "rotor_speeds": np.full(self._rotors, self._hover),
        }
        px4_reset(self._loop, self._ctl, float(position[0]), float(position[1]),
                  float(velocity[0]), float(velocity[1]))  # fmt: skip
        self._ctl[8:12] = 0.0  # rotorpy's drag is its own: no integrator, level

    def correct(self, position, velocity) -> None:
        """The walls moved the vehicle: its horizontal position and velocity are set;
        its attitude, rotors and controller stay."""
        self.state["x"][:2] = (float(position[0]), float(position[1]))
        self.state["v"][:2] = (float(velocity[0]), float(velocity[1]))

    def tilt(self) -> float:
        """The body's tilt from vertical [deg]."""
        x, y, z, w = self.state["q"]
        up = 1.0 - 2.0 * (x * x + y * y)  # the body z axis's world z component
        return math.degrees(math.acos(max(-1.0, min(1.0, up))))

    def step(self, command, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """One tick of ``dt`` [s] under ``command`` [m/s]: the new horizontal (position
        [m], velocity [m/s])."""
        s = self.state
        v = s["v"]
        loop = self.params.loop
        if loop == "cmd_vel":
            control = {"cmd_v": np.array([float(command[0]), float(command[1]), 0.0])}
        else:
            vz_sp = _Z_P * (ALTITUDE - s["x"][2])
            uz = _Z_D * (vz_sp - v[2])
            if loop == "px4":
                ux, uy = px4_control(self._loop, self._ctl, float(command[0]), float(command[1]),
                                     float(v[0]), float(v[1]), float(dt))  # fmt: skip
            else:
                ux = self._k_v * (float(command[0]) - v[0])
                uy = self._k_v * (float(command[1]) - v[1])
            # the thrust's tilt from vertical at most tilt_max (ControlMath::limitTilt)
            limit = max(GRAVITY + uz, 0.0) * self._tan_tilt
            n = math.hypot(ux, uy)
            if n > limit:
                ux *= limit / n
                uy *= limit / n
            control = {"cmd_acc": np.array([ux, uy, GRAVITY + uz])}
        s["wind"] = self._wind.copy()
        before = v[:2].copy()
        self.state = s = self._quad.step(s, control, dt)
        self._ctl[12:14] = (s["v"][:2] - before) / dt
        return s["x"][:2].copy(), s["v"][:2].copy()


class Rotorpy3D(RotorpyVehicle):
    """rotorpy's ``Multirotor`` of parameter set ``name`` in space (module notes, "In
    3D"): positions and velocities of shape (3,), z up, the command's z the vertical
    velocity.

    Parameters
    ----------
    name : str
        The parameter set (:func:`rotorpy_sets`).
    params : RotorpyParams, optional
        The loop and its parameters; the ``px4`` loop's vertical parameters are
        :class:`~vsrc.sim.px4like3d.Px4Like3DParams`' defaults (PX4 v1.14's).
    """

    def __init__(self, name: str = "hummingbird", params: RotorpyParams | None = None):
        from vsrc.sim.px4like3d import N_PX4_3D_STATE, Px4Like3DParams

        p = RotorpyParams() if params is None else params
        self._loop3 = Px4Like3DParams(p.vel_p, p.vel_i, p.vel_d, p.acc_hor, p.jerk,
                                      p.tilt_max).kernel_params3()  # fmt: skip
        self._ctl3 = np.zeros(N_PX4_3D_STATE)
        self._z_lock: float | None = None
        super().__init__(name, params)

    def __repr__(self) -> str:
        return f"Rotorpy3D({self.name!r}, {self.params!r})"

    def reset(self, position, velocity) -> None:
        """Hover at ``position`` [m] (a 2D position: at :data:`ALTITUDE`), level, moving
        at ``velocity`` [m/s], the controller in steady flight there and the height
        locked if it is not climbing."""
        from vsrc.sim.px4like3d import _IZ, px4_3d_reset

        p = [float(x) for x in position] + ([ALTITUDE] if len(position) == 2 else [])
        v = [float(x) for x in velocity] + ([0.0] if len(velocity) == 2 else [])
        self.state = {
            "x": np.array(p),
            "v": np.array(v),
            "q": np.array([0.0, 0.0, 0.0, 1.0]),
            "w": np.zeros(3),
            "wind": self._wind.copy(),
            "rotor_speeds": np.full(self._rotors, self._hover),
        }
        px4_3d_reset(self._loop3, self._ctl3, *p, *v)
        self._ctl3[8:12] = 0.0  # rotorpy's drag is its own: no integrators, level
        self._ctl3[_IZ] = 0.0
        self._z_lock = p[2] if abs(v[2]) < _Z_LOCK else None

    def correct(self, position, velocity) -> None:
        """Something moved the vehicle: its position and velocity are set; its
        attitude, rotors and controller stay."""
        self.state["x"] = np.array([float(x) for x in position])
        self.state["v"] = np.array([float(x) for x in velocity])

    def step(self, command, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """One tick of ``dt`` [s] under ``command`` [m/s]: the new (position [m],
        velocity [m/s]), both of shape (3,)."""
        from vsrc.sim.px4like3d import _UZ, px4_3d_control

        s = self.state
        x, v = s["x"], s["v"]
        cx, cy, cz = (float(c) for c in command)
        loop = self.params.loop
        if loop == "cmd_vel":
            control = {"cmd_v": np.array([cx, cy, cz])}
        elif loop == "px4":
            ux, uy, fz, fxy, _ = px4_3d_control(self._loop3, self._ctl3, cx, cy, cz, float(v[0]),
                                                float(v[1]), float(x[2]), float(v[2]),
                                                float(dt))  # fmt: skip
            un = math.hypot(ux, uy)
            fx, fy = (fxy * ux / un, fxy * uy / un) if un > 0.0 else (0.0, 0.0)
            control = {"cmd_acc": np.array([fx, fy, fz])}
        else:
            if cz != 0.0:
                self._z_lock = None
                vz_sp = cz
            else:
                if self._z_lock is None and abs(v[2]) < _Z_LOCK:
                    self._z_lock = float(x[2])
                vz_sp = 0.0 if self._z_lock is None else _Z_P * (self._z_lock - x[2])
            # the vertical thrust at least MPC_THR_MIN/MPC_THR_HOVER of hover: never down
            fz = max(GRAVITY + _Z_D * (vz_sp - v[2]), _F_MIN)
            ux = self._k_v * (cx - v[0])
            uy = self._k_v * (cy - v[1])
            # the thrust's tilt from vertical at most tilt_max (ControlMath::limitTilt)
            limit = fz * self._tan_tilt
            n = math.hypot(ux, uy)
            if n > limit:
                ux *= limit / n
                uy *= limit / n
            control = {"cmd_acc": np.array([ux, uy, fz])}
        s["wind"] = self._wind.copy()
        before = v.copy()
        self.state = s = self._quad.step(s, control, dt)
        accel = (s["v"] - before) / dt
        self._ctl3[12:14] = accel[:2]
        self._ctl3[_UZ] = accel[2]
        return s["x"].copy(), s["v"].copy()
