"""A study's data as tables for SPSS, JASP or R: one row per subject, one column per method.

``vsrc study analyze DIR --export wide`` writes :func:`wide_tables` into
``REPORT/wide/`` (:func:`write_wide`), with ``codebook.csv`` naming every column:

==================  ======================================================================
file                columns (one row per subject, ``subject`` first)
==================  ======================================================================
``t_trial.csv``     ``t_trial_C, t_trial_H, …``: the subject's mean over its trials with
                    the method (the means the rANOVA tests, ``subject_means.csv``) [s]
``d_total.csv``     ``d_total_C, …`` [m]; ``t_collision.csv`` [s]; ``d_overshoot.csv`` [m]
``tlx.csv``         ``raw_C, …, mental_C, …, frustration_C, …``: raw TLX and the six
                    subscales (0–100), the subject's mean if it rated a method twice
``rankings.csv``    ``favorite_C, …, complex_C, …, quick_C, …``: the rank the subject gave
                    the method (1 = first choice)
``codebook.csv``    ``file, column, measure, method, unit, description``
==================  ======================================================================

A column name is ``MEASURE_METHOD`` with every character that SPSS does not allow in a
variable name replaced by ``_`` (``R3-RL`` → ``R3_RL``); an empty cell is a missing
value (no completed trial, or no answer). Every subject of the study has a row.
Nothing here computes a statistic.

Examples
--------
>>> spss_name("t_trial", "R3-RL")
't_trial_R3_RL'
"""

from __future__ import annotations

import io
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import pandas as pd

from vsrc.analysis.stats import COMPLETED_ONLY, METRIC_NAMES, METRIC_UNITS, METRICS
from vsrc.files import write_atomic
from vsrc.study.questionnaires import QUESTION_TITLES, TLX_PROMPTS, TLX_SCALES

if TYPE_CHECKING:
    from vsrc.analysis.stats import StudyStats

__all__ = ["EXPORTS", "spss_name", "wide_tables", "write_wide"]

EXPORTS: tuple[str, ...] = ("wide",)
"""The values of ``vsrc study analyze --export``."""


def spss_name(measure: str, method: str) -> str:
    """``MEASURE_METHOD`` as a valid SPSS variable name (letters, digits, ``_``, ``.``;
    a letter first; at most 64 characters)."""
    name = re.sub(r"[^A-Za-z0-9_.]", "_", f"{measure}_{method}")
    if not name[0].isalpha():
        name = f"v{name}"
    return name[:64]


def _wide(
    frame: pd.DataFrame, value: str, measure: str, methods: Sequence[str], subjects: list
) -> pd.DataFrame:
    table = frame.pivot_table(index="subject", columns="method", values=value, aggfunc="mean")
    table = table.reindex(index=subjects, columns=list(methods))
    table.columns = [spss_name(measure, m) for m in methods]
    return table


def wide_tables(stats: StudyStats) -> tuple[dict[str, pd.DataFrame], pd.DataFrame]:
    """The study's subject × method tables and their codebook.

    Returns
    -------
    tables : dict of str to pandas.DataFrame
        By file name (``t_trial.csv``, …, ``tlx.csv``, ``rankings.csv``; the last two
        when the study has them), each indexed by ``subject``.
    codebook : pandas.DataFrame
        ``file, column, measure, method, unit, description``, one row per column.
    """
    methods = list(stats.methods)
    means = stats.subject_means
    subjects = _subjects(stats)
    tables: dict[str, pd.DataFrame] = {}
    book: list[dict[str, str]] = []

    def add(file: str, measure: str, method: str, unit: str, text: str) -> None:
        book.append({"file": file, "column": spss_name(measure, method), "measure": measure,
                     "method": method, "unit": unit, "description": text})  # fmt: skip

    for metric in METRICS:
        file = f"{metric}.csv"
        tables[file] = _wide(means, metric, metric, methods, subjects)
        trials = "completed trials" if COMPLETED_ONLY[metric] else "trials"
        what = f"{METRIC_NAMES[metric]}: the subject's mean over its {trials} with"
        for m in methods:
            add(file, metric, m, METRIC_UNITS[metric], f"{what} {m}")
    if stats.tlx is not None:
        per = stats.tlx.per_subject
        parts = [_wide(per, s, s, methods, subjects) for s in ("raw", *TLX_SCALES)]
        tables["tlx.csv"] = pd.concat(parts, axis=1)
        for s in ("raw", *TLX_SCALES):
            what = "raw TLX (mean of the six subscales)" if s == "raw" else TLX_PROMPTS[s][0]
            for m in methods:
                add("tlx.csv", s, m, "0-100", f"NASA-TLX {what} of {m}, lower = less workload")
    if stats.rankings is not None and stats.rankings.questions:
        ranks, frame = stats.rankings, stats.rankings.per_subject
        parts = [
            _wide(frame[frame["question"] == q], "rank", q, methods, subjects)
            for q in ranks.questions
        ]
        tables["rankings.csv"] = pd.concat(parts, axis=1)
        for q in ranks.questions:
            title = QUESTION_TITLES.get(q, q)
            for m in methods:
                add("rankings.csv", q, m, "rank", f"rank of {m} as the {title} (1 = first choice)")
    return tables, pd.DataFrame(book)


def _subjects(stats: StudyStats) -> list:
    """Every subject with trials or answers, in order."""
    seen = set(stats.subject_means["subject"])
    if stats.tlx is not None:
        seen |= set(stats.tlx.per_subject["subject"])
    if stats.rankings is not None and len(stats.rankings.per_subject):
        seen |= set(stats.rankings.per_subject["subject"])
    try:
        return sorted(seen)
    except TypeError:  # numbers and text mixed
        return sorted(seen, key=str)


def _csv(frame: pd.DataFrame, *, index: bool) -> str:
    buf = io.StringIO()
    frame.to_csv(buf, index=index, float_format="%.6g", lineterminator="\n")
    return buf.getvalue()


def write_wide(out_dir: str | os.PathLike, stats: StudyStats) -> list[Path]:
    """Write :func:`wide_tables` and ``codebook.csv`` into ``out_dir`` (created).

    Returns
    -------
    list of pathlib.Path
        The files written, tables first.

    Raises
    ------
    OSError
        If the directory cannot be created or a file written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tables, book = wide_tables(stats)
    written = []
    for name, table in tables.items():
        write_atomic(out / name, _csv(table, index=True))
        written.append(out / name)
    write_atomic(out / "codebook.csv", _csv(book, index=False))
    return [*written, out / "codebook.csv"]
