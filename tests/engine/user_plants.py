"""Vehicles written the way a user writes one: plain classes with reset and step, no
compiled twin. Importable by path (``tests.engine.user_plants:FirstOrderLag``) for the
command-line tests."""

from __future__ import annotations

import numpy as np


class FirstOrderLag:
    """Velocity follows the command through a first-order lag of ``tau`` seconds,
    integrated exactly over the tick (so the position is not ``p + v·dt``: the
    contact rule's general path)."""

    def __init__(self, tau: float = 0.15):
        self.tau = tau
        self.resets = 0
        self.p = np.zeros(2)
        self.v = np.zeros(2)

    def reset(self, position, velocity) -> None:
        self.resets += 1
        self.p = np.array(position, dtype=float)
        self.v = np.array(velocity, dtype=float)

    def step(self, command, dt):
        a = np.exp(-dt / self.tau)
        c = np.asarray(command, dtype=float)
        v0 = self.v
        self.v = c + (v0 - c) * a
        # the exact integral of the velocity over the tick
        self.p = self.p + c * dt + (v0 - c) * self.tau * (1.0 - a)
        return self.p.copy(), self.v.copy()


class EulerPointMass:
    """The paper's point mass written out in Python, without a compiled twin: it must
    fly exactly as the built-in one (the contact rule's Euler path)."""

    def __init__(self, a_max: float = 35.0):
        self.a_max = a_max
        self.p = (0.0, 0.0)
        self.v = (0.0, 0.0)

    def reset(self, position, velocity) -> None:
        self.p = (float(position[0]), float(position[1]))
        self.v = (float(velocity[0]), float(velocity[1]))

    def step(self, command, dt):
        import math

        dvx = float(command[0]) - self.v[0]
        dvy = float(command[1]) - self.v[1]
        n = math.sqrt(dvx * dvx + dvy * dvy)
        limit = self.a_max * dt
        if n > limit:
            dvx *= limit / n
            dvy *= limit / n
        vx = self.v[0] + dvx
        vy = self.v[1] + dvy
        self.v = (vx, vy)
        self.p = (self.p[0] + vx * dt, self.p[1] + vy * dt)
        return np.array(self.p), np.array(self.v)


class Broken:
    """A vehicle whose step returns NaN: the trial must stop with one clear line."""

    def reset(self, position, velocity) -> None:
        pass

    def step(self, command, dt):
        return np.array([np.nan, 0.0]), np.zeros(2)
