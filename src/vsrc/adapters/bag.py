"""Safety-filter a recorded ROS 2 bag (rosbag2, SQLite3 or MCAP) with a vsrc law.

:func:`filter_bag` reads ``sensor_msgs/msg/Joy`` (the operator's stick),
``nav_msgs/msg/Odometry``, ``sensor_msgs/msg/LaserScan`` and, in 3D,
``sensor_msgs/msg/PointCloud2``; for every Joy message
it writes the filtered ``geometry_msgs/msg/Twist`` and a
``diagnostic_msgs/msg/DiagnosticArray`` status, and copies every other message
unchanged. :func:`read_filtered` reads a filtered bag back as a table and
:func:`plot_filtered` draws it.

Frames and rules (REP-103/REP-105)
----------------------------------
* The law runs in the **odom frame** (x, y of the Odometry pose; any planar frame
  works, the law only needs stick, position, velocity and obstacles to share it).
* Robot pose: ``pose.pose.position.x, y`` and the yaw ψ of ``pose.pose.orientation``
  (rotation about z). Velocity: ``twist.twist.linear.x, y`` are in the child (body)
  frame, rotated by ψ into odom.
* Stick: ``joy_axes = (i, j)`` gives body x (forward) = ``axes[i]`` and body y (left) =
  ``axes[j]`` (default ``(1, 0)``: a gamepad's left stick), rotated by ψ into odom.
* Scan: beam k at ``angle_min + k·angle_increment`` in the scanner frame; the scanner
  sits at ``scan_pose = (x, y, yaw)`` in the body frame (default: at the body origin);
  a range outside ``[range_min, range_max]``, NaN or +inf is no return, and -inf
  (REP-117: too close to measure) an obstacle at ``range_min``; a scan whose every
  range is NaN is refused like the scans below (no measurement is not free space). A scan is
  placed in odom with the latest Odometry at or before its own bag time (the pose it
  was taken from); a scan before the first Odometry is dropped. A scan that cannot
  say where its returns are (:func:`scan_problem`: ``range_min``/``range_max`` NaN,
  infinite or negative, ``range_min >= range_max``, a non-finite angle, no beams) is
  **refused**, never read as free space: it is counted and warned about, and the law
  keeps the last usable scan, which goes stale after ``max_data_age`` (zero twist,
  ``"stale-data: the latest scan was refused (…)"``).
* Pairing: each Joy message uses the latest Odometry and LaserScan whose bag time is
  at or before its own (messages are put in bag-time order first, so a bag written
  out of order is handled). Ages are bag-time differences.
* Fail-safes: no Odometry yet, or one older than ``max_data_age`` → zero twist,
  status ``"stale-data: odometry …"``; a scan older than ``max_data_age`` (or none
  yet) → zero twist, ``"stale-data"``. A bag **without the scan topic** is filtered
  with no obstacles (the law's human scale only), no scan-age check, and a warning.
* Output: the Twist is the law's command rotated back into the body frame
  (``linear.x, linear.y``; angular and z zero), written at the Joy message's bag
  time. The status message's ``header.stamp`` is that bag time too; it holds one
  ``DiagnosticStatus`` named ``"vsrc"`` with ``level`` OK (0) for ``"ok"``, STALE (3)
  for stale data, ERROR (2) otherwise, ``message`` the controller's status, and
  ``values``: ``method``, ``stick_x``, ``stick_y`` (body), ``operator_speed`` (|V| that
  method H would command [m/s]), ``cmd_x``, ``cmd_y`` (odom [m/s]), ``scale_x``,
  ``scale_y``, ``risk``.
* Times: bag times are int64 nanoseconds; a Joy message at or after 2³¹ s (2038-01-19)
  is refused, since the status's ``header.stamp`` (``builtin_interfaces/msg/Time``,
  ``int32 sec``) cannot hold it (:data:`MAX_STAMP_NS`).
* In 3D: a bag with the point-cloud topic (``points``, ``sensor_msgs/msg/PointCloud2``)
  is filtered in 3D (``RateController(..., dims=3)``; a 2D-only method is refused). The
  Odometry's position has its z; its twist (child frame) is rotated by the whole
  attitude. A cloud (:func:`cloud_xyz`: x, y, z FLOAT32/FLOAT64 at any offsets, NaN
  points skipped) is placed with the sensor's ``points_pose`` (x, y, z, roll, pitch,
  yaw in the body frame) and the latest Odometry's position and whole attitude
  (:func:`cloud_points`); a cloud that cannot say where its points are, or has no
  finite point, is refused like a bad scan. A LaserScan, if the bag has the topic, is a
  ring at the robot's z, and the law sees cloud and ring together, as old as the older
  of them. The stick is (``axes[i]``, ``axes[j]``, ``axes[k]``) for ``joy_axes = (i, j,
  k)`` (forward, left, up; without k the climb is 0), its horizontal part rotated by
  ψ alone (the heading frame), and the Twist is the command in that frame: ``linear.x,
  linear.y`` rotated back by −ψ, ``linear.z`` the climb (the body frame when the robot
  is level). A fourth axis ``l`` (``joy_axes = (i, j, k, l)``) is the yaw stick:
  ``angular.z = axes[l]·max_yaw_rate`` (clipped to ±1 first; the law does not turn the
  robot, so it passes), zero on a tick the law did not fly (stale or invalid input: the
  whole Twist is zero). The status also has ``stick_z`` and ``cmd_z`` (and, with a yaw
  axis, ``stick_yaw`` and ``cmd_yaw_rate``).
* Writing: the output bag is written in a temporary directory beside ``dst`` and
  renamed to ``dst`` at the end; on any error (a full disk, a damaged input, Ctrl-C)
  it is removed, so ``dst`` is either complete or absent. A damaged input, a full disk
  and every other bad input are a :class:`BagError` of one line naming the file.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vsrc.adapters import status_text
from vsrc.core.controller import RateController
from vsrc.core.params import Params

__all__ = [
    "MAX_STAMP_NS",
    "MAX_YAW_RATE",
    "BagError",
    "FilterSummary",
    "check_outputs",
    "cloud_points",
    "cloud_xyz",
    "filter_bag",
    "new_bag",
    "plot_filtered",
    "read_filtered",
    "rotation_of",
    "rpy_matrix",
    "scan_points",
    "scan_problem",
    "yaw_of",
]

JOY = "sensor_msgs/msg/Joy"
ODOM = "nav_msgs/msg/Odometry"
SCAN = "sensor_msgs/msg/LaserScan"
POINTS = "sensor_msgs/msg/PointCloud2"
TWIST = "geometry_msgs/msg/Twist"
DIAG = "diagnostic_msgs/msg/DiagnosticArray"
LEVEL_OK, LEVEL_ERROR, LEVEL_STALE = 0, 2, 3
NS = 1_000_000_000
"""Nanoseconds per second: bag times are int64 ns."""

MAX_STAMP_NS = 2**31 * NS
"""The first bag time [ns] a ``builtin_interfaces/msg/Time`` (``int32 sec``) cannot hold:
2³¹ s, 2038-01-19T03:14:08Z."""

MAX_BAG_TIME_NS = 2**63
"""rosbag2 bag times are int64 nanoseconds: in ``[0, 2⁶³)``."""

MAX_YAW_RATE = math.radians(90.0)
"""The Twist's ``angular.z`` at full yaw stick [rad/s] in 3D (``--max-yaw-rate``)."""


class BagError(ValueError):
    """A bag, topic, message or option is not usable; the message is one line."""


def _rosbags() -> Any:
    from vsrc.adapters import require

    return require("rosbags.rosbag2", "ros", "vsrc bag")


def typestore() -> Any:
    """The rosbags type store used for the standard messages (ROS 2 Humble's)."""
    _rosbags()
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


# --- geometry ----------------------------------------------------------------------------


def yaw_of(q) -> float:
    """Yaw [rad] (rotation about z) of a quaternion with fields x, y, z, w."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def rotate(v, yaw: float) -> tuple[float, float]:
    """Rotate a planar vector by ``yaw`` [rad] (counter-clockwise, REP-103)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return v[0] * c - v[1] * s, v[0] * s + v[1] * c


def scan_points(
    ranges, angle_min, angle_increment, range_min, range_max, scan_pose, robot_pose
) -> np.ndarray:
    """A LaserScan's returns as odom-frame points [m], shape (M, 2).

    Parameters
    ----------
    ranges : sequence of float
        [m]; outside ``[range_min, range_max]``, NaN and +inf are no return; -inf
        (REP-117: "too close to measure") is an obstacle at ``range_min``.
    angle_min, angle_increment : float
        [rad], scanner frame, counter-clockwise from the scanner's x axis.
    range_min, range_max : float
        [m].
    scan_pose : (float, float, float)
        Scanner pose in the body frame: x [m], y [m], yaw [rad].
    robot_pose : (float, float, float)
        Body pose in odom: x [m], y [m], yaw [rad].

    Examples
    --------
    A return 1 m straight ahead of a scanner 0.5 m ahead of a robot at (2, 0)
    facing +y:

    >>> scan_points([1.0, float("nan")], 0.0, 0.1, 0.1, 10.0, (0.5, 0.0, 0.0),
    ...             (2.0, 0.0, math.pi / 2)).round(12) + 0.0
    array([[2. , 1.5]])
    """
    r = np.asarray(ranges, dtype=np.float64)
    # REP-117: -inf is "an object too close to measure": an obstacle, at the nearest
    # range the sensor can say, never free space
    r = np.where(r == -np.inf, float(range_min), r)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(r) & (r >= range_min) & (r <= range_max)
    k = np.flatnonzero(ok)
    a = float(angle_min) + k * float(angle_increment)
    sx, sy, syaw = scan_pose
    px, py, pyaw = robot_pose
    # scanner frame → body frame
    bx = sx + r[k] * np.cos(a + syaw)
    by = sy + r[k] * np.sin(a + syaw)
    c, s = math.cos(pyaw), math.sin(pyaw)
    return np.column_stack([px + bx * c - by * s, py + bx * s + by * c])


def scan_problem(n_beams, angle_min, angle_increment, range_min, range_max) -> str | None:
    """Why a LaserScan cannot be used, or None if it can.

    A scan whose valid window ``[range_min, range_max]`` or beam angles are not numbers
    would read as "no returns" everywhere: free space where the sensor said nothing.
    Such a scan is refused instead (the filter's scan data then goes stale).

    Parameters
    ----------
    n_beams : int
        ``len(ranges)``.
    angle_min, angle_increment : float
        [rad]: finite; ``angle_increment`` non-zero when there is more than one beam.
    range_min, range_max : float
        [m]: finite, ``0 <= range_min < range_max``.

    Examples
    --------
    >>> scan_problem(360, -3.14, 0.0175, 0.12, 12.0) is None
    True
    >>> scan_problem(360, -3.14, 0.0175, float("nan"), 12.0)
    'range_min must be a finite number >= 0 [m], got nan'
    >>> scan_problem(360, -3.14, 0.0175, 6.0, 5.0)
    'range_min 6 [m] must be below range_max 5 [m]'
    >>> scan_problem(0, 0.0, 0.0, 0.1, 5.0)
    'it has no beams (empty ranges)'
    """
    lo, hi = float(range_min), float(range_max)
    if not (math.isfinite(lo) and lo >= 0):
        return f"range_min must be a finite number >= 0 [m], got {lo!r}"
    if not math.isfinite(hi):
        return f"range_max must be a finite number [m], got {hi!r}"
    if not lo < hi:
        return f"range_min {lo:g} [m] must be below range_max {hi:g} [m]"
    if n_beams == 0:
        return "it has no beams (empty ranges)"
    a0, da = float(angle_min), float(angle_increment)
    if not (math.isfinite(a0) and math.isfinite(da)):
        return f"angle_min and angle_increment must be finite [rad], got {a0!r}, {da!r}"
    if da == 0 and n_beams > 1:
        return f"angle_increment is 0 with {n_beams} beams (all at one angle)"
    return None


POINT_FIELD_TYPES = {1: "INT8", 2: "UINT8", 3: "INT16", 4: "UINT16", 5: "INT32", 6: "UINT32",
                     7: "FLOAT32", 8: "FLOAT64"}  # fmt: skip
"""``sensor_msgs/msg/PointField`` datatypes; x, y and z must be FLOAT32 (7) or FLOAT64 (8)."""

_FLOATS = {7: "f4", 8: "f8"}


def cloud_xyz(msg) -> np.ndarray:
    """The finite x, y, z of a ``sensor_msgs/msg/PointCloud2``, in its own frame [m].

    Any layout: the fields ``x``, ``y``, ``z`` at any offsets within ``point_step``, as
    FLOAT32 or FLOAT64, either byte order, organized (``height`` > 1, rows of
    ``row_step`` bytes, padding after ``width·point_step`` ignored) or not; other fields
    are ignored. A point with a non-finite coordinate (NaN: no return) is skipped.

    Parameters
    ----------
    msg : PointCloud2
        Anything with its fields (``fields`` of ``name``, ``offset``, ``datatype``,
        ``count``; ``height``, ``width``, ``point_step``, ``row_step``,
        ``is_bigendian``, ``data``).

    Returns
    -------
    ndarray, shape (M, 3)
        float64.

    Raises
    ------
    ValueError
        A cloud that cannot say where its points are (one line): a missing, repeated or
        non-float x, y or z field, one that does not fit in ``point_step``, ``row_step <
        width·point_step``, ``data`` not ``row_step·height`` bytes, or no finite point at
        all (empty, or every point NaN: no measurement is not free space).

    Examples
    --------
    >>> from types import SimpleNamespace as F
    >>> fields = [F(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyz")]
    >>> data = np.array([[1, 2, 3], [np.nan, 0, 0]], np.float32).tobytes()
    >>> cloud_xyz(F(fields=fields, height=1, width=2, point_step=12, row_step=24,
    ...             is_bigendian=False, data=data))
    array([[1., 2., 3.]])
    """
    fields = {}
    for f in msg.fields:
        if f.name in ("x", "y", "z"):
            if f.name in fields:
                raise ValueError(f"the field {f.name} appears twice")
            fields[f.name] = f
    missing = [n for n in "xyz" if n not in fields]
    if missing:
        have = ", ".join(f.name for f in msg.fields) or "none"
        raise ValueError(f"no field {', '.join(missing)} (it has: {have})")
    step, width, height = int(msg.point_step), int(msg.width), int(msg.height)
    for n in "xyz":
        f = fields[n]
        kind = int(f.datatype)
        if kind not in _FLOATS:
            name = POINT_FIELD_TYPES.get(kind, "unknown")
            raise ValueError(f"the field {n} is {name} (datatype {kind}), not FLOAT32 or FLOAT64")
        size = 4 if kind == 7 else 8
        if int(f.count) < 1:
            raise ValueError(f"the field {n} has count {int(f.count)}")
        if not 0 <= int(f.offset) <= step - size:
            raise ValueError(f"the field {n} (offset {int(f.offset)}, {size} bytes) does not fit "
                             f"in point_step {step}")  # fmt: skip
    if int(msg.row_step) < width * step:
        raise ValueError(f"row_step {int(msg.row_step)} is less than width {width} × point_step "
                         f"{step}")  # fmt: skip
    data = np.frombuffer(bytes(msg.data) if not isinstance(msg.data, np.ndarray) else msg.data,
                         dtype=np.uint8)  # fmt: skip
    if data.size != int(msg.row_step) * height:
        raise ValueError(f"data holds {data.size} bytes, not row_step × height = "
                         f"{int(msg.row_step)} × {height}")  # fmt: skip
    order = ">" if msg.is_bigendian else "<"
    layout = np.dtype({
        "names": ["x", "y", "z"],
        "formats": [order + _FLOATS[int(fields[n].datatype)] for n in "xyz"],
        "offsets": [int(fields[n].offset) for n in "xyz"],
        "itemsize": max(step, 1),
    })  # fmt: skip
    rows = data.reshape(height, int(msg.row_step))[:, : width * step] if height else data[:0]
    points = np.ascontiguousarray(rows).reshape(-1).view(layout) if width * height else ()
    xyz = np.column_stack([np.asarray(points[n], np.float64) for n in "xyz"]) if len(points) \
        else np.empty((0, 3))  # fmt: skip
    xyz = xyz[np.isfinite(xyz).all(axis=1)]
    if not len(xyz):
        raise ValueError("it has no finite point (empty, or every point NaN): no measurement "
                         "is not free space")  # fmt: skip
    return xyz


def rotation_of(q) -> np.ndarray:
    """The rotation matrix of a quaternion with fields x, y, z, w (normalised here; a zero
    or non-finite one is the identity, as :func:`yaw_of` reads it as yaw 0)."""
    x, y, z, w = (float(q.x), float(q.y), float(q.z), float(q.w))
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not (math.isfinite(n) and n > 0):
        return np.eye(3)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``Rz(yaw)·Ry(pitch)·Rx(roll)``: a sensor's mounting as URDF and tf give it [rad]."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))  # fmt: skip
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])  # fmt: skip


def cloud_points(xyz, points_pose, position, rotation) -> np.ndarray:
    """A cloud's points (sensor frame) in odom [m], shape (M, 3).

    Parameters
    ----------
    xyz : ndarray, shape (M, 3)
        :func:`cloud_xyz`.
    points_pose : (x, y, z, roll, pitch, yaw)
        The sensor's pose in the body frame [m, rad] (:func:`rpy_matrix`).
    position : (float, float, float)
        The body's position in odom [m].
    rotation : ndarray, shape (3, 3)
        The body's attitude in odom (:func:`rotation_of` of the Odometry's orientation).

    Examples
    --------
    A point 1 m ahead of a sensor 0.5 m ahead of a robot at (2, 0, 1) facing +y:

    >>> R = rpy_matrix(0.0, 0.0, math.pi / 2)
    >>> q = cloud_points(np.array([[1.0, 0.0, 0.0]]), (0.5, 0, 0, 0, 0, 0), (2, 0, 1), R)
    >>> q.round(12) + 0.0
    array([[2. , 1.5, 1. ]])
    """
    mount = rpy_matrix(*points_pose[3:])
    body = np.asarray(xyz, np.float64) @ mount.T + np.asarray(points_pose[:3], np.float64)
    return body @ np.asarray(rotation).T + np.asarray(position, np.float64)


# --- filtering ---------------------------------------------------------------------------


@dataclass
class FilterSummary:
    """What :func:`filter_bag` did.

    Attributes
    ----------
    n_joy, n_copied : int
        Joy messages filtered (one Twist and one status each); other messages copied.
    n_refused_scans : int
        LaserScan messages refused as unusable (:func:`scan_problem`).
    statuses : dict of str to int
        How many Joy messages got each status.
    warnings : list of str
    n_refused_clouds : int
        PointCloud2 messages refused as unusable (:func:`cloud_xyz`).
    dims : int
        3 when the bag had the point-cloud topic (the law ran in 3D), else 2.
    """

    n_joy: int = 0
    n_copied: int = 0
    n_refused_scans: int = 0
    statuses: dict[str, int] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    n_refused_clouds: int = 0
    dims: int = 2


def _connection(
    reader, topic: str, msgtype: str, option: str, required: bool = True, hint: str = ""
):
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        if not required:
            return None
        names = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
        raise BagError(f"{reader.path}: no topic {topic} ({option}); the bag has: {names}{hint}")
    for c in conns:
        if c.msgtype != msgtype:
            raise BagError(f"{reader.path}: topic {topic} ({option}) is {c.msgtype}, not {msgtype}")
    return conns


def _open_reader(path: Path):
    rb = _rosbags()
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag (a rosbag2 directory or .mcap/.db3 file)")
    try:
        reader = rb.Reader(path)
        reader.open()
    except Exception as exc:  # the parsers' many errors on a damaged file
        raise BagError(f"{path}: not a readable rosbag2 bag: {_one_line(exc)}") from None
    return reader


def _one_line(exc: BaseException, limit: int = 300) -> str:
    """An exception as one line of at most ``limit`` characters, its type if it has no text."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 1] + "…"


def check_outputs(
    src, dst, *, joy="/joy", odom="/odom", scan="/scan", cmd_vel="/cmd_vel_safe",
    status_topic="/vsrc/status", points="/points",
) -> None:  # fmt: skip
    """Refuse outputs that would mix with the inputs (:class:`BagError`, one line).

    The two output topics must differ from each other and from every input topic
    (``--joy``, ``--odom``, ``--scan``, ``--points``, whether the bag has it or not), and the output
    bag must not be inside the input bag's directory (``src`` itself, or the rosbag2
    directory holding a bare ``.mcap``/``.db3`` file ``src``: one with a metadata.yaml).
    """
    if cmd_vel == status_topic:
        raise BagError(
            f"--cmd-vel and --status-topic are both {cmd_vel}: the Twist and the status "
            "need two topics"
        )
    for out_topic, out_option in ((cmd_vel, "--cmd-vel"), (status_topic, "--status-topic")):
        for in_topic, in_option in (
            (joy, "--joy"),
            (odom, "--odom"),
            (scan, "--scan"),
            (points, "--points"),
        ):
            if out_topic == in_topic:
                raise BagError(
                    f"{out_option} {out_topic} is also the input topic {in_option}: "
                    "choose an output topic the inputs do not use"
                )
    src, out = Path(src).resolve(), Path(dst).resolve()
    bag_dir = src if src.is_dir() else src.parent
    if (src.is_dir() or (bag_dir / "metadata.yaml").is_file()) and bag_dir in out.parents:
        raise BagError(  # (out == src is "already exists")
            f"{dst}: inside the input bag {bag_dir}; choose an --out outside the input directory"
        )


def filter_bag(
    src,
    dst,
    *,
    method: str = "R3",
    params: Params | None = None,
    joy: str = "/joy",
    joy_axes: tuple[int, int] = (1, 0),
    odom: str = "/odom",
    scan: str = "/scan",
    scan_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
    cmd_vel: str = "/cmd_vel_safe",
    status_topic: str = "/vsrc/status",
    max_data_age: float = 0.5,
    storage: str | None = None,
    controller_options: dict | None = None,
    points: str = "/points",
    points_pose: tuple[float, ...] = (0.0,) * 6,
    max_yaw_rate: float = MAX_YAW_RATE,
) -> FilterSummary:
    """Safety-filter bag ``src`` into a new bag ``dst`` (module docstring for the rules).

    Parameters
    ----------
    src, dst : path
        Input bag; output bag directory (must not exist).
    method : str
        Any :data:`vsrc.core.controller.ALL_METHODS` method.
    params : Params, optional
    joy, odom, scan : str
        Input topics (Joy, Odometry, LaserScan).
    joy_axes : (int, int), (int, int, int) or (int, int, int, int)
        Joy axes giving body x (forward), body y (left) and, in 3D, up (z) and the yaw
        rate (positive: counter-clockwise, REP-103).
    scan_pose : (float, float, float)
        The scanner's pose in the body frame: x [m], y [m], yaw [rad].
    cmd_vel, status_topic : str
        Output topics (Twist, DiagnosticArray).
    max_data_age : float
        Oldest odometry or scan [s, bag time] the law may use.
    storage : {"sqlite3", "mcap"}, optional
        Output storage; default: the input's.
    controller_options : dict, optional
        The law's vehicle options (``shaper``, ``region_speed``; docs/vehicles.md).
    points : str
        Input ``sensor_msgs/msg/PointCloud2`` topic: when the bag has it, the law runs
        in 3D (module docstring, "In 3D").
    points_pose : (x, y, z, roll, pitch, yaw)
        The point-cloud sensor's pose in the body frame [m, rad].
    max_yaw_rate : float
        In 3D with a yaw axis: the Twist's ``angular.z`` at full yaw stick [rad/s],
        ``> 0`` (default :data:`MAX_YAW_RATE`, 90°/s).

    Returns
    -------
    FilterSummary

    Raises
    ------
    BagError
        Bad path, missing topic, wrong message type, bad option, an output that would
        mix with the inputs (:func:`check_outputs`), a damaged input, a Joy message at
        or after 2³¹ s, a full disk or any other write error (one line); ``dst`` is then
        not created.
    """
    ts = typestore()
    params = Params() if params is None else params
    if not (math.isfinite(max_data_age) and max_data_age >= 0):
        raise BagError(f"--max-data-age must be a finite number >= 0 [s], got {max_data_age!r}")
    if not all(math.isfinite(v) for v in scan_pose):
        raise BagError(f"--scan-pose must be three finite numbers, got {scan_pose!r}")
    if len(points_pose) != 6 or not all(math.isfinite(v) for v in points_pose):
        raise BagError(f"--points-pose must be six finite numbers, got {points_pose!r}")
    if len(joy_axes) not in (2, 3, 4) or min(joy_axes) < 0:
        raise BagError(f"--joy-axes must be two to four axis numbers >= 0, got {joy_axes!r}")
    if not (isinstance(max_yaw_rate, int | float) and math.isfinite(max_yaw_rate)
            and max_yaw_rate > 0):  # fmt: skip
        raise BagError(f"--max-yaw-rate must be a finite number > 0, got {max_yaw_rate!r}")
    if storage not in (None, "sqlite3", "mcap"):
        raise BagError(f"--storage must be sqlite3 or mcap, got {storage!r}")
    src, dst = Path(src), Path(dst)
    check_outputs(src, dst, joy=joy, odom=odom, scan=scan, cmd_vel=cmd_vel,
                  status_topic=status_topic, points=points)  # fmt: skip
    if dst.exists():
        raise BagError(f"{dst}: already exists; choose a new --out")
    summary = FilterSummary()
    reader = _open_reader(src)
    try:
        joy_c = _connection(reader, joy, JOY, "--joy")
        odom_c = _connection(reader, odom, ODOM, "--odom")
        scan_c = _connection(reader, scan, SCAN, "--scan", required=False)
        points_c = _connection(reader, points, POINTS, "--points", required=False)
        three = points_c is not None
        summary.dims = 3 if three else 2
        for topic, option in ((cmd_vel, "--cmd-vel"), (status_topic, "--status-topic")):
            if any(c.topic == topic for c in reader.connections):
                raise BagError(f"{src}: already has topic {topic}; choose another {option}")
        if scan_c is None and not three:
            summary.warnings.append(
                f"{src}: no topic {scan} (--scan): filtering with no obstacles "
                "(the law's human scale only) and no scan-age check"
            )
        if three and len(joy_axes) == 2:
            summary.warnings.append(
                f"{src}: filtering in 3D (the bag has {points}) with no up axis: the climb "
                "stick is 0 (give --joy-axes I,J,K)"
            )
        elif not three and len(joy_axes) > 2:
            unused = "up axis" if len(joy_axes) == 3 else "up and yaw axes"
            summary.warnings.append(
                f"{src}: no topic {points} (--points): filtering in 2D; the {unused} "
                f"{','.join(map(str, joy_axes[2:]))} of --joy-axes is not used"
            )
        extra = {"dims": 3} if three else {}
        try:
            controller = RateController(
                method, params,
                max_data_age=max_data_age if scan_c is not None or three else None,
                **(controller_options or {}), **extra,
            )  # fmt: skip
        except ValueError as exc:
            where = f"{src} has {points} (PointCloud2), so it is filtered in 3D: " if three else ""
            raise BagError(f"--method/law options: {where}{exc}") from None
        if storage is None:
            storage = "mcap" if _is_mcap(reader) else "sqlite3"
        joy_ids = {c.id for c in joy_c}
        special = joy_ids | {c.id for c in odom_c}
        if scan_c is not None:
            special |= {c.id for c in scan_c}
        if points_c is not None:
            special |= {c.id for c in points_c}
        messages = _sorted_messages(reader, src, joy_ids)
        with new_bag(dst, storage) as writer:
            out_conns = {c.id: _copy_connection(writer, c, ts, src) for c in reader.connections}
            twist_c = writer.add_connection(cmd_vel, TWIST, typestore=ts)
            diag_c = writer.add_connection(status_topic, DIAG, typestore=ts)
            args = (controller, params, method, joy_axes if three else joy_axes[:2], scan_pose,
                    max_data_age)  # fmt: skip
            state = (_State3(*args, points_pose=points_pose, has_scan=scan_c is not None,
                             max_yaw_rate=float(max_yaw_rate))
                     if three else _State(*args))  # fmt: skip
            for t, _, c, raw in messages:
                writer.write(out_conns[c.id], t, raw)
                if c.id not in special:
                    summary.n_copied += 1
                    continue
                try:
                    msg = ts.deserialize_cdr(raw, c.msgtype)
                except Exception as exc:  # a damaged message: the parser's many errors
                    raise BagError(
                        f"{src}: a {c.msgtype} on {c.topic} at {t} ns cannot be read "
                        f"(damaged?): {_one_line(exc)}"
                    ) from None
                if c.msgtype == ODOM:
                    state.odometry(msg, t)
                elif c.msgtype == SCAN:
                    state.scan(msg, t)
                elif c.msgtype == POINTS:
                    state.cloud(msg, t)  # type: ignore[attr-defined]
                else:
                    twist, diag, status = state.joy(msg, t, ts)
                    writer.write(twist_c, t, ts.serialize_cdr(twist, TWIST))
                    writer.write(diag_c, t, ts.serialize_cdr(diag, DIAG))
                    summary.n_joy += 1
                    key = status.split(":")[0]
                    summary.statuses[key] = summary.statuses.get(key, 0) + 1
    finally:
        reader.close()
    if state.refused:
        first_t, why = state.first_refused
        summary.n_refused_scans = state.refused
        summary.warnings.append(
            f"{src}: {state.refused} of {state.scans} LaserScan messages on {scan} refused as "
            f"unusable (the first at {(first_t - messages[0][0]) / NS:.3f} s: {why}); the "
            "filter kept the last usable scan, and its twist is zero once that is older than "
            "--max-data-age"
        )
    if isinstance(state, _State3) and state.clouds_refused:
        first_t, why = state.first_cloud_refused
        summary.n_refused_clouds = state.clouds_refused
        summary.warnings.append(
            f"{src}: {state.clouds_refused} of {state.clouds} PointCloud2 messages on {points} "
            f"refused as unusable (the first at {(first_t - messages[0][0]) / NS:.3f} s: "
            f"{why}); the filter kept the last usable cloud, and its twist is zero once that "
            "is older than --max-data-age"
        )
    return summary


def _sorted_messages(reader, src: Path, joy_ids: set[int]) -> list[tuple[int, int, Any, bytes]]:
    """Every message as ``(t, index, connection, raw)`` in bag-time order (stable for ties:
    the reader's order); :class:`BagError` for a bag that cannot be read to the end or
    whose times the output cannot hold."""
    try:
        messages = sorted(
            ((t, i, c, raw) for i, (c, t, raw) in enumerate(reader.messages())),
            key=lambda m: (m[0], m[1]),
        )
    except Exception as exc:  # a damaged bag: sqlite3, mcap and the parsers' many errors
        raise BagError(f"{src}: cannot read the bag (damaged?): {_one_line(exc)}") from None
    if messages and not (messages[0][0] >= 0 and messages[-1][0] < MAX_BAG_TIME_NS):
        t, _, c, _ = messages[0] if messages[0][0] < 0 else messages[-1]
        raise BagError(
            f"{src}: a message on {c.topic} has bag time {t} ns, outside rosbag2's "
            "[0, 2^63) ns (damaged?)"
        )
    late = next((m for m in reversed(messages) if m[2].id in joy_ids), None)
    if late is not None and late[0] >= MAX_STAMP_NS:
        raise BagError(
            f"{src}: a Joy message on {late[2].topic} is at bag time {late[0] / NS:.3f} s, at "
            "or after 2^31 s (2038-01-19): the status's header.stamp "
            "(builtin_interfaces/msg/Time, int32 sec) cannot hold it"
        )
    return messages


class _Output:
    """The rosbags Writer of :func:`new_bag`: its errors (a full disk, …) become one
    :class:`BagError` naming the output."""

    def __init__(self, writer, dst: Path):
        self._writer = writer
        self._dst = dst

    def add_connection(self, *args, **kwargs):
        return self._call(self._writer.add_connection, *args, **kwargs)

    def write(self, connection, t: int, data) -> None:
        self._call(self._writer.write, connection, t, data)

    def _call(self, method, *args, **kwargs):
        try:
            return method(*args, **kwargs)
        except Exception as exc:  # OSError (ENOSPC), sqlite3's "disk is full", struct.error
            raise _write_error(self._dst, exc) from None


def _write_error(dst: Path, exc: BaseException) -> BagError:
    return BagError(f"{dst}: cannot write the output bag: {_one_line(exc)} (nothing written)")


@contextlib.contextmanager
def new_bag(dst: Path, storage: str = "mcap") -> Iterator[_Output]:
    """A writer (``add_connection``, ``write``) for the new bag ``dst``, written atomically.

    The bag is written as ``NAME`` inside a temporary directory ``.NAME.*.tmp`` beside
    ``dst`` (so its files keep their names) and renamed to ``dst`` when the block ends
    without error. On any error, the writer's own included (a full disk, even inside
    its ``close()``), or an interrupt, the temporary directory is removed and ``dst``
    never appears. Errors are one-line :class:`BagError`.
    """
    rb = _rosbags()
    plugin = {"sqlite3": rb.StoragePlugin.SQLITE3, "mcap": rb.StoragePlugin.MCAP}[storage]
    dst = Path(dst)
    if dst.exists():
        raise BagError(f"{dst}: already exists; choose a new --out")
    try:
        dst.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=dst.parent, prefix=f".{dst.name}.", suffix=".tmp"))
    except OSError as exc:
        raise BagError(f"{dst}: cannot create the output bag: {_one_line(exc)}") from None
    writer = None
    try:
        try:
            writer = rb.Writer(tmp / dst.name, version=9, storage_plugin=plugin)
            writer.open()
        except Exception as exc:
            raise BagError(f"{dst}: cannot create the output bag: {_one_line(exc)}") from None
        yield _Output(writer, dst)
        try:
            writer.close()
        except Exception as exc:
            raise _write_error(dst, exc) from None
        if dst.exists():  # made by someone else while we wrote: not ours to replace
            raise BagError(f"{dst}: appeared while the bag was written; nothing replaced")
        try:
            os.rename(tmp / dst.name, dst)
        except OSError as exc:
            raise _write_error(dst, exc) from None
    except BaseException:
        if writer is not None:
            with contextlib.suppress(Exception):
                writer.abort()  # no-op once closed; closes the files after a failed close
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    with contextlib.suppress(OSError):
        tmp.rmdir()


def _copy_connection(writer, c, ts, src):
    """Add ``c`` (an input connection) to ``writer`` with the same type definition and QoS.

    A bare .mcap/.db3 input may carry a definition without its RIHS01 hash; the type is
    then taken from the standard type store, or parsed from the bag's definition.
    """
    ext = c.ext
    common = {
        "serialization_format": getattr(ext, "serialization_format", "cdr"),
        "offered_qos_profiles": getattr(ext, "offered_qos_profiles", ()),
    }
    msgdef = c.msgdef.data if c.msgdef is not None else None
    if msgdef and c.digest:
        return writer.add_connection(c.topic, c.msgtype, msgdef=msgdef, rihs01=c.digest, **common)
    try:  # (before the writer, so that a bad definition is the input's error, not a write's)
        if c.msgtype in ts.types:
            store = ts
        else:
            from rosbags.typesys import Stores, get_types_from_msg
            from rosbags.typesys import get_typestore as _get

            store = _get(Stores.EMPTY)
            store.register(get_types_from_msg(msgdef or "", c.msgtype))
        msgdef, _ = store.generate_msgdef(c.msgtype, ros_version=2)
        digest = store.hash_rihs01(c.msgtype)
    except Exception as exc:  # the message-definition parser's errors
        raise BagError(
            f"{src}: cannot copy topic {c.topic} ({c.msgtype}): no usable type definition "
            f"({_one_line(exc)})"
        ) from None
    return writer.add_connection(c.topic, c.msgtype, msgdef=msgdef, rihs01=digest, **common)


def _is_mcap(reader) -> bool:
    """Whether a bag (a rosbag2 directory, or a bare .mcap/.db3 file) is stored as MCAP."""
    path = Path(reader.path)
    if path.is_file():
        return path.suffix == ".mcap"
    files = getattr(reader.storage, "files", None) or []
    names = [str(f.get("path", "")) if isinstance(f, dict) else str(f) for f in files]
    if not names:
        names = [p.name for p in path.iterdir()]
    return any(name.endswith(".mcap") for name in names)


class _State:
    """The latest odometry and scan, and the controller, while a bag is filtered."""

    def __init__(self, controller, params, method, joy_axes, scan_pose, max_data_age):
        self.controller = controller
        self.params = params
        self.method = method
        self.joy_axes = joy_axes
        self.scan_pose = scan_pose
        self.max_data_age = max_data_age
        self.pose: tuple[float, float, float] | None = None
        self.velocity = (0.0, 0.0)
        self.pose_time: int | None = None
        self.new_scan: np.ndarray | None = None
        self.scan_time: int | None = None
        self.scans = 0  # LaserScan messages seen
        self.refused = 0  # … of which refused (scan_problem)
        self.first_refused: tuple[int, str] = (0, "")
        self.latest_refused: str | None = None  # why the latest scan was refused, if it was

    def odometry(self, msg, t: int) -> None:
        p = msg.pose.pose
        yaw = yaw_of(p.orientation)
        self.pose = (float(p.position.x), float(p.position.y), yaw)
        v = msg.twist.twist.linear
        self.velocity = rotate((float(v.x), float(v.y)), yaw)
        self.pose_time = t

    def scan(self, msg, t: int) -> None:
        self.scans += 1
        why = scan_problem(len(msg.ranges), msg.angle_min, msg.angle_increment,
                           msg.range_min, msg.range_max)  # fmt: skip
        if why is None and len(msg.ranges) and np.isnan(np.asarray(msg.ranges, float)).all():
            why = "every range is NaN (REP-117: no valid measurement), not free space"
        if why is not None:  # refused: the last usable scan ages, and goes stale
            self.refused += 1
            if self.refused == 1:
                self.first_refused = (t, why)
            self.latest_refused = why
            return
        if self.pose is None:
            return  # cannot be placed in odom yet
        self.latest_refused = None
        self.new_scan = scan_points(
            msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max,
            self.scan_pose, self.pose,
        )  # fmt: skip
        self.scan_time = t

    def joy(self, msg, t: int, ts):
        axes = list(msg.axes)
        i, j = self.joy_axes
        short = max(i, j) >= len(axes)
        bx = 0.0 if short else float(axes[i])
        by = 0.0 if short else float(axes[j])
        now = t / NS
        values = {"method": self.method, "stick_x": bx, "stick_y": by}
        p = math.hypot(min(max(bx, -1), 1), min(max(by, -1), 1))
        values["operator_speed"] = self.params.S_c * min(1.0, p / self.params.P_c) * p
        if short:
            status, cmd = (
                f"invalid-input: Joy has {len(axes)} axes; --joy-axes {i},{j} needs "
                f"axis {max(i, j)}",
                None,
            )
        elif self.pose_time is None:
            status, cmd = "stale-data: no odometry yet", None
        elif (t - self.pose_time) / NS > self.max_data_age:
            status, cmd = f"stale-data: odometry {(t - self.pose_time) / NS:.3f} s old", None
        else:
            yaw = self.pose[2]
            stick = rotate((bx, by), yaw)
            scan, self.new_scan = self.new_scan, None
            cmd = self.controller.step(
                stick, self.pose[:2], self.velocity, obstacles=scan, t=now,
                scan_time=None if self.scan_time is None else self.scan_time / NS,
            )  # fmt: skip
            status = status_text(cmd.status)
            if status == "stale-data" and self.latest_refused is not None:
                status = f"stale-data: the latest scan was refused ({self.latest_refused})"
        if cmd is None:
            vx = vy = 0.0
            values.update(scale_x=0.0, scale_y=0.0, risk=1.0)
        else:
            vx, vy = (float(v) for v in cmd.velocity)
            values.update(scale_x=cmd.scale_x, scale_y=cmd.scale_y, risk=cmd.risk)
        values.update(cmd_x=vx, cmd_y=vy)
        yaw = self.pose[2] if self.pose is not None else 0.0
        bvx, bvy = rotate((vx, vy), -yaw)
        return _outputs(ts, t, str(status), values, (bvx, bvy, 0.0))


class _State3(_State):
    """:class:`_State` in 3D (a bag with the point-cloud topic): the Odometry's z and its
    twist rotated by the whole attitude, the clouds placed in odom with it, a LaserScan
    (if the bag has the topic) as a ring at the robot's height, the 3D law."""

    def __init__(self, *args, points_pose, has_scan: bool, max_yaw_rate: float = 0.0):
        super().__init__(*args)
        self.points_pose = points_pose
        self.max_yaw_rate = max_yaw_rate
        self.position3: tuple[float, float, float] | None = None
        self.rotation = np.eye(3)
        self.velocity3 = (0.0, 0.0, 0.0)
        self.parts: dict[str, tuple[np.ndarray, int]] = {}  # "points", "scan" → (points, t)
        self.needed = ("points", "scan") if has_scan else ("points",)
        self.changed = False  # a part is newer than what the controller has
        self.clouds = 0  # PointCloud2 messages seen
        self.clouds_refused = 0
        self.first_cloud_refused: tuple[int, str] = (0, "")
        self.latest_cloud_refused: str | None = None

    def odometry(self, msg, t: int) -> None:
        super().odometry(msg, t)
        p = msg.pose.pose
        self.position3 = (float(p.position.x), float(p.position.y), float(p.position.z))
        self.rotation = rotation_of(p.orientation)
        v = msg.twist.twist.linear
        self.velocity3 = tuple((self.rotation @ [float(v.x), float(v.y), float(v.z)]).tolist())

    def scan(self, msg, t: int) -> None:
        super().scan(msg, t)
        if self.new_scan is not None and self.position3 is not None:
            ring = np.column_stack([self.new_scan, np.full(len(self.new_scan), self.position3[2])])
            self.parts["scan"] = (ring, t)
            self.changed = True
        self.new_scan = None

    def cloud(self, msg, t: int) -> None:
        self.clouds += 1
        try:
            xyz = cloud_xyz(msg)
        except ValueError as exc:  # refused: the last usable cloud ages, and goes stale
            self.clouds_refused += 1
            if self.clouds_refused == 1:
                self.first_cloud_refused = (t, str(exc))
            self.latest_cloud_refused = str(exc)
            return
        if self.position3 is None:
            return  # cannot be placed in odom yet
        self.latest_cloud_refused = None
        self.parts["points"] = (cloud_points(xyz, self.points_pose, self.position3,
                                             self.rotation), t)  # fmt: skip
        self.changed = True

    def joy(self, msg, t: int, ts):
        axes = list(msg.axes)
        index = self.joy_axes
        short = max(index) >= len(axes)
        bx, by, bz, br = ([0.0 if short else float(axes[i]) for i in index] + [0.0, 0.0])[:4]
        now = t / NS
        values = {"method": self.method, "stick_x": bx, "stick_y": by, "stick_z": bz}
        if len(index) == 4:
            values["stick_yaw"] = br
        p = math.sqrt(sum(min(max(b, -1.0), 1.0) ** 2 for b in (bx, by, bz)))
        values["operator_speed"] = self.params.S_c * min(1.0, p / self.params.P_c) * p
        cmd = None
        if short:
            status = (f"invalid-input: Joy has {len(axes)} axes; --joy-axes "
                      f"{','.join(map(str, index))} needs axis {max(index)}")  # fmt: skip
        elif self.pose_time is None or self.position3 is None:
            status = "stale-data: no odometry yet"
        elif (t - self.pose_time) / NS > self.max_data_age:
            status = f"stale-data: odometry {(t - self.pose_time) / NS:.3f} s old"
        else:
            yaw = self.pose[2]
            stick = (*rotate((bx, by), yaw), bz)
            scan, scan_time = None, None
            if self.changed and all(k in self.parts for k in self.needed):
                # the cloud and the ring together, as old as the older of them
                scan = np.concatenate([self.parts[k][0] for k in self.needed])
                scan_time = min(self.parts[k][1] for k in self.needed) / NS
                self.changed = False
            cmd = self.controller.step(stick, self.position3, self.velocity3, obstacles=scan,
                                       t=now, scan_time=scan_time)  # fmt: skip
            status = status_text(cmd.status)
            if status == "stale-data":
                why = self.latest_cloud_refused
                if why is not None:
                    status = f"stale-data: the latest point cloud was refused ({why})"
                elif self.latest_refused is not None:
                    status = f"stale-data: the latest scan was refused ({self.latest_refused})"
        if cmd is None:
            vx = vy = vz = 0.0
            values.update(scale_x=0.0, scale_y=0.0, risk=1.0)
        else:
            vx, vy, vz = (float(v) for v in cmd.velocity)
            values.update(scale_x=cmd.scale_x, scale_y=cmd.scale_y, risk=cmd.risk)
        values.update(cmd_x=vx, cmd_y=vy, cmd_z=vz)
        # the yaw stick passes (the law does not turn the robot), but only beside a
        # command the law made: a stale or invalid tick is a zero Twist, angular too
        flying = cmd is not None and str(status).startswith(("ok", "override"))
        yaw_rate = min(max(br, -1.0), 1.0) * self.max_yaw_rate if flying else 0.0
        if len(index) == 4:
            values["cmd_yaw_rate"] = yaw_rate
        yaw = self.pose[2] if self.pose is not None else 0.0
        bvx, bvy = rotate((vx, vy), -yaw)
        return _outputs(ts, t, str(status), values, (bvx, bvy, vz), yaw_rate)


def _outputs(ts, t: int, status: str, values: dict, linear: tuple[float, float, float],
             yaw_rate: float = 0.0):  # fmt: skip
    """The Twist (``linear``; angular: the yaw rate about z, else zero) and the status
    message of one Joy at bag time ``t`` [ns], and the status."""
    T = ts.types
    V3 = T["geometry_msgs/msg/Vector3"]
    twist = T[TWIST](linear=V3(x=linear[0], y=linear[1], z=linear[2]),
                     angular=V3(x=0.0, y=0.0, z=float(yaw_rate)))  # fmt: skip
    level = (
        LEVEL_OK
        if status == "ok"
        else LEVEL_STALE
        if status.startswith("stale-data")
        else LEVEL_ERROR
    )
    kv = T["diagnostic_msgs/msg/KeyValue"]
    st = T["diagnostic_msgs/msg/DiagnosticStatus"](
        level=level, name="vsrc", message=str(status), hardware_id="",
        values=[kv(key=k, value=_text(v)) for k, v in values.items()],
    )  # fmt: skip
    stamp = T["builtin_interfaces/msg/Time"](sec=t // NS, nanosec=t % NS)
    header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="odom")
    diag = T[DIAG](header=header, status=[st])
    return twist, diag, str(status)


def _text(v) -> str:
    return v if isinstance(v, str) else repr(float(v))


# --- reading back and plotting -----------------------------------------------------------


STATUS_NUMBERS = ("stick_x", "stick_y", "operator_speed", "cmd_x", "cmd_y", "scale_x",
                  "scale_y", "risk")  # fmt: skip
"""The numeric values of every ``vsrc`` status :func:`filter_bag` writes."""


def read_filtered(
    path, *, odom: str = "/odom", status_topic: str = "/vsrc/status"
) -> tuple[Any, Any]:
    """A filtered bag's odometry path and per-Joy status as two pandas DataFrames.

    Returns
    -------
    path : DataFrame
        ``t`` [s from the bag's first message], ``x``, ``y`` [m, odom].
    status : DataFrame
        ``t`` [s], ``status``, ``level``, and the status values (module docstring),
        with ``speed`` = |(cmd_x, cmd_y)| [m/s] (|(cmd_x, cmd_y, cmd_z)| for a 3D filter's);
        empty if the bag has no ``vsrc`` status.

    Raises
    ------
    BagError
        No such bag, a missing topic or one of the wrong type, a damaged bag or
        message, a ``vsrc`` status without :data:`STATUS_NUMBERS` (one line).
    """
    import pandas as pd

    ts = typestore()
    path = Path(path)
    reader = _open_reader(path)
    hint = "; run `vsrc bag filter` first"
    try:
        odom_c = _connection(reader, odom, ODOM, "--odom")
        diag_c = _connection(reader, status_topic, DIAG, "--status-topic", hint=hint)
        ids = {c.id for c in odom_c} | {c.id for c in diag_c}
        rows, poses = [], []
        try:
            t0 = reader.start_time
            for c, t, raw in reader.messages(connections=[*odom_c, *diag_c]):
                if c.id not in ids:
                    continue
                try:
                    msg = ts.deserialize_cdr(raw, c.msgtype)
                except Exception as exc:  # a damaged message: the parser's many errors
                    raise BagError(
                        f"{path}: a {c.msgtype} on {c.topic} at {t} ns cannot be read "
                        f"(damaged?): {_one_line(exc)}"
                    ) from None
                if c.msgtype == ODOM:
                    p = msg.pose.pose.position
                    poses.append(((t - t0) / NS, float(p.x), float(p.y)))
                else:
                    rows.extend(_status_rows(msg, (t - t0) / NS, path, c.topic, t))
        except BagError:
            raise
        except Exception as exc:  # a damaged bag: sqlite3, mcap and the parsers' errors
            raise BagError(f"{path}: cannot read the bag (damaged?): {_one_line(exc)}") from None
    finally:
        reader.close()
    path_df = pd.DataFrame(poses, columns=["t", "x", "y"]).sort_values("t", kind="stable")
    status_df = pd.DataFrame(rows).sort_values("t", kind="stable") if rows else pd.DataFrame()
    if rows:
        speed = np.hypot(status_df["cmd_x"], status_df["cmd_y"])
        if "cmd_z" in status_df:  # a 3D filter's
            speed = np.hypot(speed, status_df["cmd_z"].fillna(0.0))
        status_df["speed"] = speed
    return path_df.reset_index(drop=True), status_df.reset_index(drop=True)


def _status_rows(msg, t: float, path: Path, topic: str, stamp: int) -> list[dict]:
    """The ``vsrc`` statuses of one DiagnosticArray as rows; BagError if one lacks a value."""
    rows = []
    for s in msg.status:
        if s.name != "vsrc":
            continue
        row: dict[str, Any] = {"t": t, "status": s.message, "level": int(s.level)}
        for kv in s.values:
            if kv.key == "method":
                row[kv.key] = kv.value
                continue
            try:
                row[kv.key] = float(kv.value)
            except ValueError:
                raise BagError(
                    f"{path}: the vsrc status on {topic} at {stamp} ns has {kv.key} = "
                    f"{kv.value!r}, not a number"
                ) from None
        missing = [k for k in ("method", *STATUS_NUMBERS) if k not in row]
        if missing:
            raise BagError(
                f"{path}: the vsrc status on {topic} at {stamp} ns has no "
                f"{', '.join(missing)} (not written by `vsrc bag filter`?)"
            )
        rows.append(row)
    return rows


def plot_filtered(path_df, status_df, *, title: str = ""):
    """Figure: the odometry path; operator's and filtered speed; the scales over time."""
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11, 6.5), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=[1, 1.4])
    ax_path = fig.add_subplot(grid[:, 0])
    ax_speed = fig.add_subplot(grid[0, 1])
    ax_scale = fig.add_subplot(grid[1, 1], sharex=ax_speed)
    if len(path_df):
        ax_path.plot(path_df["x"], path_df["y"], color="tab:blue", lw=1.5)
        ax_path.plot(path_df["x"].iloc[0], path_df["y"].iloc[0], "o", color="tab:green",
                     label="start")  # fmt: skip
        ax_path.plot(path_df["x"].iloc[-1], path_df["y"].iloc[-1], "s", color="tab:red",
                     label="end")  # fmt: skip
        ax_path.legend(loc="best", fontsize=9)
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.set_xlabel("x [m, odom]")
    ax_path.set_ylabel("y [m, odom]")
    ax_path.set_title("path (recorded odometry)")
    ax_path.grid(alpha=0.3)
    if len(status_df):
        t = status_df["t"]
        ax_speed.plot(t, status_df["operator_speed"], color="0.5", lw=1.2,
                      label="operator (stick, unfiltered)")  # fmt: skip
        ax_speed.plot(t, status_df["speed"], color="tab:blue", lw=1.5, label="filtered")
        ax_scale.plot(t, status_df["scale_x"], color="tab:orange", lw=1.3, label="scale_x")
        ax_scale.plot(t, status_df["scale_y"], color="tab:purple", lw=1.3, ls="--",
                      label="scale_y")  # fmt: skip
        bad = status_df["level"] != LEVEL_OK
        if bad.any():
            ax_scale.plot(t[bad], np.zeros(int(bad.sum())), "|", color="tab:red", ms=10,
                          label="status not ok (zero command)")  # fmt: skip
        speeds = np.concatenate([status_df["operator_speed"], status_df["speed"], [0.1]])
        top = float(np.max(speeds[np.isfinite(speeds)]))  # a non-finite value is not drawn
        ax_speed.set_ylim(-0.05 * top, 1.3 * top)  # room for the legend above the curves
        ax_speed.legend(loc="upper right", fontsize=9, ncols=2)
        ax_scale.legend(loc="upper right", fontsize=9, ncols=3)
    ax_speed.set_ylabel("speed [m/s]")
    ax_speed.set_title("commanded speed")
    ax_speed.grid(alpha=0.3)
    ax_scale.set_ylabel("scale (S/S_c)")
    ax_scale.set_xlabel("time [s from the bag's start]")
    ax_scale.set_ylim(-0.05, 1.3)
    ax_scale.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    return fig


def warn(text: str) -> None:
    """Print a warning line on stderr."""
    print(f"warning: {text}", file=sys.stderr)
