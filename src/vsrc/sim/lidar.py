"""A simulated 2D LIDAR: line of sight, range limit, noise, dropped beams, scan rate.

The perfect-map sensor (:func:`vsrc.sim.sensors.sample_walls`) knows every wall;
a LIDAR sees only the walls in its line of sight — the grey regions of the
paper's Fig. 1 stay unknown — and only within its range, with Gaussian range
noise, randomly dropped beams, and new data only a few times per control tick's
worth of time. Its points go to :meth:`vsrc.RateController.step` as the live scan.

Choosing the margin
-------------------
A noisy return can lie up to a few standard deviations beyond the wall, so the
law may let the robot that much closer than it should. Enlarge the critical region
(:class:`vsrc.Params` ``margin``) by at least ``4·noise``: a return measured more
than 4σ long has probability 6·10⁻⁵ per beam. Beam spacing adds little: the wall
point nearest the robot is hit near normal incidence, where returns at range
``r`` are ``r·Δθ`` apart and the wall between two of them is at most
``(r·Δθ)²/(8r)`` closer than the nearer return (under 0.1 mm for 360 beams at
1 m). Dropped beams widen a gap to ``2·r·Δθ`` now and then; the same bound holds
with twice the spacing. Old scans stay true in the world frame (walls do not
move), so the scan rate matters only through ``max_data_age``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from vsrc.sim.geometry import segments
from vsrc.sim.world import World

__all__ = ["Lidar", "LidarParams", "parse_sensor_spec", "scan_points"]


@dataclass(frozen=True, slots=True)
class LidarParams:
    """A 2D LIDAR's properties.

    Attributes
    ----------
    beams : int
        Beams per revolution (evenly spaced over 360°).
    range : float
        Maximum range [m]; walls farther away are not seen.
    noise : float
        Standard deviation of the range error [m].
    dropout : float
        Probability that a beam returns nothing, in [0, 1).
    rate : float
        Scans per second [Hz]; the control loop runs at 100 Hz.
    """

    beams: int = 360
    range: float = 8.0
    noise: float = 0.01
    dropout: float = 0.02
    rate: float = 20.0

    def __post_init__(self) -> None:
        if not (isinstance(self.beams, int) and self.beams >= 1):
            raise ValueError(f"lidar beams must be an integer >= 1, got {self.beams!r}")
        checks = {
            "range": (self.range > 0, "> 0 [m]"),
            "noise": (self.noise >= 0, ">= 0 [m]"),
            "dropout": (0 <= self.dropout < 1, "in [0, 1)"),
            "rate": (0 < self.rate <= 100, "in (0, 100] [Hz]"),
        }
        for name, (ok, rule) in checks.items():
            value = getattr(self, name)
            if not (math.isfinite(value) and ok):
                raise ValueError(f"lidar {name} must be {rule}, got {value!r}")

    @property
    def suggested_margin(self) -> float:
        """The critical-region margin the module's rule gives: ``4·noise`` [m]."""
        return 4.0 * self.noise


@njit(cache=True)
def _cast(px, py, cos, sin, segs, max_range):
    """Range [m] of each beam from (px, py) to the nearest segment; inf if none within range."""
    n = cos.shape[0]
    out = np.full(n, np.inf)
    for i in range(n):
        dx = cos[i]
        dy = sin[i]
        best = max_range
        hit = False
        for j in range(segs.shape[0]):
            ax = segs[j, 0]
            ay = segs[j, 1]
            ex = segs[j, 2] - ax
            ey = segs[j, 3] - ay
            den = dx * ey - dy * ex  # cross(ray, segment)
            if den == 0.0:
                continue  # parallel: a grazing beam sees the segment's end on the next one
            wx = ax - px
            wy = ay - py
            t = (wx * ey - wy * ex) / den  # distance along the ray
            u = (wx * dy - wy * dx) / den  # position along the segment, 0..1
            if 0.0 <= u <= 1.0 and 0.0 <= t <= best:
                best = t
                hit = True
        if hit:
            out[i] = best
    return out


class Lidar:
    """A LIDAR in a world: ``scan(position, rng)`` returns the points it sees.

    Examples
    --------
    >>> from vsrc.sim.world import load_world
    >>> lidar = Lidar(load_world("hallway-1"), LidarParams(noise=0.0, dropout=0.0))
    >>> pts = lidar.scan((1.0, 5.0), np.random.default_rng(0))
    >>> pts.shape[1], bool(len(pts) > 0)
    (2, True)
    """

    def __init__(self, world: World, params: LidarParams | None = None):
        self.params = LidarParams() if params is None else params
        self._segs = np.ascontiguousarray(segments(world), dtype=np.float64)
        angles = np.arange(self.params.beams) * (2 * math.pi / self.params.beams)
        self._cos = np.cos(angles)
        self._sin = np.sin(angles)

    @property
    def beams(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(segments, cos, sin)``: the walls' segments (S, 4) [m] the beams are cast
        against and each beam's direction cosines (B,), for a compiled scan."""
        return self._segs, self._cos, self._sin

    @property
    def period_ticks(self) -> int:
        """Control ticks (100 Hz) between scans."""
        return max(1, int(round(100.0 / self.params.rate)))

    def ranges(self, position) -> np.ndarray:
        """True range of every beam [m] (inf: nothing within range), no noise."""
        return _cast(float(position[0]), float(position[1]), self._cos, self._sin, self._segs,
                     self.params.range)  # fmt: skip

    def scan(self, position, rng: np.random.Generator) -> np.ndarray:
        """One scan from ``position`` [m]: the returns as world points, shape (M, 2).

        Range noise is Gaussian with sd ``noise``; each beam is dropped with
        probability ``dropout``; returns measured beyond the range are dropped.
        """
        p = self.params
        r = self.ranges(position)
        seen = np.isfinite(r)
        if p.dropout > 0:
            seen &= rng.random(r.shape[0]) >= p.dropout
        r = r[seen]
        if p.noise > 0:
            r = r + rng.normal(0.0, p.noise, r.shape[0])
        keep = (r > 0) & (r <= p.range)
        r = r[keep]
        c = self._cos[seen][keep]
        s = self._sin[seen][keep]
        return np.column_stack([position[0] + r * c, position[1] + r * s])


def parse_sensor_spec(spec: str | None) -> LidarParams | None:
    """``None``/``"map"`` → the perfect map (None); ``"lidar[:key=value,...]"`` → LidarParams.

    Examples
    --------
    >>> parse_sensor_spec("lidar:beams=180,noise=0.02")
    LidarParams(beams=180, range=8.0, noise=0.02, dropout=0.02, rate=20.0)
    >>> parse_sensor_spec("map") is None
    True
    """
    if spec is None or spec.strip() in ("", "map"):
        return None
    kind, _, rest = spec.partition(":")
    if kind.strip() != "lidar":
        raise ValueError(f"sensor must be 'map' or 'lidar[:key=value,...]', got {spec!r}")
    names = {f.name: f.type for f in fields(LidarParams)}
    values: dict = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or key not in names:
            raise ValueError(
                f"sensor {spec!r}: {item!r} is not one of {', '.join(f'{n}=…' for n in names)}"
            )
        try:
            values[key] = int(value) if key == "beams" else float(value)
        except ValueError:
            raise ValueError(f"sensor {spec!r}: {key} must be a number, got {value!r}") from None
    return LidarParams(**values)


@njit(cache=True)
def scan_points(px, py, segs, cos, sin, max_range, noise, dropout, rng):
    """:meth:`Lidar.scan` transcribed for compiled loops (the engine's): the returns
    seen from (px, py) as world points, the same draws from ``rng`` in the same order
    (a test ties the two)."""
    r = _cast(px, py, cos, sin, segs, max_range)
    n = r.shape[0]
    seen = np.empty(n, dtype=np.bool_)
    for b in range(n):
        seen[b] = math.isfinite(r[b])
    if dropout > 0:
        u = rng.random(n)
        for b in range(n):
            seen[b] = seen[b] and u[b] >= dropout
    idx = np.flatnonzero(seen)
    rs = r[idx]
    if noise > 0:
        rs = rs + rng.normal(0.0, noise, rs.shape[0])
    keep = np.flatnonzero((rs > 0) & (rs <= max_range))
    out = np.empty((keep.shape[0], 2))
    for m in range(keep.shape[0]):
        b = idx[keep[m]]
        out[m, 0] = px + rs[keep[m]] * cos[b]
        out[m, 1] = py + rs[keep[m]] * sin[b]
    return out
