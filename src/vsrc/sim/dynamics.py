"""Point-robot dynamics of the simulated study (docs/method.md §6, paper §III-A)."""

from __future__ import annotations

import math

from vsrc.core.params import ROBOT_RADIUS

__all__ = ["DT", "ROBOT_RADIUS", "WALLS", "check_walls", "step_robot"]

WALLS: tuple[str, ...] = ("solid", "ghost")
"""The wall models: ``"solid"`` (default) stops the robot disk at the walls,
``"ghost"`` lets it pass through them (the simulator before solid walls)."""


def check_walls(walls: object) -> str:
    """Return ``walls`` if it is a wall model of :data:`WALLS`, else raise ValueError."""
    if not isinstance(walls, str) or walls not in WALLS:
        raise ValueError(f"walls must be 'solid' or 'ghost', got {walls!r}")
    return walls


DT: float = 0.01
"""Control and integration step [s] (100 Hz)."""


def step_robot(
    position: tuple[float, float],
    velocity: tuple[float, float],
    command: tuple[float, float],
    a_max: float,
    dt: float = DT,
    *,
    segs=None,
    r_s: float = 0.0,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Advance the point robot by one tick.

    The velocity moves toward the command by at most ``a_max·dt`` (the change is
    cut to that length, keeping its direction), then the position moves with the
    new velocity (semi-implicit Euler). Without ``segs`` (ghost walls) walls do not
    stop the robot. With ``segs`` (solid walls) the move is swept against them and the
    centre kept at distance ``>= r_s`` from every segment, sliding along the walls it
    touches (:func:`vsrc.sim.fastloop.solid_move` states the rule; docs/method.md §6).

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
    segs : ndarray, shape (S, 4), optional
        Solid wall segments ``[ax, ay, bx, by]`` [m] (float64, C-contiguous).
    r_s : float
        The closest the centre may come to a solid wall [m]
        (``R − CONTACT_TOLERANCE`` in a trial).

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
    if segs is not None:
        from vsrc.sim.fastloop import solid_move

        x, y, vx, vy = solid_move(position[0], position[1], vx, vy, dt, segs, r_s)
        return (x, y), (vx, vy)
    return (position[0] + vx * dt, position[1] + vy * dt), (vx, vy)
