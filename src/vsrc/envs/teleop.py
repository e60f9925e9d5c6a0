"""``vsrc/Teleop-v0``: fly a vsrc world through a rate-control law, as a Gymnasium env.

The agent is the operator: its action is the stick, the law (``method``) turns it
into a velocity command, and the simulator's physics and rules
(:class:`vsrc.engine.trial.Flight`: 100 Hz, ``step_robot``, the perfect map or the
simulated LIDAR) move the robot. One env step is one 10 ms tick.

Spaces
------
*Action*: ``Box(-1, 1, (2,), float32)``, the stick ``(x, y)`` in the world frame
(x right, y up), as in the simulator and the app.

*Observation*: a flat ``Box`` of float32:

====================  =====================================================  =====
index                 content                                                unit
====================  =====================================================  =====
0, 1                  position x, y (world frame; bounds: the world's box    m
                      plus the farthest the robot can fly in max_steps)
2, 3                  velocity vx, vy (bounds ±S_c·√2)                       m/s
4, 5                  vector from the robot to the current target's centre   m
                      (0, 0 after the last target)
6 … 6+beams−1         with ``sensor="lidar…"`` only: the LIDAR's range at    m
                      each beam (beam k at k·360°/beams from +x,
                      counter-clockwise), noise-free, capped at its range
====================  =====================================================  =====

The law itself sees what the simulator gives it (the perfect map, or the noisy,
dropped-beam LIDAR scans at the sensor's rate); the ranges in the observation are
the noise-free view from the current position.

Rules
-----
*Reaching a target*: at the start of a step, when the robot's centre is within the
current target's radius **and** its speed is below :data:`STOP_SPEED` (0.1 m/s), the
env presses the "reached" button for that tick (the simulator's rule: a press
inside the target), and the target counts as reached. The agent has no button.

*Reward* per step: ``d_before − d_after`` (the decrease of the distance [m] from the
robot's centre to the current target's centre over the step), ``+ TARGET_BONUS``
(10) when a target is reached, ``− CONTACT_PENALTY`` (1) when the robot is in
contact with a wall after the step (the simulator's contact rule: with solid walls,
the default, its centre within ``R − 1 mm + 1e-9 m`` of a wall, touching; with ghost
walls, closer than ``R − 1 mm``).

*Termination*: the last target is reached. *Truncation*: ``max_steps`` steps
(default 3000 = 30 s; an ``int`` from 1 to :data:`MAX_STEPS`). A step after either,
or before the first ``reset()``, raises :class:`ResetNeededError`: call ``reset()``.
``reset()`` takes no ``options`` (:data:`RESET_OPTIONS` is empty): an unknown option
is a ``ValueError`` naming it.

*info*: ``contact`` (bool), ``clearance`` [m] (distance to the nearest wall minus
the robot radius), ``target`` (index of the current target), ``status`` (the
controller's status of the last tick: ``"ok"``, ``"stale-data"``, …), ``t`` [s].

Determinism: ``reset(seed=s)`` seeds the LIDAR's noise; the same seed and actions
give the same trajectory.
"""

from __future__ import annotations

import math
import numbers
import os

import numpy as np

from vsrc.adapters import require
from vsrc.core.controller import ALL_METHODS, make_controller
from vsrc.core.params import Params
from vsrc.engine.trial import Flight
from vsrc.sim.contact import SOLID_CONTACT
from vsrc.sim.dynamics import check_walls
from vsrc.sim.geometry import CONTACT_TOLERANCE, distance_to_segments, segments
from vsrc.sim.lidar import Lidar, LidarParams, parse_sensor_spec
from vsrc.sim.plants import make_vehicle
from vsrc.sim.sensors import sample_walls
from vsrc.sim.world import World, load_world

gym = require("gymnasium", "gym", "vsrc/Teleop-v0")
spaces = require("gymnasium.spaces", "gym", "vsrc/Teleop-v0")

__all__ = [
    "CONTACT_PENALTY",
    "MAX_STEPS",
    "RESET_OPTIONS",
    "STOP_SPEED",
    "TARGET_BONUS",
    "ResetNeededError",
    "TeleopEnv",
]

STOP_SPEED = 0.1
"""Speed [m/s] below which a robot inside the current target has reached it."""

TARGET_BONUS = 10.0
"""Reward for each target reached."""

CONTACT_PENALTY = 1.0
"""Reward subtracted for each step that ends in contact with a wall."""

MAX_STEPS = 1_000_000
"""Largest ``max_steps``: 10⁶ steps of 10 ms, 10,000 s (2.8 h) of flight in one episode;
the trial's log keeps a row per step (about 200 MB at this length)."""

RESET_OPTIONS: tuple[str, ...] = ()
"""The ``options`` keys :meth:`TeleopEnv.reset` knows: none."""


def check_reset_options(options) -> None:
    """``reset()``'s ``options``: None or a dict of :data:`RESET_OPTIONS` keys (there are
    none); anything else is a ``ValueError`` naming it."""
    if options is None:
        return
    if not isinstance(options, dict):
        raise ValueError(f"reset options must be a dict or None, got {options!r}")
    unknown = sorted(str(k) for k in options if k not in RESET_OPTIONS)
    if unknown:
        raise ValueError(
            f"unknown reset option(s) {', '.join(map(repr, unknown))} "
            f"(known options: {', '.join(RESET_OPTIONS) or 'none'})"
        )


class ResetNeededError(gym.error.ResetNeeded, RuntimeError):
    """``step()`` before the first ``reset()``, or after the episode ended (terminated or
    truncated): call ``reset()``. Gymnasium's ``ResetNeeded``, and a ``RuntimeError``."""


class TeleopEnv(gym.Env):
    """Teleoperation of a vsrc world under a rate-control law (module docstring).

    Parameters
    ----------
    world : str, path or World
        A built-in world name (``"hallway-1"`` … ``"hallway-4"``) or a world TOML path.
    method : str
        Any :data:`vsrc.core.controller.ALL_METHODS` method.
    sensor : str
        ``"map"`` (the perfect map) or ``"lidar"`` / ``"lidar:beams=…,range=…,…"``.
    params : Params, optional
        Law and robot parameters.
    max_steps : int
        Truncation after this many 10 ms steps, from 1 to :data:`MAX_STEPS` (a ``bool``
        is not a number of steps).
    render_mode : {None, "rgb_array", "human"}
    size : (int, int)
        Frame size [px] for rendering.
    walls : {"solid", "ghost"}
        Solid walls (default) stop the robot; ghost walls let it pass
        (:class:`~vsrc.engine.trial.Flight`).
    vehicle : str or Plant
        The vehicle flown (:func:`~vsrc.sim.plants.make_vehicle`): ``"point-mass"``
        (the default, the paper's) or another spec or plant; reset with every episode.
    controller_options : dict, optional
        The law's vehicle options (``shaper``, ``region_speed``; docs/vehicles.md), as
        :class:`~vsrc.RateController` takes them.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 100}

    def __init__(
        self,
        world: str | os.PathLike | World = "hallway-1",
        method: str = "R3",
        sensor: str = "map",
        params: Params | None = None,
        max_steps: int = 3000,
        render_mode: str | None = None,
        size: tuple[int, int] = (1280, 720),
        walls: str = "solid",
        vehicle="point-mass",
        controller_options: dict | None = None,
    ):
        self.walls = check_walls(walls)
        options = dict(controller_options or {})
        self.vehicle = make_vehicle(vehicle)  # ValueError naming a bad spec
        if method not in ALL_METHODS:
            raise ValueError(f"method must be one of {', '.join(ALL_METHODS)}, got {method!r}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(
                f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}"
            )
        if (
            isinstance(max_steps, bool)
            or not isinstance(max_steps, numbers.Integral)
            or not 1 <= max_steps <= MAX_STEPS
        ):
            raise ValueError(
                f"max_steps must be an integer from 1 to {MAX_STEPS:,} (10 ms steps), "
                f"got {max_steps!r}"
            )
        max_steps = int(max_steps)
        self.world = world if isinstance(world, World) else load_world(world)
        self.method = method
        self.params = Params() if params is None else params
        self.sensor: LidarParams | None = parse_sensor_spec(sensor)
        self.max_steps = max_steps
        self.render_mode = render_mode
        self.size = (int(size[0]), int(size[1]))
        if self.sensor is None:
            self._controller = make_controller(
                method, self.params, sample_walls(self.world), **options
            )
            self._ranges_lidar = None
        else:
            self._controller = make_controller(
                method, self.params, max_data_age=3.0 / self.sensor.rate, **options
            )
            self._ranges_lidar = Lidar(self.world, self.sensor)
        n_beams = 0 if self.sensor is None else self.sensor.beams
        # Finite bounds: the law never commands more than S_c·|P| <= S_c·√2, so in
        # max_steps ticks the robot stays within that reach of the world's box.
        vmax = self.params.S_c * math.sqrt(2.0)
        pts = np.concatenate([np.asarray(w, float) for w in self.world.walls]
                             + [np.asarray([self.world.start], float)])  # fmt: skip
        reach = vmax * max_steps * 0.01 + 1.0
        lo, hi = pts.min(axis=0) - reach, pts.max(axis=0) + reach
        span = float(np.max(hi - lo))
        low = np.array([lo[0], lo[1], -vmax, -vmax, -span, -span], np.float32)
        high = np.array([hi[0], hi[1], vmax, vmax, span, span], np.float32)
        if n_beams:
            low = np.concatenate([low, np.zeros(n_beams, np.float32)])
            high = np.concatenate([high, np.full(n_beams, self.sensor.range, np.float32)])
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self._segs = segments(self.world)
        self._centers = np.array([t.center for t in self.world.targets], dtype=np.float64)
        self._radii = [t.radius for t in self.world.targets]
        self.flight: Flight | None = None
        self._ended: str | None = None  # "terminated" or "truncated" once the episode ends
        self._renderer = None
        self._surface = None
        self._window = None
        self._clock = None

    # --- gymnasium API ---------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode at the world's start, at rest; ``seed`` seeds the LIDAR's noise.

        ``options`` must be None or a dict of :data:`RESET_OPTIONS` keys (there are none):
        an unknown key is a ``ValueError`` naming it.
        """
        check_reset_options(options)
        super().reset(seed=seed)
        self._controller.reset()
        sensor_rng = np.random.default_rng(int(self.np_random.integers(2**63)))
        self.flight = Flight(
            self.world, self.method, self.params, self._controller,
            sensor=self.sensor, rng=sensor_rng, walls=self.walls, vehicle=self.vehicle,
        )  # fmt: skip
        self.steps = 0
        self._ended = None
        self._last_stick = (0.0, 0.0)
        self._distance = self._target_distance()
        obs, info = self._observation(), self._info()
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action):
        """One 10 ms tick with the stick ``action``; :class:`ResetNeededError` before the
        first ``reset()`` or after the episode ended (terminated or truncated)."""
        if self.flight is None:
            raise ResetNeededError("call reset() before step()")
        if self._ended is not None:
            raise ResetNeededError(
                f"the episode has ended ({self._ended} after {self.steps} steps): "
                "call reset() before step()"
            )
        f = self.flight
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(2), -1.0, 1.0)
        stick = self._last_stick = (float(a[0]), float(a[1]))
        target = f.target
        press = self._stopped_in_target()
        f.tick(stick, press)
        self.steps += 1
        reached = f.target > target
        reward = self._distance - self._distance_to(target)
        if reached:
            reward += TARGET_BONUS
        self._distance = self._target_distance()
        info = self._info()
        if info["contact"]:
            reward -= CONTACT_PENALTY
        terminated = bool(f.completed)
        truncated = bool(not terminated and self.steps >= self.max_steps)
        if terminated or truncated:
            self._ended = "terminated" if terminated else "truncated"
        if self.render_mode == "human":
            self.render()
        return self._observation(), float(reward), terminated, truncated, info

    def render(self):
        if self.render_mode is None or self.flight is None:
            return None
        pg = self._pygame()
        if self._renderer is None:
            from vsrc.app.render import Renderer, Text

            if self.render_mode == "human":
                self._window = pg.display.set_mode(self.size)
                pg.display.set_caption(f"vsrc/Teleop-v0: {self.world.name}, {self.method}")
                self._clock = pg.time.Clock()
            self._surface = pg.Surface(self.size)
            self._renderer = Renderer(self.size, self.world, self.params, Text())
        title = f"{self.world.name} · {self.method} · t = {self.flight.k * 0.01:.2f} s"
        from vsrc.app.inputs import InputState

        state = InputState(stick=self._last_stick)
        self._renderer.draw(self._surface, self.flight, state, hud=True, overlay=True, title=title)
        if self.render_mode == "human":
            pg.event.pump()
            self._window.blit(self._surface, (0, 0))
            pg.display.flip()
            self._clock.tick(self.metadata["render_fps"])
            return None
        return np.ascontiguousarray(pg.surfarray.array3d(self._surface).transpose(1, 0, 2))

    def close(self):
        if self._renderer is not None:
            pg = self._pygame()
            if self._window is not None:
                pg.display.quit()
            self._renderer = self._surface = self._window = None

    # --- helpers ---------------------------------------------------------------------------

    @staticmethod
    def _pygame():
        from vsrc.app.inputs import require_pygame

        pg = require_pygame()
        if not pg.get_init():
            pg.init()
        return pg

    def _distance_to(self, target: int) -> float:
        if target >= len(self._centers):
            return 0.0
        c = self._centers[target]
        p = self.flight.position
        return math.hypot(p[0] - c[0], p[1] - c[1])

    def _target_distance(self) -> float:
        return self._distance_to(self.flight.target)

    def _stopped_in_target(self) -> bool:
        f = self.flight
        if f.target >= len(self._centers):
            return False
        v = f.velocity
        return (
            self._distance_to(f.target) <= self._radii[f.target]
            and math.hypot(v[0], v[1]) < STOP_SPEED
        )

    def _observation(self) -> np.ndarray:
        f = self.flight
        p, v = f.position, f.velocity
        if f.target < len(self._centers):
            c = self._centers[f.target]
            d = (c[0] - p[0], c[1] - p[1])
        else:
            d = (0.0, 0.0)
        head = np.array([p[0], p[1], v[0], v[1], d[0], d[1]], dtype=np.float32)
        if self._ranges_lidar is None:
            return head
        r = self._ranges_lidar.ranges(p)
        r = np.minimum(np.where(np.isfinite(r), r, self.sensor.range), self.sensor.range)
        return np.concatenate([head, r.astype(np.float32)])

    def _info(self) -> dict:
        f = self.flight
        d = float(distance_to_segments(np.array([f.position]), self._segs)[0])
        return {
            "contact": bool(
                d <= self.params.robot_radius - CONTACT_TOLERANCE + SOLID_CONTACT
                if self.walls == "solid"
                else d < self.params.robot_radius - CONTACT_TOLERANCE
            ),
            "clearance": d - self.params.robot_radius,
            "target": int(f.target),
            "status": f.status,  # the controller's status (str, or its str-valued enum)
            "t": f.k * 0.01,
        }
