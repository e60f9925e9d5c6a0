"""The built-in vehicles in 3D, by the 2D spec grammar (docs/vehicles.md, "In 3D"):
what :class:`~vsrc.engine.flight3d.Flight3D`'s ``vehicle=`` takes by name.

==================  ==========================================================
spec                3D vehicle
==================  ==========================================================
``point-mass``      the paper's point mass in space, ``|ΔV| ≤ a_max·dt``
                    (Flight3D's own at ``a_max`` = 35 m/s²; another ``a_max``:
                    :class:`PointMass3D`)
``lag``             :class:`~vsrc.sim.lag3d.Lag3D` (``LagParams``)
``px4-like``        :class:`~vsrc.sim.px4like3d.Px4Like3D` (``Px4Like3DParams``:
                    the 2D vehicle's and PX4's vertical parameters)
``rotorpy:SET``     :class:`~vsrc.sim.rotorpy_vehicle.Rotorpy3D` (``RotorpyParams``;
                    the ``[vehicles]`` extra)
==================  ==========================================================

``NAME:key=value,…`` sets parameters as in 2D (:func:`vsrc.sim.plants.make_vehicle`),
e.g. ``lag:tau=0.2``, ``px4-like:acc_up=2``, ``rotorpy:hummingbird:loop=px4``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vsrc.sim.plants import PointMassParams
from vsrc.sim.plants import _options as _plant_options

__all__ = ["VEHICLES3", "PointMass3D", "make_vehicle3"]

VEHICLES3 = ("point-mass", "lag", "px4-like", "rotorpy:SET")
"""The names :func:`make_vehicle3` knows."""

_PAPER_ACCEL = 35.0  # [m/s²] Flight3D's own point mass


class PointMass3D:
    """The paper's point mass in space with its own ``a_max``: each tick the velocity
    moves toward the command by at most ``a_max·dt`` (the change cut to that length),
    then ``p ← p + V·dt`` (Flight3D's own step, with another limit).

    Parameters
    ----------
    params : PointMassParams, optional
    """

    name = "point-mass"

    def __init__(self, params: PointMassParams | None = None):
        self.params = PointMassParams() if params is None else params
        self.position = np.zeros(3)
        self.velocity = np.zeros(3)

    def reset(self, position, velocity) -> None:
        """Put it at ``position`` [m] moving at ``velocity`` [m/s]."""
        self.position = np.array(position, dtype=np.float64)
        self.velocity = np.array(velocity, dtype=np.float64)

    def correct(self, position, velocity) -> None:
        """Solid surfaces moved it: the position and velocity are set."""
        self.reset(position, velocity)

    def step(self, command, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """One tick of ``dt`` [s] under ``command`` [m/s]: the new position and velocity."""
        dv = np.asarray(command, dtype=np.float64) - self.velocity
        n = float(np.linalg.norm(dv))
        limit = self.params.a_max * dt
        if n > limit:
            dv *= limit / n
        self.velocity = self.velocity + dv
        self.position = self.position + self.velocity * dt
        return self.position, self.velocity


def _options(name: str, kind: type, text: str) -> dict[str, Any]:
    """``key=value,…`` for the fields of ``kind`` (the 2D grammar's parser)."""
    return _plant_options(name, kind, text)


def make_vehicle3(spec: str):
    """The 3D vehicle a spec names (module notes); None for the paper's point mass at
    35 m/s² (Flight3D flies it itself).

    Raises
    ------
    ValueError
        One line for an unknown name, an unknown option or a bad value.

    Examples
    --------
    >>> make_vehicle3("lag:tau=0.2").params.tau
    0.2
    >>> make_vehicle3("point-mass") is None
    True
    >>> make_vehicle3("jet")
    Traceback (most recent call last):
    ...
    ValueError: unknown 3D vehicle 'jet'; known: point-mass, lag, px4-like, rotorpy:SET
    """
    if not isinstance(spec, str):
        raise ValueError(f"a 3D vehicle spec must be text, got {type(spec).__name__}")
    name, _, rest = spec.partition(":")
    name = name.strip()
    if name == "point-mass":
        params = PointMassParams(**_options(name, PointMassParams, rest))
        return None if params.a_max == _PAPER_ACCEL else PointMass3D(params)
    if name == "lag":
        from vsrc.sim.lag import LagParams
        from vsrc.sim.lag3d import Lag3D

        return Lag3D(LagParams(**_options(name, LagParams, rest)))
    if name == "px4-like":
        from vsrc.sim.px4like3d import Px4Like3D, Px4Like3DParams

        return Px4Like3D(Px4Like3DParams(**_options(name, Px4Like3DParams, rest)))
    if name == "rotorpy":
        from vsrc.sim.rotorpy_vehicle import Rotorpy3D, RotorpyParams

        set_name, _, text = rest.partition(":")
        set_name = set_name.strip() or "hummingbird"
        if "=" in set_name:
            raise ValueError("vehicle rotorpy: give the parameter set first, e.g. "
                             f"rotorpy:hummingbird:{set_name}")  # fmt: skip
        return Rotorpy3D(set_name, RotorpyParams(**_options("rotorpy", RotorpyParams, text)))
    raise ValueError(f"unknown 3D vehicle {name!r}; known: {', '.join(VEHICLES3)}")
