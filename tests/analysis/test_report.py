"""analyze(): the files it writes, their shape, and a report page that stands alone.

The study here is synthetic (no simulator): :func:`tests.analysis.synthetic.write_synthetic_study`.
"""

import html
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats as scipy_stats

from tests.analysis.synthetic import METHODS, SIGMA_INSIDE, write_synthetic_study
from vsrc.analysis.paper import PAPER_FINDINGS
from vsrc.analysis.report import analyze

pytest.importorskip("matplotlib")
pytest.importorskip("pingouin")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return write_synthetic_study(tmp_path_factory.mktemp("study") / "study-a")


@pytest.fixture(scope="module")
def analysed(study):
    doc = analyze(study)
    return study, study / "report", doc


# --- analyze --------------------------------------------------------------------------------


def test_analyze_writes_every_file_atomically(analysed):
    study, out, doc = analysed
    names = sorted(p.name for p in out.iterdir())
    figures = ("metrics", "trajectories", "exit_profile", "tlx", "rankings")
    assert names == sorted(
        [f"{f}.{x}" for f in figures for x in ("png", "svg", "pdf")]
        + ["report.html", "stats.json", "subject_means.csv"]
    )  # no temporary files left behind
    for name in figures:
        assert (out / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (out / f"{name}.pdf").read_bytes()[:5] == b"%PDF-"
        assert b"<svg" in (out / f"{name}.svg").read_bytes()[:1000]
    assert doc["figures"] == [f"{name}.png" for name in figures]
    assert doc["figure_files"] == {f: [f"{f}.png", f"{f}.svg", f"{f}.pdf"] for f in figures}


def test_the_returned_dict_is_stats_json_and_has_its_shape(analysed):
    _, out, doc = analysed

    def no_nan(token):
        raise AssertionError(f"stats.json holds {token}")

    assert json.loads((out / "stats.json").read_text(), parse_constant=no_nan) == doc
    assert doc["n_subjects"] == 6
    assert doc["methods"] == list(METHODS)
    for name in ("t_trial", "d_total", "d_overshoot"):
        m = doc["metrics"][name]
        assert {"F", "df1", "df2", "p", "eps_gg", "p_gg"} <= set(m["anova"])
        assert all({"a", "b", "diff", "se", "p", "significant"} <= set(t) for t in m["tukey"])
    assert (
        doc["metrics"]["t_trial"]["anova"]["df1"],
        doc["metrics"]["t_trial"]["anova"]["df2"],
    ) == (
        4,
        20,
    )
    assert doc["metrics"]["d_overshoot"]["anova"]["df1"] == 2
    assert {"t", "df", "p"} <= set(doc["metrics"]["t_collision"]["ttest_C_H"])
    assert len(doc["paper_comparison"]) == len(PAPER_FINDINGS)


def test_incomplete_trials_are_counted_and_kept_out_of_the_time_mean(analysed):
    study, out, doc = analysed
    trials = pd.read_csv(study / "trials.csv")
    assert doc["n_trials"] == len(trials) == 6 * 5 * 8
    assert doc["n_completed"] == len(trials) - 1
    (method,) = trials.loc[~trials["completed"], "method"]
    assert doc["incomplete_trials"]["per_method"][method] == 1
    means = pd.read_csv(out / "subject_means.csv")
    row = means[(means["subject"] == 1) & (means["method"] == method)].iloc[0]
    done = trials[(trials["subject"] == 1) & (trials["method"] == method) & trials["completed"]]
    assert row["t_trial"] == pytest.approx(done["t_trial"].mean(), rel=1e-5)
    assert row["n_completed"] == 7 and row["t_trial"] < 100  # the 300 s time-out is out


def test_report_html_stands_alone_and_says_what_it_shows(analysed):
    _, out, doc = analysed
    page = (out / "report.html").read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>")
    assert "<script" not in page and "<link" not in page
    assert not re.search(r"""(src|href)=["'](?!data:)""", page)
    images = re.findall(r'<img src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(images) == 5
    import base64

    assert all(base64.b64decode(i)[:4] == b"\x89PNG" for i in images)
    for text in (
        "<h1>Variable-scaling rate control: a simulated replication of Zhang and Khurshid's "
        "user study</h1>".replace("'", "&#x27;"),
        "6 simulated subjects",
        "239 completed",
        "Repeated-measures ANOVA",
        "Tukey",
        "paired t-test C vs H",
        "Against the paper",
        "simulation shows",
        "Incomplete trials",
        "NASA-TLX",
        "Rankings",
    ):
        assert text in page, text
    for row in doc["paper_comparison"]:
        assert html.escape(row["claim"]) in page
    head = doc["paper_headline"]
    assert head["n_findings"] == sum(row["counted"] for row in doc["paper_comparison"])
    assert head["n_findings"] == len(doc["paper_comparison"]) - 1  # contact_zero_R apart
    first = f"Against the paper: {head['counts']['yes']} of {head['n_findings']} findings"
    assert first in page
    assert page.index(first) < page.index("Against the paper</h2>")
    for verdict, label in (("partly", "Partly"), ("no", "Not reproduced"),
                           ("untestable", "Untestable")):  # fmt: skip
        assert (f"{label} ({len(head[verdict])})" in page) == bool(head[verdict])


def test_analyze_without_questionnaires_or_logs_writes_what_exists(tmp_path):
    study = write_synthetic_study(
        tmp_path / "bare", n_subjects=3, logs_for=0, incomplete=0, tlx=False, rankings=False
    )
    out = tmp_path / "elsewhere"
    doc = analyze(study, out)
    assert sorted(p.name for p in out.iterdir()) == [
        "metrics.pdf",
        "metrics.png",
        "metrics.svg",
        "report.html",
        "stats.json",
        "subject_means.csv",
    ]
    assert doc["tlx"] is None and doc["rankings"] is None
    assert not (study / "report").exists()
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "No tlx.csv" in page and "No rankings.csv" in page
    rows = {r["key"]: r for r in doc["paper_comparison"]}
    assert rows["tlx_no_effect"]["agrees"] == "untestable"
    assert rows["rank_favorite_R3"]["agrees"] == "untestable"
    assert "tlx.csv" in rows["tlx_no_effect"]["explanation"]
    assert doc["paper_headline"]["counts"]["untestable"] >= 5  # the questionnaire findings


# --- the paper's findings, decided mechanically ------------------------------------------------


def test_the_synthetic_study_agrees_with_the_paper_where_it_was_built_to(analysed):
    rows = {r["key"]: r for r in analysed[2]["paper_comparison"]}
    assert set(r["agrees"] for r in rows.values()) <= {"yes", "no", "partly", "untestable"}
    for key in (
        "time_anova",
        "time_R1_slowest",
        "time_R2_gt_R3",
        "time_R3_C_H",
        "contact_zero_R",
        "overshoot_R1_gt_R3",
    ):
        assert rows[key]["agrees"] == "yes", rows[key]
        assert rows[key]["explanation"] == ""
    assert "R1 − C = +" in rows["time_R1_slowest"]["study"]
    # built with no overshoot under C and H: the paper's "three" (1–5 of 15) is not 0
    c_h = rows["overshoot_C_H_zero"]
    assert c_h["agrees"] == "no" and 'the paper\'s "three" reads as' in c_h["explanation"]


def _doc(means, tukey, *, anova_sig=True, metric="t_trial", **extra):
    """A minimal stats document for one metric."""
    m = {
        "means": means,
        "n": {k: 5 for k in means},
        "n_positive": {k: 5 * (v > 0) for k, v in means.items()},
        "anova": {"F": 9.0, "df1": 4, "df2": 16, "p": 0.01, "eps_gg": 0.8,
                  "p_gg": 0.01 if anova_sig else 0.2, "significant": anova_sig},
        "tukey": [{"a": a, "b": b, "diff": means[a] - means[b], "se": 1.0, "p": p,
                   "significant": p < 0.05} for a, b, p in tukey],
    }  # fmt: skip
    return {"methods": list(means), "metrics": {metric: m}, **extra}


def by_key(rows):
    return {r.key: r.agrees for r in rows}


def _row(doc, key):
    from vsrc.analysis.paper import compare_with_paper

    return {r.key: r for r in compare_with_paper(doc)}[key]


def test_a_missing_significance_or_a_wrong_sign_is_no_and_some_parts_partly():
    means = {"C": 25.0, "H": 25.0, "R1": 60.0, "R2": 30.0, "R3": 32.0}
    tukey = [("C", "R1", 0.001), ("H", "R1", 0.001), ("R1", "R2", 0.2), ("R1", "R3", 0.001),
             ("R2", "R3", 0.01)]  # fmt: skip
    slow = _row(_doc(means, tukey), "time_R1_slowest")
    assert slow.agrees == "partly"  # three of four pairs significant
    assert "R1 is higher than R2 by 30 s, but not significant (Tukey p = 0.200)" in slow.explanation
    r2 = _row(_doc(means, tukey), "time_R2_gt_R3")
    assert r2.agrees == "no" and "R2 − R3 = -2 s" in r2.explanation
    # every pair right-signed, none significant (the rANOVA was not): no, not partly
    gated = _row(_doc(means, tukey, anova_sig=False), "time_R1_slowest")
    assert gated.agrees == "no" and "rANOVA was not significant" in gated.explanation


def test_a_right_sign_without_significance_is_no():
    means = {"C": 25.0, "H": 25.0, "R1": 30.0, "R2": 31.0, "R3": 28.0}
    doc = _doc(means, [("R2", "R3", 0.3)])
    r2 = _row(doc, "time_R2_gt_R3")
    assert r2.agrees == "no"
    assert "R2 is higher than R3 by 3 s, but not significant (Tukey p = 0.300)" in r2.explanation


def test_similarity_and_zero_rules():
    means = {"C": 0.5, "H": 0.0, "R1": 0.0, "R2": 0.1, "R3": 0.0}
    doc = _doc(means, [("C", "H", 0.01)], metric="t_collision")
    zero = _row(doc, "contact_zero_R")
    assert zero.agrees == "partly" and "With R2, 5 of 5 subjects" in zero.explanation
    doc = _doc({"C": 25.0, "H": 26.0, "R3": 40.0}, [("C", "H", 0.5), ("C", "R3", 0.001),
                                                    ("H", "R3", 0.3)])  # fmt: skip
    similar = _row(doc, "time_R3_C_H")
    assert similar.agrees == "partly" and "C and R3 differ significantly" in similar.explanation


def test_c_and_h_without_any_contact_are_untestable_not_agreeing():
    doc = {"methods": ["C", "H"], "metrics": {"t_collision": {
        "means": {"C": 0.0, "H": 0.0}, "n": {"C": 5, "H": 5}, "n_positive": {"C": 0, "H": 0},
        "ttest_C_H": {
        "t": None, "df": 4, "p": None, "mean_diff": 0.0, "n_subjects": 5,
        "note": "the differences C − H are identical for every subject"}}}}  # fmt: skip
    row = _row(doc, "contact_C_H")
    assert row.agrees == "untestable"
    assert "No subject touched a wall with C or H" in row.explanation
    assert "C, H: 0 s for every subject" in row.study


def test_a_t_test_on_real_contact_still_decides():
    doc = {"methods": ["C", "H"], "metrics": {"t_collision": {
        "means": {"C": 0.4, "H": 0.3}, "n": {"C": 5, "H": 5}, "n_positive": {"C": 3, "H": 2},
        "ttest_C_H": {"t": 1.1, "df": 4, "p": 0.33, "mean_diff": 0.1,
                      "n_subjects": 5}}}}  # fmt: skip
    assert _row(doc, "contact_C_H").agrees == "yes"


def test_an_overshoot_anova_on_all_zeros_is_untestable_but_zero_contact_stays_yes():
    zeros = {"C": 0.0, "H": 0.0, "R1": 0.0, "R2": 0.0, "R3": 0.0}
    doc = _doc(zeros, [("R1", "R3", float("nan"))], metric="d_overshoot")
    doc["metrics"]["d_overshoot"]["anova"] = {"F": None, "p": None, "p_gg": None,
        "methods": ["R1", "R2", "R3"], "significant": False, "note": "no variance"}  # fmt: skip
    from vsrc.analysis.paper import compare_with_paper

    rows = {r.key: r for r in compare_with_paper(doc)}
    assert rows["overshoot_anova"].agrees == "untestable"
    assert "Every subject's value is 0 with R1, R2 and R3" in rows["overshoot_anova"].explanation
    why = rows["overshoot_R3_gt_C_H"].explanation
    assert why == "Every subject's value is 0 with R3, C and H: there is nothing to test."
    assert rows["overshoot_R1_gt_R3"].agrees == "untestable"
    assert rows["overshoot_R3_gt_C_H"].agrees == "untestable"
    assert rows["overshoot_C_H_zero"].agrees == "no"  # none overshoots: not the paper's three
    contact = _doc(zeros, [], metric="t_collision")
    assert _row(contact, "contact_zero_R").agrees == "yes"  # all zeros IS the finding


def test_the_anova_findings_carry_the_papers_f_beside_the_studys():
    means = {"C": 25.0, "H": 25.0, "R1": 60.0, "R2": 30.0, "R3": 32.0}
    row = _row(_doc(means, []), "time_anova")
    assert row.paper_F == 99.82 and row.study_F == 9.0 and row.study_p == 0.01
    assert row.as_dict()["paper_F"] == 99.82
    assert _row(_doc(means, []), "time_R1_slowest").paper_F is None


def test_the_headline_counts_the_verdicts():
    from vsrc.analysis.paper import AGREES, compare_with_paper, paper_headline

    means = {"C": 25.0, "H": 25.0, "R1": 60.0, "R2": 30.0, "R3": 32.0}
    tukey = [("C", "R1", 0.001), ("H", "R1", 0.001), ("R1", "R2", 0.001), ("R1", "R3", 0.001),
             ("R2", "R3", 0.3)]  # fmt: skip
    rows = compare_with_paper(_doc(means, tukey))
    head = paper_headline(rows)
    assert head["n_findings"] == len(rows) - 1 == sum(head["counts"].values())
    assert head["by_construction"] == {"contact_zero_R": by_key(rows)["contact_zero_R"]}
    assert set(head["counts"]) == set(AGREES)
    by = {r.key: r.agrees for r in rows if r.counted}
    assert by["time_anova"] == by["time_R1_slowest"] == "yes"
    assert by["time_R2_gt_R3"] == "no"
    assert head["counts"]["yes"] == sum(v == "yes" for v in by.values())
    assert head["text"].startswith(f"{head['counts']['yes']} of {len(rows) - 1} findings")
    assert "By construction, not counted: collision time: zero for R1, R2, R3" in head["text"]
    assert "Not reproduced: trial time: R2 > R3" in head["text"]
    assert "Untestable: " in head["text"] and "NASA-TLX: no effect of the method" in head["text"]
    assert "time_R2_gt_R3" in head["no"] and "tlx_no_effect" in head["untestable"]


def test_ranking_rules_count_ties_as_partly_and_counts_as_the_paper_gives_them():
    counts = {"quick": {"C": [2, 1], "R3": [2, 1]}, "favorite": {"C": [9, 6], "R3": [6, 9]}}
    doc = {"methods": ["C", "R3"], "metrics": {}, "rankings": {
        "methods": ["C", "R3"], "n_ranks": 2, "counts": counts,
        "n_subjects": {"favorite": 15, "quick": 3}}}  # fmt: skip
    quick = _row(doc, "rank_quick_C_R3")  # no count in the paper: the leaders, ties partly
    assert quick.agrees == "yes"
    fav = _row(doc, "rank_favorite_R3")  # "9 of 15": 7–11; 6 is a plurality of none
    assert fav.agrees == "no" and "reads as 7–11" in fav.explanation
    counts["favorite"]["R3"] = [7, 8]
    assert _row(doc, "rank_favorite_R3").agrees == "yes"
    last = _row(doc, "rank_quick_R1_last")
    assert last.agrees == "untestable"  # R1 was not in this study


def test_the_papers_words_are_read_the_same_everywhere():
    from vsrc.analysis.paper import reading

    assert [reading(w, 15) for w in ("nearly all", "about half", "three")] == [
        (13, 15), (5, 10), (1, 5)]  # fmt: skip
    assert reading(14, 15) == (12, 15) and reading(9, 15) == (7, 11) and reading(7, 15) == (5, 9)
    assert reading("nearly all", 6) == (6, 6) and reading("about half", 6) == (2, 4)


def test_an_anova_must_come_from_the_method_the_paper_names():
    means = {"C": 25.0, "H": 25.0, "R1": 30.0, "R2": 60.0, "R3": 32.0}  # R2, not R1, slowest
    row = _row(_doc(means, []), "time_anova")
    assert row.agrees == "no" and "not from R1: the highest mean is R2's" in row.explanation
    means["R1"] = 70.0
    assert _row(_doc(means, []), "time_anova").agrees == "yes"


def test_overshoot_counts_are_scored_as_counts():
    means = {"C": 0.0, "H": 0.1, "R1": 0.5, "R2": 0.4, "R3": 0.2}
    doc = _doc(means, [], metric="d_overshoot")
    m = doc["metrics"]["d_overshoot"]
    m["n"] = dict.fromkeys(means, 15)
    m["n_positive"] = {"C": 2, "H": 4, "R1": 14, "R2": 13, "R3": 7}
    assert _row(doc, "overshoot_R2_gt_R3").agrees == "yes"  # no test needed
    assert _row(doc, "overshoot_R1_nearly_all").agrees == "yes"
    assert _row(doc, "overshoot_C_H_zero").agrees == "yes"
    m["n_positive"].update(R2=12, H=7)
    assert _row(doc, "overshoot_R2_gt_R3").agrees == "partly"
    row = _row(doc, "overshoot_C_H_zero")
    assert row.agrees == "partly" and "With H, 7 of 15" in row.explanation


def test_doctests_of_the_paper_module_run():
    import doctest

    from vsrc.analysis import paper

    assert doctest.testmod(paper, raise_on_error=False).failed == 0


@pytest.mark.slow
def test_a_study_with_r3_and_r3_rl_gets_the_rate_limit_section(tmp_path):
    """Both R3 and R3-RL present: a table of their means and changes, and the exit close-up."""
    study_dir = write_synthetic_study(tmp_path / "rl", n_subjects=4, methods=("C", "R3", "R3-RL"),
                                      tlx=False, rankings=False)  # fmt: skip
    doc = analyze(study_dir)
    page = (study_dir / "report" / "report.html").read_text()
    assert "Rate-limited scale: R3 against R3-RL" in page
    assert "exit.png" in doc["figures"] and (study_dir / "report" / "exit.png").stat().st_size
    assert set(doc["overshoot_share"]) == {"C", "R3", "R3-RL"}
    assert all(0.0 <= v <= 1.0 for v in doc["overshoot_share"].values())
    without = write_synthetic_study(tmp_path / "plain", n_subjects=3, methods=("C", "R3"),
                                    tlx=False, rankings=False)  # fmt: skip
    analyze(without)
    assert "R3-RL" not in (without / "report" / "report.html").read_text()


def _figure_numbers(page: str) -> list[int]:
    return [int(n) for n in re.findall(r"<b>Fig\. (\d+)\.</b>", page)]


@pytest.mark.slow
def test_every_x_and_x_rl_pair_gets_a_block_and_the_exit_profile(tmp_path):
    """R1/R1-RL and R3/R3-RL: one row block each, the exit close-up of all four, the
    exit profile of every method in stats.json and on the page, figures numbered 1, 2, …"""
    methods = ("C", "R1", "R1-RL", "R3", "R3-RL")
    study_dir = write_synthetic_study(tmp_path / "pairs", n_subjects=3, methods=methods,
                                      tlx=False, rankings=False)  # fmt: skip
    doc = analyze(study_dir)
    page = (study_dir / "report" / "report.html").read_text()
    assert "<h2>Rate-limited scale: R1 against R1-RL, R3 against R3-RL</h2>" in page
    assert "<b>R1 → R1-RL</b>" in page and "<b>R3 → R3-RL</b>" in page
    assert "paths at the hallway exit, R1, R1-RL, R3, R3-RL" in page
    assert "a jump of σ at 0 is what the limiter removes" in page
    assert "Scale at the hallway exit" not in page  # the profile sits in the pair section
    assert doc["figures"] == ["metrics.png", "trajectories.png", "exit.png", "exit_profile.png"]
    assert _figure_numbers(page) == [1, 2, 3, 4]
    profile = doc["exit_profile"]
    assert list(profile) == list(methods)
    keys = {"s", "sigma_median", "sigma_q1", "sigma_q3", "speed_median", "n"}
    assert all(keys <= set(p) for p in profile.values())
    s = np.array(profile["C"]["s"])
    assert s.tolist() == pytest.approx(np.arange(-2.875, 1.5, 0.25).tolist())

    def sigma(method, centre):  # the median σ of the bin with that centre
        return profile[method]["sigma_median"][int(np.argmin(abs(s - centre)))]

    # synthetic_sigma: C 1; R1, R3 0.4 before the exit and 1 after; -RL a ramp
    assert sigma("C", -1.125) == pytest.approx(1.0) and sigma("C", 0.625) == pytest.approx(1.0)
    assert sigma("R1", -0.125) == pytest.approx(SIGMA_INSIDE)
    assert sigma("R1", 0.375) == pytest.approx(1.0)
    assert sigma("R1-RL", 0.375) == pytest.approx(SIGMA_INSIDE + 0.6 * 0.375, abs=0.03)
    assert profile["R3"]["n"][int(np.argmin(abs(s - 0.125)))] > 0
    assert (study_dir / "report" / "exit_profile.png").stat().st_size
    assert any("Table I defaults" in n for n in doc["notes"])  # no params in protocol.json
    # The paired test of each X-RL against X, from the subject means beside the report.
    assert set(doc["rate_limited"]) == {"R1-RL", "R3-RL"}
    means = pd.read_csv(study_dir / "report" / "subject_means.csv")
    x = means[means["method"] == "R3"].set_index("subject")["t_trial"]
    y = means[means["method"] == "R3-RL"].set_index("subject")["t_trial"].loc[x.index]
    d = (y - x).to_numpy()
    t = d.mean() / (d.std(ddof=1) / np.sqrt(len(d)))
    test = doc["rate_limited"]["R3-RL"]["t_trial"]
    # (subject_means.csv keeps 6 significant digits)
    assert test["n"] == 3 and test["t"] == pytest.approx(t, rel=1e-3)
    assert test["p"] == pytest.approx(2 * scipy_stats.t.sf(abs(t), len(d) - 1), rel=1e-3)
    assert "paired t p" in page
    assert doc["scale_rate"] == 0.25 and "rise at most 0.25 per second" in page


def test_a_study_without_rate_limited_methods_still_shows_the_exit_profile(analysed):
    """No X-RL: the exit profile gets a section of its own after the trajectories."""
    _, out, doc = analysed
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "Rate-limited scale" not in page
    assert page.index("<h2>Trajectories") < page.index("<h2>Scale at the hallway exit")
    assert page.index("<h2>Scale at the hallway exit") < page.index("<h2>NASA-TLX")
    assert "a flat σ ≈ 1 means there is no jump to limit" in page
    assert list(doc["exit_profile"]) == list(METHODS)
    assert _figure_numbers(page) == [1, 2, 3, 4, 5]


def test_the_names_report_exported_before_the_split_are_still_there():
    """vsrc.analysis.report re-exports what it defined before reading, statistics and HTML
    moved out (the docs, experiments/overshoot.py and older scripts import them)."""
    from vsrc.analysis import exitprofile, html, reading, report, stats

    homes = {"analyze": report, "render_html": html, "exit_profiles": exitprofile,
             "rate_limited_pairs": stats, "rate_limited_tests": stats,
             "study_title": report}  # fmt: skip
    for name in report.__all__:
        assert getattr(report, name) is getattr(homes.get(name, reading), name), name
    import vsrc.analysis

    assert all(hasattr(vsrc.analysis, name) for name in vsrc.analysis.__all__)


# --- a report for a paper: effect sizes, rank tests, title, headline, citation, export -------


def test_the_page_shows_effect_sizes_rank_tests_and_how_to_cite(analysed):
    _, out, doc = analysed
    page = (out / "report.html").read_text(encoding="utf-8")
    for text in ("<th>η²p</th>", "<th>d<sub>z</sub></th>", "Rank tests", "Kendall's W",
                 "raw TLX: Wilcoxon signed-rank pairs", "p (Holm)", "How to cite",
                 "@misc{zhang_khurshid_variable_scaling", "@software{vsrc_",
                 "Also metrics.svg, metrics.pdf beside this page."):  # fmt: skip
        assert text in page, text
    eta = doc["metrics"]["t_trial"]["anova"]["partial_eta_squared"]
    assert f'<td class="num">{eta:.2f}</td>' in page
    for q in doc["rankings"]["questions"]:
        f = doc["rankings"]["friedman"][q]
        assert f"Friedman: χ²({f['df']:.0f}) = {f['chi2']:.2f}" in page
    assert doc["citations"]["paper"]["title"].startswith("Variable-Scaling Rate Control")


def test_the_paper_s_design_is_compared_and_its_headline_kept(analysed):
    _, _, doc = analysed
    assert doc["paper_protocol"] == {"matches": True, "differences": [], "compared": True}
    assert doc["headline"]["about"] == "paper"
    assert doc["headline"]["text"] == doc["paper_headline"]["text"]
    assert doc["title"] == (
        "Variable-scaling rate control: a simulated replication of Zhang and Khurshid's user study"
    )


def test_a_study_that_is_not_the_paper_s_says_what_it_found(tmp_path):
    study = write_synthetic_study(tmp_path / "s", n_subjects=4, methods=("C", "H", "R3"),
                                  logs_for=0)  # fmt: skip
    doc = analyze(study)
    assert doc["paper_comparison"] == [] and doc["paper_headline"]["n_findings"] == 0
    assert doc["paper_protocol"]["matches"] is False and not doc["paper_protocol"]["compared"]
    assert "R1, R2 are not in the study" in doc["paper_headline"]["text"]
    assert doc["headline"]["about"] == "study"
    assert doc["headline"]["lines"][0].startswith("Trial time: ")
    assert doc["title"] == (
        "Variable-scaling rate control: a simulated study of C, H, R3 in hallway-1, hallway-2, "
        "hallway-3, hallway-4"
    )
    page = (study / "report" / "report.html").read_text(encoding="utf-8")
    assert "What this study found." in page and "Against the paper: " not in page
    assert "not scored against the paper" in page and "--paper-comparison" in page
    forced = analyze(study, tmp_path / "forced", paper_comparison=True)
    assert len(forced["paper_comparison"]) == len(PAPER_FINDINGS)
    assert forced["headline"]["about"] == "paper" and not forced["paper_protocol"]["matches"]


@pytest.fixture(scope="module")
def bare(tmp_path_factory):
    """The paper's design without logs (no trajectory figures: a quicker analysis)."""
    return write_synthetic_study(tmp_path_factory.mktemp("bare") / "s", n_subjects=4, logs_for=0)


def test_the_comparison_can_be_turned_off_and_the_title_given(bare, tmp_path):
    doc = analyze(bare, tmp_path / "off", paper_comparison=False, title="  Pilot study 3  ")
    assert doc["paper_comparison"] == [] and doc["paper_protocol"]["matches"] is True
    assert doc["paper_headline"]["text"] == (
        "Not compared with the paper: turned off (--no-paper-comparison)."
    )
    assert doc["title"] == "Pilot study 3"
    page = (tmp_path / "off" / "report.html").read_text(encoding="utf-8")
    assert "<title>Pilot study 3</title>" in page and "<h1>Pilot study 3</h1>" in page


def test_the_protocol_s_title_is_the_default():
    from vsrc.analysis.paper import ProtocolMatch
    from vsrc.analysis.reading import Study
    from vsrc.analysis.report import study_title

    trials = pd.DataFrame({"world": ["hallway-1"]})
    given = Study(Path("x"), trials, protocol={"kind": "real", "title": " Lab study, May "})
    assert study_title(given, ["C"], ProtocolMatch(True)) == "Lab study, May"
    named = Study(Path("x"), trials, protocol={"name": "pilot"})
    assert study_title(named, ["C"], ProtocolMatch(True)) == "pilot"
    real = Study(Path("x"), trials, protocol={"kind": "real"})
    assert study_title(real, ["C"], ProtocolMatch(True)) == (
        "Variable-scaling rate control: a replication of Zhang and Khurshid's user study"
    )
    many = Study(Path("x"), pd.DataFrame({"world": list("abcde")}))
    assert study_title(many, ["C"], ProtocolMatch(False)).endswith("a user study of C in 5 worlds")


def test_export_wide_writes_the_tables_and_a_bad_export_writes_nothing(bare, tmp_path):
    study = bare
    doc = analyze(study, tmp_path / "r", export=("wide",))
    assert doc["exports"] == ["wide/t_trial.csv", "wide/d_total.csv", "wide/t_collision.csv",
                              "wide/d_overshoot.csv", "wide/tlx.csv", "wide/rankings.csv",
                              "wide/codebook.csv"]  # fmt: skip
    wide = pd.read_csv(tmp_path / "r" / "wide" / "t_trial.csv", index_col="subject")
    means = pd.read_csv(tmp_path / "r" / "subject_means.csv").set_index(["subject", "method"])
    assert wide.loc[2, "t_trial_R2"] == pytest.approx(means.loc[(2, "R2"), "t_trial"], rel=1e-5)
    with pytest.raises(ValueError, match="export: unknown 'long'; known: wide"):
        analyze(study, tmp_path / "bad", export=("long",))
    assert not (tmp_path / "bad").exists()


def test_an_unwritable_report_directory_is_refused_before_the_work(study, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(OSError, match="cannot write the report there"):
        analyze(study, blocker / "report")
