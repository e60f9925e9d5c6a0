"""Atomic file writes, the one way vsrc writes a file that must never be half-written.

A crash, a kill -9 or a full disk leaves either the old file or the complete new
one: the data goes to a temporary file beside the target, is flushed to disk, and
is moved over the target with :func:`os.replace`. Temporary files are named
``.NAME.*.tmp`` (:data:`TMP_GLOB`), so that a directory's leftovers from a killed
run can be found and removed (:func:`remove_stray_temporaries`).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["TMP_GLOB", "remove_stray_temporaries", "write_atomic"]

TMP_GLOB: str = ".*.tmp"
"""Glob of the temporary files :func:`write_atomic` makes (and removes, unless killed)."""


def write_atomic(path: str | os.PathLike, data: bytes | str, *, durable: bool = True) -> None:
    """Write ``data`` to ``path`` so that the file is either old or complete.

    Writes a temporary file next to ``path``, flushes it to disk, then moves it
    over ``path`` with :func:`os.replace`. A new file gets mode 0644; an existing
    file keeps its mode. ``str`` data is written as UTF-8.

    Parameters
    ----------
    path : str or path-like
        The destination; its directory must exist.
    data : bytes or str
        The whole content.
    durable : bool
        Flush the data to the disk (``fsync``) before the rename, so that the new
        file survives a power cut too, not only a crash or kill of the process
        (which the rename alone survives). About 6 ms a file on this project's
        machine; a writer of many small files that checks them when it reads them
        back (the study runner checks every log on resume) may pass False.
    """
    target = Path(path)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    try:
        mode = target.stat().st_mode & 0o7777
    except FileNotFoundError:
        mode = 0o644
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(payload)
            f.flush()
            if durable:
                os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def remove_stray_temporaries(directory: str | os.PathLike, *, recursive: bool = True) -> int:
    """Delete the temporary files a killed :func:`write_atomic` left in ``directory``.

    Only files matching :data:`TMP_GLOB` are removed (never a finished file).
    Returns how many were removed. Call it only when no other process is writing
    into ``directory``.
    """
    root = Path(directory)
    found = root.rglob(TMP_GLOB) if recursive else root.glob(TMP_GLOB)
    n = 0
    for path in found:
        if path.is_file():
            with contextlib.suppress(OSError):
                path.unlink()
                n += 1
    return n
