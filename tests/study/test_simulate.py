"""The simulated study: files, resume, and results independent of --jobs (docs/method.md §10)."""

import json
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest

from vsrc.study.simulate import StudyConfig, simulate_study
from vsrc.study.storage import TRIAL_COLUMNS, StudyDirError, read_trials

SMALL = StudyConfig(subjects=2, seed=5, methods=("C", "R3"), worlds=("hallway-1",),
                    repetitions=1, max_time=60.0)  # fmt: skip


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    d = tmp_path_factory.mktemp("serial")
    summary = simulate_study(d, SMALL, jobs=1, progress=False)
    return d, summary


def test_writes_trials_logs_and_protocol(serial):
    d, summary = serial
    trials = read_trials(d)
    assert list(trials.columns) == list(TRIAL_COLUMNS)
    assert len(trials) == summary.n_trials == 2 * 2 * 1
    assert summary.n_run == 4 and summary.n_completed == int(trials["completed"].sum())
    assert all((d / p).exists() for p in trials["log"])
    protocol = json.loads((d / "protocol.json").read_text())
    assert protocol["config"]["methods"] == ["C", "R3"]
    assert set(protocol["method_orders"]) == {"1", "2"}
    assert protocol["method_orders"]["1"] != protocol["method_orders"]["2"]  # Williams rows
    assert summary.speed > 0


@pytest.mark.slow
def test_results_do_not_depend_on_jobs(serial, tmp_path):
    d, _ = serial
    simulate_study(tmp_path, SMALL, jobs=2, progress=False)
    a = pd.read_csv(d / "trials.csv")
    b = pd.read_csv(tmp_path / "trials.csv")
    pd.testing.assert_frame_equal(a, b)
    for rel in a["log"]:
        pd.testing.assert_frame_equal(pd.read_parquet(d / rel), pd.read_parquet(tmp_path / rel))
        assert (d / rel).read_bytes() == (tmp_path / rel).read_bytes()
    assert (d / "trials.csv").read_bytes() == (tmp_path / "trials.csv").read_bytes()


def test_results_do_not_depend_on_the_path_taken(serial, tmp_path, monkeypatch):
    """The study flown through the Python Flight stepper writes the same bytes as the
    compiled loop it uses by default (issue 11)."""
    import vsrc.study.simulate as simulate

    real = simulate.run_trial
    seen = []

    def python_path(*args, **kwargs):
        seen.append(kwargs.setdefault("engine", "python"))
        return real(*args, **kwargs)

    monkeypatch.setattr(simulate, "run_trial", python_path)
    d, _ = serial
    simulate_study(tmp_path, SMALL, jobs=1, progress=False)
    assert seen and set(seen) == {"python"}
    for rel in ["trials.csv", *pd.read_csv(d / "trials.csv")["log"]]:
        assert (d / rel).read_bytes() == (tmp_path / rel).read_bytes(), rel


def test_a_second_run_resumes_and_redoes_only_what_is_missing(serial, tmp_path):
    d, _ = serial
    simulate_study(tmp_path, SMALL, jobs=1, progress=False)
    before = pd.read_csv(tmp_path / "trials.csv")
    again = simulate_study(tmp_path, SMALL, jobs=1, progress=False)
    assert again.n_run == 0
    # A crash as the index was being refreshed: rows missing from trials.csv come back
    # from the trials' own row files, without flying them again.
    before.drop(index=[0, 3]).to_csv(tmp_path / "trials.csv", index=False)
    assert simulate_study(tmp_path, SMALL, jobs=1, progress=False).n_run == 0
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "trials.csv"), before)
    # A crash mid-trial (no log, no row file) and a lost log: only those are flown again.
    (tmp_path / before["log"][1]).unlink()
    (tmp_path / before["log"][2]).with_suffix(".json").unlink()
    (tmp_path / before["log"][2]).unlink()
    before.drop(index=2).to_csv(tmp_path / "trials.csv", index=False)
    assert simulate_study(tmp_path, SMALL, jobs=1, progress=False).n_run == 2
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "trials.csv"), before)


def test_refuses_a_directory_holding_another_study(serial):
    d, _ = serial
    other = StudyConfig(subjects=3, seed=5, methods=("C", "R3"), worlds=("hallway-1",),
                        repetitions=1, max_time=60.0)  # fmt: skip
    with pytest.raises(StudyDirError, match="other settings"):
        simulate_study(d, other, jobs=1, progress=False)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"subjects": 0}, "subjects must be an integer from 1 to 1000, got 0"),
        ({"methods": ("C", "R9")}, "unknown method(s) R9"),
        ({"methods": ("C", "C")}, "must not repeat"),
        ({"sensor": "sonar"}, "sensor must be"),
        ({"max_time": 0}, "max_time must be a number > 0 and <= 3600 [s], got 0"),
        ({"population": "speed=3"}, "unknown option 'speed'"),
        ({"scale_rate": 0.0}, "scale_rate must be a number > 0 [1/s], got 0.0"),
        ({"scale_rate": float("inf")}, "scale_rate must be a number > 0"),
        ({"population": "delay=0.9"}, "PilotParams.delay must be <= 0.5"),
        ({"walls": "wood"}, "walls must be 'solid' or 'ghost', got 'wood'"),
        ({"walls": None}, "walls must be 'solid' or 'ghost', got None"),
    ],
)
def test_bad_configs_say_what_is_wrong(kwargs, message):
    with pytest.raises(ValueError) as info:
        StudyConfig(**kwargs)
    assert message in str(info.value)


def test_population_moves_every_subject_and_is_part_of_the_design(serial, tmp_path):
    """--population shifts the median subject; each subject keeps its own factors."""
    from dataclasses import replace

    from vsrc.pilots.population import resolve_population
    from vsrc.study.simulate import plan_study

    center = resolve_population(SMALL.population).center
    moved = replace(SMALL, population="delay=0.3,correction_gain=5")
    assert moved.population == "paper:delay=0.3,correction_gain=5"  # the name made explicit
    _, base = plan_study(SMALL)
    _, pilots = plan_study(moved)
    for s in base:
        assert pilots[s].delay == pytest.approx(base[s].delay * 0.3 / center.delay)
        ratio = 5.0 / center.correction_gain
        assert pilots[s].correction_gain == pytest.approx(base[s].correction_gain * ratio)
        assert pilots[s].cruise_speed == base[s].cruise_speed
    d, _ = serial
    with pytest.raises(StudyDirError, match="other settings"):  # not resumable as the old one
        simulate_study(d, moved, jobs=1, progress=False)


def test_scale_rate_reaches_only_the_rate_limited_methods():
    from vsrc.core.controller import DEFAULT_SCALE_RATE
    from vsrc.core.params import Params
    from vsrc.study.simulate import StudyWorld, _controller

    world = StudyWorld.load("hallway-1")
    assert _controller(world, "R1-RL", Params(), None, 0.25).scale_rate == 0.25
    assert _controller(world, "R3-RL", Params(), None, None).scale_rate == DEFAULT_SCALE_RATE
    assert _controller(world, "R1", Params(), None, 0.25).scale_rate is None
    lidar = _controller(world, "R2-RL", Params(), "lidar:rate=10", 0.5)
    assert lidar.scale_rate == 0.5 and lidar.max_data_age == pytest.approx(0.3)


def test_the_study_records_the_rate_its_rate_limited_methods_run_at():
    from vsrc.core.controller import DEFAULT_SCALE_RATE

    assert StudyConfig(methods=("C", "R3")).scale_rate is None  # nothing to limit
    assert StudyConfig(methods=("C", "R3")).as_dict()["scale_rate"] is None
    assert StudyConfig(methods=("R3", "R3-RL")).scale_rate == DEFAULT_SCALE_RATE
    assert StudyConfig(methods=("R3", "R3-RL"), scale_rate=2).scale_rate == 2.0


def test_a_rate_limited_study_from_before_the_rate_was_recorded_ran_at_1_per_s(tmp_path):
    """Such a study resumes only as scale_rate=1 (the old default), not as today's."""
    config = StudyConfig(subjects=1, seed=5, methods=("R3", "R3-RL"), worlds=("hallway-1",),
                         repetitions=1, max_time=1.0, scale_rate=1.0)  # fmt: skip
    simulate_study(tmp_path, config, jobs=1, progress=False)
    protocol = json.loads((tmp_path / "protocol.json").read_text())
    del protocol["config"]["scale_rate"]
    (tmp_path / "protocol.json").write_text(json.dumps(protocol))
    assert simulate_study(tmp_path, config, jobs=1, progress=False).n_run == 0
    with pytest.raises(StudyDirError, match="other settings"):
        simulate_study(tmp_path, replace(config, scale_rate=None), jobs=1, progress=False)


def test_a_study_from_before_the_newer_options_resumes(serial, tmp_path):
    """A protocol.json without the later config keys is the same study as their defaults."""

    from dataclasses import replace

    careful = replace(SMALL, population="careful")  # what studies before 0.2 drew from
    old = tmp_path / "old"
    simulate_study(old, careful, jobs=1, progress=False)
    protocol = json.loads((old / "protocol.json").read_text())
    for key in ("population", "sensor", "scale_rate"):
        del protocol["config"][key]
    for pilot in protocol["pilots"].values():  # nor the fields added since
        for key in ("risk_acceptance", "windup", "lapse_rate"):
            del pilot[key]
    (old / "protocol.json").write_text(json.dumps(protocol))
    assert simulate_study(old, careful, jobs=1, progress=False).n_run == 0
    with pytest.raises(StudyDirError, match="other settings"):  # not today's default
        simulate_study(old, SMALL, jobs=1, progress=False)


CLUMSY_STUDY = StudyConfig(subjects=1, seed=2, methods=("C", "R3"), worlds=("hallway-1",),
                           repetitions=1, max_time=20.0,
                           population="motor_noise=0.6,drift=0.8")  # fmt: skip
"""A clumsy population: its C trials hit the walls, so solid and ghost walls differ."""


def _rows(d):
    import pandas as pd

    return pd.read_csv(d / "trials.csv").sort_values(["subject", "block", "trial"])


def test_walls_are_part_of_the_design_and_reach_every_trial(tmp_path):
    from dataclasses import replace

    solid, ghost = tmp_path / "solid", tmp_path / "ghost"
    assert CLUMSY_STUDY.walls == "solid" and CLUMSY_STUDY.as_dict()["walls"] == "solid"
    simulate_study(solid, CLUMSY_STUDY, jobs=1, progress=False)
    simulate_study(ghost, replace(CLUMSY_STUDY, walls="ghost"), jobs=1, progress=False)
    assert json.loads((ghost / "protocol.json").read_text())["config"]["walls"] == "ghost"
    s, g = _rows(solid), _rows(ghost)
    c_solid, c_ghost = s[s.method == "C"], g[g.method == "C"]
    assert (c_solid.t_collision.to_numpy() != c_ghost.t_collision.to_numpy()).any()
    with pytest.raises(StudyDirError, match="other settings"):
        simulate_study(ghost, CLUMSY_STUDY, jobs=1, progress=False)


def test_a_protocol_without_walls_is_a_ghost_walls_study(tmp_path):
    """Studies from before solid walls were flown with ghost walls: they resume as such
    (the same trials), and a solid-walls config is another study."""
    from dataclasses import replace

    config = replace(CLUMSY_STUDY, walls="ghost")
    simulate_study(tmp_path, config, jobs=1, progress=False)
    protocol = json.loads((tmp_path / "protocol.json").read_text())
    del protocol["config"]["walls"]
    (tmp_path / "protocol.json").write_text(json.dumps(protocol))
    assert simulate_study(tmp_path, config, jobs=1, progress=False).n_run == 0
    with pytest.raises(StudyDirError, match="other settings"):
        simulate_study(tmp_path, CLUMSY_STUDY, jobs=1, progress=False)


def test_cli_study_simulate_walls_option(tmp_path):
    from click.testing import CliRunner

    from vsrc.cli import main

    args = ["study", "simulate", "--subjects", "1", "--methods", "C,R3", "--worlds",
            "hallway-1", "--jobs", "1", "--no-progress", "--max-time", "5"]  # fmt: skip
    runner = CliRunner()
    result = runner.invoke(main, [*args, "--walls", "ghost", "--out", str(tmp_path / "g")])
    assert result.exit_code == 0, result.output
    config = json.loads((tmp_path / "g" / "protocol.json").read_text())["config"]
    assert config["walls"] == "ghost"
    result = runner.invoke(main, [*args, "--out", str(tmp_path / "s")])
    assert result.exit_code == 0, result.output
    assert json.loads((tmp_path / "s" / "protocol.json").read_text())["config"]["walls"] == "solid"
    result = runner.invoke(main, [*args, "--walls", "wood", "--out", str(tmp_path / "w")])
    assert result.exit_code == 2 and "wood" in result.output


@pytest.mark.slow
def test_cli_simulate_and_analyze(tmp_path):
    from click.testing import CliRunner

    from vsrc.cli import main

    runner = CliRunner()
    out = tmp_path / "s"
    result = runner.invoke(main, ["study", "simulate", "--subjects", "2", "--methods", "C,R3",
                                  "--worlds", "hallway-2", "--jobs", "1", "--no-progress",
                                  "--max-time", "60", "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "× real time" in result.output
    result = runner.invoke(main, ["study", "analyze", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "report" / "report.html").exists()
    result = runner.invoke(main, ["study", "simulate", "--methods", "C,X", "--out", str(out)])
    assert result.exit_code != 0 and "unknown method(s) X" in result.output
    result = runner.invoke(main, ["study", "simulate", "--population", "delay", "--out", str(out)])
    assert result.exit_code != 0 and "population 'delay': not a known population" in result.output
    result = runner.invoke(main, ["study", "analyze", str(tmp_path)])
    assert result.exit_code != 0 and "trials.csv" in result.output


def test_protocol_records_the_population_and_refuses_a_changed_one(tmp_path):
    """protocol.json names the population and its hash; a study drawn from a population
    file is not resumed once the file gives other subjects."""
    import json as _json

    from vsrc.pilots.population import load_population

    doc = load_population("careful").as_dict()
    path = tmp_path / "mine.json"
    path.write_text(_json.dumps(doc))
    cfg = replace(SMALL, population=str(path))
    simulate_study(tmp_path / "s", cfg, jobs=1, progress=False)
    protocol = _json.loads((tmp_path / "s" / "protocol.json").read_text())
    assert protocol["population"]["name"] == "careful"
    assert len(protocol["population"]["sha256"]) == 64
    doc["center"]["delay"] = 0.3
    path.write_text(_json.dumps(doc))
    with pytest.raises(StudyDirError, match="subjects recorded here differ"):
        simulate_study(tmp_path / "s", cfg, jobs=1, progress=False)


@pytest.mark.slow
def test_a_subject_session_carries_over_and_does_not_depend_on_jobs(tmp_path):
    """Each subject's trials are flown in the order of the plan by one pilot, so a
    trait carried across trials (the slow process) changes later trials, and the
    result is the same with 1 or 2 workers."""
    from vsrc.study.storage import read_trials

    cfg = replace(SMALL, subjects=2, population="careful:slow_gain=0.3,practice=0.3")
    a = simulate_study(tmp_path / "a", cfg, jobs=1, progress=False)
    b = simulate_study(tmp_path / "b", cfg, jobs=2, progress=False)
    assert a.n_run == b.n_run
    assert (tmp_path / "a" / "trials.csv").read_bytes() == (
        tmp_path / "b" / "trials.csv"
    ).read_bytes()
    plain = simulate_study(tmp_path / "c", replace(SMALL, subjects=2, population="careful"),
                           jobs=1, progress=False)  # fmt: skip
    assert plain.n_run == a.n_run
    ta, tc = read_trials(tmp_path / "a"), read_trials(tmp_path / "c")
    assert not ta["t_trial"].equals(tc["t_trial"])


@pytest.mark.slow
def test_a_finished_simulated_study_answers_its_questionnaires(serial, tmp_path):
    """Once every trial is flown the simulated subjects fill in the NASA-TLX and the
    rankings, in a real session's files, and the report analyses them and says which
    population flew."""
    from vsrc.analysis.report import analyze

    d, _ = serial
    tlx, rankings = pd.read_csv(d / "tlx.csv"), pd.read_csv(d / "rankings.csv")
    assert len(tlx) == SMALL.subjects * len(SMALL.methods)
    assert len(rankings) == SMALL.subjects * 3 * len(SMALL.methods)
    assert set(tlx["method"]) == set(SMALL.methods)
    before = (d / "tlx.csv").read_bytes()
    (d / "tlx.csv").unlink()
    assert simulate_study(d, SMALL, jobs=1, progress=False).n_run == 0  # nothing to fly …
    assert (d / "tlx.csv").read_bytes() == before  # … but the answers come back, the same
    doc = analyze(d, tmp_path / "report")
    assert doc["tlx"] is not None and doc["rankings"] is not None
    assert doc["population"]["name"] == "paper"
    html = (tmp_path / "report" / "report.html").read_text()
    assert "The synthetic subjects" in html and "<b>paper</b>" in html
    assert "Comparison metrics" in html and "intent deviation" in html


def test_a_users_vehicle_flies_the_study_and_is_its_protocol(tmp_path):
    """A plant of the user's own (here a first-order lag, by its import path) flies every
    trial of a study; protocol.json records it, and another vehicle is another study."""
    from tests.engine.user_plants import FirstOrderLag
    from vsrc.engine.output import load_trial_log as load

    lag = replace(CLUMSY_STUDY, vehicle="tests.engine.user_plants:FirstOrderLag")
    assert lag.vehicle == "tests.engine.user_plants:FirstOrderLag"
    simulate_study(tmp_path / "lag", lag, jobs=1, progress=False)
    simulate_study(tmp_path / "pm", CLUMSY_STUDY, jobs=1, progress=False)
    config = json.loads((tmp_path / "lag" / "protocol.json").read_text())["config"]
    assert config["vehicle"] == "tests.engine.user_plants:FirstOrderLag"
    assert json.loads((tmp_path / "pm" / "protocol.json").read_text())["config"]["vehicle"] == (
        "point-mass:a_max=35.0"
    )
    a, b = _rows(tmp_path / "lag"), _rows(tmp_path / "pm")
    log_a = load(tmp_path / "lag" / a["log"].iloc[0])
    log_b = load(tmp_path / "pm" / b["log"].iloc[0])
    assert not log_a["vx"].equals(log_b["vx"])  # the lag's own velocities are in the log
    # the same vehicle given as an object is the same study, and resumes
    same = replace(CLUMSY_STUDY, vehicle=FirstOrderLag())
    assert simulate_study(tmp_path / "lag", same, jobs=1, progress=False).n_run == 0
    with pytest.raises(StudyDirError, match="other settings"):
        simulate_study(tmp_path / "lag", CLUMSY_STUDY, jobs=1, progress=False)


def test_a_protocol_without_a_vehicle_flew_the_point_mass_at_the_laws_a_max(tmp_path):
    """Before vehicles the robot braked at the law's a_max: such a study resumes as the
    point mass with that a_max, and today's default vehicle is then another study."""
    from vsrc import Params

    config = replace(CLUMSY_STUDY, params=Params(a_max=20.0), vehicle="point-mass:a_max=20")
    simulate_study(tmp_path, config, jobs=1, progress=False)
    protocol = json.loads((tmp_path / "protocol.json").read_text())
    del protocol["config"]["vehicle"]
    (tmp_path / "protocol.json").write_text(json.dumps(protocol))
    assert simulate_study(tmp_path, config, jobs=1, progress=False).n_run == 0
    with pytest.raises(StudyDirError, match="other settings"):
        simulate_study(tmp_path, replace(config, vehicle="point-mass"), jobs=1, progress=False)


def test_a_bad_vehicle_is_refused_by_the_config():
    with pytest.raises(ValueError, match="unknown vehicle 'jet'"):
        replace(SMALL, vehicle="jet")


def test_the_filters_vehicle_options_fly_the_laws_and_are_the_protocol(tmp_path):
    """shaper and region_speed go to the laws' controllers (the first command of every
    trial is accel·dt), protocol.json records them, a study without them resumes as the
    paper's, and other options are another study."""
    from vsrc import Shaper
    from vsrc.engine.output import load_trial_log as load

    shaped = replace(CLUMSY_STUDY, vehicle="lag", shaper=Shaper(4.0), region_speed="max")
    simulate_study(tmp_path / "s", shaped, jobs=1, progress=False)
    config = json.loads((tmp_path / "s" / "protocol.json").read_text())["config"]
    assert config["shaper"] == {"accel": 4.0, "jerk": None} and config["region_speed"] == "max"
    rows = _rows(tmp_path / "s")
    for rel in rows["log"]:
        log = load(tmp_path / "s" / rel)
        first = (log["cmd_x"].iloc[0] ** 2 + log["cmd_y"].iloc[0] ** 2) ** 0.5
        assert first <= 0.04 + 1e-12
    with pytest.raises(StudyDirError, match="other settings"):
        simulate_study(tmp_path / "s", replace(shaped, shaper=Shaper(5.0)), jobs=1,
                       progress=False)  # fmt: skip
    simulate_study(tmp_path / "p", CLUMSY_STUDY, jobs=1, progress=False)
    protocol = json.loads((tmp_path / "p" / "protocol.json").read_text())
    del protocol["config"]["shaper"], protocol["config"]["region_speed"]
    (tmp_path / "p" / "protocol.json").write_text(json.dumps(protocol))
    assert simulate_study(tmp_path / "p", CLUMSY_STUDY, jobs=1, progress=False).n_run == 0
    with pytest.raises(ValueError, match="region_speed must be one of current, max"):
        replace(SMALL, region_speed="fast")


# --- worlds by their names --------------------------------------------------------------------


def _user_world(tmp_path, name="corridor-a"):
    """hallway-1's geometry in a file of the researcher's own, under another name."""
    text = (Path(__file__).resolve().parents[2] / "src/vsrc/sim/worlds/hallway-1.toml").read_text()
    path = tmp_path / "worlds" / "my corridor.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text.replace('name = "hallway-1"', f'name = "{name}"'))
    return path


def test_a_user_world_goes_by_its_name_and_its_path_stays_in_the_protocol(tmp_path):
    path = _user_world(tmp_path)
    config = replace(SMALL, worlds=(str(path),))
    d = tmp_path / "study"
    simulate_study(d, config, jobs=1, progress=False)
    trials = read_trials(d)
    assert set(trials["world"]) == {"corridor-a"}
    assert all(log.endswith("-corridor-a.parquet") for log in trials["log"])
    protocol = json.loads((d / "protocol.json").read_text())
    assert protocol["config"]["worlds"] == [str(path)]  # what --worlds said: to resume, re-run
    assert protocol["world_hashes"][str(path)]["name"] == "corridor-a"
    assert {t["world"] for t in protocol["trials"]} == {"corridor-a"}
    assert simulate_study(d, config, jobs=1, progress=False).n_run == 0  # resumes as it is

    from vsrc.analysis.report import analyze

    doc = analyze(d, tmp_path / "report")
    assert list(doc["comparison_by_world"]) == ["corridor-a"]
    assert not any("not drawn" in n for n in doc["notes"])
    assert "trajectories" in doc["figure_files"]
    assert not doc["paper_protocol"]["matches"]


def test_a_built_in_world_records_no_extra_name(serial):
    d, _ = serial
    protocol = json.loads((d / "protocol.json").read_text())
    assert protocol["world_hashes"]["hallway-1"].keys() == {"sha256", "source"}
    assert set(read_trials(d)["world"]) == {"hallway-1"}


def test_a_study_begun_with_world_paths_keeps_them_and_resumes(tmp_path, monkeypatch):
    """A study planned before worlds went by their names (its trials.csv says the path)
    resumes with its rows: the names are not forced on it."""
    import vsrc.study.simulate as simulate

    path = _user_world(tmp_path)
    config = replace(SMALL, worlds=(str(path),))
    d = tmp_path / "old"
    with monkeypatch.context() as m:  # the old naming: every world by its entry
        m.setattr(simulate, "world_labels", lambda worlds: {e: e for e in worlds})
        simulate_study(d, config, jobs=1, progress=False)
    trials = read_trials(d)
    assert set(trials["world"]) == {str(path)}
    (d / trials["log"].iloc[-1]).unlink()  # a trial to fly again on resume
    summary = simulate_study(d, config, jobs=1, progress=False)
    assert summary.n_run == 1 and set(read_trials(d)["world"]) == {str(path)}

    from vsrc.analysis.report import _shown_by_name
    from vsrc.sim.world import load_world

    shown, paths = _shown_by_name({str(path): load_world(path)}, {(str(path), "C"): []})
    assert list(shown) == ["corridor-a"] and list(paths) == [("corridor-a", "C")]
