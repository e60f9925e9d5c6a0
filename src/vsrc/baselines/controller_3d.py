"""A baseline filter's 3D form behind the 3D controller's API (docs/baselines.md, "In 3D").

:class:`BaselineController3D` is what ``RateController(name, ..., dims=3)`` (or a static
map of shape (N, 3)) makes for a baseline with a 3D form
(:data:`vsrc.baselines.FILTERS3`); a baseline without one (:data:`vsrc.baselines.NO_3D_FORM`)
is refused there with the reason. It mirrors :class:`vsrc.core.controller3d.RateController3D`
(its rules are :class:`~vsrc.core.controller.RateController`'s Notes): a static map and
the latest scan, seen as ``concatenate([map, scan])``; the caller's monotonic clock; the
stale-data stop (``max_data_age``: zero, ``STALE_DATA``); the override (``V_H = S_c·stick``,
``OVERRIDE``); a scan with a non-finite point refused (``INVALID_INPUT``, the held scan
dropped); never raising (``INTERNAL_ERROR`` for a filter's failure). Stick, position and
velocity are 3-vectors (the stick in the world frame, each axis clipped to [-1, 1]);
points (M, 3). Output: the 3D layout :data:`vsrc.core.controller3d.OUT3` filled as the 2D
:class:`~vsrc.baselines.BaselineController` fills its own (scale ``|cmd|/|V_H|`` on both
scale slots, risk ``1 − scale``, the world axes, no riskiest point). No compiled trial
loop and no map tree: each step runs the filter's 3D form on every point.
"""

from __future__ import annotations

import math

import numpy as np

from vsrc.core.checks import check_scan_time, map_points, optional_number
from vsrc.core.controller3d import N_OUT3, OUT3, _vector, fail_safe3
from vsrc.core.controller3d import _points as _points3  # the same checks and messages
from vsrc.core.law import Command
from vsrc.core.params import Params
from vsrc.core.status import Status

__all__ = ["BaselineController3D"]

_NO_POINTS3 = np.zeros((0, 3))
_NP_BOOL = np.bool_

_BASE_OUT3 = np.zeros(N_OUT3)
_BASE_OUT3[OUT3.X_AXIS] = 1.0
_BASE_OUT3[OUT3.Y_AXIS + 1] = 1.0
_BASE_OUT3[OUT3.Z_AXIS + 2] = 1.0
_BASE_OUT3[OUT3.RISKIEST_POINT : OUT3.RISKIEST_POINT + 3] = np.nan
_BASE_OUT3[OUT3.BAD_ROW] = -1.0


class BaselineController3D:
    """A baseline filter's 3D form stepped once per control tick (module docstring).

    Parameters
    ----------
    method : {"PX4-CP", "AP-AVOID", "SERVO", "CBF", "CBF-ECBF"}
    params : Params or the filter's parameter class, optional
        As for :class:`~vsrc.baselines.BaselineController`: a :class:`~vsrc.Params` is
        kept as :attr:`params` (the filter does not read it); an instance of the
        filter's class (2D or 3D, ``PARAMS3[method]``) is the filter's parameters.
    obstacles : array_like, shape (N, 3), optional
        The static map [m].
    max_data_age, dt
        As for :class:`~vsrc.core.controller.RateController`.
    scale_rate : None
        Refused (the rate limiter is the laws').
    baseline_params : optional
        The filter's parameters (``PARAMS3[method]``, or its 2D class: the 3D parts then
        take their defaults).
    shaper, region_speed
        The laws' vehicle options: only their defaults (None, ``"current"``) are taken.
    """

    compiled_loop = False
    dims = 3

    def __init__(self, method: str, params=None, obstacles=None, *, scale_rate=None,
                 max_data_age=None, dt: float = 0.01, baseline_params=None, shaper=None,
                 region_speed: str = "current"):  # fmt: skip
        from vsrc.baselines import FILTERS3, NO_3D_FORM, PARAMS, PARAMS3

        if isinstance(method, str) and method in NO_3D_FORM:
            raise ValueError(NO_3D_FORM[method])
        if not isinstance(method, str) or method not in FILTERS3:
            raise ValueError(f"method must be one of {', '.join(FILTERS3)} in 3D, got {method!r}")
        kinds = (PARAMS3[method], PARAMS[method])
        if isinstance(params, kinds):
            if baseline_params is not None:
                raise ValueError(f"{method}: give its {kinds[0].__name__} once, not twice")
            params, baseline_params = None, params
        self.method = method
        self.params = Params() if params is None else params
        if not isinstance(self.params, Params):
            raise ValueError(f"params must be a vsrc.Params or a {kinds[0].__name__}, "
                             f"got {type(self.params).__name__}")  # fmt: skip
        if baseline_params is not None and not isinstance(baseline_params, kinds):
            raise ValueError(f"baseline_params must be a {kinds[0].__name__} for {method}, "
                             f"got {type(baseline_params).__name__}")  # fmt: skip
        if scale_rate is not None:
            raise ValueError(f"scale_rate: the rate limiter is for the risk laws, not {method}; "
                             f"got {scale_rate!r}")  # fmt: skip
        if shaper is not None or region_speed != "current":
            raise ValueError(
                f"shaper and region_speed are the laws' vehicle options, not {method}'s; got "
                f"shaper={shaper!r}, region_speed={region_speed!r}"
            )
        self.scale_rate = None
        self.shaper = None
        self.region_speed = "current"
        self.max_data_age = optional_number("max_data_age", max_data_age, "s")
        if dt is None or optional_number("dt", dt, "s") == 0.0:
            raise ValueError(f"dt must be a finite number > 0 [s], got {dt!r}")
        self.dt = float(dt)
        self._filter = FILTERS3[method](baseline_params)
        self.baseline_params = self._filter.params
        self._s_c = float(self.baseline_params.S_c)
        self._map = np.ascontiguousarray(map_points(obstacles, _points3, 3), dtype=np.float64)
        self._out = np.empty(N_OUT3)
        self._diag = None
        self.detail = ""
        self.reset()

    def reset(self) -> None:
        """Forget the held scan, the clock and the filter's memory (a new flight)."""
        self._scan = _NO_POINTS3
        self._scan_time: float | None = None
        self._now: float | None = None
        self._filter.reset()
        self._diag = None

    @property
    def n_map_points(self) -> int:
        """Number of points in the static map."""
        return len(self._map)

    def loop_filter(self):
        """Not available: the compiled trial loop is 2D."""
        raise ValueError("a 3D controller has no compiled trial loop (the engine's is 2D)")

    def diagnostics(self):
        """The filter's :class:`~vsrc.baselines.Diagnostics` of the last step it ran (None
        before the first); not updated by a refused, stale or override step."""
        return self._diag

    def step(self, stick, position, velocity, obstacles=None, *, t=None, scan_time=None,
             override=False) -> Command:  # fmt: skip
        """This tick's command (a :class:`~vsrc.core.law.Command` with 3-vectors); never
        raises. Arguments as :meth:`vsrc.core.controller3d.RateController3D.step`."""
        out = self._out
        status = self._step(out, stick, position, velocity, obstacles, t, scan_time, override)
        return Command(out[OUT3.VX : OUT3.VZ + 1].copy(), float(out[OUT3.SCALE_X]),
                       float(out[OUT3.SCALE_Y]), float(out[OUT3.RISK]), float(out[OUT3.RISK_X]),
                       float(out[OUT3.RISK_Y]), out[OUT3.X_AXIS : OUT3.X_AXIS + 3].copy(),
                       out[OUT3.Y_AXIS : OUT3.Y_AXIS + 3].copy(), None, status, 1.0,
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
        from vsrc.core.controller import advance_clock

        self.detail = ""
        try:
            s = _vector(stick, "stick")
            p = _vector(position, "position")
            v = _vector(velocity, "velocity")
            with np.errstate(over="ignore", invalid="ignore"):
                vv = float(v @ v)
            if not math.isfinite(vv):
                raise ValueError(f"velocity is too large to square, got {v.tolist()}")
            if override is not False and override is not True and type(override) is not _NP_BOOL:
                raise ValueError(f"override must be True or False, got {override!r}")
            advance_clock(self, t)
            if obstacles is not None:
                self._take_scan(obstacles, scan_time)
            elif scan_time is not None:
                check_scan_time(scan_time, self._now)
            stick3 = tuple(min(1.0, max(-1.0, float(c))) for c in s)
            if override:
                _baseline_out3(out, tuple(self._s_c * c for c in stick3), 1.0)
                return Status.OVERRIDE
            now = 0.0 if self._now is None else self._now
            if self.max_data_age is not None and (
                self._scan_time is None or now - self._scan_time > self.max_data_age
            ):
                return self._fail(out, Status.STALE_DATA)
            points = self._scan if not len(self._map) else np.concatenate([self._map, self._scan])
            age = now - self._scan_time if self._scan_time is not None else 0.0
            cmd, scale = self._filter.run(stick3, tuple(p.tolist()), tuple(v.tolist()), points,
                                          data_age=age)  # fmt: skip
            if not (all(math.isfinite(c) for c in cmd) and 0.0 <= scale <= 1.0):
                raise RuntimeError(f"{self.method} returned a non-finite command {list(cmd)}")
            self._diag = self._filter.diagnostics()
            _baseline_out3(out, cmd, scale)
            return Status.OK
        except ValueError as exc:
            return self._fail(out, Status.INVALID_INPUT, str(exc))
        except Exception as exc:  # a safety filter must not crash the loop
            return self._fail(out, Status.INTERNAL_ERROR, f"{type(exc).__name__}: {exc}")

    def _take_scan(self, obstacles, scan_time) -> None:
        self._scan, self._scan_time = _NO_POINTS3, None  # a refused scan leaves nothing
        stamp = self._now if scan_time is None else check_scan_time(scan_time, self._now)
        scan = np.array(_points3(obstacles, "scan"), dtype=np.float64, order="C")
        bad = ~np.isfinite(scan).all(axis=1)
        if bad.any():
            raise ValueError(f"scan must be finite, got a bad point at row {int(np.argmax(bad))}")
        self._scan, self._scan_time = scan, stamp

    def _fail(self, out: np.ndarray, status: Status, detail: str = "") -> Status:
        fail_safe3(out)
        self.detail = detail
        return status

    def __repr__(self) -> str:
        return (f"BaselineController3D({self.method!r}, {self.baseline_params!r}, "
                f"map of {len(self._map)} points)")  # fmt: skip


def _baseline_out3(out: np.ndarray, cmd, scale: float) -> None:
    out[:] = _BASE_OUT3
    out[OUT3.VX], out[OUT3.VY], out[OUT3.VZ] = cmd
    out[OUT3.SCALE_X] = out[OUT3.SCALE_Y] = scale
    out[OUT3.RISK] = out[OUT3.RISK_X] = out[OUT3.RISK_Y] = 1.0 - scale
