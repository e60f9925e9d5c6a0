"""Solid walls (docs/method.md §6): the centre kept >= r_s = R − 1 mm from every wall.

Hand-worked cases of the rule (head-on stop, sliding, a corner, tunnelling, an end
point), a property test over random walls and moves, trials (C into a wall stays
in the world and accrues contact; R1–R3 never touch), ghost walls as before, bit
for bit, and the ``walls`` argument's checks.
"""

import hashlib
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from vsrc.core.params import Params
from vsrc.engine.trial import Flight, run_trial
from vsrc.pilots import ReplayPilot, SyntheticPilot
from vsrc.pilots.adversarial import adversarial_pilots
from vsrc.sim.contact import nearest_distance, solid_move
from vsrc.sim.dynamics import DT, step_robot
from vsrc.sim.geometry import CONTACT_TOLERANCE, crossed_segment, segments
from vsrc.sim.world import load_world, world_names

R_S = 0.2 - CONTACT_TOLERANCE  # 0.199 m
A_MAX = 35.0


def segs(*rows):
    return np.ascontiguousarray(np.array(rows, dtype=np.float64).reshape(-1, 4))


def distance(p, s):
    return float(nearest_distance(np.array([p], dtype=np.float64), s)[0])


FLOOR = segs([-5.0, 0.0, 5.0, 0.0])  # a wall along the x axis


# --- hand-worked cases ------------------------------------------------------------------


def test_head_on_the_robot_stops_at_r_s():
    """3 cm from r_s at 5 m/s (5 cm a tick): it moves 3 cm, to r_s exactly, and stops."""
    p, v = step_robot((0.0, R_S + 0.03), (0.0, -5.0), (0.0, -5.0), A_MAX, segs=FLOOR, r_s=R_S)
    assert p[0] == 0.0
    assert p[1] == pytest.approx(R_S, abs=1e-15)
    assert distance(p, FLOOR) >= R_S
    assert v == (0.0, 0.0)
    p2, v2 = step_robot(p, v, (0.0, -5.0), A_MAX, segs=FLOOR, r_s=R_S)  # pushing on
    assert p2 == p and v2 == (0.0, 0.0)


def test_far_from_any_wall_the_move_is_the_ghost_one_to_the_bit():
    free = step_robot((0.0, 2.0), (1.3, -0.7), (5.0, -5.0), A_MAX, segs=FLOOR, r_s=R_S)
    assert free == step_robot((0.0, 2.0), (1.3, -0.7), (5.0, -5.0), A_MAX)


def test_sliding_at_45_degrees_keeps_the_tangential_part_exactly():
    """Touching the wall, pushed at 45°: the normal part goes, the tangential stays."""
    p, v = step_robot((0.0, R_S), (3.0, -3.0), (3.0, -3.0), A_MAX, segs=FLOOR, r_s=R_S)
    assert v == (3.0, 0.0)
    assert p == (pytest.approx(0.03, abs=1e-15), pytest.approx(R_S, abs=1e-15))


def test_a_45_degree_hit_mid_tick_slides_the_rest_of_the_tick():
    """Hit after 40 % of the move; then the tangential 3 m/s for the remaining 60 %:
    the x advance is the whole tick's 3 cm. (The normal at the hit point is (0, 1) to
    rounding, ~1e-17: the tangential part is kept to ~1e-14.)"""
    p, v = step_robot((0.0, R_S + 0.012), (3.0, -3.0), (3.0, -3.0), A_MAX, segs=FLOOR, r_s=R_S)
    assert v == (pytest.approx(3.0, abs=1e-13), pytest.approx(0.0, abs=1e-13))
    assert p[0] == pytest.approx(0.03, abs=1e-12)
    assert p[1] == pytest.approx(R_S, abs=1e-12)


CORNER = segs([0.0, 5.0, 0.0, 0.0], [0.0, 0.0, 5.0, 0.0])  # walls x = 0 and y = 0


def zero(v):  # to rounding: the normals at a corner are exact to ~1e-16
    return v == (pytest.approx(0.0, abs=1e-13), pytest.approx(0.0, abs=1e-13))


def test_inside_a_90_degree_corner_both_components_are_removed():
    p, v = step_robot((R_S, R_S), (-2.0, -2.0), (-2.0, -2.0), A_MAX, segs=CORNER, r_s=R_S)
    assert zero(v)
    assert p == (pytest.approx(R_S, abs=1e-15), pytest.approx(R_S, abs=1e-15))


def test_along_one_wall_of_the_corner_into_the_other_stops_there():
    """Sliding down the x = 0 wall at 5 m/s into the floor: stops at r_s from both."""
    p, v = (R_S, R_S + 0.02), (-1.0, -5.0)
    p, v = step_robot(p, v, v, A_MAX, segs=CORNER, r_s=R_S)
    assert zero(v)
    assert p == (pytest.approx(R_S, abs=1e-15), pytest.approx(R_S, abs=1e-15))


def test_tunnelling_at_5_m_s_through_a_segment_is_refused():
    """5 m/s × 10 ms = 5 cm. With R − 1 mm a tick cannot jump the 0.398 m band; with a
    thin robot (r_s = 1 mm) the end of the move is 2.5 cm beyond the wall, where a
    check of the end position alone would accept it: the swept test refuses."""
    p, v = step_robot((0.0, R_S), (0.0, -5.0), (0.0, -5.0), A_MAX, segs=FLOOR, r_s=R_S)
    assert p[1] >= R_S - 1e-15 and v == (0.0, 0.0)
    r_thin = 1e-3
    x, y, vx, vy = solid_move(0.0, 0.025, 0.0, -5.0, DT, FLOOR, r_thin)
    assert not crossed_segment((0.0, 0.025), (x, y), FLOOR[0, :2], FLOOR[0, 2:])
    assert y == pytest.approx(r_thin, abs=1e-15) and (vx, vy) == (0.0, 0.0)
    # A thin oblique segment, crossed diagonally at 5 m/s by a thin robot.
    thin = segs([0.0, -0.01, 0.0, 0.01])
    x, y, vx, vy = solid_move(-0.02, -0.02, 3.5355, 3.5355, DT, thin, r_thin)
    assert not crossed_segment((-0.02, -0.02), (x, y), thin[0, :2], thin[0, 2:])
    assert distance((x, y), thin) >= r_thin - 1e-12


def test_end_point_contact_is_radial():
    """Head-on into the end (1, 0) of a segment: stops at 1 + r_s. Off-centre: the
    velocity loses its part along the radius from the end point, nothing else."""
    wall = segs([0.0, 0.0, 1.0, 0.0])
    p, v = (1.0 + R_S + 0.01, 0.0), (-5.0, 0.0)
    p, v = step_robot(p, v, v, A_MAX, segs=wall, r_s=R_S)
    assert p == (pytest.approx(1.0 + R_S, abs=1e-15), 0.0) and v == (0.0, 0.0)
    # touching the end point at 45°, moving in -x: keeps the part tangent to the circle
    c = R_S / math.sqrt(2.0)
    start = (1.0 + c, c)
    x, y, vx, vy = solid_move(*start, -2.0, 0.0, DT, wall, R_S)
    n = (1 / math.sqrt(2.0), 1 / math.sqrt(2.0))
    assert (vx, vy) == (pytest.approx(-1.0, abs=1e-12), pytest.approx(1.0, abs=1e-12))
    assert vx * n[0] + vy * n[1] == pytest.approx(0.0, abs=1e-12)
    assert distance((x, y), wall) >= R_S - 1e-12


# --- the property: never closer than r_s, never across ------------------------------------

coord = st.floats(-1.0, 1.0, allow_nan=False)
speed = st.floats(-6.0, 6.0, allow_nan=False)
segment = st.tuples(coord, coord, coord, coord).filter(
    lambda s: math.hypot(s[2] - s[0], s[3] - s[1]) > 1e-3
)


@settings(max_examples=300, deadline=None)
@given(
    walls=st.lists(segment, min_size=1, max_size=5),
    start=st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)),
    v0=st.tuples(speed, speed),
    sticks=st.lists(st.tuples(speed, speed), min_size=1, max_size=30),
    r_s=st.sampled_from([R_S, 0.05, 0.01, 1e-3]),
)
def test_the_centre_never_comes_closer_than_r_s_nor_crosses_a_wall(walls, start, v0, sticks, r_s):
    s = segs(*walls)
    assume(distance(start, s) >= r_s)
    p, v = start, v0
    for command in sticks:
        q, v = step_robot(p, v, command, A_MAX, segs=s, r_s=r_s)
        assert distance(q, s) >= r_s - 1e-9
        for a in s:
            assert not crossed_segment(p, q, a[:2], a[2:])
        assert math.hypot(*v) <= math.hypot(*v0) + A_MAX * DT * len(sticks) + 1e-9
        p = q


# --- trials -------------------------------------------------------------------------------


def test_full_stick_up_under_c_stays_in_hallway_1_and_accrues_contact():
    world = load_world("hallway-1")
    outer = world.walls[0]
    trial = run_trial(world, "C", ReplayPilot([(0.0, 1.0)] * 600), max_time=6.0)
    c = trial.columns
    assert c["x"].min() >= outer[:, 0].min() and c["x"].max() <= outer[:, 0].max()
    assert c["y"].min() >= outer[:, 1].min() and c["y"].max() <= outer[:, 1].max()
    d = nearest_distance(np.ascontiguousarray(np.column_stack([c["x"], c["y"]])), segments(world))
    assert d.min() >= R_S - 1e-9
    # it reaches the wall after ~1.3 s and stays pressed on it: contact most of the trial
    assert trial.metrics.t_collision > 4.0
    assert c["contact"][-1] and (np.abs(c["vy"][-100:]) == 0).all()
    ghost = run_trial(world, "C", ReplayPilot([(0.0, 1.0)] * 600), max_time=6.0, walls="ghost")
    assert ghost.metrics.t_collision == pytest.approx(0.08)  # what ghost walls counted


def _digest(trial) -> str:
    m = hashlib.sha256()
    for k in ("x", "y", "vx", "vy", "cmd_x", "cmd_y", "contact", "clearance"):
        m.update(np.ascontiguousarray(trial.columns[k]).tobytes())
    return m.hexdigest()[:16]


GHOST_PINS = [  # flown on the code before solid walls (commit 02e546c)
    ("hallway-1", "C", lambda: ReplayPilot([(0.0, 1.0)] * 600), 6.0, None,
     (5.99, 29.61750000000029, 0.08, 0.0), False, "39d87116434a2c6e"),
    ("hallway-1", "C", lambda: ReplayPilot([(1.0, 0.3)] * 600), 6.0, None,
     (5.99, 30.905396538563686, 0.77, 13.40200115981909), False, "17dd7f11fe9933ee"),
    ("hallway-2", "R3", lambda: SyntheticPilot(), 60.0, 3,
     (13.85, 24.643263437363952, 0.0, 0.0), True, "d47db5c4f5a29f96"),
    ("hallway-4", "C", lambda: SyntheticPilot(), 60.0, 7,
     (11.61, 23.604111166281445, 0.0, 0.0), True, "f8b3ed0f639676a5"),
]  # fmt: skip


@pytest.mark.parametrize("engine", ["python", "auto"])
@pytest.mark.parametrize("case", GHOST_PINS, ids=lambda c: f"{c[0]}-{c[1]}-{c[4]}")
def test_ghost_walls_reproduce_the_trials_of_before_bit_for_bit(case, engine):
    world, method, pilot, max_time, seed, metrics, completed, digest = case
    trial = run_trial(world, method, pilot(), seed=seed, max_time=max_time, engine=engine,
                      walls="ghost")  # fmt: skip
    assert tuple(trial.metrics.as_dict().values()) == metrics
    assert trial.completed is completed
    assert _digest(trial) == digest


@pytest.mark.parametrize("world", world_names())
def test_r1_r2_r3_with_the_synthetic_pilot_never_touch_solid_walls(world):
    for method in ("R1", "R2", "R3"):
        for seed in range(3):
            trial = run_trial(world, method, SyntheticPilot(), seed=seed, max_time=60.0)
            assert trial.completed
            assert not trial.columns["contact"].any(), (world, method, seed)
            assert trial.columns["clearance"].min() > -CONTACT_TOLERANCE + 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("world", world_names())
def test_r1_r2_r3_under_adversarial_sticks_never_touch_solid_walls(world):
    for name, pilot in adversarial_pilots(seed=world_names().index(world)):
        for method in ("R1", "R2", "R3"):
            c = run_trial(world, method, pilot, max_time=30.0, walls="solid").columns
            assert not c["contact"].any(), (world, method, name, float(c["clearance"].min()))


# --- the argument ------------------------------------------------------------------------


@pytest.mark.parametrize("bad", ["Solid", "none", "", None, 1, True])
def test_an_invalid_walls_value_is_refused_naming_walls_and_the_value(bad):
    world = load_world("hallway-1")
    with pytest.raises(ValueError, match=r"walls must be 'solid' or 'ghost', got") as info:
        run_trial(world, "C", ReplayPilot([(1.0, 0.0)]), max_time=0.1, walls=bad)
    assert repr(bad) in str(info.value)
    with pytest.raises(ValueError, match=r"walls must be") as info:
        Flight(world, "C", Params(), walls=bad)
    assert repr(bad) in str(info.value)


def test_flight_defaults_to_solid_walls():
    flight = Flight(load_world("hallway-1"), "C", Params())
    assert flight.walls == "solid"
    for _ in range(600):
        flight.tick((0.0, 1.0), False)
    assert flight.result().metrics.t_collision > 4.0
