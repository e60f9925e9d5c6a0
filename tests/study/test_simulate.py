"""The simulated study: files, resume, and results independent of --jobs (SPEC §10)."""

import json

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


def test_results_do_not_depend_on_jobs(serial, tmp_path):
    d, _ = serial
    simulate_study(tmp_path, SMALL, jobs=2, progress=False)
    a = pd.read_csv(d / "trials.csv")
    b = pd.read_csv(tmp_path / "trials.csv")
    pd.testing.assert_frame_equal(a, b)
    for rel in a["log"]:
        pd.testing.assert_frame_equal(pd.read_parquet(d / rel), pd.read_parquet(tmp_path / rel))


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
        ({"subjects": 0}, "subjects must be >= 1"),
        ({"methods": ("C", "R9")}, "unknown method(s) R9"),
        ({"methods": ("C", "C")}, "must not repeat"),
        ({"sensor": "sonar"}, "sensor must be"),
        ({"max_time": 0}, "max_time must be > 0"),
    ],
)
def test_bad_configs_say_what_is_wrong(kwargs, message):
    with pytest.raises(ValueError) as info:
        StudyConfig(**kwargs)
    assert message in str(info.value)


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
    result = runner.invoke(main, ["study", "analyze", str(tmp_path)])
    assert result.exit_code != 0 and "trials.csv" in result.output
