"""Rank tests for ordinal answers: Friedman with Kendall's W, Wilcoxon signed-rank pairs.

The rankings (1 = first choice) and the NASA-TLX ratings (0–100 in steps of 5) are
ordinal: their differences have no fixed size, so the report tests them by ranks
beside the paper's rANOVA on raw TLX (docs/report.md). Pure computation on a
subjects × methods table of complete cases (:func:`vsrc.analysis.stats.ranking_summary`
and :func:`~vsrc.analysis.stats.tlx_summary` build it); nothing raises on degenerate
data: a test that cannot be computed is NaN with a ``note``.

- :func:`friedman` — Friedman's test over the methods, tie-corrected, with Kendall's
  coefficient of concordance ``W``.
- :func:`wilcoxon_pairs` — Wilcoxon's signed-rank test for every pair of methods,
  with the matched-pairs rank-biserial correlation ``r`` and Holm-corrected p-values.
- :func:`holm` — Holm's step-down correction of a family of p-values.

Examples
--------
>>> import pandas as pd
>>> table = pd.DataFrame({"C": [1, 1, 2, 1], "H": [2, 3, 1, 2], "R3": [3, 2, 3, 3]})
>>> f = friedman(table)
>>> (f.n_subjects, round(f.chi2, 3), round(f.kendall_w, 3))
(4, 4.5, 0.562)
>>> [round(p, 3) for p in holm([0.01, 0.04, 0.03])]
[0.03, 0.06, 0.06]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["ALPHA", "Friedman", "WilcoxonPair", "friedman", "holm", "wilcoxon_pairs"]

ALPHA: float = 0.05
"""Significance level (the paper's α; :data:`vsrc.analysis.stats.ALPHA` is this one)."""

_EXACT_MAX = 50
"""Most nonzero differences for the exact null distribution of Wilcoxon's T (no ties)."""
_ENUMERATE_MAX = 13
"""Most pairs for the exact permutation distribution with ties or zeros (2¹³ sign flips)."""


@dataclass(frozen=True)
class Friedman:
    """Friedman's rank test of the methods over subjects (complete cases).

    Attributes
    ----------
    methods : tuple of str
        The levels compared.
    n_subjects : int
        Subjects with a value for every level (the rows ranked).
    chi2, df, p : float
        The tie-corrected statistic ``χ²_F``, its degrees of freedom ``k − 1`` and
        the p-value from the χ² distribution.
    kendall_w : float
        Kendall's coefficient of concordance, ``W = χ²_F / (n (k − 1))`` in [0, 1]:
        0 when the methods' rank sums are equal, 1 when every subject orders them
        the same way.
    note : str or None
        Why something is NaN or who was left out.
    """

    methods: tuple[str, ...]
    n_subjects: int
    chi2: float
    df: float
    p: float
    kendall_w: float
    note: str | None = None

    @property
    def significant(self) -> bool:
        """Whether p is below :data:`ALPHA` (False when NaN)."""
        return bool(np.isfinite(self.p) and self.p < ALPHA)

    def as_dict(self) -> dict[str, Any]:
        return {
            "chi2": self.chi2,
            "df": self.df,
            "p": self.p,
            "significant": self.significant,
            "kendall_w": self.kendall_w,
            "methods": list(self.methods),
            "n_subjects": self.n_subjects,
            "note": self.note,
        }


@dataclass(frozen=True)
class WilcoxonPair:
    """Wilcoxon's signed-rank test of one pair of methods, over the same subjects.

    Attributes
    ----------
    a, b : str
        The methods; differences are ``a − b``.
    n_subjects : int
        Subjects with both values.
    n_nonzero : int
        Of them, those with ``a ≠ b`` (the ones ranked: zero differences are dropped,
        Wilcoxon's own rule).
    median_diff : float
        Median of ``a − b`` over the ``n_subjects``.
    rank_sum_pos, rank_sum_neg : float
        ``R+`` and ``R−``: the sums of the ranks of ``|a − b|`` (ties averaged) of the
        positive and of the negative differences.
    T : float
        Wilcoxon's statistic ``min(R+, R−)`` (two-sided).
    p : float
        Two-sided p-value (see ``method``).
    p_holm : float
        ``p`` after Holm's correction over every pair of the same test (:func:`holm`).
    rank_biserial : float
        The matched-pairs rank-biserial correlation ``r = (R+ − R−) / (R+ + R−)`` in
        [−1, 1]: the share of the ranked pairs where ``a > b`` minus the share where
        ``a < b``, weighted by rank (Kerby 2014). Positive when ``a`` is higher.
    method : str
        How ``p`` was computed: ``"exact"`` (the null distribution of T; no ties or
        zeros, at most 50 pairs), ``"exact (permutation)"`` (every sign flip of the
        differences, with ties or zeros, at most 13 subjects) or ``"normal"`` (the
        normal approximation with the tie correction, no continuity correction).
    significant : bool
        ``p_holm < α``.
    note : str or None
    """

    a: str
    b: str
    n_subjects: int
    n_nonzero: int
    median_diff: float
    rank_sum_pos: float
    rank_sum_neg: float
    T: float
    p: float
    p_holm: float
    rank_biserial: float
    method: str
    significant: bool
    note: str | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "a": self.a,
            "b": self.b,
            "n_subjects": self.n_subjects,
            "n_nonzero": self.n_nonzero,
            "median_diff": self.median_diff,
            "T": self.T,
            "rank_sum_pos": self.rank_sum_pos,
            "rank_sum_neg": self.rank_sum_neg,
            "p": self.p,
            "p_holm": self.p_holm,
            "significant": self.significant,
            "rank_biserial": self.rank_biserial,
            "method": self.method,
            "note": self.note,
        }


def _join(notes: Sequence[str]) -> str | None:
    return "; ".join(notes) if notes else None


def friedman(table: pd.DataFrame, notes: Sequence[str] = ()) -> Friedman:
    """Friedman's test of the columns of ``table`` (rows: subjects, complete cases).

    Parameters
    ----------
    table : pandas.DataFrame
        One row per subject, one column per method, no missing values.
    notes : sequence of str
        Notes to carry (e.g. who was left out of ``table``).

    Returns
    -------
    Friedman
        NaN with a note for fewer than 2 methods or 2 subjects, or when every
        subject gives every method the same value (nothing to rank).

    Notes
    -----
    Each row is ranked 1 … k (ties get their average rank); with ``R_j`` the rank
    sum of method ``j`` and ``t`` the sizes of the groups of tied values in a row,

    ``χ²_F = [12 / (n k (k + 1)) Σ_j R_j² − 3 n (k + 1)] / [1 − Σ (t³ − t) / (n (k³ − k))]``

    on ``k − 1`` degrees of freedom (as ``scipy.stats.friedmanchisquare``), and
    Kendall's ``W = χ²_F / (n (k − 1))`` (as ``pingouin.friedman``).
    """
    from scipy import stats

    methods = tuple(str(c) for c in table.columns)
    n, k = table.shape
    notes = list(notes)
    nan = math.nan
    if k < 2:
        notes.append(f"needs at least 2 methods, got {k}")
        return Friedman(methods, n, nan, nan, nan, nan, _join(notes))
    if n < 2:
        notes.append(f"needs at least 2 subjects with every method, got {n}")
        return Friedman(methods, n, nan, float(k - 1), nan, nan, _join(notes))
    y = table.to_numpy(dtype=float)
    ranks = stats.rankdata(y, axis=1)
    r = ranks.sum(axis=0)
    ties = 0.0
    for row in y:
        _, counts = np.unique(row, return_counts=True)
        ties += float((counts**3 - counts).sum())
    correction = 1.0 - ties / (n * (k**3 - k))
    if correction <= 1e-12:
        notes.append("every subject gives every method the same value: nothing to rank")
        return Friedman(methods, n, nan, float(k - 1), nan, nan, _join(notes))
    chi2 = (12.0 / (n * k * (k + 1)) * float((r**2).sum()) - 3.0 * n * (k + 1)) / correction
    chi2 = max(chi2, 0.0)
    p = float(stats.chi2.sf(chi2, k - 1))
    w = chi2 / (n * (k - 1))
    return Friedman(methods, n, float(chi2), float(k - 1), p, float(w), _join(notes))


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down correction of a family of p-values (NaN ones stay NaN and do
    not count in the family's size).

    With the ``m`` finite p-values in ascending order ``p_(1) ≤ … ≤ p_(m)``, the
    adjusted ``p̃_(i) = max_{j ≤ i} min(1, (m − j + 1) p_(j))``; each is returned in
    the input's place. Rejecting ``p̃ < α`` controls the family-wise error at α.

    Examples
    --------
    >>> holm([0.01, float("nan"), 0.02, 0.5])
    [0.03, nan, 0.04, 0.5]
    """
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.shape, np.nan)
    finite = np.flatnonzero(np.isfinite(p))
    m = finite.size
    order = finite[np.argsort(p[finite], kind="stable")]
    running = 0.0
    for i, index in enumerate(order):
        running = max(running, min(1.0, (m - i) * float(p[index])))
        out[index] = running
    return [float(x) for x in out]


def _signed_rank(a: np.ndarray, b: np.ndarray, a_name: str, b_name: str) -> dict[str, Any]:
    """One pair's Wilcoxon test before Holm's correction (a dict of WilcoxonPair fields)."""
    from scipy import stats

    d = a - b
    n = int(d.size)
    nonzero = d[d != 0]
    m = int(nonzero.size)
    nan = math.nan
    out: dict[str, Any] = {"a": a_name, "b": b_name, "n_subjects": n, "n_nonzero": m,
                           "median_diff": float(np.median(d)) if n else nan,
                           "rank_sum_pos": nan, "rank_sum_neg": nan, "T": nan, "p": nan,
                           "rank_biserial": nan, "method": "", "note": None}  # fmt: skip
    if n < 2:
        out["note"] = f"needs at least 2 subjects with both {a_name} and {b_name}, got {n}"
        return out
    if m == 0:
        out["note"] = f"{a_name} and {b_name} are equal for every subject: nothing to rank"
        return out
    ranks = stats.rankdata(np.abs(nonzero))
    r_pos, r_neg = float(ranks[nonzero > 0].sum()), float(ranks[nonzero < 0].sum())
    tied = np.unique(np.abs(nonzero)).size < m
    if not tied and m == n and m <= _EXACT_MAX:
        method, how = "exact", "exact"
    elif n <= _ENUMERATE_MAX:
        method, how = stats.PermutationMethod(), "exact (permutation)"
    else:
        method, how = "asymptotic", "normal"
    res = stats.wilcoxon(a, b, zero_method="wilcox", correction=False, method=method)
    out |= {
        "rank_sum_pos": r_pos,
        "rank_sum_neg": r_neg,
        "T": min(r_pos, r_neg),
        "p": float(np.clip(res.pvalue, 0.0, 1.0)),
        "rank_biserial": (r_pos - r_neg) / (r_pos + r_neg),
        "method": how,
    }
    return out


def wilcoxon_pairs(
    table: pd.DataFrame, notes: Sequence[str] = (), *, alpha: float = ALPHA
) -> tuple[WilcoxonPair, ...]:
    """Wilcoxon's signed-rank test for every pair of the columns of ``table``.

    Parameters
    ----------
    table : pandas.DataFrame
        One row per subject, one column per method (complete cases: the subjects of
        :func:`friedman`, so that the pairs follow up the same test).
    notes : sequence of str
        Notes to carry into every pair.
    alpha : float
        The level ``p_holm`` is judged at.

    Returns
    -------
    tuple of WilcoxonPair
        ``k (k − 1) / 2`` pairs in the columns' order (C–H, C–R1, …); ``p_holm`` is
        corrected over all of them (Holm, :func:`holm`). NaN with a note for a pair
        that is equal for every subject, or for fewer than 2 subjects.

    Notes
    -----
    ``scipy.stats.wilcoxon(a, b, zero_method="wilcox", correction=False)``: zero
    differences are dropped, the others ranked by ``|a − b|`` with ties averaged; the
    exact null distribution when there are neither ties nor zeros (at most 50 pairs),
    every sign flip when there are (at most 13 subjects), else the normal
    approximation with the tie correction. ``r = (R+ − R−) / (R+ + R−)`` over the
    same ranks (as ``pingouin.wilcoxon``'s ``RBC``).
    """
    methods = [str(c) for c in table.columns]
    rows = []
    for i, a in enumerate(methods):
        for b in methods[i + 1 :]:
            x = table[a].to_numpy(dtype=float)
            y = table[b].to_numpy(dtype=float)
            row = _signed_rank(x, y, a, b)
            row["note"] = _join([*notes, *([row["note"]] if row["note"] else [])])
            rows.append(row)
    adjusted = holm([row["p"] for row in rows])
    return tuple(
        WilcoxonPair(
            **row,
            p_holm=p,
            significant=bool(np.isfinite(p) and p < alpha),
        )
        for row, p in zip(rows, adjusted, strict=True)
    )
