"""Drawing worlds: what a reader sees on the figure, and the lazy matplotlib import."""

import subprocess
import sys

import numpy as np
import pytest

from vsrc.sim import load_world

matplotlib = pytest.importorskip("matplotlib")

from matplotlib.colors import to_rgba  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from vsrc.sim.graphics import draw_world, world_figure  # noqa: E402

BUILTINS = ("hallway-1", "hallway-2", "hallway-3", "hallway-4")


@pytest.mark.parametrize("name", BUILTINS)
def test_world_figure_renders_a_builtin_to_png(tmp_path, name):
    fig = world_figure(load_world(name), show_route=True)
    path = tmp_path / f"{name}.png"
    fig.savefig(path, dpi=60)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_world_figure_has_title_labels_equal_aspect_and_a_legend():
    world = load_world("hallway-1")
    fig = world_figure(world, show_route=True)
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    assert ax.get_title() == "hallway-1"
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [m]", "y [m]")
    assert ax.get_aspect() == 1.0
    (legend,) = fig.legends
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels == ["walls", "exit", "targets 1–4 (in order)", "start (robot)", "route"]


def test_draw_world_shows_walls_targets_exit_and_start():
    world = load_world("hallway-2")
    fig = Figure()
    ax = fig.add_subplot()
    draw_world(ax, world)
    texts = [t.get_text() for t in ax.texts]
    assert texts.count("exit") == 1
    assert [t for t in texts if t != "exit"] == ["1", "2", "3", "4"]
    circles = [p for p in ax.patches if isinstance(p, Circle)]
    red = [c for c in circles if c.get_facecolor()[:3] == to_rgba("tab:red")[:3]]
    green = [c for c in circles if c.get_facecolor()[:3] == to_rgba("tab:green")[:3]]
    assert [tuple(c.center) for c in red] == [tuple(t.center) for t in world.targets]
    assert [c.radius for c in red] == [0.2] * 4
    assert len(green) == 1 and tuple(green[0].center) == tuple(world.start)
    assert green[0].radius == 0.2  # the robot radius, paper Table I
    walls = [line for line in ax.lines if line.get_color() == "black"]
    assert len(walls) == len(world.walls)
    for line, wall in zip(walls, world.walls, strict=True):
        np.testing.assert_array_equal(np.column_stack(line.get_data()), wall)
    (exit_line,) = [line for line in ax.lines if line.get_label() == "exit"]
    assert exit_line.get_linestyle() == "--"
    assert not [line for line in ax.lines if line.get_label() == "route"]  # off by default


def test_missing_matplotlib_raises_an_import_error_naming_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # makes `import matplotlib` fail
    with pytest.raises(ImportError, match=r"pip install 'vsrc\[plot\]'"):
        world_figure(load_world("hallway-1"))


def test_importing_vsrc_sim_does_not_import_matplotlib():
    code = "import sys, vsrc.sim, vsrc.sim.graphics; assert 'matplotlib' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# --- trajectories ------------------------------------------------------------------

from matplotlib.collections import LineCollection  # noqa: E402

from vsrc.engine.trial import LOG_COLUMNS, run_trial  # noqa: E402
from vsrc.pilots import ReplayPilot  # noqa: E402
from vsrc.sim.graphics import draw_trajectory, trajectory_figure  # noqa: E402


def hand_log(xy, *, contact=None, button=None, target=None, dt=0.01):
    """A trial log with the given positions (velocity from the steps), everything else zero."""
    xy = np.asarray(xy, dtype=float)
    n = len(xy)
    v = np.vstack([[0.0, 0.0], np.diff(xy, axis=0) / dt]) if n else np.zeros((0, 2))
    log = {c: np.zeros(n) for c in LOG_COLUMNS}
    log.update(t=np.arange(n) * dt, x=xy[:, 0], y=xy[:, 1], vx=v[:, 0], vy=v[:, 1])
    log["contact"] = np.zeros(n, bool) if contact is None else np.asarray(contact, bool)
    log["button"] = np.zeros(n, bool) if button is None else np.asarray(button, bool)
    log["target"] = np.zeros(n, np.int64) if target is None else np.asarray(target, np.int64)
    log["status"] = ["ok"] * n
    import pandas as pd

    return pd.DataFrame(log)[list(LOG_COLUMNS)]


@pytest.fixture(scope="module")
def into_wall():
    """C flies hallway-1 2 s straight down through the bottom wall, then 1 s right
    (ghost walls: the figure must show a path that leaves the world)."""
    pilot = ReplayPilot([(0.0, -1.0)] * 200 + [(1.0, 0.0)] * 100)
    return run_trial("hallway-1", "C", pilot, max_time=3.0, walls="ghost")


def legend_labels(fig):
    (legend,) = fig.legends
    return [t.get_text() for t in legend.get_texts()]


def test_trajectory_figure_renders_to_png_with_title_colorbar_and_legend(into_wall, tmp_path):
    fig = trajectory_figure(into_wall.world, into_wall.log, title="C into the wall")
    path = tmp_path / "t.png"
    fig.savefig(path, dpi=60)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ax, cbar_ax = fig.axes
    assert ax.get_title() == "C into the wall"
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [m]", "y [m]")
    assert ax.get_aspect() == 1.0
    assert cbar_ax.get_ylabel() == "speed [m/s]"
    assert legend_labels(fig) == [
        "walls",
        "exit",
        "targets 1–4 (in order)",
        "start (robot)",
        "path (colour: speed)",
        "end (robot)",
        "contact (8 ticks, 0.08 s)",  # t_collision of this trial: 0.08 s
    ]
    assert into_wall.metrics.t_collision == pytest.approx(0.08)


def test_the_path_is_coloured_by_the_speed_that_moved_each_segment(into_wall):
    fig = Figure()
    ax = fig.add_subplot()
    path = draw_trajectory(ax, into_wall.world, into_wall.log)
    assert isinstance(path, LineCollection)
    log = into_wall.log
    segs = path.get_segments()
    assert len(segs) == len(log) - 1
    np.testing.assert_array_equal(segs[5], log[["x", "y"]].to_numpy()[5:7])
    speed = np.hypot(log["vx"], log["vy"]).to_numpy()
    np.testing.assert_allclose(path.get_array(), speed[1:])
    assert path.norm.vmin == 0.0 and path.norm.vmax == pytest.approx(5.0)  # S_c·|P| = 5 m/s


def test_contact_ticks_are_red_crosses_at_the_contact_positions(into_wall):
    fig = Figure()
    ax = fig.add_subplot()
    draw_trajectory(ax, into_wall.world, into_wall.log)
    (crosses,) = [line for line in ax.lines if line.get_label().startswith("contact")]
    assert crosses.get_marker() == "x" and crosses.get_color() == "red"
    log = into_wall.log
    expected = log.loc[log["contact"], ["x", "y"]].to_numpy()
    np.testing.assert_array_equal(np.column_stack(crosses.get_data()), expected)
    assert len(expected) == 8


def test_no_contact_still_says_so_in_the_legend():
    world = load_world("hallway-1")
    log = hand_log([world.start, world.start + (0.5, 0.0), world.start + (1.0, 0.0)])
    labels = legend_labels(trajectory_figure(world, log))
    assert "contact (0 ticks, 0.00 s)" in labels


def test_presses_are_stars_filled_when_they_reached_the_target():
    """Target 1 of hallway-1 is at (4, 7), radius 0.2: a press at (3, 7) misses it."""
    world = load_world("hallway-1")
    xy = [world.start, (3.0, 7.0), (3.0, 7.0), (4.0, 7.0), (4.1, 7.0), (4.1, 7.0)]
    button = [0, 1, 1, 0, 1, 0]  # two rising edges: row 1 (a miss) and row 4 (a hit)
    fig = Figure()
    ax = fig.add_subplot()
    draw_trajectory(ax, world, hand_log(xy, button=button))
    stars = {line.get_label(): line for line in ax.lines if line.get_marker() == "*"}
    assert set(stars) == {
        "button press, target reached (1)",
        "button press, not in target (1)",
    }
    hit = stars["button press, target reached (1)"]
    miss = stars["button press, not in target (1)"]
    assert np.column_stack(hit.get_data()).tolist() == [[4.1, 7.0]]
    assert np.column_stack(miss.get_data()).tolist() == [[3.0, 7.0]]
    assert miss.get_markerfacecolor() == "none"


def test_the_end_is_a_ring_of_the_robot_radius_at_the_last_position(into_wall):
    fig = Figure()
    ax = fig.add_subplot()
    draw_trajectory(ax, into_wall.world, into_wall.log, robot_radius=0.3)
    (ring,) = [p for p in ax.patches if p.get_label() == "end (robot)"]
    assert ring.radius == 0.3 and not ring.get_fill()
    assert tuple(ring.center) == tuple(into_wall.log[["x", "y"]].to_numpy()[-1])


def test_the_axes_show_the_whole_path_even_outside_the_world(into_wall):
    """C does not stop at walls: the path leaves hallway-1 (y < 0) and must stay in view."""
    fig = trajectory_figure(into_wall.world, into_wall.log)
    ax = fig.axes[0]
    log = into_wall.log
    assert log["y"].min() < -5.0
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert y0 <= log["y"].min() and y1 >= 10.0 and x0 <= 0.0 and x1 >= 25.0


def test_legend_and_colorbar_cover_nothing_inside_the_axes(into_wall):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = trajectory_figure(into_wall.world, into_wall.log)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    ax, cbar_ax = fig.axes
    axes_box = ax.get_window_extent(renderer)
    (legend,) = fig.legends
    assert not legend.get_window_extent(renderer).overlaps(axes_box)
    assert not cbar_ax.get_window_extent(renderer).overlaps(axes_box)


def test_the_exit_text_is_left_out_because_the_path_crosses_it(into_wall):
    fig = Figure()
    ax = fig.add_subplot()
    draw_trajectory(ax, into_wall.world, into_wall.log)
    assert "exit" not in [t.get_text() for t in ax.texts]
    assert [line for line in ax.lines if line.get_label() == "exit"]  # the segment stays


@pytest.mark.parametrize(("color_by", "label"), [("risk", "risk C_r"), ("time", "time t [s]")])
def test_color_by_risk_or_time(into_wall, color_by, label):
    fig = trajectory_figure(into_wall.world, into_wall.log, color_by=color_by)
    assert fig.axes[1].get_ylabel() == label
    (path,) = [c for c in fig.axes[0].collections if isinstance(c, LineCollection)]
    column = into_wall.log["t" if color_by == "time" else "risk"].to_numpy()
    np.testing.assert_allclose(path.get_array(), column[:-1])


def test_vmax_fixes_the_colour_scale_and_an_arrow_shows_faster_segments(into_wall):
    fig = trajectory_figure(into_wall.world, into_wall.log, vmax=4.0)
    (path,) = [c for c in fig.axes[0].collections if isinstance(c, LineCollection)]
    assert path.norm.vmax == 4.0
    assert fig.axes[1].get_label() == "<colorbar>"
    cbar = path.colorbar
    assert cbar.extend == "max"  # the robot reached 5 m/s
    fig = trajectory_figure(into_wall.world, into_wall.log, vmax=5.0)
    (path,) = [c for c in fig.axes[0].collections if isinstance(c, LineCollection)]
    assert path.colorbar.extend == "neither"


def test_an_empty_or_one_row_log_draws_the_world_without_a_path():
    world = load_world("hallway-2")
    for xy in ([], [world.start]):
        fig = trajectory_figure(world, hand_log(np.reshape(xy, (-1, 2))))
        assert not [c for c in fig.axes[0].collections if isinstance(c, LineCollection)]
        assert "contact (0 ticks, 0.00 s)" in legend_labels(fig)


def test_trajectory_functions_reject_an_unknown_colour_and_a_log_without_columns(into_wall):
    with pytest.raises(ValueError, match="color_by must be one of speed, risk, time, got 'v'"):
        trajectory_figure(into_wall.world, into_wall.log, color_by="v")
    with pytest.raises(ValueError, match="log is missing column.s. contact"):
        trajectory_figure(into_wall.world, into_wall.log.drop(columns="contact"))
