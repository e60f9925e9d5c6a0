"""RateController beyond the paper: rate limiter, latency and margin, stale data, override."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.core import strategies as S
from tests.core.reference import reference_command
from vsrc import Params, RateController, command, evaluate
from vsrc.core.controller import CONTROLLER_METHODS, DEFAULT_SCALE_RATE

WALL = np.column_stack([np.linspace(-3, 3, 601), np.full(601, 0.45)])  # a wall 0.45 m above


# --- rate limiter -------------------------------------------------------------------


@pytest.mark.parametrize("method", ["R1", "R2", "R3"])
def test_rl_method_is_its_law_with_the_default_rate(method):
    """X-RL steps exactly like X with scale_rate = DEFAULT_SCALE_RATE, from the same state."""
    assert f"{method}-RL" in CONTROLLER_METHODS
    limited = RateController(f"{method}-RL", obstacles=WALL)
    assert limited.scale_rate == DEFAULT_SCALE_RATE == 0.25
    explicit = RateController(method, obstacles=WALL, scale_rate=0.25)
    plain = RateController(method, obstacles=WALL)
    rise = False
    for k in range(60):  # pushed at the wall, then far from it: the limiter acts on the way out
        y = 0.2 if k < 20 else -3.0
        args = ((0.3, 1.0), (0.0, y), (0.5, 1.0))
        a, b = limited.step(*args, t=0.01 * k), explicit.step(*args, t=0.01 * k)
        c = plain.step(*args, t=0.01 * k)
        np.testing.assert_array_equal(a.velocity, b.velocity)
        assert np.hypot(*a.velocity) <= np.hypot(*c.velocity) + 1e-12
        rise |= bool(np.hypot(*a.velocity) < np.hypot(*c.velocity) - 1e-6)
    assert rise  # the path made the limiter bite at least once


def test_unknown_method_is_named():
    with pytest.raises(ValueError, match="R3-RL"):
        RateController("R4")


def test_scale_falls_at_once_and_rises_at_the_set_rate():
    """Pushing into the wall the law allows σ = 1/3 at once; away from it σ climbs 0.01 a tick."""
    ctl = RateController("R1", obstacles=[(0.3, 0.0)], scale_rate=1.0)
    law = command("R1", (1, 0), (0, 0), (0, 0), [(0.3, 0.0)])  # C = 2/3: σ_law = 1/3
    cmd = ctl.step((1, 0), (0, 0), (0, 0), t=0.0)
    np.testing.assert_allclose(cmd.velocity, law)  # falls at once
    assert cmd.limit == 1.0
    # Far from the point the law allows σ_law = 1; the limited scale climbs by 0.01 a tick.
    for k in range(1, 6):
        cmd = ctl.step((1, 0), (10, 0), (0, 0), t=0.01 * k)
        assert np.hypot(*cmd.velocity) == pytest.approx(5.0 * (1 / 3 + 0.01 * k))
        assert cmd.limit == pytest.approx(1 / 3 + 0.01 * k)
    cmd = ctl.step((1, 0), (10, 0), (0, 0), t=1.0)  # 0.95 s later: back at full scale
    assert cmd.limit == 1.0 and cmd.velocity[0] == pytest.approx(5.0)


def test_limiter_uses_dt_when_no_time_is_given():
    ctl = RateController("R1", obstacles=[(0.3, 0.0)], scale_rate=2.0, dt=0.05)
    ctl.step((1, 0), (0, 0), (0, 0))
    cmd = ctl.step((1, 0), (10, 0), (0, 0))
    assert cmd.limit == pytest.approx(1 / 3 + 0.1)


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from(["R1", "R2", "R3"]),
    st.lists(st.tuples(S.sticks, S.vectors, S.velocities), min_size=1, max_size=25),
    st.floats(0.0, 5.0),
)
def test_limited_command_never_exceeds_the_law_on_either_local_axis(method, ticks, rate):
    ctl = RateController(method, obstacles=WALL, scale_rate=rate)
    for stick, position, velocity in ticks:
        cmd = ctl.step(stick, position, velocity)
        law = evaluate(method, stick, position, velocity, WALL)
        for axis in (law.x_axis, law.y_axis):
            assert abs(cmd.velocity @ axis) <= abs(law.velocity @ axis) + 1e-12
        assert 0.0 <= cmd.limit <= 1.0


def test_limiter_leaves_c_and_h_alone():
    for m in ("C", "H"):
        ctl = RateController(m, obstacles=WALL, scale_rate=0.1)
        for k in range(5):
            cmd = ctl.step((0.3 * k / 4, 0.2), (0, 0), (1, 0))
            np.testing.assert_allclose(cmd.velocity, command(m, (0.3 * k / 4, 0.2), (0, 0), (1, 0)))


# --- latency and margin -------------------------------------------------------------


def test_latency_and_margin_geometry_by_hand():
    """V = (2, 0), latency 0.1 s, margin 0.1 m: spine 4/70 + 0.2 m long, radius 0.3 m.

    A point at (0.8, 0): d_o = 0.8 − (4/70 + 0.2) − 0.3, C = 1 − d_o/2.3 (hand calculation).
    """
    p = Params(latency=0.1, margin=0.1)
    d_o = 0.8 - (4 / 70 + 0.2) - 0.3
    cmd = evaluate("R1", (1, 0), (0, 0), (2, 0), [(0.8, 0.0)], p)
    assert cmd.risk == pytest.approx(1 - d_o / 2.3)
    # Without them the paper's law: d_o = 0.8 − 4/70 − 0.2.
    assert evaluate("R1", (1, 0), (0, 0), (2, 0), [(0.8, 0.0)]).risk == pytest.approx(
        1 - (0.8 - 4 / 70 - 0.2) / 2.3
    )


def test_margin_makes_a_near_point_count_as_inside():
    """A point 0.25 m away: outside the 0.2 m disk, inside it with a 0.1 m margin (stop)."""
    assert command("R3", (1, 0), (0, 0), (0, 0), [(0.25, 0)])[0] > 0
    assert command("R3", (1, 0), (0, 0), (0, 0), [(0.25, 0)], Params(margin=0.1))[0] == 0


@settings(max_examples=500, deadline=None)
@given(
    S.methods, S.sticks, S.vectors, S.velocities, S.obstacle_lists,
    st.floats(0, 0.5), st.floats(0, 0.3),
)  # fmt: skip
def test_latency_and_margin_fast_path_equals_reference(
    method, stick, position, velocity, obstacles, latency, margin
):
    p = Params(latency=latency, margin=margin)
    want, _ = reference_command(method, stick, position, velocity, obstacles, p)
    got = command(method, stick, position, velocity, obstacles, p)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


# --- stale data ---------------------------------------------------------------------


def test_stale_data_stops_and_fresh_data_resumes():
    ctl = RateController("R3", max_data_age=0.1)
    assert ctl.step((1, 0), (0, 0), (0, 0), t=0.0).status == "stale-data"  # no scan yet
    cmd = ctl.step((1, 0), (0, 0), (0, 0), [(3, 3)], t=0.01)
    assert cmd.status == "ok" and cmd.velocity[0] > 0
    assert ctl.step((1, 0), (0, 0), (0, 0), t=0.11).status == "ok"  # 0.10 s old: still fresh
    cmd = ctl.step((1, 0), (0, 0), (0, 0), t=0.12)
    assert cmd.status == "stale-data" and cmd.velocity.tolist() == [0.0, 0.0]
    cmd = ctl.step((1, 0), (0, 0), (0, 0), [(3, 3)], t=0.2, scan_time=0.19)
    assert cmd.status == "ok" and cmd.velocity[0] > 0


def test_an_empty_scan_is_fresh_free_space():
    ctl = RateController("R3", max_data_age=0.1)
    cmd = ctl.step((1, 0), (0, 0), (0, 0), np.zeros((0, 2)), t=0.0)
    assert cmd.status == "ok" and cmd.velocity[0] == pytest.approx(5.0)


def test_held_scan_is_used_until_the_next_one():
    """A scan given once keeps acting on later ticks; a new one replaces it."""
    ctl = RateController("R1")
    ctl.step((1, 0), (0, 0), (0, 0), [(0.3, 0)])
    held = ctl.step((1, 0), (0, 0), (0, 0))
    assert held.risk == pytest.approx(2 / 3)
    assert ctl.step((1, 0), (0, 0), (0, 0), np.zeros((0, 2))).risk == 0.0


def test_scan_time_in_the_future_of_t_and_bad_time_fail_safe():
    """A scan stamped after the step's own time is refused (it was "fresh" before issue 10)."""
    ctl = RateController("R3", max_data_age=0.1)
    cmd = ctl.step((1, 0), (0, 0), (0, 0), [], t=1.0, scan_time=1.05)
    assert cmd.status == "invalid-input" and cmd.detail.startswith("scan_time must not be after t")
    assert cmd.velocity.tolist() == [0.0, 0.0]
    cmd = ctl.step((1, 0), (0, 0), (0, 0), t=math.nan)
    assert cmd.status == "invalid-input" and cmd.detail.startswith("t must be finite")


# --- override ------------------------------------------------------------------------


def test_override_bypasses_risk_and_is_reported():
    """A phantom obstacle inside the capsule stops R3; the override gives H's command."""
    ctl = RateController("R3", obstacles=[(0.1, 0.0)])
    assert ctl.step((1, 0), (0, 0), (0, 0)).velocity.tolist() == [0.0, 0.0]
    cmd = ctl.step((1, 0), (0, 0), (0, 0), override=True)
    assert cmd.status == "override"
    np.testing.assert_allclose(cmd.velocity, command("H", (1, 0), (0, 0), (0, 0)))


def test_override_bypasses_stale_data_but_not_bad_input():
    ctl = RateController("R3", max_data_age=0.1)
    assert ctl.step((1, 0), (0, 0), (0, 0), override=True).status == "override"
    bad = ctl.step((math.nan, 0), (0, 0), (0, 0), override=True)
    assert bad.status == "invalid-input" and bad.velocity.tolist() == [0.0, 0.0]
