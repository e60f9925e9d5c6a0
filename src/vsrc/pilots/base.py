"""What a pilot is: whoever moves the stick, seeing what a subject sees on the screen."""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from vsrc.sim.world import World

__all__ = ["Observation", "Pilot"]


class Observation(NamedTuple):
    """What a pilot sees each tick: what a subject sees on the screen.

    It never carries the method, its scale factors or its risks. (Immutable; a
    named tuple because one is made every 10 ms tick and it is cheap to make.)

    Attributes
    ----------
    t : float
        Time since the simulation started [s] (the trial starts at the first
        non-zero stick).
    position, velocity : (float, float)
        The vehicle's position [m] and velocity [m/s], world frame.
    target : int
        Index of the current target in ``world.targets``.
    world : World
        The map: walls, targets, exit, route.
    """

    t: float
    position: tuple[float, float]
    velocity: tuple[float, float]
    target: int
    world: World


class Pilot(Protocol):
    """Whoever moves the stick: a replay, a synthetic human, a person at a joystick.

    A pilot may also fly in the engine's compiled loop: it then has ``compiled()``,
    returning its :class:`~vsrc.pilots.compiled.PilotArgs` after :meth:`reset`, and
    ``rng``, the trial's generator; its Python :meth:`act` runs the same tick on the
    same state (the synthetic pilot and the replay pilot do).
    """

    def reset(self, world: World, rng: np.random.Generator) -> None:
        """Prepare for a new trial in ``world``; all randomness must come from ``rng``."""

    def act(self, obs: Observation) -> tuple[tuple[float, float], bool]:
        """Return this tick's stick deflection (each axis in [-1, 1]) and button state."""
