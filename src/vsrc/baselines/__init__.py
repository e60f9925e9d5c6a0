"""Baseline safety filters: five that people fly today, transcribed from their sources,
and two control-barrier-function filters (vsrc's own and the published exponential one).

Each is a function of one control tick with the same signature (a fresh filter:
ArduPilot's acceleration limit, the one part with memory, starts from rest)::

    command, diagnostics = step(stick, position, velocity, points, params)

``stick`` in [-1, 1]² (clipped; the operator's intent is ``V_H = S_c·stick``,
``S_c`` = 5 m/s), ``position`` / ``velocity`` the robot's state [m, m/s, world
frame], ``points`` obstacle points (N, 2) [m, world frame] (N may be 0), ``params``
the filter's frozen parameter dataclass (its source's names; defaults sized to this
robot, see each module). ``command`` is the velocity to send [m/s, world frame],
shape (2,); ``diagnostics`` a :class:`Diagnostics` (``scale`` in [0, 1], the
limiting distance and direction, the filter's reason).

=========  =============================================  =========================
name       filter                                         module
=========  =============================================  =========================
PX4-CP     PX4 Collision Prevention                       :mod:`.px4`
AP-AVOID   ArduPilot AC_Avoid, proximity path             :mod:`.ardupilot`
NAV2-CM    Nav2 Collision Monitor                         :mod:`.nav2`
SERVO      MoveIt Servo collision velocity scaling        :mod:`.servo`
CBF        vsrc's velocity-level CBF QP (closed form)     :mod:`.cbf`
CBF-ECBF   exponential CBF at acceleration level          :mod:`.ecbf`
=========  =============================================  =========================

They never raise on finite input; non-finite obstacle points are skipped (not
seen); a non-finite stick, position or velocity raises ``ValueError`` (the
controller filters those). No module keeps mutable state: each filter is also a
class, :data:`FILTERS` ``[name](params)``, whose instance holds its own scratch
buffers and memory (``run`` one tick on checked inputs, ``diagnostics`` of the
last; ArduPilot's ``reset``); ``step`` makes a new one per call, and a
:class:`~vsrc.core.controller.RateController` running a baseline keeps one, over
its steps. So they may be called from any number of threads.
Through ``RateController(name, ...)`` they run behind the laws' API (static map or
live scan, stale-data stop, override, status); see ``docs/baselines.md``.

Examples
--------
>>> from vsrc.baselines import BASELINES, step
>>> sorted(BASELINES)
['AP-AVOID', 'CBF', 'CBF-ECBF', 'NAV2-CM', 'PX4-CP', 'SERVO']
>>> cmd, diag = step("CBF", (1, 0), (0, 0), (0, 0), [])
>>> cmd.tolist(), diag.scale
([5.0, 0.0], 1.0)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from vsrc.baselines import ardupilot, cbf, ecbf, nav2, px4, servo
from vsrc.baselines._common import Diagnostics
from vsrc.baselines.ardupilot import APParams
from vsrc.baselines.cbf import CBFParams
from vsrc.baselines.controller import BaselineController
from vsrc.baselines.ecbf import ECBFParams
from vsrc.baselines.nav2 import Nav2Params
from vsrc.baselines.px4 import PX4Params
from vsrc.baselines.servo import ServoParams

__all__ = [
    "BASELINES",
    "FILTERS",
    "PARAMS",
    "APParams",
    "BaselineController",
    "CBFParams",
    "Diagnostics",
    "ECBFParams",
    "Nav2Params",
    "PX4Params",
    "ServoParams",
    "step",
]

BASELINES: dict[str, Callable[..., tuple[Any, Diagnostics]]] = {
    "PX4-CP": px4.step,
    "AP-AVOID": ardupilot.step,
    "NAV2-CM": nav2.step,
    "SERVO": servo.step,
    "CBF": cbf.step,
    "CBF-ECBF": ecbf.step,
}
"""Filter name -> its ``step(stick, position, velocity, points, params=None)``."""

FILTERS = {
    "PX4-CP": px4.Filter,
    "AP-AVOID": ardupilot.Filter,
    "NAV2-CM": nav2.Filter,
    "SERVO": servo.Filter,
    "CBF": cbf.Filter,
    "CBF-ECBF": ecbf.Filter,
}
"""Filter name -> its class: ``FILTERS[name](params)`` holds one instance's state;
``.run(sx, sy, px, py, vx, vy, points)`` on checked inputs (stick clipped, floats, a
float64 (N, 2) array) returns ``(cmd_x, cmd_y, scale)``, ``.diagnostics()`` the last
tick's :class:`Diagnostics`."""

PARAMS = {
    "PX4-CP": PX4Params,
    "AP-AVOID": APParams,
    "NAV2-CM": Nav2Params,
    "SERVO": ServoParams,
    "CBF": CBFParams,
    "CBF-ECBF": ECBFParams,
}
"""Filter name -> its parameter class (``PARAMS[name]()`` gives the defaults)."""


def step(name: str, stick, position, velocity, points=None, params=None):
    """Run the baseline ``name`` for one tick; ``ValueError`` for an unknown name."""
    try:
        fn = BASELINES[name]
    except (KeyError, TypeError):
        raise ValueError(f"baseline must be one of {', '.join(BASELINES)}, got {name!r}") from None
    return fn(stick, position, velocity, points, params)
