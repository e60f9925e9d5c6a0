"""Drawing one situation of a rate-control law, like the paper's Fig. 1.

The picture shows the obstacle points coloured by their risk ``C(q)``, the
critical region (red capsule), the potential-field band around it (grey), the
robot, the local frame of R2/R3, the riskiest point, and the velocities: what the
stick asks for (``S_c·P``, the command of C) and what the chosen law commands.

matplotlib is imported only inside the functions, so :mod:`vsrc.core` imports
without it; install it with ``pip install 'vsrc[plot]'``. Nothing here touches
pyplot's global state or writes files: :func:`field_figure` returns a
:class:`matplotlib.figure.Figure` for the caller to save.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from vsrc.core.law import Command, evaluate
from vsrc.core.params import Params
from vsrc.core.region import critical_region

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["capsule_outline", "draw_field", "field_figure"]

METHOD_TITLES = {
    "C": "constant scale",
    "H": "human scale",
    "R1": "overall risk",
    "R2": "directional risk",
    "R3": "directional risk, pushed side",
}
"""A few words naming each law, for titles."""

# Colours (colour-blind safe against the red capsule: the risk map is viridis).
_RISK_CMAP = "viridis"
_CAPSULE = "#d62728"
_STICK = "#a6a6a6"
_COMMAND = "#1f77b4"
_FRAME = "#ff7f0e"

# Arrow time scales offered [s]: velocities are drawn as displacements V·τ.
_NICE = (1.0, 2.0, 2.5, 5.0)


def capsule_outline(start, end, radius: float, n: int = 64) -> np.ndarray:
    """Vertices of the capsule of ``radius`` around the segment ``start → end``.

    Parameters
    ----------
    start, end : array_like, shape (2,)
        Spine ends [m].
    radius : float
        Capsule radius [m], ``>= 0``.
    n : int
        Vertices per half circle.

    Returns
    -------
    ndarray, shape (2n, 2)
        A closed polygon (counter-clockwise, last vertex not repeated) [m]; a
        circle when ``start == end``, all vertices at ``start`` when ``radius`` is 0.

    Examples
    --------
    >>> v = capsule_outline((0, 0), (1, 0), 0.5, n=3)
    >>> (v.round(3) + 0.0).tolist()
    [[1.0, -0.5], [1.5, 0.0], [1.0, 0.5], [0.0, 0.5], [-0.5, 0.0], [0.0, -0.5]]
    """
    s = np.asarray(start, dtype=np.float64)
    e = np.asarray(end, dtype=np.float64)
    seg = e - s
    length = math.hypot(seg[0], seg[1])
    heading = math.atan2(seg[1], seg[0]) if length > 0 else 0.0
    a = heading + np.linspace(-math.pi / 2, math.pi / 2, n)
    front = e + radius * np.column_stack([np.cos(a), np.sin(a)])
    back = s + radius * np.column_stack([np.cos(a + math.pi), np.sin(a + math.pi)])
    return np.vstack([front, back])


def draw_field(
    ax: Axes,
    method: str,
    stick,
    position,
    velocity,
    obstacles=None,
    params: Params | None = None,
) -> Command:
    """Draw the risk field of one situation and the command of ``method`` into ``ax``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw. The colorbar goes into an inset just right of it and the
        legend just below it, so leave room there (constrained layout does).
    method : {"C", "H", "R1", "R2", "R3"}
        The law whose command is drawn.
    stick : array_like, shape (2,)
        Stick deflection ``P``, each axis in [-1, 1] (clipped).
    position : array_like, shape (2,)
        Robot position ``p`` [m, world frame].
    velocity : array_like, shape (2,)
        The robot's current velocity ``V`` [m/s, world frame].
    obstacles : array_like, shape (N, 2), optional
        Occupied points ``Q`` [m, world frame]; N may be 0.
    params : Params, optional
        Law parameters; Table I defaults when omitted.

    Returns
    -------
    Command
        What :func:`vsrc.evaluate` returns for these inputs.

    Raises
    ------
    ValueError
        For bad inputs, as :func:`vsrc.evaluate`.
    ImportError
        If matplotlib is not installed.

    Notes
    -----
    The critical region is the capsule of paper eq. 5, the band its dilation by
    the field width ``d`` of eq. 6, the colours the point risk of eq. 7
    (docs/method.md §3–4). Velocities are drawn as the displacement ``V·τ`` [m] over a round
    time ``τ`` [s] chosen so the longest arrow spans about the field's radius;
    ``τ`` is stated in the legend's title. The local frame of R2/R3 (docs/method.md §5.1)
    is drawn as a key in the emptiest corner, because at the robot it would lie
    on the command arrows. The view frames the band, the arrows and the points
    within twice the band's reach; farther points are drawn but may fall outside.
    """
    mpl = _matplotlib()
    params = Params() if params is None else params
    # evaluate() validates every input, so plain conversions suffice below.
    cmd = evaluate(method, stick, position, velocity, obstacles, params)
    q = np.zeros((0, 2)) if obstacles is None else np.asarray(obstacles, float).reshape(-1, 2)
    region = critical_region(position, velocity, params)
    p = region.start

    shapes = _draw_regions(ax, mpl, region, np.asarray(velocity, float).reshape(2))
    marks = _draw_points(ax, region, q, cmd)
    # An inset colorbar is exactly as tall as the axes box, whatever the layout.
    colorbar = ax.figure.colorbar(marks[0], cax=ax.inset_axes((1.03, 0.0, 0.035, 1.0)))
    colorbar.set_label("point risk C(q)")

    # Velocities are drawn as displacements over tau [s]: a round number that
    # makes the longest arrow about as long as the field's radius.
    stick_velocity = params.S_c * np.clip(np.asarray(stick, float).reshape(2), -1.0, 1.0)
    reach = region.radius + region.field_width
    fastest = max(math.hypot(*stick_velocity), math.hypot(*cmd.velocity))
    tau = _nice_floor(0.9 * reach / fastest) if fastest > 0 else 1.0
    same = np.allclose(cmd.velocity, stick_velocity, rtol=0.0, atol=1e-9)
    command_label = rf"$V_d$ (command of {method})" + (r" = $S_c P$" if same else "")
    arrows = [
        _draw_arrow(ax, mpl, p, tau * stick_velocity, r"$S_c P$ (command of C)", _STICK, 4.0),
        _draw_arrow(ax, mpl, p, tau * cmd.velocity, command_label, _COMMAND, 1.8),
    ]
    tips = np.array([p, p + tau * stick_velocity, p + tau * cmd.velocity])

    _set_view(ax, region, q, tips)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, color="0.9", linewidth=0.6, zorder=0)
    ax.set_axisbelow(True)
    ax.set_title(_title(method, cmd), fontsize=10)
    if method in ("R2", "R3") and cmd.riskiest_point is not None:
        t = np.linspace(0.0, 1.0, 11)[:, None]
        shafts = [p + t * (tip - p) for tip in tips]
        _frame_key(ax, mpl, cmd, np.vstack([q, *shafts]))
    _legend(ax, mpl, shapes + marks + arrows, tau, has_points=len(q) > 0)
    return cmd


def field_figure(
    method: str,
    stick,
    position,
    velocity,
    obstacles=None,
    params: Params | None = None,
) -> Figure:
    """A new figure showing :func:`draw_field` for one situation.

    Parameters are those of :func:`draw_field` without ``ax``.

    Returns
    -------
    matplotlib.figure.Figure
        A figure (not registered with pyplot) with one axes and its colorbar;
        save it with ``fig.savefig(path, dpi=...)``.

    Examples
    --------
    >>> fig = field_figure("R3", (0.8, 0.3), (0, -0.1), (2, 0), [(0, 0.5), (0, -0.5)])
    >>> ax = fig.axes[0]
    >>> ax.get_xlabel(), ax.child_axes[0].get_ylabel()  # the colorbar is an inset
    ('x [m]', 'point risk C(q)')
    """
    mpl = _matplotlib()
    width = 6.0  # [in]
    fig = mpl.figure.Figure(figsize=(width, width), layout="constrained")
    ax = fig.add_subplot()
    draw_field(ax, method, stick, position, velocity, obstacles, params)
    # Fit the figure's height to the view. Constrained layout sizes the axes box
    # (equal aspect, so its width decides), starting from a figure tall enough;
    # then the layout is frozen and the figure cut to what is drawn, plus a margin.
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    fig.set_size_inches(width, 4.5 * (y1 - y0) / (x1 - x0) + 3.0)
    fig.draw_without_rendering()
    old_height = fig.get_size_inches()[1]
    box = ax.get_position()  # figure fraction, after the aspect was applied
    used = fig.get_tightbbox()  # [in]
    margin = 0.08  # [in]
    height = used.height + 2 * margin
    fig.set_layout_engine("none")
    fig.set_size_inches(width, height)
    bottom = box.y0 * old_height - used.y0 + margin  # [in]
    ax.set_position((box.x0, bottom / height, box.width, box.height * old_height / height))
    return fig


def _matplotlib():
    """Import the matplotlib modules the drawing needs, or say how to install them."""
    try:
        import matplotlib
        import matplotlib.figure
        import matplotlib.legend_handler
        import matplotlib.offsetbox
        import matplotlib.patches
        import matplotlib.text
        import matplotlib.transforms
    except ImportError as exc:
        raise ImportError(
            "drawing needs matplotlib, which is not installed; "
            "install it with: pip install 'vsrc[plot]'"
        ) from exc
    return matplotlib


def _nice_floor(x: float) -> float:
    """The largest of 1, 2, 2.5, 5 × 10^k that is <= ``x`` (``x > 0``)."""
    k = math.floor(math.log10(x))
    best = _NICE[0] * 10.0**k
    for m in _NICE:
        if m * 10.0**k <= x * (1 + 1e-12):
            best = m * 10.0**k
    return best


def _set_view(ax, region, q: np.ndarray, tips: np.ndarray) -> None:
    """Frame the field band, the arrow tips and the obstacle points near the band."""
    reach = region.radius + region.field_width
    lo = np.minimum(region.start, region.end) - reach
    hi = np.maximum(region.start, region.end) + reach
    lo = np.minimum(lo, tips.min(axis=0))
    hi = np.maximum(hi, tips.max(axis=0))
    if len(q):
        # Points within twice the band's reach of the spine belong to the scene.
        near = q[region.signed_distance(q) <= region.radius + 2 * reach]
        if len(near):
            lo = np.minimum(lo, near.min(axis=0))
            hi = np.maximum(hi, near.max(axis=0))
    pad = 0.04 * float(np.max(hi - lo))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)


def _draw_regions(ax, mpl, region, velocity: np.ndarray) -> list:
    """The potential-field band, the critical region and the robot circle."""
    p, e, R, d = region.start, region.end, region.radius, region.field_width
    band = mpl.patches.Polygon(
        capsule_outline(p, e, R + d),
        closed=True,
        facecolor="0.55",
        alpha=0.18,
        edgecolor="0.45",
        linewidth=0.8,
        linestyle=(0, (4, 3)),
        zorder=1,
        label=f"potential field, $d$ = {d:.2f} m",
    )
    capsule = mpl.patches.Polygon(
        capsule_outline(p, e, R),
        closed=True,
        facecolor=_CAPSULE,
        alpha=0.45,
        edgecolor=_CAPSULE,
        linewidth=1.2,
        zorder=2,
        label=(
            f"critical region, $V$ = ({velocity[0]:g}, {velocity[1]:g}) m/s, "
            f"$b$ = {region.braking_distance:.3f} m"
        ),
    )
    robot = mpl.patches.Circle(
        p,
        R,
        fill=False,
        edgecolor="black",
        linestyle=(0, (3, 2)),
        linewidth=1.0,
        zorder=3,
        label=f"robot, $R$ = {R:g} m",
    )
    for patch in (band, capsule, robot):
        ax.add_patch(patch)
    ax.plot(*p, marker="+", color="black", markersize=6, zorder=3)
    return [band, capsule, robot]


def _draw_points(ax, region, q: np.ndarray, cmd: Command) -> list:
    """The obstacle points coloured by risk, and a ring on the riskiest point.

    Returns the points' scatter (always: it carries the colour map, even with no
    points) and the ring when there is one.
    """
    # Few points are outlined dots; a dense map (a wall sampled every centimetre)
    # small plain dots that merge into coloured lines.
    dense = len(q) > 400
    points = ax.scatter(
        q[:, 0],
        q[:, 1],
        c=region.risk(q) if len(q) else np.zeros(0),
        cmap=_RISK_CMAP,
        vmin=0.0,
        vmax=1.0,
        s=4 if dense else 22,
        edgecolors="none" if dense else "black",
        linewidths=0.4,
        zorder=8,  # above the arrows: the points are what the reader checks
        label="obstacle points $q$",
    )
    if cmd.riskiest_point is None:
        return [points]
    ring = ax.scatter(
        [cmd.riskiest_point[0]],
        [cmd.riskiest_point[1]],
        s=110,
        facecolors="none",
        edgecolors="black",
        linewidths=1.4,
        zorder=8,
        label=f"riskiest point $q^*$, $C_r$ = {cmd.risk:.3f}",
    )
    return [points, ring]


def _draw_arrow(ax, mpl, start: np.ndarray, delta: np.ndarray, label, colour, width: float):
    """An arrow ``start → start + delta`` [m]; not drawn (but returned) when zero."""
    arrow = mpl.patches.FancyArrowPatch(
        tuple(start),
        tuple(start + delta),
        arrowstyle="-|>",
        mutation_scale=8 + 2.5 * width,
        color=colour,
        linewidth=width,
        shrinkA=0,
        shrinkB=0,
        zorder=6 if width > 2 else 7,  # the thin arrow on top of the thick one
        label=label if np.any(delta) else f"{label} = 0",
    )
    if np.any(delta):
        ax.add_patch(arrow)
    return arrow


def _legend(ax, mpl, handles: list, tau: float, has_points: bool) -> None:
    """The legend, a fixed distance below the axes, clear of the tick labels."""
    if not has_points:
        handles = handles[:3] + handles[4:]  # drop the empty scatter's entry
    legend = ax.legend(
        handles=handles,
        handler_map={
            mpl.patches.FancyArrowPatch: mpl.legend_handler.HandlerPatch(patch_func=_legend_arrow)
        },
        title=f"arrows: velocity × {tau:g} s",
        title_fontsize=8,
        fontsize=8,
        loc="upper center",
        bbox_to_anchor=(0.5, 0.0),
        bbox_transform=ax.transAxes
        + mpl.transforms.ScaledTranslation(0.0, -0.5, ax.figure.dpi_scale_trans),
        ncol=2,
        frameon=False,
    )
    if has_points:  # the points' marker: a mid-risk colour, not the first point's
        marker = legend.legend_handles[3]
        marker.set_array(None)
        marker.set_facecolor(mpl.colormaps[_RISK_CMAP](0.5))


def _frame_key(ax, mpl, cmd: Command, occupied: np.ndarray) -> None:
    """Draw the local frame x̂, ŷ as a small key in the emptiest corner of ``ax``.

    Drawn at the robot, the frame would lie on top of the command arrows (the
    command of R2/R3 is built along those axes), so it gets a key of its own.
    """
    ob = mpl.offsetbox
    arm, gap, margin = 24.0, 10.0, 11.0  # arrow length, label distance, border [pt]
    ends = np.array([[0.0, 0.0], (arm + gap) * cmd.x_axis, (arm + gap) * cmd.y_axis])
    lo, hi = ends.min(axis=0) - margin, ends.max(axis=0) + margin
    area = ob.DrawingArea(*(hi - lo))
    centre = -lo
    for axis, name in ((cmd.x_axis, r"$\hat{x}$"), (cmd.y_axis, r"$\hat{y}$")):
        area.add_artist(
            mpl.patches.FancyArrowPatch(
                tuple(centre),
                tuple(centre + arm * axis),
                arrowstyle="-|>",
                mutation_scale=10,
                color=_FRAME,
                linewidth=1.4,
                shrinkA=0,
                shrinkB=0,
            )
        )
        label = centre + (arm + gap) * axis
        area.add_artist(
            mpl.text.Text(
                label[0], label[1], name, color=_FRAME, fontsize=11, ha="center", va="center"
            )
        )
    box = ob.VPacker(
        children=[ob.TextArea("local frame", textprops={"fontsize": 8}), area],
        align="center",
        pad=0,
        sep=2,
    )
    key = ob.AnchoredOffsetbox(
        loc=_emptiest_corner(ax, occupied),
        child=box,
        pad=0.3,
        borderpad=0.4,
        frameon=True,
    )
    key.patch.set_facecolor("white")
    key.patch.set_alpha(0.85)
    key.patch.set_edgecolor("0.7")
    key.set_zorder(9)
    ax.add_artist(key)


def _emptiest_corner(ax, points: np.ndarray) -> str:
    """The axes corner (a legend ``loc``) whose quarter-size box holds the fewest points."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    u = (points[:, 0] - x0) / (x1 - x0)
    v = (points[:, 1] - y0) / (y1 - y0)
    corners = {
        "lower left": (u < 0.3) & (v < 0.3),
        "lower right": (u > 0.7) & (v < 0.3),
        "upper left": (u < 0.3) & (v > 0.7),
        "upper right": (u > 0.7) & (v > 0.7),
    }
    return min(corners, key=lambda c: int(np.count_nonzero(corners[c])))


def _title(method: str, cmd: Command) -> str:
    """Two title lines: the law and its command; the risks and scales behind it."""
    vx, vy = cmd.velocity
    first = f"{method} ({METHOD_TITLES[method]}): $V_d$ = ({vx:.3f}, {vy:.3f}) m/s"
    second = (
        f"$C_r$ = {cmd.risk:.3f}, $C_{{rx}}$ = {cmd.risk_x:.3f}, $C_{{ry}}$ = {cmd.risk_y:.3f}; "
        f"$S_x/S_c$ = {cmd.scale_x:.3f}, $S_y/S_c$ = {cmd.scale_y:.3f}"
    )
    return f"{first}\n{second}"


def _legend_arrow(legend, orig_handle, xdescent, ydescent, width, height, fontsize):
    """A small arrow for an arrow's legend entry (matplotlib legend ``patch_func``)."""
    import matplotlib.patches

    y = 0.5 * height - ydescent
    return matplotlib.patches.FancyArrowPatch(
        (-xdescent, y),
        (width - xdescent, y),
        arrowstyle="-|>",
        mutation_scale=10,
        linewidth=orig_handle.get_linewidth(),
    )
