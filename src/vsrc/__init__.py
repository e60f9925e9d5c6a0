"""vsrc — variable-scaling rate control for collision-free teleoperation.

The public API::

    from vsrc import Params, command, evaluate, RateController

See the README for a tour and ``docs/develop.md`` for the conventions.
"""

from vsrc.core import (
    METHODS,
    Command,
    Controller,
    CriticalRegion,
    Params,
    RateController,
    command,
    critical_region,
    evaluate,
    make_controller,
)

__version__ = "0.1.0"

__import__("vsrc.envs").envs.install()  # gymnasium's vsrc/Teleop-v0, lazily (vsrc.envs)


def __getattr__(name: str):
    """``vsrc.load_world`` and ``vsrc.run_trial``, imported on first use so that
    ``import vsrc`` in a control loop loads only the core (not pandas)."""
    if name == "load_world":
        from vsrc.sim.world import load_world

        return load_world
    if name == "run_trial":
        from vsrc.engine.trial import run_trial

        return run_trial
    raise AttributeError(f"module 'vsrc' has no attribute {name!r}")


__all__ = [
    "METHODS",
    "Command",
    "Controller",
    "CriticalRegion",
    "Params",
    "RateController",
    "__version__",
    "command",
    "critical_region",
    "evaluate",
    "load_world",
    "make_controller",
    "run_trial",
]
