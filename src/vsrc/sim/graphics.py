"""Drawing worlds with matplotlib (imported only when a function here is called).

Examples
--------
>>> from vsrc.sim.world import load_world
>>> fig = world_figure(load_world("hallway-1"), show_route=True)  # doctest: +SKIP
>>> fig.savefig("hallway-1.png", dpi=150)  # doctest: +SKIP
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from vsrc.sim.world import World

__all__ = ["draw_world", "world_figure"]

WALL_COLOR = "black"
TARGET_COLOR = "tab:red"
START_COLOR = "tab:green"
EXIT_COLOR = "tab:blue"
ROUTE_COLOR = "0.45"


def _matplotlib() -> Any:
    try:
        import matplotlib
    except ImportError as e:
        raise ImportError(
            "drawing worlds needs matplotlib; install it with: pip install 'vsrc[plot]'"
        ) from e
    return matplotlib


def draw_world(
    ax: Axes, world: World, *, show_route: bool = False, robot_radius: float = 0.2
) -> None:
    """Draw a world on matplotlib axes.

    Walls are black lines, targets red disks numbered in visiting order from 1,
    the exit a dashed blue segment labelled "exit", the start a green disk of the
    robot's size; optionally the route as a grey dotted line. Sets equal aspect,
    the axis labels ``x [m]``/``y [m]`` and labels for a legend (call
    ``ax.legend()`` or use :func:`world_figure`).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    world : World
        The world to draw.
    show_route : bool
        Also draw ``world.route`` when it has one.
    robot_radius : float
        Radius [m] of the disk drawn at the start.

    Raises
    ------
    ImportError
        If matplotlib is not installed (``pip install 'vsrc[plot]'``).
    """
    _matplotlib()
    from matplotlib import patheffects
    from matplotlib.patches import Circle

    for i, wall in enumerate(world.walls):
        ax.plot(
            wall[:, 0],
            wall[:, 1],
            color=WALL_COLOR,
            lw=1.6,
            solid_capstyle="projecting",
            solid_joinstyle="miter",
            label="walls" if i == 0 else None,
            zorder=3,
        )
    if show_route and world.route is not None:
        ax.plot(
            world.route[:, 0],
            world.route[:, 1],
            color=ROUTE_COLOR,
            lw=1.0,
            ls=":",
            label="route",
            zorder=1,
        )
    ax.plot(
        world.exit[:, 0],
        world.exit[:, 1],
        color=EXIT_COLOR,
        lw=1.4,
        ls="--",
        label="exit",
        zorder=2,
    )
    _label_exit(ax, world)
    halo = [patheffects.withStroke(linewidth=2.5, foreground="white")]
    for k, target in enumerate(world.targets, start=1):
        ax.add_patch(
            Circle(
                target.center,
                target.radius,
                facecolor=TARGET_COLOR,
                edgecolor="darkred",
                lw=0.8,
                alpha=0.9,
                label="targets" if k == 1 else None,
                zorder=4,
            )
        )
        _label_beside(ax, target.center, world, str(k), color="darkred", effects=halo, bold=True)
    ax.add_patch(
        Circle(
            world.start,
            robot_radius,
            facecolor=START_COLOR,
            edgecolor="darkgreen",
            lw=0.8,
            label="start (robot)",
            zorder=5,
        )
    )
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.autoscale_view()


def _label_exit(ax: Axes, world: World) -> None:
    """Write "exit" along the exit segment, just outside the hallway mouth."""
    a, b = world.exit
    along = (b - a) / np.hypot(*(b - a))
    outward = np.array([-along[1], along[0]])  # left of a → b: outside, for the built-ins
    mid = (a + b) / 2
    if world.route is not None and np.dot(world.route[-1] - mid, outward) < 0:
        outward = -outward  # the route ends on the other side: that side is outside
    angle = np.degrees(np.arctan2(along[1], along[0]))
    angle = (angle + 90.0) % 180.0 - 90.0  # keep the text upright
    ax.annotate(
        "exit",
        xy=tuple(mid),
        xytext=tuple(8.0 * outward),
        textcoords="offset points",
        rotation=angle,
        rotation_mode="anchor",
        ha="center",
        va="center",
        fontsize=7,
        color=EXIT_COLOR,
        zorder=6,
    )


def _label_beside(
    ax: Axes,
    point: np.ndarray,
    world: World,
    text: str,
    *,
    color: str,
    effects: list | None = None,
    bold: bool = False,
) -> None:
    """Write ``text`` next to ``point``, on the side away from the nearest walls."""
    from vsrc.sim.geometry import segments

    away = _away_from_walls(point, segments(world))
    ax.annotate(
        text,
        xy=tuple(point),
        xytext=tuple(9.0 * away),
        textcoords="offset points",
        ha="center",
        va="center",
        fontsize=8,
        fontweight="bold" if bold else "normal",
        color=color,
        path_effects=effects,
        zorder=6,
    )


def _away_from_walls(point: np.ndarray, segs: np.ndarray, reach: float = 1.5) -> np.ndarray:
    """Unit vector from ``point`` towards the most open direction within ``reach`` [m]."""
    angles = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False) + np.pi / 4
    directions = np.column_stack([np.cos(angles), np.sin(angles)])
    if segs.shape[0] == 0:
        return directions[0]
    # free distance along each direction, sampled every 5 cm up to `reach`
    steps = np.arange(1, int(reach / 0.05) + 1) * 0.05
    probes = point + steps[None, :, None] * directions[:, None, :]  # (16, n, 2)
    from vsrc.sim.geometry import distance_to_segments

    blocked = distance_to_segments(probes, segs) < 0.12
    free = np.where(blocked.any(axis=1), steps[np.argmax(blocked, axis=1)], reach)
    return directions[int(np.argmax(free))]


def _legend_handles(n_targets: int, with_route: bool) -> list:
    from matplotlib.lines import Line2D

    disk = {"ls": "none", "marker": "o", "markersize": 8}
    handles = [
        Line2D([], [], color=WALL_COLOR, lw=1.6, label="walls"),
        Line2D([], [], color=EXIT_COLOR, lw=1.4, ls="--", label="exit"),
        Line2D(
            [],
            [],
            **disk,
            mfc=TARGET_COLOR,
            mec="darkred",
            label=f"targets 1–{n_targets} (in order)",
        ),
        Line2D([], [], **disk, mfc=START_COLOR, mec="darkgreen", label="start (robot)"),
    ]
    if with_route:
        handles.append(Line2D([], [], color=ROUTE_COLOR, lw=1.0, ls=":", label="route"))
    return handles


def world_figure(
    world: World, *, show_route: bool = False, robot_radius: float = 0.2, width: float = 7.0
) -> Figure:
    """Return a new figure showing one world, titled with its name.

    The legend sits below the axes, outside the drawing. The figure is made
    without pyplot, so no window opens and no global figure list grows.

    Parameters
    ----------
    world : World
        The world to draw.
    show_route : bool
        Also draw ``world.route``.
    robot_radius : float
        Radius [m] of the disk drawn at the start.
    width : float
        Figure width [inch]; the height follows the world's aspect ratio.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ImportError
        If matplotlib is not installed (``pip install 'vsrc[plot]'``).
    """
    _matplotlib()
    from matplotlib.figure import Figure

    points = np.vstack([*world.walls, world.start[None], world.exit]) if world.walls else None
    if points is None:
        points = np.vstack([world.start[None], world.exit, [t.center for t in world.targets]])
    span = np.ptp(points, axis=0) + 1.0
    aspect = float(span[1] / span[0]) if span[0] > 0 else 1.0
    fig = Figure(figsize=(width, width * aspect * 0.85 + 1.4), layout="constrained")
    ax = fig.add_subplot()
    draw_world(ax, world, show_route=show_route, robot_radius=robot_radius)
    ax.set_title(world.name)
    ax.margins(0.02)
    fig.legend(
        handles=_legend_handles(len(world.targets), show_route and world.route is not None),
        loc="outside lower center",
        ncols=5,
        frameon=False,
    )
    return fig
