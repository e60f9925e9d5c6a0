"""The trial log's columns: one table for what a trial records, where each value comes
from, its type and its unit.

Both trial loops (the Python :class:`~vsrc.engine.trial.Flight` and the compiled
:func:`~vsrc.engine.loop.fly`) record, per tick, the float *row*: the state the tick
started from and the stick (source ``"state"``), then the law's diagnostics copied
from the controller's output vector (source: a slot of :data:`vsrc.core.law.OUT`);
the integer and boolean columns beside it; and, after the trial, the columns derived
from the positions (``"derived"``: contact and clearance, from the walls). Everything
else is read from this table: :data:`LOG_COLUMNS` (the log's order),
:data:`ROW_COLUMNS` (the float row), :data:`KERNEL_SLOTS` (which output slot fills
which row column) and :data:`LOG_DTYPES` (the file format).

Examples
--------
>>> LOG_COLUMNS[:5]
('t', 'x', 'y', 'vx', 'vy')
>>> ROW_COLUMNS[N_STATE:]
('cmd_x', 'cmd_y', 'scale_x', 'scale_y', 'risk', 'risk_x', 'risk_y')
>>> LOG_DTYPES["status"], LOG_UNITS["clearance"]
('category', 'm')
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from vsrc.core.law import OUT

__all__ = [
    "KERNEL_SLOTS",
    "LOG_COLUMNS",
    "LOG_DTYPES",
    "LOG_TABLE",
    "LOG_UNITS",
    "N_STATE",
    "ROW_COLUMNS",
    "Column",
]


class Column(NamedTuple):
    """One column of a trial log."""

    name: str
    source: str  # "state", "derived", or the name of an OUT slot
    dtype: str
    unit: str
    doc: str


LOG_TABLE: tuple[Column, ...] = (
    Column("t", "state", "float64", "s", "time since the trial's first command"),
    Column("x", "state", "float64", "m", "the vehicle's position at the start of the tick"),
    Column("y", "state", "float64", "m", ""),
    Column("vx", "state", "float64", "m/s", "the vehicle's velocity at the start of the tick"),
    Column("vy", "state", "float64", "m/s", ""),
    Column("stick_x", "state", "float64", "1", "the stick read this tick"),
    Column("stick_y", "state", "float64", "1", ""),
    Column("cmd_x", "VX", "float64", "m/s", "the commanded velocity"),
    Column("cmd_y", "VY", "float64", "m/s", ""),
    Column("scale_x", "SCALE_X", "float64", "1", "the law's scales along its local axes"),
    Column("scale_y", "SCALE_Y", "float64", "1", ""),
    Column("risk", "RISK", "float64", "1", "the overall risk C_r"),
    Column("risk_x", "RISK_X", "float64", "1", "the risks the law used along its axes"),
    Column("risk_y", "RISK_Y", "float64", "1", ""),
    Column("contact", "derived", "bool", "", "the vehicle touching a wall (docs/method.md §7)"),
    Column("clearance", "derived", "float64", "m", "distance to the nearest wall minus R"),
    Column("target", "state", "int64", "", "the current target's index before this tick"),
    Column("button", "state", "bool", "", "the button read this tick"),
    Column("status", "state", "category", "", "the controller's status"),
)
"""Every column of a trial log, in the log's order."""

LOG_COLUMNS: tuple[str, ...] = tuple(c.name for c in LOG_TABLE)
"""The log's columns, in order."""

ROW_COLUMNS: tuple[str, ...] = tuple(
    c.name for c in LOG_TABLE if c.dtype == "float64" and c.source != "derived"
)
"""The float columns a loop records per tick, in their order in a row: the state and
stick (the first :data:`N_STATE`), then the law's output slots."""

N_STATE: int = sum(1 for c in LOG_TABLE if c.source == "state" and c.dtype == "float64")
"""How many row columns come from the loop's state (``t`` … ``stick_y``)."""

KERNEL_SLOTS: np.ndarray = np.array(
    [getattr(OUT, c.source) for c in LOG_TABLE if c.source not in ("state", "derived")],
    dtype=np.int64,
)
"""For each row column after the first :data:`N_STATE`, its slot in the controller's
output vector (:data:`vsrc.core.law.OUT`)."""
KERNEL_SLOTS.setflags(write=False)

LOG_DTYPES: dict[str, str] = {c.name: c.dtype for c in LOG_TABLE}
"""The dtype of each log column, as a trial makes it and ``log.parquet`` stores it."""

LOG_UNITS: dict[str, str] = {c.name: c.unit for c in LOG_TABLE}
"""The unit of each log column ("" for none, "1" for dimensionless)."""

assert ROW_COLUMNS[:N_STATE] == ("t", "x", "y", "vx", "vy", "stick_x", "stick_y")
