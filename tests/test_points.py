"""Obstacle CSV files: round trips, atomic writes, the loader's error messages."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from vsrc.points import load_points, save_points

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def write(tmp_path: Path, text: str, name: str = "q.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# --- round trips -------------------------------------------------------------------


def test_save_then_load_gives_back_the_same_floats_bit_for_bit(tmp_path):
    rng = np.random.default_rng(7)
    q = rng.normal(scale=10.0, size=(200, 2))
    q[0] = (0.1, -0.0)
    q[1] = (1e-300, 1.7976931348623157e308)
    path = tmp_path / "q.csv"
    save_points(path, q)
    back = load_points(path)
    assert back.dtype == np.float64
    assert back.shape == (200, 2)
    assert np.array_equal(back, q)


def test_zero_points_are_written_as_the_header_alone_and_read_back_as_shape_0_2(tmp_path):
    path = tmp_path / "empty.csv"
    save_points(path, np.zeros((0, 2)))
    assert path.read_text() == "x,y\n"
    assert load_points(path).shape == (0, 2)
    save_points(path, [])
    assert load_points(path).shape == (0, 2)


def test_loader_skips_blank_lines_and_tolerates_spaces_crlf_and_a_byte_order_mark(tmp_path):
    path = tmp_path / "q.csv"
    path.write_bytes(b"\xef\xbb\xbf x , y \r\n1, 2\r\n\r\n   \r\n-3.5 ,4e-1\r\n\r\n")
    assert load_points(path).tolist() == [[1.0, 2.0], [-3.5, 0.4]]


def test_a_header_only_file_with_trailing_blank_lines_is_zero_points(tmp_path):
    assert load_points(write(tmp_path, "x,y\n\n\n")).shape == (0, 2)


def test_saved_file_has_the_documented_format(tmp_path):
    path = tmp_path / "q.csv"
    save_points(path, [(1.2, 0), (-0.25, 0.5)])
    assert path.read_text() == "x,y\n1.2,0.0\n-0.25,0.5\n"


# --- atomic writes ------------------------------------------------------------------


def test_save_replaces_an_existing_file_and_leaves_no_temporary_file(tmp_path):
    path = tmp_path / "q.csv"
    save_points(path, [(1, 2)])
    save_points(path, [(3, 4), (5, 6)])
    assert load_points(path).tolist() == [[3.0, 4.0], [5.0, 6.0]]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q.csv"]


def test_a_failed_save_keeps_the_old_file_intact_and_cleans_up(tmp_path, monkeypatch):
    path = tmp_path / "q.csv"
    save_points(path, [(1, 2)])

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        save_points(path, [(3, 4)])
    monkeypatch.undo()
    assert load_points(path).tolist() == [[1.0, 2.0]]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q.csv"]


def test_a_new_file_is_world_readable_and_an_existing_file_keeps_its_mode(tmp_path):
    path = tmp_path / "q.csv"
    save_points(path, [(1, 2)])
    assert path.stat().st_mode & 0o777 == 0o644
    path.chmod(0o600)
    save_points(path, [(3, 4)])
    assert path.stat().st_mode & 0o777 == 0o600


@pytest.mark.parametrize(
    ("points", "message"),
    [
        (np.zeros((3, 3)), r"points must have shape \(N, 2\) \[m\], got shape \(3, 3\)"),
        (np.zeros(2), r"got shape \(2,\)"),
        ([(0, 0), (1, float("nan"))], r"points must be finite, got \[1.0, nan\] at row 1"),
        ([(float("inf"), 0)], r"at row 0"),
    ],
)
def test_save_rejects_a_wrong_shape_or_a_non_finite_value_and_writes_nothing(
    tmp_path, points, message
):
    path = tmp_path / "q.csv"
    with pytest.raises(ValueError, match=message):
        save_points(path, points)
    assert not path.exists()


# --- the loader's errors: file, line, field, value -------------------------------------


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "q.csv, line 1: file is empty, expected the header 'x,y'"),
        ("a,b\n1,2\n", "q.csv, line 1: header must be 'x,y', got 'a,b'"),
        ("x\n1\n", "q.csv, line 1: header must be 'x,y', got 'x'"),
        ("1,2\n3,4\n", "q.csv, line 1: header must be 'x,y', got '1,2'"),
        ("x,y\n1,2\n1,2,3\n", "q.csv, line 3: expected 2 fields (x,y), got 3: '1,2,3'"),
        ("x,y\n5\n", "q.csv, line 2: expected 2 fields (x,y), got 1: '5'"),
        (
            "x,y\n1,2\n\nabc,2\n",
            "q.csv, line 4, field 'x': expected a finite number [m], got 'abc'",
        ),
        ("x,y\n1,0.5m\n", "q.csv, line 2, field 'y': expected a finite number [m], got '0.5m'"),
        ("x,y\n1,nan\n", "q.csv, line 2, field 'y': expected a finite number [m], got 'nan'"),
        ("x,y\n-inf,1\n", "q.csv, line 2, field 'x': expected a finite number [m], got '-inf'"),
        ("x,y\n1,\n", "q.csv, line 2, field 'y': value is missing"),
        ("x,y\n ,1\n", "q.csv, line 2, field 'x': value is missing"),
    ],
)
def test_loader_error_names_the_file_line_field_and_value(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ValueError) as info:
        load_points(path)
    assert str(info.value) == f"{tmp_path / 'q.csv'}{message[len('q.csv') :]}"


def test_loader_counts_physical_lines_past_a_quoted_field_with_a_newline(tmp_path):
    path = write(tmp_path, 'x,y\n"1\n",2\n3,oops\n')
    with pytest.raises(ValueError, match=r"line 4, field 'y'.*'oops'"):
        load_points(path)


def test_a_missing_file_is_an_oserror(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_points(tmp_path / "nope.csv")


# --- the shipped example -------------------------------------------------------------


def test_hallway_example_holds_exactly_the_spec_5_3_walls():
    """docs/method.md §5.3 "hallway": walls y = ±0.5, x = -1 … 3 step 0.25 (17 × 2 = 34 points)."""
    q = load_points(EXAMPLES / "hallway-case.csv")
    xs = -1.0 + 0.25 * np.arange(17)
    expected = {(float(x), y) for x in xs for y in (-0.5, 0.5)}
    assert q.shape == (34, 2)
    assert {tuple(row) for row in q.tolist()} == expected
