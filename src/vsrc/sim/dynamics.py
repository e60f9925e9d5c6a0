"""The simulator's clock and wall models, and the paper's point mass in one call
(docs/method.md §6, paper §III-A). Vehicles are :mod:`vsrc.sim.plants`."""

from __future__ import annotations

import math

from vsrc.core.params import ROBOT_RADIUS
from vsrc.sim.contact import solid_move
from vsrc.sim.plants import point_mass_step

__all__ = ["DT", "MAX_YAW_RATE3", "ROBOT_RADIUS", "WALLS", "check_walls", "step_robot"]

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

MAX_YAW_RATE3: float = math.radians(90.0)
"""The 3D vehicle's yaw rate at full yaw stick [rad/s] (a gentle default for a
simulated pilot; :class:`vsrc.engine.flight3d.Flight3D`'s ``max_yaw_rate``)."""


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
    """Advance the paper's point mass by one tick (:class:`vsrc.sim.plants.PointMass`'s
    step, with the walls' contact rule).

    The velocity moves toward the command by at most ``a_max·dt`` (the change is
    cut to that length, keeping its direction), then the position moves with the
    new velocity (semi-implicit Euler). Without ``segs`` (ghost walls) walls do not
    stop the robot. With ``segs`` (solid walls) the move is swept against them and the
    centre kept at distance ``>= r_s`` from every segment, sliding along the walls it
    touches (:func:`vsrc.sim.contact.solid_move` states the rule; docs/method.md §6).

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
    x, y = float(position[0]), float(position[1])
    px, py, vx, vy = point_mass_step(
        float(a_max), x, y, float(velocity[0]), float(velocity[1]), float(command[0]),
        float(command[1]), float(dt),
    )  # fmt: skip
    if segs is not None:
        px, py, vx, vy = solid_move(x, y, vx, vy, float(dt), segs, float(r_s))
    return (px, py), (vx, vy)
