"""Analyse a study directory: ``stats.json``, the figures and one HTML page.

:func:`analyze` is the library side of ``vsrc study analyze DIR`` and only
orchestrates. It reads the study directory (:mod:`vsrc.analysis.reading`), computes
(:mod:`vsrc.analysis.consistency`: the trials against the plan; :mod:`vsrc.analysis.stats`;
:mod:`vsrc.analysis.exitprofile`; :mod:`vsrc.analysis.paper`), draws
(:mod:`vsrc.analysis.figures`, :mod:`vsrc.analysis.html`) and writes to the report directory
(default ``DIR/report``)::

    stats.json          StudyStats.to_dict() plus the comparison with the paper (and its
                        headline) and the planned trials that are missing
    subject_means.csv   each subject's mean of each metric per method
    metrics.png         the paper's Fig. 5
    trajectories.png    every trial's path, per world and method (when logs exist)
    exit.png            paths at the hallway exit under each X and X-RL (when both exist)
    exit_profile.png    risk scale, speed and stick against distance past the exit, per method
                        (when logs with stick and command columns exist)
    tlx.png             NASA-TLX (when tlx.csv exists)
    rankings.png        the rankings (when rankings.csv exists)
    report.html         one self-contained page: figures embedded, no external files

Every file is written atomically (a temporary file, then a rename).

The names this module exported before the split into reading, statistics and HTML
(``load_study``, ``load_logs``, ``render_html``, ``rate_limited_tests``, …) are
still importable from here; their homes are the modules named above.
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Sequence
from pathlib import Path

from vsrc.analysis.consistency import compare_with_plan
from vsrc.analysis.exitprofile import ExitProfile, exit_profiles, target_span
from vsrc.analysis.html import render_html
from vsrc.analysis.paper import Comparison, compare_with_paper, paper_headline
from vsrc.analysis.reading import (
    Study,
    TrialLogs,
    load_logs,
    load_study,
    load_trajectories,
    load_worlds,
    logged_worlds,
    study_params,
    study_scale_rate,
)
from vsrc.analysis.stats import (
    StudyStats,
    jsonable,
    overshoot_share,
    rate_limited_pairs,
    rate_limited_tests,
    study_stats,
)
from vsrc.files import write_atomic

__all__ = [
    "Study",
    "TrialLogs",
    "analyze",
    "exit_profiles",
    "load_logs",
    "load_study",
    "load_trajectories",
    "load_worlds",
    "rate_limited_pairs",
    "rate_limited_tests",
    "render_html",
    "study_params",
    "study_scale_rate",
]


def analyze(
    study_dir: str | os.PathLike,
    out_dir: str | os.PathLike | None = None,
    *,
    progress: bool = False,
    dpi: int = 150,
) -> dict:
    """Analyse a study directory and write its report.

    Parameters
    ----------
    study_dir : str or path-like
        The study directory (``trials.csv`` and, optionally, logs, ``tlx.csv``,
        ``rankings.csv``, ``protocol.json``).
    out_dir : str or path-like, optional
        Where to write; default ``study_dir/report``; created if needed.
    progress : bool
        Show a progress bar while reading the trial logs.
    dpi : int
        Resolution of the PNG figures.

    Returns
    -------
    dict
        The ``stats.json`` document (as ``json.load`` would return it): the shape of
        :meth:`~vsrc.analysis.stats.StudyStats.to_dict` plus ``paper_comparison`` (one
        row per finding), ``paper_headline`` (their verdicts counted,
        :func:`~vsrc.analysis.paper.paper_headline`), ``exit_profile`` (per method with
        profiled logs,
        :meth:`~vsrc.analysis.exitprofile.ExitProfile.to_dict`: bin centres ``s`` [m],
        ``sigma_median``, ``sigma_q1``, ``sigma_q3`` [1], ``speed_median``,
        ``speed_q1``, ``speed_q3`` [m/s], ``stick_median``, ``stick_q1``,
        ``stick_q3`` [1], ``n``, ``n_sigma``, ``n_trials``; NaN as null),
        ``overshoot_share``, ``figures`` (the PNG files written), the notes,
        the comparison metrics ``min_clearance``, ``intent_fidelity``,
        ``time_blocked``, ``jerk_rms`` under ``metrics`` and their per-world means
        under ``comparison_by_world`` (when trial logs exist,
        :mod:`vsrc.analysis.comparison`),
        and ``n_planned`` and ``missing_trials`` (``{subject, block, trial, method,
        world}`` each) from ``protocol.json``'s plan
        (:func:`~vsrc.analysis.consistency.compare_with_plan`; None and ``[]`` without
        one).

    Raises
    ------
    FileNotFoundError, ValueError
        As :func:`~vsrc.analysis.reading.load_study`.
    StudyDirError
        As :func:`~vsrc.analysis.reading.load_study`, or for a row of ``trials.csv`` that
        ``protocol.json``'s plan does not have (:func:`~vsrc.analysis.consistency.missing_trials`).
    """
    from vsrc.analysis.figures import report_figures

    study = load_study(study_dir)
    out = Path(out_dir) if out_dir is not None else study.directory / "report"
    plan, plan_notes = compare_with_plan(study.trials, study.protocol, study.directory)
    out.mkdir(parents=True, exist_ok=True)
    stats = _study_stats(study)
    worlds, world_notes = load_worlds(logged_worlds(study), study.directory)
    params, param_notes = study_params(study)
    logs = load_logs(study, worlds, params, progress=progress)
    profiles = exit_profiles(logs.profiles, stats.methods)
    spans = [target_span(worlds[w]) for w in dict.fromkeys(w for w, _ in logs.profiles)]
    pngs = report_figures(stats, logs.paths, worlds, profiles, target_spans=spans, dpi=dpi)
    comparisons = compare_with_paper(stats)
    notes = [*logs.notes, *world_notes, *(param_notes if profiles else []), *plan_notes]
    doc = _document(study, stats, profiles, comparisons, notes, list(pngs)) | plan
    doc = _add_comparison(doc, study, params, stats.methods)
    return _write(out, study, stats, doc, comparisons, pngs)


def _study_stats(study: Study) -> StudyStats:
    try:
        return study_stats(
            study.trials, tlx=study.tlx, rankings=study.rankings, methods=study.declared_methods
        )
    except ValueError as e:
        raise ValueError(f"{study.directory}: {e}") from None


def _document(
    study: Study,
    stats: StudyStats,
    profiles: dict[str, ExitProfile],
    comparisons: Sequence[Comparison],
    notes: Sequence[str],
    figures: Sequence[str],
) -> dict:
    """The ``stats.json`` document: the statistics and what the analysis adds to them."""
    doc = stats.to_dict()
    doc["notes"] = [*doc["notes"], *notes]
    doc["exit_profile"] = {m: p.to_dict() for m, p in profiles.items()}
    pairs = rate_limited_pairs(stats.methods)
    doc["rate_limited"] = jsonable(rate_limited_tests(stats.subject_means, pairs))
    doc["scale_rate"] = study_scale_rate(study)
    doc["paper_comparison"] = [c.as_dict() for c in comparisons]
    doc["paper_headline"] = paper_headline(comparisons)
    doc["overshoot_share"] = overshoot_share(study.trials, stats.methods)
    doc["figures"] = [f"{name}.png" for name in figures]
    population = (study.protocol or {}).get("population")
    if isinstance(population, dict):  # a simulated study's synthetic population
        doc["population"] = jsonable(population)
    return doc


def _add_comparison(doc: dict, study: Study, params, methods: Sequence[str]) -> dict:
    """Add the comparison metrics (:mod:`vsrc.analysis.comparison`) from the trial logs:
    ``metrics[name]`` for each of ``min_clearance, intent_fidelity, time_blocked,
    jerk_rms`` and ``comparison_by_world``; without logs, a note and neither."""
    from vsrc.analysis.comparison import comparison_stats, study_comparison

    frame, notes = study_comparison(study, params.S_c)
    doc["notes"] = [*doc["notes"], *notes]
    if len(frame):
        metrics, by_world = comparison_stats(frame, methods)
        doc["metrics"] = {**doc["metrics"], **metrics}
        doc["comparison_by_world"] = by_world
    return doc


def _write(
    out: Path,
    study: Study,
    stats: StudyStats,
    doc: dict,
    comparisons: Sequence[Comparison],
    pngs: dict[str, bytes],
) -> dict:
    """Write the figures, ``subject_means.csv``, ``stats.json`` and ``report.html``;
    return ``stats.json`` as ``json.load`` would read it."""
    for name, png in pngs.items():
        write_atomic(out / f"{name}.png", png)
    buf = io.StringIO()
    stats.subject_means.to_csv(buf, index=False, float_format="%.6g")
    write_atomic(out / "subject_means.csv", buf.getvalue())
    text = json.dumps(doc, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    write_atomic(out / "stats.json", text)
    title = (study.protocol or {}).get("name") or study.directory.resolve().name
    page = render_html(doc, comparisons, pngs, title=str(title), kind=study.kind)
    write_atomic(out / "report.html", page)
    return json.loads(text)
