"""The stateful safety filter a control loop holds (docs/method.md §1, §5)."""

from __future__ import annotations

import abc
import math
from typing import NamedTuple

import numpy as np

from vsrc.core import _kernels as K
from vsrc.core.checks import (
    check_scan_time,
    check_time,
    map_points,
    optional_number,
    vectors,
)
from vsrc.core.index import GridIndex, as_points
from vsrc.core.law import (
    _NOT_BUILT,
    _PACK_STATE,
    METHODS,
    Command,
    LawArgs,
    _packed_entry,
    _scan_entry,
    kernel_ok,
    kernel_params,
    law_args,
    method_code,
    packed_inputs,
)
from vsrc.core.params import Params
from vsrc.core.shaper import REGION_SPEEDS, Shaper, aware_args, shape_step
from vsrc.core.status import Status

__all__ = [
    "ALL_METHODS",
    "BASELINE_METHODS",
    "CONTROLLER_METHODS",
    "DEFAULT_SCALE_RATE",
    "Controller",
    "LoopFilter",
    "RateController",
    "make_controller",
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

BASELINE_METHODS: tuple[str, ...] = ("PX4-CP", "AP-AVOID", "NAV2-CM", "SERVO", "CBF", "CBF-ECBF")
"""The baseline safety filters of :mod:`vsrc.baselines`, run behind the controller's API
(:class:`vsrc.baselines.BaselineController`; ``docs/baselines.md``): the five
transcribed from their sources, vsrc's own velocity-level CBF (``CBF``), and the
published exponential CBF at acceleration level (``CBF-ECBF``, since 0.3)."""

ALL_METHODS: tuple[str, ...] = (*CONTROLLER_METHODS, *BASELINE_METHODS)
"""Every method name ``RateController(method, ...)`` accepts: the laws, then the
baseline filters."""


class LoopFilter(NamedTuple):
    """What a compiled trial loop needs to run a controller's filter itself
    (:meth:`Controller.loop_filter`; the engine's loop, :mod:`vsrc.engine.loop`).

    Attributes
    ----------
    law : LawArgs
        The law's kernel code, parameters and static map (:class:`~vsrc.core.law.LawArgs`);
        code -1 when a baseline runs instead.
    baseline : tuple
        The baseline's arguments of ``vsrc.baselines._tick.tick`` (its
        :class:`~vsrc.baselines._tick.FilterArgs`); code -1 when the law runs.
    scale_rate : float
        The rate limiter's rise limit [1/s]; -1 for none.
    max_data_age : float
        The stale-data limit [s]; -1 for none.
    dt : float
        The controller's ``dt`` [s] (the elapsed time of a first step).
    aware : ndarray
        The vehicle's options (:func:`~vsrc.core.shaper.aware_args`): ``[accel, jerk,
        region_max]``, ``accel`` -1 without a shaper.
    """

    law: LawArgs
    baseline: tuple
    scale_rate: float
    max_data_age: float
    dt: float
    aware: np.ndarray


class Controller(abc.ABC):
    """The safety filter's API, shared by the laws (:class:`RateController`) and the
    baseline filters (:class:`vsrc.baselines.BaselineController`).

    A controller holds a static map, the latest live scan, a monotonic clock and the
    stale-data stop; :meth:`step` (a :class:`~vsrc.core.law.Command`) and
    :meth:`step_into` (into a vector, for tight loops) run one control tick and never
    raise: bad input gives a zero command with a :class:`Status`. Build one with
    :func:`make_controller` (or ``RateController(name, ...)``, which accepts every
    method name). The rules of the clock, the scan and the override are those of
    :class:`RateController` (its Notes).

    Attributes
    ----------
    method : str
    params : Params
    dt : float
        Time between steps [s] when :meth:`step` is not given ``t``.
    detail : str
        What was wrong on the last step, for a status other than ``OK`` and ``OVERRIDE``.
    """

    method: str
    params: Params
    detail: str
    dt: float
    _out: np.ndarray
    _now: float | None

    compiled_loop: bool = True
    """Whether a compiled trial loop can run this controller from :meth:`loop_filter`
    (True for the laws and the baselines, but for a CBF solved by DAQP)."""

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget the held scan, the clock and any memory of the filter (a new flight)."""

    @property
    @abc.abstractmethod
    def n_map_points(self) -> int:
        """Number of points in the static map."""

    @abc.abstractmethod
    def loop_filter(self) -> LoopFilter:
        """What a compiled trial loop needs to run this filter (:class:`LoopFilter`)."""

    @abc.abstractmethod
    def _step(self, out, stick, position, velocity, obstacles, t, scan_time, override) -> Status:
        """The one implementation of :meth:`step_into`, with positional arguments."""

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

    def _clock(self) -> float:
        """The controller's time [s]; only called once a step has set it."""
        assert self._now is not None
        return self._now

    def _advance_clock(self, t: float | None) -> float:
        """Move the controller's clock to ``t`` (or by ``dt``); the time elapsed [s]
        (:func:`advance_clock`)."""
        return advance_clock(self, t)

    def _fail_safe(self, out: np.ndarray, status: Status, detail: str = "") -> Status:
        """Fill ``out`` with the fail-safe command; record ``detail``; return ``status``."""
        fail_safe(out)
        self.detail = detail
        return status


class RateController(Controller):
    """A rate-control law with a static obstacle map, stepped once per control tick.

    Parameters
    ----------
    method : {"C", "H", "R1", "R2", "R3", "R1-RL", "R2-RL", "R3-RL", "PX4-CP", \
"AP-AVOID", "NAV2-CM", "SERVO", "CBF"}
        The law (see :func:`vsrc.command`); ``"R3-RL"`` is R3 with the rate
        limiter at :data:`DEFAULT_SCALE_RATE` (likewise ``"R1-RL"``, ``"R2-RL"``).
        A baseline filter's name (:data:`BASELINE_METHODS`) returns
        :func:`make_controller`'s :class:`~vsrc.baselines.BaselineController`: the
        same API (:class:`Controller`) around that filter.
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
        Only for a baseline method (see :class:`~vsrc.baselines.BaselineController`).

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

    scale_rate: float | None
    max_data_age: float | None
    shaper: Shaper | None
    region_speed: str
    _code: int

    def __new__(cls, method=None, *args, **kwargs):
        # RateController(name, ...) accepts every method name: a baseline's is built by
        # the factory (a BaselineController, not a subclass: nothing is swapped); and
        # every dimension: dims=3, or a static map of (N, 3) points, gives the 3D
        # controller (vsrc.core.controller3d).
        if cls is RateController and isinstance(method, str) and method in BASELINE_METHODS:
            if _wants_3d(args, kwargs):  # the baseline's 3D form, or why it has none
                from vsrc.baselines.controller_3d import BaselineController3D

                kwargs.pop("dims", None)
                return BaselineController3D(method, *args, **kwargs)
            return make_controller(method, *args, **kwargs)
        if cls is RateController and _wants_3d(args, kwargs):
            from vsrc.core.controller3d import RateController3D

            kwargs.pop("dims", None)
            return RateController3D(method, *args, **kwargs)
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
        shaper: Shaper | None = None,
        region_speed: str = "current",
        dims: int = 2,
    ):
        if dims != 2:  # 3 is RateController3D's (__new__)
            raise ValueError(f"dims must be 2 or 3, got {dims!r}")
        if baseline_params is not None:
            raise ValueError(
                f"baseline_params is for the baseline methods ({', '.join(BASELINE_METHODS)}), "
                f"not {method!r}"
            )
        configure_law(self, method, params, scale_rate, max_data_age, dt, shaper, region_speed,
                      ", ".join(ALL_METHODS))  # fmt: skip
        self._shape = np.zeros(4)  # the shaped command and its acceleration
        if shaper is not None or region_speed != "current":
            self._step = self._step_vehicle  # type: ignore[method-assign]
        self._index = GridIndex.build(map_points(obstacles))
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
        # The undispatched kernel entries, loaded on the first step that needs one (a
        # simulator that flies this controller's law in its own compiled loop never does).
        self._entry = build_on_first_call(self, "_entry", _packed_entry)
        self._entry_scan = build_on_first_call(self, "_entry_scan", _scan_entry)
        self._out_ok: np.ndarray = self._out  # the last ``out`` found usable
        self.detail = ""
        self.reset()

    @classmethod
    def from_config(cls, path, method: str, obstacles=None, **options) -> Controller:
        """The controller ``--config FILE`` makes on the command line: the file's
        ``[params]`` and ``[controller]`` tables (:mod:`vsrc.core.config_file`; its
        ``[population]`` is a study's, not the filter's), for ``method``, with the
        static map ``obstacles``. ``options`` (RateController's keywords) win over the
        file. A baseline's name gives its :class:`~vsrc.baselines.BaselineController`,
        which takes no ``[controller]`` options.

        Raises
        ------
        ConfigError
            (a ``ValueError``) naming the file, the table and the key."""
        from vsrc.core.config_file import controller_options, read_config

        _, law, controller = read_config(path)
        chosen = {**controller_options(controller, str(path)), **options}
        if method in BASELINE_METHODS and controller:
            from vsrc.core.config_file import ConfigError

            raise ConfigError(
                f"{path}: [controller]: the filter's options are for the laws, not the "
                f"baseline {method}"
            )
        return make_controller(method, Params(**law), obstacles, **chosen)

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
        self._shape[:] = 0.0

    @property
    def n_map_points(self) -> int:
        """Number of points in the static map."""
        return len(self._index)

    def loop_filter(self) -> LoopFilter:
        """What a compiled trial loop needs to run this controller's law itself (the
        engine's loop, :mod:`vsrc.engine.loop`, a transcription of :meth:`step_into`):
        the law's kernel code, parameters and static map, no baseline, and the
        rate-limit and stale-data settings (-1 for unset). The controller's own state
        (clock, held scan, limiter) is not included: such a loop keeps its own."""
        from vsrc.baselines._tick import no_filter

        return LoopFilter(
            law_args(self._code, self.params, self._index),
            no_filter(),
            -1.0 if self.scale_rate is None else self.scale_rate,
            -1.0 if self.max_data_age is None else self.max_data_age,
            self.dt,
            aware_args(self.shaper, self.region_speed),
        )

    def _region(self, velocity):
        """The velocity the region is built on under ``region_speed="max"``
        (:func:`~vsrc.core.shaper.region_velocity`'s rule, in Python: no compiled call
        for two comparisons): the command last sent if it is faster, else ``velocity``
        as given. A bad velocity (NaN, inf, a wrong length or type) is returned as is,
        for the law's own checks to refuse with their message."""
        try:
            vx, vy = float(velocity[0]), float(velocity[1])
            if len(velocity) != 2:
                return velocity
        except (TypeError, ValueError, IndexError):
            return velocity
        ux, uy = float(self._shape[0]), float(self._shape[1])
        return (ux, uy) if ux * ux + uy * uy > vx * vx + vy * vy else velocity

    def _step_vehicle(
        self, out, stick, position, velocity, obstacles, t, scan_time, override
    ) -> Status:
        """:meth:`_step` with the vehicle's options (``shaper``, ``region_speed``;
        :mod:`vsrc.core.shaper`): the law sees the region's velocity, and its output is
        shaped. A fail-safe step sends zero at once and restarts the shaper from zero."""
        shape = self._shape
        now = self._now
        law_velocity = velocity if self.region_speed != "max" else self._region(velocity)
        status = self._step_law(
            out, stick, position, law_velocity, obstacles, t, scan_time, override
        )
        if status is not Status.OK and status is not Status.OVERRIDE:
            shape[:] = 0.0
            return status
        if self.shaper is not None:
            elapsed = self.dt if now is None or self._now is None else self._now - now
            if elapsed > 0.0:
                ux, uy = shape_step(self.shaper.accel, self.shaper.jerk, shape, out[K.VX],
                                    out[K.VY], elapsed)  # fmt: skip
            else:
                ux, uy = shape[0], shape[1]
            out[K.VX] = ux
            out[K.VY] = uy
        else:
            shape[0] = out[K.VX]
            shape[1] = out[K.VY]
        return status

    def _step(self, out, stick, position, velocity, obstacles, t, scan_time, override) -> Status:
        """:meth:`step_into` with positional arguments (the one implementation; with the
        vehicle's options, :meth:`_step_vehicle` takes its place and calls this one).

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
                    stick, position, velocity = vectors(stick, position, velocity)
                    (a, b), (c, d), (e, f) = stick, position, velocity
            else:
                stick, position, velocity = vectors(stick, position, velocity)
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
                check_scan_time(scan_time, self._now)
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
            detail = str(exc)
            if detail.endswith("got shape (3,)") or (
                "(N, 2)" in detail and detail.endswith(", 3)")
            ):
                detail += " (this controller is 2D: RateController(..., dims=3) flies in 3D)"
            return self._fail_safe(out, Status.INVALID_INPUT, detail)
        except Exception as exc:  # a safety filter must not crash the loop
            self._settle()
            return self._fail_safe(out, Status.INTERNAL_ERROR, f"{type(exc).__name__}: {exc}")
        if out[_BAD_ROW] >= 0:
            return self._bad_scan(out)
        if self.scale_rate is not None:
            self._limit(out, stick, self.scale_rate * elapsed)
        return _OK

    _step_law = _step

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
        stamp = self._now if scan_time is None else check_scan_time(scan_time, self._now)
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


def advance_clock(ctl, t: float | None) -> float:
    """Move a controller's clock (its ``_now``, ``dt``) to ``t`` (or by ``dt``); the time
    elapsed [s] (``dt`` for a first step).

    ``ValueError`` (the step is refused, the clock unchanged) for a ``t`` that is not a
    finite number or is earlier than the latest step's.
    """
    if t is None:
        ctl._now = 0.0 if ctl._now is None else ctl._now + ctl.dt
        return ctl.dt
    t = check_time("t", t)
    if ctl._now is None:
        ctl._now = t
        return ctl.dt
    if t < ctl._now:
        raise ValueError(
            f"t went backwards: {t!r} s is earlier than the latest step's {ctl._now!r} s "
            "(call reset() after restarting the clock)"
        )
    elapsed = t - ctl._now
    ctl._now = t
    return elapsed


def configure_law(ctl, method, params, scale_rate, max_data_age, dt, shaper, region_speed,
                  names: str) -> None:  # fmt: skip
    """Check a law controller's options and set them on ``ctl`` (its ``_code``,
    ``method``, ``params``, ``scale_rate``, ``max_data_age``, ``dt``, ``shaper``,
    ``region_speed``): the rules :class:`RateController` and the 3D controller share.
    ``names`` lists the methods the controller takes, for the error."""
    if isinstance(method, str) and method in LIMITED_METHODS:
        ctl._code = method_code(LIMITED_METHODS[method])
        scale_rate = DEFAULT_SCALE_RATE if scale_rate is None else scale_rate
    else:
        try:
            ctl._code = method_code(method)
        except ValueError:
            raise ValueError(f"method must be one of {names}, got {method!r}") from None
    ctl.method = method
    ctl.params = Params() if params is None else params
    if not isinstance(ctl.params, Params):
        raise ValueError(f"params must be a vsrc.Params, got {type(ctl.params).__name__}")
    ctl.scale_rate = optional_number("scale_rate", scale_rate, "1/s")
    ctl.max_data_age = optional_number("max_data_age", max_data_age, "s")
    if dt is None or optional_number("dt", dt, "s") == 0.0:
        raise ValueError(f"dt must be a finite number > 0 [s], got {dt!r}")
    ctl.dt = float(dt)
    if shaper is not None and not isinstance(shaper, Shaper):
        raise ValueError(f"shaper must be a vsrc.Shaper or None, got {shaper!r}")
    if region_speed not in REGION_SPEEDS:
        raise ValueError(
            f"region_speed must be one of {', '.join(REGION_SPEEDS)}, got {region_speed!r}"
        )
    ctl.shaper = shaper
    ctl.region_speed = region_speed


def _wants_3d(args: tuple, kwargs: dict) -> bool:
    """Whether ``RateController(method, *args, **kwargs)`` is a 3D controller: ``dims=3``
    (anything else but 2 is refused by ``__init__``), or a static map of three columns
    with no ``dims`` given."""
    dims = kwargs.get("dims")
    if dims is not None:
        return dims == 3 and type(dims) is int
    obstacles = kwargs.get("obstacles", args[1] if len(args) > 1 else None)
    if obstacles is None:
        return False
    try:
        shape = np.shape(obstacles)
    except (TypeError, ValueError):
        return False
    return len(shape) == 2 and shape[1] == 3 and shape[0] > 0


def build_on_first_call(owner: object, name: str, make):
    """A stand-in for ``owner.<name>``, an entry that ``make()`` builds: the first call
    builds it, puts it in its place and calls it; later calls go straight to it."""

    def first(*args):
        entry = make()
        setattr(owner, name, entry)
        return entry(*args)

    return first


def make_controller(method: str, params=None, obstacles=None, **options) -> Controller:
    """The controller for any method name: a :class:`RateController` for a law, a
    :class:`vsrc.baselines.BaselineController` for a baseline filter.

    Parameters
    ----------
    method : str
        One of :data:`ALL_METHODS`.
    params, obstacles, **options
        As for :class:`RateController` (``scale_rate``, ``max_data_age``, ``dt``) or
        :class:`~vsrc.baselines.BaselineController` (also ``baseline_params``).

    Examples
    --------
    >>> from vsrc.core.controller import make_controller
    >>> type(make_controller("R3")).__name__, type(make_controller("SERVO")).__name__
    ('RateController', 'BaselineController')
    """
    if isinstance(method, str) and method in BASELINE_METHODS:
        from vsrc.baselines.controller import BaselineController

        return BaselineController(method, params, obstacles, **options)
    return RateController(method, params, obstacles, **options)


_F8 = np.dtype(np.float64)
_NP_BOOL = np.bool_
_new_command = object.__new__
_NDARRAY = np.ndarray
_OK = Status.OK
_BAD_ROW = K.BAD_ROW
_INF = math.inf
_NO_SCAN = np.empty((0, 2))  # held when there is no scan (writeable: the kernel's type)
_NO_HOLD = np.empty((0, 2))


def fail_safe(out: np.ndarray) -> None:
    """Fill a kernel output vector with the fail-safe command: zero velocity and
    scale, full risk, the world frame, no riskiest point."""
    out[:] = 0.0
    out[K.RISK : K.RISK_Y + 1] = 1.0
    out[K.XAX] = 1.0
    out[K.YAX + 1] = 1.0
    out[K.QSTAR : K.QSTAR + 2] = np.nan
    out[K.LIMIT] = 1.0
