"""``vsrc simulate``, ``vsrc worlds`` and ``vsrc world show``: one trial, and the worlds."""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import click

from vsrc.cli.options import (
    _PARAM_DEFAULTS,
    filter_options,
    filter_options_from,
    max_time_type,
    param_options,
    params_from,
    pilot_from,
    save_figure,
    vehicle_option,
    walls_option,
    world_from,
)
from vsrc.core.controller import ALL_METHODS
from vsrc.engine.trial import MAX_TIME
from vsrc.sim.lidar import parse_sensor_spec

__all__ = ["print_summary", "simulate_cmd", "world_group", "worlds_cmd"]


# --- vsrc simulate -------------------------------------------------------------------


MAX_SEED = 2**63 - 1
"""Largest ``--seed``: the seeds a study records fit a signed 64-bit integer."""


def _pilot_help() -> str:
    return (
        "Who moves the stick: replay:FILE.csv (columns stick_x, stick_y, button; "
        "one row per 10 ms tick) or a trial's replay:DIR/log.parquet, or a pilot model "
        "KIND[:key=value,...] such as synthetic."
    )


@click.command("simulate")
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
@filter_options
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
    options = filter_options_from(param_values)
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
                sensor=sensor, walls=walls, vehicle=vehicle, controller_options=options,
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


@click.command("worlds")
def worlds_cmd():
    """List the built-in worlds, one a line: name and description.

    The 2D worlds (schema 1) first, then the 3D ones (schema 2).
    """
    from vsrc.sim.world import load_world, world_names
    from vsrc.sim.world3d import load_world3d, world3d_names

    for names, load in ((world_names(), load_world), (world3d_names(), load_world3d)):
        width = max((len(n) for n in names), default=0)
        for name in names:
            click.echo(f"{name:<{width}}  {load(name, check=False).description}")


@click.group("world")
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
    """Draw a world (walls, start, numbered targets, exit) to an image file; print its path.

    A 3D world (schema 2) is drawn as a plan above a cutaway elevation.
    """
    from vsrc.sim.world import WorldError
    from vsrc.sim.world3d import World3D, load_any_world

    try:
        world = load_any_world(world_arg, check=False)
    except WorldError as exc:
        raise click.BadParameter(str(exc), param_hint="'NAME|PATH'") from None
    try:
        if isinstance(world, World3D):
            from vsrc.sim.graphics3d import world3d_figure

            fig = world3d_figure(world, show_route=route)
        else:
            from vsrc.sim.graphics import world_figure

            fig = world_figure(world, show_route=route)
    except ImportError as exc:
        raise click.ClickException(str(exc)) from None
    out = Path(f"{world.name}.png") if out is None else out
    save_figure(fig, out, dpi)
    click.echo(str(out))
