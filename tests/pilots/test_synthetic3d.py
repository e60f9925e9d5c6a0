"""The 3D synthetic pilot: the 2D pilot's model in space, with a heading."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vsrc.engine import run_trial
from vsrc.engine.trial3d import run_trial3d
from vsrc.pilots.base import Observation
from vsrc.pilots.population import draw_population
from vsrc.pilots.synthetic import PilotParams, SyntheticPilot
from vsrc.pilots.synthetic3d import Observation3, SyntheticPilot3D
from vsrc.sim.world import load_world
from vsrc.sim.world3d import World3D, lift_world, load_world3d, world3d_names


class _Zeros:
    """A generator of zeros: the vertical axes' noise turned off."""

    def standard_normal(self, n):
        return np.zeros(n)


@pytest.mark.parametrize("method", ["C", "R2"])
@pytest.mark.parametrize("who", [0, 1, 2])
def test_in_the_plane_the_horizontal_stick_is_the_2d_pilots_to_the_bit(method, who):
    """Fed the same seen states of a 2D trial (at z = 1 m in the lifted world), with the
    vertical noise off, the 3D pilot's world stick is the 2D pilot's, every tick, and
    its climb stays 0: the 3D kernel is the 2D one with a third axis."""
    params = [PilotParams(), *draw_population(2, np.random.default_rng(7))][who]
    if who == 2:  # the surprise push and lapses on as well
        params = dataclasses.replace(params, surprise_gain=2.0, lapse_rate=0.2)
    w2 = load_world("hallway-1")
    w3 = lift_world(w2)
    log = run_trial(w2, method, SyntheticPilot(params), seed=3, max_time=40).log
    p2, p3 = SyntheticPilot(params), SyntheticPilot3D(params, sticks="world")
    p2.reset(w2, np.random.default_rng(11))
    p3.reset(w3, np.random.default_rng(11))
    p3._rng3 = _Zeros()
    presses = 0
    for r in log.itertuples():
        (a, b), button = p2.act(Observation(r.t, (r.x, r.y), (r.vx, r.vy), int(r.target), w2))
        (c, d, e, yaw), button3 = p3.act(
            Observation3(r.t, (r.x, r.y, 1.0), (r.vx, r.vy, 0.0), 0.0, int(r.target), w3)
        )
        assert (a, b, button) == (c, d, button3), r.t
        assert e == 0.0 and yaw == 0.0
        presses += button
    assert presses > 0


def test_mode2_turns_to_face_where_it_flies():
    """With mode-2 sticks the pilot yaws toward its course: moving faster than 1 m/s the
    heading is within 25° of the velocity's most of the time, and it flies the whole
    route forward (a median forward stick well above the right stick)."""
    trial = run_trial3d("hallway-1-3d", "C", SyntheticPilot3D(), seed=2, max_time=60)
    log = trial.log
    fast = np.hypot(log.vx, log.vy) > 1.0
    err = np.abs((log.yaw - np.arctan2(log.vy, log.vx) + math.pi) % (2 * math.pi) - math.pi)
    assert trial.completed
    assert np.median(np.degrees(err[fast])) < 25.0
    assert np.median(log.stick_forward[fast]) > 3 * np.median(np.abs(log.stick_right[fast]))


@pytest.mark.parametrize("world", world3d_names())
def test_flies_every_built_in_3d_world_without_contact_under_r3(world):
    """The default pilot completes every built-in 3D world under R3 with mode-2 sticks,
    climbing where the route climbs, and never touches a surface."""
    trial = run_trial3d(world, "R3", SyntheticPilot3D(), seed=1, max_time=120)
    w = load_world3d(world)
    assert trial.completed
    assert trial.metrics.t_collision == 0.0
    z_span = float(np.ptp([t.center[2] for t in w.targets] + [w.start[2]]))
    assert np.ptp(trial.log.z) >= 0.8 * z_span


def test_the_vertical_axis_has_noise_of_its_own():
    """The climb stick is noisy (motor noise and drift on the left stick) while the
    heading and horizontal draws stay the 2D pilot's stream: two generators."""
    trial = run_trial3d("shaft", "C", SyntheticPilot3D(), seed=4, max_time=60)
    climb = trial.log.stick_climb.to_numpy()
    assert np.std(np.diff(climb)) > 0
    pilot = SyntheticPilot3D()
    pilot.reset(load_world3d("shaft"), np.random.default_rng(0))
    assert pilot._rng3 is not pilot.rng


def test_a_session_carries_practice_and_the_slow_process():
    """As in 2D: the trials flown count up, and a new session starts afresh."""
    pilot = SyntheticPilot3D()
    w = load_world3d("window")
    for _ in range(2):
        run_trial3d(w, "R1", pilot, seed=0, max_time=30)
    assert pilot.trials_flown == 2
    pilot.new_session()
    assert pilot.trials_flown == 0 and pilot.state is None


def test_bad_arguments_say_what_is_wrong():
    with pytest.raises(ValueError, match="sticks must be one of mode2, world"):
        SyntheticPilot3D(sticks="mode1")
    with pytest.raises(ValueError, match="max_yaw_rate must be a number > 0"):
        SyntheticPilot3D(max_yaw_rate=0.0)
    with pytest.raises(ValueError, match="params must be a PilotParams"):
        SyntheticPilot3D(params={"delay": 0.2})
    with pytest.raises(RuntimeError, match="reset"):
        SyntheticPilot3D().act(Observation3(0.0, (0, 0, 1), (0, 0, 0), 0.0, 0, None))
    w = load_world3d("window")
    bare = World3D.from_dict({k: v for k, v in w.to_dict().items() if k != "route"})
    with pytest.raises(ValueError, match="needs the world's route"):
        SyntheticPilot3D().reset(bare, np.random.default_rng(0))
