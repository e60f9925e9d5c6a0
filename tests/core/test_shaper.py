"""The vehicle's options of RateController: the command shaper and region_speed
(vsrc.core.shaper), in the controller and in the engine's compiled loop."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc import Params, RateController
from vsrc.core.shaper import Shaper, shape_step
from vsrc.core.status import Status
from vsrc.engine import run_trial
from vsrc.pilots import make_pilot
from vsrc.pilots.adversarial import adversarial_pilots, straight
from vsrc.sim.plants import point_mass_step
from vsrc.sim.sensors import sample_walls
from vsrc.sim.world import load_world

WALL = np.column_stack([np.full(301, 2.0), np.linspace(-1.5, 1.5, 301)])


@settings(max_examples=200, deadline=None)
@given(
    st.floats(0.1, 50.0),
    st.tuples(st.floats(-8, 8), st.floats(-8, 8)),
    st.tuples(st.floats(-8, 8), st.floats(-8, 8)),
)
def test_without_a_jerk_limit_the_shaper_is_the_papers_point_mass(accel, start, target):
    """With jerk = inf the shaped command moves as the paper's point mass's velocity
    with a_max = accel (the change cut to accel·dt): the law's model, exactly."""
    state = np.array([start[0], start[1], 0.0, 0.0])
    for _ in range(5):
        ux, uy = shape_step(accel, math.inf, state, target[0], target[1], 0.01)
        _, _, vx, vy = point_mass_step(accel, 0.0, 0.0, start[0], start[1], *target, 0.01)
        assert math.isclose(ux, vx, rel_tol=1e-12, abs_tol=1e-12)
        assert math.isclose(uy, vy, rel_tol=1e-12, abs_tol=1e-12)
        start = (ux, uy)


@settings(max_examples=100, deadline=None)
@given(
    st.floats(0.5, 20.0),
    st.floats(2.0, 200.0),
    st.lists(st.tuples(st.floats(-6, 6), st.floats(-6, 6)), min_size=2, max_size=40),
)
def test_the_shaper_keeps_its_limits_and_arrives(accel, jerk, targets):
    state = np.zeros(4)
    u = [(0.0, 0.0)]
    for target in targets:
        for _ in range(10):
            u.append(shape_step(accel, jerk, state, target[0], target[1], 0.01))
    v = np.array(u)
    a = np.diff(v, axis=0) / 0.01
    assert np.all(np.hypot(*a.T) <= accel * (1 + 1e-9))
    j = np.diff(np.vstack([[0.0, 0.0], a]), axis=0) / 0.01
    assert np.all(np.hypot(*j.T) <= jerk * (1 + 1e-9))
    for _ in range(3000):  # held long enough, it settles on the target
        ux, uy = shape_step(accel, jerk, state, targets[-1][0], targets[-1][1], 0.01)
    assert math.hypot(ux - targets[-1][0], uy - targets[-1][1]) < 1e-6


def test_the_controller_shapes_its_command_and_fails_safe_at_once():
    """Full stick from rest: the command grows by accel·dt a step, not at once; a bad
    input gives zero at once and the shaper starts again from zero."""
    ctl = RateController("R3", obstacles=WALL, shaper=Shaper(accel=5.0))
    plain = RateController("R3", obstacles=WALL)
    first = ctl.step((1.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    assert first.status is Status.OK
    assert math.isclose(first.velocity[0], 0.05)
    assert plain.step((1.0, 0.0), (0.0, 0.0), (0.0, 0.0)).velocity[0] == 5.0
    for _ in range(9):
        cmd = ctl.step((1.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    assert math.isclose(cmd.velocity[0], 0.5)
    bad = ctl.step((1.0, 0.0), (math.nan, 0.0), (0.0, 0.0))
    assert bad.status is Status.INVALID_INPUT and bad.velocity.tolist() == [0.0, 0.0]
    again = ctl.step((1.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    assert math.isclose(again.velocity[0], 0.05)
    ctl.reset()
    assert math.isclose(ctl.step((1.0, 0.0), (0.0, 0.0), (0.0, 0.0)).velocity[0], 0.05)


def test_region_speed_max_reads_a_command_running_ahead_of_the_vehicle():
    """At rest 0.6 m before a wall, pushing at it: the paper's region (zero speed) sees
    no risk and sends 5 m/s every step; with region_speed='max' the next step builds the
    region on the 5 m/s just sent, and the law holds the command back."""
    ctl = RateController("R1", obstacles=WALL, region_speed="max")
    plain = RateController("R1", obstacles=WALL)
    assert ctl.step((1.0, 0.0), (1.2, 0.0), (0.0, 0.0)).velocity[0] == 5.0
    assert plain.step((1.0, 0.0), (1.2, 0.0), (0.0, 0.0)).velocity[0] == 5.0
    assert plain.step((1.0, 0.0), (1.2, 0.0), (0.0, 0.0)).velocity[0] == 5.0
    assert ctl.step((1.0, 0.0), (1.2, 0.0), (0.0, 0.0)).velocity[0] < 0.5


def test_bad_options_are_one_line():
    for kwargs, message in (
        ({"shaper": (5.0, 1.0)}, "shaper must be a vsrc.Shaper or None"),
        ({"region_speed": "fast"}, "region_speed must be one of current, max, got 'fast'"),
    ):
        with pytest.raises(ValueError) as err:
            RateController("R3", **kwargs)
        assert str(err.value).startswith(message)
    for args, message in (
        ((0.0,), "shaper accel must be a number > 0 [m/s²], got 0.0"),
        ((5.0, -1.0), "shaper jerk must be a number > 0 (inf: none) [m/s³], got -1.0"),
        ((math.inf,), "shaper accel must be a number > 0 [m/s²], got inf"),
    ):
        with pytest.raises(ValueError) as err:
            Shaper(*args)
        assert str(err.value) == message


@pytest.mark.parametrize("vehicle", ["point-mass", "lag", "px4-like"])
@pytest.mark.parametrize(
    ("shaper", "region"), [(Shaper(3.0), "max"), (Shaper(4.0, 30.0), "current"), (None, "max")]
)
def test_the_compiled_loop_flies_the_options_as_the_controller_does(vehicle, shaper, region):
    """The engine's compiled loop is a transcription of step_into: with the vehicle's
    options, the compiled and the Python paths give the same log to the bit."""
    world = load_world("hallway-1")
    params = Params(a_max=3.0, latency=0.3)
    for pilot in (make_pilot("synthetic:seed=4"), straight(0.3)):
        logs = []
        for engine in ("compiled", "python"):
            ctl = RateController("R3", params, obstacles=sample_walls(world), shaper=shaper,
                                 region_speed=region)  # fmt: skip
            trial = run_trial(world, "R3", pilot, params=params, controller=ctl,
                              vehicle=vehicle, seed=5, max_time=15.0, engine=engine)  # fmt: skip
            logs.append(trial.columns)
        for name in ("x", "y", "vx", "vy", "cmd_x", "cmd_y", "risk"):
            assert np.array_equal(logs[0][name], logs[1][name]), name


def test_without_options_nothing_changes():
    """No shaper and the paper's region: the controller's step is the plain law's (the
    instance takes no other path) and a trial is what it was."""
    ctl = RateController("R3", obstacles=WALL)
    assert "_step" not in vars(ctl)
    options = RateController("R3", obstacles=WALL, shaper=Shaper(5.0))
    assert "_step" in vars(options)
    _, pilot = adversarial_pilots()[0]
    a = run_trial("hallway-1", "R3", pilot, seed=1)
    b = run_trial(
        "hallway-1",
        "R3",
        pilot,
        seed=1,
        controller=RateController(
            "R3", obstacles=sample_walls(load_world("hallway-1")), region_speed="current"
        ),
    )
    assert np.array_equal(a.columns["x"], b.columns["x"])
