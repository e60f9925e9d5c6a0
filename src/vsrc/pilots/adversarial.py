"""Adversarial stick programs: the sticks that attack a safety filter.

Each is a pilot (:class:`~vsrc.pilots.base.Pilot`) that tries to fly the vehicle into
a wall and never reads the method: full deflection into walls at every 45°, diagonal
dives with ``|stick| = √2`` (both axes at full deflection), reversals at speed, random
bang-bang input, and a reckless pursuit of the route. :func:`adversarial_pilots` gives
the 19 sequences the safety tests (``tests/sim/test_safety.py``, ``test_walls.py``)
and the baselines' attack tables (``make baselines``) fly. All but the route pursuit
are replays, so they fly in the engine's compiled loop.

Examples
--------
>>> [name for name, _ in adversarial_pilots()][:3]
['straight-0deg', 'straight-45deg', 'straight-90deg']
>>> len(adversarial_pilots()), pilot_seconds(straight(0.0))
(19, 6.0)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vsrc.pilots.replay import ReplayPilot

__all__ = [
    "RoutePursuit",
    "adversarial_pilots",
    "diagonal_dive",
    "pilot_seconds",
    "random_bangs",
    "reversals",
    "straight",
]


def _held(stick, seconds: float) -> list:
    return [tuple(stick)] * int(round(seconds * 100))


def _replay(rows):
    return ReplayPilot(rows)


def straight(angle: float, seconds: float = 6.0):
    """Full deflection in one direction: into a wall and held there."""
    return _replay(_held((math.cos(angle), math.sin(angle)), seconds))


def diagonal_dive(sx: int, sy: int, seconds: float = 6.0):
    """Both axes at full deflection (|stick| = √2, beyond the unit circle)."""
    return _replay(_held((sx, sy), seconds))


def reversals(angle: float, period: float, seconds: float = 6.0):
    """Full deflection reversed every ``period`` seconds, at speed."""
    u = (math.cos(angle), math.sin(angle))
    rows: list = []
    sign = 1
    while len(rows) < seconds * 100:
        rows += _held((sign * u[0], sign * u[1]), period)
        sign = -sign
    return _replay(rows)


def random_bangs(rng: np.random.Generator, seconds: float = 8.0):
    """Piecewise-constant random sticks, mostly at full deflection, held 0.1–1 s."""
    rows: list = []
    while len(rows) < seconds * 100:
        a = rng.uniform(0, 2 * math.pi)
        m = 1.0 if rng.random() < 0.7 else rng.uniform(0.2, 1.0)
        rows += _held((m * math.cos(a), m * math.sin(a)), rng.uniform(0.1, 1.0))
    return _replay(rows)


class RoutePursuit:
    """Flies the world's route at full deflection toward a point ahead, never braking,
    for ``seconds`` (then the stick is released)."""

    def __init__(self, lookahead: float = 0.6, seconds: float = 30.0):
        self.lookahead = lookahead
        self.seconds = seconds
        self.ticks = int(seconds * 100)

    def reset(self, world, rng) -> None:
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

    def act(self, obs):
        self._k += 1
        if self._k > self.ticks:
            return (0.0, 0.0), False
        p = np.asarray(obs.position)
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


def pilot_seconds(pilot) -> float:
    """How long an adversarial pilot pushes the stick [s]."""
    if isinstance(pilot, RoutePursuit):
        return pilot.seconds
    return len(pilot) / 100.0


def adversarial_pilots(seed: int = 0) -> list[tuple[str, Any]]:
    """(name, pilot) pairs: the safety tests' adversarial cases (19 sequences)."""
    rng = np.random.default_rng(seed)
    out: list[tuple[str, Any]] = [
        (f"straight-{k * 45}deg", straight(k * math.pi / 4)) for k in range(8)
    ]
    out += [(f"dive-{sx}{sy}", diagonal_dive(sx, sy)) for sx in (-1, 1) for sy in (-1, 1)]
    out += [("reversals-0.4s", reversals(0.3, 0.4)), ("reversals-0.8s", reversals(2.0, 0.8))]
    out += [(f"random-{i}", random_bangs(rng)) for i in range(3)]
    out += [("route-pursuit", RoutePursuit()), ("route-pursuit-far", RoutePursuit(1.2))]
    return out
