"""A baseline's compiled tick on the points found equals the filter on everything.

``vsrc.baselines._tick.tick`` runs a filter on the map points the tree finds and
the held scan (its reduction of both); the command must be the filter's on the whole
map and scan, to the bit, and its reaches must be safe (a point beyond changes
nothing).
"""

from __future__ import annotations

import numpy as np
import pytest

from vsrc.baselines import (
    FILTERS,
    PARAMS,
    APParams,
    CBFParams,
    Nav2Params,
    PX4Params,
    ServoParams,
)
from vsrc.baselines import _tick as T
from vsrc.baselines._gather import MapTree
from vsrc.sim.sensors import sample_walls
from vsrc.sim.world import load_world

NAMES = tuple(T.CODES)
HALLWAY = sample_walls(load_world("hallway-3"))
VARIANTS = {  # non-default parameters that change what is gathered
    "PX4-CP": PX4Params(INTERNAL_MAP_INCREMENT_DEG=5.0, sensor_min_distance=0.25,
                        sensor_max_distance=4.0, fov_start_deg=30.0, fov_width_deg=200.0),
    "AP-AVOID": APParams(input_mode="loiter", PRX_FILT=1.0, AVOID_BEHAVE=1),
    "NAV2-CM": Nav2Params(polygons=("FootprintApproach", "PolygonStop"), polygon_frame="velocity"),
    "SERVO": ServoParams(check_collisions=False),
    "CBF": CBFParams(n_sectors=8, alpha_brake=0.3),
}  # fmt: skip


def states(rng, n):
    """Random states in and around hallway-3: position, velocity, stick."""
    pos = np.column_stack([rng.uniform(-1, 26, n), rng.uniform(-1, 9, n)])
    vel = rng.uniform(-5, 5, (n, 2))
    stick = rng.uniform(-1.2, 1.2, (n, 2)).clip(-1, 1)
    stick[: n // 10] = 0.0
    return pos, vel, stick


def run(name, params, tree, scratch, scan, stick, pos, vel):
    fa = T.filter_arguments(name, params, tree)
    return T.tick(fa, scratch.args, scan, 0.0, *stick, *pos, *vel)


CASES = [(name, PARAMS[name]()) for name in NAMES] + list(VARIANTS.items())
IDS = [f"{name}-{'default' if i < len(NAMES) else 'variant'}" for i, (name, _) in enumerate(CASES)]


@pytest.mark.parametrize(("name", "params"), CASES, ids=IDS)
def test_tick_is_the_filter_on_the_whole_map_and_scan(name, params):
    tree = MapTree.build(HALLWAY)
    fa = T.filter_arguments(name, params, tree)
    scratch = T.Scratch(fa, len(HALLWAY), 400)
    filt = FILTERS[name](params)
    rng = np.random.default_rng(7)
    pos, vel, stick = states(rng, 300)
    kw = {}
    for k in range(300):
        scan = np.zeros((0, 2))
        if k % 3:
            scan = pos[k] + rng.uniform(-3, 3, (rng.integers(1, 400), 2))
        args = (*stick[k], *pos[k], *vel[k])
        age = 0.0
        if name == "PX4-CP":  # the points' age: 0, a LIDAR's, or stale
            age = float(rng.choice([0.0, rng.uniform(0, 0.3), 0.5, 0.7]))
            kw = {"data_age": age}
        before = filt.state.copy() if hasattr(filt, "state") else None  # limit_accel's
        cx, cy, scale, n = T.tick(fa, scratch.args, scan, age, *args)
        want = filt.run(*args, np.concatenate([HALLWAY, scan]), **kw)
        assert (cx, cy) == want[:2]
        assert scale == pytest.approx(want[2], rel=1e-15, abs=1e-15)
        assert n <= scratch.args.buf.shape[0]
        if before is not None:  # the tick and the filter carry the same state
            assert scratch.args.state[: filt.state.shape[0]].tolist() == filt.state.tolist()
            after = filt.state.copy()
            filt.state[:] = before
        again = filt.run(*args, scratch.points(n), **kw)  # the points it read suffice
        assert again[:2] == want[:2]
        if before is not None:
            assert filt.state.tolist() == after.tolist()


@pytest.mark.parametrize("name", ["CBF", "SERVO", "NAV2-CM"])
def test_a_point_beyond_the_reach_changes_nothing(name):
    """The reaches that bound what CBF, SERVO and NAV2-CM read are safe: a point just
    beyond leaves the filter's command (on everything) unchanged."""
    params = PARAMS[name]()
    filt = FILTERS[name](params)
    rng = np.random.default_rng(3)
    fp = T.filter_arguments(name, params, None)[1]
    for _ in range(300):
        stick = tuple(rng.uniform(-1, 1, 2))
        vel = tuple(rng.uniform(-6, 6, 2))
        vhx, vhy = 5.0 * stick[0], 5.0 * stick[1]
        ang = rng.uniform(0, 2 * np.pi)
        u = np.array([np.cos(ang), np.sin(ang)])
        copies = 1
        if name == "CBF":
            reach = T.cbf_reach(vhx, vhy, *vel, fp)
        elif name == "SERVO":
            reach = params.robot_radius + params.scene_collision_proximity_threshold
        else:  # beside the sweep: outside the polygons' disc and the footprint's capsule
            speed = np.hypot(vhx, vhy)
            if speed > 0:
                u = np.array([-vhy, vhx]) / speed
            vertices = np.array(params.PolygonStop_points + params.PolygonSlow_points)
            reach = max(np.hypot(*vertices.T).max(), params.FootprintApproach_radius) + 1e-6
            copies = 6  # enough to trigger any of its polygons
        far = np.repeat([(reach + 1e-9) * u], copies, axis=0)
        near = rng.uniform(-1, 1, (20, 2))
        reset = getattr(filt, "reset", lambda: None)  # a stateful filter: from rest each
        reset()
        without = filt.run(*stick, 0.0, 0.0, *vel, near)
        reset()
        with_far = filt.run(*stick, 0.0, 0.0, *vel, np.concatenate([near, far]))
        assert with_far[:2] == without[:2]


def test_filter_arguments_checks_the_solver_and_no_filter():
    assert T.filter_arguments(None, None, None)[0] == T.NO_FILTER
    with pytest.raises(ValueError, match="exact solver"):
        T.filter_arguments("CBF", CBFParams(solver="daqp"), None)


def test_fill_out_is_the_controllers_output():
    from vsrc.baselines.controller import _baseline_out
    from vsrc.core.law import N_OUT

    a, b = np.empty(N_OUT), np.empty(N_OUT)
    T.fill_out(a, 1.5, -0.25, 0.4)
    _baseline_out(b, 1.5, -0.25, 0.4)
    np.testing.assert_array_equal(a, b)


def test_px4_sticks_on_its_bin_boundaries():
    """PX4-CP searches only the bins its guidance and limits can read: sticks on and a
    hair off every bin boundary (where the setpoint's bin is decided by rounding)."""
    params = PARAMS["PX4-CP"]()
    tree = MapTree.build(HALLWAY)
    fa = T.filter_arguments("PX4-CP", params, tree)
    scratch = T.Scratch(fa, len(HALLWAY), 0)
    filt = FILTERS["PX4-CP"](params)
    rng = np.random.default_rng(11)
    for k in range(36 * 3):
        ang = np.radians(10.0 * (k // 3)) + (k % 3 - 1) * 1e-15
        stick = (0.9 * np.cos(ang), 0.9 * np.sin(ang))
        pos = (rng.uniform(0, 25), rng.uniform(0, 8))
        vel = tuple(rng.uniform(-3, 3, 2))
        cx, cy, _, _ = T.tick(fa, scratch.args, np.zeros((0, 2)), 0.0, *stick, *pos, *vel)
        assert (cx, cy) == filt.run(*stick, *pos, *vel, HALLWAY)[:2]


def test_controller_carries_limit_accel_state_and_reset_forgets_it():
    """BaselineController's AP-AVOID is one Filter over successive steps (its
    limit_accel state in Scratch.args), its diagnostics those of that step;
    reset() is a fresh filter."""
    from vsrc import RateController, baselines

    post = np.array([(1.0, 0.0), (0.2, 1.0)])
    ctl = RateController("AP-AVOID", obstacles=post)
    filt = FILTERS["AP-AVOID"]()
    rng = np.random.default_rng(5)
    for k in range(60):
        stick = tuple(rng.uniform(-1, 1, 2)) if k % 7 else (1.0, 0.0)
        cmd = ctl.step(stick, (0.0, 0.0), (0.0, 0.0), t=0.01 * k)
        want = filt.run(*stick, 0.0, 0.0, 0.0, 0.0, post)
        assert cmd.ok and cmd.velocity.tolist() == list(want[:2])
        diag = ctl.diagnostics()
        assert diag.extra["accel_limited"] == filt.diagnostics().extra["accel_limited"]
        assert diag.scale == filt.diagnostics().scale
    assert ctl._scratch.args.state[: filt.state.shape[0]].tolist() == filt.state.tolist()
    ctl.reset()
    assert not ctl._scratch.args.state.any()
    first = ctl.step((1.0, 0.0), (0.0, 0.0), (0.0, 0.0), t=0.0)
    fresh, _ = baselines.step("AP-AVOID", (1.0, 0.0), (0.0, 0.0), (0.0, 0.0), post)
    assert first.velocity.tolist() == fresh.tolist()  # a fresh tick
    assert np.linalg.norm(fresh - [5.0, 0.0]) == pytest.approx(0.35, abs=1e-12)  # 35·dt


def test_controller_passes_the_held_scans_age_to_px4():
    """data_age = now − the held scan's time (0 without a scan): the delay distance
    grows with it, and a scan 0.5 s old stops PX4-CP (reason ``stale``)."""
    from vsrc import RateController
    from vsrc.baselines import px4

    wall = np.array([(2.0, y / 100) for y in range(-1000, 1001)])
    p = PX4Params(CP_GUIDE_ANG=0.0)
    ctl = RateController("PX4-CP", baseline_params=p)
    ctl.step((1.0, 0.0), (0.0, 0.0), (1.0, 0.0), wall, t=0.0)
    for t, age in [(0.0, 0.0), (0.1, 0.1), (0.3, 0.3), (0.5, 0.5)]:
        cmd = ctl.step((1.0, 0.0), (0.0, 0.0), (1.0, 0.0), t=t)
        want, diag = px4.step((1.0, 0.0), (0.0, 0.0), (1.0, 0.0), wall, p, data_age=age)
        assert cmd.velocity.tolist() == want.tolist()
        assert ctl.diagnostics().reason == diag.reason
    assert diag.reason == "stale" and want.tolist() == [0.0, 0.0]
    on_map = RateController("PX4-CP", obstacles=wall, baseline_params=p)  # no scan: 0
    for t in (0.0, 1.0):
        cmd = on_map.step((1.0, 0.0), (0.0, 0.0), (1.0, 0.0), t=t)
        assert cmd.velocity.tolist() == px4.step((1, 0), (0, 0), (1, 0), wall, p)[0].tolist()
