"""The replay pilot: a recorded stick and button sequence, one row per tick."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from vsrc.sim.trial import Observation
from vsrc.sim.world import World

__all__ = ["ReplayPilot"]

REPLAY_COLUMNS = ("stick_x", "stick_y", "button")


class ReplayPilot:
    """Plays back sticks and buttons: row ``k`` at tick ``k``, then rests at zero.

    Parameters
    ----------
    sticks : array_like, shape (K, 2)
        Stick deflection per tick, each axis in [-1, 1].
    buttons : array_like, shape (K,), optional
        Button per tick (0/1 or bool); all up when omitted.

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

    def __init__(self, sticks, buttons=None):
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

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> ReplayPilot:
        """Read a replay CSV (``stick_x, stick_y, button``) or a trial's ``log.parquet``.

        Raises ``ValueError`` naming the file, the column or row, and the problem.
        """
        path = Path(path)
        try:
            if path.suffix == ".parquet":
                frame = pd.read_parquet(path, columns=list(REPLAY_COLUMNS))
            else:
                frame = pd.read_csv(path)
        except FileNotFoundError:
            raise ValueError(f"{path}: no such replay file") from None
        except (ValueError, KeyError, pd.errors.ParserError) as exc:
            raise ValueError(f"{path}: cannot read a replay: {exc}") from None
        missing = [c for c in REPLAY_COLUMNS if c not in frame.columns]
        if missing:
            raise ValueError(f"{path}: missing column(s) {', '.join(missing)}; need "
                             f"{', '.join(REPLAY_COLUMNS)}")  # fmt: skip
        for c in REPLAY_COLUMNS:
            values = pd.to_numeric(frame[c], errors="coerce")
            bad = values.isna() | ~np.isfinite(values.to_numpy(float))
            if bad.any():
                row = int(np.flatnonzero(bad.to_numpy())[0])
                raise ValueError(
                    f"{path}: column {c}, data row {row + 1}: not a finite number: "
                    f"{frame[c].iloc[row]!r}"
                )
        button = frame["button"].to_numpy(float)
        if not np.isin(button, (0.0, 1.0)).all():
            row = int(np.flatnonzero(~np.isin(button, (0.0, 1.0)))[0])
            raise ValueError(f"{path}: column button, data row {row + 1}: must be 0 or 1, "
                             f"got {frame['button'].iloc[row]!r}")  # fmt: skip
        return cls(frame[["stick_x", "stick_y"]].to_numpy(float), button.astype(bool))

    def __len__(self) -> int:
        return len(self._sticks)

    def reset(self, world: World | None, rng: np.random.Generator | None) -> None:
        self._k = 0

    def act(self, obs: Observation | None) -> tuple[tuple[float, float], bool]:
        k = self._k
        self._k += 1
        if k < len(self._sticks):
            return self._sticks[k], self._buttons[k]
        return (0.0, 0.0), False
