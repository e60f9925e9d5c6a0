"""BaselineController3D: ``RateController(name, dims=3)`` for a baseline with a 3D form —
the 3D controller's rules (map and scan, clock, stale-data stop, override, fail-safe,
never raising), and the refusal of a baseline without one."""

import math

import numpy as np
import pytest

from vsrc import RateController
from vsrc.baselines import FILTERS3, NO_3D_FORM, PARAMS, APParams3D, PX4Params, ServoParams
from vsrc.baselines.controller_3d import BaselineController3D
from vsrc.core.controller3d import N_OUT3, OUT3
from vsrc.core.params import Params
from vsrc.core.status import Status

WALL = np.array([(1.0, y / 100, 1.0) for y in range(-300, 301)])


@pytest.mark.parametrize("name", list(FILTERS3))
def test_dims_3_and_a_3d_map_build_the_3d_form(name):
    ctl = RateController(name, dims=3)
    assert isinstance(ctl, BaselineController3D) and ctl.dims == 3 and not ctl.compiled_loop
    ctl = RateController(name, Params(), WALL)
    assert isinstance(ctl, BaselineController3D) and ctl.n_map_points == len(WALL)
    cmd = ctl.step((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    assert cmd.status == Status.OK and len(cmd.velocity) == 3


@pytest.mark.parametrize("name", list(NO_3D_FORM))
def test_a_baseline_without_a_3d_form_is_refused_with_the_reason(name):
    with pytest.raises(ValueError, match=f"{name} has no 3D form") as exc:
        RateController(name, dims=3)
    assert "\n" not in str(exc.value)
    with pytest.raises(ValueError, match="has no 3D form"):
        RateController(name, Params(), WALL)


@pytest.mark.parametrize("name", list(FILTERS3))
def test_a_step_is_the_filter_on_the_map_then_the_scan(name):
    rng = np.random.default_rng(1)
    scan = rng.uniform(-2, 2, (50, 3)) + (0, 0, 1)
    ctl = RateController(name, Params(), WALL)
    f = FILTERS3[name](None)
    for k in range(5):
        stick = tuple(rng.uniform(-1, 1, 3))
        cmd = ctl.step(stick, (0.1 * k, 0.0, 1.0), (0.5, 0.0, 0.0), scan, t=0.01 * k)
        want, scale = f.run(stick, (0.1 * k, 0.0, 1.0), (0.5, 0.0, 0.0),
                            np.concatenate([WALL, scan]))  # fmt: skip
        assert cmd.velocity.tolist() == list(want) and cmd.scale_x == scale
        assert cmd.risk == pytest.approx(1.0 - scale) and cmd.riskiest_point is None
    assert ctl.diagnostics().scale == pytest.approx(scale)


def test_stale_data_stops_with_its_status_until_a_fresh_scan():
    ctl = RateController("CBF", dims=3, max_data_age=0.1)
    cmd = ctl.step((1, 0, 0), (0, 0, 1), (0, 0, 0), t=0.0)  # no scan yet
    assert cmd.status == Status.STALE_DATA and cmd.velocity.tolist() == [0, 0, 0]
    assert cmd.risk == 1.0
    assert ctl.step((1, 0, 0), (0, 0, 1), (0, 0, 0), WALL, t=0.05).status == Status.OK
    cmd = ctl.step((1, 0, 0), (0, 0, 1), (0, 0, 0), t=0.2)  # the scan is 0.15 s old
    assert cmd.status == Status.STALE_DATA and cmd.velocity.tolist() == [0, 0, 0]
    assert ctl.step((1, 0, 0), (0, 0, 1), (0, 0, 0), WALL, t=0.21).status == Status.OK


def test_px4_reads_the_held_scans_age():
    ctl = RateController("PX4-CP", dims=3)
    ctl.step((0, 0, 0), (0, 0, 1), (0, 0, 0), WALL, t=0.0)
    cmd = ctl.step((1, 0, 0), (0, 0, 1), (1, 0, 0), t=0.2)  # data 0.2 s old, at 1 m/s
    assert cmd.velocity[0] == pytest.approx(0.95 * (1.0 - 0.3 - (0.4 + 0.2) * 1.0))
    cmd = ctl.step((1, 0, -1), (0, 0, 1), (1, 0, 0), t=0.6)  # 0.6 s: PX4 stops xy only
    assert cmd.status == Status.OK and cmd.velocity.tolist() == [0.0, 0.0, -5.0]


def test_override_passes_the_operator():
    ctl = RateController("AP-AVOID", Params(), WALL)
    cmd = ctl.step((1.5, -0.5, 0.2), (0, 0, 1), (0, 0, 0), override=True)
    assert cmd.status == Status.OVERRIDE and cmd.velocity.tolist() == [5.0, -2.5, 1.0]
    bad = ctl.step((1, 0, 0), (0, 0, 1), (0, 0, 0), override="yes")
    assert bad.status == Status.INVALID_INPUT and "override must be True or False" in bad.detail


@pytest.mark.parametrize(
    "args, kwargs, detail",
    [
        (((1, 0), (0, 0, 1), (0, 0, 0)), {}, "stick is 2D but this controller is 3D"),
        (((1, 0, 0), (0, 0), (0, 0, 0)), {}, "position is 2D but this controller is 3D"),
        (((1, 0, 0), (0, 0, 1), (0, 0, math.inf)), {}, "velocity must be finite"),
        (((1, 0, 0), (0, 0, 1), (1e200, 0, 0)), {}, "velocity is too large to square"),
        (((1, 0, 0), (0, 0, 1), (0, 0, 0), [(1, 2)]), {}, "scan is 2D but this controller is 3D"),
        (((1, 0, 0), (0, 0, 1), (0, 0, 0), [(1, 2, 3), (np.nan, 0, 0)]), {},
         "scan must be finite, got a bad point at row 1"),
        (((1, 0, 0), (0, 0, 1), (0, 0, 0)), {"t": -1.0}, "t went backwards"),
        (((1, 0, 0), (0, 0, 1), (0, 0, 0), [(1, 2, 3)]), {"t": 5.0, "scan_time": 6.0}, "scan_time"),
    ],
)  # fmt: skip
def test_bad_input_is_a_zero_command_with_one_line(args, kwargs, detail):
    ctl = RateController("SERVO", dims=3)
    ctl.step((0, 0, 0), (0, 0, 1), (0, 0, 0), t=0.0)
    cmd = ctl.step(*args, **kwargs)
    assert cmd.status == Status.INVALID_INPUT and cmd.velocity.tolist() == [0, 0, 0]
    assert detail in cmd.detail and "\n" not in cmd.detail


def test_a_refused_scan_drops_the_held_one():
    ctl = RateController("CBF", dims=3, max_data_age=1.0)
    ctl.step((0, 0, 0), (0, 0, 1), (0, 0, 0), WALL, t=0.0)
    assert ctl.step((1, 0, 0), (0, 0, 1), (0, 0, 0), [(np.nan, 0, 0)], t=0.1).status == (
        Status.INVALID_INPUT
    )
    assert ctl.step((1, 0, 0), (0, 0, 1), (0, 0, 0), t=0.2).status == Status.STALE_DATA


class _Broken:
    """A filter whose tick raises (a bug in a filter)."""

    def run(self, *_args, **_kwargs):
        raise ZeroDivisionError("boom")

    def reset(self):
        pass


def test_a_filter_failure_is_an_internal_error_not_a_crash():
    ctl = RateController("CBF-ECBF", dims=3)
    ctl._filter = _Broken()
    cmd = ctl.step((1, 0, 0), (0, 0, 1), (0, 0, 0))
    assert cmd.status == Status.INTERNAL_ERROR and cmd.detail == "ZeroDivisionError: boom"
    assert cmd.velocity.tolist() == [0, 0, 0]


def test_step_into_fills_the_3d_layout():
    ctl = RateController("SERVO", Params(), WALL, baseline_params=ServoParams(use_smoothing=False))
    out = np.empty(N_OUT3)
    status = ctl.step_into(out, (1.0, 0.0, 0.5), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    assert status == Status.OK
    assert out[OUT3.VX : OUT3.VZ + 1].tolist() == [5.0, 0.0, 2.5]  # 0.8 m of clearance: free
    assert out[OUT3.SCALE_X] == out[OUT3.SCALE_Y] == 1.0 and out[OUT3.RISK] == 0.0
    assert out[OUT3.X_AXIS : OUT3.X_AXIS + 3].tolist() == [1, 0, 0]
    assert out[OUT3.HAS_RISKIEST_POINT] == 0.0 and out[OUT3.BAD_ROW] == -1.0
    assert ctl.step_into(np.empty(3), (1, 0, 0), (0, 0, 1), (0, 0, 0)) == Status.INVALID_INPUT


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"scale_rate": 2.0}, "scale_rate: the rate limiter is for the risk laws"),
        ({"shaper": object()}, "shaper and region_speed are the laws' vehicle options"),
        ({"region_speed": "max"}, "shaper and region_speed are the laws' vehicle options"),
        ({"baseline_params": ServoParams()}, "baseline_params must be a APParams3D"),
        ({"params": 3}, "params must be a vsrc.Params or a APParams3D"),
        ({"max_data_age": -1.0}, "max_data_age"),
        ({"dt": 0.0}, "dt must be a finite number > 0"),
        ({"obstacles": [(1.0, np.nan, 0.0)]}, "obstacles (static map) must be finite"),
    ],
)
def test_bad_options_are_refused_with_one_line(kwargs, message):
    with pytest.raises(ValueError) as exc:
        RateController("AP-AVOID", dims=3, **kwargs)
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_parameters_2d_or_3d_and_the_filters_memory():
    ctl = RateController("PX4-CP", PX4Params(CP_DIST=0.4), dims=3)
    assert ctl.baseline_params.CP_DIST == 0.4 and ctl.baseline_params.vertical_fov_deg == 20.0
    ctl = RateController("AP-AVOID", dims=3, baseline_params=APParams3D(AVOID_BACKZ_SPD=0.5))
    assert ctl.baseline_params.AVOID_BACKZ_SPD == 0.5
    first = ctl.step((1, 0, 0), (0, 0, 1), (0, 0, 0), WALL).velocity
    second = ctl.step((1, 0, 0), (0, 0, 1), (0, 0, 0), WALL).velocity
    assert not np.array_equal(first, second)  # limit_accel's memory
    ctl.reset()
    assert ctl.step((1, 0, 0), (0, 0, 1), (0, 0, 0), WALL).velocity.tolist() == first.tolist()
    with pytest.raises(ValueError, match="no compiled trial loop"):
        ctl.loop_filter()
    assert isinstance(PARAMS["AP-AVOID"](), type(ctl.baseline_params).__mro__[1])


@pytest.mark.parametrize("name", list(FILTERS3))
def test_flight3d_flies_a_baseline_through_its_unchanged_line(name):
    from vsrc.engine.flight3d import Flight3D
    from vsrc.sim.world3d import load_world3d

    flight = Flight3D(load_world3d("window"), name)
    for _ in range(30):
        flight.tick_world((1.0, 0.0, 0.0))
    assert isinstance(flight.controller, BaselineController3D)
    assert flight.status == Status.OK and flight.position[0] > flight.world.start[0]
