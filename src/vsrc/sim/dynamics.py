"""Point-robot dynamics of the simulated study (docs/method.md §6, paper §III-A)."""

from __future__ import annotations

import math

from vsrc.core.params import ROBOT_RADIUS

__all__ = ["DT", "ROBOT_RADIUS", "step_robot"]

DT: float = 0.01
"""Control and integration step [s] (100 Hz)."""


def step_robot(
    position: tuple[float, float],
    velocity: tuple[float, float],
    command: tuple[float, float],
    a_max: float,
    dt: float = DT,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Advance the point robot by one tick.

    The velocity moves toward the command by at most ``a_max·dt`` (the change is
    cut to that length, keeping its direction), then the position moves with the
    new velocity (semi-implicit Euler). Walls do not stop the robot.

    Parameters
    ----------
    position : (float, float)
        Position at the start of the tick [m].
    velocity : (float, float)
        Velocity at the start of the tick [m/s].
    command : (float, float)
        Commanded velocity ``V_d`` [m/s].
    a_max : float
        Maximum acceleration [m/s²].
    dt : float
        Step [s].

    Returns
    -------
    position, velocity : (float, float), (float, float)
        The state at the end of the tick [m], [m/s].

    Examples
    --------
    From rest toward 5 m/s with a_max = 35 m/s²: the speed grows by 0.35 m/s a tick.

    >>> p, v = step_robot((0.0, 0.0), (0.0, 0.0), (5.0, 0.0), 35.0)
    >>> tuple(round(c, 12) for c in v), tuple(round(c, 12) for c in p)
    ((0.35, 0.0), (0.0035, 0.0))
    """
    dvx = command[0] - velocity[0]
    dvy = command[1] - velocity[1]
    n = math.sqrt(dvx * dvx + dvy * dvy)
    limit = a_max * dt
    if n > limit:
        dvx *= limit / n
        dvy *= limit / n
    vx = velocity[0] + dvx
    vy = velocity[1] + dvy
    return (position[0] + vx * dt, position[1] + vy * dt), (vx, vy)
