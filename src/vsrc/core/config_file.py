"""Reading a ``--config`` TOML file: the part the filter needs (its ``[params]`` and
``[controller]`` tables), below everything else so that
:meth:`vsrc.RateController.from_config` can read one. :mod:`vsrc.config` adds the
``[population]`` table and the command line's rules on top.

``[controller]`` holds the filter's options beside the law's parameters::

    [controller]
    shaper_accel = 6.0          # [m/s²] the command shaper (vsrc.Shaper); omit for none
    shaper_jerk = inf           # [m/s³] optional, default inf (no jerk limit)
    region_speed = "max"        # "current" (the paper's) or "max"
    scale_rate = 2.0            # [1/s] the rate limiter; omit for none
"""

from __future__ import annotations

import math
import os
import reprlib
import stat
import sys
import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

from vsrc.core.params import Params
from vsrc.core.shaper import REGION_SPEEDS, Shaper

__all__ = [
    "CONFIG_SCHEMA_VERSION",
    "CONTROLLER_KEYS",
    "ConfigError",
    "TABLES",
    "controller_options",
    "number",
    "read_config",
    "table",
]

CONFIG_SCHEMA_VERSION: int = 1
"""The configuration-file schema this vsrc reads."""

TABLES = ("params", "controller", "population")
"""The tables a configuration file may hold."""

CONTROLLER_KEYS = ("shaper_accel", "shaper_jerk", "region_speed", "scale_rate")
"""The keys of ``[controller]``."""

_MAX_BYTES = 1 << 20  # a configuration file is a few lines; refuse anything over 1 MiB

_SHOWN = reprlib.Repr()  # a value in a one-line message: bounded in length and in depth
_SHOWN.maxlevel, _SHOWN.maxstring, _SHOWN.maxother, _SHOWN.maxlong = 3, 40, 40, 40
_SHOWN.maxlist = _SHOWN.maxtuple = _SHOWN.maxdict = 4

_FILE_KINDS = {
    stat.S_IFDIR: "a directory",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
    stat.S_IFIFO: "a FIFO",
    stat.S_IFSOCK: "a socket",
}


class ConfigError(ValueError):
    """A configuration file is missing, malformed, or breaks a field's rule."""


def number(value: Any, where: str, *, infinite: bool = False) -> float:
    """``value`` as a finite float (``inf`` too with ``infinite``), else a
    :class:`ConfigError` naming ``where``: an integer too large for a float (TOML's
    integers have no bound) is out of range."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{where}: must be a number, got {value_text(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise ConfigError(
            f"{where}: out of range: {value_text(value)} (a number must be within "
            f"±{sys.float_info.max:.1e})"
        ) from None
    if math.isnan(x) or (math.isinf(x) and not (infinite and x > 0)):
        raise ConfigError(f"{where}: must be finite, got {value_text(value)}")
    return x


def value_text(value: Any) -> str:
    """A value as it may appear in a one-line message: its ``repr`` cut short (a long
    string, a deep or long array or table, an integer of many digits).

    Examples
    --------
    >>> value_text(10**399)
    'an integer of 400 digits'
    >>> value_text([[[[1]]]]), value_text("fast")
    ('[[[[...]]]]', "'fast'")
    """
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**40:
        try:
            return f"an integer of {len(str(abs(value)))} digits"
        except ValueError:  # over sys.get_int_max_str_digits()
            return f"an integer of over {sys.get_int_max_str_digits()} digits"
    return _SHOWN.repr(value)


def key_text(key: str) -> str:
    """A TOML key as it may appear in a one-line message (quoted keys may hold any
    character, a newline included)."""
    if key.isprintable() and key.strip() == key and 0 < len(key) <= 60:
        return key
    return _SHOWN.repr(key)


def table(data: dict, name: str, allowed: list[str] | tuple[str, ...], src: str) -> dict:
    """The table ``[name]`` of ``data`` (empty if absent), its keys checked against
    ``allowed``; the values as they are."""
    found = data.get(name, {})
    if not isinstance(found, dict):
        raise ConfigError(f"{src}: {name}: must be a table [{name}], got {value_text(found)}")
    unknown = [k for k in found if k not in allowed]
    if unknown:
        raise ConfigError(
            f"{src}: [{name}].{key_text(unknown[0])}: unknown key; allowed: {', '.join(allowed)}"
        )
    return found


def read_config(path: str | os.PathLike) -> tuple[dict, dict[str, float], dict[str, Any]]:
    """Read a configuration file: its raw tables, its ``[params]`` (numbers, checked
    together as :class:`~vsrc.Params`) and its ``[controller]`` (checked:
    :func:`controller_options` builds from it). ``ConfigError`` naming the file, the
    table and the key for a missing or unreadable file, one that is not a regular file
    (a directory, a device, a FIFO) or is over 1 MiB, invalid TOML, nesting too deep to
    parse, a wrong ``schema_version``, an unknown table or key, or a value that breaks
    its rule (a number out of a float's range included)."""
    path = Path(path)
    src = str(path)
    text = _read_text(path, src)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{src}: invalid TOML: {exc}") from None
    except RecursionError:  # tomllib parses nested arrays and inline tables recursively
        raise ConfigError(
            f"{src}: nested too deeply (arrays or inline tables inside each other); "
            "not a configuration file"
        ) from None
    except ValueError as exc:  # tomllib's int() of more digits than Python converts
        limit = sys.get_int_max_str_digits()
        why = f"an integer of over {limit} digits" if "digits" in str(exc) else exc
        raise ConfigError(f"{src}: a value out of range: {why}") from None
    version = data.pop("schema_version", CONFIG_SCHEMA_VERSION)
    if type(version) is not int or version != CONFIG_SCHEMA_VERSION:
        raise ConfigError(
            f"{src}: schema_version: unsupported {value_text(version)}; this vsrc reads "
            f"{CONFIG_SCHEMA_VERSION}"
        )
    unknown = [k for k in data if k not in TABLES]
    if unknown:
        raise ConfigError(
            f"{src}: {key_text(unknown[0])}: unknown table; allowed: {', '.join(TABLES)}"
        )
    raw = table(data, "params", [f.name for f in fields(Params)], src)
    law = {k: number(v, f"{src}: [params].{k}") for k, v in raw.items()}
    try:
        Params(**law)
    except ValueError as exc:
        raise ConfigError(f"{src}: [params]: {exc}") from None
    controller = dict(table(data, "controller", CONTROLLER_KEYS, src))
    for k, v in controller.items():
        if k != "region_speed":
            controller[k] = number(v, f"{src}: [controller].{k}", infinite=k == "shaper_jerk")
    controller_options(controller, src)
    return data, law, controller


def _read_text(path: Path, src: str) -> str:
    """The text of the configuration file ``path``: a regular file of at most
    ``_MAX_BYTES``, UTF-8. Anything else (a directory, a device such as /dev/zero, a
    FIFO, a socket) is refused before it is read; the file is opened without blocking
    (a FIFO swapped in after the check cannot hang the open) and read at most
    ``_MAX_BYTES + 1`` bytes, whatever its ``st_size`` says."""
    try:
        kind = _FILE_KINDS.get(stat.S_IFMT(os.stat(path).st_mode))
        if kind is not None:
            raise ConfigError(f"{src}: not a regular file ({kind}); not a configuration file")
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as f:
            kind = _FILE_KINDS.get(stat.S_IFMT(os.fstat(f.fileno()).st_mode))
            if kind is not None:
                raise ConfigError(f"{src}: not a regular file ({kind}); not a configuration file")
            raw = f.read(_MAX_BYTES + 1)
        if len(raw) > _MAX_BYTES:
            raise ConfigError(f"{src}: larger than {_MAX_BYTES} bytes; not a configuration file")
        return raw.decode("utf-8")
    except ConfigError:
        raise
    except FileNotFoundError:
        raise ConfigError(f"{src}: no such file") from None
    except (OSError, ValueError) as exc:  # ValueError: not UTF-8, a NUL in the path
        raise ConfigError(f"{src}: cannot read: {exc}") from None


def controller_options(controller: dict[str, Any], src: str = "") -> dict[str, Any]:
    """The :class:`~vsrc.RateController` keyword arguments of a ``[controller]`` table
    (only those it sets): ``shaper``, ``region_speed``, ``scale_rate``. ``ConfigError``
    naming ``src`` and the key for a value that breaks its rule."""
    where = f"{src}: [controller]" if src else "[controller]"
    out: dict[str, Any] = {}
    if "shaper_jerk" in controller and "shaper_accel" not in controller:
        raise ConfigError(f"{where}.shaper_jerk: needs shaper_accel (the shaper's acceleration)")
    if "shaper_accel" in controller:
        try:
            out["shaper"] = Shaper(
                controller["shaper_accel"], controller.get("shaper_jerk", math.inf)
            )
        except ValueError as exc:
            raise ConfigError(f"{where}: {exc}") from None
    if "region_speed" in controller:
        speed = controller["region_speed"]
        if speed not in REGION_SPEEDS:
            raise ConfigError(
                f"{where}.region_speed: must be one of {', '.join(REGION_SPEEDS)}, "
                f"got {value_text(speed)}"
            )
        out["region_speed"] = speed
    if "scale_rate" in controller:
        rate = controller["scale_rate"]
        if not rate > 0:
            raise ConfigError(f"{where}.scale_rate: must be > 0 [1/s], got {value_text(rate)}")
        out["scale_rate"] = rate
    return out
