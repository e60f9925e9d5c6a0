"""Option types and groups shared by every ``vsrc`` subcommand.

The situation (``--stick``, ``--position``, ``--velocity``, ``--obstacles``), the law
parameters (one option per :class:`vsrc.Params` field), worlds, pilots and figure
files: each spelled and checked once, so every command takes them the same way.
"""

from __future__ import annotations

import io
import math
from dataclasses import fields
from pathlib import Path

import click
import numpy as np

from vsrc import Command, Params, evaluate
from vsrc.config import Config, ConfigError, load_config
from vsrc.files import write_atomic
from vsrc.points import load_points

# --- shared option types and groups ------------------------------------------------


class Vector2(click.ParamType):
    """A click type for ``X,Y``: two finite numbers separated by a comma."""

    name = "X,Y"

    def convert(self, value, param, ctx) -> tuple[float, float]:
        if isinstance(value, tuple):
            return value
        parts = str(value).split(",")
        if len(parts) != 2:
            self.fail(f"{value!r} is not X,Y (two numbers separated by a comma)", param, ctx)
        try:
            x, y = (float(part) for part in parts)
        except ValueError:
            self.fail(f"{value!r} is not X,Y (two numbers separated by a comma)", param, ctx)
        if not (math.isfinite(x) and math.isfinite(y)):
            self.fail(f"{value!r} must be two finite numbers", param, ctx)
        return x, y


VECTOR2 = Vector2()


def walls_option(f):
    """Add ``--walls [solid|ghost]`` (``walls``): solid walls stop the robot disk,
    ghost walls let it pass (the simulator before solid walls)."""
    return click.option(
        "--walls",
        type=click.Choice(("solid", "ghost")),
        default="solid",
        show_default=True,
        help="Solid walls stop the robot (its centre kept R - 1 mm from them, sliding "
        "along); ghost walls let it pass through (the simulator before solid walls).",
    )(f)


def vehicle_spec_from(value: str, hint: str = "'--vehicle'") -> str:
    """The canonical spec of a ``--vehicle`` value (``point-mass:a_max=35.0``); a bad
    one becomes a click error naming the option."""
    from vsrc.sim.plants import make_vehicle, vehicle_spec

    try:
        return vehicle_spec(make_vehicle(value))
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint=hint) from None


def vehicle_option(f):
    """Add ``--vehicle NAME[:key=value,…]`` (``vehicle``, its canonical spec): the
    vehicle flown (:mod:`vsrc.sim.plants`), the paper's point mass by default."""
    from vsrc.sim.plants import DEFAULT_VEHICLE

    return click.option(
        "--vehicle",
        default=DEFAULT_VEHICLE,
        show_default=True,
        metavar="NAME[:KEY=VALUE,...]",
        callback=lambda ctx, param, value: vehicle_spec_from(value),
        help="The vehicle flown: 'point-mass' (the paper's, a_max=35 m/s²; "
        "'point-mass:a_max=20'), 'lag', 'px4-like', 'rotorpy:hummingbird' (the [vehicles] "
        "extra), or a plant of your own as 'package.module:Class' (docs/vehicles.md). "
        "Its physics; the law's assumed braking is --a-max.",
    )(f)


def filter_options(f):
    """Add ``--shaper ACCEL[,JERK]`` and ``--region-speed``: the filter's options for a
    real vehicle (:mod:`vsrc.core.shaper`), by default the ``--config`` file's
    ``[controller]`` (read them with :func:`filter_options_from`)."""
    f = click.option(
        "--region-speed",
        type=click.Choice(["current", "max"]),
        default=None,
        help="Build the critical region on the vehicle's velocity ('current', the "
        "paper's) or on the larger of it and the command last sent ('max'). "
        "[default: current]",
    )(f)
    return click.option(
        "--shaper",
        "shaper_spec",
        default=None,
        metavar="ACCEL[,JERK]",
        help="Shape the command to at most ACCEL m/s² (and JERK m/s³), so that a vehicle "
        "with its own velocity loop can track it; set --a-max to ACCEL (docs/vehicles.md). "
        "[default: none]",
    )(f)


def filter_options_from(values: dict) -> dict:
    """Pop ``--shaper`` and ``--region-speed`` from ``values``: the controller's options
    (``shaper``, ``region_speed``, ``scale_rate``), the command line over the
    ``--config`` file's ``[controller]`` (call after :func:`params_from`)."""
    from vsrc.core.shaper import Shaper

    spec = values.pop("shaper_spec", None)
    region = values.pop("region_speed", None)
    shaper = None
    if spec is not None:
        parts = [p.strip() for p in str(spec).split(",")]
        try:
            if not 1 <= len(parts) <= 2:
                raise ValueError(f"give ACCEL or ACCEL,JERK, got {spec!r}")
            try:
                numbers = [float(p) for p in parts]
            except ValueError:
                raise ValueError(f"must be numbers ACCEL[,JERK], got {spec!r}") from None
            shaper = Shaper(*numbers)
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="'--shaper'") from None
    try:
        return config_from().controller_options(shaper=shaper, region_speed=region)
    except ConfigError as exc:
        raise click.BadParameter(str(exc), param_hint="'--config'") from None


# Params field -> (option, help text); the defaults shown are Params' own.
_PARAM_OPTIONS = {
    "S_c": ("--S-c", "constant scale factor S_c [m/s per unit stick]"),
    "P_c": ("--P-c", "stick deflection P_c below which S_h falls off [stick units]"),
    "robot_radius": ("--robot-radius", "robot radius R [m]"),
    "a_max": ("--a-max", "maximum acceleration a_max [m/s²]"),
    "d_c": ("--d-c", "constant part of the field width d_c [m]"),
    "s_d": ("--s-d", "speed-proportional part of the field width s_d [s]"),
    "latency": ("--latency", "sensing + actuation delay that lengthens the critical region [s]"),
    "margin": ("--margin", "enlargement of the critical region for sensor error [m]"),
}
_PARAM_DEFAULTS = {f.name: f.default for f in fields(Params)}


def situation_options(f):
    """Add ``--stick``, ``--position``, ``--velocity`` and ``--obstacles`` to a command."""
    options = [
        click.option(
            "--stick",
            type=VECTOR2,
            required=True,
            help="Stick deflection P, each axis in [-1, 1] (clipped).",
        ),
        click.option(
            "--position",
            type=VECTOR2,
            required=True,
            help="Robot position p [m, world frame].",
        ),
        click.option(
            "--velocity",
            type=VECTOR2,
            required=True,
            help="The robot's current velocity V [m/s, world frame].",
        ),
        click.option(
            "--obstacles",
            type=click.Path(exists=True, dir_okay=False, path_type=Path),
            default=None,
            help="Obstacle points Q: a CSV with header x,y [m, world frame]. Default: none.",
        ),
    ]
    for option in reversed(options):
        f = option(f)
    return f


def param_options(f):
    """Add ``--config FILE.toml`` and one option per :class:`vsrc.Params` field.

    The options default to the file's ``[params]`` (``vsrc.config``), and to Table I
    without a file; an option given on the command line wins over the file.
    """
    for name, (flag, text) in reversed(_PARAM_OPTIONS.items()):
        f = click.option(
            flag,
            name,
            type=float,
            default=None,
            help=f"{text[0].upper()}{text[1:]}. [default: {_PARAM_DEFAULTS[name]:g}]",
        )(f)
    return click.option(
        "--config",
        "config_path",
        type=click.Path(dir_okay=False, path_type=Path),
        default=None,
        metavar="FILE.toml",
        help="Law parameters ([params]) and, for studies, the synthetic population "
        "([population]) from a TOML file (docs/method.md, README); options given here win.",
    )(f)


def params_from(values: dict) -> Params:
    """Build :class:`vsrc.Params` from the parsed options: the command line, then the
    ``--config`` file, then Table I.

    Pops the options (and ``config_path``) from ``values``; a rule broken becomes a
    click error naming the option or the file. The file's contents stay available to
    :func:`config_from` for the rest of the command.
    """
    given = {name: values.pop(name) for name in _PARAM_OPTIONS}
    given = {name: v for name, v in given.items() if v is not None}
    config = _load_config(values.pop("config_path", None))
    try:
        return config.params(**given)
    except ConfigError as exc:
        raise click.BadParameter(str(exc), param_hint="'--config'") from None
    except ValueError as exc:
        bad = next((n for n in given if f"Params.{n} " in str(exc)), None)
        hint = f"'{_PARAM_OPTIONS[bad][0]}'" if bad else None
        raise click.BadParameter(str(exc), param_hint=hint) from None


def config_from() -> Config:
    """The ``--config`` file the current command read in :func:`params_from` (an empty
    :class:`~vsrc.config.Config` without one)."""
    ctx = click.get_current_context(silent=True)
    found = None if ctx is None else ctx.meta.get(_CONFIG_KEY)
    return found if found is not None else Config()


_CONFIG_KEY = "vsrc.config"


def _load_config(path: Path | None) -> Config:
    config = Config()
    if path is not None:
        try:
            config = load_config(path)
        except ConfigError as exc:
            raise click.BadParameter(str(exc), param_hint="'--config'") from None
    ctx = click.get_current_context(silent=True)
    if ctx is not None:
        ctx.meta[_CONFIG_KEY] = config
    return config


def obstacles_from(path: Path | None) -> np.ndarray:
    """Load the ``--obstacles`` CSV (no file: zero points); errors become click errors."""
    if path is None:
        return np.zeros((0, 2))
    try:
        return load_points(path)
    except (ValueError, OSError, UnicodeDecodeError) as exc:
        raise click.BadParameter(str(exc), param_hint="'--obstacles'") from None


def warn_if_clipped(stick: tuple[float, float]) -> None:
    """Tell the user (on stderr) when the laws will clip the stick to [-1, 1]."""
    clipped = tuple(min(max(v, -1.0), 1.0) for v in stick)
    if clipped != stick:
        click.echo(
            f"warning: --stick {stick[0]:g},{stick[1]:g} is outside [-1, 1]; "
            f"the laws clip it to {clipped[0]:g},{clipped[1]:g}",
            err=True,
        )


def evaluate_or_fail(method: str, stick, position, velocity, obstacles, params) -> Command:
    """:func:`vsrc.evaluate`, with a library ``ValueError`` as a clean click error."""
    try:
        return evaluate(method, stick, position, velocity, obstacles, params)
    except ValueError as exc:
        raise click.ClickException(str(exc)) from None


def save_figure(fig, out: Path, dpi: int) -> None:
    """Write a figure to ``out`` atomically, the format from the suffix (``--out``).

    Creates missing parent directories; an unknown suffix is a usage error on
    ``--out`` and writes nothing.
    """
    fmt = out.suffix.lstrip(".").lower()
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        raise click.BadParameter(
            f"cannot tell the image format from {str(out)!r}; "
            f"use one of the suffixes {', '.join('.' + s for s in sorted(supported))}",
            param_hint="'--out'",
        )
    buffer = io.BytesIO()
    fig.savefig(buffer, format=fmt, dpi=dpi)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(out, buffer.getvalue())
    except OSError as exc:
        raise click.ClickException(f"cannot write {out}: {exc}") from None


def world_from(value: str, hint: str = "'--world'", *, check: bool = True):
    """Load a built-in world by name or a world file by path; errors become click errors.

    ``check=False`` reads a world that cannot be flown (to draw it and see why).
    """
    from vsrc.sim.world import WorldError, load_world

    try:
        return load_world(value, check=check)
    except WorldError as exc:
        raise click.BadParameter(str(exc), param_hint=hint) from None


def pilot_from(spec: str):
    """Build the pilot a ``--pilot`` spec names; a bad spec or file becomes a click error."""
    from vsrc.pilots import make_pilot

    try:
        return make_pilot(spec)
    except (ValueError, OSError) as exc:  # the messages name the spec or the file
        raise click.BadParameter(str(exc), param_hint="'--pilot'") from None
    except TypeError as exc:  # a pilot model given an option it does not take
        raise click.BadParameter(f"pilot spec {spec!r}: {exc}", param_hint="'--pilot'") from None


class FiniteFloatRange(click.FloatRange):
    """A ``click.FloatRange`` that also refuses nan and ±inf (click's own lets nan
    through: every comparison with nan is false)."""

    def convert(self, value, param, ctx):
        rv = super().convert(value, param, ctx)
        if not math.isfinite(rv):
            self.fail(f"{rv} is not a finite number.", param, ctx)
        return rv


def max_time_type() -> FiniteFloatRange:
    """``--max-time``: finite seconds in (0, MAX_TIME] (``vsrc.engine.trial.MAX_TIME``)."""
    from vsrc.engine.trial import MAX_TIME

    return FiniteFloatRange(0.0, MAX_TIME, min_open=True)


"""Largest ``--max-time`` [s]: an hour, 360 000 ticks; guards against a typo running for hours."""


def worker_timeout_option(f):
    """Add ``--worker-timeout S`` (``worker_timeout``, None when not given) beside a
    command's ``--scheduler``; read it with :func:`worker_timeout_from`."""
    from vsrc.study.executors import WORKER_TIMEOUT

    return click.option(
        "--worker-timeout",
        type=FiniteFloatRange(min=0, min_open=True),
        default=None,
        metavar="S",
        help="With --scheduler: stop, in one line, once the scheduler has had no worker "
        "(none came, or the last one died) or has not answered for S seconds "
        f"[default: {WORKER_TIMEOUT:g}].",
    )(f)


def worker_timeout_from(worker_timeout: float | None, scheduler: str | None) -> float:
    """``--worker-timeout``'s seconds (its default when not given); a usage error when
    it is given without ``--scheduler``, where there are no Dask workers to wait for."""
    from vsrc.study.executors import WORKER_TIMEOUT

    if worker_timeout is None:
        return WORKER_TIMEOUT
    if scheduler is None:
        raise click.BadParameter(
            "is how long to wait for a Dask cluster's workers: give it with --scheduler",
            param_hint="'--worker-timeout'",
        )
    return worker_timeout
