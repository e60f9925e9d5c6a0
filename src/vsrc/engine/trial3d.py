"""One 3D trial flown by a pilot: :func:`run_trial3d`, the 3D twin of
:func:`vsrc.engine.trial.run_trial` (docs/worlds3d.md, "A 3D study").

A pilot (the synthetic :class:`~vsrc.pilots.synthetic3d.SyntheticPilot3D`, or anything
with ``reset(world, rng)`` and ``act(Observation3) -> (sticks, button)``) flies a
:class:`~vsrc.engine.flight3d.Flight3D` one 100 Hz tick at a time until the last target
is pressed or ``max_time`` runs out. The trial's seed is split as in 2D: one stream for
the pilot, one for the sensor. The result, :class:`Trial3D`, carries what a study saves:
the log's columns (:data:`~vsrc.engine.flight3d.LOG3_COLUMNS`), the paper's four metrics
as :class:`~vsrc.sim.metrics.TrialMetrics` (``t_collision`` is the 3D contact time: with
solid surfaces, the default as in 2D, the time spent touching one; with ghost ones, the
time closer than ``R − 1 mm``), ``completed`` and the log's duration.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vsrc.core.params import Params
from vsrc.engine.flight3d import LOG3_COLUMNS, Flight3D, Sticks
from vsrc.pilots.synthetic3d import Observation3
from vsrc.sim.dynamics import DT, MAX_YAW_RATE3
from vsrc.sim.metrics import TrialMetrics

__all__ = ["Trial3D", "run_trial3d"]


@dataclass(frozen=True, eq=False)
class Trial3D:
    """The result of :func:`run_trial3d` (the fields of a 2D ``Trial`` a study uses).

    Attributes
    ----------
    columns : dict of str to ndarray
        The log's columns (:data:`~vsrc.engine.flight3d.LOG3_COLUMNS`; ``status`` a
        ``pandas.Categorical``), one entry per tick from the first command.
    metrics : TrialMetrics
        ``t_trial`` [s], ``d_total`` [m] (3D path), ``t_collision`` [s] (contact time),
        ``d_overshoot`` [m] (along the 3D exit direction).
    completed : bool
    world : World3D
    method : str
    seed : int or None
    params : Params
    vehicle : str
    least_clearance : float
        The least distance to a surface less R over the trial [m].
    """

    columns: dict[str, Any]
    metrics: TrialMetrics
    completed: bool
    world: Any
    method: str
    seed: int | None
    params: Params = field(default_factory=Params)
    vehicle: str = "point-mass"
    least_clearance: float = math.inf

    @functools.cached_property
    def log(self):
        """The log as a pandas DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.columns, columns=list(LOG3_COLUMNS))

    @property
    def duration(self) -> float:
        """The logged time [s]: the last row's ``t`` (0 for an empty log)."""
        t = self.columns["t"]
        return float(t[-1]) if len(t) else 0.0


def run_trial3d(world, method: str, pilot, *, params: Params | None = None,
                seed: int | None = None, max_time: float = 180.0, sensor=None,
                vehicle=None, controller_options: dict | None = None,
                walls: str = "solid") -> Trial3D:  # fmt: skip
    """Fly one 3D trial (module notes).

    Parameters
    ----------
    world : World3D or str
        The world (a built-in 3D name or a TOML path is loaded).
    method : str
        The filter (a law, or a baseline with a 3D form).
    pilot : SyntheticPilot3D or a pilot with ``reset``/``act``
        ``act`` returns ``(sticks, button)``: mode-2 sticks ``(forward, right, climb,
        yaw)`` or, for a pilot whose ``sticks`` attribute is ``"world"``, a world-frame
        stick ``(x, y, z, _)``.
    params : Params, optional
    seed : int, optional
        Seeds the pilot's stream and the sensor's (as in 2D).
    max_time : float
        The time limit [s], in (0, 3600].
    sensor, vehicle, controller_options
        As :class:`~vsrc.engine.flight3d.Flight3D`.
    walls : {"solid", "ghost"}
        Solid surfaces (default, as 2D ``run_trial``) or ghost ones.
    """
    from vsrc.engine.trial import MAX_TIME
    from vsrc.sim.world3d import load_world3d

    if isinstance(world, str):
        world = load_world3d(world)
    params = Params() if params is None else params
    if isinstance(max_time, bool) or not isinstance(max_time, int | float):
        raise ValueError(f"max_time must be a number of seconds, got {max_time!r}")
    if not (math.isfinite(max_time) and 0 < max_time <= MAX_TIME):
        raise ValueError(f"max_time must be in (0, {MAX_TIME:g}] s, got {max_time!r}")
    pilot_seed, sensor_seed = np.random.SeedSequence(seed).spawn(2)
    rate = getattr(pilot, "max_yaw_rate", None) or MAX_YAW_RATE3
    flight = Flight3D(world, method, params, sensor=sensor, rng=np.random.default_rng(sensor_seed),
                      vehicle=vehicle, controller_options=controller_options, walls=walls,
                      max_yaw_rate=rate)  # fmt: skip
    pilot.reset(world, np.random.default_rng(pilot_seed))
    world_sticks = getattr(pilot, "sticks", "mode2") == "world"
    for _ in range(int(round(max_time / DT))):
        p, v = flight.position.tolist(), flight.velocity.tolist()
        obs = Observation3(flight.k * DT, (p[0], p[1], p[2]), (v[0], v[1], v[2]), flight.yaw,
                           flight.target, world)  # fmt: skip
        sticks, button = pilot.act(obs)
        if world_sticks:
            flight.tick_world(sticks[:3], button)
        else:
            flight.tick(Sticks(*sticks), button)
        if flight.completed:
            break
    m = flight.metrics()
    return Trial3D(
        columns=_columns(flight),
        metrics=TrialMetrics(m.t_trial, m.d_total, m.t_contact, m.d_overshoot),
        completed=flight.completed,
        world=world,
        method=method,
        seed=seed,
        params=params,
        vehicle=_vehicle_name(vehicle),
        least_clearance=m.least_clearance,
    )


def _vehicle_name(vehicle) -> str:
    if vehicle is None:
        return "point-mass"
    return vehicle if isinstance(vehicle, str) else type(vehicle).__name__


def _columns(flight: Flight3D) -> dict[str, Any]:
    """The log's columns as arrays (``status`` categorical, ``target`` int, ``button``
    bool)."""
    import pandas as pd

    rows = flight._rows
    out: dict[str, Any] = {}
    for i, name in enumerate(LOG3_COLUMNS):
        values = [r[i] for r in rows]
        if name == "status":
            out[name] = pd.Categorical(values)
        elif name == "target":
            out[name] = np.array(values, dtype=np.int64)
        elif name == "button":
            out[name] = np.array(values, dtype=bool)
        else:
            out[name] = np.array(values, dtype=np.float64)
    return out
