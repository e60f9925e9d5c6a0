"""vsrc/Teleop-v0: Gymnasium's env checker, determinism per seed, the target rule,
the reward terms, rendering, and the README's random-policy example."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import vsrc  # noqa: E402,F401  (registers vsrc/Teleop-v0)
from vsrc.envs.teleop import STOP_SPEED, TARGET_BONUS, TeleopEnv  # noqa: E402

README = Path(__file__).resolve().parents[2] / "README.md"


@pytest.mark.parametrize("sensor", ["map", "lidar:beams=90"])
def test_passes_gymnasiums_env_checker(sensor):
    env = gym.make("vsrc/Teleop-v0", world="hallway-1", method="R3", sensor=sensor)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.action_space == gym.spaces.Box(-1, 1, (2,), np.float32)
    assert env.observation_space.shape == ((6,) if sensor == "map" else (96,))


def rollout(env, seed, n=300):
    obs, _ = env.reset(seed=seed)
    actions = np.random.default_rng(7).uniform(-1, 1, (n, 2)).astype(np.float32)
    trace = [obs]
    for a in actions:
        obs, reward, term, trunc, info = env.step(a)
        trace.append(np.append(obs, [reward, info["clearance"]]))
        if term or trunc:
            break
    return trace


def test_same_seed_same_trajectory_with_a_noisy_lidar():
    """Two resets with the same seed and the same actions: identical, to the bit."""
    env = gym.make("vsrc/Teleop-v0", world="hallway-1", method="R3",
                   sensor="lidar:noise=0.02,dropout=0.1")  # fmt: skip
    a, b = rollout(env, 5), rollout(env, 5)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    c = rollout(env, 6)
    assert any(not np.array_equal(x, y) for x, y in zip(a, c, strict=False))


def go_to(env, obs, steps=2000):
    """A simple pilot: fly at the target, slowing near it; returns what happened."""
    rewards, infos = [], []
    target0 = env.unwrapped.flight.target
    for _ in range(steps):
        d = obs[4:6].astype(float)
        n = math.hypot(*d)
        stick = np.clip(d / max(n, 1e-9) * min(1.0, 0.8 * n), -1, 1) if n > 0.02 else (0.0, 0.0)
        obs, r, term, trunc, info = env.step(np.asarray(stick, np.float32))
        rewards.append(r)
        infos.append(info)
        if info["target"] != target0 or term or trunc:
            break
    return obs, rewards, infos


def test_target_reached_when_stopped_inside_and_bonus_paid():
    """Centre within the radius and speed < STOP_SPEED → reached; bonus + progress."""
    env = TeleopEnv(world="hallway-1", method="H")
    obs, info = env.reset(seed=0)
    assert info["target"] == 0
    start_distance = math.hypot(*obs[4:6])
    obs, rewards, infos = go_to(env, obs)
    assert infos[-1]["target"] == 1
    assert rewards[-1] > TARGET_BONUS - 0.1
    flown = sum(rewards) - TARGET_BONUS
    assert flown == pytest.approx(start_distance, abs=0.2)  # progress sums to the distance
    log = env.flight.log()
    press = log[log["button"]].iloc[0]
    assert math.hypot(press.vx, press.vy) < STOP_SPEED


def test_contact_is_penalised_under_c_but_not_r3():
    """Full stick into the wall: C touches it (penalty −1 per step), R3 stops short."""
    for method, touches in (("C", True), ("R3", False)):
        env = TeleopEnv(world="hallway-1", method=method, max_steps=300)
        env.reset(seed=0)
        contacts, rewards = [], []
        for _ in range(300):
            _, r, term, trunc, info = env.step(np.array([0.0, 1.0], np.float32))
            contacts.append(info["contact"])
            rewards.append(r)
            if term or trunc:
                break
        assert any(contacts) == touches, method
        assert trunc
        if touches:
            k = contacts.index(True)
            assert rewards[k] < 0


def test_render_rgb_array_is_a_frame():
    env = gym.make("vsrc/Teleop-v0", world="hallway-2", method="R3", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([1.0, 0.0], np.float32))
    frame = env.render()
    assert frame.shape == (720, 1280, 3) and frame.dtype == np.uint8 and frame.std() > 10
    env.close()


def test_render_human_opens_a_window(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = gym.make("vsrc/Teleop-v0", world="hallway-1", method="R3", render_mode="human")
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.array([0.5, 0.0], np.float32))
    assert env.render() is None
    env.close()


def test_bad_arguments_are_one_line_errors():
    with pytest.raises(ValueError, match="method must be one of .* got 'R9'"):
        TeleopEnv(method="R9")
    with pytest.raises(ValueError, match="sensor must be 'map' or 'lidar"):
        TeleopEnv(sensor="sonar")


def test_readme_random_policy_example_runs():
    """The README's Gymnasium example, executed as written."""
    text = README.read_text()
    section = text[text.index("## On real robots and in other tools") :]
    block = re.search(r"```python\n(.*?import gymnasium.*?)```", section, re.S).group(1)
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    assert namespace["terminated"] or namespace["truncated"]


@pytest.mark.parametrize("walls", ["solid", "ghost"])
def test_walls_solid_hold_the_robot_on_the_wall_ghost_let_it_through(walls):
    """Full stick up under C for 3 s: solid walls hold it pressed on the wall (contact
    to the end); ghost walls let it out of the world, in contact only while crossing."""
    env = TeleopEnv(world="hallway-1", method="C", max_steps=300, walls=walls)
    env.reset(seed=0)
    contacts = []
    for _ in range(300):
        _, _, _, _, info = env.step(np.array([0.0, 1.0], np.float32))
        contacts.append(info["contact"])
    assert (sum(contacts) > 100) == (walls == "solid")
    assert contacts[-1] == (walls == "solid")
    assert any(contacts)
    with pytest.raises(ValueError, match="walls must be"):
        TeleopEnv(walls="glass")


def test_the_env_flies_the_vehicle_it_is_given():
    """``vehicle=``: a slower point mass gains 0.2 m/s a step at full stick, not 0.35."""
    env = TeleopEnv(world="hallway-1", method="C", vehicle="point-mass:a_max=20")
    env.reset(seed=0)
    obs, *_ = env.step(np.array([1.0, 0.0], np.float32))
    assert obs[2] == pytest.approx(0.2, abs=1e-6)
    obs, *_ = env.step(np.array([1.0, 0.0], np.float32))
    assert obs[2] == pytest.approx(0.4, abs=1e-6)
    with pytest.raises(ValueError, match="unknown vehicle 'jet'"):
        TeleopEnv(vehicle="jet")


def test_the_env_takes_the_filters_vehicle_options():
    """Teleop-v0 on a lag vehicle with a shaper: its controller carries the options, and
    a bad one is the controller's one-line ValueError."""
    import pytest

    from vsrc import Shaper
    from vsrc.envs.teleop import TeleopEnv

    env = TeleopEnv(vehicle="lag", controller_options={"shaper": Shaper(3.0),
                                                        "region_speed": "max"})  # fmt: skip
    assert env._controller.shaper == Shaper(3.0) and env._controller.region_speed == "max"
    env.reset(seed=0)
    env.step(np.array([1.0, 0.0], dtype=np.float32))
    with pytest.raises(ValueError, match="region_speed must be one of"):
        TeleopEnv(controller_options={"region_speed": "fast"})


def _one_target_world():
    """A 4 m x 3 m box whose only target holds the start: one step with any stick ends it."""
    from vsrc.sim.world import Target, World

    box = [[0, 0], [4, 0], [4, 3], [0, 3], [0, 0]]
    return World(name="one-target", description="", start=[2.0, 1.5], walls=[box],
                 exit=[[4, 0], [4, 3]], targets=[Target([2.0, 1.5], 0.5)])  # fmt: skip


@pytest.mark.parametrize("end", ["terminated", "truncated"])
def test_a_step_after_the_end_of_an_episode_raises_reset_needed(end):
    """Terminated or truncated, the next step is the same ResetNeededError (gymnasium's
    ResetNeeded, and a RuntimeError) saying to call reset(); after reset() the env steps again."""
    from vsrc.envs.teleop import ResetNeededError

    if end == "terminated":
        env = TeleopEnv(world=_one_target_world(), method="H")
    else:
        env = TeleopEnv(world="hallway-1", method="H", max_steps=3)
    stick = np.array([0.0, 0.1], np.float32)
    with pytest.raises(ResetNeededError, match=r"call reset\(\) before step\(\)"):
        env.step(stick)
    env.reset(seed=0)
    for _ in range(3):
        _, _, terminated, truncated, _ = env.step(stick)
        if terminated or truncated:
            break
    assert (terminated, truncated) == (end == "terminated", end == "truncated")
    for _ in range(2):  # and it stays refused
        with pytest.raises(ResetNeededError, match=rf"episode has ended \({end} .*call reset\(\)"):
            env.step(stick)
    assert issubclass(ResetNeededError, RuntimeError)
    assert issubclass(ResetNeededError, gym.error.ResetNeeded)
    env.reset(seed=0)
    env.step(stick)


def test_unknown_reset_options_are_an_error_naming_them():
    env = TeleopEnv(world="hallway-1")
    env.reset(seed=0, options=None)
    env.reset(seed=0, options={})
    message = r"unknown reset option\(s\) 'start', 'x' \(known options: none\)"
    with pytest.raises(ValueError, match=message):
        env.reset(seed=0, options={"x": 1, "start": (1.0, 2.0)})
    with pytest.raises(ValueError, match="reset options must be a dict or None"):
        env.reset(options=[("x", 1)])


@pytest.mark.parametrize("bad", [True, False, 0, -1, 2.5, 1e40, 10**40, "100", None, 1_000_001])
def test_max_steps_must_be_an_int_from_1_to_max_steps(bad):
    """A bool, a float, a huge or a non-positive number is one ValueError naming the bound."""
    from vsrc.envs.teleop import MAX_STEPS

    assert MAX_STEPS == 1_000_000
    with pytest.raises(ValueError, match=r"max_steps must be an integer from 1 to 1,000,000 "):
        TeleopEnv(world="hallway-1", max_steps=bad)


def test_max_steps_takes_numpy_integers_and_the_bound():
    from vsrc.envs.teleop import MAX_STEPS

    env = TeleopEnv(world="hallway-1", max_steps=np.int64(7))
    assert env.max_steps == 7 and type(env.max_steps) is int
    env = TeleopEnv(world="hallway-1", max_steps=MAX_STEPS)
    assert np.isfinite(env.observation_space.high).all()
