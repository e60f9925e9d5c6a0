"""Configuration files: the law's parameters and the synthetic population in one TOML.

Every command that flies or evaluates a law takes ``--config FILE.toml``::

    schema_version = 1          # optional; if given, the integer 1

    [params]                    # vsrc.Params fields, in their units (docs/method.md §2)
    S_c = 5.0
    latency = 0.05              # [s]
    margin = 0.04               # [m]

    [population]                # studies only: the median synthetic subject
    delay = 0.35                # PilotParams fields (docs/pilot.md), in their units
    correction_gain = 3.0

Options given on the command line win over the file, field by field. Any other table
or key, a value that is not a number, or one outside its field's rule is a
:class:`ConfigError` naming the file, the table and the key.

Examples
--------
>>> import pathlib, tempfile
>>> path = pathlib.Path(tempfile.mkdtemp()) / "run.toml"
>>> _ = path.write_text("[params]\\nS_c = 4\\n[population]\\ndelay = 0.3\\n")
>>> config = load_config(path)
>>> config.params().S_c, config.params(S_c=3.0).S_c, config.population
(4.0, 3.0, {'delay': 0.3})
>>> config.population_spec()
'delay=0.3'
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from vsrc.core.params import Params
from vsrc.pilots.params import PilotParams, params_from_options, parse_options

__all__ = ["CONFIG_SCHEMA_VERSION", "Config", "ConfigError", "load_config"]

CONFIG_SCHEMA_VERSION: int = 1
"""The configuration-file schema this module reads."""

_MAX_BYTES = 1 << 20  # a configuration file is a few lines; refuse anything over 1 MiB
_TABLES = ("params", "population")


class ConfigError(ValueError):
    """A configuration file is missing, malformed, or breaks a field's rule."""


@dataclass(frozen=True)
class Config:
    """A parsed configuration file.

    Attributes
    ----------
    law : dict of str to float
        The ``[params]`` table: :class:`vsrc.Params` fields (validated together).
    population : dict of str to float
        The ``[population]`` table: :class:`~vsrc.pilots.params.PilotParams` fields.
    source : Path or None
        The file read.
    """

    law: dict[str, float] = field(default_factory=dict)
    population: dict[str, float] = field(default_factory=dict)
    source: Path | None = None

    def params(self, **overrides: float) -> Params:
        """:class:`vsrc.Params` from the file, with ``overrides`` (e.g. command-line
        options) winning; ``ConfigError`` naming the file for a broken rule."""
        try:
            return Params(**{**self.law, **overrides})
        except ValueError as exc:
            if any(f"Params.{k} " in str(exc) for k in overrides):
                raise
            raise ConfigError(f"{self.source}: [params]: {exc}") from None

    def population_spec(self, spec: str | None = None) -> str | None:
        """The ``--population`` spec of the file's table merged with ``spec`` (which wins,
        field by field); ``spec`` itself when the file has no ``[population]``."""
        if not self.population:
            return spec
        name, moves = "", spec or ""
        head, colon, tail = moves.partition(":")
        if colon:
            name, moves = head.strip(), tail
        elif "=" not in moves:
            name, moves = moves.strip(), ""
        items = {k: repr(v) for k, v in self.population.items()}
        items.update(parse_options(moves, "population spec"))
        joined = ",".join(f"{k}={v}" for k, v in items.items())
        return f"{name}:{joined}" if name else joined


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{where}: must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ConfigError(f"{where}: must be finite, got {value!r}")
    return x


def _key(key: str) -> str:
    """A TOML key as it may appear in a one-line message (quoted keys may hold any
    character, a newline included)."""
    return key if key.isprintable() and key.strip() == key and 0 < len(key) <= 60 else repr(key)


def _table(data: dict, name: str, allowed: list[str], src: str) -> dict[str, float]:
    table = data.get(name, {})
    if not isinstance(table, dict):
        raise ConfigError(f"{src}: {name}: must be a table [{name}], got {table!r}")
    unknown = [k for k in table if k not in allowed]
    if unknown:
        raise ConfigError(
            f"{src}: [{name}].{_key(unknown[0])}: unknown key; allowed: {', '.join(allowed)}"
        )
    return {k: _number(v, f"{src}: [{name}].{k}") for k, v in table.items()}


def load_config(path: str | os.PathLike) -> Config:
    """Read and validate a configuration file (see the module docstring).

    Raises
    ------
    ConfigError
        For a missing or unreadable file, invalid TOML (with line and column), an
        unknown table or key, or a value that breaks its field's rule.
    """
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
    unknown = [k for k in data if k not in _TABLES]
    if unknown:
        raise ConfigError(
            f"{src}: {_key(unknown[0])}: unknown table; allowed: {', '.join(_TABLES)}"
        )
    law = _table(data, "params", [f.name for f in fields(Params)], src)
    population = _table(data, "population", [f.name for f in fields(PilotParams)], src)
    config = Config(law, population, path)
    config.params()  # the law's rules, checked together
    try:
        params_from_options(PilotParams(), {k: str(v) for k, v in population.items()})
    except ValueError as exc:
        raise ConfigError(f"{src}: [population]: {exc}") from None
    return config
