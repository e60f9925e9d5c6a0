"""The five baseline filters behind RateController (docs/baselines.md, "As a method")."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from vsrc import Controller, Params, RateController, baselines, make_controller
from vsrc.baselines import BASELINES, PARAMS, BaselineController, CBFParams
from vsrc.baselines._tick import CODES
from vsrc.core.controller import ALL_METHODS, BASELINE_METHODS, CONTROLLER_METHODS
from vsrc.core.law import N_OUT, OUT
from vsrc.core.status import Status

WALL_1M = np.array([(1.0, y / 100) for y in range(-300, 301)])  # 1 m ahead, ±3 m

# The tests that compare successive steps with one-tick filters take the stateful
# filters without their memory: AP-AVOID without limit_accel (AVOID_ACCEL_MAX 0) and
# the proximity filter (PRX_FILT 0), SERVO checking every tick without smoothing (at
# the 0.36 m threshold of these hand-worked cases); the state they carry across steps
# is tested in tests/baselines/test_tick.py and test_baselines.py.
_STATELESS = {
    "AP-AVOID": baselines.APParams(AVOID_ACCEL_MAX=0.0, PRX_FILT=0.0),
    "SERVO": baselines.ServoParams(
        scene_collision_proximity_threshold=0.36, use_smoothing=False, collision_check_rate=100.0
    ),
}


def _bp(name):
    """The baseline parameters these tests use: the defaults, AP-AVOID and SERVO
    stateless."""
    return _STATELESS.get(name)


def _scan(rng, n=1_080, lo=0.4, hi=3.0):
    """n returns all round at random ranges [m] (a LIDAR scan around the origin)."""
    a = rng.uniform(0, 2 * np.pi, n)
    r = rng.uniform(lo, hi, n)
    return np.ascontiguousarray(np.column_stack([r * np.cos(a), r * np.sin(a)]))


# Hand-worked cases of docs/baselines.md, through the controller: (stick, position,
# velocity, points, expected command [m/s]).
HAND_WORKED = {
    "PX4-CP": ((1.0, 0.0), (0.0, 0.0), (0.0, 0.0), WALL_1M, (0.95 * 0.7, 0.0)),
    "AP-AVOID": (
        (1.0, 0.0),
        (0.0, 0.0),
        (0.0, 0.0),
        np.array([(1.0, 0.0)]),
        (math.cos(math.radians(22.5)) - 0.3, 0.0),
    ),
    "NAV2-CM": ((1.0, 0.0), (0.0, 0.0), (0.0, 0.0), WALL_1M, (0.25, 0.0)),
    "SERVO": ((1.0, 0.0), (0.0, 0.0), (0.0, 0.0), np.array([(0.38, 0.0)]), (5 / 1000**0.5, 0)),
    "CBF": (
        (1.0, 0.0),
        (0.0, 0.0),
        (0.0, 0.0),
        np.array([(0.5, y / 100) for y in range(-300, 301)]),
        (math.sqrt(35 * 0.295), 0.0),
    ),
    "CBF-ECBF": (  # the post 0.5 m ahead at rest, τ = 0.01 s at rest changes nothing
        (1.0, 0.0),
        (0.0, 0.0),
        (0.0, 0.0),
        np.array([(0.5, 0.0)]),
        (10 * math.sqrt(35 * 0.295) * 0.01, 0.0),
    ),
}


def test_the_baselines_are_controller_methods():
    assert BASELINE_METHODS == tuple(BASELINES) == tuple(PARAMS)
    assert (*CONTROLLER_METHODS, *BASELINE_METHODS) == ALL_METHODS
    assert not set(CONTROLLER_METHODS) & set(BASELINE_METHODS)
    for name in BASELINE_METHODS:
        ctl = RateController(name)  # the factory's, for every name
        assert type(ctl) is BaselineController and isinstance(ctl, Controller)
        assert type(make_controller(name)) is BaselineController
        assert not isinstance(ctl, RateController)  # no class is swapped
        assert ctl.method == name and ctl.params == Params()
        if name == "CBF-ECBF":  # run through its Python step, on every point
            assert not ctl.compiled_loop
            continue
        assert ctl.compiled_loop
        assert isinstance(ctl.baseline_params, PARAMS[name])
        loop = ctl.loop_filter()
        assert loop.law.code == -1  # no law: the loop runs the filter
        assert loop.baseline.code == CODES[name]
    r3 = RateController("R3")
    assert r3.compiled_loop and type(r3) is RateController and isinstance(r3, Controller)
    assert type(make_controller("R3")) is RateController and r3.loop_filter().baseline.code == -1
    daqp = RateController("CBF", CBFParams(solver="daqp"))  # a Python call per solve
    assert not daqp.compiled_loop
    with pytest.raises(RuntimeError, match="no compiled loop"):
        daqp.loop_filter()


def test_an_unknown_method_lists_every_name():
    with pytest.raises(ValueError, match="R3-RL, PX4-CP, AP-AVOID, NAV2-CM, SERVO, CBF"):
        RateController("PX4")


@pytest.mark.parametrize("name", BASELINE_METHODS)
def test_hand_worked_case_with_a_map_and_with_a_scan(name):
    stick, pos, vel, pts, want = HAND_WORKED[name]
    direct, _ = baselines.step(name, stick, pos, vel, pts, _bp(name))
    np.testing.assert_allclose(direct, want, atol=1e-6)
    by_map = RateController(name, obstacles=pts, baseline_params=_bp(name)).step(stick, pos, vel)
    by_scan = RateController(name, baseline_params=_bp(name)).step(stick, pos, vel, pts)
    for cmd in (by_map, by_scan):
        assert cmd.status is Status.OK and cmd.detail == ""
        assert cmd.velocity.tolist() == direct.tolist()  # the same floats


@pytest.mark.parametrize("name", BASELINE_METHODS)
def test_map_then_scan_is_the_filter_on_both(name):
    rng = np.random.default_rng(1)
    walls = np.array([(x / 100, s * 0.5) for x in range(-200, 201) for s in (-1, 1)])
    ctl = RateController(name, obstacles=walls, baseline_params=_bp(name))
    for k in range(20):
        scan = _scan(rng, 200, 0.35, 2.0)
        stick = tuple(rng.uniform(-1, 1, 2).tolist())
        pos = (float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.1, 0.1)))
        vel = tuple(rng.uniform(-2, 2, 2).tolist())
        cmd = ctl.step(stick, pos, vel, scan, t=0.01 * k)
        direct, diag = baselines.step(
            name, stick, pos, vel, np.concatenate([walls, scan]), _bp(name)
        )
        assert cmd.status is Status.OK
        assert cmd.velocity.tolist() == direct.tolist()
        assert cmd.scale_x == cmd.scale_y == diag.scale
        assert ctl.diagnostics().reason == diag.reason


@pytest.mark.parametrize("name", BASELINE_METHODS)
def test_the_scan_is_held_and_copied(name):
    stick, pos, vel, pts, _ = HAND_WORKED[name]
    buf = pts.copy()
    ctl = RateController(name, baseline_params=_bp(name))
    first = ctl.step(stick, pos, vel, buf).velocity.tolist()
    buf[:] = 100.0  # the caller reuses its buffer: the held copy is unchanged
    again = ctl.step(stick, pos, vel)  # no new scan: the held one
    assert again.velocity.tolist() == first
    empty = ctl.step(stick, pos, vel, np.empty((0, 2)))  # a scan that saw nothing
    free, _ = baselines.step(name, stick, pos, vel, np.empty((0, 2)), _bp(name))
    assert empty.velocity.tolist() == free.tolist()


@pytest.mark.parametrize("name", BASELINE_METHODS)
def test_step_into_fills_the_output_slots(name):
    stick, pos, vel, pts, _ = HAND_WORKED[name]
    ctl = RateController(name)
    out = np.full(N_OUT, 7.0)
    status = ctl.step_into(out, stick, pos, vel, pts)
    direct, diag = baselines.step(name, stick, pos, vel, pts)
    assert status is Status.OK
    assert out[OUT.VX : OUT.VY + 1].tolist() == direct.tolist()
    assert out[OUT.SCALE_X] == out[OUT.SCALE_Y] == diag.scale
    assert out[OUT.RISK] == out[OUT.RISK_X] == out[OUT.RISK_Y] == 1.0 - diag.scale
    assert out[OUT.X_AXIS : OUT.X_AXIS + 2].tolist() == [1.0, 0.0]
    assert out[OUT.Y_AXIS : OUT.Y_AXIS + 2].tolist() == [0.0, 1.0]
    assert out[OUT.HAS_RISKIEST_POINT] == 0.0
    assert np.isnan(out[OUT.RISKIEST_POINT : OUT.RISKIEST_POINT + 2]).all()
    assert out[OUT.LIMIT] == 1.0
    cmd = ctl.step(stick, pos, vel)
    assert cmd.riskiest_point is None and cmd.limit == 1.0 and cmd.ok


@pytest.mark.parametrize("name", BASELINE_METHODS)
def test_stale_data_stops_until_a_fresh_scan(name):
    stick, pos, vel, pts, _ = HAND_WORKED[name]
    ctl = RateController(name, max_data_age=0.05)
    cmd = ctl.step(stick, pos, vel, t=0.0)  # no scan yet
    assert cmd.status is Status.STALE_DATA and cmd.velocity.tolist() == [0.0, 0.0]
    assert cmd.risk == 1.0 and cmd.scale_x == 0.0
    assert ctl.step(stick, pos, vel, pts, t=0.01).status is Status.OK
    assert ctl.step(stick, pos, vel, t=0.05).status is Status.OK  # 0.04 s old
    cmd = ctl.step(stick, pos, vel, t=0.07)  # 0.06 s old
    assert cmd.status is Status.STALE_DATA and cmd.velocity.tolist() == [0.0, 0.0]
    old = ctl.step(stick, pos, vel, pts, t=0.2, scan_time=0.1)  # taken 0.1 s ago
    assert old.status is Status.STALE_DATA
    assert ctl.step(stick, pos, vel, pts, t=0.21).status is Status.OK


@pytest.mark.parametrize("name", BASELINE_METHODS)
def test_override_passes_the_operators_command(name):
    stick, pos, vel, pts, _ = HAND_WORKED[name]
    ctl = RateController(name, obstacles=pts, max_data_age=0.05)
    cmd = ctl.step((1.5, -0.4), pos, vel, override=True)  # stale and at a wall
    assert cmd.status is Status.OVERRIDE
    assert cmd.velocity.tolist() == [5.0, -2.0]  # S_c·clip(stick)
    assert cmd.scale_x == 1.0 and cmd.risk == 0.0
    assert ctl.step(stick, pos, vel, override=np.True_).status is Status.OVERRIDE
    assert ctl.step(stick, pos, vel, override=False).status is Status.STALE_DATA


@pytest.mark.parametrize("name", BASELINE_METHODS)
def test_invalid_input_fails_safe(name):
    stick, pos, vel, pts, _ = HAND_WORKED[name]
    ctl = RateController(name, obstacles=pts, baseline_params=_bp(name))
    zero = [0.0, 0.0]
    bad = [
        ((float("nan"), 0.0), pos, vel, {}),
        (stick, (0.0, float("inf")), vel, {}),
        (stick, pos, (1e200, 0.0), {}),  # too large to square
        (stick, pos, "fast", {}),
        (stick, pos, vel, {"override": "no"}),
        (stick, pos, vel, {"override": 1}),
        (stick, pos, vel, {"t": float("nan")}),
    ]
    for s, p, v, kw in bad:
        cmd = ctl.step(s, p, v, **kw)
        assert cmd.status is Status.INVALID_INPUT and cmd.velocity.tolist() == zero, kw
        assert cmd.detail and cmd.risk == 1.0
    assert ctl.step(stick, pos, vel, t=1.0).ok
    back = ctl.step(stick, pos, vel, t=0.5)  # the clock went backwards
    assert back.status is Status.INVALID_INPUT and "backwards" in back.detail
    late = ctl.step(stick, pos, vel, pts, t=1.1, scan_time=1.2)
    assert late.status is Status.INVALID_INPUT and "scan_time" in late.detail
    # A scan with a non-finite point is refused and not kept.
    scan = np.array([(0.3, 0.0), (np.nan, 1.0), (0.5, 0.5)])
    cmd = ctl.step(stick, pos, vel, scan, t=1.2)
    assert cmd.status is Status.INVALID_INPUT and cmd.velocity.tolist() == zero
    assert cmd.detail == "scan must be finite, got a bad point at row 1"
    alone = ctl.step(stick, pos, vel, t=1.3)  # the map alone, the bad scan dropped
    assert (
        alone.ok
        and alone.velocity.tolist()
        == baselines.step(name, stick, pos, vel, pts, _bp(name))[0].tolist()
    )
    wrong = ctl.step(stick, pos, vel, np.zeros((3, 3)), t=1.4)
    assert wrong.status is Status.INVALID_INPUT and "scan" in wrong.detail
    out = np.empty(N_OUT)
    assert ctl.step_into(out, stick, (np.nan, 0.0), vel) is Status.INVALID_INPUT
    assert out[OUT.VX : OUT.VY + 1].tolist() == zero


def test_construction_checks():
    with pytest.raises(ValueError, match="rate limiter"):
        RateController("SERVO", scale_rate=0.25)
    with pytest.raises(ValueError, match="ServoParams"):
        RateController("SERVO", baseline_params=baselines.PX4Params())
    with pytest.raises(ValueError, match="baseline_params is for the baseline"):
        RateController("R3", baseline_params=baselines.ServoParams())
    with pytest.raises(ValueError, match="params must be"):
        RateController("CBF", params="fast")
    with pytest.raises(ValueError, match="finite"):
        RateController("CBF", obstacles=[(0.0, np.nan)])
    with pytest.raises(ValueError, match="method must be one of"):
        BaselineController("R3")
    p = baselines.ServoParams(scene_collision_proximity_threshold=0.5)
    ctl = RateController("SERVO", p)  # the filter's parameters in the params slot
    assert ctl.baseline_params is p and ctl.params == Params()
    assert ctl.step((1.0, 0.0), (0.0, 0.0), (0.0, 0.0), [(0.38, 0.0)]).velocity.tolist() == (
        baselines.step("SERVO", (1.0, 0.0), (0.0, 0.0), (0.0, 0.0), [(0.38, 0.0)], p)[0].tolist()
    )
    assert "SERVO" in repr(ctl) and ctl.n_map_points == 0


@pytest.mark.parametrize("name", BASELINE_METHODS)
def test_instances_share_no_state(name):
    """Two controllers stepped in turn, and threads stepping their own, each get
    what the filter gives on their own points (no module-level scratch)."""
    rng = np.random.default_rng(2)
    scans = [_scan(rng, 300, 0.3, 1.5) for _ in range(2)]
    stick, pos, vel = (0.8, 0.3), (0.0, -0.1), (2.0, 0.0)
    want = [baselines.step(name, stick, pos, vel, q, _bp(name))[0].tolist() for q in scans]
    a, b = (
        RateController(name, baseline_params=_bp(name)),
        RateController(name, baseline_params=_bp(name)),
    )
    for k in range(3):
        ra = a.step(stick, pos, vel, scans[0] if k == 0 else None)
        rb = b.step(stick, pos, vel, scans[1] if k == 0 else None)
        assert ra.velocity.tolist() == want[0] and rb.velocity.tolist() == want[1]
    errors: list = []

    def fly(i):
        ctl = RateController(name, baseline_params=_bp(name))
        for _ in range(200):
            got = ctl.step(stick, pos, vel, scans[i]).velocity.tolist()
            direct = baselines.step(name, stick, pos, vel, scans[i], _bp(name))[0].tolist()
            if got != want[i] or direct != want[i]:
                errors.append((i, got, direct))

    threads = [threading.Thread(target=fly, args=(i % 2,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors


def test_the_simulator_flies_a_baseline_on_both_paths():
    from vsrc.engine.trial import run_trial
    from vsrc.pilots import ReplayPilot, SyntheticPilot

    pilot = ReplayPilot(sticks=[(1.0, 0.0)] * 60, buttons=[0] * 60)
    trial = run_trial("hallway-1", "SERVO", pilot, max_time=0.5)  # a replay: Python path
    assert len(trial.log) == 50 and (trial.log["status"] == "ok").all()
    runs = [
        run_trial("hallway-1", "PX4-CP", SyntheticPilot(), max_time=0.5, seed=0, engine=engine)
        for engine in ("python", "compiled")
    ]  # (tests/engine/test_loop.py: every baseline and world, to the bit)
    assert len(runs[0].log) > 0 and runs[0].log.equals(runs[1].log)
    daqp = RateController("CBF", CBFParams(solver="daqp"))
    with pytest.raises(ValueError, match="compiled loop"):
        run_trial("hallway-1", "CBF", SyntheticPilot(), max_time=0.5, engine="compiled",
                  controller=daqp)  # fmt: skip
