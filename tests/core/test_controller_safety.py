"""The safety filter cannot be talked out of its stop (issue 10).

Each test reproduces an attack that, before the fix, returned an unsafe command with
status ``ok`` or ``override``: a clock going backwards, a NaN/inf/future scan time, a
truthy non-bool override, a caller mutating the held scan's buffer, and constructor
arguments of the wrong type. The property tests fuzz sequences of steps in the style
of the attack (random times, scan times, overrides) and check the invariant the
filter promises, not one case.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc import Params, RateController, command
from vsrc.core.status import Status

WALL_AHEAD = np.column_stack([np.full(201, 0.8), np.linspace(-1, 1, 201)])  # 0.6 m of gap
FULL_AHEAD = ((1.0, 0.0), (0.0, 0.0), (0.0, 0.0))  # stick, position, velocity
ZERO = [0.0, 0.0]


def speed(cmd) -> float:
    return float(np.hypot(*cmd.velocity))


# --- the clock ---------------------------------------------------------------------


def test_nan_scan_time_does_not_defeat_max_data_age():
    """Issue: a scan with scan_time=nan, then step(t=1000) returned 'ok'."""
    ctl = RateController("R3", max_data_age=0.1)
    cmd = ctl.step(*FULL_AHEAD, [(5.0, 5.0)], t=0.0, scan_time=math.nan)
    assert cmd.status == Status.INVALID_INPUT and cmd.velocity.tolist() == ZERO
    cmd = ctl.step(*FULL_AHEAD, t=1000.0)
    assert cmd.status == Status.STALE_DATA and cmd.velocity.tolist() == ZERO


@pytest.mark.parametrize("bad", [math.inf, -math.inf, math.nan, "0.5", None, True])
def test_a_scan_time_that_is_not_a_finite_number_is_refused(bad):
    ctl = RateController("R3", max_data_age=0.1)
    if bad is None:  # None means "stamped now": the one value that is accepted
        assert ctl.step(*FULL_AHEAD, [], t=0.0, scan_time=bad).status == Status.OK
        return
    cmd = ctl.step(*FULL_AHEAD, [], t=0.0, scan_time=bad)
    assert cmd.status == Status.INVALID_INPUT and "scan_time" in cmd.detail
    assert cmd.velocity.tolist() == ZERO


def test_clock_going_backwards_is_refused_and_the_robot_stops():
    """Issue: a scan at t=100, then steps at t=0.01…10: 1,000 of 1,000 were 'ok'."""
    ctl = RateController("R3", max_data_age=0.1)
    assert ctl.step(*FULL_AHEAD, [(5.0, 5.0)], t=100.0).status == Status.OK
    statuses = {ctl.step(*FULL_AHEAD, t=0.01 * k).status for k in range(1, 1001)}
    assert statuses == {Status.INVALID_INPUT}
    assert ctl.step(*FULL_AHEAD, t=5.0).detail.startswith("t went backwards")
    # the clock stayed at 100 s: the held scan is as old as it really is
    assert ctl.step(*FULL_AHEAD, t=100.05).status == Status.OK
    assert ctl.step(*FULL_AHEAD, t=100.2).status == Status.STALE_DATA
    ctl.reset()  # a restarted clock: reset, then fresh data is needed again
    assert ctl.step(*FULL_AHEAD, t=0.0).status == Status.STALE_DATA


def test_equal_times_are_allowed():
    ctl = RateController("R3", max_data_age=0.1)
    ctl.step(*FULL_AHEAD, [], t=1.0)
    assert ctl.step(*FULL_AHEAD, t=1.0).status == Status.OK


def test_scan_time_in_the_future_is_refused_and_drops_the_held_scan():
    ctl = RateController("R3", max_data_age=0.5)
    assert ctl.step(*FULL_AHEAD, [(5.0, 5.0)], t=1.0).status == Status.OK
    cmd = ctl.step(*FULL_AHEAD, [(5.0, 5.0)], t=1.1, scan_time=60.0)
    assert cmd.status == Status.INVALID_INPUT and cmd.velocity.tolist() == ZERO
    assert ctl.step(*FULL_AHEAD, t=1.2).status == Status.STALE_DATA  # nothing held now


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True, width=64)),
            st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True, width=64)),
            st.booleans(),  # a new scan this tick?
        ),
        min_size=1,
        max_size=30,
    )
)
def test_fuzzed_clocks_never_yield_ok_on_stale_or_backward_data(steps):
    """Whatever times a caller sends, an 'ok' step is one whose scan, by the
    controller's monotonic clock, is at most max_data_age old and not from the future;
    every refused step commands zero."""
    age = 0.1
    ctl = RateController("R3", max_data_age=age, dt=0.01)
    now = None  # the clock as the filter should keep it
    stamp = None  # the held scan's time
    for t, scan_time, new_scan in steps:
        cmd = ctl.step(*FULL_AHEAD, [(5.0, 5.0)] if new_scan else None, t=t, scan_time=scan_time)
        # What a correct filter does, step by step:
        if t is None:
            t_now = 0.0 if now is None else now + 0.01
        elif not math.isfinite(t) or (now is not None and t < now):
            assert cmd.status == Status.INVALID_INPUT and cmd.velocity.tolist() == ZERO
            continue
        else:
            t_now = t
        now = t_now
        if new_scan:
            stamp = None
            s = t_now if scan_time is None else scan_time
            if not math.isfinite(s) or s > t_now:
                assert cmd.status == Status.INVALID_INPUT and cmd.velocity.tolist() == ZERO
                continue
            stamp = s
        elif scan_time is not None and (not math.isfinite(scan_time) or scan_time > t_now):
            assert cmd.status == Status.INVALID_INPUT
            continue
        if stamp is None or now - stamp > age:
            assert cmd.status == Status.STALE_DATA and cmd.velocity.tolist() == ZERO
        else:
            assert cmd.status == Status.OK


# --- the override ---------------------------------------------------------------------


@pytest.mark.parametrize("value", ["no", "False", "", 1, 0, 1.0, None, [True], np.int64(1)])
def test_override_that_is_not_a_bool_is_refused(value):
    """Issue: override="no" (any truthy value) overrode: 5 m/s toward a wall 0.6 m ahead."""
    ctl = RateController("R3", obstacles=WALL_AHEAD)
    cmd = ctl.step((1.0, 0.0), (0.0, 0.0), (3.0, 0.0), override=value)
    assert cmd.status == Status.INVALID_INPUT and cmd.velocity.tolist() == ZERO
    assert "override must be a bool" in cmd.detail


@pytest.mark.parametrize("value", [True, np.bool_(True)])
def test_a_real_true_overrides(value):
    ctl = RateController("R3", obstacles=WALL_AHEAD)
    cmd = ctl.step((1.0, 0.0), (0.0, 0.0), (3.0, 0.0), override=value)
    assert cmd.status == Status.OVERRIDE and speed(cmd) == pytest.approx(5.0)


@settings(max_examples=200, deadline=None)
@given(
    st.one_of(
        st.text(max_size=5),
        st.integers(),
        st.floats(),
        st.none(),
        st.lists(st.booleans(), max_size=2),
        st.booleans(),
    )
)
def test_fuzzed_override_values_only_a_bool_moves_past_the_law(value):
    """Toward a wall 0.6 m ahead at 3 m/s, R3 allows ~1.3 m/s; only override=True
    (a bool) may command more."""
    ctl = RateController("R3", obstacles=WALL_AHEAD)
    cmd = ctl.step((1.0, 0.0), (0.0, 0.0), (3.0, 0.0), override=value)
    law = command("R3", (1.0, 0.0), (0.0, 0.0), (3.0, 0.0), WALL_AHEAD)
    if type(value) is bool:
        assert cmd.status == (Status.OVERRIDE if value else Status.OK)
    else:
        assert cmd.status == Status.INVALID_INPUT and cmd.velocity.tolist() == ZERO
    if cmd.status != Status.OVERRIDE:
        assert speed(cmd) <= float(np.hypot(*law)) + 1e-12


# --- the held scan ----------------------------------------------------------------------


def test_held_scan_is_a_copy_of_the_callers_buffer():
    """Issue: changing the scan array in place after step changed later commands
    (0.41 → 5.0 m/s, status ok)."""
    scan = WALL_AHEAD.copy()
    ctl = RateController("R3")
    first = ctl.step((1.0, 0.0), (0.0, 0.0), (3.0, 0.0), scan, t=0.0)
    scan[:] = 1e6  # the caller reuses its buffer (or a driver overwrites it)
    later = ctl.step((1.0, 0.0), (0.0, 0.0), (3.0, 0.0), t=0.01)
    np.testing.assert_array_equal(later.velocity, first.velocity)
    assert speed(later) < 2.0


@settings(max_examples=100, deadline=None)
@given(st.floats(-1e6, 1e6), st.integers(0, 200))
def test_fuzzed_buffer_mutations_never_change_a_held_scan(value, row):
    scan = WALL_AHEAD.copy()
    ctl = RateController("R1")
    before = ctl.step((1.0, 0.0), (0.0, 0.0), (2.0, 0.0), scan, t=0.0)
    scan[row] = value
    after = ctl.step((1.0, 0.0), (0.0, 0.0), (2.0, 0.0), t=0.01)
    np.testing.assert_array_equal(after.velocity, before.velocity)


# --- the constructor --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"max_data_age": "0.1"}, "max_data_age"),
        ({"max_data_age": -1.0}, "max_data_age"),
        ({"max_data_age": math.inf}, "max_data_age"),
        ({"scale_rate": "fast"}, "scale_rate"),
        ({"scale_rate": True}, "scale_rate"),
        ({"scale_rate": [1.0]}, "scale_rate"),
        ({"dt": None}, "dt"),
        ({"dt": 0.0}, "dt"),
        ({"dt": "0.01"}, "dt"),
        ({"obstacles": [(1e308, 0.0), (-1e308, 0.0)]}, "obstacles"),
        ({"obstacles": [(10**400, 0)]}, "obstacles"),
        ({"obstacles": [(2e9, 0.0)]}, "obstacles"),
        ({"params": "defaults"}, "params"),
    ],
)
def test_constructor_errors_are_value_errors_naming_the_argument(kwargs, name):
    """Issue: a string max_data_age, dt=None, a map with ±1e308 points raised
    TypeError/OverflowError instead of the documented ValueError."""
    with pytest.raises(ValueError, match=name):
        RateController("R3", **kwargs)


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from(["scale_rate", "max_data_age", "dt", "params", "method"]),
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(),
        st.floats(),
        st.text(max_size=4),
        st.lists(st.floats(), max_size=3),
        st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    ),
)
def test_fuzzed_constructor_arguments_raise_only_value_error(name, value):
    kwargs = {"method": "R3", name: value}
    method = kwargs.pop("method")
    try:
        RateController(method, **kwargs)
    except ValueError as exc:
        assert name.split("_")[0] in str(exc) or "method" in str(exc)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(width=64), st.floats(width=64)), max_size=6))
def test_fuzzed_maps_raise_only_value_error(points):
    try:
        ctl = RateController("R3", Params(), obstacles=points or None)
    except ValueError as exc:
        assert "obstacles" in str(exc)
        return
    assert ctl.step((1.0, 0.0), (0.0, 0.0), (1.0, 0.0)).status == Status.OK
