"""The paper's findings as data, and a mechanical comparison of a study with them.

Each :class:`Finding` is one claim of the paper's results (§III-F "Experimental
Results", Fig. 5–6; the sources used to say §III-E, its Data Analysis) or of
docs/method.md §11's summary of them, with the rule that decides it from a study's
statistics. :func:`compare_with_paper` applies every rule to a ``stats.json``
document (or :class:`~vsrc.analysis.stats.StudyStats`) and returns one
:class:`Comparison` per finding: what the paper says, what the study shows (its
numbers), whether they agree (``yes``, ``no``, ``partly`` or ``untestable``), and,
when they do not fully agree, a sentence built from the numbers. No conclusion is
written by hand. :func:`paper_headline` counts the verdicts into one sentence, the
report's headline.

The verdicts
------------
``yes``
    The study shows the finding: a significant effect in the paper's direction
    where the paper reports one, no significant effect where it reports none.
``partly``
    A finding made of parts (pairs, methods, the leaders of a ranking) of which
    some but not all are *yes*; or a ranking whose leaders include the paper's but
    tie with others. A right-signed but non-significant difference is *no*, never
    *partly*.
``no``
    No part is *yes*: the effect is missing, not significant or reversed.
``untestable``
    The study's data cannot decide the finding: every value the finding concerns is
    zero or missing (e.g. no subject touched a wall with C or H, so the C-vs-H
    t-test has nothing to test; no subject overshot, so an overshoot rANOVA has no
    variance), a method it concerns is not in the study, the test could not be
    computed, or ``tlx.csv``/``rankings.csv`` is absent. (This replaces the former
    ``n/a``, which meant the same.) The ``count`` rule is the
    exception: all zeros there *is* a count, read as any other.

The rules
---------
``anova`` (``("max" | "min", method)``)
    The method has a significant effect, and from the method the paper names: the
    study's rANOVA has ``p_GG < α`` and ``method`` has the highest (``max``) or lowest
    (``min``) mean of the levels; a significant effect from another method is *no*.
    *untestable* when every subject's value is 0 for every level, or the rANOVA
    could not be computed. The paper's F stands beside the study's
    (:attr:`Comparison.paper_F`, :attr:`Comparison.study_F`).
``greater`` (pairs ``(hi, lo)``)
    Per pair: *yes* when ``mean(hi) − mean(lo) > 0`` and Tukey's test is significant
    (after a significant rANOVA, as in the paper); *no* otherwise (a right sign
    without significance is *no*; the explanation says which); *untestable* when
    both methods are 0 for every subject.
``similar`` (a group)
    Per pair of the group: *yes* when Tukey's test finds no significant difference;
    *untestable* when both methods are 0 for every subject (there is nothing to
    find similar).
``count`` (``(method, reading), …``)
    Per method: the number of subjects whose mean is above 0 (who overshot, for the
    overshoot findings; who touched a wall, for collision time) against the paper's
    words, read by :data:`READINGS` ("none" is 0): *yes* when it is within the
    reading's range.
``greater_mean`` (pairs)
    Per pair: *yes* when ``mean(hi) > mean(lo)`` (no test; the paper ran none);
    *untestable* when both are 0 for every subject.
``ttest_ns``
    The paired t-test C vs H is not significant (``p ≥ α``); *untestable* when C
    and H are 0 for every subject (no contact at all) or the test could not be
    computed.
``tlx_ns``
    The rANOVA on raw TLX is not significant; *untestable* without ``tlx.csv``.
``rank_most`` (question, rank, methods)
    The ``len(methods)`` methods given that rank (``-1``: the last rank) by the most
    subjects are ``methods``: *yes* for all, *partly* for some, *no* for none;
    *untestable* without the question's rankings. Used where the paper gives no
    count ("C and R3 the top two").
``rank_count`` (question, rank, method, k)
    The paper's "k of 15 gave ``method`` that rank": *yes* when the study's count is
    within the reading ``k ± 2`` of 15 (:data:`READINGS`), scaled to its subjects.

**How the paper's words are read** (:data:`READINGS`, the same everywhere): "nearly
all" is at least 13 of 15; "about half" is 5 to 10 of 15; a count "k of 15" is k ± 2
of 15 (so "three" is 1 to 5, "9 of 15" 7 to 11, "14 of 15" 12 to 15); for a study of
n subjects the bounds are scaled by n/15 (the lower rounded up, the upper down).
Significance is required only where the paper reports a test; the overshoot counts
it gives as counts are scored as counts.

**Findings that hold by construction** (:attr:`Finding.counted` False): "no
collision under R1–R3" is a property of the laws on the simulator's point mass
(docs/method.md §6), not of the operators: it is scored and shown, but set apart and
not counted in the headline.

A finding made of parts (pairs, methods) agrees *yes* when every part does,
*partly* when some but not all do, *no* when none does and some part is *no*, and
*untestable* when every part is.

Notes
-----
The paper's text says R2 took "significantly longer … than when using Method R1";
R1 is the slowest method by its own previous sentence, so this is read, as docs/method.md §11
does, as R2 > R3.

Examples
--------
>>> [f.key for f in PAPER_FINDINGS][:3]
['time_anova', 'time_R1_slowest', 'time_R2_gt_R3']
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from vsrc.analysis.stats import ALPHA, METRIC_UNITS

__all__ = [
    "PAPER_FINDINGS",
    "PAPER_METHODS",
    "PAPER_REPETITIONS",
    "PAPER_WORLDS",
    "READINGS",
    "SCORING",
    "Comparison",
    "Finding",
    "ProtocolMatch",
    "compare_with_paper",
    "no_comparison_headline",
    "paper_headline",
    "paper_protocol",
    "reading",
]

AGREES = ("yes", "no", "partly", "untestable")
"""The possible verdicts of a comparison (the former ``n/a`` is ``untestable``)."""

UNTESTABLE = "untestable"


@dataclass(frozen=True)
class Finding:
    """One finding of the paper, with the rule that checks it.

    Attributes
    ----------
    key : str
        A short identifier, e.g. ``"time_R1_slowest"``.
    metric : str
        ``t_trial``, ``d_total``, ``t_collision``, ``d_overshoot``, ``tlx`` or ``rankings``.
    claim : str
        The finding in words, e.g. ``"trial time: R1 ≫ C, H, R2, R3"``.
    paper : str
        What the paper reports, with its numbers.
    source : str
        Where: the paper's section or docs/method.md §11.
    rule : str
        One of the rules of this module's docstring.
    args : tuple
        The rule's arguments: pairs, methods, or ``(question, rank, methods)``.
    paper_F : float or None
        The paper's F statistic, for an ``anova`` finding.
    counted : bool
        False for a finding that holds by construction of the law (set apart from
        the headline's count).
    """

    key: str
    metric: str
    claim: str
    paper: str
    source: str
    rule: str
    args: tuple = ()
    paper_F: float | None = None
    counted: bool = True


READINGS: dict[str, tuple[int, int]] = {
    "none": (0, 0),
    "nearly all": (13, 15),
    "about half": (5, 10),
    "three": (1, 5),
}
"""The paper's words as ranges of subjects out of 15 (module notes); a count "k of 15"
not named here is read as ``(k − 2, k + 2)``, within 0–15."""

SCORING = "as-stated-2026-12-25"
"""The version of the scoring (``paper_headline``'s ``scoring``): each finding as the
paper states it (counts, direction, significance only where reported); before it,
the findings were scored by tests and pluralities (docs/calibration.md)."""


def reading(words: str | int, n: int) -> tuple[int, int]:
    """The range of subjects of ``n`` that the paper's ``words`` (a key of
    :data:`READINGS` or a count of 15) allows.

    >>> reading("nearly all", 15), reading("about half", 15), reading(9, 15)
    ((13, 15), (5, 10), (7, 11))
    >>> reading("three", 30)
    (2, 10)
    """
    lo, hi = READINGS[words] if isinstance(words, str) else (max(0, words - 2), min(15, words + 2))
    return math.ceil(lo * n / 15 - 1e-9), math.floor(hi * n / 15 + 1e-9)


PAPER_FINDINGS: tuple[Finding, ...] = (
    Finding(
        "time_anova", "t_trial", "trial time: the method has an effect, from R1",
        "F(4,56) = 99.82, p < 0.0001; R1 the slowest", "paper §III-F", "anova",
        ("max", "R1"), paper_F=99.82,
    ),
    Finding(
        "time_R1_slowest", "t_trial", "trial time: R1 ≫ C, H, R2, R3",
        "R1 significantly slower than the other four methods", "paper §III-F; docs/method.md §11",
        "greater", (("R1", "C"), ("R1", "H"), ("R1", "R2"), ("R1", "R3")),
    ),
    Finding(
        "time_R2_gt_R3", "t_trial", "trial time: R2 > R3",
        "R2 significantly slower than R3", "docs/method.md §11; paper §III-F, its 'R1' read as R3",
        "greater", (("R2", "R3"),),
    ),
    Finding(
        "time_R3_C_H", "t_trial", "trial time: R3 ≈ C ≈ H",
        "no significant difference between R3, C and H", "docs/method.md §11; paper §IV",
        "similar", (("C", "H", "R3"),),
    ),
    Finding(
        "distance_anova", "d_total", "total distance: the method has an effect, from R2",
        "F(4,56) = 8.52, p < 0.0001; R2 the longest", "paper §III-F", "anova",
        ("max", "R2"), paper_F=8.52,
    ),
    Finding(
        "distance_R2_longest", "d_total", "total distance: R2 > H, R1, R3",
        "R2 significantly longer than H, R1 and R3", "paper §III-F; docs/method.md §11",
        "greater", (("R2", "H"), ("R2", "R1"), ("R2", "R3")),
    ),
    Finding(
        "distance_others_similar", "d_total", "total distance: C ≈ H ≈ R1 ≈ R3",
        "no significant differences among C, H, R1 and R3", "paper §III-F",
        "similar", (("C", "H", "R1", "R3"),),
    ),
    Finding(
        "contact_zero_R", "t_collision", "collision time: zero for R1, R2, R3",
        "no collisions with R1, R2, R3 (guaranteed collision-free)",
        "paper §III-F; docs/method.md §11",
        "count", (("R1", "none"), ("R2", "none"), ("R3", "none")), counted=False,
    ),
    Finding(
        "contact_C_H", "t_collision", "collision time: C ≈ H",
        "paired t-test C vs H: no significant difference", "paper §III-F",
        "ttest_ns",
    ),
    Finding(
        "overshoot_anova", "d_overshoot",
        "overshoot (R1, R2, R3): the method has an effect, from R3",
        "F(2,28) = 26.183, p < 0.0001; R3 the least", "paper §III-F", "anova",
        ("min", "R3"), paper_F=26.183,
    ),
    Finding(
        "overshoot_R1_gt_R3", "d_overshoot", "overshoot: R1 > R3",
        "significantly less overshoot with R3 than with R1", "paper §III-F; docs/method.md §11",
        "greater", (("R1", "R3"),),
    ),
    Finding(
        "overshoot_R2_gt_R3", "d_overshoot", "overshoot: R2 nearly all, R3 about half",
        "nearly all subjects overshot with R2, about half with R3 (counts, not tested)",
        "docs/method.md §11; paper §IV",
        "count", (("R2", "nearly all"), ("R3", "about half")),
    ),
    Finding(
        "overshoot_R1_nearly_all", "d_overshoot", "overshoot: R1 nearly all",
        "nearly all subjects overshot with R1", "paper §III-F, §IV",
        "count", (("R1", "nearly all"),),
    ),
    Finding(
        "overshoot_R3_gt_C_H", "d_overshoot", "overshoot: R3 > C, H (means)",
        "about half the subjects overshot with R3, three with C and H (not tested)",
        "docs/method.md §11; paper §III-F, §IV", "greater_mean", (("R3", "C"), ("R3", "H")),
    ),
    Finding(
        "overshoot_C_H_zero", "d_overshoot", "overshoot: three with C and with H",
        "only three of 15 subjects overshot with C and H", "paper §III-F; docs/method.md §11",
        "count", (("C", "three"), ("H", "three")),
    ),
    Finding(
        "tlx_no_effect", "tlx", "NASA-TLX: no effect of the method",
        "no difference in the TLX ratings", "paper §III-F", "tlx_ns",
    ),
    Finding(
        "rank_favorite_R3", "rankings", "favourite method: R3",
        "9 of 15 chose R3 as their favourite", "paper §III-F",
        "rank_count", ("favorite", 1, "R3", 9),
    ),
    Finding(
        "rank_complex_R3", "rankings", "for a more complicated task: R3",
        "7 of 15 would choose R3 for a more complicated task", "paper §III-F",
        "rank_count", ("complex", 1, "R3", 7),
    ),
    Finding(
        "rank_quick_C_R3", "rankings", "to be quick: C and R3 the top two",
        "C and R3 the top two first choices to finish a task quickly", "paper §III-F",
        "rank_most", ("quick", 1, ("C", "R3")),
    ),
    Finding(
        "rank_quick_R1_last", "rankings", "to be quick: R1 last",
        "14 of 15 ranked R1 last to finish a task quickly", "paper §III-F",
        "rank_count", ("quick", -1, "R1", 14),
    ),
)  # fmt: skip
"""The paper's findings, in the order of its results section."""


@dataclass(frozen=True)
class Comparison:
    """One finding of the paper set against a study.

    Attributes
    ----------
    key, metric, claim, paper, source : str
        As in the :class:`Finding`.
    study : str
        What the study shows: the numbers the rule used.
    agrees : str
        One of :data:`AGREES`: ``yes``, ``no``, ``partly`` or ``untestable``.
    explanation : str
        Why it does not fully agree, built from the numbers; empty when it agrees.
    paper_F, study_F : float or None
        For an rANOVA finding (``anova``, ``tlx_ns``): the paper's F (None where it
        gives none, as for TLX) and the study's (None when not computed).
    study_p : float or None
        The study's ``p_GG`` of that rANOVA.
    counted : bool
        False for a finding that holds by construction (not in the headline's count).
    """

    key: str
    metric: str
    claim: str
    paper: str
    source: str
    study: str
    agrees: str
    explanation: str = ""
    paper_F: float | None = None
    study_F: float | None = None
    study_p: float | None = None
    counted: bool = True

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


# --- formatting -------------------------------------------------------------------------


def _num(x: Any, unit: str = "", sign: bool = False) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    text = f"{x:+.3g}" if sign and x != 0 else f"{x:.3g}"
    return f"{text} {unit}".rstrip()


def _p(p: Any) -> str:
    if p is None or not math.isfinite(p):
        return "p n/a"
    return "p < 0.001" if p < 0.001 else f"p = {p:.3f}"


def _df(x: Any) -> str:
    if x is None or not math.isfinite(x):
        return "?"
    return f"{x:.0f}" if float(x).is_integer() else f"{x:.2f}"


def _combine(parts: list[str]) -> str:
    """One verdict from the parts' verdicts (see the module docstring): *yes* when all
    are, *partly* when some are, *no* when none is and some part is decided, else
    *untestable*."""
    yes = sum(p == "yes" for p in parts)
    if parts and yes == len(parts):
        return "yes"
    if yes:
        return "partly"
    if any(p != UNTESTABLE for p in parts):
        return "no"
    return UNTESTABLE


def _all_zero(m: dict, *methods: str) -> bool:
    """Whether every subject's value is 0 for each of ``methods`` (all present)."""
    n, positive, means = m.get("n") or {}, m.get("n_positive") or {}, m.get("means") or {}
    return bool(methods) and all(
        n.get(x) and positive.get(x) == 0 and means.get(x) == 0 for x in methods
    )


def _zero_text(methods: Sequence[str], unit: str) -> str:
    which = ", ".join(methods)
    return f"{which}: 0 {unit} for every subject".replace("  ", " ")


def _zero_why(methods: Sequence[str]) -> str:
    """Markers of the all-zero methods, merged by :func:`_explain` into one sentence."""
    return " ".join(f"{_ZERO}{x}" for x in methods)


def _and(items: Sequence[str]) -> str:
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


# --- the rules ---------------------------------------------------------------------------


def _tukey(metric: dict, a: str, b: str) -> tuple[float | None, dict | None]:
    """``mean(a) − mean(b)`` and Tukey's entry for the pair, either order."""
    for pair in metric.get("tukey") or []:
        if (pair["a"], pair["b"]) == (a, b):
            return pair["diff"], pair
        if (pair["a"], pair["b"]) == (b, a):
            diff = pair["diff"]
            return (None if diff is None else -diff), pair
    return None, None


def _anova_text(anova: dict) -> str:
    if anova is None or anova.get("F") is None:
        note = (anova or {}).get("note") or "not computed"
        return f"rANOVA not computed ({note})"
    eps = anova.get("eps_gg")
    return (
        f"F({_df(anova['df1'])},{_df(anova['df2'])}) = {anova['F']:.2f}, {_p(anova['p'])}; "
        f"ε_GG = {_num(eps)}, {_p(anova.get('p_gg')).replace('p', 'p_GG', 1)}"
    )


def _unchecked(m: dict, *methods: str) -> str:
    """Why a part of a finding cannot be checked (merged by :func:`_explain`)."""
    absent = [x for x in methods if x not in (m.get("means") or {})]
    if absent:
        return " ".join(f"{_ABSENT}{x}" for x in absent)
    return f"No Tukey comparison {' − '.join(methods)} in this study."


_ABSENT = "\0absent:"
_ZERO = "\0zero:"


def _explain(why: str) -> str:
    """Merge the absent-method markers of :func:`_unchecked` and the all-zero markers of
    :func:`_zero_why` into one sentence each, once."""

    def marked(marker: str) -> list[str]:
        return list(dict.fromkeys(w[len(marker) :] for w in why.split() if w.startswith(marker)))

    absent, zero = marked(_ABSENT), marked(_ZERO)
    text = " ".join(w for w in why.split(" ") if w and not w.startswith("\0"))
    if zero:
        text = f"{text} Every subject's value is 0 with {_and(zero)}: there is nothing to test."
    if absent:
        verb = "is" if len(absent) == 1 else "are"
        text = f"{text} {', '.join(absent)} {verb} not in this study."
    return text.strip()


def _rule_anova(f: Finding, m: dict, unit: str) -> tuple[str, str, str]:
    anova = m.get("anova")
    levels = tuple((anova or {}).get("methods") or (m.get("means") or {}))
    if _all_zero(m, *levels):
        return _zero_text(levels, unit), UNTESTABLE, _zero_why(levels)
    text = _anova_text(anova)
    if anova is None or anova.get("p_gg") is None:
        return (
            text,
            UNTESTABLE,
            "The rANOVA could not be computed, so the finding cannot be checked.",
        )
    if anova["p_gg"] >= ALPHA:
        return (
            text,
            "no",
            f"The method had no significant effect here "
            f"({_p(anova['p_gg']).replace('p', 'p_GG', 1)} ≥ {ALPHA}), whereas the paper "
            f"reports {f.paper}.",
        )
    kind, named = f.args
    means = {x: v for x, v in (m.get("means") or {}).items() if x in levels and v is not None}
    if named not in means:
        return text, UNTESTABLE, _unchecked(m, named)
    pick = max if kind == "max" else min
    extreme = pick(means, key=lambda x: means[x])
    word = "highest" if kind == "max" else "lowest"
    text = f"{text}; {word} mean {extreme} ({_num(means[extreme], unit)})"
    if means[named] == means[extreme]:
        return text, "yes", ""
    return (
        text,
        "no",
        f"The effect is significant but not from {named}: the {word} mean is {extreme}'s "
        f"({_num(means[extreme], unit)}), {named}'s is {_num(means[named], unit)}.",
    )


def _rule_greater(f: Finding, m: dict, unit: str) -> tuple[str, str, str]:
    anova_sig = bool((m.get("anova") or {}).get("significant"))
    texts, verdicts, why = [], [], []
    for hi, lo in f.args:
        diff, pair = _tukey(m, hi, lo)
        if _all_zero(m, hi, lo):
            texts.append(_zero_text((hi, lo), unit))
            verdicts.append(UNTESTABLE)
            why.append(_zero_why((hi, lo)))
            continue
        if pair is None or diff is None:
            texts.append(f"{hi} − {lo}: n/a")
            verdicts.append(UNTESTABLE)
            why.append(_unchecked(m, hi, lo))
            continue
        sig = bool(pair["significant"]) and anova_sig
        texts.append(f"{hi} − {lo} = {_num(diff, unit, sign=True)} (Tukey {_p(pair['p'])})")
        if diff > 0 and sig:
            verdicts.append("yes")
        elif diff > 0:
            verdicts.append("no")
            reason = "the rANOVA was not significant" if not anova_sig else "not significant"
            why.append(
                f"{hi} is higher than {lo} by {_num(diff, unit)}, but {reason} "
                f"(Tukey {_p(pair['p'])})."
            )
        else:
            verdicts.append("no")
            why.append(f"{hi} is not higher than {lo}: {hi} − {lo} = {_num(diff, unit, True)}.")
    return "; ".join(texts), _combine(verdicts), " ".join(why)


def _rule_similar(f: Finding, m: dict, unit: str) -> tuple[str, str, str]:
    anova_sig = bool((m.get("anova") or {}).get("significant"))
    (group,) = f.args
    texts, verdicts, why = [], [], []
    for i, a in enumerate(group):
        for b in group[i + 1 :]:
            diff, pair = _tukey(m, a, b)
            if _all_zero(m, a, b):
                texts.append(_zero_text((a, b), unit))
                verdicts.append(UNTESTABLE)
                why.append(_zero_why((a, b)))
                continue
            if pair is None or diff is None:
                texts.append(f"{a} − {b}: n/a")
                verdicts.append(UNTESTABLE)
                why.append(_unchecked(m, a, b))
                continue
            texts.append(f"{a} − {b} = {_num(diff, unit, sign=True)} (Tukey {_p(pair['p'])})")
            if bool(pair["significant"]) and anova_sig:
                verdicts.append("no")
                why.append(
                    f"{a} and {b} differ significantly: {a} − {b} = {_num(diff, unit, True)} "
                    f"(Tukey {_p(pair['p'])})."
                )
            else:
                verdicts.append("yes")
    return "; ".join(texts), _combine(verdicts), " ".join(why)


def _rule_count(f: Finding, m: dict, unit: str) -> tuple[str, str, str]:
    texts, verdicts, why = [], [], []
    for method, words in f.args:
        n = (m.get("n") or {}).get(method)
        if not n:
            texts.append(f"{method}: n/a")
            verdicts.append(UNTESTABLE)
            why.append(_unchecked(m, method))
            continue
        k = m["n_positive"][method]
        lo, hi = reading(words, n)
        texts.append(f'{method}: {k} of {n} subjects above 0 ("{words}": {lo}–{hi})')
        ok = lo <= k <= hi
        verdicts.append("yes" if ok else "no")
        if not ok:
            why.append(
                f'With {method}, {k} of {n} subjects are above 0; the paper\'s "{words}" '
                f"reads as {lo}–{hi}."
            )
    return "; ".join(texts), _combine(verdicts), " ".join(why)


def _rule_greater_mean(f: Finding, m: dict, unit: str) -> tuple[str, str, str]:
    texts, verdicts, why = [], [], []
    for hi, lo in f.args:
        a, b = (m.get("means") or {}).get(hi), (m.get("means") or {}).get(lo)
        if _all_zero(m, hi, lo):
            texts.append(_zero_text((hi, lo), unit))
            verdicts.append(UNTESTABLE)
            why.append(_zero_why((hi, lo)))
            continue
        if a is None or b is None:
            texts.append(f"{hi} vs {lo}: n/a")
            verdicts.append(UNTESTABLE)
            why.append(_unchecked(m, hi, lo))
            continue
        texts.append(f"mean {hi} = {_num(a, unit)}, {lo} = {_num(b, unit)}")
        verdicts.append("yes" if a > b else "no")
        if a <= b:
            why.append(f"The mean of {hi} ({_num(a, unit)}) is not above {lo} ({_num(b, unit)}).")
    return "; ".join(texts), _combine(verdicts), " ".join(why)


def _rule_ttest(f: Finding, m: dict, unit: str) -> tuple[str, str, str]:
    t = m.get("ttest_C_H")
    if _all_zero(m, "C", "H"):
        return (
            _zero_text(("C", "H"), unit),
            UNTESTABLE,
            "No subject touched a wall with C or H: the t-test has nothing to compare.",
        )
    if t is None:
        return "no t-test", UNTESTABLE, "The study has no C vs H t-test."
    if t.get("t") is None:
        note = t.get("note") or "no reason given"
        return "t-test not computed", UNTESTABLE, f"The t-test could not be computed: {note}."
    text = (
        f"t({_df(t['df'])}) = {t['t']:.2f}, {_p(t['p'])}; "
        f"mean C − H = {_num(t.get('mean_diff'), 's', True)}"
    )
    if t["p"] >= ALPHA:
        return text, "yes", ""
    return text, "no", f"C and H differ significantly in collision time ({_p(t['p'])})."


def _rule_tlx(f: Finding, stats: dict) -> tuple[str, str, str]:
    tlx = stats.get("tlx")
    if not tlx:
        return "no TLX data", UNTESTABLE, "The study has no tlx.csv."
    anova = tlx.get("anova")
    text = "raw TLX: " + _anova_text(anova)
    if anova is None or anova.get("p_gg") is None:
        return text, UNTESTABLE, "The rANOVA on raw TLX could not be computed."
    if anova["p_gg"] >= ALPHA:
        return text, "yes", ""
    return text, "no", f"The method had a significant effect on raw TLX ({_p(anova['p_gg'])})."


def _tally(stats: dict, question: str, rank: int, expected) -> tuple:
    """How many subjects gave each method ``rank`` for ``question``: ``(tally, n,
    which, order)``, or ``(None, untestable verdict)`` when it cannot be counted."""
    rankings = stats.get("rankings")
    if not rankings or question not in (rankings.get("counts") or {}):
        why = "The study has no rankings.csv." if not rankings else f"No '{question}' rankings."
        return None, (f"no '{question}' rankings", UNTESTABLE, why)
    counts = rankings["counts"][question]
    index = rankings["n_ranks"] - 1 if rank == -1 else rank - 1
    order = list(rankings["methods"])
    absent = [m for m in expected if m not in order]
    if absent:
        return None, (f"{', '.join(absent)} not ranked", UNTESTABLE, _unchecked({}, *absent))
    tally = {m: counts[m][index] for m in order}
    n = (rankings.get("n_subjects") or {}).get(question)
    return tally, n, ("last" if rank == -1 else f"rank {rank}"), order


def _rule_rank(f: Finding, stats: dict) -> tuple[str, str, str]:
    question, rank, expected = f.args
    found = _tally(stats, question, rank, expected)
    if found[0] is None:
        return found[1]
    tally, n, which, order = found
    text = f"{which} given by: " + ", ".join(f"{m} {tally[m]}" for m in order) + f" (of {n})"
    ranked = sorted(order, key=lambda m: -tally[m])
    cut = tally[ranked[len(expected) - 1]]
    leaders = [m for m in ranked if tally[m] >= cut]  # the top len(expected), with ties
    hits = [m for m in expected if m in leaders]
    if len(hits) == len(expected) and len(leaders) == len(expected):
        return text, "yes", ""
    lead = ", ".join(f"{m} ({tally[m]})" for m in leaders)
    if len(hits) == len(expected):
        return text, "partly", f"The most frequent {which}: {lead}, a tie."
    missing = ", ".join(m for m in expected if m not in leaders)
    return (
        text,
        "partly" if hits else "no",
        f"The most frequent {which}: {lead}; not {missing}.",
    )


def _rule_rank_count(f: Finding, stats: dict) -> tuple[str, str, str]:
    question, rank, method, k = f.args
    found = _tally(stats, question, rank, (method,))
    if found[0] is None:
        return found[1]
    tally, n, which, _ = found
    count, n = tally[method], n or 0
    lo, hi = reading(k, n)
    text = f"{method} {which}: {count} of {n} (the paper's {k} of 15: {lo}–{hi})"
    if lo <= count <= hi:
        return text, "yes", ""
    return (
        text,
        "no",
        f"{count} of {n} gave {method} {which}; the paper's {k} of 15 reads as {lo}–{hi}.",
    )


def compare_with_paper(
    stats: Any, findings: Sequence[Finding] = PAPER_FINDINGS
) -> list[Comparison]:
    """Set every one of :data:`PAPER_FINDINGS` (or of ``findings``) against a study.

    Parameters
    ----------
    stats : dict or StudyStats
        The ``stats.json`` document (``StudyStats.to_dict()``), or the StudyStats.
    findings : sequence of Finding
        The findings to score (default: the paper's); a power analysis scores the one
        it asks about, or a contrast of its own (:mod:`vsrc.analysis.power`).

    Returns
    -------
    list of Comparison
        One per finding, in the order of ``findings``; see the module docstring for
        the rules.
    """
    if not isinstance(stats, Mapping):
        stats = stats.to_dict()
    rows = []
    for f in findings:
        m = (stats.get("metrics") or {}).get(f.metric) or {}
        unit = METRIC_UNITS.get(f.metric, "")
        if f.rule == "anova":
            study, agrees, why = _rule_anova(f, m, unit)
        elif f.rule == "greater":
            study, agrees, why = _rule_greater(f, m, unit)
        elif f.rule == "similar":
            study, agrees, why = _rule_similar(f, m, unit)
        elif f.rule == "count":
            study, agrees, why = _rule_count(f, m, unit)
        elif f.rule == "rank_count":
            study, agrees, why = _rule_rank_count(f, stats)
        elif f.rule == "greater_mean":
            study, agrees, why = _rule_greater_mean(f, m, unit)
        elif f.rule == "ttest_ns":
            study, agrees, why = _rule_ttest(f, m, unit)
        elif f.rule == "tlx_ns":
            study, agrees, why = _rule_tlx(f, stats)
        elif f.rule == "rank_most":
            study, agrees, why = _rule_rank(f, stats)
        else:  # pragma: no cover - PAPER_FINDINGS is fixed data
            raise ValueError(f"finding {f.key!r}: unknown rule {f.rule!r}")
        anova = None
        if f.rule == "anova":
            anova = m.get("anova")
        elif f.rule == "tlx_ns":
            anova = (stats.get("tlx") or {}).get("anova")
        rows.append(
            Comparison(
                key=f.key,
                metric=f.metric,
                claim=f.claim,
                paper=f.paper,
                source=f.source,
                study=study,
                agrees=agrees,
                explanation="" if agrees == "yes" else _explain(why),
                paper_F=f.paper_F,
                study_F=_finite((anova or {}).get("F")),
                study_p=_finite((anova or {}).get("p_gg")),
                counted=f.counted,
            )
        )
    return rows


def _finite(x: Any) -> float | None:
    return float(x) if isinstance(x, (int, float)) and math.isfinite(x) else None


def paper_headline(comparisons: Sequence[Comparison]) -> dict[str, Any]:
    """The comparison with the paper in one sentence and its counts.

    Findings that hold by construction (``counted`` False) are set apart: not in the
    count, named in a sentence of their own.

    Parameters
    ----------
    comparisons : sequence of Comparison
        From :func:`compare_with_paper`.

    Returns
    -------
    dict
        ``text``: "N of M findings of the paper reproduced (yes). Partly: …. Not
        reproduced: …. Untestable: …. By construction, not counted: …." (the claims
        separated by semicolons; a sentence left out when it has none);
        ``n_findings`` (M, the counted ones); ``counts``: the number of each verdict
        of :data:`AGREES` among them; ``yes``, ``partly``, ``no``, ``untestable``:
        their keys; ``by_construction``: the keys set apart, with their verdicts;
        ``scoring``: :data:`SCORING`.

    Examples
    --------
    >>> rows = [Comparison("a", "t_trial", "A", "", "", "", "yes"),
    ...         Comparison("b", "t_trial", "B", "", "", "", "untestable"),
    ...         Comparison("c", "t_collision", "C", "", "", "", "yes", counted=False)]
    >>> for sentence in paper_headline(rows)["text"].split(". "):
    ...     print(sentence)
    1 of 2 findings of the paper reproduced (yes)
    Untestable: B
    By construction, not counted: C (yes).
    """
    counted = [c for c in comparisons if c.counted]
    apart = [c for c in comparisons if not c.counted]
    by = {v: [c for c in counted if c.agrees == v] for v in AGREES}
    n = len(counted)
    parts = [f"{len(by['yes'])} of {n} findings of the paper reproduced (yes)."]
    for verdict, label in (("partly", "Partly"), ("no", "Not reproduced"),
                           (UNTESTABLE, "Untestable")):  # fmt: skip
        if by[verdict]:
            parts.append(f"{label}: " + "; ".join(c.claim for c in by[verdict]) + ".")
    if apart:
        parts.append(
            "By construction, not counted: "
            + "; ".join(f"{c.claim} ({c.agrees})" for c in apart)
            + "."
        )
    return {
        "text": " ".join(parts),
        "n_findings": n,
        "counts": {v: len(by[v]) for v in AGREES},
        **{v: [c.key for c in by[v]] for v in AGREES},
        "by_construction": {c.key: c.agrees for c in apart},
        "scoring": SCORING,
    }


# --- is the study the paper's? ----------------------------------------------------------------

PAPER_METHODS: tuple[str, ...] = ("C", "H", "R1", "R2", "R3")
"""The paper's five methods; a study must fly all of them (others may join)."""
PAPER_WORLDS: tuple[str, ...] = ("hallway-1", "hallway-2", "hallway-3", "hallway-4")
"""The built-in worlds that are the paper's four environments (docs/method.md §7)."""
PAPER_REPETITIONS: int = 2
"""Flights of each world per method block in the paper."""
_PAPER_VEHICLE = "point-mass:a_max=35.0"  # the paper's robot (vsrc.sim.plants.DEFAULT_VEHICLE)


@dataclass(frozen=True)
class ProtocolMatch:
    """Whether a study repeats the paper's experiment, and where it does not.

    Attributes
    ----------
    matches : bool
        The paper's methods, worlds, repetitions, laws and robot
        (:func:`paper_protocol`).
    differences : tuple of str
        One sentence per departure (empty when ``matches``).
    """

    matches: bool
    differences: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        return {"matches": self.matches, "differences": list(self.differences)}


def _paper_world_hashes() -> dict[str, str]:
    from vsrc.sim.world import load_world
    from vsrc.study.storage import world_sha256

    return {world_sha256(load_world(w)): w for w in PAPER_WORLDS}


def paper_protocol(
    protocol: Mapping[str, Any] | None,
    methods: Sequence[str],
    worlds: Mapping[str, Any],
    repetitions: int | None = None,
) -> ProtocolMatch:
    """Whether a study is the paper's experiment, so that its findings can be scored
    against the paper's (:func:`compare_with_paper`).

    It is when it flies all of :data:`PAPER_METHODS` (other methods may join them:
    the paper's five are still flown as the paper's), in the four worlds of
    :data:`PAPER_WORLDS` and no others (by content: a copy of ``hallway-1.toml`` is
    ``hallway-1``, an edited one is not), each :data:`PAPER_REPETITIONS` times per
    block, and, as far as ``protocol.json`` records them, under the paper's laws
    (Table I, ``vsrc.Params()``, no shaper, the critical region on the robot's speed)
    on the paper's robot (the point mass) with the full map (no ``--sensor``). The
    synthetic population, the number of subjects, the walls and the time limit do not
    count: they change who flies and how much, not the experiment.

    Parameters
    ----------
    protocol : mapping or None
        ``protocol.json`` (its ``config``, ``world_hashes``); None: only the methods
        and the worlds are checked.
    methods : sequence of str
        The study's methods.
    worlds : mapping of str to World or str or None
        Each world of the study by the name its trials give it: the loaded World, its
        content hash (``sha256``, as ``protocol.json`` records it), or None when it
        could not be read.
    repetitions : int, optional
        Flights of each world per block, when the protocol does not record it (e.g.
        the highest ``repetition`` of ``trials.csv``).

    Returns
    -------
    ProtocolMatch
    """
    from vsrc.study.storage import world_sha256

    differences = []
    missing = [m for m in PAPER_METHODS if m not in methods]
    if missing:
        differences.append(f"the paper's method(s) {', '.join(missing)} are not in the study")
    paper = _paper_world_hashes()
    found, other = set(), []
    for name, world in worlds.items():
        sha = world if isinstance(world, str) or world is None else world_sha256(world)
        if sha in paper:
            found.add(paper[sha])
        else:
            other.append(name)
    if other:
        differences.append(f"world(s) {', '.join(other)} are not the paper's hallways "
                           f"({', '.join(PAPER_WORLDS)}, unchanged)")  # fmt: skip
    absent = [w for w in PAPER_WORLDS if w not in found]
    if absent:
        differences.append(f"the paper's world(s) {', '.join(absent)} are not in the study")
    config = (protocol or {}).get("config")
    config = config if isinstance(config, dict) else {}
    recorded = config.get("repetitions", repetitions)
    if isinstance(recorded, int) and recorded != PAPER_REPETITIONS:
        differences.append(f"each world is flown {recorded} time(s) per method block, not "
                           f"{PAPER_REPETITIONS}")  # fmt: skip
    differences += _conditions(config)
    return ProtocolMatch(not differences, tuple(differences))


def _conditions(config: Mapping[str, Any]) -> list[str]:
    """How a recorded ``config`` departs from the paper's laws, robot and map."""
    from dataclasses import asdict

    from vsrc.core.params import Params

    out = []
    params = config.get("params")
    if isinstance(params, dict):
        table = asdict(Params())
        changed = [f"{k} = {v!r}" for k, v in params.items() if k in table and v != table[k]]
        if changed:
            out.append(f"the laws' parameters are not Table I's ({', '.join(changed)})")
    vehicle = config.get("vehicle")
    if isinstance(vehicle, str) and vehicle != _PAPER_VEHICLE:
        out.append(f"the vehicle is {vehicle}, not the paper's point mass ({_PAPER_VEHICLE})")
    if config.get("sensor"):
        out.append(f"the obstacles come from the sensor {config['sensor']}, not the full map")
    if config.get("shaper"):
        out.append("the laws' commands are shaped (a command shaper)")
    if config.get("region_speed", "current") != "current":
        out.append(f"the critical region is on the {config['region_speed']} speed")
    return out


def no_comparison_headline(reasons: Sequence[str]) -> dict[str, Any]:
    """The ``paper_headline`` of a study not compared with the paper: the shape of
    :func:`paper_headline` with no findings, and a text that says why."""
    why = "; ".join(reasons) if reasons else "turned off"
    return {
        "text": f"Not compared with the paper: {why}.",
        "n_findings": 0,
        "counts": {v: 0 for v in AGREES},
        **{v: [] for v in AGREES},
        "by_construction": {},
        "scoring": SCORING,
    }
