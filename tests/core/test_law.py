"""vsrc.command and vsrc.evaluate: the five laws of docs/method.md §5, exactly."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tests.core import strategies as S
from tests.core.reference import reference_command
from vsrc import METHODS, Params, command, evaluate

TOL = 1e-9  # docs/method.md §5.4: every implementation agrees to 1e-9 m/s

HALLWAY_Q = [(-1 + 0.25 * i, y) for i in range(17) for y in (-0.5, 0.5)]

# docs/method.md §5.3 worked examples (Table I defaults):
# (stick, position, velocity, Q, expected per method).
WORKED = {
    "hallway": (
        (0.8, 0.3), (0, -0.1), (2, 0), HALLWAY_Q,
        {"C": (4, 1.5), "H": (4, 1.5), "R1": (0.347826, 0.130435),
         "R2": (4, 0.130435), "R3": (4, 0.260870)},
    ),
    "wall ahead": (
        (1, 0), (0, 0), (3, 0), [(1.2, 0), (1.2, 0.6), (0, -0.45)],
        {"C": (5, 0), "H": (5, 0), "R1": (0.378788, 0), "R2": (1.320346, 0), "R3": (1.320346, 0)},
    ),
    "backing away": (
        (-0.6, 0.2), (0, 0), (0, 0), [(0.3, 0), (0.3, 0.3)],
        {"C": (-3, 1), "H": (-3, 1), "R1": (-1, 0.333333), "R2": (-1, 1), "R3": (-3, 1)},
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", WORKED)
@pytest.mark.parametrize("method", METHODS)
def test_worked_examples_of_spec(case, method):
    """Each method reproduces the docs/method.md §5.3 table to its 6 printed decimals."""
    stick, p, v, q, expected = WORKED[case]
    np.testing.assert_allclose(command(method, stick, p, v, q), expected[method], atol=5e-7)
    ref, _ = reference_command(method, stick, p, v, q)
    np.testing.assert_allclose(ref, expected[method], atol=5e-7)


def test_hallway_diagnostics_by_hand():
    """Hallway case: d_o = 0.2 m to the lower wall, d = 2.3 m, so C_r = 1 - 0.2/2.3."""
    stick, p, v, q, _ = WORKED["hallway"]
    cmd = evaluate("R3", stick, p, v, q)
    assert cmd.risk == pytest.approx(1 - 0.2 / 2.3)
    np.testing.assert_allclose(cmd.x_axis, (0, -1), atol=1e-12)  # toward the lower wall
    np.testing.assert_allclose(cmd.y_axis, (1, 0), atol=1e-12)  # x̂ turned +90°
    assert cmd.risk_x == pytest.approx(1 - 0.4 / 2.3)  # stick pushes up: the upper wall counts
    assert cmd.risk_y == 0.0  # no wall point ahead or behind within the capsule's width
    assert cmd.riskiest_point.tolist() == [0.0, -0.5]  # the wall point beside the spine


@pytest.mark.slow
@settings(max_examples=3000, deadline=None)
@given(S.methods, S.sticks, S.vectors, S.velocities, S.obstacle_lists)
@example("R2", (1.0, 0.0), (0.0, 0.0), (0.0, 0.0), [(0.0, 0.0)])  # point at p, robot at rest
@example("R3", (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), [(0.0, 0.0)])  # ... and zero stick
@example("R3", (0.5, 0.0), (0.0, 0.0), (3.0, 0.0), [(0.1, 0.0)])  # on the spine, stick = P_c
@example("R2", (0.3, 0.3), (0.0, 0.0), (2.0, 0.0), [(1.0, 0.5), (1.0, -0.5)])  # equal-risk tie
def test_fast_path_equals_reference(method, stick, position, velocity, obstacles):
    """The compiled law equals the full-scan reference to 1e-9 m/s (docs/method.md §5.4)."""
    got = command(method, stick, position, velocity, obstacles)
    want, diag = reference_command(method, stick, position, velocity, obstacles)
    np.testing.assert_allclose(got, want, rtol=0, atol=TOL)
    cmd = evaluate(method, stick, position, velocity, obstacles)
    assert cmd.risk == diag["risk"]
    if method in ("R2", "R3") and diag["risk"] > 0:
        assert cmd.risk_x == pytest.approx(diag["risk_x"], abs=1e-12)
        assert cmd.risk_y == pytest.approx(diag["risk_y"], abs=1e-12)
        np.testing.assert_array_equal(cmd.riskiest_point, diag["riskiest_point"])


@pytest.mark.slow
@settings(max_examples=800, deadline=None)
@given(S.sticks, S.vectors, S.velocities, S.obstacle_lists)
def test_invariants(stick, position, velocity, obstacles):
    """0 ≤ risk ≤ 1; |V_d| ≤ S_c·S_h·|P|; R1 never faster than H; R3 ≥ R2 per local axis."""
    P = np.clip(stick, -1, 1)
    S_h = min(1.0, float(np.hypot(*P)) / 0.5)
    cmds = {m: evaluate(m, stick, position, velocity, obstacles) for m in METHODS}
    h = cmds["H"].velocity
    for m, c in cmds.items():
        assert 0.0 <= c.risk <= 1.0 and 0.0 <= c.risk_x <= 1.0 and 0.0 <= c.risk_y <= 1.0
        assert 0.0 <= c.scale_x <= 1.0 and 0.0 <= c.scale_y <= 1.0
        if m != "C":
            assert np.hypot(*c.velocity) <= 5.0 * S_h * np.hypot(*P) + 1e-12
    assert np.hypot(*cmds["R1"].velocity) <= np.hypot(*h) + 1e-12
    r2, r3 = cmds["R2"], cmds["R3"]
    np.testing.assert_array_equal(r2.x_axis, r3.x_axis)  # same frame: same riskiest point
    for axis in (r2.x_axis, r2.y_axis):
        assert abs(r3.velocity @ axis) >= abs(r2.velocity @ axis) - 1e-12


@settings(max_examples=300, deadline=None)
@given(S.methods, S.sticks, S.vectors, S.velocities, st.lists(S.vectors, max_size=20))
def test_out_of_reach_points_change_nothing(method, stick, position, velocity, offsets):
    """With no point within reach every R method equals H (and risk is 0)."""
    far = np.asarray(position) + 50.0 + np.abs(np.asarray(offsets, dtype=float).reshape(-1, 2))
    cmd = evaluate(method, stick, position, velocity, far)
    assert cmd.risk == 0.0 and cmd.riskiest_point is None
    if method != "C":
        np.testing.assert_allclose(cmd.velocity, command("H", stick, position, velocity), atol=0)


@settings(max_examples=300, deadline=None)
@given(
    st.floats(0, 2 * math.pi),  # direction to the obstacle
    st.floats(0.45, 3.0),  # its distance from the robot [m]: outside the capsule
    st.floats(0.05, 1.0),  # stick magnitude
    st.floats(0.0, 4.0),  # speed already moving away [m/s]
)
def test_r3_moving_straight_away_from_a_lone_obstacle_is_not_slowed(angle, dist, mag, speed):
    """A stick pointing straight away from the only obstacle gets H's command under R3."""
    u = np.array([math.cos(angle), math.sin(angle)])
    obstacle = [dist * u]
    stick = -mag * u
    velocity = -speed * u
    got = command("R3", stick, (0, 0), velocity, obstacle)
    np.testing.assert_allclose(got, command("H", stick, (0, 0), velocity), atol=1e-9)


def test_zero_stick_gives_zero_command_for_every_method():
    for m in METHODS:
        assert command(m, (0, 0), (0, 0), (1, 1), HALLWAY_Q).tolist() == [0.0, 0.0]


def test_stick_at_P_c_has_full_human_scale():
    """S_h = min(1, |P|/P_c) is exactly 1 at |P| = P_c (paper eq. 3)."""
    assert command("H", (0.5, 0), (0, 0), (0, 0)).tolist() == [2.5, 0.0]
    assert command("H", (0.25, 0), (0, 0), (0, 0)).tolist() == [0.625, 0.0]  # 5·0.5·0.25


def test_stick_is_clipped_per_axis():
    """Each axis is clipped to [-1, 1] before the law (docs/method.md §2)."""
    assert command("C", (3, -2), (0, 0), (0, 0)).tolist() == [5.0, -5.0]


def test_point_inside_capsule_stops_every_risk_method():
    """A point inside the critical region has risk 1 on every side: command 0."""
    for m in ("R1", "R2", "R3"):
        np.testing.assert_array_equal(command(m, (1, 1), (0, 0), (0, 0), [(0.1, 0.05)]), [0.0, 0.0])


def test_point_on_the_spine_takes_frame_from_robot_position():
    """q* on the spine: x̂ falls back to q* - p (docs/method.md §5.1)."""
    cmd = evaluate("R2", (0.0, 1.0), (0, 0), (3, 0), [(0.1, 0.0)])
    np.testing.assert_allclose(cmd.x_axis, (1, 0))


def test_point_at_robot_position_takes_frame_from_stick():
    cmd = evaluate("R2", (0.0, -1.0), (1, 1), (0, 0), [(1, 1)])
    np.testing.assert_allclose(cmd.x_axis, (0, -1))
    cmd = evaluate("R2", (0.0, 0.0), (1, 1), (0, 0), [(1, 1)])
    np.testing.assert_allclose(cmd.x_axis, (1, 0))


def test_equal_risk_tie_goes_to_lowest_index():
    """Two mirror-image points: the first listed fixes the frame."""
    a, b = (1.0, 0.5), (1.0, -0.5)
    assert evaluate("R2", (0.3, 0.3), (0, 0), (2, 0), [a, b]).riskiest_point.tolist() == list(a)
    assert evaluate("R2", (0.3, 0.3), (0, 0), (2, 0), [b, a]).riskiest_point.tolist() == list(b)


def test_inside_tie_goes_to_smallest_signed_distance():
    """Two points inside the capsule (both C = 1): the deeper one is q*."""
    cmd = evaluate("R2", (1, 0), (0, 0), (0, 0), [(0.15, 0.0), (0.05, 0.0)])
    assert cmd.riskiest_point.tolist() == [0.05, 0.0]


def test_no_points_and_one_point():
    assert command("R3", (1, 0), (0, 0), (0, 0), []).tolist() == [5.0, 0.0]
    assert command("R3", (1, 0), (0, 0), (0, 0), np.zeros((0, 2))).tolist() == [5.0, 0.0]
    assert command("R3", (1, 0), (0, 0), (0, 0), None).tolist() == [5.0, 0.0]
    # One point 0.3 m ahead at rest: d_o = 0.1, d = 0.3, C = 2/3 along x̂ (hand calculation).
    np.testing.assert_allclose(command("R3", (1, 0), (0, 0), (0, 0), [(0.3, 0)]), [5 / 3, 0])


def test_custom_params_change_the_law():
    """S_c scales every command; a wider band raises risk."""
    p = Params(S_c=2.0, d_c=1.0)
    np.testing.assert_allclose(command("C", (1, 0), (0, 0), (0, 0), params=p), [2.0, 0.0])
    # d_o = 0.3, d = 1.0: C = 0.7, so R1 = 2·1·0.3 (hand calculation).
    np.testing.assert_allclose(command("R1", (1, 0), (0, 0), (0, 0), [(0.5, 0)], p), [0.6, 0])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"method": "R4"}, "method must be one of C, H, R1, R2, R3, got 'R4'"),
        ({"method": None}, "method must be one of"),
        ({"stick": (np.nan, 0.2)}, "stick must be finite, got [nan, 0.2]"),
        ({"stick": (1, 2, 3)}, "stick is 3D but position and velocity and obstacles are 2D"),
        ({"position": (0, np.inf)}, "position must be finite"),
        ({"velocity": "fast"}, "velocity must be two numbers"),
        ({"velocity": (1e200, 0)}, "velocity is too large"),
        ({"obstacles": [(1, 2, 3)]}, "obstacles is 3D but stick and position and velocity are 2D"),
        ({"obstacles": [(1, 2), (np.nan, 0)]}, "obstacles must be finite, got [nan, 0.0] at row 1"),
        ({"params": {"S_c": 1}}, "params must be a vsrc.Params"),
    ],
)
def test_bad_input_raises_value_error_saying_what(kwargs, message):
    args = {"method": "R3", "stick": (1, 0), "position": (0, 0), "velocity": (0, 0),
            "obstacles": [(1, 0)], "params": None} | kwargs  # fmt: skip
    with pytest.raises(ValueError) as info:
        command(**args)
    assert message in str(info.value)
