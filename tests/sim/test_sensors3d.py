"""3D sensors (docs/worlds3d.md): the depth camera and the spinning LIDAR against exact
distances, their noise, dropout and range limits, and their timing and stale-data rule."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vsrc
from tests.sim.test_world3d import on_surface
from vsrc.core.law import N_OUT
from vsrc.core.status import Status
from vsrc.sim.sensors3d import (
    DepthCamera,
    DepthCameraParams,
    Lidar3D,
    Lidar3DParams,
    SensorFeed,
)
from vsrc.sim.world3d import Box, Target3D, Wall3D, World3D, load_world3d

EXACT_CAMERA = DepthCameraParams(downsample=8, noise=0.0, dropout=0.0)
EXACT_LIDAR = Lidar3DParams(azimuth_step=1.0, noise=0.0, dropout=0.0)
ANY_DEPTH = DepthCameraParams(downsample=8, noise=0.0, dropout=0.0, min_range=0.0)
EXIT = [[9, 1, 0], [9, -1, 0], [9, -1, 1]]


def box_world(**kw):
    """A box whose near face is the plane x = 2, |y| <= 1, |z| <= 1: 2 m ahead of the origin."""
    return World3D("box", "", [0, 0, 0], EXIT, [Target3D([8, 0, 0])],
                   boxes=[Box([3, 0, 0], [2, 2, 2])], **kw)  # fmt: skip


def floor_world():
    return World3D("floor", "", [0, 0, 1], EXIT, [Target3D([8, 0, 1])], floor=0.0)


# --- exact distances --------------------------------------------------------------------------


def test_a_box_face_2_m_ahead_is_at_depth_2_in_every_pixel_that_sees_it():
    cam = DepthCamera(box_world(), EXACT_CAMERA)
    depth = cam.depth_image((0.0, 0.0, 0.0))
    assert depth.shape == cam.shape == (60, 106)
    seen = np.isfinite(depth)
    # the face spans ±26.6° both ways: inside the 87° × 58° view, the centre of the image
    rows, cols = np.nonzero(seen)
    assert rows.min() > 0 and rows.max() < 59 and cols.min() > 0 and cols.max() < 105
    assert np.abs(depth[seen] - 2.0).max() <= 1e-12
    assert seen[29:31, 52:54].all()  # the central rays
    # the scan: ranges 2/cos(angle), the points on the face
    scan = cam.scan((0.0, 0.0, 0.0), np.random.default_rng(0))
    assert len(scan.points) == seen.sum()
    np.testing.assert_allclose(scan.points[:, 0], 2.0, atol=1e-12)
    np.testing.assert_allclose(scan.ranges, np.linalg.norm(scan.points, axis=1), atol=1e-12)


def test_a_lidar_meets_the_box_face_at_2_over_cos_elevation():
    lidar = Lidar3D(box_world(), EXACT_LIDAR)
    r = lidar.ranges((0.0, 0.0, 0.0)).reshape(lidar.n_azimuths, 16)
    el = np.radians(np.linspace(-15, 15, 16))
    np.testing.assert_allclose(r[0], 2.0 / np.cos(el), atol=1e-12)  # azimuth 0: straight ahead
    # 45° to the side the face (|y| <= 1 at x = 2) is missed: nothing within 100 m
    assert np.isinf(r[45]).all()


def test_a_downward_beam_meets_the_floor_at_height_over_sine():
    lidar = Lidar3D(floor_world(), EXACT_LIDAR)
    r = lidar.ranges((0.3, -0.2, 1.0), yaw=0.7).reshape(lidar.n_azimuths, 16)
    el = np.radians(np.linspace(-15, 15, 16))
    down = el < 0
    np.testing.assert_allclose(r[:, down], np.broadcast_to(1.0 / np.sin(-el[down]), (360, 8)),
                               rtol=1e-12)  # fmt: skip
    assert np.isinf(r[:, ~down]).all()  # level and upward beams: no ceiling
    # a camera pitched straight down sees the floor at its height in the centre
    cam = DepthCamera(floor_world(), EXACT_CAMERA)
    depth = cam.depth_image((0.0, 0.0, 1.0), pitch=-math.pi / 2)
    np.testing.assert_allclose(depth, 1.0, atol=1e-12)  # a plane facing the camera: depth = 1


def test_a_ray_through_a_window_passes_and_one_beside_it_does_not():
    w = load_world3d("window")  # window x = 6, y 3.5..4.5, z 1..2; far wall x = 12
    cam = DepthCamera(w, EXACT_CAMERA)
    depth = cam.depth_image((5.0, 4.0, 1.5))
    assert depth[29:31, 52:54] == pytest.approx(7.0, abs=1e-12)  # through, to the far wall
    beside = cam.depth_image((5.0, 2.0, 1.5))
    assert beside[29:31, 52:54] == pytest.approx(1.0, abs=1e-12)  # the dividing wall
    lidar = Lidar3D(w, EXACT_LIDAR)
    r = lidar.ranges((5.0, 4.0, 1.5)).reshape(lidar.n_azimuths, 16)
    el = np.radians(np.linspace(-15, 15, 16))
    # azimuth 0: every beam passes the window 1 m ahead (|tan el| <= 0.27 < 0.5), then meets
    # the far wall 7 m ahead or, steeper than tan el = 1.5/7, the floor or the ceiling
    expected = np.minimum(7.0 / np.cos(el), 1.5 / np.abs(np.sin(el)))
    np.testing.assert_allclose(r[0], expected, rtol=1e-12)
    assert (r[0] > 1.0 / np.cos(el)).all()


def test_yaw_turns_the_camera():
    w = World3D("side", "", [0, 0, 0], EXIT, [Target3D([8, 0, 0])],
                boxes=[Box([0, 3, 0], [2, 2, 2])])  # fmt: skip  # near face y = 2
    cam = DepthCamera(w, EXACT_CAMERA)
    assert np.isnan(cam.depth_image((0.0, 0.0, 0.0))).all()
    depth = cam.depth_image((0.0, 0.0, 0.0), yaw=math.pi / 2)
    assert np.nanmax(np.abs(depth - 2.0)) <= 1e-12 and np.isfinite(depth).sum() > 100


# --- every return lies on a surface -------------------------------------------------------------

BOX = st.tuples(
    st.floats(-4, 4), st.floats(-4, 4), st.floats(0.3, 3),  # centre
    st.floats(0.1, 3), st.floats(0.1, 3), st.floats(0.1, 2),  # size
    st.floats(-180, 180),  # yaw
)  # fmt: skip


@settings(max_examples=40, deadline=None)
@given(st.lists(BOX, min_size=1, max_size=5), st.floats(-math.pi, math.pi),
       st.floats(-0.5, 0.5), st.floats(2.0, 4.0))  # fmt: skip
def test_every_return_lies_on_a_surface(boxes, yaw, pitch, ceiling):
    world = World3D(
        "random", "", [0, 0, 1], EXIT, [Target3D([8, 0, 1])],
        walls=[Wall3D([[-6, -6], [6, -6], [6, 6]], [0.0, ceiling])],
        boxes=[Box([x, y, z], [a, b, c], t) for x, y, z, a, b, c, t in boxes],
        floor=0.0, ceiling=ceiling,
    )  # fmt: skip
    origin = (0.1, -0.2, 0.9)
    rng = np.random.default_rng(0)
    for scan in (
        DepthCamera(world, ANY_DEPTH).scan(origin, rng, yaw=yaw, pitch=pitch),
        Lidar3D(world, Lidar3DParams(azimuth_step=4.0, noise=0.0, dropout=0.0)).scan(
            origin, rng, yaw=yaw
        ),
    ):
        assert len(scan.points) > 0
        assert on_surface(world, scan.points).max() <= 1e-9
        np.testing.assert_allclose(np.linalg.norm(scan.points - origin, axis=1), scan.ranges,
                                   atol=1e-9)  # fmt: skip


# --- noise, dropout, range limits ---------------------------------------------------------------


def test_range_limits_empty_the_pixels_too_near_or_too_far():
    near = box_world()
    cam = DepthCamera(near, EXACT_CAMERA)
    assert len(cam.scan((1.95, 0.0, 0.0), np.random.default_rng(0)).points) == 0  # 5 cm < 0.1 m
    assert len(cam.scan((1.85, 0.0, 0.0), np.random.default_rng(0)).points) > 0
    far = DepthCamera(near, DepthCameraParams(downsample=8, noise=0.0, dropout=0.0, max_range=1.5))
    assert len(far.scan((0.0, 0.0, 0.0), np.random.default_rng(0)).points) == 0
    lidar = Lidar3D(near, Lidar3DParams(azimuth_step=1.0, noise=0.0, dropout=0.0, max_range=1.9))
    assert len(lidar.scan((0.0, 0.0, 0.0), np.random.default_rng(0)).points) == 0


def test_dropout_and_noise_follow_their_parameters_and_draw_order():
    w = floor_world()
    p = Lidar3DParams(azimuth_step=0.4, noise=0.02, dropout=0.1)
    lidar = Lidar3D(w, p)
    origin = (0.0, 0.0, 1.0)
    scan = lidar.scan(origin, np.random.default_rng(5))
    # the same draws by hand: one uniform per ray, then one normal per ray kept
    rng = np.random.default_rng(5)
    true = lidar.ranges(origin)
    seen = np.isfinite(true) & (rng.random(true.shape[0]) >= p.dropout)
    noisy = true[seen] + rng.normal(0.0, p.noise, seen.sum())
    keep = (noisy >= p.min_range) & (noisy <= p.max_range)
    np.testing.assert_array_equal(scan.ranges, noisy[keep])
    # about 10 % of the 7,200 floor rays dropped (binomial: sd 25 rays)
    n_floor = np.isfinite(true).sum()
    assert abs((n_floor - len(scan.ranges)) - 0.1 * n_floor) < 5 * math.sqrt(0.09 * n_floor)
    # the errors have sd 2 cm
    err = scan.ranges - true[seen][keep]
    assert abs(err.std() - 0.02) < 0.002 and abs(err.mean()) < 0.002


def test_the_camera_noise_grows_with_the_square_of_the_depth():
    w = box_world()
    cam = DepthCamera(w, DepthCameraParams(downsample=2, noise=0.01, dropout=0.0))
    scan = cam.scan((0.0, 0.0, 0.0), np.random.default_rng(1))
    err = scan.points[:, 0] - 2.0  # depth error at depth 2: sd 0.01·4 = 4 cm
    assert len(err) > 1000 and abs(err.std() - 0.04) < 0.004
    # each point stays on its pixel's ray (the noise moves it along the ray only): its
    # image coordinates u = −f_x·y/x, v = −f_y·z/x are those of a pixel centre, 2 pixels apart
    fx = 424 / math.tan(math.radians(43.5))
    fy = 240 / math.tan(math.radians(29.0))
    x, y, z = scan.points.T
    for coord, f in ((-fx * y / x, fx), (-fy * z / x, fy)):
        assert np.abs((coord - 1.0) / 2.0 - np.round((coord - 1.0) / 2.0)).max() < 1e-6, f


def test_the_image_has_the_field_of_view_and_the_downsampled_size():
    for k, shape in ((1, (480, 848)), (2, (240, 424)), (8, (60, 106)), (3, (160, 282))):
        assert DepthCamera(box_world(), DepthCameraParams(downsample=k)).shape == shape
    cam = DepthCamera(box_world(), DepthCameraParams())
    d = cam.directions()
    half_h = np.degrees(np.arctan2(np.abs(d[:, 1]), d[:, 0])).max()
    half_v = np.degrees(np.arctan2(np.abs(d[:, 2]), d[:, 0])).max()
    assert 43.4 < half_h < 43.5 and 28.9 < half_v < 29.0  # pixel centres, half a pixel in
    lidar = Lidar3D(box_world(), Lidar3DParams())
    assert (lidar.n_azimuths, lidar.n_rays) == (1800, 28_800)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: DepthCameraParams(downsample=0), "downsample must be an integer in"),
        (lambda: DepthCameraParams(fov_h=180), "fov_h must be in (0, 180)"),
        (lambda: DepthCameraParams(max_range=0.05), "max_range must be > min_range"),
        (lambda: DepthCameraParams(dropout=1.0), "dropout must be in [0, 1)"),
        (lambda: DepthCameraParams(latency=-0.1), "latency must be >= 0"),
        (lambda: DepthCameraParams(noise=math.nan), "noise must be >= 0"),
        (lambda: Lidar3DParams(beams=0), "beams must be an integer in"),
        (lambda: Lidar3DParams(azimuth_step=0.0), "azimuth_step must be in"),
        (lambda: Lidar3DParams(elevation_max=-20.0), "elevation_max must be in"),
        (lambda: Lidar3DParams(rate=0.0), "rate must be in (0, 100]"),
        (lambda: Lidar3DParams(max_range=True), "max_range must be"),
    ],
)
def test_bad_parameters_name_themselves(make, message):
    with pytest.raises(ValueError) as info:
        make()
    assert message in str(info.value)


def test_a_sensor_refuses_a_bad_pose():
    cam = DepthCamera(box_world(), EXACT_CAMERA)
    with pytest.raises(ValueError, match="position must be 3 finite numbers"):
        cam.scan((0.0, 0.0), np.random.default_rng(0))
    with pytest.raises(ValueError, match="yaw must be a finite angle"):
        cam.scan((0.0, 0.0, 0.0), np.random.default_rng(0), yaw=math.inf)
    with pytest.raises(TypeError, match="World3D"):
        Lidar3D("window")


# --- timing: latency and the stale-data stop ----------------------------------------------------


def test_the_feed_captures_at_the_rate_and_delivers_after_the_latency():
    lidar = Lidar3D(box_world(), Lidar3DParams(azimuth_step=10.0, rate=10.0, latency=0.05))
    feed = SensorFeed(lidar)
    rng = np.random.default_rng(0)
    delivered = []
    for k in range(40):
        t = k * 0.01
        scan = feed.update(t, (0.0, 0.0, 0.0), rng)
        if scan is not None:
            delivered.append((round(t, 9), scan.time))
        if feed.latest is not None:
            assert feed.age(t) <= 0.05 + 0.1 + 1e-9  # latency + one period at most
    assert delivered == [(0.05, 0.0), (0.15, 0.1), (0.25, 0.2), (0.35, 0.3)]
    assert feed.max_data_age == pytest.approx(0.35)  # latency + 3 periods
    with pytest.raises(ValueError, match="t went back, from 0.39 to 0.2"):
        feed.update(0.2, (0.0, 0.0, 0.0), rng)


def test_a_failed_sensor_goes_stale_exactly_when_its_data_is_older_than_max_data_age():
    cam = DepthCamera(box_world(), DepthCameraParams(downsample=16, rate=20.0, latency=0.02))
    feed = SensorFeed(cam, max_data_age=0.205)  # off the 10 ms grid: no tie at a tick
    rng = np.random.default_rng(0)
    stale = []
    for k in range(60):
        t = k * 0.01
        feed.update(t, (0.0, 0.0, 0.0), rng, working=t < 0.2)  # last capture at t = 0.15
        stale.append(feed.stale(t))
    # nothing until the first delivery at 0.02; the last frame (0.15) is stale after 0.355
    assert stale == [True] * 2 + [False] * 34 + [True] * 24


def test_the_feed_stops_the_robot_as_the_rate_controller_does():
    """The feed's rule is RateController's: fed the feed's frames and their capture times,
    the controller reports STALE_DATA at exactly the ticks the feed calls stale."""
    lidar = Lidar3D(box_world(), Lidar3DParams(azimuth_step=5.0, rate=10.0, latency=0.03))
    feed = SensorFeed(lidar, max_data_age=0.255)  # off the 10 ms grid: no tie at a tick
    ctl = vsrc.RateController("R3", max_data_age=feed.max_data_age)
    rng = np.random.default_rng(0)
    out = np.empty(N_OUT)
    stale = 0
    for k in range(100):
        t = k * 0.01
        scan = feed.update(t, (0.0, 0.0, 0.0), rng, working=t < 0.4)
        new = None if scan is None else np.ascontiguousarray(scan.points[:, :2])
        status = ctl.step_into(out, (1.0, 0.0), (0.0, 0.0), (0.0, 0.0), new, t=t,
                               scan_time=None if scan is None else scan.time)  # fmt: skip
        assert (status is Status.STALE_DATA) == feed.stale(t), t
        if feed.stale(t):
            assert out[0] == out[1] == 0.0  # stopped
            stale += 1
    assert stale == 3 + 44  # before the first delivery (0.03), and from 0.56 (> 0.3 + 0.255)
