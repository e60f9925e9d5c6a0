"""Point-robot dynamics (docs/method.md §6): acceleration cut to a_max, semi-implicit Euler."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vsrc.sim.dynamics import DT, step_robot


def test_from_rest_speed_grows_by_a_max_dt_per_tick():
    """35 m/s² × 0.01 s = 0.35 m/s a tick; the position uses the new velocity."""
    p, v = step_robot((0.0, 0.0), (0.0, 0.0), (5.0, 0.0), 35.0)
    assert v == pytest.approx((0.35, 0.0))
    assert p == pytest.approx((0.0035, 0.0))


def test_small_change_is_taken_at_once():
    p, v = step_robot((1.0, 1.0), (1.0, 0.0), (1.1, 0.1), 35.0)
    assert v == pytest.approx((1.1, 0.1))
    assert p == pytest.approx((1.011, 1.001))


def test_constant_velocity_invariant():
    """After 2 s at 2 m/s the robot is 4 m further (HighwayEnv-style invariant)."""
    p, v = (0.0, 0.0), (2.0, 0.0)
    for _ in range(int(round(2.0 / DT))):
        p, v = step_robot(p, v, (2.0, 0.0), 35.0)
    assert p == pytest.approx((4.0, 0.0))


def test_braking_from_5_m_s_takes_the_braking_distance():
    """From 5 m/s to rest at 35 m/s²: 15 ticks, about v²/(2a) = 0.357 m."""
    p, v = (0.0, 0.0), (5.0, 0.0)
    ticks = 0
    while v[0] > 0:
        p, v = step_robot(p, v, (0.0, 0.0), 35.0)
        ticks += 1
    assert ticks == 15
    assert p[0] == pytest.approx(5 * 5 / (2 * 35), abs=0.03)


@given(
    st.tuples(st.floats(-10, 10), st.floats(-10, 10)),
    st.tuples(st.floats(-10, 10), st.floats(-10, 10)),
)
def test_velocity_change_never_exceeds_a_max_dt(v0, cmd):
    _, v = step_robot((0.0, 0.0), v0, cmd, 35.0)
    assert math.hypot(v[0] - v0[0], v[1] - v0[1]) <= 35.0 * DT + 1e-12
