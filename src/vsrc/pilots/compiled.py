"""The pilots that fly in compiled code, as the engine's loop takes them.

A pilot that offers ``compiled()`` (valid after its ``reset``) returns a
:class:`PilotArgs`, and the engine's loop (:func:`vsrc.engine.loop.fly`) runs its tick
by code: the synthetic human (:func:`vsrc.pilots._kernel.act`, the one implementation
of its tick) or a replay, which reads row ``k`` of its sticks and buttons at its
``k``-th tick and rests at zero after the last. The pilot's Python ``act`` runs the
same tick on the same state, so a trial flies the same in Python and in compiled code.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from vsrc.pilots._kernel import PilotState

__all__ = ["REPLAY", "SYNTHETIC", "PilotArgs", "empty_state"]

SYNTHETIC, REPLAY = 0, 1
"""The compiled pilots' codes: the synthetic human, a replay of recorded input."""


class PilotArgs(NamedTuple):
    """A pilot as the compiled loop takes it.

    Attributes
    ----------
    code : int
        :data:`SYNTHETIC` or :data:`REPLAY`.
    state : PilotState
        The synthetic pilot's state (:mod:`vsrc.pilots._kernel`); a replay's is
        :func:`empty_state`.
    sticks : ndarray, shape (K, 2)
        A replay's stick per tick (empty for the synthetic pilot).
    buttons : ndarray of bool, shape (K,)
        A replay's button per tick.
    k : ndarray of int64, shape (1,)
        A replay's next row (every tick reads one, before the trial starts too).
    """

    code: int
    state: PilotState
    sticks: np.ndarray
    buttons: np.ndarray
    k: np.ndarray


def empty_state() -> PilotState:
    """A :class:`PilotState` of empty arrays: the state slot of a pilot that has none."""
    f1, i1 = np.zeros(0), np.zeros(0, dtype=np.int64)
    return PilotState(
        f=f1, i=i1, c=f1, ring=np.zeros((0, 12)), frac=f1, z=f1, lseg=np.zeros((0, 6)),
        lmeta=np.zeros((0, 3), dtype=np.int64), lend=f1, lprof=np.zeros((0, 2)),
        walls=np.zeros((0, 5)), centers=np.zeros((0, 2)), radii=f1,
    )  # fmt: skip
