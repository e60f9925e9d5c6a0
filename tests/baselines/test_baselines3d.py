"""The baselines' 3D forms (docs/baselines.md, "In 3D"): where a 3D form reduces to the
2D filter (every z equal) it gives the 2D command to 1e-12; hand-worked vertical cases;
the CBF's per-point QP; the exact 3D projection ``qp3``; bad input."""

import math

import daqp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc.baselines import (
    BASELINES3,
    FILTERS,
    FILTERS3,
    NO_3D_FORM,
    PARAMS,
    PARAMS3,
    APParams,
    APParams3D,
    CBFParams,
    ECBFParams3D,
    PX4Params,
    PX4Params3D,
    ServoParams,
    ardupilot_3d,
    cbf,
    cbf_3d,
    ecbf_3d,
    px4_3d,
    servo_3d,
    step3,
)
from vsrc.baselines._common import prepare3
from vsrc.baselines._qp3 import feasible3, qp3
from vsrc.baselines.cbf import qp2

TOL = 1e-12
REDUCING = ("PX4-CP", "AP-AVOID", "SERVO", "CBF-ECBF")  # the 3D forms that reduce to 2D
EXACT = ("PX4-CP", "AP-AVOID", "SERVO")  # ... with the same arithmetic: to the bit
NO_ACCEL_LIMIT = APParams3D(AVOID_ACCEL_MAX=0.0)


def grid(z, half=3.0, step=0.1):
    """A horizontal plane at height ``z`` sampled on a grid of ``step`` [m]."""
    n = int(round(half / step))
    return [(i * step, j * step, z) for i in range(-n, n + 1) for j in range(-n, n + 1)]


def wall3(x, z, lo=-3.0, hi=3.0):
    """A wall at ``x`` sampled every 1 cm in y, at one height ``z``."""
    n = int(round((hi - lo) * 100))
    return [(x, lo + k / 100, z) for k in range(n + 1)]


# ------------------------------------------------------- the reduction to 2D (z equal)
def _fly_both(name, params, scene, z, ticks):
    """Run the 2D filter and the 3D form (every z = ``z``, stick_z 0) over the same
    ticks (the 2D command fed back as the velocity); the largest difference (0 required
    of the commands of :data:`EXACT`)."""
    f2 = FILTERS[name](params)
    f3 = FILTERS3[name](params)
    pts, p, v, sticks = scene
    q2 = np.ascontiguousarray(pts, dtype=np.float64).reshape(-1, 2)
    q3 = np.column_stack([q2, np.full(len(q2), z)]) if len(q2) else np.zeros((0, 3))
    worst = 0.0
    for s in sticks[:ticks]:
        sx, sy = min(1.0, max(-1.0, s[0])), min(1.0, max(-1.0, s[1]))
        cx, cy, sc2 = f2.run(sx, sy, p[0], p[1], v[0], v[1], q2)
        (dx, dy, dz), sc3 = f3.run((sx, sy, 0.0), (p[0], p[1], z), (v[0], v[1], 0.0), q3)
        if name in EXACT:
            assert (dx, dy, dz) == (cx, cy, 0.0)
        worst = max(worst, abs(cx - dx), abs(cy - dy), abs(dz), abs(sc2 - sc3))
        p = (p[0] + 0.01 * cx, p[1] + 0.01 * cy)
        v = (cx, cy)
    return worst


coord = st.floats(-2.5, 2.5, allow_nan=False)
scenes = st.tuples(
    st.lists(st.tuples(coord, coord), min_size=0, max_size=60),
    st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)),
    st.tuples(st.floats(-4, 4), st.floats(-4, 4)),
    st.lists(st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2)), min_size=1, max_size=12),
)


@pytest.mark.parametrize(
    "name, params",
    [
        ("PX4-CP", None),
        ("AP-AVOID", None),
        ("AP-AVOID", APParams(AVOID_BEHAVE=1)),
        ("AP-AVOID", APParams(input_mode="loiter")),
        ("SERVO", None),
        ("CBF-ECBF", None),
    ],
)
@settings(max_examples=40, deadline=None)
@given(scene=scenes, z=st.floats(-5, 5), wall=st.floats(0.22, 1.5))
def test_every_z_equal_gives_the_2d_command(name, params, scene, z, wall):
    pts, p, v, sticks = scene
    pts = [*pts, *[(x / 100, wall) for x in range(-300, 301)]]  # a dense wall too
    assert _fly_both(name, params, (pts, p, v, sticks), z, 12) <= TOL


@pytest.mark.parametrize("name", REDUCING)
def test_every_z_equal_on_a_hallway_scene(name):
    walls = [(x / 100, 0.6) for x in range(-400, 401)] + [(x / 100, -0.6) for x in range(-400, 401)]
    walls += [(1.5, y / 100) for y in range(-60, 61)]
    sticks = [(1.0, 0.3)] * 40 + [(-0.2, 1.0)] * 20
    assert _fly_both(name, None, (walls, (0.0, 0.0), (0.0, 0.0), sticks), 1.7, 60) <= TOL


def test_cbf_3d_with_every_z_equal_is_the_exact_per_point_filter():
    # not the 2D reduction: its rows are a conservative cover of the per-point rows, so the
    # 2D command is feasible for the 3D rows and the 3D command is at least as close to V_H
    rng = np.random.default_rng(3)
    p = CBFParams()
    for _ in range(200):
        pts = rng.uniform(-2, 2, (rng.integers(1, 80), 2))
        pos = rng.uniform(-0.2, 0.2, 2)
        vel = rng.uniform(-3, 3, 2)
        stick = rng.uniform(-1, 1, 2)
        c2, _ = cbf.step(stick, pos, vel, pts, p)
        q3 = np.column_stack([pts, np.zeros(len(pts))])
        c3, d3 = cbf_3d.step3((*stick, 0.0), (*pos, 0.0), (*vel, 0.0), q3, p)
        vh = p.S_c * np.array([*stick, 0.0])
        assert c3[2] == 0.0
        assert np.linalg.norm(c3 - vh) <= np.linalg.norm(np.array([*c2, 0.0]) - vh) + 1e-6
        G = np.empty((len(q3), 3))
        h = np.empty(len(q3))
        a_b = p.alpha_brake * p.a_max
        m, _, _ = cbf_3d.rows3(G, h, np.array([*pos, 0.0]), np.array([*vel, 0.0]), q3,
                               p.robot_radius, a_b, p.tau, p.delta, math.inf)  # fmt: skip
        assert np.all(G[:m] @ np.array([*c2, 0.0]) <= h[:m] + 1e-6)  # 2D's answer feasible
        assert np.all(G[:m] @ c3 <= h[:m] + 1e-6)  # and the 3D answer


# ---------------------------------------------------------------------- PX4-CP
def test_px4_3d_passes_the_climb_under_a_ceiling():
    # a 4 m square ceiling 0.5 m up: its corners are 10.02° up, outside the ±10° band
    cmd, diag = step3("PX4-CP", (0, 0, 1), (0, 0, 1), (0, 0, 0), grid(1.5, half=2.0))
    assert cmd.tolist() == [0.0, 0.0, 5.0] and diag.extra["band_points"] == 0
    # and the descent onto a floor 0.3 m below, at full stick
    cmd, _ = step3("PX4-CP", (0, 0, -1), (0, 0, 0.3), (0, 0, -5), grid(0.0))
    assert cmd[2] == -5.0


def test_px4_3d_sees_a_wall_at_its_height_as_the_2d_filter():
    cmd, diag = step3("PX4-CP", (1, 0, 0), (0, 0, 1), (0, 0, 0), wall3(1.0, 1.0))
    assert cmd.round(9).tolist() == [0.665, 0.0, 0.0] and diag.reason == "braking"  # 0.95·0.7


def test_px4_3d_band_is_ten_degrees_either_side():
    # a wall strip 1 m ahead at height dz: inside the band when atan(dz/1) <= 10°
    inside = 0.99 * math.tan(math.radians(10.0))
    outside = 1.01 * math.tan(math.radians(10.0))
    strip_in = wall3(1.0, inside, lo=-0.1, hi=0.1)
    strip_out = wall3(1.0, outside, lo=-0.1, hi=0.1)
    cmd_in, _ = step3("PX4-CP", (1, 0, 0), (0, 0, 0), (0, 0, 0), strip_in)
    cmd_out, diag = step3("PX4-CP", (1, 0, 0), (0, 0, 0), (0, 0, 0), strip_out)
    assert round(float(cmd_in[0]), 9) == 0.665  # its nearest point projects to 1 m: the 2D case
    assert cmd_out.tolist() == [5.0, 0.0, 0.0] and diag.extra["band_points"] == 0
    wide = PX4Params3D(vertical_fov_deg=40.0)
    cmd_wide, _ = step3("PX4-CP", (1, 0, 0), (0, 0, 0), (0, 0, 0), strip_out, wide)
    assert round(float(cmd_wide[0]), 9) == 0.665


def test_px4_3d_a_ceiling_far_away_is_a_horizontal_obstacle_in_the_band():
    # a plane 0.5 m up enters the ±10° band beyond 0.5/tan 10° = 2.84 m: every bin then
    # holds it (at its horizontal distance), and the braking curve slows level flight
    cmd, diag = step3("PX4-CP", (1, 0, 0), (0, 0, 1), (0, 0, 0), grid(1.5, half=4.0))
    bins = diag.extra["bins_cm"]
    assert np.all((bins >= 284) & (bins <= 300))  # every bin: the plane entering the band
    # the command: the limiting bin's 0.95·(d − CP_DIST)/cos(angle to the guided direction)
    k, g = diag.extra["bin"], diag.extra["guided_bin"]
    limit = 0.95 * (bins[k] / 100 - 0.3) / math.cos(math.radians(10 * (k - g)))
    assert float(np.hypot(cmd[0], cmd[1])) == pytest.approx(limit, abs=1e-9) and cmd[2] == 0.0
    assert diag.reason == "braking" and limit < 5.0


def test_px4_3d_stale_data_stops_the_horizontal_only():
    f = px4_3d.Filter3D()
    cmd, _ = f.run((1.0, 0.0, -1.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), np.zeros((0, 3)),
                   data_age=0.5)  # fmt: skip
    assert cmd == (0.0, 0.0, -5.0) and f.diagnostics().reason == "stale"


# ------------------------------------------------------------------- AP-AVOID
def test_ap_3d_ceiling_half_a_metre_above_is_limited_by_the_boundarys_layer_3():
    # layer 3 (15°–45°) holds the ceiling's nearest point below 45°, the grid point
    # (0.5, 0.1, 0.5) away: r = sqrt(0.51); its boundary points lie on the 30° cone,
    # r·sin 30° up, so the climb is cut to r·sin 30° − AVOID_MARGIN (the linear zone)
    cmd, diag = step3("AP-AVOID", (0, 0, 1), (0, 0, 1), (0, 0, 0), grid(1.5), NO_ACCEL_LIMIT)
    r = math.sqrt(0.51)
    assert cmd[2] == pytest.approx(r * 0.5 - 0.3, abs=1e-9)
    assert abs(cmd[0]) < 1e-12 and abs(cmd[1]) < 1e-12
    assert diag.extra["obstacle"] == 3 * 8 + 0 and diag.extra["upward_distance"] == 0.5


def test_ap_3d_a_single_point_above_is_seen_on_layer_4s_sixty_degree_cone():
    cmd, _ = step3("AP-AVOID", (0, 0, 1), (0, 0, 0), (0, 0, 0), [(0.0, 0.0, 0.5)], NO_ACCEL_LIMIT)
    assert cmd[2] == pytest.approx(0.5 * math.sin(math.radians(60)) - 0.3, abs=1e-9)


def test_ap_3d_adjust_velocity_z_under_the_upward_rangefinder_alone():
    # the proximity sensor's range (0.9 m) misses a ceiling 1 m up; the upward rangefinder
    # (8 m) reads it: max_alt_diff = 1 − 0.3 = 0.7 m, climb <= sqrt-controller(kP_z = 1,
    # min(35, 1) m/s², 70 cm): the linear zone, 0.7 m/s
    p = APParams3D(AVOID_ACCEL_MAX=0.0, sensor_max_distance=0.9)
    cmd, diag = step3("AP-AVOID", (0, 0, 1), (0, 0, 0), (0, 0, 0), grid(1.0), p)
    assert cmd[2] == pytest.approx(0.7, abs=1e-9) and diag.reason == "free"
    # breached (0.2 m up, inside the 0.3 m margin): climb <= 0 and a back-away down of
    # get_max_speed(1, 100 cm/s², 10 cm) = 0.1 m/s
    p = APParams3D(AVOID_ACCEL_MAX=0.0, sensor_max_distance=0.1)
    cmd, diag = step3("AP-AVOID", (0, 0, 1), (0, 0, 0), (0, 0, 0), grid(0.2), p)
    assert cmd[2] == pytest.approx(-0.1, abs=1e-9) and diag.reason == "backing-up"
    # a level command is left alone (adjust_velocity_z returns on a zero climb)
    cmd, _ = step3("AP-AVOID", (0, 0, 0), (0, 0, 0), (0, 0, 0), grid(0.2), p)
    assert cmd.tolist() == [0.0, 0.0, 0.0]


def test_ap_3d_does_not_limit_a_descent_onto_the_floor():
    # PRX_IGN_GND with the downward rangefinder: points more than alt − 1 m below ignored
    cmd, diag = step3("AP-AVOID", (0, 0, -1), (0, 0, 1), (0, 0, 0), grid(0.0), NO_ACCEL_LIMIT)
    assert cmd.tolist() == [0.0, 0.0, -5.0] and diag.extra["rangefinder_alt"] == 1.0
    # without it the floor fills the lower layers and the descent is cut
    p = APParams3D(AVOID_ACCEL_MAX=0.0, PRX_IGN_GND=False)
    cmd, _ = step3("AP-AVOID", (0, 0, -1), (0, 0, 1), (0, 0, 0), grid(0.0), p)
    assert -5.0 < cmd[2] < 0.0


def test_ap_3d_loiter_climb_goes_through_adjust_velocity_z():
    p = APParams3D(AVOID_ACCEL_MAX=0.0, sensor_max_distance=0.9, input_mode="loiter")
    cmd, _ = step3("AP-AVOID", (0, 0, 1), (0, 0, 0), (0, 0, 0), grid(1.0), p)
    assert cmd[2] == pytest.approx(0.7, abs=1e-9)


def test_ap_3d_keeps_its_memory_and_reset_forgets_it():
    f = ardupilot_3d.Filter3D()
    args = ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0),
            np.asarray(wall3(1.0, 1.0), dtype=np.float64))  # fmt: skip
    first, _ = f.run(*args)
    second, _ = f.run(*args)
    # limit_accel: the output moves 35 m/s² · 0.01 s from the pilot's 5 m/s, then on
    assert np.linalg.norm(np.subtract(first, (5.0, 0.0, 0.0))) == pytest.approx(0.35)
    assert np.linalg.norm(np.subtract(second, first)) == pytest.approx(0.35)
    f.reset()
    assert f.run(*args)[0] == first


# ------------------------------------------------------------------- SERVO, ECBF, CBF
def test_servo_3d_slows_the_climb_under_a_ceiling_by_its_3d_distance():
    p = ServoParams(use_smoothing=False)
    cmd, diag = step3("SERVO", (0, 0, 1), (0, 0, 0), (0, 0, 0), [(0.0, 0.0, 0.56)], p)
    scale = math.exp(-math.log(1000) / 0.72 * (0.72 - 0.36))
    assert cmd[2] == pytest.approx(5 * scale, abs=1e-12) and diag.limiting_direction == (0, 0, 1)


def test_ecbf_3d_ceiling_is_the_2d_wall_turned_on_its_side():
    ceiling = [(x / 100, 0.0, 0.5) for x in range(-300, 301)]
    _, diag = step3("CBF-ECBF", (0, 0, 1), (0, 0, 0), (0, 0, 3), ceiling, ECBFParams3D(tau=0.0))
    s = math.sqrt(35 * 0.295)
    assert diag.extra["acceleration"][2] == pytest.approx(10 * (s - 3) - 17.5 * 3 / s, abs=1e-9)


def test_cbf_3d_ceiling_bound():
    cmd, diag = step3("CBF", (0, 0, 1), (0, 0, 0), (0, 0, 0), grid(0.5))
    assert cmd[2] == pytest.approx(math.sqrt(2 * 17.5 * 0.295), abs=1e-6)
    assert abs(cmd[0]) < 1e-6 and abs(cmd[1]) < 1e-6 and diag.reason == "barrier"


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_cbf_3d_turns_with_the_scene(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(3, 3))
    rot, _ = np.linalg.qr(a)
    pts = rng.uniform(-1.5, 1.5, (30, 3))
    vel = rng.uniform(-2, 2, 3)
    stick = rng.uniform(-0.5, 0.5, 3)  # rotated, it stays within the per-axis [-1, 1]
    c, _ = step3("CBF", stick, (0, 0, 0), vel, pts)
    cr, _ = step3("CBF", rot @ stick, (0, 0, 0), rot @ vel, pts @ rot.T)
    assert np.allclose(rot @ c, cr, atol=1e-5)


def test_cbf_3d_a_point_at_the_centre_stops():
    cmd, diag = step3("CBF", (1, 0, 0), (0, 0, 0), (0, 0, 0), [(0.0, 0.0, 0.0), (3.0, 0, 0)])
    assert cmd.tolist() == [0.0, 0.0, 0.0] and diag.reason == "contact"


# ---------------------------------------------------------------------- qp3
def test_qp3_agrees_with_daqp_on_random_polyhedra():
    rng = np.random.default_rng(7)
    act = np.zeros(3, dtype=np.int64)
    for trial in range(500):
        m = int(rng.integers(1, 30))
        G = rng.normal(size=(m, 3))
        G /= np.linalg.norm(G, axis=1)[:, None]
        h = rng.uniform(0, 2, m)
        if trial % 4 == 0:
            h[: m // 2] = 0.0
        a = rng.normal(size=3) * 3
        ux, uy, uz, n = qp3(G, h, m, *a, act)
        x, _, flag, _ = daqp.solve(np.eye(3), -a, G, h, np.full(m, -1e30), np.zeros(m, np.intc))
        assert flag >= 1
        assert np.allclose([ux, uy, uz], x, atol=1e-8)
        assert feasible3(G, h, m, ux, uy, uz, 1e-9)
        assert (n == 0) == bool(np.all(G @ a <= h + 1e-12 * (1 + np.abs(h))))


def test_qp3_on_rows_with_z_zero_is_qp2():
    rng = np.random.default_rng(8)
    act2, act3 = np.zeros(2, dtype=np.int64), np.zeros(3, dtype=np.int64)
    for _ in range(500):
        m = int(rng.integers(1, 32))
        ang = rng.uniform(0, 2 * math.pi, m)
        G2 = np.column_stack([np.cos(ang), np.sin(ang)])
        h = rng.uniform(0, 2, m)
        a = rng.normal(size=2) * 3
        u2 = qp2(G2, h, m, a[0], a[1], act2)
        u3 = qp3(np.column_stack([G2, np.zeros(m)]), h, m, a[0], a[1], 0.0, act3)
        assert abs(u2[0] - u3[0]) <= 1e-12 and abs(u2[1] - u3[1]) <= 1e-12 and u3[2] == 0.0


def test_qp3_vertex_of_three_planes():
    G = np.eye(3)
    h = np.array([1.0, 2.0, 3.0])
    ux, uy, uz, n = qp3(G, h, 3, 5.0, 5.0, 5.0, np.zeros(3, dtype=np.int64))
    assert (ux, uy, uz, n) == (1.0, 2.0, 3.0, 3)


# ------------------------------------------------------------------- registry, bad input
def test_the_registry_names_every_baseline_once():
    assert set(FILTERS3) | set(NO_3D_FORM) == set(FILTERS)
    assert not set(FILTERS3) & set(NO_3D_FORM)
    assert set(BASELINES3) == set(FILTERS3) == set(PARAMS3)
    for name, kind in PARAMS3.items():
        assert issubclass(kind, PARAMS[name])


def test_nav2_has_no_3d_form_and_says_why():
    with pytest.raises(ValueError, match="NAV2-CM has no 3D form: Nav2's Collision Monitor is a "
                                         "ground robot's filter") as exc:  # fmt: skip
        step3("NAV2-CM", (1, 0, 0), (0, 0, 0), (0, 0, 0), [])
    assert "\n" not in str(exc.value)
    with pytest.raises(ValueError, match="baseline must be one of PX4-CP"):
        step3("nope", (1, 0, 0), (0, 0, 0), (0, 0, 0), [])


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: PX4Params3D(vertical_fov_deg=0.0), "PX4Params3D.vertical_fov_deg must be in"),
        (lambda: PX4Params3D(vertical_fov_deg=180.0), "PX4Params3D.vertical_fov_deg must be in"),
        (lambda: PX4Params3D(CP_DIST=-1.0), "PX4Params3D.CP_DIST must be > 0"),
        (lambda: APParams3D(rangefinder_half_angle_deg=90.0), "rangefinder_half_angle_deg"),
        (lambda: APParams3D(accel_z=0.0), "APParams3D.accel_z must be > 0"),
        (lambda: APParams3D(AVOID_BEHAVE=2), "APParams3D.AVOID_BEHAVE must be 0"),
        (lambda: ECBFParams3D(n_elevation=2), "n_elevation must be an odd integer"),
        (lambda: px4_3d.Filter3D(APParams()), "params must be a PX4Params3D"),
        (lambda: ardupilot_3d.Filter3D(PX4Params()), "params must be an APParams3D"),
        (lambda: servo_3d.Filter3D(CBFParams()), "params must be a ServoParams"),
        (lambda: ecbf_3d.Filter3D(CBFParams()), "params must be an ECBFParams3D"),
        (lambda: prepare3((1, 0), (0, 0, 0), (0, 0, 0), []), "stick is 2D"),
        (lambda: prepare3((1, 0, 0), (0, 0, 0), (0, 0, 0), [(1, 2)]), "points are 2D"),
        (lambda: prepare3((1, 0, 0), (0, 0, float("nan")), (0, 0, 0), []), "position must be"),
    ],
)
def test_bad_input_is_one_clear_line(make, message):
    with pytest.raises(ValueError, match=message) as exc:
        make()
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("name", list(FILTERS3))
def test_a_2d_parameter_object_takes_the_3d_defaults(name):
    f = FILTERS3[name](PARAMS[name]())
    assert isinstance(f.params, PARAMS3[name])
    assert f.params == PARAMS3[name]()


@pytest.mark.parametrize("name", list(FILTERS3))
def test_no_points_passes_the_operator_and_nan_points_are_skipped(name):
    quiet = {"SERVO": ServoParams(use_smoothing=False), "AP-AVOID": NO_ACCEL_LIMIT}
    cmd, _ = step3(name, (0.4, -0.2, 0.6), (0, 0, 1), (0, 0, 0), [], quiet.get(name))
    assert cmd == pytest.approx([2.0, -1.0, 3.0], abs=1e-12)
    cmd, _ = step3(name, (0.4, -0.2, 0.6), (0, 0, 1), (0, 0, 0), [(np.nan, 0, 1)],
                   quiet.get(name))  # fmt: skip
    assert cmd == pytest.approx([2.0, -1.0, 3.0], abs=1e-12)
