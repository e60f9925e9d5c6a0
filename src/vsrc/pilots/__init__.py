"""Who moves the stick: replays of recorded input, synthetic human models.

``make_pilot(spec)`` turns a command-line pilot spec into a pilot:

* ``replay:FILE`` — a :class:`ReplayPilot` from a CSV (``stick_x, stick_y,
  button``) or a trial's ``log.parquet``;
* ``KIND`` or ``KIND:key=value,key=value`` — a registered pilot model with keyword
  parameters (the synthetic pilot registers itself as ``synthetic``).
"""

from __future__ import annotations

from collections.abc import Callable

from vsrc.pilots.params import PilotParams, parse_options
from vsrc.pilots.planning import plan_route
from vsrc.pilots.population import draw_population
from vsrc.pilots.replay import ReplayPilot
from vsrc.pilots.synthetic import SyntheticPilot

__all__ = [
    "PilotParams",
    "ReplayPilot",
    "SyntheticPilot",
    "draw_population",
    "make_pilot",
    "parse_pilot_spec",
    "pilot_kinds",
    "plan_route",
]

# kind -> factory(**options). Filled below; a read-only registry, not plug-in state.
_FACTORIES: dict[str, Callable[..., object]] = {
    "synthetic": SyntheticPilot.from_options,
}


def pilot_kinds() -> tuple[str, ...]:
    """The pilot kinds ``make_pilot`` knows, ``replay`` first."""
    return ("replay", *sorted(_FACTORIES))


def parse_pilot_spec(spec: str) -> tuple[str, str | dict[str, str]]:
    """Split a pilot spec into its kind and argument.

    Examples
    --------
    >>> parse_pilot_spec("replay:runs/a.csv")
    ('replay', 'runs/a.csv')
    >>> parse_pilot_spec("synthetic:seed=3,delay=0.25")
    ('synthetic', {'seed': '3', 'delay': '0.25'})
    >>> parse_pilot_spec("synthetic")
    ('synthetic', {})
    """
    kind, _, rest = spec.partition(":")
    kind = kind.strip()
    if not kind:
        raise ValueError(f"pilot spec {spec!r} has no kind; use one of {', '.join(pilot_kinds())}")
    if kind == "replay":
        if not rest:
            raise ValueError("pilot spec 'replay' needs a file: replay:FILE.csv")
        return kind, rest
    try:
        options = parse_options(rest, "pilot spec")
    except ValueError as exc:
        raise ValueError(str(exc).replace(repr(rest), repr(spec), 1)) from None
    return kind, options


def make_pilot(spec: str):
    """Build the pilot a spec names (see the module docstring)."""
    kind, arg = parse_pilot_spec(spec)
    if kind == "replay":
        return ReplayPilot.from_file(arg)
    if kind not in _FACTORIES:
        raise ValueError(f"unknown pilot kind {kind!r}; known: {', '.join(pilot_kinds())}")
    return _FACTORIES[kind](**arg)
