"""Power analysis from the synthetic population (``vsrc study power``; docs/power.md).

For each number of subjects N, the share of simulated studies in which a finding
holds (its verdict is ``yes``, as :func:`vsrc.analysis.paper.compare_with_paper`
scores it), with a Wilson 95 % confidence interval: how likely a study of N people
would be to show the finding *if people were the synthetic population*. It is only as
good as the population's validity (docs/calibration.md, the lockbox).

**Findings** (:func:`parse_finding`): a key of
:data:`~vsrc.analysis.paper.PAPER_FINDINGS` (``time_R2_gt_R3``), ``anova:METRIC`` (the
rANOVA on ``METRIC`` is significant, ``p_GG < α``) or ``pair:METRIC:A>B`` (``A<B``:
the other way; the paper's ``greater`` rule on one pair: ``mean(A) − mean(B) > 0``
and Tukey's test significant after a significant rANOVA).

**Seeds** (:func:`study_seeds`): study ``i = 0, 1, …, seeds − 1`` has the study seed
``seed + i``; the default ``seed`` is :data:`DEFAULT_SEED` (5000: the first 20 are the
development set 5000–5019, ``vsrc.population.lockbox.DEVELOPMENT_SEEDS``; the lockbox
seeds lie in [1,000,000, 2,000,000), which the command refuses to touch).

**Subjects**: the study of N subjects at seed s is *the first N subjects* of the
seed's population, which is exactly ``vsrc study simulate --subjects N --seed s``:
subject k's pilot, method order (Williams row ``(k − 1) mod 10``), world orders,
trial seeds and questionnaire answers depend on ``(s, k)`` only
(:func:`~vsrc.pilots.population.draw_population` draws subject by subject). So the
studies at one seed are nested, each seed flies its largest N once, and a curve's
points share their subjects (common random numbers: the curve is smooth, its points'
intervals are not independent).

**Where it runs**: one task per seed (:func:`fly_seed`): it flies the seed's largest N
subjects in memory (:func:`~vsrc.study.simulate.fly_subject`, the path
:mod:`vsrc.population.calibrate` evaluates its studies by; no trial logs), passes the
rows through ``trials.csv``'s own writer and reader (:func:`~vsrc.study.storage.write_trials`,
six decimals, so the numbers are the ones ``vsrc study analyze`` reads), answers the
questionnaires when a finding needs them, and scores every N. Tasks run in this
process, on ``jobs`` local processes or a Dask cluster
(:func:`~vsrc.study.executors.map_unordered`).

**Directory** (``out``): ``journal.jsonl`` (its first line the settings, then one line
per finished seed: a killed run resumes without redoing them; a directory made with
other settings is refused, naming them), and at the end ``power.csv``, ``power.json``
and ``power.png`` / ``.svg`` / ``.pdf``.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from vsrc import __version__
from vsrc.analysis.paper import PAPER_FINDINGS, Finding, compare_with_paper
from vsrc.analysis.stats import ALPHA, METRICS
from vsrc.files import remove_stray_temporaries, write_atomic
from vsrc.study.executors import WORKER_TIMEOUT, ExecutionError, check_scheduler, map_unordered
from vsrc.study.protocol import MAX_SEED, MAX_SUBJECTS
from vsrc.study.simulate import StudyConfig, StudyWorld
from vsrc.study.storage import LOCK_NAME

__all__ = [
    "CONFIDENCE",
    "DEFAULT_SEED",
    "DEFAULT_SUBJECTS",
    "JOURNAL",
    "MAX_STUDY_SEEDS",
    "PowerFinding",
    "PowerResult",
    "SeedTask",
    "fly_seed",
    "parse_finding",
    "parse_subjects",
    "power",
    "power_figure",
    "power_rows",
    "power_table",
    "proportion_ci",
    "study_seeds",
    "valid_findings",
]

DEFAULT_SEED = 5000
"""The first study seed: studies ``5000, 5001, …`` (the first 20 are the development set)."""
DEFAULT_SUBJECTS: tuple[int, ...] = (6, 10, 15, 20, 30)
"""The numbers of subjects of ``vsrc study power --subjects``'s default."""
CONFIDENCE = 0.95
"""Confidence level of the share's interval (Wilson's score interval)."""
MAX_STUDY_SEEDS = 10_000
"""Most seeds (simulated studies per N) of one power analysis."""
JOURNAL = "journal.jsonl"
"""The per-seed results journal of a power directory."""

ANOVA_METRICS: tuple[str, ...] = ("t_trial", "d_total", "d_overshoot", "tlx")
"""``anova:METRIC``'s metrics (``t_collision`` has no rANOVA: the paper t-tests C vs H)."""
PAIR_METRICS: tuple[str, ...] = ("t_trial", "d_total", "d_overshoot")
"""``pair:METRIC:A>B``'s metrics (the ones with Tukey's pairs)."""
_QUESTIONNAIRES = ("tlx", "rankings")


# --- the findings ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PowerFinding:
    """A finding whose power is asked for (:func:`parse_finding`).

    Attributes
    ----------
    key : str
        As written on the command line (normalised: no spaces; ``pair:M:A<B`` kept).
    claim : str
        In words.
    metric : str
        What it needs: one of :data:`~vsrc.analysis.stats.METRICS`, ``tlx`` or
        ``rankings``.
    finding : Finding or None
        The rule of :mod:`vsrc.analysis.paper` that scores it (a paper finding, or the
        ``greater`` rule on one pair for ``pair:``); None for ``anova:``.
    """

    key: str
    claim: str
    metric: str
    finding: Finding | None = None


_PAPER = {f.key: f for f in PAPER_FINDINGS}
_PAIR = re.compile(r"^pair:([^:]+):([^<>:]+)([<>])([^<>:]+)$")


def valid_findings() -> str:
    """The valid ``--finding`` keys, in one line."""
    return (
        f"valid: {', '.join(_PAPER)}; anova:METRIC (METRIC one of "
        f"{', '.join(ANOVA_METRICS)}); pair:METRIC:A>B or pair:METRIC:A<B (METRIC one of "
        f"{', '.join(PAIR_METRICS)}; A, B methods of the study)"
    )


def parse_finding(key: str, methods: Sequence[str] | None = None) -> PowerFinding:
    """The finding ``key`` names (module docstring); ``ValueError`` in one line listing
    the valid keys when it names none, or naming the method ``pair:`` lacks.

    Parameters
    ----------
    key : str
        A paper finding's key, ``anova:METRIC`` or ``pair:METRIC:A>B`` / ``A<B``.
    methods : sequence of str, optional
        The study's methods, which a ``pair:`` must name (not checked when None).

    Examples
    --------
    >>> parse_finding("pair:t_trial:R2>R3").finding.args
    (('R2', 'R3'),)
    >>> parse_finding("pair:t_trial:R3<R2").finding.args
    (('R2', 'R3'),)
    >>> parse_finding("anova:d_total").claim
    'd_total: the rANOVA is significant'
    """
    if not isinstance(key, str):
        raise ValueError(f"finding {key!r}: not a string; {valid_findings()}")
    text = "".join(key.split())
    if text in _PAPER:
        f = _PAPER[text]
        return PowerFinding(text, f.claim, f.metric, f)
    if text.startswith("anova:"):
        metric = text.removeprefix("anova:")
        if metric not in ANOVA_METRICS:
            raise ValueError(f"finding {key!r}: no rANOVA metric {metric!r}; {valid_findings()}")
        return PowerFinding(text, f"{metric}: the rANOVA is significant", metric)
    match = _PAIR.match(text)
    if match:
        metric, a, op, b = match.groups()
        if metric not in PAIR_METRICS:
            raise ValueError(f"finding {key!r}: no Tukey metric {metric!r}; {valid_findings()}")
        if a == b:
            raise ValueError(f"finding {key!r}: a contrast needs two different methods")
        absent = [m for m in (a, b) if methods is not None and m not in methods]
        if absent:
            raise ValueError(f"finding {key!r}: {', '.join(absent)} not a method of the study "
                             f"({', '.join(methods or ())})")  # fmt: skip
        hi, lo = (a, b) if op == ">" else (b, a)
        claim = f"{metric}: {hi} > {lo} (Tukey)"
        rule = Finding(text, metric, claim, "", "vsrc study power", "greater", ((hi, lo),))
        return PowerFinding(text, claim, metric, rule)
    raise ValueError(f"unknown finding {key!r}; {valid_findings()}")


def _anova_verdict(finding: PowerFinding, stats: Mapping[str, Any]) -> dict[str, Any]:
    """``anova:METRIC``: *yes* when ``p_GG < α``; *untestable* when every subject's
    value is 0 for every level, or the rANOVA could not be computed."""
    if finding.metric == "tlx":
        tlx = stats.get("tlx")
        if not tlx:
            return {"agrees": "untestable", "study": "no TLX data", "F": None, "p_gg": None}
        anova = tlx.get("anova")
    else:
        m = stats["metrics"][finding.metric]
        anova = m.get("anova")
        levels = (anova or {}).get("methods") or list(m.get("means") or {})
        if levels and all(m["n_positive"].get(x) == 0 and m["means"].get(x) == 0
                          for x in levels):  # fmt: skip
            return {"agrees": "untestable", "study": f"{', '.join(levels)}: 0 for every subject",
                    "F": None, "p_gg": None}  # fmt: skip
    F, p = (anova or {}).get("F"), (anova or {}).get("p_gg")
    if F is None or p is None:
        note = (anova or {}).get("note") or "not computed"
        return {"agrees": "untestable", "study": f"rANOVA not computed ({note})",
                "F": None, "p_gg": None}  # fmt: skip
    text = f"F({anova['df1']:g},{anova['df2']:g}) = {F:.2f}, p_GG = {p:.3g}"
    return {"agrees": "yes" if p < ALPHA else "no", "study": text, "F": F, "p_gg": p}


def score_findings(
    findings: Sequence[PowerFinding], stats: Mapping[str, Any]
) -> dict[str, dict[str, Any]]:
    """Each finding's verdict on one study (a ``stats.json`` document): ``{key: {"agrees",
    "study", "F", "p_gg"}}`` (``F``, ``p_gg``: the rANOVA of the finding's metric, or
    TLX's; None where there is none)."""
    ruled = [f for f in findings if f.finding is not None]
    comparisons = compare_with_paper(stats, [f.finding for f in ruled if f.finding is not None])
    by_key = {f.key: c for f, c in zip(ruled, comparisons, strict=True)}
    out = {}
    for f in findings:
        if f.finding is None:
            out[f.key] = _anova_verdict(f, stats)
            continue
        c = by_key[f.key]
        if f.metric in METRICS:
            anova = stats["metrics"][f.metric].get("anova") or {}
        else:
            anova = (stats.get("tlx") or {}).get("anova") or {}
        out[f.key] = {"agrees": c.agrees, "study": c.study, "F": anova.get("F"),
                      "p_gg": anova.get("p_gg")}  # fmt: skip
    return out


# --- seeds, subjects and the confidence interval -------------------------------------------


def study_seeds(seed: int, seeds: int) -> list[int]:
    """The study seeds of a power analysis: ``seed + i`` for ``i < seeds``.

    >>> study_seeds(5000, 3)
    [5000, 5001, 5002]
    """
    if not isinstance(seeds, int) or isinstance(seeds, bool) or not 1 <= seeds <= MAX_STUDY_SEEDS:
        raise ValueError(f"seeds must be an integer from 1 to {MAX_STUDY_SEEDS}, got {seeds!r}")
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed <= MAX_SEED - seeds:
        raise ValueError(f"seed must be an integer from 0 to {MAX_SEED - seeds} (the last study "
                         f"seed, seed + seeds - 1, below 2**63), got {seed!r}")  # fmt: skip
    return [seed + i for i in range(seeds)]


def parse_subjects(value: str | Sequence[int]) -> tuple[int, ...]:
    """The numbers of subjects, sorted and distinct, each from 2 (a rANOVA needs two) to
    :data:`~vsrc.study.protocol.MAX_SUBJECTS`; ``"6,10,15"`` or a sequence.

    >>> parse_subjects("15, 6,10,6")
    (6, 10, 15)
    """
    items = value.split(",") if isinstance(value, str) else list(value)
    out = set()
    for item in items:
        try:
            n = int(item.strip()) if isinstance(item, str) else item
        except ValueError:
            n = None
        if not isinstance(n, int) or isinstance(n, bool) or not 2 <= n <= MAX_SUBJECTS:
            raise ValueError(f"subjects: {item!r} is not a whole number from 2 to {MAX_SUBJECTS} "
                             "(comma-separated, e.g. 6,10,15)")  # fmt: skip
        out.add(n)
    if not out:
        raise ValueError("subjects: give at least one number of subjects, e.g. 6,10,15")
    return tuple(sorted(out))


def proportion_ci(holds: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson's score interval of the share ``holds / n``
    (:meth:`scipy.stats.binomtest`'s ``proportion_ci(method="wilson")``).

    Wilson's, not Clopper–Pearson's: its coverage is close to the nominal level at a
    few dozen seeds, where the exact interval is markedly conservative, and unlike the
    normal approximation it stays inside [0, 1] and is not empty at 0 or n.

    >>> [round(x, 4) for x in proportion_ci(5, 10)]
    [0.2366, 0.7634]
    """
    from scipy.stats import binomtest

    ci = binomtest(int(holds), int(n)).proportion_ci(confidence_level=confidence,
                                                     method="wilson")  # fmt: skip
    return float(ci.low), float(ci.high)


# --- one seed -------------------------------------------------------------------------------


class SeedTask(NamedTuple):
    """One seed's studies to fly and score (:func:`fly_seed`; pickles).

    Attributes
    ----------
    config : StudyConfig
        The design at this seed, with the largest number of subjects.
    subjects : tuple of int
        The numbers of subjects N to score (the first N subjects each).
    findings : tuple of PowerFinding
    worlds : dict of str to StudyWorld
        The worlds of ``config.worlds``, loaded and hashed by the caller.
    """

    config: StudyConfig
    subjects: tuple[int, ...]
    findings: tuple[PowerFinding, ...]
    worlds: dict[str, StudyWorld]


def _trials_as_read(rows: list[dict]) -> pd.DataFrame:
    """The rows as ``vsrc study analyze`` reads them: through ``trials.csv``'s writer
    and reader (numbers to six decimals), in a temporary directory."""
    from vsrc.study.storage import read_trials, write_trials

    with tempfile.TemporaryDirectory(prefix="vsrc-power-") as tmp:
        write_trials(tmp, rows)
        return read_trials(tmp)


def _experiences(rows: list[dict], experiences: list[dict]) -> pd.DataFrame:
    """What each trial's subject experienced, as the study runner passes it to the
    questionnaires (``vsrc.study.simulate``: missing features as NaN)."""
    from vsrc.study.simquest import EXPERIENCE_FEATURES

    records = []
    for row, e in zip(rows, experiences, strict=True):
        values = {f: (math.nan if e.get(f) is None else e[f]) for f in EXPERIENCE_FEATURES}
        records.append({"subject": row["subject"], "block": row["block"],
                        "method": row["method"], "world": row["world"], **values})  # fmt: skip
    return pd.DataFrame(records)


def fly_seed(task: SeedTask) -> dict[str, Any]:
    """Fly one seed's largest study in memory and score every N of ``task.subjects``.

    Returns
    -------
    dict
        ``{"seed", "results": {str(N): {key: verdict}}, "fly_s", "score_s",
        "trials", "vsrc_version"}`` (:func:`score_findings`'s verdicts; ``fly_s`` and
        ``score_s``: the seconds flying and scoring took in the worker).
    """
    from vsrc.analysis.stats import study_stats
    from vsrc.pilots.population import resolve_population
    from vsrc.study.simquest import questionnaire_model, simulated_answers
    from vsrc.study.simulate import fly_subject, plan_study, subject_tasks

    t0 = time.perf_counter()
    config = task.config
    specs, pilots = plan_study(config)
    rows, experiences = [], []
    for subject in subject_tasks(specs, specs, pilots, config, task.worlds):
        for _spec, _trial, row in fly_subject(subject):
            row.pop("duration")
            experiences.append(row.pop("experience"))
            rows.append(row)
    t1 = time.perf_counter()
    order = sorted(range(len(rows)), key=lambda i: (rows[i]["subject"], rows[i]["block"],
                                                    rows[i]["trial"]))  # fmt: skip
    rows = [rows[i] for i in order]
    experiences = [experiences[i] for i in order]
    trials = _trials_as_read(rows)
    needs = {f.metric for f in task.findings}
    metrics = [m for m in METRICS if m in needs]
    tlx = rankings = None
    if needs & set(_QUESTIONNAIRES):
        model = questionnaire_model(resolve_population(config.population).questionnaire)
        tlx, rankings = simulated_answers(_experiences(rows, experiences), config.seed, model)
    results = {}
    for n in task.subjects:
        stats = study_stats(
            trials[trials["subject"] <= n],
            tlx=None if tlx is None else tlx[tlx["subject"] <= n],
            rankings=None if rankings is None else rankings[rankings["subject"] <= n],
            methods=config.methods,
            metrics=metrics,
        )
        results[str(n)] = score_findings(task.findings, stats.to_dict())
    return {
        "seed": config.seed,
        "results": results,
        "fly_s": round(t1 - t0, 3),
        "score_s": round(time.perf_counter() - t1, 3),
        "trials": len(rows),
        "vsrc_version": __version__,
    }


# --- the directory --------------------------------------------------------------------------


_OPTION = {
    "findings": "--finding",
    "subjects": "--subjects",
    "seeds": "--seeds",
    "seed": "--seed",
    "methods": "--methods",
    "worlds": "--worlds",
    "population": "--population",
    "world_sha256": "the worlds' contents (sha256)",
    "population_sha256": "the population's content (sha256)",
    "vsrc_version": "the vsrc version",
}


def _mismatch(path: Path, recorded: Any, settings: dict) -> str | None:
    """One line naming every setting of ``recorded`` (the journal's) that differs."""
    if not isinstance(recorded, dict):
        return f"{path}: line 1 is not a power analysis's settings"
    diffs = []
    for key in dict.fromkeys([*settings, *recorded]):
        if recorded.get(key) != settings.get(key):
            name = _OPTION.get(key, f"the design's {key}")
            diffs.append(f"{name}: {_shown(recorded.get(key))} there, "
                         f"{_shown(settings.get(key))} now")  # fmt: skip
    if not diffs:
        return None
    return (f"{path.parent}: holds a power analysis made with other options ("
            + "; ".join(diffs) + "); use a new --out or the same options")  # fmt: skip


def _shown(value: Any) -> str:
    if isinstance(value, list) and all(isinstance(v, int | str) for v in value):
        return ",".join(map(str, value))
    text = json.dumps(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _read_journal(out: Path, settings: dict, seeds: Sequence[int]) -> dict[int, dict]:
    """The finished seeds of ``out``'s journal (a new directory: none, and the journal
    begun). ``ValueError`` in one line for a journal of other settings, a damaged line,
    or a directory that holds files but no journal. A torn last line (a run killed while
    writing it) is dropped, with a note."""
    path = out / JOURNAL
    if not path.exists():
        others = [p.name for p in out.iterdir() if p.name != LOCK_NAME] if out.is_dir() else []
        if others:
            more = f" and {len(others) - 1} other file(s)" if len(others) > 1 else ""
            raise ValueError(f"{out}: holds {others[0]}{more} but no {JOURNAL}: not a power "
                             "analysis; use a new --out")  # fmt: skip
        write_atomic(path, json.dumps({"settings": settings}) + "\n")
        return {}
    lines = path.read_bytes().split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    done: dict[int, dict] = {}
    planned = set(seeds)
    for i, raw in enumerate(lines, start=1):
        try:
            entry = json.loads(raw)
            if not isinstance(entry, dict):
                raise ValueError("not an object")
        except ValueError:
            if i == len(lines) and i > 1:  # a torn last line: that seed is flown again
                print(f"note: {path}: line {i} is incomplete (a run killed while writing "
                      "it); its seed is flown again", file=sys.stderr, flush=True)  # fmt: skip
                write_atomic(path, b"\n".join(lines[:-1]) + b"\n")
                break
            raise ValueError(f"{path}: line {i} is not a JSON object; the journal is "
                             "damaged: use a new --out") from None  # fmt: skip
        if i == 1:
            problem = _mismatch(path, entry.get("settings"), settings)
            if problem:
                raise ValueError(problem)
            continue
        seed = entry.get("seed")
        if seed not in planned or not isinstance(entry.get("results"), dict):
            raise ValueError(f"{path}: line {i}: not a result of this analysis's seeds")
        if seed in done:
            raise ValueError(f"{path}: line {i}: seed {seed} is recorded twice")
        done[seed] = entry
    return done


def _append(path: Path, entry: dict) -> None:
    """Add one line to the journal, flushed to the disk."""
    with open(path, "ab") as f:
        f.write((json.dumps(entry) + "\n").encode())
        f.flush()
        os.fsync(f.fileno())


# --- the analysis ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PowerResult:
    """What :func:`power` found and did.

    Attributes
    ----------
    rows : list of dict
        ``power.csv``'s rows (:func:`power_rows`).
    doc : dict
        ``power.json``'s document.
    n_flown : int
        Seeds flown by this call (the rest were in the journal).
    wall_time : float
        This call's wall-clock time [s].
    """

    rows: list[dict]
    doc: dict
    n_flown: int
    wall_time: float


def _settings(
    findings: Sequence[PowerFinding], subjects: Sequence[int], seed: int, seeds: int,
    config: StudyConfig, worlds: Mapping[str, StudyWorld],
) -> dict:  # fmt: skip
    from vsrc.pilots.population import resolve_population

    design = json.loads(json.dumps(config.as_dict()))
    for key in ("subjects", "seed"):
        design.pop(key)
    return {
        "findings": [f.key for f in findings],
        "subjects": list(subjects),
        "seeds": seeds,
        "seed": seed,
        **design,
        "world_sha256": {name: w.sha256 for name, w in worlds.items()},
        "population_sha256": resolve_population(config.population).sha256,
        "vsrc_version": __version__,
    }


def power(
    out: str | os.PathLike,
    findings: Sequence[str],
    *,
    subjects: Sequence[int] = DEFAULT_SUBJECTS,
    seeds: int = 50,
    seed: int = DEFAULT_SEED,
    config: StudyConfig | None = None,
    jobs: int = 1,
    scheduler: str | None = None,
    worker_timeout: float = WORKER_TIMEOUT,
    progress: bool = True,
) -> PowerResult:
    """The power of each finding at each number of subjects; resumable (run it again).

    Parameters
    ----------
    out : path
        The power directory (created): ``journal.jsonl``, then ``power.csv``,
        ``power.json``, ``power.png``/``.svg``/``.pdf``.
    findings : sequence of str
        Finding keys (:func:`parse_finding`).
    subjects : sequence of int
        The numbers of subjects N (:func:`parse_subjects`).
    seeds : int
        Simulated studies per N (seeds ``seed``, ``seed + 1``, …).
    seed : int
        The first study seed (:data:`DEFAULT_SEED`).
    config : StudyConfig, optional
        The design (methods, worlds, population, …; its ``subjects`` and ``seed`` are
        not used); the paper's when omitted.
    jobs, scheduler, worker_timeout
        Where the seeds run (:func:`~vsrc.study.executors.map_unordered`): ``jobs``
        local processes, or the Dask cluster at ``scheduler``.
    progress : bool
        A progress bar on stderr.

    Returns
    -------
    PowerResult

    Raises
    ------
    ValueError
        A bad finding, subjects, seeds, seed or design; a directory of other settings
        or a damaged journal; another run holding the directory (one line each, before
        anything is flown).
    RuntimeError
        A seed failed, or the Dask cluster is out of reach (the seeds finished by then
        are kept: the same call resumes).
    """
    from vsrc.sim.world import check_world
    from vsrc.study.storage import StudyDirError, study_lock

    config = StudyConfig() if config is None else config
    if not isinstance(config, StudyConfig):
        raise ValueError(f"config must be a StudyConfig, got {config!r:.60}")
    parsed = list({f.key: f for f in (parse_finding(k, config.methods) for k in findings)}
                  .values())  # fmt: skip
    if not parsed:
        raise ValueError(f"give at least one finding; {valid_findings()}")
    subjects = parse_subjects(subjects)
    seed_list = study_seeds(seed, seeds)
    if scheduler is not None:
        check_scheduler(scheduler)  # a bad address is refused before anything is written
    worlds = {name: StudyWorld.load(name) for name in config.worlds}
    for w in worlds.values():
        check_world(w.world, config.params.robot_radius)
    settings = _settings(parsed, subjects, seed, seeds, config, worlds)
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{out}: cannot create the directory: {exc}") from None
    t0 = time.perf_counter()
    try:
        with study_lock(out):
            remove_stray_temporaries(out, recursive=False)
            done = _read_journal(out, settings, seed_list)
            flown = _fly(out, done, seed_list, subjects, parsed, config, worlds, jobs,
                         scheduler, worker_timeout, progress)  # fmt: skip
            wall = time.perf_counter() - t0
            doc = _document(parsed, subjects, seed_list, settings, done, flown, wall, jobs,
                            scheduler)  # fmt: skip
            rows = doc["rows"]
            _write_outputs(out, doc)
    except StudyDirError as exc:
        raise ValueError(str(exc)) from None
    return PowerResult(rows, doc, flown, wall)


def _describe(task: SeedTask) -> str:
    return f"power study seed {task.config.seed} ({task.config.subjects} subjects)"


def _fly(out, done, seed_list, subjects, findings, config, worlds, jobs, scheduler,
         worker_timeout, progress) -> int:  # fmt: skip
    """Fly the seeds not in ``done`` (adding each to it and to the journal as it ends);
    the number flown."""
    from tqdm import tqdm

    top = replace(config, subjects=max(subjects))
    tasks = [SeedTask(replace(top, seed=s), tuple(subjects), tuple(findings), worlds)
             for s in seed_list if s not in done]  # fmt: skip
    tqdm.monitor_interval = 0  # no monitor thread: the workers can be forked
    bar = tqdm(total=len(seed_list), initial=len(seed_list) - len(tasks), disable=not progress,
               unit="seed", desc="power", file=sys.stderr, dynamic_ncols=True,
               smoothing=0.0)  # fmt: skip
    n = 0
    try:
        for _task, entry in map_unordered(fly_seed, tasks, jobs=jobs, scheduler=scheduler,
                                          describe=_describe,
                                          worker_timeout=worker_timeout):  # fmt: skip
            if entry["vsrc_version"] != __version__:
                raise RuntimeError(f"a worker runs vsrc {entry['vsrc_version']}, this "
                                   f"process {__version__}: install the same vsrc on every "
                                   "worker")  # fmt: skip
            _append(out / JOURNAL, entry)
            done[entry["seed"]] = entry
            n += 1
            bar.update(1)
    except ExecutionError as exc:
        message = str(exc)
    else:
        return n
    finally:
        bar.close()
    raise RuntimeError(message)


def power_rows(
    findings: Sequence[PowerFinding], subjects: Sequence[int], seed_list: Sequence[int],
    done: Mapping[int, dict],
) -> list[dict]:  # fmt: skip
    """``power.csv``'s rows: per finding and N, ``finding, n_subjects, seeds, holds,
    share, ci_low, ci_high`` (``holds``: studies with the verdict *yes*; the interval:
    :func:`proportion_ci`)."""
    rows = []
    for f in findings:
        for n in subjects:
            verdicts = [done[s]["results"][str(n)][f.key]["agrees"] for s in seed_list]
            holds = sum(v == "yes" for v in verdicts)
            lo, hi = proportion_ci(holds, len(verdicts))
            rows.append({"finding": f.key, "n_subjects": n, "seeds": len(verdicts),
                         "holds": holds, "share": holds / len(verdicts), "ci_low": lo,
                         "ci_high": hi})  # fmt: skip
    return rows


def _document(findings, subjects, seed_list, settings, done, flown, wall, jobs, scheduler):
    rows = power_rows(findings, subjects, seed_list, done)
    per_seed: dict[str, dict[str, list]] = {}
    counts: dict[str, dict[str, dict[str, int]]] = {}
    for f in findings:
        per_seed[f.key], counts[f.key] = {}, {}
        for n in subjects:
            vs = [done[s]["results"][str(n)][f.key]["agrees"] for s in seed_list]
            per_seed[f.key][str(n)] = [done[s]["results"][str(n)][f.key] for s in seed_list]
            counts[f.key][str(n)] = {v: vs.count(v) for v in ("yes", "partly", "no",
                                                               "untestable")}  # fmt: skip
    fly_s = [done[s]["fly_s"] for s in seed_list]
    score_s = [done[s]["score_s"] for s in seed_list]
    n_flown = int(flown)
    studies = n_flown * len(subjects)
    return {
        "vsrc_version": __version__,
        "settings": settings,
        "seed_rule": f"study i = 0..{len(seed_list) - 1} has the study seed seed + i "
        f"({seed_list[0]}..{seed_list[-1]}); the study of N subjects is the first N subjects "
        "of its seed's population (vsrc study simulate --subjects N --seed SEED)",
        "holds": "the finding's verdict is 'yes' (vsrc.analysis.paper's scoring); partly, no "
        "and untestable do not hold",
        "ci": f"Wilson score interval, {CONFIDENCE:.0%} (scipy.stats.binomtest)",
        "findings": {f.key: f.claim for f in findings},
        "rows": rows,
        "verdict_counts": counts,
        "per_seed": per_seed,
        "seeds": list(seed_list),
        "timing": {
            "seeds_flown_now": n_flown,
            "studies_scored_now": studies,
            "wall_s": round(wall, 2),
            "studies_per_s": round(studies / wall, 4) if studies and wall > 0 else None,
            "jobs": None if scheduler else jobs,
            "scheduler": scheduler,
            "per_seed_fly_s_mean": round(float(np.mean(fly_s)), 2),
            "per_seed_score_s_mean": round(float(np.mean(score_s)), 2),
            "subjects_flown_per_seed": max(subjects),
        },
    }


def _write_outputs(out: Path, doc: dict) -> None:
    frame = pd.DataFrame(doc["rows"], columns=["finding", "n_subjects", "seeds", "holds",
                                               "share", "ci_low", "ci_high"])  # fmt: skip
    buf = io.StringIO()
    frame.to_csv(buf, index=False, float_format="%.4f")
    write_atomic(out / "power.csv", buf.getvalue())
    write_atomic(out / "power.json", json.dumps(doc, indent=1, ensure_ascii=False) + "\n")
    for fmt, data in power_figure(doc).items():
        write_atomic(out / f"power.{fmt}", data)


def power_figure(doc: Mapping[str, Any], dpi: int = 150) -> dict[str, bytes]:
    """The power curves of ``power.json``'s document: per finding, the share of studies
    in which it holds against N, with its confidence interval; as PNG, SVG and PDF
    (:func:`~vsrc.analysis.figures.figure_bytes`)."""
    from matplotlib.figure import Figure

    from vsrc.analysis.figures import figure_bytes

    fig = Figure(figsize=(6.4, 4.0 + 0.16 * len({r["finding"] for r in doc["rows"]})),
                 layout="constrained")  # fmt: skip
    ax = fig.subplots()
    by: dict[str, list[dict]] = {}
    for row in doc["rows"]:
        by.setdefault(row["finding"], []).append(row)
    subjects = sorted({r["n_subjects"] for r in doc["rows"]})
    k = len(by)
    width = 0.012 * (max(subjects) - min(subjects) or 10)  # a small offset per finding
    for i, (key, rows) in enumerate(by.items()):
        x = np.array([r["n_subjects"] for r in rows], float) + (i - (k - 1) / 2) * width
        y = np.array([r["share"] for r in rows]) * 100
        lo = y - np.array([r["ci_low"] for r in rows]) * 100
        hi = np.array([r["ci_high"] for r in rows]) * 100 - y
        ax.errorbar(x, y, yerr=[lo, hi], marker="o", ms=4, capsize=3, lw=1.4,
                    label=f"{doc['findings'].get(key, key)}  [{key}]")  # fmt: skip
    ax.axhline(80, color="0.5", lw=0.8, ls="--")
    ax.set_xticks(subjects)
    ax.set_xlabel("subjects per study (N)")
    ax.set_ylabel("studies in which the finding holds [%]")
    ax.set_ylim(-3, 103)
    seeds = doc["seeds"]
    population = doc["settings"].get("population", "")
    ax.set_title(f"Power from the synthetic population '{population}': {len(seeds)} studies "
                 f"per N (seeds {seeds[0]}–{seeds[-1]})\nbars: {CONFIDENCE:.0%} Wilson "
                 "intervals; dashed: 80 %", fontsize=8)  # fmt: skip
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=1,
              frameon=False)  # fmt: skip
    ax.grid(alpha=0.3)
    return figure_bytes(fig, dpi=dpi)


def power_table(doc: Mapping[str, Any]) -> str:
    """The power table as text, and per finding one sentence: its share at each N and
    the first N at which it reaches 80 %."""
    head = f"{'finding':<28} {'N':>4} {'seeds':>5} {'holds':>5} {'share':>6}  95% CI (Wilson)"
    lines = [head, "-" * len(head)]
    by: dict[str, list[dict]] = {}
    for r in doc["rows"]:
        by.setdefault(r["finding"], []).append(r)
        lines.append(f"{r['finding']:<28} {r['n_subjects']:>4} {r['seeds']:>5} {r['holds']:>5} "
                     f"{r['share']:>6.0%}  {r['ci_low']:.0%}–{r['ci_high']:.0%}")  # fmt: skip
    lines.append("")
    for key, rows in by.items():
        shares = ", ".join(f"{r['share']:.0%} at N = {r['n_subjects']}" for r in rows)
        reached = next((r["n_subjects"] for r in rows if r["share"] >= 0.8), None)
        tail = (f"80 % first at N = {reached}" if reached is not None
                else f"below 80 % up to N = {rows[-1]['n_subjects']}")  # fmt: skip
        lines.append(f"{key} ({doc['findings'].get(key, key)}): {shares}; {tail}.")
    return "\n".join(lines)
