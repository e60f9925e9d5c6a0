"""The user study: statistics, figures, the report and the paper's findings.

One job per module. Running a study: ``protocol`` (Williams orders, trial plans),
``storage`` (the study directory's files, ``trials.csv`` read by ``read_trials``
only), ``simulate`` (the simulated study), ``questionnaires`` (the NASA-TLX scales and
the rankings, asked by the app). Analysing it, ``vsrc study analyze``: ``reading``
reads the directory; ``consistency`` checks its rows against each other and the
plan; ``stats``, ``exitprofile`` and ``paper`` compute; ``figures`` and ``html``
draw; ``report.analyze`` orchestrates them and writes the files.

Importing this package imports neither matplotlib nor pingouin; they load when a
figure is drawn or an ANOVA is run.
"""

from vsrc.study.paper import PAPER_FINDINGS, Comparison, Finding, compare_with_paper
from vsrc.study.reading import Study, load_study
from vsrc.study.report import analyze
from vsrc.study.stats import (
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
