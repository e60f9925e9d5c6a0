"""Impossible worlds are refused when loaded, with the reason (``check_world``).

Each of these used to fly 300 s and print "completed no": walls through the start,
a target inside a wall, a walled-in target, a start outside every wall. The rules
(module docstring of :mod:`vsrc.sim.world`): start and target centres at least ``R``
from every wall segment; every target reachable from the start by the robot's disk.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc import Params
from vsrc.sim import world as world_module
from vsrc.sim.world import Target, World, WorldError, check_world, load_world, world_names

R = Params().robot_radius  # 0.2 m, paper Table I

ROOM = [[0, 0], [10, 0], [10, 6], [0, 6], [0, 0]]  # a closed 10 m × 6 m boundary


def room(start=(1, 1), walls=(), targets=((8, 4),), radius=0.2):
    return World(
        "room",
        "",
        list(start),
        [ROOM, *walls],
        [[5, 0], [5, 6]],
        [Target(list(c), radius) for c in targets],
    )


def refused(world, robot_radius=None):
    with pytest.raises(WorldError) as info:
        check_world(world, robot_radius)
    return info.value


@pytest.mark.parametrize("name", world_names())
def test_the_built_in_worlds_pass_for_the_paper_radius_and_a_little_more(name):
    world = load_world(name)  # load_world checks with R = 0.2 m
    check_world(world, 0.0)
    check_world(world, 0.45)  # a 1 m hallway leaves 0.1 m of play at R = 0.45 m


def test_walls_through_the_start_name_the_start_the_wall_and_the_distance():
    e = refused(room(start=(3, 3), walls=[[[3, 0], [3, 5]]]))
    assert (e.field, e.source) == ("start", None)
    assert e.reason == "is on walls[1], closer than the robot radius 0.2 m"


def test_a_start_too_close_to_a_wall_gives_the_distance():
    e = refused(room(start=(2.95, 3), walls=[[[3, 0], [3, 5]]]))
    assert e.field == "start"
    assert e.reason == "is 0.05 m from walls[1], closer than the robot radius 0.2 m"


def test_a_target_inside_a_wall_names_the_target_and_the_wall():
    e = refused(room(targets=[(2, 2), (8, 3.1)], walls=[[[6, 3], [9, 3]]]))
    assert e.field == "targets[1]"
    assert e.reason == "is 0.1 m from walls[1], closer than the robot radius 0.2 m"


def test_a_walled_in_target_is_not_reachable():
    box = [[7, 3], [9, 3], [9, 5], [7, 5], [7, 3]]  # a closed loop around the target (8, 4)
    e = refused(room(targets=[(2, 2), (8, 4)], walls=[box]))
    assert e.field == "targets[1]"
    assert e.reason == (
        "is not reachable from the start by a disk of radius 0.2 m "
        "(walls enclose the target, with no gap wider than 0.4 m)"
    )


def test_a_start_outside_every_wall_cannot_reach_the_targets_inside():
    e = refused(room(start=(-3, 3)))
    assert e.field == "targets[0]"
    assert "is not reachable from the start by a disk of radius 0.2 m" in e.reason
    assert "walls enclose the target" in e.reason


def test_a_walled_in_start_is_named_as_such():
    box = [[0.5, 0.5], [2, 0.5], [2, 2], [0.5, 2], [0.5, 0.5]]
    world = World("w", "", [1.2, 1.2], [box], [[5, 0], [5, 1]], [Target([4, 4])])
    e = refused(world)
    assert e.field == "targets[0]" and "walls enclose the start" in e.reason


def test_two_rooms_without_a_door_are_separated():
    world = room(start=(1, 1), walls=[[[5, 0], [5, 6]]], targets=[(8, 4)])
    e = refused(world)
    assert e.field == "targets[0]"
    assert "walls separate it from the start" in e.reason


@pytest.mark.parametrize(("gap", "ok"), [(0.5, True), (0.41, True), (0.39, False), (0.0, False)])
def test_a_door_passes_only_if_wider_than_the_robot_diameter(gap, ok):
    wall = [[5, 0], [5, 6 - gap]]  # a dividing wall with a gap of `gap` at the top
    world = room(start=(1, 1), walls=[wall], targets=[(8, 4)])
    if ok:
        check_world(world)
    else:
        assert "not reachable" in refused(world).reason


def test_a_target_disk_that_reaches_into_free_space_is_reachable():
    # The target's centre is in a closed pocket the robot cannot enter, but its disk
    # (radius 1 m) reaches past the pocket's wall: the robot can press inside it.
    pocket = [[7.5, 3.5], [8.5, 3.5], [8.5, 4.5], [7.5, 4.5], [7.5, 3.5]]
    world = room(targets=[(8, 4)], walls=[pocket], radius=1.0)
    check_world(world)


def test_a_larger_robot_radius_can_make_a_world_impossible():
    world = load_world("hallway-1")
    e = refused(world, robot_radius=0.5)
    assert e.source == str(world.source)
    assert e.field == "targets[1]" and "disk of radius 0.5 m" in e.reason
    e = refused(world, robot_radius=0.6)
    assert e.reason == "is 0.5 m from walls[2], closer than the robot radius 0.6 m"


def test_load_world_refuses_an_impossible_world_file_naming_the_file(tmp_path):
    world = room(start=(3, 3), walls=[[[3, 0], [3, 5]]])
    path = tmp_path / "bad.toml"
    path.write_text(world.to_toml())
    with pytest.raises(WorldError) as info:
        load_world(path)
    assert str(info.value) == (f"{path}: start: is on walls[1], closer than the robot radius 0.2 m")


def test_world_objects_built_in_memory_are_not_checked():
    room(start=(3, 3), walls=[[[3, 0], [3, 5]]])  # no error: only loading checks


def test_the_result_is_cached_per_world_contents_and_radius(monkeypatch):
    calls = []
    real = world_module._infeasibility

    def counting(world, radius):
        calls.append(radius)
        return real(world, radius)

    monkeypatch.setattr(world_module, "_infeasibility", counting)
    monkeypatch.setattr(world_module, "_CHECK_CACHE", {})
    world = room()
    for _ in range(3):
        check_world(world)
        check_world(world, 0.3)
    check_world(room())  # an equal world built again: same contents, same entry
    assert calls == [0.2, 0.3]
    bad = room(start=(3, 3), walls=[[[3, 0], [3, 5]]])
    for _ in range(2):
        with pytest.raises(WorldError, match="start: is on walls"):
            check_world(bad)
    assert calls == [0.2, 0.3, 0.2]


@pytest.mark.parametrize("radius", [-0.1, float("nan"), float("inf"), "0.2", True, 1e9])
def test_a_bad_robot_radius_is_a_value_error(radius):
    with pytest.raises(ValueError, match="robot_radius"):
        check_world(room(), radius)


def test_a_world_without_walls_is_always_flyable():
    check_world(World("open", "", [0, 0], [], [[1, 0], [1, 1]], [Target([0, 0])]))


def test_a_zero_radius_robot_still_cannot_cross_a_closed_loop():
    e = refused(room(start=(-3, 3)), robot_radius=0.0)
    assert "disk of radius 0 m" in e.reason


def test_degenerate_walls_of_one_repeated_point_act_as_points():
    world = room(walls=[[[4, 4], [4, 4]]], targets=[(4, 4.1)])
    e = refused(world)
    assert e.field == "targets[0]" and "0.1 m from walls[1]" in e.reason


# --- property: a random wall loop around the start or not, against a plain reference -----


@settings(max_examples=60, deadline=None)
@given(
    cx=st.floats(1.0, 9.0),
    cy=st.floats(1.0, 5.0),
    half=st.floats(0.3, 2.0),
    gap=st.floats(0.0, 1.0),
)
def test_a_square_pocket_with_a_door_is_reachable_iff_the_door_is_wide_enough(cx, cy, half, gap):
    """A square loop of half-side ``half`` around the target with a door of width ``gap``
    in its bottom side: reachable iff the pocket fits the disk and the door is > 2R
    (away from the 0.5 mm band where the polygonal buffer decides)."""
    lo, hi = np.array([cx - half, cy - half]), np.array([cx + half, cy + half])
    if np.any(lo < 0.5) or hi[0] > 9.5 or hi[1] > 5.5 or abs(gap - 2 * R) < 1e-3:
        return
    start = (0.25, 0.25)
    door_l, door_r = cx - gap / 2, cx + gap / 2
    walls = [[[door_r, lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]], [lo[0], lo[1]],
              [door_l, lo[1]]]]  # fmt: skip
    world = room(start=start, walls=walls, targets=[(cx, cy)])
    expected_ok = half >= R and gap > 2 * R
    try:
        check_world(world)
        ok = True
    except WorldError as e:
        ok = False
        assert e.field == "targets[0]"
    assert ok == expected_ok, (cx, cy, half, gap)


def test_load_world_can_skip_the_check_to_read_an_impossible_world(tmp_path):
    world = room(start=(3, 3), walls=[[[3, 0], [3, 5]]])
    path = tmp_path / "bad.toml"
    path.write_text(world.to_toml())
    assert load_world(path, check=False) == world


def test_the_cache_stays_bounded(monkeypatch):
    monkeypatch.setattr(world_module, "_CHECK_CACHE", {})
    monkeypatch.setattr(world_module, "_CHECK_CACHE_SIZE", 3)
    world = room()
    for radius in (0.1, 0.2, 0.3, 0.4, 0.5):
        check_world(world, radius)
    assert [key[0] for key in world_module._CHECK_CACHE] == [0.3, 0.4, 0.5]
