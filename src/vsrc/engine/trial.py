"""One trial: a pilot flies a vehicle through a world under a safety filter at 100 Hz
(docs/method.md §6, §8).

The one engine of every trial. :func:`run_trial` flies a trial and returns its log and
metrics; :class:`Flight` is a trial in progress, advanced one tick at a time (the app
drives it in real time). A trial is made of three parts, each behind an interface:

* the **pilot** (:class:`~vsrc.pilots.base.Pilot`): who moves the stick;
* the **filter** (:class:`~vsrc.core.controller.Controller`): a law or a baseline;
* the **vehicle** (:class:`~vsrc.sim.plants.Plant`): what flies the command, with the
  walls' contact rule applied after each step (:mod:`vsrc.sim.contact`).

When all three have compiled twins (the synthetic and replay pilots, the laws and the
baselines, the built-in vehicles), the whole trial runs in compiled code
(:func:`vsrc.engine.loop.fly`); otherwise through :class:`Flight`. Both give the same
trial, to the bit.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from vsrc.core.controller import BASELINE_METHODS, Controller, make_controller
from vsrc.core.law import N_OUT, OUT
from vsrc.core.params import Params
from vsrc.core.status import STATUS_CODES, Status
from vsrc.engine.columns import KERNEL_SLOTS, LOG_COLUMNS, ROW_COLUMNS
from vsrc.pilots.base import Observation, Pilot
from vsrc.sim.contact import SOLID_CONTACT, nearest_distance, resolve_contact
from vsrc.sim.dynamics import DT, check_walls
from vsrc.sim.geometry import CONTACT_TOLERANCE, segments
from vsrc.sim.lidar import Lidar, LidarParams
from vsrc.sim.metrics import TrialMetrics, trial_metrics
from vsrc.sim.plants import Plant, make_vehicle, vehicle_spec
from vsrc.sim.sensors import sample_walls
from vsrc.sim.world import World, check_world, load_world

__all__ = ["LOG_COLUMNS", "MAX_TIME", "Flight", "Observation", "Pilot", "Trial", "run_trial"]

MAX_TIME: float = 3600.0
"""Longest time limit of one trial [s]: an hour, a log of 360 001 rows (~40 MB of
columns). Guards every entry point against a typo that would run for hours or
allocate gigabytes."""

_SLOTS = tuple(int(i) for i in KERNEL_SLOTS)
"""The output slots a row copies, in row order (:mod:`vsrc.engine.columns`)."""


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
        The law's parameters.
    vehicle : str
        The vehicle flown: a built-in's spec (``point-mass:a_max=35.0``), or a user
        plant's class name.
    """

    columns: dict[str, Any]
    metrics: TrialMetrics
    completed: bool
    world: World
    method: str
    seed: int | None
    params: Params = field(default_factory=Params)
    vehicle: str = "point-mass:a_max=35.0"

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
    :data:`~vsrc.core.status.STATUS_CODES`); contact and clearance from the positions.

    Contact: ghost walls, the centre closer than ``r_s = R − CONTACT_TOLERANCE`` to a
    wall; solid walls (which keep it at ``>= r_s``), within ``r_s + 1e-9`` m of one
    (touching the solid surface)."""
    columns: dict[str, Any] = {name: rows[:, i] for i, name in enumerate(ROW_COLUMNS)}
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
        The law's parameters (``a_max`` is the law's assumed braking, not the vehicle's).
    controller : Controller, optional
        The filter; built when omitted (:func:`~vsrc.core.controller.make_controller`),
        with the world's walls sampled at 1 cm as its static map (the perfect-map
        sensor), or, with a ``sensor``, with no map and ``max_data_age`` of three scan
        periods.
    sensor : LidarParams, optional
        Fly with a simulated LIDAR instead of the perfect map: a scan every
        ``100/rate`` ticks, handed to the controller as its live scan.
    rng : numpy.random.Generator, optional
        The sensor's noise and dropouts.
    walls : {"solid", "ghost"}
        ``"solid"`` (default): the walls stop the vehicle, its centre kept at distance
        ``>= r_s = R − CONTACT_TOLERANCE`` from every segment, sliding along them
        (:func:`~vsrc.sim.contact.resolve_contact`, docs/method.md §6); ``"ghost"``:
        it passes through them (the simulator before solid walls, bit for bit).
    vehicle : Plant or str, optional
        The vehicle (:func:`~vsrc.sim.plants.make_vehicle`): a :class:`~vsrc.sim.plants.Plant`
        or a spec such as ``"point-mass:a_max=20"``; the paper's point mass by default.
        It is reset to the world's start at rest. A plant with a compiled twin
        (``compiled()``) is stepped through it, by the same kernel as the compiled loop.

    Attributes
    ----------
    k : int
        Ticks simulated so far (``k·DT`` seconds since the flight was created).
    position, velocity : (float, float)
        The vehicle's state [m], [m/s].
    target : int
        Index of the current target.
    started, completed : bool
        Whether the trial has started (first non-zero stick) and ended.
    diagnostics : list of float
        The last tick's controller output (``vsrc.core.law.OUT`` layout), for a HUD.
    status : Status
        The last tick's controller status (``detail``: what was wrong, if anything).
    plant : Plant
        The vehicle.
    """

    def __init__(
        self,
        world: World,
        method: str,
        params: Params,
        controller: Controller | None = None,
        *,
        sensor: LidarParams | None = None,
        rng: np.random.Generator | None = None,
        walls: str = "solid",
        vehicle: Plant | str | None = None,
        controller_options: dict | None = None,
    ):
        self.walls = check_walls(walls)
        self.world = world
        self.method = method
        self.params = params
        self.lidar = None if sensor is None else Lidar(world, sensor)
        self.rng = np.random.default_rng() if rng is None else rng
        options = dict(controller_options or {})
        if options and controller is not None:
            raise ValueError("give controller_options or a controller, not both")
        if options and method in BASELINE_METHODS:
            raise ValueError(
                f"controller_options ({', '.join(options)}) are for the laws, not the "
                f"baseline {method}"
            )
        if controller is None:
            if self.lidar is None:
                controller = make_controller(method, params, sample_walls(world), **options)
            else:
                controller = make_controller(method, params, max_data_age=3.0 / sensor.rate,
                                             **options)  # fmt: skip
        self.controller = controller
        self.plant = make_vehicle(vehicle)
        twin = getattr(self.plant, "compiled", None)
        self.twin = twin() if callable(twin) else None
        """The plant's compiled twin (:class:`~vsrc.sim.plants.PlantArgs`), or None."""
        self.position = (float(world.start[0]), float(world.start[1]))
        self.velocity = (0.0, 0.0)
        self.plant.reset(np.array(self.position), np.zeros(2))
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
        self.segments = np.ascontiguousarray(segments(world), dtype=np.float64)
        """The walls' segments ``[ax, ay, bx, by]`` [m], (S, 4)."""
        self.r_s = params.robot_radius - CONTACT_TOLERANCE
        """The closest the centre may come to a solid wall [m]."""
        self.centers = np.array([(float(t.center[0]), float(t.center[1])) for t in world.targets])
        self.centers = self.centers.reshape(-1, 2)
        """The targets' centres [m], (T, 2)."""
        self.radii = np.array([float(t.radius) for t in world.targets], dtype=np.float64)
        """The targets' radii [m], (T,)."""
        self._target_list = [
            (tuple(c), r) for c, r in zip(self.centers.tolist(), self.radii.tolist(), strict=True)
        ]
        self._solid = walls == "solid"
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
            self._scan = self.lidar.scan(self.position, self.rng)  # the sensor runs on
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
        self._targets.append(self.target)
        self._buttons.append(button)
        self._statuses.append(self.status)
        if button and not self._was_down:
            center, radius = self._target_list[self.target]
            dx = position[0] - center[0]
            dy = position[1] - center[1]
            if math.sqrt(dx * dx + dy * dy) <= radius:
                self.target += 1
                if self.target == len(self._target_list):
                    self.completed = True
                    return
        self._was_down = button
        self._advance(o[OUT.VX], o[OUT.VY])

    def _advance(self, cx: float, cy: float) -> None:
        """Fly the vehicle one tick under the command, then apply the walls."""
        if self.twin is not None:
            from vsrc.engine.loop import advance

            twin = self.twin
            x, y, vx, vy = advance(twin.code, twin.params, twin.state, self.position[0],
                                   self.position[1], cx, cy, DT, self._solid, self.segments,
                                   self.r_s)  # fmt: skip
        else:
            x, y, vx, vy = _plant_move(self.plant, self.position, (cx, cy))
            if self._solid:
                x, y, vx, vy, changed = resolve_contact(
                    self.position[0], self.position[1], x, y, vx, vy, DT, self.segments, self.r_s
                )
                if changed:  # the plant's own correct() if it has one, else reset()
                    tell = getattr(self.plant, "correct", None) or self.plant.reset
                    tell(np.array((x, y)), np.array((vx, vy)))
        self.position = (x, y)
        self.velocity = (vx, vy)

    def log(self) -> pd.DataFrame:
        """The log so far: one row per tick since the first command, :data:`LOG_COLUMNS`."""
        return pd.DataFrame(self._columns(), columns=list(LOG_COLUMNS))

    def _columns(self) -> dict[str, Any]:
        rows = np.array(self._rows, dtype=np.float64).reshape(-1, len(ROW_COLUMNS))
        return _log_columns(
            rows,
            np.array(self._targets, dtype=np.int64),
            np.array(self._buttons, dtype=bool),
            np.array([STATUS_CODES.index(s.value) for s in self._statuses], dtype=np.int8),
            self.segments,
            self.params.robot_radius,
            self.walls,
        )

    def result(self, seed: int | None = None) -> Trial:
        """The trial as it stands: its log, metrics and whether it completed."""
        return _trial(self, self._columns(), self.completed, seed)


def _trial(flight: Flight, columns: dict[str, Any], completed: bool, seed: int | None) -> Trial:
    return Trial(
        columns=columns,
        metrics=trial_metrics(columns, flight.world),
        completed=bool(completed),
        world=flight.world,
        method=flight.method,
        seed=seed,
        params=flight.params,
        vehicle=vehicle_spec(flight.plant),
    )


def _plant_move(plant: Plant, position, command) -> tuple[float, float, float, float]:
    """A user plant's step as four finite floats; ``ValueError`` naming the plant when
    it returns anything else (a trial must not go on from a state it cannot read)."""
    p1, v1 = plant.step(np.array(command, dtype=np.float64), DT)
    try:
        x, y = (float(c) for c in np.reshape(p1, 2))
        vx, vy = (float(c) for c in np.reshape(v1, 2))
    except (TypeError, ValueError):
        raise ValueError(
            f"vehicle {type(plant).__name__}: step must return (position, velocity), two "
            f"arrays of shape (2,), got {p1!r}, {v1!r}"
        ) from None
    if not all(math.isfinite(c) for c in (x, y, vx, vy)):
        raise ValueError(
            f"vehicle {type(plant).__name__}: step returned a non-finite state "
            f"(position {[x, y]}, velocity {[vx, vy]})"
        )
    return x, y, vx, vy


def run_trial(
    world: World | str | os.PathLike,
    method: str,
    pilot: Pilot,
    *,
    params: Params | None = None,
    seed: int | None = None,
    max_time: float = 300.0,
    sensor: LidarParams | None = None,
    controller: Controller | None = None,
    engine: str = "auto",
    walls: str = "solid",
    vehicle: Plant | str | None = None,
    controller_options: dict | None = None,
) -> Trial:
    """Fly one trial and return its log and metrics.

    Each tick (``dt`` = 0.01 s): the pilot observes the state and returns stick and
    button; the filter computes ``V_d`` from the state at the start of the tick, with
    every wall sampled at 1 cm as its static map (the perfect-map sensor); the vehicle
    flies it for one tick (the point mass: its velocity moves toward ``V_d`` by at most
    ``a_max·dt`` and its position follows), and the walls' contact rule resolves a step
    that would enter a wall (docs/method.md §6).

    The trial starts at the first tick with a non-zero stick (earlier ticks are not
    logged: the vehicle rests at the start). A *press* is a tick whose button is down
    and was up the tick before; a press with the vehicle's centre within the current
    target's radius reaches it, and reaching the last target ends the trial. Other
    presses are logged and ignored.

    Parameters
    ----------
    world : World, or a built-in name or TOML path
    method : str
        A law (``"C"``, ``"H"``, ``"R1"``, ``"R2"``, ``"R3"``, ``"R1-RL"``, …) or a
        baseline (:data:`~vsrc.core.controller.ALL_METHODS`).
    pilot : Pilot
        Any object with ``reset(world, rng)`` and ``act(obs) -> (stick, button)``.
    params : Params, optional
        The law's parameters (``a_max`` is the braking the law assumes; the vehicle's
        own is its parameters').
    seed : int, optional
        Seeds the pilot's ``numpy.random.Generator`` (handed to ``pilot.reset``) and
        the sensor's, two independent streams spawned from it.
    max_time : float
        Simulated time limit [s] from the first tick, in (0, :data:`MAX_TIME`]; the
        trial is then incomplete.
    sensor : LidarParams, optional
        Fly with a simulated LIDAR instead of the perfect map (see :class:`Flight`).
    controller : Controller, optional
        A controller to reuse across trials (its map built once), for ``method``
        and ``params``; it is reset first. Built from the world when omitted.
    engine : {"auto", "compiled", "python"}
        Where the loop runs. ``"compiled"``: the whole trial in compiled code
        (:func:`vsrc.engine.loop.fly`), for a pilot, a controller and a vehicle that
        all have compiled twins (the synthetic or replay pilot; a law or a baseline,
        ``controller.compiled_loop``; a built-in vehicle); ``"python"``: the
        :class:`Flight` stepper, for any of them; ``"auto"`` (default): compiled when
        possible. Both give the same trial, to the bit.
    walls : {"solid", "ghost"}
        Solid walls (default) stop the vehicle: its centre never comes closer than
        ``r_s = R − 1 mm`` to a wall and slides along it; ghost walls let it pass
        (see :class:`Flight`).
    vehicle : Plant or str, optional
        The vehicle: a :class:`~vsrc.sim.plants.Plant` (any object with ``reset`` and
        ``step``) or a built-in's spec (:func:`~vsrc.sim.plants.make_vehicle`);
        ``"point-mass"`` (the paper's, ``a_max`` = 35 m/s²) by default.
    controller_options : dict, optional
        Keyword options of the controller built when ``controller`` is omitted: a law's
        vehicle options (``shaper``, ``region_speed``; :mod:`vsrc.core.shaper`) and
        ``scale_rate`` (:class:`~vsrc.RateController`).

    Raises
    ------
    WorldError
        If the robot's disk (``params.robot_radius``) cannot fly ``world``: its start or
        a target within the radius of a wall, or a target it cannot reach
        (:func:`~vsrc.sim.world.check_world`).
    ValueError
        For a bad ``max_time``, ``engine``, ``walls`` or ``vehicle``, a controller for
        another method, or a vehicle whose step returns a non-finite state.

    Returns
    -------
    Trial
        Log row ``k`` holds the state at the start of tick ``k`` (``t`` = k·dt from
        the first command), the stick and button read then, the command and the
        filter's diagnostics, ``contact`` (ghost walls: the centre closer than
        ``R − 1 mm`` to a wall; solid walls: within ``R − 1 mm + 1e-9 m``, touching),
        ``clearance`` (distance to the nearest wall minus ``R`` [m]),
        ``target`` (index of the current target before this tick's press) and
        ``status`` (the controller's status); the columns are
        :data:`vsrc.engine.columns.LOG_TABLE`'s.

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
        rng=np.random.default_rng(sensor_seed), walls=walls, vehicle=vehicle,
        controller_options=controller_options,
    )  # fmt: skip
    pilot.reset(world, np.random.default_rng(pilot_seed))
    pilot_twin = _compiled_pilot(pilot)
    compiled = (
        pilot_twin is not None
        and getattr(flight.controller, "compiled_loop", False) is True
        and flight.twin is not None
    )
    if engine == "compiled" and not compiled:
        raise ValueError(
            "engine='compiled' needs a pilot, a controller and a vehicle that each have a "
            "compiled loop (the synthetic or replay pilot; a law or baseline with "
            "compiled_loop; a built-in vehicle); got "
            f"{type(pilot).__name__}, {flight.controller!r} and {flight.plant!r}"
        )
    n_ticks = int(round(max_time / DT))
    if compiled and engine != "python":
        return _fly_compiled(flight, pilot_twin, pilot.rng, n_ticks, seed)
    for _ in range(n_ticks):
        stick, button = pilot.act(flight.observation())
        flight.tick(stick, button)
        if flight.completed:
            break
    return flight.result(seed)


def _compiled_pilot(pilot: object):
    """The pilot's compiled twin (``compiled()``, after ``reset``) and its generator, or
    None when it has none."""
    make = getattr(pilot, "compiled", None)
    if not callable(make) or getattr(pilot, "rng", None) is None:
        return None
    return make()


_NO_SENSOR = None


def _sensor_args(lidar: Lidar | None):
    """The LIDAR as the compiled loop takes it (no sensor: empty beams, unused values)."""
    from vsrc.engine.loop import SensorArgs

    if lidar is None:
        global _NO_SENSOR
        if _NO_SENSOR is None:
            _NO_SENSOR = SensorArgs(False, np.zeros((0, 4)), np.zeros(0), np.zeros(0), 8.0, 0.0,
                                    0.0, 1)  # fmt: skip
        return _NO_SENSOR
    segs, cos, sin = lidar.beams
    lp = lidar.params
    return SensorArgs(True, segs, cos, sin, float(lp.range), float(lp.noise), float(lp.dropout),
                      int(lidar.period_ticks))  # fmt: skip


def _fly_compiled(flight: Flight, pilot_twin, pilot_rng, n_ticks: int, seed: int | None) -> Trial:
    """Fly a prepared flight in compiled code (:func:`vsrc.engine.loop.fly`)."""
    from vsrc.baselines._tick import Scratch
    from vsrc.engine.loop import LogArrays, TaskArgs, fly

    ctl = flight.controller
    filt = ctl.loop_filter()
    n_beams = 0 if flight.lidar is None else flight.lidar.beams[1].shape[0]
    scratch = Scratch(filt.baseline, ctl.n_map_points, n_beams).args
    log = LogArrays(
        np.empty((n_ticks, len(ROW_COLUMNS))),
        np.empty(n_ticks, dtype=np.int64),
        np.empty(n_ticks, dtype=np.bool_),
        np.empty(n_ticks, dtype=np.int8),
    )
    task = TaskArgs(
        np.array(flight.position), flight.centers, flight.radii, n_ticks, flight.walls == "solid",
        flight.segments, float(flight.r_s),
    )  # fmt: skip
    n, _, completed = fly(
        pilot_twin, pilot_rng, filt, scratch, flight.twin, task, _sensor_args(flight.lidar),
        flight.rng, log,
    )  # fmt: skip
    rows, targets, buttons, statuses = log
    columns = _log_columns(  # copies of the rows used: the buffer for max_time is let go
        np.ascontiguousarray(rows[:n]), targets[:n].copy(), buttons[:n].copy(), statuses[:n],
        flight.segments, flight.params.robot_radius, flight.walls,
    )  # fmt: skip
    return _trial(flight, columns, completed, seed)
