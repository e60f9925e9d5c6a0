"""vsrc.RateController: the static map index, live scans, and failing safe."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.core import strategies as S
from tests.core.reference import reference_command
from vsrc import METHODS, Params, RateController, command

TOL = 1e-9


@pytest.mark.slow
@settings(max_examples=1000, deadline=None)
@given(S.methods, S.sticks, S.vectors, S.velocities, S.obstacle_lists, S.obstacle_lists)
def test_step_equals_command_on_map_then_scan(method, stick, position, velocity, map_, scan):
    """A step sees concatenate([map, scan]), tie-break included."""
    ctl = RateController(method, obstacles=map_)
    cmd = ctl.step(stick, position, velocity, scan)
    assert cmd.status == "ok"
    union = np.asarray(map_ + scan, dtype=float).reshape(-1, 2)
    np.testing.assert_allclose(cmd.velocity, command(method, stick, position, velocity, union),
                               rtol=0, atol=TOL)  # fmt: skip


@pytest.mark.slow
def test_large_map_equals_full_scan_reference():
    """A 20,000-point map, 300 random states, every method: the grid prunes nothing that counts."""
    rng = np.random.default_rng(7)
    map_ = rng.uniform(-10, 10, (20_000, 2))
    controllers = {m: RateController(m, obstacles=map_) for m in METHODS}
    for _ in range(300):
        stick = rng.uniform(-1.2, 1.2, 2)
        position = rng.uniform(-11, 11, 2)
        velocity = rng.uniform(-6, 6, 2) * rng.integers(0, 2)
        scan = rng.uniform(-3, 3, (rng.integers(0, 30), 2)) + position
        union = np.concatenate([map_, scan])
        for m, ctl in controllers.items():
            want, _ = reference_command(m, stick, position, velocity, union)
            got = ctl.step(stick, position, velocity, scan).velocity
            np.testing.assert_allclose(got, want, rtol=0, atol=TOL)


# A point with C = 0 (d_o > d) that still decides R3's command through C_x: at rest
# (d = 0.3 m), q* = (-0.49, 0) has d_o = 0.29, C = 1/30, and fixes x̂ = (-1, 0). The
# second point sits at d_o = 0.302 m from the disk, angle θ with cos θ = 0.28/0.302,
# so d_ox = 0.28 m, and its y = 0.188 m <= R: it lies in Q_x. Pushing toward +x world
# (P·x̂ < 0) R3 counts only it: C_rx = 1 - 0.28/0.3 = 1/15, V = 5·(14/15) = 4.6667 m/s.
_COS = 0.28 / 0.302
_FAR_IN_QX = 0.502 * np.array([_COS, math.sqrt(1 - _COS**2)])


def test_point_beyond_the_field_that_counts_in_q_x_is_kept():
    """The docs/method.md §5.4 warning: a Q_x point with d_ox < d can have d_o well beyond d."""
    assert _FAR_IN_QX[1] <= 0.2
    q = np.array([(-0.49, 0.0), _FAR_IN_QX])
    want = 5 * (1 - (1 - 0.28 / 0.3))
    assert command("R3", (1, 0), (0, 0), (0, 0), q)[0] == pytest.approx(want)
    assert command("R3", (1, 0), (0, 0), (0, 0), q[:1])[0] == pytest.approx(5.0)  # without it
    # Same through the map index, with many far points to make the grid fine.
    rng = np.random.default_rng(0)
    map_ = np.concatenate([q, rng.uniform(5, 50, (50_000, 2))])
    cmd = RateController("R3", obstacles=map_).step((1, 0), (0, 0), (0, 0))
    assert cmd.velocity[0] == pytest.approx(want)


def test_map_point_wins_a_tie_with_an_identical_scan_point():
    """Map points come first in the union, so they win equal-risk ties."""
    a, b = (1.0, 0.5), (1.0, -0.5)
    cmd = RateController("R2", obstacles=[a]).step((0.3, 0.3), (0, 0), (2, 0), [b])
    assert cmd.riskiest_point.tolist() == list(a)
    cmd = RateController("R2", obstacles=[b]).step((0.3, 0.3), (0, 0), (2, 0), [a])
    assert cmd.riskiest_point.tolist() == list(b)


def test_far_coordinates_are_exact():
    """A map far from the origin (10 km) still matches the reference."""
    rng = np.random.default_rng(3)
    map_ = rng.uniform(10_000, 10_010, (5_000, 2))
    for m in ("R1", "R2", "R3"):
        ctl = RateController(m, obstacles=map_)
        for _ in range(50):
            p = rng.uniform(10_000, 10_010, 2)
            v = rng.uniform(-5, 5, 2)
            s = rng.uniform(-1, 1, 2)
            want, _ = reference_command(m, s, p, v, map_)
            np.testing.assert_allclose(ctl.step(s, p, v).velocity, want, rtol=0, atol=TOL)


@pytest.mark.parametrize(
    ("args", "status"),
    [
        (
            ((np.nan, 0), (0, 0), (0, 0), None),
            "invalid-input: stick must be finite, got [nan, 0.0]",
        ),
        (((0, 0), (0, np.inf), (0, 0), None), "invalid-input: position must be finite"),
        (((0, 0), (0, 0), (np.nan, 1), None), "invalid-input: velocity must be finite"),
        (((0, 0), (0, 0), (0, 0, 0), None), "invalid-input: velocity must have shape (2,)"),
        (((0, 0), (0, 0), (1e300, 0), None), "invalid-input: velocity is too large"),
        (((1, 0), (0, 0), (0, 0), [(1, 1), (np.nan, 1)]), "invalid-input: scan must be finite"),
        (((1, 0), (0, 0), (0, 0), [(1, 1, 1)]), "invalid-input: scan must have shape (N, 2)"),
        (((1, 0), (0, 0), (0, 0), "walls"), "invalid-input: scan must be numbers"),
        ((None, (0, 0), (0, 0), None), "invalid-input: stick must"),
    ],
)
def test_step_fails_safe_with_a_status_and_never_raises(args, status):
    ctl = RateController("R3", obstacles=[(0.5, 0.5)])
    cmd = ctl.step(*args)
    assert cmd.velocity.tolist() == [0.0, 0.0]
    assert cmd.message.startswith(status), cmd.message
    assert cmd.status == "invalid-input"
    assert not cmd.ok
    assert ctl.step((1, 0), (0, 0), (0, 0)).ok  # and the next good tick works


def test_bad_scan_status_names_the_row():
    cmd = RateController("R1", obstacles=[(5, 5)] * 3).step((1, 0), (0, 0), (0, 0),
                                                              [(1, 1), (1, np.nan)])  # fmt: skip
    assert cmd.status == "invalid-input"
    assert cmd.detail == "scan must be finite, got a bad point at row 1"


def test_construction_rejects_bad_maps_and_methods():
    with pytest.raises(ValueError, match="at row 1"):
        RateController("R3", obstacles=[(0, 0), (np.nan, 0)])
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        RateController("R3", obstacles=np.zeros((3, 4)))  # (N, 3) is a 3D map: 3D controller
    with pytest.raises(ValueError, match="method must be one of"):
        RateController("fast")
    with pytest.raises(ValueError, match="params must be a vsrc.Params"):
        RateController("R3", params={"S_c": 5})


@given(st.sampled_from(["single wall", "one point", "collinear"]))
def test_degenerate_maps(kind):
    """Maps with no area (one point, one straight wall) index and query correctly."""
    maps = {
        "single wall": np.column_stack([np.linspace(-5, 5, 1001), np.full(1001, 0.6)]),
        "one point": np.array([[0.4, 0.0]]),
        "collinear": np.column_stack([np.full(50, 0.45), np.linspace(-1, 1, 50)]),
    }
    map_ = maps[kind]
    for m in METHODS:
        ctl = RateController(m, Params(), map_)
        for v in [(0, 0), (2, 1), (-3, 0)]:
            want, _ = reference_command(m, (0.7, 0.4), (0, 0), v, map_)
            np.testing.assert_allclose(ctl.step((0.7, 0.4), (0, 0), v).velocity, want, atol=TOL)


def test_wall_map_at_speed_equals_full_scan_reference():
    """A world's walls at 1 cm, speeds up to 7 m/s: the cell bounds skip nothing that counts."""
    from vsrc.sim.sensors import sample_walls
    from vsrc.sim.world import load_world

    walls = sample_walls(load_world("hallway-3"))
    rng = np.random.default_rng(11)
    controllers = {m: RateController(m, obstacles=walls) for m in METHODS}
    lo, hi = walls.min(axis=0), walls.max(axis=0)
    for _ in range(150):
        position = rng.uniform(lo, hi)
        velocity = rng.uniform(-7, 7, 2)
        stick = rng.uniform(-1, 1, 2)
        for m, ctl in controllers.items():
            want, _ = reference_command(m, stick, position, velocity, walls)
            got = ctl.step(stick, position, velocity).velocity
            np.testing.assert_allclose(got, want, rtol=0, atol=TOL)
