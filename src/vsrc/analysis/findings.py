"""What a study found, in a few sentences built from its numbers: the report's headline
when the study is not compared with the paper (:func:`vsrc.analysis.paper.paper_protocol`).

:func:`study_headline` reads the ``stats.json`` document and writes one sentence per
metric (its rANOVA with η²p, the lowest and highest method, how many of Tukey's pairs
differ), for contact (who touched a wall; the C–H t-test when there is one), for raw
TLX and for each ranking question (Friedman with Kendall's W, the most frequent first
choice). No sentence is written by hand; every number is the document's.

Examples
--------
>>> doc = {"methods": ["A", "B"], "metrics": {"t_trial": {
...     "means": {"A": 20.0, "B": 30.0},
...     "anova": {"F": 12.0, "df1": 1, "df2": 9, "p_gg": 0.007, "significant": True,
...               "partial_eta_squared": 0.571, "methods": ["A", "B"]},
...     "tukey": [{"a": "A", "b": "B", "significant": True}]}}}
>>> for part in study_headline(doc)["lines"][0].split("; "):
...     print(part)
Trial time: the method had an effect (F(1, 9) = 12.00, p_GG = 0.007, η²p = 0.57)
lowest with A (20.0 s), highest with B (30.0 s)
1 of 1 Tukey pair differs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from vsrc.analysis.stats import METRIC_NAMES, METRIC_UNITS, METRICS
from vsrc.study.questionnaires import QUESTION_TITLES

__all__ = ["study_headline"]


def _num(x: Any, digits: int = 3) -> str:
    """``x`` to ``digits`` significant digits, trailing zeros kept (25.0, not 25)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    text = f"{x:#.{digits}g}"
    return text.rstrip(".") if "e" not in text else f"{x:.{digits}g}"


def _p(name: str, p: Any) -> str:
    if p is None or not math.isfinite(p):
        return f"{name} n/a"
    return f"{name} < 0.001" if p < 0.001 else f"{name} = {p:.3f}"


def _dof(x: Any) -> str:
    if x is None:
        return "?"
    return f"{x:.0f}" if float(x).is_integer() else f"{x:.2f}"


def _extremes(means: dict, levels: Sequence[str], unit: str) -> str:
    values = {m: means.get(m) for m in levels if means.get(m) is not None}
    if len(values) < 2:
        return ""
    lo, hi = min(values, key=values.__getitem__), max(values, key=values.__getitem__)
    return (
        f"lowest with {lo} ({_num(values[lo])} {unit}), highest with {hi} "
        f"({_num(values[hi])} {unit})"
    )


def _anova_line(name: str, m: dict) -> str:
    """One metric's rANOVA, its extremes and Tukey's count, in one sentence."""
    a = m.get("anova") or {}
    label = METRIC_NAMES.get(name, name)
    label = label[0].upper() + label[1:]
    levels = a.get("methods") or list(m.get("means") or {})
    if name == "d_overshoot":
        label += f" ({', '.join(levels)})"
    if a.get("F") is None:
        note = a.get("note") or "not computed"
        return f"{label}: no rANOVA ({note})."
    effect = "the method had an effect" if a.get("significant") else "no significant effect"
    stats = (
        f"F({_dof(a.get('df1'))}, {_dof(a.get('df2'))}) = {a['F']:.2f}, "
        f"{_p('p_GG', a.get('p_gg'))}, η²p = {_num(a.get('partial_eta_squared'), 2)}"
    )
    parts = [f"{label}: {effect} ({stats})"]
    extremes = _extremes(m.get("means") or {}, levels, METRIC_UNITS.get(name, ""))
    if extremes:
        parts.append(extremes)
    pairs = m.get("tukey") or []
    if a.get("significant") and pairs:
        k = sum(bool(t.get("significant")) for t in pairs)
        verb = "differs" if k == 1 else "differ"
        parts.append(f"{k} of {len(pairs)} Tukey pair{'s' if len(pairs) > 1 else ''} {verb}")
    return "; ".join(parts) + "."


def _contact_line(m: dict, methods: Sequence[str]) -> str:
    """Who touched a wall, and the C–H t-test when the study has one."""
    n, positive, means = m.get("n") or {}, m.get("n_positive") or {}, m.get("means") or {}
    touched = [x for x in methods if positive.get(x)]
    clean = [x for x in methods if n.get(x) and not positive.get(x)]
    parts = []
    if touched:
        parts.append(
            "contact with "
            + ", ".join(
                f"{x} ({positive[x]} of {n[x]} subjects, mean {_num(means.get(x))} s)"
                for x in touched
            )
        )
    if clean:
        parts.append(f"none with {', '.join(clean)}")
    t = m.get("ttest_C_H") or {}
    if t.get("t") is not None:
        parts.append(
            f"C − H: t({_dof(t.get('df'))}) = {t['t']:.2f}, {_p('p', t.get('p'))}, "
            f"d_z = {_num(t.get('d_z'), 2)}"
        )
    return "Collision time: " + ("; ".join(parts) or "no data") + "."


def _friedman_text(f: dict) -> str:
    return (
        f"Friedman χ²({_dof(f.get('df'))}) = {f['chi2']:.2f}, {_p('p', f.get('p'))}, "
        f"W = {_num(f.get('kendall_w'), 2)}"
    )


def _tlx_line(tlx: dict) -> str:
    f = (tlx.get("friedman") or {}).get("raw") or {}
    if f.get("chi2") is None:
        return ""
    effect = "the method had an effect" if f.get("significant") else "no significant effect"
    return f"Raw NASA-TLX: {effect} ({_friedman_text(f)})."


def _ranking_lines(rk: dict) -> list[str]:
    lines = []
    for q in rk.get("questions") or []:
        counts = (rk.get("counts") or {}).get(q) or {}
        if not counts:
            continue
        first = {m: c[0] for m, c in counts.items() if c}
        top = max(first.values(), default=0)
        leaders = [m for m, c in first.items() if c == top]
        n = (rk.get("n_subjects") or {}).get(q)
        text = f"{QUESTION_TITLES.get(q, q)[0].upper()}{QUESTION_TITLES.get(q, q)[1:]}: "
        text += f"{' and '.join(leaders)} first for {top} of {n} subjects"
        f = (rk.get("friedman") or {}).get(q) or {}
        if f.get("chi2") is not None:
            differ = (
                "the methods' ranks differ"
                if f.get("significant")
                else "no significant difference between the methods' ranks"
            )
            text += f"; {differ} ({_friedman_text(f)})"
        lines.append(text + ".")
    return lines


def study_headline(doc: dict) -> dict[str, Any]:
    """What the study found, from its ``stats.json`` document.

    Returns
    -------
    dict
        ``lines``: one sentence per metric (t_trial, d_total, t_collision,
        d_overshoot), raw TLX and each ranking question, those the study has;
        ``text``: the lines joined.
    """
    methods = list(doc.get("methods") or [])
    metrics = doc.get("metrics") or {}
    lines = []
    for name in METRICS:
        m = metrics.get(name)
        if not m:
            continue
        lines.append(_contact_line(m, methods) if name == "t_collision" else _anova_line(name, m))
    if doc.get("tlx"):
        lines.append(_tlx_line(doc["tlx"]))
    if doc.get("rankings"):
        lines += _ranking_lines(doc["rankings"])
    lines = [line for line in lines if line]
    return {"text": " ".join(lines), "lines": lines}
