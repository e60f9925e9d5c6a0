"""Running a study: the protocol, the study directory, the executors, the simulated study.

One job per module: ``protocol`` (Williams orders, trial plans, bounds), ``storage``
(the study directory's files, ``trials.csv`` read by ``read_trials`` only),
``executors`` (this process, local processes or a Dask cluster), ``simulate`` (the
simulated study: :func:`~vsrc.study.simulate.simulate_study`, and one subject's
session, :func:`~vsrc.study.simulate.fly_subject`), ``questionnaires`` (the
NASA-TLX scales and the rankings a session asks) and ``simquest`` (the answers a
simulated subject gives, from what it experienced).

Analysing a study is :mod:`vsrc.analysis`; fitting the synthetic population to the
paper is :mod:`vsrc.population`.
"""

from vsrc._moved import forward

__getattr__ = forward(
    __name__,
    {
        name: "vsrc.analysis"
        for name in (
            "METRICS", "PAPER_FINDINGS", "Anova", "Comparison", "Finding", "MetricStats",
            "RankingSummary", "Study", "StudyStats", "TTest", "TlxSummary", "TukeyPair",
            "analyze", "compare_with_paper", "load_study", "paired_ttest", "ranking_summary",
            "rm_anova", "study_stats", "subject_means", "tlx_summary", "tukey_rm",
        )
    },
)  # the names this package re-exported before vsrc 0.2 (now vsrc.analysis's)  # fmt: skip
