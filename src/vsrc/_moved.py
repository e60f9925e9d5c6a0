"""Old import paths of modules that moved in vsrc 0.2, kept until 0.3.

A module at an old path holds nothing but ``__getattr__ = forward(__name__)``: reading a
name from it imports the module's new home, warns once per name with a
``DeprecationWarning`` that says where it went, and returns the name. The README's
"What moved" table lists every move. ``tests/test_layers.py`` checks that each old
path holds only the forwarder, so it can never grow code of its own.
"""

from __future__ import annotations

import importlib
import warnings

__all__ = ["MOVED", "forward"]

MOVED: dict[str, str] = {
    "vsrc.core.baselines": "vsrc.baselines",
    "vsrc.sim.trial": "vsrc.engine.trial",
    "vsrc.sim.output": "vsrc.engine.output",
    "vsrc.study.calibrate": "vsrc.population.calibrate",
    "vsrc.study.comparison": "vsrc.analysis.comparison",
    "vsrc.study.paper": "vsrc.analysis.paper",
    "vsrc.study.reading": "vsrc.analysis.reading",
    "vsrc.study.report": "vsrc.analysis.report",
    "vsrc.study.stats": "vsrc.analysis.stats",
}
"""Old module path -> its new one."""


def forward(old: str, names: dict[str, str] | None = None):
    """The module ``__getattr__`` of the old path ``old``: each name comes from
    ``MOVED[old]`` (or, for a name in ``names``, from the module it maps to), with a
    ``DeprecationWarning``; ``AttributeError`` for a name the new home lacks."""

    def __getattr__(name: str):  # noqa: N807 - a module's __getattr__
        if name.startswith("__"):
            raise AttributeError(name)
        home = (names or {}).get(name, MOVED.get(old))
        if home is None:
            raise AttributeError(f"module {old!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(home), name)
        warnings.warn(
            f"{old}.{name} moved to {home}.{name} in vsrc 0.2; the old path goes in 0.3",
            DeprecationWarning,
            stacklevel=2,
        )
        return value

    return __getattr__
