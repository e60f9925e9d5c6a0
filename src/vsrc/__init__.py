"""vsrc — variable-scaling rate control for collision-free teleoperation.

The public API::

    from vsrc import Params, command, evaluate, RateController

See the README for a tour and ``docs/develop.md`` for the conventions.
"""

from vsrc.core import (
    METHODS,
    Command,
    CriticalRegion,
    Params,
    RateController,
    command,
    critical_region,
    evaluate,
)

__version__ = "0.1.0"

__all__ = [
    "METHODS",
    "Command",
    "CriticalRegion",
    "Params",
    "RateController",
    "__version__",
    "command",
    "critical_region",
    "evaluate",
]
