"""``vsrc/Teleop3D-v0``: fly a 3D vsrc world through a rate-control law, as a Gymnasium env.

The 3D form of ``vsrc/Teleop-v0`` (:mod:`vsrc.envs.teleop`; the same rules, in space):
the agent is the operator, its action the mode-2 sticks, the law in 3D
(``RateController(..., dims=3)``) turns them into a velocity command, and
:class:`vsrc.engine.flight3d.Flight3D` (the paper's point mass in space, 100 Hz, the
perfect 3D map) moves the robot. One env step is one 10 ms tick.

Spaces
------
*Action*: ``Box(-1, 1, (4,), float32)``: forward, right (the body frame: the robot's
heading), climb (up positive) and yaw (counter-clockwise positive, a full stick
:data:`~vsrc.engine.flight3d.MAX_YAW_RATE3`). The horizontal part is limited to the
unit disc before it is turned by the heading (Flight3D's notes).

*Observation*: a flat ``Box`` of float32:

======  ==========================================================  =====
index   content                                                     unit
======  ==========================================================  =====
0–2     position x, y, z (world frame, z up; bounds: the world's    m
        box grown by the farthest the robot can fly in max_steps)
3–5     velocity (bounds ±S_c·√2 horizontally, ±S_c vertically)     m/s
6       heading (−π, π], from +x counter-clockwise                  rad
7–9     vector from the robot to the current target's centre        m
        (0 after the last target)
10      clearance: distance to the nearest surface less R           m
======  ==========================================================  =====

Rules
-----
*Reaching a target*: at the start of a step, when the centre is inside the current
target's sphere and the speed is below :data:`STOP_SPEED` (0.1 m/s), the env presses the
button for that tick. *Reward* per step: the decrease of the distance to the current
target's centre, ``+ TARGET_BONUS`` (10) for a target reached, ``− CONTACT_PENALTY`` (1)
for a step that ends in contact (the centre closer than ``R − 1 mm`` to a surface: the
surfaces do not stop the robot in 3D). *Termination*: the last target reached.
*Truncation*: ``max_steps`` (default 3000). A step after either, or before the first
``reset()``, raises :class:`~vsrc.envs.teleop.ResetNeededError`. ``reset()`` takes no
options. *info*: ``contact``, ``clearance``, ``target``, ``status``, ``t``. The law and
the physics are deterministic; ``seed`` is accepted for the API.
"""

from __future__ import annotations

import math
import numbers
import os

import numpy as np

from vsrc.adapters import require
from vsrc.core.params import Params
from vsrc.engine.flight3d import CONTACT_TOLERANCE, Flight3D, Sticks
from vsrc.envs.teleop import (
    CONTACT_PENALTY,
    MAX_STEPS,
    STOP_SPEED,
    TARGET_BONUS,
    ResetNeededError,
    check_reset_options,
)

gym = require("gymnasium", "gym", "vsrc/Teleop3D-v0")
spaces = require("gymnasium.spaces", "gym", "vsrc/Teleop3D-v0")

__all__ = ["METHODS3", "Teleop3DEnv"]

METHODS3 = ("C", "H", "R1", "R2", "R3", "R1-RL", "R2-RL", "R3-RL")
"""The laws this environment flies (the baselines' 3D forms fly in ``Flight3D``; here the
action space is the laws' stick)."""


class Teleop3DEnv(gym.Env):
    """Teleoperation of a 3D vsrc world under a rate-control law (module docstring).

    Parameters
    ----------
    world : str, path or World3D
        A built-in 3D world (``"window"``, ``"hallway-1-3d"``, …), a schema-2 TOML
        path, or a 2D world (lifted: walls without end, the robot at 1 m).
    method : str
        One of :data:`METHODS3`.
    params : Params, optional
    max_steps : int
        Truncation after this many 10 ms steps, from 1 to :data:`MAX_STEPS`.
    controller_options : dict, optional
        The law's options, as ``RateController(..., dims=3)`` takes them.
    """

    metadata = {"render_modes": [], "render_fps": 100}

    def __init__(self, world="window", method: str = "R3", params: Params | None = None,
                 max_steps: int = 3000, controller_options: dict | None = None):  # fmt: skip
        from vsrc.sim.world3d import World3D, load_world3d

        if method not in METHODS3:
            raise ValueError(f"method must be one of {', '.join(METHODS3)} in 3D, got {method!r}")
        if (isinstance(max_steps, bool) or not isinstance(max_steps, numbers.Integral)
                or not 1 <= max_steps <= MAX_STEPS):  # fmt: skip
            raise ValueError(
                f"max_steps must be an integer from 1 to {MAX_STEPS:,} (10 ms steps), "
                f"got {max_steps!r}"
            )
        if not isinstance(world, World3D):
            world = load_world3d(os.fspath(world) if isinstance(world, os.PathLike) else world)
        self.world = world
        self.method = method
        self.params = Params() if params is None else params
        self.max_steps = int(max_steps)
        self.controller_options = dict(controller_options or {})
        # the options are checked now (a ValueError naming them), not at the first reset
        Flight3D(world, method, self.params, controller_options=self.controller_options)
        vmax = self.params.S_c * math.sqrt(2.0)
        reach = vmax * self.max_steps * 0.01 + 1.0
        lo, hi = self._box()
        lo, hi = lo - reach, hi + reach
        span = float(np.max(hi - lo))
        low = np.array([*lo, -vmax, -vmax, -self.params.S_c, -math.pi, -span, -span, -span,
                        -span], np.float32)  # fmt: skip
        high = np.array([*hi, vmax, vmax, self.params.S_c, math.pi, span, span, span, span],
                        np.float32)  # fmt: skip
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (4,), dtype=np.float32)
        self.flight: Flight3D | None = None
        self._ended: str | None = None

    def _box(self) -> tuple[np.ndarray, np.ndarray]:
        """The world's extent [m]: its start, targets, walls' ends and boxes' centres."""
        w = self.world
        pts = [np.asarray(w.start, float)] + [np.asarray(t.center, float) for t in w.targets]
        for wall in w.walls:
            for x, y in np.asarray(wall.points, float):
                pts.append(np.array([x, y, w.start[2]]))
        for box in w.boxes:
            pts.append(np.asarray(box.center, float))
        arr = np.array(pts)
        return arr.min(axis=0), arr.max(axis=0)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode at the world's start, at rest, heading +x."""
        check_reset_options(options)
        super().reset(seed=seed)
        self.flight = Flight3D(self.world, self.method, self.params,
                               controller_options=self.controller_options)  # fmt: skip
        self.steps = 0
        self._ended = None
        self._distance = self._target_distance()
        return self._observation(), self._info()

    def step(self, action):
        """One 10 ms tick with the sticks ``action``."""
        if self.flight is None:
            raise ResetNeededError("call reset() before step()")
        if self._ended is not None:
            raise ResetNeededError(
                f"the episode has ended ({self._ended} after {self.steps} steps): "
                "call reset() before step()"
            )
        f = self.flight
        a = np.clip(np.nan_to_num(np.asarray(action, dtype=np.float64).reshape(4)), -1.0, 1.0)
        target = f.target
        press = self._stopped_in_target()
        f.tick(Sticks(*a.tolist()), press)
        self.steps += 1
        reward = self._distance - self._distance_to(target)
        if f.target > target:
            reward += TARGET_BONUS
        self._distance = self._target_distance()
        info = self._info()
        if info["contact"]:
            reward -= CONTACT_PENALTY
        terminated = bool(f.completed)
        truncated = bool(not terminated and self.steps >= self.max_steps)
        if terminated or truncated:
            self._ended = "terminated" if terminated else "truncated"
        return self._observation(), float(reward), terminated, truncated, info

    def _distance_to(self, target: int) -> float:
        if target >= len(self.world.targets):
            return 0.0
        return float(np.linalg.norm(self.world.targets[target].center - self.flight.position))

    def _target_distance(self) -> float:
        return self._distance_to(self.flight.target)

    def _stopped_in_target(self) -> bool:
        f = self.flight
        if f.target >= len(self.world.targets):
            return False
        return (self._distance_to(f.target) <= self.world.targets[f.target].radius
                and float(np.linalg.norm(f.velocity)) < STOP_SPEED)  # fmt: skip

    def _observation(self) -> np.ndarray:
        f = self.flight
        if f.target < len(self.world.targets):
            d = self.world.targets[f.target].center - f.position
        else:
            d = np.zeros(3)
        return np.array([*f.position, *f.velocity, f.yaw, *d, f.clearance], dtype=np.float32)

    def _info(self) -> dict:
        f = self.flight
        return {
            "contact": bool(f.clearance < -CONTACT_TOLERANCE),
            "clearance": float(f.clearance),
            "target": int(f.target),
            "status": f.status,
            "t": f.k * 0.01,
        }
