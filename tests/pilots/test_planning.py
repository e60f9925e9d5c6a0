"""Route planning for worlds without a route: through every target, clear of the walls."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vsrc.pilots.planning import plan_route, route_clearance
from vsrc.sim.geometry import offset_polyline
from vsrc.sim.world import Target, World, load_world

CLEARANCE = 0.3  # [m], the planner's default: robot radius 0.2 m + 0.1 m


def _split_room() -> World:
    """A 6 m × 4 m room split by a wall with a 1.2 m gap at the top; no route."""
    return World(
        name="split-room",
        description="",
        start=[1.0, 1.0],
        walls=[[[0, 0], [6, 0], [6, 4], [0, 4], [0, 0]], [[3, 0], [3, 2.8]]],
        exit=[[3, 2.8], [3, 4]],
        targets=[Target([2.0, 3.0]), Target([5.0, 1.0])],
    )


def _visits_in_order(path: np.ndarray, world: World) -> bool:
    """Whether the path's vertices include start and every target centre, in order."""
    i = 0
    for p in [world.start] + [t.center for t in world.targets]:
        hits = np.flatnonzero(np.hypot(*(path[i:] - p).T) < 1e-9)
        if hits.size == 0:
            return False
        i += int(hits[0])
    return True


def test_plans_through_every_target_in_order_and_keeps_clear_of_the_walls():
    world = _split_room()
    path = plan_route(world)
    assert path.shape[1] == 2
    assert np.array_equal(path[0], world.start)
    assert np.array_equal(path[-1], world.targets[-1].center)
    assert _visits_in_order(path, world)
    assert route_clearance(path, world).min() >= CLEARANCE - 1e-9
    # It goes round the dividing wall through the gap (y > 2.8 + clearance at x = 3).
    crossing = path[np.argmax(path[:, 0] > 3.0) - 1 : np.argmax(path[:, 0] > 3.0) + 1]
    y_at_3 = np.interp(3.0, crossing[:, 0], crossing[:, 1])
    assert y_at_3 >= 2.8 + CLEARANCE - 1e-9


def test_smoothing_leaves_a_few_straight_segments():
    path = plan_route(_split_room())
    assert len(path) <= 8  # start, targets, and a corner or two, not a staircase of cells


def test_keeps_the_middle_of_a_one_metre_hallway():
    centre = np.array([[1.0, 1.0], [6.0, 1.0], [6.0, 5.0], [10.0, 5.0]])
    world = World(
        name="hallway",
        description="",
        start=centre[0],
        walls=[offset_polyline(centre, 0.5), offset_polyline(centre, -0.5)],
        exit=[[10.0, 4.5], [10.0, 5.5]],
        targets=[Target([6.0, 1.0]), Target([10.0, 5.0])],
    )
    path = plan_route(world)
    d = route_clearance(path, world)
    assert d.min() >= CLEARANCE - 1e-9  # a band of ±0.2 m around the centreline
    assert np.median(d) >= 0.45  # and mostly on it (0.5 m from both walls)


@pytest.mark.parametrize("name", ["hallway-1", "hallway-3"])
def test_plans_the_builtin_worlds_as_well_as_their_shipped_routes(name):
    world = dataclasses.replace(load_world(name), route=None)
    path = plan_route(world)
    assert route_clearance(path, world).min() >= CLEARANCE - 1e-9
    assert _visits_in_order(path, world)
    shipped = load_world(name).route
    length = np.hypot(*np.diff(path, axis=0).T).sum()
    assert length <= np.hypot(*np.diff(shipped, axis=0).T).sum() + 0.5


def test_an_enclosed_target_is_an_error_naming_the_leg():
    world = dataclasses.replace(
        _split_room(),
        walls=[*_split_room().walls, [[4.5, 0.5], [5.5, 0.5], [5.5, 1.5], [4.5, 1.5], [4.5, 0.5]]],
    )
    with pytest.raises(ValueError, match=r"no path from targets\[0\] to targets\[1\]"):
        plan_route(world)


def test_a_world_without_walls_gets_straight_lines():
    world = dataclasses.replace(_split_room(), walls=[])
    path = plan_route(world)
    expected = [world.start, world.targets[0].center, world.targets[1].center]
    np.testing.assert_allclose(path, expected)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"clearance": 0.0}, "clearance must be a finite number > 0"),
        ({"preferred": 0.1}, "preferred must be a finite number ≥ clearance"),
        ({"resolution": -1.0}, "resolution must be a finite number > 0"),
        ({"margin": float("nan")}, "margin must be a finite number ≥ 0"),
    ],
)
def test_bad_arguments_are_errors_naming_the_argument(kwargs, message):
    with pytest.raises(ValueError, match=message):
        plan_route(_split_room(), **kwargs)
