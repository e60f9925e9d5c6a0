"""The five laws in 3D (docs/method.md §15): stick, position and velocity as
3-vectors, obstacles as (N, 3) points; the robot a sphere, the region a capsule in
space, R2/R3 in the paper's two-axis frame (SPEC §13).

:func:`vsrc.command` and :func:`vsrc.evaluate` come here when their inputs are 3D;
a 3D call whose every z is 0 is the 2D law and goes to the 2D kernel (so it returns
the 2D answer to the bit, with z = 0).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vsrc.core import _kernels3 as K3
from vsrc.core.law import Command, kernel_params, method_code
from vsrc.core.params import Params

__all__ = ["as_points3", "as_vector3", "command3", "evaluate3"]

_DEFAULT = Params()
_EVALUATE3: Any = K3.evaluate3  # numba's dispatcher, called with the kernel's arguments
_NO_POINTS3 = np.zeros((0, 3))


def _dims(value) -> int | None:
    """The length of a vector argument (None if it has no clear one)."""
    if type(value) is tuple or type(value) is list:  # the common cases, kept cheap
        return len(value)
    try:
        return int(np.shape(value)[0]) if np.ndim(value) == 1 else None
    except (TypeError, ValueError, IndexError):
        return None


def _columns(obstacles) -> int | None:
    """The number of columns of an obstacle array (None if none or empty)."""
    if type(obstacles) is np.ndarray:
        return obstacles.shape[1] if obstacles.ndim == 2 and obstacles.size else None
    if obstacles is None:
        return None
    try:
        return (
            int(np.shape(obstacles)[1]) if np.ndim(obstacles) == 2 and np.size(obstacles) else None
        )
    except (TypeError, ValueError, IndexError):
        return None


def as_vector3(value, name: str) -> np.ndarray:
    """A finite 3-vector; ``ValueError`` naming ``name`` (a 2-vector among 3D inputs:
    the mix is named)."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be three numbers, got {value!r}") from None
    if a.shape == (2,):
        raise ValueError(
            f"{name} is 2D but other inputs are 3D: give stick, position and velocity "
            "as 3-vectors and obstacles as (N, 3) points, or all in 2D"
        )
    if a.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return a


def as_points3(obstacles, name: str = "obstacles") -> np.ndarray:
    """``obstacles`` as a C-contiguous float64 (N, 3) array (finiteness checked by the
    kernel); (N, 2) among 3D inputs is named as a mix."""
    if obstacles is None:
        return _NO_POINTS3
    try:
        q = np.asarray(obstacles, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numbers of shape (N, 3) [m]: {exc}") from None
    if q.size == 0:
        return _NO_POINTS3
    if q.ndim == 2 and q.shape[1] == 2:
        raise ValueError(f"{name} are 2D points (N, 2) but the vectors are 3D: give (N, 3) points")
    if q.ndim != 2 or q.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3) [m], got shape {q.shape}")
    return np.ascontiguousarray(q)


def is_3d(stick, position, velocity, obstacles) -> bool:
    """Whether any input is 3D (a 3-vector, or points with three columns)."""
    if any(_dims(v) == 3 for v in (stick, position, velocity)):
        return True
    return _columns(obstacles) == 3


def check_mix(stick, position, velocity, obstacles) -> None:
    """``ValueError`` naming which inputs are 3D and which 2D, when they mix."""
    named = {"stick": _dims(stick), "position": _dims(position), "velocity": _dims(velocity)}
    columns = _columns(obstacles)
    if columns is not None:
        named["obstacles"] = columns
    three = [k for k, v in named.items() if v == 3]
    two = [k for k, v in named.items() if v == 2]
    if three and two:
        raise ValueError(
            f"{' and '.join(three)} {'is' if len(three) == 1 else 'are'} 3D but "
            f"{' and '.join(two)} {'is' if len(two) == 1 else 'are'} 2D: give every input "
            "in 2D (vectors of 2, points (N, 2)) or every input in 3D (vectors of 3, "
            "points (N, 3))"
        )


def _run3(method, stick, position, velocity, obstacles, params) -> np.ndarray:
    code = method_code(method)
    P = as_vector3(stick, "stick")
    p = as_vector3(position, "position")
    V = as_vector3(velocity, "velocity")
    Q = as_points3(obstacles)
    if params is None:
        params = _DEFAULT
    elif not isinstance(params, Params):
        raise ValueError(f"params must be a vsrc.Params, got {type(params).__name__}")
    if not math.isfinite(float(V @ V)):
        raise ValueError(f"velocity is too large to square, got {V.tolist()}")
    out = np.empty(K3.N_OUT3)
    _EVALUATE3(out, code, *kernel_params(params), P, p, V, Q)
    if out[K3.BAD_ROW] >= 0:
        row = int(out[K3.BAD_ROW])
        raise ValueError(f"obstacles must be finite, got {Q[row].tolist()} at row {row}")
    return out


def _flat(stick, position, velocity, obstacles) -> bool:
    """Every z exactly 0 (then the 3D law is the 2D one)."""
    vectors = [np.asarray(v, dtype=np.float64) for v in (stick, position, velocity)]
    if any(v.shape != (3,) or v[2] != 0.0 for v in vectors):
        return False
    q = as_points3(obstacles)
    return not q[:, 2].any()


def command3(method, stick, position, velocity, obstacles=None, params=None) -> np.ndarray:
    """:func:`vsrc.command` in 3D: a 3-vector [m/s]."""
    check_mix(stick, position, velocity, obstacles)
    if _flat(stick, position, velocity, obstacles):
        from vsrc.core.law import command

        q = as_points3(obstacles)
        v2 = command(method, np.asarray(stick, float)[:2], np.asarray(position, float)[:2],
                     np.asarray(velocity, float)[:2], q[:, :2], params)  # fmt: skip
        return np.array([v2[0], v2[1], 0.0])
    out = _run3(method, stick, position, velocity, obstacles, params)
    return out[K3.VX : K3.VZ + 1].copy()


def evaluate3(method, stick, position, velocity, obstacles=None, params=None) -> Command:
    """:func:`vsrc.evaluate` in 3D: a :class:`~vsrc.core.law.Command` whose
    ``velocity``, ``x_axis``, ``y_axis`` and ``riskiest_point`` are 3-vectors."""
    check_mix(stick, position, velocity, obstacles)
    if _flat(stick, position, velocity, obstacles):
        from vsrc.core.law import evaluate

        q2 = as_points3(obstacles)[:, :2]
        c = evaluate(method, np.asarray(stick, float)[:2], np.asarray(position, float)[:2],
                     np.asarray(velocity, float)[:2], q2, params)  # fmt: skip
        lift = lambda a: None if a is None else np.array([a[0], a[1], 0.0])  # noqa: E731
        return Command(lift(c.velocity), c.scale_x, c.scale_y, c.risk, c.risk_x, c.risk_y,
                       lift(c.x_axis), lift(c.y_axis), lift(c.riskiest_point))  # fmt: skip
    out = _run3(method, stick, position, velocity, obstacles, params)
    q = out[K3.QSTAR : K3.QSTAR + 3].copy() if out[K3.HAS_QSTAR] else None
    return Command(
        out[K3.VX : K3.VZ + 1].copy(),
        float(out[K3.SCALE_X]),
        float(out[K3.SCALE_Y]),
        float(out[K3.RISK]),
        float(out[K3.RISK_X]),
        float(out[K3.RISK_Y]),
        out[K3.XAX : K3.XAX + 3].copy(),
        out[K3.YAX : K3.YAX + 3].copy(),
        q,
    )
