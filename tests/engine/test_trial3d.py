"""run_trial3d: a pilot flies a Flight3D to the end; the result a study saves."""

from __future__ import annotations

import numpy as np
import pytest

from vsrc.engine.flight3d import LOG3_COLUMNS
from vsrc.engine.trial3d import run_trial3d
from vsrc.pilots.synthetic3d import SyntheticPilot3D
from vsrc.sim.world3d import load_world3d


def test_the_same_seed_flies_the_same_trial_and_another_seed_another():
    a = run_trial3d("window", "R2", SyntheticPilot3D(), seed=5, max_time=30)
    b = run_trial3d("window", "R2", SyntheticPilot3D(), seed=5, max_time=30)
    c = run_trial3d("window", "R2", SyntheticPilot3D(), seed=6, max_time=30)
    assert a.log.equals(b.log) and a.metrics == b.metrics
    assert not np.array_equal(a.columns["x"], c.columns["x"])


def test_the_result_holds_the_log_and_the_four_metrics():
    world = load_world3d("window")
    trial = run_trial3d(world, "R3", SyntheticPilot3D(), seed=1, max_time=60)
    log = trial.log
    assert list(log.columns) == list(LOG3_COLUMNS)
    assert trial.completed and trial.world is world
    assert trial.metrics.t_trial == trial.duration == log.t.iloc[-1]  # as in 2D
    assert len(log) == round(trial.metrics.t_trial / 0.01) + 1
    steps = np.linalg.norm(np.diff(log[["x", "y", "z"]].to_numpy(), axis=0), axis=1)
    assert trial.metrics.d_total == pytest.approx(steps.sum(), rel=1e-12)
    contact = (log.clearance <= -1e-3 + 1e-9).sum() * 0.01
    assert trial.metrics.t_collision == pytest.approx(contact)
    last = world.targets[-1]
    assert bool(log.button.iloc[-1]) and int(log.target.iloc[-1]) == len(world.targets) - 1
    here = log[["x", "y", "z"]].iloc[-1].to_numpy()
    assert np.linalg.norm(here - last.center) <= last.radius
    assert trial.least_clearance >= -1e-3


def test_world_sticks_fly_without_a_heading():
    trial = run_trial3d("low-beam", "R1", SyntheticPilot3D(sticks="world"), seed=0, max_time=60)
    assert trial.completed
    assert (trial.log.yaw == 0.0).all() and (trial.log.stick_yaw == 0.0).all()


@pytest.mark.parametrize("bad", [0, -1.0, 4000.0, "60", True])
def test_a_bad_time_limit_is_refused(bad):
    with pytest.raises(ValueError, match="max_time"):
        run_trial3d("window", "C", SyntheticPilot3D(), max_time=bad)


def test_a_baseline_flies_a_3d_trial_on_the_map_of_its_sensor_range():
    """A baseline's 3D form flies a 3D trial (CBF through the window), fed the perfect map
    within its sensor's 8 m (a law's map stops at the law's reach)."""
    from vsrc.engine.flight3d import BASELINE_RANGE, Flight3D
    from vsrc.sim.world3d import obstacle_points3

    trial = run_trial3d("window", "CBF", SyntheticPilot3D(), seed=1, max_time=40)
    assert trial.completed and trial.metrics.t_collision == 0.0
    world = load_world3d("window")
    assert Flight3D(world, "CBF")._reach == BASELINE_RANGE == 8.0
    assert Flight3D(world, "R3")._reach is None  # obstacle_points3's own: the law's reach
    at_rest = obstacle_points3(world, world.start, (0.0, 0.0, 0.0))
    assert len(obstacle_points3(world, world.start, reach=BASELINE_RANGE)) > 10 * len(at_rest)
