"""Run the paper's within-subject study with synthetic pilots (docs/method.md §10).

Each subject is a synthetic pilot drawn from the population; it flies every
method block in its Williams order, each world twice per block in a shuffled
order. Trials run in parallel processes; each trial's result depends only on its
place in the study (its seed comes from ``(seed, subject, block, trial)``), so the
results are the same whatever the number of processes. Each trial's log is saved
the moment it ends and ``trials.csv`` rewritten; running again on the same
directory skips the finished trials (resume).

Each trial's log and row are written (atomically) by the worker the moment the
trial ends (``logs/NAME.parquet``, ``logs/NAME.json``); ``trials.csv``, the index
of all rows, is rewritten at most once a second and at the end, and rebuilt from
the row files on resume.

A directory never mixes two studies, and bad input never leaves a half-made one:

- everything is checked in this process before any file is written or any worker
  starts: the configuration (:class:`StudyConfig`, with the bounds of
  :data:`MAX_SUBJECTS`, :data:`MAX_SEED`, :data:`MAX_TIME`), ``jobs``
  (:data:`MAX_JOBS`), and every world, loaded and hashed
  (:func:`~vsrc.study.storage.world_sha256`); workers fly the worlds loaded here;
- a run holds the directory's lock (:func:`~vsrc.study.storage.study_lock`), and
  removes the temporary files a killed run left before it writes anything;
- a resume needs ``protocol.json`` with the same configuration and world hashes
  (a protocol beside results of no known design is refused); every row of
  ``trials.csv`` must be a planned trial; a finished trial whose log does not read
  back with the rows its duration implies is deleted and flown again, with a
  warning on stderr;
- a trial that fails in a worker stops the run with one line naming it
  (:class:`~vsrc.study.storage.StudyDirError`, which crosses process boundaries).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field, fields
from functools import lru_cache, partial
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from vsrc import __version__
from vsrc.core.controller import (
    BASELINE_METHODS,
    DEFAULT_SCALE_RATE,
    LIMITED_METHODS,
    Controller,
    make_controller,
)
from vsrc.core.law import METHODS
from vsrc.core.params import Params
from vsrc.core.shaper import REGION_SPEEDS, Shaper
from vsrc.engine.output import log_parquet_bytes
from vsrc.engine.trial import run_trial
from vsrc.files import remove_stray_temporaries, write_atomic
from vsrc.pilots.population import DEFAULT_POPULATION, draw_population, resolve_population
from vsrc.pilots.synthetic import PilotParams, SyntheticPilot
from vsrc.sim.dynamics import check_walls
from vsrc.sim.lidar import parse_sensor_spec
from vsrc.sim.plants import DEFAULT_VEHICLE, make_vehicle, vehicle_spec
from vsrc.sim.sensors import sample_walls
from vsrc.sim.world import World, check_world, world_names
from vsrc.study.executors import (
    WORKER_TIMEOUT,
    ExecutionError,
    check_scheduler,
    check_worker_timeout,
    map_unordered,
)
from vsrc.study.protocol import (
    MAX_JOBS,
    MAX_SEED,
    MAX_SUBJECTS,
    MAX_TIME,
    TrialSpec,
    check_design,
    subject_plan,
)
from vsrc.study.simquest import trial_experience
from vsrc.study.storage import (
    TRIAL_COLUMNS,
    StudyDirError,
    expected_log_rows,
    log_name,
    log_rows,
    read_protocol,
    read_trials,
    result_files,
    study_lock,
    world_labels,
    world_sha256,
    write_json,
    write_protocol,
    write_trials,
)

__all__ = [
    "MAX_JOBS",
    "MAX_SEED",
    "MAX_SUBJECTS",
    "MAX_TIME",
    "StudyConfig",
    "StudySummary",
    "SubjectTask",
    "fly_subject",
    "plan_study",
    "simulate_study",
    "subject_tasks",
    "trial_row",
]

_NEWER_DEFAULTS = {
    "sensor": None,
    "population": None,
    "walls": "ghost",
    "shaper": None,
    "region_speed": "current",
}
"""Config keys added after the first release, as a study that predates them has them
(a study from before solid walls was flown with ghost walls)."""
_OLD_SCALE_RATE = 1.0  # [1/s] the -RL methods' rate before scale_rate was recorded


def _upgraded(config: dict) -> dict:
    """A ``protocol.json`` config as this version would write it for the same study."""
    config = {**_NEWER_DEFAULTS, **config}
    if "vehicle" not in config:  # before vehicles: the point mass braked at the law's a_max
        params = config.get("params")
        a_max = params.get("a_max", 35.0) if isinstance(params, dict) else 35.0
        config["vehicle"] = f"point-mass:a_max={float(a_max)!r}"
    population = config["population"]
    if population is None:  # before named populations: the careful one
        config["population"] = "careful"
    elif isinstance(population, str) and ":" not in population and "=" in population:
        config["population"] = f"careful:{population}"
    if "scale_rate" not in config:
        methods = config.get("methods")
        methods = methods if isinstance(methods, list) else []
        limited = any(isinstance(m, str) and m in LIMITED_METHODS for m in methods)
        config["scale_rate"] = _OLD_SCALE_RATE if limited else None
    return config


def _check_int(name: str, value, lo: int, hi: int) -> None:
    """``ValueError`` unless ``value`` is an integer (not a bool) with ``lo <= value <= hi``."""
    if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= hi:
        raise ValueError(f"{name} must be an integer from {lo} to {hi}, got {value!r}")


def _check_optional_str(name: str, value) -> None:
    if value is not None and not isinstance(value, str):
        raise ValueError(f"{name} must be a string or None, got {value!r}")


_INDEX_EVERY = 1.0  # [s] between rewrites of trials.csv (each trial's own files are immediate)


@dataclass(frozen=True)
class StudyConfig:
    """The design of a simulated study.

    Attributes
    ----------
    subjects : int
        Number of synthetic subjects (the paper: 15), 1 … :data:`MAX_SUBJECTS`.
    seed : int
        Seeds the population, the world orders and every trial; ``0 <= seed <``
        :data:`MAX_SEED`.
    methods : tuple of str
        Methods in the order the Williams design numbers them (a list is taken as
        a tuple).
    worlds : tuple of str
        World names or TOML paths (a list is taken as a tuple).
    repetitions : int
        Flights of each world per method block (the paper: 2), 1 …
        :data:`~vsrc.study.protocol.MAX_REPETITIONS`.
    max_time : float
        Time limit of a trial [s], ``0 < max_time <=`` :data:`MAX_TIME`.
    params : Params
        Law and robot parameters.
    sensor : str, optional
        ``"lidar[:key=value,...]"`` to fly with a simulated LIDAR; None for the
        perfect map.
    scale_rate : float, optional
        Rise limit [1/s] of the rate-limited methods' risk scale (``R1-RL``,
        ``R2-RL``, ``R3-RL``); None for
        :data:`~vsrc.core.controller.DEFAULT_SCALE_RATE`. Stored as the rate used when
        the study has such a method, else as None. The paper's five laws are never
        limited.
    population : str
        The synthetic population (:func:`~vsrc.pilots.population.resolve_population`):
        ``"paper"`` (the default, fitted to the paper's results), ``"careful"``, a
        ``.json`` file, optionally followed by ``":field=value,..."`` to move its
        median subject for a sensitivity analysis (``"field=value,..."`` alone moves
        the default population's). Stored as given with the name made explicit.
    walls : {"solid", "ghost"}
        Solid walls (default) stop the robot disk; ghost walls let it pass (the
        simulator before solid walls; a ``protocol.json`` without the field was
        flown with them). See :func:`~vsrc.engine.trial.run_trial`.
    vehicle : str or Plant
        The vehicle every trial flies (:func:`~vsrc.sim.plants.make_vehicle`): a
        built-in's spec (``"point-mass"``, the default; ``"point-mass:a_max=20"``), a
        user plant's import path (``"package.module:Class"``, built with no arguments)
        or a :class:`~vsrc.sim.plants.Plant` object (picklable, for ``jobs > 1``; each
        trial resets it). Stored as its spec (``point-mass:a_max=35.0``; a
        ``protocol.json`` without the field was flown on the point mass with the law's
        ``a_max``).
    shaper : Shaper, optional
        The laws' command shaper (:class:`~vsrc.Shaper`; docs/vehicles.md); the
        baselines fly without it. Stored as ``{"accel", "jerk"}`` (``jerk`` null for
        none) or null.
    region_speed : {"current", "max"}
        The laws' critical region on the vehicle's speed (the paper's) or on the larger
        of it and the command's (docs/vehicles.md).
    """

    subjects: int = 15
    seed: int = 0
    methods: tuple[str, ...] = METHODS
    worlds: tuple[str, ...] = field(default_factory=world_names)
    repetitions: int = 2
    max_time: float = 300.0
    params: Params = field(default_factory=Params)
    sensor: str | None = None
    scale_rate: float | None = None
    population: str = DEFAULT_POPULATION
    walls: str = "solid"
    vehicle: Any = DEFAULT_VEHICLE
    shaper: Shaper | None = None
    region_speed: str = "current"

    def __post_init__(self) -> None:
        """Check every field: ``ValueError`` beginning with the field's name, never
        ``TypeError``, before anything costly (the population is not drawn here)."""
        _check_int("subjects", self.subjects, 1, MAX_SUBJECTS)
        _check_int("seed", self.seed, 0, MAX_SEED - 1)
        for name in ("methods", "worlds"):
            if isinstance(getattr(self, name), list):
                object.__setattr__(self, name, tuple(getattr(self, name)))
        check_design(self.methods, self.worlds, self.repetitions)
        self._check_max_time()
        if not isinstance(self.params, Params):
            raise ValueError(f"params must be a Params, got {self.params!r}")
        _check_optional_str("sensor", self.sensor)
        _check_optional_str("population", self.population)
        parse_sensor_spec(self.sensor)  # raises on a bad spec
        spec = self.population
        if spec is None or not spec.strip():
            spec = DEFAULT_POPULATION
        elif ":" not in spec and "=" in spec:
            spec = f"{DEFAULT_POPULATION}:{spec}"
        from vsrc.study.simquest import questionnaire_model

        questionnaire_model(resolve_population(spec).questionnaire)  # raises on a bad spec
        object.__setattr__(self, "population", spec.strip())
        check_walls(self.walls)
        if self.shaper is not None and not isinstance(self.shaper, Shaper):
            raise ValueError(f"shaper must be a vsrc.Shaper or None, got {self.shaper!r}")
        if self.region_speed not in REGION_SPEEDS:
            raise ValueError(
                f"region_speed must be one of {', '.join(REGION_SPEEDS)}, got {self.region_speed!r}"
            )
        plant = make_vehicle(self.vehicle)  # raises on a bad spec or object
        if isinstance(self.vehicle, str):
            object.__setattr__(self, "vehicle", vehicle_spec(plant))
        if self.scale_rate is not None and not (
            isinstance(self.scale_rate, int | float)
            and not isinstance(self.scale_rate, bool)
            and math.isfinite(self.scale_rate)
            and self.scale_rate > 0
        ):
            raise ValueError(f"scale_rate must be a number > 0 [1/s], got {self.scale_rate!r}")
        # Record the rate the -RL methods run at (so protocol.json says it, and a
        # change of the default cannot resume a study made with another), and none
        # for a study without them.
        limited = any(m in LIMITED_METHODS for m in self.methods)
        rate = DEFAULT_SCALE_RATE if self.scale_rate is None else float(self.scale_rate)
        object.__setattr__(self, "scale_rate", rate if limited else None)

    def _check_max_time(self) -> None:
        t = self.max_time
        if not (
            isinstance(t, int | float)
            and not isinstance(t, bool)
            and math.isfinite(t)
            and 0 < t <= MAX_TIME
        ):
            raise ValueError(f"max_time must be a number > 0 and <= {MAX_TIME:g} [s], got {t!r}")

    def as_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["methods"] = list(self.methods)
        d["worlds"] = list(self.worlds)
        d["params"] = asdict(self.params)
        d["vehicle"] = self.vehicle if isinstance(self.vehicle, str) else vehicle_spec(self.vehicle)
        if self.shaper is not None:
            jerk = self.shaper.jerk
            d["shaper"] = {"accel": self.shaper.accel, "jerk": None if math.isinf(jerk) else jerk}
        return d


@dataclass(frozen=True)
class StudySummary:
    """What a call of :func:`simulate_study` did.

    Attributes
    ----------
    study_dir : Path
    n_trials : int
        Trials in the design.
    n_run : int
        Trials run by this call (the rest were already done).
    n_completed : int
        Trials of the whole study that reached the last target.
    simulated_time : float
        Sum of the trial durations run by this call [s].
    wall_time : float
        Wall-clock time of this call [s].
    """

    study_dir: Path
    n_trials: int
    n_run: int
    n_completed: int
    simulated_time: float
    wall_time: float

    @property
    def speed(self) -> float:
        """Simulated trial time per wall-clock second (× real time)."""
        return self.simulated_time / self.wall_time if self.wall_time > 0 else float("nan")


def plan_study(
    config: StudyConfig, labels: dict[str, str] | None = None
) -> tuple[list[TrialSpec], dict[int, PilotParams]]:
    """Every trial of the study, and each subject's pilot.

    ``labels`` maps an entry of ``config.worlds`` to the name its trials record
    (:func:`~vsrc.study.storage.world_labels`); entries it lacks go by themselves. The
    names change no trial: orders and seeds come from the worlds' places.
    """
    worlds = tuple((labels or {}).get(w, w) for w in config.worlds)
    population = draw_population(
        config.subjects,
        np.random.default_rng([config.seed, 0x9E0]),
        population=resolve_population(config.population),
    )
    pilots = {s: population[s - 1] for s in range(1, config.subjects + 1)}
    specs = [
        spec
        for s in pilots
        for spec in subject_plan(
            s, config.methods, worlds, seed=config.seed, repetitions=config.repetitions
        )
    ]
    return specs, pilots


@dataclass(frozen=True)
class StudyWorld:
    """A world of the study as this process loaded it, with its content hash.

    Workers fly ``world`` itself (it travels with each trial), never the file again,
    so a file edited during a run cannot reach a trial. Two are equal when their
    name and hash are (the key of the per-process controller cache).

    Attributes
    ----------
    name : str
        As in ``StudyConfig.worlds``: a built-in name or a TOML path (the study's
        files call it by its label, :func:`~vsrc.study.storage.world_labels`).
    sha256 : str
        :func:`~vsrc.study.storage.world_sha256` of ``world``.
    world : World
    """

    name: str
    sha256: str
    world: Any = field(compare=False, repr=False)

    @classmethod
    def load(cls, name: str) -> StudyWorld:
        """Load and hash one world, 2D or 3D (``WorldError`` naming the file if it
        cannot)."""
        from vsrc.sim.world3d import load_any_world

        world = load_any_world(name)
        return cls(name, world_sha256(world), world)

    @property
    def is_3d(self) -> bool:
        """Whether this is a 3D world (:class:`~vsrc.sim.world3d.World3D`)."""
        return not isinstance(self.world, World)

    def as_dict(self) -> dict:
        """The world's entry in ``protocol.json``: ``{"sha256": ..., "source": ...}``."""
        return {"sha256": self.sha256, "source": str(self.world.source)}


def _protocol(
    config: StudyConfig, specs: list[TrialSpec], pilots: dict, worlds: dict[str, StudyWorld]
) -> dict:
    """``protocol.json`` of a study; ``worlds`` by label (each StudyWorld's ``name`` is
    its entry of ``config.worlds``, the key of ``world_hashes``)."""
    hashes = {}
    for label, w in worlds.items():
        hashes[w.name] = w.as_dict() | ({} if label == w.name else {"name": label})
    orders: dict[str, list] = {}
    for spec in specs:
        orders.setdefault(str(spec.subject), [])
        if spec.trial == 1:
            orders[str(spec.subject)].append(spec.method)
    return {
        "schema_version": 1,
        "kind": "simulated",
        "vsrc_version": __version__,
        "config": config.as_dict(),
        "world_hashes": hashes,
        "design": "Williams (two Latin squares for an odd number of methods)",
        "method_orders": orders,
        "trials": [spec.as_dict() for spec in specs],
        "population": _population_record(config.population),
        "pilots": {str(s): asdict(p) for s, p in pilots.items()},
    }


def _population_record(spec: str) -> dict:
    """``protocol.json``'s record of the population: its spec, name, hash, provenance."""
    population = resolve_population(spec)
    return {
        "spec": spec,
        "name": population.name,
        "sha256": population.sha256,
        "provenance": population.provenance,
    }


def _filter_options(method: str, scale_rate, shaper, region_speed: str) -> dict[str, Any]:
    """The controller's options for ``method`` in a study: the -RL methods' rate, and the
    vehicle's options (``shaper``, ``region_speed``) for the laws only."""
    options: dict[str, Any] = {"scale_rate": scale_rate} if method in LIMITED_METHODS else {}
    if method not in BASELINE_METHODS:
        if shaper is not None:
            options["shaper"] = shaper
        if region_speed != "current":
            options["region_speed"] = region_speed
    return options


@lru_cache(maxsize=64)
def _controller(
    world: StudyWorld,
    method: str,
    params: Params,
    sensor: str | None,
    scale_rate: float | None,
    shaper: Shaper | None = None,
    region_speed: str = "current",
) -> Controller:
    """One controller per world, method and parameters in each worker process (building
    the 1 cm wall map costs milliseconds); :func:`run_trial` resets it before every trial.
    The vehicle's options (``shaper``, ``region_speed``) go to the laws only."""
    options = _filter_options(method, scale_rate, shaper, region_speed)
    lidar = parse_sensor_spec(sensor)
    if lidar is not None:
        return make_controller(method, params, max_data_age=3.0 / lidar.rate, **options)
    return make_controller(method, params, sample_walls(world.world), **options)


@lru_cache(maxsize=64)
def _interned(world: StudyWorld) -> World:
    """One World object per study world in each worker process. Every task carries an
    unpickled copy; flying the first one keeps the pilot's route cache (per world
    object) and the world check's cache warm: ~5 ms a trial."""
    return world.world


def _fly_one(spec: TrialSpec, pilot, config: StudyConfig, world: StudyWorld):
    """Fly one planned trial with this subject's pilot (which carries its session on)."""
    if world.is_3d:
        return _fly_one3d(spec, pilot, config, world)
    return run_trial(
        _interned(world),
        spec.method,
        pilot,
        params=config.params,
        seed=spec.seed,
        max_time=config.max_time,
        sensor=parse_sensor_spec(config.sensor),
        controller=_controller(
            world,
            spec.method,
            config.params,
            config.sensor,
            config.scale_rate,
            config.shaper,
            config.region_speed,
        ),  # fmt: skip
        walls=config.walls,
        vehicle=config.vehicle,
    )


def _fly_one3d(spec: TrialSpec, pilot, config: StudyConfig, world: StudyWorld):
    """Fly one planned trial in a 3D world (:func:`~vsrc.engine.trial3d.run_trial3d`):
    the 3D pilot with mode-2 sticks, the perfect 3D map, the study's walls."""
    from vsrc.engine.trial3d import run_trial3d

    options = _filter_options(spec.method, config.scale_rate, config.shaper, config.region_speed)
    return run_trial3d(
        _interned(world), spec.method, pilot, params=config.params, seed=spec.seed,
        max_time=config.max_time, vehicle=vehicle3d(config.vehicle), controller_options=options,
        walls=config.walls,
    )  # fmt: skip


def vehicle3d(spec) -> str:
    """The 3D flight's vehicle for a study's ``vehicle``: its spec, which
    :func:`~vsrc.sim.vehicles3d.make_vehicle3` builds in 3D (``point-mass``, ``lag``,
    ``px4-like``, ``rotorpy:SET`` with their parameters); ``ValueError`` naming the spec
    for one that has no 3D form (a user's plant)."""
    from vsrc.sim.vehicles3d import make_vehicle3

    text = str(spec)
    try:
        make_vehicle3(text)
    except (ValueError, ImportError) as exc:
        raise ValueError(f"vehicle: {text!r} has no 3D form in a study ({exc})") from None
    return text


def check_study3d(config: StudyConfig, worlds: dict[str, StudyWorld]) -> None:
    """``ValueError`` (one line naming the option) for a study that mixes 2D and 3D
    worlds or asks a 3D study for what it does not fly: a LIDAR spec (2D), a vehicle
    without a 3D form or a baseline without one."""
    kinds = {w.is_3d for w in worlds.values()}
    if kinds != {True}:
        if len(kinds) > 1:
            flat = [e for e, w in worlds.items() if not w.is_3d]
            raise ValueError(
                f"worlds: a study flies 2D or 3D worlds, not both ({', '.join(flat)} "
                "2D, the others 3D)"
            )
        return
    if config.sensor is not None:
        raise ValueError(
            f"sensor: {config.sensor!r} is a 2D LIDAR; a 3D study flies the perfect 3D map"
        )
    vehicle3d(config.vehicle)
    from vsrc.core.controller import RateController

    for method in config.methods:
        try:
            RateController(method, config.params, dims=3)
        except ValueError as exc:
            raise ValueError(f"methods: {exc}") from None


def trial_row(spec: TrialSpec, trial) -> dict:
    """A flown trial's row of ``trials.csv`` (the plan's fields, the four metrics,
    ``completed`` and the log's name), with ``duration`` (the logged time [s], not
    written) and ``experience`` (what the subject experienced, for its questionnaires:
    :func:`~vsrc.study.simquest.trial_experience`; kept in the row file)."""
    rel = log_name(spec.subject, spec.block, spec.trial, spec.method, spec.world)
    return {
        **spec.as_dict(),
        **trial.metrics.as_dict(),
        "completed": trial.completed,
        "log": rel,
        "duration": trial.duration,
        "experience": trial_experience(trial.columns, trial.metrics, trial.world),
    }


class SubjectTask(NamedTuple):
    """One subject's session to fly (:func:`subject_tasks`; a task for any process or
    machine: it pickles).

    Attributes
    ----------
    session : tuple of TrialSpec
        All the subject's trials, in session order (block, trial).
    todo : frozenset
        The keys (``TrialSpec.key``) of the trials still to save.
    pilot : PilotParams
        The subject.
    config : StudyConfig
    worlds : dict of str to StudyWorld
        The worlds the session flies.
    """

    session: tuple[TrialSpec, ...]
    todo: frozenset
    pilot: PilotParams
    config: StudyConfig
    worlds: dict[str, StudyWorld]


def fly_subject(task: SubjectTask):
    """Fly one subject's session: every trial of the subject in the order of the plan,
    with one pilot, so that what it learns carries from trial to trial and block to
    block (``docs/pilot.md``). Yields ``(spec, trial, row)`` for every trial as it ends
    (``row``: :func:`trial_row`). A trial that fails raises one ``RuntimeError`` line
    naming its log (a plain error: it pickles).

    The public entry to a subject's trials for other runners (the calibration flies
    candidate populations with it); :func:`simulate_study` saves what it yields.
    """
    pilot = _pilot(task)
    for spec in task.session:
        problem = None
        try:
            trial = _fly_one(spec, pilot, task.config, task.worlds[spec.world])
        except Exception as exc:  # one line naming the trial, whatever it was
            problem = f"{type(exc).__name__}: {exc}"
        if problem is not None:
            rel = log_name(spec.subject, spec.block, spec.trial, spec.method, spec.world)
            raise RuntimeError(f"{rel}: {problem}")
        yield spec, trial, trial_row(spec, trial)


def _pilot(task: SubjectTask):
    """The subject's pilot for its session: the 2D pilot, or the 3D one (mode-2 sticks)
    in a 3D study."""
    if any(w.is_3d for w in task.worlds.values()):
        from vsrc.pilots.synthetic3d import SyntheticPilot3D

        return SyntheticPilot3D(task.pilot)
    return SyntheticPilot(task.pilot)


def _session(task: SubjectTask):
    """:func:`fly_subject`, yielding ``(row, log bytes)`` for each trial in ``todo``. A
    resumed subject is flown again from its first trial (the session is deterministic),
    keeping only the trials not yet saved."""
    for spec, trial, row in fly_subject(task):
        if spec.key in task.todo:
            yield row, log_parquet_bytes(trial.columns)


def _fly_task(task: tuple) -> tuple[list[tuple[dict, bytes]], str]:
    """One subject's session, for any process or machine: the rows and logs (Parquet
    bytes) of its trials to fly, and this vsrc's version. Writes nothing."""
    return list(_session(task)), __version__


def _fly_and_save_task(study: Path, task: tuple) -> tuple[list[tuple[dict, None]], str]:
    """:func:`_fly_task`, saving each trial the moment it ends (this process and local
    workers share the study's filesystem: the parent is spared the logs' bytes, and a
    failure or a kill mid-session keeps the trials already flown)."""
    out = []
    for row, log in _session(task):
        _save(study, row, log)
        out.append((row, None))
    return out, __version__


def _save(study: Path, row: dict, log: bytes) -> None:
    """Write a finished trial: its log, then its row file (a row file means a complete
    trial). Not flushed to disk one by one (``durable=False``): resume reads every log
    back and redoes any that is not whole, so a power cut costs at most those trials."""
    write_atomic(study / row["log"], log, durable=False)
    write_json(study / _row_name(row["log"]), row, durable=False)


def _describe(study: Path, task: tuple) -> str:
    """One line naming a subject's task, for errors (module level: it is pickled)."""
    specs, todo = task[0], task[1]
    return f"{study}: subject {specs[0].subject} ({len(todo)} of {len(specs)} trials to fly)"


def _row_name(log: str) -> str:
    return str(Path(log).with_suffix(".json"))


# --- resume: the protocol, the rows, the logs -------------------------------------------------


def _adopt_protocol(study: Path, protocol: dict) -> None:
    """Write ``protocol`` into a new study, or check that it is the directory's study.

    Raises
    ------
    StudyDirError
        If the directory holds results but no protocol, a protocol that is not a
        simulated study's, another configuration, a changed world, or (written by a
        version that did not hash worlds) no world hashes beside results.
    """
    path = study / "protocol.json"
    existing = read_protocol(study)
    results = result_files(study)
    if existing is None:
        if results:
            raise StudyDirError(
                f"{path}: missing, but {results[0]} and {len(results) - 1} other result "
                "file(s) are here, of a design no longer known: restore protocol.json, or "
                "use a new directory"
            )
        write_protocol(study, protocol)
        return
    config = existing.get("config")
    if not isinstance(config, dict):
        raise StudyDirError(
            f"{path}: no 'config' object (got {config!r:.60}): not a simulated study's protocol"
        )
    if _upgraded(config) != protocol["config"]:
        raise StudyDirError(
            f"{path}: this directory holds a study with other settings "
            f"({config}); use a new directory or the same settings"
        )
    recorded = existing.get("pilots")
    if isinstance(recorded, dict) and results:
        defaults = asdict(PilotParams())
        upgraded = {k: {**defaults, **v} if isinstance(v, dict) else v for k, v in recorded.items()}
        if upgraded != protocol["pilots"]:
            raise StudyDirError(
                f"{path}: the subjects recorded here differ from the ones population "
                f"{config.get('population')!r} now gives (its file changed?): results would "
                "mix populations; use a new directory"
            )
    if "world_hashes" not in existing:
        if results:
            raise StudyDirError(
                f"{path}: records no world hashes (written by an older vsrc) and "
                f"{len(results)} result file(s) are here, so the worlds their trials flew "
                "cannot be checked: use a new directory, or delete this one to start afresh"
            )
        write_protocol(study, protocol)  # nothing flown yet: record the hashes now
        return
    _check_worlds(path, existing["world_hashes"], protocol["world_hashes"])


def _check_worlds(path: Path, recorded, current: dict[str, dict]) -> None:
    """``StudyDirError`` unless ``recorded`` (protocol.json's ``world_hashes``) has the
    current sha256 of every world."""
    if not isinstance(recorded, dict):
        raise StudyDirError(f"{path}: world_hashes: not an object: {recorded!r:.60}")
    for name, now in current.items():
        entry = recorded.get(name)
        old = entry.get("sha256") if isinstance(entry, dict) else None
        if not isinstance(old, str):
            raise StudyDirError(
                f"{path}: world_hashes[{name!r}].sha256: missing or not a string "
                f"(got {entry!r:.80})"
            )
        if old != now["sha256"]:
            raise StudyDirError(
                f"{now['source']}: world {name!r} has changed since the study in {path.parent} "
                f"began: sha256 {old} recorded, {now['sha256']} now; restore the world or "
                "use a new directory"
            )


_PLANNED = ("method", "world", "repetition", "label", "seed")
"""Row fields the plan fixes (besides subject, block, trial and the log's name)."""


def _plan_mismatch(row: dict, spec: TrialSpec) -> str | None:
    """What in a row disagrees with its planned trial, or None."""
    expected = {f: getattr(spec, f) for f in _PLANNED}
    expected["log"] = log_name(spec.subject, spec.block, spec.trial, spec.method, spec.world)
    for name, value in expected.items():
        if row.get(name) != value:
            return f"{name} {row.get(name)!r}, but the plan has {value!r}"
    return None


def _index_rows(study: Path, plan: dict[tuple, TrialSpec]) -> dict[tuple, dict]:
    """The rows of ``trials.csv``, each checked against the plan (none if it is absent).

    Raises
    ------
    StudyDirError
        Naming the file and row: unreadable, a trial outside the plan, a field the
        plan fixes that disagrees, or a trial listed twice.
    """
    path = study / "trials.csv"
    if not path.exists():
        return {}
    try:
        frame = read_trials(study)
    except StudyDirError:
        raise
    except Exception as exc:  # e.g. an empty file (pandas' EmptyDataError)
        raise StudyDirError(f"{path}: cannot be read: {type(exc).__name__}: {exc}") from None
    missing = [c for c in TRIAL_COLUMNS if c not in frame.columns]
    if missing:
        raise StudyDirError(f"{path}: missing column(s): {', '.join(missing)}")
    rows: dict[tuple, dict] = {}
    lines: dict[tuple, int] = {}
    for n, row in enumerate(frame.to_dict("records"), start=2):
        key = (row["subject"], row["block"], row["trial"])
        where = f"{path}: row {n}: subject {key[0]}, block {key[1]}, trial {key[2]}"
        if key not in plan:
            raise StudyDirError(f"{where}: not in this study's plan")
        if key in rows:
            raise StudyDirError(f"{where}: listed twice (also row {lines[key]})")
        mismatch = _plan_mismatch(row, plan[key])
        if mismatch:
            raise StudyDirError(f"{where}: {mismatch}")
        rows[key], lines[key] = row, n
    return rows


def _row_file(study: Path, spec: TrialSpec) -> dict | str | None:
    """A trial's own row file as a row, None if there is none, or why it is unusable."""
    path = study / _row_name(
        log_name(spec.subject, spec.block, spec.trial, spec.method, spec.world)
    )
    if not path.exists():
        return None
    try:
        row = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        return f"{path}: cannot be read as JSON ({type(exc).__name__})"
    if not isinstance(row, dict) or any(c not in row for c in TRIAL_COLUMNS):
        return f"{path}: not a trial's row"
    problem = _plan_mismatch(row, spec) or _value_problem(row)
    if problem:
        return f"{path}: {problem}"
    row.pop("duration", None)
    return {k: (math.nan if v is None else v) for k, v in row.items()}


_METRICS = ("t_trial", "d_total", "t_collision", "d_overshoot")


def _value_problem(row: dict) -> str | None:
    """What in a row file's outcome is not of its type (metrics a number or null)."""
    if not isinstance(row["completed"], bool):
        return f"completed {row['completed']!r} is not true/false"
    for name in _METRICS:
        v = row[name]
        if v is not None and (not isinstance(v, int | float) or isinstance(v, bool)):
            return f"{name} {v!r} is not a number"
    return None


def _log_problem(study: Path, row: dict) -> str | None:
    """Why a finished trial's log is not the one its row describes, or None."""
    path = study / row["log"]
    expected = expected_log_rows(row["t_trial"])
    found = log_rows(path)
    if found is None:
        return f"{path}: {'missing' if not path.exists() else 'not a readable parquet file'}"
    if found != expected:
        return f"{path}: {found} rows, but t_trial {row['t_trial']!r} s means {expected}"
    return None


def _redo(study: Path, spec: TrialSpec, why: str) -> None:
    """Delete a trial's log and row file so that it is flown again; warn on stderr."""
    rel = log_name(spec.subject, spec.block, spec.trial, spec.method, spec.world)
    for path in (study / rel, study / _row_name(rel)):
        path.unlink(missing_ok=True)
    print(f"warning: {why}; the trial is flown again", file=sys.stderr)


def _saved_rows(study: Path, specs: list[TrialSpec]) -> dict[tuple, dict]:
    """The finished trials on disk: rows in trials.csv, then row files it lacks; a row
    whose log does not read back complete is dropped (files deleted, a warning)."""
    plan = {spec.key: spec for spec in specs}
    rows = _index_rows(study, plan)
    listed = set(rows)
    for spec in specs:
        if spec.key not in rows:
            row = _row_file(study, spec)
            if isinstance(row, str):
                _redo(study, spec, row)
            elif row is not None:
                rows[spec.key] = row
    for key, row in list(rows.items()):
        why = _log_problem(study, row)
        if why:
            _redo(study, plan[key], why)
            del rows[key]
    if not listed <= set(rows):
        write_trials(study, list(rows.values()))  # the index never lists a deleted trial
    return rows


def _check_jobs(jobs) -> int:
    """``jobs``, or all cores (at most :data:`MAX_JOBS`) for None; ``ValueError`` if bad."""
    if jobs is None:
        return min(os.cpu_count() or 1, MAX_JOBS)
    _check_int("jobs", jobs, 1, MAX_JOBS)
    return jobs


def _open_study(study: Path) -> None:
    try:
        study.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StudyDirError(f"{study}: cannot create the study directory: {exc}") from None


def simulate_study(
    study_dir: str | os.PathLike,
    config: StudyConfig | None = None,
    *,
    jobs: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    worker_timeout: float = WORKER_TIMEOUT,
) -> StudySummary:
    """Run (or resume) a simulated study into ``study_dir``.

    Parameters
    ----------
    study_dir : path
        Created if missing. If it already holds a study, its ``protocol.json``
        must describe the same design and worlds, and the finished trials are kept.
    config : StudyConfig, optional
        The design; the paper's when omitted (15 subjects, 5 methods, 4 worlds × 2).
    jobs : int, optional
        Worker processes, 1 … :data:`MAX_JOBS` (default: all cores). Results do not
        depend on it.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``): the trials run
        on its workers instead of local processes (``jobs`` is then not used), which
        need vsrc (the same version) but no shared filesystem: each trial's row and
        log come back here and are written by this process. Results are
        byte-identical to ``jobs=1``.
    progress : bool
        Show a progress bar on stderr.
    worker_timeout : float
        With ``scheduler``: seconds the run waits while the scheduler has no worker
        (none came, or the last one died) or does not answer, before it stops with a
        :class:`StudyDirError` [s] (:data:`~vsrc.study.executors.WORKER_TIMEOUT`,
        60 s). The trials finished by then are saved: the same call resumes.

    Returns
    -------
    StudySummary

    Raises
    ------
    ValueError
        A bad ``config``, ``jobs`` or ``worker_timeout``, or a world that does not load
        (:class:`~vsrc.sim.world.WorldError`): before anything is written.
    StudyDirError
        The directory is locked by another run, holds another study or malformed
        files, a trial failed (one line naming it), or the Dask cluster is out of
        reach, lost, or without a worker for ``worker_timeout``.
    """
    config = StudyConfig() if config is None else config
    if not isinstance(config, StudyConfig):
        raise ValueError(f"config must be a StudyConfig, got {config!r:.60}")
    jobs = _check_jobs(jobs)
    worker_timeout = check_worker_timeout(worker_timeout)
    if scheduler is not None:
        try:
            check_scheduler(scheduler)  # a bad address is refused before anything is written
        except ExecutionError as exc:
            raise StudyDirError(str(exc)) from None  # (its cause is a plain connection error)
    loaded = {entry: StudyWorld.load(entry) for entry in config.worlds}
    check_study3d(config, loaded)
    for world in loaded.values():  # the robot flown (cached for the default radius)
        if world.is_3d:
            from vsrc.sim.world3d import check_world3d

            check_world3d(world.world, config.params.robot_radius)
        else:
            check_world(world.world, config.params.robot_radius)
    study = Path(study_dir)
    labels = _recorded_labels(study, loaded) or world_labels(
        {e: w.world for e, w in loaded.items()}
    )
    worlds = {labels[entry]: w for entry, w in loaded.items()}
    specs, pilots = plan_study(config, labels)
    protocol = _protocol(config, specs, pilots, worlds)
    _open_study(study)
    with study_lock(study):
        remove_stray_temporaries(study, recursive=False)
        if (study / "logs").is_dir():
            remove_stray_temporaries(study / "logs", recursive=False)
        _adopt_protocol(study, protocol)
        (study / "logs").mkdir(exist_ok=True)
        rows = _saved_rows(study, specs)
        summary = _run(study, config, specs, pilots, worlds, rows, jobs, scheduler, progress,
                       worker_timeout)  # fmt: skip
        if len(rows) == len(specs) and (
            summary.n_run
            or not (study / "tlx.csv").exists()
            or not (study / "rankings.csv").exists()
        ):
            _answer_questionnaires(study, config, rows, worlds)
        return summary


def _recorded_labels(study: Path, worlds: dict[str, StudyWorld]) -> dict[str, str] | None:
    """The labels an existing study's protocol gave its worlds, or None for a new study.

    A study begun before worlds went by their names planned them by their entries
    (``world_hashes`` without ``name``): it keeps them, so that it resumes with the
    rows it has. A protocol of another design is refused later (:func:`_adopt_protocol`).
    """
    existing = read_protocol(study) if (study / "protocol.json").is_file() else None
    recorded = (existing or {}).get("world_hashes")
    if not isinstance(recorded, dict) or not (existing or {}).get("trials"):
        return None
    labels = {}
    for entry in worlds:
        record = recorded.get(entry)
        name = record.get("name") if isinstance(record, dict) else None
        labels[entry] = name if isinstance(name, str) and name else entry
    return labels


def _answer_questionnaires(
    study: Path, config: StudyConfig, rows: dict[tuple, dict], worlds: dict[str, StudyWorld]
) -> None:
    """Every simulated subject's NASA-TLX and rankings, from what it experienced in its
    trials (docs/questionnaires.md), in the files a real session writes. Written once
    the whole design is flown (a subject answers after its last block, and the
    rankings compare every method). A trial's experience comes with its row (or, for
    a row read back from ``trials.csv``, from its row file or its log)."""
    from vsrc.engine.output import load_trial_log
    from vsrc.study.simquest import (
        EXPERIENCE_FEATURES,
        questionnaire_model,
        simulated_answers,
        write_questionnaires,
    )

    records = []
    for key in sorted(rows):
        row = rows[key]
        experience = row.get("experience")
        if not isinstance(experience, dict):
            saved = _row_file(study, _spec_of(row))
            experience = saved.get("experience") if isinstance(saved, dict) else None
        if not isinstance(experience, dict):
            frame = load_trial_log(study / row["log"])
            columns = {c: frame[c].to_numpy() for c in frame.columns if c != "status"}
            experience = trial_experience(columns, row, worlds[row["world"]].world)
        values = {f: (math.nan if experience.get(f) is None else experience[f])
                  for f in EXPERIENCE_FEATURES}  # fmt: skip
        records.append({"subject": row["subject"], "block": row["block"],
                        "method": row["method"], "world": row["world"], **values})  # fmt: skip
    model = questionnaire_model(resolve_population(config.population).questionnaire)
    tlx, rankings = simulated_answers(pd.DataFrame(records), config.seed, model)
    write_questionnaires(study, tlx.to_dict("records"), rankings.to_dict("records"))


def _spec_of(row: dict) -> TrialSpec:
    """The plan's entry a row stands for (enough of it to name its files)."""
    return TrialSpec(**{f.name: row[f.name] for f in fields(TrialSpec)})


def _run(
    study, config, specs, pilots, worlds, rows, jobs, scheduler, progress, worker_timeout
) -> StudySummary:
    """Fly the trials not in ``rows``, keeping ``trials.csv`` up to date."""
    todo = [s for s in specs if s.key not in rows]
    t0 = time.perf_counter()
    if todo and scheduler is None:
        _warm_up((todo[0], pilots[todo[0].subject], config, worlds[todo[0].world]), progress)
    simulated = 0.0
    bar = _progress(len(specs), len(specs) - len(todo), progress)
    last_index = time.perf_counter()
    try:
        for flown in _flown(todo, specs, pilots, config, study, worlds, jobs, scheduler,
                            worker_timeout):  # fmt: skip
            for row in flown:
                simulated += row.pop("duration")
                rows[(row["subject"], row["block"], row["trial"])] = row
            bar.update(len(flown))
            if time.perf_counter() - last_index > _INDEX_EVERY:
                write_trials(study, list(rows.values()))
                last_index = time.perf_counter()
    finally:
        bar.close()
        write_trials(study, list(rows.values()))  # the index, complete up to here
    wall = time.perf_counter() - t0
    return StudySummary(
        study_dir=study,
        n_trials=len(specs),
        n_run=len(todo),
        n_completed=sum(bool(r["completed"]) for r in rows.values()),
        simulated_time=simulated,
        wall_time=wall,
    )


def subject_tasks(specs, todo, pilots, config, worlds) -> list[SubjectTask]:
    """One :class:`SubjectTask` per subject with trials in ``todo`` to fly: all its
    trials in session order, its pilot (``pilots[subject]``) and the worlds it flies
    (``worlds``: name -> :class:`StudyWorld`)."""
    by_subject: dict[int, list[TrialSpec]] = {}
    for spec in specs:
        by_subject.setdefault(spec.subject, []).append(spec)
    keys = {spec.key for spec in todo}
    tasks = []
    for subject, session in by_subject.items():
        mine = frozenset(s.key for s in session if s.key in keys)
        if mine:
            session = sorted(session, key=lambda s: (s.block, s.trial))
            used = {s.world: worlds[s.world] for s in session}
            tasks.append(SubjectTask(tuple(session), mine, pilots[subject], config, used))
    return tasks


def _flown(todo, specs, pilots, config, study, worlds, jobs, scheduler, worker_timeout):
    """Yield the rows of ``todo`` as each subject's session ends, saved the moment it does.

    The subjects run in this process, in ``jobs`` local processes (which save their
    own trials) or on the Dask cluster at ``scheduler`` (:mod:`vsrc.study.executors`),
    whose workers need not see the study's filesystem: their rows and logs come back
    and are saved here. A task that fails raises one :class:`StudyDirError` line
    naming it.
    """
    tasks = subject_tasks(specs, todo, pilots, config, worlds)
    work = partial(_fly_and_save_task, study) if scheduler is None else _fly_task
    try:
        for _task, (out, version) in map_unordered(
            work,
            tasks,
            jobs=jobs,
            scheduler=scheduler,
            describe=partial(_describe, study),
            worker_timeout=worker_timeout,
        ):
            if version != __version__:
                raise StudyDirError(
                    f"a worker runs vsrc {version}, this process {__version__}: results "
                    "would mix versions; install the same vsrc on every worker"
                )
            rows = []
            for row, log in out:
                if log is not None:  # from this process or a cluster: saved here
                    _save(study, row, log)
                rows.append(row)
            yield rows
    except ExecutionError as exc:
        message = str(exc)
    else:
        return
    raise StudyDirError(message)  # outside the handler: no chained cause to pickle


def _warm_up(task: tuple, announce: bool) -> None:
    """Load (or, on a fresh machine, compile) the compiled trial loop in this process
    before any worker starts, so the workers inherit it and the progress bar's rate is
    the study's own from its first trial; say so when it must compile."""
    from vsrc.engine.loop import kernels_cached

    if announce and not kernels_cached():
        print(
            "compiling kernels, first run only (about a minute; cached for later runs)…",
            file=sys.stderr,
            flush=True,
        )
    spec, pilot, config, world = task
    if world.is_3d:
        return
    run_trial(
        world.world, spec.method, SyntheticPilot(pilot), params=config.params, seed=0,
        max_time=0.05, sensor=parse_sensor_spec(config.sensor),
        controller=_controller(world, spec.method, config.params, config.sensor, config.scale_rate,
                               config.shaper, config.region_speed),  # fmt: skip
        vehicle=config.vehicle,
    )  # fmt: skip


def _progress(total: int, initial: int, enabled: bool):
    from tqdm import tqdm

    # No monitor thread: a parent running a second thread must spawn its workers
    # rather than fork them (vsrc.study.executors), and spawned workers start slowly.
    tqdm.monitor_interval = 0

    return tqdm(
        total=total,
        initial=initial,
        disable=not enabled,
        unit="trial",
        desc="simulated study",
        file=sys.stderr,
        dynamic_ncols=True,
        smoothing=0.0,  # the mean rate over the run: the trials are alike, the ETA steady
    )
