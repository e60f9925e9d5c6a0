"""The first-person renderer (OpenGL through EGL): pictures of the right size that show
what is in front of the camera, the risk painted on the surfaces, the targets."""

import math
import os

import numpy as np
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
pygame = pytest.importorskip("pygame")

from vsrc.app import fpv  # noqa: E402
from vsrc.app.fpv import FOG_COLOR, FpvRenderer, _swizzle  # noqa: E402
from vsrc.app.view3d import region3  # noqa: E402
from vsrc.sim.world3d import Target3D, Wall3D, World3D  # noqa: E402

# One wall across x = 6 (from y = −5 to 5, z 0–3) over a floor; a target at (5, 3, 1.5).
WALL = World3D(name="one-wall", description="", start=[5.0, 0.0, 1.5],
               exit=[[8, 1, 0], [8, -1, 0], [8, -1, 2]], targets=(Target3D([5.0, 3.0, 1.5]),),
               walls=(Wall3D([[6.0, -5.0], [6.0, 5.0]], [0.0, 3.0]),), floor=0.0)  # fmt: skip
FOG = tuple(round(255 * c) for c in FOG_COLOR)


@pytest.fixture(scope="module")
def gl():
    """Skip when this machine has no moderngl or no EGL context."""
    pytest.importorskip("moderngl")
    try:
        return fpv.gl_context()
    except fpv.FpvError as exc:  # pragma: no cover - a machine without libEGL
        pytest.skip(str(exc))


def centre(surface, up: int = 0) -> tuple[int, int, int]:
    """The pixel at the picture's centre, or ``up`` rows above it."""
    w, h = surface.get_size()
    return tuple(surface.get_at((w // 2, h // 2 - up)))[:3]


def test_swizzle_writes_the_surfaces_byte_order():
    """OpenGL writes r, g, b, a at bytes 0–3; a surface with red in byte 2 (0xff0000, the
    usual XRGB) needs (b, g, r, a)."""
    assert _swizzle((0xFF0000, 0xFF00, 0xFF, 0)) == "bgra"
    assert _swizzle((0xFF, 0xFF00, 0xFF0000, 0)) == "rgba"
    assert _swizzle((0xFF000000, 0xFF0000, 0xFF00, 0)) == "abgr"
    with pytest.raises(fpv.FpvError, match="pixel format"):
        _swizzle((0xF800, 0x7E0, 0x1F, 0))


@pytest.mark.parametrize("scale", [1.0, 0.5])
def test_the_pixel_ahead_shows_a_wall_one_metre_ahead_or_open_space(gl, scale):
    """Facing the wall 1 m ahead the pixel just above the centre (10 rows: 0.06 m above
    eye level on the wall) is the lit wall; facing away there is nothing there (the floor
    is below the horizon, there is no ceiling): the background."""
    r = FpvRenderer(WALL, (320, 180), scale=scale)
    try:
        assert r.render_size == (round(320 * scale), round(180 * scale))
        wall = r.render((5.0, 0.0, 1.5), 0.0)
        assert wall.get_size() == (320, 180)
        seen, seen_centre = centre(wall, up=10), centre(wall)
        away_image = r.render((5.0, 0.0, 1.5), math.pi)
        away, away_centre = centre(away_image, up=10), centre(away_image)
        assert max(abs(a - b) for a, b in zip(away, FOG, strict=True)) <= 3
        assert max(abs(a - b) for a, b in zip(seen, FOG, strict=True)) > 20
        # the centre pixel itself: the wall 1 m ahead, or the floor far off in the fog
        assert max(abs(a - b) for a, b in zip(seen_centre, away_centre, strict=True)) > 20
        # the bottom row looks at the floor, in front of the wall or not
        w, h = wall.get_size()
        assert tuple(r.surface.get_at((w // 2, h - 1)))[:3] != FOG
    finally:
        r.release()


def test_the_overlay_paints_the_risk_on_the_wall(gl):
    """Flying at 3 m/s at the wall 1 m ahead (inside the band, d = 3.3 m), the wall turns
    red; without the overlay, or at rest far from the wall, it does not."""
    r = FpvRenderer(WALL, (320, 180))
    try:
        p = (5.0, 0.0, 1.5)
        plain = centre(r.render(p, 0.0))
        risky = centre(r.render(p, 0.0, region=region3(p, (3.0, 0.0, 0.0))))
        far = (1.0, 0.0, 1.5)
        calm = centre(r.render(far, 0.0, region=region3(far, (0.0, 0.0, 0.0))))
        calm_plain = centre(r.render(far, 0.0))
        assert risky[0] - risky[2] > plain[0] - plain[2] + 40  # much redder
        assert calm == calm_plain  # 4.8 m from the wall at rest: no risk anywhere in sight
    finally:
        r.release()


def test_the_targets_are_drawn_and_the_current_one_is_bright_red(gl):
    """Looking at the target (1.5 m ahead, radius 0.2 m: ~43 px across at 320 px, 90°):
    its centre pixel is red when it is the current target and grey once reached (a white
    highlight on both)."""
    r = FpvRenderer(WALL, (320, 180))
    try:
        p, yaw = (5.0, 1.5, 1.5), math.pi / 2
        current = centre(r.render(p, yaw, target=0))
        done = centre(r.render(p, yaw, target=1))
        assert current[0] > current[1] + 80 and current[0] > current[2] + 80
        assert abs(done[0] - done[1]) < 15 and abs(done[1] - done[2]) < 15
    finally:
        r.release()


def test_a_bad_scale_is_refused(gl):
    with pytest.raises(ValueError, match="scale"):
        FpvRenderer(WALL, (320, 180), scale=0.0)


def test_without_moderngl_the_error_names_the_extra(monkeypatch):
    import builtins

    real = builtins.__import__

    def fake(name, *args, **kwargs):
        if name == "moderngl":
            raise ImportError("No module named 'moderngl'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake)
    with pytest.raises(ImportError, match=r"pip install 'vsrc\[fpv\]'"):
        fpv.require_moderngl()


def test_the_picture_is_the_same_every_time(gl):
    """Rendering is deterministic: the same pose gives the same pixels (screenshots can
    be compared)."""
    r = FpvRenderer(WALL, (160, 90))
    try:
        a = pygame.surfarray.array3d(r.render((5.0, -1.0, 1.2), 0.3)).copy()
        b = pygame.surfarray.array3d(r.render((5.0, -1.0, 1.2), 0.3))
        np.testing.assert_array_equal(a, b)
    finally:
        r.release()
