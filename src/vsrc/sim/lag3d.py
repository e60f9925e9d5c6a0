"""The ``lag`` vehicle in 3D: :mod:`vsrc.sim.lag`'s model with vectors in ℝ³.

Each tick of ``dt`` under the command ``c``: the command given ``round(delay/dt)`` ticks
ago; the acceleration asked for ``(c_d − v)/max(τ, dt)``; the jerk limit (the change of
acceleration cut to ``j_max·dt``, direction kept); the acceleration limit (cut to
``a_max``); ``v ← v + a·dt``, ``p ← p + v·dt``. The same steps in the same order as the
2D kernel, so with every z 0 it flies as the 2D ``lag`` (tested to 1e-12). Plain Python
(a 3D flight is stepped in Python: :mod:`vsrc.engine.flight3d`).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from vsrc.sim.lag import LagParams

__all__ = ["Lag3D"]


class Lag3D:
    """A ``lag`` vehicle in space (module notes).

    Parameters
    ----------
    params : LagParams, optional
        τ, delay, ``a_max``, ``j_max`` (the 2D vehicle's; defaults 0.15 s, 0.05 s,
        9.8 m/s², 40 m/s³).
    """

    name = "lag"

    def __init__(self, params: LagParams | None = None):
        self.params = LagParams() if params is None else params
        self.position = np.zeros(3)
        self.velocity = np.zeros(3)
        self.acceleration = np.zeros(3)
        self._line: deque = deque()
        self._dt: float | None = None

    def reset(self, position, velocity) -> None:
        """Steady flight at ``velocity`` from ``position``: no acceleration, the delay
        line full of that velocity."""
        self.position = np.array(position, dtype=np.float64)
        self.velocity = np.array(velocity, dtype=np.float64)
        self.acceleration = np.zeros(3)
        self._line.clear()
        self._dt = None

    def correct(self, position, velocity) -> None:
        """Solid surfaces moved the vehicle: its position and velocity are set; the
        delay line and the acceleration stay (as the 2D plants' ``correct_twin``)."""
        self.position = np.array(position, dtype=np.float64)
        self.velocity = np.array(velocity, dtype=np.float64)

    def step(self, command, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """One tick of ``dt`` [s] under ``command`` [m/s]: the new position and velocity."""
        p = self.params
        n = int(round(p.delay / dt))
        if self._dt != dt:  # the line holds n + 1 commands: fill it with the steady one
            self._line = deque([self.velocity.copy()] * (n + 1), maxlen=n + 1)
            self._dt = dt
        self._line.append(np.array(command, dtype=np.float64))
        delayed = self._line[0]
        tau = max(p.tau, dt)
        want = (delayed - self.velocity) / tau
        jerk = want - self.acceleration
        jn = math.sqrt(float(jerk @ jerk))
        limit = p.j_max * dt
        if jn > limit:
            jerk = jerk * (limit / jn)
        a = self.acceleration + jerk
        an = math.sqrt(float(a @ a))
        if an > p.a_max:
            a = a * (p.a_max / an)
        self.acceleration = a
        self.velocity = self.velocity + a * dt
        self.position = self.position + self.velocity * dt
        return self.position, self.velocity
