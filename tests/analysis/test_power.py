"""The power analysis (vsrc.analysis.power, ``vsrc study power``): the interval, the
finding syntax, the seed and subject rules, the journal (resume, refusal of other
options) and equality with the full path (``vsrc study simulate`` + the report's
scoring) on tiny studies."""

import json
import math
from dataclasses import replace

import pytest
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

from vsrc.analysis.paper import PAPER_FINDINGS, compare_with_paper
from vsrc.analysis.power import (
    JOURNAL,
    SeedTask,
    fly_seed,
    parse_finding,
    parse_subjects,
    power,
    power_table,
    proportion_ci,
    score_findings,
    study_seeds,
)
from vsrc.analysis.reading import load_study
from vsrc.analysis.stats import study_stats
from vsrc.cli import main
from vsrc.study.simulate import StudyConfig, StudyWorld, plan_study, simulate_study

# 3 methods × 1 world × 1 flight: 3 trials a subject (a study of 4 subjects: 12 trials)
SMALL = StudyConfig(methods=("C", "H", "R3"), worlds=("hallway-1",), repetitions=1,
                    max_time=60.0)  # fmt: skip
# the paper's five methods in one world, once: 5 trials a subject
FIVE = StudyConfig(worlds=("hallway-1",), repetitions=1, max_time=60.0)
# findings on collision time only: a t-test and counts, no Tukey (~0.5 s a metric)
CHEAP = ["contact_C_H", "contact_zero_R"]


# --- the confidence interval -----------------------------------------------------------


def _wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson's score interval written out: (p + z²/2n ± z √(p(1−p)/n + z²/4n²)) / (1 + z²/n)."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return centre - half, centre + half


def test_wilson_interval_on_hand_cases():
    # 5 of 10: centre 0.5, half-width 1.96/1.384 · √(0.025 + 0.0096) = 0.2634
    lo, hi = proportion_ci(5, 10)
    assert lo == pytest.approx(0.23659, abs=1e-5) and hi == pytest.approx(0.76341, abs=1e-5)
    # 0 of 20: [0, z²/n / (1 + z²/n)] = [0, 0.19207 / 1.19207]
    assert proportion_ci(0, 20) == pytest.approx((0.0, 0.16113), abs=1e-5)
    assert proportion_ci(20, 20) == pytest.approx((0.83887, 1.0), abs=1e-5)
    # 10 of 20 (the development set's R2 > R3): 29.9 %–70.1 %
    assert proportion_ci(10, 20) == pytest.approx((0.29929, 0.70071), abs=1e-5)


@given(st.integers(1, 500).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_interval_contains_the_share_and_is_symmetric(case):
    k, n = case
    lo, hi = proportion_ci(k, n)
    assert 0.0 <= lo <= k / n <= hi <= 1.0
    assert (lo, hi) == pytest.approx(_wilson(k, n), abs=1e-9)
    lo2, hi2 = proportion_ci(n - k, n)
    assert lo == pytest.approx(1 - hi2, abs=1e-12) and hi == pytest.approx(1 - lo2, abs=1e-12)


# --- the finding syntax -------------------------------------------------------------------


def test_paper_keys_and_the_syntax_parse():
    f = parse_finding("time_R2_gt_R3")
    assert (f.key, f.metric, f.finding.rule) == ("time_R2_gt_R3", "t_trial", "greater")
    a = parse_finding("anova:d_overshoot")
    assert (a.metric, a.finding) == ("d_overshoot", None)
    assert parse_finding("anova:tlx").metric == "tlx"
    p = parse_finding(" pair:d_total: R2 > H ")
    assert (p.key, p.metric, p.finding.args) == ("pair:d_total:R2>H", "d_total", (("R2", "H"),))
    q = parse_finding("pair:t_trial:R3<R2")  # the other direction: R2 > R3
    assert q.key == "pair:t_trial:R3<R2" and q.finding.args == (("R2", "R3"),)
    assert all(parse_finding(f.key).finding is f for f in PAPER_FINDINGS)


@pytest.mark.parametrize("key, says", [
    ("nope", "unknown finding 'nope'"),
    ("anova:t_collision", "no rANOVA metric 't_collision'"),
    ("anova:", "no rANOVA metric ''"),
    ("pair:tlx:R2>R3", "no Tukey metric 'tlx'"),
    ("pair:t_trial:R2", "unknown finding"),
    ("pair:t_trial:R2>R3>C", "unknown finding"),
    ("pair:t_trial:R2=R3", "unknown finding"),
])  # fmt: skip
def test_a_bad_key_is_one_line_listing_the_valid_ones(key, says):
    with pytest.raises(ValueError) as info:
        parse_finding(key)
    message = str(info.value)
    assert says in message and "\n" not in message
    assert "time_R2_gt_R3" in message and "anova:METRIC" in message
    assert "pair:METRIC:A>B" in message


def test_a_contrast_names_two_methods_of_the_study():
    with pytest.raises(ValueError, match="two different methods"):
        parse_finding("pair:t_trial:R2>R2")
    with pytest.raises(ValueError, match=r"R9 not a method of the study \(C, H, R1, R2, R3\)"):
        parse_finding("pair:t_trial:R2>R9", ("C", "H", "R1", "R2", "R3"))


def _stats(p_gg: float, diff: float, p_tukey: float) -> dict:
    """A stats.json document with only t_trial: an rANOVA and Tukey's R2 − R3."""
    means = {"C": 25.0, "H": 25.0, "R1": 60.0, "R2": 25.0 + diff, "R3": 25.0}
    return {"metrics": {"t_trial": {
        "means": means, "n": dict.fromkeys(means, 4), "n_positive": dict.fromkeys(means, 4),
        "anova": {"F": 12.5, "df1": 4, "df2": 12, "p": p_gg, "p_gg": p_gg, "eps_gg": 0.6,
                  "significant": p_gg < 0.05, "methods": list(means)},
        "tukey": [{"a": "R2", "b": "R3", "diff": diff, "p": p_tukey,
                   "significant": p_tukey < 0.05}],
    }}}  # fmt: skip


@pytest.mark.parametrize("p_gg, diff, p_tukey, pair, anova", [
    (0.001, 3.0, 0.01, "yes", "yes"),   # the finding
    (0.001, 3.0, 0.20, "no", "yes"),    # right sign, Tukey not significant
    (0.200, 3.0, 0.01, "no", "no"),     # Tukey after a rANOVA that is not significant
    (0.001, -3.0, 0.01, "no", "yes"),   # reversed
])  # fmt: skip
def test_contrasts_score_as_the_papers_rule(p_gg, diff, p_tukey, pair, anova):
    keys = ["time_R2_gt_R3", "pair:t_trial:R2>R3", "pair:t_trial:R3<R2", "anova:t_trial"]
    found = score_findings([parse_finding(k) for k in keys], _stats(p_gg, diff, p_tukey))
    assert [found[k]["agrees"] for k in keys] == [pair, pair, pair, anova]
    assert found["anova:t_trial"]["F"] == 12.5 and found["anova:t_trial"]["p_gg"] == p_gg
    assert found["time_R2_gt_R3"]["study"] == found["pair:t_trial:R2>R3"]["study"]


def test_an_anova_of_all_zeros_or_none_is_untestable():
    doc = _stats(0.001, 3.0, 0.01)
    m = doc["metrics"]["t_trial"]
    m["means"] = dict.fromkeys(m["means"], 0.0)
    m["n_positive"] = dict.fromkeys(m["means"], 0)
    assert score_findings([parse_finding("anova:t_trial")], doc)["anova:t_trial"]["agrees"] == (
        "untestable"
    )
    doc = _stats(0.001, 3.0, 0.01)
    doc["metrics"]["t_trial"]["anova"] = {"F": None, "p_gg": None, "note": "one subject"}
    verdict = score_findings([parse_finding("anova:t_trial")], doc)["anova:t_trial"]
    assert verdict["agrees"] == "untestable" and "one subject" in verdict["study"]
    no_tlx = score_findings([parse_finding("anova:tlx")], {"metrics": {}, "tlx": None})
    assert no_tlx["anova:tlx"]["agrees"] == "untestable"


# --- seeds and subjects -----------------------------------------------------------------


def test_the_seed_rule_and_its_bounds():
    assert study_seeds(5000, 20) == list(range(5000, 5020))
    assert study_seeds(0, 1) == [0]
    for seed, seeds in ((5000, 0), (-1, 3), (2**63 - 2, 3), (5000, True)):
        with pytest.raises(ValueError):
            study_seeds(seed, seeds)


def test_subjects_parse_sorted_and_distinct():
    assert parse_subjects("30,6, 10,6") == (6, 10, 30)
    assert parse_subjects([15]) == (15,)
    for bad in ("1,4", "x", "", "4,,", "2.5", [0], [True]):
        with pytest.raises(ValueError, match="subjects"):
            parse_subjects(bad)


def test_the_study_of_n_subjects_is_the_first_n_of_a_larger_one():
    small_specs, small_pilots = plan_study(replace(FIVE, subjects=3, seed=11))
    big_specs, big_pilots = plan_study(replace(FIVE, subjects=12, seed=11))
    assert small_pilots == {k: big_pilots[k] for k in (1, 2, 3)}
    assert small_specs == [s for s in big_specs if s.subject <= 3]


# --- equality with the full path ------------------------------------------------------------


def _full_path(tmp_path, config: StudyConfig) -> dict:
    """``vsrc study simulate`` then the report's scoring: verdict and numbers per key."""
    simulate_study(tmp_path / "study", config, jobs=1, progress=False)
    study = load_study(tmp_path / "study")
    stats = study_stats(study.trials, tlx=study.tlx, rankings=study.rankings,
                        methods=study.declared_methods)  # fmt: skip
    return {c.key: (c.agrees, c.study) for c in compare_with_paper(stats)}


def test_power_equals_simulate_and_the_papers_scoring(tmp_path):
    config = replace(SMALL, subjects=3, seed=7)
    full = _full_path(tmp_path, config)
    keys = [f.key for f in PAPER_FINDINGS]
    task = SeedTask(replace(config, subjects=4), (3,), tuple(map(parse_finding, keys)),
                    {w: StudyWorld.load(w) for w in config.worlds})  # fmt: skip
    entry = fly_seed(task)  # 4 subjects flown, the first 3 scored: the study of 3
    assert entry["seed"] == 7 and entry["trials"] == 12
    mine = {k: (v["agrees"], v["study"]) for k, v in entry["results"]["3"].items()}
    assert mine == full


@pytest.mark.slow
def test_power_equals_the_full_path_on_the_papers_design(tmp_path):
    """The paper's design at N = 4: ``simulate`` + ``analyze`` (the report), every
    finding's verdict, text and rANOVA statistics."""
    from vsrc.analysis.report import analyze

    config = StudyConfig(subjects=4, seed=5001)
    simulate_study(tmp_path / "study", config, jobs=1, progress=False)
    doc = analyze(tmp_path / "study", tmp_path / "report")
    full = {c["key"]: c for c in doc["paper_comparison"]}
    keys = [f.key for f in PAPER_FINDINGS]
    result = power(tmp_path / "power", keys, subjects=(4,), seeds=1, seed=5001, jobs=1,
                   progress=False)  # fmt: skip
    for key in keys:
        (mine,) = result.doc["per_seed"][key]["4"]
        c = full[key]
        assert (mine["agrees"], mine["study"]) == (c["agrees"], c["study"]), key
        if c["study_F"] is not None:
            assert mine["F"] == pytest.approx(c["study_F"], rel=1e-12)
            assert mine["p_gg"] == pytest.approx(c["study_p"], rel=1e-12)


# --- the directory: outputs, resume, refusal ---------------------------------------------


def _run(out, **kw):
    args = {"subjects": (2, 3), "seeds": 2, "seed": 40, "config": SMALL, "jobs": 1,
            "progress": False} | kw  # fmt: skip
    return power(out, CHEAP, **args)


def test_outputs_and_resume_after_a_kill(tmp_path):
    out = tmp_path / "p"
    first = _run(out)
    assert first.n_flown == 2
    header = (out / "power.csv").read_text().splitlines()[0]
    assert header == "finding,n_subjects,seeds,holds,share,ci_low,ci_high"
    assert len(first.rows) == 4 and {r["seeds"] for r in first.rows} == {2}
    doc = json.loads((out / "power.json").read_text())
    assert doc["rows"] == first.rows and doc["seeds"] == [40, 41]
    for fmt, magic in (("png", b"\x89PNG"), ("svg", b"<?xml"), ("pdf", b"%PDF")):
        assert (out / f"power.{fmt}").read_bytes().startswith(magic)
    # killed after the first seed, while writing the second's line
    lines = (out / JOURNAL).read_bytes().splitlines(keepends=True)
    assert len(lines) == 3
    (out / JOURNAL).write_bytes(lines[0] + lines[1] + lines[2][:25])
    again = _run(out)
    assert again.n_flown == 1 and again.rows == first.rows
    kept = (out / JOURNAL).read_bytes().splitlines(keepends=True)
    assert kept[:2] == lines[:2] and len(kept) == 3
    done = _run(out)  # nothing left to fly
    assert done.n_flown == 0 and done.rows == first.rows
    table = power_table(done.doc)
    assert "contact_C_H" in table and "95% CI" in table


def test_a_directory_of_other_options_is_refused_naming_them(tmp_path):
    out = tmp_path / "p"
    _run(out, seeds=1)
    with pytest.raises(ValueError) as info:
        _run(out, seeds=1, subjects=(2, 4))
    assert "--subjects: 2,3 there, 2,4 now" in str(info.value)
    with pytest.raises(ValueError, match="--seed: 40 there, 41 now"):
        _run(out, seeds=1, seed=41)
    with pytest.raises(ValueError, match="--finding: contact_C_H,contact_zero_R there, "
                                         "contact_C_H now"):  # fmt: skip
        power(out, CHEAP[:1], subjects=(2, 3), seeds=1, seed=40, config=SMALL, progress=False)
    with pytest.raises(ValueError, match="--methods: C,H,R3 there, C,H,R1,R3 now"):
        _run(out, seeds=1, config=replace(SMALL, methods=("C", "H", "R1", "R3")))


def test_a_directory_that_is_not_a_power_analysis_is_refused(tmp_path):
    (tmp_path / "trials.csv").write_text("subject\n")
    with pytest.raises(ValueError, match="holds trials.csv but no journal.jsonl: not a power"):
        _run(tmp_path, seeds=1)
    out = tmp_path / "p"
    _run(out, seeds=2)
    lines = (out / JOURNAL).read_bytes().splitlines(keepends=True)
    (out / JOURNAL).write_bytes(lines[0] + b"{oops\n" + lines[2])
    with pytest.raises(ValueError, match="journal.jsonl: line 2 is not a JSON object"):
        _run(out, seeds=2)


# --- the command ---------------------------------------------------------------------------


@pytest.mark.parametrize("args, says", [
    (["--finding", "nope"], "unknown finding 'nope'; valid: time_anova"),
    (["--finding", "pair:t_trial:R2>R9"], "R9 not a method of the study"),
    (["--finding", "time_anova", "--subjects", "1,4"], "subjects: '1' is not a whole number"),
    (["--finding", "time_anova", "--seed", "1998520", "--seeds", "10"],
     "include the lockbox seed(s) 1998524"),
    (["--finding", "time_anova", "--jobs", "2", "--scheduler", "tcp://127.0.0.1:1"],
     "give one of the two"),
    (["--finding", "time_anova", "--worker-timeout", "5"], "--worker-timeout"),
    (["--finding", "time_anova", "--methods", "C,X"], "unknown method(s) X"),
])  # fmt: skip
def test_cli_bad_input_is_one_line(tmp_path, args, says):
    result = CliRunner().invoke(main, ["study", "power", *args, "--out", str(tmp_path / "o")])
    assert result.exit_code in (1, 2)
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert says in " ".join(result.output.split())
    assert "Traceback" not in result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error")]
    assert len(errors) == 1
    assert not (tmp_path / "o").exists()


def test_cli_runs_and_prints_the_table(tmp_path):
    out = tmp_path / "o"
    args = ["study", "power", "--finding", "contact_C_H", "--subjects", "2,3", "--seeds", "1",
            "--seed", "40", "--methods", "C,H", "--worlds", "hallway-1", "--jobs", "1",
            "--no-progress", "--out", str(out)]  # fmt: skip
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    assert "contact_C_H" in result.output and "1 seed(s) flown now" in result.output
    assert (out / "power.csv").is_file()


@pytest.mark.slow
def test_a_dask_cluster_gives_the_same_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    serial = _run(tmp_path / "serial")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  worker_dashboard_address=None) as cluster:  # fmt: skip
        remote = _run(tmp_path / "remote", jobs=1, scheduler=cluster.scheduler_address)
    assert remote.rows == serial.rows
    assert remote.doc["per_seed"] == serial.doc["per_seed"]
