"""``vsrc bag example``: a small ROS 2 bag of a robot driven into a wall, to try
``vsrc bag filter`` on.

The operator holds the stick forward; the robot, unfiltered, drives down a 3 m wide
corridor into the wall :data:`WALL_X` ahead and stays pressed on it. The bag holds
what such a recording holds, in the topics and types ``vsrc bag filter`` reads by
default:

* ``/joy``, ``sensor_msgs/msg/Joy``, 20 Hz: a gamepad, ``axes[1]`` forward (left stick
  up), ``axes[0]`` left, the triggers (``axes[2]``, ``axes[5]``) at rest (1);
* ``/odom``, ``nav_msgs/msg/Odometry``, 50 Hz: the pose in ``odom`` (the start, facing
  +x), the twist in ``base_link``;
* ``/scan``, ``sensor_msgs/msg/LaserScan``, 10 Hz: 360 beams from −π, valid from 0.12
  to 12 m, 1 cm noise, 1 % of the beams without a return (+inf), from the body origin.

It is made with the simulator: the point mass (35 m/s²) under method H (the
operator's stick, unfiltered), solid walls, and the LIDAR's ray casting
(:class:`vsrc.sim.lidar.Lidar`) at the odometry's pose; written with the same
rosbags writer as ``vsrc bag filter`` (MCAP), atomically. The same ``seed`` gives
the same bytes (for the same directory name: the files are named after it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vsrc.adapters.bag import JOY, NS, ODOM, SCAN, new_bag, typestore
from vsrc.core.params import Params
from vsrc.engine.trial import Flight
from vsrc.sim.dynamics import DT
from vsrc.sim.lidar import Lidar, LidarParams
from vsrc.sim.world import Target, World

__all__ = [
    "CEILING",
    "DURATION",
    "START_NS",
    "WALL_X",
    "ExampleBag",
    "example_world",
    "example_world3d",
    "write_example",
    "write_example3d",
]

WALL_X = 6.0
"""The wall ahead: at x = 6 m in odom, 6 m in front of the robot's start [m]."""

DURATION = 4.0
"""Length of the recording [s]."""

START_NS = 1_767_225_600 * NS
"""The recording's first bag time: 2026-01-01T00:00:00Z [ns]."""

STICK = 0.6
"""The operator's forward stick after the ramp (method H: 3 m/s)."""

JOY_TICKS, ODOM_TICKS, SCAN_TICKS = 5, 2, 10
"""100 Hz ticks between messages: Joy 20 Hz, Odometry 50 Hz, LaserScan 10 Hz."""

RANGE_MIN, RANGE_MAX, NOISE, LOST = 0.12, 12.0, 0.01, 0.01
"""The scanner: valid ranges [m], range noise (sd) [m], share of beams without a return."""


@dataclass(frozen=True)
class ExampleBag:
    """What :func:`write_example` wrote.

    Attributes
    ----------
    path : Path
        The bag directory.
    messages : dict of str to int
        Messages per topic.
    duration : float
        Bag time from the first message to the last [s].
    size : int
        Bytes on disk (all files of the bag).
    contact_time : float or None
        When the robot reached the wall [s from the start], None if it did not.
    """

    path: Path
    messages: dict[str, int]
    duration: float
    size: int
    contact_time: float | None


def example_world() -> World:
    """A 3 m wide corridor, closed by a wall at x = :data:`WALL_X`; start at the origin."""
    corridor = [[-1.0, -1.5], [WALL_X, -1.5], [WALL_X, 1.5], [-1.0, 1.5], [-1.0, -1.5]]
    return World(
        name="wall-ahead",
        description=f"a 3 m wide corridor; the wall ahead of the start is at x = {WALL_X:g} m",
        start=[0.0, 0.0],
        walls=[corridor],
        exit=[[-1.0, -1.5], [-1.0, 1.5]],
        targets=[Target([WALL_X - 1.0, 0.0], 0.5)],
    )


def _stick(t: float) -> tuple[float, float]:
    """The operator: centred for 0.5 s, forward to STICK over 0.5 s, held; a slight
    left-right wobble of the thumb. Body frame: (forward, left)."""
    if t < 0.5:
        return 0.0, 0.0
    forward = STICK * min(1.0, (t - 0.5) / 0.5)
    return forward, 0.02 * math.sin(2 * math.pi * 0.7 * (t - 0.5))


def write_example(out, *, seed: int = 0) -> ExampleBag:
    """Write the example bag (module docstring) to the new directory ``out``.

    Parameters
    ----------
    out : path
        The bag directory to create (must not exist).
    seed : int
        Seeds the scanner's noise and lost beams.

    Returns
    -------
    ExampleBag

    Raises
    ------
    BagError
        ``out`` exists, or cannot be written (one line); nothing is left behind.
    """
    out = Path(out)
    ts = typestore()
    T = ts.types
    rng = np.random.default_rng(seed)
    world = example_world()
    params = Params()
    flight = Flight(world, "H", params, walls="solid")
    lidar = Lidar(world, LidarParams(beams=360, range=RANGE_MAX, noise=0.0, dropout=0.0))
    inc = 2 * math.pi / 360
    counts = {"/joy": 0, "/odom": 0, "/scan": 0}
    stick = (0.0, 0.0)
    contact = None
    n_ticks = round(DURATION / DT) + 1
    with new_bag(out, "mcap") as writer:
        joy_c = writer.add_connection("/joy", JOY, typestore=ts)
        odom_c = writer.add_connection("/odom", ODOM, typestore=ts)
        scan_c = writer.add_connection("/scan", SCAN, typestore=ts)
        for k in range(n_ticks):
            t = START_NS + k * (NS // 100)
            (x, y), (vx, vy) = flight.position, flight.velocity
            if k % ODOM_TICKS == 0:
                odom = _odometry(T, _header(T, t, "odom"), x, y, vx, vy)
                writer.write(odom_c, t, ts.serialize_cdr(odom, ODOM))
                counts["/odom"] += 1
            if k % SCAN_TICKS == 0:
                r = lidar.ranges((x, y))
                r = r + rng.normal(0.0, NOISE, r.shape[0])
                r[rng.random(r.shape[0]) < LOST] = np.inf
                scan = T[SCAN](
                    header=_header(T, t, "base_link"), angle_min=-math.pi, angle_max=math.pi - inc,
                    angle_increment=inc, time_increment=0.0, scan_time=0.1,
                    range_min=RANGE_MIN, range_max=RANGE_MAX,
                    ranges=np.roll(r, -180).astype(np.float32),  # beam 0 at −π
                    intensities=np.zeros(0, np.float32),
                )  # fmt: skip
                writer.write(scan_c, t, ts.serialize_cdr(scan, SCAN))
                counts["/scan"] += 1
            if k % JOY_TICKS == 0:
                stick = _stick(k * DT)
                axes = np.array([stick[1], stick[0], 1.0, 0.0, 0.0, 1.0], np.float32)
                joy = T[JOY](header=_header(T, t, "joy"), axes=axes,
                             buttons=np.zeros(11, np.int32))  # fmt: skip
                writer.write(joy_c, t, ts.serialize_cdr(joy, JOY))
                counts["/joy"] += 1
                stick = (float(axes[1]), float(axes[0]))  # what the robot got: the float32s
            if contact is None and x >= WALL_X - params.robot_radius - 0.01:
                contact = k * DT
            # the robot flies the stick unfiltered; yaw 0: body (forward, left) = odom (x, y)
            flight.tick(stick, False)
    size = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    return ExampleBag(out, counts, (n_ticks - 1) * DT, size, contact)


def _header(T, t: int, frame_id: str):
    """A header stamped with the bag time ``t`` [ns] (the recorder's clock)."""
    stamp = T["builtin_interfaces/msg/Time"](sec=t // NS, nanosec=t % NS)
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)


def _odometry(T, header, x: float, y: float, vx: float, vy: float, *, z: float = 0.0,
              vz: float = 0.0):  # fmt: skip
    """An Odometry at (x, y, z) facing +x (yaw 0, so the body-frame twist is (vx, vy, vz))."""
    V3 = T["geometry_msgs/msg/Vector3"]
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=z),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
    )
    twist = T["geometry_msgs/msg/Twist"](
        linear=V3(x=vx, y=vy, z=vz), angular=V3(x=0.0, y=0.0, z=0.0)
    )
    cov = np.diag([1e-4, 1e-4, 1e-6, 1e-6, 1e-6, 1e-4]).ravel()
    return T[ODOM](
        header=header,
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov),
    )


# --- the 3D example (`vsrc bag example --dims 3`) ------------------------------------------

CEILING = 2.5
"""The 3D example's ceiling [m above the floor, odom z]."""

START_Z = 1.0
"""The 3D example's start height [m, odom z]."""

CLIMB = 0.3
"""The 3D example's climb stick after the ramp (with :data:`STICK` forward, method H:
3 m/s forward and 1.5 m/s up)."""

CLOUD_STEP = 10.0
"""The 3D example's sensor: a ray every 10° of azimuth (36) and of elevation (−90° to
+90°, 19 rows) [deg]."""

CLOUD_MIN, CLOUD_MAX = 0.1, 10.0
"""The 3D example's sensor range [m]."""

CLIMB_AXIS = 4
"""The Joy axis of the 3D example's climb stick (``--joy-axes 1,0,4``)."""

POINT_STEP = 16
"""The 3D example's PointCloud2 layout: x, y, z, intensity, FLOAT32 each [bytes/point]."""


def example_world3d():
    """The 3D example: :func:`example_world`'s corridor with a floor at 0 and a ceiling
    at :data:`CEILING`; start at (0, 0, :data:`START_Z`)."""
    from vsrc.sim.world3d import Target3D, Wall3D, World3D

    corridor = [[-1.0, -1.5], [WALL_X, -1.5], [WALL_X, 1.5], [-1.0, 1.5], [-1.0, -1.5]]
    return World3D(
        name="wall-and-ceiling",
        description=f"a 3 m wide corridor, {CEILING:g} m high; the wall ahead of the start "
        f"is at x = {WALL_X:g} m",
        start=[0.0, 0.0, START_Z],
        exit=[[-1.0, -1.5, 0.0], [-1.0, 1.5, 0.0], [-1.0, 1.5, CEILING]],
        targets=(Target3D([WALL_X - 1.0, 0.0, START_Z], 0.5),),
        walls=(Wall3D(corridor, [0.0, CEILING]),),
        floor=0.0,
        ceiling=CEILING,
    )


def _stick3(t: float) -> tuple[float, float, float]:
    """The 3D operator: :func:`_stick`'s forward and left, and the climb ramped with the
    forward stick to :data:`CLIMB`. Body frame: (forward, left, up)."""
    forward, left = _stick(t)
    return forward, left, CLIMB * forward / STICK


def _cloud_rays() -> np.ndarray:
    """The sensor's ray directions, row-major (elevation rows from −90°, azimuth from 0°)."""
    el = np.radians(np.arange(-90.0, 90.0 + 1e-9, CLOUD_STEP))
    az = np.radians(np.arange(0.0, 360.0 - 1e-9, CLOUD_STEP))
    e, a = np.meshgrid(el, az, indexing="ij")
    rays = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1)
    return rays.reshape(-1, 3)


def _cloud(T, header, rays, r: np.ndarray, rows: int):
    """An organized PointCloud2 (``rows`` × the rest) of the returns ``r`` [m] along
    ``rays`` (NaN: none), x, y, z and an intensity of 100 as FLOAT32."""
    xyz = rays * r[:, None]
    data = np.column_stack([xyz, np.full(len(r), 100.0)]).astype("<f4")
    F = T["sensor_msgs/msg/PointField"]
    fields = [F(name=n, offset=4 * i, datatype=7, count=1)
              for i, n in enumerate(("x", "y", "z", "intensity"))]  # fmt: skip
    width = len(r) // rows
    return T["sensor_msgs/msg/PointCloud2"](
        header=header, height=rows, width=width, fields=fields, is_bigendian=False,
        point_step=POINT_STEP, row_step=POINT_STEP * width,
        data=np.frombuffer(data.tobytes(), np.uint8), is_dense=False,
    )  # fmt: skip


def write_example3d(out, *, seed: int = 0) -> ExampleBag:
    """Write the 3D example bag to the new directory ``out`` (``vsrc bag example --dims 3``).

    The operator holds the stick forward and up; the robot, unfiltered (method H), climbs
    into the ceiling :data:`CEILING` m high, slides along it and into the wall
    :data:`WALL_X` ahead, and stays pressed into that corner. The topics:

    * ``/joy``, 20 Hz: ``axes[1]`` forward, ``axes[0]`` left, ``axes[4]`` up
      (:data:`CLIMB_AXIS`; filter it with ``--joy-axes 1,0,4``), the triggers
      (``axes[2]``, ``axes[5]``) at rest (1);
    * ``/odom``, 50 Hz: the pose in ``odom`` with its z (facing +x), the twist in
      ``base_link`` with its z;
    * ``/points``, ``sensor_msgs/msg/PointCloud2``, 10 Hz: a ray every 10° of azimuth and
      of elevation from the body origin (an organized 19 × 36 cloud), valid from 0.1 to
      10 m, 1 cm noise along the ray, 1 % of the rays without a return (NaN), fields x, y,
      z and intensity (FLOAT32, 16 bytes a point), in ``base_link``.

    The robot is the point mass (35 m/s²) in space, stopped by the corridor's faces (its
    centre kept ``robot_radius`` inside them, the velocity into a face dropped); the rays
    are cast with :func:`vsrc.sim.world3d.raycast`. The same ``seed`` gives the same bytes.
    ``contact_time`` is when the robot first touched a surface (the ceiling).
    """
    from vsrc.adapters.bag import POINTS
    from vsrc.core.law import command
    from vsrc.sim.world3d import raycast

    out = Path(out)
    ts = typestore()
    T = ts.types
    rng = np.random.default_rng(seed)
    world = example_world3d()
    params = Params()
    R = params.robot_radius
    lo = np.array([-1.0 + R, -1.5 + R, R])
    hi = np.array([WALL_X - R, 1.5 - R, CEILING - R])
    rays = _cloud_rays()
    rows = int(round(180.0 / CLOUD_STEP)) + 1
    p, v = np.array(world.start, dtype=np.float64), np.zeros(3)
    counts = {"/joy": 0, "/odom": 0, "/points": 0}
    stick = (0.0, 0.0, 0.0)
    contact = None
    no_points = np.empty((0, 3))
    n_ticks = round(DURATION / DT) + 1
    with new_bag(out, "mcap") as writer:
        joy_c = writer.add_connection("/joy", JOY, typestore=ts)
        odom_c = writer.add_connection("/odom", ODOM, typestore=ts)
        points_c = writer.add_connection("/points", POINTS, typestore=ts)
        for k in range(n_ticks):
            t = START_NS + k * (NS // 100)
            if k % ODOM_TICKS == 0:
                odom = _odometry(T, _header(T, t, "odom"), *p[:2], *v[:2], z=p[2], vz=v[2])
                writer.write(odom_c, t, ts.serialize_cdr(odom, ODOM))
                counts["/odom"] += 1
            if k % SCAN_TICKS == 0:
                r, _ = raycast(world, p, rays, CLOUD_MAX)
                r = r + rng.normal(0.0, NOISE, r.shape[0])
                r[(rng.random(r.shape[0]) < LOST) | ~(r >= CLOUD_MIN)] = np.nan
                cloud = _cloud(T, _header(T, t, "base_link"), rays, r, rows)
                writer.write(points_c, t, ts.serialize_cdr(cloud, POINTS))
                counts["/points"] += 1
            if k % JOY_TICKS == 0:
                s = _stick3(k * DT)
                axes = np.array([s[1], s[0], 1.0, 0.0, s[2], 1.0], np.float32)
                joy = T[JOY](header=_header(T, t, "joy"), axes=axes,
                             buttons=np.zeros(11, np.int32))  # fmt: skip
                writer.write(joy_c, t, ts.serialize_cdr(joy, JOY))
                counts["/joy"] += 1
                stick = (float(axes[1]), float(axes[0]), float(axes[CLIMB_AXIS]))
            if contact is None and (np.any(p <= lo + 0.01) or np.any(p >= hi - 0.01)):
                contact = k * DT
            # the robot flies the stick unfiltered (H: the law's human scale, no obstacles);
            # yaw 0: body (forward, left, up) = odom (x, y, z)
            want = np.asarray(command("H", stick, p, v, no_points, params), dtype=np.float64)
            dv = want - v
            n = float(np.linalg.norm(dv))
            if n > 35.0 * DT:
                dv *= 35.0 * DT / n
            v = v + dv
            p = p + v * DT
            into = ((p <= lo) & (v < 0)) | ((p >= hi) & (v > 0))  # the faces stop it
            v = np.where(into, 0.0, v)
            p = np.clip(p, lo, hi)
    size = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    return ExampleBag(out, counts, (n_ticks - 1) * DT, size, contact)
