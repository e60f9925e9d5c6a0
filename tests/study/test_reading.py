"""Reading a study directory for the analysis: trials.csv through storage.read_trials
only, and rows that cannot both be right (duplicates) refused with their line numbers."""

import pandas as pd
import pytest

from vsrc.study.reading import load_study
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
    from vsrc.study.report import analyze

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
