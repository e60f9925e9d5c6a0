"""Drawing a situation (vsrc.core.graphics): it draws, says what it shows, stays lazy."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

pytest.importorskip("matplotlib")

from matplotlib.figure import Figure  # noqa: E402
from matplotlib.offsetbox import AnchoredOffsetbox  # noqa: E402

import vsrc  # noqa: E402
from vsrc.core.graphics import capsule_outline, draw_field, field_figure  # noqa: E402

# docs/method.md §5.3 "hallway": walls y = ±0.5, x = -1 … 3 step 0.25.
HALLWAY_Q = np.array([(-1 + 0.25 * k, y) for y in (-0.5, 0.5) for k in range(17)])
HALLWAY = ((0.8, 0.3), (0.0, -0.1), (2.0, 0.0), HALLWAY_Q)
WALL_AHEAD = ((1.0, 0.0), (0.0, 0.0), (3.0, 0.0), [(1.2, 0), (1.2, 0.6), (0, -0.45)])


def render(fig: Figure) -> bytes:
    """Draw the whole figure (catches errors that only appear at draw time)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=40)
    return buffer.getvalue()


def frame_keys(ax) -> list:
    return [a for a in ax.artists if isinstance(a, AnchoredOffsetbox)]


@pytest.mark.parametrize("method", vsrc.METHODS)
def test_every_method_draws_the_hallway_case(method):
    fig = field_figure(method, *HALLWAY)
    assert render(fig).startswith(b"\x89PNG")


@pytest.mark.slow
@pytest.mark.parametrize(
    "situation",
    [
        ((0.8, 0.3), (0, -0.1), (0, 0), HALLWAY_Q),  # zero velocity: the region is a disk
        ((0, 0), (0, -0.1), (2, 0), HALLWAY_Q),  # zero stick: zero command
        ((0, 0), (0, 0), (0, 0), HALLWAY_Q),  # both zero: no arrows at all
        ((1, 0.5), (0, 0), (1, 1), None),  # no obstacles
        ((1, 0.5), (0, 0), (1, 1), np.zeros((0, 2))),  # an empty map
        ((-0.6, 0.2), (0, 0), (0, 0), [(0.3, 0), (0.3, 0.3)]),  # docs/method.md §5.3 "backing away"
        ((0.5, 0.5), (0, 0), (0, 0), [(0, 0)]),  # a point at the robot's centre
    ],
    ids=[
        "zero-velocity",
        "zero-stick",
        "all-zero",
        "no-obstacles",
        "empty-map",
        "backing",
        "inside",
    ],
)
def test_degenerate_situations_draw_without_error_for_every_method(situation):
    fig = Figure(figsize=(25, 7), layout="constrained")
    for method, ax in zip(vsrc.METHODS, fig.subplots(1, len(vsrc.METHODS)), strict=True):
        draw_field(ax, method, *situation)
    render(fig)


def test_a_dense_map_draws():
    xs = np.linspace(-1, 3, 4001)
    q = np.vstack([np.column_stack([xs, np.full_like(xs, y)]) for y in (-0.5, 0.5)])
    render(field_figure("R3", (0.8, 0.3), (0, -0.1), (2, 0), q))


def test_draw_field_returns_the_librarys_command():
    fig = Figure()
    cmd = draw_field(fig.add_subplot(), "R3", *HALLWAY)
    ref = vsrc.evaluate("R3", *HALLWAY)
    assert np.array_equal(cmd.velocity, ref.velocity)
    assert cmd.risk == ref.risk


def test_figure_has_labelled_axes_equal_aspect_and_a_titled_command():
    fig = field_figure("R3", *HALLWAY)
    (ax,) = fig.axes
    (cax,) = ax.child_axes  # the colorbar is an inset, exactly as tall as the axes
    assert ax.get_xlabel() == "x [m]"
    assert ax.get_ylabel() == "y [m]"
    assert cax.get_ylabel() == "point risk C(q)"
    assert ax.get_aspect() == 1.0
    title = ax.get_title()
    assert title.startswith("R3 ")
    assert "(4.000, 0.261) m/s" in title  # docs/method.md §5.3 hallway, R3


def test_points_are_coloured_by_their_risk_on_a_zero_to_one_scale():
    fig = field_figure("R1", *HALLWAY)
    ax = fig.axes[0]
    points = next(c for c in ax.collections if c.get_label() == "obstacle points $q$")
    risk = vsrc.critical_region(HALLWAY[1], HALLWAY[2]).risk(HALLWAY_Q)
    assert np.allclose(points.get_array(), risk)
    assert points.norm.vmin == 0.0 and points.norm.vmax == 1.0


def test_the_view_holds_the_whole_field_band_and_every_nearby_point():
    fig = field_figure("R3", *HALLWAY)
    ax = fig.axes[0]
    region = vsrc.critical_region(HALLWAY[1], HALLWAY[2])
    reach = region.radius + region.field_width
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 < region.start[0] - reach and x1 > region.end[0] + reach
    assert y0 < region.start[1] - reach and y1 > region.end[1] + reach
    assert x1 > HALLWAY_Q[:, 0].max()


def test_legend_lies_outside_the_axes_so_it_hides_no_data():
    fig = field_figure("R3", *HALLWAY)
    fig.draw_without_rendering()
    ax = fig.axes[0]
    legend = ax.get_legend().get_window_extent()
    box = ax.get_window_extent()
    assert legend.y1 < box.y0
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("critical region" in t for t in labels)
    assert any("riskiest point" in t for t in labels)
    assert any("command of R3" in t for t in labels)
    assert any("command of C" in t for t in labels)


@pytest.mark.slow
def test_everything_drawn_fits_inside_the_figure():
    """No clipped title, legend or colorbar label."""
    for situation in (HALLWAY, WALL_AHEAD, ((0, 0), (0, 0), (0, 0), HALLWAY_Q)):
        fig = field_figure("R3", *situation)
        fig.draw_without_rendering()
        used = fig.get_tightbbox()
        w, h = fig.get_size_inches()
        assert used.x0 >= 0 and used.y0 >= 0
        assert used.x1 <= w + 1e-6 and used.y1 <= h + 1e-6


@pytest.mark.slow
def test_local_frame_key_appears_only_for_r2_and_r3_with_a_riskiest_point():
    for method in vsrc.METHODS:
        ax = field_figure(method, *HALLWAY).axes[0]
        assert len(frame_keys(ax)) == (1 if method in ("R2", "R3") else 0), method
    ax = field_figure("R3", (1, 0), (0, 0), (0, 0), None).axes[0]  # no q*: no frame
    assert frame_keys(ax) == []


def test_zero_arrows_are_named_in_the_legend_but_not_drawn():
    fig = field_figure("R3", (0, 0), (0, 0), (0, 0), None)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert r"$S_c P$ (command of C) = 0" in labels
    assert not any(p.get_label().startswith("$S_c P$") for p in ax.patches)


def test_a_bad_input_is_the_librarys_value_error():
    with pytest.raises(ValueError, match="method must be one of"):
        field_figure("R9", *HALLWAY)
    with pytest.raises(ValueError, match="velocity must be finite"):
        field_figure("R3", (0, 0), (0, 0), (np.nan, 0), None)


def test_field_figure_leaves_pyplot_alone():
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    field_figure("R3", *HALLWAY)
    assert plt.get_fignums() == before


@pytest.mark.parametrize(("start", "end"), [((0, 0), (1, 0.5)), ((1, 2), (1, 2))])
def test_capsule_outline_lies_on_the_capsule_boundary(start, end):
    region = vsrc.core.region.CriticalRegion(
        start=np.asarray(start, float),
        end=np.asarray(end, float),
        radius=0.3,
        braking_distance=0.0,
        field_width=1.0,
    )
    v = capsule_outline(start, end, 0.3, n=50)
    assert v.shape == (100, 2)
    assert np.allclose(region.signed_distance(v), 0.0, atol=1e-12)


def test_vsrc_core_imports_without_matplotlib_and_drawing_says_what_to_install():
    code = textwrap.dedent(
        """
        import sys
        sys.modules["matplotlib"] = None  # as if it were not installed
        import vsrc, vsrc.core, vsrc.core.graphics
        try:
            vsrc.core.graphics.field_figure("R3", (1, 0), (0, 0), (0, 0))
        except ImportError as exc:
            print(exc)
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "pip install 'vsrc[plot]'" in out.stdout


def test_importing_the_drawing_module_does_not_import_matplotlib():
    code = "import sys, vsrc.core.graphics; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
