"""Calibration of the synthetic population to the paper's results (``vsrc study calibrate``).

The paper reports, for 15 subjects flying the five methods in the four hallways, an
rANOVA per metric, Tukey's pairwise pattern, the collision and overshoot counts,
the NASA-TLX and three rankings (docs/method.md §11). :func:`calibrate` searches the
population's median subject and spreads (:data:`SPACE`) for the one whose simulated
studies reproduce those results best, by a maintained black-box optimiser, Optuna's
multivariate TPE sampler:

* each candidate is a whole simulated study (the paper's design, ``StudyConfig()``)
  at each of ``seeds`` calibration seeds (:data:`CALIBRATION_SEED0` + i), its
  findings (:func:`findings`) scored by :func:`loss_terms` and averaged over seeds;
* Optuna was chosen over CMA-ES (``cma``) and ABC (``pyabc``): the loss is noisy
  and partly flat (counts, significance), which TPE tolerates without a step size;
  it mixes bounded linear and log-scaled parameters natively; its journal file
  storage makes a run resumable by simply running the command again (every finished
  trial is kept, an interrupted one is re-asked); and its ask/tell interface lets
  one candidate's subjects fan out over local processes or a Dask cluster
  (``--scheduler``) through the study's own executor. pyabc would need a distance
  per summary statistic and many more simulations per accepted sample than the
  budget allows; CMA-ES needs a restart strategy for a noisy objective;
* the result is ``calibration.json`` (the fitted population, the loss per target,
  the seeds, budget, vsrc version), ``calibration.png`` (targets against achieved
  values) and, from stage 2 (:func:`fit_questionnaires`, the questionnaire model),
  ``population.json`` (the population file, loadable by ``--population
  DIR/population.json``, the one shipped as ``paper``). One run at a time holds the
  directory, and its journal is checked before it is replayed
  (:mod:`vsrc.population.directory`).

Held-out validation (:func:`validate`) flies the fitted population on seeds never
used by the calibration (:data:`VALIDATION_SEED0` + i) and reports, per finding of
:data:`vsrc.analysis.paper.PAPER_FINDINGS`, the share of seeds at which it holds.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.special import ndtri

from vsrc import __version__
from vsrc.files import write_atomic
from vsrc.pilots.population import CALIBRATED, Population, Spread, load_population
from vsrc.population.directory import (
    CalibrationLockError,
    calibration_lock,
    open_journal,
    replayed,
)
from vsrc.study.executors import (
    WORKER_TIMEOUT,
    ExecutionError,
    check_scheduler,
    map_unordered,
)

__all__ = [
    "CALIBRATION_SEED0",
    "POPULATION_DESCRIPTION",
    "CalibrationLockError",
    "SPACE",
    "TARGETS",
    "VALIDATION_SEED0",
    "Target",
    "calibrate",
    "candidate_population",
    "findings",
    "fit_questionnaires",
    "calibrate_questionnaires",
    "loss_terms",
    "plot_calibration",
    "population_values",
    "simulate_findings",
    "simulate_trials",
    "validate",
    "validation_markdown",
    "validation_shares",
]

CALIBRATION_SEED0 = 1000
"""Study seeds of the calibration: ``1000, 1001, …`` (one study per seed)."""
VALIDATION_SEED0 = 5000
"""Study seeds of the held-out validation: ``5000, …, 5019``; never used to fit."""


@dataclass(frozen=True)
class Parameter:
    """One dimension of the search: where it acts and its bounds.

    ``kind`` is ``center`` (the median subject's field), ``sd`` (the spread of a
    field: sd of its log, or of its value when ``linear``), ``boldness`` (a factor on
    the sd of every style field, which share the boldness factor) or ``tail`` (the
    degrees of freedom of the factors' Student-t).
    """

    name: str
    kind: str
    field: str
    low: float
    high: float
    log: bool = False


SPACE: tuple[Parameter, ...] = (
    Parameter("risk_acceptance", "center", "risk_acceptance", 0.0, 0.3),
    Parameter("risk_acceptance_sd", "sd", "risk_acceptance", 0.0, 0.15),
    Parameter("windup", "center", "windup", 0.0, 1.0),
    Parameter("windup_sd", "sd", "windup", 0.0, 0.4),
    Parameter("correction_gain", "center", "correction_gain", 0.5, 6.0, log=True),
    Parameter("correction_gain_sd", "sd", "correction_gain", 0.1, 0.8),
    Parameter("slow_gain", "center", "slow_gain", 0.0, 3.0),
    Parameter("slow_gain_sd", "sd", "slow_gain", 0.05, 0.8),
    Parameter("slow_locality", "center", "slow_locality", 0.0, 30.0),
    Parameter("slow_locality_sd", "sd", "slow_locality", 0.05, 0.8),
    Parameter("judge_accel", "center", "judge_accel", 0.0, 20.0),
    Parameter("judge_accel_sd", "sd", "judge_accel", 0.05, 0.8),
    Parameter("practice", "center", "practice", 0.0, 0.4),
    Parameter("practice_sd", "sd", "practice", 0.05, 0.8),
    Parameter("lapse_rate", "center", "lapse_rate", 0.0, 0.3),
    Parameter("lapse_rate_sd", "sd", "lapse_rate", 0.0, 1.0),
    Parameter("lapse_guard", "center", "lapse_guard", 0.0, 3.0),
    Parameter("lapse_guard_sd", "sd", "lapse_guard", 0.05, 1.0),
    Parameter("trial_jitter", "center", "trial_jitter", 0.0, 0.15),
    Parameter("trial_jitter_sd", "sd", "trial_jitter", 0.05, 0.8),
    Parameter("surprise_gain", "center", "surprise_gain", 0.0, 10.0),
    Parameter("surprise_gain_sd", "sd", "surprise_gain", 0.0, 0.8),
    Parameter("surprise_memory", "center", "surprise_memory", 0.3, 5.0, log=True),
    Parameter("surprise_threshold", "center", "surprise_threshold", 2.0, 8.0),
    Parameter("motor_noise", "center", "motor_noise", 0.03, 0.15, log=True),
    Parameter("delay", "center", "delay", 0.2, 0.45),
    Parameter("delay_sd", "sd", "delay", 0.05, 0.3),
    Parameter("homing_time", "center", "homing_time", 0.2, 0.5),
    Parameter("brake_decel", "center", "brake_decel", 2.0, 8.0, log=True),
    Parameter("steer_time", "center", "steer_time", 0.05, 0.15),
    Parameter("boldness_sd", "boldness", "", 0.5, 3.0),
    Parameter("tail", "tail", "", 3.0, 30.0, log=True),
)
"""What the calibration may move, with its bounds (every other field stays at the
``careful`` population's value)."""

# fields whose spread is on the linear scale
_LINEAR_SPREADS = {"risk_acceptance", "windup", "lapse_guard"}
_STYLE = ("cruise_speed", "steer_time", "brake_decel", "homing_time")


def candidate_population(values: Mapping[str, float], base: Population | None = None) -> Population:
    """The population a point of :data:`SPACE` describes, built on ``base``
    (default: the ``careful`` population).

    Examples
    --------
    >>> p = candidate_population({"risk_acceptance": 0.1, "boldness_sd": 2.0})
    >>> p.center.risk_acceptance, round(p.spreads["cruise_speed"].sd, 3)
    (0.1, 0.24)
    """
    base = load_population("careful") if base is None else base
    center = base.center
    spreads = dict(base.spreads)
    tail = base.tail
    known = {p.name: p for p in SPACE}
    moves = {}
    for name, value in values.items():
        if name not in known:
            raise ValueError(f"calibration: unknown parameter {name!r}")
        p = known[name]
        if p.kind == "center":
            moves[p.field] = float(value)
        elif p.kind == "sd":
            old = spreads.get(p.field, Spread(0.0, log=p.field not in _LINEAR_SPREADS))
            spreads[p.field] = replace(old, sd=float(value))
        elif p.kind == "boldness":
            for f in _STYLE:
                spreads[f] = replace(base.spreads[f], sd=base.spreads[f].sd * float(value))
        elif p.kind == "tail":
            tail = float(value)
    spreads = {k: v for k, v in spreads.items() if v.sd > 0.0}
    return replace(base, name="calibrated", center=replace(center, **moves), spreads=spreads,
                   tail=tail, provenance={})  # fmt: skip


def population_values(population: Population, base: Population | None = None) -> dict[str, float]:
    """The point of :data:`SPACE` nearest to ``population`` (each value clipped to its
    bounds): the inverse of :func:`candidate_population` for populations it made."""
    base = load_population("careful") if base is None else base
    out = {}
    for p in SPACE:
        if p.kind == "center":
            value = getattr(population.center, p.field)
        elif p.kind == "sd":
            spread = population.spreads.get(p.field)
            value = 0.0 if spread is None else spread.sd
        elif p.kind == "boldness":
            value = population.spreads["cruise_speed"].sd / base.spreads["cruise_speed"].sd
        else:
            value = population.tail if population.tail is not None else p.high
        out[p.name] = float(min(max(value, p.low), p.high))
    return out


# --- findings and the loss ----------------------------------------------------------------


@dataclass(frozen=True)
class Target:
    """One result of the paper the loss aims at.

    Attributes
    ----------
    key : str
        The achieved value's key in :func:`findings`.
    paper : float
        The paper's value.
    kind : str
        How it enters the loss (:func:`loss_terms`): ``logratio`` (``(ln(x/paper))²``,
        an F value), ``count`` (``((x − paper)/scale)²``), ``at_least`` / ``at_most``
        (a one-sided ``count``), ``significant`` (a signed z-score of a Tukey pair
        ``z`` must reach 2.5: ``(max(0, 2.5 − z)/2)²``), ``similar`` (``(max(0, |z| −
        1.5)/2)²``), ``not_significant_p`` (``(log10(0.05/p))²`` when ``p < 0.05``),
        ``zero`` (``10`` per subject above zero).
    scale : float
        The count's tolerance (``count``, ``at_least``, ``at_most``).
    text : str
        The finding in words.
    weight : float
        Its factor in the loss (0: reported and validated, not fitted).
    """

    key: str
    paper: float
    kind: str
    scale: float = 1.0
    text: str = ""
    weight: float = 1.0


TARGETS: tuple[Target, ...] = (
    Target("F_t_trial", 99.82, "logratio", text="t_trial rANOVA F(4,56) = 99.82"),
    Target("F_d_total", 8.52, "logratio", text="d_total rANOVA F(4,56) = 8.52"),
    Target("F_d_overshoot", 26.183, "logratio", text="d_overshoot rANOVA (R1-R3) F(2,28) = 26.18"),
    *(Target(f"z_t_trial_R1_{m}", 0, "significant", text=f"t_trial R1 > {m} (Tukey)")
      for m in ("C", "H", "R2", "R3")),
    Target("z_t_trial_R2_R3", 0, "significant", text="t_trial R2 > R3 (Tukey)"),
    *(Target(f"z_t_trial_{a}_{b}", 0, "similar", text=f"t_trial {a} ≈ {b}")
      for a, b in (("C", "H"), ("C", "R3"), ("H", "R3"))),
    *(Target(f"z_d_total_R2_{m}", 0, "significant", text=f"d_total R2 > {m} (Tukey)",
             weight=0.0) for m in ("H", "R1", "R3")),
    *(Target(f"z_d_total_{a}_{b}", 0, "similar", text=f"d_total {a} ≈ {b}")
      for a, b in (("C", "H"), ("C", "R1"), ("C", "R3"), ("H", "R1"), ("H", "R3"),
                   ("R1", "R3"))),
    Target("z_d_overshoot_R1_R3", 0, "significant", text="d_overshoot R1 > R3 (Tukey)"),
    Target("n_contact_C", 5, "at_least", 3, "subjects touching a wall under C ≥ 5 of 15"),
    Target("n_contact_H", 5, "at_least", 3, "subjects touching a wall under H ≥ 5 of 15"),
    Target("p_contact_C_H", 0.05, "not_significant_p", text="t_collision C vs H: t-test n.s."),
    Target("n_contact_R", 0, "zero", text="no contact under R1, R2, R3"),
    Target("n_overshoot_C_H", 3, "count", 2, "3 of 15 overshoot under C or H"),
    Target("n_overshoot_R1", 13, "at_least", 2, "nearly all overshoot under R1 (≥ 13)"),
    Target("n_overshoot_R2", 13, "at_least", 2, "nearly all overshoot under R2 (≥ 13)",
           weight=0.0),
    Target("n_overshoot_R3", 7.5, "count", 3, "about half overshoot under R3"),
)  # fmt: skip
"""The paper's results as the loss sees them (docs/calibration.md lists them with
their sources). A study where a value cannot be computed (an F of all-zero data)
scores the target's worst value, 4. Weight 0: reported and validated, not fitted —
R2's longest path and its "nearly all" overshoot would need R2 to slow a robot along a
hallway and jump at the exit; SPEC's R2 hardly slows it there and drops at the exit
(docs/method.md §5.6), so the pilots could reach them only by erring under every
method, which would cost the C and H findings."""


def _z(pair) -> float:
    """A Tukey pair's signed z-score: ``sign(diff) · Φ⁻¹(1 − p/2)``."""
    if pair is None or not math.isfinite(pair.p) or not math.isfinite(pair.diff):
        return math.nan
    p = min(max(pair.p, 1e-12), 1.0)
    return math.copysign(float(ndtri(1.0 - p / 2.0)), pair.diff)


def findings(trials: pd.DataFrame) -> dict[str, float]:
    """The values :data:`TARGETS` compare, from one study's trials (``trials.csv``).

    F values are the rANOVA's ``F``; ``z_M_A_B`` the signed z-score of Tukey's pair
    ``A − B`` of metric ``M`` (positive: A larger); ``n_*`` counts of subjects whose
    mean for the method is above zero (``n_overshoot_C_H``: under C or H;
    ``n_contact_R``: summed over R1, R2, R3); ``p_contact_C_H`` the paired t-test's
    p. NaN where the statistic cannot be computed.
    """
    from vsrc.analysis.stats import study_stats

    stats = study_stats(trials)
    out: dict[str, float] = {}
    means = stats.subject_means
    for metric in ("t_trial", "d_total", "d_overshoot"):
        m = stats.metrics[metric]
        out[f"F_{metric}"] = float(m.anova.F) if m.anova is not None else math.nan
        pairs = {(p.a, p.b): p for p in m.tukey}
        for (a, b), pair in list(pairs.items()):
            out[f"z_{metric}_{a}_{b}"] = _z(pair)
            out[f"z_{metric}_{b}_{a}"] = -_z(pair)
    tc = stats.metrics["t_collision"]
    for method in ("C", "H"):
        out[f"n_contact_{method}"] = float(tc.n_positive.get(method, 0))
    out["n_contact_R"] = float(sum(tc.n_positive.get(m, 0) for m in ("R1", "R2", "R3")))
    out["p_contact_C_H"] = float(tc.ttest.p) if tc.ttest is not None else math.nan
    ov = stats.metrics["d_overshoot"]
    for method in ("R1", "R2", "R3"):
        out[f"n_overshoot_{method}"] = float(ov.n_positive.get(method, 0))
    wide = means.pivot(index="subject", columns="method", values="d_overshoot")
    ch = [m for m in ("C", "H") if m in wide.columns]
    out["n_overshoot_C_H"] = float((wide[ch].fillna(0.0) > 0).any(axis=1).sum()) if ch else 0.0
    return out


def loss_terms(achieved: Mapping[str, float]) -> dict[str, float]:
    """One term ≥ 0 per target of :data:`TARGETS` (see :class:`Target` for the rules)."""
    terms = {}
    for t in TARGETS:
        x = achieved.get(t.key, math.nan)
        if t.kind == "zero":
            term = 10.0 * x if math.isfinite(x) else 0.0
        elif t.kind == "not_significant_p":
            # a t-test of all-zero data is undefined: C and H never touched, so the
            # paper's test is untestable; the contact counts carry that penalty.
            term = 0.0 if not math.isfinite(x) or x >= t.paper else math.log10(t.paper / x) ** 2
        elif not math.isfinite(x):
            term = 4.0
        elif t.kind == "logratio":
            term = math.log(max(x, 1e-6) / t.paper) ** 2
        elif t.kind == "count":
            term = ((x - t.paper) / t.scale) ** 2
        elif t.kind == "at_least":
            term = (max(0.0, t.paper - x) / t.scale) ** 2
        elif t.kind == "at_most":
            term = (max(0.0, x - t.paper) / t.scale) ** 2
        elif t.kind == "significant":
            term = (max(0.0, 2.5 - x) / 2.0) ** 2
        elif t.kind == "similar":
            term = (max(0.0, abs(x) - 1.5) / 2.0) ** 2
        else:  # pragma: no cover - TARGETS is fixed
            raise ValueError(f"unknown target kind {t.kind!r}")
        terms[t.key] = t.weight * min(term, 16.0)
    return terms


# --- simulating a candidate ----------------------------------------------------------------


def _rows_task(task) -> tuple[list[dict], str]:
    """Fly one subject's session (a :class:`~vsrc.study.simulate.SubjectTask`) and return
    its trial rows (no logs), each with what the subject experienced
    (``row["experience"]``, for the questionnaires)."""
    from vsrc.study.simulate import fly_subject

    rows = []
    for _spec, _trial, row in fly_subject(task):
        row.pop("duration")
        rows.append(row)
    return rows, __version__


def _describe(task: tuple) -> str:
    specs = task[0]
    return f"calibration study seed {task[3].seed}: subject {specs[0].subject}"


def simulate_trials(
    population: Population,
    seeds: Sequence[int],
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    config: Any = None,
    with_experiences: bool = False,
    worker_timeout: float = WORKER_TIMEOUT,
) -> list:
    """Simulate the paper's design with ``population`` at each seed: its trial rows
    (one DataFrame per seed; with ``with_experiences``, a pair: the rows and what each
    trial's subject experienced, :func:`~vsrc.study.simquest.trial_experience`).

    The subjects of every seed run as separate tasks on ``jobs`` local processes or
    the Dask cluster at ``scheduler`` (as :func:`~vsrc.study.simulate.simulate_study`
    does, and with the same trials; ``worker_timeout`` [s] as there). Nothing is
    written.
    """
    from vsrc.study.simulate import StudyConfig, StudyWorld, plan_study, subject_tasks

    base = StudyConfig() if config is None else config
    spec_file = _population_file(population)
    tasks = []
    worlds = {name: StudyWorld.load(name) for name in base.worlds}
    for seed in seeds:
        cfg = replace(base, seed=int(seed), population=str(spec_file))
        specs, pilots = plan_study(cfg)
        tasks += subject_tasks(specs, specs, pilots, cfg, worlds)
    by_seed: dict[int, list[dict]] = {int(s): [] for s in seeds}
    try:
        for task, (rows, _version) in map_unordered(
            _rows_task,
            tasks,
            jobs=jobs,
            scheduler=scheduler,
            describe=_describe,
            worker_timeout=worker_timeout,
        ):
            by_seed[task[3].seed] += rows
    except ExecutionError as exc:
        message = str(exc)
    else:
        frames = []
        for s in seeds:
            rows = sorted(by_seed[int(s)], key=lambda r: (r["subject"], r["block"], r["trial"]))
            experiences = [r.pop("experience") for r in rows]
            trials = pd.DataFrame(rows)
            if with_experiences:
                keys = trials[["subject", "block", "method", "world"]]
                frames.append((trials, pd.concat([keys, pd.DataFrame(experiences)], axis=1)))
            else:
                frames.append(trials)
        return frames
    raise RuntimeError(message)


def simulate_findings(
    population: Population, seeds: Sequence[int], **kwargs: Any
) -> list[dict[str, float]]:
    """:func:`findings` of :func:`simulate_trials` at each seed."""
    return [findings(t) for t in simulate_trials(population, seeds, **kwargs)]


_POP_DIR: list[Path] = []


def _population_file(population: Population) -> Path:
    """``population`` as a JSON file the study can name (kept for this process)."""
    import tempfile

    if not _POP_DIR:
        _POP_DIR.append(Path(tempfile.mkdtemp(prefix="vsrc-calibration-")))
    doc = population.as_dict()
    text = json.dumps(doc)
    import hashlib

    path = _POP_DIR[0] / f"{hashlib.sha256(text.encode()).hexdigest()[:16]}.json"
    if not path.exists():
        write_atomic(path, text.encode(), durable=False)
    return path


# --- the search ---------------------------------------------------------------------------


def _suggest(trial) -> dict[str, float]:
    return {p.name: trial.suggest_float(p.name, p.low, p.high, log=p.log) for p in SPACE}


def _mean_terms(per_seed: list[dict[str, float]]) -> dict[str, float]:
    terms = [loss_terms(a) for a in per_seed]
    return {k: float(np.mean([t[k] for t in terms])) for k in terms[0]}


def calibrate(
    out: str | os.PathLike,
    *,
    budget: int = 60,
    seeds: int = 2,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    sampler_seed: int = 0,
    start: Mapping[str, float] | None = None,
    config: Any = None,
    worker_timeout: float = WORKER_TIMEOUT,
) -> dict:
    """Fit the population to :data:`TARGETS`; resumable (run it again to go on).

    Parameters
    ----------
    out : path
        Directory for ``journal.log`` (Optuna's storage), ``calibration.json`` and
        ``calibration.png`` (``population.json`` is stage 2's).
    budget : int
        Candidates to evaluate in all (a resumed run evaluates only the rest).
    seeds : int
        Calibration seeds per candidate (studies of 15 subjects each).
    jobs, scheduler, worker_timeout
        Where the subjects run (see :func:`simulate_trials`).
    sampler_seed : int
        Seeds the TPE sampler.
    start : mapping, optional
        A first candidate to evaluate (e.g. the shipped population's values).
    config : StudyConfig, optional
        The design each candidate flies (default: the paper's, ``StudyConfig()``;
        tests use a small one). Recorded with the settings.

    Returns
    -------
    dict
        The ``calibration.json`` document (stage 1's: ``population.json`` is written
        by stage 2, :func:`fit_questionnaires`, with its questionnaire).

    Raises
    ------
    CalibrationLockError
        Another process is calibrating into ``out``
        (:func:`~vsrc.population.directory.calibration_lock`).
    ValueError
        A bad budget or seeds, other settings than the directory's, or a damaged or
        lost journal, naming the file and the line
        (:func:`~vsrc.population.directory.open_journal`).
    RuntimeError
        The Dask scheduler is out of reach, or a candidate's subjects failed.
    """
    import optuna

    if not isinstance(budget, int) or isinstance(budget, bool) or not 1 <= budget <= 100_000:
        raise ValueError(f"budget must be an integer from 1 to 100000, got {budget!r}")
    if not isinstance(seeds, int) or isinstance(seeds, bool) or not 1 <= seeds <= 100:
        raise ValueError(f"seeds must be an integer from 1 to 100, got {seeds!r}")
    if scheduler is not None:
        check_scheduler(scheduler)  # a bad address is refused before anything is written
    out = Path(out)
    settings = {"seeds": seeds, "space": [p.name for p in SPACE], "version": __version__}
    if config is not None:
        settings["config"] = json.loads(json.dumps(config.as_dict()))
    with calibration_lock(out):
        study = _open_study(out, settings, budget, sampler_seed)
        seed_list = [CALIBRATION_SEED0 + i for i in range(seeds)]
        done = sum(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)
        if start is not None and done == 0:
            study.enqueue_trial(dict(start))
        t0 = time.perf_counter()
        for n in range(done, budget):
            trial = study.ask()
            values = _suggest(trial)
            per_seed = simulate_findings(candidate_population(values), seed_list, jobs=jobs,
                                         scheduler=scheduler, config=config,
                                         worker_timeout=worker_timeout)  # fmt: skip
            terms = _mean_terms(per_seed)
            loss = float(sum(terms.values()))
            trial.set_user_attr("terms", terms)
            trial.set_user_attr("achieved", [{k: _json_float(v) for k, v in a.items()}
                                             for a in per_seed])  # fmt: skip
            study.tell(trial, loss)
            if progress:
                best = study.best_value
                rate = (time.perf_counter() - t0) / (n - done + 1)
                print(f"candidate {n + 1}/{budget}: loss {loss:.2f} (best {best:.2f}); "
                      f"{rate:.0f} s per candidate", file=sys.stderr, flush=True)  # fmt: skip
        return _write_result(out, study, budget, seed_list)


def _open_study(out: Path, settings: dict, budget: int, sampler_seed: int):
    """The Optuna study of ``out``'s journal (new, or resumed when its settings are
    ``settings``), its interrupted candidate marked failed so that it is asked again.
    ``ValueError`` naming the file and the line for a damaged journal
    (:mod:`vsrc.population.directory`)."""
    import optuna
    from optuna.storages import JournalStorage

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    backend = open_journal(out)
    storage = replayed(backend, JournalStorage, backend)
    study = replayed(
        backend,
        optuna.create_study,
        study_name="vsrc-population",
        storage=storage,
        direction="minimize",
        sampler=optuna.samplers.TPESampler(seed=sampler_seed, multivariate=True,
                                           n_startup_trials=min(12, budget)),
        load_if_exists=True,
    )  # fmt: skip
    recorded = replayed(backend, lambda: study.user_attrs.get("settings"))
    if recorded is None:
        study.set_user_attr("settings", settings)
    elif recorded != settings:
        raise ValueError(
            f"{out}: holds a calibration with other settings ({recorded}); use a new --out"
        )
    for t in study.trials:  # an interrupted candidate is asked again
        if t.state == optuna.trial.TrialState.RUNNING:
            study.tell(t.number, state=optuna.trial.TrialState.FAIL)
    return study


def fit_questionnaires(
    out: str | os.PathLike,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    budget: int = 300,
    seeds: int = 12,
    config: Any = None,
    worker_timeout: float = WORKER_TIMEOUT,
) -> dict:
    """Stage 2: fit the questionnaire model to the fitted population's experiences at
    ``seeds`` calibration seeds (1000, 1001, …; at least stage 1's), and write it into
    ``calibration.json`` and ``population.json`` (``questionnaire``). Returns the
    updated calibration document.

    More seeds than stage 1's: the ranking model is cheap to evaluate once the
    experiences are flown, and its counts (9 of 15 …) over two studies of 15 subjects
    fit their noise. On 2026-12-20 the favourite-R3 finding held at 60 % of 20 unseen
    seeds when fitted on 2 seeds, 75 % on 6 and 90 % on 12 (docs/calibration.md).

    ``population.json`` is written here only, whole, from ``calibration.json``'s
    population and its questionnaire: each file is written atomically
    (:func:`~vsrc.files.write_atomic`), so a run killed in this stage leaves stage 1's
    result and no ``population.json`` (or the one of an earlier run, for the same
    candidate), never a population without its questionnaire, which
    :func:`~vsrc.pilots.population.load_population` would refuse."""
    out = Path(out)
    with calibration_lock(out):
        doc = json.loads((out / "calibration.json").read_text())
        population = candidate_population(doc["parameters"])
        seed_list = [CALIBRATION_SEED0 + i for i in range(max(seeds, len(doc["seeds"])))]
        frames = simulate_trials(population, seed_list, jobs=jobs, scheduler=scheduler,
                                 config=config, with_experiences=True,
                                 worker_timeout=worker_timeout)  # fmt: skip
        experiences = {seed: e for seed, (_t, e) in zip(seed_list, frames, strict=True)}
        params, loss = calibrate_questionnaires(experiences, budget=budget)
        doc["questionnaire"] = {"parameters": params, "loss": loss, "budget": budget,
                                "seeds": seed_list}  # fmt: skip
        doc["population"]["questionnaire"] = params
        doc["population"]["provenance"]["questionnaire_loss"] = loss
        write_atomic(out / "calibration.json", (json.dumps(doc, indent=1) + "\n").encode())
        pop_doc = {**doc["population"], "description": POPULATION_DESCRIPTION}
        write_atomic(out / "population.json", (json.dumps(pop_doc, indent=1) + "\n").encode())
        return doc


def _json_float(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _write_result(out: Path, study, budget: int, seed_list: list[int]) -> dict:
    best = study.best_trial
    population = candidate_population(best.params)
    terms = best.user_attrs["terms"]
    n_done = sum(t.value is not None for t in study.trials)
    provenance = {
        "source": CALIBRATED,
        "vsrc_version": __version__,
        "optimiser": "optuna TPE (multivariate)",
        "budget": budget,
        "candidates_evaluated": n_done,
        "calibration_seeds": seed_list,
        "loss": float(best.value),
        "parameters": dict(best.params),
    }
    population = replace(population, name="paper", provenance=provenance)
    doc = {
        "vsrc_version": __version__,
        "budget": budget,
        "candidates_evaluated": n_done,
        "seeds": seed_list,
        "best_candidate": best.number,
        "loss": float(best.value),
        "loss_per_target": terms,
        "targets": [
            {"key": t.key, "text": t.text, "paper": t.paper, "kind": t.kind} for t in TARGETS
        ],
        "achieved": best.user_attrs["achieved"],
        "parameters": dict(best.params),
        "population": population.as_dict(),
    }
    write_atomic(out / "calibration.json", (json.dumps(doc, indent=1) + "\n").encode())
    _drop_stale_population(out, dict(best.params))
    plot_calibration(doc, out / "calibration.png")
    return doc


POPULATION_DESCRIPTION = (
    "Fitted by vsrc study calibrate to the paper's results (docs/calibration.md)."
)
"""The ``description`` of the ``population.json`` a calibration writes."""


def _drop_stale_population(out: Path, parameters: dict) -> None:
    """Remove ``out/population.json`` when it is not the population of ``parameters``
    (an earlier run's, whose best candidate this run has replaced), saying so: stage 2
    writes the new one, and until then the directory holds none rather than one that
    disagrees with ``calibration.json``."""
    path = out / "population.json"
    try:
        found = json.loads(path.read_text()).get("provenance", {}).get("parameters")
    except FileNotFoundError:
        return
    except (OSError, ValueError, AttributeError):
        found = None
    if found != parameters:
        path.unlink()
        print(f"note: removed {path}, an earlier best candidate's; stage 2 writes the new "
              "one", file=sys.stderr, flush=True)  # fmt: skip


def plot_calibration(doc: Mapping[str, Any], path: str | os.PathLike) -> None:
    """Targets against achieved values (each calibration seed a dot), one row each.

    Every row has its own scale, named in the axis label: F values as
    ``log10(F / F_paper)`` (band: within 3×), Tukey pairs as the signed z (band:
    significant, or not), counts as ``(n − n_paper) / 3`` (band: the target's
    tolerance), the t-test as ``log10(p / 0.05)`` (band: not significant).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    targets = doc["targets"]
    achieved = doc["achieved"]
    scale = {t.key: t.scale for t in TARGETS}
    weight = {t.key: t.weight for t in TARGETS}
    lo_x, hi_x = -4.0, 8.0
    fig, ax = plt.subplots(figsize=(8.5, 0.28 * len(targets) + 1.5))
    for i, t in enumerate(targets):
        xs = [a.get(t["key"]) for a in achieved]
        xs = [x for x in xs if x is not None]
        y = len(targets) - i
        kind, paper = t["kind"], t["paper"]
        tol = scale.get(t["key"], 1.0) / 3.0
        if kind == "logratio":
            shown = [math.log10(max(x, 1e-3) / paper) for x in xs]
            goal = (-math.log10(3.0), math.log10(3.0))
        elif kind in ("significant", "similar"):
            shown = xs
            goal = (2.5, hi_x) if kind == "significant" else (-1.5, 1.5)
        elif kind == "not_significant_p":
            shown = [math.log10(max(x, 1e-12) / 0.05) for x in xs]
            goal = (0.0, hi_x)
        else:
            shown = [(x - paper) / 3.0 for x in xs]
            goal = {"at_least": (0.0, hi_x), "at_most": (lo_x, 0.0), "zero": (-0.05, 0.05)}.get(
                kind, (-tol, tol)
            )
        fitted = weight.get(t["key"], 1.0) > 0.0  # weight 0: validated, not fitted (grey)
        ax.plot(list(goal), [y, y], color="tab:green" if fitted else "0.6", lw=6, alpha=0.35,
                solid_capstyle="butt")  # fmt: skip
        clipped = [min(max(x, lo_x + 0.1), hi_x - 0.1) for x in shown]
        ax.plot(clipped, [y] * len(clipped), "o", color="tab:blue", ms=4)
    ax.set_yticks([len(targets) - i for i in range(len(targets))])
    ax.set_yticklabels([t["text"] + ("" if weight.get(t["key"], 1.0) > 0.0 else " [weight 0]")
                        for t in targets], fontsize=7)  # fmt: skip
    ax.axvline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel(
        "achieved against the paper (dots: calibration seeds; green: where the target is met;"
        " grey: weight 0, reported, not fitted)\n"
        "F: log10(F / F_paper), band ×3; Tukey pairs: signed z; counts: (n − n_paper) / 3; "
        "t-test: log10(p / 0.05)",
        fontsize=7,
    )
    ax.set_title(f"Calibration: loss {doc['loss']:.2f} after {doc['candidates_evaluated']} "
                 f"candidates, {len(achieved)} seeds", fontsize=9)  # fmt: skip
    ax.set_xlim(lo_x, hi_x)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


# --- held-out validation ------------------------------------------------------------------


def seed_stats(
    population: Population,
    seed_list: Sequence[int],
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    config: Any = None,
    worker_timeout: float = WORKER_TIMEOUT,
) -> list:
    """The statistics (:class:`~vsrc.analysis.stats.StudyStats`) of the paper's design
    flown by ``population`` at each seed, with its simulated questionnaires."""
    from vsrc.analysis.stats import study_stats
    from vsrc.study.simquest import questionnaire_model, simulated_answers

    frames = simulate_trials(population, seed_list, jobs=jobs, scheduler=scheduler,
                             config=config, with_experiences=True,
                             worker_timeout=worker_timeout)  # fmt: skip
    model = questionnaire_model(population.questionnaire)
    out = []
    for seed, (trials, experiences) in zip(seed_list, frames, strict=True):
        tlx, rankings = simulated_answers(experiences, seed, model)
        out.append(study_stats(trials, tlx=tlx, rankings=rankings))
    return out


def validate(
    population: Population,
    *,
    seeds: int = 20,
    jobs: int = 1,
    scheduler: str | None = None,
    config: Any = None,
    worker_timeout: float = WORKER_TIMEOUT,
) -> dict:
    """Fly ``population`` on ``seeds`` development seeds (:data:`VALIDATION_SEED0` + i),
    answer its questionnaires (the population's model), and report, per finding of
    the paper, the share of seeds at which it holds.

    Returns ``{"seeds": [...], "findings": {key: {"claim", "paper", "yes", "partly",
    "no", "untestable", "verdicts"}}, "F": {metric: {"paper", "values",
    "within_3x"}}}``: the verdicts of :func:`vsrc.analysis.paper.compare_with_paper` per
    seed (shares of seeds), and each rANOVA's F per seed with the share within a
    factor of 3 of the paper's.
    """
    from vsrc.analysis.paper import compare_with_paper

    seed_list = [VALIDATION_SEED0 + i for i in range(seeds)]
    verdicts: dict[str, list[str]] = {}
    claims: dict[str, tuple[str, str]] = {}
    f_values: dict[str, list[float]] = {m: [] for m in _PAPER_F}
    for stats in seed_stats(population, seed_list, jobs=jobs, scheduler=scheduler,
                            config=config, worker_timeout=worker_timeout):  # fmt: skip
        for c in compare_with_paper(stats):
            verdicts.setdefault(c.key, []).append(c.agrees)
            claims[c.key] = (c.claim, c.paper)
        for metric in _PAPER_F:
            anova = stats.metrics[metric].anova
            f_values[metric].append(float(anova.F) if anova is not None else math.nan)
    out: dict[str, Any] = {"seeds": seed_list, "findings": {}, "F": {}}
    for key, vs in verdicts.items():
        entry = {"claim": claims[key][0], "paper": claims[key][1], "verdicts": vs}
        for v in sorted(set(vs) | {"yes", "no", "partly"}):
            entry[v] = vs.count(v) / len(vs)
        out["findings"][key] = entry
    for metric, paper_f in _PAPER_F.items():
        values = f_values[metric]
        within = [math.isfinite(v) and paper_f / 3 <= v <= 3 * paper_f for v in values]
        out["F"][metric] = {
            "paper": paper_f,
            "values": [_json_float(v) for v in values],
            "within_3x": float(np.mean(within)),
        }
    return out


_PAPER_F = {"t_trial": 99.82, "d_total": 8.52, "d_overshoot": 26.183}


def validation_markdown(report: Mapping[str, Any]) -> str:
    """The held-out validation as a Markdown table: per finding, the share of seeds
    with each verdict; then each rANOVA's F (median and range) against the paper's."""
    n = len(report["seeds"])
    lines = [
        f"On {n} development seeds ({report['seeds'][0]}–{report['seeds'][-1]}):",
        "",
        "| finding | paper | yes | partly | no | untestable |",
        "|---|---|---|---|---|---|",
    ]
    for entry in report["findings"].values():
        cells = [f"{entry.get(v, 0.0):.0%}" for v in ("yes", "partly", "no", "untestable")]
        lines.append(f"| {entry['claim']} | {entry['paper']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| rANOVA | paper F | simulated F: median (range) | within 3× |",
        "|---|---|---|---|",
    ]
    for metric, entry in report["F"].items():
        values = [v for v in entry["values"] if v is not None]
        shown = (f"{np.median(values):.1f} ({min(values):.1f}–{max(values):.1f})"
                 if values else "—")  # fmt: skip
        lines.append(f"| {metric} | {entry['paper']:g} | {shown} | {entry['within_3x']:.0%} |")
    return "\n".join(lines) + "\n"


def validation_shares(report: Mapping[str, Any]) -> dict[str, float]:
    """Per finding, the share of development seeds at which it holds (verdict ``yes``)."""
    return {key: float(entry.get("yes", 0.0)) for key, entry in report["findings"].items()}


# --- stage 2: the questionnaires ------------------------------------------------------------


def calibrate_questionnaires(
    experiences: Mapping[int, pd.DataFrame], *, budget: int = 300, sampler_seed: int = 0
) -> tuple[dict[str, float], float]:
    """Fit :class:`~vsrc.study.simquest.QuestionnaireModel` to the paper's TLX and
    ranking results (:func:`~vsrc.population.questionnaires.questionnaire_loss`), given what the
    fitted population's subjects experienced at each calibration seed (one row per
    trial, :func:`~vsrc.study.simquest.trial_experience`).

    Cheap (nothing is flown): every candidate answers for the same experiences with
    the same generators (common random numbers), by Optuna's TPE; the model's
    defaults are the first candidate. Only the ranking parameters are searched (the
    TLX terms keep the model's defaults). Returns the fitted parameters and the loss.
    """
    import optuna

    from vsrc.population.questionnaires import questionnaire_findings, questionnaire_loss
    from vsrc.study.simquest import QUESTIONNAIRE_SPACE, QuestionnaireModel, simulated_answers

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=sampler_seed, multivariate=True)
    study = optuna.create_study(direction="minimize", sampler=sampler)

    def loss(params: Mapping[str, float]) -> float:
        model = QuestionnaireModel(**params)
        found = [
            questionnaire_findings(*simulated_answers(e, seed, model))
            for seed, e in experiences.items()
        ]
        return float(questionnaire_loss(found))

    # The ranking model only: the TLX terms keep their literature-set values
    # (docs/questionnaires.md). The paper's TLX result is a null effect, and fitting
    # rating noise to manufacture (or remove) one would say nothing about people.
    space = {k: b for k, b in QUESTIONNAIRE_SPACE.items() if not k.startswith("tlx_")}
    defaults = QuestionnaireModel()
    study.enqueue_trial({k: getattr(defaults, k) for k in space})
    for _ in range(budget):
        trial = study.ask()
        params = {k: trial.suggest_float(k, lo, hi) for k, (lo, hi) in space.items()}
        study.tell(trial, loss(params))
    return dict(study.best_params), float(study.best_value)
