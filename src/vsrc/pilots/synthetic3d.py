"""The synthetic operator in 3D: the 2D pilot's model flying a route in space, with a
heading and a drone pilot's mode-2 sticks (docs/pilot.md, "In 3D").

:class:`SyntheticPilot3D` is :class:`~vsrc.pilots.synthetic.SyntheticPilot` in space:
the same :class:`~vsrc.pilots.params.PilotParams` (a 2D population flies in 3D
unchanged, no new trait), the same five stages (perceive with a delay and noise,
follow the route by pure pursuit under the steering law's speed profile, command
through an adapting internal model, move a noisy lagging hand, press when believed
inside and stopped), each vector with a third component (:mod:`vsrc.pilots._kernel3d`,
compiled). What 3D adds:

- **the route in space.** :attr:`World3D.route <vsrc.sim.world3d.World3D.route>` (every
  built-in 3D world has one) split into one leg per target as in 2D; the speed profile's
  clearance is the 3D distance to the nearest surface (:func:`vsrc.sim.world3d.distance3`:
  walls, boxes, floor and ceiling).
- **the sticks.** ``sticks="mode2"`` (default): the pilot turns the robot to face where it
  goes (the yaw stick steers the heading to the desired velocity's in the pursuit's
  look-ahead time) and gives its intention in the body frame, forward/right on the right
  stick, climb on the left; the vehicle turns it back by its real heading
  (:func:`vsrc.engine.flight3d.world_stick`), so a heading the pilot has misjudged (it
  sees it a delay late) turns the command. ``sticks="world"``: a world-frame stick with a
  third axis (``Flight3D.tick_world``), no heading: the paper's overhead joystick in space.
- **the noise of the new axes** comes from its own generator (spawned from the trial's),
  so the horizontal axes draw exactly the 2D pilot's normals; with the vertical noise off
  and every z zero, the 3D pilot's horizontal stick is the 2D pilot's (tested).

:meth:`act` reads an :class:`Observation3`: what a subject sees (time, position,
velocity, heading, target), never the method.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from vsrc.pilots import _kernel as _k
from vsrc.pilots import _kernel3d as _k3
from vsrc.pilots.params import PilotParams
from vsrc.pilots.synthetic import pilot_constants, split_legs, trial_floats, trial_style
from vsrc.sim.dynamics import DT, MAX_YAW_RATE3

__all__ = ["STICK_MODES", "Observation3", "SyntheticPilot3D"]

STICK_MODES = ("mode2", "world")
"""The 3D pilot's sticks: a drone pilot's mode 2 with a heading, or world-frame axes."""


class Observation3(NamedTuple):
    """What a 3D pilot sees each tick: time [s], position [m] and velocity [m/s] (world
    frame, z up), heading [rad], the current target's index, and the world."""

    t: float
    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    yaw: float
    target: int
    world: object


class SyntheticPilot3D:
    """A model of a human operator flying a 3D world's targets in order (module notes).

    Parameters
    ----------
    params : PilotParams, optional
        The operator (the 2D pilot's parameters); the defaults when omitted.
    sticks : {"mode2", "world"}
        Mode-2 sticks with a heading (default) or world-frame axes.
    max_yaw_rate : float, optional
        The vehicle's yaw rate at full yaw stick [rad/s], which the pilot knows
        (default :data:`vsrc.sim.dynamics.MAX_YAW_RATE3`).
    """

    def __init__(self, params: PilotParams | None = None, *, sticks: str = "mode2",
                 max_yaw_rate: float | None = None) -> None:  # fmt: skip
        self.params = PilotParams() if params is None else params
        if not isinstance(self.params, PilotParams):
            raise ValueError(f"params must be a PilotParams, got {type(self.params).__name__}")
        if sticks not in STICK_MODES:
            raise ValueError(f"sticks must be one of {', '.join(STICK_MODES)}, got {sticks!r}")
        rate = MAX_YAW_RATE3 if max_yaw_rate is None else max_yaw_rate
        if isinstance(rate, bool) or not isinstance(rate, int | float) or not rate > 0:
            raise ValueError(f"max_yaw_rate must be a number > 0 [rad/s], got {max_yaw_rate!r}")
        self.sticks = sticks
        self.max_yaw_rate = float(rate)
        self._caches: dict[int, tuple[object, tuple]] = {}
        self.state: _k3.PilotState3 | None = None
        self.trials_flown = 0
        self._rng: np.random.Generator | None = None
        self._rng3: np.random.Generator | None = None

    def __repr__(self) -> str:
        return f"SyntheticPilot3D({self.params!r}, sticks={self.sticks!r})"

    @property
    def rng(self) -> np.random.Generator | None:
        """The generator of the current trial (from :meth:`reset`)."""
        return self._rng

    def new_session(self) -> None:
        """Forget the past trials (practice and the slow adaptive process)."""
        self.trials_flown = 0
        self.state = None

    def reset(self, world, rng: np.random.Generator | None) -> None:
        """Prepare for a trial in ``world`` (a :class:`~vsrc.sim.world3d.World3D` with a
        ``route``); all randomness comes from ``rng`` (the vertical axes' from a generator
        spawned from it)."""
        p = self.params
        cached = self._caches.get(id(world))
        if cached is None or cached[0] is not world:
            cached = self._caches[id(world)] = (world, _route_arrays3(world, p))
        self._rng = np.random.default_rng() if rng is None else rng
        self._rng3 = self._rng.spawn(1)[0]
        lseg, lmeta, lend, lprof, prims, centers, radii = cached[1]
        n = int(round(p.delay / DT))
        look = float(pilot_constants(p, 1.0)[_k.C_LOOK])
        const = np.concatenate([
            pilot_constants(p, trial_style(p, self.trials_flown + 1, self._rng)),
            [1.0 if self.sticks == "mode2" else 0.0, 1.0 / (self.max_yaw_rate * look),
             self.max_yaw_rate],
        ])  # fmt: skip
        f = trial_floats(_k3.N_F3, None if self.state is None else self.state.f, p)
        self.trials_flown += 1
        self.state = _k3.PilotState3(
            f=f,
            i=np.zeros(_k3.N_I3, dtype=np.int64),
            c=const,
            ring=np.zeros((n + 1, _k3.N_RING3)),
            frac=np.full(len(radii), p.press_fraction),
            z=np.zeros(_k.NOISE_BLOCK),
            z3=np.zeros(_k.NOISE_BLOCK),
            lseg=lseg,
            lmeta=lmeta,
            lend=lend,
            lprof=lprof,
            prims=prims,
            centers=centers,
            radii=radii,
        )

    def act(self, obs: Observation3) -> tuple[tuple[float, float, float, float], bool]:
        """This tick's sticks and button from ``obs``: ``(forward, right, climb, yaw)``
        for mode 2, ``(x, y, z, 0)`` for world sticks (each in [-1, 1])."""
        state = self.state
        if state is None:
            raise RuntimeError("call reset(world, rng) before act()")
        new_z, new_z3 = _k3.needs_normals3(state)
        if new_z:
            state.z[:] = self._rng.standard_normal(_k.NOISE_BLOCK)
        if new_z3:
            state.z3[:] = self._rng3.standard_normal(_k.NOISE_BLOCK)
        px, py, pz = obs.position
        vx, vy, vz = obs.velocity
        s0, s1, s2, s3, button = _k3.act3(float(obs.t), float(px), float(py), float(pz),
                                          float(vx), float(vy), float(vz), float(obs.yaw),
                                          int(obs.target), state, None, None)  # fmt: skip
        return (s0, s1, s2, s3), bool(button)


def _route_arrays3(world, p: PilotParams) -> tuple[np.ndarray, ...]:
    """The legs, primitives and targets of a 3D ``world`` in the kernel's layout."""
    from vsrc.sim.world3d import _geometry_of, distance3

    if world.route is None:
        raise ValueError(
            f"{world.name}: the 3D synthetic pilot needs the world's route "
            "(route = [[x, y, z], ...] in its TOML)"
        )
    legs = split_legs(np.asarray(world.route, dtype=float), world.start, world.targets,
                      lambda pts: distance3(world, pts), p)  # fmt: skip
    lseg = np.vstack([
        np.column_stack([leg.a, leg.u, leg.length, leg.s0]) for leg in legs
    ])  # fmt: skip
    nseg = [leg.last + 1 for leg in legs]
    nprof = [len(leg.speed) for leg in legs]
    lmeta = np.column_stack([np.cumsum([0, *nseg[:-1]]), nseg, np.cumsum([0, *nprof[:-1]])])
    lprof = np.array([row for leg in legs for row in zip(leg.speed, leg.clear, strict=True)])
    prims = np.ascontiguousarray(_geometry_of(world).prims)
    centers = np.array([np.asarray(t.center, dtype=float) for t in world.targets])
    radii = np.array([float(t.radius) for t in world.targets])
    lend = np.array([leg.end for leg in legs])
    return (np.ascontiguousarray(lseg), lmeta.astype(np.int64), lend,
            lprof.reshape(-1, 2), prims, centers.reshape(-1, 3), radii)  # fmt: skip
