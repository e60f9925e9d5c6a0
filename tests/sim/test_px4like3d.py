"""vsrc.sim.px4like3d: the px4-like multicopter in space — the 2D vehicle horizontally
(to the bit at a steady height), PX4's vertical chain (ManualVelocitySmoothingZ's limits,
the altitude lock, the vertical PID) and its thrust/tilt coupling."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc.sim.multicopter import GRAVITY
from vsrc.sim.plants import make_vehicle
from vsrc.sim.px4like3d import (
    _LOCK,
    _PZ,
    _SAZ,
    _VZSP,
    _ZLOCK,
    Px4Like3D,
    Px4Like3DParams,
    px4_thrust,
)

DT = 0.01


def _fly(vehicle, commands, position=(0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0)):
    vehicle.reset(np.array(position), np.array(velocity))
    rows = [vehicle.step(np.array(c, dtype=float), DT) for c in commands]
    return np.array([p for p, _ in rows]), np.array([v for _, v in rows])


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-8, 8), st.floats(-8, 8)), min_size=1, max_size=8),
    st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
    st.floats(-5, 20),
)
def test_at_a_steady_height_it_flies_as_the_2d_vehicle(legs, v0, height):
    """vz command 0, level start: every tick's horizontal position and velocity equal the
    2D compiled plant's (to 1e-12; in fact to the bit), and the height does not move."""
    flat = make_vehicle("px4-like")
    space = Px4Like3D()
    flat.reset(np.array([1.0, -2.0]), np.array(v0))
    space.reset(np.array([1.0, -2.0, height]), np.array([*v0, 0.0]))
    for cx, cy in legs:
        for _ in range(40):
            p, v = flat.step(np.array([cx, cy]), DT)
            q, w = space.step(np.array([cx, cy, 0.0]), DT)
            assert np.abs(q[:2] - p).max() <= 1e-12 and np.abs(w[:2] - v).max() <= 1e-12
            assert q[2] == height and w[2] == 0.0


def test_the_2d_options_carry_over():
    """The 2D vehicle's parameters are the 3D one's (here: Offboard, no smoothing)."""
    flat = make_vehicle("px4-like:acc_hor=inf,jerk=inf,vel_p=3")
    space = Px4Like3D(Px4Like3DParams(acc_hor=math.inf, jerk=math.inf, vel_p=3.0))
    p, v = _fly(flat, [(4.0, 1.0)] * 150, (0.0, 0.0), (0.0, 0.0))
    q, w = _fly(space, [(4.0, 1.0, 0.0)] * 150)
    assert np.abs(q[:, :2] - p).max() <= 1e-12 and np.abs(w[:, :2] - v).max() <= 1e-12


def test_a_climb_keeps_pxs_vertical_limits():
    """Commanded 5 m/s up from hover: the set-point is cut to MPC_Z_VEL_MAX_UP (3 m/s),
    reached with MPC_ACC_UP_MAX (4 m/s²) as the set-point's limit; 5 m/s down is cut to
    MPC_Z_VEL_MAX_DN (1.5 m/s), and the stop from the climb takes MPC_ACC_DOWN_MAX
    (3 m/s², the target 0 is not up)."""
    v = Px4Like3D()
    _, up = _fly(v, [(0.0, 0.0, 5.0)] * 300)
    assert up[-1, 2] == pytest.approx(3.0, abs=0.02)
    assert up[:, 2].max() < 3.05
    accel = np.diff(up[:, 2]) / DT
    assert 3.8 < accel.max() < 4.3  # the PID tracks the 4 m/s² set-point with a little lag
    # the velocity set-point the PID is given never exceeds the limits
    v.reset(np.zeros(3), np.zeros(3))
    sp, saz = [], []
    for _ in range(300):
        v.step(np.array([0.0, 0.0, 5.0]), DT)
        sp.append(v.state[_VZSP])
        saz.append(v.state[_SAZ])
    assert max(sp) == 3.0 and max(saz) <= 4.0 + 1e-12
    stop = []
    for _ in range(300):
        v.step(np.array([0.0, 0.0, 0.0]), DT)
        stop.append(v.state[_SAZ])
    assert min(stop) >= -3.0 - 1e-12 and min(stop) < -2.9
    _, down = _fly(Px4Like3D(), [(0.0, 0.0, -5.0)] * 300)
    assert down[-1, 2] == pytest.approx(-1.5, abs=0.02)


def test_the_altitude_lock_brings_it_back_to_its_height():
    """Stick centred after a climb: the lock takes the height when the set-point has
    stopped (within 5 mm of where the vehicle stops). Pushed 0.3 m down then (a gust:
    the state moved by hand), it climbs back to that height under MPC_Z_P; without the
    lock (z_p = 0) it stays where it was pushed."""
    finals = {}
    for z_p in (1.0, 0.0):
        v = Px4Like3D(Px4Like3DParams(z_p=z_p))
        v.reset(np.array([0.0, 0.0, 1.0]), np.zeros(3))
        for _ in range(100):
            v.step(np.array([0.0, 0.0, 2.0]), DT)
        for _ in range(500):
            p, _ = v.step(np.array([0.0, 0.0, 0.0]), DT)
        if z_p:
            assert v.state[_LOCK] == 1.0 and abs(v.state[_ZLOCK] - p[2]) < 5e-3
        v.state[_PZ] -= 0.3
        for _ in range(1000):
            q, _ = v.step(np.array([0.0, 0.0, 0.0]), DT)
        finals[z_p] = q[2] - (p[2] - 0.3)
    assert finals[1.0] == pytest.approx(0.3, abs=5e-3)
    assert abs(finals[0.0]) < 5e-3


def test_thrust_hand_values():
    """Hover thrust 0.5 → 1 normalised thrust is 2g; the margin 0.3 is 0.6g.

    Level, 1 m/s² up: F_z = g + 1, no horizontal thrust, not saturated. Tilted by
    a_xy = g·tan 45°: the tilt set-point 45°, F_xy = F_z·tan 45°. Climbing hard (a_z =
    g, F_z = 2g = MPC_THR_MAX) with a_xy = 3 m/s²: F_xy would be 2g·3/g = 6 m/s², more
    than the margin 0.6g, so the vertical thrust is cut to √((2g)² − (0.6g)²) = g·√3.64
    and the horizontal to what is left, √((2g)² − 3.64g²) = 0.6g; the thrust's tilt
    is atan2(0.6, √3.64) = 17.5°, more than the atan(3/g) = 17.0° planned."""
    p = Px4Like3DParams().kernel_params3()
    fz, fxy, tilt, sat, at_min, at_max = px4_thrust(p, 0.0, 0.0, 1.0)
    assert (fz, fxy, tilt, sat, at_min, at_max) == (GRAVITY + 1.0, 0.0, 0.0, False, False, False)
    fz, fxy, tilt, sat, *_ = px4_thrust(p, GRAVITY, 0.0, 0.0)
    assert fz == GRAVITY and fxy == pytest.approx(GRAVITY) and tilt == pytest.approx(math.pi / 4)
    assert not sat
    fz, fxy, tilt, sat, at_min, at_max = px4_thrust(p, 3.0, 0.0, GRAVITY)
    f_max = 2.0 * GRAVITY
    assert at_max and sat
    assert fz == pytest.approx(GRAVITY * math.sqrt(3.64), rel=1e-12)
    assert fxy == pytest.approx(0.6 * GRAVITY, rel=1e-9)
    assert fxy <= math.sqrt(f_max**2 - fz**2) + 1e-9
    assert tilt == pytest.approx(math.atan2(0.6, math.sqrt(3.64)), rel=1e-9)
    assert tilt > math.atan(3.0 / GRAVITY)
    # free fall asked for: the collective stays at MPC_THR_MIN (0.12 → 0.24 g)
    fz, fxy, tilt, sat, at_min, at_max = px4_thrust(p, 0.0, 0.0, -2.0 * GRAVITY)
    assert fz == pytest.approx(0.24 * GRAVITY) and at_min and not at_max


def test_climbing_it_accelerates_harder_horizontally():
    """PX4 plans the tilt from (−a_xy, g): the horizontal thrust is F_z·a_xy/g, so
    accelerating forward while climbing outruns the same acceleration at a steady
    height (and descending lags it)."""
    _, level = _fly(Px4Like3D(), [(4.0, 0.0, 0.0)] * 60)
    _, climb = _fly(Px4Like3D(), [(4.0, 0.0, 3.0)] * 60)
    _, sink = _fly(Px4Like3D(), [(4.0, 0.0, -1.5)] * 60)
    assert sink[-1, 0] < level[-1, 0] < climb[-1, 0]


def test_reset_is_steady_flight():
    """Reset at a velocity with drag: the next ticks under that command hold it."""
    for v0 in ((3.0, -2.0, 0.0), (2.0, 1.0, 1.0)):
        _, vel = _fly(Px4Like3D(), [v0] * 50, velocity=v0)
        assert np.abs(vel - np.array(v0)).max() < 2e-3


def test_bad_params_are_one_line():
    for kwargs, message in (
        ({"acc_up": 0.0}, "px4-like: acc_up must be a number (inf: no limit) > 0"),
        ({"thr_min": 0.6}, "px4-like: thr_min must be a finite number >= 0 and <= 0.5"),
        ({"thr_max": 0.4}, "px4-like: thr_max must be a finite number > 0.5 and <= 1"),
        ({"z_vel_dn": -1.0}, "px4-like: z_vel_dn must be a finite number > 0"),
        ({"tilt_max": 95.0}, "px4-like: tilt_max must be a finite number > 0 and <= 89"),
    ):
        with pytest.raises(ValueError) as err:
            Px4Like3DParams(**kwargs)
        assert str(err.value).startswith(message), str(err.value)
    with pytest.raises(ValueError, match="px4-like: params must be a Px4Like3DParams"):
        Px4Like3D(object())  # type: ignore[arg-type]
