"""The ``lag`` vehicle: a velocity loop as a first-order lag, with a pure delay and
acceleration and jerk limits (a fast, compiled stand-in for a real vehicle's velocity
loop; docs/vehicles.md).

Each tick of ``dt`` under the command ``c`` (world frame, vectors in the plane):

1. the delay line: the command the vehicle acts on is the one given
   ``n = round(delay/dt)`` ticks ago (``c_d``);
2. the lag: the acceleration it asks for is ``a* = (c_d − v)/max(τ, dt)``;
3. the jerk limit: the acceleration moves toward ``a*`` by at most ``j_max·dt``
   (the change cut to that length, its direction kept);
4. the acceleration limit: ``|a| ≤ a_max`` (cut to length);
5. ``v ← v + a·dt``, then ``p ← p + v·dt`` (semi-implicit Euler).

With ``j_max = a_max = inf`` and no delay this is the discrete first-order lag
``v ← v + (c − v)·dt/τ``. A reset puts the vehicle in steady flight at the given
velocity: no acceleration, and the delay line full of that velocity (it has been
commanded for a while). A correction by the walls
(:func:`~vsrc.sim.plants.correct_twin`) sets the position and velocity and keeps the
delay line and the acceleration.

The kernels' state: ``px, py, vx, vy, ax, ay, head``, then the delay line's
``capacity`` commands (x, y pairs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from vsrc.sim.motion import integrate, set_motion
from vsrc.sim.vparams import check_number

__all__ = ["LagParams", "lag_reset", "lag_state", "lag_step"]

_HEAD = 6
_RING = 7
_MAX_DELAY = 1.0  # [s]
_MIN_DT = 0.001  # [s]: the delay line holds delay/_MIN_DT commands


@dataclass(frozen=True)
class LagParams:
    """The ``lag`` vehicle's parameters. The defaults are round numbers for an agile
    multicopter's velocity loop (docs/vehicles.md): ``a_max`` = g·tan 45° (PX4's
    ``MPC_TILTMAX_AIR`` at hover thrust), ``j_max`` ≈ g·220 °/s (the tilt rate limit
    ``MC_ROLLRATE_MAX`` at level flight), ``tau`` and ``delay`` of the order of a
    MAVLink velocity set-point's path to the motors.

    Attributes
    ----------
    tau : float
        Time constant of the velocity loop [s], ``> 0``.
    delay : float
        Pure delay between a command and the vehicle acting on it [s], 0–1 s,
        resolved to whole ticks (``round(delay/dt)``).
    a_max : float
        Largest acceleration [m/s²] (``inf``: none).
    j_max : float
        Largest jerk [m/s³] (``inf``: none).
    """

    tau: float = 0.15
    delay: float = 0.05
    a_max: float = 9.8
    j_max: float = 40.0

    def __post_init__(self):
        check = check_number
        object.__setattr__(self, "tau", check("lag", "tau", self.tau, "s"))
        object.__setattr__(
            self,
            "delay",
            check("lag", "delay", self.delay, "s", inclusive=True, maximum=_MAX_DELAY),
        )
        object.__setattr__(self, "a_max", check("lag", "a_max", self.a_max, "m/s²", infinite=True))
        object.__setattr__(self, "j_max", check("lag", "j_max", self.j_max, "m/s³", infinite=True))

    def kernel_params(self) -> np.ndarray:
        """The parameters in the order :func:`lag_step` reads them."""
        return np.array([self.tau, self.delay, self.a_max, self.j_max])


def lag_state(params: LagParams) -> np.ndarray:
    """A zeroed state for a vehicle of ``params``, its delay line sized for steps of
    ``dt >= 1 ms``."""
    capacity = 1 + math.ceil(params.delay / _MIN_DT - 1e-9)
    return np.zeros(_RING + 2 * capacity)


@njit(cache=True)
def lag_reset(params, state, px, py, vx, vy):
    """Steady flight at ``(vx, vy)`` from ``(px, py)``: no acceleration, the delay line
    full of that velocity."""
    set_motion(state, px, py, vx, vy)
    state[4] = 0.0
    state[5] = 0.0
    state[_HEAD] = 0.0
    for i in range(_RING, state.shape[0], 2):
        state[i] = vx
        state[i + 1] = vy


@njit(cache=True)
def lag_step(params, state, cx, cy, dt):
    """One tick of ``dt`` [s] under the command ``(cx, cy)`` [m/s]: the new ``(px, py,
    vx, vy)``, also written to ``state``."""
    tau = max(params[0], dt)
    capacity = (state.shape[0] - _RING) // 2
    n = min(int(round(params[1] / dt)), capacity - 1)
    head = int(state[_HEAD])
    state[_RING + 2 * head] = cx
    state[_RING + 2 * head + 1] = cy
    old = head - n
    if old < 0:
        old += capacity
    dx = state[_RING + 2 * old]
    dy = state[_RING + 2 * old + 1]
    head += 1
    if head == capacity:
        head = 0
    state[_HEAD] = head
    vx = state[2]
    vy = state[3]
    ax = state[4]
    ay = state[5]
    wx = (dx - vx) / tau
    wy = (dy - vy) / tau
    jx = wx - ax
    jy = wy - ay
    jn = math.sqrt(jx * jx + jy * jy)
    limit = params[3] * dt
    if jn > limit:
        jx *= limit / jn
        jy *= limit / jn
    ax += jx
    ay += jy
    an = math.sqrt(ax * ax + ay * ay)
    if an > params[2]:
        ax *= params[2] / an
        ay *= params[2] / an
    state[4] = ax
    state[5] = ay
    return integrate(state, ax, ay, dt)
