"""The critical region and the potential-field band (docs/method.md §3, paper eqs. 5–6)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vsrc.core.params import Params

__all__ = ["CriticalRegion", "critical_region"]


@dataclass(frozen=True, slots=True, eq=False)
class CriticalRegion:
    """The capsule of radius ``radius`` around the spine ``start → end``.

    Attributes
    ----------
    start, end : ndarray, shape (2,)
        Spine ends ``p`` and ``e = p + b·V/|V|`` [m].
    radius : float
        Capsule radius ``R + margin`` [m].
    braking_distance : float
        ``b = |V|² / (2 a_max) + |V|·latency`` [m]: braking, plus the distance flown
        during the sensing-and-actuation delay (0 with the paper's parameters).
    field_width : float
        ``d = d_c + s_d·|V|`` [m], the width of the band where risk falls to 0.
    """

    start: np.ndarray
    end: np.ndarray
    radius: float
    braking_distance: float
    field_width: float

    @property
    def length(self) -> float:
        """``L_cr = 2R + b`` [m] (paper eq. 5)."""
        return 2.0 * self.radius + self.braking_distance

    def signed_distance(self, points) -> np.ndarray:
        """``d_o(q) = |q - c(q)| - R`` [m] for points of shape (..., 2); negative inside."""
        q = np.asarray(points, dtype=np.float64)
        s = self.end - self.start
        L2 = float(s @ s)
        t = np.zeros(q.shape[:-1]) if L2 == 0 else np.clip(((q - self.start) @ s) / L2, 0, 1)
        c = self.start + t[..., None] * s
        return np.linalg.norm(q - c, axis=-1) - self.radius

    def risk(self, points) -> np.ndarray:
        """Point risk ``C(q) = clip(1 - d_o/d, 0, 1)`` (paper eq. 7) for shape (..., 2)."""
        return np.clip(1.0 - self.signed_distance(points) / self.field_width, 0.0, 1.0)


def critical_region(position, velocity, params: Params | None = None) -> CriticalRegion:
    """The critical region of a robot at ``position`` [m] moving at ``velocity`` [m/s].

    Examples
    --------
    >>> cr = critical_region((0, 0), (3, 4))
    >>> cr.end.round(4).tolist(), round(cr.field_width, 6)
    ([0.2143, 0.2857], 5.3)
    >>> critical_region((1, 2), (0, 0)).end.tolist()  # at rest: a disk
    [1.0, 2.0]
    """
    params = Params() if params is None else params
    p = np.asarray(position, dtype=np.float64).reshape(2)
    v = np.asarray(velocity, dtype=np.float64).reshape(2)
    speed = math.sqrt(float(v @ v))
    b = speed * speed / (2.0 * params.a_max) + speed * params.latency
    e = p + b * v / speed if speed > 0 else p.copy()
    return CriticalRegion(
        start=p,
        end=e,
        radius=params.robot_radius + params.margin,
        braking_distance=b,
        field_width=params.d_c + params.s_d * speed,
    )
