"""3D worlds (docs/worlds3d.md): schema 2, its errors, the lift of schema 1, the built-ins,
the compiled geometry (rays, closest points, lattice) and the perfect map in 3D."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vsrc
from vsrc.sim import _raycast as K
from vsrc.sim.geometry import distance_to_segments, segments, signed_side
from vsrc.sim.world import WorldError, load_world, world_names
from vsrc.sim.world3d import (
    Box,
    Opening,
    Target3D,
    Wall3D,
    World3D,
    check_world3d,
    distance3,
    law_reach,
    lift_world,
    load_any_world,
    load_world3d,
    obstacle_points3,
    raycast,
    save_world3d,
    world3d_names,
)

BUILTINS_3D = ("hallway-1-3d", "hallway-2-3d", "hallway-3-3d", "hallway-4-3d", "low-beam",
               "shaft", "warehouse", "window")  # fmt: skip
R = 0.2  # [m], the default robot radius

VALID = """\
schema_version = 2
name = "room"
description = "a room with a window and a box"
start = [1.0, 1.0, 1.0]
floor = 0.0
ceiling = 3.0
exit = [[6.0, 2.5, 1.0], [6.0, 1.5, 1.0], [6.0, 1.5, 2.0]]
route = [[1.0, 1.0, 1.0], [5.0, 2.0, 1.5], [7.0, 2.0, 1.5]]

[[walls]]
points = [[0, 0], [8, 0], [8, 4], [0, 4], [0, 0]]

[[walls]]
points = [[6, 0], [6, 4]]
z = [0.0, 3.0]

[[walls.openings]]
segment = 0
along = 2.0
width = 1.0
z = [1.0, 2.0]

[[boxes]]
center = [3.0, 3.0, 0.5]
size = [1.0, 1.0, 1.0]
yaw = 30

[[targets]]
center = [5.0, 2.0, 1.5]
radius = 0.3

[[targets]]
center = [7.0, 2.0, 1.5]
"""


def world_from(text, source="w.toml"):
    return World3D.from_toml(text, source=source)


# --- the schema ------------------------------------------------------------------------------


def test_a_valid_file_loads_with_every_field():
    w = world_from(VALID)
    assert (w.name, w.floor, w.ceiling) == ("room", 0.0, 3.0)
    assert w.start.tolist() == [1.0, 1.0, 1.0]
    assert w.walls[0].z.tolist() == [0.0, 3.0]  # from the floor and the ceiling
    assert w.walls[1].openings == (Opening(0, 2.0, 1.0, [1.0, 2.0]),)
    assert w.boxes == (Box([3, 3, 0.5], [1, 1, 1], 30.0),)
    assert w.targets == (Target3D([5, 2, 1.5], 0.3), Target3D([7, 2, 1.5], 0.2))
    assert w.route.shape == (3, 2 + 1)
    np.testing.assert_allclose(w.exit_normal, [1.0, 0.0, 0.0])  # beyond the window: +x
    check_world3d(w)
    # every array is read-only
    with pytest.raises(ValueError):
        w.start[0] = 5.0


def test_round_trip_through_toml_and_a_file(tmp_path):
    w = world_from(VALID)
    assert World3D.from_toml(w.to_toml()) == w
    path = save_world3d(w, tmp_path / "room.toml")
    again = load_world3d(path)
    assert again == w and again.source == path
    assert [p.name for p in tmp_path.iterdir()] == ["room.toml"]  # no temporary file left


def _bad(old, new, count=1):
    assert VALID.count(old) >= count, old
    return VALID.replace(old, new, count)


BAD = [
    # (text, field, part of the reason)
    (_bad('name = "room"', "name = 3"), "name", "must be a string"),
    (_bad('name = "room"', 'name = " "'), "name", "must not be empty"),
    (_bad("schema_version = 2", "schema_version = 1.5"), "schema_version", "unsupported"),
    (_bad("schema_version = 2", "schema_version = true"), "schema_version", "unsupported"),
    (_bad("start = [1.0, 1.0, 1.0]", "start = [1.0, 1.0]"), "start", "3 numbers"),
    (_bad("start = [1.0, 1.0, 1.0]", 'start = [1.0, "a", 1.0]'), "start[1]", "must be a number"),
    (_bad("start = [1.0, 1.0, 1.0]", "start = [1.0, nan, 1.0]"), "start[1]", "finite"),
    (_bad("start = [1.0, 1.0, 1.0]", "start = [1.0, 1.0, 1e6]"), "start[2]", "within ±10000"),
    (_bad("floor = 0.0", 'floor = "low"'), "floor", "must be a number"),
    (_bad("ceiling = 3.0", "ceiling = 0.0"), "ceiling", "above the floor"),
    (_bad("ceiling = 3.0", "ceiling = inf"), "ceiling", "finite"),
    (_bad('description = "a room with a window and a box"\n', 'description = "x"\ncolour = 1\n'),
     "colour", "unknown key"),
    (VALID.replace("start = [1.0, 1.0, 1.0]\n", ""), "start", "missing required key"),
    (VALID.replace('description = "a room with a window and a box"\n', ""), "description",
     "missing required key"),
    (_bad("exit = [[6.0, 2.5, 1.0], [6.0, 1.5, 1.0], [6.0, 1.5, 2.0]]",
          "exit = [[6.0, 2.5, 1.0], [6.0, 1.5, 1.0]]"), "exit", "at least 3 points"),
    (_bad("exit = [[6.0, 2.5, 1.0], [6.0, 1.5, 1.0], [6.0, 1.5, 2.0]]",
          "exit = [[6.0, 2.5, 1.0], [6.0, 1.5, 1.0], [6.0, 1.0, 2.0]]"), "exit", "perpendicular"),
    (_bad("exit = [[6.0, 2.5, 1.0], [6.0, 1.5, 1.0], [6.0, 1.5, 2.0]]",
          "exit = [[6.0, 2.5, 1.0], [6.0, 2.5, 1.0], [6.0, 1.5, 2.0]]"), "exit", "zero side"),
    (_bad("points = [[6, 0], [6, 4]]", "points = [[6, 0]]"), "walls[1].points",
     "at least 2 points"),
    (_bad("points = [[6, 0], [6, 4]]", "points = [[6, 0], [6, 4, 1]]"), "walls[1].points[1]",
     "2 numbers"),
    (_bad("points = [[6, 0], [6, 4]]", "point = [[6, 0], [6, 4]]"), "walls[1].point",
     "unknown key"),
    (_bad("points = [[6, 0], [6, 4]]\nz = [0.0, 3.0]", "z = [0.0, 3.0]"), "walls[1].points",
     "missing required key"),
    (_bad("z = [0.0, 3.0]\n", "z = [3.0, 3.0]\n"), "walls[1].z", "top must be above"),
    (_bad("z = [0.0, 3.0]\n", "z = [0.0]\n"), "walls[1].z", "[bottom, top]"),
    (_bad("z = [0.0, 3.0]\n", "z = [-inf, 3.0]\n"), "walls[1].z", "exactly [-inf, inf]"),
    (_bad("z = [0.0, 3.0]\n", 'z = [0.0, "top"]\n'), "walls[1].z[1]", "must be a number"),
    (_bad("segment = 0", "segment = 1"), "walls[1].openings[0].segment", "0 to 0, got 1"),
    (_bad("segment = 0", "segment = 0.0"), "walls[1].openings[0].segment", "integer index"),
    (_bad("along = 2.0", "along = 3.7"), "walls[1].openings[0]", "lies outside its segment"),
    (_bad("along = 2.0", "along = 0.4"), "walls[1].openings[0]", "spans -0.1 to 0.9 m"),
    (_bad("width = 1.0", "width = -1.0"), "walls[1].openings[0].width", "must be > 0"),
    (_bad("width = 1.0", "width = 0"), "walls[1].openings[0].width", "must be > 0"),
    (_bad("z = [1.0, 2.0]", "z = [2.0, 1.0]"), "walls[1].openings[0].z", "top must be above"),
    (_bad("z = [1.0, 2.0]", "z = [1.0, 3.5]"), "walls[1].openings[0].z", "within the wall's z"),
    (_bad("z = [1.0, 2.0]", "z = [-1.0, 2.0]"), "walls[1].openings[0].z", "within the wall's z"),
    (_bad("width = 1.0\n", "width = 1.0\nheight = 2\n"), "walls[1].openings[0].height",
     "unknown key"),
    (_bad("width = 1.0\n", ""), "walls[1].openings[0].width", "missing required key"),
    (_bad("z = [1.0, 2.0]\n", "z = [1.0, 2.0]\n\n[[walls.openings]]\nsegment = 0\nalong = 2.5\n"
          "width = 1.0\nz = [1.5, 2.5]\n"), "walls[1].openings[1]", "overlaps openings[0]"),
    (_bad("size = [1.0, 1.0, 1.0]", "size = [1.0, -1.0, 1.0]"), "boxes[0].size[1]", "must be > 0"),
    (_bad("size = [1.0, 1.0, 1.0]", "size = [1.0, 0, 1.0]"), "boxes[0].size[1]", "must be > 0"),
    (_bad("size = [1.0, 1.0, 1.0]", "size = [1.0, 1.0]"), "boxes[0].size", "3 numbers"),
    (_bad("size = [1.0, 1.0, 1.0]", 'size = "big"'), "boxes[0].size", "3 numbers"),
    (_bad("yaw = 30", 'yaw = "north"'), "boxes[0].yaw", "must be a number"),
    (_bad("yaw = 30", "yaw = 30\nroll = 2"), "boxes[0].roll", "unknown key"),
    (_bad("size = [1.0, 1.0, 1.0]\n", ""), "boxes[0].size", "missing required key"),
    (_bad("radius = 0.3", "radius = -0.3"), "targets[0].radius", "must be > 0"),
    (_bad("radius = 0.3", "radius = 0.3\ncolour = 1"), "targets[0].colour", "unknown key"),
    (_bad("center = [5.0, 2.0, 1.5]", "center = [5.0, 2.0]"), "targets[0].center", "3 numbers"),
    (_bad("center = [5.0, 2.0, 1.5]\n", ""), "targets[0].center", "missing required key"),
    (_bad("route = [[1.0, 1.0, 1.0], [5.0, 2.0, 1.5], [7.0, 2.0, 1.5]]", "route = [[1, 1, 1]]"),
     "route", "at least 2 points"),
    (_bad("route = [[1.0, 1.0, 1.0], [5.0, 2.0, 1.5], [7.0, 2.0, 1.5]]",
          "route = [[1, 1, 1], [2, 2]]"), "route[1]", "3 numbers"),
    (_bad("floor = 0.0", "floor = 0.0\nboxes = 3").replace(
        "[[boxes]]\ncenter = [3.0, 3.0, 0.5]\nsize = [1.0, 1.0, 1.0]\nyaw = 30\n", ""),
     "boxes", "array of tables"),
]  # fmt: skip


@pytest.mark.parametrize(("text", "field", "reason"), BAD)
def test_a_bad_file_names_the_field_and_the_reason(text, field, reason):
    with pytest.raises(WorldError) as info:
        world_from(text)
    e = info.value
    assert e.source == "w.toml"
    assert e.field == field, str(e)
    assert reason in e.reason, str(e)
    assert str(e).startswith(f"w.toml: {field}: ")
    assert "\n" not in str(e)


def test_a_wall_without_z_needs_a_floor_and_a_ceiling():
    text = VALID.replace("floor = 0.0\n", "")
    with pytest.raises(WorldError, match=r"walls\[0\]\.z: missing required key \(the world has no"):
        world_from(text)


def test_targets_must_be_tables_and_at_least_one():
    with pytest.raises(WorldError, match=r"targets\[0\]: must be a table"):
        world_from(VALID.split("[[targets]]")[0].replace("route", "targets = [1]\nroute"))
    with pytest.raises(WorldError, match="targets: must list at least one"):
        world_from(VALID.split("[[targets]]")[0].replace("route", "targets = []\nroute"))


def test_unbounded_walls_are_allowed_and_round_trip():
    text = VALID.replace("z = [0.0, 3.0]\n", "z = [-inf, inf]\n").replace(
        "z = [1.0, 2.0]", "z = [1.0, 2.0]"
    )
    w = world_from(text)
    assert w.walls[1].z.tolist() == [-math.inf, math.inf]
    assert World3D.from_toml(w.to_toml()) == w


def test_constructing_directly_validates_too():
    with pytest.raises(WorldError, match=r"<world>: walls\[0\]: must be a Wall3D"):
        World3D("x", "", [0, 0, 1], [[0, 0, 0], [0, 1, 0], [0, 1, 1]], [Target3D([1, 1, 1])],
                walls=[[[0, 0], [1, 0]]])  # fmt: skip
    with pytest.raises(WorldError, match=r"openings\[0\]: lies outside its segment"):
        Wall3D([[0, 0], [1, 0]], [0, 2], (Opening(0, 0.9, 0.5, [0, 1]),))
    with pytest.raises(WorldError, match=r"center\[2\]: must be finite"):
        Box([0, 0, math.inf], [1, 1, 1])


def test_loading_reports_missing_files_directories_and_bad_toml(tmp_path):
    with pytest.raises(WorldError, match="no built-in world 'nope'.*window.*no such file"):
        load_world3d("nope")
    with pytest.raises(WorldError, match="is a directory"):
        load_world3d(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text("schema_version = 2\nname = [")
    with pytest.raises(WorldError, match=r"bad\.toml: invalid TOML"):
        load_world3d(bad)
    bad.write_text('schema_version = 7\nname = "x"\n')
    with pytest.raises(WorldError, match=r"schema_version: unsupported schema version 7; this "
                       r"vsrc reads version 1 \(2D\) and 2 \(3D\)"):  # fmt: skip
        load_world3d(bad)
    bad.write_text('name = "x"\n')
    with pytest.raises(WorldError, match="schema_version: missing required key"):
        load_world3d(bad)


# --- schema 1 is untouched, and is a 3D world ------------------------------------------------


def test_schema_1_loads_as_before():
    assert world_names() == ("hallway-1", "hallway-2", "hallway-3", "hallway-4")
    for name in world_names():
        assert load_any_world(name) == load_world(name)
    flat = load_world("hallway-1").to_toml().replace("schema_version = 1", "schema_version = 2")
    with pytest.raises(
        WorldError, match="unsupported schema version 2; this vsrc reads version 1$"
    ):
        vsrc.sim.world.World.from_toml(flat)


def test_a_schema_1_world_lifts_to_3d_with_unbounded_walls_and_the_robot_at_1_m():
    flat = load_world("hallway-1")
    w = load_world3d("hallway-1")
    assert w == lift_world(flat)
    assert w.floor is None and w.ceiling is None and w.boxes == ()
    assert w.start.tolist() == [*flat.start.tolist(), 1.0]
    assert [t.center[2] for t in w.targets] == [1.0] * 4
    assert w.route[:, 2].tolist() == [1.0] * len(flat.route)
    for wall, line in zip(w.walls, flat.walls, strict=True):
        assert np.array_equal(wall.points, line) and wall.z.tolist() == [-math.inf, math.inf]
    # the exit's normal is the 2D "beyond" side
    beyond = flat.exit.mean(axis=0) + 0.5 * w.exit_normal[:2]
    assert w.exit_normal[2] == 0 and signed_side(beyond, *flat.exit) > 0


@settings(max_examples=60, deadline=None)
@given(st.floats(-2, 27), st.floats(-2, 12), st.floats(-50, 50))
def test_a_lifted_world_has_the_2d_distance_at_every_height(x, y, z):
    flat = load_world("hallway-2")
    w = lift_world(flat)
    d2 = distance_to_segments(np.array([[x, y]]), segments(flat))[0]
    assert distance3(w, [[x, y, z]])[0] == pytest.approx(d2, abs=1e-9)


def test_the_3d_hallways_are_the_paper_hallways_with_a_ceiling():
    for k in range(1, 5):
        flat, w = load_world(f"hallway-{k}"), load_world3d(f"hallway-{k}-3d")
        assert (w.floor, w.ceiling) == (0.0, 2.5)
        assert all(np.array_equal(a.points, b) for a, b in zip(w.walls, flat.walls, strict=True))
        assert all(wall.z.tolist() == [0.0, 2.5] for wall in w.walls)
        assert [t.center.tolist() for t in w.targets] == [
            [*t.center.tolist(), 1.0] for t in flat.targets
        ]
        assert np.array_equal(w.start[:2], flat.start) and w.start[2] == 1.0
        assert np.array_equal(w.exit[:2, :2], flat.exit)


# --- the built-ins ------------------------------------------------------------------------------


def test_world3d_names_lists_the_built_ins():
    assert world3d_names() == BUILTINS_3D
    assert not set(world3d_names()) & set(world_names())


@pytest.mark.parametrize("name", BUILTINS_3D)
def test_every_built_in_loads_checks_and_round_trips(name):
    w = load_world3d(name)
    assert w.name == name and w.description and w.route is not None
    assert World3D.from_toml(w.to_toml()) == w
    check_world3d(w)  # load_world3d ran it already; the cache answers
    # the route ends in the last target, which lies beyond the exit
    assert np.allclose(w.route[-1], w.targets[-1].center)
    a = w.exit[0]
    assert float((w.targets[-1].center - a) @ w.exit_normal) == pytest.approx(1.0, abs=0.25)
    # every route vertex is flyable: clear of every surface by the robot radius
    assert distance3(w, w.route).min() >= R


def test_the_shaft_is_the_only_way_up():
    text = (vsrc.sim.world3d._builtin_dir() / "shaft.toml").read_text()
    lid = "\n[[boxes]]\ncenter = [5.0, 3.0, 3.0]\nsize = [1.5, 1.5, 0.4]\n"
    closed = World3D.from_toml(text.replace("\n[[targets]]", lid + "\n[[targets]]", 1))
    with pytest.raises(WorldError, match=r"targets\[2\]: is not reachable from the start"):
        check_world3d(closed)


def test_the_window_must_be_wide_enough_for_the_robot():
    text = (vsrc.sim.world3d._builtin_dir() / "window.toml").read_text()
    narrow = World3D.from_toml(text.replace("width = 1.0", "width = 0.35"))
    with pytest.raises(WorldError, match=r"targets\[2\]: is not reachable .* 0\.05 m grid"):
        check_world3d(narrow)
    check_world3d(narrow, robot_radius=0.1)  # a smaller robot gets through


@pytest.mark.parametrize(
    ("target", "reason"),
    [
        ("[7.0, 4.0, 2.9]", "is 0.1 m below the ceiling, closer than the robot radius 0.2 m"),
        ("[7.0, 4.0, -1.0]", "is below the floor"),
        ("[6.1, 1.0, 1.5]", "is 0.1 m from walls[1], closer than the robot radius 0.2 m"),
        ("[13.0, 4.0, 1.5]", "is not reachable from the start"),
    ],
)
def test_a_target_too_close_or_out_of_reach_is_refused(target, reason):
    text = (vsrc.sim.world3d._builtin_dir() / "window.toml").read_text()
    w = World3D.from_toml(text.replace("[7.0, 4.0, 1.5]", target), source="window.toml")
    with pytest.raises(WorldError) as info:
        check_world3d(w)
    assert str(info.value).startswith("window.toml: targets[2]: ") and reason in str(info.value)


def test_a_start_inside_a_box_is_refused():
    w = world_from(VALID.replace("start = [1.0, 1.0, 1.0]", "start = [3.0, 3.0, 0.5]"))
    with pytest.raises(WorldError, match=r"start: is inside boxes\[0\]"):
        check_world3d(w)
    with pytest.raises(ValueError, match="robot_radius"):
        check_world3d(w, robot_radius=-1.0)


# --- geometry -------------------------------------------------------------------------------


def test_a_window_and_a_door_cut_their_wall_into_pieces():
    window = Wall3D([[0, 0], [8, 0]], [0, 3], (Opening(0, 4.0, 1.0, [1.0, 2.0]),))
    assert window.pieces() == [
        (0, 0.0, 3.5, 0.0, 3.0),
        (0, 3.5, 4.5, 0.0, 1.0),
        (0, 3.5, 4.5, 2.0, 3.0),
        (0, 4.5, 8.0, 0.0, 3.0),
    ]
    door = Wall3D([[0, 0], [0, 2], [4, 2]], [0, 3], (Opening(1, 1.0, 1.0, [0.0, 2.1]),))
    assert door.pieces() == [
        (0, 0.0, 2.0, 0.0, 3.0),
        (1, 0.0, 0.5, 0.0, 3.0),
        (1, 0.5, 1.5, 2.1, 3.0),
        (1, 1.5, 4.0, 0.0, 3.0),
    ]


def _window_world():
    return load_world3d("window")


def test_rays_meet_the_wall_pass_the_window_and_meet_the_floor():
    w = _window_world()
    dirs = [[1, 0, 0], [1, 0, 0], [0, 0, -1], [1, 0, -1], [0, 0, 1]]
    origins = [(5.0, 4.0, 1.5), (5.0, 2.0, 1.5), (2.0, 2.0, 1.0), (2.0, 2.0, 1.0), (2.0, 2.0, 1.0)]
    expect = [7.0, 1.0, 1.0, math.sqrt(2), 2.0]  # through the window to x = 12; the wall; ...
    for o, d, r in zip(origins, dirs, expect, strict=True):
        ranges, points = raycast(w, o, [d])
        assert ranges[0] == pytest.approx(r, abs=1e-12)
        assert distance3(w, points)[0] == pytest.approx(0.0, abs=1e-12)
    # beyond max_range: nothing
    ranges, points = raycast(w, (5.0, 2.0, 1.5), [[1, 0, 0]], max_range=0.5)
    assert ranges[0] == math.inf and np.isnan(points[0]).all()
    # a ray through the window's frame: grazing the sill from above passes, just below hits
    ranges, _ = raycast(w, (5.0, 4.0, 1.0 + 1e-9), [[1, 0, 0]])
    assert ranges[0] == pytest.approx(7.0)
    ranges, _ = raycast(w, (5.0, 4.0, 1.0 - 1e-9), [[1, 0, 0]])
    assert ranges[0] == pytest.approx(1.0)


def test_a_turned_box_is_met_at_its_corner():
    w = World3D("b", "", [0, 0, 0], [[9, 1, 0], [9, -1, 0], [9, -1, 1]], [Target3D([10, 0, 0])],
                boxes=[Box([5, 0, 0], [2, 2, 2], 45.0)])  # fmt: skip
    ranges, _ = raycast(w, (0, 0, 0), [[1, 0, 0]])
    assert ranges[0] == pytest.approx(5 - math.sqrt(2), abs=1e-12)
    # from inside the box, the ray meets its surface from within
    ranges, _ = raycast(w, (5, 0, 0), [[0, 0, 1]])
    assert ranges[0] == pytest.approx(1.0, abs=1e-12)
    with pytest.raises(ValueError, match="non-zero"):
        raycast(w, (0, 0, 0), [[0, 0, 0]])


PRIM = st.tuples(
    st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3),  # centre
    st.floats(-math.pi, math.pi),  # yaw
    st.floats(0.05, 2), st.floats(0.05, 2), st.floats(0.05, 2),  # half sizes
    st.sampled_from([-1, 0, 1, 2]),  # flat axis or solid
)  # fmt: skip


def _prim(spec):
    cx, cy, cz, yaw, hx, hy, hz, flat = spec
    h = [hx, hy, hz]
    if flat >= 0:
        h[flat] = 0.0
    return np.array([[cx, cy, cz, math.cos(yaw), math.sin(yaw), *h, float(flat)]])


POINT = st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5))


@settings(max_examples=200, deadline=None)
@given(PRIM, POINT, POINT)
def test_the_closest_point_to_a_segment_is_exact(spec, a, b):
    prims = _prim(spec)
    a, b = np.array(a), np.array(b)
    x, y, z, d = K.closest_to_segment(prims, 0, *a, *b)
    q = np.array([x, y, z])
    # the point is on the surface
    _, _, _, dq = K.closest_point(prims, 0, *q)
    assert abs(dq) <= 1e-9
    # no point of the segment is closer to the primitive than d (sampled), and d is the
    # distance from q to the segment (when it does not start inside a solid box)
    ts = np.linspace(0.0, 1.0, 401)
    samples = [K.closest_point(prims, 0, *(a + t * (b - a)))[3] for t in ts]
    if d >= 0:
        assert d <= min(max(s, 0.0) for s in samples) + 1e-9
        seg = b - a
        # a segment whose squared length underflows (5e-324 long) is a point
        t = 0.0 if not (seg @ seg) > 0 else float(np.clip((q - a) @ seg / (seg @ seg), 0, 1))
        assert np.linalg.norm(q - (a + t * seg)) == pytest.approx(d, abs=1e-7)


@settings(max_examples=100, deadline=None)
@given(PRIM, POINT, st.floats(0.05, 0.5), st.floats(0.5, 4.0))
def test_the_lattice_covers_every_surface_point_within_reach(spec, p, spacing, reach):
    prims = _prim(spec)
    p = np.array(p)
    pts = K.sample(prims, p, reach, spacing)
    assert (np.linalg.norm(pts - p, axis=1) <= reach + 1e-9).all()
    for q in pts[:200]:
        assert abs(K.closest_point(prims, 0, *q)[3]) <= 1e-9  # on the surface
    # a surface point well within reach has a lattice point within spacing/√2
    rng = np.random.default_rng(0)
    for _ in range(20):
        x, y, z, _ = K.closest_point(prims, 0, *(p + rng.normal(0, 1.0, 3)))
        s = np.array([x, y, z])
        if np.linalg.norm(s - p) < reach - spacing:
            assert (
                len(pts) and np.linalg.norm(pts - s, axis=1).min() <= spacing / math.sqrt(2) + 1e-9
            )


def test_the_lattice_stays_put_as_the_robot_moves():
    w = load_world3d("low-beam")
    a = obstacle_points3(w, (3.0, 3.0, 1.0), reach=2.0, closest=False)
    b = obstacle_points3(w, (3.5, 3.2, 1.1), reach=2.0, closest=False)
    both = lambda pts: {tuple(q) for q in pts.round(12)  # noqa: E731
                        if np.linalg.norm(q - (3, 3, 1)) <= 1.5
                        and np.linalg.norm(q - (3.5, 3.2, 1.1)) <= 1.5}  # fmt: skip
    assert both(a) == both(b) and len(both(a)) > 100


def test_a_box_lattice_has_every_edge_once():
    prims = np.array([[0, 0, 0, 1, 0, 0.5, 0.5, 0.5, -1.0]])
    pts = K.sample(prims, np.zeros(3), 10.0, 0.5)  # 3 × 3 per face: 26 distinct points
    assert len(pts) == len(np.unique(pts.round(12), axis=0)) == 26


def test_the_map_in_3d_gives_the_exact_risk_of_a_floor():
    """R1's risk from the map equals the continuous floor's, worked by hand: moving down
    at 1 m/s from 1 m, the spine ends 1/70 m lower; d_o = 1 − 1/70 − 0.2, d = 1.3 m."""
    w = World3D("f", "", [0, 0, 1], [[1, 1, 0], [1, -1, 0], [1, -1, 1]], [Target3D([0, 0, 2])],
                floor=0.0)  # fmt: skip
    p, v = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])
    q = obstacle_points3(w, p, v)
    assert q[0].tolist() == [0.0, 0.0, 0.0]  # the floor below p: the exact point first
    c = vsrc.evaluate("R1", (0.0, 0.0, -1.0), p, v, q)
    d_o = 1.0 - 1.0 / 70.0 - 0.2
    assert c.risk == pytest.approx(1.0 - d_o / 1.3, abs=1e-12)
    assert c.riskiest_point.tolist() == pytest.approx([0.0, 0.0, 0.0])


@settings(max_examples=60, deadline=None)
@given(
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
    st.tuples(st.floats(-4, 4), st.floats(-4, 4), st.floats(-4, 4)),
    st.sampled_from(["R1", "R2", "R3"]),
)
def test_points_beyond_law_reach_never_change_the_command(stick, velocity, method):
    w = load_world3d("low-beam")
    p = np.array([3.0, 3.0, 1.0])
    v = np.array(velocity)
    reach = law_reach(speed=float(np.linalg.norm(v)))
    near = obstacle_points3(w, p, v)
    everything = obstacle_points3(w, p, v, reach=reach + 3.0)
    far = everything[np.linalg.norm(everything - p, axis=1) > reach]
    assert len(far)
    with_far = np.vstack([near, far])
    a = vsrc.command(method, stick, p, v, near)
    b = vsrc.command(method, stick, p, v, with_far)
    assert a.tolist() == b.tolist()


def on_surface(world, q):
    """Each point's distance [m] to the nearest primitive's surface (unsigned)."""
    prims = world.geometry.prims
    q = np.ascontiguousarray(q, dtype=float)
    return np.min([np.abs(K.signed_distance(q, prims[j : j + 1])[0]) for j in range(len(prims))],
                  axis=0)  # fmt: skip


@pytest.mark.parametrize("name", BUILTINS_3D)
def test_every_map_point_lies_on_a_surface(name):
    w = load_world3d(name)
    for p in w.route[:-1]:
        q = obstacle_points3(w, p, np.array([1.0, 0.5, 0.2]), reach=3.0)
        assert len(q) and (np.linalg.norm(q - p, axis=1) <= 3.0 + 1e-9).all()
        assert on_surface(w, q).max() <= 1e-9


def test_obstacle_points3_refuses_bad_arguments():
    w = _window_world()
    with pytest.raises(ValueError, match="position must be 3 finite numbers"):
        obstacle_points3(w, (1.0, 2.0))
    with pytest.raises(ValueError, match="spacing must be a finite number > 0"):
        obstacle_points3(w, (1.0, 2.0, 1.0), spacing=0.0)
    with pytest.raises(ValueError, match="reach must be a finite number > 0"):
        obstacle_points3(w, (1.0, 2.0, 1.0), reach=math.inf)


def test_law_reach_is_the_bound_worked_by_hand():
    # at rest: R + sqrt(d_c² + (2R)²) = 0.2 + sqrt(0.09 + 0.16) = 0.7 m
    assert law_reach() == pytest.approx(0.7, abs=1e-8)
    # at 5 m/s: L = 25/70, d = 5.3
    L = 25 / 70
    assert law_reach(speed=5.0) == pytest.approx(L + 0.2 + math.hypot(5.3, L + 0.4), abs=1e-8)


# --- drawing ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", BUILTINS_3D)
def test_every_built_in_draws_a_plan_and_an_elevation(name):
    pytest.importorskip("matplotlib")
    from vsrc.sim.graphics3d import elevation_section, world3d_figure

    w = load_world3d(name)
    fig = world3d_figure(w, show_route=True)
    plan, elevation = fig.axes
    assert plan.get_xlabel() == "x [m]" and elevation.get_ylabel() == "z [m]"
    axis, value = elevation_section(w)
    centre = w.exit[0] + 0.5 * (w.exit[2] - w.exit[0])
    assert value == pytest.approx(centre[1] if axis == "x" else centre[0])
    lo, hi = elevation.get_ylim()
    assert lo < w.floor and hi > w.ceiling
