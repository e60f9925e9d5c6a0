"""The four baseline worlds (src/vsrc/sim/worlds/baselines/): valid, clear and flyable."""

from importlib import resources

import numpy as np
import pytest

import vsrc.pilots
from vsrc.engine.trial import run_trial
from vsrc.pilots.planning import route_clearance
from vsrc.sim.world import World

NAMES = ["corridor", "doorway", "field", "pillars"]


def path_of(name):
    return resources.files("vsrc") / "sim" / "worlds" / "baselines" / f"{name}.toml"


def test_the_four_worlds_ship_in_their_subfolder():
    found = sorted(
        p.name for p in (resources.files("vsrc") / "sim" / "worlds" / "baselines").iterdir()
    )
    assert found == [f"{n}.toml" for n in NAMES]


@pytest.mark.parametrize("name", NAMES)
def test_world_loads_and_start_and_route_are_clear_of_walls(name):
    world = World.from_toml(path_of(name).read_text())
    assert world.name == name and world.route is not None and len(world.targets) >= 1
    route = np.asarray(world.route)
    assert np.allclose(route[0], world.start)
    assert route_clearance(route, world).min() >= 0.25
    assert route_clearance(np.array([world.start, world.start]), world).min() >= 0.25
    for t in world.targets:  # the route passes through every target, in order
        assert np.min(np.hypot(*(route - t.center).T)) < 1e-9


def test_doorway_is_0_7_m_wide():
    world = World.from_toml(path_of("doorway").read_text())
    (x1, y1), (x2, y2) = world.exit
    assert np.hypot(x2 - x1, y2 - y1) == pytest.approx(0.7)


@pytest.mark.parametrize("name", NAMES)
def test_world_is_flyable_by_the_synthetic_pilot(name):
    world = World.from_toml(path_of(name).read_text())
    trial = run_trial(world, "C", vsrc.pilots.SyntheticPilot(), seed=1, max_time=120)
    assert trial.completed
    assert not trial.log["contact"].any()
