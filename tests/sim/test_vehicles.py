"""The built-in vehicles beyond the point mass: lag and px4-like (vsrc.sim.lag,
vsrc.sim.multicopter), their specs, their limits and their resets."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc.sim.multicopter import GRAVITY
from vsrc.sim.plants import Lag, LagParams, Px4Like, Px4LikeParams, make_vehicle, vehicle_spec

DT = 0.01


def _fly(plant, commands, v0=(0.0, 0.0)):
    plant.reset(np.zeros(2), np.array(v0, dtype=float))
    out = []
    for c in commands:
        p, v = plant.step(np.asarray(c, dtype=float), DT)
        out.append((*p, *v))
    return np.array(out)


def test_lag_without_limits_or_delay_is_the_discrete_first_order_lag():
    """v ← v + (c − v)·dt/τ exactly, and p ← p + v·dt."""
    plant = Lag(LagParams(tau=0.2, delay=0.0, a_max=math.inf, j_max=math.inf))
    rows = _fly(plant, [(3.0, -1.0)] * 50)
    v = np.zeros(2)
    p = np.zeros(2)
    for row in rows:
        v = v + (np.array([3.0, -1.0]) - v) * DT / 0.2
        p = p + v * DT
        assert np.allclose(row, [*p, *v], rtol=0, atol=1e-12)


def test_lag_delay_shifts_the_response_by_whole_ticks():
    """A delay of 0.05 s: the response is the undelayed one, five ticks later."""
    base = Lag(LagParams(tau=0.1, delay=0.0, a_max=math.inf, j_max=math.inf))
    late = Lag(LagParams(tau=0.1, delay=0.05, a_max=math.inf, j_max=math.inf))
    commands = [(2.0, 1.0)] * 60
    a = _fly(base, commands)
    b = _fly(late, commands)
    assert np.all(b[:5, 2:] == 0.0)
    assert np.allclose(b[5:, 2:], a[:-5, 2:], rtol=0, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(0.02, 1.0),
    st.floats(0.0, 0.2),
    st.floats(0.5, 20.0),
    st.floats(5.0, 200.0),
    st.lists(st.tuples(st.floats(-6, 6), st.floats(-6, 6)), min_size=5, max_size=80),
)
def test_lag_respects_its_acceleration_and_jerk_limits(tau, delay, a_max, j_max, commands):
    plant = Lag(LagParams(tau=tau, delay=delay, a_max=a_max, j_max=j_max))
    rows = _fly(plant, [c for c in commands for _ in range(3)])
    v = np.vstack([[0.0, 0.0], rows[:, 2:]])
    a = np.diff(v, axis=0) / DT
    assert np.all(np.hypot(a[:, 0], a[:, 1]) <= a_max * (1 + 1e-9))
    j = np.diff(np.vstack([[0.0, 0.0], a]), axis=0) / DT
    assert np.all(np.hypot(j[:, 0], j[:, 1]) <= j_max * (1 + 1e-9))


@pytest.mark.parametrize("spec", ["lag", "px4-like"])
def test_a_reset_is_steady_flight(spec):
    """Reset at 2 m/s and commanded 2 m/s: the vehicle keeps flying 2 m/s (its delay
    line, set-point and integrator already there)."""
    plant = make_vehicle(spec)
    rows = _fly(plant, [(2.0, 0.0)] * 300, v0=(2.0, 0.0))
    assert np.allclose(rows[:, 2], 2.0, atol=2e-3)
    assert np.allclose(rows[:, 3], 0.0, atol=1e-12)


def test_px4_like_follows_its_shipped_limits():
    """From rest to 5 m/s: the set-point rises at MPC_ACC_HOR = 3 m/s² at most, so the
    vehicle needs ~1.7 s and more; it never accelerates beyond g·tan 45° and settles."""
    rows = _fly(Px4Like(), [(5.0, 0.0)] * 600)
    v = rows[:, 2]
    a = np.diff(np.r_[0.0, v]) / DT
    assert a.max() <= GRAVITY * math.tan(math.radians(45.0)) + 1e-9
    assert v[150] < 5.0 * 0.9  # not there after 1.5 s
    assert abs(v[-1] - 5.0) < 0.05
    first = int(np.argmax(v > 0.05))
    assert 0.15 <= first * DT <= 0.6  # the jerk ramp and the attitude loop: a late start


def test_px4_like_offboard_has_no_smoothing():
    """acc_hor = jerk = inf: the set-point is the command (Offboard); faster, still
    within the tilt limit."""
    smooth = _fly(Px4Like(), [(5.0, 0.0)] * 200)
    direct = _fly(make_vehicle("px4-like:acc_hor=inf,jerk=inf"), [(5.0, 0.0)] * 200)
    assert direct[100, 2] > smooth[100, 2] + 0.5
    a = np.diff(np.r_[0.0, direct[:, 2]]) / DT
    assert a.max() <= GRAVITY + 1e-9


@pytest.mark.parametrize("spec", ["lag", "px4-like"])
def test_a_walls_correction_keeps_the_internal_state(spec):
    """correct_twin (the contact rule's) sets position and velocity only; a reset
    rebuilds steady flight. The two differ for a vehicle with a delay line or a
    controller."""
    from vsrc.sim.plants import correct_twin, reset_twin

    plant = make_vehicle(spec)
    _fly(plant, [(4.0, 1.0)] * 30)
    twin = plant.compiled()
    kept = twin.state.copy()
    correct_twin(twin.code, twin.params, twin.state, 1.0, 2.0, 0.5, 0.0)
    assert twin.state[:4].tolist() == [1.0, 2.0, 0.5, 0.0]
    assert np.array_equal(twin.state[4:], kept[4:])
    reset_twin(twin.code, twin.params, twin.state, 1.0, 2.0, 0.5, 0.0)
    assert not np.array_equal(twin.state[4:], kept[4:])


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("lag:tau=0", "lag: tau must be a finite number > 0 [s], got 0.0"),
        ("lag:delay=2", "lag: delay must be a finite number >= 0 and <= 1 [s], got 2.0"),
        ("lag:a_max=nan", "lag: a_max must be a number (inf: no limit) > 0 [m/s²], got nan"),
        ("lag:speed=3", "vehicle lag: unknown option 'speed=3'; known: tau, delay, a_max, j_max"),
        ("px4-like:tilt_max=90", "px4-like: tilt_max must be a finite number > 0 and <= 89"),
        ("px4-like:vel_p=x", "vehicle px4-like: vel_p must be a number, got 'x'"),
    ],
)
def test_bad_vehicle_parameters_are_one_line(spec, message):
    with pytest.raises(ValueError) as err:
        make_vehicle(spec)
    assert str(err.value).startswith(message)
    assert "\n" not in str(err.value)


def test_specs_round_trip():
    for spec in ("lag:tau=0.3,delay=0.1,a_max=inf,j_max=40", "px4-like:acc_hor=inf,jerk=inf"):
        plant = make_vehicle(spec)
        again = make_vehicle(vehicle_spec(plant))
        assert again.params == plant.params
    assert vehicle_spec(Lag()).startswith("lag:tau=0.15,delay=0.05,")
    assert Px4LikeParams().acc_hor == 3.0 and Px4LikeParams().jerk == 8.0
