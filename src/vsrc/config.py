"""Configuration files: the law's parameters and the synthetic population in one TOML.

Every command that flies or evaluates a law takes ``--config FILE.toml``::

    schema_version = 1          # optional; if given, the integer 1

    [params]                    # vsrc.Params fields, in their units (docs/method.md §2)
    S_c = 5.0
    latency = 0.05              # [s]
    margin = 0.04               # [m]

    [controller]                # the filter's options for a real vehicle (docs/vehicles.md)
    shaper_accel = 6.0          # [m/s²] the command shaper; shaper_jerk [m/s³] optional
    region_speed = "max"        # "current" (the paper's) or "max"
    scale_rate = 2.0            # [1/s] the rate limiter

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

import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from vsrc.core.config_file import (
    CONFIG_SCHEMA_VERSION,
    ConfigError,
    controller_options,
    number,
    read_config,
    table,
)
from vsrc.core.params import Params
from vsrc.pilots.params import PilotParams, params_from_options, parse_options

__all__ = ["CONFIG_SCHEMA_VERSION", "Config", "ConfigError", "load_config"]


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
    controller : dict
        The ``[controller]`` table: the filter's options
        (:mod:`vsrc.core.config_file`).
    """

    law: dict[str, float] = field(default_factory=dict)
    population: dict[str, float] = field(default_factory=dict)
    source: Path | None = None
    controller: dict[str, Any] = field(default_factory=dict)

    def params(self, **overrides: float) -> Params:
        """:class:`vsrc.Params` from the file, with ``overrides`` (e.g. command-line
        options) winning; ``ConfigError`` naming the file for a broken rule."""
        try:
            return Params(**{**self.law, **overrides})
        except ValueError as exc:
            if any(f"Params.{k} " in str(exc) for k in overrides):
                raise
            raise ConfigError(f"{self.source}: [params]: {exc}") from None

    def controller_options(self, **overrides: Any) -> dict[str, Any]:
        """The :class:`~vsrc.RateController` options of the file's ``[controller]``
        (``shaper``, ``region_speed``, ``scale_rate``: those it sets), with
        ``overrides`` that are not None winning."""
        out = controller_options(self.controller, str(self.source))
        out.update({k: v for k, v in overrides.items() if v is not None})
        return out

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


def load_config(path: str | os.PathLike) -> Config:
    """Read and validate a configuration file (see the module docstring).

    Raises
    ------
    ConfigError
        For a missing or unreadable file, one that is not a regular file or is over
        1 MiB, invalid TOML (with line and column) or nested too deeply, an unknown
        table or key, or a value that breaks its field's rule or is out of range.
    """
    path = Path(path)
    src = str(path)
    data, law, controller = read_config(path)
    raw = table(data, "population", [f.name for f in fields(PilotParams)], src)
    population = {k: number(v, f"{src}: [population].{k}") for k, v in raw.items()}
    config = Config(law, population, path, controller)
    try:
        params_from_options(PilotParams(), {k: str(v) for k, v in population.items()})
    except ValueError as exc:
        raise ConfigError(f"{src}: [population]: {exc}") from None
    return config
