"""vsrc.analysis.export: the wide tables for SPSS/JASP hold the analysed numbers, named."""

import math

import numpy as np
import pandas as pd
import pytest

from tests.analysis.test_stats import trials_frame
from vsrc.analysis.export import spss_name, wide_tables, write_wide
from vsrc.analysis.stats import METRICS, study_stats
from vsrc.study.questionnaires import TLX_SCALES

METHODS = ("C", "H", "R3", "R3-RL")


@pytest.fixture(scope="module")
def stats():
    trials = trials_frame(n_subjects=4, methods=METHODS, seed=2)
    trials.loc[(trials["subject"] == 2) & (trials["method"] == "H"), "completed"] = False
    rng = np.random.default_rng(0)
    tlx = pd.DataFrame([{"subject": s, "block": b, "method": m,
                         **{k: 5 * int(rng.integers(21)) for k in TLX_SCALES}}
                        for s in range(1, 5) for b, m in enumerate(METHODS, start=1)])  # fmt: skip
    ranks = pd.DataFrame([{"subject": s, "question": q, "method": m, "rank": r}
                          for s in range(1, 4) for q in ("favorite", "quick")
                          for r, m in enumerate(rng.permutation(METHODS), start=1)])  # fmt: skip
    return study_stats(trials, tlx=tlx, rankings=ranks)


def test_each_metric_table_is_the_subject_means_one_column_per_method(stats):
    tables, _ = wide_tables(stats)
    assert list(tables) == [*(f"{m}.csv" for m in METRICS), "tlx.csv", "rankings.csv"]
    means = stats.subject_means
    for metric in METRICS:
        table = tables[f"{metric}.csv"]
        assert list(table.columns) == [f"{metric}_C", f"{metric}_H", f"{metric}_R3",
                                       f"{metric}_R3_RL"]  # fmt: skip
        assert list(table.index) == [1, 2, 3, 4] and table.index.name == "subject"
        for _, row in means.iterrows():
            value = table.loc[row["subject"], spss_name(metric, row["method"])]
            assert value == row[metric] or (math.isnan(value) and math.isnan(row[metric]))
    assert math.isnan(tables["t_trial.csv"].loc[2, "t_trial_H"])  # no completed trial: missing


def test_tlx_and_rankings_tables_hold_every_scale_and_question(stats):
    tables, _ = wide_tables(stats)
    tlx = tables["tlx.csv"]
    assert list(tlx.columns[:4]) == ["raw_C", "raw_H", "raw_R3", "raw_R3_RL"]
    assert len(tlx.columns) == 7 * len(METHODS)
    per = stats.tlx.per_subject.set_index(["subject", "method"])
    assert tlx.loc[3, "effort_R3_RL"] == per.loc[(3, "R3-RL"), "effort"]
    ranks = tables["rankings.csv"]
    assert len(ranks.columns) == 2 * len(METHODS) and list(ranks.index) == [1, 2, 3, 4]
    assert sorted(ranks.loc[1, [spss_name("quick", m) for m in METHODS]]) == [1, 2, 3, 4]
    assert ranks.loc[4].isna().all()  # subject 4 answered no ranking


def test_written_files_read_back_and_the_codebook_names_every_column(stats, tmp_path):
    written = write_wide(tmp_path / "wide", stats)
    assert [p.name for p in written][-1] == "codebook.csv"
    book = pd.read_csv(tmp_path / "wide" / "codebook.csv")
    assert list(book.columns) == ["file", "column", "measure", "method", "unit", "description"]
    for path in written[:-1]:
        frame = pd.read_csv(path)
        assert frame.columns[0] == "subject"
        assert set(frame.columns[1:]) == set(book.loc[book["file"] == path.name, "column"])
    t = pd.read_csv(tmp_path / "wide" / "t_trial.csv", index_col="subject")
    assert t.loc[1, "t_trial_C"] == pytest.approx(
        stats.subject_means.set_index(["subject", "method"]).loc[(1, "C"), "t_trial"], rel=1e-5
    )
    assert (tmp_path / "wide" / "t_trial.csv").read_text().splitlines()[2].startswith("2,")
    row = book[book["column"] == "t_trial_R3_RL"].iloc[0]
    assert (row["method"], row["unit"]) == ("R3-RL", "s") and "completed trials" in row[
        "description"
    ]


def test_names_are_valid_spss_variable_names():
    assert spss_name("t_trial", "R3-RL") == "t_trial_R3_RL"
    assert spss_name("3d", "AP-AVOID") == "v3d_AP_AVOID"
    assert len(spss_name("x" * 80, "C")) == 64
