"""Run the paper's within-subject study with synthetic pilots (SPEC §10).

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
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field, fields
from functools import lru_cache
from pathlib import Path

import numpy as np

from vsrc import __version__
from vsrc.core.controller import DEFAULT_SCALE_RATE, LIMITED_METHODS, RateController
from vsrc.core.law import METHODS
from vsrc.core.params import Params
from vsrc.files import write_atomic
from vsrc.pilots.population import draw_population, population_center
from vsrc.pilots.synthetic import PilotParams, SyntheticPilot
from vsrc.sim.lidar import parse_sensor_spec
from vsrc.sim.output import log_parquet_bytes
from vsrc.sim.sensors import sample_walls
from vsrc.sim.trial import run_trial
from vsrc.sim.world import load_world, world_names
from vsrc.study.protocol import TrialSpec, check_design, subject_plan
from vsrc.study.storage import (
    StudyDirError,
    log_name,
    read_protocol,
    read_trials,
    write_json,
    write_protocol,
    write_trials,
)

__all__ = ["StudyConfig", "StudySummary", "simulate_study"]

_NEWER_DEFAULTS = {"sensor": None, "population": None}
"""Config keys added after the first release, as a study that predates them has them."""
_OLD_SCALE_RATE = 1.0  # [1/s] the -RL methods' rate before scale_rate was recorded


def _upgraded(config: dict) -> dict:
    """A ``protocol.json`` config as this version would write it for the same study."""
    config = {**_NEWER_DEFAULTS, **config}
    if "scale_rate" not in config:
        limited = any(m in LIMITED_METHODS for m in config.get("methods", ()))
        config["scale_rate"] = _OLD_SCALE_RATE if limited else None
    return config


_INDEX_EVERY = 1.0  # [s] between rewrites of trials.csv (each trial's own files are immediate)


@dataclass(frozen=True)
class StudyConfig:
    """The design of a simulated study.

    Attributes
    ----------
    subjects : int
        Number of synthetic subjects (the paper: 15).
    seed : int
        Seeds the population, the world orders and every trial.
    methods : tuple of str
        Methods in the order the Williams design numbers them.
    worlds : tuple of str
        World names or TOML paths.
    repetitions : int
        Flights of each world per method block (the paper: 2).
    max_time : float
        Time limit of a trial [s].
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
    population : str, optional
        ``"field=value,..."``: move the centre of the synthetic population (the
        median subject, :func:`~vsrc.pilots.population.population_center`) for a
        sensitivity analysis of the operator model; None for the documented
        defaults (``docs/pilot.md``).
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
    population: str | None = None

    def __post_init__(self) -> None:
        if self.subjects < 1:
            raise ValueError(f"subjects must be >= 1, got {self.subjects}")
        check_design(self.methods, self.worlds, self.repetitions)
        parse_sensor_spec(self.sensor)  # raises on a bad spec
        population_center(self.population)  # raises on a bad spec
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
        if not self.worlds:
            raise ValueError("worlds must name at least one world")
        if self.repetitions < 1:
            raise ValueError(f"repetitions must be >= 1, got {self.repetitions}")
        if not self.max_time > 0:
            raise ValueError(f"max_time must be > 0 [s], got {self.max_time}")

    def as_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["methods"] = list(self.methods)
        d["worlds"] = list(self.worlds)
        d["params"] = asdict(self.params)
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


def plan_study(config: StudyConfig) -> tuple[list[TrialSpec], dict[int, PilotParams]]:
    """Every trial of the study, and each subject's pilot."""
    population = draw_population(
        config.subjects,
        np.random.default_rng([config.seed, 0x9E0]),
        population_center(config.population),
    )
    pilots = {s: population[s - 1] for s in range(1, config.subjects + 1)}
    specs = [
        spec
        for s in pilots
        for spec in subject_plan(
            s, config.methods, config.worlds, seed=config.seed, repetitions=config.repetitions
        )
    ]
    return specs, pilots


def _protocol(config: StudyConfig, specs: list[TrialSpec], pilots: dict) -> dict:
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
        "design": "Williams (two Latin squares for an odd number of methods)",
        "method_orders": orders,
        "trials": [spec.as_dict() for spec in specs],
        "pilots": {str(s): asdict(p) for s, p in pilots.items()},
    }


@lru_cache(maxsize=16)
def _world(name: str):
    return load_world(name)


@lru_cache(maxsize=64)
def _controller(
    world: str, method: str, params: Params, sensor: str | None, scale_rate: float | None
) -> RateController:
    """One controller per world, method and parameters in each worker process (building
    the 1 cm wall map costs milliseconds); :func:`run_trial` resets it before every trial."""
    rate = scale_rate if method in LIMITED_METHODS else None
    lidar = parse_sensor_spec(sensor)
    if lidar is not None:
        return RateController(method, params, max_data_age=3.0 / lidar.rate, scale_rate=rate)
    return RateController(method, params, sample_walls(_world(world)), scale_rate=rate)


@lru_cache(maxsize=64)
def _pilot(params: PilotParams) -> SyntheticPilot:
    """One pilot per subject in each worker, so its route geometry is built once per
    world; ``reset`` starts every trial afresh."""
    return SyntheticPilot(params)


def _run_one(spec: TrialSpec, pilot: PilotParams, config: StudyConfig, study_dir: str) -> dict:
    """Fly one planned trial, save its log and its row, return the row (runs in a worker).

    The log (``logs/NAME.parquet``) and then the row (``logs/NAME.json``) are each
    written atomically the moment the trial ends: a row file means a complete trial.
    """
    trial = run_trial(
        _world(spec.world),
        spec.method,
        _pilot(pilot),
        params=config.params,
        seed=spec.seed,
        max_time=config.max_time,
        sensor=parse_sensor_spec(config.sensor),
        controller=_controller(
            spec.world, spec.method, config.params, config.sensor, config.scale_rate
        ),
    )
    rel = log_name(spec.subject, spec.block, spec.trial, spec.method, spec.world)
    write_atomic(Path(study_dir) / rel, log_parquet_bytes(trial.log))
    row = {
        **spec.as_dict(),
        **trial.metrics.as_dict(),
        "completed": trial.completed,
        "log": rel,
        "duration": float(trial.log["t"].iloc[-1]) if len(trial.log) else 0.0,
    }
    write_json(Path(study_dir) / _row_name(rel), row)
    return row


def _row_name(log: str) -> str:
    return str(Path(log).with_suffix(".json"))


def _saved_rows(study: Path, specs: list[TrialSpec]) -> dict[tuple, dict]:
    """The finished trials on disk: rows in trials.csv, then row files it lacks."""
    rows: dict[tuple, dict] = {}
    if (study / "trials.csv").exists():
        for row in read_trials(study).to_dict("records"):
            rows[(row["subject"], row["block"], row["trial"])] = row
    for spec in specs:
        rel = log_name(spec.subject, spec.block, spec.trial, spec.method, spec.world)
        row_file = study / _row_name(rel)
        if spec.key not in rows and row_file.exists() and (study / rel).exists():
            row = json.loads(row_file.read_text())
            row.pop("duration", None)
            rows[spec.key] = {k: (math.nan if v is None else v) for k, v in row.items()}
    return {k: r for k, r in rows.items() if (study / r["log"]).exists()}


def simulate_study(
    study_dir: str | os.PathLike,
    config: StudyConfig | None = None,
    *,
    jobs: int | None = None,
    progress: bool = True,
) -> StudySummary:
    """Run (or resume) a simulated study into ``study_dir``.

    Parameters
    ----------
    study_dir : path
        Created if missing. If it already holds a study, its ``protocol.json``
        must describe the same design, and the finished trials are kept.
    config : StudyConfig, optional
        The design; the paper's when omitted (15 subjects, 5 methods, 4 worlds × 2).
    jobs : int, optional
        Worker processes (default: all cores). Results do not depend on it.
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    StudySummary
    """
    config = StudyConfig() if config is None else config
    if jobs is None:
        jobs = os.cpu_count() or 1
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    study = Path(study_dir)
    (study / "logs").mkdir(parents=True, exist_ok=True)
    specs, pilots = plan_study(config)
    protocol = _protocol(config, specs, pilots)
    existing = read_protocol(study)
    if existing is None:
        write_protocol(study, protocol)
    elif _upgraded(existing.get("config") or {}) != protocol["config"]:
        raise StudyDirError(
            f"{study / 'protocol.json'}: this directory holds a study with other settings "
            f"({existing.get('config')}); use a new directory or the same settings"
        )
    rows = _saved_rows(study, specs)
    todo = [s for s in specs if s.key not in rows]

    t0 = time.perf_counter()
    simulated = 0.0
    bar = _progress(len(specs), len(specs) - len(todo), progress)
    last_index = time.perf_counter()
    try:
        for spec, row in _flown(todo, pilots, config, study, jobs):
            simulated += row.pop("duration")
            rows[spec.key] = row
            bar.update(1)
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


def _flown(todo: list[TrialSpec], pilots: dict, config: StudyConfig, study: Path, jobs: int):
    """Yield ``(spec, row)`` as each trial of ``todo`` ends: in this process, or in
    ``jobs`` worker processes (in the order they finish)."""
    if jobs == 1 or len(todo) <= 1:
        for spec in todo:
            yield spec, _run_one(spec, pilots[spec.subject], config, str(study))
        return
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        pending = {pool.submit(_run_one, s, pilots[s.subject], config, str(study)): s for s in todo}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                yield pending.pop(fut), fut.result()


def _progress(total: int, initial: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        disable=not enabled,
        unit="trial",
        desc="simulated study",
        file=sys.stderr,
        dynamic_ncols=True,
    )
