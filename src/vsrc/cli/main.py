"""The ``vsrc`` command line: each subcommand a thin wrapper over library functions.

Subcommands
-----------
``vsrc command``
    Evaluate the laws for one situation and print a table (or JSON).
``vsrc field``
    Draw the risk field of one situation (the paper's Fig. 1) to an image file.
``vsrc simulate``
    Fly one simulated trial (world, law, pilot) and save its log, metrics and figure.
``vsrc worlds``
    List the built-in worlds.
``vsrc world show``
    Draw one world to an image file.

Shared option types and groups live in :mod:`vsrc.cli.options`; ``vsrc study …``
in :mod:`vsrc.cli.study` and ``vsrc fly`` / ``vsrc study run`` in :mod:`vsrc.cli.app`.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from dataclasses import fields
from pathlib import Path

import click
import numpy as np

from vsrc import METHODS, Command, __version__
from vsrc.cli.adapters import register as register_adapter_commands
from vsrc.cli.app import fly as fly_command
from vsrc.cli.app import run as run_session_command
from vsrc.cli.options import (
    _PARAM_DEFAULTS,
    evaluate_or_fail,
    max_time_type,
    obstacles_from,
    param_options,
    params_from,
    pilot_from,
    save_figure,
    situation_options,
    vehicle_option,
    walls_option,
    warn_if_clipped,
    world_from,
)
from vsrc.cli.study import study as study_group
from vsrc.core.controller import ALL_METHODS
from vsrc.engine.trial import MAX_TIME
from vsrc.sim.lidar import parse_sensor_spec

__all__ = ["main"]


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
    save_figure(fig, out, dpi)
    click.echo(str(out))


# --- vsrc simulate -------------------------------------------------------------------


MAX_SEED = 2**63 - 1
"""Largest ``--seed``: the seeds a study records fit a signed 64-bit integer."""


def _pilot_help() -> str:
    return (
        "Who moves the stick: replay:FILE.csv (columns stick_x, stick_y, button; "
        "one row per 10 ms tick) or a trial's replay:DIR/log.parquet, or a pilot model "
        "KIND[:key=value,...] such as synthetic."
    )


@main.command("simulate")
@click.option(
    "--world",
    "world_arg",
    metavar="NAME|PATH",
    required=True,
    help="A built-in world (see `vsrc worlds`) or a world TOML file.",
)
@click.option(
    "--method",
    type=click.Choice(ALL_METHODS),
    required=True,
    help="The rate-control law flying the robot (R1-RL, R2-RL, R3-RL: with the rate limiter).",
)
@click.option("--pilot", "pilot_spec", metavar="SPEC", required=True, help=_pilot_help())
@click.option(
    "--seed",
    type=click.IntRange(min=0, max=MAX_SEED),
    default=None,
    help="Seed of the random generator handed to the pilot, 0 to 2**63-1. "
    "[default: none, fresh entropy]",
)
@click.option(
    "--max-time",
    type=max_time_type(),
    default=300.0,
    show_default=True,
    help=f"Simulated time limit [s], > 0 and <= {MAX_TIME:g}; a trial still running "
    "then is not completed.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="Directory to write log.parquet, metrics.json and trajectory.png into "
    "(created if needed; files of the same names are replaced).",
)
@click.option(
    "--sensor",
    "sensor_spec",
    default=None,
    metavar="SPEC",
    help="'map' (every wall, the default) or "
    "'lidar[:beams=360,range=8,noise=0.01,dropout=0.02,rate=20]'.",
)
@click.option(
    "--figure/--no-figure",
    default=True,
    show_default=True,
    help="Write trajectory.png (needs matplotlib).",
)
@walls_option
@vehicle_option
@param_options
def simulate_cmd(
    world_arg, method, pilot_spec, seed, max_time, sensor_spec, out, figure, walls, vehicle,
    **param_values,
):  # fmt: skip
    """Fly one simulated trial and save its log, metrics and trajectory figure.

    The robot starts at rest at the world's start; the trial starts at the
    pilot's first non-zero stick and ends when the button is pressed inside the
    last target, or at --max-time. Prints the four metrics and the files written.
    """
    from vsrc.engine.output import save_trial
    from vsrc.engine.trial import run_trial
    from vsrc.sim.world import WorldError, check_world

    params = params_from(param_values)
    world = world_from(world_arg)
    try:  # load_world checked the default radius; this robot's may differ (cached)
        check_world(world, params.robot_radius)
    except WorldError as exc:
        hint = "'--world'" if params.robot_radius == _PARAM_DEFAULTS["robot_radius"] else (
            "'--world' / '--robot-radius'")  # fmt: skip
        raise click.BadParameter(str(exc), param_hint=hint) from None
    except ValueError as exc:  # a radius beyond the world bounds
        raise click.BadParameter(str(exc), param_hint="'--robot-radius'") from None
    pilot = pilot_from(pilot_spec)
    try:
        sensor = parse_sensor_spec(sensor_spec)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="'--sensor'") from None
    _check_out(out)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", UserWarning)
            trial = run_trial(
                world, method, pilot, params=params, seed=seed, max_time=max_time,
                sensor=sensor, walls=walls, vehicle=vehicle,
            )  # fmt: skip
    except ValueError as exc:
        raise click.ClickException(str(exc)) from None
    _echo_warnings(caught)
    try:
        paths = save_trial(trial, out, figure=figure)
    except ImportError as exc:
        raise click.ClickException(f"{exc} (or pass --no-figure)") from None
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise click.BadParameter(
            f"cannot write into {out}: {reason}", param_hint="'--out'"
        ) from None
    print_summary(trial, paths)


def _check_out(out: Path) -> None:
    """Refuse an ``--out`` that cannot become a writable directory before flying.

    Nothing is created: a missing directory is fine if its nearest existing
    ancestor is a writable directory.
    """
    probe = out
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise click.BadParameter(f"cannot make directory {out}: {probe} is a file",
                                 param_hint="'--out'")  # fmt: skip
    if probe.exists() and not os.access(probe, os.W_OK | os.X_OK):
        raise click.BadParameter(f"cannot write into {out}: {probe} is not writable",
                                 param_hint="'--out'")  # fmt: skip


def _echo_warnings(caught: list[warnings.WarningMessage]) -> None:
    """Show the trial's user warnings as ``warning: ...`` lines on stderr, each once;
    hand any other warning back to Python's usual display."""
    seen = set()
    for w in caught:
        if issubclass(w.category, UserWarning):
            text = " ".join(str(w.message).split())
            if text not in seen:
                seen.add(text)
                click.echo(f"warning: {text}", err=True)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)


def print_summary(trial, paths: dict[str, Path]) -> None:
    """Print a trial's metrics with units, whether it completed, and the files written."""
    m = trial.metrics
    seed = "none" if trial.seed is None else str(trial.seed)
    rows = [
        ("t_trial", m.t_trial, "s"),
        ("d_total", m.d_total, "m"),
        ("t_collision", m.t_collision, "s"),
        ("d_overshoot", m.d_overshoot, "m"),
    ]
    reached = int(trial.log["target"].iloc[-1]) + int(trial.completed) if len(trial.log) else 0
    n_targets = len(trial.world.targets)
    if trial.completed:
        outcome = "yes"
    elif len(trial.log) == 0:
        outcome = "no (the pilot never moved the stick)"
    else:
        outcome = f"no ({reached} of {n_targets} targets reached)"
    click.echo(f"{trial.world.name}, method {trial.method}, seed {seed}")
    for name, value, unit in rows:
        text = f"{value:.3f} {unit}" if math.isfinite(value) else "n/a"
        click.echo(f"  {name:<12} {text}")
    click.echo(f"  {'completed':<12} {outcome}")
    for path in paths.values():
        click.echo(f"wrote {path}")


# --- vsrc worlds, vsrc world show ----------------------------------------------------


@main.command("worlds")
def worlds_cmd():
    """List the built-in worlds, one a line: name and description."""
    from vsrc.sim.world import load_world, world_names

    names = world_names()
    width = max((len(n) for n in names), default=0)
    for name in names:
        click.echo(f"{name:<{width}}  {load_world(name).description}")


@main.group("world")
def world_group():
    """Look at one world (built-in name or TOML file)."""


@world_group.command("show")
@click.argument("world_arg", metavar="NAME|PATH")
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Image file to write (format from the suffix). [default: NAME.png, the world's name]",
)
@click.option("--route", is_flag=True, help="Also draw the world's route (grey dotted line).")
@click.option(
    "--dpi",
    type=click.IntRange(min=10, max=2000),
    default=200,
    show_default=True,
    help="Resolution of raster images [dots per inch].",
)
def world_show_cmd(world_arg, out, route, dpi):
    """Draw a world (walls, start, numbered targets, exit) to an image file; print its path."""
    world = world_from(world_arg, hint="'NAME|PATH'", check=False)
    try:
        from vsrc.sim.graphics import world_figure

        fig = world_figure(world, show_route=route)
    except ImportError as exc:
        raise click.ClickException(str(exc)) from None
    out = Path(f"{world.name}.png") if out is None else out
    save_figure(fig, out, dpi)
    click.echo(str(out))


# `vsrc study …` and `vsrc fly` live in vsrc.cli.study and vsrc.cli.app; their heavy
# imports (pandas, matplotlib, pygame) happen inside the commands.
study_group.add_command(run_session_command)
main.add_command(study_group)
main.add_command(fly_command)
register_adapter_commands(main)  # vsrc mavlink, mavlink-sim, bag (vsrc.cli.adapters)

if __name__ == "__main__":  # pragma: no cover
    main()
