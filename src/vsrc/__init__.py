"""vsrc — variable-scaling rate control for collision-free teleoperation.

The public API::

    from vsrc import Params, command, evaluate, RateController

See the README for a tour and ``docs/develop.md`` for the conventions. Every name is
imported on first use (``lazy_loader``), so ``import vsrc`` costs nothing and a
control loop that only steps a controller never loads pandas.
"""

import lazy_loader as _lazy

__version__ = "0.2.0"

__getattr__, __dir__, __all__ = _lazy.attach(
    __name__,
    submodules=["baselines"],
    submod_attrs={
        "core": [
            "METHODS",
            "Command",
            "Controller",
            "CriticalRegion",
            "Params",
            "RateController",
            "Shaper",
            "command",
            "critical_region",
            "evaluate",
            "make_controller",
        ],
        "engine": ["run_trial"],
        "sim.plants": ["Plant", "make_vehicle"],
        "sim.world": ["load_world"],
    },
)
__all__ = [*__all__, "__version__"]

__import__("vsrc.envs").envs.install()  # gymnasium's vsrc/Teleop-v0, lazily (vsrc.envs)
