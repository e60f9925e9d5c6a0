"""The simulated LIDAR: line of sight, range, noise, dropouts, rate; flying with it."""

import math

import numpy as np
import pytest

from vsrc import Params
from vsrc.engine.trial import run_trial
from vsrc.pilots import ReplayPilot
from vsrc.pilots.adversarial import adversarial_pilots
from vsrc.sim.lidar import Lidar, LidarParams, parse_sensor_spec
from vsrc.sim.world import Target, World

# Two parallel walls right of the origin: x = 1 (from y = -1 to 1) hides x = 2 behind it
# (y = -3 to 3); a wall at y = 5 is beyond a 4 m range.
BLIND = World(
    name="blind",
    description="occlusion test world",
    start=(0.0, 0.0),
    walls=[
        np.array([[1.0, -1.0], [1.0, 1.0]]),
        np.array([[2.0, -3.0], [2.0, 3.0]]),
        np.array([[-5.0, 5.0], [5.0, 5.0]]),
    ],
    exit=np.array([[-1.0, -1.0], [-1.0, 1.0]]),
    targets=[Target((-2.0, 0.0))],
)
EXACT = LidarParams(beams=720, range=4.0, noise=0.0, dropout=0.0)


def test_the_near_wall_hides_the_far_one_and_range_limits():
    """Hand geometry: beams within 45° of +x hit x = 1; the x = 2 wall shows only where
    the near wall does not cover it (|angle| between 45° and atan(3/2)); y = 5 is too far."""
    lidar = Lidar(BLIND, EXACT)
    r = lidar.ranges((0.0, 0.0))
    angles = np.arange(720) * (2 * math.pi / 720)
    a = np.where(angles > math.pi, angles - 2 * math.pi, angles)
    near = np.abs(a) < math.radians(45) - 1e-9
    np.testing.assert_allclose(r[near], 1.0 / np.cos(a[near]))
    far = (np.abs(a) > math.radians(45) + 1e-9) & (np.abs(a) < math.atan2(3, 2) - 1e-9)
    np.testing.assert_allclose(r[far], 2.0 / np.cos(a[far]))
    pts = lidar.scan((0.0, 0.0), np.random.default_rng(0))
    assert not ((np.abs(pts[:, 0] - 2.0) < 1e-9) & (np.abs(pts[:, 1]) < 1.0)).any()  # hidden
    assert (pts[:, 1] < 4.0 + 1e-9).all()  # the y = 5 wall is out of range
    assert np.isinf(r[(a > math.radians(100)) & (a < math.radians(170))]).all()


def test_noise_and_dropout_statistics():
    lidar = Lidar(BLIND, LidarParams(beams=720, range=4.0, noise=0.02, dropout=0.3))
    rng = np.random.default_rng(1)
    true = lidar.ranges((0.0, 0.0))
    counts, errors = [], []
    for _ in range(50):
        pts = lidar.scan((0.0, 0.0), rng)
        counts.append(len(pts))
        on_near = np.abs(pts[:, 1]) < 0.5 * pts[:, 0]  # returns from the x = 1 wall
        ang = np.arctan2(pts[on_near, 1], pts[on_near, 0])
        errors.append(np.hypot(*pts[on_near].T) - 1.0 / np.cos(ang))
    assert np.mean(counts) == pytest.approx(0.7 * np.isfinite(true).sum(), rel=0.05)
    assert np.std(np.concatenate(errors)) == pytest.approx(0.02, rel=0.1)


def test_scan_rate_and_stale_data_in_a_flight():
    """20 Hz scans: the controller gets a scan every 5 ticks and never goes stale."""
    pilot = ReplayPilot([(0.5, 0.2)] * 200)
    trial = run_trial("hallway-1", "R3", pilot, max_time=2.0, sensor=LidarParams(), seed=3)
    assert (trial.log["status"] == "ok").all()
    # A 1 Hz LIDAR with max_data_age = 3 s: still fresh; rate checks are the controller's.
    slow = run_trial("hallway-1", "R3", pilot, max_time=2.0, sensor=LidarParams(rate=1), seed=3)
    assert (slow.log["status"] == "ok").all()


def test_spec_parsing():
    assert parse_sensor_spec("lidar") == LidarParams()
    assert parse_sensor_spec("lidar:beams=90,range=5,noise=0,dropout=0,rate=10") == LidarParams(
        90, 5.0, 0.0, 0.0, 10.0
    )
    bad_specs = [
        ("sonar", "must be 'map' or 'lidar"),
        ("lidar:fov=90", "not one of"),
        ("lidar:beams=x", "beams must be a number"),
        ("lidar:rate=0", "rate"),
    ]
    for bad, msg in bad_specs:
        with pytest.raises(ValueError, match=msg):
            parse_sensor_spec(bad)


@pytest.mark.slow
@pytest.mark.parametrize("world", ["hallway-1", "hallway-3"])
def test_risk_methods_with_lidar_and_the_suggested_margin_never_touch(world):
    """With margin = 4·noise (the documented rule) R1–R3 on LIDAR make no contact."""
    sensor = LidarParams(noise=0.02, dropout=0.05)
    params = Params(margin=sensor.suggested_margin)
    for name, pilot in adversarial_pilots(seed=5):
        for method in ("R1", "R2", "R3"):
            log = run_trial(world, method, pilot, params=params, sensor=sensor, seed=2,
                            max_time=20.0).log  # fmt: skip
            assert not log["contact"].any(), (world, name, method)
