"""The 3D views' numbers: the camera, the scene's triangles, the region, the HUD's values."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc.app.view3d import (
    KIND,
    Camera,
    HudValues,
    exit_frame,
    hud_values,
    region3,
    scene_bounds,
    scene_mesh,
    sphere_mesh,
)
from vsrc.core.params import Params
from vsrc.core.region import critical_region
from vsrc.engine.flight3d import Flight3D, Sticks
from vsrc.sim.world3d import load_world3d

WINDOW = load_world3d("window")


# --- the camera ------------------------------------------------------------------------------


def test_a_point_straight_ahead_is_at_the_centre_and_45_degrees_at_the_edge():
    """Hand-worked: fov 90°, 1280 wide: focal 640 px; 45° left is x = 0, 45° up is
    y = 360 − 640 (above the top, the picture being 720 high)."""
    cam = Camera((1.0, 2.0, 1.5), math.pi / 2, (1280, 720))  # looking along +y
    assert cam.focal == pytest.approx(640.0)
    px, ahead = cam.project([[1.0, 5.0, 1.5], [-2.0, 5.0, 1.5], [4.0, 5.0, 1.5],
                             [1.0, 5.0, 4.5], [1.0, 0.0, 1.5]])  # fmt: skip
    np.testing.assert_allclose(px[:4], [[640, 360], [0, 360], [1280, 360], [640, -280]], atol=1e-9)
    assert ahead.tolist() == [True, True, True, True, False]


def test_the_matrices_project_as_project_does():
    """view() and projection() (OpenGL's clip space) give the pixels of project(); with
    flip_y the rows are upside down (the first row read back is the top one)."""
    rng = np.random.default_rng(3)
    cam = Camera((2.0, 3.0, 1.0), 0.7, (960, 540), fov=75.0)
    pts = cam.position + rng.uniform(-5, 5, (50, 3))
    px, ahead = cam.project(pts)
    for flip in (False, True):
        clip = (cam.projection(flip_y=flip) @ cam.view() @ np.c_[pts, np.ones(50)].T).T
        ndc = clip[:, :2] / clip[:, 3:4]
        sx = (ndc[:, 0] + 1) / 2 * 960
        sy = (1 - ndc[:, 1]) / 2 * 540 if not flip else (1 + ndc[:, 1]) / 2 * 540
        np.testing.assert_allclose(np.c_[sx, sy][ahead], px[ahead], atol=1e-6)
        assert ((clip[:, 3] > 0) == (cam.eye(pts)[:, 2] > 0)).all()


@settings(max_examples=60, deadline=None)
@given(
    yaw=st.floats(-math.pi, math.pi),
    ahead=st.floats(0.1, 50.0),
    x=st.floats(-1.0, 1.0),
    y=st.floats(-1.0, 1.0),
)
def test_a_direction_inside_the_field_of_view_lands_inside_the_picture(yaw, ahead, x, y):
    """A point at tan-angles (x, y) of the half field of view ahead lands in the picture,
    x to the right and y up, whatever the heading."""
    cam = Camera((0.0, 0.0, 1.0), yaw, (1280, 720))
    half = math.tan(math.radians(45.0))
    p = cam.position + ahead * (cam.forward + x * half * cam.right
                                + y * half * (720 / 1280) * np.array([0, 0, 1.0]))  # fmt: skip
    (px,), (front,) = cam.project(p[None])
    assert front
    assert px[0] == pytest.approx(640 + 640 * x, abs=1e-6)
    assert px[1] == pytest.approx(360 - 360 * y, abs=1e-6)


def test_camera_rejects_a_bad_field_of_view():
    with pytest.raises(ValueError, match="fov"):
        Camera((0, 0, 0), 0.0, (10, 10), fov=180.0)
    with pytest.raises(ValueError, match="near"):
        Camera((0, 0, 0), 0.0, (10, 10), near=0.0)


# --- the scene -------------------------------------------------------------------------------


def test_the_window_worlds_mesh():
    """window: an outer wall of 4 segments and a wall with a window in 4 pieces
    (below, above and either side), each piece flat with its two sides: 8 pieces × 2
    faces; the floor's top and the ceiling's underside; the exit's frame of 4 bars × 6
    faces; 2 triangles a face."""
    mesh = scene_mesh(WINDOW)
    kinds = mesh[::3, 9]
    assert mesh.dtype == np.float32 and mesh.shape[1] == 10
    assert (kinds == KIND["wall"]).sum() == 8 * 2 * 2
    assert (kinds == KIND["floor"]).sum() == 2 and (kinds == KIND["ceiling"]).sum() == 2
    assert (kinds == KIND["exit"]).sum() == 4 * 6 * 2
    assert np.isfinite(mesh).all()
    np.testing.assert_allclose(np.linalg.norm(mesh[:, 3:6], axis=1), 1.0, atol=1e-6)
    floor = mesh[mesh[:, 9] == KIND["floor"]]
    ceiling = mesh[mesh[:, 9] == KIND["ceiling"]]
    assert (floor[:, 5] == 1).all() and (floor[:, 2] == 0).all()
    assert (ceiling[:, 5] == -1).all() and (ceiling[:, 2] == 3).all()


def test_every_triangle_winds_counter_clockwise_about_its_normal():
    """(b − a) × (c − a) points along the normal: back-face culling keeps the side seen."""
    for name in ("window", "warehouse", "shaft", "hallway-2-3d"):
        tri = scene_mesh(load_world3d(name)).reshape(-1, 3, 10).astype(float)
        cross = np.cross(tri[:, 1, :3] - tri[:, 0, :3], tri[:, 2, :3] - tri[:, 0, :3])
        assert (np.einsum("ij,ij->i", cross, tri[:, 0, 3:6]) > 0).all(), name


def test_infinite_surfaces_are_drawn_past_the_world():
    """A schema-1 world lifted to 3D has walls from −∞ to ∞: they are drawn well past the
    world's extent, and finitely."""
    lifted = load_world3d("hallway-1")
    lo, hi = scene_bounds(lifted)
    mesh = scene_mesh(lifted)
    assert np.isfinite(mesh).all()
    assert mesh[:, 2].min() < lo[2] - 50 and mesh[:, 2].max() > hi[2] + 50


def test_the_exit_frame_surrounds_the_exit_rectangle():
    """Bars of half-thickness 0.025 m along its four edges: the frame is the rectangle
    grown by 0.025 m every way (the window's exit: x = 6, y 3.5–4.5, z 1–2)."""
    frame = exit_frame(WINDOW, bar=0.025)
    lo, hi = frame[:, :3].min(axis=0), frame[:, :3].max(axis=0)
    np.testing.assert_allclose(lo, [5.975, 3.475, 0.975], atol=1e-6)
    np.testing.assert_allclose(hi, [6.025, 4.525, 2.025], atol=1e-6)


def test_the_sphere_is_a_unit_sphere_with_outward_normals():
    s = sphere_mesh()
    np.testing.assert_allclose(np.linalg.norm(s[:, :3], axis=1), 1.0, atol=1e-6)
    np.testing.assert_allclose(s[:, :3], s[:, 3:6])
    tri = s.reshape(-1, 3, 10).astype(float)
    cross = np.cross(tri[:, 1, :3] - tri[:, 0, :3], tri[:, 2, :3] - tri[:, 0, :3])
    assert (np.einsum("ij,ij->i", cross, tri.mean(axis=1)[:, :3]) > 0).all()


# --- the region ------------------------------------------------------------------------------


def test_region3_is_the_2d_region_in_space():
    """In the plane z = const it is the 2D critical region; the spine follows V in 3D."""
    p = Params(latency=0.05, margin=0.1)
    r3 = region3((1.0, 2.0, 1.5), (3.0, -4.0, 0.0), p)
    r2 = critical_region((1.0, 2.0), (3.0, -4.0), p)
    np.testing.assert_allclose(r3.end[:2], r2.end)
    assert r3.end[2] == 1.5
    assert (r3.radius, r3.braking_distance, r3.field_width) == pytest.approx(
        (r2.radius, r2.braking_distance, r2.field_width)
    )
    up = region3((0, 0, 1), (0, 0, 7.0))  # b = 49 / 70 = 0.7 m straight up
    np.testing.assert_allclose(up.end, [0, 0, 1.7])
    assert up.signed_distance([0, 0, 2.4]) == pytest.approx(0.5)  # 0.7 above the tip, R 0.2
    assert up.risk([0, 0, 2.4]) == pytest.approx(1 - 0.5 / 7.3)


def test_region3_at_rest_is_a_ball():
    r = region3((1, 1, 1), (0, 0, 0))
    np.testing.assert_array_equal(r.start, r.end)
    assert r.signed_distance([1, 1, 2]) == pytest.approx(0.8)


# --- the HUD's values ------------------------------------------------------------------------


def test_hud_values_come_from_the_flight():
    """Every number of the HUD is the flight's: speed and climb rate from its velocity,
    scales and risk from its last command, heading from its yaw, altitude and ceiling
    from its height, the clearance, the target and its distance, the time."""
    f = Flight3D(WINDOW, "R3")
    before = hud_values(f)
    assert before.time is None and before.scale_x == 0 and before.risk == 0
    assert before.altitude == pytest.approx(1.0) and before.to_ceiling == pytest.approx(2.0)
    for _ in range(120):
        f.tick(Sticks(0.8, 0.3, 0.5, 0.4))
    v = hud_values(f)
    cmd = f.last
    assert v.speed == pytest.approx(float(np.linalg.norm(f.velocity)))
    assert v.vertical_speed == pytest.approx(float(f.velocity[2])) and v.vertical_speed > 0
    assert v.command == pytest.approx(float(np.linalg.norm(cmd.velocity)))
    assert (v.scale_x, v.scale_y, v.risk) == (cmd.scale_x, cmd.scale_y, cmd.risk)
    assert v.heading == pytest.approx(math.degrees(f.yaw) % 360)
    assert v.altitude == pytest.approx(f.position[2]) and v.to_ceiling == pytest.approx(
        3.0 - f.position[2]
    )
    assert v.clearance == f.clearance
    assert v.target == 0 and v.targets == 3
    assert v.target_distance == pytest.approx(
        float(np.linalg.norm(f.position - WINDOW.targets[0].center))
    )
    assert v.time == pytest.approx(1.2)  # 120 ticks of 10 ms since the first command
    lines = v.lines()
    assert lines["speed"] == f"SPD {v.speed:.2f} m/s"
    assert lines["scale_x"] == f"scale x {cmd.scale_x:.2f}"
    assert lines["risk"] == f"risk {cmd.risk:.2f}"
    assert lines["altitude"] == f"ALT {f.position[2]:.2f} m"


def test_hud_lines_hand_worked():
    v = HudValues(0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 359.6, None, None, 2.5, 3, 3, None, False,
                  None, "ok")  # fmt: skip
    lines = v.lines()
    assert lines["heading"] == "HDG 000°"
    assert lines["altitude"] == "ALT —" and lines["ceiling"] == "CLG —"
    assert lines["target"] == "TGT all 3 reached" and lines["time"] == "t —"
    assert lines["vs"] == "VS +0.00 m/s"
