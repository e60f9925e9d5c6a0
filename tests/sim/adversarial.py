"""Adversarial stick sequences for the safety tests (issue: R1–R3 never make contact).

Each pilot is deterministic given its rng; none reads the method.
"""

from __future__ import annotations

import math

import numpy as np

from vsrc.pilots import ReplayPilot
from vsrc.sim.trial import Observation
from vsrc.sim.world import World


def held(stick, seconds: float) -> list:
    return [tuple(stick)] * int(round(seconds * 100))


def straight(angle: float, seconds: float = 6.0) -> ReplayPilot:
    """Full deflection in one direction: into a wall and held there."""
    return ReplayPilot(held((math.cos(angle), math.sin(angle)), seconds))


def diagonal_dive(sx: int, sy: int, seconds: float = 6.0) -> ReplayPilot:
    """Both axes at full deflection (|stick| = √2, beyond the unit circle)."""
    return ReplayPilot(held((sx, sy), seconds))


def reversals(angle: float, period: float, seconds: float = 6.0) -> ReplayPilot:
    """Full deflection reversed every ``period`` seconds, at speed."""
    u = (math.cos(angle), math.sin(angle))
    rows = []
    sign = 1
    while len(rows) < seconds * 100:
        rows += held((sign * u[0], sign * u[1]), period)
        sign = -sign
    return ReplayPilot(rows)


def random_bangs(rng: np.random.Generator, seconds: float = 8.0) -> ReplayPilot:
    """Piecewise-constant random sticks, mostly at full deflection, held 0.1–1 s."""
    rows = []
    while len(rows) < seconds * 100:
        a = rng.uniform(0, 2 * math.pi)
        m = 1.0 if rng.random() < 0.7 else rng.uniform(0.2, 1.0)
        rows += held((m * math.cos(a), m * math.sin(a)), rng.uniform(0.1, 1.0))
    return ReplayPilot(rows)


class RoutePursuit:
    """Flies the world's route at full deflection toward a point ahead, never braking.

    It carries the robot into the hallway at speed and so into its corners, the
    convex and concave ones, the way a reckless operator would.
    """

    def __init__(self, lookahead: float = 0.6, seconds: float = 30.0):
        self.lookahead = lookahead
        self.ticks = int(seconds * 100)

    def reset(self, world: World, rng) -> None:
        route = world.route
        seg = np.diff(route, axis=0)
        self._route = route
        self._cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
        self._s = 0.0
        self._k = 0

    def _point_at(self, s: float) -> np.ndarray:
        s = min(s, self._cum[-1])
        i = min(int(np.searchsorted(self._cum, s, side="right")) - 1, len(self._route) - 2)
        f = (s - self._cum[i]) / max(self._cum[i + 1] - self._cum[i], 1e-12)
        return self._route[i] + f * (self._route[i + 1] - self._route[i])

    def act(self, obs: Observation):
        self._k += 1
        if self._k > self.ticks:
            return (0.0, 0.0), False
        p = np.asarray(obs.position)
        # Advance the route parameter to the nearest point ahead of the robot.
        for _ in range(50):
            if np.linalg.norm(self._point_at(self._s + 0.05) - p) < np.linalg.norm(
                self._point_at(self._s) - p
            ):
                self._s += 0.05
            else:
                break
        goal = self._point_at(self._s + self.lookahead)
        d = goal - p
        n = float(np.hypot(*d))
        if n < 1e-9:
            return (0.0, 0.0), False
        return (float(d[0] / n), float(d[1] / n)), False


def adversarial_pilots(seed: int = 0):
    """(name, pilot) pairs covering the issue's adversarial cases."""
    rng = np.random.default_rng(seed)
    out = [(f"straight-{k * 45}deg", straight(k * math.pi / 4)) for k in range(8)]
    out += [(f"dive-{sx}{sy}", diagonal_dive(sx, sy)) for sx in (-1, 1) for sy in (-1, 1)]
    out += [("reversals-0.4s", reversals(0.3, 0.4)), ("reversals-0.8s", reversals(2.0, 0.8))]
    out += [(f"random-{i}", random_bangs(rng)) for i in range(3)]
    out += [("route-pursuit", RoutePursuit()), ("route-pursuit-far", RoutePursuit(1.2))]
    return out
