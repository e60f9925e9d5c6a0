"""The ``vsrc`` command line: each subcommand a thin wrapper over library functions.

Subcommands
-----------
``vsrc command``
    Evaluate the laws for one situation and print a table (or JSON).
``vsrc field``
    Draw the risk field of one situation (the paper's Fig. 1) to an image file.

Shared option groups (the situation, the law parameters) are decorators below, so
that later subcommands take the same options with the same spelling and checks.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import fields
from pathlib import Path

import click
import numpy as np

from vsrc import METHODS, Command, Params, __version__, evaluate
from vsrc.points import load_points, write_atomic

__all__ = ["main"]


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

# Params field -> (option, help text); the defaults shown are Params' own.
_PARAM_OPTIONS = {
    "S_c": ("--S-c", "constant scale factor S_c [m/s per unit stick]"),
    "P_c": ("--P-c", "stick deflection P_c below which S_h falls off [stick units]"),
    "robot_radius": ("--robot-radius", "robot radius R [m]"),
    "a_max": ("--a-max", "maximum acceleration a_max [m/s²]"),
    "d_c": ("--d-c", "constant part of the field width d_c [m]"),
    "s_d": ("--s-d", "speed-proportional part of the field width s_d [s]"),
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
    """Add one option per :class:`vsrc.Params` field (Table I defaults)."""
    for name, (flag, text) in reversed(_PARAM_OPTIONS.items()):
        f = click.option(
            flag,
            name,
            type=float,
            default=None,
            help=f"{text[0].upper()}{text[1:]}. [default: {_PARAM_DEFAULTS[name]:g}]",
        )(f)
    return f


def params_from(values: dict) -> Params:
    """Build :class:`vsrc.Params` from the parsed param options (None = default).

    Pops the options from ``values``; a rule broken becomes a click error naming
    the option.
    """
    given = {name: values.pop(name) for name in _PARAM_OPTIONS}
    given = {name: v for name, v in given.items() if v is not None}
    try:
        return Params(**given)
    except ValueError as exc:
        bad = next((n for n in given if f"Params.{n} " in str(exc)), None)
        hint = f"'{_PARAM_OPTIONS[bad][0]}'" if bad else None
        raise click.BadParameter(str(exc), param_hint=hint) from None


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


# --- the group -----------------------------------------------------------------------


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="vsrc", message="%(prog)s %(version)s")
def main() -> None:
    """Variable-scaling rate control for collision-free teleoperation.

    Positions are in metres and velocities in metres per second, world frame
    (x right, y up); vectors are written X,Y, e.g. --velocity 2,0.
    """


# --- vsrc command --------------------------------------------------------------------


@main.command("command")
@situation_options
@click.option(
    "--method",
    "methods",
    type=click.Choice(METHODS),
    multiple=True,
    help="A law to evaluate; repeat for several. [default: all, in the order C H R1 R2 R3]",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of a table.")
@param_options
def command_cmd(stick, position, velocity, obstacles, methods, as_json, **param_values):
    """Evaluate the rate-control laws for one situation.

    Prints, for each law, the commanded velocity V_d [m/s], the scales along the
    local axes, the risks behind them, the local x axis and the riskiest point q*.
    """
    params = params_from(param_values)
    points = obstacles_from(obstacles)
    warn_if_clipped(stick)
    methods = methods or METHODS
    results = {m: evaluate_or_fail(m, stick, position, velocity, points, params) for m in methods}
    if as_json:
        inputs = {
            "stick": list(stick),
            "position": list(position),
            "velocity": list(velocity),
            "obstacles": None if obstacles is None else str(obstacles),
            "n_obstacles": len(points),
            "params": {f.name: getattr(params, f.name) for f in fields(params)},
        }
        out = {"inputs": inputs, "methods": {m: command_json(c) for m, c in results.items()}}
        click.echo(json.dumps(out, indent=2))
        return
    print_table(results, stick, position, velocity, obstacles, len(points), params)


def command_json(cmd: Command) -> dict:
    """A :class:`vsrc.Command` as JSON-ready values (arrays as lists, no q*: null)."""
    return {
        "velocity": cmd.velocity.tolist(),
        "speed": float(np.hypot(*cmd.velocity)),
        "scale_x": cmd.scale_x,
        "scale_y": cmd.scale_y,
        "risk": cmd.risk,
        "risk_x": cmd.risk_x,
        "risk_y": cmd.risk_y,
        "x_axis": cmd.x_axis.tolist(),
        "y_axis": cmd.y_axis.tolist(),
        "riskiest_point": None if cmd.riskiest_point is None else cmd.riskiest_point.tolist(),
        "status": cmd.status,
    }


def print_table(results, stick, position, velocity, obstacles, n_points, params) -> None:
    """Print the laws' commands as a rich table, six decimals, on stdout."""
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    source = f"{n_points} obstacle points" + (f" from {obstacles}" if obstacles else "")
    title = (
        f"P = ({stick[0]:g}, {stick[1]:g}), p = ({position[0]:g}, {position[1]:g}) m, "
        f"V = ({velocity[0]:g}, {velocity[1]:g}) m/s, {source}"
    )
    table = Table()
    headers = (
        "method",
        "cmd_x [m/s]",
        "cmd_y [m/s]",
        "|cmd| [m/s]",
        "scale_x",
        "scale_y",
        "risk",
        "risk_x",
        "risk_y",
        "x̂",
        "q* [m]",
    )
    for i, header in enumerate(headers):
        table.add_column(Text(header), justify="left" if i == 0 else "right", no_wrap=True)
    for method, cmd in results.items():
        vx, vy = cmd.velocity
        cells = [
            method,
            _num(vx),
            _num(vy),
            _num(math.hypot(vx, vy)),
            _num(cmd.scale_x),
            _num(cmd.scale_y),
            _num(cmd.risk),
            _num(cmd.risk_x),
            _num(cmd.risk_y),
            _pair(cmd.x_axis),
            "-" if cmd.riskiest_point is None else _pair(cmd.riskiest_point),
        ]
        table.add_row(*(Text(c) for c in cells))
    changed = [
        f"{f.name}={getattr(params, f.name):g}"
        for f in fields(params)
        if getattr(params, f.name) != _PARAM_DEFAULTS[f.name]
    ]
    caption = "params: " + (", ".join(changed) if changed else "Table I defaults")
    # Never squash the table to the terminal (rich would cut the numbers short):
    # a narrow terminal wraps the long lines instead; pipes get them whole.
    console = Console()
    needed = console.measure(table, options=console.options.update(max_width=1000)).maximum
    console = Console(width=max(console.width, needed))
    console.print(Text(title))
    console.print(table)
    console.print(Text(caption))


def _num(v: float) -> str:
    return f"{v + 0.0:.6f}"  # + 0.0: print -0.0 as 0


def _pair(v) -> str:
    return f"({v[0] + 0.0:.6g}, {v[1] + 0.0:.6g})"


# --- vsrc field ----------------------------------------------------------------------


@main.command("field")
@situation_options
@click.option(
    "--method",
    type=click.Choice(METHODS),
    default="R3",
    show_default=True,
    help="The law whose command is drawn.",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=Path("field.png"),
    show_default=True,
    help="Image file to write (format from the suffix: .png, .pdf, .svg, ...).",
)
@click.option(
    "--dpi",
    type=click.IntRange(min=10, max=2000),
    default=200,
    show_default=True,
    help="Resolution of raster images [dots per inch].",
)
@param_options
def field_cmd(stick, position, velocity, obstacles, method, out, dpi, **param_values):
    """Draw the risk field of one situation to an image file and print its path.

    Like the paper's Fig. 1, the picture shows the obstacle points coloured by
    their risk C(q), the critical region, the potential-field band, the robot,
    the riskiest point, the local frame (R2, R3) and the velocities S_c·P (what
    C commands) and V_d (the law's).
    """
    params = params_from(param_values)
    points = obstacles_from(obstacles)
    warn_if_clipped(stick)
    try:
        from vsrc.core.graphics import field_figure

        fig = field_figure(method, stick, position, velocity, points, params)
    except ImportError as exc:
        raise click.ClickException(str(exc)) from None
    except ValueError as exc:
        raise click.ClickException(str(exc)) from None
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
    click.echo(str(out))


if __name__ == "__main__":  # pragma: no cover
    main()
