"""The five rate-control laws C, H, R1, R2, R3 as pure functions (docs/method.md §5)."""

from __future__ import annotations

import functools
import math
import struct
import threading
from typing import Any, NamedTuple

import numpy as np

from vsrc.core import _kernels as K
from vsrc.core.index import GridArgs, GridIndex, as_points
from vsrc.core.params import Params
from vsrc.core.status import Status

__all__ = ["METHODS", "N_OUT", "OUT", "Command", "LawArgs", "command", "evaluate"]

METHODS: tuple[str, ...] = tuple(K.METHOD_CODES)
"""The paper's method names, in the paper's order."""

N_OUT = K.N_OUT
"""Length of the kernel's output vector (see :meth:`RateController.step_into`)."""


class OUT:
    """Indices into the kernel's output vector."""

    VX, VY = K.VX, K.VY  # commanded velocity [m/s]
    SCALE_X, SCALE_Y = K.SCALE_X, K.SCALE_Y
    RISK, RISK_X, RISK_Y = K.RISK, K.RISK_X, K.RISK_Y
    X_AXIS, Y_AXIS, RISKIEST_POINT = K.XAX, K.YAX, K.QSTAR  # two slots each
    HAS_RISKIEST_POINT = K.HAS_QSTAR
    LIMIT = K.LIMIT  # factor the rate limiter applied to the law's command, in [0, 1]


_DEFAULT_PARAMS = Params()
_NO_MAP = GridIndex.empty()


_NOT_BUILT = object()  # a Command's array not yet built from its values


def _scalar(index: int, doc: str) -> property:
    """A float attribute of :class:`Command` kept in its value list at ``index``."""

    def get(self) -> float:
        return self._v[index]

    def set(self, value) -> None:
        self._v[index] = value

    return property(get, set, doc=doc)


class Command:
    """One tick's commanded velocity and the diagnostics behind it.

    Attributes
    ----------
    velocity : ndarray, shape (2,)
        Commanded velocity ``V_d`` [m/s, world frame].
    scale_x, scale_y : float
        Dimensionless scale along the local axes, ``S_x / S_c`` and ``S_y / S_c``
        (``S_h·(1 - C_rx)`` for R2/R3, ``S_h·(1 - C_r)`` on both for R1, ``S_h``
        for H, 1 for C), each in [0, 1].
    risk : float
        Overall risk ``C_r = max_q C(q)`` in [0, 1], computed for every method.
    risk_x, risk_y : float
        The risks the law used along x̂ and ŷ (``C_rx, C_ry`` for R2/R3, ``C_r``
        for R1, 0 for C and H).
    x_axis, y_axis : ndarray, shape (2,)
        The local frame of R2/R3; the world axes for C, H, R1 or when no point
        is within reach.
    riskiest_point : ndarray, shape (2,) or None
        ``q*`` [m], or None when no point has risk above 0.
    status : Status
        :attr:`Status.OK`; :attr:`Status.OVERRIDE` when the operator bypassed the
        risk scaling; or why the command was forced to zero
        (:attr:`Status.INVALID_INPUT`, :attr:`Status.STALE_DATA`,
        :attr:`Status.INTERNAL_ERROR`). A ``str`` enum: ``status == "ok"`` works.
    limit : float
        Factor in [0, 1] by which :class:`RateController`'s rate limiter cut the
        law's command this tick (1: not limited).
    detail : str
        What was wrong, for a status other than ``OK`` and ``OVERRIDE`` (``""``
        otherwise), e.g. ``"position must be finite, got [nan, 0.0]"``.

    Notes
    -----
    Built from the kernel's output vector as one list of floats; the arrays
    (``velocity``, ``x_axis``, ``y_axis``, ``riskiest_point``) are made from it the
    first time they are read and then kept, so a command whose arrays are never
    read costs no array (:meth:`RateController.step` builds one every tick). Every
    attribute may be set, as on the dataclass this was; two commands are equal only
    if they are the same object.
    """

    __slots__ = ("_v", "_velocity", "_x_axis", "_y_axis", "_q", "status", "detail")
    _v: list[float]  # the kernel's output vector, as floats
    _velocity: Any  # each array, or _NOT_BUILT until first read
    _x_axis: Any
    _y_axis: Any
    _q: Any
    status: Status
    detail: str

    def __init__(
        self,
        velocity,
        scale_x: float,
        scale_y: float,
        risk: float,
        risk_x: float,
        risk_y: float,
        x_axis,
        y_axis,
        riskiest_point,
        status: Status = Status.OK,
        limit: float = 1.0,
        detail: str = "",
    ) -> None:
        v = [0.0] * K.N_OUT
        self._v = v
        self.velocity = velocity
        self.x_axis = x_axis
        self.y_axis = y_axis
        self.riskiest_point = riskiest_point
        self.scale_x, self.scale_y = scale_x, scale_y
        self.risk, self.risk_x, self.risk_y = risk, risk_x, risk_y
        self.limit = limit
        self.status = status
        self.detail = detail

    @classmethod
    def from_kernel(cls, out: np.ndarray, status: Status = Status.OK, detail: str = "") -> Command:
        """Build from the kernel's output vector (copied: ``out`` may be reused)."""
        cmd = _new(cls)
        cmd._v = out.tolist()
        cmd._velocity = cmd._x_axis = cmd._y_axis = cmd._q = _NOT_BUILT
        cmd.status = status
        cmd.detail = detail
        return cmd

    # The arrays: built from the values on first use, then kept (and settable).
    @property
    def velocity(self) -> np.ndarray:
        a = self._velocity
        if a is _NOT_BUILT:
            a = self._velocity = np.array(self._v[K.VX : K.VY + 1])
        return a

    @velocity.setter
    def velocity(self, value) -> None:
        self._velocity = value

    @property
    def x_axis(self) -> np.ndarray:
        a = self._x_axis
        if a is _NOT_BUILT:
            a = self._x_axis = np.array(self._v[K.XAX : K.XAX + 2])
        return a

    @x_axis.setter
    def x_axis(self, value) -> None:
        self._x_axis = value

    @property
    def y_axis(self) -> np.ndarray:
        a = self._y_axis
        if a is _NOT_BUILT:
            a = self._y_axis = np.array(self._v[K.YAX : K.YAX + 2])
        return a

    @y_axis.setter
    def y_axis(self, value) -> None:
        self._y_axis = value

    @property
    def riskiest_point(self) -> np.ndarray | None:
        a = self._q
        if a is _NOT_BUILT:
            v = self._v
            a = self._q = np.array(v[K.QSTAR : K.QSTAR + 2]) if v[K.HAS_QSTAR] else None
        return a

    @riskiest_point.setter
    def riskiest_point(self, value) -> None:
        self._q = value

    # The scalars: kept in the value list.
    scale_x = _scalar(K.SCALE_X, "Scale along x̂, ``S_x / S_c`` [1].")
    scale_y = _scalar(K.SCALE_Y, "Scale along ŷ, ``S_y / S_c`` [1].")
    risk = _scalar(K.RISK, "Overall risk ``C_r`` [0, 1].")
    risk_x = _scalar(K.RISK_X, "Risk the law used along x̂ [0, 1].")
    risk_y = _scalar(K.RISK_Y, "Risk the law used along ŷ [0, 1].")
    limit = _scalar(K.LIMIT, "Factor the rate limiter applied [0, 1].")

    @property
    def ok(self) -> bool:
        """True when the law ran normally."""
        return self.status is Status.OK

    @property
    def message(self) -> str:
        """The status and its detail in one line: ``"invalid-input: stick must …"``."""
        return f"{self.status}: {self.detail}" if self.detail else str(self.status)

    def __reduce__(self):
        # Pickled and copied by its public attributes (the sentinel is not picklable).
        return (Command, tuple(getattr(self, name) for name in _COMMAND_FIELDS))

    def __repr__(self) -> str:
        fields = ", ".join(f"{name}={getattr(self, name)!r}" for name in _COMMAND_FIELDS)
        return f"Command({fields})"


_COMMAND_FIELDS = (
    "velocity", "scale_x", "scale_y", "risk", "risk_x", "risk_y", "x_axis", "y_axis",
    "riskiest_point", "status", "limit", "detail",
)  # fmt: skip
_new = object.__new__


def method_code(method: str) -> int:
    """The kernel's code for ``method``; ``ValueError`` listing the valid names."""
    try:
        return K.METHOD_CODES[method]
    except (KeyError, TypeError):
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}") from None


def as_vector(value, name: str) -> tuple[float, float]:
    """Two finite floats from an array-like of shape (2,); ``ValueError`` naming ``name``."""
    if type(value) is tuple and len(value) == 2:  # the common case, kept cheap
        x, y = value
        if type(x) in _PLAIN_NUMBERS and type(y) in _PLAIN_NUMBERS:
            x, y = float(x), float(y)
            if math.isfinite(x) and math.isfinite(y):
                return x, y
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be two numbers, got {value!r}") from None
    if a.shape != (2,):
        raise ValueError(f"{name} must have shape (2,), got shape {a.shape}")
    x, y = a.tolist()
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{name} must be finite, got [{x}, {y}]")
    return x, y


_PLAIN_NUMBERS = (float, int, np.float64)


@functools.lru_cache(maxsize=64)
def kernel_params(params: Params) -> tuple[float, ...]:
    """The law parameters in the kernel's order (region radius = robot radius + margin)."""
    return (
        float(params.S_c),
        float(params.P_c),
        float(params.robot_radius + params.margin),
        float(params.a_max),
        float(params.d_c),
        float(params.s_d),
        float(params.latency),
    )


class LawArgs(NamedTuple):
    """A law as the compiled kernel :func:`vsrc.core._kernels.evaluate` takes it.

    Attributes
    ----------
    code : int
        The method's kernel code (:func:`method_code`); -1 for no law.
    params : tuple of float
        :func:`kernel_params`: ``(S_c, P_c, R + margin, a_max, d_c, s_d, latency)``.
    grid : GridArgs
        The static map's grid (:attr:`vsrc.core.index.GridIndex.args`).
    """

    code: int
    params: tuple[float, ...]
    grid: GridArgs


def law_args(code: int, params: Params, index: GridIndex) -> LawArgs:
    """The :class:`LawArgs` of law ``code`` with ``params`` and the map ``index``."""
    return LawArgs(int(code), kernel_params(params), index.args)


_KERNEL_TYPES = None

assert (K.IN_CODE, K.IN_STICK, K.IN_POS, K.IN_VEL) == (0, 1, 3, 5)
_PACK_STATE = struct.Struct("=7d").pack_into
"""Write (code, stick, position, velocity) into an input vector's first seven slots
through a memoryview: ``_PACK_STATE(memoryview(inp), 0, code, Px, Py, px, py, vx, vy)``
(one call instead of seven numpy item assignments)."""


def _packed_entry():
    """The compiled :func:`~vsrc.core._kernels.evaluate_packed` for the argument types
    every caller here passes (float64 C arrays), called without numba's dispatch."""
    global _KERNEL_TYPES
    if _KERNEL_TYPES is None:
        import numba

        f2 = numba.typeof(np.empty((1, 2)))
        f1 = numba.typeof(np.empty(1))
        i1 = numba.typeof(np.empty(1, dtype=np.int64))
        f4 = numba.typeof(np.empty((1, 4)))
        _KERNEL_TYPES = K.evaluate_packed.compile((f1, f1, f2, f2, i1, f2, i1, i1, f4))
    return _KERNEL_TYPES


_SCAN_ENTRY = None


def _scan_entry():
    """The compiled :func:`~vsrc.core._kernels.evaluate_scan` (no map), undispatched."""
    global _SCAN_ENTRY
    if _SCAN_ENTRY is None:
        import numba

        f2 = numba.typeof(np.empty((1, 2)))
        f1 = numba.typeof(np.empty(1))
        _SCAN_ENTRY = K.evaluate_scan.compile((f1, f1, f2, f2))
    return _SCAN_ENTRY


def kernel_ok(a: np.ndarray) -> bool:
    """Whether ``a`` (float64, 2-D or 1-D) may go to the undispatched kernel entry:
    a plain, C-contiguous, aligned, writeable ndarray (the types it was compiled for)."""
    f = a.flags
    return type(a) is np.ndarray and a.dtype == np.float64 and f.c_contiguous and f.behaved


def packed_inputs(code: int, kparams: tuple[float, ...], index: GridIndex) -> np.ndarray:
    """A new input vector for :func:`~vsrc.core._kernels.evaluate_packed`: the method
    code, the law's parameters and the map's grid filled in; the state slots zero."""
    inp = np.zeros(K.N_IN)
    inp[K.IN_CODE] = code
    inp[K.IN_PARAMS : K.IN_PARAMS + 7] = kparams
    _, _, _, _, x0, y0, cell, nx, ny = index.args
    inp[K.IN_GRID : K.IN_GRID + 5] = (x0, y0, cell, nx, ny)
    return inp


class _Scratch(threading.local):
    """Per-thread buffers of :func:`command` and :func:`evaluate` (reused, never shared
    between threads)."""

    def __init__(self) -> None:
        self.inp = packed_inputs(0, kernel_params(_DEFAULT_PARAMS), _NO_MAP)
        self.mv = self.inp.data
        self.params = _DEFAULT_PARAMS
        self.cand = np.empty(1, dtype=np.int64)


_SCRATCH = _Scratch()
_NO_HOLD = np.empty((0, 2))


def run_kernel(
    code: int,
    stick: tuple[float, float],
    position: tuple[float, float],
    velocity: tuple[float, float],
    scan: np.ndarray,
    index: GridIndex,
    params: Params,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Call the compiled law on validated inputs; returns the kernel's output vector.

    ``params`` are the law's parameters. The kernel clips the
    stick (docs/method.md §2); ``velocity`` must square to a finite number. ``out``, if given,
    is a float64 array of shape (N_OUT,) that receives it.
    """
    if not math.isfinite(velocity[0] * velocity[0] + velocity[1] * velocity[1]):
        raise ValueError(f"velocity is too large to square, got [{velocity[0]}, {velocity[1]}]")
    if out is None:
        out = np.empty(K.N_OUT)
    K.evaluate(out, law_args(code, params, index), *stick, *position, *velocity, scan)
    return out


def _run(method, stick, position, velocity, obstacles, params) -> np.ndarray:
    code = method_code(method)
    Px, Py = as_vector(stick, "stick")  # clipped in the kernel
    px, py = as_vector(position, "position")
    vx, vy = as_vector(velocity, "velocity")
    scan = as_points(obstacles)
    if params is None:
        params = _DEFAULT_PARAMS
    elif not isinstance(params, Params):
        raise ValueError(f"params must be a vsrc.Params, got {type(params).__name__}")
    if not math.isfinite(vx * vx + vy * vy):
        raise ValueError(f"velocity is too large to square, got [{vx}, {vy}]")
    out = np.empty(K.N_OUT)
    sc = _SCRATCH
    inp = sc.inp
    if params is not sc.params:  # Params is frozen: the same object, the same numbers
        inp[K.IN_PARAMS : K.IN_PARAMS + 7] = kernel_params(params)
        sc.params = params
    _PACK_STATE(sc.mv, 0, code, Px, Py, px, py, vx, vy)
    if not kernel_ok(scan):  # read-only (e.g. no obstacles), unaligned: a plain copy,
        scan = np.array(scan, dtype=np.float64, order="C")  # not a new compilation
    _scan_entry()(out, inp, scan, _NO_HOLD)
    if out[K.BAD_ROW] >= 0:
        row = int(out[K.BAD_ROW])
        raise ValueError(f"obstacles must be finite, got {scan[row].tolist()} at row {row}")
    return out


def evaluate(
    method: str,
    stick,
    position,
    velocity,
    obstacles=None,
    params: Params | None = None,
) -> Command:
    """Evaluate a law and return the command with its diagnostics.

    Same arguments and rules as :func:`command`; returns a :class:`Command`.
    """
    if not _stick3(stick):
        try:
            return Command.from_kernel(_run(method, stick, position, velocity, obstacles, params))
        except ValueError:
            if not _is_3d(stick, position, velocity, obstacles):
                raise
    from vsrc.core.law3d import evaluate3

    return evaluate3(method, stick, position, velocity, obstacles, params)


def command(
    method: str,
    stick,
    position,
    velocity,
    obstacles=None,
    params: Params | None = None,
) -> np.ndarray:
    """Commanded velocity of a variable-scaling rate-control law (docs/method.md §5).

    Parameters
    ----------
    method : {"C", "H", "R1", "R2", "R3"}
        The law: constant scale, human scale, overall risk, directional risk,
        directional risk on the pushed side only.
    stick : array_like, shape (2,)
        Stick deflection, each axis in [-1, 1] (values outside are clipped).
    position : array_like, shape (2,)
        Robot position ``p`` [m, world frame].
    velocity : array_like, shape (2,)
        The robot's current (actual) velocity ``V`` [m/s, world frame].
    obstacles : array_like, shape (N, 2), optional
        Occupied points ``Q`` [m, world frame]; N may be 0.
    params : Params, optional
        Law parameters; Table I defaults when omitted.

    Returns
    -------
    ndarray, shape (2,)
        Commanded velocity ``V_d`` [m/s, world frame].

    Raises
    ------
    ValueError
        For an unknown method, a wrong shape or a non-finite number; the message
        says which argument and what was wrong.

    Notes
    -----
    ``V_d = S_c·S_h·[(1 - C_rx)(P·x̂)x̂ + (1 - C_ry)(P·ŷ)ŷ]`` for R2/R3 (paper
    eqs. 8–11, 16–17), ``S_c·S_h·(1 - C_r)·P`` for R1 (eqs. 2–7), with the
    critical region of eq. 5 and the field width of eq. 6.

    Examples
    --------
    The docs/method.md §5.3 "backing away" case: R3 lets the robot leave the wall at full
    scale, R1 does not.

    >>> from vsrc import command
    >>> q = [(0.3, 0.0), (0.3, 0.3)]
    >>> command("R3", (-0.6, 0.2), (0, 0), (0, 0), q).round(6).tolist()
    [-3.0, 1.0]
    >>> command("R1", (-0.6, 0.2), (0, 0), (0, 0), q).round(6).tolist()
    [-1.0, 0.333333]
    >>> command("R2", (1, 0), (0, 0), (0, 0), []).tolist()  # no points: as H
    [5.0, 0.0]
    """
    if not _stick3(stick):
        try:
            return _run(method, stick, position, velocity, obstacles, params)[K.VX : K.VY + 1]
        except ValueError:
            if not _is_3d(stick, position, velocity, obstacles):
                raise
    from vsrc.core.law3d import command3

    return command3(method, stick, position, velocity, obstacles, params)


def _stick3(stick) -> bool:
    """A stick that is plainly a 3-vector (a tuple or array of three): the 3D law at
    once, without the 2D law's refusal first (other 3D calls get there after it)."""
    t = type(stick)
    return (t is tuple and len(stick) == 3) or (t is np.ndarray and stick.shape == (3,))


def _is_3d(stick, position, velocity, obstacles) -> bool:
    """Whether a call the 2D law refused is a 3D one (docs/method.md §15)."""
    try:
        from vsrc.core.law3d import is_3d

        return is_3d(stick, position, velocity, obstacles)
    except (TypeError, ValueError):
        return False
