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

*In 3D* (docs/baselines.md, "In 3D"): :data:`FILTERS3` holds the 3D form of each
baseline that has one (PX4-CP: its horizontal filter on a ±10° elevation band, the
vertical passed; AP-AVOID: the 3D proximity boundary's layers, ``limit_velocity_3D``
and ``adjust_velocity_z``; SERVO: its 3D scene distance; CBF: the barrier per point in
ℝ³; CBF-ECBF: its QP in ℝ³), :func:`step3` runs one tick, and
``RateController(name, dims=3)`` (or a static map of (N, 3) points) builds a
:class:`~vsrc.baselines.controller_3d.BaselineController3D`. :data:`NO_3D_FORM` says why
the others have none (NAV2-CM); asking for one raises ``ValueError`` with that reason.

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

from vsrc.baselines import (
    ardupilot,
    ardupilot_3d,
    cbf,
    cbf_3d,
    ecbf,
    ecbf_3d,
    nav2,
    px4,
    px4_3d,
    servo,
    servo_3d,
)
from vsrc.baselines._common import Diagnostics
from vsrc.baselines.ardupilot import APParams
from vsrc.baselines.ardupilot_3d import APParams3D
from vsrc.baselines.cbf import CBFParams
from vsrc.baselines.controller import BaselineController
from vsrc.baselines.ecbf import ECBFParams
from vsrc.baselines.ecbf_3d import ECBFParams3D
from vsrc.baselines.nav2 import Nav2Params
from vsrc.baselines.px4 import PX4Params
from vsrc.baselines.px4_3d import PX4Params3D
from vsrc.baselines.servo import ServoParams

__all__ = [
    "BASELINES",
    "BASELINES3",
    "FILTERS",
    "FILTERS3",
    "NO_3D_FORM",
    "PARAMS",
    "PARAMS3",
    "APParams",
    "APParams3D",
    "BaselineController",
    "CBFParams",
    "Diagnostics",
    "ECBFParams",
    "ECBFParams3D",
    "Nav2Params",
    "PX4Params",
    "PX4Params3D",
    "ServoParams",
    "step",
    "step3",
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


BASELINES3: dict[str, Callable[..., tuple[Any, Diagnostics]]] = {
    "PX4-CP": px4_3d.step3,
    "AP-AVOID": ardupilot_3d.step3,
    "SERVO": servo_3d.step3,
    "CBF": cbf_3d.step3,
    "CBF-ECBF": ecbf_3d.step3,
}
"""Filter name -> the ``step3(stick, position, velocity, points, params=None)`` of its 3D
form (3-vectors, (N, 3) points)."""

FILTERS3 = {
    "PX4-CP": px4_3d.Filter3D,
    "AP-AVOID": ardupilot_3d.Filter3D,
    "SERVO": servo_3d.Filter3D,
    "CBF": cbf_3d.Filter3D,
    "CBF-ECBF": ecbf_3d.Filter3D,
}
"""Filter name -> the class of its 3D form: ``FILTERS3[name](params)``; ``.run(stick,
position, velocity, points, data_age=0.0)`` on checked inputs (3-tuples of floats, the
stick clipped, a float64 (N, 3) array) returns ``(command 3-tuple, scale)``;
``.diagnostics()``, ``.reset()``."""

PARAMS3 = {
    "PX4-CP": PX4Params3D,
    "AP-AVOID": APParams3D,
    "SERVO": ServoParams,
    "CBF": CBFParams,
    "CBF-ECBF": ECBFParams3D,
}
"""Filter name -> the parameter class of its 3D form (a subclass of the 2D one where the
3D form adds parameters; the 2D class is taken too, the 3D parts at their defaults)."""

NO_3D_FORM = {
    "NAV2-CM": (
        "NAV2-CM has no 3D form: Nav2's Collision Monitor is a ground robot's filter (it "
        "keeps the points between min_height and max_height, 0.05-0.5 m above the base, "
        "drops their height, checks its 2D polygons and footprint against them and scales "
        "a planar twist); fly it in 2D"
    ),
}
"""Baseline name -> why it has no 3D form (the ``ValueError`` of asking for one)."""


def step3(name: str, stick, position, velocity, points=None, params=None):
    """Run the 3D form of baseline ``name`` for one tick; ``ValueError`` for a name
    without one (:data:`NO_3D_FORM`'s reason) or unknown."""
    if isinstance(name, str) and name in NO_3D_FORM:
        raise ValueError(NO_3D_FORM[name])
    try:
        fn = BASELINES3[name]
    except (KeyError, TypeError):
        raise ValueError(
            f"baseline must be one of {', '.join(BASELINES3)} in 3D, got {name!r}"
        ) from None
    return fn(stick, position, velocity, points, params)
