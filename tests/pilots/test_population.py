"""The population of synthetic subjects: reproducible, centred on the defaults, in range."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vsrc.pilots import PilotParams, draw_population
from vsrc.pilots.population import DISTRIBUTIONS, population_center


@pytest.fixture(scope="module")
def many() -> list[PilotParams]:
    return draw_population(4000, np.random.default_rng(12345))


def _column(pop: list[PilotParams], name: str) -> np.ndarray:
    return np.array([getattr(p, name) for p in pop])


def test_the_same_generator_state_gives_the_same_subjects():
    a = draw_population(15, np.random.default_rng(7))
    b = draw_population(15, np.random.default_rng(7))
    assert a == b
    assert a != draw_population(15, np.random.default_rng(8))


def test_draws_are_prefix_stable():
    assert draw_population(20, np.random.default_rng(3))[:5] == draw_population(
        5, np.random.default_rng(3)
    )


def test_subjects_differ_from_each_other():
    pop = draw_population(15, np.random.default_rng(0))
    assert len({p.delay for p in pop}) == 15


@pytest.mark.parametrize("name", sorted(DISTRIBUTIONS))
def test_every_varied_field_stays_within_two_sd_of_its_default(many, name):
    spread = DISTRIBUTIONS[name]
    base = getattr(PilotParams(), name)
    x = _column(many, name)
    if spread.log:
        lo, hi = base * np.exp(-2 * spread.sd), base * np.exp(2 * spread.sd)
        centre, sd = np.median(np.log(x)), np.std(np.log(x))
        assert centre == pytest.approx(np.log(base), abs=0.05 * spread.sd + 0.01)
    else:
        lo, hi = base - 2 * spread.sd, base + 2 * spread.sd
        centre, sd = np.median(x), np.std(x)
        assert centre == pytest.approx(base, abs=0.05 * spread.sd)
    assert x.min() >= lo - 1e-12 and x.max() <= hi + 1e-12
    # A standard normal cut at ±2 has sd 0.880.
    assert sd == pytest.approx(0.880 * spread.sd, rel=0.05)


def test_delays_are_those_of_young_adults(many):
    delay = _column(many, "delay")
    assert delay.min() >= 0.19 and delay.max() <= 0.33  # [s]
    assert np.median(delay) == pytest.approx(0.25, abs=0.005)


def test_boldness_ties_speed_braking_and_margins_together(many):
    cruise = np.log(_column(many, "cruise_speed"))
    assert np.corrcoef(cruise, np.log(_column(many, "brake_decel")))[0, 1] > 0.99
    assert np.corrcoef(cruise, np.log(_column(many, "steer_time")))[0, 1] < -0.99
    assert abs(np.corrcoef(cruise, np.log(_column(many, "delay")))[0, 1]) < 0.1


def test_the_internal_model_is_not_varied(many):
    assert {p.expected_scale for p in many} == {5.0}
    assert {p.expected_accel for p in many} == {35.0}


def test_fields_outside_the_distributions_keep_their_defaults(many):
    fixed = [f.name for f in dataclasses.fields(PilotParams) if f.name not in DISTRIBUTIONS]
    for name in fixed:
        assert {getattr(p, name) for p in many} == {getattr(PilotParams(), name)}


def test_an_empty_population_is_allowed():
    assert draw_population(0, np.random.default_rng(0)) == []


@pytest.mark.parametrize("n", [-1, 2.5, True, "3"])
def test_a_bad_count_is_an_error(n):
    with pytest.raises(ValueError, match="n must be an integer >= 0"):
        draw_population(n, np.random.default_rng(0))


def test_a_seed_instead_of_a_generator_is_an_error():
    with pytest.raises(ValueError, match="rng must be a numpy.random.Generator"):
        draw_population(3, 42)


def test_a_moved_centre_moves_every_subject_by_the_same_factor():
    """Subject k of a population around another centre has the same individual factors."""
    center = population_center("delay=0.3,brake_decel=6,press_fraction=0.6")
    base = draw_population(20, np.random.default_rng(4))
    moved = draw_population(20, np.random.default_rng(4), center)
    for b, m in zip(base, moved, strict=True):
        assert m.delay == pytest.approx(b.delay * 0.3 / 0.25)
        assert m.brake_decel == pytest.approx(b.brake_decel * 6 / 4)
        assert m.press_fraction == pytest.approx(b.press_fraction + 0.1)  # a linear spread
        assert m.lag == b.lag and m.expected_scale == b.expected_scale


def test_a_centre_near_a_bound_is_cut_at_the_bound():
    moved = draw_population(200, np.random.default_rng(0), population_center("delay=0.48"))
    delays = np.array([p.delay for p in moved])
    assert delays.max() == 0.5 and (delays == 0.5).any() and delays.min() < 0.48


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("speed=3", "unknown option 'speed'"),
        ("delay=fast", "is not a number"),
        ("delay", "use field=value"),
        ("seed=2", "seed picks one subject"),
        ("cruise_speed=-1", "cruise_speed must be > 0"),
    ],
)
def test_a_bad_population_spec_names_what_is_wrong(spec, message):
    with pytest.raises(ValueError, match=message) as info:
        population_center(spec)
    assert repr(spec) in str(info.value)


def test_a_centre_must_be_pilot_params():
    with pytest.raises(ValueError, match="center must be a PilotParams"):
        draw_population(2, np.random.default_rng(0), {"delay": 0.3})


# --- named populations (paper, careful, files) -------------------------------------------------


def test_the_careful_population_is_the_documented_one():
    """careful.json holds the PilotParams defaults and DISTRIBUTIONS, so drawing from it
    is drawing as vsrc always did."""
    from vsrc.pilots.population import DISTRIBUTIONS, load_population

    careful = load_population("careful")
    assert careful.center == PilotParams() and careful.spreads == DISTRIBUTIONS
    assert careful.tail is None
    rng = np.random.default_rng
    assert draw_population(15, rng(4), population=careful) == draw_population(15, rng(4))


def test_paper_is_the_default_and_specs_name_or_move_a_population():
    from vsrc.pilots.population import DEFAULT_POPULATION, resolve_population

    assert DEFAULT_POPULATION == "paper" and resolve_population(None).name == "paper"
    moved = resolve_population("careful:delay=0.3")
    assert moved.name == "careful" and moved.center.delay == 0.3
    assert resolve_population("delay=0.3").name == "paper"  # moves the default one


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[1]", "must be a JSON object"),
        ('{"center": {"speed": 1}}', "center: unknown field"),
        ('{"center": {"delay": 9}}', "PilotParams.delay must be <= 0.5"),
        ('{"spreads": {"delay": {"sd": "x"}}}', "spreads.delay: needs a number sd"),
        ('{"spreads": {"delay": {"sd": 0.1, "factor": "luck"}}}', "factor must be own or"),
        ('{"tail": 0.5}', "tail must be null"),
        ("{", "not JSON"),
    ],
)
def test_a_bad_population_file_is_one_line_naming_it(tmp_path, text, message):
    from vsrc.pilots.population import load_population

    path = tmp_path / "mine.json"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as info:
        load_population(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_calibrated_population_without_its_questionnaire_is_refused(tmp_path):
    """A calibration's population.json written before its stage 2 (the questionnaire
    model) loaded, and its subjects answered with the model's defaults; it is refused
    in one line. A population of one's own needs no questionnaire."""
    import json

    from vsrc.pilots.population import load_population

    doc = load_population("paper").as_dict()
    path = tmp_path / "population.json"
    for questionnaire in ({}, None):
        if questionnaire is None:
            del doc["questionnaire"]
        else:
            doc["questionnaire"] = questionnaire
        path.write_text(json.dumps(doc))
        with pytest.raises(ValueError) as info:
            load_population(path)
        assert str(info.value) == (
            f"{path}: a calibrated population without its questionnaire model (stage 2 of "
            "vsrc study calibrate did not finish): run the calibration again to complete it"
        )
    doc["provenance"] = {"source": "my own"}
    path.write_text(json.dumps(doc))
    assert load_population(path).questionnaire == {}
    assert load_population("careful").questionnaire == {}


def test_an_unknown_population_name_lists_the_known_ones():
    from vsrc.pilots.population import resolve_population

    with pytest.raises(ValueError, match=r"not a known population \(paper, careful\)"):
        resolve_population("brave")


def test_a_population_file_in_any_key_order_draws_the_same_subjects(tmp_path):
    import json

    from vsrc.pilots.population import load_population

    paper = load_population("paper")
    doc = paper.as_dict()
    doc["spreads"] = dict(reversed(list(doc["spreads"].items())))
    path = tmp_path / "p.json"
    path.write_text(json.dumps(doc, sort_keys=True))
    rng = np.random.default_rng
    again = load_population(path)
    assert draw_population(6, rng(1), population=again) == draw_population(
        6, rng(1), population=paper
    )


def test_every_error_making_trait_varies_between_the_paper_s_subjects():
    """Each trait of docs/pilot.md §6 has a spread in the default population."""
    from vsrc.pilots.population import load_population

    paper = load_population("paper")
    traits = ("risk_acceptance", "windup", "slow_gain", "practice", "lapse_rate",
              "trial_jitter", "lapse_guard", "judge_accel", "slow_locality")  # fmt: skip
    missing = [t for t in traits if t not in paper.spreads or paper.spreads[t].sd <= 0.0]
    assert missing == []
    subjects = draw_population(15, np.random.default_rng(0), population=paper)
    for t in traits:
        assert len({getattr(s, t) for s in subjects}) > 1, t
