"""A baseline safety filter behind the controller's API (docs/baselines.md)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from vsrc.core import _kernels as K
from vsrc.core.checks import check_scan_time, map_points, optional_number, vectors
from vsrc.core.controller import (
    BASELINE_METHODS,
    Controller,
    LoopFilter,
    build_on_first_call,
)
from vsrc.core.index import GridIndex, as_points
from vsrc.core.law import law_args
from vsrc.core.params import Params
from vsrc.core.shaper import aware_args
from vsrc.core.status import Status

if TYPE_CHECKING:
    from vsrc.baselines._tick import FilterArgs, ScratchArgs

__all__ = ["BaselineController"]

_F8 = np.dtype(np.float64)
_NDARRAY = np.ndarray
_NP_BOOL = np.bool_
_OK = Status.OK
_INF = math.inf


class BaselineController(Controller):
    """A baseline safety filter of :mod:`vsrc.baselines` behind the controller's API.

    Made by :func:`~vsrc.core.controller.make_controller` (and so by
    ``RateController(name, ...)``) for a name of
    :data:`~vsrc.core.controller.BASELINE_METHODS`, or directly; ``isinstance(ctl,
    vsrc.Controller)`` holds. Everything but the law
    is as for the laws: a static map (``obstacles``) and/or a live scan per step, the
    held scan copied when it is taken, the monotonic clock, the stale-data stop
    (``max_data_age``), the override, ``status``/``detail``, :meth:`step` and
    :meth:`step_into`; it never raises in a step.

    Parameters
    ----------
    method : {"PX4-CP", "AP-AVOID", "NAV2-CM", "SERVO", "CBF", "CBF-ECBF"}
        The filter.
    params : Params or the filter's parameter class, optional
        A :class:`~vsrc.core.params.Params` (default ``Params()``) is kept as
        :attr:`params`, for callers that check a controller's parameters (the
        simulator, the study); the filter does not read it. The filter's own
        parameters are ``baseline_params`` — or, for short, ``params`` itself when it
        is an instance of the filter's class (``PARAMS[method]``; :attr:`params` is
        then ``Params()``). Defaults: ``PARAMS[method]()``, sized to the paper's robot.
    obstacles, max_data_age, dt
        As for :class:`RateController`.
    scale_rate : None
        The rate limiter is for the risk laws; a value raises ``ValueError``.
    baseline_params : PX4Params, APParams, Nav2Params, ServoParams or CBFParams, optional
        The filter's parameters (``vsrc.baselines.PARAMS[method]``).

    Notes
    -----
    *Points.* Each step the command equals ``vsrc.baselines.step(method, stick,
    position, velocity, concatenate([map, scan]), baseline_params)``, the filter on
    the static map followed by the held scan. It is computed on fewer points: those
    that can change it, found in a tree of the map built once (the nearest accepted
    point per angular bin; for NAV2-CM the points its polygons and swept footprint
    can hold; ``vsrc.baselines._gather``), so a dense map costs little more
    than a few points. A scan with a non-finite point is refused (status
    ``INVALID_INPUT``, zero command, the held scan dropped), as for the laws; the
    filters alone would skip such points.

    *Override* passes the operator's command ``V_H = S_c·stick`` (the filter's
    ``S_c``, the stick clipped to [-1, 1]) with status ``OVERRIDE``.

    *Output* (:meth:`step_into`, :data:`vsrc.core.law.OUT`): ``VX``, ``VY`` the
    filter's command; ``SCALE_X`` = ``SCALE_Y`` = ``Diagnostics.scale`` (``|cmd| /
    |V_H|`` in [0, 1], 1 when ``V_H`` is 0); ``RISK`` = ``RISK_X`` = ``RISK_Y`` =
    ``1 − scale``, the share of the operator's speed the filter removed (not a risk
    in the paper's sense: the filters have none); the local frame the world axes;
    no riskiest point (``HAS_RISKIEST_POINT`` 0, NaN); ``LIMIT`` 1. On a failure the
    fail-safe vector, as for the laws. :meth:`diagnostics` gives the filter's own
    :class:`~vsrc.baselines.Diagnostics` of the last tick it ran.

    *Compiled loop.* A step runs one compiled call, ``vsrc.baselines._tick.tick``;
    the engine's compiled trial loop runs the same call from :meth:`loop_filter`, so
    the simulator's two paths fly a baseline the same to the bit. Not for
    ``CBFParams(solver="daqp")`` (a Python call per solve) nor ``CBF-ECBF`` (run on
    every point, through the filter's own compiled kernel): :attr:`compiled_loop` is
    then False, :meth:`loop_filter` raises ``RuntimeError`` and the simulator flies
    it through :meth:`step_into`.

    Examples
    --------
    >>> import numpy as np
    >>> from vsrc import RateController
    >>> wall = [(1.0, y / 100) for y in range(-300, 301)]
    >>> ctl = RateController("PX4-CP", obstacles=wall)
    >>> cmd = ctl.step((1.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    >>> cmd.status, round(float(cmd.velocity[0]), 6)  # 0.95·(1 − CP_DIST)
    (<Status.OK: 'ok'>, 0.665)
    >>> ctl.diagnostics().reason
    'braking'
    """

    def __init__(
        self,
        method: str,
        params=None,
        obstacles=None,
        *,
        scale_rate: float | None = None,
        max_data_age: float | None = None,
        dt: float = 0.01,
        baseline_params=None,
    ):
        from vsrc.baselines import FILTERS, PARAMS

        if not isinstance(method, str) or method not in BASELINE_METHODS:
            raise ValueError(f"method must be one of {', '.join(BASELINE_METHODS)}, got {method!r}")
        kind = PARAMS[method]
        if isinstance(params, kind):
            if baseline_params is not None:
                raise ValueError(f"{method}: give its {kind.__name__} once, not twice")
            params, baseline_params = None, params
        self.method = method
        self.params = Params() if params is None else params
        if not isinstance(self.params, Params):
            raise ValueError(
                f"params must be a vsrc.Params or a {kind.__name__}, "
                f"got {type(self.params).__name__}"
            )
        if baseline_params is not None and not isinstance(baseline_params, kind):
            raise ValueError(
                f"baseline_params must be a {kind.__name__} for {method}, "
                f"got {type(baseline_params).__name__}"
            )
        if scale_rate is not None:
            raise ValueError(
                f"scale_rate: the rate limiter is for the risk laws, not {method}; "
                f"got {scale_rate!r}"
            )
        self.scale_rate = None
        self.max_data_age = optional_number("max_data_age", max_data_age, "s")
        if dt is None or optional_number("dt", dt, "s") == 0.0:
            raise ValueError(f"dt must be a finite number > 0 [s], got {dt!r}")
        self.dt = float(dt)
        self._filter = FILTERS[method](baseline_params)  # its own scratch buffers
        self.baseline_params = self._filter.params
        self._s_c = float(self.baseline_params.S_c)
        points = np.ascontiguousarray(map_points(obstacles), dtype=np.float64)
        self._n_map = points.shape[0]
        self._pts = points.copy()  # the map, then room for the held scan
        self._view = self._pts[: self._n_map]  # the map + the held scan
        self._out = np.empty(K.N_OUT)
        self._ran = False
        self._last: tuple = ()  # the last run's stick, state and points read
        self.compiled_loop = method != "CBF-ECBF" and not (
            method == "CBF" and self.baseline_params.solver != "exact"
        )
        self._fa: FilterArgs | None = None
        if self.compiled_loop:
            from vsrc.baselines._gather import MapTree
            from vsrc.baselines._tick import Scratch, filter_arguments

            self._fa = filter_arguments(method, self.baseline_params, MapTree.build(points))
            self._scratch = Scratch(self._fa, self._n_map, 0)
            fa, sa = self._fa, self._scratch.args
            self._flat = (*fa[:-1], *fa.tree)  # the filter's arguments as _tick takes them
            self._entry = build_on_first_call(self, "_entry", lambda: _tick_entry(fa, sa))
        self.detail = ""
        self.reset()

    def reset(self) -> None:
        """Forget the held scan and the clock (a new flight); see :meth:`RateController.reset`."""
        self._scan_time: float | None = None
        self._now: float | None = None
        self._hold_rows(0)
        if self._fa is not None:
            self._scratch.args.barg[:] = -1  # no search seeds from an earlier flight
            self._scratch.args.state[:] = 0.0  # a stateful filter's memory, fresh

    @property
    def n_map_points(self) -> int:
        """Number of points in the static map."""
        return self._n_map

    def loop_filter(self) -> LoopFilter:
        """As for :meth:`RateController.loop_filter`, for a loop that runs this filter:
        no law (code -1, an empty map), no rate limiter, the filter's arguments of
        ``vsrc.baselines._tick.tick``, the stale-data setting and ``dt``.
        ``RuntimeError`` when :attr:`compiled_loop` is False (a CBF solved by DAQP)."""
        return LoopFilter(
            _NO_LAW,
            self._check_compiled(),
            -1.0,
            -1.0 if self.max_data_age is None else self.max_data_age,
            self.dt,
            _NO_AWARE,
        )

    def _check_compiled(self) -> FilterArgs:
        """The filter's arguments; ``RuntimeError`` without a compiled loop."""
        if self._fa is None:
            what = getattr(self.baseline_params, "solver", None)
            what = f" with solver {what!r}" if what is not None else ""
            raise RuntimeError(
                f"{self.method}{what} has no compiled loop (compiled_loop is False); step it "
                "with step_into (the simulator's Python path)"
            )
        return self._fa

    def diagnostics(self):
        """The filter's :class:`~vsrc.baselines.Diagnostics` of the last step it
        ran (None before the first); not updated by a refused, stale or override step.
        (The filter's own ``run`` on that step's inputs and the points it read.)"""
        if not self._ran:
            return None
        if self._fa is not None and self._last:
            *state, n, age = self._last
            if self._fa.code == _PX4_CODE:
                self._filter.run(*state, self._scratch.points(n), data_age=age)
            else:  # a stateful filter holds the state the tick started from
                self._filter.run(*state, self._scratch.points(n))
            self._last = ()  # run once; the filter keeps the result
        return self._filter.diagnostics()

    def _hold_rows(self, m: int) -> None:
        """Make the filter's view the map plus the first ``m`` held scan rows."""
        n = self._n_map + m
        if self._view.shape[0] != n:
            self._view = self._pts[:n]

    def _take_scan(self, obstacles, scan_time) -> None:
        """Copy a new scan behind the map, checking it (refused: the held scan dropped)."""
        self._hold_rows(0)  # a refused scan leaves nothing behind to reuse
        self._scan_time = None
        stamp = self._now if scan_time is None else check_scan_time(scan_time, self._now)
        if not (
            type(obstacles) is _NDARRAY
            and obstacles.dtype is _F8
            and obstacles.ndim == 2
            and obstacles.shape[1] == 2
        ):
            obstacles = np.asarray(as_points(obstacles, "scan"), dtype=np.float64)
        m = obstacles.shape[0]
        n = self._n_map + m
        if n > self._pts.shape[0]:
            grown = np.empty((n + m // 4, 2))
            grown[: self._n_map] = self._pts[: self._n_map]
            self._pts = grown
        bad = K.copy_finite(self._pts[self._n_map : n], obstacles)
        if bad >= 0:
            raise ValueError(f"scan must be finite, got a bad point at row {bad}")
        self._view = self._pts[:n]
        self._scan_time = stamp

    def _step(self, out, stick, position, velocity, obstacles, t, scan_time, override) -> Status:
        self.detail = ""
        try:
            (sx, sy), (px, py), (vx, vy) = vectors(stick, position, velocity)
            if override is not False and override is not True and type(override) is not _NP_BOOL:
                raise ValueError(f"override must be a bool, got {override!r}")
            self._advance_clock(t)
            if obstacles is not None:
                self._take_scan(obstacles, scan_time)
            elif scan_time is not None:
                check_scan_time(scan_time, self._now)
            sx = min(max(sx, -1.0), 1.0)
            sy = min(max(sy, -1.0), 1.0)
            if override:
                _baseline_out(out, self._s_c * sx, self._s_c * sy, 1.0)
                return Status.OVERRIDE
            if self.max_data_age is not None and (
                self._scan_time is None or self._clock() - self._scan_time > self.max_data_age
            ):
                return self._fail_safe(out, Status.STALE_DATA)
            if not (vx * vx + vy * vy < _INF):
                raise ValueError(f"velocity is too large to square, got [{vx}, {vy}]")
            if self._fa is None:
                cx, cy, scale = self._filter.run(sx, sy, px, py, vx, vy, self._view)
            else:
                # The age of the points: the held scan's when there is one (the map's
                # points get it too: one timestamp, as PX4's fused map), else 0.
                age = self._clock() - self._scan_time if self._scan_time is not None else 0.0
                sa = self._scratch_for(self._view.shape[0] - self._n_map)
                if self._fa.code in _STATEFUL:  # diagnostics() reruns from this state
                    self._filter.state[:] = sa.state[: self._filter.state.shape[0]]
                cx, cy, scale, n = self._entry(
                    *self._flat, *sa, self._view[self._n_map :], age, sx, sy, px, py, vx, vy,
                )  # fmt: skip
                self._last = (sx, sy, px, py, vx, vy, n, age)
            self._ran = True
            if not (cx - cx == 0.0 and cy - cy == 0.0 and 0.0 <= scale <= 1.0):
                raise RuntimeError(f"{self.method} returned a non-finite command [{cx}, {cy}]")
            _baseline_out(out, cx, cy, scale)
        except ValueError as exc:
            return self._fail_safe(out, Status.INVALID_INPUT, str(exc))
        except Exception as exc:  # a safety filter must not crash the loop
            return self._fail_safe(out, Status.INTERNAL_ERROR, f"{type(exc).__name__}: {exc}")
        return _OK

    def _scratch_for(self, m: int) -> ScratchArgs:
        """The filter's scratch buffers, grown for a scan of ``m`` points if needed."""
        scratch = self._scratch
        fa = self._check_compiled()
        if fa.code == _NAV2_CODE and scratch.args.buf.shape[0] < self._n_map + m:
            from vsrc.baselines._tick import Scratch

            scratch = self._scratch = Scratch(fa, self._n_map, m + m // 4)
        return scratch.args

    def __repr__(self) -> str:
        return (
            f"BaselineController({self.method!r}, {self.baseline_params!r}, "
            f"map of {self._n_map} points)"
        )


_NAV2_CODE = 2  # vsrc.baselines._tick.CODES["NAV2-CM"] (reads every point of a region)
_PX4_CODE = 0  # CODES["PX4-CP"] (reads the points' age)
_STATEFUL = (1, 3)  # CODES["AP-AVOID"], CODES["SERVO"]: memory in Scratch.args.state


_TICK_ENTRIES: dict = {}


def _tick_entry(fa: FilterArgs, scratch: ScratchArgs):
    """``vsrc.baselines._tick.tick``'s flat body (``_tick``) compiled for the argument
    types of this filter's arguments and scratch (all the controller's own arrays), a
    held scan (a C-contiguous row slice of the controller's buffer) and floats: called
    with the bundles unpacked (unboxing 33 arrays one by one is ~1 µs faster than as
    nested tuples) and without numba's type dispatch (about 1 µs more). One entry per
    signature, shared. A call with other types raises, and the step fails safe."""
    import numba

    from vsrc.baselines._tick import _tick

    flat = (*fa[:-1], *fa.tree, *scratch, np.empty((0, 2)))
    sig = tuple(numba.typeof(a) for a in flat) + (numba.float64,) * 7
    entry = _TICK_ENTRIES.get(sig)
    if entry is None:
        entry = _TICK_ENTRIES[sig] = _tick.compile(sig)
    return entry


_NO_LAW = law_args(-1, Params(), GridIndex.empty())  # what a baseline's loop gives the law
_NO_AWARE = aware_args(None, "current")  # a baseline runs without the vehicle's options


_BASELINE_OUT = np.zeros(K.N_OUT)
_BASELINE_OUT[K.XAX] = 1.0
_BASELINE_OUT[K.YAX + 1] = 1.0
_BASELINE_OUT[K.QSTAR : K.QSTAR + 2] = np.nan
_BASELINE_OUT[K.BAD_ROW] = -1.0
_BASELINE_OUT[K.LIMIT] = 1.0


def _baseline_out(out: np.ndarray, cx: float, cy: float, scale: float) -> None:
    """Fill a kernel output vector for a baseline's command (BaselineController notes)."""
    out[:] = _BASELINE_OUT
    out[K.VX] = cx
    out[K.VY] = cy
    out[K.SCALE_X] = out[K.SCALE_Y] = scale
    out[K.RISK] = out[K.RISK_X] = out[K.RISK_Y] = 1.0 - scale
