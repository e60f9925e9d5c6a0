"""Analysing a study: statistics, figures, the report and the paper's findings.

``vsrc study analyze`` and :func:`analyze`. One job per module: ``reading`` reads a
study directory (simulated or real); ``consistency`` checks its rows against each
other and the plan; ``stats`` (rANOVA, Tukey, t-tests, questionnaire summaries),
``exitprofile`` (the scale and speed past the hallway exit), ``comparison`` (the
further metrics of the baseline comparison) and ``paper`` (the paper's findings,
scored) compute; ``figures`` and ``html`` draw; ``report.analyze`` orchestrates them
and writes the files.

Importing this package imports neither matplotlib nor pingouin; they load when a
figure is drawn or an ANOVA is run.
"""

from vsrc.analysis.paper import PAPER_FINDINGS, Comparison, Finding, compare_with_paper
from vsrc.analysis.reading import Study, load_study
from vsrc.analysis.report import analyze
from vsrc.analysis.stats import (
    METRICS,
    Anova,
    MetricStats,
    RankingSummary,
    StudyStats,
    TlxSummary,
    TTest,
    TukeyPair,
    paired_ttest,
    ranking_summary,
    rm_anova,
    study_stats,
    subject_means,
    tlx_summary,
    tukey_rm,
)

__all__ = [
    "METRICS",
    "PAPER_FINDINGS",
    "Anova",
    "Comparison",
    "Finding",
    "MetricStats",
    "RankingSummary",
    "Study",
    "StudyStats",
    "TTest",
    "TlxSummary",
    "TukeyPair",
    "analyze",
    "compare_with_paper",
    "load_study",
    "paired_ttest",
    "ranking_summary",
    "rm_anova",
    "study_stats",
    "subject_means",
    "tlx_summary",
    "tukey_rm",
]
