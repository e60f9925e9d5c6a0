"""vsrc.core.controller3d: RateController in 3D — the law on map + scan, the clock, the
held scan and the stale-data stop, the override, the rate limiter, the shaper, bad
input, and the 2D controller as the special case."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc import Params, RateController, Shaper, command
from vsrc.core.controller3d import N_OUT3, OUT3, RateController3D, shape_step3
from vsrc.core.shaper import shape_step
from vsrc.core.status import Status

coord = st.floats(-3, 3, allow_nan=False)
vec3 = st.tuples(coord, coord, coord)


def test_dims_and_a_3d_map_make_the_3d_controller():
    assert type(RateController("R3", dims=3)) is RateController3D
    assert type(RateController("R3", obstacles=np.ones((4, 3)))) is RateController3D
    assert type(RateController("R3", None, np.ones((4, 3)))) is RateController3D
    assert type(RateController("R3", obstacles=np.ones((4, 2)))).__name__ == "RateController"
    with pytest.raises(ValueError, match="dims must be 2 or 3, got 4"):
        RateController("R3", dims=4)
    with pytest.raises(ValueError, match="NAV2-CM has no 3D form"):
        RateController("NAV2-CM", dims=3)
    with pytest.raises(ValueError, match=r"at row 1"):
        RateController("R3", obstacles=[(0.0, 0.0, 0.0), (math.nan, 0.0, 0.0)])


@settings(max_examples=150, deadline=None)
@given(P=st.tuples(*(st.floats(-1.2, 1.2),) * 3), p=vec3, V=st.tuples(*(st.floats(-5, 5),) * 3),
       map_=st.lists(vec3, max_size=15), scan=st.lists(vec3, max_size=15),
       method=st.sampled_from(["C", "H", "R1", "R2", "R3"]))  # fmt: skip
def test_a_step_is_the_law_on_the_map_then_the_scan(P, p, V, map_, scan, method):
    ctl = RateController(method, obstacles=np.array(map_).reshape(-1, 3), dims=3)
    cmd = ctl.step(P, p, V, np.array(scan).reshape(-1, 3))
    want = command(method, P, p, V, np.array(map_ + scan).reshape(-1, 3))
    assert cmd.status is Status.OK and len(cmd.velocity) == 3
    np.testing.assert_array_equal(cmd.velocity, want)
    again = ctl.step(P, p, V)  # the scan is held
    np.testing.assert_array_equal(again.velocity, want)


@settings(max_examples=100, deadline=None)
@given(P=st.tuples(st.floats(-1, 1), st.floats(-1, 1)), p=st.tuples(coord, coord),
       V=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
       scan=st.lists(st.tuples(coord, coord), min_size=1, max_size=20),
       method=st.sampled_from(["R1", "R2", "R3-RL"]))  # fmt: skip
def test_with_every_z_zero_it_flies_as_the_2d_controller(P, p, V, scan, method):
    two, three = RateController(method), RateController(method, dims=3)
    for k in range(3):  # a few steps, so the limiter's state counts
        scan_k = np.array(scan) + 0.1 * k
        a = two.step(P, p, V, scan_k, t=0.05 * k)
        b = three.step((*P, 0.0), (*p, 0.0), (*V, 0.0), np.column_stack([scan_k, 0 * scan_k[:, 0]]),
                       t=0.05 * k)  # fmt: skip
        np.testing.assert_allclose(b.velocity, [*a.velocity, 0.0], atol=1e-12)
        assert b.status is a.status and b.limit == pytest.approx(a.limit, abs=1e-12)


def test_stale_data_override_and_the_clock():
    ctl = RateController("R3", dims=3, max_data_age=0.5)
    assert ctl.step((1, 0, 0), (0, 0, 0), (0, 0, 0), t=0.0).status is Status.STALE_DATA
    ceiling = np.array([[0.0, 0.0, 0.5]])
    assert ctl.step((0, 0, 1), (0, 0, 0), (0, 0, 0), ceiling, t=0.1).status is Status.OK
    late = ctl.step((0, 0, 1), (0, 0, 0), (0, 0, 0), t=0.7)
    assert late.status is Status.STALE_DATA and late.velocity.tolist() == [0.0, 0.0, 0.0]
    over = ctl.step((0, 0, 1), (0, 0, 0), (0, 0, 0), t=0.8, override=True)
    assert over.status is Status.OVERRIDE and over.velocity.tolist() == [0.0, 0.0, 5.0]  # H
    back = ctl.step((0, 0, 1), (0, 0, 0), (0, 0, 0), ceiling, t=0.5)
    assert back.status is Status.INVALID_INPUT and "went backwards" in back.detail
    assert ctl.step((0, 0, 1), (0, 0, 0), (0, 0, 0), ceiling, t=0.9).status is Status.OK
    empty = ctl.step((0, 0, 1), (0, 0, 0), (0, 0, 0), np.zeros((0, 3)), t=1.0)
    assert empty.status is Status.OK and empty.velocity[2] == 5.0  # a scan that saw nothing


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (((1.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), "stick is 2D but this controller is 3D"),
        (((1.0, 0.0, 0.0), (math.nan, 0.0, 0.0), (0.0, 0.0, 0.0)), "position must be finite"),
        (((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1e200, 0.0, 0.0)), "too large to square"),
        (((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), [[1.0, 0.0]]), "scan is 2D"),
        (
            (
                (1.0, 0.0, 0.0),
                (0.0, 0.0, 0.0),
                (0.0, 0.0, 0.0),
                [[1.0, 0.0, 0.0], [math.inf, 0, 0]],
            ),
            "bad point at row 1",
        ),
        (("up", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), "stick must be three numbers"),
    ],
)
def test_bad_input_is_a_zero_command_naming_it(args, message):
    ctl = RateController("R2", obstacles=[(5.0, 5.0, 5.0)])
    cmd = ctl.step(*args)
    assert cmd.status is Status.INVALID_INPUT and message in cmd.detail
    assert cmd.velocity.tolist() == [0.0, 0.0, 0.0] and cmd.risk == 1.0
    assert (
        ctl.step((0.0, 0.0, 1.0), (0, 0, 0), (0, 0, 0), override="yes").status
        is Status.INVALID_INPUT
    )


def test_a_2d_controller_says_how_to_fly_in_3d():
    cmd = RateController("R3").step((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd.status is Status.INVALID_INPUT and "dims=3" in cmd.detail


def test_step_into_fills_the_3d_layout():
    ctl = RateController("R3", dims=3)
    out = np.empty(N_OUT3)
    status = ctl.step_into(out, (1.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0), [[0.4, 0.0, 0.0]])
    cmd = RateController("R3", dims=3).step(
        (1.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0), [[0.4, 0.0, 0.0]]
    )
    assert status is Status.OK
    np.testing.assert_array_equal(out[OUT3.VX : OUT3.VZ + 1], cmd.velocity)
    np.testing.assert_array_equal(out[OUT3.RISKIEST_POINT : OUT3.RISKIEST_POINT + 3], [0.4, 0, 0])
    assert (
        ctl.step_into(np.empty(16), (1.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0)) is Status.INVALID_INPUT
    )


def test_the_rate_limiter_in_3d_never_exceeds_the_law_and_rises_at_its_rate():
    """Flying up past a beam: the limiter's command is never faster than the law's, in
    the law's direction, and its share of H's command rises at most 2/s (R3-RL)."""
    rl, law = RateController("R3-RL", dims=3), RateController("R3", dims=3)
    beam = np.column_stack([np.linspace(-1, 1, 41), np.zeros(41), np.full(41, 1.0)])
    sigmas = []
    for k in range(60):
        z = 0.2 + 0.02 * k
        a = rl.step((0.0, 0.3, 1.0), (0.0, 0.0, z), (0.0, 0.0, 1.0), beam, t=0.01 * k)
        b = law.step((0.0, 0.3, 1.0), (0.0, 0.0, z), (0.0, 0.0, 1.0), beam, t=0.01 * k)
        assert np.linalg.norm(a.velocity) <= np.linalg.norm(b.velocity) + 1e-12
        assert abs(np.cross(a.velocity, b.velocity)).max() <= 1e-9
        h = 5.0 * math.hypot(0.3, 1.0)
        sigmas.append(np.linalg.norm(a.velocity) / h)
    assert min(sigmas) < 0.5 and max(np.diff(sigmas)) <= 2.0 * 0.01 + 1e-12


@settings(max_examples=100, deadline=None)
@given(u=st.tuples(*(st.floats(-5, 5),) * 4), target=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
       dt=st.floats(0.001, 0.1))  # fmt: skip
def test_the_3d_shaper_with_z_zero_is_the_2d_shaper(u, target, dt):
    s2 = np.array(u, dtype=float)
    s3 = np.array([u[0], u[1], 0.0, u[2], u[3], 0.0])
    a = shape_step(9.0, 40.0, s2, target[0], target[1], dt)
    b = shape_step3(9.0, 40.0, s3, (target[0], target[1], 0.0), dt)
    np.testing.assert_allclose(b, [a[0], a[1], 0.0], atol=1e-12)
    np.testing.assert_allclose(s3, [s2[0], s2[1], 0.0, s2[2], s2[3], 0.0], atol=1e-12)


def test_the_shaper_bounds_the_commands_acceleration_in_3d():
    ctl = RateController("C", dims=3, shaper=Shaper(4.0), region_speed="max")
    previous = np.zeros(3)
    for k in range(100):
        cmd = ctl.step((0.6, -0.4, 1.0), (0, 0, 0), tuple(previous), t=0.01 * k)
        assert np.linalg.norm(cmd.velocity - previous) <= 4.0 * 0.01 + 1e-12
        previous = cmd.velocity
    assert previous[2] > 0.0


def test_region_speed_max_keeps_the_command_as_the_regions_speed():
    """With region_speed="max" the law sees the faster of the command last sent and the
    measured velocity (the 2D rule): a stopped vehicle that was told 5 m/s up has the
    region of 5 m/s."""
    params = Params()
    ceiling = np.array([[0.0, 0.0, 1.5]])
    aware = RateController("R1", params, dims=3, region_speed="max")
    aware.step((0.0, 0.0, 1.0), (0, 0, 0), (0, 0, 0), np.zeros((0, 3)), t=0.0)  # 5 m/s up
    a = aware.step((0.0, 0.0, 1.0), (0, 0, 0), (0, 0, 0), ceiling, t=0.01)
    b = command("R1", (0.0, 0.0, 1.0), (0, 0, 0), (0.0, 0.0, 5.0), ceiling, params)
    np.testing.assert_array_equal(a.velocity, b)
