"""One trial: a pilot flies a world under a law at 100 Hz (docs/method.md §6, §8)."""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

import numpy as np
import pandas as pd

from vsrc.core.controller import BaselineController, RateController
from vsrc.core.law import N_OUT, OUT
from vsrc.core.params import Params
from vsrc.core.status import Status
from vsrc.sim.dynamics import DT, check_walls, step_robot
from vsrc.sim.geometry import CONTACT_TOLERANCE, segments
from vsrc.sim.lidar import Lidar, LidarParams
from vsrc.sim.metrics import TrialMetrics, trial_metrics
from vsrc.sim.sensors import sample_walls
from vsrc.sim.world import World, check_world, load_world

__all__ = ["LOG_COLUMNS", "MAX_TIME", "Flight", "Observation", "Pilot", "Trial", "run_trial"]

MAX_TIME: float = 3600.0
"""Longest time limit of one trial [s]: an hour, a log of 360 001 rows (~40 MB of
columns). Guards every entry point against a typo that would run for hours or
allocate gigabytes."""

LOG_COLUMNS: tuple[str, ...] = (
    "t", "x", "y", "vx", "vy", "stick_x", "stick_y", "cmd_x", "cmd_y",
    "scale_x", "scale_y", "risk", "risk_x", "risk_y", "contact", "clearance",
    "target", "button", "status",
)  # fmt: skip
"""Columns of a trial log, one row per 100 Hz tick (see :func:`run_trial`)."""

_KERNEL_COLUMNS: dict[str, int] = {
    "cmd_x": OUT.VX, "cmd_y": OUT.VY, "scale_x": OUT.SCALE_X, "scale_y": OUT.SCALE_Y,
    "risk": OUT.RISK, "risk_x": OUT.RISK_X, "risk_y": OUT.RISK_Y,
}  # fmt: skip
"""The log columns copied from the law's output vector, and their slots in it."""
_ROW_COLUMNS: tuple[str, ...] = (
    "t", "x", "y", "vx", "vy", "stick_x", "stick_y", *_KERNEL_COLUMNS,
)  # fmt: skip
"""The float columns a :class:`Flight` records per tick, in their order in a row."""
_SLOTS = tuple(_KERNEL_COLUMNS.values())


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
    columns : dict of str to ndarray
        The log's columns (:data:`LOG_COLUMNS`, ``status`` a ``pandas.Categorical``),
        one entry per tick from the trial's first command to its end.
    log : pandas.DataFrame
        The same as a frame (made on first use: a study that only saves the log as
        Parquet never builds it).
    metrics : TrialMetrics
        ``t_trial, d_total, t_collision, d_overshoot``.
    completed : bool
        True when the button was pressed inside the last target before ``max_time``.
    world : World
    method : str
    seed : int or None
    params : Params
    """

    columns: dict[str, Any]
    metrics: TrialMetrics
    completed: bool
    world: World
    method: str
    seed: int | None
    params: Params = field(default_factory=Params)

    @functools.cached_property
    def log(self) -> pd.DataFrame:
        """The log as a frame, columns :data:`LOG_COLUMNS`."""
        return pd.DataFrame(self.columns, columns=list(LOG_COLUMNS))

    @property
    def duration(self) -> float:
        """The logged time [s]: the last row's ``t`` (0 for an empty log)."""
        t = self.columns["t"]
        return float(t[-1]) if len(t) else 0.0


@functools.lru_cache(maxsize=32)
def _status_dtype(codes: frozenset[int]) -> tuple[np.ndarray, pd.CategoricalDtype]:
    """For the status codes a log holds: the map from code to category index, and the
    categorical dtype ``pandas.Categorical(list of strings)`` would make (the values
    present, sorted). Cached: validating a dtype's categories costs pandas ~0.3 ms."""
    from vsrc.sim.fastloop import STATUS_CODES

    present = sorted(STATUS_CODES[c] for c in codes)
    remap = np.zeros(len(STATUS_CODES), dtype=np.int8)
    for new, name in enumerate(present):
        remap[STATUS_CODES.index(name)] = new
    remap.setflags(write=False)
    return remap, pd.CategoricalDtype(present)


def _log_columns(
    rows, targets, buttons, codes, segs, robot_radius: float, walls: str = "ghost"
) -> dict[str, Any]:
    """A trial log's columns from what was recorded per tick (``codes``: status codes,
    :data:`~vsrc.sim.fastloop.STATUS_CODES`); contact and clearance from the positions.

    Contact: ghost walls, the centre closer than ``r_s = R − CONTACT_TOLERANCE`` to a
    wall; solid walls (which keep it at ``>= r_s``), within ``r_s + 1e-9`` m of one
    (touching the solid surface)."""
    from vsrc.sim.fastloop import SOLID_CONTACT, nearest_distance

    columns: dict[str, Any] = {name: rows[:, i] for i, name in enumerate(_ROW_COLUMNS)}
    distance = nearest_distance(np.ascontiguousarray(rows[:, 1:3]), segs)
    if walls == "solid":
        columns["contact"] = distance <= robot_radius - CONTACT_TOLERANCE + SOLID_CONTACT
    else:
        columns["contact"] = distance < robot_radius - CONTACT_TOLERANCE
    columns["clearance"] = distance - robot_radius
    columns["target"] = targets
    columns["button"] = buttons
    # As pandas.Categorical(list of strings) makes it: the values present, sorted.
    remap, dtype = _status_dtype(frozenset(np.unique(codes).tolist()))
    columns["status"] = pd.Categorical.from_codes(remap[codes], dtype=dtype)
    return columns


def _as_world(world: World | str | os.PathLike) -> World:
    return world if isinstance(world, World) else load_world(world)


class Flight:
    """A trial in progress, advanced one 100 Hz tick at a time.

    :func:`run_trial` drives it with a pilot; the teleoperation app drives it from
    the joystick in real time. Both get the same physics, rules and log.

    Parameters
    ----------
    world : World
    method : str
    params : Params
    controller : RateController, optional
        The law; built when omitted, with the world's walls sampled at 1 cm as its
        static map (the perfect-map sensor), or, with a ``sensor``, with no map
        and ``max_data_age`` of three scan periods.
    sensor : LidarParams, optional
        Fly with a simulated LIDAR instead of the perfect map: a scan every
        ``100/rate`` ticks, handed to the controller as its live scan.
    rng : numpy.random.Generator, optional
        The sensor's noise and dropouts.
    walls : {"solid", "ghost"}
        ``"solid"`` (default): the walls stop the robot, its centre kept at distance
        ``>= r_s = R − CONTACT_TOLERANCE`` from every segment, sliding along them
        (:func:`~vsrc.sim.fastloop.solid_move`); ``"ghost"``: the robot passes
        through them (the simulator before solid walls, bit for bit).

    Attributes
    ----------
    k : int
        Ticks simulated so far (``k·DT`` seconds since the flight was created).
    position, velocity : (float, float)
        The robot's state [m], [m/s].
    target : int
        Index of the current target.
    started, completed : bool
        Whether the trial has started (first non-zero stick) and ended.
    diagnostics : list of float
        The last tick's kernel output (``vsrc.core.law.OUT`` layout), for a HUD.
    status : Status
        The last tick's controller status (``detail``: what was wrong, if anything).
    """

    def __init__(
        self,
        world: World,
        method: str,
        params: Params,
        controller: RateController | None = None,
        *,
        sensor: LidarParams | None = None,
        rng: np.random.Generator | None = None,
        walls: str = "solid",
    ):
        self.walls = check_walls(walls)
        self.world = world
        self.method = method
        self.params = params
        self.lidar = None if sensor is None else Lidar(world, sensor)
        self._rng = np.random.default_rng() if rng is None else rng
        if controller is None:
            if self.lidar is None:
                controller = RateController(method, params, sample_walls(world))
            else:
                controller = RateController(method, params, max_data_age=3.0 / sensor.rate)
        self.controller = controller
        self.position = (float(world.start[0]), float(world.start[1]))
        self.velocity = (0.0, 0.0)
        self.target = 0
        self.k = 0
        self.k0: int | None = None  # the tick of the first command
        self.started = False
        self.completed = False
        self.status = Status.OK
        self.detail = ""
        self._out = np.empty(N_OUT)
        self.diagnostics = [0.0] * N_OUT
        self.override = False  # the operator's override (app: a held key or button)
        self._scan: np.ndarray | None = None
        self._scan_time: float | None = None
        self._was_down = False
        self._segments = np.ascontiguousarray(segments(world), dtype=np.float64)
        self._solid = None if walls == "ghost" else self._segments
        self._r_s = params.robot_radius - CONTACT_TOLERANCE
        self._a_max = params.a_max
        self._centers = [(float(t.center[0]), float(t.center[1])) for t in world.targets]
        self._radii = [t.radius for t in world.targets]
        self._rows: list[tuple] = []  # t .. risk_y, one tuple per logged tick
        self._targets: list[int] = []
        self._buttons: list[bool] = []
        self._statuses: list[str] = []

    def observation(self) -> Observation:
        """What the pilot sees now."""
        return Observation(self.k * DT, self.position, self.velocity, self.target, self.world)

    def tick(self, stick, button: bool) -> None:
        """Advance one tick with this stick and button (docs/method.md §6, §8)."""
        if self.completed:
            raise RuntimeError("the trial has ended; start a new Flight")
        k = self.k
        self.k += 1
        button = bool(button)
        if self.lidar is not None and k % self.lidar.period_ticks == 0:
            self._scan = self.lidar.scan(self.position, self._rng)  # the sensor runs on
            self._scan_time = k * DT
        if not self.started:
            if stick[0] == 0 and stick[1] == 0:
                self._was_down = button
                return
            self.started = True
            self.k0 = k
        position, velocity = self.position, self.velocity
        scan, self._scan = self._scan, None  # a new scan goes to the controller once
        self.status = self.controller.step_into(
            self._out, stick, position, velocity, scan,
            t=k * DT, scan_time=self._scan_time, override=self.override,
        )  # fmt: skip
        self.detail = self.controller.detail
        o = self.diagnostics = self._out.tolist()
        self._rows.append((
            (k - self.k0) * DT, position[0], position[1], velocity[0], velocity[1],
            float(stick[0]), float(stick[1]), *(o[i] for i in _SLOTS),
        ))  # fmt: skip
        v = (o[OUT.VX], o[OUT.VY])
        self._targets.append(self.target)
        self._buttons.append(button)
        self._statuses.append(self.status)
        if button and not self._was_down:
            dx = position[0] - self._centers[self.target][0]
            dy = position[1] - self._centers[self.target][1]
            if math.sqrt(dx * dx + dy * dy) <= self._radii[self.target]:
                self.target += 1
                if self.target == len(self._centers):
                    self.completed = True
                    return
        self._was_down = button
        self.position, self.velocity = step_robot(
            position, velocity, v, self._a_max, segs=self._solid, r_s=self._r_s
        )

    def log(self) -> pd.DataFrame:
        """The log so far: one row per tick since the first command, :data:`LOG_COLUMNS`."""
        return pd.DataFrame(self._columns(), columns=list(LOG_COLUMNS))

    def _columns(self) -> dict[str, Any]:
        from vsrc.sim.fastloop import STATUS_CODES

        rows = np.array(self._rows, dtype=np.float64).reshape(-1, len(_ROW_COLUMNS))
        return _log_columns(
            rows,
            np.array(self._targets, dtype=np.int64),
            np.array(self._buttons, dtype=bool),
            np.array([STATUS_CODES.index(s.value) for s in self._statuses], dtype=np.int8),
            self._segments,
            self.params.robot_radius,
            self.walls,
        )

    def result(self, seed: int | None = None) -> Trial:
        """The trial as it stands: its log, metrics and whether it completed."""
        columns = self._columns()
        return Trial(
            columns=columns,
            metrics=trial_metrics(columns, self.world),
            completed=self.completed,
            world=self.world,
            method=self.method,
            seed=seed,
            params=self.params,
        )


def run_trial(
    world: World | str | os.PathLike,
    method: str,
    pilot: Pilot,
    *,
    params: Params | None = None,
    seed: int | None = None,
    max_time: float = 300.0,
    sensor: LidarParams | None = None,
    controller: RateController | None = None,
    engine: str = "auto",
    walls: str = "solid",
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
    method : {"C", "H", "R1", "R2", "R3", "R1-RL", "R2-RL", "R3-RL"}
    pilot : Pilot
        Any object with ``reset(world, rng)`` and ``act(obs) -> (stick, button)``.
    params : Params, optional
        Law and robot parameters (``a_max`` is also the robot's acceleration limit).
    seed : int, optional
        Seeds the pilot's ``numpy.random.Generator`` (handed to ``pilot.reset``) and
        the sensor's, two independent streams spawned from it.
    max_time : float
        Simulated time limit [s] from the first tick, in (0, :data:`MAX_TIME`]; the
        trial is then incomplete.
    sensor : LidarParams, optional
        Fly with a simulated LIDAR instead of the perfect map (see :class:`Flight`).
    controller : RateController, optional
        A controller to reuse across trials (its map built once), for ``method``
        and ``params``; it is reset first. Built from the world when omitted.
    engine : {"auto", "compiled", "python"}
        Where the loop runs. ``"compiled"``: the whole trial in compiled code
        (:mod:`vsrc.sim.fastloop`), for a pilot with a compiled loop (the synthetic
        pilot) and a controller with one (a law or a baseline filter:
        ``controller.compiled_loop``); ``"python"``: the :class:`Flight`
        stepper, for any pilot; ``"auto"`` (default): compiled when possible. Both
        give the same trial, to the bit.
    walls : {"solid", "ghost"}
        Solid walls (default) stop the robot disk: its centre never comes closer than
        ``r_s = R − 1 mm`` to a wall and slides along it; ghost walls let it pass
        (see :class:`Flight`).

    Raises
    ------
    WorldError
        If the robot's disk (``params.robot_radius``) cannot fly ``world``: its start or
        a target within the radius of a wall, or a target it cannot reach
        (:func:`~vsrc.sim.world.check_world`).

    Returns
    -------
    Trial
        Log row ``k`` holds the state at the start of tick ``k`` (``t`` = k·dt from
        the first command), the stick and button read then, the command and the
        law's diagnostics, ``contact`` (ghost walls: the robot centre closer than
        ``R − 1 mm`` to a wall; solid walls: within ``R − 1 mm + 1e-9 m``, touching),
        ``clearance`` (distance to the nearest wall minus ``R`` [m]),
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
    check_world(world, params.robot_radius)  # cached: a dictionary look-up after the first
    if isinstance(max_time, bool) or not isinstance(max_time, int | float):
        raise ValueError(f"max_time must be a number of seconds, got {max_time!r}")
    if not (math.isfinite(max_time) and 0 < max_time <= MAX_TIME):
        raise ValueError(f"max_time must be in (0, {MAX_TIME:g}] s, got {max_time!r}")
    pilot_seed, sensor_seed = np.random.SeedSequence(seed).spawn(2)
    if controller is not None:
        if controller.method != method or controller.params != params:
            raise ValueError(
                f"controller runs {controller.method} with {controller.params}, "
                f"not {method} with {params}"
            )
        controller.reset()
    check_walls(walls)
    if engine not in ("auto", "compiled", "python"):
        raise ValueError(f"engine must be 'auto', 'compiled' or 'python', got {engine!r}")
    flight = Flight(
        world, method, params, controller, sensor=sensor,
        rng=np.random.default_rng(sensor_seed), walls=walls,
    )  # fmt: skip
    pilot.reset(world, np.random.default_rng(pilot_seed))
    compiled = _can_compile(pilot, flight.controller)
    if engine == "compiled" and not compiled:
        raise ValueError(
            "engine='compiled' needs a pilot with a compiled loop (SyntheticPilot) and a "
            "controller with one (compiled_loop); got "
            f"{type(pilot).__name__} and {flight.controller!r}"
        )
    if compiled and engine != "python":
        return _fly_compiled(flight, pilot, int(round(max_time / DT)), seed)
    for _ in range(int(round(max_time / DT))):
        stick, button = pilot.act(flight.observation())
        flight.tick(stick, button)
        if flight.completed:
            break
    return flight.result(seed)


def _can_compile(pilot: object, controller: object) -> bool:
    """Whether :mod:`vsrc.sim.fastloop` can fly this pilot with this controller."""
    return (
        getattr(pilot, "compiled_fly", None) is not None
        and getattr(pilot, "state", None) is not None
        and getattr(pilot, "rng", None) is not None
        and type(controller) in (RateController, BaselineController)
        and controller.compiled_loop
    )


def _fly_compiled(flight: Flight, pilot, n_ticks: int, seed: int | None) -> Trial:
    """Fly a prepared flight in compiled code (see :mod:`vsrc.sim.fastloop`)."""
    from vsrc.core.baselines._tick import Scratch

    ctl = flight.controller
    rows = np.empty((n_ticks, len(_ROW_COLUMNS)))
    targets = np.empty(n_ticks, dtype=np.int64)
    buttons = np.empty(n_ticks, dtype=np.bool_)
    statuses = np.empty(n_ticks, dtype=np.int8)
    lidar = flight.lidar
    if lidar is None:  # no sensor: empty beams; range, noise, dropout, period unused
        segs, cos, sin, sensor = np.zeros((0, 4)), np.zeros(0), np.zeros(0), (8.0, 0.0, 0.0, 1)
    else:
        segs, cos, sin = lidar.beams
        lp = lidar.params
        sensor = (lp.range, lp.noise, lp.dropout, lidar.period_ticks)
    fa = ctl.filter_arguments()
    sa = Scratch(fa, ctl.n_map_points, cos.shape[0]).args
    n, _, completed = pilot.compiled_fly(
        pilot.state, pilot.rng, *ctl.loop_arguments(), fa, sa,
        np.array(flight.position), np.array(flight._centers).reshape(-1, 2),
        np.array(flight._radii, dtype=np.float64), lidar is not None, segs, cos, sin, *sensor,
        flight._rng, flight._a_max, n_ticks, rows, targets, buttons, statuses,
        flight.walls == "solid", flight._segments, flight._r_s,
    )  # fmt: skip
    columns = _log_columns(  # copies of the rows used: the buffer for max_time is let go
        np.ascontiguousarray(rows[:n]), targets[:n].copy(), buttons[:n].copy(), statuses[:n],
        flight._segments, flight.params.robot_radius, flight.walls,
    )  # fmt: skip
    return Trial(
        columns=columns,
        metrics=trial_metrics(columns, flight.world),
        completed=bool(completed),
        world=flight.world,
        method=flight.method,
        seed=seed,
        params=flight.params,
    )
