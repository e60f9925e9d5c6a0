"""run_trial: the trial's start, end and button rules, and its log (docs/method.md §6, §8)."""

import math

import numpy as np
import pytest

from vsrc.engine.trial import LOG_COLUMNS, run_trial
from vsrc.pilots import ReplayPilot
from vsrc.sim.world import Target, World

# An open square with two targets on the x axis and an exit segment between them.
OPEN = World(
    name="open",
    description="test world: a 10 m square, two targets",
    start=(0.0, 0.0),
    walls=[np.array([[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0], [-5.0, -5.0]])],
    exit=np.array([[2.0, 1.0], [2.0, -1.0]]),
    targets=[Target((1.0, 0.0)), Target((3.0, 0.0))],
)


class GoTo:
    """A scripted pilot: steers to each target in turn, presses once when stopped in it."""

    def reset(self, world, rng):
        self.world = world
        self.pressed_at = None

    def act(self, obs):
        g = self.world.targets[obs.target].center
        ex, ey = g[0] - obs.position[0], g[1] - obs.position[1]
        dist = math.hypot(ex, ey)
        speed = math.hypot(*obs.velocity)
        if dist < 0.05 and speed < 0.05:
            if self.pressed_at is None or obs.t - self.pressed_at > 0.1:
                self.pressed_at = obs.t
                return (0.0, 0.0), True
            return (0.0, 0.0), False
        k = 0.4  # stick per metre of error, minus velocity damping
        sx = max(-1.0, min(1.0, k * ex - 0.08 * obs.velocity[0]))
        sy = max(-1.0, min(1.0, k * ey - 0.08 * obs.velocity[1]))
        return (sx, sy), False


def test_log_has_the_documented_columns_and_starts_at_the_first_command():
    pilot = ReplayPilot([(0, 0)] * 30 + [(0.5, 0)] * 20)
    trial = run_trial(OPEN, "C", pilot, max_time=1.0)
    log = trial.log
    assert tuple(log.columns) == LOG_COLUMNS
    assert len(log) == 100 - 30  # ticks before the first command are not logged
    first = log.iloc[0]
    assert (first.t, first.x, first.y, first.vx, first.stick_x) == (0.0, 0.0, 0.0, 0.0, 0.5)
    assert first.cmd_x == pytest.approx(2.5)  # C: S_c·P
    assert np.allclose(np.diff(log["t"]), 0.01)
    assert not trial.completed


def test_a_pilot_that_never_moves_gives_an_empty_incomplete_trial():
    trial = run_trial(OPEN, "R3", ReplayPilot([]), max_time=0.5)
    assert len(trial.log) == 0 and not trial.completed
    assert math.isnan(trial.metrics.t_trial)


@pytest.mark.parametrize("method", ["C", "H", "R3"])
def test_reaching_every_target_in_order_ends_the_trial(method):
    trial = run_trial(OPEN, method, GoTo(), max_time=30.0)
    log = trial.log
    assert trial.completed
    assert log["target"].iloc[0] == 0 and log["target"].iloc[-1] == 1
    assert bool(log["button"].iloc[-1])  # the last row is the final press
    last = log.iloc[-1]
    assert math.hypot(last.x - 3.0, last.y) <= 0.2
    assert trial.metrics.t_trial == pytest.approx(last.t)


def test_a_press_outside_the_target_is_logged_and_ignored():
    sticks = [(1.0, 0.0)] * 10 + [(0.0, 0.0)] * 40
    buttons = [0] * 20 + [1] * 5 + [0] * 25  # pressed far from target 1
    trial = run_trial(OPEN, "C", ReplayPilot(sticks, buttons), max_time=0.6)
    assert trial.log["button"].sum() == 5
    assert (trial.log["target"] == 0).all()


def test_holding_the_button_counts_as_one_press():
    """Two targets 0.1 m apart around the robot: a held button reaches only the first."""
    near = World(
        name="near",
        description="",
        start=(0.0, 0.0),
        walls=[],
        exit=np.array([[5.0, 1.0], [5.0, -1.0]]),
        targets=[Target((0.0, 0.0)), Target((0.1, 0.0))],
    )
    sticks = [(0.001, 0.0)] * 50  # a tiny command starts the trial, the robot barely moves
    trial = run_trial(near, "C", ReplayPilot(sticks, [1] * 50), max_time=0.5)
    assert not trial.completed
    assert trial.log["target"].iloc[-1] == 1
    again = ReplayPilot(sticks, [1, 1, 0, 1] + [0] * 46)  # released and pressed again
    assert run_trial(near, "C", again, max_time=0.5).completed


def test_clearance_and_contact_columns_against_a_wall():
    """Flying at the wall x = 5 under C: contact once the centre is within R − 1 mm."""
    trial = run_trial(OPEN, "C", ReplayPilot([(1.0, 0.0)] * 300), max_time=3.0)
    log = trial.log
    x = log["x"].to_numpy()
    assert (log["y"] == 0).all() and (x >= 0).all()
    # Hand geometry on y = 0: the right wall |x − 5|, the left x + 5, the top and
    # bottom walls 5 m while x <= 5 and from their corners beyond.
    top = np.where(x <= 5, 5.0, np.hypot(x - 5, 5.0))
    dist = np.minimum.reduce([np.abs(x - 5), x + 5, top])
    np.testing.assert_allclose(log["clearance"], dist - 0.2, atol=1e-9)
    np.testing.assert_array_equal(log["contact"], dist < 0.2 - 1e-3)
    assert trial.metrics.t_collision == pytest.approx(0.01 * log["contact"].sum())
    assert log["contact"].any()


def test_same_seed_same_trial_and_bad_max_time():
    a = run_trial("hallway-2", "R2", ReplayPilot([(0.3, 0.8)] * 100), seed=1, max_time=1.0)
    b = run_trial("hallway-2", "R2", ReplayPilot([(0.3, 0.8)] * 100), seed=1, max_time=1.0)
    assert a.log.equals(b.log)
    with pytest.raises(ValueError, match="max_time"):
        run_trial(OPEN, "C", ReplayPilot([]), max_time=0)


def test_replaying_a_log_under_another_method():
    """A trial's own log replays its sticks: under the same law, the same path."""
    first = run_trial(OPEN, "H", GoTo(), max_time=30.0)
    pilot = ReplayPilot(first.log[["stick_x", "stick_y"]].to_numpy(), first.log["button"])
    again = run_trial(OPEN, "H", pilot, max_time=30.0)
    np.testing.assert_allclose(again.log[["x", "y"]], first.log[["x", "y"]])
    assert again.completed
    other = run_trial(OPEN, "R1", ReplayPilot(first.log[["stick_x", "stick_y"]].to_numpy()))
    assert len(other.log) >= 1


def test_log_diagnostics_are_the_controllers():
    """Each row's cmd, scales and risks are what RateController.step gives for its state."""
    from vsrc import RateController
    from vsrc.sim.sensors import sample_walls

    trial = run_trial("hallway-1", "R3", ReplayPilot([(0.7, 0.4)] * 300), max_time=3.0)
    ctl = RateController("R3", obstacles=sample_walls(trial.world))
    for _, row in trial.log.iloc[::37].iterrows():
        cmd = ctl.step((row.stick_x, row.stick_y), (row.x, row.y), (row.vx, row.vy))
        got = [row.cmd_x, row.cmd_y, row.scale_x, row.scale_y, row.risk, row.risk_x, row.risk_y]
        want = [*cmd.velocity, cmd.scale_x, cmd.scale_y, cmd.risk, cmd.risk_x, cmd.risk_y]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("bad", [0.0, -1.0, 1e300, float("nan"), float("inf"), "60", None, True])
def test_max_time_is_bounded_and_named(bad):
    """Issue 10: max_time=1e300 hung with 3 GB; every bad value is one ValueError."""
    from vsrc.engine.trial import MAX_TIME
    from vsrc.pilots import SyntheticPilot

    assert MAX_TIME == 3600.0
    with pytest.raises(ValueError, match="max_time"):
        run_trial("hallway-1", "C", SyntheticPilot(), max_time=bad)
