"""The calibration directory (``vsrc study calibrate --out DIR``): one run at a time, and
a journal that is checked before Optuna replays it.

* :func:`calibration_lock` holds ``DIR/.lock`` for a run: a second run on the same
  directory is refused in one line naming the pid that holds it, and a lock left by a
  run that died is taken over, with a note saying so.
* :func:`open_journal` opens ``DIR/journal.log`` (Optuna's journal: one JSON record a
  line, every candidate evaluated) for :class:`optuna.storages.JournalStorage`. A
  line that is not a record is an error naming the file and the line (Optuna's own
  error named neither); a last line cut short by a kill is dropped, with a note
  (Optuna skips it on reading, but its next record would be appended to it, and the
  journal would no longer load); an empty journal is a fresh start, with a note,
  unless ``DIR/calibration.json`` says candidates were evaluated: then it is refused,
  since starting afresh would overwrite that calibration with a new one.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = [
    "JOURNAL",
    "LOCK",
    "CalibrationLockError",
    "calibration_lock",
    "open_journal",
    "replayed",
]

LOCK = ".lock"
"""The lock file of a calibration directory (kept; it holds the running pid)."""
JOURNAL = "journal.log"
"""Optuna's journal of a calibration directory."""

# The locks this process holds, by the lock file's real path, with their depth: the
# command holds the directory for the whole run and the stages it calls take it again.
_HELD: dict[str, int] = {}


class CalibrationLockError(RuntimeError):
    """Another process is calibrating into the directory."""


@contextlib.contextmanager
def calibration_lock(out: str | os.PathLike) -> Iterator[None]:
    """Hold the calibration directory ``out`` (created if missing) for a ``with`` block.

    The lock is a POSIX record lock (:func:`fcntl.lockf`) on ``DIR/.lock``, which holds
    the pid of the run while it is held and is emptied when the block ends. The
    kernel releases it when the process dies, however it dies, and it belongs to the
    process alone (not to the workers it forks, which write nothing in ``DIR``), so a
    killed run's lock is free at once: a later run finds its pid still in the file,
    takes the lock over and says so on stderr. Taken again inside the block by the
    same process, it is the same lock (the command holds it across its stages).

    Raises
    ------
    CalibrationLockError
        At once, when another process holds it: ``DIR is being calibrated by pid N``.
    OSError
        The directory or the lock file cannot be made.
    """
    import fcntl

    directory = Path(out)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / LOCK
    key = os.path.realpath(path)
    if key in _HELD:
        _HELD[key] += 1
        try:
            yield
        finally:
            _HELD[key] -= 1
        return
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # EACCES or EAGAIN: held by another process
            pid = _pid_in(fd)
            who = f"pid {pid}" if pid is not None else "another process"
            raise CalibrationLockError(
                f"{directory} is being calibrated by {who}; wait for it to end or stop it"
            ) from None
        previous = _pid_in(fd)
        if previous is not None and previous != os.getpid():
            print(f"note: {directory}: took over the lock of pid {previous}, which ended "
                  "without releasing it (killed?)", file=sys.stderr, flush=True)  # fmt: skip
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        _HELD[key] = 1
        try:
            yield
        finally:
            del _HELD[key]
            with contextlib.suppress(OSError):
                os.ftruncate(fd, 0)  # released cleanly: no pid left to take over
    finally:
        os.close(fd)  # (releases the lock)


def _pid_in(fd: int) -> int | None:
    text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    return int(text) if text.isdigit() else None


def open_journal(out: str | os.PathLike):
    """The :class:`optuna.storages.journal.JournalFileBackend` of ``DIR/journal.log``,
    checked line by line first (call it holding :func:`calibration_lock`).

    A line that is not a JSON object with an integer ``op_code`` is a ``ValueError``
    naming the file and the line; so is, later, a record Optuna cannot replay, through
    :func:`replayed`. A last line without its newline is dropped (a note on stderr).
    An empty or missing journal next to a ``calibration.json`` is a ``ValueError``; an
    empty one alone is a fresh start (a note on stderr).
    """
    from optuna.storages.journal import JournalFileBackend

    class NumberedJournal(JournalFileBackend):
        """Remembers the line of the record it last handed to the storage."""

        line = 0
        path = ""

        def read_logs(self, log_number_from: int):
            for number, log in enumerate(super().read_logs(log_number_from), log_number_from):
                self.line = number + 1
                yield log

    directory = Path(out)
    path = directory / JOURNAL
    _check_journal(path, directory / "calibration.json")
    backend = NumberedJournal(str(path))
    backend.path = str(path)
    return backend


def _check_journal(path: Path, result: Path) -> None:
    data = path.read_bytes() if path.exists() else None
    lines = (data or b"").split(b"\n")
    torn = lines.pop()  # what follows the last newline: b"" unless cut short
    if not lines and result.exists():
        state = "missing" if data is None else "empty" if not data else "without a whole record"
        raise ValueError(
            f"{path}: {state}, but {result} holds a calibration: the record of its "
            f"candidates is lost; restore {path.name}, or move both away to start afresh"
        )
    if data == b"":
        print(f"note: {path} is empty (no candidate recorded: a run stopped as it began); "
              "starting afresh", file=sys.stderr, flush=True)  # fmt: skip
    for number, line in enumerate(lines, 1):
        why = _not_a_record(line)
        if why:
            raise ValueError(
                f"{path}: line {number}: {why}; the journal is damaged: restore it, or move "
                "it away to start afresh"
            )
    if torn:
        with open(path, "r+b") as f:  # Optuna would append its next record to it
            f.truncate(len(data or b"") - len(torn))
        print(f"note: {path}: dropped line {len(lines) + 1}, a record cut short (a run "
              "killed while writing it)", file=sys.stderr, flush=True)  # fmt: skip


def _not_a_record(line: bytes) -> str:
    """Why ``line`` is not one of Optuna's journal records ('' if it is one)."""
    try:
        record = json.loads(line)
    except (ValueError, UnicodeDecodeError) as exc:
        return f"not JSON ({str(exc).split(':')[0]})"
    if not isinstance(record, dict) or type(record.get("op_code")) is not int:
        return "not a journal record (a JSON object with an integer op_code)"
    return ""


def replayed(backend, action, *args: Any, **kwargs: Any):
    """``action(*args, **kwargs)`` (Optuna reading the journal of ``backend``), with an
    error of Optuna's replay as a ``ValueError`` naming the file and the line of the
    record it could not apply."""
    try:
        return action(*args, **kwargs)
    except Exception as exc:  # KeyError, AssertionError, … from Optuna's replay
        why = " ".join(f"{type(exc).__name__}: {exc}".split())
        where = f"line {backend.line}: " if backend.line else ""
        message = (f"{backend.path}: {where}a record Optuna cannot replay ({why}); the "
                   "journal is damaged: restore it, or move it away to start afresh")  # fmt: skip
    raise ValueError(message)
