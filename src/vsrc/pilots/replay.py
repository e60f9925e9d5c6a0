"""The replay pilot: a recorded stick and button sequence, one row per tick.

Two file formats (README, "Replay CSV"):

* a CSV with a header naming at least ``stick_x, stick_y, button`` (other columns
  are ignored), one row per 10 ms tick; blank lines are skipped;
* a trial's ``log.parquet`` (:mod:`vsrc.engine.output`), whose ``stick_x, stick_y,
  button`` columns are replayed and whose first ``x, y`` is the start of the world
  it was recorded in.

Rules for the values: ``stick_x`` and ``stick_y`` are finite numbers; values beyond
``[-1, 1]`` are accepted and clipped by the laws, as a live stick would be
(``vsrc.command``), so a replay of a log written with any stick reads back the
same. ``button`` is ``0`` or ``1`` (``0.0``, ``1.0``, ``true`` and ``false`` too).
Every error is one :class:`ValueError` line naming the file, the row (the 1-based
line number of the CSV file, or the 1-based row of the parquet table), the column,
the rule and the value as written: ``run.csv: line 3, column button: must be 0 or 1,
got 2``.
"""

from __future__ import annotations

import csv
import io
import math
import os
import warnings
from pathlib import Path

import numpy as np

from vsrc.pilots.base import Observation
from vsrc.pilots.compiled import REPLAY, PilotArgs, empty_state
from vsrc.sim.world import World

__all__ = ["MAX_REPLAY_BYTES", "START_TOLERANCE", "ReplayPilot"]

REPLAY_COLUMNS = ("stick_x", "stick_y", "button")
_EMPTY_STATE = empty_state()

MAX_REPLAY_BYTES: int = 256 * 1024 * 1024
"""Largest replay file [bytes]: a CSV of an hour's ticks (360 000 rows) is ~5 MiB."""

START_TOLERANCE: float = 1e-3
"""Distance [m] between a log's first position and a world's start beyond which
:meth:`ReplayPilot.reset` warns that the replay was recorded elsewhere."""


def _plain(value) -> str:
    """A value as a user wrote it: ``2``, ``nan``, ``'abc'`` (never ``np.int64(2)``)."""
    if isinstance(value, np.generic):
        value = value.item()
    if value is None:
        return "null (a missing value)"
    if isinstance(value, str):
        text = repr(value)
    elif isinstance(value, float) and value.is_integer():
        text = str(int(value))
    else:
        text = str(value)
    return text if len(text) <= 40 else text[:37] + "..."


class ReplayPilot:
    """Plays back sticks and buttons: row ``k`` at tick ``k``, then rests at zero.

    Parameters
    ----------
    sticks : array_like, shape (K, 2)
        Stick deflection per tick, finite; the laws clip each axis to [-1, 1].
    buttons : array_like, shape (K,), optional
        Button per tick (0/1 or bool); all up when omitted.
    start : array_like, shape (2,), optional
        Where the recording began [m] (a log's first ``x, y``). When given,
        :meth:`reset` warns once if a world's start is more than
        :data:`START_TOLERANCE` away from it.
    source : str or path-like, optional
        The file the replay came from, named in that warning.

    Notes
    -----
    To ask "what would R3 have done with this person's inputs?", replay a trial's
    own log: ``ReplayPilot.from_file("run/log.parquet")`` reads its ``stick_x,
    stick_y, button`` columns (the log starts at the first command, which is when
    a replay of it starts moving too). The robot's motion differs under another
    law, so the presses may no longer land inside the targets.

    Examples
    --------
    >>> pilot = ReplayPilot([(0.5, 0.0), (1.0, 0.2)], [0, 1])
    >>> pilot.reset(None, None)
    >>> [pilot.act(None) for _ in range(3)]
    [((0.5, 0.0), False), ((1.0, 0.2), True), ((0.0, 0.0), False)]
    """

    def __init__(self, sticks, buttons=None, *, start=None, source=None):
        s = np.asarray(sticks, dtype=float).reshape(-1, 2) if len(sticks) else np.zeros((0, 2))
        b = np.zeros(len(s), dtype=bool) if buttons is None else np.asarray(buttons)
        if b.shape != (len(s),):
            raise ValueError(f"buttons must have one value per stick row ({len(s)}), got {b.shape}")
        if not np.isfinite(s).all():
            row = int(np.flatnonzero(~np.isfinite(s).all(axis=1))[0])
            raise ValueError(f"sticks must be finite, got {s[row].tolist()} at row {row}")
        self._sticks = [tuple(r) for r in s.tolist()]
        self._buttons = [bool(x) for x in b.tolist()]
        self._k = 0
        self._args: PilotArgs | None = None  # the compiled twin, made on first use
        self._rng: np.random.Generator | None = None
        self.start = None if start is None else tuple(float(v) for v in np.reshape(start, 2))
        self.source = None if source is None else str(source)
        self._warned = False

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> ReplayPilot:
        """Read a replay CSV (``stick_x, stick_y, button``) or a trial's ``log.parquet``.

        Raises
        ------
        ValueError
            One line naming the file, and where it applies the row, the column, the
            rule and the value (see the module docstring); also for a missing file,
            a directory, an unreadable or over-large file (:data:`MAX_REPLAY_BYTES`).
        """
        path = Path(path)
        if path.is_dir():
            raise ValueError(f"{path}: is a directory, not a replay file")
        try:
            size = path.stat().st_size
        except FileNotFoundError:
            raise ValueError(f"{path}: no such replay file") from None
        except OSError as exc:
            raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
        if size > MAX_REPLAY_BYTES:
            raise ValueError(
                f"{path}: too large for a replay: {size} bytes, the limit is {MAX_REPLAY_BYTES}"
            )
        if path.suffix == ".parquet":
            return cls._from_parquet(path)
        return cls._from_csv(path)

    @classmethod
    def _from_csv(cls, path: Path) -> ReplayPilot:
        try:
            text = path.read_bytes().decode("utf-8-sig")
        except OSError as exc:
            raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
        except UnicodeDecodeError as exc:
            raise ValueError(f"{path}: not UTF-8 text: {exc}") from None
        reader = csv.reader(io.StringIO(text, newline=""), strict=True)
        sticks: list[tuple[float, float]] = []
        buttons: list[bool] = []
        try:
            header = next((row for row in reader if row), None)
            if header is None:
                raise ValueError(f"{path}: empty; need a header {', '.join(REPLAY_COLUMNS)}")
            names = [h.strip() for h in header]
            missing = [c for c in REPLAY_COLUMNS if c not in names]
            if missing:
                raise ValueError(f"{path}: missing column(s) {', '.join(missing)}; need "
                                 f"{', '.join(REPLAY_COLUMNS)}")  # fmt: skip
            doubled = [c for c in REPLAY_COLUMNS if names.count(c) > 1]
            if doubled:
                raise ValueError(f"{path}: line 1: column {doubled[0]} appears twice")
            at = {c: names.index(c) for c in REPLAY_COLUMNS}
            for row in reader:
                if not row or all(not cell.strip() for cell in row):
                    continue  # a blank line
                line = reader.line_num
                if len(row) != len(names):
                    raise ValueError(
                        f"{path}: line {line}: has {len(row)} fields, the header has {len(names)}"
                    )
                x = _stick(row[at["stick_x"]], path, f"line {line}", "stick_x")
                y = _stick(row[at["stick_y"]], path, f"line {line}", "stick_y")
                sticks.append((x, y))
                buttons.append(_button(row[at["button"]], path, f"line {line}"))
        except csv.Error as exc:
            raise ValueError(f"{path}: line {reader.line_num}: not valid CSV: {exc}") from None
        return cls(sticks, buttons, source=path)

    @classmethod
    def _from_parquet(cls, path: Path) -> ReplayPilot:
        import pyarrow as pa
        import pyarrow.parquet as pq

        try:
            table = pq.read_table(path)
        except (OSError, ValueError, pa.ArrowException) as exc:
            reason = " ".join(str(exc).split())
            raise ValueError(f"{path}: cannot read a replay: {reason}") from None
        missing = [c for c in REPLAY_COLUMNS if c not in table.column_names]
        if missing:
            raise ValueError(f"{path}: missing column(s) {', '.join(missing)}; need "
                             f"{', '.join(REPLAY_COLUMNS)}")  # fmt: skip
        columns = {c: table.column(c).to_pylist() for c in REPLAY_COLUMNS}
        sticks = []
        buttons = []
        for k, (sx, sy, b) in enumerate(zip(*columns.values(), strict=True)):
            where = f"row {k + 1}"
            sticks.append((_stick(sx, path, where, "stick_x"), _stick(sy, path, where, "stick_y")))
            buttons.append(_button(b, path, where))
        start = None
        if {"x", "y"} <= set(table.column_names) and table.num_rows:
            x0, y0 = table.column("x")[0].as_py(), table.column("y")[0].as_py()
            if _is_real(x0) and _is_real(y0) and math.isfinite(x0) and math.isfinite(y0):
                start = (float(x0), float(y0))
        return cls(sticks, buttons, start=start, source=path)

    def __len__(self) -> int:
        return len(self._sticks)

    def reset(self, world: World | None, rng: np.random.Generator | None) -> None:
        """Start again from the first row; warn once if ``world`` starts elsewhere.

        Emits one :class:`UserWarning` per pilot when the recording's first position
        (a log's first ``x, y``) is more than :data:`START_TOLERANCE` from
        ``world.start``: the inputs were recorded in another world (or from another
        start) and will steer the robot somewhere else. CSV replays carry no
        position and are never checked.
        """
        self._k = 0
        self._rng = rng
        if world is None or self.start is None or self._warned:
            return
        sx, sy = (float(v) for v in world.start)
        if math.hypot(self.start[0] - sx, self.start[1] - sy) > START_TOLERANCE:
            self._warned = True
            source = self.source or "the replay"
            warnings.warn(
                f"{source} was recorded starting at ({self.start[0]:.6g}, {self.start[1]:.6g}) "
                f"m, but world {world.name!r} starts at ({sx:.6g}, {sy:.6g}) m; "
                "replaying its inputs anyway",
                UserWarning,
                stacklevel=2,
            )

    @property
    def rng(self) -> np.random.Generator | None:
        """The trial's generator (from :meth:`reset`; a replay draws nothing from it)."""
        return self._rng

    def compiled(self) -> PilotArgs:
        """This replay for the engine's compiled loop: the sticks and buttons as arrays,
        and the next row (the loop advances its own copy: call after :meth:`reset`)."""
        if self._args is None:
            sticks = np.array(self._sticks, dtype=np.float64).reshape(-1, 2)
            buttons = np.array(self._buttons, dtype=np.bool_)
            self._args = PilotArgs(REPLAY, _EMPTY_STATE, sticks, buttons, np.zeros(1, np.int64))
        self._args.k[0] = self._k
        return self._args

    def act(self, obs: Observation | None) -> tuple[tuple[float, float], bool]:
        k = self._k
        self._k += 1
        if k < len(self._sticks):
            return self._sticks[k], self._buttons[k]
        return (0.0, 0.0), False


def _is_real(value) -> bool:
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


def _stick(value, path: Path, where: str, column: str) -> float:
    """A stick value from a cell (text or number); errors name file, row and column."""
    shown = _plain(value)
    if isinstance(value, str):
        text = value.strip()
        try:
            x = float(text)
        except ValueError:
            raise ValueError(f"{path}: {where}, column {column}: must be a number, "
                             f"got {shown}") from None  # fmt: skip
        shown = text  # a number as written: "got nan", not "got 'nan'"
    elif _is_real(value):
        x = float(value)
    else:
        raise ValueError(f"{path}: {where}, column {column}: must be a number, "
                         f"got {_plain(value)}")  # fmt: skip
    if not math.isfinite(x):
        raise ValueError(f"{path}: {where}, column {column}: must be finite, got {shown}")
    return x


def _button(value, path: Path, where: str) -> bool:
    """A button cell: 0/1 (or 0.0/1.0, true/false, a bool); else a one-line error."""
    if isinstance(value, bool | np.bool_):
        return bool(value)
    shown = _plain(value)
    if isinstance(value, str):
        text = value.strip()
        if text.lower() in ("true", "false"):
            return text.lower() == "true"
        try:
            value = float(text)
            shown = text  # a number as written: "got 2", not "got '2'"
        except ValueError:
            value = None
    if _is_real(value) and float(value) in (0.0, 1.0):
        return float(value) == 1.0
    raise ValueError(f"{path}: {where}, column button: must be 0 or 1, got {shown}")
