"""The compiled trial loop flies the same trial as the Python ``Flight`` stepper.

Same seed → the same log to the bit (positions to 1e-12 m is the issue's bound; the
two paths agree exactly), the same metrics, the same presses and statuses: for every
method (the laws and the baseline filters), every built-in world (and the
baselines' four), the perfect map and the LIDAR, and drawn pilots; under
solid walls (the default) and ghost walls, and with a clumsy pilot whose solid-wall
trials touch and slide along the walls.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import vsrc.sim
from vsrc.core.controller import BASELINE_METHODS, CONTROLLER_METHODS, RateController
from vsrc.engine.trial import run_trial
from vsrc.pilots import PilotParams, ReplayPilot, SyntheticPilot, draw_population
from vsrc.pilots import _kernel as pilot_kernel
from vsrc.sim.dynamics import DT
from vsrc.sim.lidar import LidarParams
from vsrc.sim.world import load_world, world_names

BASELINE_DIR = Path(vsrc.sim.__file__).parent / "worlds" / "baselines"
BASELINE_WORLD_NAMES = ("pillars", "doorway", "corridor", "field")
POPULATION = draw_population(3, np.random.default_rng(5))
CLUMSY = dataclasses.replace(PilotParams(), motor_noise=0.6, drift=0.8)
"""A pilot that hits the walls (the default pilot never does, even under C)."""
WALLS = ("solid", "ghost")

# CBF-ECBF runs through its Python step (compiled_loop False): no compiled twin to compare
COMPILED_BASELINES = tuple(m for m in BASELINE_METHODS if m != "CBF-ECBF")


def both(world, method, pilot_params=None, sensor=None, seed=3, max_time=60.0, walls="solid"):
    trials = [
        run_trial(
            world,
            method,
            SyntheticPilot(pilot_params),
            seed=seed,
            max_time=max_time,
            sensor=sensor,
            engine=engine,
            walls=walls,
        )  # fmt: skip
        for engine in ("python", "compiled")
    ]
    return trials


def assert_same(python, compiled):
    pd.testing.assert_frame_equal(python.log, compiled.log, check_exact=True)
    np.testing.assert_allclose(
        compiled.log[["x", "y"]].to_numpy(), python.log[["x", "y"]].to_numpy(), rtol=0, atol=1e-12
    )
    assert python.metrics == compiled.metrics
    assert python.completed == compiled.completed


@pytest.mark.parametrize("walls", WALLS)
@pytest.mark.parametrize("world", world_names())
@pytest.mark.parametrize("method", CONTROLLER_METHODS)
def test_every_method_and_world_with_the_map(world, method, walls):
    python, compiled = both(world, method, walls=walls)
    assert len(python.log) > 100
    assert_same(python, compiled)


@pytest.mark.parametrize("walls", WALLS)
@pytest.mark.parametrize("method", CONTROLLER_METHODS)
def test_every_method_with_the_lidar(method, walls):
    python, compiled = both("hallway-2", method, sensor=LidarParams(), walls=walls)
    assert (python.log["status"] == "ok").all()
    assert_same(python, compiled)


@pytest.mark.parametrize("world", world_names())
@pytest.mark.parametrize("method", ["C", "H"])
def test_solid_walls_touched_and_slid_along_alike(world, method):
    """The clumsy pilot under C and H: many ticks in contact, the same in both paths."""
    python, compiled = both(world, method, CLUMSY, seed=1)
    assert python.log["contact"].sum() > 50
    assert_same(python, compiled)
    python, compiled = both(world, method, CLUMSY, seed=1, sensor=LidarParams())
    assert python.log["contact"].any()
    assert_same(python, compiled)


def test_a_lidar_too_slow_for_its_data_age_stops_alike():
    """At 5 Hz the scan is 0.2 s old before the next: stale-data ticks in both paths."""
    sensor = LidarParams(beams=90, noise=0.03, dropout=0.2, rate=5.0)
    world = load_world("hallway-3")
    logs = []
    for engine in ("python", "compiled"):
        ctl = RateController("R3", max_data_age=0.15)
        logs.append(run_trial(world, "R3", SyntheticPilot(), seed=4, max_time=8.0,
                              sensor=sensor, controller=ctl, engine=engine))  # fmt: skip
    assert (logs[0].log["status"] == "stale-data").any()
    assert_same(*logs)


@pytest.mark.parametrize("k", range(len(POPULATION)))
def test_drawn_pilots(k):
    python, compiled = both("hallway-4", "R2", POPULATION[k], seed=10 + k)
    assert python.completed
    assert_same(python, compiled)


BASELINE_WORLDS = [*world_names(), *(BASELINE_DIR / f"{w}.toml" for w in BASELINE_WORLD_NAMES)]


@pytest.mark.parametrize("world", BASELINE_WORLDS, ids=lambda w: getattr(w, "stem", w))
@pytest.mark.parametrize("method", COMPILED_BASELINES)
def test_every_baseline_and_world_with_the_map(world, method):
    python, compiled = both(load_world(world), method, max_time=30.0)
    assert len(python.log) > 100
    assert_same(python, compiled)


@pytest.mark.parametrize("method", COMPILED_BASELINES)
def test_every_baseline_with_the_lidar(method):
    world = load_world(BASELINE_DIR / "doorway.toml")
    python, compiled = both(world, method, sensor=LidarParams(), max_time=30.0)
    assert (python.log["status"] == "ok").all()
    assert_same(python, compiled)


def test_an_incomplete_trial_and_the_time_limit():
    python, compiled = both("hallway-1", "R1", max_time=2.5)
    assert not python.completed and len(python.log) == 250
    assert_same(python, compiled)


class _Forward:
    """A pilot of the user's own (no compiled twin): full stick ahead."""

    def reset(self, world, rng):
        pass

    def act(self, obs):
        return (1.0, 0.0), False


def test_engine_choice_and_errors():
    world = load_world("hallway-1")
    own = _Forward()
    auto = run_trial(world, "C", own, max_time=0.5)  # no compiled twin: the Python path
    assert len(auto.log) == 50
    with pytest.raises(ValueError, match="compiled loop"):
        run_trial(world, "C", own, max_time=0.5, engine="compiled")
    with pytest.raises(ValueError, match="engine must be"):
        run_trial(world, "C", own, engine="fast")
    replay = ReplayPilot([(1.0, 0.0)] * 10, [0] * 10)
    fast = run_trial(world, "C", replay, max_time=0.5, engine="compiled")  # a replay flies compiled
    assert fast.log.equals(run_trial(world, "C", replay, max_time=0.5, engine="python").log)


def test_the_pilot_kernel_ticks_at_the_simulators_rate():
    assert pilot_kernel.DT == DT
