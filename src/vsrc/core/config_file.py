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


class ConfigError(ValueError):
    """A configuration file is missing, malformed, or breaks a field's rule."""


def number(value: Any, where: str, *, infinite: bool = False) -> float:
    """``value`` as a finite float (``inf`` too with ``infinite``), else a
    :class:`ConfigError` naming ``where``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{where}: must be a number, got {value!r}")
    x = float(value)
    if math.isnan(x) or (math.isinf(x) and not (infinite and x > 0)):
        raise ConfigError(f"{where}: must be finite, got {value!r}")
    return x


def key_text(key: str) -> str:
    """A TOML key as it may appear in a one-line message (quoted keys may hold any
    character, a newline included)."""
    return key if key.isprintable() and key.strip() == key and 0 < len(key) <= 60 else repr(key)


def table(data: dict, name: str, allowed: list[str] | tuple[str, ...], src: str) -> dict:
    """The table ``[name]`` of ``data`` (empty if absent), its keys checked against
    ``allowed``; the values as they are."""
    found = data.get(name, {})
    if not isinstance(found, dict):
        raise ConfigError(f"{src}: {name}: must be a table [{name}], got {found!r}")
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
    table and the key for a missing or unreadable file, invalid TOML, a wrong
    ``schema_version``, an unknown table or key, or a value that breaks its rule."""
    path = Path(path)
    src = str(path)
    try:
        if path.stat().st_size > _MAX_BYTES:
            raise ConfigError(f"{src}: larger than {_MAX_BYTES} bytes; not a configuration file")
        data = tomllib.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{src}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{src}: cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{src}: invalid TOML: {exc}") from None
    version = data.pop("schema_version", CONFIG_SCHEMA_VERSION)
    if type(version) is not int or version != CONFIG_SCHEMA_VERSION:
        raise ConfigError(
            f"{src}: schema_version: unsupported {version!r}; this vsrc reads "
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
                f"{where}.region_speed: must be one of {', '.join(REGION_SPEEDS)}, got {speed!r}"
            )
        out["region_speed"] = speed
    if "scale_rate" in controller:
        rate = controller["scale_rate"]
        if not rate > 0:
            raise ConfigError(f"{where}.scale_rate: must be > 0 [1/s], got {rate!r}")
        out["scale_rate"] = rate
    return out
