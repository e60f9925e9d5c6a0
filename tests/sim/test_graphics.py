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
