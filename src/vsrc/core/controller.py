"""The stateful safety filter a control loop holds (SPEC §1, §5)."""

from __future__ import annotations

import numpy as np

from vsrc.core import _kernels as K
from vsrc.core.index import GridIndex, as_points
from vsrc.core.law import Command, as_vector, method_code, run_kernel
from vsrc.core.params import Params

__all__ = ["RateController"]


class RateController:
    """A rate-control law with a static obstacle map, stepped once per control tick.

    Parameters
    ----------
    method : {"C", "H", "R1", "R2", "R3"}
        The law (see :func:`vsrc.command`).
    params : Params, optional
        Law parameters; Table I defaults when omitted.
    obstacles : array_like, shape (N, 2), optional
        A static map of occupied points [m, world frame]. It is indexed once (a
        uniform grid) and every step visits only the cells that can matter, so a
        map of 10⁶ points costs about as much per step as the few hundred points
        near the robot.

    Raises
    ------
    ValueError
        At construction, for an unknown method, bad parameters or a bad map
        (wrong shape, non-finite points). :meth:`step` never raises.

    Notes
    -----
    The points a step sees are the map followed by that step's scan: the result
    equals :func:`vsrc.command` on ``concatenate([map, scan])``, including the
    tie-break by lowest index.

    Examples
    --------
    >>> import numpy as np
    >>> from vsrc import RateController
    >>> wall = np.column_stack([np.linspace(-1, 3, 401), np.full(401, 0.5)])
    >>> ctl = RateController("R3", obstacles=wall)
    >>> cmd = ctl.step(stick=(1.0, 0.5), position=(0.0, 0.0), velocity=(2.0, 1.0))
    >>> cmd.status, bool(cmd.velocity[1] < 2.5)  # pushing toward the wall: slowed
    ('ok', True)
    >>> ctl.step((0.0, 0.0), (float("nan"), 0.0), (0.0, 0.0)).status
    'invalid-input: position must be finite, got [nan, 0.0]'
    """

    def __init__(self, method: str, params: Params | None = None, obstacles=None):
        self._code = method_code(method)
        self.method = method
        self.params = Params() if params is None else params
        if not isinstance(self.params, Params):
            raise ValueError(f"params must be a vsrc.Params, got {type(self.params).__name__}")
        points = as_points(obstacles, "obstacles (static map)")
        bad = ~np.isfinite(points).all(axis=1)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"obstacles (static map) must be finite, got {points[row].tolist()} at row {row}"
            )
        self._index = GridIndex.build(points)
        self._out = np.empty(K.N_OUT)  # the kernel's output, reused every step

    @property
    def n_map_points(self) -> int:
        """Number of points in the static map."""
        return len(self._index)

    def step(self, stick, position, velocity, obstacles=None) -> Command:
        """Compute this tick's command; never raises.

        Parameters
        ----------
        stick : array_like, shape (2,)
            Stick deflection, each axis in [-1, 1] (clipped).
        position : array_like, shape (2,)
            Robot position [m, world frame].
        velocity : array_like, shape (2,)
            The robot's current velocity [m/s, world frame].
        obstacles : array_like, shape (M, 2), optional
            This tick's live scan [m, world frame], used together with the map.

        Returns
        -------
        Command
            The command and diagnostics. On bad input the velocity is zero and
            ``status`` is ``"invalid-input: <what was wrong>"``.
        """
        status = self.step_into(self._out, stick, position, velocity, obstacles)
        if status != "ok":
            return Command.zero(status)
        return Command.from_kernel(self._out)

    def step_into(self, out: np.ndarray, stick, position, velocity, obstacles=None) -> str:
        """Low-level :meth:`step` for simulators: fill ``out``, return the status.

        ``out`` is a float64 array of shape ``(vsrc.core.law.N_OUT,)``; it receives
        the command and diagnostics in the layout of :data:`vsrc.core.law.OUT`
        (``out[OUT.VX]``, ``out[OUT.RISK]``, …). On bad input ``out`` holds the
        fail-safe command (zero velocity, zero scale, full risk) and the status
        says why. Never raises.
        """
        try:
            stick = as_vector(stick, "stick")
            position = as_vector(position, "position")
            velocity = as_vector(velocity, "velocity")
            scan = as_points(obstacles, "scan")
            run_kernel(self._code, stick, position, velocity, scan, self._index, self.params, out)
        except ValueError as exc:
            return _fail_safe(out, f"invalid-input: {exc}")
        except Exception as exc:  # a safety filter must not crash the loop
            return _fail_safe(out, f"internal-error: {type(exc).__name__}: {exc}")
        if out[K.BAD_ROW] >= 0:
            row = int(out[K.BAD_ROW]) - len(self._index)
            return _fail_safe(
                out, f"invalid-input: scan must be finite, got a bad point at row {row}"
            )
        return "ok"

    def __repr__(self) -> str:
        return f"RateController({self.method!r}, {self.params!r}, map of {len(self._index)} points)"


def _fail_safe(out: np.ndarray, status: str) -> str:
    """Fill ``out`` with the fail-safe command (as :meth:`Command.zero`)."""
    out[:] = 0.0
    out[K.RISK : K.RISK_Y + 1] = 1.0
    out[K.XAX] = 1.0
    out[K.YAX + 1] = 1.0
    out[K.QSTAR : K.QSTAR + 2] = np.nan
    return status
