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

__all__ = ["DURATION", "START_NS", "WALL_X", "ExampleBag", "example_world", "write_example"]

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


def _odometry(T, header, x: float, y: float, vx: float, vy: float):
    """An Odometry at (x, y) facing +x (yaw 0, so the body-frame twist is (vx, vy))."""
    V3 = T["geometry_msgs/msg/Vector3"]
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
    )
    twist = T["geometry_msgs/msg/Twist"](
        linear=V3(x=vx, y=vy, z=0.0), angular=V3(x=0.0, y=0.0, z=0.0)
    )
    cov = np.diag([1e-4, 1e-4, 1e-6, 1e-6, 1e-6, 1e-4]).ravel()
    return T[ODOM](
        header=header,
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov),
    )
