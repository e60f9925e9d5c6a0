"""The stateful safety filter a control loop holds (docs/method.md §1, §5)."""

from __future__ import annotations

import math

import numpy as np

from vsrc.core import _kernels as K
from vsrc.core.index import GridIndex, as_points
from vsrc.core.law import (
    _NOT_BUILT,
    _PACK_STATE,
    METHODS,
    Command,
    _packed_entry,
    _scan_entry,
    as_vector,
    kernel_ok,
    kernel_params,
    method_code,
    packed_inputs,
)
from vsrc.core.params import Params
from vsrc.core.status import Status

__all__ = [
    "ALL_METHODS",
    "BASELINE_METHODS",
    "CONTROLLER_METHODS",
    "DEFAULT_SCALE_RATE",
    "BaselineController",
    "RateController",
    "Status",
]

DEFAULT_SCALE_RATE: float = 0.25
"""Default rise limit of the rate-limited scale [1/s]: from 0 to full scale in 4 s.

Chosen from the simulated sweep of ``docs/overshoot.md`` (``make overshoot``): the
fastest rate of 0.125, 0.25, 0.5, 1 and 2 /s at which R3-RL cuts R3's exit overshoot
by at least a third, where the synthetic subjects overshoot, while trial time grows
by at most 10 % (measured: −92 %, +4 %; on a held-out seed −82 %, +6 %). At 1 /s, the
first choice (four reaction times), the limiter barely acts at the hallway exit,
because R1's scale there already recovers at about that rate."""

LIMITED_METHODS: dict[str, str] = {"R1-RL": "R1", "R2-RL": "R2", "R3-RL": "R3"}
"""Methods that are a risk law plus the rate limiter at :data:`DEFAULT_SCALE_RATE`.

``R3-RL`` is the paper's proposed fix (docs/method.md §12); ``R1-RL`` and ``R2-RL`` put the same
limiter on the other risk laws, so a study can test it where the scale does jump (C and
H have no risk scale to limit)."""

CONTROLLER_METHODS: tuple[str, ...] = (*METHODS, *LIMITED_METHODS)
"""The rate-control laws a :class:`RateController` runs, in its compiled trial loop
too: the paper's five and R1-RL, R2-RL, R3-RL. (The baseline filters are
:data:`BASELINE_METHODS`; :data:`ALL_METHODS` is both.)"""

BASELINE_METHODS: tuple[str, ...] = ("PX4-CP", "AP-AVOID", "NAV2-CM", "SERVO", "CBF")
"""The five baseline safety filters of :mod:`vsrc.core.baselines`, run behind the
controller's API (see :class:`BaselineController`; ``docs/baselines.md``); no
compiled loop."""

ALL_METHODS: tuple[str, ...] = (*CONTROLLER_METHODS, *BASELINE_METHODS)
"""Every method name ``RateController(method, ...)`` accepts: the laws, then the
baseline filters."""


class RateController:
    """A rate-control law with a static obstacle map, stepped once per control tick.

    Parameters
    ----------
    method : {"C", "H", "R1", "R2", "R3", "R1-RL", "R2-RL", "R3-RL", "PX4-CP", \
"AP-AVOID", "NAV2-CM", "SERVO", "CBF"}
        The law (see :func:`vsrc.command`); ``"R3-RL"`` is R3 with the rate
        limiter at :data:`DEFAULT_SCALE_RATE` (likewise ``"R1-RL"``, ``"R2-RL"``).
        A baseline filter's name (:data:`BASELINE_METHODS`) makes a
        :class:`BaselineController`: the same API around that filter.
    params : Params, optional
        Law parameters; Table I defaults when omitted.
    obstacles : array_like, shape (N, 2), optional
        A static map of occupied points [m, world frame]. It is indexed once (a
        uniform grid) and every step visits only the cells that can matter, so a
        map of 10⁶ points costs about as much per step as the few hundred points
        near the robot.
    scale_rate : float, optional
        Rate limit [1/s] on the rise of the risk scale, for any method (see Notes);
        None (the default, except for the ``-RL`` methods) for no limit.
    max_data_age : float, optional
        Oldest scan [s] the law may use (see Notes); None for no check.
    dt : float
        Time between steps [s] when :meth:`step` is not given ``t``.
    baseline_params : optional
        Only for a baseline method (see :class:`BaselineController`).

    Raises
    ------
    ValueError
        At construction, for an unknown method, bad parameters, an argument of
        the wrong type, or a bad map (wrong shape, non-finite points, points
        beyond ±10⁹ m); the message names the argument. :meth:`step` never raises.

    Notes
    -----
    *Points.* A step sees the map followed by the latest scan: the result equals
    :func:`vsrc.command` on ``concatenate([map, scan])``, including the tie-break
    by lowest index. A scan passed to :meth:`step` is kept and used by later steps
    until the next one arrives; ``obstacles=None`` means "no new scan this tick",
    while an empty array is a scan that saw nothing (free space within range).

    *Time* is the caller's monotonic clock (``t``), or ``dt`` per step when
    ``t`` is not given. A step whose ``t`` is not a finite number, or is earlier
    than the latest step's, is refused: zero command, status
    :attr:`Status.INVALID_INPUT` and the clock left where it was, so a clock that
    jumps back cannot make old data look new. Call :meth:`reset` after restarting
    the clock. A scan's ``scan_time`` must be finite and not after ``t``.

    *Stale data* (as PX4 Collision Prevention and Nav2's Collision Monitor do):
    with ``max_data_age`` set, a step whose latest scan is older than that — or
    that has had no scan yet — commands zero with status
    :attr:`Status.STALE_DATA`, until a fresh scan arrives. A sensor that returns no
    valid return at all should pass ``None`` (no data), not an empty scan. The
    scan is copied when it is taken, so the caller may reuse its buffer.

    *Rate limiter* (the paper's proposed fix for overshoot, §IV): let
    ``σ_law = min(1, |V_law| / |V_H|)`` be the share of H's command that the law
    allows this tick (1 when the stick is centred). The limiter's scale ``σ``
    follows it down at once and up at most ``scale_rate·Δt`` per step, and the
    command is ``V_law·σ/σ_law``: the same direction, never more than the law in
    either local axis, so the collision guarantee is kept.

    *Tight loops* (a simulator, a 1 kHz control loop): :meth:`step_into` writes
    the result into a preallocated float64 vector ``out`` of length
    :data:`vsrc.core.law.N_OUT` and returns only the :class:`Status`; with the
    same ``out`` every call, tuples of floats for the stick [-1, 1], position [m]
    and velocity [m/s], and each scan a float64 C-contiguous (M, 2) array [m], no
    numpy array is allocated per call: the scan is copied into a buffer the
    controller keeps (grown only when a longer scan arrives) by the compiled law
    itself, in the same pass that reads it, and the law's scratch and candidate
    buffers are the controller's too. Other scan layouts (lists, float32,
    Fortran order, read-only arrays) are converted into a new array first, as
    before. With a new 1,080-point scan every call, :meth:`step_into` costs about
    4.5 µs and :meth:`step` 5 µs (its :class:`Command` builds its arrays only when
    they are read); with 100,000 points both about 0.26 ms (``docs/performance.md``,
    "The law").

    *Override*: ``step(..., override=True)`` bypasses the risk scaling and the
    stale-data stop (the paper's case of sensors seeing an obstacle that is not
    there): the command is H's, with status :attr:`Status.OVERRIDE`. Only a real
    bool counts: ``override="no"`` (or any other non-bool) is refused as invalid
    input, a zero command.

    Examples
    --------
    >>> import numpy as np
    >>> from vsrc import RateController
    >>> wall = np.column_stack([np.linspace(-1, 3, 401), np.full(401, 0.5)])
    >>> ctl = RateController("R3", obstacles=wall)
    >>> cmd = ctl.step(stick=(1.0, 0.5), position=(0.0, 0.0), velocity=(2.0, 1.0))
    >>> cmd.status, bool(cmd.velocity[1] < 2.5)  # pushing toward the wall: slowed
    (<Status.OK: 'ok'>, True)
    >>> bad = ctl.step((0.0, 0.0), (float("nan"), 0.0), (0.0, 0.0))
    >>> bad.status, bad.detail
    (<Status.INVALID_INPUT: 'invalid-input'>, 'position must be finite, got [nan, 0.0]')
    """

    compiled_loop: bool = True
    """Whether a compiled trial loop can run this controller from :meth:`loop_arguments`
    and :meth:`filter_arguments` (True for the laws and the baselines, but for a CBF
    solved by DAQP)."""

    def __new__(cls, method=None, *args, **kwargs):
        # A baseline filter's name makes a BaselineController (same API, its own step).
        if cls is RateController and isinstance(method, str) and method in BASELINE_METHODS:
            cls = BaselineController
        return object.__new__(cls)

    def __init__(
        self,
        method: str,
        params: Params | None = None,
        obstacles=None,
        *,
        scale_rate: float | None = None,
        max_data_age: float | None = None,
        dt: float = 0.01,
        baseline_params=None,
    ):
        if baseline_params is not None:
            raise ValueError(
                f"baseline_params is for the baseline methods ({', '.join(BASELINE_METHODS)}), "
                f"not {method!r}"
            )
        if isinstance(method, str) and method in LIMITED_METHODS:
            self._code = method_code(LIMITED_METHODS[method])
            scale_rate = DEFAULT_SCALE_RATE if scale_rate is None else scale_rate
        else:
            try:
                self._code = method_code(method)
            except ValueError:
                raise ValueError(
                    f"method must be one of {', '.join(ALL_METHODS)}, got {method!r}"
                ) from None
        self.method = method
        self.params = Params() if params is None else params
        if not isinstance(self.params, Params):
            raise ValueError(f"params must be a vsrc.Params, got {type(self.params).__name__}")
        self.scale_rate = _optional_number("scale_rate", scale_rate, "1/s")
        self.max_data_age = _optional_number("max_data_age", max_data_age, "s")
        if dt is None or _optional_number("dt", dt, "s") == 0.0:
            raise ValueError(f"dt must be a finite number > 0 [s], got {dt!r}")
        self.dt = float(dt)
        self._index = GridIndex.build(_map_points(obstacles))
        self._kp = kernel_params(self.params)
        self._out = np.empty(K.N_OUT)  # the kernel's output, reused every step
        # The packed kernel's inputs (the law's parameters and the grid filled in once),
        # its candidate buffer, the buffer the held scan is copied into, and the map.
        self._inp = packed_inputs(self._code, self._kp, self._index)
        self._inp_mv = self._inp.data  # written through struct: faster than setitem
        self._cand = np.empty(1, dtype=np.int64)
        self._hold = np.empty((0, 2))
        self._hold_view = self._hold[:0]  # the held scan: a view of _hold (the last length)
        self._hold_n = 0  # its length
        ix = self._index
        self._map = (ix.points, ix.ids, ix.start, ix.box) if len(ix) else None
        self._entry = _packed_entry()
        self._entry_scan = _scan_entry()
        self._out_ok: np.ndarray = self._out  # the last ``out`` found usable
        self.detail = ""
        self.reset()

    def reset(self) -> None:
        """Forget the held scan, the clock and the limiter's state (a new flight).

        Also the way back after the clock that feeds ``t`` was restarted: until
        then every step earlier than the latest one is refused.
        """
        self._scan = _NO_SCAN
        self._pending: np.ndarray | None = None  # a new scan not yet copied into _scan
        self._scan_time: float | None = None
        self._now: float | None = None
        self._sigma = 1.0

    @property
    def n_map_points(self) -> int:
        """Number of points in the static map."""
        return len(self._index)

    def loop_arguments(self) -> tuple:
        """What a compiled control loop needs to run this controller's law itself:
        ``(code, kernel_params, *map_index_args, scale_rate, max_data_age, dt)``, with
        -1.0 for an unset ``scale_rate`` or ``max_data_age``.

        For simulators that transcribe :meth:`step_into` into compiled code (the
        synthetic pilot's trial loop, ``vsrc.pilots.fastloop``): the law's kernel code,
        its parameters as :func:`vsrc.core.law.kernel_params` gives them, the static
        map's grid (the last nine arguments of ``vsrc.core._kernels.evaluate``), and the
        stale-data and rate-limit settings. The controller's own state (clock, held
        scan, limiter) is not included: such a loop keeps its own. Only for the laws
        (:attr:`compiled_loop`); a :class:`BaselineController` raises
        ``NotImplementedError``.
        """
        return (
            self._code,
            self._kp,
            *self._index.args,
            -1.0 if self.scale_rate is None else self.scale_rate,
            -1.0 if self.max_data_age is None else self.max_data_age,
            self.dt,
        )

    def filter_arguments(self) -> tuple:
        """What a compiled control loop needs to run a baseline filter instead of a law:
        the tuple of ``vsrc.core.baselines._tick.tick``'s filter arguments. For a law,
        those of no filter (code -1), which tells such a loop to run the law of
        :meth:`loop_arguments`."""
        return _NO_FILTER_ARGS()

    def step(
        self,
        stick,
        position,
        velocity,
        obstacles=None,
        *,
        t: float | None = None,
        scan_time: float | None = None,
        override: bool = False,
    ) -> Command:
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
            A new live scan [m, world frame], used with the map from now on. It is
            copied: changing the array afterwards changes nothing.
        t : float, optional
            Time of this tick [s], any monotonic clock; default: the last tick's
            plus ``dt``. A ``t`` earlier than the latest one is refused (see Notes
            of the class).
        scan_time : float, optional
            Time the new scan was taken [s], same clock, finite and not after
            ``t``; default ``t``.
        override : bool
            The operator's explicit override (see the class notes); only a real
            ``bool`` (``True``/``False``, or a numpy bool) is accepted.

        Returns
        -------
        Command
            The command and diagnostics. On bad input the velocity is zero, the
            status :attr:`Status.INVALID_INPUT` and ``detail`` says what was wrong.
        """
        out = self._out
        status = self._step(out, stick, position, velocity, obstacles, t, scan_time, override)
        cmd = _new_command(Command)  # Command.from_kernel, inline
        cmd._v = out.tolist()
        cmd._velocity = cmd._x_axis = cmd._y_axis = cmd._q = _NOT_BUILT
        cmd.status = status
        cmd.detail = self.detail
        return cmd

    def step_into(
        self,
        out: np.ndarray,
        stick,
        position,
        velocity,
        obstacles=None,
        *,
        t: float | None = None,
        scan_time: float | None = None,
        override: bool = False,
    ) -> Status:
        """The allocation-free :meth:`step` for tight loops: fill ``out``, return the status.

        Same inputs, rules and safety behaviour as :meth:`step`; the result goes into
        a caller's array instead of a new :class:`Command`, and in the steady state
        nothing is allocated per call (see the class notes, *Tight loops*).

        Parameters
        ----------
        out : ndarray of float64, shape (vsrc.core.law.N_OUT,)
            Receives the command and diagnostics in the layout of
            :data:`vsrc.core.law.OUT`: ``out[OUT.VX]``, ``out[OUT.VY]`` the commanded
            velocity [m/s, world frame]; ``out[OUT.SCALE_X]``, ``out[OUT.SCALE_Y]``
            the dimensionless scales; ``out[OUT.RISK]``, ``out[OUT.RISK_X]``,
            ``out[OUT.RISK_Y]`` the risks [0, 1]; ``out[OUT.X_AXIS:OUT.X_AXIS + 2]``,
            ``out[OUT.Y_AXIS:OUT.Y_AXIS + 2]`` the local frame (unit vectors);
            ``out[OUT.RISKIEST_POINT:OUT.RISKIEST_POINT + 2]`` ``q*`` [m] when
            ``out[OUT.HAS_RISKIEST_POINT]`` is 1; ``out[OUT.LIMIT]`` the rate limiter's
            factor. A C-contiguous array of exactly this type (reused from call to
            call) takes the fastest path; any other float64 array works, through
            numba's checked dispatch.
        stick, position, velocity, obstacles, t, scan_time, override
            As for :meth:`step`: stick in [-1, 1] (clipped), position [m], velocity
            [m/s], obstacles an (M, 2) scan [m] or None, times [s].

        Returns
        -------
        Status
            As ``Command.status`` of :meth:`step`. On a status other than ``OK``
            and ``OVERRIDE``, ``out`` holds the fail-safe command (zero velocity,
            zero scale, full risk) and :attr:`detail` says why. Never raises.

        Examples
        --------
        >>> import numpy as np
        >>> from vsrc import RateController
        >>> from vsrc.core.law import N_OUT, OUT
        >>> ctl = RateController("R3")
        >>> out = np.empty(N_OUT)  # once, before the loop
        >>> scan = np.array([[0.3, 0.0], [0.3, 0.3]])  # the sensor's buffer [m]
        >>> ctl.step_into(out, (-0.6, 0.2), (0.0, 0.0), (0.0, 0.0), scan)
        <Status.OK: 'ok'>
        >>> out[OUT.VX : OUT.VY + 1].round(6).tolist()  # [m/s]
        [-3.0, 1.0]
        """
        return self._step(out, stick, position, velocity, obstacles, t, scan_time, override)

    def _step(self, out, stick, position, velocity, obstacles, t, scan_time, override) -> Status:
        """:meth:`step_into` with positional arguments (the one implementation).

        The common case (three tuples of floats, a float or no ``t``, a float64 C scan
        or none, no rate limit, no stale-data check) runs inline, without a Python
        call besides the compiled law's; every other case takes the same checks
        through the helpers. Both paths apply the same rules in the same order.
        """
        self.detail = ""
        try:
            # The vectors: three tuples of finite floats, checked in one expression
            # (x - x is 0.0 for a finite x, NaN for inf or NaN); else as_vector.
            if (
                type(stick) is tuple
                and type(position) is tuple
                and type(velocity) is tuple
                and len(stick) == 2
                and len(position) == 2
                and len(velocity) == 2
            ):
                a, b = stick
                c, d = position
                e, f = velocity
                if not (
                    type(a) is type(b) is type(c) is type(d) is type(e) is type(f) is float
                    and (a - a) + (b - b) + (c - c) + (d - d) + (e - e) + (f - f) == 0.0
                ):
                    stick, position, velocity = _vectors(stick, position, velocity)
                    (a, b), (c, d), (e, f) = stick, position, velocity
            else:
                stick, position, velocity = _vectors(stick, position, velocity)
                (a, b), (c, d), (e, f) = stick, position, velocity
            if override is not False and override is not True and type(override) is not _NP_BOOL:
                raise ValueError(f"override must be a bool, got {override!r}")
            # The clock (_advance_clock, inline for t None or a float).
            now = self._now
            if t is None:
                elapsed = self.dt
                self._now = 0.0 if now is None else now + elapsed
            elif type(t) is float and t - t == 0.0 and now is not None and t >= now:
                elapsed = t - now
                self._now = t
            else:
                elapsed = self._advance_clock(t)
            if obstacles is not None:
                if (
                    scan_time is None
                    and type(obstacles) is _NDARRAY
                    and obstacles.dtype is _F8
                    and len(shape := obstacles.shape) == 2
                    and shape[1] == 2
                    and obstacles.flags.carray
                ):  # _take_scan's fast path, inline (the kernel copies the scan)
                    n = shape[0]
                    if n != self._hold_n:
                        self._hold_to(n)
                    self._scan = self._hold_view
                    self._pending = obstacles
                    self._scan_time = self._now
                else:
                    self._take_scan(obstacles, scan_time)
            elif scan_time is not None:
                _check_scan_time(scan_time, self._now)
            if override:
                self._run(out, K.H_CODE, stick, position, velocity)
                return Status.OVERRIDE if out[_BAD_ROW] < 0 else self._bad_scan(out)
            if self.max_data_age is not None and (
                self._scan_time is None or self._clock() - self._scan_time > self.max_data_age
            ):
                self._settle()
                return self._fail_safe(out, Status.STALE_DATA)
            if self._map is None and (out is self._out_ok):  # _run, inline: no map
                if not (e * e + f * f < _INF):  # also NaN
                    raise ValueError(f"velocity is too large to square, got [{e}, {f}]")
                _PACK_STATE(self._inp_mv, 0, self._code, a, b, c, d, e, f)
                pending = self._pending
                if pending is None:
                    bad = self._entry_scan(out, self._inp, self._scan, _NO_HOLD)
                else:
                    bad = self._entry_scan(out, self._inp, pending, self._scan)
                    self._pending = None  # copied
                if not bad:
                    if self.scale_rate is not None:
                        self._limit(out, stick, self.scale_rate * elapsed)
                    return _OK
                return self._bad_scan(out)
            self._run(out, self._code, stick, position, velocity)
        except ValueError as exc:
            self._settle()
            return self._fail_safe(out, Status.INVALID_INPUT, str(exc))
        except Exception as exc:  # a safety filter must not crash the loop
            self._settle()
            return self._fail_safe(out, Status.INTERNAL_ERROR, f"{type(exc).__name__}: {exc}")
        if out[_BAD_ROW] >= 0:
            return self._bad_scan(out)
        if self.scale_rate is not None:
            self._limit(out, stick, self.scale_rate * elapsed)
        return _OK

    def _run(self, out: np.ndarray, code: int, stick, position, velocity) -> None:
        """Call the compiled law (``evaluate_packed``) on validated inputs, into ``out``.

        A new scan (``_pending``) is copied into the held buffer by the kernel itself,
        in the same pass that reads it. ``out`` goes to the undispatched entry only
        once it has been checked to be what the kernel was compiled for.
        """
        vx, vy = velocity
        if not math.isfinite(vx * vx + vy * vy):
            raise ValueError(f"velocity is too large to square, got [{vx}, {vy}]")
        inp = self._inp
        _PACK_STATE(self._inp_mv, 0, code, stick[0], stick[1], position[0], position[1], vx, vy)
        pending = self._pending
        if pending is None:
            src, hold = self._scan, _NO_HOLD
        else:
            src, hold = pending, self._scan
        fast = out is self._out_ok or (kernel_ok(out) and out.shape == (K.N_OUT,))
        if self._map is None:  # no static map: the four-argument kernel
            if fast:
                self._entry_scan(out, inp, src, hold)
                self._out_ok = out
            else:  # not the type the entry was compiled for: numba's checked dispatch
                K.evaluate_scan(out, inp, src, hold)
        elif fast:
            self._entry(out, inp, src, hold, self._cand, *self._map)
            self._out_ok = out
        else:
            K.evaluate_packed(out, inp, src, hold, self._cand, *self._map)
        self._pending = None  # copied
        if inp[K.IN_NEED] > self._cand.shape[0]:
            self._grow()

    def _grow(self) -> None:
        """Make the candidate buffer as large as the last call needed (and some)."""
        need = int(self._inp[K.IN_NEED])
        if need > self._cand.shape[0]:
            self._cand = np.empty(need + need // 2, dtype=np.int64)

    def _settle(self) -> None:
        """Finish taking a new scan that the kernel did not run on (the copy)."""
        if self._pending is not None:
            np.copyto(self._scan, self._pending)
            self._pending = None

    def _clock(self) -> float:
        """The controller's time [s]; only called once a step has set it."""
        assert self._now is not None
        return self._now

    def _advance_clock(self, t: float | None) -> float:
        """Move the controller's clock to ``t`` (or by ``dt``); the time elapsed [s].

        ``ValueError`` (the step is refused, the clock unchanged) for a ``t`` that
        is not a finite number or is earlier than the latest step's.
        """
        if t is None:
            self._now = 0.0 if self._now is None else self._now + self.dt
            return self.dt
        t = _time("t", t)
        if self._now is None:
            self._now = t
            return self.dt
        if t < self._now:
            raise ValueError(
                f"t went backwards: {t!r} s is earlier than the latest step's {self._now!r} s "
                "(call reset() after restarting the clock)"
            )
        elapsed = t - self._now
        self._now = t
        return elapsed

    def _take_scan(self, obstacles, scan_time) -> None:
        """Hold a copy of a new scan and its time (refused: the held scan is dropped).

        A float64 (M, 2) C array is copied into the controller's reusable buffer by
        the kernel as it reads it (``_pending`` until then: :meth:`_run`, or
        :meth:`_settle` when the law does not run this step); anything else is
        converted into a new array here.
        """
        self._scan = _NO_SCAN  # a refused scan leaves nothing behind to reuse
        self._pending = None
        self._scan_time = None
        stamp = self._now if scan_time is None else _check_scan_time(scan_time, self._now)
        if (
            type(obstacles) is np.ndarray
            and obstacles.dtype is _F8
            and obstacles.ndim == 2
            and obstacles.shape[1] == 2
            and obstacles.flags.c_contiguous
            and obstacles.flags.behaved
        ):  # the type the kernel's entry was compiled for (law.kernel_ok)
            n = obstacles.shape[0]
            if n != self._hold_n:
                self._hold_to(n)
            self._scan = self._hold_view
            self._pending = obstacles
        else:
            self._scan = np.array(as_points(obstacles, "scan"), dtype=np.float64, order="C")
        self._scan_time = stamp

    def _hold_to(self, n: int) -> None:
        """Make the held scan's view ``n`` rows long (growing its buffer if need be)."""
        if n > self._hold.shape[0]:
            self._hold = np.empty((n + n // 4, 2))
        self._hold_view = self._hold[:n]
        self._hold_n = n

    def _bad_scan(self, out: np.ndarray) -> Status:
        row = int(out[K.BAD_ROW]) - len(self._index)
        self._scan = _NO_SCAN  # never reuse a bad scan
        self._pending = None
        self._scan_time = None
        return self._fail_safe(
            out, Status.INVALID_INPUT, f"scan must be finite, got a bad point at row {row}"
        )

    def _fail_safe(self, out: np.ndarray, status: Status, detail: str = "") -> Status:
        """Fill ``out`` with the fail-safe command; record ``detail``; return ``status``."""
        fail_safe(out)
        self.detail = detail
        return status

    def _limit(self, out: np.ndarray, stick: tuple[float, float], rise: float) -> None:
        """Apply the rate limiter to the law's command in ``out`` (class notes); ``rise``
        is the most the scale may rise this step (``scale_rate·Δt``)."""
        px = min(max(stick[0], -1.0), 1.0)
        py = min(max(stick[1], -1.0), 1.0)
        p_norm = math.sqrt(px * px + py * py)
        h = self.params.S_c * min(1.0, p_norm / self.params.P_c) * p_norm  # |V_H|
        law = math.sqrt(out[K.VX] * out[K.VX] + out[K.VY] * out[K.VY])
        sigma_law = min(1.0, law / h) if h > 0.0 else 1.0
        self._sigma = min(sigma_law, self._sigma + rise)
        if self._sigma < sigma_law:
            factor = self._sigma / sigma_law
            out[K.VX] *= factor
            out[K.VY] *= factor
            out[K.SCALE_X] *= factor
            out[K.SCALE_Y] *= factor
            out[K.LIMIT] = factor

    def __repr__(self) -> str:
        return f"RateController({self.method!r}, {self.params!r}, map of {len(self._index)} points)"


class BaselineController(RateController):
    """A baseline safety filter of :mod:`vsrc.core.baselines` behind the controller's API.

    Made by ``RateController(name, ...)`` for a name of :data:`BASELINE_METHODS`
    (``isinstance(ctl, RateController)`` holds), or directly. Everything but the law
    is as for the laws: a static map (``obstacles``) and/or a live scan per step, the
    held scan copied when it is taken, the monotonic clock, the stale-data stop
    (``max_data_age``), the override, ``status``/``detail``, :meth:`step` and
    :meth:`step_into`; it never raises in a step.

    Parameters
    ----------
    method : {"PX4-CP", "AP-AVOID", "NAV2-CM", "SERVO", "CBF"}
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
        The filter's parameters (``vsrc.core.baselines.PARAMS[method]``).

    Notes
    -----
    *Points.* Each step the command equals ``vsrc.core.baselines.step(method, stick,
    position, velocity, concatenate([map, scan]), baseline_params)``, the filter on
    the static map followed by the held scan. It is computed on fewer points: those
    that can change it, found in a tree of the map built once (the nearest accepted
    point per angular bin; for NAV2-CM the points its polygons and swept footprint
    can hold; ``vsrc.core.baselines._gather``), so a dense map costs little more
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
    :class:`~vsrc.core.baselines.Diagnostics` of the last tick it ran.

    *Compiled loop.* A step runs one compiled call, ``vsrc.core.baselines._tick.tick``;
    a compiled trial loop (the synthetic pilot's) runs the same call from
    :meth:`filter_arguments`, so the simulator's two paths fly a baseline the same
    to the bit. Not for ``CBFParams(solver="daqp")`` (a Python call per solve):
    :attr:`compiled_loop` is then False, :meth:`loop_arguments` raises
    ``NotImplementedError`` and the simulator flies it through :meth:`step_into`.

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
        from vsrc.core.baselines import FILTERS, PARAMS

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
        self.max_data_age = _optional_number("max_data_age", max_data_age, "s")
        if dt is None or _optional_number("dt", dt, "s") == 0.0:
            raise ValueError(f"dt must be a finite number > 0 [s], got {dt!r}")
        self.dt = float(dt)
        self._filter = FILTERS[method](baseline_params)  # its own scratch buffers
        self.baseline_params = self._filter.params
        self._s_c = float(self.baseline_params.S_c)
        points = np.ascontiguousarray(_map_points(obstacles), dtype=np.float64)
        self._n_map = points.shape[0]
        self._pts = points.copy()  # the map, then room for the held scan
        self._view = self._pts[: self._n_map]  # the map + the held scan
        self._out = np.empty(K.N_OUT)
        self._ran = False
        self._last: tuple = ()  # the last run's stick, state and points read
        self.compiled_loop = not (method == "CBF" and self.baseline_params.solver != "exact")
        self._fa: tuple | None = None
        if self.compiled_loop:
            from vsrc.core.baselines._gather import MapTree
            from vsrc.core.baselines._tick import Scratch, filter_arguments

            self._fa = filter_arguments(method, self.baseline_params, MapTree.build(points))
            self._scratch = Scratch(self._fa, self._n_map, 0)
            self._entry = _tick_entry(self._fa, self._scratch.args)
        self.detail = ""
        self.reset()

    def reset(self) -> None:
        """Forget the held scan and the clock (a new flight); see :meth:`RateController.reset`."""
        self._scan_time: float | None = None
        self._now: float | None = None
        self._hold_rows(0)
        if self._fa is not None:
            self._scratch.args[2][:] = -1  # no search seeds from an earlier flight
            self._scratch.args[16][:] = 0.0  # apstate: AP-AVOID's limit_accel, fresh

    @property
    def n_map_points(self) -> int:
        """Number of points in the static map."""
        return self._n_map

    def loop_arguments(self) -> tuple:
        """As for :meth:`RateController.loop_arguments`, for a loop that runs the filter
        of :meth:`filter_arguments`: no law (code -1, an empty map) and no rate
        limiter; the stale-data setting and ``dt``. ``NotImplementedError`` when
        :attr:`compiled_loop` is False (a CBF solved by DAQP)."""
        self._check_compiled()
        return _baseline_loop_arguments(self.max_data_age, self.dt)

    def filter_arguments(self) -> tuple:
        """The filter's arguments of ``vsrc.core.baselines._tick.tick``: its code,
        parameters, constants and the static map's tree (read, never written).
        ``NotImplementedError`` when :attr:`compiled_loop` is False."""
        return self._check_compiled()

    def _check_compiled(self) -> tuple:
        """The filter's arguments; ``NotImplementedError`` without a compiled loop."""
        if self._fa is None:
            raise NotImplementedError(
                f"{self.method} with solver {self.baseline_params.solver!r} has no compiled "
                "loop (compiled_loop is False); step it with step_into (the simulator's "
                "Python path)"
            )
        return self._fa

    def diagnostics(self):
        """The filter's :class:`~vsrc.core.baselines.Diagnostics` of the last step it
        ran (None before the first); not updated by a refused, stale or override step.
        (The filter's own ``run`` on that step's inputs and the points it read.)"""
        if not self._ran:
            return None
        if self._fa is not None and self._last:
            *state, n, age = self._last
            if self._fa[0] == _PX4_CODE:
                self._filter.run(*state, self._scratch.points(n), data_age=age)
            else:  # AP-AVOID's filter holds the state the tick started from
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
        stamp = self._now if scan_time is None else _check_scan_time(scan_time, self._now)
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
            (sx, sy), (px, py), (vx, vy) = _vectors(stick, position, velocity)
            if override is not False and override is not True and type(override) is not _NP_BOOL:
                raise ValueError(f"override must be a bool, got {override!r}")
            self._advance_clock(t)
            if obstacles is not None:
                self._take_scan(obstacles, scan_time)
            elif scan_time is not None:
                _check_scan_time(scan_time, self._now)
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
                if self._fa[0] == _AP_CODE:  # diagnostics() reruns from this state
                    self._filter.state[:] = sa[16]
                cx, cy, scale, n = self._entry(
                    *self._fa, *sa, self._view[self._n_map :], age, sx, sy, px, py, vx, vy,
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

    def _scratch_for(self, m: int) -> tuple:
        """The filter's scratch buffers, grown for a scan of ``m`` points if needed."""
        scratch = self._scratch
        fa = self._check_compiled()
        if fa[0] == _NAV2_CODE and scratch.args[0].shape[0] < self._n_map + m:
            from vsrc.core.baselines._tick import Scratch

            scratch = self._scratch = Scratch(fa, self._n_map, m + m // 4)
        return scratch.args

    def __repr__(self) -> str:
        return (
            f"RateController({self.method!r}, {self.baseline_params!r}, "
            f"map of {self._n_map} points)"
        )


_NAV2_CODE = 2  # vsrc.core.baselines._tick.CODES["NAV2-CM"] (reads every point of a region)
_PX4_CODE = 0  # CODES["PX4-CP"] (reads the points' age)
_AP_CODE = 1  # CODES["AP-AVOID"] (keeps limit_accel's state in Scratch.args[16])


_TICK_ENTRIES: dict = {}


def _tick_entry(fa: tuple, scratch: tuple):
    """``vsrc.core.baselines._tick.tick`` compiled for the argument types of this
    filter's arguments and scratch (all the controller's own arrays), a held scan (a
    C-contiguous row slice of the controller's buffer) and floats: called without
    numba's type dispatch (about 1 µs of its 41 arguments; their unboxing remains).
    One entry per signature, shared. A call with other types raises, and the step
    fails safe."""
    import numba

    from vsrc.core.baselines._tick import tick

    sig = tuple(numba.typeof(a) for a in (*fa, *scratch, np.empty((0, 2)))) + (numba.float64,) * 7
    entry = _TICK_ENTRIES.get(sig)
    if entry is None:
        entry = _TICK_ENTRIES[sig] = tick.compile(sig)
    return entry


_NO_FILTER: tuple | None = None


def _NO_FILTER_ARGS() -> tuple:
    """``filter_arguments`` of no filter (built once)."""
    global _NO_FILTER
    if _NO_FILTER is None:
        from vsrc.core.baselines._tick import filter_arguments

        _NO_FILTER = filter_arguments(None, None, None)
    return _NO_FILTER


def _baseline_loop_arguments(max_data_age: float | None, dt: float) -> tuple:
    """``loop_arguments`` for a loop that runs a baseline: no law, an empty map."""
    from vsrc.core.law import kernel_params

    return (
        -1,
        kernel_params(Params()),
        *GridIndex.empty().args,
        -1.0,
        -1.0 if max_data_age is None else max_data_age,
        dt,
    )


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


_F8 = np.dtype(np.float64)
_NP_BOOL = np.bool_
_new_command = object.__new__
_NDARRAY = np.ndarray
_OK = Status.OK
_BAD_ROW = K.BAD_ROW
_INF = math.inf
_NO_SCAN = np.empty((0, 2))  # held when there is no scan (writeable: the kernel's type)
_NO_HOLD = np.empty((0, 2))

MAX_COORDINATE: float = 1e9
"""Largest absolute map coordinate [m] a controller accepts (a million kilometres)."""


def fail_safe(out: np.ndarray) -> None:
    """Fill a kernel output vector with the fail-safe command: zero velocity and
    scale, full risk, the world frame, no riskiest point."""
    out[:] = 0.0
    out[K.RISK : K.RISK_Y + 1] = 1.0
    out[K.XAX] = 1.0
    out[K.YAX + 1] = 1.0
    out[K.QSTAR : K.QSTAR + 2] = np.nan
    out[K.LIMIT] = 1.0


def _vectors(stick, position, velocity):
    """The three input vectors as pairs of finite floats (:func:`~vsrc.core.law.as_vector`,
    with the common case, three tuples of floats, checked in one expression)."""
    if (
        type(stick) is tuple
        and type(position) is tuple
        and type(velocity) is tuple
        and len(stick) == 2
        and len(position) == 2
        and len(velocity) == 2
    ):
        a, b = stick
        c, d = position
        e, f = velocity
        if (
            type(a) is type(b) is type(c) is type(d) is type(e) is type(f) is float
            # x - x is 0.0 for a finite x, NaN for inf or NaN
            and (a - a) + (b - b) + (c - c) + (d - d) + (e - e) + (f - f) == 0.0
        ):
            return stick, position, velocity
    return (
        as_vector(stick, "stick"),
        as_vector(position, "position"),
        as_vector(velocity, "velocity"),
    )


def _optional_number(name: str, value, unit: str) -> float | None:
    """``value`` as a float ``>= 0`` (None stays None); ``ValueError`` naming ``name``."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{name} must be a finite number >= 0 [{unit}], got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a finite number >= 0 [{unit}], got {value!r}")
    return value


def _time(name: str, value) -> float:
    """A finite time [s] from a plain number; ``ValueError`` naming ``name`` otherwise."""
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.integer | np.floating
    ):
        raise ValueError(f"{name} must be a finite number [s], got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite [s], got {value!r}")
    return value


def _check_scan_time(scan_time, now: float | None) -> float:
    """A scan's time [s]: finite and not after the step's own time ``now``."""
    stamp = _time("scan_time", scan_time)
    if now is not None and stamp > now:
        raise ValueError(f"scan_time must not be after t: {stamp!r} s > {now!r} s")
    return stamp


def _map_points(obstacles) -> np.ndarray:
    """The static map as (N, 2) finite points within ``MAX_COORDINATE``; ``ValueError``."""
    try:
        points = as_points(obstacles, "obstacles (static map)")
    except ValueError:
        raise
    except Exception as exc:  # e.g. OverflowError from a huge integer
        raise ValueError(
            f"obstacles (static map) must be numbers of shape (N, 2) [m]: {exc}"
        ) from None
    bad = ~(np.isfinite(points).all(axis=1) & (np.abs(points) <= MAX_COORDINATE).all(axis=1))
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"obstacles (static map) must be finite and within ±{MAX_COORDINATE:g} m, "
            f"got {points[row].tolist()} at row {row}"
        )
    return points
