"""Pure numerics of the variable-scaling laws: no files, clocks, windows or globals.

Importing this package never imports pygame or matplotlib; its names load on first
use (``lazy_loader``), the compiled law (numba) with the first of them that needs it.
"""

import lazy_loader as _lazy

__getattr__, __dir__, __all__ = _lazy.attach(
    __name__,
    submod_attrs={
        "controller": ["Controller", "RateController", "make_controller"],
        "law": ["METHODS", "Command", "command", "evaluate"],
        "params": ["Params"],
        "region": ["CriticalRegion", "critical_region"],
        "shaper": ["Shaper"],
    },
)
