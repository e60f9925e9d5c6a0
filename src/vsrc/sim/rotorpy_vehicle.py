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

Its steps take milliseconds (an ODE solve each), so it flies on the Python path.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass, fields

import numpy as np

from vsrc.sim.multicopter import GRAVITY, N_PX4_STATE, Px4LikeParams, px4_control, px4_reset
from vsrc.sim.vparams import check_number

__all__ = ["ALTITUDE", "LOOPS", "RotorpyParams", "RotorpyVehicle", "rotorpy_sets"]

ALTITUDE = 1.0
"""[m]: the height the quadrotor holds (vsrc's worlds are 2D)."""

_Z_P = 4.0  # [1/s] altitude: velocity from height error
_Z_D = 8.0  # [1/s²] altitude: acceleration from vertical velocity error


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
