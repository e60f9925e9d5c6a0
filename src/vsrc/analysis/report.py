"""Analyse a study directory: ``stats.json``, the figures and one HTML page.

:func:`analyze` is the library side of ``vsrc study analyze DIR`` and only
orchestrates. It reads the study directory (:mod:`vsrc.analysis.reading`), computes
(:mod:`vsrc.analysis.consistency`: the trials against the plan; :mod:`vsrc.analysis.stats`
with :mod:`vsrc.analysis.nonparametric`; :mod:`vsrc.analysis.exitprofile`;
:mod:`vsrc.analysis.paper`: is the study the paper's experiment, and its findings;
:mod:`vsrc.analysis.findings`), draws (:mod:`vsrc.analysis.figures`,
:mod:`vsrc.analysis.html`) and writes to the report directory (default ``DIR/report``;
docs/report.md)::

    stats.json          StudyStats.to_dict() plus the title, the headline, the comparison
                        with the paper (when the study is its experiment), the citations
                        and the planned trials that are missing
    subject_means.csv   each subject's mean of each metric per method
    NAME.svg, NAME.pdf  every figure below also as vector files, for a paper
    wide/*.csv          with export=("wide",): subject × method tables (vsrc.analysis.export)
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

import pandas as pd

from vsrc.analysis.consistency import compare_with_plan
from vsrc.analysis.exitprofile import ExitProfile, exit_profiles, target_span
from vsrc.analysis.export import EXPORTS
from vsrc.analysis.html import render_html
from vsrc.analysis.paper import (
    Comparison,
    ProtocolMatch,
    compare_with_paper,
    no_comparison_headline,
    paper_headline,
    paper_protocol,
)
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
    study_worlds,
    world_sources,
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
    "study_title",
]


def analyze(
    study_dir: str | os.PathLike,
    out_dir: str | os.PathLike | None = None,
    *,
    progress: bool = False,
    dpi: int = 150,
    title: str | None = None,
    paper_comparison: bool | None = None,
    export: Sequence[str] = (),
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
    title : str, optional
        The report's title; default ``protocol.json``'s ``title`` (or ``name``), else
        one made from the protocol (:func:`study_title`).
    paper_comparison : bool, optional
        Score the study against the paper's findings (True), or not (False); default
        (None): when the study is the paper's experiment
        (:func:`~vsrc.analysis.paper.paper_protocol`). Without the comparison the
        headline says what the study found (:func:`~vsrc.analysis.findings.study_headline`).
    export : sequence of str
        Extra files: ``"wide"`` writes subject × method tables for SPSS and JASP into
        ``REPORT/wide/`` (:mod:`vsrc.analysis.export`).

    Returns
    -------
    dict
        The ``stats.json`` document (as ``json.load`` would return it): the shape of
        :meth:`~vsrc.analysis.stats.StudyStats.to_dict` plus ``title``, ``headline``
        (``about``: ``paper`` or ``study``; ``text``; ``lines``), ``paper_protocol``
        (``matches``, ``differences``, ``compared``), ``paper_comparison`` (one
        row per finding; empty when not compared), ``paper_headline`` (their verdicts
        counted, :func:`~vsrc.analysis.paper.paper_headline`), ``exit_profile`` (per
        method with profiled logs,
        :meth:`~vsrc.analysis.exitprofile.ExitProfile.to_dict`: bin centres ``s`` [m],
        ``sigma_median``, ``sigma_q1``, ``sigma_q3`` [1], ``speed_median``,
        ``speed_q1``, ``speed_q3`` [m/s], ``stick_median``, ``stick_q1``,
        ``stick_q3`` [1], ``n``, ``n_sigma``, ``n_trials``; NaN as null),
        ``overshoot_share``, ``figures`` (the PNG files written), ``figure_files``
        (each figure's PNG, SVG and PDF), ``citations`` (the paper and vsrc,
        :func:`~vsrc.analysis.citation.citations`), ``exports`` (the files of
        ``export``), the notes,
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
        As :func:`~vsrc.analysis.reading.load_study`; ValueError also for an unknown
        ``export``.
    StudyDirError
        As :func:`~vsrc.analysis.reading.load_study`, or for a row of ``trials.csv`` that
        ``protocol.json``'s plan does not have (:func:`~vsrc.analysis.consistency.missing_trials`).
    OSError
        When the report directory cannot be created or written to (before the work).
    """
    from vsrc.analysis.figures import report_figure_files

    unknown = [e for e in export if e not in EXPORTS]
    if unknown:
        raise ValueError(f"export: unknown {', '.join(map(repr, unknown))}; known: "
                         f"{', '.join(EXPORTS)}")  # fmt: skip
    study = load_study(study_dir)
    out = Path(out_dir) if out_dir is not None else study.directory / "report"
    plan, plan_notes = compare_with_plan(study.trials, study.protocol, study.directory)
    _check_writable(out)
    stats = _study_stats(study)
    sources = world_sources(study)
    logged = logged_worlds(study)
    worlds, world_notes = load_worlds(logged, study.directory, sources)
    unlogged = [w for w in study_worlds(study) if w not in worlds]
    everywhere = worlds | load_worlds(unlogged, study.directory, sources)[0]
    params, param_notes = study_params(study)
    logs = load_logs(study, worlds, params, progress=progress)
    profiles = exit_profiles(logs.profiles, stats.methods)
    spans = [target_span(worlds[w]) for w in dict.fromkeys(w for w, _ in logs.profiles)]
    shown, paths = _shown_by_name(worlds, logs.paths)
    files = report_figure_files(stats, paths, shown, profiles, target_spans=spans, dpi=dpi)
    match = _paper_match(study, stats, everywhere, sources)
    compared = match.matches if paper_comparison is None else bool(paper_comparison)
    comparisons = compare_with_paper(stats) if compared else []
    notes = [*logs.notes, *world_notes, *(param_notes if profiles else []), *plan_notes]
    doc = _document(study, stats, profiles, comparisons, notes, files) | plan
    doc = _add_comparison(doc, study, params, stats.methods)
    doc = _add_front(doc, study, match, compared, paper_comparison, title)
    if "wide" in export:
        from vsrc.analysis.export import write_wide

        written = write_wide(out / "wide", stats)
        doc["exports"] = [str(p.relative_to(out)) for p in written]
    return _write(out, study, stats, doc, comparisons, files)


def _check_writable(out: Path) -> None:
    """``OSError`` naming ``out`` unless the report can be written there (before the
    work of the analysis, not after it)."""
    import tempfile

    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise OSError(f"{out}: cannot write the report there: {exc.strerror or exc}") from None


def _shown_by_name(worlds: dict, paths: dict) -> tuple[dict, dict]:
    """The figures' worlds and paths keyed by the worlds' own names
    (:func:`~vsrc.study.storage.world_labels`), for a study that recorded them by path
    (a real session, or a simulated one from before worlds went by their names)."""
    from vsrc.study.storage import world_labels

    names = world_labels({w: world for w, world in worlds.items() if world is not None})
    shown = {names.get(w, w): world for w, world in worlds.items()}
    return shown, {(names.get(w, w), m): xy for (w, m), xy in paths.items()}


def _paper_match(study: Study, stats: StudyStats, worlds: dict, sources: dict) -> ProtocolMatch:
    """:func:`~vsrc.analysis.paper.paper_protocol` of the study: each world by its
    recorded hash, else as loaded."""
    by_hash = {w: (sources.get(w) or {}).get("sha256") or worlds.get(w) for w in worlds}
    trials = study.trials
    repetitions = None
    if "repetition" in trials.columns:
        values = pd.to_numeric(trials["repetition"], errors="coerce").dropna()
        repetitions = int(values.max()) if len(values) else None
    return paper_protocol(study.protocol, stats.methods, by_hash, repetitions)


def study_title(study: Study, methods: Sequence[str], match: ProtocolMatch) -> str:
    """The report's title when none is given: ``protocol.json``'s ``title`` (or
    ``name``), else made from the protocol: "… a simulated replication of Zhang and
    Khurshid's user study" for the paper's experiment, else "… a simulated study of
    METHODS in WORLDS" ("a user study" for a real one).

    Examples
    --------
    >>> s = Study(Path("x"), pd.DataFrame({"world": ["a", "b"]}), protocol={"kind": "real"})
    >>> study_title(s, ["C", "R3"], ProtocolMatch(False, ("…",)))
    'Variable-scaling rate control: a user study of C, R3 in a, b'
    """
    protocol = study.protocol or {}
    for key in ("title", "name"):
        given = protocol.get(key)
        if isinstance(given, str) and given.strip():
            return given.strip()
    simulated = study.kind == "simulated"
    if match.matches:
        what = "a simulated replication" if simulated else "a replication"
        return f"Variable-scaling rate control: {what} of Zhang and Khurshid's user study"
    worlds = study_worlds(study)
    where = ", ".join(worlds) if len(worlds) <= 4 else f"{len(worlds)} worlds"
    what = "a simulated study" if simulated else "a user study"
    return f"Variable-scaling rate control: {what} of {', '.join(methods)} in {where}"


def _add_front(
    doc: dict,
    study: Study,
    match: ProtocolMatch,
    compared: bool,
    asked: bool | None,
    title: str | None,
) -> dict:
    """Add what the page opens with: ``title``, ``headline``, ``paper_protocol``,
    ``citations``; without the comparison, ``paper_headline`` says why."""
    from vsrc.analysis.citation import citations
    from vsrc.analysis.findings import study_headline

    given = title.strip() if isinstance(title, str) else ""
    doc["title"] = given or study_title(study, doc["methods"], match)
    reasons = list(match.differences) if asked is None else ["turned off (--no-paper-comparison)"]
    if compared:
        head = doc["paper_headline"]
        doc["headline"] = {"about": "paper", "text": head["text"], "lines": [head["text"]]}
    else:
        doc["paper_headline"] = no_comparison_headline(reasons)
        doc["headline"] = {"about": "study", **study_headline(doc)}
    doc["paper_protocol"] = match.as_dict() | {"compared": compared}
    doc["citations"] = citations()
    return doc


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
    figures: dict[str, dict[str, bytes]],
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
    doc["figure_files"] = {
        name: [f"{name}.{fmt}" for fmt in data] for name, data in figures.items()
    }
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
    figures: dict[str, dict[str, bytes]],
) -> dict:
    """Write the figures, ``subject_means.csv``, ``stats.json`` and ``report.html``;
    return ``stats.json`` as ``json.load`` would read it."""
    for name, data in figures.items():
        for fmt, content in data.items():
            write_atomic(out / f"{name}.{fmt}", content)
    pngs = {name: data["png"] for name, data in figures.items()}
    buf = io.StringIO()
    stats.subject_means.to_csv(buf, index=False, float_format="%.6g")
    write_atomic(out / "subject_means.csv", buf.getvalue())
    text = json.dumps(doc, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    write_atomic(out / "stats.json", text)
    page = render_html(doc, comparisons, pngs, title=doc["title"], kind=study.kind)
    write_atomic(out / "report.html", page)
    return json.loads(text)
