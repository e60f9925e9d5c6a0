"""The laws' controller in 3D (docs/method.md §15): :class:`RateController3D`,
what ``RateController(method, ..., dims=3)`` (or a static map of shape (N, 3)) makes.

The same rules as the 2D :class:`~vsrc.core.controller.RateController` (its Notes):
a static map and the latest scan, seen as ``concatenate([map, scan])``; the caller's
monotonic clock; the stale-data stop; the override; the rate limiter; the vehicle's
options (``shaper``, ``region_speed``); never raising. Only with 3-vectors and
(M, 3) points, the compiled 3D law (:mod:`vsrc.core._kernels3`), and its output
layout (:data:`OUT3`, :data:`N_OUT3`). The 2D controller's allocation-free fast path
and grid are not here: a 3D step allocates its point list when there is a map
(measured in docs/performance.md).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from vsrc.core import _kernels3 as K3
from vsrc.core.checks import check_scan_time
from vsrc.core.law import Command, kernel_params
from vsrc.core.law3d import as_points3, as_vector3
from vsrc.core.params import Params
from vsrc.core.shaper import Shaper
from vsrc.core.status import Status

__all__ = ["N_OUT3", "OUT3", "RateController3D", "shape_step3"]

N_OUT3 = K3.N_OUT3
"""Length of the 3D output vector (:meth:`RateController3D.step_into`)."""


class _Out3(NamedTuple):
    VX: int
    VY: int
    VZ: int
    SCALE_X: int
    SCALE_Y: int
    RISK: int
    RISK_X: int
    RISK_Y: int
    X_AXIS: int
    Y_AXIS: int
    Z_AXIS: int
    RISKIEST_POINT: int
    HAS_RISKIEST_POINT: int
    BAD_ROW: int


OUT3 = _Out3(K3.VX, K3.VY, K3.VZ, K3.SCALE_X, K3.SCALE_Y, K3.RISK, K3.RISK_X, K3.RISK_Y,
             K3.XAX, K3.YAX, K3.ZAX, K3.QSTAR, K3.HAS_QSTAR, K3.BAD_ROW)  # fmt: skip
"""Where each quantity lies in a 3D output vector: ``out[OUT3.VX:OUT3.VZ + 1]`` the
command [m/s], the axes three slots each from ``X_AXIS``, ``Y_AXIS``, ``Z_AXIS``, ``q*``
three from ``RISKIEST_POINT`` when ``HAS_RISKIEST_POINT`` is 1."""

_NO_POINTS3 = np.zeros((0, 3))
_EVALUATE3: Any = K3.evaluate3  # numba's dispatcher, called with the kernel's arguments


def fail_safe3(out: np.ndarray) -> None:
    """The fail-safe command in the 3D layout: zero velocity and scale, full risk, the
    world frame, no riskiest point."""
    out[:] = 0.0
    out[K3.RISK : K3.RISK_Y + 1] = 1.0
    out[K3.XAX] = out[K3.YAX + 1] = out[K3.ZAX + 2] = 1.0
    out[K3.QSTAR : K3.QSTAR + 3] = np.nan
    out[K3.BAD_ROW] = -1.0


def shape_step3(accel: float, jerk: float, state: np.ndarray, target, dt: float):
    """:func:`vsrc.core.shaper.shape_step` in 3D: one step of the shaper toward the
    law's output ``target`` (3 floats, m/s) over ``dt`` [s]; ``state`` holds the shaped
    command and its acceleration (6 floats) and is updated; returns the command. The
    same rule with vectors in ℝ³ (with every z 0 it is the 2D step; a test checks)."""
    u, a = state[:3], state[3:]
    e = np.asarray(target, dtype=np.float64) - u
    en = math.sqrt(float(e @ e))
    want = np.zeros(3)
    if en > 0.0:
        want = min(accel, math.sqrt(2.0 * jerk * en), en / dt) * e / en
    j = want - a
    jn = math.sqrt(float(j @ j))
    if jn > jerk * dt:
        j = j * (jerk * dt / jn)
    a = a + j
    an = math.sqrt(float(a @ a))
    if an > accel:
        a = a * (accel / an)
    u = u + a * dt
    state[:3], state[3:] = u, a
    return u


class RateController3D:
    """A law stepped once per control tick, in 3D.

    Made by ``RateController(method, params, obstacles, dims=3, ...)``, or by
    ``RateController`` given a static map of shape (N, 3); the arguments are
    :class:`~vsrc.core.controller.RateController`'s, and so are the rules (its Notes),
    with the stick, position and velocity as 3-vectors (the stick already rotated to
    the world frame, each axis in [-1, 1]) and points as (M, 3). A 2D input is refused
    as invalid input naming it (``"stick is 2D but this controller is 3D: …"``).

    Examples
    --------
    >>> from vsrc import RateController
    >>> ceiling = [(x, y, 2.0) for x in range(-2, 3) for y in range(-2, 3)]
    >>> ctl = RateController("R3", obstacles=ceiling)  # a map of (N, 3): 3D
    >>> cmd = ctl.step((0.0, 0.0, 1.0), (0.0, 0.0, 1.6), (0.0, 0.0, 2.0))
    >>> cmd.status, bool(cmd.velocity[2] < 5.0), len(cmd.velocity)  # slowed, a 3-vector
    (<Status.OK: 'ok'>, True, 3)
    """

    compiled_loop = False  # no compiled 3D trial loop (yet)
    dims = 3
    method: str
    params: Params
    dt: float
    scale_rate: float | None
    max_data_age: float | None
    shaper: Shaper | None
    region_speed: str
    _code: int

    def __init__(
        self,
        method: str,
        params: Params | None = None,
        obstacles=None,
        *,
        scale_rate: float | None = None,
        max_data_age: float | None = None,
        dt: float = 0.01,
        shaper: Shaper | None = None,
        region_speed: str = "current",
    ):
        from vsrc.core.controller import configure_law

        names = (
            "C, H, R1, R2, R3, R1-RL, R2-RL, R3-RL in 3D (a baseline's 3D form: "
            "RateController(name, dims=3))"
        )
        configure_law(self, method, params, scale_rate, max_data_age, dt, shaper, region_speed,
                      names)  # fmt: skip
        self._map = _map3(obstacles)
        self._kp = kernel_params(self.params)
        self._out = np.empty(N_OUT3)
        self.detail = ""
        self._limit_factor = 1.0
        self.reset()

    def reset(self) -> None:
        """Forget the held scan, the clock, the limiter's and the shaper's state."""
        self._scan = _NO_POINTS3
        self._scan_time: float | None = None
        self._now: float | None = None
        self._sigma = 1.0
        self._shape = np.zeros(6)

    @property
    def n_map_points(self) -> int:
        """Number of points in the static map."""
        return len(self._map)

    def loop_filter(self):
        """Not available: the compiled trial loop is 2D."""
        raise ValueError("a 3D controller has no compiled trial loop (the engine's is 2D)")

    def step(self, stick, position, velocity, obstacles=None, *, t=None, scan_time=None,
             override=False) -> Command:  # fmt: skip
        """This tick's command (a :class:`~vsrc.core.law.Command` with 3-vectors);
        never raises. Arguments as :meth:`RateController.step`, in 3D."""
        out = self._out
        status = self._step(out, stick, position, velocity, obstacles, t, scan_time, override)
        q = out[K3.QSTAR : K3.QSTAR + 3].copy() if out[K3.HAS_QSTAR] else None
        return Command(out[K3.VX : K3.VZ + 1].copy(), float(out[K3.SCALE_X]),
                       float(out[K3.SCALE_Y]), float(out[K3.RISK]), float(out[K3.RISK_X]),
                       float(out[K3.RISK_Y]), out[K3.XAX : K3.XAX + 3].copy(),
                       out[K3.YAX : K3.YAX + 3].copy(), q, status, self._limit_factor,
                       self.detail)  # fmt: skip

    def step_into(self, out: np.ndarray, stick, position, velocity, obstacles=None, *, t=None,
                  scan_time=None, override=False) -> Status:  # fmt: skip
        """:meth:`step` into ``out``, a float64 vector of length :data:`N_OUT3` in the
        layout :data:`OUT3`; returns the status; never raises."""
        if not (isinstance(out, np.ndarray) and out.dtype == np.float64 and out.shape == (N_OUT3,)):
            self.detail = f"out must be a float64 array of shape ({N_OUT3},) in 3D"
            return Status.INVALID_INPUT
        return self._step(out, stick, position, velocity, obstacles, t, scan_time, override)

    def _step(self, out, stick, position, velocity, obstacles, t, scan_time, override) -> Status:
        self.detail = ""
        self._limit_factor = 1.0
        try:
            P = _vector(stick, "stick")
            p = _vector(position, "position")
            V = _vector(velocity, "velocity")
            with np.errstate(over="ignore", invalid="ignore"):
                vv = float(V @ V)
            if not math.isfinite(vv):
                raise ValueError(f"velocity is too large to square, got {V.tolist()}")
            if override is not False and override is not True and type(override) is not np.bool_:
                raise ValueError(f"override must be True or False, got {override!r}")
            now = self._now
            elapsed = self._advance_clock(t)
            if obstacles is not None:
                self._take_scan(obstacles, scan_time)
            elif scan_time is not None:
                check_scan_time(scan_time, self._now)
            if override:
                _EVALUATE3(out, K3.H_CODE, *self._kp, P, p, V, _NO_POINTS3)
                return self._vehicle(out, Status.OVERRIDE, now)
            if self.max_data_age is not None and (
                self._scan_time is None or self._clock() - self._scan_time > self.max_data_age
            ):
                return self._fail(out, Status.STALE_DATA)
            points = self._scan if not len(self._map) else np.concatenate([self._map, self._scan])
            region = V
            if self.region_speed == "max":
                u = self._shape[:3]
                region = u.copy() if float(u @ u) > float(V @ V) else V
            _EVALUATE3(out, self._code, *self._kp, P, p, region, points)
            if out[K3.BAD_ROW] >= 0:
                row = int(out[K3.BAD_ROW]) - len(self._map)
                self._scan, self._scan_time = _NO_POINTS3, None
                return self._fail(out, Status.INVALID_INPUT,
                                  f"scan must be finite, got a bad point at row {row}")  # fmt: skip
            if self.scale_rate is not None:
                self._limit(out, P, self.scale_rate * elapsed)
            return self._vehicle(out, Status.OK, now)
        except ValueError as exc:
            return self._fail(out, Status.INVALID_INPUT, str(exc))
        except Exception as exc:  # a safety filter must not crash the loop
            return self._fail(out, Status.INTERNAL_ERROR, f"{type(exc).__name__}: {exc}")

    def _advance_clock(self, t) -> float:
        from vsrc.core.controller import advance_clock

        return advance_clock(self, t)

    def _clock(self) -> float:
        return 0.0 if self._now is None else self._now

    def _take_scan(self, obstacles, scan_time) -> None:
        self._scan, self._scan_time = _NO_POINTS3, None  # a refused scan leaves nothing
        stamp = self._now if scan_time is None else check_scan_time(scan_time, self._now)
        self._scan = np.array(_points(obstacles, "scan"), dtype=np.float64, order="C")
        self._scan_time = stamp

    def _limit(self, out: np.ndarray, P: np.ndarray, rise: float) -> None:
        """The rate limiter (RateController's Notes) on the 3D command in ``out``."""
        Pc = np.clip(P, -1.0, 1.0)
        p_norm = math.sqrt(float(Pc @ Pc))
        h = self.params.S_c * min(1.0, p_norm / self.params.P_c) * p_norm  # |V_H|
        v = out[K3.VX : K3.VZ + 1]
        law = math.sqrt(float(v @ v))
        sigma_law = min(1.0, law / h) if h > 0.0 else 1.0
        self._sigma = min(sigma_law, self._sigma + rise)
        if self._sigma < sigma_law:
            factor = self._sigma / sigma_law
            out[K3.VX : K3.VZ + 1] *= factor
            out[K3.SCALE_X] *= factor
            out[K3.SCALE_Y] *= factor
            self._limit_factor = factor

    def _vehicle(self, out: np.ndarray, status: Status, before: float | None) -> Status:
        """The shaper on the law's output (or, without one, the command kept for
        ``region_speed="max"``)."""
        v = out[K3.VX : K3.VZ + 1]
        if self.shaper is None:
            self._shape[:3] = v
            return status
        elapsed = self.dt if before is None or self._now is None else self._now - before
        if elapsed > 0.0:
            v[:] = shape_step3(self.shaper.accel, self.shaper.jerk, self._shape, v.copy(),
                               elapsed)  # fmt: skip
        else:
            v[:] = self._shape[:3]
        return status

    def _fail(self, out: np.ndarray, status: Status, detail: str = "") -> Status:
        fail_safe3(out)
        self._shape[:] = 0.0
        self.detail = detail
        return status

    def __repr__(self) -> str:
        return f"RateController3D({self.method!r}, {self.params!r}, map of {len(self._map)} points)"


def _vector(value, name: str) -> np.ndarray:
    """A finite 3-vector; a 2-vector is named as the controller's dimension."""
    try:
        return as_vector3(value, name)
    except ValueError as exc:
        if "is 2D" in str(exc):
            raise ValueError(
                f"{name} is 2D but this controller is 3D: give stick, position and velocity "
                "as 3-vectors and scans as (M, 3) points"
            ) from None
        raise


def _points(obstacles, name: str) -> np.ndarray:
    try:
        return as_points3(obstacles, name)
    except ValueError as exc:
        if "(N, 2)" in str(exc) or "2D" in str(exc):
            raise ValueError(
                f"{name} is 2D but this controller is 3D: give (M, 3) points [m]"
            ) from None
        raise


def _map3(obstacles) -> np.ndarray:
    """The static map as finite (N, 3) points within ``MAX_COORDINATE``; ``ValueError``."""
    from vsrc.core.checks import map_points

    return np.ascontiguousarray(map_points(obstacles, _points, 3), dtype=np.float64)
