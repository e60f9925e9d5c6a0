"""Simulated questionnaires (vsrc.study.simquest, docs/questionnaires.md): the features of a
trial, each mechanism of the answer model, the session's file formats, and a simulated study
that `vsrc study analyze` reads like a real one."""

import json
import math
import time
from dataclasses import fields, replace

import numpy as np
import pandas as pd
import pytest

from vsrc.study.questionnaires import RANKING_QUESTIONS, TLX_SCALES
from vsrc.study.simquest import (
    EXPERIENCE_FEATURES,
    QUESTIONNAIRE_SPACE,
    RANKING_COLUMNS,
    TLX_COLUMNS,
    QuestionnaireModel,
    add_questionnaires,
    answer_questionnaires,
    method_costs,
    trial_experience,
    write_questionnaires,
)

METRICS0 = {"t_trial": 10.0, "d_total": 20.0, "t_collision": 0.0, "d_overshoot": 0.0}


def _columns(n=1000, stick=0.5, gain=5.0, clearance=1.0, **override):
    """A straight flight: constant stick along x, speed = gain · stick, button at the end."""
    stick = np.broadcast_to(np.asarray(stick, dtype=float), (n,)).copy()
    gain = np.broadcast_to(np.asarray(gain, dtype=float), (n,)).copy()
    cols = {
        "t": np.arange(n) / 100,
        "x": np.linspace(0, 10, n),
        "y": np.zeros(n),
        "vx": gain * stick,
        "vy": np.zeros(n),
        "stick_x": stick,
        "stick_y": np.zeros(n),
        "cmd_x": gain * stick,
        "cmd_y": np.zeros(n),
        "contact": np.zeros(n, bool),
        "clearance": np.broadcast_to(np.asarray(clearance, dtype=float), (n,)).copy(),
        "target": np.zeros(n, int),
        "button": np.r_[np.zeros(n - 1, bool), True],
    }
    cols.update(override)
    return cols


# --- trial_experience ----------------------------------------------------------------------


def test_a_calm_flight_has_no_effort_block_close_call_or_surprise():
    e = trial_experience(_columns(), METRICS0, None)
    assert tuple(e) == EXPERIENCE_FEATURES
    assert e["t_trial"] == 10.0 and e["d_total"] == 20.0
    assert e["stop_share"] == e["blocked_share"] == e["near_share"] == e["surprise"] == 0.0
    assert e["completed"] == 1.0


def test_each_feature_measures_what_it_says():
    n = 1000
    half = np.r_[np.zeros(n // 2), np.ones(n // 2)]
    stop = trial_experience(_columns(stick=0.5 + 0.5 * half), METRICS0, None)
    assert stop["stop_share"] == pytest.approx(0.5)
    blocked = trial_experience(_columns(stick=0.8, gain=5.0 * (1 - half)), METRICS0, None)
    assert blocked["blocked_share"] == pytest.approx(0.5)
    near = trial_experience(_columns(clearance=1.0 - 0.9 * half), METRICS0, None)
    assert near["near_share"] == pytest.approx(0.5)  # close and fast (2.5 m/s)
    creep = trial_experience(_columns(stick=0.1, clearance=0.1), METRICS0, None)
    assert creep["near_share"] == 0.0  # close but slow: no close call
    jump = trial_experience(_columns(gain=np.r_[np.full(900, 2.0), np.full(100, 6.0)]),
                            METRICS0, None)  # fmt: skip
    assert jump["surprise"] == pytest.approx(2.0)  # the gain tripled: 6 / 2 − 1
    lost = trial_experience(_columns(button=np.zeros(n, bool)), METRICS0, None)
    assert lost["completed"] == 0.0


def test_completed_checks_the_last_target_of_the_world():
    from vsrc.sim.world import load_world

    world = load_world("hallway-1")
    last = len(world.targets) - 1
    centre = world.targets[last].center
    n = 200
    cols = _columns(n, target=np.full(n, last), x=np.full(n, centre[0]), y=np.full(n, centre[1]))
    assert trial_experience(cols, METRICS0, world)["completed"] == 1.0
    away = dict(cols, x=np.full(n, centre[0] + 5.0))
    assert trial_experience(away, METRICS0, world)["completed"] == 0.0
    early = dict(cols, target=np.full(n, last - 1))
    assert trial_experience(early, METRICS0, world)["completed"] == 0.0


def test_trial_experience_handles_an_empty_log_and_missing_metrics():
    empty = {k: v[:0] for k, v in _columns().items()}
    e = trial_experience(empty, METRICS0, None)
    assert e["stop_share"] == 0.0 and e["completed"] == 0.0
    e = trial_experience(_columns(), dict(METRICS0, t_trial=math.nan), None)
    assert e["t_trial"] == pytest.approx(9.99)  # the time flown


def test_trial_experience_is_cheap():
    cols = _columns(1500, stick=np.linspace(0, 1, 1500), clearance=np.linspace(0, 2, 1500))
    trial_experience(cols, METRICS0, None)
    t0 = time.perf_counter()
    for _ in range(200):
        trial_experience(cols, METRICS0, None)
    per_trial = (time.perf_counter() - t0) / 200
    assert per_trial < 1e-3  # measured ~0.1 ms on a shared 2-core machine


# --- the model ---------------------------------------------------------------------------


def _experiences(subject=1, **per_method):
    """Two trials per method (one block each); per_method maps method → feature overrides."""
    base = {"t_trial": 15.0, "d_total": 25.0, "t_collision": 0.0, "d_overshoot": 0.0,
            "stop_share": 0.0, "blocked_share": 0.0, "near_share": 0.0, "surprise": 0.3,
            "completed": 1.0}  # fmt: skip
    rows = []
    for block, (method, over) in enumerate(per_method.items(), start=1):
        for world in ("hallway-1", "hallway-2"):
            rows.append({"subject": subject, "block": block, "method": method, "world": world,
                         **base, **over})  # fmt: skip
    return pd.DataFrame(rows)


PLAIN = _experiences(C={}, H={}, R1={"t_trial": 25.0}, R2={}, R3={})


def _many(experiences, n=60, seed=0, model=QuestionnaireModel()):  # noqa: B008
    rng = np.random.default_rng(seed)
    tlx, ranks = [], []
    for s in range(1, n + 1):
        t, r = answer_questionnaires(s, experiences.assign(subject=s), rng, model)
        tlx += t
        ranks += r
    return pd.DataFrame(tlx), pd.DataFrame(ranks)


def test_answers_have_the_sessions_keys_ranges_and_permutations():
    tlx, ranks = answer_questionnaires(3, PLAIN, np.random.default_rng(1))
    assert len(tlx) == 5 and all(tuple(r) == TLX_COLUMNS for r in tlx)
    assert [r["block"] for r in tlx] == [1, 2, 3, 4, 5]
    assert [r["method"] for r in tlx] == ["C", "H", "R1", "R2", "R3"]
    for row in tlx:
        assert row["subject"] == 3
        for s in TLX_SCALES:
            assert isinstance(row[s], int) and 0 <= row[s] <= 100 and row[s] % 5 == 0
    assert len(ranks) == 3 * 5 and all(tuple(r) == RANKING_COLUMNS for r in ranks)
    for q in RANKING_QUESTIONS:
        rows = [r for r in ranks if r["question"] == q]
        assert sorted(r["rank"] for r in rows) == [1, 2, 3, 4, 5]
        assert sorted(r["method"] for r in rows) == ["C", "H", "R1", "R2", "R3"]
    assert [r["question"] for r in ranks][::5] == list(RANKING_QUESTIONS)


def test_answers_are_determined_by_the_rng():
    a = answer_questionnaires(1, PLAIN, np.random.default_rng(7))
    b = answer_questionnaires(1, PLAIN, np.random.default_rng(7))
    assert a == b
    many = {json.dumps(answer_questionnaires(1, PLAIN, np.random.default_rng(s))) for s in range(8)}
    assert len(many) > 1  # subjects differ


def test_a_much_slower_method_is_ranked_last_to_be_quick():
    _, ranks = _many(PLAIN)
    quick = ranks[ranks["question"] == "quick"]
    last = quick[quick["rank"] == 5]["method"].value_counts()
    assert last.get("R1", 0) >= 0.8 * 60


def test_the_fastest_method_is_the_first_choice_to_be_quick():
    exp = _experiences(C={"t_trial": 12.0}, H={"t_trial": 16.0}, R3={"t_trial": 16.0})
    _, ranks = _many(exp)
    first = ranks[(ranks["question"] == "quick") & (ranks["rank"] == 1)]["method"].value_counts()
    assert first.get("C", 0) >= 0.6 * 60


def test_contact_and_close_calls_lower_the_complex_ranking():
    safe = _experiences(C={}, H={}, R3={})
    risky = _experiences(C={"t_collision": 1.5, "near_share": 0.2}, H={}, R3={})
    mean = {}
    for name, exp in (("safe", safe), ("risky", risky)):
        _, ranks = _many(exp)
        q = ranks[(ranks["question"] == "complex") & (ranks["method"] == "C")]
        mean[name] = q["rank"].mean()
    assert mean["risky"] > mean["safe"] + 0.5  # a worse (larger) rank


def test_effort_lowers_the_ranks_and_raises_physical_demand():
    exp = _experiences(C={}, H={}, R3={"stop_share": 0.5})
    tlx, ranks = _many(exp)
    fav = ranks[ranks["question"] == "favorite"].groupby("method")["rank"].mean()
    assert fav["R3"] > fav["C"]
    per = tlx.groupby("method")[["physical", "effort", "temporal"]].mean()
    assert per.loc["R3", "physical"] > per.loc["C", "physical"] + 3
    assert per.loc["R3", "effort"] > per.loc["C", "effort"] + 3


def test_time_raises_temporal_demand_and_failure_raises_performance():
    model = QuestionnaireModel()
    exp = _experiences(C={}, R1={"t_trial": 30.0}, R3={"completed": 0.0})
    tlx, _ = _many(exp, model=model)
    per = tlx.groupby("method")[["temporal", "performance"]].mean()
    assert per.loc["R1", "temporal"] > per.loc["C", "temporal"] + 0.5 * model.tlx_time
    assert per.loc["R3", "performance"] > per.loc["C", "performance"] + 10


def test_tlx_has_a_large_between_subject_spread_and_small_method_terms():
    tlx, _ = _many(PLAIN)
    tlx["raw"] = tlx[list(TLX_SCALES)].mean(axis=1)
    between = tlx.groupby("subject")["raw"].mean().std()
    within = tlx.groupby("method")["raw"].mean()
    assert between > 8
    assert within.max() - within.min() < between


def test_method_costs_are_relative_to_the_subjects_fastest_method():
    costs = method_costs(PLAIN)
    assert list(costs.index) == ["C", "H", "R1", "R2", "R3"]
    assert costs.loc["C", "time"] == 0.0 and costs.loc["R1", "time"] == pytest.approx(25 / 15 - 1)
    contact = method_costs(_experiences(C={"t_collision": 1.5}, H={}))
    assert contact.loc["C", "risk"] == pytest.approx(QuestionnaireModel().contact_risk * 0.1)


def test_a_block_with_two_methods_or_no_rows_is_an_error():
    bad = PLAIN.copy()
    bad.loc[0, "method"] = "H"
    with pytest.raises(ValueError, match="more than one method"):
        answer_questionnaires(1, bad, np.random.default_rng(0))
    with pytest.raises(ValueError, match="no experiences"):
        answer_questionnaires(1, PLAIN.iloc[:0], np.random.default_rng(0))


def test_the_model_checks_its_parameters_and_the_space_bounds_them():
    with pytest.raises(ValueError, match="weight_sd"):
        QuestionnaireModel(weight_sd=-1)
    names = {f.name for f in fields(QuestionnaireModel)}
    defaults = QuestionnaireModel()
    for name, (lo, hi) in QUESTIONNAIRE_SPACE.items():
        assert name in names and lo < hi
        assert lo <= getattr(defaults, name) <= hi, name
    replace(defaults, time_quick=1.0)  # a calibration replaces fields
    with pytest.raises(ValueError, match="unknown ranking question"):
        defaults.weights("fastest")


# --- the files -----------------------------------------------------------------------------


def test_the_columns_are_the_sessions():
    from vsrc.app import session

    assert TLX_COLUMNS == session.TLX_COLUMNS
    assert RANKING_COLUMNS == session.RANKING_COLUMNS


def test_the_files_are_written_as_the_session_writes_them(tmp_path):
    from vsrc.app import session

    rng = np.random.default_rng(3)
    tlx, ranks = [], []
    for s in (2, 1):  # out of order: the writer sorts
        t, r = answer_questionnaires(s, PLAIN.assign(subject=s), rng)
        tlx += t[::-1]
        ranks += r[::-1]
    write_questionnaires(tmp_path, tlx, ranks)
    # the session's own writer on the same rows, sorted as StudySession.save_* sort them
    ref = tmp_path / "ref"
    ref.mkdir()
    frame = pd.DataFrame(tlx, columns=list(session.TLX_COLUMNS))
    session._write_table(ref / "tlx.csv", session.TLX_COLUMNS,
                         frame.sort_values(["subject", "block"], kind="stable"))  # fmt: skip
    frame = pd.DataFrame(ranks, columns=list(session.RANKING_COLUMNS))
    order = {q: i for i, q in enumerate(RANKING_QUESTIONS)}
    frame = frame.assign(_q=frame["question"].map(order))
    frame = frame.sort_values(["subject", "_q", "rank"], kind="stable")
    session._write_table(ref / "rankings.csv", session.RANKING_COLUMNS, frame)
    for name in ("tlx.csv", "rankings.csv"):
        assert (tmp_path / name).read_bytes() == (ref / name).read_bytes(), name
    back = session.read_tlx(tmp_path)
    assert list(back.columns) == list(TLX_COLUMNS) and len(back) == 10
    assert back["subject"].tolist() == [1] * 5 + [2] * 5
    ranks_back = session.read_rankings(tmp_path)
    assert len(ranks_back) == 30 and ranks_back["rank"].between(1, 5).all()
    # a session resuming in this directory finds every form done
    config = session.SessionConfig(subject=1, methods=("C", "H", "R1", "R2", "R3"),
                                   worlds=("hallway-1",), repetitions=1)  # fmt: skip
    left = session.remaining_steps(tmp_path, config)
    assert not [s for s in left if s.kind in ("tlx", "ranking")]


# --- a simulated study, analysed like a real one --------------------------------------------------


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    pytest.importorskip("pingouin")
    from vsrc.study.simulate import StudyConfig, simulate_study

    d = tmp_path_factory.mktemp("simquest") / "study"
    config = StudyConfig(subjects=3, seed=5, methods=("C", "R1", "R3"), worlds=("hallway-1",),
                         repetitions=1, max_time=60.0)  # fmt: skip
    simulate_study(d, config, jobs=1, progress=False)
    return d


@pytest.mark.slow
def test_a_simulated_study_with_questionnaires_is_analysed_like_a_real_one(simulated):
    from click.testing import CliRunner

    from vsrc.cli.main import main

    tlx, ranks = add_questionnaires(simulated, seed=1)
    assert len(tlx) == 3 * 3 and len(ranks) == 3 * 3 * 3
    again = add_questionnaires(simulated, seed=1)
    assert again[0].equals(tlx) and again[1].equals(ranks)  # the same seed, the same files
    # three methods in one world: not the paper's experiment, so compared only when asked
    result = CliRunner().invoke(main, ["study", "analyze", str(simulated), "--paper-comparison"],
                                catch_exceptions=False)  # fmt: skip
    assert result.exit_code == 0, result.output
    doc = json.loads((simulated / "report" / "stats.json").read_text())
    assert doc["tlx"]["methods"] == ["C", "R1", "R3"]
    assert doc["tlx"]["anova"]["F"] is not None
    assert doc["rankings"]["n_subjects"] == {"favorite": 3, "complex": 3, "quick": 3}
    assert doc["paper_protocol"]["matches"] is False and doc["paper_protocol"]["compared"]
    rows = {r["key"]: r for r in doc["paper_comparison"]}
    assert rows["tlx_no_effect"]["agrees"] in ("yes", "no")  # testable now
    assert rows["rank_favorite_R3"]["agrees"] != "untestable"
    assert (simulated / "report" / "tlx.png").exists()
    assert (simulated / "report" / "rankings.png").exists()
