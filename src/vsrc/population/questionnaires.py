"""The questionnaire model's fit: the paper's questionnaire findings measured on a
study's answers (:func:`questionnaire_findings`), and how far they are from the paper
(:func:`questionnaire_loss`), which the calibration minimises (docs/questionnaires.md).
The model itself, the answers a simulated subject gives, is :mod:`vsrc.study.simquest`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from vsrc.analysis.stats import ALPHA
from vsrc.study.questionnaires import TLX_SCALES

__all__ = ["questionnaire_findings", "questionnaire_loss"]


def questionnaire_findings(tlx_df: pd.DataFrame | None, rankings_df: pd.DataFrame | None) -> dict:
    """The paper's questionnaire findings, measured on a study's answers.

    Parameters
    ----------
    tlx_df : pandas.DataFrame or None
        ``tlx.csv`` (:data:`TLX_COLUMNS`).
    rankings_df : pandas.DataFrame or None
        ``rankings.csv`` (:data:`RANKING_COLUMNS`).

    Returns
    -------
    dict
        ``first``: ``{question: {method: subjects who ranked it 1}}``;
        ``last``: ``{question: {method: subjects who ranked it last}}``;
        ``counts``: ``{question: {method: [subjects who gave rank 1, 2, …]}}``;
        ``n_subjects``: ``{question: n}``;
        ``tlx_F``, ``tlx_p``, ``tlx_p_gg``: the rANOVA of raw TLX over the methods
        (:func:`vsrc.analysis.stats.tlx_summary`; NaN without TLX data).
        The paper (§III-F, §IV): favourite R3 9 of 15; complex R3 7 of 15; quick C 7,
        H 0, R3 second; 14 of 15 ranked R1 last for quick; TLX no effect.

    Examples
    --------
    >>> import pandas as pd
    >>> r = pd.DataFrame({"subject": [1, 1], "question": ["quick"] * 2,
    ...                   "method": ["C", "R1"], "rank": [1, 2]})
    >>> questionnaire_findings(None, r)["last"]["quick"]
    {'C': 0, 'R1': 1}
    """
    from vsrc.analysis.stats import ranking_summary, rm_anova, study_methods

    out: dict[str, Any] = {"first": {}, "last": {}, "counts": {}, "n_subjects": {}}
    if rankings_df is not None and len(rankings_df):
        summary = ranking_summary(rankings_df)
        for q in summary.questions:
            counts = summary.counts[q]
            out["first"][q] = {m: int(counts[m][0]) for m in summary.methods}
            out["last"][q] = {m: int(counts[m][-1]) for m in summary.methods}
            out["counts"][q] = {m: [int(c) for c in counts[m]] for m in summary.methods}
            out["n_subjects"][q] = int(summary.n_subjects[q])
    out["tlx_F"] = out["tlx_p"] = out["tlx_p_gg"] = math.nan
    if tlx_df is not None and len(tlx_df):
        # as tlx_summary's rANOVA on raw TLX, without its Tukey tests (a calibration
        # calls this in a loop)
        frame = tlx_df.assign(method=tlx_df["method"].astype(str))
        frame["raw"] = frame.loc[:, list(TLX_SCALES)].astype(float).mean(axis=1)
        per_subject = frame.groupby(["subject", "method"], sort=False, as_index=False)["raw"].mean()
        anova = rm_anova(per_subject, "raw", study_methods(per_subject["method"]))
        out["tlx_F"], out["tlx_p"], out["tlx_p_gg"] = anova.F, anova.p, anova.p_gg
    return out


def questionnaire_loss(findings: Sequence[Mapping[str, Any]]) -> float:
    """How far simulated questionnaires are from the paper's, averaged over studies.

    The loss the defaults of :class:`QuestionnaireModel` were fitted with
    (docs/questionnaires.md). Per study (one :func:`questionnaire_findings` each),
    with the paper's counts of 15 subjects scaled to the study's ``n``:

    * squared errors of the first-choice counts: favourite R3 (9), complex R3 (7),
      quick C (7), quick H (0), quick R3 (5, "nearly as many" as C; weight ½),
      favourite R1 (2; weight ½), and of quick R1 last (14);
    * ½ · (subjects ranking R3 4th or 5th)² for favourite and for complex (paper: none);
    * ½ · (8 − subjects ranking R1 last favourite)² when below 8 (paper: "many");
    * 6 when C and R3 are not the two most frequent quick first choices, 6 when R3 is
      not the single most frequent favourite, 6 when not for complex (the paper
      comparison's rules, :mod:`vsrc.analysis.paper`);
    * 4 when the rANOVA on raw TLX is significant (paper: no effect).

    Parameters
    ----------
    findings : sequence of dict
        :func:`questionnaire_findings` of each simulated study (methods C, H, R1, R2, R3).

    Returns
    -------
    float
        The mean loss per study (0 is a perfect match).
    """
    if not findings:
        raise ValueError("questionnaire_loss: no findings")
    total = 0.0
    for r in findings:
        fq, c = r["first"], r["counts"]
        k = r["n_subjects"]["quick"] / 15
        total += (fq["favorite"]["R3"] - 9 * k) ** 2 + (fq["complex"]["R3"] - 7 * k) ** 2
        total += (fq["quick"]["C"] - 7 * k) ** 2 + fq["quick"]["H"] ** 2
        total += (r["last"]["quick"]["R1"] - 14 * k) ** 2
        total += 0.5 * (fq["favorite"]["R1"] - 2 * k) ** 2 + 0.5 * (fq["quick"]["R3"] - 5 * k) ** 2
        total += 0.5 * (sum(c["favorite"]["R3"][-2:]) ** 2 + sum(c["complex"]["R3"][-2:]) ** 2)
        total += 0.5 * max(0.0, 8 * k - r["last"]["favorite"]["R1"]) ** 2
        top = sorted(fq["quick"], key=lambda m: -fq["quick"][m])[:2]
        total += 6 * (set(top) != {"C", "R3"})
        for q in ("favorite", "complex"):
            others = max(v for m, v in fq[q].items() if m != "R3")
            total += 6 * (fq[q]["R3"] <= others)
        total += 4 * bool(r["tlx_p_gg"] < ALPHA)
    return total / len(findings)
