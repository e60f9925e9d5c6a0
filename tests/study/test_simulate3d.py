"""A simulated study in 3D worlds: flown, resumed, answered and analysed end to end."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from vsrc.engine.flight3d import LOG3_COLUMNS
from vsrc.study.simquest import trial_experience
from vsrc.study.simulate import StudyConfig, simulate_study
from vsrc.study.storage import read_trials

SMALL3 = StudyConfig(subjects=2, seed=3, methods=("C", "R3"), worlds=("window", "shaft"),
                     repetitions=1, max_time=60.0)  # fmt: skip


@pytest.fixture(scope="module")
def study3d(tmp_path_factory):
    d = tmp_path_factory.mktemp("study3d")
    summary = simulate_study(d, SMALL3, jobs=1, progress=False)
    return d, summary


def test_a_3d_study_flies_every_trial_and_answers_the_questionnaires(study3d):
    d, summary = study3d
    trials = read_trials(d)
    assert len(trials) == summary.n_trials == 2 * 2 * 2 and summary.n_completed == 8
    assert set(trials.world) == {"window", "shaft"}
    assert (trials.loc[trials.method == "R3", "t_collision"] == 0).all()
    log = pd.read_parquet(d / trials.log.iloc[0])
    assert list(log.columns) == list(LOG3_COLUMNS)
    assert len(log) == round(trials.t_trial.iloc[0] / 0.01) + 1
    assert (d / "tlx.csv").exists() and (d / "rankings.csv").exists()
    protocol = json.loads((d / "protocol.json").read_text())
    assert set(protocol["world_hashes"]) == {"window", "shaft"}


def test_a_3d_study_resumes_without_flying_again(study3d):
    d, _ = study3d
    again = simulate_study(d, SMALL3, jobs=1, progress=False)
    assert again.n_run == 0 and again.n_trials == 8


def test_the_report_of_a_3d_study_draws_the_paths_over_the_plans(study3d):
    from vsrc.analysis.report import analyze

    d, _ = study3d
    analyze(d, d / "report")
    html = (d / "report" / "report.html").read_text()
    assert (d / "report" / "trajectories.png").exists()
    assert "trajectories" in html and "shaft" in html


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"worlds": ("window", "hallway-1")}, "worlds: a study flies 2D or 3D worlds, not both"),
        ({"sensor": "lidar"}, "sensor: 'lidar' is a 2D LIDAR"),
        (
            {"vehicle": "tests.engine.user_plants:FirstOrderLag"},
            "vehicle: .* has no 3D form in a study",
        ),
    ],
)
def test_what_a_3d_study_cannot_fly_is_refused_in_one_line(changes, message, tmp_path):
    import dataclasses

    config = dataclasses.replace(SMALL3, **changes)
    with pytest.raises(ValueError, match=message):
        simulate_study(tmp_path / "s", config, jobs=1, progress=False)
    assert not (tmp_path / "s" / "trials.csv").exists()


def test_a_3d_study_flies_the_3d_form_of_a_built_in_vehicle(tmp_path):
    import dataclasses

    from vsrc.sim.vehicle_options import recommended

    options = recommended("lag", dims=3)  # (the paper's options hit walls on it)
    config = dataclasses.replace(SMALL3, subjects=1, worlds=("window",), vehicle="lag:tau=0.12",
                                 params=options.params(), shaper=options.shaper,
                                 region_speed=options.region_speed)  # fmt: skip
    summary = simulate_study(tmp_path / "s", config, jobs=1, progress=False)
    trials = read_trials(tmp_path / "s")
    assert summary.n_trials == 2 and summary.n_completed == 2
    assert (trials.loc[trials.method == "R3", "t_collision"] == 0).all()
    protocol = json.loads((tmp_path / "s" / "protocol.json").read_text())
    assert protocol["config"]["vehicle"].startswith("lag:tau=0.12,")


def test_the_experience_of_a_3d_log_uses_the_three_stick_axes_and_the_3d_speed():
    n = 100
    cols = {
        "t": np.arange(n) / 100, "vx": np.zeros(n), "vy": np.zeros(n), "vz": np.full(n, 2.0),
        "stick_forward": np.zeros(n), "stick_right": np.zeros(n),
        "stick_climb": np.r_[np.full(50, 1.0), np.full(50, 0.5)],
        "target": np.zeros(n, int), "button": np.r_[np.zeros(n - 1, bool), True],
        "x": np.zeros(n), "y": np.zeros(n), "z": np.zeros(n),
    }  # fmt: skip
    m = {"t_trial": 1.0, "d_total": 2.0, "t_collision": 0.0, "d_overshoot": 0.0}
    e = trial_experience(cols, m, None)
    assert e["stop_share"] == 0.5  # the climb stick at its stop half the time
    assert e["blocked_share"] == 0.0  # it climbs at 2 m/s: not blocked
    assert e["surprise"] == pytest.approx(1.0)  # 2 m/s for 0.5 and for 1: gain 4 vs 2
    assert e["completed"] == 1.0
