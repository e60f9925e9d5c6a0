"""Saving trials: the log round-trips, metrics.json says what it should, writes are atomic."""

from __future__ import annotations

import json
import math
import os
from dataclasses import fields

import pandas as pd
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

import vsrc  # noqa: E402
from vsrc.core.params import Params  # noqa: E402
from vsrc.engine.output import LOG_DTYPES, load_trial_log, save_trial, trial_record  # noqa: E402
from vsrc.engine.trial import LOG_COLUMNS, run_trial  # noqa: E402
from vsrc.pilots import ReplayPilot  # noqa: E402

# Down into hallway-1's bottom wall (start (2, 3), wall y = 0) for 2 s, then right.
INTO_WALL = [(0.0, -1.0)] * 200 + [(1.0, 0.0)] * 100


def wall_trial(method="C", seed=7, params=None):
    return run_trial(
        "hallway-1", method, ReplayPilot(INTO_WALL), params=params, seed=seed, max_time=3.0
    )


@pytest.fixture(scope="module")
def trial_c():
    return wall_trial("C")


def test_log_round_trips_with_its_columns_dtypes_and_categorical_status(trial_c, tmp_path):
    paths = save_trial(trial_c, tmp_path / "run", figure=False)
    back = load_trial_log(paths["log"])
    assert tuple(back.columns) == LOG_COLUMNS
    assert isinstance(back["status"].dtype, pd.CategoricalDtype)
    assert {c: str(t) for c, t in back.dtypes.items()} == LOG_DTYPES
    pd.testing.assert_frame_equal(back, trial_c.log)
    assert back["contact"].any()  # C drives through the wall: the bool column carries data


def test_load_trial_log_accepts_the_directory(trial_c, tmp_path):
    save_trial(trial_c, tmp_path, figure=False)
    pd.testing.assert_frame_equal(load_trial_log(tmp_path), trial_c.log)


def test_a_status_with_several_categories_round_trips(tmp_path):
    """A replayed non-finite stick cannot happen, so build the frame's status by hand."""
    trial = wall_trial("R3")
    statuses = ["ok"] * (len(trial.log) - 1) + ["invalid-input: stick must be finite"]
    log = trial.log.assign(status=pd.Categorical(statuses))
    trial = type(trial)(log, trial.metrics, trial.completed, trial.world, "R3", 7, trial.params)
    back = load_trial_log(save_trial(trial, tmp_path, figure=False)["log"])
    pd.testing.assert_frame_equal(back, log)
    assert list(back["status"].cat.categories) == sorted(set(statuses))


def test_an_empty_log_round_trips_with_a_categorical_status(tmp_path):
    """A pilot that never moves the stick logs zero rows; parquet drops the empty category."""
    trial = run_trial("hallway-1", "R3", ReplayPilot([]), max_time=0.1)
    assert len(trial.log) == 0
    back = load_trial_log(save_trial(trial, tmp_path, figure=True)["log"])
    pd.testing.assert_frame_equal(back, trial.log)
    record = json.loads((tmp_path / "metrics.json").read_text())
    assert record["t_trial"] is None and record["d_overshoot"] is None  # NaN → null


def test_metrics_json_has_the_documented_keys_and_the_trial_values(trial_c, tmp_path):
    paths = save_trial(trial_c, tmp_path, figure=False)
    record = json.loads(paths["metrics"].read_text())
    assert list(record) == [
        "schema_version",
        "t_trial",
        "d_total",
        "t_collision",
        "d_overshoot",
        "completed",
        "world",
        "method",
        "seed",
        "params",
        "vehicle",
        "vsrc_version",
    ]
    m = trial_c.metrics
    assert record["t_trial"] == m.t_trial == pytest.approx(2.99)  # 300 rows, dt = 0.01 s
    assert record["d_total"] == m.d_total
    # Solid walls: the disk reaches the bottom wall at tick 63 and stays on it (sliding
    # right) to the end, 237 ticks. With ghost walls it passes through at 5 m/s and
    # overlaps the wall for 2·(R − 1 mm)/(5 m/s·dt) ≈ 8 ticks.
    assert record["t_collision"] == m.t_collision == pytest.approx(2.37)
    assert run_trial(
        "hallway-1", "C", ReplayPilot(INTO_WALL), seed=7, max_time=3.0, walls="ghost"
    ).metrics.t_collision == pytest.approx(0.08)
    assert record["d_overshoot"] == m.d_overshoot == 0.0
    assert record["completed"] is False
    assert (record["world"], record["method"], record["seed"]) == ("hallway-1", "C", 7)
    assert record["params"] == {f.name: getattr(Params(), f.name) for f in fields(Params)}
    table_1 = {"S_c": 5.0, "P_c": 0.5, "robot_radius": 0.2, "a_max": 35.0, "d_c": 0.3, "s_d": 1.0}
    assert table_1.items() <= record["params"].items()  # paper Table I defaults
    assert record["vsrc_version"] == vsrc.__version__
    assert record["schema_version"] == 1


def test_metrics_json_carries_non_default_params_and_a_missing_seed(tmp_path):
    trial = wall_trial("R1", seed=None, params=Params(S_c=2.0, d_c=0.5))
    record = json.loads(save_trial(trial, tmp_path, figure=False)["metrics"].read_text())
    assert record["seed"] is None
    assert record["params"]["S_c"] == 2.0 and record["params"]["d_c"] == 0.5
    assert record == trial_record(trial)


def test_nan_metrics_are_written_as_json_null_not_nan(tmp_path):
    trial = run_trial("hallway-1", "C", ReplayPilot([]), max_time=0.1)
    assert math.isnan(trial.metrics.t_trial)
    text = save_trial(trial, tmp_path, figure=False)["metrics"].read_text()
    assert "NaN" not in text
    assert json.loads(text)["d_total"] is None


def test_save_trial_writes_three_files_and_leaves_no_temporary_file(trial_c, tmp_path):
    out = tmp_path / "a" / "b"  # created, parents too
    paths = save_trial(trial_c, out)
    assert paths == {
        "log": out / "log.parquet",
        "metrics": out / "metrics.json",
        "figure": out / "trajectory.png",
    }
    assert sorted(p.name for p in out.iterdir()) == [
        "log.parquet",
        "metrics.json",
        "trajectory.png",
    ]
    assert paths["figure"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_save_trial_replaces_earlier_files_atomically(trial_c, tmp_path):
    save_trial(trial_c, tmp_path, figure=False)
    other = wall_trial("R3")
    save_trial(other, tmp_path, figure=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.parquet", "metrics.json"]
    assert json.loads((tmp_path / "metrics.json").read_text())["method"] == "R3"
    pd.testing.assert_frame_equal(load_trial_log(tmp_path), other.log)


def test_a_failed_log_write_leaves_no_metrics_json(trial_c, tmp_path, monkeypatch):
    """metrics.json is written last, so its presence means the log beside it is whole."""
    import vsrc.engine.output as output

    real = output.write_atomic

    def write_atomic(path, data):
        if str(path).endswith(".parquet"):
            raise OSError("disk full")
        real(path, data)

    monkeypatch.setattr(output, "write_atomic", write_atomic)
    with pytest.raises(OSError, match="disk full"):
        save_trial(trial_c, tmp_path, figure=False)
    assert list(tmp_path.iterdir()) == []


def test_write_atomic_removes_its_temporary_file_when_the_write_fails(tmp_path, monkeypatch):
    from vsrc.files import write_atomic

    def boom(src, dst):
        raise OSError("replace failed")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="replace failed"):
        write_atomic(tmp_path / "metrics.json", "{}")
    assert list(tmp_path.iterdir()) == []


def test_load_trial_log_names_the_file_and_the_problem(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such trial log"):
        load_trial_log(tmp_path / "nope.parquet")
    junk = tmp_path / "junk.parquet"
    junk.write_text("not parquet")
    with pytest.raises(ValueError, match=r"junk\.parquet: cannot read a trial log"):
        load_trial_log(junk)
    partial = tmp_path / "partial.parquet"
    pd.DataFrame({"t": [0.0], "x": [1.0]}).to_parquet(partial)
    with pytest.raises(ValueError, match=r"partial\.parquet: not a trial log, missing column"):
        load_trial_log(partial)


def test_a_saved_log_replays_as_a_pilot(trial_c, tmp_path):
    """The log's stick and button columns drive ReplayPilot.from_file (the pilots' docs)."""
    paths = save_trial(trial_c, tmp_path, figure=False)
    again = run_trial("hallway-1", "C", ReplayPilot.from_file(paths["log"]), max_time=3.0)
    pd.testing.assert_frame_equal(again.log, trial_c.log)
