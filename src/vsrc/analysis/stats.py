"""Statistics of a user study, as in the paper's analysis (docs/method.md §11, paper §III-E).

Pure computation on tidy pandas frames; nothing here reads files or draws
(:mod:`vsrc.analysis.reading` reads, :mod:`vsrc.analysis.figures` and
:mod:`vsrc.analysis.html` draw). The steps:

1. :func:`subject_means` — each of the four metrics averaged over a subject's trials
   with one method (the paper's 8 trials per subject and method).
2. :func:`rm_anova` — one-way repeated-measures ANOVA with the method as the within
   factor (pingouin), with the Greenhouse–Geisser ε and corrected p, and the effect
   size η²p (:attr:`Anova.partial_eta_squared`).
3. :func:`tukey_rm` — Tukey's pairwise comparisons of the within factor the way
   MATLAB's ``multcompare`` does them on a repeated-measures model, each with Cohen's
   d_z of the paired differences.
4. :func:`paired_ttest` — the paired t-test C vs H for ``t_collision`` (with d_z).
5. :func:`tlx_summary`, :func:`ranking_summary` — the questionnaires, with the rank
   tests for ordinal answers (:mod:`vsrc.analysis.nonparametric`: Friedman with
   Kendall's W, Wilcoxon signed-rank pairs with the rank-biserial r, Holm-corrected).
6. :func:`study_stats` — all of it for one study; ``StudyStats.to_dict()`` is the
   ``stats.json`` document.
7. :func:`rate_limited_tests` — each X-RL against its X (:func:`rate_limited_pairs`),
   a paired t-test over subjects; :func:`overshoot_share` — the share of trials that
   overshot the last target, per method.

Incomplete trials
-----------------
A trial with ``completed`` false ended before the last button press (a time-out
or an aborted flight). Its ``t_trial``, ``d_total`` and ``d_overshoot`` are not the
task's time, path and overshoot, so those three means use **completed trials only**;
its contact time did happen, so the ``t_collision`` mean uses **every trial**
(:data:`COMPLETED_ONLY`). The number of incomplete trials per method is reported
(``n_trials`` vs ``n_completed``) and the rule is written into the output
(:data:`INCOMPLETE_POLICY`).

Effect sizes
------------
Every pairwise comparison here is within subjects (the paired differences ``d`` of
the subject means), so its effect size is **Cohen's d_z** ``= mean(d) / sd(d)``, the
standardised mean difference the test itself uses (``t = d_z √n``, Tukey's
``q = √2 √n |d_z|``) and the one a power analysis of a repeated-measures replication
needs (G*Power's "matched pairs"). It is not Hedges' g: g standardises by the
methods' own spread, the effect size of a between-subjects comparison, which ignores
the pairing these tests rest on. With equal spreads and a correlation ρ of the two
methods over subjects, ``d_z = d / √(2 (1 − ρ))``: larger than a between-subjects d
when ρ > 0.5, as when subjects' own speeds carry over from method to method, so d_z
is not to be compared with one.

Degenerate data
---------------
Nothing here raises on degenerate data. A test that cannot be computed — fewer
than 2 subjects or methods, a metric without variance, identical paired
differences — gives NaN (``null`` in JSON) and a ``note`` that says why. Subjects
who lack a method (or whose mean for it is undefined because all their trials were
incomplete) are left out of that metric's tests (complete cases, as MATLAB's
``fitrm`` does) and the note names them.

Examples
--------
>>> import pandas as pd
>>> means = pd.DataFrame({
...     "subject": [1, 1, 2, 2, 3, 3],
...     "method": ["C", "H"] * 3,
...     "y": [1.0, 2.0, 2.0, 4.0, 3.0, 4.5],
... })
>>> a = rm_anova(means, "y", ["C", "H"])
>>> (a.df1, a.df2, round(a.F, 3))
(1.0, 2.0, 27.0)
>>> [(p.a, p.b, round(p.diff, 3)) for p in tukey_rm(means, "y", ["C", "H"])]
[('C', 'H', -1.5)]
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from vsrc.analysis import nonparametric
from vsrc.analysis.nonparametric import Friedman, WilcoxonPair, friedman, wilcoxon_pairs
from vsrc.study.questionnaires import RANKING_QUESTIONS, TLX_SCALES

__all__ = [
    "ALPHA",
    "COMPLETED_ONLY",
    "INCOMPLETE_POLICY",
    "METHOD_ORDER",
    "METRICS",
    "METRIC_NAMES",
    "METRIC_UNITS",
    "OVERSHOOT_METHODS",
    "RANKING_QUESTIONS",
    "TLX_SCALES",
    "Anova",
    "MetricStats",
    "RankingSummary",
    "StudyStats",
    "TTest",
    "TlxSummary",
    "TukeyPair",
    "jsonable",
    "metric_stats",
    "overshoot_share",
    "paired_ttest",
    "ranking_summary",
    "rate_limited_pairs",
    "rate_limited_tests",
    "rm_anova",
    "study_methods",
    "study_stats",
    "subject_means",
    "tlx_summary",
    "tukey_rm",
]

METRICS: tuple[str, ...] = ("t_trial", "d_total", "t_collision", "d_overshoot")
"""The four trial metrics (docs/method.md §9), in the paper's order (Fig. 5 (a)–(d))."""

METRIC_NAMES: dict[str, str] = {
    "t_trial": "trial time",
    "d_total": "total distance",
    "t_collision": "collision time",
    "d_overshoot": "overshoot distance",
}
"""Each metric in words."""

METRIC_UNITS: dict[str, str] = {
    "t_trial": "s",
    "d_total": "m",
    "t_collision": "s",
    "d_overshoot": "m",
}
"""Each metric's unit (SI)."""

METHOD_ORDER: tuple[str, ...] = ("C", "H", "R1", "R2", "R3")
"""The paper's methods in its order; other methods follow in order of appearance."""

OVERSHOOT_METHODS: tuple[str, ...] = ("R1", "R2", "R3")
"""The methods the overshoot rANOVA compares (C and H are saturated at zero)."""

ALPHA: float = nonparametric.ALPHA
"""Significance level of every test here (the paper's α, 0.05)."""

COMPLETED_ONLY: dict[str, bool] = {
    "t_trial": True,
    "d_total": True,
    "t_collision": False,
    "d_overshoot": True,
}
"""For each metric: whether its subject means use completed trials only."""

INCOMPLETE_POLICY: str = (
    "Incomplete trials (completed = false) are left out of the t_trial, d_total and "
    "d_overshoot means, which describe the whole task, and kept in the t_collision mean, "
    "because their contact time did happen. They are counted per method."
)
"""The rule for incomplete trials, in words (written into ``stats.json``)."""

_TTEST_PAIR = ("C", "H")


# --- result types ---------------------------------------------------------------------


@dataclass(frozen=True)
class Anova:
    """A one-way repeated-measures ANOVA with the method as the within factor.

    Attributes
    ----------
    methods : tuple of str
        The levels compared, in the study's order.
    n_subjects : int
        Subjects with a value for every level (complete cases), the ones tested.
    F, df1, df2, p : float
        The F statistic, its degrees of freedom ``k − 1`` and ``(k − 1)(n − 1)``, and
        its uncorrected p-value.
    eps_gg, p_gg : float
        The Greenhouse–Geisser ε (1 for two levels) and the p-value with both degrees
        of freedom multiplied by ε.
    ss_method, ss_error : float
        Sums of squares of the method effect and of the residual (method × subject).
    note : str or None
        Why something is NaN or who was left out; None when all went normally.

    Notes
    -----
    :attr:`partial_eta_squared` is the effect size, ``η²p = SS_method / (SS_method +
    SS_error)``: the share of the within-subject variance (subjects' own levels taken
    out) that the method explains.
    """

    methods: tuple[str, ...]
    n_subjects: int
    F: float
    df1: float
    df2: float
    p: float
    eps_gg: float
    p_gg: float
    ss_method: float = math.nan
    ss_error: float = math.nan
    note: str | None = None

    @property
    def significant(self) -> bool:
        """Whether the GG-corrected p is below :data:`ALPHA` (False when NaN)."""
        return bool(np.isfinite(self.p_gg) and self.p_gg < ALPHA)

    @property
    def partial_eta_squared(self) -> float:
        """``η²p = SS_method / (SS_method + SS_error)`` in [0, 1]; NaN when both are 0
        or unknown. Equal to ``F df1 / (F df1 + df2)``."""
        total = self.ss_method + self.ss_error
        if not (math.isfinite(total) and total > 0):
            return math.nan
        return self.ss_method / total

    def as_dict(self) -> dict[str, Any]:
        return {
            "F": self.F,
            "df1": self.df1,
            "df2": self.df2,
            "p": self.p,
            "eps_gg": self.eps_gg,
            "p_gg": self.p_gg,
            "significant": self.significant,
            "methods": list(self.methods),
            "n_subjects": self.n_subjects,
            "ss_method": self.ss_method,
            "ss_error": self.ss_error,
            "partial_eta_squared": self.partial_eta_squared,
            "note": self.note,
        }


@dataclass(frozen=True)
class TukeyPair:
    """One pairwise comparison of Tukey's test on a repeated-measures design.

    Attributes
    ----------
    a, b : str
        The two methods; ``a`` comes first in the study's order.
    diff : float
        ``mean(a) − mean(b)`` of the subject means (complete cases).
    se : float
        Standard error of the paired differences, ``sd(d) / √n``.
    q : float
        Studentized range statistic ``|diff| / se · √2``.
    df : float
        Degrees of freedom ``n − 1``.
    p : float
        ``P(Q > q)`` for the studentized range with ``k`` levels and ``df``.
    ci_low, ci_high : float
        The simultaneous ``1 − α`` confidence interval of ``diff``.
    significant : bool
        ``p < α``.
    note : str or None
        Why the comparison is NaN, if it is.
    d_z : float
        Cohen's ``d_z = mean(d) / sd(d)`` of the paired differences ``d = a − b``
        (the effect size of the test itself: ``q = √2 √n |d_z|``); NaN when the
        differences are all equal.
    """

    a: str
    b: str
    diff: float
    se: float
    q: float
    df: float
    p: float
    ci_low: float
    ci_high: float
    significant: bool
    note: str | None = None
    d_z: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        return {
            "a": self.a,
            "b": self.b,
            "diff": self.diff,
            "se": self.se,
            "p": self.p,
            "significant": self.significant,
            "q": self.q,
            "df": self.df,
            "ci_low": self.ci_low,
            "ci_high": self.ci_high,
            "d_z": self.d_z,
            "note": self.note,
        }


@dataclass(frozen=True)
class TTest:
    """A paired t-test of two methods over the subjects who flew both.

    Attributes
    ----------
    a, b : str
    n_subjects : int
    mean_diff : float
        ``mean(a − b)`` of the subject means.
    t, df, p : float
        Student's t (``mean_diff / (sd / √n)``), ``n − 1`` and the two-sided p-value.
    note : str or None
    d_z : float
        Cohen's ``d_z = mean_diff / sd`` of the paired differences (``t = d_z √n``).
    """

    a: str
    b: str
    n_subjects: int
    mean_diff: float
    t: float
    df: float
    p: float
    note: str | None = None
    d_z: float = math.nan

    @property
    def significant(self) -> bool:
        """Whether p is below :data:`ALPHA` (False when NaN)."""
        return bool(np.isfinite(self.p) and self.p < ALPHA)

    def as_dict(self) -> dict[str, Any]:
        return {
            "t": self.t,
            "df": self.df,
            "p": self.p,
            "significant": self.significant,
            "a": self.a,
            "b": self.b,
            "n_subjects": self.n_subjects,
            "mean_diff": self.mean_diff,
            "d_z": self.d_z,
            "note": self.note,
        }


@dataclass(frozen=True)
class MetricStats:
    """The analysis of one metric.

    Attributes
    ----------
    metric : str
    means, sds, medians : dict of str to float
        Mean, sample standard deviation and median of the subject means per method,
        over every subject with a value for the method.
    n : dict of str to int
        Subjects with a value for the method.
    n_positive : dict of str to int
        Subjects whose mean is above zero (e.g. who overshot at least once).
    anova : Anova or None
        The rANOVA; None when the paper runs none on this metric (``t_collision``).
    tukey : tuple of TukeyPair
        Every pair of ``anova.methods``.
    ttest : TTest or None
        The paired t-test C vs H (``t_collision`` only).
    completed_only : bool
        Whether the means use completed trials only.
    notes : tuple of str
    """

    metric: str
    means: dict[str, float]
    sds: dict[str, float]
    medians: dict[str, float]
    n: dict[str, int]
    n_positive: dict[str, int]
    anova: Anova | None = None
    tukey: tuple[TukeyPair, ...] = ()
    ttest: TTest | None = None
    completed_only: bool = True
    notes: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "means": dict(self.means),
            "sds": dict(self.sds),
            "medians": dict(self.medians),
            "n": dict(self.n),
            "n_positive": dict(self.n_positive),
            "completed_only": self.completed_only,
        }
        if self.anova is not None:
            out["anova"] = self.anova.as_dict()
            out["tukey"] = [pair.as_dict() for pair in self.tukey]
        if self.ttest is not None:
            out[f"ttest_{self.ttest.a}_{self.ttest.b}"] = self.ttest.as_dict()
        out["notes"] = list(self.notes)
        return out


@dataclass(frozen=True)
class TlxSummary:
    """NASA-TLX per method: mean and sd of each subscale and of raw TLX.

    Attributes
    ----------
    methods : tuple of str
    scales : tuple of str
        The six subscales then ``"raw"`` (their mean).
    means, sds : dict of str to dict of str to float
        ``means[method][scale]`` over subjects.
    n : dict of str to int
        Subjects who rated the method.
    per_subject : pandas.DataFrame
        ``subject, method`` and one column per scale (one row per rating).
    anova : Anova
        rANOVA on raw TLX.
    tukey : tuple of TukeyPair
        Tukey's test on raw TLX.
    notes : tuple of str
    friedman : dict of str to Friedman
        Friedman's rank test with Kendall's W, per scale (the six and ``raw``).
    wilcoxon : dict of str to tuple of WilcoxonPair
        Wilcoxon's signed-rank test of every pair of methods, per scale, Holm-corrected
        within the scale.
    """

    methods: tuple[str, ...]
    scales: tuple[str, ...]
    means: dict[str, dict[str, float]]
    sds: dict[str, dict[str, float]]
    n: dict[str, int]
    per_subject: pd.DataFrame = field(repr=False, compare=False)
    anova: Anova | None = None
    tukey: tuple[TukeyPair, ...] = ()
    notes: tuple[str, ...] = ()
    friedman: dict[str, Friedman] = field(default_factory=dict)
    wilcoxon: dict[str, tuple[WilcoxonPair, ...]] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "methods": list(self.methods),
            "scales": list(self.scales),
            "means": self.means,
            "sds": self.sds,
            "n": self.n,
            "anova": None if self.anova is None else self.anova.as_dict(),
            "tukey": [pair.as_dict() for pair in self.tukey],
            "notes": list(self.notes),
            "friedman": {s: f.as_dict() for s, f in self.friedman.items()},
            "wilcoxon": {s: [p.as_dict() for p in pairs] for s, pairs in self.wilcoxon.items()},
        }


@dataclass(frozen=True)
class RankingSummary:
    """The final survey: how many subjects gave each rank to each method.

    Attributes
    ----------
    questions : tuple of str
        ``favorite``, ``complex``, ``quick`` (those present, then any others).
    methods : tuple of str
    n_ranks : int
        Ranks run 1 … ``n_ranks`` (1 = first choice).
    counts : dict of str to dict of str to list of int
        ``counts[question][method][r − 1]``: subjects who gave ``method`` rank ``r``.
    mean_rank : dict of str to dict of str to float
    n_subjects : dict of str to int
        Subjects who answered each question.
    notes : tuple of str
    friedman : dict of str to Friedman
        Per question, Friedman's test of the ranks with Kendall's W, over the subjects
        who ranked every method.
    wilcoxon : dict of str to tuple of WilcoxonPair
        Per question, Wilcoxon's signed-rank test of every pair of methods (``a − b``
        of ranks: negative when ``a`` is preferred), Holm-corrected within the question.
    per_subject : pandas.DataFrame
        The ranks used: ``subject, question, method, rank`` (whole numbers ≥ 1).
    """

    questions: tuple[str, ...]
    methods: tuple[str, ...]
    n_ranks: int
    counts: dict[str, dict[str, list[int]]]
    mean_rank: dict[str, dict[str, float]]
    n_subjects: dict[str, int]
    notes: tuple[str, ...] = ()
    friedman: dict[str, Friedman] = field(default_factory=dict)
    wilcoxon: dict[str, tuple[WilcoxonPair, ...]] = field(default_factory=dict)
    per_subject: pd.DataFrame = field(default_factory=pd.DataFrame, repr=False, compare=False)

    def as_dict(self) -> dict[str, Any]:
        return {
            "questions": list(self.questions),
            "methods": list(self.methods),
            "n_ranks": self.n_ranks,
            "counts": self.counts,
            "mean_rank": self.mean_rank,
            "n_subjects": self.n_subjects,
            "notes": list(self.notes),
            "friedman": {q: f.as_dict() for q, f in self.friedman.items()},
            "wilcoxon": {q: [p.as_dict() for p in pairs] for q, pairs in self.wilcoxon.items()},
        }


@dataclass(frozen=True)
class StudyStats:
    """Everything :func:`study_stats` computes for one study.

    Attributes
    ----------
    n_subjects : int
        Distinct subjects in the trials.
    methods : tuple of str
        The methods in the study's order.
    n_trials, n_completed : int
        Trials in the study, and how many of them were completed.
    trials_per_method : dict of str to dict of str to int
        ``{"n": …, "completed": …}`` per method.
    subject_means : pandas.DataFrame
        The output of :func:`subject_means` (one row per subject and method).
    metrics : dict of str to MetricStats
        One entry per metric of :data:`METRICS` (those asked for, :func:`study_stats`).
    tlx : TlxSummary or None
    rankings : RankingSummary or None
    notes : tuple of str
        Study-wide notes.
    """

    n_subjects: int
    methods: tuple[str, ...]
    n_trials: int
    n_completed: int
    trials_per_method: dict[str, dict[str, int]]
    subject_means: pd.DataFrame = field(repr=False, compare=False)
    metrics: dict[str, MetricStats] = field(default_factory=dict)
    tlx: TlxSummary | None = None
    rankings: RankingSummary | None = None
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The ``stats.json`` document: plain JSON types, NaN and ±inf as None."""
        doc = {
            "n_subjects": self.n_subjects,
            "methods": list(self.methods),
            "metrics": {name: m.as_dict() for name, m in self.metrics.items()},
            "n_trials": self.n_trials,
            "n_completed": self.n_completed,
            "trials_per_method": self.trials_per_method,
            "incomplete_trials": {
                "policy": INCOMPLETE_POLICY,
                "completed_only": dict(COMPLETED_ONLY),
                "per_method": {
                    m: c["n"] - c["completed"] for m, c in self.trials_per_method.items()
                },
            },
            "alpha": ALPHA,
            "tlx": None if self.tlx is None else self.tlx.as_dict(),
            "rankings": None if self.rankings is None else self.rankings.as_dict(),
            "notes": list(self.notes),
        }
        return jsonable(doc)


def jsonable(obj: Any) -> Any:
    """A copy of ``obj`` with only JSON types: NaN/±inf → None, numpy → Python.

    Examples
    --------
    >>> jsonable({"a": float("nan"), "b": (np.int64(2), np.float64(0.5))})
    {'a': None, 'b': [2, 0.5]}
    """
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


# --- per-subject means ----------------------------------------------------------------


def study_methods(methods: Sequence[str], declared: Sequence[str] | None = None) -> tuple[str, ...]:
    """The study's methods, each once, in the study's order.

    Parameters
    ----------
    methods : sequence of str
        The methods as they appear in the data (repeats allowed).
    declared : sequence of str, optional
        An order to follow first (e.g. from ``protocol.json``); methods it names
        that are absent from ``methods`` are dropped.

    Returns
    -------
    tuple of str
        ``declared`` (or else :data:`METHOD_ORDER`) filtered to the present methods,
        then the remaining ones in order of first appearance.

    Examples
    --------
    >>> study_methods(["R3-RL", "R3", "C", "R3", "H"])
    ('C', 'H', 'R3', 'R3-RL')
    """
    present = list(dict.fromkeys(str(m) for m in methods))
    order = [str(m) for m in (declared if declared is not None else METHOD_ORDER)]
    first = [m for m in dict.fromkeys(order) if m in present]
    return tuple(first + [m for m in present if m not in first])


def _completed_flags(values: pd.Series) -> pd.Series:
    """``completed`` as booleans, from bools, 0/1 or true/false/yes/no text."""
    if values.dtype == bool:
        return values
    words = {"true": True, "1": True, "yes": True, "false": False, "0": False, "no": False}
    text = values.astype(str).str.strip().str.lower()
    text = text.where(~text.str.fullmatch(r"1\.0|0\.0"), text.str[0])
    bad = sorted(set(text[~text.isin(words)]))
    if bad:
        raise ValueError(f"column 'completed' must be true/false (or 1/0), got {bad[:5]}")
    return text.map(words).astype(bool)


def subject_means(trials: pd.DataFrame) -> pd.DataFrame:
    """Average each metric over a subject's trials with each method.

    ``t_trial``, ``d_total`` and ``d_overshoot`` average the completed trials only,
    ``t_collision`` every trial (:data:`COMPLETED_ONLY`); NaN values are skipped. A
    mean over no trials is NaN.

    Parameters
    ----------
    trials : pandas.DataFrame
        One row per trial with at least ``subject``, ``method``, ``completed`` and
        the four metrics [s, m, s, m]; other columns are ignored.

    Returns
    -------
    pandas.DataFrame
        One row per subject and method (sorted by subject, then method in the
        study's order) with columns ``subject, method, n_trials, n_completed`` and
        the four metrics.

    Raises
    ------
    ValueError
        If a required column is missing or ``completed`` is not boolean.
    """
    required = ("subject", "method", "completed", *METRICS)
    missing = [c for c in required if c not in trials.columns]
    if missing:
        raise ValueError(f"trials: missing column(s) {missing}; have {list(trials.columns)}")
    frame = trials.loc[:, list(required)].copy()
    frame["method"] = frame["method"].astype(str)
    frame["completed"] = _completed_flags(frame["completed"])
    for metric in METRICS:
        frame[metric] = pd.to_numeric(frame[metric], errors="coerce").astype(float)
    methods = study_methods(frame["method"])
    rows = []
    for (subject, method), group in frame.groupby(["subject", "method"], sort=False):
        done = group["completed"].to_numpy()
        row: dict[str, Any] = {
            "subject": subject,
            "method": method,
            "n_trials": len(group),
            "n_completed": int(done.sum()),
        }
        for metric in METRICS:
            values = group[metric].to_numpy()
            if COMPLETED_ONLY[metric]:
                values = values[done]
            values = values[np.isfinite(values)]
            row[metric] = float(values.mean()) if values.size else math.nan
        rows.append(row)
    columns = ["subject", "method", "n_trials", "n_completed", *METRICS]
    out = pd.DataFrame(rows, columns=columns)
    rank = {m: i for i, m in enumerate(methods)}
    out["_rank"] = out["method"].map(rank)
    out = out.sort_values(["subject", "_rank"], kind="stable").drop(columns="_rank")
    return out.reset_index(drop=True)


# --- the tests --------------------------------------------------------------------------


def _wide(
    data: pd.DataFrame, dv: str, levels: Sequence[str], subject: str, within: str
) -> tuple[pd.DataFrame, list[str]]:
    """Subjects × levels table of ``dv`` over complete cases, and notes on what was cut."""
    notes = []
    frame = data.loc[:, [subject, within, dv]].copy()
    frame[within] = frame[within].astype(str)
    frame[dv] = pd.to_numeric(frame[dv], errors="coerce").astype(float)
    frame = frame[frame[within].isin(list(levels))]
    table = frame.pivot_table(index=subject, columns=within, values=dv, aggfunc="mean", sort=False)
    absent = [m for m in levels if m not in table.columns]
    if absent:
        notes.append(f"method(s) {', '.join(absent)} absent")
    present = [m for m in levels if m in table.columns]
    table = table.reindex(columns=present)
    # Subjects seen with any level but lacking a value for one are left out.
    everyone = data.loc[data[within].astype(str).isin(present), subject].unique()
    table = table.reindex(index=pd.Index(everyone, name=subject))
    incomplete = table.index[table.isna().any(axis=1)]
    if len(incomplete):
        who = ", ".join(str(s) for s in incomplete[:10]) + (" …" if len(incomplete) > 10 else "")
        notes.append(
            f"{len(incomplete)} subject(s) without a value for every method left out: {who}"
        )
        table = table.drop(index=incomplete)
    return table, notes


def _join(notes: Sequence[str]) -> str | None:
    return "; ".join(notes) if notes else None


def _nan_anova(methods, n, notes, *, df=True, ss=(math.nan, math.nan)) -> Anova:
    k = len(methods)
    df1 = float(k - 1) if df and k >= 2 else math.nan
    df2 = float((k - 1) * (n - 1)) if df and k >= 2 and n >= 2 else math.nan
    nan = math.nan
    return Anova(tuple(methods), n, nan, df1, df2, nan, nan, nan, *ss, note=_join(notes))


def rm_anova(
    data: pd.DataFrame,
    dv: str,
    levels: Sequence[str],
    *,
    subject: str = "subject",
    within: str = "method",
) -> Anova:
    """One-way repeated-measures ANOVA of ``dv`` over ``levels`` of ``within``.

    Uses ``pingouin.rm_anova(..., correction=True)`` on the complete cases (the
    subjects with a value for every level), after checks that keep degenerate data
    from producing nonsense.

    Parameters
    ----------
    data : pandas.DataFrame
        Long format: one row per subject and level (repeats are averaged).
    dv : str
        The column to analyse.
    levels : sequence of str
        The levels of ``within`` to compare, in order; absent ones are dropped.
    subject, within : str
        Column names of the subject and of the within factor.

    Returns
    -------
    Anova
        NaN statistics with a ``note`` when there are fewer than 2 levels or 2
        complete subjects, when ``dv`` has no variance at all, or when the residual
        has none (the F ratio is undefined).

    Notes
    -----
    With ``n`` subjects and ``k`` levels, ``SS_method = n Σ_j (ȳ_j − ȳ)²``,
    ``SS_subject = k Σ_i (ȳ_i − ȳ)²``, ``SS_error = SS_total − SS_method −
    SS_subject``, ``F = (SS_method / (k − 1)) / (SS_error / ((k − 1)(n − 1)))``.
    The Greenhouse–Geisser ``ε = tr(S̃)² / ((k − 1) tr(S̃²))`` with ``S̃`` the
    double-centred covariance matrix of the levels; the corrected p uses
    ``ε (k − 1)`` and ``ε (k − 1)(n − 1)`` degrees of freedom.
    """
    table, notes = _wide(data, dv, levels, subject, within)
    methods = tuple(table.columns)
    n, k = table.shape
    if k < 2:
        return _nan_anova(methods, n, [*notes, f"needs at least 2 methods, got {k}"], df=k >= 2)
    if n < 2:
        notes.append(f"needs at least 2 subjects with every method, got {n}")
        return _nan_anova(methods, n, notes)
    y = table.to_numpy(dtype=float)
    grand = y.mean()
    ss_total = float(((y - grand) ** 2).sum())
    ss_method = float(n * ((y.mean(axis=0) - grand) ** 2).sum())
    ss_subject = float(k * ((y.mean(axis=1) - grand) ** 2).sum())
    ss_error = max(ss_total - ss_method - ss_subject, 0.0)
    scale = max(1.0, float(np.abs(y).max()) ** 2)
    if ss_total <= 1e-24 * scale * y.size:
        notes.append(f"no variance: every value is {grand:.6g}; F undefined")
        return _nan_anova(methods, n, notes, ss=(ss_method, ss_error))
    if ss_error <= 1e-12 * ss_total:
        notes.append("no residual variance (each method shifts every subject equally); F undefined")
        return _nan_anova(methods, n, notes, ss=(ss_method, ss_error))

    import pingouin as pg

    long = table.reset_index().melt(id_vars=subject, var_name=within, value_name=dv)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # pingouin's own 0/0 checks
        warnings.simplefilter("ignore", DeprecationWarning)  # pingouin on pandas 3
        warnings.simplefilter("ignore", FutureWarning)
        try:
            res = pg.rm_anova(data=long, dv=dv, within=within, subject=subject, correction=True)
        except ZeroDivisionError:  # pingouin's Mauchly test with too few subjects
            res = None
    if res is None:
        notes.append(f"{n} subjects: too few for Mauchly's test; F and ε from the formulas")
        return _anova_by_formula(methods, y, ss_method, ss_error, notes)
    row = res.iloc[0]
    p = float(row["p_unc"])
    eps = float(row["eps"]) if "eps" in row else 1.0
    p_gg = float(row["p_GG_corr"]) if "p_GG_corr" in row else p
    return Anova(
        methods=methods,
        n_subjects=n,
        F=float(row["F"]),
        df1=float(row["ddof1"]),
        df2=float(row["ddof2"]),
        p=p,
        eps_gg=eps,
        p_gg=p_gg,
        ss_method=ss_method,
        ss_error=ss_error,
        note=_join(notes),
    )


def _anova_by_formula(methods, y: np.ndarray, ss_method: float, ss_error: float, notes) -> Anova:
    """The one-way rANOVA of ``y`` (subjects × levels) by the formulas of
    :func:`rm_anova`'s notes, for the designs pingouin cannot test for sphericity."""
    from scipy import stats as st

    n, k = y.shape
    df1, df2 = k - 1.0, (k - 1.0) * (n - 1.0)
    F = (ss_method / df1) / (ss_error / df2)
    s = np.cov(y, rowvar=False)
    s = s - s.mean(axis=0) - s.mean(axis=1)[:, None] + s.mean()  # double-centred
    eps = float(np.trace(s) ** 2 / ((k - 1) * np.trace(s @ s)))
    eps = min(max(eps, 1.0 / (k - 1)), 1.0)
    return Anova(
        methods=methods,
        n_subjects=n,
        F=float(F),
        df1=df1,
        df2=df2,
        p=float(st.f.sf(F, df1, df2)),
        eps_gg=eps,
        p_gg=float(st.f.sf(F, eps * df1, eps * df2)),
        ss_method=ss_method,
        ss_error=ss_error,
        note=_join(notes),
    )


def tukey_rm(
    data: pd.DataFrame,
    dv: str,
    levels: Sequence[str],
    *,
    subject: str = "subject",
    within: str = "method",
    alpha: float = ALPHA,
) -> tuple[TukeyPair, ...]:
    """Tukey's pairwise comparisons of a within-subject factor, as MATLAB's multcompare.

    For each pair ``(a, b)`` of levels (``a`` first in ``levels``), over the complete
    cases (the same subjects :func:`rm_anova` tests):

    - ``d_i = y_ia − y_ib``, ``diff = mean(d) = mean(a) − mean(b)``;
    - ``se = sd(d) / √n`` (sample sd), ``df = n − 1``;
    - ``q = |diff| / se · √2`` and ``p = P(Q_{k, df} > q)``, the studentized range
      distribution with ``k = len(levels present)`` (``scipy.stats.studentized_range``);
    - the simultaneous interval ``diff ± q_{1−α; k, df} / √2 · se``;
    - significant when ``p < alpha``.

    Parameters
    ----------
    data, dv, levels, subject, within
        As for :func:`rm_anova`.
    alpha : float
        Significance level.

    Returns
    -------
    tuple of TukeyPair
        ``k (k − 1) / 2`` pairs in order (C–H, C–R1, …); NaN with a note when there
        are fewer than 2 subjects or the paired differences are all equal (se = 0).

    Notes
    -----
    MATLAB's ``multcompare(rm, 'method')`` on a ``fitrm`` model without between-
    subject factors estimates each difference's variance from the paired
    differences, with the model's error degrees of freedom ``n − 1``, and applies the
    Tukey–Kramer critical value for ``k`` means. With ``k = 2`` the p-value equals the
    paired t-test's.
    """
    from scipy import stats

    table, notes = _wide(data, dv, levels, subject, within)
    methods = list(table.columns)
    n, k = table.shape
    df = float(n - 1)
    crit = math.nan
    if n >= 2 and k >= 2:
        crit = float(stats.studentized_range.ppf(1 - alpha, k, df))
    pairs = []
    for i, a in enumerate(methods):
        for b in methods[i + 1 :]:
            d = (table[a] - table[b]).to_numpy(dtype=float)
            pair_notes = list(notes)
            diff = float(d.mean()) if n else math.nan
            se = q = p = lo = hi = d_z = math.nan
            if n < 2:
                pair_notes.append(f"needs at least 2 subjects with every method, got {n}")
            else:
                se = float(d.std(ddof=1) / math.sqrt(n))
                if se <= 1e-12 * max(1.0, abs(diff)):
                    pair_notes.append(
                        f"the paired differences are all equal ({diff:.6g}); se = 0, q undefined"
                    )
                    se = 0.0
                else:
                    q = abs(diff) / se * math.sqrt(2.0)
                    p = float(np.clip(stats.studentized_range.sf(q, k, df), 0.0, 1.0))
                    half = crit / math.sqrt(2.0) * se
                    lo, hi = diff - half, diff + half
                    d_z = diff / float(d.std(ddof=1))
            pairs.append(
                TukeyPair(
                    a=a,
                    b=b,
                    diff=diff,
                    se=se,
                    q=q,
                    df=df if n >= 2 else math.nan,
                    p=p,
                    ci_low=lo,
                    ci_high=hi,
                    significant=bool(np.isfinite(p) and p < alpha),
                    note=_join(pair_notes),
                    d_z=d_z,
                )
            )
    return tuple(pairs)


def paired_ttest(
    data: pd.DataFrame,
    dv: str,
    a: str,
    b: str,
    *,
    subject: str = "subject",
    within: str = "method",
) -> TTest:
    """Paired Student's t-test of ``dv`` between levels ``a`` and ``b``.

    Parameters
    ----------
    data, dv, subject, within
        As for :func:`rm_anova`.
    a, b : str
        The two levels; the statistic is for ``a − b``.

    Returns
    -------
    TTest
        ``scipy.stats.ttest_rel`` over the subjects with both levels; NaN with a
        note when a level is absent, fewer than 2 subjects have both, or the
        differences are all equal (e.g. both zero for every subject).
    """
    from scipy import stats

    table, notes = _wide(data, dv, [a, b], subject, within)
    n = len(table)
    if a not in table.columns or b not in table.columns:
        return TTest(a, b, 0, math.nan, math.nan, math.nan, math.nan, note=_join(notes))
    d = (table[a] - table[b]).to_numpy(dtype=float)
    mean_diff = float(d.mean()) if n else math.nan
    if n < 2:
        notes.append(f"needs at least 2 subjects with both {a} and {b}, got {n}")
        return TTest(a, b, n, mean_diff, math.nan, math.nan, math.nan, note=_join(notes))
    if d.std(ddof=1) <= 1e-12 * max(1.0, abs(mean_diff)):
        what = "identical" if abs(mean_diff) <= 1e-12 else f"all {mean_diff:.6g}"
        notes.append(f"the differences {a} − {b} are {what} for every subject; t undefined")
        return TTest(a, b, n, mean_diff, math.nan, float(n - 1), math.nan, note=_join(notes))
    res = stats.ttest_rel(table[a].to_numpy(float), table[b].to_numpy(float))
    d_z = mean_diff / float(d.std(ddof=1))
    return TTest(
        a,
        b,
        n,
        mean_diff,
        float(res.statistic),
        float(n - 1),
        float(res.pvalue),
        _join(notes),
        d_z=d_z,
    )


# --- per-metric summary ---------------------------------------------------------------------


def _describe(
    means: pd.DataFrame, dv: str, methods: Sequence[str]
) -> tuple[dict, dict, dict, dict, dict]:
    mean, sd, median, n, positive = {}, {}, {}, {}, {}
    for m in methods:
        values = means.loc[means["method"] == m, dv].to_numpy(dtype=float)
        values = values[np.isfinite(values)]
        n[m] = int(values.size)
        mean[m] = float(values.mean()) if values.size else math.nan
        sd[m] = float(values.std(ddof=1)) if values.size >= 2 else math.nan
        median[m] = float(np.median(values)) if values.size else math.nan
        positive[m] = int((values > 0).sum())
    return mean, sd, median, n, positive


def _metric_stats(means: pd.DataFrame, metric: str, methods: tuple[str, ...]) -> MetricStats:
    mean, sd, median, n, positive = _describe(means, metric, methods)
    notes: list[str] = []
    anova, tukey, ttest = None, (), None
    if metric == "t_collision":
        a, b = _TTEST_PAIR
        absent = [m for m in _TTEST_PAIR if m not in methods]
        if absent:
            note = f"paired t-test {a} vs {b} needs both; {', '.join(absent)} absent"
            ttest = TTest(a, b, 0, math.nan, math.nan, math.nan, math.nan, note=note)
        else:
            ttest = paired_ttest(means, metric, a, b)
        others = [m for m in methods if m not in _TTEST_PAIR]
        if others:
            notes.append(
                f"only {a} vs {b} is tested (the paper expects zero contact from the "
                f"others); other methods with nonzero contact: "
                + (", ".join(m for m in others if positive[m] > 0) or "none")
            )
    else:
        levels = methods
        if metric == "d_overshoot":
            levels = tuple(m for m in methods if m in OVERSHOOT_METHODS)
            missing = [m for m in OVERSHOOT_METHODS if m not in methods]
            notes.append(
                "rANOVA over "
                + (", ".join(levels) if levels else "no method")
                + " only (C and H saturate at zero in the paper)"
                + (f"; {', '.join(missing)} absent" if missing else "")
            )
        anova = rm_anova(means, metric, levels)
        tukey = tukey_rm(means, metric, levels)
    return MetricStats(
        metric=metric,
        means=mean,
        sds=sd,
        medians=median,
        n=n,
        n_positive=positive,
        anova=anova,
        tukey=tukey,
        ttest=ttest,
        completed_only=COMPLETED_ONLY[metric],
        notes=tuple(notes),
    )


# --- questionnaires ---------------------------------------------------------------------


def tlx_summary(tlx: pd.DataFrame, methods: Sequence[str] | None = None) -> TlxSummary:
    """Summarise NASA-TLX ratings per method, with an rANOVA on raw TLX.

    Parameters
    ----------
    tlx : pandas.DataFrame
        One row per subject and method block: ``subject, method`` and the six
        subscales of :data:`TLX_SCALES` (0–100). Repeated ratings of a method by a
        subject are averaged.
    methods : sequence of str, optional
        The study's methods in order; methods only in ``tlx`` follow.

    Returns
    -------
    TlxSummary

    Raises
    ------
    ValueError
        If a column is missing.
    """
    missing = [c for c in ("subject", "method", *TLX_SCALES) if c not in tlx.columns]
    if missing:
        raise ValueError(f"tlx: missing column(s) {missing}; have {list(tlx.columns)}")
    frame = tlx.loc[:, ["subject", "method", *TLX_SCALES]].copy()
    frame["method"] = frame["method"].astype(str)
    for scale in TLX_SCALES:
        frame[scale] = pd.to_numeric(frame[scale], errors="coerce").astype(float)
    notes = []
    values = frame[list(TLX_SCALES)].to_numpy()
    outside = int(((values < 0) | (values > 100)).sum())
    if outside:
        notes.append(f"{outside} rating(s) outside 0–100")
    frame["raw"] = frame[list(TLX_SCALES)].mean(axis=1, skipna=False)
    per_subject = frame.groupby(["subject", "method"], sort=False, as_index=False).mean()
    order = study_methods(per_subject["method"], methods)
    scales = (*TLX_SCALES, "raw")
    means: dict[str, dict[str, float]] = {}
    sds: dict[str, dict[str, float]] = {}
    n: dict[str, int] = {}
    for m in order:
        rows = per_subject[per_subject["method"] == m]
        n[m] = len(rows)
        means[m] = {s: float(rows[s].mean()) if len(rows) else math.nan for s in scales}
        sds[m] = {s: float(rows[s].std(ddof=1)) if len(rows) >= 2 else math.nan for s in scales}
    ranked = {s: _rank_tests(per_subject, s, order) for s in scales}
    return TlxSummary(
        methods=order,
        scales=scales,
        means=means,
        sds=sds,
        n=n,
        per_subject=per_subject,
        anova=rm_anova(per_subject, "raw", order),
        tukey=tukey_rm(per_subject, "raw", order),
        notes=tuple(notes),
        friedman={s: f for s, (f, _) in ranked.items()},
        wilcoxon={s: pairs for s, (_, pairs) in ranked.items()},
    )


def _rank_tests(
    data: pd.DataFrame, dv: str, levels: Sequence[str]
) -> tuple[Friedman, tuple[WilcoxonPair, ...]]:
    """Friedman's test of ``dv`` over ``levels`` and the Wilcoxon pairs that follow it up,
    on the same complete cases (:mod:`vsrc.analysis.nonparametric`)."""
    table, notes = _wide(data, dv, levels, "subject", "method")
    return friedman(table, notes), wilcoxon_pairs(table, notes)


def ranking_summary(rankings: pd.DataFrame, methods: Sequence[str] | None = None) -> RankingSummary:
    """Count, per question, how many subjects gave each rank to each method.

    Parameters
    ----------
    rankings : pandas.DataFrame
        ``subject, question, method, rank`` with rank 1 … k (1 = first choice).
    methods : sequence of str, optional
        The study's methods in order; methods only in ``rankings`` follow.

    Returns
    -------
    RankingSummary
        Ranks that are not whole numbers ≥ 1 are left out, with a note.

    Raises
    ------
    ValueError
        If a column is missing.
    """
    missing = [c for c in ("subject", "question", "method", "rank") if c not in rankings.columns]
    if missing:
        raise ValueError(f"rankings: missing column(s) {missing}; have {list(rankings.columns)}")
    frame = rankings.loc[:, ["subject", "question", "method", "rank"]].copy()
    frame["method"] = frame["method"].astype(str)
    frame["question"] = frame["question"].astype(str)
    rank = pd.to_numeric(frame["rank"], errors="coerce")
    ok = rank.notna() & (rank >= 1) & (rank == np.floor(rank))
    notes = []
    if not ok.all():
        notes.append(f"{int((~ok).sum())} ranking(s) not a whole number >= 1 left out")
    frame = frame[ok].assign(rank=rank[ok].astype(int))
    order = study_methods(frame["method"], methods)
    questions = study_methods(frame["question"], RANKING_QUESTIONS)
    n_ranks = max(len(order), int(frame["rank"].max()) if len(frame) else 0)
    counts: dict[str, dict[str, list[int]]] = {}
    mean_rank: dict[str, dict[str, float]] = {}
    n_subjects: dict[str, int] = {}
    for question in questions:
        rows = frame[frame["question"] == question]
        n_subjects[question] = int(rows["subject"].nunique())
        counts[question] = {}
        mean_rank[question] = {}
        for m in order:
            r = rows.loc[rows["method"] == m, "rank"].to_numpy()
            counts[question][m] = [int((r == k).sum()) for k in range(1, n_ranks + 1)]
            mean_rank[question][m] = float(r.mean()) if r.size else math.nan
    ranked = {q: _rank_tests(frame[frame["question"] == q], "rank", order) for q in questions}
    return RankingSummary(
        questions=questions,
        methods=order,
        n_ranks=n_ranks,
        counts=counts,
        mean_rank=mean_rank,
        n_subjects=n_subjects,
        notes=tuple(notes),
        friedman={q: f for q, (f, _) in ranked.items()},
        wilcoxon={q: pairs for q, (_, pairs) in ranked.items()},
        per_subject=frame.reset_index(drop=True),
    )


# --- the whole study ---------------------------------------------------------------------


def study_stats(
    trials: pd.DataFrame,
    *,
    tlx: pd.DataFrame | None = None,
    rankings: pd.DataFrame | None = None,
    methods: Sequence[str] | None = None,
    metrics: Sequence[str] = METRICS,
) -> StudyStats:
    """Analyse a study as the paper does (docs/method.md §11).

    Parameters
    ----------
    trials : pandas.DataFrame
        One row per trial (see :func:`subject_means`).
    tlx, rankings : pandas.DataFrame, optional
        The questionnaires (see :func:`tlx_summary`, :func:`ranking_summary`).
    methods : sequence of str, optional
        The methods' order (e.g. from ``protocol.json``); default
        :data:`METHOD_ORDER` then others in order of appearance.
    metrics : sequence of str
        The metrics of :data:`METRICS` to test (default: all; each metric's tests use
        only its own column). A power analysis asks for the one its finding needs
        (:mod:`vsrc.analysis.power`): Tukey's test costs ~0.5 s a metric.

    Returns
    -------
    StudyStats
        ``to_dict()`` gives the ``stats.json`` document.
    """
    means = subject_means(trials)
    order = study_methods(trials["method"].astype(str), methods)
    done = _completed_flags(trials["completed"])
    per_method = {
        m: {
            "n": int((trials["method"].astype(str) == m).sum()),
            "completed": int((done & (trials["method"].astype(str) == m)).sum()),
        }
        for m in order
    }
    notes = []
    n_subjects = int(trials["subject"].nunique())
    if n_subjects < 2:
        notes.append(f"only {n_subjects} subject(s): no test can be computed")
    incomplete = int(len(trials) - done.sum())
    if incomplete:
        notes.append(
            f"{incomplete} of {len(trials)} trial(s) incomplete: not in the t_trial, d_total "
            "and d_overshoot means (see incomplete_trials)"
        )
    unknown = [m for m in metrics if m not in METRICS]
    if unknown:
        raise ValueError(f"metrics: unknown {unknown}; known: {', '.join(METRICS)}")
    tested = {metric: _metric_stats(means, metric, order) for metric in metrics}
    return StudyStats(
        n_subjects=n_subjects,
        methods=order,
        n_trials=len(trials),
        n_completed=int(done.sum()),
        trials_per_method=per_method,
        subject_means=means,
        metrics=tested,
        tlx=None if tlx is None else tlx_summary(tlx, order),
        rankings=None if rankings is None else ranking_summary(rankings, order),
        notes=tuple(notes),
    )


# --- rate-limited methods and the exit overshoot ------------------------------------------


def rate_limited_pairs(methods: Sequence[str]) -> list[tuple[str, str]]:
    """Every ``(X, X-RL)`` with both present, in the order of ``X`` in ``methods``.

    Examples
    --------
    >>> rate_limited_pairs(["C", "R1", "R3", "R3-RL", "R1-RL", "R2-RL"])
    [('R1', 'R1-RL'), ('R3', 'R3-RL')]
    """
    present = set(methods)
    return [(m, f"{m}-RL") for m in methods if f"{m}-RL" in present]


def rate_limited_tests(
    subject_means: pd.DataFrame, pairs: Sequence[tuple[str, str]]
) -> dict[str, dict[str, dict]]:
    """A paired t-test over subjects of X-RL against X, per pair and metric.

    Tukey's comparisons answer for every pair of methods at once; this is the direct
    test of the one question a rate-limited method asks (the change it makes to its
    own law), and the only one for ``d_overshoot``, which Tukey leaves out.

    Returns
    -------
    dict
        ``{"X-RL": {metric: {"n", "mean_x", "mean_rl", "t", "p", "d_z"}}}`` over the
        subjects with both methods (``d_z``: Cohen's d_z of ``X-RL − X``, the mean
        paired difference over its sd); ``t``, ``p`` and ``d_z`` are None when every
        paired difference is the same (e.g. no overshoot under either).

    Examples
    --------
    >>> means = pd.DataFrame({"subject": [1, 1, 2, 2, 3, 3],
    ...                       "method": ["R1", "R1-RL"] * 3,
    ...                       "t_trial": [20.0, 21.0, 22.0, 22.5, 21.0, 22.5],
    ...                       "d_total": 25.0, "d_overshoot": 0.0})
    >>> r = rate_limited_tests(means, [("R1", "R1-RL")])["R1-RL"]
    >>> r["t_trial"]["mean_rl"], round(r["t_trial"]["p"], 4), r["d_overshoot"]["p"]
    (22.0, 0.0742, None)
    """
    from scipy import stats as sps

    out: dict[str, dict[str, dict]] = {}
    for base, limited in pairs:
        x = subject_means[subject_means["method"] == base].set_index("subject")
        y = subject_means[subject_means["method"] == limited].set_index("subject")
        both = x.index.intersection(y.index)
        tests = {}
        for metric in ("t_trial", "d_total", "d_overshoot"):
            a = x.loc[both, metric].to_numpy(dtype=float)
            b = y.loc[both, metric].to_numpy(dtype=float)
            ok = np.isfinite(a) & np.isfinite(b)
            a, b = a[ok], b[ok]
            t = p = d_z = None
            if len(a) > 1 and np.ptp(b - a) > 0:
                res = sps.ttest_rel(b, a)
                t, p = float(res.statistic), float(res.pvalue)
                d_z = float((b - a).mean() / (b - a).std(ddof=1))
            tests[metric] = {
                "n": int(len(a)),
                "mean_x": float(a.mean()) if len(a) else None,
                "mean_rl": float(b.mean()) if len(b) else None,
                "t": t,
                "p": p,
                "d_z": d_z,
            }
        out[limited] = tests
    return out


def overshoot_share(trials: pd.DataFrame, methods: Sequence[str]) -> dict[str, float]:
    """The share of each method's completed trials that overshot the last target.

    Parameters
    ----------
    trials : pandas.DataFrame
        One row per trial with ``method``, ``completed`` and ``d_overshoot`` [m].
    methods : sequence of str
        The order of the result; methods without a completed trial are left out.

    Returns
    -------
    dict of str to float
        ``{method: share in [0, 1] of its completed trials with d_overshoot > 0}``.

    Examples
    --------
    >>> trials = pd.DataFrame({"method": ["R3", "R3", "R3", "C"],
    ...                        "completed": [True, True, False, False],
    ...                        "d_overshoot": [0.0, 0.4, 0.9, 0.0]})
    >>> overshoot_share(trials, ["C", "R3"])
    {'R3': 0.5}
    """
    done = trials[_completed_flags(trials["completed"])]
    return {
        m: float((done.loc[done["method"] == m, "d_overshoot"] > 0).mean())
        for m in methods
        if (done["method"] == m).any()
    }


# --- further metrics (vsrc.analysis.comparison) ----------------------------------------------


def metric_stats(
    means: pd.DataFrame,
    metric: str,
    methods: Sequence[str],
    *,
    completed_only: bool = False,
    notes: Sequence[str] = (),
) -> MetricStats:
    """A metric beyond the paper's four, analysed like ``t_trial``: the subject means'
    mean, sd, median, n and n_positive per method, the rANOVA and Tukey's pairs over
    every method of ``methods``.

    Parameters
    ----------
    means : pandas.DataFrame
        One row per subject and method, columns ``subject``, ``method`` and ``metric``.
    metric : str
    methods : sequence of str
    completed_only : bool
        Recorded in the result: whether the means used completed trials only.
    notes : sequence of str
    """
    methods = tuple(methods)
    mean, sd, median, n, positive = _describe(means, metric, methods)
    return MetricStats(
        metric=metric,
        means=mean,
        sds=sd,
        medians=median,
        n=n,
        n_positive=positive,
        anova=rm_anova(means, metric, methods),
        tukey=tuple(tukey_rm(means, metric, methods)),
        completed_only=completed_only,
        notes=tuple(notes),
    )
