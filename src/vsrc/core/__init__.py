"""Pure numerics of the variable-scaling laws: no files, clocks, windows or globals.

Importing this package never imports pygame or matplotlib.
"""

from vsrc.core.controller import Controller, RateController, make_controller
from vsrc.core.law import METHODS, Command, command, evaluate
from vsrc.core.params import Params
from vsrc.core.region import CriticalRegion, critical_region

__all__ = [
    "METHODS",
    "Command",
    "Controller",
    "CriticalRegion",
    "Params",
    "RateController",
    "command",
    "critical_region",
    "evaluate",
    "make_controller",
]
