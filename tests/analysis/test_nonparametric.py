"""Rank tests: Friedman with Kendall's W, Wilcoxon signed-rank pairs, Holm, pinned by hand.

The hand-worked table is ``data/rankings_6x3.csv`` (6 subjects rank C, H, R3)::

    subject   C  H  R3
    1         1  2  3
    2         1  3  2
    3         2  3  1
    4         1  2  3
    5         1  3  2
    6         2  1  3
    rank sum  8 14  14      (n k (k + 1) / 2 = 36)

    χ²_F = 12 / (6 · 3 · 4) · (8² + 14² + 14²) − 3 · 6 · 4 = 456 / 6 − 72 = 4   (no ties)
    df = 2,  p = exp(−4 / 2) = 0.135335,  W = χ²_F / (n (k − 1)) = 4 / 12 = 1/3

Wilcoxon, d = a − b; |d| has four 1s (ranks 1–4, average 2.5) and two 2s (ranks 5–6,
average 5.5) in every pair:

    C − H : d = −1 −2 −1 −1 −2 +1   R+ = 2.5          R− = 18.5   T = 2.5   r = −16/21
    C − R3: d = −2 −1 +1 −2 −1 −1   R+ = 2.5          R− = 18.5   T = 2.5   r = −16/21
    H − R3: d = −1 +1 +2 −1 +1 −2   R+ = 2.5+5.5+2.5  R− = 10.5   T = 10.5  r = 0

Exact p (6 subjects, ties: every one of the 2⁶ = 64 sign flips). R+ = 2.5 a + 5.5 b with
a of the four 1s and b of the two 2s positive, C(4, a) C(2, b) ways; R+ ≤ 2.5 in
1 + 4 = 5 ways, and R+ ≥ 18.5 in 4 + 1 = 5 ways, so p(C − H) = p(C − R3) = 10/64 =
0.15625; p(H − R3) = 1. Holm over the three: 3 · 0.15625 = 0.46875, max(2 · 0.15625,
0.46875) = 0.46875, 1.
"""

import itertools
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from vsrc.analysis.nonparametric import friedman, holm, wilcoxon_pairs
from vsrc.analysis.stats import ranking_summary, tlx_summary
from vsrc.study.questionnaires import TLX_SCALES

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def ranks():
    """The hand-worked rankings as a subjects × methods table."""
    frame = pd.read_csv(DATA / "rankings_6x3.csv", comment="#")
    return frame.pivot(index="subject", columns="method", values="rank")[["C", "H", "R3"]]


def brute_force_p(d: np.ndarray) -> float:
    """Two-sided p of Wilcoxon's test by enumerating every sign flip of the nonzero
    differences (zeros dropped): the share of flips whose |R+ − mean| is at least the
    observed one. The plain reference of the exact and permutation p-values."""
    d = d[d != 0]
    r = sps.rankdata(np.abs(d))
    mean = r.sum() / 2
    observed = abs(r[d > 0].sum() - mean)
    hits = sum(
        abs(sum(rk for rk, s in zip(r, signs, strict=True) if s) - mean) >= observed - 1e-9
        for signs in itertools.product((0, 1), repeat=len(d))
    )
    return hits / 2 ** len(d)


# --- Friedman ------------------------------------------------------------------------------


def test_friedman_matches_the_hand_worked_rank_sums(ranks):
    f = friedman(ranks)
    assert (f.n_subjects, f.df, f.methods) == (6, 2.0, ("C", "H", "R3"))
    assert f.chi2 == pytest.approx(4.0)
    assert f.p == pytest.approx(math.exp(-2.0))  # χ² on 2 df: sf(x) = exp(−x/2)
    assert f.kendall_w == pytest.approx(1 / 3)
    assert not f.significant and f.note is None


def test_kendalls_w_by_its_own_formula_without_ties(ranks):
    """W = 12 S / (n² (k³ − k)), S the squared deviations of the rank sums from their mean."""
    n, k = ranks.shape
    r = ranks.sum().to_numpy(float)
    s = ((r - r.mean()) ** 2).sum()  # (8 − 12)² + 2² + 2² = 24
    assert s == 24.0
    assert friedman(ranks).kendall_w == pytest.approx(12 * s / (n**2 * (k**3 - k)))


@pytest.mark.parametrize(("seed", "n", "k"), [(0, 15, 5), (1, 7, 3), (2, 12, 4)])
def test_friedman_with_ties_matches_scipy_and_pingouin(seed, n, k):
    """TLX-like ratings (steps of 5, many ties within a subject): the tie-corrected χ²
    is scipy's, and W is pingouin's (its own tie-corrected formula)."""
    import pingouin as pg

    rng = np.random.default_rng(seed)
    y = 5.0 * rng.integers(4, 9, size=(n, k))
    table = pd.DataFrame(y, columns=["C", "H", "R1", "R2", "R3"][:k])
    f = friedman(table)
    ref = sps.friedmanchisquare(*y.T)
    assert f.chi2 == pytest.approx(ref.statistic, rel=1e-12)
    assert f.p == pytest.approx(ref.pvalue, rel=1e-12)
    long = table.reset_index(names="subject").melt(id_vars="subject", var_name="method")
    pgf = pg.friedman(long, dv="value", within="method", subject="subject")
    assert f.kendall_w == pytest.approx(float(pgf["W"].iloc[0]), rel=1e-12)


def test_friedman_on_degenerate_tables_is_nan_with_a_note():
    same = pd.DataFrame({"C": [50.0, 60.0, 40.0], "H": [50.0, 60.0, 40.0]})
    f = friedman(same)
    assert math.isnan(f.chi2) and math.isnan(f.kendall_w) and "same value" in f.note
    one = friedman(pd.DataFrame({"C": [1.0], "H": [2.0]}))
    assert math.isnan(one.p) and "at least 2 subjects" in one.note
    single = friedman(pd.DataFrame({"C": [1.0, 2.0]}))
    assert math.isnan(single.p) and "at least 2 methods" in single.note


# --- Wilcoxon ------------------------------------------------------------------------------


def test_wilcoxon_pairs_match_the_hand_worked_ranks_and_exact_p(ranks):
    pairs = {(p.a, p.b): p for p in wilcoxon_pairs(ranks)}
    assert list(pairs) == [("C", "H"), ("C", "R3"), ("H", "R3")]
    expected = {  # (R+, R−, T, r, p, p_holm) from the module docstring
        ("C", "H"): (2.5, 18.5, 2.5, -16 / 21, 10 / 64, 0.46875),
        ("C", "R3"): (2.5, 18.5, 2.5, -16 / 21, 10 / 64, 0.46875),
        ("H", "R3"): (10.5, 10.5, 10.5, 0.0, 1.0, 1.0),
    }
    for key, (r_pos, r_neg, t, r, p, p_holm) in expected.items():
        pair = pairs[key]
        assert (pair.n_subjects, pair.n_nonzero) == (6, 6)
        assert (pair.rank_sum_pos, pair.rank_sum_neg, pair.T) == (r_pos, r_neg, t)
        assert pair.rank_biserial == pytest.approx(r)
        assert pair.p == pytest.approx(p)
        assert pair.p == pytest.approx(brute_force_p((ranks[key[0]] - ranks[key[1]]).to_numpy()))
        assert pair.p_holm == pytest.approx(p_holm)
        assert pair.method == "exact (permutation)" and not pair.significant
    assert pairs[("C", "H")].median_diff == -1.0


def test_wilcoxon_without_ties_uses_the_exact_distribution():
    """Eight distinct nonzero differences: scipy's exact null distribution of T, which
    enumeration reproduces."""
    a = np.array([1.1, 2.3, 0.4, 5.0, 3.2, 2.9, 4.4, 1.7])
    b = a - np.array([0.5, -0.2, 1.3, 2.1, 0.8, -1.6, 0.3, 1.9])
    (pair,) = wilcoxon_pairs(pd.DataFrame({"R1": a, "R3": b}))
    assert pair.method == "exact"
    assert pair.p == pytest.approx(brute_force_p(a - b), rel=1e-12)
    assert pair.p == pytest.approx(sps.wilcoxon(a, b, method="exact").pvalue, rel=1e-12)
    # |d| ranks: 0.2→1, 0.3→2, 0.5→3, 0.8→4, 1.3→5, 1.6→6, 1.9→7, 2.1→8; negative: 0.2, 1.6
    assert (pair.rank_sum_pos, pair.rank_sum_neg) == (29.0, 7.0)
    assert pair.rank_biserial == pytest.approx(22 / 36)
    assert pair.p_holm == pair.p  # one pair: a family of one


def test_wilcoxon_with_many_subjects_matches_pingouin():
    """Fifteen subjects with ties and zeros: the normal approximation with the tie
    correction, as pingouin's (without a continuity correction), and its RBC."""
    import pingouin as pg

    rng = np.random.default_rng(3)
    y = 5.0 * rng.integers(4, 12, size=(15, 3))
    y[:, 1] = np.where(rng.random(15) < 0.3, y[:, 0], y[:, 1])  # some zero differences
    table = pd.DataFrame(y, columns=["C", "H", "R3"])
    pairs = wilcoxon_pairs(table)
    for pair in pairs:
        ref = pg.wilcoxon(table[pair.a], table[pair.b], correction=False)
        assert pair.method == "normal"
        assert pair.p == pytest.approx(float(ref["p_val"].iloc[0]), rel=1e-10)
        assert pair.rank_biserial == pytest.approx(float(ref["RBC"].iloc[0]), rel=1e-12)
        assert float(ref["W_val"].iloc[0]) == pytest.approx(pair.T)
        assert pair.n_nonzero == int((table[pair.a] != table[pair.b]).sum())
    adjusted = pg.multicomp([p.p for p in pairs], method="holm")[1]
    assert [p.p_holm for p in pairs] == pytest.approx(list(adjusted), rel=1e-12)


def test_a_pair_equal_for_every_subject_is_nan_and_leaves_the_family():
    table = pd.DataFrame({"C": [1.0, 2, 3, 4], "H": [1.0, 2, 3, 4], "R3": [2.0, 4, 5, 7]})
    pairs = {(p.a, p.b): p for p in wilcoxon_pairs(table)}
    same = pairs[("C", "H")]
    assert math.isnan(same.p) and math.isnan(same.p_holm) and "equal for every" in same.note
    assert same.n_nonzero == 0 and not same.significant
    # the other two are a family of two: each p doubled, at most 1 (both are 0.125)
    for key in (("C", "R3"), ("H", "R3")):
        assert pairs[key].p == pytest.approx(0.125)  # 4 positive of 4: 2 / 2⁴
        assert pairs[key].p_holm == pytest.approx(0.25)


# --- Holm ----------------------------------------------------------------------------------


def test_holm_by_hand_and_against_pingouin():
    p = [0.01, 0.04, 0.03, 0.005]
    # sorted 0.005, 0.01, 0.03, 0.04 → 4·0.005, 3·0.01, 2·0.03, max(0.06, 0.04)
    assert holm(p) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    import pingouin as pg

    rng = np.random.default_rng(0)
    q = rng.random(10) ** 3
    assert holm(q) == pytest.approx(list(pg.multicomp(q, method="holm")[1]), rel=1e-12)
    assert holm([]) == []


# --- in the questionnaire summaries ---------------------------------------------------------


def test_ranking_summary_carries_friedman_and_wilcoxon_per_question():
    frame = pd.read_csv(DATA / "rankings_6x3.csv", comment="#")
    r = ranking_summary(frame, ["C", "H", "R3"])
    assert r.friedman["favorite"].chi2 == pytest.approx(4.0)
    assert [p.p_holm for p in r.wilcoxon["favorite"]] == pytest.approx([0.46875, 0.46875, 1])
    doc = r.as_dict()
    assert doc["friedman"]["favorite"]["kendall_w"] == pytest.approx(1 / 3)
    assert doc["wilcoxon"]["favorite"][0]["rank_biserial"] == pytest.approx(-16 / 21)


def test_a_subject_who_did_not_rank_every_method_is_left_out_of_the_rank_tests():
    frame = pd.read_csv(DATA / "rankings_6x3.csv", comment="#")
    extra = pd.DataFrame({"subject": [7, 7], "question": "favorite", "method": ["C", "H"],
                          "rank": [1, 2]})  # fmt: skip
    r = ranking_summary(pd.concat([frame, extra]), ["C", "H", "R3"])
    f = r.friedman["favorite"]
    assert f.n_subjects == 6 and f.chi2 == pytest.approx(4.0) and "7" in f.note


def test_tlx_summary_tests_raw_tlx_and_every_subscale_by_ranks():
    rng = np.random.default_rng(5)
    rows = [{"subject": s, "block": b, "method": m,
             **{k: int(5 * rng.integers(0, 21)) for k in TLX_SCALES}}
            for s in range(1, 9) for b, m in enumerate(("C", "H", "R3"), start=1)]  # fmt: skip
    tlx = tlx_summary(pd.DataFrame(rows), ["C", "H", "R3"])
    assert set(tlx.friedman) == set(tlx.wilcoxon) == {*TLX_SCALES, "raw"}
    raw = tlx.per_subject.pivot(index="subject", columns="method", values="raw")
    assert tlx.friedman["raw"].chi2 == pytest.approx(sps.friedmanchisquare(*raw.T.values).statistic)
    assert len(tlx.wilcoxon["mental"]) == 3
