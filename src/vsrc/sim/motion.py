"""The steps every compiled vehicle shares (:mod:`vsrc.sim.lag`,
:mod:`vsrc.sim.multicopter`, :mod:`vsrc.sim.plants`): the first four slots of a
compiled vehicle's state are its position and velocity, ``px, py, vx, vy``."""

from __future__ import annotations

from numba import njit

__all__ = ["integrate", "set_motion"]


@njit(cache=True)
def set_motion(state, px, py, vx, vy):
    """Write the position [m] and velocity [m/s] into ``state[:4]``."""
    state[0] = px
    state[1] = py
    state[2] = vx
    state[3] = vy


@njit(cache=True)
def integrate(state, ax, ay, dt):
    """Semi-implicit Euler over ``dt`` [s] under the acceleration ``(ax, ay)`` [m/s²]:
    ``v ← v + a·dt``, then ``p ← p + v·dt``, written to ``state[:4]``; returns the new
    ``(px, py, vx, vy)``."""
    vx = state[2] + ax * dt
    vy = state[3] + ay * dt
    px = state[0] + vx * dt
    py = state[1] + vy * dt
    set_motion(state, px, py, vx, vy)
    return px, py, vx, vy
