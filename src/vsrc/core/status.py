"""The safety filter's status: what a control loop must act on, as a type.

Every :class:`~vsrc.core.controller.RateController` step returns one of these, with
the detail (what was wrong) in a field of its own, never folded into the status.
``Status`` is a :class:`str` enum, so a status compares equal to its value
(``Status.OK == "ok"``) and prints as it (``str(Status.STALE_DATA) == "stale-data"``).

Examples
--------
>>> Status("stale-data") is Status.STALE_DATA
True
>>> [s.value for s in Status]
['ok', 'override', 'stale-data', 'invalid-input', 'internal-error']
>>> Status.OVERRIDE.moves, Status.STALE_DATA.moves
(True, False)
"""

from __future__ import annotations

import enum

__all__ = ["STATUS_CODES", "Status"]


class Status(enum.StrEnum):
    """The outcome of one safety-filter step.

    Attributes
    ----------
    OK : the law ran normally.
    OVERRIDE : the operator bypassed the risk scaling (and the stale-data stop).
    STALE_DATA : the obstacle data was missing or too old: the command is zero.
    INVALID_INPUT : an input was malformed (see the command's ``detail``): zero.
    INTERNAL_ERROR : the filter itself failed (a bug; see ``detail``): zero.
    """

    OK = "ok"
    OVERRIDE = "override"
    STALE_DATA = "stale-data"
    INVALID_INPUT = "invalid-input"
    INTERNAL_ERROR = "internal-error"

    @property
    def moves(self) -> bool:
        """Whether a command with this status may be non-zero (``OK`` or ``OVERRIDE``)."""
        return self in (Status.OK, Status.OVERRIDE)


STATUS_CODES: tuple[str, ...] = tuple(s.value for s in Status)
"""The statuses by code, as compiled loops and trial logs number them (``ok`` = 0, …)."""
OK_CODE, OVERRIDE_CODE, STALE_CODE, INVALID_CODE, INTERNAL_CODE = range(len(STATUS_CODES))
