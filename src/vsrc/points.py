"""Obstacle-point files: a two-column CSV of occupied points.

The format::

    x,y
    -1.0,-0.5
    -0.75,-0.5

The first line is the header ``x,y``; every further line is one point ``Q``
[m, world frame, x right, y up]. Blank lines are ignored, so a file holding only
the header is a valid map of zero points. Values must be finite numbers.

Examples
--------
>>> import tempfile, pathlib
>>> path = pathlib.Path(tempfile.mkdtemp()) / "wall.csv"
>>> save_points(path, [(1.2, 0.0), (1.2, 0.6)])
>>> print(path.read_text(), end="")
x,y
1.2,0.0
1.2,0.6
>>> load_points(path).tolist()
[[1.2, 0.0], [1.2, 0.6]]
>>> save_points(path, [])  # zero points: the header only
>>> load_points(path).shape
(0, 2)
"""

from __future__ import annotations

import csv
import math
import os

import numpy as np

from vsrc.files import write_atomic

__all__ = ["HEADER", "load_points", "save_points"]

HEADER: tuple[str, str] = ("x", "y")
"""The column names every obstacle CSV starts with."""


def load_points(path: str | os.PathLike) -> np.ndarray:
    """Read an obstacle CSV (header ``x,y``, one point a row).

    Parameters
    ----------
    path : str or path-like
        The file to read.

    Returns
    -------
    ndarray of float64, shape (N, 2)
        The points [m, world frame], in file order; N is 0 for a file holding
        only the header.

    Raises
    ------
    ValueError
        If the header is missing or wrong, a row does not have exactly two
        fields, or a field is not a finite number. The message names the file,
        the line number, the field and the bad value, e.g.
        ``walls.csv, line 4, field 'y': expected a finite number [m], got 'abc'``.
    OSError
        If the file cannot be read.
    """
    name = os.fspath(path)
    rows: list[tuple[float, float]] = []
    # utf-8-sig: tolerate the byte-order mark spreadsheet programs write.
    with open(path, newline="", encoding="utf-8-sig") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            raise ValueError(f"{name}, line 1: file is empty, expected the header 'x,y'")
        if tuple(h.strip() for h in header) != HEADER:
            raise ValueError(f"{name}, line 1: header must be 'x,y', got {','.join(header)!r}")
        for row in reader:
            line = reader.line_num
            if not row or (len(row) == 1 and not row[0].strip()):
                continue  # a blank line
            if len(row) != 2:
                raise ValueError(
                    f"{name}, line {line}: expected 2 fields (x,y), "
                    f"got {len(row)}: {','.join(row)!r}"
                )
            rows.append(
                (_number(row[0], name, line, "x"), _number(row[1], name, line, "y")),
            )
    if not rows:
        return np.zeros((0, 2))
    return np.array(rows, dtype=np.float64)


def save_points(path: str | os.PathLike, points) -> None:
    """Write points as an obstacle CSV, atomically.

    The text goes to a temporary file in the same directory, which then replaces
    ``path`` in one step (:func:`os.replace`), so a reader never sees half a file
    and a crash never leaves one behind. Values are written in Python's shortest
    round-trip form, so :func:`load_points` gives back the same floats.

    Parameters
    ----------
    path : str or path-like
        The file to write; its directory must exist.
    points : array_like, shape (N, 2)
        The points [m, world frame]; N may be 0.

    Raises
    ------
    ValueError
        If ``points`` does not have shape (N, 2) or holds a non-finite value.
    OSError
        If the file cannot be written.
    """
    q = np.asarray(points, dtype=np.float64)
    if q.size == 0:
        q = np.zeros((0, 2))
    if q.ndim != 2 or q.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2) [m], got shape {q.shape}")
    bad = ~np.isfinite(q).all(axis=1)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ValueError(f"points must be finite, got {q[row].tolist()} at row {row}")
    lines = [",".join(HEADER)]
    lines.extend(f"{x!r},{y!r}" for x, y in q.tolist())
    write_atomic(path, "\n".join(lines) + "\n")


def _number(text: str, name: str, line: int, field: str) -> float:
    """Parse one CSV field as a finite float, or raise the loader's ValueError."""
    where = f"{name}, line {line}, field {field!r}"
    if not text.strip():
        raise ValueError(f"{where}: value is missing")
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise ValueError(f"{where}: expected a finite number [m], got {text!r}")
    return value
