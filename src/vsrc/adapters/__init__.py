"""Adapters to real robots and other tools, each behind an optional extra.

* :mod:`vsrc.adapters.mavlink` — a safety filter between a pilot's stick and a MAVLink
  autopilot, and a simulated MAVLink vehicle (``pip install 'vsrc[mavlink]'``).
* :mod:`vsrc.adapters.bag` — safety-filter a recorded ROS 2 bag (``pip install 'vsrc[ros]'``);
  :mod:`vsrc.adapters.bag_example` writes a small one to try it on.
* :mod:`vsrc.envs` — the Gymnasium environment ``vsrc/Teleop-v0`` (``pip install 'vsrc[gym]'``).

Nothing here is imported by ``import vsrc``; the pure parts (geometry, the bridge's
state machine) import without the extras, and the parts that need one call
:func:`require`, whose ImportError says in one line which extra to install.
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["MissingExtraError", "require", "status_text"]


class MissingExtraError(ImportError):
    """An optional dependency is missing; the message names the extra to install."""


def require(module: str, extra: str, what: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingExtraError` naming the extra.

    Parameters
    ----------
    module : str
        The module to import, e.g. ``"pymavlink.mavutil"``.
    extra : str
        The vsrc extra that provides it, e.g. ``"mavlink"``.
    what : str
        Who needs it, for the message, e.g. ``"vsrc mavlink"``.

    Examples
    --------
    >>> require("math", "none", "a test").pi > 3
    True
    >>> require("nomod", "mavlink", "vsrc mavlink")
    Traceback (most recent call last):
    ...
    vsrc.adapters.MissingExtraError: vsrc mavlink needs nomod: pip install 'vsrc[mavlink]'
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        top = module.split(".")[0]
        raise MissingExtraError(f"{what} needs {top}: pip install 'vsrc[{extra}]'") from None


def status_text(status) -> str:
    """A controller status as a plain ``str`` (for messages and files).

    The status is a ``str`` today and will become a ``str``-valued enum; ``str()`` of
    such an enum can give its name (``"Status.OK"``), so take its ``value`` then.

    Examples
    --------
    >>> import enum
    >>> class S(str, enum.Enum):
    ...     OK = "ok"
    >>> status_text(S.OK), status_text("stale-data")
    ('ok', 'stale-data')
    """
    value = getattr(status, "value", status)
    return value if isinstance(value, str) else str(value)
