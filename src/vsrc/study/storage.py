"""The study directory: ``trials.csv``, ``logs/``, ``protocol.json`` (SPEC §10).

The same layout serves simulated studies (``vsrc study simulate``) and real ones
(``vsrc study run``), so one analysis reads both::

    DIR/protocol.json   the design: methods, worlds, seed, every subject's orders
    DIR/trials.csv      one row per finished trial, TRIAL_COLUMNS
    DIR/logs/*.parquet  one 100 Hz log per trial (vsrc.sim.trial.LOG_COLUMNS)
    DIR/tlx.csv         NASA-TLX per subject and method block (real studies)
    DIR/rankings.csv    the three rankings per subject (real studies)

Every file is written atomically (a temporary file, then a rename), so a crash
leaves either the old file or the new one, never half of one.
"""

from __future__ import annotations

import io
import json
import math
import os
from pathlib import Path

import pandas as pd

from vsrc.files import write_atomic

__all__ = [
    "TRIAL_COLUMNS",
    "StudyDirError",
    "log_name",
    "read_protocol",
    "read_trials",
    "write_json",
    "write_protocol",
    "write_trials",
]

TRIAL_COLUMNS: tuple[str, ...] = (
    "subject", "block", "method", "world", "repetition",
    "t_trial", "d_total", "t_collision", "d_overshoot", "completed",
    "trial", "label", "seed", "log",
)  # fmt: skip
"""Columns of ``trials.csv``: the issue's ten first, then the trial's place in the
block, the label the subject saw, its seed and its log's path relative to DIR."""

_INT_COLUMNS = ("subject", "block", "repetition", "trial", "seed")
_FLOAT_COLUMNS = ("t_trial", "d_total", "t_collision", "d_overshoot")


class StudyDirError(ValueError):
    """A study directory's file is missing, malformed, or holds another study."""


def log_name(subject: int, block: int, trial: int, method: str, world: str) -> str:
    """The log's path relative to the study directory."""
    safe_world = Path(world).stem if world.endswith(".toml") else world
    return f"logs/s{subject:02d}-b{block}-t{trial}-{method}-{safe_world}.parquet"


def write_json(path: str | os.PathLike, data: dict) -> None:
    """Write ``data`` as indented JSON, NaN as null, atomically."""
    write_atomic(path, json.dumps(_nan_to_none(data), indent=2, allow_nan=False) + "\n")


def _nan_to_none(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _nan_to_none(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_nan_to_none(v) for v in x]
    return x


def write_protocol(study_dir: str | os.PathLike, protocol: dict) -> None:
    write_json(Path(study_dir) / "protocol.json", protocol)


def read_protocol(study_dir: str | os.PathLike) -> dict | None:
    """The study's protocol, or None if it has none yet."""
    path = Path(study_dir) / "protocol.json"
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise StudyDirError(f"{path}: not valid JSON: {exc}") from None


def write_trials(study_dir: str | os.PathLike, rows: list[dict]) -> None:
    """Write every finished trial to ``trials.csv``, sorted by subject, block, trial."""
    frame = pd.DataFrame(rows, columns=list(TRIAL_COLUMNS))
    frame = frame.sort_values(["subject", "block", "trial"], kind="stable")
    buf = io.StringIO()
    frame.to_csv(buf, index=False, float_format="%.6f")
    write_atomic(Path(study_dir) / "trials.csv", buf.getvalue())


def read_trials(study_dir: str | os.PathLike) -> pd.DataFrame:
    """Read ``trials.csv``; ``StudyDirError`` naming the file, column and row on error.

    Parameters
    ----------
    study_dir : str or path-like

    Returns
    -------
    pandas.DataFrame
        Every column of the file. The issue's ten columns (``TRIAL_COLUMNS[:10]``) are
        required; ``subject, block, repetition, trial, seed`` are int64, the four
        metrics float64 (empty: NaN), ``completed`` bool (true/false, yes/no or 1/0),
        ``method, world, label, log`` text as written (``"007"`` stays ``"007"``; an
        empty cell is NaN, which ``method`` and ``world`` may not be). The index is
        the row's CSV line number minus 2 (header = line 1; blank lines are skipped
        but counted), so ``index + 2`` names the row in messages.

    Raises
    ------
    StudyDirError
        One line naming the file, and the column and row where a cell is wrong.
    """
    path = Path(study_dir) / "trials.csv"
    if not path.exists():
        raise StudyDirError(f"{path}: no such file (is {study_dir} a study directory?)")
    frame = _read_trials_csv(path)
    missing = [c for c in TRIAL_COLUMNS[:10] if c not in frame.columns]
    if missing:
        raise StudyDirError(f"{path}: missing column(s): {', '.join(missing)}")
    for c in _FLOAT_COLUMNS:
        frame[c] = _parsed(frame, c, path, _as_float, "not a number", allow_empty=True)
    for c in (c for c in _INT_COLUMNS if c in frame.columns):
        frame[c] = _parsed(frame, c, path, _as_int, "not an integer").astype("int64")
    frame["completed"] = _parsed(frame, "completed", path, _as_bool, "not true/false")
    frame["completed"] = frame["completed"].astype(bool)
    for c in ("method", "world"):
        empty = frame[c].isna() | (frame[c].str.strip() == "")
        if empty.any():
            raise StudyDirError(f"{path}: column {c}, row {_row(empty)}: empty")
    return frame


_TEXT_COLUMNS = ("method", "world", "label", "log")


def _read_trials_csv(path: Path) -> pd.DataFrame:
    """``trials.csv`` as pandas reads it, text columns as text, indexed by line − 2."""
    try:
        frame = pd.read_csv(path, dtype=dict.fromkeys(_TEXT_COLUMNS, str), skip_blank_lines=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise StudyDirError(f"{path}: cannot be read as CSV: {exc}") from None
    return frame[frame.notna().any(axis=1)].copy()  # blank lines out, line numbers kept


def _row(bad: pd.Series) -> int:
    """The CSV line of the first true entry of ``bad`` (index + 2)."""
    return int(bad.index[bad.to_numpy().nonzero()[0][0]]) + 2


def _parsed(frame, column, path, parse, what, *, allow_empty=False) -> pd.Series:
    """``frame[column]`` parsed cell by cell; ``StudyDirError`` at the first bad cell."""
    values = frame[column].map(lambda v: None if pd.isna(v) else parse(v))
    bad = values.isna() & frame[column].notna() if allow_empty else values.isna()
    if bad.any():
        row = _row(bad)
        cell = frame[column].loc[row - 2]
        raise StudyDirError(f"{path}: column {column}, row {row}: {what}: {cell!r}")
    return values if not allow_empty else values.astype(float)


def _as_float(v) -> float | None:
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def _as_int(v) -> int | None:
    if isinstance(v, str):
        try:
            return int(v.strip())
        except ValueError:
            v = _as_float(v)
    if v is None:
        return None
    if isinstance(v, float):
        return int(v) if v.is_integer() else None
    return None if isinstance(v, bool) else int(v)


def _as_bool(v):
    if isinstance(v, bool):
        return v
    s = str(v).strip().lower()
    return _BOOLS.get(s)


_BOOLS = {"true": True, "1": True, "1.0": True, "yes": True,
          "false": False, "0": False, "0.0": False, "no": False}  # fmt: skip
