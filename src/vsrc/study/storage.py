"""The study directory: ``trials.csv``, ``logs/``, ``protocol.json`` (docs/method.md §10).

The same layout serves simulated studies (``vsrc study simulate``) and real ones
(``vsrc study run``), so one analysis reads both::

    DIR/protocol.json   the design: methods, worlds, seed, every subject's orders
    DIR/trials.csv      one row per finished trial, TRIAL_COLUMNS
    DIR/logs/*.parquet  one 100 Hz log per trial (vsrc.engine.trial.LOG_COLUMNS)
    DIR/logs/*.json     a simulated trial's row, written just after its log
    DIR/tlx.csv         NASA-TLX per subject and method block (real or simulated)
    DIR/rankings.csv    the three rankings per subject (real or simulated)
    DIR/demographics.csv  a real session's demographics: subject, item, answer, text
    DIR/comments.csv    a real session's comments: subject, block, method, text, time
    DIR/.lock           the lock a running ``vsrc study simulate`` holds (study_lock)

Every file is written atomically (a temporary file, then a rename), so a crash
leaves either the old file or the new one, never half of one.

**protocol.json of a simulated study** (``kind = "simulated"``) is a JSON object::

    schema_version  1
    kind            "simulated"
    vsrc_version    the version that began the study
    config          StudyConfig.as_dict(): subjects, seed, methods, worlds,
                    repetitions, max_time [s], params, sensor, scale_rate [1/s],
                    population
    world_hashes    {WORLD: {"sha256": HEX, "source": FILE[, "name": NAME]}} for
                    every WORLD of config.worlds (a built-in name or a TOML path,
                    as given): sha256 of the UTF-8 text of World.to_toml() of the
                    loaded world (:func:`world_sha256`), so comments and layout do
                    not count but every value does; source is the file it was read
                    from (informative only: a moved file with the same content
                    is the same world); name, when it is not WORLD itself, is what
                    the study calls the world (:func:`world_labels`: its ``name``)
                    in the plan, trials.csv's world column and the logs' names
    design          a sentence naming the counterbalancing
    method_orders   {SUBJECT: [METHOD, ...]}
    trials          every planned trial (TrialSpec.as_dict())
    pilots          {SUBJECT: PilotParams as a dict}

A resume must find the same ``config`` and the same ``sha256`` of every world.
``world_hashes`` was added after the first release: a protocol without it gets it
recorded when the directory holds no results yet, and is refused otherwise (the
worlds its trials flew cannot be checked any more).

On a resume, a finished trial counts only if its log reads back with
:func:`expected_log_rows` rows for its ``t_trial``; otherwise its log and row file
are deleted and it is flown again. ``vsrc study simulate`` refuses a directory
with results but no ``protocol.json``, and rows of ``trials.csv`` that are not
trials of the protocol's plan.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import pandas as pd

from vsrc.files import write_atomic
from vsrc.sim.dynamics import DT

if TYPE_CHECKING:
    from vsrc.sim.world import World

__all__ = [
    "LOCK_NAME",
    "TRIAL_COLUMNS",
    "StudyDirError",
    "expected_log_rows",
    "log_name",
    "log_rows",
    "read_protocol",
    "read_trials",
    "result_files",
    "study_lock",
    "world_labels",
    "world_sha256",
    "write_json",
    "write_protocol",
    "write_trials",
]

LOCK_NAME: str = ".lock"
"""The file in a study directory that a run locks (:func:`study_lock`)."""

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
    """The log's path relative to the study directory (a slash in a world's name
    becomes ``_``, so that the log stays in ``logs/``)."""
    safe_world = Path(world).stem if world.endswith(".toml") else world
    safe_world = safe_world.replace("/", "_").replace("\\", "_")
    return f"logs/s{subject:02d}-b{block}-t{trial}-{method}-{safe_world}.parquet"


def world_labels(worlds: Mapping[str, World]) -> dict[str, str]:
    """The name each world of a study goes by in its files: ``{entry: label}``.

    ``worlds`` maps each entry of the study's ``worlds`` (a built-in name or a TOML
    path, as given) to the loaded World. A world goes by its ``name`` (a built-in
    world's name is its entry), so that ``trials.csv``, the logs' names and the
    report say ``my-corridor``, not ``studies/worlds/my-corridor.toml``. Worlds of
    the study that share a name keep their entries, which tell them apart.

    Examples
    --------
    >>> from types import SimpleNamespace as W
    >>> world_labels({"hallway-1": W(name="hallway-1"), "w/b.toml": W(name="bend"),
    ...               "x.toml": W(name="twin"), "y.toml": W(name="twin")})
    {'hallway-1': 'hallway-1', 'w/b.toml': 'bend', 'x.toml': 'x.toml', 'y.toml': 'y.toml'}
    """
    names = [w.name for w in worlds.values()]
    return {
        entry: world.name if names.count(world.name) == 1 else entry
        for entry, world in worlds.items()
    }


def write_json(path: str | os.PathLike, data: dict, *, durable: bool = True) -> None:
    """Write ``data`` as indented JSON, NaN as null, atomically (``durable``: see
    :func:`vsrc.files.write_atomic`)."""
    text = json.dumps(_nan_to_none(data), indent=2, allow_nan=False) + "\n"
    write_atomic(path, text, durable=durable)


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
    """The study's protocol, or None if it has none yet.

    Raises
    ------
    StudyDirError
        If ``protocol.json`` cannot be read, is not valid UTF-8 JSON, or is not a
        JSON object.
    """
    path = Path(study_dir) / "protocol.json"
    if not path.exists():
        return None
    try:
        protocol = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise StudyDirError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise StudyDirError(f"{path}: not valid JSON: {exc}") from None
    if not isinstance(protocol, dict):
        raise StudyDirError(
            f"{path}: not a JSON object (a {type(protocol).__name__}: {_show(protocol)})"
        )
    return protocol


def _show(value, limit: int = 40) -> str:
    text = json.dumps(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def world_sha256(world: World) -> str:
    """The content hash of a world: sha256 of its canonical TOML text [hex].

    The text is :meth:`~vsrc.sim.world.World.to_toml` of the loaded world, so the
    file's comments, layout and number spelling do not count, but every value does.
    """
    return hashlib.sha256(world.to_toml().encode("utf-8")).hexdigest()


def expected_log_rows(t_trial) -> int | None:
    """Rows of the log of a trial that lasted ``t_trial`` [s].

    One row per 10 ms tick from the first command: ``round(t_trial / DT) + 1``; 0
    when ``t_trial`` is NaN (the pilot never moved the stick). None when no log can
    have that duration (negative, infinite, not a number).
    """
    if not isinstance(t_trial, int | float) or isinstance(t_trial, bool):
        return None
    if math.isnan(t_trial):
        return 0
    if not (math.isfinite(t_trial) and t_trial >= 0):
        return None
    return round(t_trial / DT) + 1


def log_rows(path: str | os.PathLike) -> int | None:
    """Rows of a parquet log from its footer, or None if it cannot be read at all."""
    import pyarrow.parquet as pq

    try:
        return int(pq.read_metadata(path).num_rows)
    except Exception:  # a missing, empty, truncated or foreign file: not a log
        return None


def result_files(study_dir: str | os.PathLike) -> list[Path]:
    """The files of finished trials in a study directory: ``trials.csv``, ``logs/*.json``,
    ``logs/*.parquet`` (empty when it holds no results)."""
    study = Path(study_dir)
    found = [study / "trials.csv"] if (study / "trials.csv").exists() else []
    logs = study / "logs"
    if logs.is_dir():
        found += sorted(p for p in logs.iterdir() if p.suffix in (".json", ".parquet"))
    return found


@contextlib.contextmanager
def study_lock(study_dir: str | os.PathLike) -> Iterator[Path]:
    """Hold an exclusive lock on a study directory (``DIR/.lock``) for a ``with`` block.

    The lock is :func:`fcntl.flock` on ``DIR/.lock`` (created if missing, never
    removed), taken without waiting; it is released when the block ends or the
    process dies. Processes forked while it is held hold it too.

    Raises
    ------
    StudyDirError
        At once, if another process holds the lock (or the file cannot be opened).
    """
    import fcntl

    path = Path(study_dir) / LOCK_NAME
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise StudyDirError(f"{path}: cannot open the lock file: {exc.strerror or exc}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise StudyDirError(
                f"{path}: another run holds this study directory; wait for it to end or stop it"
            ) from None
        yield path
    finally:
        os.close(fd)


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
