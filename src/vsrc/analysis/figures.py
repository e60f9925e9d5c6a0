"""Figures of a study's analysis, drawn from :mod:`vsrc.analysis.stats` results.

- :func:`metrics_figure` — the paper's Fig. 5: box plots of the four metrics by
  method, each subject's mean as a jittered point, significant pairwise
  differences as brackets.
- :func:`trajectories_figure` — every trial's path over its world, one panel per
  world (rows) and method (columns).
- :func:`tlx_figure` — the paper's Fig. 6: NASA-TLX subscales and raw TLX, mean ± sd
  per method.
- :func:`rankings_figure` — the paper's ranking figure: per question, how many
  subjects gave each rank to each method.
- :func:`exit_figure` — close-ups of the hallway exit: every trial's path there.
- :func:`exit_profile_figure` — the risk scale and the speed against distance
  past the hallway exit (:mod:`vsrc.analysis.exitprofile`), per method.
- :func:`report_figure_files` — every figure of the report, as PNG, SVG and PDF
  (:func:`figure_bytes`); :func:`report_figures` the PNGs alone.

matplotlib is imported only when a function here is called. Figures are built with
the object-oriented API (``matplotlib.figure.Figure``), never through pyplot, so no
window opens and no global figure list grows; save them with ``fig.savefig``.

Examples
--------
>>> from vsrc.analysis.stats import study_stats  # doctest: +SKIP
>>> fig = metrics_figure(study_stats(trials))  # doctest: +SKIP
>>> fig.savefig("metrics.png", dpi=150)  # doctest: +SKIP
"""

from __future__ import annotations

import io
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from vsrc.analysis.stats import METRIC_NAMES, METRIC_UNITS, METRICS
from vsrc.study.questionnaires import QUESTION_TITLES, TLX_LABELS

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from vsrc.analysis.exitprofile import ExitProfile
    from vsrc.analysis.stats import RankingSummary, StudyStats, TlxSummary
    from vsrc.sim.world import World

__all__ = [
    "FIGURE_FORMATS",
    "METHOD_COLORS",
    "draw_metric",
    "exit_figure",
    "exit_profile_figure",
    "figure_bytes",
    "method_color",
    "metrics_figure",
    "rankings_figure",
    "report_figure_files",
    "report_figures",
    "significance_brackets",
    "stars",
    "tlx_figure",
    "trajectories_figure",
]

METHOD_COLORS: dict[str, str] = {
    "C": "#4c72b0",
    "H": "#dd8452",
    "R1": "#c44e52",
    "R2": "#8172b3",
    "R3": "#55a868",
}
"""A fixed colour per paper method, the same in every figure."""

_MORE_COLORS = ("#937860", "#da8bc3", "#8c8c8c", "#ccb974", "#64b5cd")

SYMBOLS: dict[str, str] = {
    "t_trial": r"$T_\mathrm{trial}$",
    "d_total": r"$D_\mathrm{total}$",
    "t_collision": r"$T_\mathrm{collision}$",
    "d_overshoot": r"$D_\mathrm{overshoot}$",
}
"""The paper's symbol of each metric (mathtext)."""

_ORDINALS = {1: "1st", 2: "2nd", 3: "3rd"}


def _matplotlib() -> Any:
    try:
        import matplotlib
    except ImportError as e:
        raise ImportError(
            "study figures need matplotlib; install it with: pip install 'vsrc[study]'"
        ) from e
    return matplotlib


def method_color(method: str, methods: Sequence[str] = ()) -> str:
    """The colour of ``method``: :data:`METHOD_COLORS`, or a spare one by its place.

    Examples
    --------
    >>> method_color("R3"), method_color("R3-RL", ["C", "R3", "R3-RL"])
    ('#55a868', '#937860')
    """
    if method in METHOD_COLORS:
        return METHOD_COLORS[method]
    extra = [m for m in methods if m not in METHOD_COLORS]
    i = extra.index(method) if method in extra else 0
    return _MORE_COLORS[i % len(_MORE_COLORS)]


def stars(p: float) -> str:
    """``***`` for p < 0.001, ``**`` for p < 0.01, ``*`` for p < 0.05, else ``n.s.``.

    Examples
    --------
    >>> [stars(p) for p in (0.0001, 0.004, 0.03, 0.2)]
    ['***', '**', '*', 'n.s.']
    """
    if p is None or not np.isfinite(p):
        return "n.s."
    if p < 0.001:
        return "***"
    if p < 0.01:
        return "**"
    return "*" if p < 0.05 else "n.s."


def significance_brackets(stats: StudyStats, metric: str) -> list[tuple[str, str, float]]:
    """The pairs to mark on a metric's panel: ``(a, b, p)`` for each significant one.

    Tukey pairs that are significant after a significant rANOVA (GG-corrected, as
    the paper tests pairs only then); for ``t_collision`` the C–H pair when the
    paired t-test is significant.
    """
    m = stats.metrics[metric]
    out = []
    if m.anova is not None and m.anova.significant:
        out += [(pair.a, pair.b, pair.p) for pair in m.tukey if pair.significant]
    if m.ttest is not None and m.ttest.significant:
        out.append((m.ttest.a, m.ttest.b, m.ttest.p))
    return out


def _stack(spans: list[tuple[int, int]], tops: np.ndarray, gap: float, step: float) -> list:
    """Heights for brackets over index spans, each above the data it spans and above
    every bracket placed before it whose span overlaps (short spans go low)."""
    inset = 0.12
    placed: list[tuple[float, float, float]] = []
    heights = [0.0] * len(spans)
    for idx in sorted(range(len(spans)), key=lambda n: (spans[n][1] - spans[n][0], spans[n][0])):
        i, j = spans[idx]
        lo, hi = i + inset, j - inset
        y = float(np.nanmax(tops[i : j + 1])) + gap
        for plo, phi, py in placed:
            if plo <= hi and lo <= phi:
                y = max(y, py + step)
        placed.append((lo, hi, y))
        heights[idx] = y
    return heights


def draw_metric(
    ax: Axes,
    stats: StudyStats,
    metric: str,
    *,
    rng: np.random.Generator | None = None,
    title: str | None = None,
) -> None:
    """Draw one metric's panel: box plots, subject means, significance brackets.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    stats : StudyStats
    metric : str
        One of :data:`~vsrc.analysis.stats.METRICS`.
    rng : numpy.random.Generator, optional
        For the horizontal jitter of the points; default seed 0.
    title : str, optional
        Panel title; default the metric's name.
    """
    _matplotlib()
    rng = np.random.default_rng(0) if rng is None else rng
    methods = list(stats.methods)
    means = stats.subject_means
    data = []
    for m in methods:
        v = means.loc[means["method"] == m, metric].to_numpy(dtype=float)
        data.append(v[np.isfinite(v)])
    present = [i for i, v in enumerate(data) if v.size]
    if present:
        boxes = ax.boxplot(
            [data[i] for i in present],
            positions=present,
            widths=0.6,
            patch_artist=True,
            showfliers=False,
            medianprops={"color": "black", "lw": 1.4},
            whiskerprops={"color": "0.25"},
            capprops={"color": "0.25"},
            boxprops={"edgecolor": "0.25"},
            zorder=2,
        )
        for i, patch in zip(present, boxes["boxes"], strict=True):
            patch.set_facecolor(method_color(methods[i], methods))
            patch.set_alpha(0.35)
    for i in present:
        x = i + rng.uniform(-0.17, 0.17, size=data[i].size)
        ax.scatter(
            x,
            data[i],
            s=14,
            color=method_color(methods[i], methods),
            edgecolor="white",
            linewidth=0.4,
            zorder=3,
        )
    ax.set_xticks(range(len(methods)), methods)
    ax.set_xlim(-0.6, len(methods) - 0.4)
    ax.set_xlabel("method")
    ax.set_ylabel(f"{SYMBOLS.get(metric, metric)} [{METRIC_UNITS.get(metric, '')}]")
    ax.set_title(title if title is not None else METRIC_NAMES.get(metric, metric))
    ax.grid(axis="y", color="0.9", zorder=0)
    ax.set_axisbelow(True)

    values = np.concatenate([v for v in data if v.size]) if present else np.zeros(1)
    lo, hi = float(values.min()), float(values.max())
    if 0.0 <= lo <= 0.3 * hi:
        lo = 0.0  # near zero anyway: show the zero line (contact, overshoot, ...)
    if hi <= lo:  # every value the same (e.g. no overshoot at all): say so
        ax.text(0.5, 0.5, f"all values {hi:g}", transform=ax.transAxes, ha="center",
                va="center", color="0.4", fontsize=9)  # fmt: skip
        hi = lo + (abs(lo) if lo != 0 else 1.0)
    span = hi - lo
    tops = np.array([float(v.max()) if v.size else lo for v in data])
    pairs = [
        (methods.index(a), methods.index(b), p)
        for a, b, p in significance_brackets(stats, metric)
        if a in methods and b in methods
    ]
    spans = [(min(i, j), max(i, j)) for i, j, _ in pairs]
    step, gap, tick = 0.085 * span, 0.05 * span, 0.02 * span
    heights = _stack(spans, tops, gap, step)
    top = hi + 0.04 * span
    for (i, j), (_, _, p), y in zip(spans, pairs, heights, strict=True):
        (line,) = ax.plot(
            [i + 0.12, i + 0.12, j - 0.12, j - 0.12],
            [y - tick, y, y, y - tick],
            color="black",
            lw=0.9,
            zorder=4,
        )
        line.set_gid("bracket")
        ax.text((i + j) / 2, y, stars(p), ha="center", va="bottom", fontsize=9, gid="bracket")
        top = max(top, y + 0.065 * span)
    ax.set_ylim(lo - 0.04 * span, top)


def metrics_figure(stats: StudyStats, *, seed: int = 0, width: float = 13.0) -> Figure:
    """The paper's Fig. 5: the four metrics by method, with significance brackets.

    Four panels (a)–(d): trial time [s], total distance [m], collision time [s],
    overshoot distance [m]. Boxes span the quartiles of the subject means, whiskers
    reach 1.5 IQR, each point is one subject's mean (jittered sideways). Brackets
    join pairs that differ significantly (Tukey after a significant rANOVA; for
    collision time, the paired t-test C vs H; for overshoot, among R1–R3 only),
    starred by p: ``*`` < 0.05, ``**`` < 0.01, ``***`` < 0.001.

    Parameters
    ----------
    stats : StudyStats
        From :func:`~vsrc.analysis.stats.study_stats`.
    seed : int
        Seed of the jitter.
    width : float
        Figure width [inch].

    Returns
    -------
    matplotlib.figure.Figure
    """
    _matplotlib()
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, 0.34 * width), layout="constrained")
    axes = fig.subplots(1, len(METRICS))
    rng = np.random.default_rng(seed)
    for letter, ax, metric in zip("abcd", axes, METRICS, strict=True):
        draw_metric(ax, stats, metric, rng=rng, title=f"({letter}) {METRIC_NAMES[metric]}")
    return fig


def trajectories_figure(
    paths: Mapping[tuple[str, str], Sequence[np.ndarray]],
    worlds: Mapping[str, World | None],
    methods: Sequence[str],
    *,
    panel_width: float = 4.4,
    margin: float = 1.0,
) -> Figure:
    """Every trial's path over its world: rows = worlds, columns = methods.

    Each row shows the part of its world that was flown: the box around the start,
    the targets, the exit, the route and every path drawn in it, ``margin`` [m] wider
    on each side and no wider than the walls (an open room's far corners are left out,
    so that the hallway fills the panel).

    Parameters
    ----------
    paths : mapping of (world, method) to sequence of array_like, shape (N, 2)
        Each trial's positions [m].
    worlds : mapping of str to World or None
        The rows, in order: each world's name (shown) and its World (None: drawn
        without walls, e.g. when its file cannot be loaded).
    methods : sequence of str
        The columns, in order.
    panel_width : float
        Width of one panel [inch]: 4.4 in, so that a 1 m hallway is a few millimetres
        wide in the PDF at its own size.
    margin : float
        Space around the flown part of a world [m].

    Returns
    -------
    matplotlib.figure.Figure
    """
    _matplotlib()
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from vsrc.sim.graphics import (
        EXIT_COLOR,
        START_COLOR,
        TARGET_COLOR,
        WALL_COLOR,
        draw_world,
    )

    names = list(worlds)
    nr, nc = max(len(names), 1), max(len(methods), 1)
    boxes: dict[str, tuple[float, float, float, float]] = {}
    aspects = []  # height / width of each row's view
    for name in names or [None]:
        w = worlds.get(name) if name is not None else None
        if w is not None and name is not None:
            flown = [xy for (world, _), trials in paths.items() if world == name for xy in trials]
            boxes[name] = _view_box(w, flown, margin)
            x0, x1, y0, y1 = boxes[name]
            ext = np.array([x1 - x0, y1 - y0])
        else:
            pts = [np.asarray(p, dtype=float).reshape(-1, 2) for xy in paths.values() for p in xy]
            ext = np.ptp(np.vstack(pts), axis=0) if pts else np.ones(2)
        aspects.append(float(np.clip(ext[1] / ext[0], 0.2, 3.0)) if ext[0] > 0 else 1.0)
    height = sum(panel_width * a + 0.45 for a in aspects) + 0.8
    fig = Figure(figsize=(panel_width * nc + 0.7, height), layout="constrained")
    axes = fig.subplots(
        nr, nc, squeeze=False, sharex="row", sharey="row", gridspec_kw={"height_ratios": aspects}
    )
    for r, name in enumerate(names):
        world = worlds[name]
        for c, method in enumerate(methods):
            ax = axes[r, c]
            if world is not None:
                if _is_3d(world):  # its plan: walls with heights, boxes, targets
                    from vsrc.sim.graphics3d import draw_plan

                    draw_plan(ax, world, label_boxes=False)
                else:
                    draw_world(ax, world)
            trials = [np.asarray(xy, dtype=float) for xy in paths.get((name, method), ())]
            trials = [xy for xy in trials if xy.ndim == 2 and xy.shape[1] == 2 and len(xy)]
            color = method_color(method, methods)
            lines = LineCollection(
                trials, colors=color, linewidths=0.8, alpha=0.35, zorder=2.5, gid="paths"
            )
            lines.set_in_layout(False)
            ax.add_collection(lines, autolim=world is None)
            if world is None:
                ax.autoscale_view()
            else:
                x0, x1, y0, y1 = boxes[name]
                ax.set_xlim(x0, x1)
                ax.set_ylim(y0, y1)
            ax.set_title(f"{len(trials)} trials", loc="right", fontsize=9, color="0.3")
            ax.set_aspect("equal")
            ax.tick_params(labelsize=9)
            ax.set_xlabel("x [m]" if r == nr - 1 else "", fontsize=10)
            ax.set_ylabel(f"{name}\ny [m]" if c == 0 else "", fontsize=10)
            if r == 0:
                ax.set_title(method, loc="center", color=color, fontweight="bold", fontsize=14)
    handles = [
        Line2D([], [], color=WALL_COLOR, lw=1.6, label="walls"),
        Line2D([], [], color=EXIT_COLOR, lw=1.4, ls="--", label="exit"),
        Line2D([], [], ls="", marker="o", mfc=TARGET_COLOR, mec="darkred", label="targets"),
        Line2D([], [], ls="", marker="o", mfc=START_COLOR, mec="darkgreen", label="start"),
        Line2D([], [], color="0.3", lw=0.8, label="trial paths (one line each)"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), frameon=False,
               fontsize=11)  # fmt: skip
    return fig


def _is_3d(world) -> bool:
    """Whether ``world`` is a 3D world (its walls are :class:`~vsrc.sim.world3d.Wall3D`)."""
    return hasattr(world, "geometry")


def _view_box(
    world: World, paths: Sequence[np.ndarray], margin: float
) -> tuple[float, float, float, float]:
    """``(x0, x1, y0, y1)`` [m]: the box of the start, targets, exit, route and
    ``paths``, ``margin`` wider each way, within the box of the walls (a 3D world: its
    plan, the walls' and the boxes' footprints)."""
    flat = _is_3d(world)

    def xy(a) -> np.ndarray:
        a = np.asarray(a, dtype=float)
        return (a.reshape(-1, 3) if flat else a.reshape(-1, 2))[:, :2]

    pts = [xy(world.start), xy(world.exit)]
    pts += [xy(t.center) for t in world.targets]
    if world.route is not None:
        pts.append(xy(world.route))
    pts += [np.asarray(p, dtype=float).reshape(-1, 2) for p in paths if len(p)]
    lo, hi = np.vstack(pts).min(axis=0) - margin, np.vstack(pts).max(axis=0) + margin
    if flat:
        outline = [w.points for w in world.walls] + [b.corners() for b in world.boxes]
        walls = np.vstack(outline) if outline else np.vstack(pts)
    else:
        walls = np.vstack([np.asarray(w, dtype=float) for w in world.walls])
    lo, hi = np.maximum(lo, walls.min(axis=0)), np.minimum(hi, walls.max(axis=0))
    pad = 0.02 * float(np.max(hi - lo))  # the outer wall's line stays in view
    return (float(lo[0] - pad), float(hi[0] + pad), float(lo[1] - pad), float(hi[1] + pad))


def tlx_figure(tlx: TlxSummary, *, width: float = 10.0) -> Figure:
    """The paper's Fig. 6: NASA-TLX ratings per method, mean ± sd.

    Seven groups of bars — the six subscales and raw TLX (their mean) — with one bar
    per method; error bars are one standard deviation over subjects. Every scale
    runs 0–100, lower meaning less workload (performance: 0 = perfect).

    Parameters
    ----------
    tlx : TlxSummary
    width : float
        Figure width [inch].

    Returns
    -------
    matplotlib.figure.Figure
    """
    _matplotlib()
    from matplotlib.figure import Figure

    methods = list(tlx.methods)
    scales = list(tlx.scales)
    fig = Figure(figsize=(width, 0.42 * width), layout="constrained")
    ax = fig.add_subplot()
    k = max(len(methods), 1)
    bar = 0.8 / k
    x = np.arange(len(scales))
    top = 100.0
    for i, m in enumerate(methods):
        mean = np.array([tlx.means[m][s] for s in scales], dtype=float)
        sd = np.nan_to_num(np.array([tlx.sds[m][s] for s in scales], dtype=float))
        ax.bar(
            x - 0.4 + bar * (i + 0.5),
            mean,
            bar * 0.92,
            yerr=sd,
            color=method_color(m, methods),
            error_kw={"elinewidth": 0.8, "capsize": 2, "ecolor": "0.2"},
            label=f"{m} (n = {tlx.n[m]})",
            zorder=2,
        )
        if np.isfinite(mean + sd).any():
            top = max(top, float(np.nanmax(mean + sd)))
    ax.axvline(len(scales) - 1.5, color="0.6", lw=0.8, ls=":")
    ax.set_xticks(x, [TLX_LABELS.get(s, s) for s in scales])
    ax.set_xlim(-0.6, len(scales) - 0.4)
    ax.set_ylim(0, top * 1.04)
    ax.set_ylabel("rating (0–100, lower = less workload)")
    ax.set_title("NASA-TLX by method (mean ± sd over subjects)")
    ax.grid(axis="y", color="0.9", zorder=0)
    ax.set_axisbelow(True)
    fig.legend(loc="outside right upper", frameon=False, title="method")
    return fig


def rankings_figure(rankings: RankingSummary, *, width: float = 8.0) -> Figure:
    """The paper's ranking figure: per question, subjects giving each rank to each method.

    One panel per question — (a) favourite, (b) for a more complicated task, (c) to
    finish a task quickly — with a group of bars per method, one bar per rank
    (1st choice darkest).

    Parameters
    ----------
    rankings : RankingSummary
    width : float
        Figure width [inch].

    Returns
    -------
    matplotlib.figure.Figure
    """
    mpl = _matplotlib()
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    methods = list(rankings.methods)
    questions = list(rankings.questions) or ["favorite"]
    n_ranks = max(rankings.n_ranks, 1)
    cmap = mpl.colormaps["viridis"]
    colors = [cmap(0.05 + 0.85 * r / max(n_ranks - 1, 1)) for r in range(n_ranks)]
    fig = Figure(figsize=(width, 2.3 * len(questions) + 0.6), layout="constrained")
    axes = fig.subplots(len(questions), 1, squeeze=False, sharex=True)[:, 0]
    bar = 0.8 / n_ranks
    x = np.arange(len(methods))
    for letter, ax, q in zip("abcdefghij", axes, questions, strict=False):
        counts = rankings.counts.get(q, {})
        for r in range(n_ranks):
            heights = [counts.get(m, [0] * n_ranks)[r] for m in methods]
            ax.bar(
                x - 0.4 + bar * (r + 0.5),
                heights,
                bar * 0.92,
                color=colors[r],
                label=f"{_ORDINALS.get(r + 1, f'{r + 1}th')} choice",
                zorder=2,
            )
        n = rankings.n_subjects.get(q, 0)
        ax.set_ylim(0, max(n, 1) + 0.5)
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel("subjects")
        ax.set_title(f"({letter}) {QUESTION_TITLES.get(q, q)} (n = {n})", loc="left")
        ax.grid(axis="y", color="0.9", zorder=0)
        ax.set_axisbelow(True)
        ax.set_xticks(x, methods)
        ax.tick_params(labelbottom=True)
    axes[-1].set_xlabel("method")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", frameon=False, title="rank")
    return fig


def exit_figure(
    paths: Mapping[tuple[str, str], Sequence[np.ndarray]],
    worlds: Mapping[str, World | None],
    methods: Sequence[str],
    *,
    half_width: float = 2.5,
    panel_width: float = 3.2,
    color_order: Sequence[str] | None = None,
) -> Figure:
    """Close-ups of the hallway exit: every trial's path under each of ``methods``.

    One panel per world with a known World, centred on the exit segment's midpoint,
    ``half_width`` [m] each way; the methods' paths overlaid in their colours. This
    is where the paper saw the overshoot of the last target (§IV) and where a
    rate-limited scale should make a difference.

    Parameters
    ----------
    paths : mapping of (world, method) to sequence of array_like, shape (N, 2)
        Each trial's positions [m].
    worlds : mapping of str to World or None
        The panels, in order; worlds that are None are skipped.
    methods : sequence of str
        The methods whose paths are drawn.
    half_width : float
        Half the side of each close-up [m].
    panel_width : float
        Width of one panel [inch].
    color_order : sequence of str, optional
        The study's methods, so that spare colours (:func:`method_color`) match the
        other figures; default ``methods``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    _matplotlib()
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from vsrc.sim.graphics import draw_world

    palette = list(methods if color_order is None else color_order)
    names = [n for n, w in worlds.items() if w is not None]
    fig = Figure(figsize=(panel_width * max(len(names), 1), panel_width + 0.9),
                 layout="constrained")  # fmt: skip
    axes = fig.subplots(1, max(len(names), 1), squeeze=False)[0]
    for ax, name in zip(axes, names, strict=False):
        world = worlds[name]
        draw_world(ax, world)
        mid = world.exit.mean(axis=0)
        for method in methods:
            trials = [np.asarray(xy, dtype=float) for xy in paths.get((name, method), ())]
            trials = [xy for xy in trials if xy.ndim == 2 and len(xy)]
            ax.add_collection(
                LineCollection(
                    trials,
                    colors=method_color(method, palette),
                    linewidths=0.7,
                    alpha=0.45,
                    zorder=2.5,
                ),  # fmt: skip
                autolim=False,
            )
        ax.set_xlim(mid[0] - half_width, mid[0] + half_width)
        ax.set_ylim(mid[1] - half_width, mid[1] + half_width)
        ax.set_aspect("equal")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("x [m]", fontsize=8)
        ax.set_ylabel("y [m]", fontsize=8)
        ax.tick_params(labelsize=7)
    handles = [Line2D([], [], color=method_color(m, palette), lw=1.5, label=m) for m in methods]
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), frameon=False,
               title="trial paths at the hallway exit; last target in red")  # fmt: skip
    return fig


def _profile_band(ax: Axes, x: np.ndarray, mid, lo, hi, color: str, label: str, ls: str) -> None:
    """One method's median line and its inter-quartile band on ``ax``."""
    ax.fill_between(x, lo, hi, color=color, alpha=0.18, lw=0, zorder=2)
    ax.plot(x, mid, color=color, lw=1.6, ls=ls, marker="o", ms=2.8, label=label, zorder=3)


def _mark_off_scale(ax: Axes, x: np.ndarray, y: np.ndarray, top: float, color: str) -> bool:
    """Triangles at the top edge where ``y`` is above ``top``; True if any."""
    above = np.isfinite(y) & (y > top)
    if above.any():
        ax.scatter(x[above], np.full(above.sum(), top), marker="^", s=22, color=color,
                   clip_on=False, zorder=4, gid="off-scale")  # fmt: skip
    return bool(above.any())


def _sigma_top(profiles: Sequence[ExitProfile], cap: float = 1.6) -> float:
    """1.05, raised to show every median σ up to ``cap`` (σ is ≤ 1 for every law but
    may exceed it in logs from elsewhere, e.g. a law the analysis does not know)."""
    medians = [p.sigma_median[np.isfinite(p.sigma_median)] for p in profiles]
    high = max((float(m.max()) for m in medians if m.size), default=0.0)
    return float(np.clip(1.05 * high, 1.05, cap))


def exit_profile_figure(
    profiles_by_method: Mapping[str, ExitProfile],
    methods: Sequence[str],
    *,
    target_spans: Sequence[tuple[float, float]] = (),
    sigma_top: float | None = None,
    width: float = 8.5,
) -> Figure:
    """The risk scale, the speed and the stick against distance past the hallway exit.

    Per method, in three panels sharing the x axis ``s`` (distance past the exit
    along ``ê``, the direction from the exit's midpoint to the last target [m]): on
    top the risk
    scale ``σ = |V| / |V_0|`` [1] (the commanded speed as a share of the same law's
    without risk, :func:`vsrc.analysis.exitprofile.risk_scale`), then the robot's
    speed [m/s], then the operator's stick deflection ``|P|`` [1] (the last panel
    only when the profiles have it). For each method: the median over the pooled
    ticks of every trial's last leg (line; dashed for the rate-limited ``-RL``
    methods) and the inter-quartile range (band). A dashed vertical line marks the
    exit (``s = 0``), a red span each world's last target (centre ± radius), a dotted
    line σ = 1 (no risk scaling: C and H) and, on the stick panel, the stick's stop
    along one axis. A jump of σ at 0 is what a rate limiter removes; a flat σ ≈ 1
    means there is no jump to limit. A median above the σ axis is marked by a
    triangle on its top edge.

    Parameters
    ----------
    profiles_by_method : mapping of str to ExitProfile
        From :func:`vsrc.analysis.exitprofile.binned_profile`, by method.
    methods : sequence of str
        The methods to draw, in order (missing ones are skipped); also fixes the
        spare colours (:func:`method_color`).
    target_spans : sequence of (float, float)
        Where last targets lie along ``s`` [m]
        (:func:`vsrc.analysis.exitprofile.target_span`); equal spans are drawn once,
        none when empty.
    sigma_top : float, optional
        Upper limit of the σ axis [1]; default 1.05, raised up to 1.6 to show
        medians above 1.
    width : float
        Figure width [inch].

    Returns
    -------
    matplotlib.figure.Figure
    """
    _matplotlib()
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    from vsrc.sim.graphics import TARGET_COLOR

    drawn = [m for m in methods if m in profiles_by_method]
    with_stick = any(np.isfinite(profiles_by_method[m].stick_median).any() for m in drawn)
    fig = Figure(figsize=(width, (0.95 if with_stick else 0.68) * width), layout="constrained")
    ratios = [1.15, 1, 0.8] if with_stick else [1.15, 1]
    axes = fig.subplots(len(ratios), 1, sharex=True, gridspec_kw={"height_ratios": ratios})
    ax_sigma, ax_speed = axes[0], axes[1]
    ax_stick = axes[2] if with_stick else None
    if sigma_top is None:
        sigma_top = _sigma_top([profiles_by_method[m] for m in drawn])
    off_scale = False
    speed_top = 0.0
    for m in drawn:
        p = profiles_by_method[m]
        color = method_color(m, methods)
        ls = "--" if m.endswith("-RL") else "-"
        label = f"{m} ({p.trials} trial{'' if p.trials == 1 else 's'})"
        _profile_band(ax_sigma, p.s, p.sigma_median, p.sigma_q1,
                      np.minimum(p.sigma_q3, sigma_top), color, label, ls)  # fmt: skip
        off_scale |= _mark_off_scale(ax_sigma, p.s, p.sigma_median, sigma_top, color)
        _profile_band(ax_speed, p.s, p.speed_median, p.speed_q1, p.speed_q3, color, label, ls)
        if np.isfinite(p.speed_q3).any():
            speed_top = max(speed_top, float(np.nanmax(p.speed_q3)))
        if ax_stick is not None:
            _profile_band(ax_stick, p.s, p.stick_median, p.stick_q1, p.stick_q3, color, label, ls)
    spans = sorted({(round(lo, 3), round(hi, 3)) for lo, hi in target_spans})
    for ax in axes:
        for lo, hi in spans:
            ax.axvspan(lo, hi, color=TARGET_COLOR, alpha=0.12, lw=0, zorder=1, gid="target")
        ax.axvline(0.0, color="0.25", ls="--", lw=1.0, zorder=1.5, gid="exit")
        ax.grid(color="0.92", zorder=0)
        ax.set_axisbelow(True)
    ax_sigma.axhline(1.0, color="0.45", ls=":", lw=0.9, zorder=1.5)
    ax_sigma.text(0.0, 0.02, " exit", transform=ax_sigma.get_xaxis_transform(), ha="left",
                  va="bottom", fontsize=8, color="0.25")  # fmt: skip
    if drawn:
        edges = profiles_by_method[drawn[0]].edges
        ax_speed.set_xlim(float(edges[0]), float(edges[-1]))
    ax_sigma.set_ylim(0.0, sigma_top)
    ax_sigma.set_ylabel("risk scale σ = |V| / |V_0| [1]")
    ax_sigma.set_title(("Scale, speed and stick" if with_stick else "Scale and speed")
                       + " on the last leg (median; band: quartiles)",
                       loc="left", fontsize=10)  # fmt: skip
    ax_speed.set_ylim(0.0, speed_top * 1.08 if speed_top > 0 else 1.0)
    ax_speed.set_ylabel("speed [m/s]")
    if ax_stick is not None:
        ax_stick.set_ylim(0.0, 1.5)
        ax_stick.axhline(1.0, color="0.45", ls=":", lw=0.9, zorder=1.5)
        ax_stick.set_ylabel("stick |P| [1]")
    axes[-1].set_xlabel("distance past the hallway exit [m]")
    handles, labels = ax_sigma.get_legend_handles_labels()
    if spans:
        handles.append(Patch(color=TARGET_COLOR, alpha=0.25, label="last target"))
    if off_scale:
        handles.append(ax_sigma.scatter([], [], marker="^", s=22, color="0.3",
                                        label=f"median above {sigma_top:.2f}"))  # fmt: skip
    fig.legend(handles=handles, loc="outside right upper", frameon=False, title="method",
               fontsize=8, title_fontsize=9)  # fmt: skip
    return fig


# --- the report's figures ----------------------------------------------------------------

FIGURE_FORMATS: tuple[str, ...] = ("png", "svg", "pdf")
"""The formats :func:`report_figure_files` writes each figure in: PNG for the page and
for slides, SVG and PDF (vector) for a paper."""

_VECTOR_RC = {
    "svg.hashsalt": "vsrc",  # the same ids on every run: the same file for the same study
    "svg.fonttype": "path",  # text as outlines: looks the same without the fonts
    "pdf.fonttype": 42,  # TrueType, not Type 3: what IEEE PDF eXpress and arXiv accept
}
_NO_DATE = {"png": None, "svg": {"Date": None}, "pdf": {"CreationDate": None}}


def figure_bytes(
    fig: Figure, formats: Sequence[str] = FIGURE_FORMATS, *, dpi: int = 150
) -> dict[str, bytes]:
    """One figure saved in each of ``formats``, the same bytes for the same figure.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    formats : sequence of {"png", "svg", "pdf"}
    dpi : int
        Resolution of the PNG (and of anything rasterised in the vector files).

    Returns
    -------
    dict of str to bytes
        By format. No creation date is written, SVG ids are salted with a constant
        and PDF fonts are embedded as TrueType (Type 42).
    """
    mpl = _matplotlib()
    unknown = [f for f in formats if f not in _NO_DATE]
    if unknown:
        raise ValueError(f"formats: unknown {unknown}; known: {', '.join(_NO_DATE)}")
    out = {}
    with mpl.rc_context(_VECTOR_RC):
        for fmt in formats:
            buf = io.BytesIO()
            fig.savefig(buf, format=fmt, dpi=dpi, metadata=_NO_DATE[fmt])
            out[fmt] = buf.getvalue()
    return out


def report_figure_files(
    stats: StudyStats,
    paths: Mapping[tuple[str, str], Sequence[np.ndarray]],
    worlds: Mapping[str, World | None],
    profiles: Mapping[str, ExitProfile],
    *,
    target_spans: Sequence[tuple[float, float]] = (),
    dpi: int = 150,
    formats: Sequence[str] = FIGURE_FORMATS,
) -> dict[str, dict[str, bytes]]:
    """Every figure of a study's report in each of ``formats``, in the report's order.

    Parameters
    ----------
    stats : StudyStats
    paths : mapping of (world, method) to sequence of ndarray, shape (N, 2)
        Each trial's positions [m] (:attr:`vsrc.analysis.reading.TrialLogs.paths`).
    worlds : mapping of str to World or None
        From :func:`vsrc.analysis.reading.load_worlds`, keyed by the name the figures
        show; worlds with a path are drawn.
    profiles : mapping of str to ExitProfile
        By method (:func:`vsrc.analysis.exitprofile.exit_profiles`).
    target_spans : sequence of (float, float)
        Where the last targets lie past the exit [m] (:func:`exit_profile_figure`).
    dpi : int
        Resolution of the PNG figures.
    formats : sequence of str
        Of :data:`FIGURE_FORMATS` (:func:`figure_bytes`).

    Returns
    -------
    dict of str to dict of str to bytes
        ``{name: {format: data}}``: ``metrics`` always; ``trajectories`` when there are
        paths, ``exit`` when there are paths and an (X, X-RL) pair, ``exit_profile``
        when there are profiles, ``tlx`` and ``rankings`` when the study has them.
    """
    from vsrc.analysis.stats import rate_limited_pairs

    drawn = {w: world for w, world in worlds.items() if any(k[0] == w for k in paths)}
    pairs = rate_limited_pairs(stats.methods)
    makers: dict[str, Callable[[], Figure]] = {"metrics": lambda: metrics_figure(stats)}
    if paths:
        makers["trajectories"] = lambda: trajectories_figure(paths, drawn, stats.methods)
    if paths and pairs:
        shown = [m for pair in pairs for m in pair]
        makers["exit"] = lambda: exit_figure(paths, drawn, shown, color_order=stats.methods)
    if profiles:
        makers["exit_profile"] = lambda: exit_profile_figure(
            profiles, stats.methods, target_spans=target_spans
        )
    tlx, rankings = stats.tlx, stats.rankings
    if tlx is not None:
        makers["tlx"] = lambda: tlx_figure(tlx)
    if rankings is not None:
        makers["rankings"] = lambda: rankings_figure(rankings)
    return {name: figure_bytes(make(), formats, dpi=dpi) for name, make in makers.items()}


def report_figures(
    stats: StudyStats,
    paths: Mapping[tuple[str, str], Sequence[np.ndarray]],
    worlds: Mapping[str, World | None],
    profiles: Mapping[str, ExitProfile],
    *,
    target_spans: Sequence[tuple[float, float]] = (),
    dpi: int = 150,
) -> dict[str, bytes]:
    """Every figure of a study's report, as PNG data, in the report's order.

    :func:`report_figure_files` with ``formats=("png",)``, by name: ``{name: png}``.
    """
    files = report_figure_files(
        stats, paths, worlds, profiles, target_spans=target_spans, dpi=dpi, formats=("png",)
    )
    return {name: data["png"] for name, data in files.items()}
