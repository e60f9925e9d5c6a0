"""The five baseline filters: hand-worked cases, ported source tests, and agreement
of the compiled kernels with the plain references in ``reference.py``."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.baselines import reference as ref
from tests.core import strategies as S
from vsrc.baselines import (
    BASELINES,
    PARAMS,
    APParams,
    CBFParams,
    ECBFParams,
    Nav2Params,
    PX4Params,
    ServoParams,
    ardupilot,
    cbf,
    ecbf,
    nav2,
    px4,
    servo,
    step,
)
from vsrc.baselines._common import prepare

TOL = 1e-9
rad = math.radians


def wall_x(x, lo=-3.0, hi=3.0):
    """A wall at ``x`` sampled every 1 cm from ``lo`` to ``hi`` in y."""
    n = int(round((hi - lo) * 100))
    return [(x, lo + k / 100) for k in range(n + 1)]


def wall_y(y, lo=-3.0, hi=3.0):
    n = int(round((hi - lo) * 100))
    return [(lo + k / 100, y) for k in range(n + 1)]


def ring(radius, n=720, center=(0.0, 0.0)):
    return [
        (
            center[0] + radius * math.cos(2 * math.pi * k / n),
            center[1] + radius * math.sin(2 * math.pi * k / n),
        )
        for k in range(n)
    ]


# ------------------------------------------------------------------ every filter
# SERVO's Butterworth smoothing sends 40 % of a command on its first tick from rest
# (tested below); the tests of one tick take it without.
UNSMOOTHED = {"SERVO": ServoParams(use_smoothing=False)}


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_no_points_passes_the_operator_command_unchanged(name):
    for stick in [(1, 0), (0.3, -0.7), (-1, 1)]:
        cmd, diag = step(name, stick, (0, 0), (1, 1), [], UNSMOOTHED.get(name))
        np.testing.assert_allclose(cmd, 5 * np.array(stick, float), atol=TOL)
        assert diag.scale == pytest.approx(1.0)


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_stick_at_zero_gives_zero(name):
    cmd, diag = step(name, (0, 0), (0, 0), (2, 0), wall_x(1.0))
    assert cmd.tolist() == [0.0, 0.0]
    assert 0.0 <= diag.scale <= 1.0


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_never_raises_on_odd_but_finite_input(name):
    odd = [
        np.empty((0, 2)),
        None,
        [(0.0, 0.0)],  # a point at the centre
        [(1e300, -1e300), (1e-300, 0.0)],
        [(np.nan, 1.0), (np.inf, 0.0), (0.5, 0.0)],  # bad returns are skipped
        wall_x(0.1),  # inside the robot
    ]
    for pts in odd:
        for stick in [(1, 0), (0, 0), (2, -3)]:
            cmd, diag = step(name, stick, (0, 0), (3, -1), pts)
            assert cmd.shape == (2,) and np.isfinite(cmd).all()
            assert 0.0 <= diag.scale <= 1.0


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_params_are_frozen_and_validated(name):
    p = PARAMS[name]()
    with pytest.raises(AttributeError):
        p.S_c = 1.0
    with pytest.raises(ValueError, match="S_c"):
        PARAMS[name](S_c=-1.0)
    with pytest.raises(ValueError, match="one of"):
        step("nope", (0, 0), (0, 0), (0, 0), [])


# ------------------------------------------------------------------------ PX4-CP
def test_px4_wall_ahead_at_rest_is_limited_by_the_position_gain():
    """stop = 1.00 − CP_DIST = 0.7 m; min(0.95·0.7, jerk curve 6.33) = 0.665 m/s."""
    cmd, diag = px4.step((1, 0), (0, 0), (0, 0), wall_x(1.0))
    np.testing.assert_allclose(cmd, [0.95 * (1.00 - 0.3), 0.0], atol=TOL)
    assert diag.reason == "braking" and diag.extra["bin"] == 0
    assert diag.limiting_distance == pytest.approx(1.0)


def test_px4_delay_eats_the_margin_at_speed():
    """At 2 m/s, CP_DELAY·v = 0.8 m > 1.0 − 0.3: nothing left, the command is 0."""
    cmd, _ = px4.step((1, 0), (0, 0), (2, 0), wall_x(1.0))
    assert cmd.tolist() == [0.0, 0.0]


def test_px4_wall_at_two_metres_moving():
    """stop = 2.00 − 0.3 − 1·0.4 = 1.3 m → 0.95·1.3 = 1.235 m/s (no guidance: with
    guidance the setpoint turns 30° toward the wall's farther bins, as the next
    test's side wall shows; CP_DIST·50 = 15 per bin is a weak deviation cost)."""
    p = PX4Params(CP_GUIDE_ANG=0.0)
    cmd, _ = px4.step((1, 0), (0, 0), (1, 0), wall_x(2.0, -10, 10), p)
    np.testing.assert_allclose(cmd, [0.95 * 1.3, 0.0], atol=TOL)


def test_px4_data_age_adds_to_the_delay_distance():
    """delay = v∥·(CP_DELAY + data_age) for a bin holding an obstacle: wall at 2 m,
    1 m/s, no guidance: 0.95·(2 − 0.3 − (0.4 + age)); age 0 is today's result."""
    p = PX4Params(CP_GUIDE_ANG=0.0)
    wall = wall_x(2.0, -10, 10)
    fresh, _ = px4.step((1, 0), (0, 0), (1, 0), wall, p)
    assert px4.step((1, 0), (0, 0), (1, 0), wall, p, data_age=0.0)[0].tolist() == fresh.tolist()
    for age in (0.1, 0.25, 0.45):
        cmd, diag = px4.step((1, 0), (0, 0), (1, 0), wall, p, data_age=age)
        np.testing.assert_allclose(cmd, [0.95 * (1.3 - age), 0.0], atol=TOL)
        assert diag.reason == "braking"
    # at rest (v∥ = 0) the age costs nothing
    cmd, _ = px4.step((1, 0), (0, 0), (0, 0), wall, p, data_age=0.45)
    np.testing.assert_allclose(cmd, [0.95 * 1.7, 0.0], atol=TOL)


def test_px4_data_age_ignores_bins_with_nothing_in_range():
    """``distance < max_range``: a bin reading "nothing within 8 m" (max + 1 cm) gets
    no age term. A wall 7.9 m ahead vs 8.5 m ahead (out of range) at 2 m/s."""
    p = PX4Params(CP_GUIDE_ANG=0.0)
    far, _ = px4.step((1, 0), (0, 0), (2, 0), wall_x(8.5, -10, 10), p, data_age=0.4)
    assert far.tolist() == [5.0, 0.0]  # stop = 8.01 − 0.3 − 0.8 > 5/0.95
    near, _ = px4.step((1, 0), (0, 0), (2, 0), wall_x(7.9, -30, 30), p, data_age=0.4)
    np.testing.assert_allclose(near, [min(5.0, 0.95 * (7.9 - 0.3 - 2 * 0.8)), 0.0], atol=TOL)


def test_px4_stale_data_allows_no_movement():
    """Data 500 ms old or older (RANGE_STREAM_TIMEOUT_US): setpoint · 0, any stick,
    even with nothing around; just younger is still flown."""
    for stick in [(1, 0), (-0.3, 0.8), (0, 0), (0.0001, 0)]:
        for pts in (wall_x(2.0), []):
            cmd, diag = px4.step(stick, (0, 0), (0, 0), pts, data_age=0.5)
            assert cmd.tolist() == [0.0, 0.0] and diag.reason == "stale"
    cmd, diag = px4.step((1, 0), (0, 0), (0, 0), wall_x(2.0), data_age=0.4999)
    assert cmd[0] > 0 and diag.reason == "braking"
    with pytest.raises(ValueError, match="data_age"):
        px4.step((1, 0), (0, 0), (0, 0), [], data_age=-0.1)


def test_px4_shipped_accelerations_make_the_jerk_curve_bind():
    """MPC_ACC_HOR 3, MPC_JERK_MAX 8 (shipped), wall at 3 m: b = 4·9/8 = 4.5,
    v = ½(−4.5 + sqrt(4.5² + 8·3·2.7)) = 2.361 < 0.95·2.7."""
    p = PX4Params(MPC_ACC_HOR=3.0, MPC_JERK_MAX=8.0, CP_GUIDE_ANG=0.0)
    cmd, _ = px4.step((1, 0), (0, 0), (0, 0), wall_x(3.0, -10, 10), p)
    expected = 0.5 * (-4.5 + math.sqrt(4.5**2 + 8 * 3 * 2.7))
    np.testing.assert_allclose(cmd, [expected, 0.0], atol=TOL)


def test_px4_side_wall_guidance_turns_away_and_slows():
    """PX4's bins run clockwise (FRD, the vehicle facing +x): bin i covers bearings
    [10i, 10i + 10)° clockwise and points at 10i°. Wall to the right (y = −0.5), stick
    +x: the wall fills bins 1–17. Guidance moves the setpoint to bin 34 (340° clockwise =
    20° to the left; cost 30 − 801 − 801 the least); then bin 4 (40° to the right, its
    nearest point at 50°: 0.5/sin 50° → 65 cm) binds: 0.95·0.35/cos 60°."""
    cmd, diag = px4.step((1, 0), (0, 0), (0, 0), wall_y(-0.5))
    speed = 0.95 * (0.65 - 0.3) / math.cos(rad(60))
    np.testing.assert_allclose(
        cmd, [speed * math.cos(rad(20)), speed * math.sin(rad(20))], atol=TOL
    )
    assert diag.extra["guided_bin"] == 34 and diag.extra["bin"] == 4
    np.testing.assert_allclose(diag.limiting_direction, [math.cos(rad(40)), -math.sin(rad(40))])


def test_px4_side_wall_to_the_left_is_not_the_mirror_image():
    """Wall to the left (y = 0.5): bins 18–35 hold it, bin 35 (350°–360° clockwise) the
    farthest (2.88 m) and bin 0 none, so guidance turns 10° to the right only (bin 1:
    cost 15 − 801 − 801 = −1587 against −1572 two bins away); bin 31 (310°, nearest
    point at 310°: 0.5/sin 50° → 65 cm) binds: 0.95·0.35/cos 60°, the same speed along
    −10°. PX4's bin points at its clockwise-most bearing, so a wall on the left is seen
    at its bins' own directions and one on the right a bin farther out."""
    cmd, diag = px4.step((1, 0), (0, 0), (0, 0), wall_y(0.5))
    speed = 0.95 * (0.65 - 0.3) / math.cos(rad(60))
    np.testing.assert_allclose(
        cmd, [speed * math.cos(rad(10)), -speed * math.sin(rad(10))], atol=TOL
    )
    assert diag.extra["guided_bin"] == 1 and diag.extra["bin"] == 31


def test_px4_side_wall_without_guidance_slides_slowly():
    """CP_GUIDE_ANG 0: the direction is kept. Wall to the right: bin 5 (50° clockwise,
    nearest at 60°: 58 cm) binds, 0.95·0.28/cos 50°; to the left bin 31 (310°, 65 cm):
    0.95·0.35/cos 50°."""
    no_guide = PX4Params(CP_GUIDE_ANG=0.0)
    cmd, diag = px4.step((1, 0), (0, 0), (0, 0), wall_y(-0.5), no_guide)
    np.testing.assert_allclose(cmd, [0.95 * 0.28 / math.cos(rad(50)), 0.0], atol=TOL)
    assert diag.extra["bin"] == 5
    cmd, diag = px4.step((1, 0), (0, 0), (0, 0), wall_y(0.5), no_guide)
    np.testing.assert_allclose(cmd, [0.95 * 0.35 / math.cos(rad(50)), 0.0], atol=TOL)
    assert diag.extra["bin"] == 31


def test_px4_backing_away_from_a_wall_is_free():
    cmd, _ = px4.step((-1, 0), (0, 0), (0, 0), wall_x(0.45))
    np.testing.assert_allclose(cmd, [-5.0, 0.0], atol=TOL)


def test_px4_compute_max_speed_from_distance():
    assert px4.compute_max_speed_from_distance(8.0, 3.0, 0.0, 0.0) == 0.0
    v = px4.compute_max_speed_from_distance(8.0, 3.0, 1.0, 0.0)
    # it solves v² = 2a·(x − v·2a/j): the braking with the jerk ramp delay
    assert v**2 == pytest.approx(2 * 3.0 * (1.0 - v * 2 * 3.0 / 8.0))


# Ported from PX4-Autopilot src/lib/collision_prevention/CollisionPreventionTest.cpp
# (velocity-setpoint version): noSensorData, testBehaviorOnWithObstacleMessage,
# testBehaviorOnWithDistanceMessage, noBias, outsideFOV, jerkLimit. Not ported: the
# map-filling tests (addDistanceSensorData, addObstacleSensorData_*: message formats
# and attitudes; here the map is filled from points at yaw 0), the timing tests
# (testPurgeOldData, testNoRangeData: this function is stateless, fed a fresh scan),
# behaviorOff (CP_DIST <= 0 is refused by PX4Params instead).
SP10 = dict(S_c=10.0)  # the tests' setpoints are 10 m/s


def test_px4_ported_noSensorData():
    p = PX4Params(CP_DIST=10.0, fov_width_deg=0.0, **SP10)
    cmd, diag = px4.step((1, 0), (0, 0), (2, 0), [], p)
    assert cmd.tolist() == [0.0, 0.0] and diag.reason == "no-fov"


def test_px4_ported_testBehaviorOnWithObstacleMessage():
    """Obstacles at 1.01 m in the message bins 0–9 (0–45°), CP_DIST 10, no guidance."""
    p = PX4Params(
        CP_DIST=10.0, CP_GUIDE_ANG=0.0, sensor_min_distance=1.0, sensor_max_distance=100.0, **SP10
    )
    # message bins 0–9: bearings 0–45° clockwise (to the right: world −y)
    pts = [(1.01 * math.cos(rad(5 * i)), -1.01 * math.sin(rad(5 * i))) for i in range(10)]
    cmd1, _ = px4.step((1, 0), (0, 0), (2, 0), pts, p)
    cmd2, _ = px4.step((-1, 0), (0, 0), (2, 0), pts, p)
    assert np.linalg.norm(cmd1) == 0.0
    assert cmd2.tolist() == [-10.0, 0.0]


def test_px4_ported_testBehaviorOnWithDistanceMessage():
    """A forward sensor (50° FOV) reading 1.1 m, CP_DIST 10: forward blocked by the
    obstacle, backward blocked for lack of data."""
    p = PX4Params(
        CP_DIST=10.0,
        sensor_min_distance=1.0,
        sensor_max_distance=100.0,
        fov_start_deg=-20.0,
        fov_width_deg=41.0,
        **SP10,
    )
    pts = [(1.1 * math.cos(rad(a)), 1.1 * math.sin(rad(a))) for a in np.arange(-20, 30, 0.5)]
    cmd1, _ = px4.step((1, 0), (0, 0), (2, 0), pts, p)
    cmd2, d2 = px4.step((-1, 0), (0, 0), (2, 0), pts, p)
    assert np.linalg.norm(cmd1) == 0.0
    assert np.linalg.norm(cmd2) == 0.0 and d2.reason == "no-data"


def test_px4_ported_noBias():
    p = PX4Params(CP_DIST=5.0, sensor_min_distance=1.0, sensor_max_distance=20.0, **SP10)
    cmd, _ = px4.step((1, 0), (0, 0), (2, 0), ring(7.0), p)
    np.testing.assert_allclose(cmd / np.linalg.norm(cmd), [1.0, 0.0], atol=1e-12)


def test_px4_ported_outsideFOV():
    """FOV 45°–225° (here bins 50°–220°), obstacles at 7 m, CP_DIST 5: inside the FOV
    limited but moving, outside zero. Angles within CP_GUIDE_ANG of the FOV edge are
    left out: in the version transcribed, guidance turns such setpoints into it."""
    p = PX4Params(
        CP_DIST=5.0,
        sensor_min_distance=1.0,
        sensor_max_distance=20.0,
        fov_start_deg=50.0,
        fov_width_deg=171.0,
        **SP10,
    )
    # bearings clockwise (PX4's body frame, FRD): world angle −a
    pts = [(x, y) for x, y in ring(7.0) if 45 < math.degrees(math.atan2(-y, x)) % 360 < 225]
    for a in range(0, 360, 5):
        stick = (math.cos(rad(a)), -math.sin(rad(a)))
        cmd, _ = px4.step(np.clip(stick, -1, 1), (0, 0), (2, 0), pts, p)
        n = np.linalg.norm(cmd)
        if 80 < a < 200:
            assert 0.0 < n < 10.0, a
        elif a >= 260 or a < 20:
            assert n == 0.0, a


def test_px4_ported_jerkLimit():
    """Shipped MPC_ACC_HOR/MPC_JERK_MAX; with jerk 0.1 the setpoint is > 10× slower."""
    base = dict(
        CP_DIST=5.0, sensor_min_distance=1.0, sensor_max_distance=20.0, MPC_ACC_HOR=3.0, **SP10
    )
    cmd_default, _ = px4.step(
        (1, 0), (0, 0), (2, 0), ring(7.0), PX4Params(MPC_JERK_MAX=8.0, **base)
    )
    cmd_limited, _ = px4.step(
        (1, 0), (0, 0), (2, 0), ring(7.0), PX4Params(MPC_JERK_MAX=0.1, **base)
    )
    assert np.linalg.norm(cmd_limited) * 10 < np.linalg.norm(cmd_default)


# ---------------------------------------------------------------------- AP-AVOID
# The law of one tick without limit_accel (AVOID_ACCEL_MAX 0 disables it); the
# default's ramp toward the same values is tested below.
NO_RAMP = APParams(AVOID_ACCEL_MAX=0.0)
SHIPPED = APParams(AVOID_ACCEL_MAX=3.0)  # ArduPilot's shipped value: the hand-worked ramps


def test_ap_post_ahead_linear_zone():
    """A post at 1 m is an octagon of inradius cos 22.5° in the boundary; the three
    faces facing it cut the speed to kP·(cos 22.5° − 0.3) (< a/kP² = 1 m: linear)."""
    cmd, diag = ardupilot.step((1, 0), (0, 0), (0, 0), [(1.0, 0.0)], NO_RAMP)
    np.testing.assert_allclose(cmd, [math.cos(rad(22.5)) - 0.3, 0.0], atol=TOL)
    assert diag.reason == "slide"


def test_ap_sectors_and_obstacles_run_clockwise():
    """ArduPilot's body frame is FRD (the vehicle faces +x, y to its right): sector s is
    centred 45·s° *clockwise* from the front, so a post 1 m front-left (world 45°) is in
    sector 7. The slide takes the obstacles in that order, 0 (front-right) … 7 (the
    front), and its projections are sequential, so a wall square ahead, symmetric about
    the x axis, gives no symmetric command: the front obstacle, last, sets
    x = kP·(cos 22.5° − 0.3), and the earlier ones leave the robot drifting right (world
    −y; numbered counter-clockwise, as vsrc 0.2 did, it drifted left)."""
    p = APParams(AVOID_ACCEL_MAX=0.0, PRX_FILT=0.0)
    _, diag = ardupilot.step((1, 0), (0, 0), (0, 0), [(0.5**0.5, 0.5**0.5)], p)
    sectors = diag.extra["sector_distances"]
    assert sectors[7] == pytest.approx(1.0) and np.isinf(np.delete(sectors, 7)).all()
    cmd, diag = ardupilot.step((1, 0), (0, 0), (0, 0), wall_x(1.0), p)
    assert cmd[0] == pytest.approx(math.cos(rad(22.5)) - 0.3, abs=TOL)
    assert cmd[1] < -0.4 and diag.extra["obstacle"] == 7
    np.testing.assert_allclose(cmd, ref.ap_step((1, 0), (0, 0), (0, 0), wall_x(1.0), p), atol=1e-9)


def test_ap_post_ahead_sqrt_zone():
    """Post at 3 m: d = 3 cos 22.5° − 0.3 > 1 m, v = sqrt(2·a·(d − a/(2kP²))), a = 1 m/s²
    (AC_AVOID_ACCEL_CMSS_MAX caps the robot's 35)."""
    cmd, _ = ardupilot.step((1, 0), (0, 0), (0, 0), [(3.0, 0.0)], NO_RAMP)
    d = 3 * math.cos(rad(22.5)) - 0.3
    np.testing.assert_allclose(cmd, [math.sqrt(2 * 1.0 * (d - 0.5)), 0.0], atol=1e-9)


def test_ap_post_to_the_side_slides_along_it():
    """A post at (0, 1): only the face at 45° limits; the tangential part is kept:
    v = V_H + n·(kP·(cos 22.5° − 0.3) − V_H·n), n = (√½, √½)."""
    cmd, _ = ardupilot.step((1, 0), (0, 0), (0, 0), [(0.0, 1.0)], NO_RAMP)
    n = np.array([math.sqrt(0.5), math.sqrt(0.5)])
    vh = np.array([5.0, 0.0])
    np.testing.assert_allclose(cmd, vh + n * ((math.cos(rad(22.5)) - 0.3) - vh @ n), atol=TOL)


def test_ap_backs_away_inside_the_margin():
    cmd, diag = ardupilot.step((0, 0), (0, 0), (0, 0), [(0.15, 0.05)], NO_RAMP)
    assert diag.reason == "backing-up"
    assert cmd[0] < 0.0 and np.linalg.norm(cmd) <= 0.75 + 1e-12
    ramped, diag = ardupilot.step((0, 0), (0, 0), (0, 0), [(0.15, 0.05)], SHIPPED)  # from rest
    assert diag.reason == "backing-up" and diag.extra["accel_limited"]
    np.testing.assert_allclose(ramped, cmd / np.linalg.norm(cmd) * 0.03, atol=1e-12)


def test_ap_stop_behaviour_limits_toward_the_post_not_away():
    p = APParams(AVOID_BEHAVE=1, AVOID_ACCEL_MAX=0.0)
    cmd, _ = ardupilot.step((1, 0), (0, 0), (0, 0), [(1.0, 0.0)], p)
    assert cmd[0] <= math.cos(rad(22.5)) - 0.3 + 1e-9
    cmd, _ = ardupilot.step((-1, 0), (0, 0), (0, 0), [(1.0, 0.0)], p)
    np.testing.assert_allclose(cmd, [-5.0, 0.0], atol=TOL)


def _ap_ticks(filt, sticks, pts):
    """Successive ticks of one filter at the origin, at rest: the commands."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    return [np.array(filt.run(*s, 0.0, 0.0, 0.0, 0.0, pts)[:2]) for s in sticks]


POST_V = math.cos(math.radians(22.5)) - 0.3  # the post at 1 m: the one-tick law's speed


def test_ap_limit_accel_ramps_a_step_change_by_accel_max_dt():
    """limit_accel: avoidance starts (no limit for > 200 ms: the previous output is
    reset to the pilot's 5 m/s), and its output may change by AVOID_ACCEL_MAX·dt =
    3·0.01 = 0.03 m/s per tick: 4.97, 4.94, … until it meets the slide's 0.624 m/s
    (after ceil((5 − 0.624)/0.03) = 146 ticks), then holds it."""
    filt = ardupilot.Filter(SHIPPED)
    cmds = _ap_ticks(filt, [(1.0, 0.0)] * 160, [(1.0, 0.0)])
    for k in range(145):
        np.testing.assert_allclose(cmds[k], [5.0 - 0.03 * (k + 1), 0.0], atol=1e-9)
    assert 5.0 - 0.03 * 146 < POST_V < 5.0 - 0.03 * 145
    for k in range(145, 160):
        np.testing.assert_allclose(cmds[k], [POST_V, 0.0], atol=1e-9)
    assert filt.diagnostics().extra["accel_limited"] is False
    prev = filt.diagnostics().extra["prev_avoid_velocity"]
    np.testing.assert_allclose(prev, [POST_V, 0], atol=TOL)


def test_ap_limit_accel_zero_disables_it_and_step_is_one_tick_from_rest():
    off = ardupilot.Filter(NO_RAMP)
    for cmd in _ap_ticks(off, [(1.0, 0.0)] * 3, [(1.0, 0.0)]):
        np.testing.assert_allclose(cmd, [POST_V, 0.0], atol=TOL)
    assert off.state[:4].tolist() == [1.0, 0.0, 0.0, 0.0]  # only _last_limit_time moves
    cmd, diag = ardupilot.step((1, 0), (0, 0), (0, 0), [(1.0, 0.0)], SHIPPED)  # fresh: 1st tick
    np.testing.assert_allclose(cmd, [4.97, 0.0], atol=1e-9)
    sized, _ = ardupilot.step((1, 0), (0, 0), (0, 0), [(1.0, 0.0)])  # the default: 35 m/s²
    np.testing.assert_allclose(sized, [4.65, 0.0], atol=1e-9)
    assert diag.extra["accel_limited"] and diag.reason == "slide"
    # dt = 0 (!is_positive(dt)) also returns unlimited
    cmd, _ = ardupilot.step((1, 0), (0, 0), (0, 0), [(1.0, 0.0)], APParams(dt=0.0))
    np.testing.assert_allclose(cmd, [POST_V, 0.0], atol=TOL)


def test_ap_limit_accel_unchanged_velocity_is_left_alone():
    """No obstacle: original == modified, limit_accel returns at once (no state)."""
    filt = ardupilot.Filter(SHIPPED)
    cmds = _ap_ticks(filt, [(1.0, 0.0), (0.3, -0.2)], np.zeros((0, 2)))
    np.testing.assert_array_equal(cmds, [[5.0, 0.0], [1.5, -1.0]])
    assert filt.state.tolist() == [0.0] * ardupilot.STATE_LEN


def test_ap_limit_accel_memory_and_its_200_ms_reset():
    """After avoidance stops acting, its previous output is kept for 200 ms
    (AC_AVOID_ACCEL_TIMEOUT_MS): acting again within 20 ticks ramps from it, at the
    21st tick (210 ms > 200) from the pilot's velocity again. reset() is fresh."""
    post = [(1.0, 0.0)]
    for gap, first in ((20, 4.97 - 0.03), (21, 4.97)):
        filt = ardupilot.Filter(SHIPPED)
        _ap_ticks(filt, [(1.0, 0.0)], post)  # acts once: output 4.97
        _ap_ticks(filt, [(-1.0, 0.0)] * (gap - 1), post)  # away from it: not acting
        np.testing.assert_allclose(_ap_ticks(filt, [(1.0, 0.0)], post)[0], [first, 0], atol=1e-9)
    filt.reset()
    assert filt.state.tolist() == [0.0] * ardupilot.STATE_LEN
    np.testing.assert_allclose(_ap_ticks(filt, [(1.0, 0.0)], post)[0], [4.97, 0], atol=1e-9)


def test_ap_limit_accel_limits_the_vector_change():
    """The pull-back is along (modified − previous): the change has length 0.03."""
    filt = ardupilot.Filter(SHIPPED)
    a, b = _ap_ticks(filt, [(1.0, 0.0), (0.0, 1.0)], [(1.0, 0.0), (0.0, 1.0)])
    assert np.linalg.norm(b - a) == pytest.approx(0.03, abs=1e-12)


def test_ap_prx_filt_low_pass_on_the_faces():
    """PRX_FILT 0.25 Hz: a post that jumps from 3 m to 1 m ahead is seen in face 0 at
    3 − 2·alpha after one tick, alpha = dt/(dt + 1/(2π·0.25)) = 0.015466; the boundary
    (and so the command) follows the filtered distance. PRX_FILT 0 is the raw one."""
    alpha = 0.01 / (0.01 + 1 / (2 * math.pi * 0.25))
    filt = ardupilot.Filter(NO_RAMP)
    _ap_ticks(filt, [(1.0, 0.0)], [(3.0, 0.0)])
    assert filt.diagnostics().extra["filtered_distances"][0] == 3.0  # reset: the first
    cmd = _ap_ticks(filt, [(1.0, 0.0)], [(1.0, 0.0)])[0]
    seen = filt.diagnostics().extra["filtered_distances"][0]
    assert seen == pytest.approx(3.0 - 2.0 * alpha, abs=1e-12)
    d = seen * math.cos(rad(22.5)) - 0.3  # the octagon of the filtered distance
    np.testing.assert_allclose(cmd, [math.sqrt(2 * 1.0 * (d - 0.5)), 0.0], atol=1e-9)
    raw = ardupilot.Filter(APParams(AVOID_ACCEL_MAX=0.0, PRX_FILT=0.0))
    _ap_ticks(raw, [(1.0, 0.0)], [(3.0, 0.0)])
    np.testing.assert_allclose(_ap_ticks(raw, [(1.0, 0.0)], [(1.0, 0.0)])[0], [POST_V, 0],
                               atol=1e-9)  # fmt: skip


def test_ap_prx_filt_resets_a_face_silent_for_a_second():
    """PROXIMITY_FILT_RESET_TIME 1000 ms: after 100 ticks without the face the filter
    restarts from the new distance; after 99 it filters from the old one."""
    for gap, fresh in ((101, True), (99, False)):
        filt = ardupilot.Filter(NO_RAMP)
        _ap_ticks(filt, [(1.0, 0.0)], [(3.0, 0.0)])
        _ap_ticks(filt, [(1.0, 0.0)] * (gap - 1), [(0.0, 3.0)])  # face 0 silent
        _ap_ticks(filt, [(1.0, 0.0)], [(1.0, 0.0)])
        seen = filt.diagnostics().extra["filtered_distances"][0]
        assert bool(seen == 1.0) is fresh, (gap, seen)


def _ap_approach(params, distance, seconds):
    """Full stick from rest at a long wall ``distance`` ahead (±15 m, sampled at 1 cm), the
    robot following the command at 35 m/s² (the point mass): the least distance of the
    centre to the wall line [m]."""
    filt = ardupilot.Filter(params)
    ys = np.arange(-15.0, 15.005, 0.01)
    wall = np.c_[np.full_like(ys, distance), ys]
    p, v, least = np.zeros(2), np.zeros(2), np.inf
    for _ in range(int(round(seconds / 0.01))):
        cx, cy, _ = filt.run(1.0, 0.0, p[0], p[1], v[0], v[1], wall)
        dv = np.array([cx, cy]) - v
        n = np.linalg.norm(dv)
        v += dv * min(1.0, 0.35 / n) if n > 0 else 0.0
        p += v * 0.01
        least = min(least, distance - p[0])
    return least


def test_ap_prx_filt_lets_a_full_stick_approach_reach_the_wall():
    """The shipped PRX_FILT (0.25 Hz, time constant 1/(2π·0.25) = 0.64 s) makes the
    avoidance loop second order: in the sqrt controller's linear zone d' = −kP·(c·F − m),
    F' = ω·(d − F) (F the filtered face, c = cos 22.5°), s² + ωs + ω·kP·c = 0 with
    ζ = sqrt(ω/(4·kP·c)) = 0.65 < 1: it overshoots the margin, and from farther away it
    arrives with the boundary lagging the wall by about v·0.64 s. Straight at a wall 4 m
    ahead at full stick: the centre reaches 9 mm from the wall line within 4 s (contact:
    < 199 mm); with the raw faces (PRX_FILT 0) it is still 279 mm from it after 10 s
    (creeping: the boundary's own edges are clamped at 0.6 m); with the clamp at 0.2 m it
    settles at the margin through the front chord, 0.3/cos 22.5° = 325 mm."""
    omega, c = 2 * math.pi * 0.25, math.cos(rad(22.5))
    assert math.sqrt(omega / (4 * 1.0 * c)) == pytest.approx(0.652, abs=1e-3)
    assert _ap_approach(APParams(), 4.0, 4.0) == pytest.approx(0.0089, abs=0.002)
    assert _ap_approach(APParams(PRX_FILT=0.0), 4.0, 10.0) > 0.279
    unclamped = APParams(PRX_FILT=0.0, PROXIMITY_BOUNDARY_DIST_MIN=0.2)
    assert _ap_approach(unclamped, 4.0, 10.0) == pytest.approx(0.3 / c, abs=0.001)


def test_ap_loiter_first_tick_from_rest():
    """Loiter from rest in free space, full stick: desired 0 + 35·0.01 = 0.35 m/s, less
    the drag 35·0.35/5·0.01: 0.35·(1 − 0.07) = 0.3255 m/s; its state is that velocity."""
    filt = ardupilot.Filter(APParams(input_mode="loiter"))
    cmd = _ap_ticks(filt, [(1.0, 0.0)], np.zeros((0, 2)))[0]
    np.testing.assert_allclose(cmd, [0.3255, 0.0], atol=1e-12)
    assert filt.diagnostics().extra["loiter_velocity"] == pytest.approx((0.3255, 0.0))


def test_ap_loiter_into_a_post_settles_at_the_slide_speed_from_below():
    """Pushing into a post 1 m ahead (held still): guided sends the slide's 0.624 m/s
    every tick; Loiter's velocity is its own state, cut by the same slide, so it rises
    to 0.624 and stays there, never above."""
    p = APParams(input_mode="loiter", AVOID_ACCEL_MAX=0.0)
    cmds = np.array(_ap_ticks(ardupilot.Filter(p), [(1.0, 0.0)] * 100, [(1.0, 0.0)]))
    assert np.all(cmds[:, 0] <= POST_V + 1e-9)
    assert cmds[0, 0] < POST_V and cmds[-1, 0] == pytest.approx(POST_V, abs=1e-9)


def test_ap_second_quadrant_pass_drops_a_summed_back_away_on_an_axis():
    """adjust_velocity splits adjust_velocity_proximity's summed back-away vector into
    quadrants again (find_max_quadrant_velocity_3D): a sum with a component within
    FLT_EPSILON of zero falls in no quadrant and is dropped. Two points 0.12 m from the
    centre at 0° and 120° (inside the 0.3 m margin by more than AVOID_BACKUP_DZ): the
    per-quadrant maxima sum to (0, 0.138) m/s in the body frame, exactly on its y axis,
    and the stick at rest stays at rest (vsrc 0.2 backed away at 0.138 m/s)."""
    p = APParams(AVOID_ACCEL_MAX=0.0, PRX_FILT=0.0)
    pts = [(0.12, 0.0), (0.12 * math.cos(rad(120)), 0.12 * math.sin(rad(120)))]
    cmd, diag = ardupilot.step((0, 0), (0, 0), (0, 0), pts, p)
    assert cmd.tolist() == [0.0, 0.0] and diag.reason == "free"
    assert diag.extra["backup_velocity"] == (0.0, 0.0)
    np.testing.assert_array_equal(cmd, ref.ap_step((0, 0), (0, 0), (0, 0), pts, p))


def test_ap_stop_mode_returns_on_a_boundary_through_the_vehicle():
    """BEHAVIOR_STOP: a closest point at exactly zero distance makes
    adjust_velocity_proximity return at once, the velocity as it came in. A return 1e-10
    m to the left puts a boundary edge (unclamped, the previous sector's) at the centre:
    the pilot's (0, 5) m/s passes untouched, where without that point the wall 1 m ahead
    limits it (vsrc 0.2 broke out of the loop and kept the earlier obstacles' limits)."""
    p = APParams(AVOID_ACCEL_MAX=0.0, PRX_FILT=0.0, AVOID_BEHAVE=1)
    cmd, diag = ardupilot.step((0, 1), (0, 0), (0, 0), [*wall_x(1.0), (0.0, 1e-10)], p)
    assert cmd.tolist() == [0.0, 5.0] and diag.reason == "free"
    limited, _ = ardupilot.step((0, 1), (0, 0), (0, 0), wall_x(1.0), p)
    assert np.linalg.norm(limited) < 2.0


def test_ap_sqrt_controller_zones():
    assert ardupilot.sqrt_controller(50.0, 1.0, 100.0, 0.0) == 50.0  # linear
    assert ardupilot.sqrt_controller(300.0, 1.0, 100.0, 0.0) == pytest.approx(
        math.sqrt(2 * 100 * 250)
    )
    assert ardupilot.sqrt_controller(1.0, 1.0, 100.0, 0.5) == 1.0  # |error|/dt cap: 2, no cut


def test_ap_ported_sqrt_controller_InvSqrtControllerIsActuallyInverse():
    """ArduPilot libraries/AP_Math/tests/test_sqrt_controller.cpp, the forward half (the
    inverse, inv_sqrt_controller, is not used by AC_Avoid): (error, p, second-order
    limit, dt) -> output, as float there."""
    cases = [(5, 0.1, 1, 0.2, 0.5), (-5, 0.1, 1, 0.2, -0.5), (5, 0.2, 1, 0.2, 1.0),
             (0, 0.1, 1, 0.2, 0.0), (0, 0, 0, 0, 0.0)]  # fmt: skip
    for error, p, limit, dt, want in cases:
        got = ardupilot.sqrt_controller(float(error), float(p), float(limit), float(dt))
        assert got == pytest.approx(want, rel=1e-6, abs=1e-12), (error, p, limit, dt)


# ----------------------------------------------------------------------- NAV2-CM
def test_nav2_approach_wall_at_one_metre():
    """The footprint moves 0.5 m per 0.1 s step and first overlaps at the 2nd step,
    reported as time 0.1 s: 5·0.1/2.0 = 0.25 m/s."""
    cmd, diag = nav2.step((1, 0), (0, 0), (0, 0), wall_x(1.0))
    np.testing.assert_allclose(cmd, [0.25, 0.0], atol=TOL)
    assert diag.reason == "approach" and diag.extra["collision_time"] == pytest.approx(0.1)


def test_nav2_approach_wall_at_three_metres():
    """First overlap at pose 3.0 m, the 6th step, time 0.5 s: 5·0.5/2 = 1.25 m/s."""
    cmd, _ = nav2.step((1, 0), (0, 0), (0, 0), wall_x(3.0))
    np.testing.assert_allclose(cmd, [1.25, 0.0], atol=1e-9)


def test_nav2_stop_polygon_and_backing_away():
    """Points 0.25 m ahead are in the stop box: 0. Upstream's polygons sit in the base
    frame (here the world axes) and a stop ignores the direction: pushing away from
    them is stopped too. With the velocity-aligned variant the polygons face −x when
    pushing away, and only the ±0.4 m slowdown square holds the points: 1.5 m/s."""
    pts = [(0.25, y / 100) for y in range(-10, 11)]
    cmd, diag = nav2.step((1, 0), (0, 0), (0, 0), pts)
    assert cmd.tolist() == [0.0, 0.0] and diag.reason == "stop"
    cmd, diag = nav2.step((-1, 0), (0, 0), (0, 0), pts)
    assert cmd.tolist() == [0.0, 0.0] and diag.reason == "stop"
    aligned = Nav2Params(polygon_frame="velocity")
    cmd, diag = nav2.step((-1, 0), (0, 0), (0, 0), pts, aligned)
    np.testing.assert_allclose(cmd, [-1.5, 0.0], atol=TOL)
    assert diag.reason == "slowdown"


def test_nav2_base_frame_polygons_do_not_turn_with_the_stick():
    """A wall 0.25 m to the side (y = 0.25) crosses the stop box [0, 0.3]×[−0.3, 0.3]
    fixed in the base frame: every command stops, toward, along or away from it. The
    velocity-aligned variant sees the wall only when pushing toward it."""
    wall = wall_y(0.25)
    for stick in [(0, 1), (1, 0), (0, -1), (-1, 0)]:
        cmd, diag = nav2.step(stick, (0, 0), (0, 0), wall)
        assert cmd.tolist() == [0.0, 0.0] and diag.reason == "stop", stick
    aligned = Nav2Params(polygon_frame="velocity")
    assert nav2.step((0, 1), (0, 0), (0, 0), wall, aligned)[1].reason == "stop"
    cmd, diag = nav2.step((0, -1), (0, 0), (0, 0), wall, aligned)  # away: slowdown square
    np.testing.assert_allclose(cmd, [0.0, -1.5], atol=TOL)


def test_nav2_min_points():
    pts = [(0.25, 0.0), (0.25, 0.01), (0.25, 0.02)]  # 3 < min_points 4: no stop
    cmd, diag = nav2.step((1, 0), (0, 0), (0, 0), pts)
    assert diag.reason != "stop"


def test_nav2_side_walls_slide_at_full_speed_or_slow_in_a_doorway():
    cmd, _ = nav2.step((1, 0), (0, 0), (0, 0), wall_y(0.5) + wall_y(-0.5))
    np.testing.assert_allclose(cmd, [5.0, 0.0], atol=TOL)
    cmd, diag = nav2.step((1, 0), (0, 0), (0, 0), wall_y(0.35) + wall_y(-0.35))
    np.testing.assert_allclose(cmd, [1.5, 0.0], atol=TOL)  # slowdown_ratio 0.3
    assert diag.reason == "slowdown"


def test_nav2_velocity_variant_polygons_follow_the_command_direction():
    """polygon_frame="velocity": the same wall, rotated with the stick, gives the same
    speed (the polygons follow V_H); in the base frame the circular approach gives it
    too (nothing lies in the stop and slowdown polygons at 1 m)."""
    a = rad(30)
    c, s = math.cos(a), math.sin(a)
    rotated = [(x * c - y * s, x * s + y * c) for x, y in wall_x(1.0)]
    for p in (Nav2Params(polygon_frame="velocity"), Nav2Params()):
        cmd, _ = nav2.step((c, s), (0, 0), (0, 0), rotated, p)
        np.testing.assert_allclose(cmd, [0.25 * c, 0.25 * s], atol=1e-9)


def _ring(dist, n=360):
    """upstream's publishScan: 360 returns, 1° apart from 0, all at ``dist``."""
    return [(dist * math.cos(math.pi / 180 * k), dist * math.sin(math.pi / 180 * k))
            for k in range(n)]  # fmt: skip


# Ported from navigation2 nav2_collision_monitor/test/collision_monitor_node_test.cpp at
# a3a97043 (1.5.0): testProcessStopSlowdownLimit (without its Limit polygon, not
# transcribed) and testProcessApproach; MIN_POINTS 2, SLOWDOWN_RATIO 0.7,
# TIME_BEFORE_COLLISION 1.0, SIMULATION_TIME_STEP 0.01, identity transforms, the command
# (0.5, 0.2) (their angular 0.1 has no counterpart: this robot has no yaw).
UPSTREAM = dict(PolygonStop_points=((1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0)),
                PolygonStop_min_points=2,
                PolygonSlow_points=((2.0, 2.0), (2.0, -2.0), (-2.0, -2.0), (-2.0, 2.0)),
                PolygonSlow_min_points=2, PolygonSlow_slowdown_ratio=0.7,
                FootprintApproach_radius=1.0, FootprintApproach_min_points=2,
                FootprintApproach_time_before_collision=1.0,
                FootprintApproach_simulation_time_step=0.01, S_c=1.0)  # fmt: skip


def test_nav2_ported_testProcessStopSlowdownLimit():
    p = Nav2Params(polygons=("PolygonSlow", "PolygonStop"), **UPSTREAM)
    for dist, want, action in [(4.5, (0.5, 0.2), "free"), (1.5, (0.35, 0.14), "slowdown"),
                               (0.5, (0.0, 0.0), "stop"), (4.5, (0.5, 0.2), "free")]:  # fmt: skip
        cmd, diag = nav2.step((0.5, 0.2), (0, 0), (0, 0), _ring(dist), p)
        np.testing.assert_allclose(cmd, want, atol=1e-6)
        assert diag.reason == action


def test_nav2_ported_testProcessApproach():
    """The obstacle 0.2 m ahead of the footprint (ring at 1.2 m, footprint radius 1 m):
    ratio (0.2/|v|)/TIME_BEFORE_COLLISION within one simulation step, |v| = 0.5385."""
    p = Nav2Params(polygons=("FootprintApproach",), **UPSTREAM)
    cmd, _ = nav2.step((0.5, 0.2), (0, 0), (0, 0), _ring(3.0), p)
    np.testing.assert_allclose(cmd, [0.5, 0.2], atol=1e-6)
    cmd, diag = nav2.step((0.5, 0.2), (0, 0), (0, 0), _ring(1.2), p)
    ratio = (0.2 / 0.538516481) / 1.0
    assert cmd[0] == pytest.approx(0.5 * ratio, abs=0.5 * 0.01 / 1.0)
    assert cmd[1] == pytest.approx(0.2 * ratio, abs=0.2 * 0.01 / 1.0)
    assert diag.reason == "approach"
    cmd, _ = nav2.step((0.5, 0.2), (0, 0), (0, 0), _ring(0.5), p)  # inside the footprint
    assert cmd.tolist() == [0.0, 0.0]


# ------------------------------------------------------------------------- SERVO
P36 = ServoParams(scene_collision_proximity_threshold=0.36, use_smoothing=False)  # one tick


def test_servo_scale_formula():
    k = -math.log(0.001) / 0.36
    for d in [0.01, 0.1, 0.18, 0.3]:
        cmd, diag = servo.step((1, 0), (0, 0), (0, 0), [(0.2 + d, 0.0)], P36)
        np.testing.assert_allclose(cmd, [5 * math.exp(k * (d - 0.36)), 0.0], atol=TOL)
    cmd, diag = servo.step((1, 0), (0, 0), (0, 0), [(0.56, 0.0)], P36)  # at the threshold
    np.testing.assert_allclose(cmd, [5.0, 0.0], atol=TOL)
    cmd, diag = servo.step((1, 0), (0, 0), (0, 0), [(0.2, 0.0)], P36)  # contact: halt
    assert cmd.tolist() == [0.0, 0.0] and diag.reason == "halt"


def test_servo_scales_the_whole_command_even_away_and_along():
    cmd_away, _ = servo.step((-1, 0), (0, 0), (0, 0), [(0.38, 0.0)], P36)
    cmd_along, _ = servo.step((0, 1), (0, 0), (0, 0), [(0.38, 0.0)], P36)
    s = 5 / math.sqrt(1000)
    np.testing.assert_allclose(cmd_away, [-s, 0.0], atol=TOL)
    np.testing.assert_allclose(cmd_along, [0.0, s], atol=TOL)


def test_servo_shipped_threshold_and_switch():
    shipped = ServoParams(scene_collision_proximity_threshold=0.02, use_smoothing=False)
    cmd, _ = servo.step((1, 0), (0, 0), (0, 0), [(0.25, 0.0)], shipped)
    np.testing.assert_allclose(cmd, [5.0, 0.0], atol=TOL)  # 5 cm clearance > 2 cm
    off = ServoParams(check_collisions=False, use_smoothing=False)
    cmd, _ = servo.step((1, 0), (0, 0), (0, 0), [(0.2, 0.0)], off)
    np.testing.assert_allclose(cmd, [5.0, 0.0], atol=TOL)


def test_servo_threshold_is_the_braking_distance_at_the_largest_commanded_speed():
    """The stick is per axis in [-1, 1]: a diagonal commands S_c·√2 = 7.07 m/s, whose
    braking distance at 35 m/s² is 50/70 = 0.714 m; the default is that, rounded up."""
    p = ServoParams()
    braking = (p.S_c * math.sqrt(2)) ** 2 / (2 * 35.0)
    assert braking == pytest.approx(0.7142857142857143)
    assert braking <= p.scene_collision_proximity_threshold < braking + 0.01


def test_servo_butterworth_smoothing_in_velocities():
    """Butterworth on the positions with current = the last command (Servo's trajectory
    output) is, in velocities, v_k = (u_k + u_{k-1} − v_{k-1})/(1 + C): from rest at
    5 m/s, 2.0, then (5 + 5 − 2)/2.5 = 3.2, then (10 − 3.2)/2.5 = 2.72, …, to
    2·5/(2 + 1.5) = 2.857 m/s (the filter's gain 2/(2 + C))."""
    filt = servo.Filter()
    empty = np.zeros((0, 2))
    v = [filt.run(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, empty)[0] for _ in range(60)]
    np.testing.assert_allclose(v[:3], [2.0, 3.2, 2.72], atol=1e-12)
    assert v[-1] == pytest.approx(10 / 3.5, abs=1e-9)


def test_servo_ported_butterworth_FilterConverge_and_FilterReset():
    """moveit_core online_signal_smoothing/test/test_butterworth_filter.cpp (moveit2
    8fcb5d23), on the transcribed position filter: FilterConverge (coefficient 2: 0 from
    0; 100 samples of 5 converge to 5; a new sample moves it) and FilterReset (reset to
    5, then 5 gives 5; 100 moves it)."""
    lpf = ref.ButterworthFilter(2.0)
    assert lpf.filter(0.0) == 0.0
    for _ in range(100):
        value = lpf.filter(5.0)
    assert value == pytest.approx(5.0, rel=1e-15) and lpf.filter(100.0) != 5.0
    lpf = ref.ButterworthFilter(2.0)
    assert lpf.filter(0.0) == 0.0
    lpf.reset(5.0)
    assert lpf.filter(5.0) == 5.0 and lpf.filter(100.0) != 5.0
    with pytest.raises(ValueError, match="unstable"):
        ref.ButterworthFilter(0.5)


@settings(max_examples=40, deadline=None)
@given(commands=st.lists(st.floats(-5.0, 5.0), min_size=1, max_size=60))
def test_servo_smoothing_is_the_butterworth_filter_on_positions(commands):
    """The filter's velocity form (servo.tick) is the position filter of Servo's loop:
    the positions it flies, summed from its velocities, are the transcribed
    ButterworthFilter's on x_k = current_k + u_k·dt with current = the last command."""
    filt = servo.Filter(ServoParams(S_c=1.0))
    empty = np.zeros((0, 2))
    v = [filt.run(min(1.0, max(-1.0, u)), 0.0, 0.0, 0.0, 0.0, 0.0, empty)[0] for u in commands]
    clipped = [min(1.0, max(-1.0, u)) for u in commands]
    want = ref.servo_positions(clipped, 1.5, 0.01)
    np.testing.assert_allclose(np.cumsum(v) * 0.01, want, atol=1e-12)


def test_servo_checks_at_ten_hertz_and_halt_resets_the_smoothing():
    """collision_check_rate 10 Hz at 100 Hz: the scale of tick 0 holds for ticks 1–9
    whatever the position; tick 10 checks again. A halt (scale 0) sends 0 and resets
    the smoothing: the next free tick is 40 % of the command again."""
    p = ServoParams(scene_collision_proximity_threshold=0.36)
    filt = servo.Filter(p)
    wall = np.array([(0.56, 0.0)])  # clearance 0.36 from the origin: scale 1
    scales = []
    for k in range(11):
        x = 0.01 * k  # closer every tick
        filt.run(1.0, 0.0, x, 0.0, 0.0, 0.0, wall)
        scales.append(filt.diagnostics().extra["collision_velocity_scale"])
    assert scales[:10] == [1.0] * 10
    k36 = -math.log(0.001) / 0.36
    assert scales[10] == pytest.approx(math.exp(k36 * (0.36 - 0.1 - 0.36)))
    halt = servo.Filter(p)
    assert halt.run(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, np.array([(0.1, 0.0)]))[:2] == (0.0, 0.0)
    halt.reset()
    assert halt.run(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, np.zeros((0, 2)))[0] == pytest.approx(2.0)


@settings(max_examples=60, deadline=None)
@given(
    ticks=st.lists(st.tuples(S.sticks, S.vectors, st.integers(0, 2)), min_size=1, max_size=40),
    points=S.obstacle_lists,
    smooth=st.booleans(),
)
def test_servo_kernel_agrees_with_reference_over_ticks(ticks, points, smooth):
    """The 10 Hz check and the smoothing's memory: one Filter and the reference."""
    p = ServoParams(use_smoothing=smooth)
    filt, state = servo.Filter(p), [0.0] * ref.SERVO_STATE_LEN
    sets = [points, [], points[: len(points) // 2]]
    for stick, position, which in ticks:
        args = prepare(stick, position, (0.0, 0.0), sets[which])
        cmd = filt.run(*args)[:2]
        want = ref.servo_step(stick, position, (0.0, 0.0), sets[which], p, state)
        np.testing.assert_allclose(cmd, want, atol=TOL, rtol=0)


# --------------------------------------------------------------------------- CBF
def test_cbf_wall_ahead_at_rest_and_moving():
    """Wall at 0.5 m: b = sqrt(2·17.5·(0.3 − τ·v_n − δ)) on the edge at 0°."""
    cmd, diag = cbf.step((1, 0), (0, 0), (0, 0), wall_x(0.5))
    np.testing.assert_allclose(cmd, [math.sqrt(35 * 0.295), 0.0], atol=1e-9)
    assert diag.reason == "barrier"
    cmd, _ = cbf.step((1, 0), (0, 0), (2, 0), wall_x(0.5))
    np.testing.assert_allclose(cmd, [math.sqrt(35 * (0.3 - 0.02 - 0.005)), 0.0], atol=1e-9)


def test_cbf_side_wall_slides_and_keeps_every_point_constraint():
    pts = wall_y(0.5)
    cmd, _ = cbf.step((1, 0.3), (0, 0), (0, 0), pts)
    assert cmd[0] > 3.0 and cmd[1] < 1.5  # slides along, pushed off the wall
    n, b = ref.cbf_point_bounds((0, 0), (0, 0), pts, CBFParams())
    assert np.all(n @ cmd <= b + cbf.SOLVER_TOL)


def test_cbf_backing_away_is_free():
    cmd, _ = cbf.step((-1, 0), (0, 0), (0, 0), wall_x(0.25))
    np.testing.assert_allclose(cmd, [-5.0, 0.0], atol=TOL)


def test_cbf_flight_never_touches_the_wall():
    """Full stick at a wall from rest, and at 45°, with the simulator's dynamics."""
    from vsrc.sim.dynamics import step_robot

    pts = np.array(wall_x(2.0, -10, 10))
    for stick in [(1, 0), (1, 1), (1, -0.2)]:
        p, v = (0.0, 0.0), (0.0, 0.0)
        for _ in range(300):
            u, _ = cbf.step(stick, p, v, pts)
            p, v = step_robot(p, v, tuple(u), 35.0)
            assert 2.0 - p[0] > 0.2, (stick, p)


def test_cbf_reduction_is_conservative_and_pruning_exact():
    rng = np.random.default_rng(1)
    p = CBFParams()
    for _ in range(200):
        pts = rng.uniform(-2, 2, (40, 2))
        pts = pts[np.hypot(pts[:, 0], pts[:, 1]) > 0.25]
        stick = rng.uniform(-1, 1, 2)
        vel = rng.uniform(-4, 4, 2)
        cmd, _ = cbf.step(stick, (0, 0), vel, pts, p)
        n, b = ref.cbf_point_bounds((0, 0), vel, pts, p)
        assert np.all(n @ cmd <= b + cbf.SOLVER_TOL)
        G, h = ref.cbf_constraints((0, 0), vel, pts, p)
        np.testing.assert_allclose(cmd, ref.qp_exact(5 * stick, G, h), atol=cbf.SOLVER_TOL)


@settings(max_examples=200, deadline=None)
@given(stick=S.sticks, velocity=S.velocities, points=S.obstacle_lists)
def test_cbf_command_meets_every_point_constraint(stick, velocity, points):
    """The sector reduction is conservative: each point's own barrier holds."""
    cmd, _ = cbf.step(stick, (0, 0), velocity, points)
    n, b = ref.cbf_point_bounds((0, 0), velocity, points, CBFParams())
    assert np.all(n @ cmd <= b + cbf.SOLVER_TOL)


# ---------------------------------------------------------------------- CBF-ECBF
def test_ecbf_post_ahead_at_rest():
    """A post 0.5 m ahead, at rest, no latency term: d − D_s = 0.295 m, s =
    sqrt(2·17.5·0.295) = 3.2133 m/s, ḋ = 0, so ḣ + γh ≥ 0 is a_x ≤ γ·s = 32.133 m/s²
    < a_max: the command is 0 + 32.133·0.01 = 0.32133 m/s."""
    p = ECBFParams(tau=0.0)
    cmd, diag = ecbf.step((1, 0), (0, 0), (0, 0), [(0.5, 0.0)], p)
    s = math.sqrt(35 * 0.295)
    np.testing.assert_allclose(cmd, [10 * s * 0.01, 0.0], atol=1e-12)
    assert diag.reason == "barrier"


def test_ecbf_approach_brakes_and_backing_away_is_free():
    """At 3 m/s toward a post 0.5 m ahead: a_x ≤ γ(s − 3) − a_b·3/s = −14.21 m/s²: it
    brakes. Backing away from it the condition does not bind: V_H is sent."""
    p = ECBFParams(tau=0.0)
    s = math.sqrt(35 * 0.295)
    cmd, diag = ecbf.step((1, 0), (0, 0), (3, 0), [(0.5, 0.0)], p)
    np.testing.assert_allclose(cmd, [3 + (10 * (s - 3) - 17.5 * 3 / s) * 0.01, 0], atol=1e-12)
    cmd, diag = ecbf.step((-1, 0), (0, 0), (0, 0), [(0.5, 0.0)], p)
    assert cmd.tolist() == [-5.0, 0.0] and diag.reason == "free"


def test_ecbf_latency_moves_the_barrier_to_the_predicted_position():
    """tau: the barrier at p + τ·v; at 3 m/s, τ = 0.1 puts the post 0.3 m closer."""
    near = ecbf.step((1, 0), (0, 0), (3, 0), [(0.5, 0.0)], ECBFParams(tau=0.1))[0]
    moved = ecbf.step((1, 0), (0.3, 0), (3, 0), [(0.5, 0.0)], ECBFParams(tau=0.0))[0]
    np.testing.assert_allclose(near, moved, atol=1e-12)


def test_ecbf_flight_never_touches_the_wall():
    """Full stick at a wall from rest, straight and at 45°, the simulator's dynamics."""
    from vsrc.sim.dynamics import step_robot

    pts = np.array(wall_x(2.0, -10, 10))
    for stick in [(1, 0), (1, 1), (1, -0.2)]:
        p, v = (0.0, 0.0), (0.0, 0.0)
        for _ in range(300):
            u, _ = ecbf.step(stick, p, v, pts)
            p, v = step_robot(p, v, tuple(u), 35.0)
            assert 2.0 - p[0] > 0.2, (stick, p)


# -------------------------------------------------- compiled kernels vs references
REFS = {
    "PX4-CP": (px4.step, ref.px4_step, PX4Params(), TOL),
    "AP-AVOID": (ardupilot.step, ref.ap_step, APParams(), TOL),
    "AP-AVOID-stop": (ardupilot.step, ref.ap_step, APParams(AVOID_BEHAVE=1), TOL),
    "NAV2-CM": (nav2.step, ref.nav2_step, Nav2Params(), TOL),
    "NAV2-CM-velocity": (nav2.step, ref.nav2_step, Nav2Params(polygon_frame="velocity"), TOL),
    "SERVO": (servo.step, ref.servo_step, ServoParams(), TOL),
    "SERVO-unsmoothed": (servo.step, ref.servo_step, ServoParams(use_smoothing=False), TOL),
    "AP-AVOID-loiter": (ardupilot.step, ref.ap_step, APParams(input_mode="loiter"), TOL),
    "CBF": (cbf.step, ref.cbf_step, CBFParams(), cbf.SOLVER_TOL),
    "CBF-ECBF": (ecbf.step, ref.ecbf_step, ECBFParams(), cbf.SOLVER_TOL),
}


@pytest.mark.parametrize("name", sorted(REFS))
@settings(max_examples=150, deadline=None)
@given(stick=S.sticks, position=S.vectors, velocity=S.velocities, points=S.obstacle_lists)
def test_kernel_agrees_with_reference(name, stick, position, velocity, points):
    fast, slow, p, tol = REFS[name]
    cmd, _ = fast(stick, position, velocity, points, p)
    expected = slow(stick, position, velocity, points, p)
    np.testing.assert_allclose(cmd, expected, atol=tol, rtol=0)


@settings(max_examples=150, deadline=None)
@given(
    stick=S.sticks,
    position=S.vectors,
    velocity=S.velocities,
    points=S.obstacle_lists,
    age=st.floats(0.0, 0.6),
)
def test_px4_kernel_agrees_with_reference_with_data_age(stick, position, velocity, points, age):
    cmd, _ = px4.step(stick, position, velocity, points, PX4Params(), data_age=age)
    want = ref.px4_step(stick, position, velocity, points, PX4Params(), data_age=age)
    np.testing.assert_allclose(cmd, want, atol=TOL, rtol=0)


@pytest.mark.parametrize("mode", ["guided", "loiter"])
@pytest.mark.parametrize("behave", [0, 1])
@settings(max_examples=60, deadline=None)
@given(
    ticks=st.lists(st.tuples(S.sticks, st.integers(0, 2)), min_size=1, max_size=40),
    position=S.vectors,
    points=S.obstacle_lists,
    accel_max=st.sampled_from([3.0, 0.0, 35.0, 0.5]),
    filt_hz=st.sampled_from([0.25, 0.0, 5.0]),
)
def test_ap_kernel_agrees_with_reference_over_ticks(
    mode, behave, ticks, position, points, accel_max, filt_hz
):
    """Every memory (limit_accel, the faces' PRX_FILT filters, Loiter's velocity and
    braking): one Filter and the reference's state list over a sequence of ticks
    (stick, and which of three point sets: points, none, half)."""
    p = APParams(AVOID_BEHAVE=behave, AVOID_ACCEL_MAX=accel_max, PRX_FILT=filt_hz, input_mode=mode)
    filt, state = ardupilot.Filter(p), [0.0] * ref.AP_STATE_LEN
    sets = [points, [], points[: len(points) // 2]]
    for stick, which in ticks:
        args = prepare(stick, position, (0.0, 0.0), sets[which])
        cmd = filt.run(*args)[:2]
        want = ref.ap_step(stick, position, (0.0, 0.0), sets[which], p, state)
        np.testing.assert_allclose(cmd, want, atol=TOL, rtol=0)
        np.testing.assert_allclose(filt.state, state, atol=1e-7, rtol=0)


@pytest.mark.parametrize("name", sorted(REFS))
@settings(max_examples=40, deadline=None)
@given(
    stick=S.sticks,
    position=st.tuples(S.coordinate(-0.5, 0.5), S.coordinate(-0.5, 0.5)),
    velocity=S.velocities,
    shift=S.coordinate(0.3, 1.5),
)
def test_kernel_agrees_with_reference_on_walls(name, stick, position, velocity, shift):
    """Dense 1 cm walls near the robot (a corridor and its end), where bins and
    sectors are full and ties common."""
    fast, slow, p, tol = REFS[name]
    pts = wall_y(shift) + wall_y(-shift - 0.2) + wall_x(shift + 0.7, -2, 2)
    cmd, _ = fast(stick, position, velocity, pts, p)
    np.testing.assert_allclose(cmd, slow(stick, position, velocity, pts, p), atol=tol, rtol=0)


@pytest.mark.parametrize("name", sorted(REFS))
def test_kernel_agrees_with_reference_on_a_1080_point_scan(name):
    fast, slow, p, tol = REFS[name]
    rng = np.random.default_rng(7)
    ang = np.linspace(0, 2 * np.pi, 1080, endpoint=False)
    r = rng.uniform(0.3, 3.0, 1080)
    pts = np.c_[0.1 + r * np.cos(ang), -0.2 + r * np.sin(ang)]
    for stick, vel in [((1, 0.2), (2, 0)), ((-0.4, 0.9), (0, 0)), ((0.7, -0.7), (-3, 1))]:
        cmd, _ = fast(stick, (0.1, -0.2), vel, pts, p)
        np.testing.assert_allclose(cmd, slow(stick, (0.1, -0.2), vel, pts, p), atol=tol, rtol=0)
