"""Simulated 3D sensors: a depth camera and a spinning multi-beam LIDAR (docs/worlds3d.md).

Both cast rays in compiled code (:func:`vsrc.sim._raycast.cast`) against a
:class:`~vsrc.sim.world3d.World3D`'s surfaces and return what they see as (N, 3)
world points with their ranges, like the 2D LIDAR (:mod:`vsrc.sim.lidar`): only the
surfaces in their line of sight and field of view, within range limits, with noise
and dropped returns. :class:`SensorFeed` adds the timing — a capture every ``1/rate``
seconds, delivered ``latency`` seconds later — and the stale-data rule of
:class:`vsrc.RateController`: data older than ``max_data_age`` (measured from its
capture) stops the robot (``Status.STALE_DATA``).

* :class:`DepthCamera` — an Intel RealSense D435-like stereo depth camera: 87° × 58°
  field of view, 848 × 480 pixels (``downsample`` keeps every k-th pixel each way),
  depth 0.1–10 m, noise growing with the square of the depth (stereo), 30 frames/s.
* :class:`Lidar3D` — a Velodyne VLP-16-like LIDAR: 16 beams from −15° to +15°
  elevation, an azimuth step of 0.2° (0.1°–0.4° on the real sensor, with its spin
  rate), 100 m range, ±3 cm, 10 revolutions/s. A revolution is taken at one instant
  (no motion skew).

Examples
--------
>>> from vsrc.sim.world3d import load_world3d
>>> world = load_world3d("window")
>>> camera = DepthCamera(world, DepthCameraParams(downsample=8, noise=0.0, dropout=0.0))
>>> scan = camera.scan((2.0, 4.0, 1.5), np.random.default_rng(0), yaw=0.0)
>>> scan.points.shape[1], camera.shape
(3, (60, 106))
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vsrc.sim import _raycast as K
from vsrc.sim.world3d import Geometry3D, World3D

__all__ = [
    "DepthCamera",
    "DepthCameraParams",
    "Lidar3D",
    "Lidar3DParams",
    "Scan3D",
    "SensorFeed",
]


def _check(owner: str, name: str, value: Any, ok: bool, rule: str) -> None:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not (math.isfinite(value) and ok)
    ):
        raise ValueError(f"{owner} {name} must be {rule}, got {value!r}")


def _check_int(owner: str, name: str, value: Any, lo: int, hi: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not lo <= value <= hi:
        raise ValueError(f"{owner} {name} must be an integer in [{lo}, {hi}], got {value!r}")


@dataclass(frozen=True, slots=True)
class DepthCameraParams:
    """A depth camera's properties (defaults: Intel RealSense D435 at 848 × 480).

    Attributes
    ----------
    width, height : int
        Native resolution [pixels]; 848 × 480 is the D435's recommended depth mode.
    fov_h, fov_v : float
        Horizontal and vertical field of view [degrees] (D435: 87° × 58°).
    downsample : int
        Keep every k-th pixel each way: ``width // k`` × ``height // k`` rays.
    min_range, max_range : float
        Depth (distance along the optical axis) [m] outside which a pixel is empty;
        the D435 reports 0 there. 0.1–10 m.
    noise : float
        Standard deviation of the depth error at 1 m [m]; at depth ``z`` it is
        ``noise·z²`` (stereo): 3.6 mm at 1 m, 14 mm at 2 m.
    dropout : float
        Probability that a pixel has no depth, in [0, 1).
    rate : float
        Frames per second [Hz], in (0, 100].
    latency : float
        Time [s] from capture to delivery, >= 0.
    """

    width: int = 848
    height: int = 480
    fov_h: float = 87.0
    fov_v: float = 58.0
    downsample: int = 1
    min_range: float = 0.1
    max_range: float = 10.0
    noise: float = 0.0036
    dropout: float = 0.01
    rate: float = 30.0
    latency: float = 0.033

    def __post_init__(self) -> None:
        o = "depth camera"
        _check_int(o, "width", self.width, 1, 10_000)
        _check_int(o, "height", self.height, 1, 10_000)
        _check_int(o, "downsample", self.downsample, 1, min(self.width, self.height))
        _check(o, "fov_h", self.fov_h, 0 < self.fov_h < 180, "in (0, 180) [degrees]")
        _check(o, "fov_v", self.fov_v, 0 < self.fov_v < 180, "in (0, 180) [degrees]")
        _check(o, "min_range", self.min_range, self.min_range >= 0, ">= 0 [m]")
        _check(
            o,
            "max_range",
            self.max_range,
            self.max_range > self.min_range,
            f"> min_range ({self.min_range!r}) [m]",
        )
        _check(o, "noise", self.noise, self.noise >= 0, ">= 0 [m at 1 m]")
        _check(o, "dropout", self.dropout, 0 <= self.dropout < 1, "in [0, 1)")
        _check(o, "rate", self.rate, 0 < self.rate <= 100, "in (0, 100] [Hz]")
        _check(o, "latency", self.latency, self.latency >= 0, ">= 0 [s]")


@dataclass(frozen=True, slots=True)
class Lidar3DParams:
    """A spinning multi-beam LIDAR's properties (defaults: Velodyne VLP-16 at 10 Hz).

    Attributes
    ----------
    beams : int
        Laser channels, evenly spread in elevation from ``elevation_min`` to
        ``elevation_max`` (VLP-16: 16, −15° to +15°, 2° apart).
    elevation_min, elevation_max : float
        Lowest and highest beam [degrees], within ±90°.
    azimuth_step : float
        Angle [degrees] between firings in a revolution (VLP-16: 0.1° at 5 Hz, 0.2° at
        10 Hz, 0.4° at 20 Hz); 360/step must be a whole number of firings (rounded).
    min_range, max_range : float
        Ranges [m] outside which a return is dropped (VLP-16: up to 100 m).
    noise : float
        Standard deviation of the range error [m] (VLP-16: ±3 cm typical; 1.5 cm).
    dropout : float
        Probability that a return is missing, in [0, 1).
    rate : float
        Revolutions per second [Hz], in (0, 100].
    latency : float
        Time [s] from capture to delivery, >= 0.
    """

    beams: int = 16
    elevation_min: float = -15.0
    elevation_max: float = 15.0
    azimuth_step: float = 0.2
    min_range: float = 0.3
    max_range: float = 100.0
    noise: float = 0.015
    dropout: float = 0.01
    rate: float = 10.0
    latency: float = 0.05

    def __post_init__(self) -> None:
        o = "lidar3d"
        _check_int(o, "beams", self.beams, 1, 1024)
        _check(
            o,
            "elevation_min",
            self.elevation_min,
            -90 <= self.elevation_min <= 90,
            "in [-90, 90] [degrees]",
        )
        _check(
            o,
            "elevation_max",
            self.elevation_max,
            self.elevation_min <= self.elevation_max <= 90,
            f"in [elevation_min ({self.elevation_min!r}), 90] [degrees]",
        )
        if self.beams > 1 and self.elevation_max == self.elevation_min:
            raise ValueError(f"lidar3d: {self.beams} beams need elevation_max > elevation_min")
        _check(
            o,
            "azimuth_step",
            self.azimuth_step,
            0.01 <= self.azimuth_step <= 90,
            "in [0.01, 90] [degrees]",
        )
        _check(o, "min_range", self.min_range, self.min_range >= 0, ">= 0 [m]")
        _check(
            o,
            "max_range",
            self.max_range,
            self.max_range > self.min_range,
            f"> min_range ({self.min_range!r}) [m]",
        )
        _check(o, "noise", self.noise, self.noise >= 0, ">= 0 [m]")
        _check(o, "dropout", self.dropout, 0 <= self.dropout < 1, "in [0, 1)")
        _check(o, "rate", self.rate, 0 < self.rate <= 100, "in (0, 100] [Hz]")
        _check(o, "latency", self.latency, self.latency >= 0, ">= 0 [s]")


@dataclass(frozen=True, slots=True, eq=False)
class Scan3D:
    """What a 3D sensor saw at one instant.

    Attributes
    ----------
    points : ndarray, shape (M, 3)
        The returns as world points [m] (the law's obstacles).
    ranges : ndarray, shape (M,)
        Each return's distance from ``origin`` [m] (with the noise).
    time : float
        When it was captured [s]: the data's age is measured from here.
    origin : ndarray, shape (3,)
        Where the sensor was [m].
    """

    points: np.ndarray
    ranges: np.ndarray
    time: float
    origin: np.ndarray


def _geometry(world: World3D | Geometry3D) -> Geometry3D:
    if isinstance(world, World3D):
        return world.geometry
    if isinstance(world, Geometry3D):
        return world
    raise TypeError(f"a 3D sensor looks at a World3D, got {type(world).__name__}")


def _pose(position: Any) -> np.ndarray:
    p = np.asarray(position, dtype=np.float64)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise ValueError(f"position must be 3 finite numbers [m], got {position!r}")
    return p


def _angle(value: Any, name: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float | np.floating)
        or not (math.isfinite(value))
    ):
        raise ValueError(f"{name} must be a finite angle [rad], got {value!r}")
    return float(value)


def _rotation(yaw: float, pitch: float) -> np.ndarray:
    """Sensor frame (x forward, y left, z up) to world: pitch about y (nose up > 0),
    then yaw about z (counter-clockwise from the world's x)."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    yaw_m = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    pitch_m = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])
    return yaw_m @ pitch_m


class DepthCamera:
    """A depth camera in a 3D world: :meth:`scan` returns the points it sees.

    The camera is a pinhole at ``position`` looking along its x axis, turned by
    ``yaw`` about the vertical and ``pitch`` about its y axis (nose up > 0). Pixel
    ``(row, col)`` of the (downsampled) image looks along ``(1, −u/f_x, −v/f_y)`` in
    the camera frame, ``u``, ``v`` its centre's offset from the image centre in
    native pixels, ``f_x = (width/2)/tan(fov_h/2)``, ``f_y = (height/2)/tan(fov_v/2)``.

    Parameters
    ----------
    world : World3D or Geometry3D
    params : DepthCameraParams, optional
    """

    def __init__(self, world: World3D | Geometry3D, params: DepthCameraParams | None = None):
        self.params = DepthCameraParams() if params is None else params
        if not isinstance(self.params, DepthCameraParams):
            raise TypeError(f"params must be DepthCameraParams, got {type(params).__name__}")
        self._prims = _geometry(world).prims
        p = self.params
        k = p.downsample
        w, h = p.width // k, p.height // k
        fx = (p.width / 2) / math.tan(math.radians(p.fov_h) / 2)
        fy = (p.height / 2) / math.tan(math.radians(p.fov_v) / 2)
        u = (np.arange(w) + 0.5) * k + (p.width - w * k) / 2 - p.width / 2
        v = (np.arange(h) + 0.5) * k + (p.height - h * k) / 2 - p.height / 2
        uu, vv = np.meshgrid(u, v)  # rows top to bottom, columns left to right
        rays = np.column_stack([np.ones(uu.size), -uu.ravel() / fx, -vv.ravel() / fy])
        norm = np.linalg.norm(rays, axis=1)
        self._rays = rays / norm[:, None]
        self._cos = 1.0 / norm  # depth = range · cos(angle off the optical axis)
        self._cast_range = p.max_range / float(self._cos.min())
        self.shape = (h, w)
        """The image's (rows, columns) after downsampling."""

    @property
    def n_rays(self) -> int:
        """Rays per frame."""
        return int(self._rays.shape[0])

    @property
    def period(self) -> float:
        """Seconds between frames."""
        return 1.0 / self.params.rate

    def directions(self, yaw: float = 0.0, pitch: float = 0.0) -> np.ndarray:
        """Every pixel's unit ray in the world frame, (rows·columns, 3), row by row."""
        rot = _rotation(_angle(yaw, "yaw"), _angle(pitch, "pitch"))
        return K.rotate(self._rays, rot)

    def depth_image(self, position, yaw: float = 0.0, pitch: float = 0.0) -> np.ndarray:
        """The true depth of every pixel [m], shape :attr:`shape`; ``nan`` where nothing
        lies within the range limits. No noise, no dropout."""
        p = self.params
        r, _ = K.cast(_pose(position), self.directions(yaw, pitch), self._prims, self._cast_range)
        depth = r * self._cos
        depth[~((depth >= p.min_range) & (depth <= p.max_range))] = np.nan
        return depth.reshape(self.shape)

    def scan(
        self,
        position,
        rng: np.random.Generator,
        yaw: float = 0.0,
        pitch: float = 0.0,
        t: float = 0.0,
    ) -> Scan3D:
        """One frame from ``position`` [m]: the returns as world points.

        Each pixel is dropped with probability ``dropout`` (one uniform draw per
        pixel, in pixel order), then gets a Gaussian depth error of sd ``noise·z²``
        (one normal draw per pixel kept), moving its point along its ray; pixels whose
        measured depth is outside ``[min_range, max_range]`` are empty.
        """
        p = self.params
        o = _pose(position)
        d = self.directions(yaw, pitch)
        r, _ = K.cast(o, d, self._prims, self._cast_range)
        z = r * self._cos
        seen = np.isfinite(z)
        if p.dropout > 0:
            seen &= rng.random(z.shape[0]) >= p.dropout
        idx = np.flatnonzero(seen)
        zs = z[idx]
        if p.noise > 0:
            zs = zs + rng.normal(0.0, 1.0, zs.shape[0]) * (p.noise * zs * zs)
        keep = (zs >= p.min_range) & (zs <= p.max_range)
        idx, zs = idx[keep], zs[keep]
        rs = zs / self._cos[idx]
        return Scan3D(o + rs[:, None] * d[idx], rs, float(t), o)


class Lidar3D:
    """A spinning multi-beam LIDAR in a 3D world: :meth:`scan` returns a revolution.

    Beam ``b`` fires at elevation ``elevation_min + b·Δ`` and, over a revolution, at
    azimuths ``yaw + k·azimuth_step`` (k = 0 … n − 1, n = round(360/azimuth_step)); its
    ray is ``(cos el cos az, cos el sin az, sin el)`` in the world frame (the sensor
    level). Rays are ordered by azimuth, then beam.

    Parameters
    ----------
    world : World3D or Geometry3D
    params : Lidar3DParams, optional
    """

    def __init__(self, world: World3D | Geometry3D, params: Lidar3DParams | None = None):
        self.params = Lidar3DParams() if params is None else params
        if not isinstance(self.params, Lidar3DParams):
            raise TypeError(f"params must be Lidar3DParams, got {type(params).__name__}")
        self._prims = _geometry(world).prims
        p = self.params
        n = max(1, int(round(360.0 / p.azimuth_step)))
        self.n_azimuths = n
        """Firings per revolution."""
        if p.beams == 1:
            el = np.array([0.5 * (p.elevation_min + p.elevation_max)])
        else:
            el = np.linspace(p.elevation_min, p.elevation_max, p.beams)
        self.elevations = np.radians(el)
        """Each beam's elevation [rad]."""
        az = np.arange(n) * (2.0 * math.pi / n)
        ce, se = np.cos(self.elevations), np.sin(self.elevations)
        rays = np.empty((n, len(ce), 3))
        rays[..., 0] = np.cos(az)[:, None] * ce
        rays[..., 1] = np.sin(az)[:, None] * ce
        rays[..., 2] = se
        self._rays = np.ascontiguousarray(rays.reshape(-1, 3))

    @property
    def n_rays(self) -> int:
        """Rays per revolution."""
        return int(self.n_azimuths * self.elevations.shape[0])

    @property
    def period(self) -> float:
        """Seconds between revolutions."""
        return 1.0 / self.params.rate

    def directions(self, yaw: float = 0.0) -> np.ndarray:
        """Every ray's unit direction in the world frame, (n_rays, 3)."""
        return K.rotate(self._rays, _rotation(_angle(yaw, "yaw"), 0.0))

    def ranges(self, position, yaw: float = 0.0) -> np.ndarray:
        """True range of every ray [m] (inf: nothing within ``max_range``), no noise."""
        r, _ = K.cast(_pose(position), self.directions(yaw), self._prims, self.params.max_range)
        return r

    def scan(self, position, rng: np.random.Generator, yaw: float = 0.0, t: float = 0.0) -> Scan3D:
        """One revolution from ``position`` [m]: the returns as world points.

        As the 2D LIDAR: each return dropped with probability ``dropout`` (one
        uniform draw per ray), Gaussian range noise of sd ``noise`` (one normal draw
        per ray kept), returns measured outside ``[min_range, max_range]`` dropped.
        """
        p = self.params
        o = _pose(position)
        d = self.directions(yaw)
        r, _ = K.cast(o, d, self._prims, p.max_range)
        seen = np.isfinite(r)
        if p.dropout > 0:
            seen &= rng.random(r.shape[0]) >= p.dropout
        idx = np.flatnonzero(seen)
        rs = r[idx]
        if p.noise > 0:
            rs = rs + rng.normal(0.0, p.noise, rs.shape[0])
        keep = (rs >= p.min_range) & (rs <= p.max_range)
        idx, rs = idx[keep], rs[keep]
        return Scan3D(o + rs[:, None] * d[idx], rs, float(t), o)


_EPS = 1e-9  # [s]: a capture or delivery due at t, computed with rounding, is at t


@dataclass(eq=False)
class SensorFeed:
    """A sensor's timing in a control loop: captures, latency, and the stale-data rule.

    Call :meth:`update` every control tick with the time and the robot's pose. A
    frame is captured at the first tick at or after each multiple of
    ``1/rate`` from ``start`` (with the pose of that tick; its ``time`` is that tick's),
    and delivered at the first tick at least ``latency`` later. :attr:`latest` is the
    newest frame delivered; its age is ``t − latest.time``. The rule of
    :class:`vsrc.RateController`: when ``age > max_data_age`` — or nothing has been
    delivered yet — the robot is stopped (``Status.STALE_DATA``): hand
    ``latest.points`` and ``scan_time=latest.time`` to the controller, built with
    ``max_data_age=feed.max_data_age``, and it applies the rule itself.

    Parameters
    ----------
    sensor : DepthCamera or Lidar3D
    start : float
        Time [s] of the first capture.
    max_data_age : float, optional
        The age [s] beyond which the data is stale; default ``latency + 3/rate``
        (the 2D simulator's three periods, plus the latency).

    Examples
    --------
    >>> from vsrc.sim.world3d import load_world3d
    >>> feed = SensorFeed(Lidar3D(load_world3d("window"), Lidar3DParams(azimuth_step=2.0)))
    >>> rng = np.random.default_rng(0)
    >>> [feed.update(k * 0.01, (2.0, 2.0, 1.0), rng) is not None for k in range(7)]
    [False, False, False, False, False, True, False]
    >>> feed.latest.time, feed.stale(0.06), round(feed.max_data_age, 9)
    (0.0, False, 0.35)
    """

    sensor: DepthCamera | Lidar3D
    start: float = 0.0
    max_data_age: float | None = None
    latest: Scan3D | None = field(default=None, init=False)
    _next: float = field(default=0.0, init=False, repr=False)
    _queue: list[Scan3D] = field(default_factory=list, init=False, repr=False)
    _last: float | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.sensor, DepthCamera | Lidar3D):
            raise TypeError(f"sensor must be a DepthCamera or a Lidar3D, got {self.sensor!r}")
        _check("sensor feed", "start", self.start, True, "a finite time [s]")
        p = self.sensor.params
        if self.max_data_age is None:
            self.max_data_age = p.latency + 3.0 / p.rate
        _check("sensor feed", "max_data_age", self.max_data_age, self.max_data_age >= 0, ">= 0 [s]")
        self._next = float(self.start)

    def update(
        self,
        t: float,
        position,
        rng: np.random.Generator,
        *,
        yaw: float = 0.0,
        pitch: float = 0.0,
        working: bool = True,
    ) -> Scan3D | None:
        """Advance to time ``t`` [s]: capture if one is due (and the sensor is
        ``working``), deliver what is due; return the frame delivered now, or None.
        ``t`` may not go back (``ValueError``)."""
        _check("sensor feed", "t", t, True, "a finite time [s]")
        t = float(t)
        if self._last is not None and t < self._last:
            raise ValueError(f"sensor feed: t went back, from {self._last!r} to {t!r} [s]")
        self._last = t
        if t + _EPS >= self._next:
            if working:
                if isinstance(self.sensor, DepthCamera):
                    scan = self.sensor.scan(position, rng, yaw=yaw, pitch=pitch, t=t)
                else:
                    scan = self.sensor.scan(position, rng, yaw=yaw, t=t)
                self._queue.append(scan)
            period = self.sensor.period
            steps = math.floor((t + _EPS - self._next) / period) + 1
            self._next += steps * period
        latency = self.sensor.params.latency
        due = [s for s in self._queue if s.time + latency <= t + _EPS]
        if not due:
            return None
        self._queue = [s for s in self._queue if s.time + latency > t + _EPS]
        self.latest = due[-1]
        return self.latest

    def age(self, t: float) -> float:
        """Age [s] of the newest frame delivered at time ``t``; inf before the first."""
        return math.inf if self.latest is None else float(t) - self.latest.time

    def stale(self, t: float) -> bool:
        """Whether the data at time ``t`` is too old to fly on: the controller's rule
        ``t − scan_time > max_data_age``, or no frame yet."""
        assert self.max_data_age is not None
        return self.latest is None or float(t) - self.latest.time > self.max_data_age
