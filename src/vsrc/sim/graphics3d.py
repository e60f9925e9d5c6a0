"""Drawing 3D worlds with matplotlib: a plan and a cutaway elevation (docs/worlds3d.md).

Matplotlib is imported only when a function here is called.

Examples
--------
>>> from vsrc.sim.world3d import load_world3d
>>> fig = world3d_figure(load_world3d("window"), show_route=True)  # doctest: +SKIP
>>> fig.savefig("window.png", dpi=150)  # doctest: +SKIP
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from vsrc.core.params import ROBOT_RADIUS
from vsrc.sim.graphics import (
    EXIT_COLOR,
    ROUTE_COLOR,
    START_COLOR,
    TARGET_COLOR,
    WALL_COLOR,
    _matplotlib,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from vsrc.sim.world3d import World3D

__all__ = ["draw_elevation", "draw_plan", "elevation_section", "world3d_figure"]

PARTIAL_WALL_COLOR = "0.35"
OPENING_COLOR = "tab:cyan"
BOX_FACE = "burlywood"
BOX_EDGE = "saddlebrown"
CUT_COLOR = "0.1"
SOLID_HATCH = "////"


def _label_point(ax: Axes, xy, text: str, color: str, offset=(6, 6), **kw: Any) -> None:
    from matplotlib import patheffects

    ax.annotate(
        text,
        xy=tuple(xy),
        xytext=tuple(offset),
        textcoords="offset points",
        fontsize=7,
        fontweight="bold",
        color=color,
        zorder=7,
        path_effects=[patheffects.withStroke(linewidth=2.5, foreground="white")],
        **kw,
    )


def _full_height(world: World3D, z: np.ndarray) -> bool:
    """Whether a wall runs from the floor to the ceiling (or is unbounded)."""
    if math.isinf(z[0]):
        return True
    return (
        world.floor is not None
        and world.ceiling is not None
        and (z[0] <= world.floor and z[1] >= world.ceiling)
    )


def _span(z0: float, z1: float) -> str:
    return f"{z0:g}–{z1:g} m"


def draw_plan(
    ax: Axes,
    world: World3D,
    *,
    show_route: bool = False,
    robot_radius: float = ROBOT_RADIUS,
    section: tuple[str, float] | None = None,
    label_boxes: bool | None = None,
) -> None:
    """The top view: walls (black from floor to ceiling, grey when lower, with their
    heights), openings (cyan, with sill and top), boxes (footprints, darker where they
    stack), targets numbered with their heights, the exit, the start, the route and,
    given ``section = (axis, value)``, the elevation's cutting line."""
    _matplotlib()
    from matplotlib.patches import Circle, Polygon

    for wall in world.walls:
        full = _full_height(world, wall.z)
        color = WALL_COLOR if full else PARTIAL_WALL_COLOR
        ax.plot(
            wall.points[:, 0],
            wall.points[:, 1],
            color=color,
            lw=1.6 if full else 1.3,
            solid_capstyle="projecting",
            solid_joinstyle="miter",
            zorder=3,
        )
        if not full:
            a, b = wall.points[0], wall.points[1]
            _label_point(ax, (a + b) / 2, f"wall {_span(*wall.z)}", PARTIAL_WALL_COLOR)
        for o in wall.openings:
            a, b = wall.points[o.segment], wall.points[o.segment + 1]
            t = (b - a) / np.hypot(*(b - a))
            lo, hi = o.span
            p, q = a + lo * t, a + hi * t
            ax.plot(
                [p[0], q[0]],
                [p[1], q[1]],
                color=OPENING_COLOR,
                lw=4.5,
                solid_capstyle="butt",
                zorder=4,
            )
            kind = "door" if o.z[0] <= wall.z[0] else "window"
            # Beside the opening's far end, along the wall (the targets sit in front of it).
            along = math.degrees(math.atan2(t[1], t[0]))
            angle = (along + 90.0) % 180.0 - 90.0  # upright
            flip = abs((along - angle + 180.0) % 360.0 - 180.0) > 1.0  # reads along −t
            _label_point(
                ax,
                q,
                f"{kind} {_span(*o.z)}",
                "teal",
                offset=tuple(4.0 * t + 7.0 * np.array([-t[1], t[0]])),
                rotation=angle,
                rotation_mode="anchor",
                ha="right" if flip else "left",
                va="center",
            )
    label_boxes = len(world.boxes) <= 6 if label_boxes is None else label_boxes
    for box in world.boxes:
        ax.add_patch(
            Polygon(
                box.corners(),
                closed=True,
                facecolor=BOX_FACE,
                edgecolor=BOX_EDGE,
                lw=0.6,
                alpha=0.45,
                zorder=2,
            )
        )
        if label_boxes:
            z0, z1 = box.center[2] - box.size[2] / 2, box.center[2] + box.size[2] / 2
            _label_point(ax, box.center[:2], _span(z0, z1), BOX_EDGE)
    a, b, c = world.exit
    ring = np.array([a, b, c, a + (c - b), a])
    ax.plot(ring[:, 0], ring[:, 1], color=EXIT_COLOR, lw=1.4, ls="--", zorder=5)
    if show_route and world.route is not None:
        ax.plot(world.route[:, 0], world.route[:, 1], color=ROUTE_COLOR, lw=1.0, ls=":", zorder=1)
    labels: dict[tuple[float, float], list[str]] = {}  # targets above one another: one label
    for k, t in enumerate(world.targets, start=1):
        ax.add_patch(
            Circle(
                t.center[:2],
                t.radius,
                facecolor=TARGET_COLOR,
                edgecolor="darkred",
                lw=0.8,
                alpha=0.9,
                zorder=6,
            )
        )
        key = (round(float(t.center[0]), 6), round(float(t.center[1]), 6))
        labels.setdefault(key, []).append(f"{k} ({t.center[2]:g} m)")
    for xy, texts in labels.items():
        _label_point(ax, xy, ", ".join(texts), "darkred")
    ax.add_patch(
        Circle(
            world.start[:2],
            robot_radius,
            facecolor=START_COLOR,
            edgecolor="darkgreen",
            lw=0.8,
            zorder=6,
        )
    )
    if section is not None:
        axis, value = section
        lim = _extent(world)
        if axis == "x":  # the cut is the line y = value, seen towards +y
            ax.plot([lim[0, 0], lim[1, 0]], [value, value], color="0.5", lw=0.8, ls="-.", zorder=1)
            ax.annotate(
                "",
                xy=(lim[0, 0], value + 0.8),
                xytext=(lim[0, 0], value),
                arrowprops={"arrowstyle": "->", "color": "0.5"},
            )
        else:  # the line x = value, seen towards −x
            ax.plot([value, value], [lim[0, 1], lim[1, 1]], color="0.5", lw=0.8, ls="-.", zorder=1)
            ax.annotate(
                "",
                xy=(value - 0.8, lim[0, 1]),
                xytext=(value, lim[0, 1]),
                arrowprops={"arrowstyle": "->", "color": "0.5"},
            )
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.autoscale_view()


def _extent(world: World3D) -> np.ndarray:
    """The plan's bounding box [[xmin, ymin], [xmax, ymax]] [m]."""
    pts = [world.start[None, :2], world.exit[:, :2]] + [t.center[None, :2] for t in world.targets]
    pts += [w.points for w in world.walls] + [b.corners() for b in world.boxes]
    if world.route is not None:
        pts.append(world.route[:, :2])
    allp = np.vstack(pts)
    return np.array([allp.min(axis=0), allp.max(axis=0)])


def elevation_section(world: World3D) -> tuple[str, float]:
    """Where the elevation cuts the world: ``("x", y0)`` — the plane y = y0, looking
    towards +y, x to the right — or ``("y", x0)`` — the plane x = x0, looking towards
    −x, y to the right. The plane passes through the exit's centre and contains its
    normal when the exit is vertical; for a level exit, it runs along the axis the
    targets spread most along."""
    centre = world.exit[0] + 0.5 * (world.exit[2] - world.exit[0])
    n = world.exit_normal
    if abs(n[2]) < 0.5:
        axis = "x" if abs(n[0]) >= abs(n[1]) else "y"
    else:
        pts = np.array([t.center for t in world.targets] + [world.start])
        spread = np.ptp(pts, axis=0)
        axis = "x" if spread[0] >= spread[1] else "y"
    return axis, float(centre[1] if axis == "x" else centre[0])


def _clip_polygon(poly: np.ndarray, axis: int, value: float, keep_greater: bool) -> np.ndarray:
    """The part of a convex polygon (K, 2) on one side of the line coord[axis] = value."""
    out = []
    n = len(poly)
    for i in range(n):
        p, q = poly[i], poly[(i + 1) % n]
        fp = (p[axis] - value) if keep_greater else (value - p[axis])
        fq = (q[axis] - value) if keep_greater else (value - q[axis])
        if fp >= 0:
            out.append(p)
        if (fp >= 0) != (fq >= 0):
            out.append(p + (q - p) * (fp / (fp - fq)))
    return np.array(out).reshape(-1, 2)


def draw_elevation(
    ax: Axes,
    world: World3D,
    *,
    section: tuple[str, float] | None = None,
    show_route: bool = False,
    robot_radius: float = ROBOT_RADIUS,
) -> None:
    """The side view: the world cut by a vertical plane (:func:`elevation_section`) and
    seen beyond it. Solids the plane cuts are near black; those beyond it paler the
    farther they are (drawn far to near). The floor and the ceiling are hatched;
    targets, start, exit and route are drawn wherever they are, projected on the plane."""
    _matplotlib()
    from matplotlib.patches import Circle, Rectangle

    axis, value = elevation_section(world) if section is None else section
    h = 0 if axis == "x" else 1  # the plan coordinate drawn to the right
    depth_axis = 1 - h
    ahead = axis == "x"  # x view: keep y >= value; y view: keep x <= value
    lim = _extent(world)
    depth_span = max(1e-9, float(lim[1, depth_axis] - lim[0, depth_axis]))
    zs = [world.start[2], *(t.center[2] for t in world.targets), *world.exit[:, 2]]
    zs += [b.center[2] + s * b.size[2] / 2 for b in world.boxes for s in (-1, 1)]
    zs += [z for w in world.walls for z in w.z if math.isfinite(z)]
    zs += [z for z in (world.floor, world.ceiling) if z is not None]
    zlo = world.floor if world.floor is not None else min(zs) - 1.0
    zhi = world.ceiling if world.ceiling is not None else max(zs) + 1.0
    items = []  # (depth, kind, h0, h1, z0, z1, cut): what the plane cuts, what lies beyond
    for wall in world.walls:
        for k, u0, u1, z0, z1 in wall.pieces():
            a, b = wall.points[k], wall.points[k + 1]
            length = float(np.hypot(*(b - a)))
            t = (b - a) / length if length > 0 else np.array([1.0, 0.0])
            seg = np.array([a + u0 * t, a + u1 * t])
            d = (seg[:, depth_axis] - value) * (1 if ahead else -1)
            if d.max() < 0:
                continue
            z0c, z1c = max(z0, zlo - 1.0), min(z1, zhi + 1.0)
            if d.max() == d.min() == 0:  # in the plane: all of it cut
                items.append((0.0, "wall", *sorted(seg[:, h].tolist()), z0c, z1c, True))
                continue
            if d.min() <= 0:  # crosses the plane: cut there, the rest beyond it
                f = -d[0] / (d[1] - d[0])
                cross = seg[0] + f * (seg[1] - seg[0])
                seg = np.array([cross, seg[1] if d[1] >= 0 else seg[0]])
                items.append((0.0, "wall", float(cross[h]), float(cross[h]), z0c, z1c, True))
            depth = float(max(0.0, d.min()))
            items.append((depth, "wall", *sorted(seg[:, h].tolist()), z0c, z1c, False))
    for box in world.boxes:
        poly = _clip_polygon(box.corners(), depth_axis, value, keep_greater=ahead)
        if len(poly) == 0:
            continue
        d = (poly[:, depth_axis] - value) * (1 if ahead else -1)
        z0, z1 = box.center[2] - box.size[2] / 2, box.center[2] + box.size[2] / 2
        z0, z1 = float(z0), float(z1)
        items.append(
            (
                float(max(0.0, d.min())),
                "box",
                float(poly[:, h].min()),
                float(poly[:, h].max()),
                z0,
                z1,
                False,
            )
        )
        on_plane = poly[np.abs(d) <= 1e-9]
        if len(on_plane):  # the box's section: where the plane cuts its footprint
            items.append(
                (0.0, "box", float(on_plane[:, h].min()), float(on_plane[:, h].max()), z0, z1, True)
            )
    items.sort(key=lambda it: (-it[0], it[6]))  # far to near, the cuts on top
    for depth, kind, h0, h1, z0, z1, cut in items:
        shade = CUT_COLOR if cut else str(round(0.55 + 0.37 * min(1.0, depth / depth_span), 3))
        if h1 - h0 < 1e-9:  # seen edge-on
            ax.plot(
                [h0, h0],
                [z0, z1],
                color=shade,
                lw=2.2 if cut else 1.4,
                solid_capstyle="butt",
                zorder=2,
            )
        else:
            face = shade if kind == "wall" or cut else BOX_FACE
            ax.add_patch(
                Rectangle(
                    (h0, z0),
                    h1 - h0,
                    z1 - z0,
                    facecolor=face,
                    edgecolor=CUT_COLOR if cut else BOX_EDGE if kind == "box" else shade,
                    lw=0.6,
                    alpha=1.0
                    if kind == "wall" or cut
                    else 0.25 + 0.45 * (1 - min(1.0, depth / depth_span)),
                    zorder=2,
                )
            )
    left, right = float(lim[0, h]) - 0.5, float(lim[1, h]) + 0.5
    band = 0.04 * max(1.0, zhi - zlo)
    if world.floor is not None:
        ax.add_patch(
            Rectangle(
                (left, world.floor - band),
                right - left,
                band,
                facecolor="white",
                edgecolor="0.3",
                hatch=SOLID_HATCH,
                lw=0.8,
                zorder=3,
            )
        )
    if world.ceiling is not None:
        ax.add_patch(
            Rectangle(
                (left, world.ceiling),
                right - left,
                band,
                facecolor="white",
                edgecolor="0.3",
                hatch=SOLID_HATCH,
                lw=0.8,
                zorder=3,
            )
        )
    a, b, c = world.exit
    ring = np.array([a, b, c, a + (c - b), a])
    ax.plot(ring[:, h], ring[:, 2], color=EXIT_COLOR, lw=1.4, ls="--", zorder=5)
    if show_route and world.route is not None:
        ax.plot(world.route[:, h], world.route[:, 2], color=ROUTE_COLOR, lw=1.0, ls=":", zorder=4)
    labels: dict[tuple[float, float], list[str]] = {}  # targets behind one another: one label
    for k, t in enumerate(world.targets, start=1):
        ax.add_patch(
            Circle(
                (t.center[h], t.center[2]),
                t.radius,
                facecolor=TARGET_COLOR,
                edgecolor="darkred",
                lw=0.8,
                alpha=0.9,
                zorder=6,
            )
        )
        key = (round(float(t.center[h]), 6), round(float(t.center[2]), 6))
        labels.setdefault(key, []).append(str(k))
    for xy, texts in labels.items():
        _label_point(ax, xy, ", ".join(texts), "darkred")
    ax.add_patch(
        Circle(
            (world.start[h], world.start[2]),
            robot_radius,
            facecolor=START_COLOR,
            edgecolor="darkgreen",
            lw=0.8,
            zorder=6,
        )
    )
    ax.set_xlim(left, right)
    ax.set_ylim(zlo - 1.6 * band, zhi + 1.6 * band)
    ax.set_aspect("equal")
    ax.set_xlabel(f"{'x' if h == 0 else 'y'} [m]")
    ax.set_ylabel("z [m]")


def _legend(world: World3D, show_route: bool) -> list:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    disk = {"ls": "none", "marker": "o", "markersize": 8}
    handles: list[Any] = [Line2D([], [], color=WALL_COLOR, lw=1.6, label="walls")]
    if any(w.openings for w in world.walls):
        handles.append(Line2D([], [], color=OPENING_COLOR, lw=4.5, label="openings"))
    if world.boxes:
        handles.append(Patch(facecolor=BOX_FACE, edgecolor=BOX_EDGE, alpha=0.6, label="boxes"))
    handles += [
        Patch(facecolor=CUT_COLOR, label="cut by the elevation's plane"),
        Line2D([], [], color=EXIT_COLOR, lw=1.4, ls="--", label="exit"),
        Line2D(
            [],
            [],
            **disk,
            mfc=TARGET_COLOR,
            mec="darkred",
            label=f"targets 1–{len(world.targets)} (height)",
        ),
        Line2D([], [], **disk, mfc=START_COLOR, mec="darkgreen", label="start (robot)"),
    ]
    if show_route and world.route is not None:
        handles.append(Line2D([], [], color=ROUTE_COLOR, lw=1.0, ls=":", label="route"))
    return handles


def world3d_figure(
    world: World3D,
    *,
    show_route: bool = False,
    robot_radius: float = ROBOT_RADIUS,
    width: float = 7.0,
) -> Figure:
    """A new figure of a 3D world: the plan above, the cutaway elevation below.

    Titled with the world's name, floor and ceiling; the elevation's cutting line is
    marked in the plan (dash-dot, an arrow towards where it looks). Made without
    pyplot, so no window opens.

    Raises
    ------
    ImportError
        If matplotlib is not installed (``pip install 'vsrc[plot]'``).
    """
    _matplotlib()
    from matplotlib.figure import Figure

    section = elevation_section(world)
    lim = _extent(world)
    span = lim[1] - lim[0] + 1.0
    zs = [z for z in (world.floor, world.ceiling) if z is not None]
    zspan = (max(zs) - min(zs) if len(zs) == 2 else 4.0) + 0.6
    hspan = span[0] if section[0] == "x" else span[1]
    plan_h = width * span[1] / span[0]
    elev_h = width * zspan / hspan
    fig = Figure(figsize=(width, 0.9 * (plan_h + elev_h) + 2.0), layout="constrained")
    grid = fig.add_gridspec(2, 1, height_ratios=[plan_h, max(elev_h, 0.12 * plan_h)])
    plan = fig.add_subplot(grid[0])
    draw_plan(plan, world, show_route=show_route, robot_radius=robot_radius, section=section)
    plan.margins(0.02)
    floor = "none" if world.floor is None else f"{world.floor:g} m"
    ceiling = "none" if world.ceiling is None else f"{world.ceiling:g} m"
    plan.set_title(f"{world.name} — plan (floor {floor}, ceiling {ceiling})", fontsize=10)
    elev = fig.add_subplot(grid[1])
    draw_elevation(elev, world, section=section, show_route=show_route, robot_radius=robot_radius)
    where = (
        f"cut at y = {section[1]:.4g} m, looking towards +y"
        if section[0] == "x"
        else f"cut at x = {section[1]:.4g} m, looking towards −x"
    )
    elev.set_title(f"elevation ({where})", fontsize=9)
    fig.legend(
        handles=_legend(world, show_route),
        loc="outside lower center",
        ncols=4,
        frameon=False,
        fontsize=8,
    )
    return fig
