"""Gymnasium environments: ``vsrc/Teleop-v0`` (:class:`vsrc.envs.teleop.TeleopEnv`) and
``vsrc/Teleop3D-v0`` (:class:`vsrc.envs.teleop3d.Teleop3DEnv`).

``import vsrc`` calls :func:`install`, which costs nothing and imports nothing: if
gymnasium is already imported it registers the environment at once; otherwise it
puts a one-shot finder on ``sys.meta_path`` that registers it right after gymnasium
is first imported (and removes itself). Without gymnasium the finder simply stays
unused. So::

    import vsrc, gymnasium
    env = gymnasium.make("vsrc/Teleop-v0", world="hallway-1", method="R3")

works in either import order, and ``import vsrc`` never loads gymnasium.
"""

from __future__ import annotations

import contextlib
import importlib.abc
import importlib.util
import sys

__all__ = ["ENV_ID", "ENV_ID_3D", "install", "register"]

ENV_ID = "vsrc/Teleop-v0"
"""The environment's Gymnasium id."""

ENV_ID_3D = "vsrc/Teleop3D-v0"
"""The 3D environment's Gymnasium id (:mod:`vsrc.envs.teleop3d`)."""


def register() -> None:
    """Register :data:`ENV_ID` and :data:`ENV_ID_3D` with gymnasium (imports gymnasium;
    idempotent)."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="vsrc.envs.teleop:TeleopEnv")
    if ENV_ID_3D not in gymnasium.registry:
        gymnasium.register(id=ENV_ID_3D, entry_point="vsrc.envs.teleop3d:Teleop3DEnv")


class _Loader(importlib.abc.Loader):
    """Wraps gymnasium's own loader: run it, then register the environment."""

    def __init__(self, loader):
        self._loader = loader

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module):
        self._loader.exec_module(module)
        with contextlib.suppress(Exception):  # never break `import gymnasium` because of vsrc
            register()


class _Finder(importlib.abc.MetaPathFinder):
    """Finds nothing itself; on ``import gymnasium`` it wraps the real spec's loader."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)  # the other finders, this one removed
        if spec is None or spec.loader is None:
            return None
        spec.loader = _Loader(spec.loader)
        return spec


def install() -> None:
    """Register now if gymnasium is loaded, else when it is first imported (module doc)."""
    if sys.modules.get("gymnasium") is not None:
        with contextlib.suppress(Exception):
            register()
        return
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())
