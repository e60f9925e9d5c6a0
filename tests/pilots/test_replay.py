"""The replay pilot and the pilot spec parser."""

import math
import warnings

import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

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
        ("stick_x,stick_y,button\n0,abc,0\n", "line 2, column stick_y: must be a number"),
        ("stick_x,stick_y,button\n0,0,0\n0,0,2\n", "line 3, column button: must be 0 or 1"),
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


# --- every replay error is one line: file, row, column, rule, the value as written --------


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("stick_x,stick_y,button\n0,0,0\n0,0,2\n", "line 3, column button: must be 0 or 1, got 2"),
        ("stick_x,stick_y,button\n0,0,0.5\n", "line 2, column button: must be 0 or 1, got 0.5"),
        ("stick_x,stick_y,button\n0,0,-1\n", "line 2, column button: must be 0 or 1, got -1"),
        ("stick_x,stick_y,button\n0,0,yes\n", "line 2, column button: must be 0 or 1, got 'yes'"),
        ("stick_x,stick_y,button\n0,0,\n", "line 2, column button: must be 0 or 1, got ''"),
        ("stick_x,stick_y,button\n0,0,nan\n", "line 2, column button: must be 0 or 1, got nan"),
        ("stick_x,stick_y,button\nnan,0,0\n", "line 2, column stick_x: must be finite, got nan"),
        ("stick_x,stick_y,button\n0,-inf,0\n", "line 2, column stick_y: must be finite, got -inf"),
        (
            "stick_x,stick_y,button\n0,1e999,0\n",
            "line 2, column stick_y: must be finite, got 1e999",
        ),
        (
            "stick_x,stick_y,button\n0,abc,0\n",
            "line 2, column stick_y: must be a number, got 'abc'",
        ),
        ("stick_x,stick_y,button\n,0,0\n", "line 2, column stick_x: must be a number, got ''"),
        ("stick_x,stick_y,button\n0,0,0\n\n\n0,x,0\n", "line 5, column stick_y: must be a number"),
        ("stick_x,stick_y,button\n0,0\n", "line 2: has 2 fields, the header has 3"),
        ('stick_x,stick_y,button\n0,0,0\n"a,0,0\n', "line 3: not valid CSV"),
        ("button,stick_y,stick_x,button\n0,0,0,0\n", "line 1: column button appears twice"),
        ("", "empty; need a header stick_x, stick_y, button"),
    ],
)
def test_replay_csv_errors_name_the_line_column_and_plain_value(tmp_path, text, message):
    """``button = 2`` used to say ``got np.int64(2)``; each error is now one plain line."""
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        ReplayPilot.from_file(path)
    assert str(info.value) == f"{path}: {message}" or str(info.value).startswith(
        f"{path}: {message}"
    ), str(info.value)
    assert "np." not in str(info.value) and "\n" not in str(info.value)


def test_sticks_beyond_one_are_kept_for_the_laws_to_clip_and_extra_columns_ignored(tmp_path):
    """The stated rule: |stick| > 1 is allowed (the laws clip it, as for a live stick)."""
    path = tmp_path / "r.csv"
    path.write_text("t,button,stick_y,stick_x\n0, 1.0 ,-3, 2\n0.01,true,0,0\n0.02,0.0,0,0\n")
    pilot = ReplayPilot.from_file(path)
    pilot.reset(None, None)
    assert [pilot.act(None) for _ in range(3)] == [
        ((2.0, -3.0), True),
        ((0.0, 0.0), True),
        ((0.0, 0.0), False),
    ]


def write_log(path, **columns):
    base = {"t": [0.0, 0.01], "x": [2.0, 2.0], "y": [3.0, 3.0], "stick_x": [0.1, 0.2],
            "stick_y": [0.0, 0.0], "button": [False, True]}  # fmt: skip
    base.update(columns)
    pd.DataFrame(base).to_parquet(path)
    return path


@pytest.mark.parametrize(
    ("columns", "message"),
    [
        ({"button": [0, 2]}, "row 2, column button: must be 0 or 1, got 2"),
        ({"button": [0.0, 0.5]}, "row 2, column button: must be 0 or 1, got 0.5"),
        ({"stick_x": [-float("inf"), 0.0]}, "row 1, column stick_x: must be finite, got -inf"),
        ({"stick_y": [0.0, float("inf")]}, "row 2, column stick_y: must be finite, got inf"),
        ({"stick_y": ["a", "b"]}, "row 1, column stick_y: must be a number, got 'a'"),
        # pandas writes NaN to parquet as null
        ({"stick_y": [0.0, float("nan")]}, "row 2, column stick_y: must be a number, got null"),
        ({"button": [True, None]}, "row 2, column button: must be 0 or 1, got null"),
    ],
)
def test_replay_parquet_errors_name_the_row_column_and_plain_value(tmp_path, columns, message):
    path = write_log(tmp_path / "log.parquet", **columns)
    with pytest.raises(ValueError) as info:
        ReplayPilot.from_file(path)
    assert str(info.value).startswith(f"{path}: {message}"), str(info.value)


def test_a_file_that_is_not_parquet_is_one_line(tmp_path):
    path = tmp_path / "log.parquet"
    path.write_text("stick_x,stick_y,button\n")
    with pytest.raises(ValueError, match=r"log.parquet: cannot read a replay: ") as info:
        ReplayPilot.from_file(path)
    assert "\n" not in str(info.value)


def test_a_directory_is_refused_as_a_directory(tmp_path):
    with pytest.raises(ValueError, match=r"is a directory, not a replay file$"):
        make_pilot(f"replay:{tmp_path}")


# --- a log recorded in another world ------------------------------------------------------


class _World:
    def __init__(self, name, start):
        self.name, self.start = name, start


def test_a_log_from_another_world_warns_once_naming_file_and_both_starts(tmp_path):
    path = write_log(tmp_path / "log.parquet")  # recorded starting at (2, 3)
    pilot = ReplayPilot.from_file(path)
    with pytest.warns(UserWarning) as record:
        pilot.reset(_World("hallway-2", (1.0, 6.0)), None)
    assert len(record) == 1
    assert str(record[0].message) == (
        f"{path} was recorded starting at (2, 3) m, but world 'hallway-2' starts at (1, 6) m; "
        "replaying its inputs anyway"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pilot.reset(_World("hallway-2", (1.0, 6.0)), None)  # once per pilot
        assert pilot.act(None) == ((0.1, 0.0), False)  # and it still replays from row 1


@pytest.mark.parametrize("start", [(2.0, 3.0), (2.0009, 3.0), (2.0, 2.9995)])
def test_a_log_replayed_in_its_own_world_within_a_millimetre_is_silent(tmp_path, start):
    pilot = ReplayPilot.from_file(write_log(tmp_path / "log.parquet"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pilot.reset(_World("hallway-1", start), None)


def test_a_trial_log_replayed_in_the_built_in_world_it_came_from_is_silent(tmp_path):
    from vsrc.engine.output import save_trial
    from vsrc.engine.trial import run_trial

    trial = run_trial("hallway-3", "C", ReplayPilot([(0.5, 0.0)] * 20), max_time=0.2)
    save_trial(trial, tmp_path, figure=False)
    pilot = ReplayPilot.from_file(tmp_path / "log.parquet")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        run_trial("hallway-3", "R3", pilot, max_time=0.1)
    with pytest.warns(UserWarning, match="world 'hallway-1' starts at"):
        run_trial("hallway-1", "R3", pilot, max_time=0.1)


def test_csv_replays_carry_no_position_and_are_never_checked(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("stick_x,stick_y,button\n1,0,0\n")
    pilot = ReplayPilot.from_file(path)
    assert pilot.start is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pilot.reset(_World("anywhere", (100.0, -50.0)), None)


# --- property: any text as a replay CSV reads or raises one ValueError line ---------------


@settings(max_examples=150, deadline=None)
@given(
    body=st.text(alphabet=st.sampled_from(list('01.,-+"\n\r eEinfatrux\x00é')), max_size=60),
    header=st.sampled_from(["stick_x,stick_y,button\n", "button,stick_y,stick_x,t\n", "x\n", ""]),
)
def test_any_replay_csv_text_reads_or_raises_one_value_error_line(tmp_path_factory, body, header):
    path = tmp_path_factory.mktemp("r") / "r.csv"
    path.write_bytes((header + body).encode("utf-8"))
    try:
        pilot = ReplayPilot.from_file(path)
    except ValueError as e:
        message = str(e)
        assert message.startswith(f"{path}: ") and "\n" not in message and "np." not in message
        return
    for _ in range(len(pilot)):
        (x, y), button = pilot.act(None)
        assert math.isfinite(x) and math.isfinite(y) and isinstance(button, bool)
