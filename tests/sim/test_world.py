"""World files (docs/method.md §7): the schema, its errors, round trips, the built-in worlds."""

import math
from pathlib import Path

import numpy as np
import pytest

from vsrc.sim import (
    Target,
    World,
    WorldError,
    clearance,
    distance_to_segments,
    load_world,
    offset_polyline,
    save_world,
    segments,
    signed_side,
    world_names,
)

BUILTINS = ("hallway-1", "hallway-2", "hallway-3", "hallway-4")
ROBOT_RADIUS = 0.2  # [m], paper Table I
HALF_WIDTH = 0.5  # [m], half the paper's 1 m hallway

VALID = """\
schema_version = 1
name = "tiny"
description = "a small valid world"
start = [1, 1]
walls = [
    [[0, 0], [4, 0], [4, 3], [0, 3], [0, 0]],
    [[2, 0], [2, 2]],
]
exit = [[2, 2], [2, 3]]
route = [[1, 1], [1, 2], [3, 2]]

[[targets]]
center = [1, 2]
radius = 0.3

[[targets]]
center = [3, 2]

[[targets]]
center = [3, 1]
"""


def write(tmp_path, text, name="world.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# --- loading and the schema ---------------------------------------------------------------


def test_world_names_lists_the_four_builtins():
    assert world_names() == BUILTINS


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_world_loads_with_four_default_radius_targets_and_a_route(name):
    world = load_world(name)
    assert world.name == name
    assert world.source.name == f"{name}.toml"
    assert len(world.targets) == 4
    assert all(t.radius == 0.2 for t in world.targets)  # docs/method.md §7 default radius
    assert world.route is not None
    assert world.start.shape == (2,) and world.exit.shape == (2, 2)
    assert len(world.walls) == 3


def test_load_world_by_path_reads_the_file_and_records_it(tmp_path):
    path = write(tmp_path, VALID)
    world = load_world(path)
    assert world.source == path
    assert world.name == "tiny"
    assert world.start.tolist() == [1.0, 1.0]
    assert world.walls[1].tolist() == [[2.0, 0.0], [2.0, 2.0]]
    assert [t.radius for t in world.targets] == [0.3, 0.2, 0.2]  # the last two by default
    assert world.route.shape == (3, 2)
    assert load_world(str(path)) == world


def test_route_is_optional(tmp_path):
    text = VALID.replace("route = [[1, 1], [1, 2], [3, 2]]\n", "")
    assert load_world(write(tmp_path, text)).route is None


def test_world_arrays_are_read_only():
    world = load_world("hallway-1")
    for a in (world.start, world.exit, world.walls[0], world.route, world.targets[0].center):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 0


def test_world_error_is_a_value_error_with_source_field_and_reason(tmp_path):
    path = write(tmp_path, VALID.replace("radius = 0.3", "radius = -1"))
    with pytest.raises(ValueError) as info:
        load_world(path)
    e = info.value
    assert isinstance(e, WorldError)
    assert (e.source, e.field) == (str(path), "targets[0].radius")
    assert str(e) == f"{path}: targets[0].radius: must be > 0 [m], got -1"


def replace_line(start, new):
    """Return VALID with the (first) line starting with `start` replaced by `new`."""
    lines = VALID.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith(start))
    lines[i : i + 1] = [new] if new is not None else []
    return "\n".join(lines) + "\n"


WALLS_BLOCK = """walls = [
    [[0, 0], [4, 0], [4, 3], [0, 3], [0, 0]],
    [[2, 0], [2, 2]],
]"""

# (description, TOML text, field named in the message, words of the reason)
ERROR_CASES = [
    ("missing schema_version", replace_line("schema_version", None), "schema_version", "missing"),
    ("missing name", replace_line("name", None), "name", "missing required key"),
    ("missing description", replace_line("description", None), "description", "missing"),
    ("missing start", replace_line("start", None), "start", "missing required key"),
    ("missing walls", VALID.replace(WALLS_BLOCK + "\n", ""), "walls", "missing required key"),
    ("missing exit", replace_line("exit", None), "exit", "missing required key"),
    ("missing targets", VALID.split("[[targets]]")[0], "targets", "missing required key"),
    ("unknown top-level key", "colour = 'red'\n" + VALID, "colour", "unknown key"),
    (
        "unknown target key",
        VALID.replace("center = [3, 2]\n", "center = [3, 2]\nradus = 0.1\n"),
        "targets[1].radus",
        "unknown key",
    ),
    (
        "target without a centre",
        VALID.replace("center = [3, 1]", "radius = 0.2"),
        "targets[2].center",
        "missing required key",
    ),
    (
        "schema version 2",
        replace_line("schema_version", "schema_version = 2"),
        "schema_version",
        "unsupported schema version 2",
    ),
    (
        "schema version as text",
        replace_line("schema_version", 'schema_version = "1"'),
        "schema_version",
        "unsupported schema version '1'",
    ),
    (
        "schema version as float",
        replace_line("schema_version", "schema_version = 1.0"),
        "schema_version",
        "unsupported schema version 1.0",
    ),
    ("name not a string", replace_line("name", "name = 3"), "name", "must be a string, got 3"),
    ("name empty", replace_line("name", 'name = " "'), "name", "must not be empty"),
    (
        "description not a string",
        replace_line("description", "description = []"),
        "description",
        "must be a string",
    ),
    (
        "start with one number",
        replace_line("start", "start = [1]"),
        "start",
        "must be a point [x, y] of 2 numbers",
    ),
    ("start as text", replace_line("start", 'start = "here"'), "start", "must be a point"),
    (
        "start coordinate a bool",
        replace_line("start", "start = [true, 1]"),
        "start[0]",
        "must be a number, got True",
    ),
    (
        "start not finite",
        replace_line("start", "start = [nan, 1]"),
        "start[0]",
        "must be finite, got nan",
    ),
    (
        "start infinite",
        replace_line("start", "start = [1, -inf]"),
        "start[1]",
        "must be finite, got -inf",
    ),
    (
        "walls not a list",
        VALID.replace(WALLS_BLOCK, "walls = 5"),
        "walls",
        "must be a list of polylines, got 5",
    ),
    (
        "wall vertex with one number",
        VALID.replace("[[2, 0], [2, 2]]", "[[2, 0], [2, 1], [2, 2], [3]]"),
        "walls[1][3]",
        "must be a point [x, y] of 2 numbers [m], got [3]",
    ),
    (
        "wall coordinate as text",
        VALID.replace("[[2, 0], [2, 2]]", '[[2, 0], ["x", 2]]'),
        "walls[1][1][0]",
        "must be a number, got 'x'",
    ),
    (
        "wall coordinate infinite",
        VALID.replace("[[2, 0], [2, 2]]", "[[2, 0], [2, inf]]"),
        "walls[1][1][1]",
        "must be finite",
    ),
    (
        "polyline with one point",
        VALID.replace("[[2, 0], [2, 2]]", "[[2, 0]]"),
        "walls[1]",
        "must have at least 2 points, got 1",
    ),
    (
        "polyline of numbers, not points",
        VALID.replace("[[2, 0], [2, 2]]", "[2, 0]"),
        "walls[1][0]",
        "must be a point",
    ),
    (
        "exit with three points",
        replace_line("exit", "exit = [[2, 2], [2, 3], [2, 4]]"),
        "exit",
        "must be exactly 2 points, got 3",
    ),
    (
        "exit of zero length",
        replace_line("exit", "exit = [[2, 2], [2, 2]]"),
        "exit",
        "has zero length",
    ),
    (
        "exit point not finite",
        replace_line("exit", "exit = [[2, 2], [nan, 3]]"),
        "exit[1][0]",
        "must be finite",
    ),
    (
        "no targets",
        VALID.split("[[targets]]")[0] + "targets = []\n",
        "targets",
        "must list at least one target",
    ),
    (
        "targets not tables",
        VALID.split("[[targets]]")[0] + "targets = [[1, 2]]\n",
        "targets[0]",
        "must be a table",
    ),
    (
        "targets not a list",
        VALID.split("[[targets]]")[0] + "targets = 4\n",
        "targets",
        "must be an array of tables",
    ),
    (
        "target radius zero",
        VALID.replace("radius = 0.3", "radius = 0"),
        "targets[0].radius",
        "must be > 0 [m], got 0",
    ),
    (
        "target radius negative",
        VALID.replace("center = [3, 1]", "center = [3, 1]\nradius = -0.2"),
        "targets[2].radius",
        "must be > 0 [m], got -0.2",
    ),
    (
        "target radius infinite",
        VALID.replace("radius = 0.3", "radius = inf"),
        "targets[0].radius",
        "must be finite",
    ),
    (
        "target radius as text",
        VALID.replace("radius = 0.3", 'radius = "big"'),
        "targets[0].radius",
        "must be a number",
    ),
    (
        "target centre with three numbers",
        VALID.replace("center = [3, 2]", "center = [3, 2, 1]"),
        "targets[1].center",
        "must be a point",
    ),
    (
        "route with one point",
        replace_line("route", "route = [[1, 1]]"),
        "route",
        "must have at least 2 points, got 1",
    ),
    (
        "route point not finite",
        replace_line("route", "route = [[1, 1], [nan, 2]]"),
        "route[1][0]",
        "must be finite",
    ),
]


@pytest.mark.parametrize(
    ("text", "field", "reason"),
    [case[1:] for case in ERROR_CASES],
    ids=[case[0] for case in ERROR_CASES],
)
def test_invalid_world_file_is_rejected_naming_file_field_and_reason(tmp_path, text, field, reason):
    path = write(tmp_path, text)
    with pytest.raises(WorldError) as info:
        load_world(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {field}: "), message
    assert reason in message, message
    assert info.value.field == field


def test_toml_syntax_error_names_the_file_and_line(tmp_path):
    # The array opened on line 4 is found unclosed on line 5 (tomllib's report).
    text = VALID.replace("start = [1, 1]", "start = [1, 1")
    path = write(tmp_path, text)
    with pytest.raises(WorldError, match=r"invalid TOML: .*line 5") as info:
        load_world(path)
    assert str(info.value).startswith(f"{path}: ")


def test_missing_file_is_reported_with_its_path(tmp_path):
    path = tmp_path / "nowhere.toml"
    with pytest.raises(WorldError, match="no such file") as info:
        load_world(path)
    assert str(info.value).startswith(str(path))


def test_unknown_builtin_name_lists_the_builtins():
    with pytest.raises(WorldError, match="no built-in world 'hallway-9'.*hallway-1, hallway-2"):
        load_world("hallway-9")


def test_non_utf8_file_is_reported(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(VALID.replace("a small", "ein gr\xf6\xdfer").encode("latin-1"))
    with pytest.raises(WorldError, match="not UTF-8"):
        load_world(path)


def test_world_built_in_code_is_validated_like_a_file():
    with pytest.raises(WorldError, match=r"^<world>: walls\[0\]: must have at least 2 points"):
        World("w", "", [0, 0], [[[0, 0]]], [[0, 0], [1, 0]], [Target([1, 1])])
    with pytest.raises(WorldError, match=r"^<world>: targets\[0\]: must be a Target"):
        World("w", "", [0, 0], [], [[0, 0], [1, 0]], [([1, 1], 0.2)])
    with pytest.raises(WorldError, match=r"^<world>: radius: must be > 0 \[m\], got 0"):
        Target([1, 1], 0)


def test_world_equality_compares_contents_not_source():
    a = load_world("hallway-2")
    b = World.from_toml(a.to_toml(), source="elsewhere.toml")
    assert a == b and b.source == Path("elsewhere.toml")
    assert a != load_world("hallway-3")
    moved = World.from_dict({**a.to_dict(), "start": [0.5, 0.5]})
    assert moved != a


# --- round trips ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_world_round_trips_through_save_and_load(tmp_path, name):
    world = load_world(name)
    path = save_world(world, tmp_path / f"{name}.toml")
    again = load_world(path)
    assert again == world
    assert again.source == path


def test_round_trip_keeps_awkward_text_exact_floats_and_missing_route(tmp_path):
    world = World(
        name='odd "name" \\ ünïcode',
        description="line one\nline two\ttabbed \x7f",
        start=[-0.7, -0.0],  # -0.0 kept; 0.7 m from the walls (load_world checks)
        walls=[[[0, 0], [1e-300, 1 / 3]], [[2, 2], [9999.999999999998, 2]]],  # within ±1e4 m
        exit=[[0.1, 0.2], [0.3, 0.7]],
        targets=[Target([math.pi, math.e], 0.125), Target([1, 1])],
    )
    again = load_world(save_world(world, tmp_path / "odd.toml"))
    assert again == world
    assert again.route is None
    assert again.walls[0][1, 1] == 1 / 3  # the float is written exactly (repr), not rounded


def test_save_world_replaces_the_file_atomically(tmp_path, monkeypatch):
    path = save_world(load_world("hallway-1"), tmp_path / "w.toml")
    before = path.read_text()

    def failing_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr("vsrc.sim.world.os.replace", failing_replace)
    with pytest.raises(OSError, match="disk full"):
        save_world(load_world("hallway-2"), path)
    assert path.read_text() == before  # the old file is intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.toml"]  # no temporary file left


# --- the four built-in worlds follow the paper (docs/method.md §7) --------------------------------


def hallway_centreline(world):
    """The route's hallway part: entrance, turn 1 (target 2), turn 2 (target 3), mouth."""
    route = world.route
    i = next(k for k, p in enumerate(route) if np.array_equal(p, world.targets[1].center))
    centre = route[i - 1 : i + 3]
    assert np.array_equal(centre[2], world.targets[2].center)
    np.testing.assert_allclose(centre[3], world.exit.mean(axis=0), atol=1e-9)
    return centre


def turn_angles_deg(centre):
    """Signed heading changes at the inner vertices [deg], positive = left turn."""
    d = np.diff(centre, axis=0)
    heading = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    return (np.diff(heading) + 180.0) % 360.0 - 180.0


def hallway_polygon(world):
    centre = hallway_centreline(world)
    return np.vstack(
        [offset_polyline(centre, HALF_WIDTH), offset_polyline(centre, -HALF_WIDTH)[::-1]]
    )


def inside_polygon(p, polygon):
    """Even-odd ray casting, a plain reference for points strictly inside."""
    x, y = p
    inside = False
    for (x0, y0), (x1, y1) in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    return inside


def sample_polyline(points, step):
    out = []
    for a, b in zip(points[:-1], points[1:], strict=True):
        n = max(1, math.ceil(np.linalg.norm(b - a) / step))
        out.append(a + (b - a) * (np.arange(n)[:, None] / n))
    out.append(points[-1:])
    return np.vstack(out)


def test_the_four_worlds_differ_in_turn_directions_angles_and_leg_lengths():
    designs = {}
    for name in BUILTINS:
        centre = hallway_centreline(load_world(name))
        turns = tuple(np.round(turn_angles_deg(centre), 6))
        legs = tuple(np.round(np.linalg.norm(np.diff(centre, axis=0), axis=1), 6))
        assert len(turns) == 2 and all(30 <= abs(t) <= 150 for t in turns), (name, turns)
        assert all(3.0 <= leg <= 8.0 for leg in legs), (name, legs)
        designs[name] = (turns, legs)
    assert len({turns for turns, _ in designs.values()}) == 4
    assert len({legs for _, legs in designs.values()}) == 4
    all_turns = [t for turns, _ in designs.values() for t in turns]
    assert any(t > 0 for t in all_turns) and any(t < 0 for t in all_turns)  # left and right
    assert {90.0, 60.0, 120.0} <= {abs(t) for t in all_turns}  # right and non-right angles
    # The designs as written in the files' headers and the final report.
    assert designs["hallway-1"][0] == (90.0, -90.0)
    assert designs["hallway-3"][0] == (120.0, -90.0)


@pytest.mark.parametrize("name", BUILTINS)
def test_hallway_walls_are_the_centreline_offset_by_half_a_metre_with_mitres(name):
    world = load_world(name)
    centre = hallway_centreline(world)
    for wall, side in ((world.walls[1], +1), (world.walls[2], -1)):
        expected = offset_polyline(centre, side * HALF_WIDTH)
        # the hallway part is the wall minus its two straight runs to the boundary
        np.testing.assert_allclose(wall[1:-1], expected, atol=1e-8)
    # the exit spans the mouth exactly, from the left wall's end to the right wall's
    np.testing.assert_allclose(world.exit[0], world.walls[1][-2], atol=0)
    np.testing.assert_allclose(world.exit[1], world.walls[2][-2], atol=0)
    assert np.linalg.norm(world.exit[1] - world.exit[0]) == pytest.approx(1.0, abs=1e-8)


@pytest.mark.parametrize("name", BUILTINS)
def test_hallway_is_one_metre_wide_along_its_straight_legs(name):
    world = load_world(name)
    centre = hallway_centreline(world)
    turns = np.radians(np.abs(turn_angles_deg(centre)))
    # Near a turn the inner wall is cut short by 0.5·tan(θ/2) (the mitre); stay clear of that.
    cut = np.concatenate([[0.0], HALF_WIDTH * np.tan(turns / 2) + 0.05, [0.0]])
    left, right = world.walls[1], world.walls[2]
    seg_left = np.hstack([left[:-1], left[1:]])
    seg_right = np.hstack([right[:-1], right[1:]])
    for k in range(3):
        a, b = centre[k], centre[k + 1]
        length = np.linalg.norm(b - a)
        s = np.linspace(cut[k], length - cut[k + 1], 200)
        points = a + s[:, None] * (b - a) / length
        np.testing.assert_allclose(distance_to_segments(points, seg_left), 0.5, atol=1e-6)
        np.testing.assert_allclose(distance_to_segments(points, seg_right), 0.5, atol=1e-6)
    # and nothing narrows it anywhere, corners included
    everywhere = sample_polyline(centre, 0.005)
    assert distance_to_segments(everywhere, segments(world)).min() >= 0.5 - 1e-6


@pytest.mark.parametrize("name", BUILTINS)
def test_route_keeps_a_quarter_metre_clearance_from_every_wall(name):
    world = load_world(name)
    along = sample_polyline(world.route, 0.001)
    assert clearance(along, segments(world), ROBOT_RADIUS).min() >= 0.25
    assert np.array_equal(world.route[0], world.start)
    assert np.array_equal(world.route[-1], world.targets[3].center)
    for t in world.targets:  # the route visits every target centre
        assert any(np.array_equal(t.center, p) for p in world.route)


@pytest.mark.parametrize("name", BUILTINS)
def test_targets_sit_as_the_paper_describes(name):
    world = load_world(name)
    segs = segments(world)
    polygon = hallway_polygon(world)
    centre = hallway_centreline(world)
    t1, t2, t3, t4 = (t.center for t in world.targets)
    # target 1: open space near the start, outside the hallway
    assert np.linalg.norm(t1 - world.start) <= 5.0
    assert distance_to_segments(t1, segs) >= 1.5
    assert distance_to_segments(world.start, segs) >= 1.5
    assert not inside_polygon(t1, polygon)
    # targets 2 and 3: the hallway's two corners (the centreline's turning vertices), inside it
    for t, corner in ((t2, centre[1]), (t3, centre[2])):
        assert np.array_equal(t, corner)
        assert inside_polygon(t, polygon)
        assert distance_to_segments(t, segs) >= 0.5 - 1e-8  # coordinates rounded to 1e-9 m
    # target 4: about 1 m beyond the exit, straight out of the mouth
    a, b = world.exit
    assert signed_side(t4, a, b) == pytest.approx(1.0, abs=1e-8)
    u = np.dot(t4 - a, b - a) / np.dot(b - a, b - a)
    assert 0.0 < u < 1.0
    assert not inside_polygon(t4, polygon)
    assert distance_to_segments(t4, segs) >= 0.5


def proper_crossing(s, t):
    """Segments s, t (4-vectors) cross at a point interior to both (a plain reference)."""

    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    p0, p1, q0, q1 = s[:2], s[2:], t[:2], t[2:]
    d1, d2 = orient(q0, q1, p0), orient(q0, q1, p1)
    d3, d4 = orient(p0, p1, q0), orient(p0, p1, q1)
    return d1 * d2 < -1e-12 and d3 * d4 < -1e-12


@pytest.mark.parametrize("name", BUILTINS)
def test_walls_enclose_the_world_without_gaps_or_crossings(name):
    world = load_world(name)
    boundary = world.walls[0]
    assert np.array_equal(boundary[0], boundary[-1])  # closed
    lo, hi = boundary.min(axis=0), boundary.max(axis=0)
    boundary_segs = np.hstack([boundary[:-1], boundary[1:]])
    for wall in world.walls[1:]:
        # each hallway wall runs from the boundary to the boundary: no gap to slip through
        assert distance_to_segments(wall[[0, -1]], boundary_segs).max() <= 1e-12
        assert np.all((wall >= lo) & (wall <= hi))
    segs = segments(world)
    crossings = [
        (i, j)
        for i in range(len(segs))
        for j in range(i + 1, len(segs))
        if proper_crossing(segs[i], segs[j])
    ]
    assert crossings == []


@pytest.mark.parametrize("name", BUILTINS)
def test_open_rooms_are_six_to_ten_metres_across(name):
    world = load_world(name)
    lo = world.walls[0].min(axis=0)
    hi = world.walls[0].max(axis=0)
    start_room = world.walls[1][1, 0] - lo[0]  # boundary to the entrance face [m]
    far_room = hi[0] - max(world.walls[1][-1, 0], world.walls[2][-1, 0])  # mouth face to boundary
    assert 6.0 <= start_room <= 10.0
    assert 6.0 <= far_room <= 10.0
    assert 6.0 <= hi[1] - lo[1] <= 12.0
