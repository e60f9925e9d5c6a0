"""The calibration of the synthetic population (vsrc.population.calibrate)."""

from __future__ import annotations

import json
import math

import pytest

from vsrc.pilots.population import load_population
from vsrc.population.calibrate import (
    SPACE,
    TARGETS,
    calibrate,
    candidate_population,
    findings,
    fit_questionnaires,
    loss_terms,
    population_values,
    simulate_trials,
)
from vsrc.study.simulate import StudyConfig

TINY = StudyConfig(subjects=3, worlds=("hallway-1",), repetitions=1, max_time=60.0)


def _perfect() -> dict[str, float]:
    """Achieved values that meet every target exactly."""
    out = {}
    for t in TARGETS:
        out[t.key] = {
            "logratio": t.paper, "count": t.paper, "at_least": t.paper, "at_most": t.paper,
            "significant": 3.0, "similar": 0.0, "not_significant_p": 0.5, "zero": 0.0,
        }[t.kind]  # fmt: skip
    return out


def test_a_study_that_meets_every_target_scores_zero():
    assert sum(loss_terms(_perfect()).values()) == 0.0


@pytest.mark.parametrize(
    ("key", "value", "term"),
    [
        ("F_t_trial", 99.82 * math.e, 1.0),  # (ln 3)² … ln e = 1
        ("F_t_trial", math.nan, 4.0),  # an F that cannot be computed: the worst
        ("n_overshoot_R1", 9.0, 4.0),  # at least 13, tolerance 2: ((13 − 9)/2)²
        ("n_overshoot_R1", 15.0, 0.0),
        ("n_overshoot_C_H", 5.0, 1.0),  # 3 ± 2
        ("z_t_trial_R2_R3", 0.5, 1.0),  # needs z ≥ 2.5: ((2.5 − 0.5)/2)²
        ("z_t_trial_C_H", -3.5, 1.0),  # |z| ≤ 1.5: ((3.5 − 1.5)/2)²
        ("p_contact_C_H", 0.005, 1.0),  # log10(0.05/0.005)²
        ("p_contact_C_H", math.nan, 0.0),  # untestable: the counts carry the penalty
        ("n_contact_R", 2.0, 16.0),  # 10 per subject, capped at 16
        ("n_overshoot_R2", 0.0, 0.0),  # weight 0: reported and validated, not fitted
        ("z_d_total_R2_R1", -3.0, 0.0),
    ],
)
def test_each_kind_of_target_enters_the_loss_as_documented(key, value, term):
    achieved = {**_perfect(), key: value}
    assert loss_terms(achieved)[key] == pytest.approx(term)


def test_only_r2_s_path_and_overshoot_targets_are_left_out_of_the_fit():
    """Weight 0 marks the targets SPEC's R2 cannot reach (docs/calibration.md); every
    other finding of the paper is fitted at weight 1."""
    unfitted = {t.key for t in TARGETS if t.weight == 0.0}
    assert unfitted == {"n_overshoot_R2", "z_d_total_R2_H", "z_d_total_R2_R1", "z_d_total_R2_R3"}
    assert all(t.weight == 1.0 for t in TARGETS if t.key not in unfitted)


def test_a_point_of_the_space_round_trips_through_a_population():
    values = {p.name: (p.low + p.high) / 2 for p in SPACE}
    population = candidate_population(values)
    back = population_values(population)
    assert back == pytest.approx(values)
    assert population.center.windup == values["windup"]
    with pytest.raises(ValueError, match="unknown parameter 'speed'"):
        candidate_population({"speed": 1.0})


def test_the_shipped_paper_population_is_a_point_of_the_space():
    """The default population is what the calibration fitted: rebuilt from its
    parameters it is the same population (so the fit is reproducible)."""
    paper = load_population("paper")
    rebuilt = candidate_population(population_values(paper))
    assert rebuilt.center == paper.center
    assert rebuilt.spreads == paper.spreads and rebuilt.tail == paper.tail


def test_findings_of_a_small_study_and_the_same_trials_as_the_study_runner(tmp_path):
    from vsrc.study.simulate import simulate_study
    from vsrc.study.storage import read_trials

    population = load_population("paper")
    (trials,) = simulate_trials(population, [3], config=TINY)
    assert len(trials) == 3 * 5
    f = findings(trials)
    assert {"F_t_trial", "n_contact_C", "n_overshoot_R1", "z_t_trial_R1_C"} <= set(f)
    # the calibration flies exactly the trials the study writes (same seeds, same pilots)
    cfg = StudyConfig(**{**TINY.__dict__, "seed": 3, "population": "paper"})
    simulate_study(tmp_path / "s", cfg, jobs=1, progress=False)
    saved = read_trials(tmp_path / "s").sort_values(["subject", "block", "trial"])
    for col in ("t_trial", "d_total", "t_collision", "d_overshoot"):
        assert list(saved[col]) == pytest.approx(list(trials[col]), abs=1e-6)  # csv: 6 places


@pytest.mark.slow
def test_calibrate_writes_its_results_and_resumes(tmp_path):
    out = tmp_path / "cal"
    doc = calibrate(out, budget=2, seeds=1, config=TINY, progress=False)
    assert doc["candidates_evaluated"] == 2
    for name in ("calibration.json", "calibration.png", "journal.log"):
        assert (out / name).exists(), name
    assert not (out / "population.json").exists()  # stage 2's, with its questionnaire
    saved = json.loads((out / "calibration.json").read_text())
    assert set(saved["loss_per_target"]) == {t.key for t in TARGETS}
    assert saved["loss"] == pytest.approx(sum(saved["loss_per_target"].values()))
    assert saved["population"]["name"] == "paper"
    assert saved["population"]["provenance"]["calibration_seeds"] == [1000]
    again = calibrate(out, budget=3, seeds=1, config=TINY, progress=False)  # one more only
    assert again["candidates_evaluated"] == 3
    with pytest.raises(ValueError, match="other settings"):
        calibrate(out, budget=4, seeds=2, config=TINY, progress=False)
    fit_questionnaires(out, seeds=1, budget=2, config=TINY)
    population = load_population(out / "population.json")  # loadable as --population
    assert population.name == "paper" and population.questionnaire


@pytest.mark.slow
def test_stage_two_fits_the_questionnaires_on_more_seeds_than_stage_one(tmp_path):
    out = tmp_path / "cal"
    calibrate(out, budget=1, seeds=1, config=TINY, progress=False)
    doc = fit_questionnaires(out, seeds=2, budget=2, config=TINY)
    assert doc["questionnaire"]["seeds"] == [1000, 1001]
    assert doc["seeds"] == [1000]  # stage 1's
    saved = json.loads((out / "population.json").read_text())
    assert saved["questionnaire"] == doc["questionnaire"]["parameters"]


def test_bad_budget_and_seeds_are_one_line(tmp_path):
    from click.testing import CliRunner

    from vsrc.cli import main

    for args, what in ((["--budget", "0"], "--budget"), (["--seeds", "x"], "--seeds")):
        result = CliRunner().invoke(main, ["study", "calibrate", "--out", str(tmp_path), *args])
        assert result.exit_code == 2 and what in result.output
        assert "Traceback" not in result.output
    with pytest.raises(ValueError, match="budget must be"):
        calibrate(tmp_path, budget=0)


@pytest.mark.slow
def test_validation_reports_the_share_of_seeds_per_finding():
    from vsrc.analysis.paper import PAPER_FINDINGS
    from vsrc.population.calibrate import VALIDATION_SEED0, validate, validation_markdown

    report = validate(load_population("paper"), seeds=2, config=TINY)
    assert report["seeds"] == [VALIDATION_SEED0, VALIDATION_SEED0 + 1]
    assert set(report["findings"]) == {f.key for f in PAPER_FINDINGS}
    for entry in report["findings"].values():
        assert len(entry["verdicts"]) == 2
        assert sum(entry.get(v, 0.0) for v in set(entry["verdicts"])) == pytest.approx(1.0)
    assert set(report["F"]) == {"t_trial", "d_total", "d_overshoot"}
    text = validation_markdown(report)
    assert "| rANOVA | paper F |" in text and "99.82" in text


@pytest.mark.slow
def test_a_kill_in_stage_two_leaves_no_population_without_its_questionnaire(
    tmp_path, monkeypatch, capsys
):
    """Stage 1 wrote a loadable population.json with an empty questionnaire, which a
    kill in stage 2 left behind; now population.json is stage 2's alone, and one of an
    earlier best candidate is removed when stage 1 finds another."""
    import vsrc.population.calibrate as cal

    out = tmp_path / "cal"
    calibrate(out, budget=1, seeds=1, config=TINY, progress=False)

    def killed(*args, **kwargs):
        raise KeyboardInterrupt  # as SIGINT would, in the middle of stage 2

    with monkeypatch.context() as m:
        m.setattr(cal, "calibrate_questionnaires", killed)
        with pytest.raises(KeyboardInterrupt):
            fit_questionnaires(out, seeds=1, budget=2, config=TINY)
    assert not (out / "population.json").exists()
    assert "questionnaire" not in json.loads((out / "calibration.json").read_text())

    fit_questionnaires(out, seeds=1, budget=2, config=TINY)  # run again: complete
    saved = json.loads((out / "population.json").read_text())
    assert saved["questionnaire"] and "questionnaire_loss" in saved["provenance"]
    assert load_population(out / "population.json").questionnaire == saved["questionnaire"]

    capsys.readouterr()
    saved["provenance"]["parameters"] = {"an": "earlier best"}
    (out / "population.json").write_text(json.dumps(saved))
    calibrate(out, budget=1, seeds=1, config=TINY, progress=False)  # nothing new to fly
    assert not (out / "population.json").exists()
    assert "removed" in capsys.readouterr().err
