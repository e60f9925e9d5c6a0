"""``vsrc command`` and ``vsrc field``: the laws for one situation, as a table or a picture."""

from __future__ import annotations

import json
import math
from dataclasses import fields
from pathlib import Path

import click
import numpy as np

from vsrc.cli.options import (
    _PARAM_DEFAULTS,
    evaluate_or_fail,
    obstacles_from,
    param_options,
    params_from,
    save_figure,
    situation_options,
    warn_if_clipped,
)
from vsrc.core.controller import BASELINE_METHODS
from vsrc.core.law import METHODS, Command

COMMAND_METHODS = (*METHODS, *BASELINE_METHODS)
"""``vsrc command --method`` choices: the five laws and the baseline filters."""

__all__ = ["command_cmd", "command_json", "field_cmd", "print_table"]


# --- vsrc command --------------------------------------------------------------------


@click.command("command")
@situation_options
@click.option(
    "--method",
    "methods",
    type=click.Choice(COMMAND_METHODS),
    multiple=True,
    help="A law to evaluate, or a baseline filter (one tick of a fresh filter, with its "
    "diagnostics); repeat for several. [default: the laws, in the order C H R1 R2 R3]",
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
    results = {}
    diagnostics = {}
    for m in methods:
        if m in BASELINE_METHODS:
            results[m], diagnostics[m] = baseline_tick(m, stick, position, velocity, points,
                                                       params)  # fmt: skip
        else:
            results[m] = evaluate_or_fail(m, stick, position, velocity, points, params)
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
        for m, d in diagnostics.items():
            out["methods"][m]["diagnostics"] = diagnostics_json(d)
        click.echo(json.dumps(out, indent=2))
        return
    print_table(results, stick, position, velocity, obstacles, len(points), params)
    for m, d in diagnostics.items():
        scalars = {k: v for k, v in d.extra.items() if np.ndim(v) == 0}
        arrays = [k for k in d.extra if k not in scalars]
        extra = ", ".join(f"{k} {v}" for k, v in scalars.items())
        if arrays:
            extra += ("; " if extra else "") + f"{', '.join(arrays)} in --json"
        where = (
            "" if math.isinf(d.limiting_distance)
            else f", limited by an obstacle {d.limiting_distance:.6f} m away toward "
            f"({d.limiting_direction[0]:.6f}, {d.limiting_direction[1]:.6f})"
        )  # fmt: skip
        click.echo(f"{m}: {d.reason}, scale {d.scale:.6f}{where}" + (f"; {extra}" if extra else ""))


def baseline_tick(method: str, stick, position, velocity, points, params):
    """One tick of a fresh baseline filter (its default parameters; the law's ``params``
    give S_c, P_c and the robot radius): its :class:`vsrc.Command` and diagnostics."""
    from vsrc.core.controller import make_controller

    try:
        ctl = make_controller(method, params, points)
    except ValueError as exc:
        raise click.ClickException(str(exc)) from None
    cmd = ctl.step(tuple(map(float, stick)), tuple(map(float, position)),
                   tuple(map(float, velocity)))  # fmt: skip
    if cmd.status.value not in ("ok", "override"):
        raise click.ClickException(f"{method}: {cmd.status.value}: {ctl.detail}")
    return cmd, ctl.diagnostics()


def diagnostics_json(d) -> dict:
    """A baseline's :class:`~vsrc.baselines.Diagnostics` as JSON-ready values (an
    infinite distance: null)."""
    return {
        "reason": d.reason,
        "scale": d.scale,
        "limiting_distance": None if math.isinf(d.limiting_distance) else d.limiting_distance,
        "limiting_direction": list(d.limiting_direction),
        "extra": {k: _plain(v) for k, v in d.extra.items()},
    }


def _plain(value):
    """A diagnostics value as JSON: arrays and tuples as lists, numpy scalars as Python
    numbers, a non-finite float as null."""
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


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
        "status": cmd.status.value,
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


@click.command("field")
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
    save_figure(fig, out, dpi)
    click.echo(str(out))
