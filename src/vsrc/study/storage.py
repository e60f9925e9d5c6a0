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

    Only the issue's ten columns are required; others are kept as they are.
    """
    path = Path(study_dir) / "trials.csv"
    if not path.exists():
        raise StudyDirError(f"{path}: no such file (is {study_dir} a study directory?)")
    try:
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise StudyDirError(f"{path}: cannot be read as CSV: {exc}") from None
    missing = [c for c in TRIAL_COLUMNS[:10] if c not in frame.columns]
    if missing:
        raise StudyDirError(f"{path}: missing column(s): {', '.join(missing)}")
    for c in _FLOAT_COLUMNS:
        values = pd.to_numeric(frame[c], errors="coerce")
        bad = values.isna() & frame[c].notna()
        if bad.any():
            row = int(bad.to_numpy().nonzero()[0][0])
            raise StudyDirError(
                f"{path}: column {c}, row {row + 2}: not a number: {frame[c][row]!r}"
            )
        frame[c] = values
    for c in _INT_COLUMNS:
        if c in frame.columns:
            values = pd.to_numeric(frame[c], errors="coerce")
            if values.isna().any():
                row = int(values.isna().to_numpy().nonzero()[0][0])
                raise StudyDirError(
                    f"{path}: column {c}, row {row + 2}: not an integer: {frame[c][row]!r}"
                )
            frame[c] = values.astype("int64")
    frame["completed"] = frame["completed"].map(_as_bool)
    if frame["completed"].isna().any():
        row = int(frame["completed"].isna().to_numpy().nonzero()[0][0])
        raise StudyDirError(f"{path}: column completed, row {row + 2}: not true/false")
    frame["method"] = frame["method"].astype(str)
    frame["world"] = frame["world"].astype(str)
    return frame


def _as_bool(v):
    if isinstance(v, bool):
        return v
    s = str(v).strip().lower()
    return {"true": True, "1": True, "false": False, "0": False}.get(s)
