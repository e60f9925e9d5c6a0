"""One trial: a pilot flies a world under a law at 100 Hz (SPEC §6, §8)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import pandas as pd

from vsrc.core.controller import RateController
from vsrc.core.law import N_OUT, OUT
from vsrc.core.params import Params
from vsrc.sim.dynamics import DT, step_robot
from vsrc.sim.geometry import CONTACT_TOLERANCE, distance_to_segments, segments
from vsrc.sim.metrics import TrialMetrics, trial_metrics
from vsrc.sim.sensors import sample_walls
from vsrc.sim.world import World, load_world

__all__ = ["LOG_COLUMNS", "Observation", "Pilot", "Trial", "run_trial"]

LOG_COLUMNS: tuple[str, ...] = (
    "t", "x", "y", "vx", "vy", "stick_x", "stick_y", "cmd_x", "cmd_y",
    "scale_x", "scale_y", "risk", "risk_x", "risk_y", "contact", "clearance",
    "target", "button", "status",
)  # fmt: skip
"""Columns of a trial log, one row per 100 Hz tick (see :func:`run_trial`)."""


@dataclass(frozen=True, slots=True)
class Observation:
    """What a pilot sees each tick: what a subject sees on the screen.

    It never carries the method, its scale factors or its risks.

    Attributes
    ----------
    t : float
        Time since the simulation started [s] (the trial starts at the first
        non-zero stick).
    position, velocity : (float, float)
        The robot's position [m] and velocity [m/s], world frame.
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
    """Whoever moves the stick: a replay, a synthetic human, a person at a joystick."""

    def reset(self, world: World, rng: np.random.Generator) -> None:
        """Prepare for a new trial in ``world``; all randomness must come from ``rng``."""

    def act(self, obs: Observation) -> tuple[tuple[float, float], bool]:
        """Return this tick's stick deflection (each axis in [-1, 1]) and button state."""


@dataclass(frozen=True, eq=False)
class Trial:
    """The result of :func:`run_trial`.

    Attributes
    ----------
    log : pandas.DataFrame
        One row per tick from the trial's first command to its end, columns
        :data:`LOG_COLUMNS`.
    metrics : TrialMetrics
        ``t_trial, d_total, t_collision, d_overshoot``.
    completed : bool
        True when the button was pressed inside the last target before ``max_time``.
    world : World
    method : str
    seed : int or None
    params : Params
    """

    log: pd.DataFrame
    metrics: TrialMetrics
    completed: bool
    world: World
    method: str
    seed: int | None
    params: Params = field(default_factory=Params)


def _as_world(world: World | str | os.PathLike) -> World:
    return world if isinstance(world, World) else load_world(world)


def run_trial(
    world: World | str | os.PathLike,
    method: str,
    pilot: Pilot,
    *,
    params: Params | None = None,
    seed: int | None = None,
    max_time: float = 300.0,
) -> Trial:
    """Fly one trial and return its log and metrics.

    Each tick (``dt`` = 0.01 s): the pilot observes the state and returns stick and
    button; the law computes ``V_d`` from the state at the start of the tick, with
    every wall sampled at 1 cm as its static map (the perfect-map sensor); the
    robot's velocity moves toward ``V_d`` by at most ``a_max·dt`` and its position
    follows (:func:`~vsrc.sim.dynamics.step_robot`).

    The trial starts at the first tick with a non-zero stick (earlier ticks are not
    logged: the robot rests at the start). A *press* is a tick whose button is down
    and was up the tick before; a press with the robot centre within the current
    target's radius reaches it, and reaching the last target ends the trial. Other
    presses are logged and ignored.

    Parameters
    ----------
    world : World, or a built-in name or TOML path
    method : {"C", "H", "R1", "R2", "R3"}
    pilot : Pilot
        Any object with ``reset(world, rng)`` and ``act(obs) -> (stick, button)``.
    params : Params, optional
        Law and robot parameters (``a_max`` is also the robot's acceleration limit).
    seed : int, optional
        Seeds the ``numpy.random.Generator`` handed to ``pilot.reset``.
    max_time : float
        Simulated time limit [s] from the first tick; the trial is then incomplete.

    Returns
    -------
    Trial
        Log row ``k`` holds the state at the start of tick ``k`` (``t`` = k·dt from
        the first command), the stick and button read then, the command and the
        law's diagnostics, ``contact`` (robot disk closer than ``R − 1 mm`` to a
        wall), ``clearance`` (distance to the nearest wall minus ``R`` [m]),
        ``target`` (index of the current target before this tick's press) and
        ``status`` (the controller's status).

    Examples
    --------
    >>> from vsrc.pilots import ReplayPilot
    >>> pilot = ReplayPilot(sticks=[(1.0, 0.0)] * 50, buttons=[0] * 50)
    >>> trial = run_trial("hallway-1", "R3", pilot, max_time=1.0)
    >>> trial.completed, len(trial.log), float(trial.log["t"].iloc[-1])
    (False, 100, 0.99)
    """
    world = _as_world(world)
    params = Params() if params is None else params
    if not (math.isfinite(max_time) and max_time > 0):
        raise ValueError(f"max_time must be a positive number of seconds, got {max_time!r}")
    controller = RateController(method, params, obstacles=sample_walls(world))
    pilot.reset(world, np.random.default_rng(seed))

    n_ticks = int(round(max_time / DT))
    rows: list[tuple] = []  # t .. risk_y, one tuple per tick
    targets: list[int] = []
    buttons: list[bool] = []
    statuses: list[str] = []
    out = np.empty(N_OUT)
    centers = [tuple(t.center) for t in world.targets]
    radii = [t.radius for t in world.targets]
    position = (float(world.start[0]), float(world.start[1]))
    velocity = (0.0, 0.0)
    target = 0
    was_down = False
    k0 = None  # the tick of the first command
    completed = False
    for k in range(n_ticks):
        stick, button = pilot.act(Observation(k * DT, position, velocity, target, world))
        button = bool(button)
        if k0 is None:
            if stick[0] == 0 and stick[1] == 0:
                was_down = button
                continue
            k0 = k
        statuses.append(controller.step_into(out, stick, position, velocity))
        o = out.tolist()
        v = (o[OUT.VX], o[OUT.VY])
        rows.append((
            (k - k0) * DT, position[0], position[1], velocity[0], velocity[1],
            float(stick[0]), float(stick[1]), v[0], v[1], o[OUT.SCALE_X], o[OUT.SCALE_Y],
            o[OUT.RISK], o[OUT.RISK_X], o[OUT.RISK_Y],
        ))  # fmt: skip
        targets.append(target)
        buttons.append(button)
        if button and not was_down:
            cx, cy = centers[target]
            if math.hypot(position[0] - cx, position[1] - cy) <= radii[target]:
                target += 1
                if target == len(centers):
                    completed = True
                    break
        was_down = button
        position, velocity = step_robot(position, velocity, v, params.a_max)

    log = pd.DataFrame(np.array(rows).reshape(-1, 14), columns=list(LOG_COLUMNS[:14]))
    distance = distance_to_segments(log[["x", "y"]].to_numpy(), segments(world))
    log["contact"] = distance < params.robot_radius - CONTACT_TOLERANCE
    log["clearance"] = distance - params.robot_radius
    log["target"] = np.array(targets, dtype=np.int64)
    log["button"] = np.array(buttons, dtype=bool)
    log["status"] = pd.Categorical(statuses)
    return Trial(
        log=log,
        metrics=trial_metrics(log, world),
        completed=completed,
        world=world,
        method=method,
        seed=seed,
        params=params,
    )
