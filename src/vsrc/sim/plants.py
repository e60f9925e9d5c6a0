"""Vehicles (plants): what flies the commanded velocity, apart from the law that commands it.

A law assumes its vehicle brakes at ``Params.a_max``; a vehicle has its own physics.
The simulator flies any object that satisfies :class:`Plant`: it calls
:meth:`Plant.step` once per 10 ms tick with the controller's command and applies the
walls' contact rule to the state it returns (:func:`vsrc.sim.contact.resolve_contact`),
telling the plant the corrected state through :meth:`Plant.reset`
(docs/method.md §6).

Built-in vehicles are named by a spec, ``NAME`` or ``NAME:key=value,…``
(:func:`make_vehicle`; ``vsrc simulate --vehicle …``):

==============  ===================================================  =================
name            vehicle                                              parameters
==============  ===================================================  =================
``point-mass``  the paper's point mass (§III-A): the velocity moves  ``PointMassParams``
                toward the command by at most ``a_max·dt``, then
                ``p += v·dt``
``lag``         a first-order velocity lag with a pure delay and     ``LagParams``
                acceleration and jerk limits (:mod:`vsrc.sim.lag`)
``px4-like``    a multicopter under a velocity controller after      ``Px4LikeParams``
                PX4's ``mc_pos_control`` (:mod:`vsrc.sim.multicopter`)
``rotorpy:SET`` rotorpy's ``Multirotor``, parameter set ``SET``       ``RotorpyParams``
                (``hummingbird``, ``crazyflie``, …), under vsrc's
                PX4-style velocity loop; the ``[vehicles]`` extra,
                Python path (:mod:`vsrc.sim.rotorpy_vehicle`)
==============  ===================================================  =================

The compiled vehicles have a *compiled twin* (:meth:`CompiledPlant.compiled`, a
:class:`PlantArgs`): the same step as a numba kernel (:func:`plant_step`, dispatched
by the plant's code), so that a trial flies it in compiled code; the Python class
calls the same kernel, so both paths are one implementation. A vehicle written by a
user needs no twin: it flies on the Python path.

Examples
--------
>>> import numpy as np
>>> plant = make_vehicle("point-mass")
>>> plant.reset(np.zeros(2), np.zeros(2))
>>> p, v = plant.step(np.array([5.0, 0.0]), 0.01)  # from rest: 0.35 m/s a tick
>>> v.round(12).tolist(), p.round(12).tolist()
([0.35, 0.0], [0.0035, 0.0])
>>> make_vehicle("point-mass:a_max=20").params
PointMassParams(a_max=20.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numba import njit

from vsrc.sim.lag import LagParams, lag_reset, lag_state, lag_step
from vsrc.sim.motion import set_motion
from vsrc.sim.multicopter import N_PX4_STATE, Px4LikeParams, px4_reset, px4_step

__all__ = [
    "DEFAULT_VEHICLE",
    "LAG",
    "N_STATE",
    "POINT_MASS",
    "PX4_LIKE",
    "CompiledPlant",
    "Lag",
    "LagParams",
    "Plant",
    "PlantArgs",
    "PointMass",
    "PointMassParams",
    "Px4Like",
    "Px4LikeParams",
    "correct_twin",
    "make_vehicle",
    "plant_reset",
    "plant_step",
    "reset_twin",
    "step_twin",
    "point_mass_step",
    "vehicle_names",
    "vehicle_spec",
]

DEFAULT_VEHICLE = "point-mass"
"""The vehicle a trial flies unless told otherwise: the paper's point mass."""

POINT_MASS = 0
"""The compiled twin's code of :class:`PointMass`."""
LAG = 1
"""The compiled twin's code of :class:`Lag`."""
PX4_LIKE = 2
"""The compiled twin's code of :class:`Px4Like`."""

N_STATE = 4
"""Slots of a compiled plant's state every plant has: ``px, py, vx, vy``."""


@runtime_checkable
class Plant(Protocol):
    """A vehicle: it flies a commanded velocity for one tick at a time.

    Any class with these two methods is a plant; it keeps its own state (position,
    velocity and whatever else its dynamics needs). Positions are [m], velocities
    [m/s], world frame, arrays of shape (2,).
    """

    def reset(self, position: np.ndarray, velocity: np.ndarray) -> None:
        """Put the vehicle at ``position`` moving at ``velocity`` (a new trial, or the
        state the walls left it in after a step). A plant may also define
        ``correct(position, velocity)``: the walls' corrections then go there instead,
        so that it can keep its internal state (a controller, a delay line) through a
        contact."""

    def step(self, command: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Fly one tick of ``dt`` seconds under the commanded velocity ``command``;
        return the new (position, velocity), world frame [m, m/s]."""


class PlantArgs(NamedTuple):
    """A plant's compiled twin, as :func:`plant_step` takes it.

    Attributes
    ----------
    code : int
        Which dynamics (:data:`POINT_MASS`, …).
    params : ndarray of float64
        Its parameters, in the order its kernel reads them.
    state : ndarray of float64
        Its state, written by the kernels: position [m] and velocity [m/s] in the first
        :data:`N_STATE` slots, then whatever else its dynamics keeps.
    """

    code: int
    params: np.ndarray
    state: np.ndarray


@dataclass(frozen=True)
class PointMassParams:
    """The paper's point mass (docs/method.md §6).

    Attributes
    ----------
    a_max : float
        Largest change of velocity [m/s²]: the vehicle's braking and acceleration
        limit. The paper's 35 m/s² (Table I), reported for a high-power quadrotor.
        This is the vehicle's physics; the law's assumption is ``Params.a_max``.
    """

    a_max: float = 35.0

    def __post_init__(self):
        a = self.a_max
        if (
            isinstance(a, bool)
            or not isinstance(a, int | float)
            or not (math.isfinite(a) and a > 0)
        ):
            raise ValueError(f"point-mass: a_max must be a finite number > 0 [m/s²], got {a!r}")
        object.__setattr__(self, "a_max", float(a))

    def kernel_params(self) -> np.ndarray:
        """The parameters in the order the kernel reads them."""
        return np.array([self.a_max])


class CompiledPlant:
    """A built-in vehicle with a compiled twin: its :meth:`step` and :meth:`reset` are
    the kernels the compiled loop runs (:func:`plant_step`, :func:`plant_reset`), on
    one shared state. Subclasses set ``NAME``, ``CODE`` and ``PARAMS`` (the parameter
    class) and may size the state (:meth:`_state`)."""

    NAME = ""
    CODE = -1
    PARAMS: type = object

    def __init__(self, params=None):
        self.params = self.PARAMS() if params is None else params
        if not isinstance(self.params, self.PARAMS):
            raise ValueError(
                f"{self.NAME}: params must be a {self.PARAMS.__name__}, "
                f"got {type(self.params).__name__}"
            )
        self._args = PlantArgs(self.CODE, self.params.kernel_params(), self._state())

    def _state(self) -> np.ndarray:
        return np.zeros(N_STATE)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params!r})"

    def compiled(self) -> PlantArgs:
        """The compiled twin: :func:`plant_step` on it is this plant's :meth:`step`
        (the two share the state)."""
        return self._args

    def reset(self, position, velocity) -> None:
        """Put the vehicle at ``position`` [m] in steady flight at ``velocity`` [m/s]."""
        plant_reset(self._args, float(position[0]), float(position[1]), float(velocity[0]),
                    float(velocity[1]))  # fmt: skip

    def step(self, command, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """One tick under ``command`` [m/s]: the new (position [m], velocity [m/s])."""
        px, py, vx, vy = plant_step(self._args, float(command[0]), float(command[1]), float(dt))
        return np.array((px, py)), np.array((vx, vy))


class PointMass(CompiledPlant):
    """The paper's point mass as a :class:`Plant` (docs/method.md §6, paper §III-A).

    Each tick the velocity moves toward the command by at most ``a_max·dt`` (the change
    is cut to that length, keeping its direction), then the position moves with the new
    velocity (semi-implicit Euler).

    Parameters
    ----------
    params : PointMassParams, optional
        Table I's ``a_max`` = 35 m/s² by default.
    """

    NAME = "point-mass"
    CODE = POINT_MASS
    PARAMS = PointMassParams


class Lag(CompiledPlant):
    """A velocity loop as a first-order lag with a pure delay and acceleration and jerk
    limits (:mod:`vsrc.sim.lag`).

    Parameters
    ----------
    params : LagParams, optional
    """

    NAME = "lag"
    CODE = LAG
    PARAMS = LagParams

    def _state(self) -> np.ndarray:
        return lag_state(self.params)


class Px4Like(CompiledPlant):
    """A multicopter under a velocity controller after PX4's ``mc_pos_control``
    (:mod:`vsrc.sim.multicopter`).

    Parameters
    ----------
    params : Px4LikeParams, optional
        PX4 v1.14's shipped defaults.
    """

    NAME = "px4-like"
    CODE = PX4_LIKE
    PARAMS = Px4LikeParams

    def _state(self) -> np.ndarray:
        return np.zeros(N_PX4_STATE)


@njit(cache=True)
def point_mass_step(a_max, px, py, vx, vy, cx, cy, dt):
    """The point mass's tick (:class:`PointMass`): ``(px, py, vx, vy)`` after ``dt`` [s]
    from ``p`` [m], ``v`` [m/s] under the command ``c`` [m/s], with ``a_max`` [m/s²]."""
    dvx = cx - vx
    dvy = cy - vy
    n = math.sqrt(dvx * dvx + dvy * dvy)
    limit = a_max * dt
    if n > limit:
        dvx *= limit / n
        dvy *= limit / n
    vx = vx + dvx
    vy = vy + dvy
    return px + vx * dt, py + vy * dt, vx, vy


@njit(cache=True)
def plant_step(plant, cx, cy, dt):
    """One tick of the compiled plant ``plant`` (a :class:`PlantArgs`) under the command
    ``(cx, cy)`` [m/s]: its new ``(px, py, vx, vy)`` [m, m/s] after ``dt`` [s], also
    written to ``plant.state[:4]``. Every compiled plant ends its step with ``p +=
    v·dt`` (semi-implicit Euler)."""
    return step_twin(plant.code, plant.params, plant.state, cx, cy, dt)


@njit(cache=True)
def step_twin(code, params, state, cx, cy, dt):
    """:func:`plant_step` with the :class:`PlantArgs` unpacked (for compiled loops, which
    keep them apart: it is faster), dispatching by ``code``."""
    if code == LAG:
        return lag_step(params, state, cx, cy, dt)
    if code == PX4_LIKE:
        return px4_step(params, state, cx, cy, dt)
    px, py, vx, vy = point_mass_step(params[0], state[0], state[1], state[2], state[3], cx, cy,
                                     dt)  # fmt: skip
    set_motion(state, px, py, vx, vy)
    return px, py, vx, vy


@njit(cache=True)
def plant_reset(plant, px, py, vx, vy):
    """Put the compiled plant at ``(px, py)`` [m] moving at ``(vx, vy)`` [m/s] (a new
    trial, or the state the walls left it in)."""
    reset_twin(plant.code, plant.params, plant.state, px, py, vx, vy)


@njit(cache=True)
def reset_twin(code, params, state, px, py, vx, vy):
    """:func:`plant_reset` with the :class:`PlantArgs` unpacked: steady flight at
    ``(vx, vy)`` from ``(px, py)`` (each vehicle's own meaning of it)."""
    if code == LAG:
        lag_reset(params, state, px, py, vx, vy)
    elif code == PX4_LIKE:
        px4_reset(params, state, px, py, vx, vy)
    else:
        set_motion(state, px, py, vx, vy)


@njit(cache=True)
def correct_twin(code, params, state, px, py, vx, vy):
    """The walls moved the compiled plant to ``(px, py)`` at ``(vx, vy)`` (the contact
    rule): its position and velocity are set, and whatever else it keeps (a delay
    line, a controller's state) stays."""
    set_motion(state, px, py, vx, vy)


_VEHICLES: dict[str, tuple[type, type]] = {
    "point-mass": (PointMassParams, PointMass),
    "lag": (LagParams, Lag),
    "px4-like": (Px4LikeParams, Px4Like),
}
"""Vehicle name -> (its parameter class, its plant class)."""


def vehicle_names() -> tuple[str, ...]:
    """The built-in vehicles' names, the default first (``rotorpy:SET`` last: it needs
    the ``[vehicles]`` extra)."""
    return (*_VEHICLES, "rotorpy:SET")


def make_vehicle(spec: str | Plant | None = None) -> Plant:
    """The plant a vehicle spec names, or ``spec`` itself if it is already a plant.

    Parameters
    ----------
    spec : str or Plant, optional
        ``NAME`` or ``NAME:key=value,…`` with ``NAME`` one of :func:`vehicle_names`
        and the keys the fields of its parameter class (:class:`PointMassParams` for
        ``point-mass``); or a plant of the user's own by its import path,
        ``package.module:Class`` (built with no arguments); None for
        :data:`DEFAULT_VEHICLE`.

    Raises
    ------
    ValueError
        One line naming the vehicle, the key and the value for an unknown name, an
        unknown key or a bad value, a class that cannot be imported or built; or for
        an object that is not a :class:`Plant`.

    Examples
    --------
    >>> make_vehicle("point-mass:a_max=20").params.a_max
    20.0
    >>> make_vehicle("jet")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: unknown vehicle 'jet'; known: point-mass, lag, px4-like, rotorpy:SET, or a ...
    """
    if spec is None:
        spec = DEFAULT_VEHICLE
    if not isinstance(spec, str):
        if isinstance(spec, Plant):
            return spec
        raise ValueError(
            f"vehicle must be a name ({', '.join(vehicle_names())}) or a Plant "
            f"(reset and step), got {type(spec).__name__}"
        )
    name, _, rest = spec.partition(":")
    name = name.strip()
    if name == "rotorpy":
        return _rotorpy(rest)
    if name not in _VEHICLES:
        if rest.strip() and all(part.isidentifier() for part in rest.strip().split(".")):
            return _user_plant(name, rest.strip())
        raise ValueError(
            f"unknown vehicle {name!r}; known: {', '.join(vehicle_names())}, "
            "or a plant's import path mod:Class"
        )
    kind, plant = _VEHICLES[name]
    return plant(kind(**_options(name, kind, rest)))


def _options(name: str, kind: type, text: str) -> dict[str, float | str]:
    """``key=value,…`` for the fields of ``kind``: numbers, or text for a field whose
    default is text (``ValueError`` naming the vehicle and the option)."""
    known = [f.name for f in fields(kind)]
    text_fields = {f.name for f in fields(kind) if isinstance(f.default, str)}
    values: dict[str, float | str] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or key not in known:
            raise ValueError(f"vehicle {name}: unknown option {item!r}; known: {', '.join(known)}")
        if key in text_fields:
            values[key] = value.strip()
            continue
        try:
            values[key] = float(value)
        except ValueError:
            raise ValueError(
                f"vehicle {name}: {key} must be a number, got {value.strip()!r}"
            ) from None
    return values


def _rotorpy(rest: str) -> Plant:
    """``rotorpy:SET[:key=value,…]`` (:mod:`vsrc.sim.rotorpy_vehicle`)."""
    from vsrc.sim.rotorpy_vehicle import RotorpyParams, RotorpyVehicle

    name, _, text = rest.partition(":")
    name = name.strip() or "hummingbird"
    if "=" in name:
        raise ValueError(
            f"vehicle rotorpy: give the parameter set first, e.g. rotorpy:hummingbird:{name}"
        )
    return RotorpyVehicle(name, RotorpyParams(**_options("rotorpy", RotorpyParams, text)))


def _user_plant(module: str, qualname: str) -> Plant:
    """The plant class ``module:qualname`` built with no arguments (``ValueError``)."""
    import importlib

    spec = f"{module}:{qualname}"
    try:
        obj: object = importlib.import_module(module)
        for part in qualname.split("."):
            obj = getattr(obj, part)
    except Exception as exc:  # ImportError, AttributeError, or the module's own error
        raise ValueError(f"vehicle {spec}: cannot import it: {type(exc).__name__}: {exc}") from None
    try:
        plant = obj()  # type: ignore[operator]
    except Exception as exc:
        raise ValueError(f"vehicle {spec}: cannot build it: {type(exc).__name__}: {exc}") from None
    if not isinstance(plant, Plant):
        raise ValueError(f"vehicle {spec}: not a Plant (it needs reset and step)")
    return plant


def vehicle_spec(plant: Plant) -> str:
    """The spec that names a plant: a built-in's with its parameters
    (``point-mass:a_max=35.0``), a user plant's import path (``package.module:Class``),
    or only its class name when it cannot be imported by name (a class of ``__main__``,
    or one defined in a function)."""
    spec = getattr(plant, "spec", None)
    if type(plant).__name__ == "RotorpyVehicle" and isinstance(spec, str):
        return spec
    for name, (kind, cls) in _VEHICLES.items():
        if type(plant) is cls:
            params = plant.params  # type: ignore[attr-defined]
            items = ",".join(f"{f.name}={getattr(params, f.name)!r}" for f in fields(kind))
            return f"{name}:{items}" if items else name
    cls = type(plant)
    if cls.__module__ == "__main__" or "<locals>" in cls.__qualname__:
        return cls.__qualname__
    return f"{cls.__module__}:{cls.__qualname__}"
