"""Drawing worlds and trials with matplotlib (imported only when a function here is called).

Examples
--------
>>> from vsrc.sim.world import load_world
>>> fig = world_figure(load_world("hallway-1"), show_route=True)  # doctest: +SKIP
>>> fig.savefig("hallway-1.png", dpi=150)  # doctest: +SKIP
>>> trial = run_trial("hallway-1", "R3", pilot)  # doctest: +SKIP
>>> trajectory_figure(trial.world, trial.log).savefig("trial.png")  # doctest: +SKIP
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from vsrc.core.params import ROBOT_RADIUS

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    from vsrc.sim.world import World

__all__ = ["draw_trajectory", "draw_world", "trajectory_figure", "world_figure"]

WALL_COLOR = "black"
TARGET_COLOR = "tab:red"
START_COLOR = "tab:green"
EXIT_COLOR = "tab:blue"
ROUTE_COLOR = "0.45"
CONTACT_COLOR = "red"
PRESS_COLOR = "gold"
END_COLOR = "black"
PATH_CMAP = "viridis"
PATH_CASING = "0.2"

# color_by -> (colorbar label, log column(s) it comes from)
_COLOR_BY = {
    "speed": "speed [m/s]",
    "risk": "risk C_r",
    "time": "time t [s]",
}


def _matplotlib() -> Any:
    try:
        import matplotlib
    except ImportError as e:
        raise ImportError(
            "drawing worlds needs matplotlib; install it with: pip install 'vsrc[plot]'"
        ) from e
    return matplotlib


def draw_world(
    ax: Axes, world: World, *, show_route: bool = False, robot_radius: float = ROBOT_RADIUS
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
    _draw_world(ax, world, show_route=show_route, robot_radius=robot_radius, label_exit=True)


def _draw_world(
    ax: Axes, world: World, *, show_route: bool, robot_radius: float, label_exit: bool
) -> None:
    """:func:`draw_world`; ``label_exit=False`` leaves out the "exit" text (a path crosses it)."""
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
    if label_exit:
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
    world: World,
    *,
    show_route: bool = False,
    robot_radius: float = ROBOT_RADIUS,
    width: float = 7.0,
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

    aspect = _aspect(_extent_points(world))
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


def _extent_points(world: World) -> np.ndarray:
    """Points whose bounding box a figure of ``world`` must show [m], shape (N, 2)."""
    if world.walls:
        return np.vstack([*world.walls, world.start[None], world.exit])
    return np.vstack([world.start[None], world.exit, [t.center for t in world.targets]])


def _aspect(points: np.ndarray) -> float:
    """Height over width of the bounding box of ``points`` plus a 0.5 m margin each side."""
    span = np.ptp(points, axis=0) + 1.0
    return float(span[1] / span[0]) if span[0] > 0 else 1.0


# --- trajectories ---------------------------------------------------------------------


_TRAJECTORY_COLUMNS = ("t", "x", "y", "vx", "vy", "risk", "contact", "target", "button")


def _check_log(log: pd.DataFrame) -> None:
    missing = [c for c in _TRAJECTORY_COLUMNS if c not in log.columns]
    if missing:
        raise ValueError(
            f"log is missing column(s) {', '.join(missing)}; a trial log has the columns "
            "vsrc.engine.trial.LOG_COLUMNS"
        )


def _button_presses(log: pd.DataFrame, world: World) -> tuple[np.ndarray, np.ndarray]:
    """Find the presses in a trial log and whether each reached its target.

    A press is a row whose ``button`` is down while the row before had it up (the
    first row counts as a press when its button is down). It reaches the target
    when the robot centre is within the current target's radius, the rule of
    :func:`vsrc.engine.trial.run_trial`.

    Parameters
    ----------
    log : pandas.DataFrame
        A trial log with columns ``x, y, target, button``.
    world : World
        The world the trial was flown in.

    Returns
    -------
    rows : ndarray of int, shape (K,)
        Row numbers (positions, not index labels) of the presses.
    reached : ndarray of bool, shape (K,)
        True where the press reached the current target.

    Examples
    --------
    >>> import pandas as pd
    >>> from vsrc.sim.world import load_world
    >>> w = load_world("hallway-1")  # target 1 at (4, 7)
    >>> log = pd.DataFrame({"x": [3.0, 4.0, 4.0, 4.0], "y": [7.0] * 4,
    ...                     "target": [0] * 4, "button": [True, False, True, True]})
    >>> _button_presses(log, w)
    (array([0, 2]), array([False,  True]))
    """
    down = log["button"].to_numpy(bool)
    rows = np.flatnonzero(down & ~np.concatenate([[False], down[:-1]]))
    targets = log["target"].to_numpy(np.int64)[rows]
    reached = np.zeros(len(rows), dtype=bool)
    for i, (row, k) in enumerate(zip(rows, targets, strict=True)):
        if 0 <= k < len(world.targets):
            target = world.targets[k]
            p = (log["x"].iat[row], log["y"].iat[row])
            reached[i] = np.hypot(p[0] - target.center[0], p[1] - target.center[1]) <= (
                target.radius
            )
    return rows, reached


def draw_trajectory(
    ax: Axes,
    world: World,
    log: pd.DataFrame,
    *,
    robot_radius: float = ROBOT_RADIUS,
    color_by: str = "speed",
    label: str | None = None,
    show_route: bool = False,
    colorbar: bool = True,
    vmax: float | None = None,
) -> LineCollection | None:
    """Draw a world and the path of one trial on matplotlib axes.

    On top of :func:`draw_world` (less its "exit" text, which every path to the
    last target crosses): the path of the robot centre coloured by ``color_by``
    (with a colorbar; a dark casing keeps light colours visible), a red × at
    every tick in contact with a wall, a star at every button press (filled: it
    reached the current target; hollow: it did not), and a black ring of the
    robot's size where the log ends.
    The start is the world's green start disk (a ring marks the log's first
    position too if it is elsewhere). Every artist carries a legend label that
    says what it is and how many there are (call ``ax.legend()`` or use
    :func:`trajectory_figure`).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on; the colorbar is added to ``ax.figure`` beside them.
    world : World
        The world the trial was flown in.
    log : pandas.DataFrame
        A trial log (:data:`vsrc.engine.trial.LOG_COLUMNS`; this uses ``t, x, y,
        vx, vy, risk, contact, target, button``).
    robot_radius : float
        Robot radius R [m], for the start disk and the end ring.
    color_by : {"speed", "risk", "time"}
        What the path's colour shows: the robot's speed ``|(vx, vy)|`` [m/s]
        (the segment from row k to k + 1 takes the speed of row k + 1, which is
        the velocity that moved it), the law's overall risk ``C_r`` ∈ [0, 1] at
        the segment's start, or the time ``t`` [s] at its start.
    label : str, optional
        Legend entry of the path; default ``"path (colour: speed)"`` and so on.
    show_route : bool
        Also draw ``world.route``.
    colorbar : bool
        Add a colorbar for the path's colour to the figure.
    vmax : float, optional
        Top of the colour scale, in the unit of ``color_by`` (the bottom is 0, or
        the first ``t``). Default: the largest value in the log (1 for risk). Pass
        e.g. ``S_c`` for speed so that several figures share one scale; values
        above ``vmax`` take the top colour and the colorbar shows an arrow.

    Returns
    -------
    matplotlib.collections.LineCollection or None
        The path (None when the log has fewer than two rows), e.g. to share
        its colour scale.

    Raises
    ------
    ValueError
        If ``color_by`` is unknown or the log lacks a column this needs.
    ImportError
        If matplotlib is not installed (``pip install 'vsrc[plot]'``).
    """
    if color_by not in _COLOR_BY:
        raise ValueError(f"color_by must be one of {', '.join(_COLOR_BY)}, got {color_by!r}")
    _check_log(log)
    _matplotlib()
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize
    from matplotlib.patches import Circle

    _draw_world(ax, world, show_route=show_route, robot_radius=robot_radius, label_exit=False)
    p = np.column_stack([log["x"].to_numpy(float), log["y"].to_numpy(float)])
    path = None
    if len(p) >= 2:
        if color_by == "speed":
            values = np.hypot(log["vx"].to_numpy(float), log["vy"].to_numpy(float))[1:]
            low = 0.0
        elif color_by == "risk":
            values = log["risk"].to_numpy(float)[:-1]
            low = 0.0
        else:
            values = log["t"].to_numpy(float)[:-1]
            low = float(values[0])
        top = (1.0 if color_by == "risk" else float(np.nanmax(values))) if vmax is None else vmax
        norm = Normalize(low, max(float(top), low + 1e-9))
        # A dark casing under the coloured line keeps its light end visible on white.
        ax.plot(p[:, 0], p[:, 1], color=PATH_CASING, lw=3.0, solid_capstyle="round",
                solid_joinstyle="round", label="_path casing", zorder=4.4)  # fmt: skip
        path = LineCollection(
            np.stack([p[:-1], p[1:]], axis=1),
            array=values,
            cmap=PATH_CMAP,
            norm=norm,
            linewidths=1.8,
            capstyle="round",
            joinstyle="round",
            label=label or f"path (colour: {color_by})",
            zorder=4.5,
        )
        ax.add_collection(path)
        if colorbar:
            above = np.nanmax(values) > norm.vmax + 1e-9 * max(1.0, abs(norm.vmax))
            extend = "max" if above else "neither"
            ax.figure.colorbar(
                path, ax=ax, label=_COLOR_BY[color_by], shrink=0.9, pad=0.02, extend=extend
            )
    if len(p) and not np.allclose(p[0], world.start, rtol=0.0, atol=1e-9):
        ax.add_patch(
            Circle(p[0], robot_radius, fill=False, edgecolor=START_COLOR, lw=1.2,
                   label="log start", zorder=6)
        )  # fmt: skip
    contact = log["contact"].to_numpy(bool)
    n_contact = int(contact.sum())
    ax.plot(
        p[contact, 0],
        p[contact, 1],
        ls="none",
        marker="x",
        ms=5,
        mew=1.2,
        color=CONTACT_COLOR,
        label=_contact_label(n_contact),
        zorder=7,
    )
    rows, reached = _button_presses(log, world)
    for hit, text in ((True, "target reached"), (False, "not in target")):
        sel = rows[reached == hit]
        if len(sel):
            ax.plot(
                p[sel, 0],
                p[sel, 1],
                ls="none",
                marker="*",
                ms=10.5,
                mew=0.9,
                mfc=PRESS_COLOR if hit else "none",
                mec="black",
                label=f"button press, {text} ({len(sel)})",
                zorder=8,
            )
    if len(p):
        ax.add_patch(
            Circle(p[-1], robot_radius, fill=False, edgecolor=END_COLOR, lw=1.2,
                   label="end (robot)", zorder=6)
        )  # fmt: skip
    ax.autoscale_view()
    return path


def _contact_label(n: int) -> str:
    from vsrc.sim.dynamics import DT

    return f"contact ({n} tick{'' if n == 1 else 's'}, {n * DT:.2f} s)"


def trajectory_figure(
    world: World,
    log: pd.DataFrame,
    *,
    title: str | None = None,
    robot_radius: float = ROBOT_RADIUS,
    color_by: str = "speed",
    show_route: bool = False,
    vmax: float | None = None,
    width: float = 7.0,
) -> Figure:
    """Return a new figure of one trial's path in its world (see :func:`draw_trajectory`).

    The legend sits below the axes and the colorbar to their right, so neither
    covers the path. The figure is made without pyplot.

    Parameters
    ----------
    world : World
        The world the trial was flown in.
    log : pandas.DataFrame
        The trial log.
    title : str, optional
        Axes title; default the world's name.
    robot_radius : float
        Robot radius R [m].
    color_by : {"speed", "risk", "time"}
        What the path's colour shows.
    show_route : bool
        Also draw ``world.route``.
    vmax : float, optional
        Top of the colour scale (see :func:`draw_trajectory`).
    width : float
        Figure width [inch]; the height follows the drawing's aspect ratio.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        If ``color_by`` is unknown or the log lacks a column.
    ImportError
        If matplotlib is not installed (``pip install 'vsrc[plot]'``).
    """
    if color_by not in _COLOR_BY:
        raise ValueError(f"color_by must be one of {', '.join(_COLOR_BY)}, got {color_by!r}")
    _check_log(log)
    _matplotlib()
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    _GradientHandler = _gradient_handler_class()
    points = _extent_points(world)
    if len(log):
        points = np.vstack([points, log[["x", "y"]].to_numpy(float)])
    aspect = _aspect(points)
    fig = Figure(figsize=(width, width * aspect * 0.8 + 1.8), layout="constrained")
    ax = fig.add_subplot()
    draw_trajectory(
        ax,
        world,
        log,
        robot_radius=robot_radius,
        color_by=color_by,
        show_route=show_route,
        vmax=vmax,
    )
    ax.set_title(world.name if title is None else title, fontsize="medium")
    ax.margins(0.02)
    handles = _legend_handles(len(world.targets), show_route and world.route is not None)
    world_labels = {"walls", "exit", "targets", "start (robot)", "route"}
    ours = [
        h
        for h in [*ax.collections, *ax.patches, *ax.lines]
        if h.get_label() and not h.get_label().startswith("_") and h.get_label() not in world_labels
    ]
    ours.sort(key=lambda h: h.get_zorder())  # path, rings, contact, presses
    handles += [_ring_proxy(h) if isinstance(h, Circle) else h for h in ours]
    fig.legend(
        handles=handles,
        handler_map={LineCollection: _GradientHandler()},
        loc="outside lower center",
        ncols=3,
        frameon=False,
    )
    return fig


def _ring_proxy(circle):
    """A legend entry for a ring drawn as a Circle patch: a hollow marker, not a box."""
    from matplotlib.lines import Line2D

    return Line2D(
        [], [], ls="none", marker="o", ms=9, mfc="none", mec=circle.get_edgecolor(),
        mew=circle.get_linewidth(), label=circle.get_label(),
    )  # fmt: skip


def _gradient_handler_class():
    from matplotlib.collections import LineCollection
    from matplotlib.legend_handler import HandlerLineCollection
    from matplotlib.lines import Line2D

    class GradientHandler(HandlerLineCollection):
        """Legend entry of a colour-mapped path: a short line running through its colormap."""

        def create_artists(
            self, legend, orig_handle, xdescent, ydescent, width, height, fontsize, trans
        ):
            x = np.linspace(0.0, width, 17) - xdescent
            y = np.full_like(x, height / 2.0 - ydescent)
            xy = np.column_stack([x, y])
            line = LineCollection(
                np.stack([xy[:-1], xy[1:]], axis=1),
                cmap=orig_handle.get_cmap(),
                linewidths=2.5,
                transform=trans,
            )
            line.set_array(np.linspace(0.0, 1.0, len(x) - 1))
            line.set_clim(0.0, 1.0)
            casing = Line2D(x, y, color=PATH_CASING, lw=4.0, transform=trans)
            return [casing, line]

    return GradientHandler
