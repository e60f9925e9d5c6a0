"""Wall geometry: distances, contact (docs/method.md §7), side and crossing tests, offsets."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc.sim import (
    CONTACT_TOLERANCE,
    Target,
    World,
    clearance,
    crossed_segment,
    distance_to_segments,
    in_contact,
    load_world,
    offset_polyline,
    segments,
    signed_side,
)


def reference_distance(p, segs):
    """Plain loop: distance from one point to the nearest segment, one segment at a time."""
    best = math.inf
    px, py = float(p[0]), float(p[1])
    for ax, ay, bx, by in segs:
        dx, dy = bx - ax, by - ay
        dd = dx * dx + dy * dy
        t = 0.0 if dd == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / dd))
        best = min(best, math.hypot(px - (ax + t * dx), py - (ay + t * dy)))
    return best


UNIT_L = np.array([[0.0, 0.0, 2.0, 0.0], [2.0, 0.0, 2.0, 2.0]])  # an L: x axis, then up at x = 2


# --- segments and distances -------------------------------------------------------------------


def test_segments_lists_consecutive_vertex_pairs_wall_by_wall():
    world = World(
        "w",
        "",
        [0, 0],
        [[[0, 0], [1, 0], [1, 1]], [[5, 5], [6, 5]]],
        [[0, 1], [1, 1]],
        [Target([2, 2])],
    )
    assert segments(world).tolist() == [[0, 0, 1, 0], [1, 0, 1, 1], [5, 5, 6, 5]]


def test_segments_of_a_builtin_world_count_every_polyline_edge():
    world = load_world("hallway-1")
    segs = segments(world)
    assert segs.shape == (sum(len(w) - 1 for w in world.walls), 4)


def test_segments_of_a_wall_free_world_is_empty():
    world = World("open", "", [0, 0], [], [[0, 1], [1, 1]], [Target([2, 2])])
    assert segments(world).shape == (0, 4)


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((1.0, 0.5), 0.5),  # above the first leg: perpendicular foot at (1, 0)
        ((1.0, -0.3), 0.3),  # below it
        ((-3.0, 4.0), 5.0),  # nearest is the end (0, 0): 3-4-5 triangle
        ((3.0, 1.0), 1.0),  # right of the upright at x = 2
        ((4.0, 3.0), math.sqrt(5.0)),  # nearest is the end (2, 2): sqrt(2² + 1²)
        ((1.5, 1.0), 0.5),  # inside the L: 1 from the x axis, 0.5 from x = 2
        ((2.0, 0.0), 0.0),  # on the corner
    ],
)
def test_distance_to_segments_matches_hand_computed_values(point, expected):
    assert distance_to_segments(point, UNIT_L) == pytest.approx(expected, abs=1e-15)


def test_distance_to_segments_agrees_with_a_plain_loop_on_random_points():
    rng = np.random.default_rng(20240601)
    segs = rng.uniform(-5, 5, size=(60, 4))
    segs[7, 2:] = segs[7, :2]  # a zero-length segment acts as a point
    points = rng.uniform(-7, 7, size=(2000, 2))
    got = distance_to_segments(points, segs)
    want = np.array([reference_distance(p, segs) for p in points])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_distance_to_segments_agrees_with_a_plain_loop_on_a_builtin_world():
    world = load_world("hallway-3")
    segs = segments(world)
    rng = np.random.default_rng(7)
    points = rng.uniform([0, 0], [25, 12], size=(500, 2))
    want = np.array([reference_distance(p, segs) for p in points])
    np.testing.assert_allclose(distance_to_segments(points, segs), want, rtol=0, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-100, 100), min_size=2, max_size=2),
    st.lists(st.lists(st.floats(-100, 100), min_size=4, max_size=4), min_size=1, max_size=8),
)
def test_distance_to_segments_agrees_with_the_loop_for_any_point_and_segments(point, segs):
    got = float(distance_to_segments(point, segs))
    assert got == pytest.approx(reference_distance(point, segs), rel=1e-9, abs=1e-9)


def test_distance_to_segments_keeps_the_leading_shape_and_handles_empties():
    points = np.zeros((3, 4, 2))
    assert distance_to_segments(points, UNIT_L).shape == (3, 4)
    assert distance_to_segments(np.empty((0, 2)), UNIT_L).shape == (0,)
    assert distance_to_segments([1.0, 1.0], UNIT_L).shape == ()
    no_walls = distance_to_segments([[1.0, 1.0], [2.0, 2.0]], np.empty((0, 4)))
    assert no_walls.tolist() == [math.inf, math.inf]


def test_distance_to_segments_chunks_large_inputs_without_changing_the_answer(monkeypatch):
    rng = np.random.default_rng(3)
    segs = rng.uniform(-1, 1, size=(10, 4))
    points = rng.uniform(-2, 2, size=(1001, 2))
    whole = distance_to_segments(points, segs)
    monkeypatch.setattr("vsrc.sim.geometry._CHUNK", 70)  # 7 points per chunk
    np.testing.assert_array_equal(distance_to_segments(points, segs), whole)


@pytest.mark.parametrize(
    ("points", "segs", "message"),
    [
        ([1.0, 2.0, 3.0], UNIT_L, r"points must have shape \(\.\.\., 2\)"),
        (5.0, UNIT_L, r"points must have shape"),
        ([1.0, 2.0], [[0.0, 0.0, 1.0]], r"segs must have shape \(S, 4\)"),
        ([1.0, 2.0], [0.0, 0.0, 1.0, 1.0], r"segs must have shape \(S, 4\)"),
    ],
)
def test_distance_to_segments_rejects_bad_shapes(points, segs, message):
    with pytest.raises(ValueError, match=message):
        distance_to_segments(points, segs)


# --- clearance and contact (docs/method.md §7) ----------------------------------------------------


def test_clearance_is_distance_minus_robot_radius():
    # 0.5 m above the x-axis leg, robot radius 0.2 m: 0.3 m of clearance (hand calculation)
    assert clearance([1.0, 0.5], UNIT_L, robot_radius=0.2) == pytest.approx(0.3, abs=1e-15)
    assert clearance([1.0, 0.1], UNIT_L, robot_radius=0.2) == pytest.approx(-0.1, abs=1e-15)
    assert clearance([[1.0, 0.5], [3.0, 1.0]], UNIT_L).shape == (2,)


def test_contact_starts_one_millimetre_inside_the_robot_radius():
    R = 0.2
    assert CONTACT_TOLERANCE == 1e-3  # docs/method.md §7
    heights = np.array([0.25, R, R - 0.0005, R - 0.001 + 1e-9, R - 0.001 - 1e-9, 0.05, 0.0])
    points = np.column_stack([np.full_like(heights, 1.0), heights])
    assert in_contact(points, UNIT_L, R).tolist() == [False] * 4 + [True] * 3


def test_contact_with_no_walls_is_never():
    assert not in_contact([0.0, 0.0], np.empty((0, 4)))


# --- signed side and crossing -----------------------------------------------------------------


def test_signed_side_is_the_signed_distance_left_positive():
    a, b = [0.0, 0.0], [2.0, 0.0]
    got = signed_side([[5.0, 3.0], [1.0, -0.5], [-1.0, 0.0]], a, b)
    assert got.tolist() == [3.0, -0.5, 0.0]
    # along the diagonal a→b = (1, 1)/√2, the point (0, 1) is 1/√2 to the left
    assert signed_side([0.0, 1.0], [0.0, 0.0], [3.0, 3.0]) == pytest.approx(1 / math.sqrt(2))
    assert signed_side([1.0, 0.0], [2.0, 0.0], [0.0, 0.0]) == 0.0


def test_signed_side_rejects_a_zero_length_segment():
    with pytest.raises(ValueError, match="a and b must be distinct"):
        signed_side([1.0, 1.0], [2.0, 2.0], [2.0, 2.0])


A, B = np.array([0.0, 0.0]), np.array([2.0, 0.0])  # a segment on the x axis


@pytest.mark.parametrize(
    ("p0", "p1", "crossed"),
    [
        ((1.0, -1.0), (1.0, 1.0), True),  # straight through the middle, going left
        ((1.0, 1.0), (1.0, -1.0), True),  # and back, going right
        ((-1.0, -1.0), (1.0, 1.0), True),  # diagonally through the end a = (0, 0)
        ((3.0, -1.0), (3.0, 1.0), False),  # past the end b: the line, not the segment
        ((1.0, 0.5), (1.5, 2.0), False),  # stays on the left
        ((0.5, 0.0), (1.5, 0.0), False),  # slides along the segment
        ((1.0, -1.0), (1.0, 0.0), False),  # stops on it: still on the right (side ≤ 0)
        ((1.0, 0.0), (1.0, 1.0), True),  # leaves it to the left: now across
        ((1.0, 0.0), (1.0, -1.0), False),  # leaves it to the right: never crossed
        ((1.0, 1.0), (1.0, 1.0), False),  # no move
        ((-5.0, -0.1), (7.0, 0.1), True),  # a long shallow move through the middle x = 1
    ],
)
def test_crossed_segment_cases(p0, p1, crossed):
    assert crossed_segment(p0, p1, A, B) is crossed


def test_touching_the_exit_and_turning_back_is_no_crossing_but_passing_is_one():
    touch_and_back = np.array([[1.0, -1.0], [1.0, 0.0], [1.0, -1.0]])
    passing_through = np.array([[1.0, -1.0], [1.0, 0.0], [1.0, 1.0]])
    for path, count in ((touch_and_back, 0), (passing_through, 1)):
        moves = crossed_segment(path[:-1], path[1:], A, B)
        assert moves.dtype == bool and int(moves.sum()) == count


def test_crossed_segment_broadcasts_like_the_scalar_calls():
    rng = np.random.default_rng(11)
    p0 = rng.uniform(-3, 3, size=(400, 2))
    p1 = rng.uniform(-3, 3, size=(400, 2))
    a, b = np.array([-1.0, 0.5]), np.array([2.0, -1.0])
    got = crossed_segment(p0, p1, a, b)
    assert got.shape == (400,)
    assert got.tolist() == [crossed_segment(q0, q1, a, b) for q0, q1 in zip(p0, p1, strict=True)]
    assert 0 < got.sum() < 400  # the random moves do include both outcomes


def test_crossing_the_exit_going_out_ends_on_its_positive_side():
    world = load_world("hallway-1")
    a, b = world.exit
    inside, outside = world.route[-2] - [0.3, 0.0], world.targets[3].center  # last leg heads +x
    assert crossed_segment(inside, outside, a, b)
    assert signed_side(outside, a, b) > 0 > signed_side(inside, a, b)


# --- mitred offsets ---------------------------------------------------------------------------


def test_offset_polyline_mitres_a_right_angle():
    # left turn at (2, 0): the left (inner) wall meets at (1.5, 0.5), the right (outer) at
    # (2.5, -0.5) — both 0.5 from each leg (hand calculation)
    v = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]]
    assert offset_polyline(v, 0.5).tolist() == [[0.0, 0.5], [1.5, 0.5], [1.5, 2.0]]
    assert offset_polyline(v, -0.5).tolist() == [[0.0, -0.5], [2.5, -0.5], [2.5, 2.0]]


@pytest.mark.parametrize("turn_deg", [-150, -120, -60, -30, 30, 45, 60, 90, 120, 150])
def test_offset_polyline_stays_exactly_offset_from_both_legs(turn_deg):
    theta = math.radians(turn_deg)
    v = np.array([[0.0, 0.0], [3.0, 0.0], [3.0 + 3 * math.cos(theta), 3 * math.sin(theta)]])
    for offset in (0.5, -0.5):
        w = offset_polyline(v, offset)
        for k in range(2):  # the offset line of leg k is |offset| from leg k's line
            d = (v[k + 1] - v[k]) / np.linalg.norm(v[k + 1] - v[k])
            n = np.array([-d[1], d[0]])
            for q in (w[k], w[k + 1]):
                assert np.dot(q - v[k], n) == pytest.approx(offset, abs=1e-12)
        # the mitre vertex lies |offset| / cos(θ/2) from the centreline vertex
        mitre = np.linalg.norm(w[1] - v[1])
        assert mitre == pytest.approx(0.5 / math.cos(theta / 2), abs=1e-12)


def test_offset_polyline_rejects_degenerate_input():
    with pytest.raises(ValueError, match="K >= 2"):
        offset_polyline([[0.0, 0.0]], 0.5)
    with pytest.raises(ValueError, match=r"points\[1\] and points\[2\] coincide"):
        offset_polyline([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0]], 0.5)
    with pytest.raises(ValueError, match=r"reverses at points\[1\]"):
        offset_polyline([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]], 0.5)
