"""The synthetic pilot: reproducible, robust, human-limited, and blind to the method."""

from __future__ import annotations

import ast
import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import vsrc.pilots.planning
import vsrc.pilots.population
import vsrc.pilots.synthetic
from vsrc.engine.trial import run_trial
from vsrc.pilots import PilotParams, SyntheticPilot, draw_population, make_pilot, pilot_kinds
from vsrc.pilots.base import Observation
from vsrc.sim.dynamics import DT, step_robot
from vsrc.sim.world import Target, World, load_world

BUILTINS = ("hallway-1", "hallway-2", "hallway-3", "hallway-4")


@pytest.fixture(scope="module")
def worlds() -> dict[str, World]:
    return {name: load_world(name) for name in BUILTINS}


def presses(log: pd.DataFrame) -> np.ndarray:
    """Row indices of the ticks where the button went down."""
    b = log["button"].to_numpy(bool)
    return np.flatnonzero(b & ~np.concatenate([[False], b[:-1]]))


# --- whole trials ------------------------------------------------------------------------------


def test_the_same_seed_gives_an_identical_log(worlds):
    a = run_trial(worlds["hallway-2"], "R3", SyntheticPilot(), seed=7, max_time=180)
    b = run_trial(worlds["hallway-2"], "R3", SyntheticPilot(), seed=7, max_time=180)
    pd.testing.assert_frame_equal(a.log, b.log)


def test_a_reused_pilot_gives_the_same_log_as_a_fresh_one(worlds):
    pilot = SyntheticPilot()
    run_trial(worlds["hallway-1"], "C", pilot, seed=1, max_time=180)
    again = run_trial(worlds["hallway-1"], "R1", pilot, seed=2, max_time=180)
    fresh = run_trial(worlds["hallway-1"], "R1", SyntheticPilot(), seed=2, max_time=180)
    pd.testing.assert_frame_equal(again.log, fresh.log)


def test_another_seed_gives_another_log(worlds):
    a = run_trial(worlds["hallway-1"], "C", SyntheticPilot(), seed=1, max_time=180)
    b = run_trial(worlds["hallway-1"], "C", SyntheticPilot(), seed=2, max_time=180)
    assert not np.array_equal(a.log[["x", "y"]].to_numpy(), b.log[["x", "y"]].to_numpy())


@pytest.mark.parametrize("method", ["C", "R3"])
@pytest.mark.parametrize("name", BUILTINS)
def test_completes_every_builtin_world_in_tens_of_seconds(worlds, name, method):
    trial = run_trial(worlds[name], method, SyntheticPilot(), seed=3, max_time=180)
    assert trial.completed
    assert 5.0 < trial.metrics.t_trial < 60.0
    speed = np.hypot(trial.log["vx"], trial.log["vy"])
    assert 2.0 < speed.max() < 5.0 * math.sqrt(2)  # flies like a person, within the stick's reach


def test_completes_under_r1_although_the_law_slows_the_robot_near_walls(worlds):
    trial = run_trial(worlds["hallway-3"], "R1", SyntheticPilot(), seed=4, max_time=180)
    assert trial.completed
    assert trial.metrics.t_collision == 0.0


def test_presses_only_when_nearly_stopped_inside_the_target(worlds):
    pilot = SyntheticPilot()
    n = 0
    for name in ("hallway-1", "hallway-4"):
        for method in ("C", "H", "R3"):
            trial = run_trial(worlds[name], method, pilot, seed=5, max_time=180)
            log = trial.log
            for k in presses(log):
                row = log.iloc[k]
                target = trial.world.targets[int(row["target"])]
                distance = math.hypot(row["x"] - target.center[0], row["y"] - target.center[1])
                # It judges on what it saw `delay` ago, so allow for a little motion since.
                assert math.hypot(row["vx"], row["vy"]) < 2 * pilot.params.press_speed
                assert distance <= target.radius
                n += 1
    assert n == 2 * 3 * 4  # one press per target: each counted at the first try


def test_flies_a_world_without_a_route_on_a_planned_one():
    world = _small_world()
    trial = run_trial(world, "R3", SyntheticPilot(), seed=1, max_time=180)
    assert trial.completed


def test_stick_axes_stay_within_the_gate_even_with_wild_noise(worlds):
    wild = PilotParams(motor_noise=1.0, tremor=0.3, drift=1.0)
    trial = run_trial(worlds["hallway-1"], "R1", SyntheticPilot(wild), seed=1, max_time=20)
    sticks = trial.log[["stick_x", "stick_y"]].to_numpy()
    assert np.abs(sticks).max() <= 1.0
    assert np.abs(sticks).max() == 1.0  # it does reach the stop


# --- one act() at a time -----------------------------------------------------------------------


def _closed_loop(world: World, params: PilotParams, n: int, k_step: int, step: float):
    """Fly ``n`` ticks under C (``V_d = 5·stick``); from tick ``k_step`` on, every seen
    position is shifted by ``step`` [m] along x. Returns the pilot's actions."""
    pilot = SyntheticPilot(params)
    pilot.reset(world, np.random.default_rng(0))
    p, v = (float(world.start[0]), float(world.start[1])), (0.0, 0.0)
    actions = []
    for k in range(n):
        shown = (p[0] + (step if k >= k_step else 0.0), p[1])
        stick, button = pilot.act(Observation(k * DT, shown, v, 0, world))
        actions.append((stick, button))
        p, v = step_robot(p, v, (5.0 * stick[0], 5.0 * stick[1]), 35.0)
    return actions


def _actions(pilot: SyntheticPilot, world: World, observations, seed: int = 0):
    pilot.reset(world, np.random.default_rng(seed))
    return [pilot.act(o) for o in observations]


@pytest.mark.parametrize("delay", [0.0, 0.1, 0.25, 0.4])
def test_a_step_in_the_seen_position_moves_the_stick_only_after_the_delay(worlds, delay):
    world = worlds["hallway-1"]
    params = PilotParams(delay=delay)
    k_step = 40
    base = _closed_loop(world, params, 120, k_step, 0.0)
    moved = _closed_loop(world, params, 120, k_step, 0.3)
    first = next(k for k, (a, b) in enumerate(zip(base, moved, strict=True)) if a != b)
    assert first == k_step + round(delay / DT)


def test_retries_a_press_that_did_not_count(worlds):
    world = worlds["hallway-1"]
    c = world.targets[0].center
    # The robot sits still on the target centre, but the target index never advances.
    seen = [Observation(k * DT, (c[0], c[1]), (0.0, 0.0), 0, world) for k in range(300)]
    actions = _actions(SyntheticPilot(), world, seen)
    buttons = np.array([b for _, b in actions])
    downs = np.flatnonzero(buttons & ~np.concatenate([[False], buttons[:-1]]))
    ups = np.flatnonzero(~buttons & np.concatenate([[False], buttons[:-1]]))
    assert len(downs) >= 3  # it keeps trying ...
    assert np.all(np.diff(downs) * DT >= PilotParams().delay)  # ... after seeing each fail
    holds = (ups[: len(downs)] - downs[: len(ups)]) * DT
    assert np.all((holds >= 0.1) & (holds <= 0.25))  # a human press, not a one-tick blip


def test_backs_away_when_the_robot_does_not_answer_a_push_at_a_wall():
    # A corridor along x; a law holds the robot against its lower wall (y = 0): it never
    # moves, however the pilot pushes (as R1 can at a wall).
    world = _corridor_world()
    held = (4.0, 0.21)
    seen = [Observation(k * DT, held, (0.0, 0.0), 0, world) for k in range(100)]
    sticks = np.array([stick for stick, _ in _actions(SyntheticPilot(), world, seen)])
    assert (sticks[20:45, 0] > 0.05).all()  # first: along the corridor, toward the target
    assert (np.abs(sticks[65:95, 0]) < 0.05).all()  # then straight away from the wall
    assert (sticks[65:95, 1] > 0.1).all()


# --- the rule: it never sees the method ---------------------------------------------------------


_ALLOWED = {"t", "position", "velocity", "target", "world"}


class StrictObservation:
    """An Observation stand-in that refuses every attribute a subject cannot see."""

    __slots__ = ("_obs",)

    def __init__(self, obs: Observation) -> None:
        object.__setattr__(self, "_obs", obs)

    def __getattr__(self, name: str):
        if name not in _ALLOWED:
            raise AttributeError(f"the pilot read obs.{name}")
        return getattr(object.__getattribute__(self, "_obs"), name)


class Recorder:
    """Wraps a pilot: hands it StrictObservations and records what it saw and did."""

    def __init__(self, pilot: SyntheticPilot) -> None:
        self.pilot = pilot
        self.seen: list[Observation] = []
        self.done: list = []

    def reset(self, world, rng) -> None:
        self.rng_state = rng.bit_generator.state
        self.pilot.reset(world, rng)

    def act(self, obs):
        self.seen.append(Observation(obs.t, obs.position, obs.velocity, obs.target, obs.world))
        action = self.pilot.act(StrictObservation(obs))
        self.done.append(action)
        return action


@pytest.mark.parametrize("method", ["C", "R1", "R2"])
def test_actions_depend_only_on_what_the_pilot_sees(worlds, method):
    recorder = Recorder(SyntheticPilot())
    run_trial(worlds["hallway-2"], method, recorder, seed=11, max_time=30)
    # Replay the same observations to a fresh pilot with the same generator: it does the
    # same, with no trial (and so no method) anywhere.
    rng = np.random.default_rng()
    rng.bit_generator.state = recorder.rng_state  # the stream run_trial gave the pilot
    pilot = SyntheticPilot()
    pilot.reset(worlds["hallway-2"], rng)
    replayed = [pilot.act(StrictObservation(o)) for o in recorder.seen]
    assert replayed == recorder.done


@pytest.mark.parametrize("module", [vsrc.pilots.synthetic, vsrc.pilots.planning,
                                    vsrc.pilots.population])  # fmt: skip
def test_pilot_modules_import_nothing_from_vsrc_core(module):
    tree = ast.parse(Path(module.__file__).read_text(encoding="utf-8"))
    imported = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            imported += [base] + [f"{base}.{alias.name}" for alias in node.names]
    assert not [m for m in imported if m == "vsrc" or m.startswith("vsrc.core")], imported
    assert not [m for m in imported if m.startswith("vsrc.") and m.count(".") == 1 and
                m.split(".")[1] not in {"sim", "pilots"}], imported  # fmt: skip


# --- parameters and options --------------------------------------------------------------------


def test_params_reject_values_out_of_range_naming_the_field():
    with pytest.raises(ValueError, match=r"PilotParams\.delay must be >= 0 \[s\], got -0\.1"):
        PilotParams(delay=-0.1)
    with pytest.raises(ValueError, match=r"PilotParams\.cruise_speed must be > 0"):
        PilotParams(cruise_speed=0.0)
    with pytest.raises(ValueError, match=r"PilotParams\.press_fraction must be <= 1"):
        PilotParams(press_fraction=1.5)
    with pytest.raises(ValueError, match=r"PilotParams\.lag must be finite"):
        PilotParams(lag=math.nan)
    with pytest.raises(ValueError, match=r"PilotParams\.tremor must be a number"):
        PilotParams(tremor="0.1")


def test_from_options_reads_every_field_from_strings():
    defaults = PilotParams()
    options = {f.name: str(getattr(defaults, f.name) * 1.1) for f in dataclasses.fields(defaults)}
    options["press_fraction"] = "0.6"
    pilot = SyntheticPilot.from_options(**options)
    for f in dataclasses.fields(defaults):
        assert getattr(pilot.params, f.name) == pytest.approx(float(options[f.name]))


def test_from_options_seed_names_one_individual_and_fields_override_it():
    individual = draw_population(1, np.random.default_rng(3))[0]
    assert SyntheticPilot.from_options(seed="3").params == individual
    pilot = SyntheticPilot.from_options(seed="3", delay="0.3")
    assert pilot.params == dataclasses.replace(individual, delay=0.3)
    assert SyntheticPilot.from_options().params == PilotParams()


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"speed": "3"}, r"unknown option 'speed'='3'; known: seed, delay"),
        ({"delay": "fast"}, r"option delay='fast' is not a number"),
        ({"delay": "-1"}, r"option delay='-1': PilotParams\.delay must be >= 0"),
        ({"seed": "x"}, r"option seed='x' must be an integer >= 0"),
        ({"seed": "-2"}, r"option seed='-2' must be an integer >= 0"),
    ],
)
def test_from_options_errors_name_the_key_and_the_value(options, message):
    with pytest.raises(ValueError, match=message):
        SyntheticPilot.from_options(**options)


def test_make_pilot_builds_a_synthetic_pilot_from_a_spec():
    assert "synthetic" in pilot_kinds()
    pilot = make_pilot("synthetic:delay=0.3")
    assert isinstance(pilot, SyntheticPilot)
    assert pilot.params.delay == 0.3
    assert make_pilot("synthetic").params == PilotParams()
    with pytest.raises(ValueError, match="unknown option 'bogus'"):
        make_pilot("synthetic:bogus=1")


def test_pilot_rejects_params_of_the_wrong_type():
    with pytest.raises(ValueError, match="params must be a PilotParams"):
        SyntheticPilot({"delay": 0.3})


# --- small worlds --------------------------------------------------------------------------------


def _small_world() -> World:
    """A 6 m × 4 m room split by a wall with a gap, no route; two targets."""
    return World(
        name="split-room",
        description="",
        start=[1.0, 1.0],
        walls=[
            [[0, 0], [6, 0], [6, 4], [0, 4], [0, 0]],
            [[3, 0], [3, 2.8]],
        ],
        exit=[[3, 2.8], [3, 4]],
        targets=[Target([2.0, 3.0]), Target([5.0, 1.0])],
    )


def _corridor_world() -> World:
    """A straight corridor 1 m wide along x, its centreline y = 0.5 m."""
    return World(
        name="corridor",
        description="",
        start=[0.5, 0.5],
        walls=[[[0, 0], [10, 0]], [[0, 1], [10, 1]]],
        exit=[[10, 0], [10, 1]],
        targets=[Target([9.0, 0.5])],
        route=[[0.5, 0.5], [9.0, 0.5]],
    )
