"""The replay pilot and the pilot spec parser."""

import pandas as pd
import pytest

from vsrc.pilots import ReplayPilot, make_pilot, parse_pilot_spec


def test_rows_in_order_then_rest(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("stick_x,stick_y,button\n0.5,0,0\n1,-1,1\n")
    pilot = make_pilot(f"replay:{path}")
    pilot.reset(None, None)
    assert [pilot.act(None) for _ in range(3)] == [
        ((0.5, 0.0), False),
        ((1.0, -1.0), True),
        ((0.0, 0.0), False),
    ]
    pilot.reset(None, None)  # a new trial starts from the first row again
    assert pilot.act(None) == ((0.5, 0.0), False)


def test_reads_a_trial_log_parquet(tmp_path):
    frame = pd.DataFrame({"t": [0, 0.01], "stick_x": [0.1, 0.2], "stick_y": [0, 0],
                          "button": [False, True]})  # fmt: skip
    frame.to_parquet(tmp_path / "log.parquet")
    pilot = ReplayPilot.from_file(tmp_path / "log.parquet")
    assert len(pilot) == 2


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("stick_x,stick_y\n0,0\n", "missing column(s) button"),
        ("stick_x,stick_y,button\n0,abc,0\n", "column stick_y, data row 1: not a finite number"),
        ("stick_x,stick_y,button\n0,0,0\n0,0,2\n", "column button, data row 2: must be 0 or 1"),
    ],
)
def test_bad_replay_files_name_file_column_and_row(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        ReplayPilot.from_file(path)
    assert str(path) in str(info.value) and message in str(info.value)


def test_missing_file():
    with pytest.raises(ValueError, match="no such replay file"):
        make_pilot("replay:/nonexistent/x.csv")


def test_spec_parsing_errors():
    with pytest.raises(ValueError, match="needs a file"):
        parse_pilot_spec("replay")
    with pytest.raises(ValueError, match="not key=value"):
        parse_pilot_spec("synthetic:seed")
    with pytest.raises(ValueError, match="unknown pilot kind 'robot'"):
        make_pilot("robot")
