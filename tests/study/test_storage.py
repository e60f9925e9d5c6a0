"""The study directory's files: trials.csv round trip and its errors."""

import pytest

from vsrc.study.storage import TRIAL_COLUMNS, StudyDirError, log_name, read_trials, write_trials

ROW = {"subject": 1, "block": 2, "method": "R3", "world": "hallway-1", "repetition": 1,
       "t_trial": 12.5, "d_total": 24.0, "t_collision": 0.0, "d_overshoot": 0.1,
       "completed": True, "trial": 3, "label": "Method 2", "seed": 42,
       "log": "logs/s01-b2-t3-R3-hallway-1.parquet"}  # fmt: skip


def test_round_trip_sorted_and_typed(tmp_path):
    later = dict(ROW, subject=2, trial=1)
    write_trials(tmp_path, [later, ROW])
    frame = read_trials(tmp_path)
    assert list(frame.columns) == list(TRIAL_COLUMNS)
    assert frame["subject"].tolist() == [1, 2]
    assert frame["completed"].tolist() == [True, True]
    assert frame["t_trial"].iloc[0] == pytest.approx(12.5)
    assert not list(tmp_path.glob(".*tmp"))  # the atomic write left nothing behind


def test_log_name():
    assert log_name(1, 2, 3, "R3", "hallway-1") == ROW["log"]
    assert log_name(1, 2, 3, "C", "/x/y/my-world.toml") == "logs/s01-b2-t3-C-my-world.parquet"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("subject,block\n1,2\n", "missing column(s): method"),
        (",".join(TRIAL_COLUMNS[:10]) + "\n1,1,C,w,1,abc,1,0,0,True\n", "column t_trial, row 2"),
        (",".join(TRIAL_COLUMNS[:10]) + "\n1,1,C,w,1,1,1,0,0,maybe\n", "column completed, row 2"),
        (",".join(TRIAL_COLUMNS[:10]) + "\nx,1,C,w,1,1,1,0,0,True\n", "column subject, row 2"),
    ],
)
def test_bad_files_name_file_column_and_row(tmp_path, text, message):
    (tmp_path / "trials.csv").write_text(text)
    with pytest.raises(StudyDirError) as info:
        read_trials(tmp_path)
    assert "trials.csv" in str(info.value) and message in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(StudyDirError, match="no such file"):
        read_trials(tmp_path)


def test_log_names_stay_in_logs_whatever_the_world_is_called():
    assert log_name(1, 2, 3, "R3", "hallway-1") == "logs/s01-b2-t3-R3-hallway-1.parquet"
    assert log_name(1, 2, 3, "R3", "worlds/bend.toml") == "logs/s01-b2-t3-R3-bend.parquet"
    assert log_name(1, 2, 3, "R3", "a/b\\c") == "logs/s01-b2-t3-R3-a_b_c.parquet"
