"""The ``vsrc`` command line: the root group, its subcommands imported when they run.

Subcommands (each module holds its commands; :mod:`vsrc.cli.options` the option types
and groups they share):

==============  ===========================  ==================================================
command         module                       what it does
==============  ===========================  ==================================================
command, field  :mod:`vsrc.cli.laws`         the laws for one situation: a table, a picture
simulate        :mod:`vsrc.cli.sim`          one simulated trial: log, metrics, figure
worlds, world   :mod:`vsrc.cli.sim`          the built-in worlds; draw one
study           :mod:`vsrc.cli.study`        simulate, run (:mod:`vsrc.cli.app`), analyse,
                                             calibrate a study
fly             :mod:`vsrc.cli.app`          fly a trial in a window
mavlink, …      :mod:`vsrc.cli.adapters`     the MAVLink bridge and vehicle, ROS 2 bags
tune            :mod:`vsrc.cli.tune`         a vehicle from its flight log, the options
==============  ===========================  ==================================================
"""

from __future__ import annotations

import gc
import time

START = time.perf_counter()
"""When the ``vsrc`` command started (this module's import, ~0.03 s after Python's
start), for the whole command's wall time (``vsrc study simulate`` reports it)."""

import click  # noqa: E402 - after START, which times the imports too

from vsrc import __version__  # noqa: E402
from vsrc.cli.lazy import LazyGroup  # noqa: E402

__all__ = ["COMMANDS", "START", "main", "run"]

COMMANDS: dict[str, tuple[str, str]] = {
    "command": ("vsrc.cli.laws:command_cmd", "Evaluate the rate-control laws for one situation."),
    "field": (
        "vsrc.cli.laws:field_cmd",
        "Draw the risk field of one situation to an image file and print its path.",
    ),
    "simulate": (
        "vsrc.cli.sim:simulate_cmd",
        "Fly one simulated trial and save its log, metrics and trajectory figure.",
    ),
    "worlds": (
        "vsrc.cli.sim:worlds_cmd",
        "List the built-in worlds, one a line: name and description.",
    ),
    "world": ("vsrc.cli.sim:world_group", "Look at one world (built-in name or TOML file)."),
    "study": (
        "vsrc.cli.study:study",
        "The paper's user study: simulate it, run it with people, analyse it.",
    ),
    "fly": (
        "vsrc.cli.app:fly",
        "Fly one trial in a window: an overhead view, physics at 100 Hz.",
    ),
    "mavlink": (
        "vsrc.cli.adapters:mavlink_cmd",
        "Safety-filter a pilot's stick into velocity set-points for a MAVLink autopilot.",
    ),
    "mavlink-sim": (
        "vsrc.cli.adapters:mavlink_sim_cmd",
        "A simulated MAVLink vehicle for `vsrc mavlink`: the simulator's robot and LIDAR.",
    ),
    "bag": (
        "vsrc.cli.adapters:bag",
        "Safety-filter and plot recorded ROS 2 bags (rosbag2: SQLite3 or MCAP).",
    ),
    "tune": (
        "vsrc.cli.tune:tune_cmd",
        "Identify a vehicle from a flight log and write the --config file that makes the "
        "filter safe on it.",
    ),
}
"""Subcommand -> (where it lives, its one-line help), for :class:`LazyGroup`."""


@click.group(cls=LazyGroup, lazy=COMMANDS, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="vsrc", message="%(prog)s %(version)s")
def main() -> None:
    """Variable-scaling rate control for collision-free teleoperation.

    Positions are in metres and velocities in metres per second, world frame
    (x right, y up); vectors are written X,Y, e.g. --velocity 2,0.
    """


def run() -> None:
    """The ``vsrc`` console script: :func:`main`, then the objects the command made
    frozen out of the garbage collector (:func:`gc.freeze`) before Python exits, so its
    exit does not traverse them. With numba's kernels loaded that traversal took ~0.4 s
    of a command's wall time (at exit, no Python frame running; measured 2026-12-24).
    Everything the command wrote is closed by then, and objects are still freed by
    reference counting. Only the process's own entry point does this: ``main`` called
    in-process (tests, ``CliRunner``) leaves the collector alone."""
    try:
        main()
    finally:
        gc.freeze()
