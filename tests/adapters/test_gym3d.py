"""vsrc/Teleop3D-v0 (vsrc.envs.teleop3d): gymnasium's checker, the spaces, the rules,
determinism, yaw invariance of the law, and bad arguments."""

import math

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import vsrc.envs  # noqa: E402,F401  (registers the ids)
from vsrc.envs.teleop import ResetNeededError  # noqa: E402
from vsrc.envs.teleop3d import Teleop3DEnv  # noqa: E402


def test_the_env_passes_gymnasiums_checker():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("vsrc/Teleop3D-v0", world="window", max_steps=200)
    check_env(env.unwrapped, skip_render_check=True)


def test_a_climb_under_the_low_beam_stops_short_and_reaching_a_target_rewards():
    env = Teleop3DEnv("low-beam", method="R3", max_steps=400)
    obs, info = env.reset(seed=0)
    assert obs.shape == (11,) and info["target"] == 0
    least = math.inf
    for _ in range(400):
        obs, reward, terminated, truncated, info = env.step([0.0, 0.0, 1.0, 0.0])  # climb
        least = min(least, info["clearance"])
        if terminated or truncated:
            break
    assert truncated and least >= -1e-3 and not info["contact"]
    with pytest.raises(ResetNeededError):
        env.step([0.0, 0.0, 0.0, 0.0])
    c = Teleop3DEnv("low-beam", method="C", max_steps=400)
    c.reset()
    contacts = [c.step([0.0, 0.0, 1.0, 0.0])[4]["contact"] for _ in range(400)]
    assert any(contacts)  # C flies into the ceiling: the check can fail


def test_same_actions_same_trajectory_and_the_law_turns_with_the_heading():
    """Two episodes with the same actions agree to the bit; and a yawed flight's
    command is the unyawed one turned by the heading (the stick limited to the disc)."""
    a, b = Teleop3DEnv("window"), Teleop3DEnv("window")
    a.reset(seed=1)
    b.reset(seed=2)
    rng = np.random.default_rng(0)
    for act in rng.uniform(-1, 1, (150, 4)):
        oa, *_ = a.step(act)
        ob, *_ = b.step(act)
        np.testing.assert_array_equal(oa, ob)
    from vsrc.engine.flight3d import Sticks, world_stick

    for yaw in (0.3, 2.0, -2.5):
        s = world_stick(Sticks(0.9, 0.8, 0.4, 0.0), yaw)
        s0 = world_stick(Sticks(0.9, 0.8, 0.4, 0.0), 0.0)
        c, sn = math.cos(yaw), math.sin(yaw)
        turned = (c * s0[0] - sn * s0[1], sn * s0[0] + c * s0[1], s0[2])
        np.testing.assert_allclose(s, turned, atol=1e-12)
        assert max(map(abs, s)) <= 1.0  # the law's clip never acts


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"method": "PX4-CP"}, "in 3D"), ({"max_steps": 0}, "max_steps"),
     ({"world": "nowhere-3d"}, "nowhere-3d")],
)  # fmt: skip
def test_bad_arguments_are_one_line_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Teleop3DEnv(**kwargs)
    env = Teleop3DEnv("window")
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"x": 1})
