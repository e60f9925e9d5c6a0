"""Study figures: what a reader sees (panels, labels, units, brackets), and no pyplot."""

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from tests.analysis.test_stats import trials_frame
from vsrc.analysis.stats import METRICS, ranking_summary, study_stats, tlx_summary
from vsrc.sim.world import load_world

matplotlib = pytest.importorskip("matplotlib")
pytest.importorskip("pingouin")

from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from vsrc.analysis import figures as fg  # noqa: E402

METHODS = ("C", "H", "R1", "R2", "R3")


@pytest.fixture(scope="module")
def stats():
    return study_stats(trials_frame(n_subjects=6, seed=3))


def _brackets(ax):
    return [line for line in ax.lines if line.get_gid() == "bracket"]


def test_metrics_figure_has_four_labelled_panels_with_units(stats):
    fig = fg.metrics_figure(stats)
    assert isinstance(fig, Figure)
    axes = fig.axes
    assert [ax.get_title() for ax in axes] == [
        "(a) trial time",
        "(b) total distance",
        "(c) collision time",
        "(d) overshoot distance",
    ]
    units = [ax.get_ylabel().rsplit(" ", 1)[-1] for ax in axes]
    assert units == ["[s]", "[m]", "[s]", "[m]"]
    assert "T_\\mathrm{trial}" in axes[0].get_ylabel()
    for ax in axes:
        assert [t.get_text() for t in ax.get_xticklabels()] == list(METHODS)


def test_each_subject_mean_is_a_point(stats):
    fig = fg.metrics_figure(stats)
    means = stats.subject_means
    for ax, metric in zip(fig.axes, METRICS, strict=True):
        points = np.vstack([c.get_offsets() for c in ax.collections])
        assert len(points) == len(means)
        assert sorted(points[:, 1]) == pytest.approx(sorted(means[metric]))
        # jitter stays inside each method's box column
        assert np.all(np.abs(points[:, 0] - np.round(points[:, 0])) < 0.2)


def test_brackets_mark_exactly_the_significant_pairs(stats):
    fig = fg.metrics_figure(stats)
    for ax, metric in zip(fig.axes, METRICS, strict=True):
        expected = fg.significance_brackets(stats, metric)
        assert len(_brackets(ax)) == len(expected)
        texts = [t.get_text() for t in ax.texts if t.get_gid() == "bracket"]
        assert texts == [fg.stars(p) for _, _, p in expected]
    # the design has R1 far slower than everything: R1's four pairs are bracketed
    pairs = {(a, b) for a, b, _ in fg.significance_brackets(stats, "t_trial")}
    assert {("C", "R1"), ("H", "R1"), ("R1", "R2"), ("R1", "R3")} <= pairs
    # the overshoot panel brackets R methods only
    assert all(
        a.startswith("R") and b.startswith("R")
        for a, b, _ in fg.significance_brackets(stats, "d_overshoot")
    )


def test_brackets_sit_above_their_data_without_overlap_and_inside_the_axes(stats):
    fig = fg.metrics_figure(stats)
    means = stats.subject_means
    for ax, metric in zip(fig.axes, METRICS, strict=True):
        lo, hi = ax.get_ylim()
        boxes = []
        for line in _brackets(ax):
            x, y = line.get_xdata(), line.get_ydata()
            x0, x1, top = min(x), max(x), max(y)
            spanned = [m for i, m in enumerate(METHODS) if x0 - 0.5 < i < x1 + 0.5]
            data_top = means.loc[means["method"].isin(spanned), metric].max()
            assert min(y) > data_top
            assert top < hi
            boxes.append((x0, x1, min(y), top))
        for i, a in enumerate(boxes):
            for b in boxes[i + 1 :]:
                if a[0] <= b[1] and b[0] <= a[1]:  # overlapping in x: apart in y
                    assert a[3] < b[2] or b[3] < a[2]


def test_stacking_puts_short_brackets_low_and_neighbours_side_by_side():
    tops = np.zeros(3)
    heights = fg._stack([(0, 2), (0, 1), (1, 2)], tops, gap=1.0, step=1.0)
    assert heights == [2.0, 1.0, 1.0]


def test_metrics_figure_copes_with_degenerate_data():
    """One subject, a method without data and an all-zero metric still draw."""
    trials = trials_frame(n_subjects=1, methods=("C", "R1", "R3"))
    trials["t_collision"] = 0.0
    stats = study_stats(trials)
    fig = fg.metrics_figure(stats)
    assert all(not _brackets(ax) for ax in fig.axes)
    lo, hi = fig.axes[2].get_ylim()
    assert lo < 0 < hi
    fig.savefig(__import__("io").BytesIO(), format="png", dpi=40)


def test_trajectories_figure_is_a_world_by_method_grid():
    worlds = {w: load_world(w) for w in ("hallway-1", "hallway-2")}
    rng = np.random.default_rng(0)
    paths = {
        (w, m): [worlds[w].route + rng.normal(0, 0.05, (1, 2)) for _ in range(1 + i)]
        for w in worlds
        for i, m in enumerate(METHODS)
    }
    paths[("hallway-2", "R3")] = []
    fig = fg.trajectories_figure(paths, worlds, METHODS)
    axes = np.array(fig.axes).reshape(2, 5)
    assert [ax.get_title(loc="center") for ax in axes[0]] == list(METHODS)
    assert [ax.get_ylabel().splitlines()[0] for ax in axes[:, 0]] == list(worlds)
    assert all(ax.get_xlabel() == "x [m]" for ax in axes[-1])
    for r, w in enumerate(worlds):
        for c, m in enumerate(METHODS):
            ax = axes[r, c]
            (lines,) = [x for x in ax.collections if x.get_gid() == "paths"]
            assert isinstance(lines, LineCollection)
            assert len(lines.get_segments()) == len(paths[(w, m)])
            assert ax.get_title(loc="right") == f"{len(paths[(w, m)])} trials"
            assert lines.get_alpha() < 1 and lines.get_linewidth()[0] < 1
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "walls" in legend and "trial paths (one line each)" in legend


def test_trajectory_panels_show_the_flown_part_of_each_world_large():
    """Each row is cropped to the start, targets, exit, route and paths plus 1 m, inside
    the walls: for hallway-1 (walls 0–25 × 0–10 m) that is about x 1–19, y 2–8 m."""
    world = load_world("hallway-1")
    path = world.route + np.array([0.0, -0.6])  # a path below the route: in view too
    fig = fg.trajectories_figure({("hallway-1", "C"): [path]}, {"hallway-1": world}, ["C"])
    (ax,) = fig.axes
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    points = np.vstack([world.route, path, world.exit, [t.center for t in world.targets]])
    assert x0 < points[:, 0].min() - 0.9 and x1 > points[:, 0].max() + 0.9
    assert y0 < points[:, 1].min() - 0.9 and y1 > points[:, 1].max() + 0.9
    assert x0 >= -0.6 and x1 <= 20.0 and y1 <= 9.0  # the empty room right of x = 19 is out
    assert fig.get_figwidth() >= 4.4  # a panel of 4.4 in: the hallway legible in the PDF


def test_figure_bytes_are_png_svg_and_pdf_and_the_same_each_time():
    stats = study_stats(trials_frame(n_subjects=4, seed=1))
    fig = fg.metrics_figure(stats)
    a, b = fg.figure_bytes(fig), fg.figure_bytes(fg.metrics_figure(stats))
    assert list(a) == list(fg.FIGURE_FORMATS) == ["png", "svg", "pdf"]
    assert a == b  # no dates, salted ids: the same study's report is the same to the byte
    assert a["png"][:8] == b"\x89PNG\r\n\x1a\n" and a["pdf"][:5] == b"%PDF-"
    import xml.etree.ElementTree as ET

    assert ET.fromstring(a["svg"]).tag.endswith("svg")
    assert b"/Type3" not in a["pdf"] and b"/CIDFontType2" in a["pdf"]  # TrueType, embedded
    assert b"CreationDate" not in a["pdf"] and b"<dc:date>" not in a["svg"]
    with pytest.raises(ValueError, match="unknown"):
        fg.figure_bytes(fig, ["gif"])


def test_trajectories_without_a_world_still_show_the_paths():
    paths = {("mystery", "C"): [np.array([[0.0, 0.0], [1.0, 2.0]])]}
    fig = fg.trajectories_figure(paths, {"mystery": None}, ["C"])
    (ax,) = fig.axes
    x0, x1 = ax.get_xlim()
    assert x0 <= 0.0 and x1 >= 1.0


def _tlx_frame(methods=("C", "H", "R3"), n=4):
    rng = np.random.default_rng(1)
    scales = ("mental", "physical", "temporal", "performance", "effort", "frustration")
    return pd.DataFrame(
        [
            {
                "subject": s,
                "block": 1,
                "method": m,
                **{k: 5 * int(rng.integers(21)) for k in scales},
            }
            for s in range(1, n + 1)
            for m in methods
        ]
    )


def test_tlx_figure_shows_six_subscales_and_raw_tlx_per_method():
    tlx = tlx_summary(_tlx_frame())
    fig = fg.tlx_figure(tlx)
    (ax,) = fig.axes
    labels = [t.get_text() for t in ax.get_xticklabels()]
    assert len(labels) == 7 and labels[-1] == "raw TLX"
    bars = [p for p in ax.patches if isinstance(p, Rectangle)]
    assert len(bars) == 7 * 3
    heights = [b.get_height() for b in bars[:7]]  # method C's bars come first
    assert heights == pytest.approx([tlx.means["C"][s] for s in tlx.scales])
    assert ax.get_ylim()[0] == 0 and ax.get_ylim()[1] >= 100
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["C (n = 4)", "H (n = 4)", "R3 (n = 4)"]


def test_rankings_figure_has_three_panels_of_rank_counts():
    rows = []
    rng = np.random.default_rng(2)
    for s in range(1, 6):
        for q in ("favorite", "complex", "quick"):
            for r, m in enumerate(rng.permutation(list(METHODS)), start=1):
                rows.append({"subject": s, "question": q, "method": m, "rank": r})
    rk = ranking_summary(pd.DataFrame(rows), METHODS)
    fig = fg.rankings_figure(rk)
    assert [ax.get_title(loc="left") for ax in fig.axes] == [
        "(a) favourite method (n = 5)",
        "(b) method for a more complicated task (n = 5)",
        "(c) method to finish a task quickly (n = 5)",
    ]
    for ax, q in zip(fig.axes, rk.questions, strict=True):
        bars = [p for p in ax.patches if isinstance(p, Rectangle)]
        assert len(bars) == 25
        first_choice = [b.get_height() for b in bars[:5]]  # rank 1 over the methods
        assert first_choice == [rk.counts[q][m][0] for m in METHODS]
        assert ax.get_ylabel() == "subjects"
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[:3] == ["1st choice", "2nd choice", "3rd choice"]


PROFILE_METHODS = ("C", "H", "R1", "R1-RL")


def _profiles():
    """Binned exit profiles by hand: σ of C 2 (above the axis), H 1, R1 0.3 then 1 past
    the exit, R1-RL a ramp; speed 1 m/s for all."""
    from vsrc.analysis.exitprofile import binned_profile

    s = np.linspace(-2.9, 1.4, 200)
    sigma = {"C": np.full_like(s, 2.0), "H": np.ones_like(s), "R1": np.where(s < 0, 0.3, 1.0),
             "R1-RL": np.clip(0.3 + 0.5 * s, 0.3, 1.0)}  # fmt: skip
    return {
        m: binned_profile([pd.DataFrame({"s": s, "sigma": v, "speed": np.ones_like(s)})])
        for m, v in sigma.items()
    }


def test_exit_profile_figure_has_two_labelled_panels_and_marks_the_exit_and_target():
    """σ on top (0 to at least 1.05), speed below, a shared x axis in metres past the exit;
    one median line per method (dashed for -RL), the exit at 0, the target span, a legend
    outside the axes, and triangles on the top edge for medians above the σ axis."""
    fig = fg.exit_profile_figure(_profiles(), PROFILE_METHODS, target_spans=[(0.8, 1.2)] * 2)
    top, bottom = fig.axes
    assert top.get_ylabel() == "risk scale σ = |V| / |V_0| [1]"
    assert bottom.get_ylabel() == "speed [m/s]"
    assert bottom.get_xlabel() == "distance past the hallway exit [m]"
    assert top.get_ylim()[0] == 0.0 and 1.05 <= top.get_ylim()[1] <= 1.6
    assert bottom.get_xlim() == pytest.approx((-3.0, 1.5))
    lines = [
        ln for ln in top.lines if ln.get_label() in {f"{m} (1 trial)" for m in PROFILE_METHODS}
    ]
    assert [ln.get_color() for ln in lines] == [fg.method_color(m, PROFILE_METHODS)
                                               for m in PROFILE_METHODS]  # fmt: skip
    assert [ln.get_linestyle() for ln in lines] == ["-", "-", "-", "--"]
    for ax in (top, bottom):
        exits = [ln for ln in ax.lines if ln.get_gid() == "exit"]
        assert len(exits) == 1 and exits[0].get_xdata()[0] == 0.0
        assert len([p for p in ax.patches if p.get_gid() == "target"]) == 1  # equal spans once
    assert any(t.get_text().strip() == "exit" for t in top.texts)
    off = [c for c in top.collections if c.get_gid() == "off-scale"]
    assert len(off) == 1 and np.allclose(off[0].get_offsets()[:, 1], top.get_ylim()[1])
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[:4] == [f"{m} (1 trial)" for m in PROFILE_METHODS]
    assert "last target" in legend and any(text.startswith("median above") for text in legend)


def test_exit_profile_figure_adds_the_stick_panel_when_the_profiles_have_it():
    """With a stick column: a third panel, |P| from 0 to 1.5 with the stop at 1 dotted, one
    median line per method, the x label moved to it; without one (above): two panels."""
    from vsrc.analysis.exitprofile import binned_profile

    s = np.linspace(-2.9, 1.4, 200)
    frame = pd.DataFrame({"s": s, "sigma": 1.0, "speed": 1.0, "stick": np.where(s < 0, 1.0, 0.3)})
    fig = fg.exit_profile_figure({"R1": binned_profile([frame])}, ["R1"], target_spans=[(0.8, 1.2)])
    top, middle, bottom = fig.axes
    assert bottom.get_ylabel() == "stick |P| [1]" and bottom.get_ylim() == (0.0, 1.5)
    assert bottom.get_xlabel() == "distance past the hallway exit [m]" and not middle.get_xlabel()
    medians = [ln for ln in bottom.lines if ln.get_label() == "R1 (1 trial)"]
    assert len(medians) == 1
    assert np.nanmax(medians[0].get_ydata()) == pytest.approx(1.0)
    assert np.nanmin(medians[0].get_ydata()) == pytest.approx(0.3)
    assert any(ln.get_ydata()[0] == 1.0 and ln.get_linestyle() == ":" for ln in bottom.lines)
    assert len([ln for ln in bottom.lines if ln.get_gid() == "exit"]) == 1
    assert top.get_title(loc="left").startswith("Scale, speed and stick")


def test_exit_profile_figure_keeps_sigma_to_1_05_when_no_median_exceeds_it():
    profiles = _profiles()
    del profiles["C"]
    fig = fg.exit_profile_figure(profiles, PROFILE_METHODS)
    assert fig.axes[0].get_ylim() == (0.0, 1.05)
    assert not [p for p in fig.axes[0].patches if p.get_gid() == "target"]  # no span given


def test_nothing_is_clipped_at_the_figure_edge(stats):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    rankings = pd.DataFrame(
        [{"subject": 1, "question": "quick", "method": m, "rank": r} for r, m in enumerate("CH", 1)]
    )
    world = load_world("hallway-3")
    figs = [
        fg.metrics_figure(stats),
        fg.tlx_figure(tlx_summary(_tlx_frame())),
        fg.rankings_figure(ranking_summary(rankings)),
        fg.trajectories_figure({("hallway-3", "C"): [world.route]}, {"hallway-3": world}, "CH"),
        fg.exit_profile_figure(_profiles(), PROFILE_METHODS, target_spans=[(0.8, 1.2)]),
    ]
    for fig in figs:
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        renderer = canvas.get_renderer()
        box = fig.bbox
        for ax in [*fig.axes, *fig.legends]:
            tight = ax.get_tightbbox(renderer)
            assert tight.x0 >= box.x0 - 1 and tight.x1 <= box.x1 + 1
            assert tight.y0 >= box.y0 - 1 and tight.y1 <= box.y1 + 1


@pytest.mark.slow
def test_figures_leave_no_pyplot_state_and_import_matplotlib_lazily():
    code = """
import sys
import vsrc.analysis.figures as fg
assert "matplotlib" not in sys.modules, "imported matplotlib eagerly"
from tests.analysis.test_stats import trials_frame
from vsrc.analysis.stats import study_stats
stats = study_stats(trials_frame(n_subjects=3))  # pingouin itself imports pyplot
fig = fg.metrics_figure(stats)
from matplotlib import pyplot
assert pyplot.get_fignums() == [], "figure registered with pyplot"
assert fig.canvas.manager is None, "figure has a pyplot window manager"
print("ok")
"""
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=_repo_root()
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def _repo_root():
    from pathlib import Path

    return Path(__file__).resolve().parents[2]


def test_doctests_of_the_figures_module_run():
    import doctest

    assert doctest.testmod(fg, raise_on_error=False).failed == 0
