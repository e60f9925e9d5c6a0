"""Study statistics: rANOVA, GG ε, Tukey and t-test pinned to hand-worked numbers.

The hand-worked design is ``data/rm_anova_4x3.csv`` (4 subjects × 3 methods)::

    subject   C   H   R1   | row mean
    1         2   4    6   | 4
    2         3   5   10   | 6
    3         1   4    4   | 3
    4         2   7    8   | 17/3
    col mean  2   5    7   | grand mean 14/3

    SS_method  = 4 · [(2 − 14/3)² + (5 − 14/3)² + (7 − 14/3)²] = 4 · 114/9 = 456/9
    SS_subject = 3 · [(−2/3)² + (4/3)² + (−5/3)² + 1²]         = 3 · 54/9  = 18
    SS_total   = Σy² − 12 · (14/3)² = 340 − 2352/9              = 708/9
    SS_error   = 708/9 − 456/9 − 162/9                          = 10
    F = (456/9 / 2) / (10 / 6) = 15.2,  df = (2, 6)

Greenhouse–Geisser ε: the covariance matrix of the columns is M/3 with
M = [[2, 1, 6], [1, 6, 6], [6, 6, 20]] (sums of cross-products of deviations).
Double-centred (row and column means 3, 13/3, 32/3, grand mean 6):
M̃ = [[2, −1/3, −5/3], [−1/3, 10/3, −3], [−5/3, −3, 14/3]], tr M̃ = 10,
Σ M̃ᵢⱼ² = 546/9, so ε = tr² / ((k − 1) Σ M̃ᵢⱼ²) = 100 / (2 · 546/9) = 75/91.

Tukey (k = 3, df = n − 1 = 3), paired differences d = a − b:

    C − H : d = −2, −2, −3, −5   mean −3  var 2     se² = 2/4    q = 3/√(1/2)·√2 = 6
    C − R1: d = −4, −7, −3, −6   mean −5  var 10/3  se² = 10/12  q² = 25·2/(10/12) = 60
    H − R1: d = −2, −5,  0, −1   mean −2  var 14/3  se² = 14/12  q² = 4·2/(14/12) = 48/7

Paired t-test C vs H: t = −3 / √(2/4) = −3√2, df = 3.
"""

import doctest
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from vsrc.analysis import stats as st
from vsrc.analysis.stats import (
    METRICS,
    paired_ttest,
    ranking_summary,
    rm_anova,
    study_methods,
    study_stats,
    subject_means,
    tlx_summary,
    tukey_rm,
)

pytest.importorskip("pingouin")

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def hand():
    """The 4 × 3 hand-worked design in long format (subject, method, y)."""
    return pd.read_csv(DATA / "rm_anova_4x3.csv", comment="#")


def reference_rm_anova(y: np.ndarray) -> dict:
    """A plain one-way rm-ANOVA of a subjects × levels array (the textbook formulas)."""
    n, k = y.shape
    grand = y.mean()
    ss_method = n * ((y.mean(axis=0) - grand) ** 2).sum()
    ss_subject = k * ((y.mean(axis=1) - grand) ** 2).sum()
    ss_error = ((y - grand) ** 2).sum() - ss_method - ss_subject
    df1, df2 = k - 1, (k - 1) * (n - 1)
    F = (ss_method / df1) / (ss_error / df2)
    S = np.cov(y, rowvar=False)
    S = S - S.mean(axis=0) - S.mean(axis=1)[:, None] + S.mean()  # double-centred
    eps = min(np.trace(S) ** 2 / ((k - 1) * (S**2).sum()), 1.0)
    return {
        "F": F,
        "df1": df1,
        "df2": df2,
        "p": sps.f.sf(F, df1, df2),
        "eps": eps,
        "p_gg": sps.f.sf(F, eps * df1, eps * df2),
        "ss_method": ss_method,
        "ss_error": ss_error,
    }


def long(y: np.ndarray, methods) -> pd.DataFrame:
    n, k = y.shape
    return pd.DataFrame(
        {
            "subject": np.repeat(np.arange(1, n + 1), k),
            "method": np.tile(list(methods), n),
            "y": y.ravel(),
        }
    )


# --- rANOVA -------------------------------------------------------------------------------


def test_rm_anova_matches_the_hand_worked_sums_of_squares(hand):
    a = rm_anova(hand, "y", ["C", "H", "R1"])
    assert (a.df1, a.df2, a.n_subjects) == (2.0, 6.0, 4)
    assert a.ss_method == pytest.approx(456 / 9)
    assert a.ss_error == pytest.approx(10.0)
    assert math.isclose(a.F, 15.2, rel_tol=1e-9)
    assert a.p == pytest.approx(sps.f.sf(15.2, 2, 6))  # 0.004479
    assert a.p == pytest.approx(0.0044787, abs=1e-6)
    assert a.note is None and a.significant


def test_greenhouse_geisser_epsilon_matches_the_double_centred_covariance(hand):
    a = rm_anova(hand, "y", ["C", "H", "R1"])
    assert a.eps_gg == pytest.approx(75 / 91)
    assert a.p_gg == pytest.approx(sps.f.sf(15.2, 2 * 75 / 91, 6 * 75 / 91))


@pytest.mark.parametrize(
    ("seed", "n", "k"), [(0, 15, 5), (1, 8, 3), (2, 5, 4), (3, 6, 2), (4, 2, 3), (5, 2, 5)]
)
def test_rm_anova_matches_a_plain_numpy_implementation(seed, n, k):
    """Also with 2 subjects and 3+ methods, where pingouin's Mauchly test divides by
    zero and the formulas take over."""
    rng = np.random.default_rng(seed)
    y = rng.normal(size=(n, k)) + rng.normal(size=(n, 1)) + np.linspace(0, 1, k)
    y[:, -1] += rng.normal(0, 2, n)  # unequal variances: ε < 1
    methods = ["C", "H", "R1", "R2", "R3"][:k]
    a = rm_anova(long(y, methods), "y", methods)
    ref = reference_rm_anova(y)
    assert math.isclose(a.F, ref["F"], rel_tol=1e-9)
    assert (a.df1, a.df2) == (ref["df1"], ref["df2"])
    assert a.p == pytest.approx(ref["p"], rel=1e-9)
    assert a.eps_gg == pytest.approx(ref["eps"] if k > 2 else 1.0, rel=1e-9)
    assert a.p_gg == pytest.approx(ref["p_gg"] if k > 2 else ref["p"], rel=1e-9)


def test_rm_anova_keeps_the_order_of_levels_and_drops_absent_ones(hand):
    a = rm_anova(hand, "y", ["R1", "C", "R3", "H"])
    assert a.methods == ("R1", "C", "H")
    assert math.isclose(a.F, 15.2, rel_tol=1e-9)
    assert "R3" in a.note


# --- Tukey --------------------------------------------------------------------------------


def test_tukey_matches_hand_computed_q_and_the_studentized_range(hand):
    pairs = {(p.a, p.b): p for p in tukey_rm(hand, "y", ["C", "H", "R1"])}
    assert list(pairs) == [("C", "H"), ("C", "R1"), ("H", "R1")]
    expected = {  # (diff, se², q) from the module docstring
        ("C", "H"): (-3.0, 2 / 4, 6.0),
        ("C", "R1"): (-5.0, 10 / 12, math.sqrt(60)),
        ("H", "R1"): (-2.0, 14 / 12, math.sqrt(48 / 7)),
    }
    crit = sps.studentized_range.ppf(0.95, 3, 3)
    for key, (diff, se2, q) in expected.items():
        p = pairs[key]
        assert p.diff == pytest.approx(diff)
        assert p.se == pytest.approx(math.sqrt(se2))
        assert p.q == pytest.approx(q)
        assert p.df == 3.0
        assert p.p == pytest.approx(sps.studentized_range.sf(q, 3, 3), rel=1e-9)
        half = crit / math.sqrt(2) * math.sqrt(se2)
        assert (p.ci_low, p.ci_high) == (pytest.approx(diff - half), pytest.approx(diff + half))
    # studentized_range.sf(6, 3, 3) = 0.0481: just significant; H − R1 is not.
    assert pairs[("C", "H")].p == pytest.approx(0.048068, abs=1e-5)
    assert [p.significant for p in pairs.values()] == [True, True, False]


def test_tukey_with_two_levels_gives_the_paired_t_test_p(hand):
    (pair,) = tukey_rm(hand, "y", ["C", "H"])
    t = paired_ttest(hand, "y", "C", "H")
    assert pair.p == pytest.approx(t.p, rel=1e-7)


def test_paired_t_test_matches_the_hand_computation(hand):
    t = paired_ttest(hand, "y", "C", "H")
    assert t.t == pytest.approx(-3 * math.sqrt(2))
    assert (t.df, t.n_subjects, t.mean_diff) == (3.0, 4, -3.0)
    assert t.p == pytest.approx(2 * sps.t.sf(3 * math.sqrt(2), 3))  # 0.0240
    assert t.significant


# --- degenerate data -----------------------------------------------------------------------


def test_zero_variance_gives_nan_and_a_note_not_an_error():
    data = long(np.zeros((5, 3)), ["R1", "R2", "R3"])
    a = rm_anova(data, "y", ["R1", "R2", "R3"])
    assert math.isnan(a.F) and math.isnan(a.p) and math.isnan(a.p_gg)
    assert (a.df1, a.df2) == (2.0, 8.0)
    assert "no variance" in a.note
    for pair in tukey_rm(data, "y", ["R1", "R2", "R3"]):
        assert math.isnan(pair.p) and not pair.significant and "se = 0" in pair.note
    t = paired_ttest(data, "y", "R1", "R2")
    assert math.isnan(t.t) and "identical" in t.note


def test_no_residual_variance_gives_nan_f_with_a_note():
    y = np.arange(4)[:, None] + np.array([0.0, 1.0, 3.0])  # additive: every subject alike
    a = rm_anova(long(y, ["C", "H", "R1"]), "y", ["C", "H", "R1"])
    assert math.isnan(a.F) and "residual" in a.note


def test_fewer_than_two_subjects_or_methods_give_nan_with_a_note(hand):
    one = hand[hand["subject"] == 1]
    a = rm_anova(one, "y", ["C", "H", "R1"])
    assert math.isnan(a.F) and "at least 2 subjects" in a.note
    assert all(math.isnan(p.p) for p in tukey_rm(one, "y", ["C", "H", "R1"]))
    t = paired_ttest(one, "y", "C", "H")
    assert math.isnan(t.p) and "at least 2 subjects" in t.note
    b = rm_anova(hand, "y", ["C"])
    assert math.isnan(b.F) and "at least 2 methods" in b.note


def test_a_subject_missing_a_method_is_left_out_and_named(hand):
    cut = hand[~((hand["subject"] == 3) & (hand["method"] == "H"))]
    a = rm_anova(cut, "y", ["C", "H", "R1"])
    assert a.n_subjects == 3 and "3" in a.note
    rest = hand[hand["subject"] != 3]
    assert math.isclose(a.F, rm_anova(rest, "y", ["C", "H", "R1"]).F, rel_tol=1e-9)
    pairs = tukey_rm(cut, "y", ["C", "H", "R1"])
    assert pairs[0].df == 2.0


# --- per-subject means and the whole study -------------------------------------------------


def trials_frame(n_subjects=4, methods=("C", "H", "R1", "R2", "R3"), seed=0) -> pd.DataFrame:
    """Synthetic trials: 8 per subject and method, R methods without contact."""
    rng = np.random.default_rng(seed)
    base = {"C": 25, "H": 26, "R1": 60, "R2": 35, "R3": 25}
    rows = []
    for s in range(1, n_subjects + 1):
        for m in methods:
            for trial in range(1, 9):
                rows.append(
                    {
                        "subject": s,
                        "block": 1,
                        "trial": trial,
                        "method": m,
                        "world": "hallway-1",
                        "repetition": 1,
                        "t_trial": base.get(m, 30) + rng.normal(0, 3),
                        "d_total": 40 + rng.normal(0, 1),
                        "t_collision": 0.0 if m.startswith("R") else abs(rng.normal(0.5, 0.3)),
                        "d_overshoot": 0.0 if m in ("C", "H") else abs(rng.normal(0.5, 0.2)),
                        "completed": True,
                        "log": "",
                    }
                )
    return pd.DataFrame(rows)


def test_subject_means_leave_incomplete_trials_out_except_for_contact():
    rows = [
        {"subject": 1, "method": "C", "t_trial": 10.0, "d_total": 4.0, "t_collision": 1.0,
         "d_overshoot": 0.2, "completed": True},
        {"subject": 1, "method": "C", "t_trial": 20.0, "d_total": 8.0, "t_collision": 2.0,
         "d_overshoot": 0.4, "completed": True},
        {"subject": 1, "method": "C", "t_trial": 300.0, "d_total": 9.0, "t_collision": 6.0,
         "d_overshoot": 0.0, "completed": False},
        {"subject": 1, "method": "H", "t_trial": 300.0, "d_total": 9.0, "t_collision": 3.0,
         "d_overshoot": 0.0, "completed": "false"},
    ]  # fmt: skip
    means = subject_means(pd.DataFrame(rows)).set_index("method")
    assert means.loc["C", ["t_trial", "d_total", "d_overshoot"]].tolist() == pytest.approx(
        [15.0, 6.0, 0.3]
    )
    assert means.loc["C", "t_collision"] == 3.0  # (1 + 2 + 6) / 3: every trial
    assert (means.loc["C", "n_trials"], means.loc["C", "n_completed"]) == (3, 2)
    assert math.isnan(means.loc["H", "t_trial"]) and means.loc["H", "t_collision"] == 3.0


def test_completed_must_be_boolean_and_columns_must_exist():
    frame = trials_frame(n_subjects=1, methods=("C",))
    frame["completed"] = ["maybe"] * len(frame)
    with pytest.raises(ValueError, match="completed"):
        subject_means(frame)
    with pytest.raises(ValueError, match="d_total"):
        subject_means(trials_frame(n_subjects=1).drop(columns="d_total"))


def test_study_methods_follow_the_paper_then_appearance():
    assert study_methods(["R3-RL", "R2", "C"]) == ("C", "R2", "R3-RL")
    assert study_methods(["C", "H"], declared=["H", "X", "C"]) == ("H", "C")


def test_study_stats_document_has_the_stats_json_shape():
    doc = study_stats(trials_frame()).to_dict()
    json.dumps(doc, allow_nan=False)  # NaN and inf became null
    assert doc["n_subjects"] == 4
    assert doc["methods"] == ["C", "H", "R1", "R2", "R3"]
    assert list(doc["metrics"]) == list(METRICS)
    anova_keys = {"F", "df1", "df2", "p", "eps_gg", "p_gg"}
    tukey_keys = {"a", "b", "diff", "se", "p", "significant"}
    for name in ("t_trial", "d_total"):
        m = doc["metrics"][name]
        assert set(m["means"]) == set(doc["methods"])
        assert anova_keys <= set(m["anova"])
        assert (m["anova"]["df1"], m["anova"]["df2"]) == (4, 12)
        assert len(m["tukey"]) == 10 and all(tukey_keys <= set(t) for t in m["tukey"])
        first = m["tukey"][0]
        assert (first["a"], first["b"]) == ("C", "H")
        assert first["diff"] == pytest.approx(m["means"]["C"] - m["means"]["H"])
    c = doc["metrics"]["t_collision"]
    assert {"t", "df", "p"} <= set(c["ttest_C_H"]) and c["ttest_C_H"]["df"] == 3
    assert "anova" not in c
    assert c["means"]["R1"] == 0.0
    o = doc["metrics"]["d_overshoot"]
    assert o["anova"]["methods"] == ["R1", "R2", "R3"]
    assert (o["anova"]["df1"], o["anova"]["df2"]) == (2, 6)
    assert [(t["a"], t["b"]) for t in o["tukey"]] == [("R1", "R2"), ("R1", "R3"), ("R2", "R3")]
    assert doc["incomplete_trials"]["completed_only"]["t_collision"] is False
    assert "policy" in doc["incomplete_trials"]


def test_study_stats_with_other_methods_and_without_c():
    """A later method (R3-RL) joins every test; without C the t-test is null with a note."""
    trials = trials_frame(methods=("H", "R2", "R3", "R3-RL"))
    doc = study_stats(trials).to_dict()
    assert doc["methods"] == ["H", "R2", "R3", "R3-RL"]
    assert doc["metrics"]["t_trial"]["anova"]["df1"] == 3
    t = doc["metrics"]["t_collision"]["ttest_C_H"]
    assert t["t"] is None and t["p"] is None and "C" in t["note"]
    o = doc["metrics"]["d_overshoot"]["anova"]
    assert o["methods"] == ["R2", "R3"] and o["df1"] == 1
    assert any("R1 absent" in n for n in doc["metrics"]["d_overshoot"]["notes"])


def test_study_stats_with_one_subject_reports_nulls_and_notes():
    doc = study_stats(trials_frame(n_subjects=1)).to_dict()
    assert doc["n_subjects"] == 1
    assert doc["metrics"]["t_trial"]["anova"]["F"] is None
    assert "at least 2 subjects" in doc["metrics"]["t_trial"]["anova"]["note"]
    assert doc["metrics"]["t_collision"]["ttest_C_H"]["p"] is None
    assert any("only 1 subject" in n for n in doc["notes"])
    json.dumps(doc, allow_nan=False)


# --- questionnaires ------------------------------------------------------------------------


def test_tlx_summary_raw_is_the_mean_of_six_and_has_an_anova():
    rng = np.random.default_rng(4)
    rows = []
    for s in range(1, 6):
        for m in ("C", "H", "R3"):
            rows.append({"subject": s, "block": 1, "method": m,
                         **{k: int(5 * rng.integers(0, 21)) for k in st.TLX_SCALES}})  # fmt: skip
    frame = pd.DataFrame(rows)
    tlx = tlx_summary(frame, ["C", "H", "R3"])
    raw = frame[list(st.TLX_SCALES)].mean(axis=1)
    assert tlx.scales[-1] == "raw"
    assert tlx.means["H"]["raw"] == pytest.approx(raw[frame["method"] == "H"].mean())
    assert tlx.sds["C"]["effort"] == pytest.approx(frame.loc[frame.method == "C", "effort"].std())
    assert tlx.n == {"C": 5, "H": 5, "R3": 5}
    per = tlx.per_subject
    ref = reference_rm_anova(per.pivot(index="subject", columns="method", values="raw").to_numpy())
    assert math.isclose(tlx.anova.F, ref["F"], rel_tol=1e-9)


def test_ranking_summary_counts_each_rank_per_method():
    rows = [
        {"subject": s, "question": q, "method": m, "rank": r}
        for s, order in [(1, "CHR"), (2, "RCH"), (3, "RHC")]
        for q in ("favorite", "quick")
        for r, m in enumerate({"C": "C", "H": "H", "R": "R3"}[c] for c in order)
    ]
    for row in rows:
        row["rank"] += 1
    r = ranking_summary(pd.DataFrame(rows), ["C", "H", "R3"])
    assert r.questions == ("favorite", "quick") and r.n_ranks == 3
    assert r.counts["favorite"] == {"C": [1, 1, 1], "H": [0, 2, 1], "R3": [2, 0, 1]}
    assert r.mean_rank["favorite"]["R3"] == pytest.approx(5 / 3)
    assert r.n_subjects == {"favorite": 3, "quick": 3}


def test_doctests_of_the_stats_module_run():
    assert doctest.testmod(st, raise_on_error=False).failed == 0


def test_importing_the_study_package_loads_neither_matplotlib_nor_pingouin():
    code = (
        "import sys, vsrc.study; "
        "print(sorted(m for m in ('matplotlib', 'pingouin') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_formula_path_equals_pingouin_where_both_work():
    from vsrc.analysis.stats import _anova_by_formula

    rng = np.random.default_rng(7)
    y = rng.normal(size=(9, 4)) + np.linspace(0, 1, 4)
    y[:, -1] += rng.normal(0, 2, 9)
    methods = ["C", "H", "R1", "R2"]
    a = rm_anova(long(y, methods), "y", methods)
    b = _anova_by_formula(tuple(methods), y, a.ss_method, a.ss_error, [])
    for field in ("F", "df1", "df2", "p", "eps_gg", "p_gg"):
        assert getattr(b, field) == pytest.approx(getattr(a, field), rel=1e-9), field


# --- effect sizes ---------------------------------------------------------------------------


def test_partial_eta_squared_is_the_hand_worked_share_of_the_sums_of_squares(hand):
    """η²p = SS_method / (SS_method + SS_error) = (456/9) / (456/9 + 10) = 76/91, which
    is also F df1 / (F df1 + df2) = 15.2 · 2 / (15.2 · 2 + 6)."""
    a = rm_anova(hand, "y", ["C", "H", "R1"])
    assert a.partial_eta_squared == pytest.approx(76 / 91)
    assert a.partial_eta_squared == pytest.approx(15.2 * 2 / (15.2 * 2 + 6))
    assert a.as_dict()["partial_eta_squared"] == pytest.approx(76 / 91)


@pytest.mark.filterwarnings("ignore")  # pingouin's own deprecations on pandas 3
@pytest.mark.parametrize(("seed", "n", "k"), [(0, 15, 5), (1, 8, 3), (3, 6, 2)])
def test_partial_eta_squared_matches_pingouin(seed, n, k):
    import pingouin as pg

    rng = np.random.default_rng(seed)
    y = rng.normal(size=(n, k)) + rng.normal(size=(n, 1)) + np.linspace(0, 1, k)
    methods = ["C", "H", "R1", "R2", "R3"][:k]
    data = long(y, methods)
    ref = pg.rm_anova(data, dv="y", within="method", subject="subject", effsize="np2")
    assert rm_anova(data, "y", methods).partial_eta_squared == pytest.approx(
        float(ref["np2"].iloc[0]), rel=1e-9
    )


def test_partial_eta_squared_is_nan_when_nothing_varies():
    a = rm_anova(long(np.zeros((4, 3)), ["C", "H", "R1"]), "y", ["C", "H", "R1"])
    assert math.isnan(a.partial_eta_squared)
    assert a.as_dict()["partial_eta_squared"] != a.as_dict()["partial_eta_squared"]  # NaN


def test_cohens_dz_of_each_tukey_pair_is_the_hand_worked_mean_over_sd(hand):
    """d_z = mean(d) / sd(d) of the differences in the module docstring."""
    pairs = {(p.a, p.b): p for p in tukey_rm(hand, "y", ["C", "H", "R1"])}
    assert pairs[("C", "H")].d_z == pytest.approx(-3 / math.sqrt(2))
    assert pairs[("C", "R1")].d_z == pytest.approx(-5 / math.sqrt(10 / 3))
    assert pairs[("H", "R1")].d_z == pytest.approx(-2 / math.sqrt(14 / 3))
    for p in pairs.values():  # the test's own statistic: q = √2 √n |d_z|
        assert p.q == pytest.approx(math.sqrt(2) * 2 * abs(p.d_z))
        assert p.as_dict()["d_z"] == p.d_z


def test_cohens_dz_of_the_t_test_is_t_over_root_n(hand):
    t = paired_ttest(hand, "y", "C", "H")
    assert t.d_z == pytest.approx(-3 / math.sqrt(2))
    assert t.d_z == pytest.approx(t.t / math.sqrt(t.n_subjects))
    assert t.as_dict()["d_z"] == t.d_z


def test_cohens_dz_is_nan_when_the_differences_are_all_equal():
    data = long(np.arange(4)[:, None] + np.array([0.0, 1.0, 3.0]), ["C", "H", "R1"])
    assert all(math.isnan(p.d_z) for p in tukey_rm(data, "y", ["C", "H", "R1"]))
    assert math.isnan(paired_ttest(data, "y", "C", "H").d_z)


def test_rate_limited_tests_carry_dz():
    from vsrc.analysis.stats import rate_limited_tests

    means = pd.DataFrame({"subject": [1, 1, 2, 2, 3, 3], "method": ["R1", "R1-RL"] * 3,
                          "t_trial": [20.0, 21.0, 22.0, 22.5, 21.0, 22.5],
                          "d_total": 25.0, "d_overshoot": 0.0})  # fmt: skip
    r = rate_limited_tests(means, [("R1", "R1-RL")])["R1-RL"]
    d = np.array([1.0, 0.5, 1.5])
    assert r["t_trial"]["d_z"] == pytest.approx(d.mean() / d.std(ddof=1))  # 1 / 0.5 = 2
    assert r["t_trial"]["d_z"] == pytest.approx(2.0)
    assert r["d_overshoot"]["d_z"] is None
