"""Reading a study directory for the analysis: trials.csv through storage.read_trials
only, rows that cannot both be right (duplicates) refused with their line numbers, the
logs, worlds and the protocol's parameters."""

import pandas as pd
import pytest

from tests.analysis.synthetic import WORLDS, write_synthetic_study
from vsrc import Params
from vsrc.analysis.reading import (
    load_logs,
    load_study,
    load_trajectories,
    load_worlds,
    study_params,
    study_scale_rate,
)
from vsrc.study.storage import StudyDirError, read_trials

HEADER = (
    "subject,block,method,world,repetition,t_trial,d_total,t_collision,d_overshoot,completed,"
    "trial,log"
)


def write_trials(directory, *rows: str):
    """trials.csv with HEADER as line 1 and ``rows`` as lines 2, 3, …"""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "trials.csv").write_text("\n".join([HEADER, *rows]) + "\n")
    return directory


ROWS = (
    "1,1,C,hallway-1,1,20.5,30.0,0.0,0.0,True,1,logs/a.parquet",
    "1,1,C,007,1,21.0,31.0,0.5,0.0,False,2,",
    "1,2,R3,hallway-1,1,22.0,30.5,0.0,0.2,true,1,0001",
    "2,1,R3,hallway-1,1,23.0,32.0,0.0,0.1,1,1,",
)


def test_the_analysis_reads_trials_csv_with_read_trials(tmp_path):
    """One reader: load_study's trials are read_trials' frame, text columns kept as text
    (a world named 007 stays '007', an empty log stays missing), completed as bool."""
    d = write_trials(tmp_path, *ROWS)
    trials = load_study(d).trials
    pd.testing.assert_frame_equal(trials, read_trials(d))
    assert trials["world"].tolist() == ["hallway-1", "007", "hallway-1", "hallway-1"]
    assert trials["log"].iloc[2] == "0001" and pd.isna(trials["log"].iloc[1])
    assert trials["completed"].tolist() == [True, False, True, True]
    assert trials["subject"].dtype == "int64" and trials["t_trial"].dtype == "float64"


@pytest.mark.parametrize(
    ("line", "bad", "message"),
    [
        (3, "1,1,C,007,1,abc,31.0,0.5,0.0,False,2,", "column t_trial, row 3: not a number: 'abc'"),
        (
            4,
            "1,2,R3,hallway-1,1,22.0,30.5,0.0,0.2,maybe,1,",
            "column completed, row 4: not true/false",
        ),
        (2, "1,1,,hallway-1,1,20.5,30.0,0.0,0.0,True,1,", "column method, row 2: empty"),
        (5, "2,1,R3,,1,23.0,32.0,0.0,0.1,1,1,", "column world, row 5: empty"),
    ],
)
def test_a_bad_cell_stops_the_analysis_with_file_column_and_row(tmp_path, line, bad, message):
    """Every bad cell of trials.csv is one line naming the file, the column and the CSV
    line (header = line 1), never a silently missing value or a message without a row."""
    from vsrc.analysis.report import analyze

    rows = list(ROWS)
    rows[line - 2] = bad
    d = write_trials(tmp_path, *rows)
    with pytest.raises(StudyDirError) as info:
        analyze(d)
    text = str(info.value)
    assert text.startswith(str(d / "trials.csv") + ": ") and message in text
    assert "\n" not in text


def test_line_numbers_count_blank_lines(tmp_path):
    """A blank line is skipped but still counted, so the row number is the file's line."""
    d = write_trials(tmp_path, ROWS[0], "", ROWS[1].replace("21.0", "x"))
    with pytest.raises(StudyDirError, match="column t_trial, row 4: not a number"):
        load_study(d)
    assert len(read_trials(write_trials(tmp_path / "ok", ROWS[0], "", ROWS[1]))) == 2


def test_an_empty_trials_csv_names_the_file(tmp_path):
    (tmp_path / "trials.csv").write_text("")
    with pytest.raises(StudyDirError, match=r"trials\.csv: "):
        load_study(tmp_path)
    write_trials(tmp_path)
    with pytest.raises(StudyDirError, match=r"trials\.csv: no trials"):
        load_study(tmp_path)


# --- duplicate rows ---------------------------------------------------------------------------


def test_two_rows_of_the_same_trial_are_refused_naming_both_lines(tmp_path):
    """Same subject, block and trial on lines 2 and 5: one line naming the file and both."""
    d = write_trials(tmp_path, *ROWS, "1,1,H,hallway-2,1,20.0,30.0,0.0,0.0,True,1,")
    with pytest.raises(StudyDirError) as info:
        load_study(d)
    assert str(info.value) == (
        f"{d / 'trials.csv'}: rows 2 and 6 are the same trial (subject 1, block 1, trial 1)"
    )


def test_two_rows_of_the_same_flight_are_refused_naming_both_lines(tmp_path):
    """Same subject, method, world and repetition (in different trials): refused too."""
    d = write_trials(tmp_path, *ROWS, "1,2,R3,hallway-1,1,20.0,30.0,0.0,0.0,True,5,")
    with pytest.raises(StudyDirError) as info:
        load_study(d)
    assert str(info.value) == (
        f"{d / 'trials.csv'}: rows 4 and 6 are the same flight "
        "(subject 1, method R3, world hallway-1, repetition 1)"
    )


def test_the_cli_refuses_duplicates_in_one_line(tmp_path):
    from click.testing import CliRunner

    from vsrc.cli.main import main

    d = write_trials(tmp_path / "s", *ROWS, ROWS[0])
    result = CliRunner().invoke(main, ["study", "analyze", str(d)])
    assert result.exit_code != 0
    assert result.output.strip().splitlines() == [
        f"Error: {d / 'trials.csv'}: rows 2 and 6 are the same trial (subject 1, block 1, trial 1)"
    ]


# --- logs, worlds and the protocol's parameters -------------------------------------------------


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return write_synthetic_study(tmp_path_factory.mktemp("study") / "study-a")


def test_load_study_names_the_file_and_the_problem(tmp_path):
    with pytest.raises(FileNotFoundError, match="trials.csv"):
        load_study(tmp_path)
    pd.DataFrame({"subject": [1], "method": ["C"]}).to_csv(tmp_path / "trials.csv", index=False)
    # trials.csv is read by storage.read_trials: the ten columns are required
    with pytest.raises(StudyDirError, match=r"trials\.csv: missing column\(s\): block, world, "):
        load_study(tmp_path)


def test_missing_logs_are_counted_and_long_logs_thinned(study, tmp_path):
    s = load_study(study)
    trials = s.trials.copy()
    trials.loc[trials.index[:3], "log"] = "logs/none.parquet"
    paths, notes = load_trajectories(type(s)(s.directory, trials))
    assert notes == ["3 trial log(s) missing: their paths are not drawn"]
    assert sum(len(v) for v in paths.values()) == 2 * 40 - 3
    assert all(len(xy) <= 800 and xy.shape[1] == 2 for v in paths.values() for xy in v)


def test_logs_without_stick_columns_give_paths_but_no_profile(tmp_path):
    """Old logs (no stick, command, target): paths are read, profiles left out, a note says so."""
    study_dir = write_synthetic_study(tmp_path / "old", n_subjects=2, logs_for=1, tlx=False,
                                      rankings=False, profile_columns=False)  # fmt: skip
    s = load_study(study_dir)
    worlds, _ = load_worlds(WORLDS, study_dir)
    logs = load_logs(s, worlds)
    assert sum(len(v) for v in logs.paths.values()) == 40 and logs.profiles == {}
    assert logs.notes == [
        "40 trial log(s) without the columns x, y, vx, vy, stick_x, stick_y, cmd_x, cmd_y, "
        "target: left out of the exit profile"
    ]
    assert load_logs(s).notes == []  # no worlds given: paths only, nothing to miss


def test_study_params_come_from_the_protocol_or_fall_back_with_a_note(study):
    s = load_study(study)
    params, notes = study_params(s)
    assert params == Params() and "Table I defaults" in notes[0]
    recorded = type(s)(s.directory, s.trials, protocol={"config": {"params": {"S_c": 2.5}}})
    assert study_params(recorded) == (Params(S_c=2.5), [])
    bad = type(s)(s.directory, s.trials, protocol={"config": {"params": {"P_c": -1}}})
    params, notes = study_params(bad)
    assert params == Params() and "P_c must be > 0" in notes[0]


def test_the_scale_rate_comes_from_the_protocol_or_is_the_default(study):
    s = load_study(study)
    assert study_scale_rate(s) == 0.25  # the default
    for recorded, expected in ((1.0, 1.0), (None, 0.25), ("fast", 0.25), (-2, 0.25)):
        other = type(s)(s.directory, s.trials, protocol={"config": {"scale_rate": recorded}})
        assert study_scale_rate(other) == expected
