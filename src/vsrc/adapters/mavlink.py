"""A vsrc safety filter between a pilot's stick and a MAVLink autopilot.

Two layers:

* **Pure** (no pymavlink, no sockets, the clock injected): :func:`body_to_ned`,
  :func:`obstacle_points` (``OBSTACLE_DISTANCE`` → world points), :class:`Bridge` and
  :class:`Bridge3D` (messages in → velocity set-points out) and :class:`SimVehicle`,
  :class:`SimVehicle3D` (the simulator's robot as a MAVLink vehicle would report it).
* **I/O** (pymavlink, MAVLink 2, the ``ardupilotmega`` dialect: :func:`mavlink`):
  :class:`BridgeLink` runs a bridge on a connection (``vsrc mavlink``),
  :class:`SimLink` and :class:`SimLink3D` run a simulated vehicle on one
  (``vsrc mavlink-sim``, ``--dims 3``).

Frames
------
The law runs in the vehicle's local NED frame, horizontal part: world x = north
[m], world y = east [m], exactly the ``x``, ``y`` of ``LOCAL_POSITION_NED``. (NED's
x, y are a left-handed pair seen from above; the law does not care, since stick,
position, velocity and obstacles all share the frame.) Yaw ψ [rad] is ``ATTITUDE.yaw``,
the heading clockwise from north, so the vehicle's forward axis is (cos ψ, sin ψ).

*Stick.* ``MANUAL_CONTROL`` x is forward, y is right (±1000 = full). With
``stick_frame="body"`` (the default, as PX4's position-control manual mapping)
forward/right are the vehicle's body axes rotated by yaw into NED
(:func:`body_to_ned`); with ``stick_frame="ned"`` forward = north and right = east.

*Obstacles.* ``OBSTACLE_DISTANCE`` bin ``i`` lies at angle ``angle_offset +
i·increment`` [deg] (``increment_f`` when non-zero), clockwise from the frame's forward
axis: the vehicle's heading for ``MAV_FRAME_BODY_FRD``, north for
``MAV_FRAME_LOCAL_NED`` (and ``MAV_FRAME_GLOBAL``, MAVLink's default, also
north-aligned). A point at distance d and angle θ is ``p + d·(cos a, sin a)`` with
``a = θ`` (north-aligned) or ``a = ψ + θ`` (body), p the latest position.

*More than 72 bins, several sensors.* Each ``OBSTACLE_DISTANCE`` is a *sector*,
keyed by its sender (system, component), frame and ``angle_offset``; the scan the law
sees is the union of every sector's latest message, and its age is that of the
oldest sector. A sweep of more than 72 bins split over messages with different
offsets, or several sensors, is thus seen whole. A sector that falls silent (older than
``max_data_age``) keeps its points, and no set-point may have a component toward a
heading only silent sectors covered (``silent_sectors="mask"``, the default: the stick
is projected onto the clear headings, and a law's command that still heads into them is
zero, status ``"no-data: …"``); ``silent_sectors="stop"`` stops the vehicle
(``"stale-data"``) until it speaks again. With every sector silent the data is stale.

*Set-points.* ``SET_POSITION_TARGET_LOCAL_NED`` in ``MAV_FRAME_LOCAL_NED`` with
type mask 3527 (use vx, vy, vz only), vz = 0.

Fail-safes (:class:`Bridge`): position (or, when it is needed, attitude) older than
``max_data_age`` → zero set-points, status ``"stale-data: …"``; obstacle data older
than that → zero set-points, status ``"stale-data"`` (the controller's own check);
no ``MANUAL_CONTROL`` for :data:`STICK_TIMEOUT` → zero stick. Ages are measured from
the message's arrival on the bridge's monotonic clock. *When the bridge dies* the
vehicle flies its last set-point for its offboard-loss timeout, then brakes: every
set-point is therefore cut to a speed it can fly for ``link_timeout``
(:data:`LINK_TIMEOUT`) and still stop short of the scan's obstacles
(:func:`vsrc.core.hold.hold_speed`, ``Setpoint.hold_limit``).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from vsrc.adapters import status_text
from vsrc.core.controller import RateController
from vsrc.core.hold import hold_speed
from vsrc.core.params import Params

__all__ = [
    "HEARTBEAT_TIMEOUT",
    "LOG_COLUMNS",
    "LOG3_COLUMNS",
    "LINK_TIMEOUT",
    "MAX_JUMP",
    "MAX_SECTORS",
    "MAV_FRAME_BODY_FRD",
    "MAV_FRAME_GLOBAL",
    "MAV_FRAME_LOCAL_NED",
    "STICK_TIMEOUT",
    "TYPE_MASK_VELOCITY",
    "UINT16_MAX",
    "BIN3",
    "MAX_POINTS3",
    "MAX_YAW_RATE",
    "TYPE_MASK_VELOCITY_YAW_RATE",
    "Bridge",
    "Bridge3D",
    "BridgeLink",
    "FlightLog",
    "LinkError",
    "Setpoint",
    "SIM_BIN3",
    "SimLink",
    "SimLink3D",
    "SimVehicle",
    "SimVehicle3D",
    "body_to_ned",
    "check_url",
    "mavlink",
    "obstacle_points",
    "world_to_ned",
]

FLOAT32_MAX = 3.4028234663852886e38
"""The largest float32: MAVLink's float fields hold no more."""
UINT16_MAX = 65535
"""``OBSTACLE_DISTANCE.distances[i]`` meaning "no obstacle" in that bin."""

TYPE_MASK_VELOCITY = 3527
"""``POSITION_TARGET_TYPEMASK`` that uses vx, vy, vz only (ignores position,
acceleration, yaw and yaw rate): 1+2+4 + 64+128+256 + 1024+2048."""

MAV_FRAME_GLOBAL = 0
MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_BODY_FRD = 12
MAV_TYPE_GCS = 6
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_TYPE_QUADROTOR = 2
MAV_AUTOPILOT_GENERIC = 0
MAV_AUTOPILOT_INVALID = 8
MAV_COMP_ID_ONBOARD_COMPUTER = 191
MAV_STATE_ACTIVE = 4
MAV_DISTANCE_SENSOR_LASER = 0
INT16_MAX = 32767  # MANUAL_CONTROL: "this axis is invalid/unused"

STICK_TIMEOUT = 0.5
"""No ``MANUAL_CONTROL`` for this long [s] → the stick reads zero."""

LINK_TIMEOUT = 3.0
"""How long [s] the vehicle may keep flying the last set-point when the stream stops
(``--link-timeout``): every set-point is one it can fly that long and still brake short
of every obstacle (:func:`vsrc.core.hold.hold_speed`). The default is the longer of
the two autopilots' shipped defaults: ArduPilot Copter's guided-mode timeout
(``GUID_TIMEOUT``, 3 s) and PX4's offboard-loss timeout (``COM_OF_LOSS_T``, 1 s);
docs/mavlink.md, "When the bridge dies"."""

HEARTBEAT_TIMEOUT = 3.0
"""No ``HEARTBEAT`` from the vehicle for this long [s] → the link is reported dead."""

MAX_JUMP = 0.5
"""A position this far [m] from where the last one and its velocity predict is a jump
(an estimator reset, a new origin): the held scan, placed with the old position, is
dropped until a new one arrives (``--max-jump``)."""

MAX_SECTORS = 256
"""The most ``OBSTACLE_DISTANCE`` sectors held (a 360° sweep in 1° parts is 360 / 72 = 5):
a message that would add one more is ignored (counted, ``"too many sectors"``), so the
table, and the time a message takes, stay bounded whatever offsets a sensor sends."""

TYPE_MASK_VELOCITY_YAW_RATE = 1479
"""``POSITION_TARGET_TYPEMASK`` that uses vx, vy, vz and the yaw rate (ignores position,
acceleration and yaw): 1+2+4 + 64+128+256 + 1024 (:class:`Bridge3D`)."""

MAX_YAW_RATE = math.radians(150.0)
"""The yaw rate of a full yaw stick [rad/s] (:class:`Bridge3D`): PX4's
``MPC_MAN_Y_MAX`` default, 150 °/s."""

BIN3 = 5.0
"""The direction bins of ``OBSTACLE_DISTANCE_3D`` points [deg of azimuth and of elevation,
from the vehicle] (:class:`Bridge3D`): 72 × 36 = 2,592 per sender."""

MAX_POINTS3 = 8192
"""The most ``OBSTACLE_DISTANCE_3D`` directions held, over all senders (:class:`Bridge3D`)."""

MAX_LINK_TIMEOUT = 60.0
"""The longest ``link_timeout`` taken [s] (PX4's ``COM_OF_LOSS_T`` goes to 60 s)."""

_NORTH_ALIGNED = (MAV_FRAME_GLOBAL, MAV_FRAME_LOCAL_NED)
_VEHICLE_MESSAGES = ("LOCAL_POSITION_NED", "ATTITUDE", "OBSTACLE_DISTANCE")
_NUMBER = re.compile(r"\d+(\.\d+)?")


def mavlink() -> Any:
    """Import pymavlink's MAVLink 2 ``mavutil`` (or say which extra to install), with the
    ``ardupilotmega`` dialect: every ``common`` message, and ArduPilot's, among them
    ``OBSTACLE_DISTANCE_3D`` (:class:`Bridge3D`), which ``common`` does not define (with
    ``common`` a link parsed none, and the 3D bridge over a socket saw no 3D points)."""
    os.environ["MAVLINK20"] = "1"  # before pymavlink loads its dialect
    from vsrc.adapters import require

    mavutil = require("pymavlink.mavutil", "mavlink", "vsrc mavlink")
    mavutil.set_dialect("ardupilotmega")
    return mavutil


# --- geometry ----------------------------------------------------------------------------


def body_to_ned(forward: float, right: float, yaw: float) -> tuple[float, float]:
    """Rotate a body-frame (forward, right) vector by yaw into NED (north, east).

    Parameters
    ----------
    forward, right : float
        Components along the vehicle's forward and right axes (any unit).
    yaw : float
        Heading [rad], clockwise from north (``ATTITUDE.yaw``).

    Returns
    -------
    (float, float)
        ``(north, east)``.

    Examples
    --------
    Facing east (yaw 90°), forward is east and right is south:

    >>> [round(v, 12) + 0.0 for v in body_to_ned(1.0, 0.0, math.pi / 2)]
    [0.0, 1.0]
    >>> [round(v, 12) + 0.0 for v in body_to_ned(0.0, 1.0, math.pi / 2)]
    [-1.0, 0.0]
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return forward * c - right * s, forward * s + right * c


def obstacle_points(
    distances,
    *,
    increment: float,
    increment_f: float = 0.0,
    angle_offset: float = 0.0,
    min_distance: float,
    max_distance: float,
    frame: int = MAV_FRAME_GLOBAL,
    position=(0.0, 0.0),
    yaw: float = 0.0,
    unknown: float | None = None,
) -> np.ndarray:
    """World-frame (NED x, y) obstacle points of one ``OBSTACLE_DISTANCE`` message.

    Parameters
    ----------
    distances : sequence of int
        ``distances[i]`` [cm], as MAVLink defines them: above ``max_distance`` (the
        spec's ``max_distance + 1``) = no obstacle (skipped); :data:`UINT16_MAX` =
        unknown or not used (skipped, or an obstacle at ``unknown`` cm when that is
        given); a reading below ``min_distance`` (0: "practically touching") is an
        obstacle at the distance read: closer than the sensor can measure is never
        free space.
    increment : float
        Angular width of a bin [deg] (the message's uint8 field).
    increment_f : float
        The same as a float [deg]; used instead of ``increment`` when non-zero.
    angle_offset : float
        Angle of bin 0 [deg], clockwise from the frame's forward axis.
    min_distance, max_distance : float
        Valid range [cm].
    frame : int
        ``MAV_FRAME_BODY_FRD`` (12): angles from the heading; ``MAV_FRAME_LOCAL_NED``
        (1) or ``MAV_FRAME_GLOBAL`` (0): angles from north.
    position : (float, float)
        The vehicle's position [m, NED x, y].
    yaw : float
        The vehicle's heading [rad, clockwise from north]; used with ``BODY_FRD``.
    unknown : float, optional
        Where an unknown bin's obstacle lies [cm] (the bridge's
        ``unknown_as_obstacle``); None: unknown bins are skipped.

    Returns
    -------
    ndarray, shape (M, 2)
        The obstacle points [m, NED x (north), y (east)].

    Raises
    ------
    ValueError
        For a frame other than those three, a bin width that is not positive, a range
        that is not ``0 <= min_distance <= max_distance`` with ``max_distance > 0``, or
        a non-finite ``angle_offset``.

    Examples
    --------
    At yaw 90° an obstacle 2 m ahead in the body frame lies 2 m east:

    >>> d = [UINT16_MAX] * 72
    >>> d[0] = 200
    >>> obstacle_points(d, increment=5, min_distance=10, max_distance=1000,
    ...                 frame=MAV_FRAME_BODY_FRD, yaw=math.pi / 2).round(12) + 0.0
    array([[0., 2.]])
    """
    step = float(increment_f) if increment_f else float(increment)
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"OBSTACLE_DISTANCE increment must be > 0 [deg], got {step!r}")
    if frame in _NORTH_ALIGNED:
        base = 0.0
    elif frame == MAV_FRAME_BODY_FRD:
        base = float(yaw)
    else:
        raise ValueError(
            f"OBSTACLE_DISTANCE frame must be MAV_FRAME_BODY_FRD (12), MAV_FRAME_LOCAL_NED (1) "
            f"or MAV_FRAME_GLOBAL (0), got {frame}"
        )
    lo, hi = float(min_distance), float(max_distance)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi and hi > 0):
        raise ValueError(
            f"OBSTACLE_DISTANCE range must be 0 <= min_distance <= max_distance, max_distance "
            f"> 0 [cm], got min_distance {min_distance!r}, max_distance {max_distance!r}"
        )
    offset = float(angle_offset)
    if not math.isfinite(offset):
        raise ValueError(f"OBSTACLE_DISTANCE angle_offset must be finite, got {angle_offset!r}")
    d = np.asarray(distances, dtype=np.float64)
    i = np.arange(d.shape[0])
    # MAVLink: UINT16_MAX unknown, above max_distance no obstacle; a reading below
    # min_distance (0: "practically touching") is an obstacle at least that close
    unseen = d == UINT16_MAX
    valid = ~unseen & (d <= hi)
    if unknown is not None:
        d = np.where(unseen, float(unknown), d)
        valid |= unseen
    angle = base + np.radians(offset + i[valid] * step)
    r = d[valid] * 0.01
    return np.column_stack([position[0] + r * np.cos(angle), position[1] + r * np.sin(angle)])


# --- the bridge --------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Setpoint:
    """One velocity set-point the bridge sends.

    Attributes
    ----------
    t : float
        Bridge clock [s].
    vx, vy : float
        Commanded velocity [m/s, NED north, east]; vz is always 0.
    status : str
        The controller's status (``"ok"``, ``"stale-data…"``, ``"invalid-input: …"``).
    stick : (float, float)
        The stick used, in the world (NED) frame.
    stick_ok : bool
        False when the stick was zeroed because no stick arrived for :data:`STICK_TIMEOUT`.
    hold_limit : float
        The largest speed [m/s] along the law's command that the vehicle could fly for
        the bridge's ``link_timeout`` and still brake short of every obstacle seen
        (``inf``: nothing in the way); the set-point is cut to it.
    vz, yaw_rate : float
        In 3D (:class:`Bridge3D`): the vertical velocity [m/s, NED down] and the yaw
        rate [rad/s] sent; 0 in 2D.
    stick_down : float
        In 3D: the stick's vertical part in NED (down positive; climbing is negative).
    """

    t: float
    vx: float
    vy: float
    status: str
    stick: tuple[float, float]
    stick_ok: bool
    hold_limit: float = math.inf
    vz: float = 0.0
    yaw_rate: float = 0.0
    stick_down: float = 0.0


class Bridge:
    """The safety filter's state machine: MAVLink messages in, set-points out.

    Feed it every message (:meth:`handle`) and call :meth:`tick` at the output rate;
    the clock is whatever ``now`` the caller passes (monotonic seconds).

    Parameters
    ----------
    method : str
        A :data:`vsrc.core.controller.ALL_METHODS` method.
    params : Params, optional
    max_data_age : float
        Oldest position, attitude or obstacle data [s] the law may use.
    stick_frame : {"body", "ned"}
        How MANUAL_CONTROL's forward/right map to NED (module docstring).
    stick_timeout : float
        No stick for this long [s] → zero stick.
    link_timeout : float
        How long [s] the vehicle keeps flying the last set-point if the set-points stop
        (the autopilot's offboard-loss timeout, :data:`LINK_TIMEOUT`). Every set-point
        is cut to a speed the vehicle can fly for ``link_timeout`` + ``params.latency``
        + the position's age and then brake from at ``params.a_max`` with its disc
        (``robot_radius`` + ``margin``) short of every obstacle in the scan.
    heartbeat_timeout : float
        No vehicle HEARTBEAT for this long [s] → :meth:`link_alive` is False.
    target_system : int, optional
        The vehicle's MAVLink system id; None: the first autopilot ``HEARTBEAT``'s,
        then fixed. State, heartbeats and obstacle data from any other system are
        ignored and counted (:attr:`ignored`); ``MANUAL_CONTROL`` (which comes from a
        ground station, another system) is taken when its ``target`` is the vehicle's
        system (or 0).
    unknown_as_obstacle : bool
        An ``OBSTACLE_DISTANCE`` bin of :data:`UINT16_MAX` ("unknown/not used") is an
        obstacle at the sensor's ``min_distance``, though never inside the robot's disc
        (at least ``robot_radius + margin`` + 1 cm away), so the vehicle does not move
        toward a direction it cannot see, but can move away from it (as PX4's
        collision prevention with its default ``CP_GO_NO_DATA`` = 0). False: unknown
        bins are free space (for a sensor whose unused bins lie where the vehicle never
        flies).
    max_jump : float
        A position farther than this [m] from where the previous one and its velocity
        predict (an estimator reset) drops the held scan: stale data until a new
        ``OBSTACLE_DISTANCE`` arrives.
    silent_sectors : {"mask", "stop"}
        What a sector older than ``max_data_age`` does while others are fresh.
        ``"mask"``: the headings only silent sectors covered are :attr:`unknown`; the
        stick is projected onto the headings at least 90° from all of them (one arc, of
        180° less their width; none when they span half a circle or more: zero,
        ``"no-data: …"``), and a law's command that still heads within 90° of them is
        zero. An obstacle only a silent sensor could see is then never approached: the
        distance to any point at those headings does not fall, and a point at another
        heading is in a fresh sector's view. ``"stop"``: the scan is as old as its
        oldest sector (zero set-points, ``"stale-data"``).

    Examples
    --------
    >>> from types import SimpleNamespace as M
    >>> b = Bridge("R3", max_data_age=0.5)
    >>> b.tick(0.0).status   # nothing heard yet
    'stale-data: no LOCAL_POSITION_NED'
    >>> b.handle(M(get_type=lambda: "LOCAL_POSITION_NED", x=0.0, y=0.0, vx=0.0, vy=0.0), 0.0)
    >>> b.handle(M(get_type=lambda: "ATTITUDE", yaw=0.0), 0.0)
    >>> b.handle(M(get_type=lambda: "OBSTACLE_DISTANCE", distances=[1001] * 72,
    ...            increment=5, increment_f=0.0, angle_offset=0.0, min_distance=10,
    ...            max_distance=1000, frame=MAV_FRAME_BODY_FRD), 0.0)
    >>> b.handle(M(get_type=lambda: "MANUAL_CONTROL", x=1000, y=0), 0.0)
    >>> sp = b.tick(0.02)
    >>> sp.status, sp.vx, sp.vy
    ('ok', 5.0, 0.0)
    >>> b.handle(M(get_type=lambda: "OBSTACLE_DISTANCE", distances=[300] * 72,
    ...            increment=5, increment_f=0.0, angle_offset=0.0, min_distance=10,
    ...            max_distance=1000, frame=MAV_FRAME_BODY_FRD), 0.02)
    >>> sp = b.tick(0.04)     # walls 3 m away: 5 m/s held for 3 s would not stop in time
    >>> round(sp.vx, 3), round(sp.hold_limit, 3)   # 2.8 m of room, 3.04 s on hold
    (0.917, 0.917)
    >>> b.tick(0.6).status   # position, attitude and scan are 0.6 s old
    'stale-data: LOCAL_POSITION_NED 0.60 s old'
    """

    def __init__(
        self,
        method: str,
        params: Params | None = None,
        *,
        max_data_age: float = 0.5,
        stick_frame: str = "body",
        stick_timeout: float = STICK_TIMEOUT,
        link_timeout: float = LINK_TIMEOUT,
        heartbeat_timeout: float = HEARTBEAT_TIMEOUT,
        target_system: int | None = None,
        unknown_as_obstacle: bool = True,
        max_jump: float = MAX_JUMP,
        silent_sectors: str = "mask",
        controller_options: dict | None = None,
    ):
        if silent_sectors not in ("mask", "stop"):
            raise ValueError(f"silent_sectors must be 'mask' or 'stop', got {silent_sectors!r}")
        self.silent_sectors = silent_sectors
        if stick_frame not in ("body", "ned"):
            raise ValueError(f"stick_frame must be 'body' or 'ned', got {stick_frame!r}")
        lt = link_timeout
        if (isinstance(lt, bool) or not isinstance(lt, int | float) or not math.isfinite(lt)
                or not 0 <= lt <= MAX_LINK_TIMEOUT):  # fmt: skip
            raise ValueError(
                f"link_timeout must be a number in [0, {MAX_LINK_TIMEOUT:g}] [s], got {lt!r}"
            )
        self.controller = RateController(
            method, params, max_data_age=max_data_age, **(controller_options or {})
        )
        self.max_data_age = float(max_data_age)
        self.stick_frame = stick_frame
        self.stick_timeout = stick_timeout
        self.link_timeout = float(link_timeout)
        self.heartbeat_timeout = heartbeat_timeout
        if target_system is not None and not (
            isinstance(target_system, int) and not isinstance(target_system, bool)
            and 1 <= target_system <= 255
        ):  # fmt: skip
            raise ValueError(
                f"target_system must be a MAVLink system id 1-255, got {target_system!r}"
            )
        self.target_system = target_system
        self.unknown_as_obstacle = bool(unknown_as_obstacle)
        self.type_mask = TYPE_MASK_VELOCITY  # what the set-points carry (vx, vy; vz = 0)
        if not (isinstance(max_jump, int | float) and math.isfinite(max_jump) and max_jump > 0):
            raise ValueError(f"max_jump must be a finite number > 0 [m], got {max_jump!r}")
        self.max_jump = float(max_jump)
        self.ignored: dict[str, int] = {}  # why → how many messages
        self.last_command = None  # the law's Command of the last tick that ran it
        self._jump: str | None = None  # why the held scan was dropped, until a new one
        self.position: tuple[float, float] | None = None
        self.velocity = (0.0, 0.0)
        self.position_time: float | None = None
        self.yaw: float | None = None
        self.yaw_time: float | None = None
        self.stick_body = (0.0, 0.0)  # (forward, right), each in [-1, 1]
        self.stick_time: float | None = None
        self.heartbeat_time: float | None = None
        self.vehicle: tuple[int, int] | None = None  # (system id, component id)
        self.vehicle_source = ""  # how the vehicle was chosen (said once by the link)
        self.dropped: str | None = None  # why the last OBSTACLE_DISTANCE was not used
        self._scan: np.ndarray | None = None
        self._points = np.empty((0, 2))  # every current sector's points (the hold check)
        self._scan_time: float | None = None
        self._sectors: dict[tuple, tuple[np.ndarray, float]] = {}
        self._spans: dict[tuple, tuple[float, float, int]] = {}  # offset, bin width, bins
        self._headings: dict[tuple, tuple[float, float]] = {}  # NED start, width [deg]
        self._heights: dict[tuple, float] = {}  # the vehicle's NED z when each was taken
        self.height = 0.0  # the vehicle's NED z [m] (Bridge3D; 0 in 2D)
        self._silent: frozenset = frozenset()  # sectors older than max_data_age
        self.unknown: list[tuple[float, float]] = []  # headings only silent sectors saw

    def warm_up(self) -> None:
        """Compile the law now (numba, seconds on a cold cache), not on the first tick."""
        self.controller.step((0.5, 0.0), (0.0, 0.0), (1.0, 0.0), np.array([[1.0, 0.1]]), t=0.0)
        self.controller.reset()

    # -- input

    def handle(self, msg: Any, now: float) -> None:
        """Take one message (a pymavlink message, or any object with ``get_type()``
        and the message's fields) received at bridge time ``now`` [s]."""
        kind = msg.get_type()
        if kind in _VEHICLE_MESSAGES and not self._from_vehicle(msg, kind):
            return
        if kind == "LOCAL_POSITION_NED":
            state = (float(msg.x), float(msg.y), float(msg.vx), float(msg.vy))
            if not all(math.isfinite(v) for v in state):
                self._ignore(
                    "non-finite state", f"LOCAL_POSITION_NED with a non-finite value {state}"
                )
                return
            self._check_jump(state, now)
            self.position = state[:2]
            self.velocity = state[2:]
            self.position_time = now
        elif kind == "ATTITUDE":
            yaw = float(msg.yaw)
            if not math.isfinite(yaw):
                self._ignore("non-finite state", f"ATTITUDE with a non-finite yaw {yaw!r}")
                return
            self.yaw = yaw
            self.yaw_time = now
        elif kind == "OBSTACLE_DISTANCE":
            self._obstacles(msg, now)
        elif kind == "MANUAL_CONTROL":
            target = getattr(msg, "target", 0)
            system = self.vehicle[0] if self.vehicle is not None else self.target_system
            if target not in (0, system) and system is not None:
                self._ignore("other system", f"MANUAL_CONTROL for system {target}, not the "
                             f"vehicle's {system}")  # fmt: skip
                return
            self.set_stick(_axis(msg.x), _axis(msg.y), now)
        elif kind == "HEARTBEAT":
            if msg.type == MAV_TYPE_GCS or msg.autopilot == MAV_AUTOPILOT_INVALID:
                return  # a ground station or another companion, not the vehicle
            if not self._from_vehicle(msg, kind):
                return
            if hasattr(msg, "get_srcSystem"):
                source = (msg.get_srcSystem(), msg.get_srcComponent())
                if self.vehicle is not None and source != self.vehicle:
                    self._ignore("second autopilot", f"HEARTBEAT of a second autopilot "
                                 f"{source}; set-points stay with {self.vehicle}")  # fmt: skip
                    return
                if self.vehicle is None:
                    how = (
                        "--target-system" if self.target_system else "the first autopilot HEARTBEAT"
                    )
                    self.vehicle_source = f"system {source[0]} component {source[1]} ({how})"
                self.vehicle = source
            self.heartbeat_time = now

    def _from_vehicle(self, msg: Any, kind: str) -> bool:
        """Whether a message comes from the vehicle's system: ``target_system``, else the
        first autopilot heard (any system before one is heard)."""
        system = self.vehicle[0] if self.vehicle is not None else self.target_system
        if system is None or not hasattr(msg, "get_srcSystem"):
            return True
        if msg.get_srcSystem() == system:
            return True
        self._ignore("other system", f"{kind} from system {msg.get_srcSystem()}, not the "
                     f"vehicle's {system}")  # fmt: skip
        return False

    def _ignore(self, why: str, detail: str) -> None:
        """Count a message not used, and say why (:attr:`dropped`)."""
        self.ignored[why] = self.ignored.get(why, 0) + 1
        self.dropped = detail

    def _check_jump(self, state: tuple, now: float) -> None:
        """Drop the held scan if the position jumped (``max_jump``)."""
        if self.position is None or self.position_time is None:
            return
        dt = now - self.position_time
        px = self.position[0] + self.velocity[0] * dt
        py = self.position[1] + self.velocity[1] * dt
        jump = math.hypot(state[0] - px, state[1] - py)
        if jump > self.max_jump and self._sectors:
            self._drop_all(f"position jumped {jump:.2f} m")

    def _drop_all(self, why: str) -> None:
        """Drop the held scan (every sector) until a new one arrives: ``why`` said in the
        status (a position jump)."""
        self._sectors.clear()
        self._spans.clear()
        self._headings.clear()
        self._heights.clear()
        self._silent, self.unknown = frozenset(), []
        self._jumped()
        self._scan, self._points, self._scan_time = None, np.empty((0, 2)), None
        self._jump = f"{why}; waiting for a new OBSTACLE_DISTANCE"
        self.dropped = f"the held scan (the {self._jump})"

    def _jumped(self) -> None:
        """What else a position jump drops (Bridge3D: its 3D points)."""

    def set_stick(self, forward: float, right: float, now: float) -> None:
        """Set the stick from a local input: ``forward``, ``right`` in [-1, 1]."""
        self.stick_body = (min(max(forward, -1.0), 1.0), min(max(right, -1.0), 1.0))
        self.stick_time = now

    def _obstacles(self, msg: Any, now: float) -> None:
        body = msg.frame == MAV_FRAME_BODY_FRD
        if self.position is None or (body and self.yaw is None):
            self.dropped = "OBSTACLE_DISTANCE before the first LOCAL_POSITION_NED/ATTITUDE"
            return
        try:
            points = obstacle_points(
                msg.distances,
                increment=msg.increment,
                increment_f=msg.increment_f,
                angle_offset=msg.angle_offset,
                min_distance=msg.min_distance,
                max_distance=msg.max_distance,
                frame=msg.frame,
                position=self.position,
                yaw=self.yaw or 0.0,
                unknown=self._unknown_cm(msg.min_distance),
            )
        except ValueError as exc:
            self._ignore("bad OBSTACLE_DISTANCE", str(exc))
            return
        src = (
            (msg.get_srcSystem(), msg.get_srcComponent()) if hasattr(msg, "get_srcSystem") else None
        )
        key = (src, int(msg.frame), round(float(msg.angle_offset), 2))
        if key not in self._sectors and len(self._sectors) >= MAX_SECTORS:
            self._ignore("too many sectors", f"OBSTACLE_DISTANCE at a new angle_offset "
                         f"{msg.angle_offset!r} with {MAX_SECTORS} sectors held")  # fmt: skip
            return
        step = float(msg.increment_f) if msg.increment_f else float(msg.increment)
        self._sectors[key] = (points, now)
        self._heights[key] = self.height
        self._spans[key] = (float(msg.angle_offset), step, len(msg.distances))
        base = math.degrees(self.yaw or 0.0) if body else 0.0
        n = len(msg.distances)
        self._headings[key] = (base + float(msg.angle_offset) - step / 2.0, n * step)
        self._supersede(key)
        self._jump = None
        self.dropped = None
        self._take_sectors(now)

    def _take_sectors(self, now: float) -> None:
        """Make the scan the law sees from every sector's latest points (a silent one's
        too: where an obstacle was seen it stays). With ``silent_sectors="stop"`` the scan
        is as old as its oldest sector, so a sector (a sensor, or one part of a > 72-bin
        sweep) that stops means stale data; with ``"mask"`` it is as old as its oldest
        fresh sector, and the headings only silent sectors covered are :attr:`unknown`."""
        ages = {k: t for k, (_, t) in self._sectors.items()}
        self._silent = frozenset(k for k, t in ages.items() if now - t > self.max_data_age)
        fresh = [t for k, t in ages.items() if k not in self._silent]
        self._scan = self._points = np.concatenate([p for p, _ in self._sectors.values()])
        if self.silent_sectors == "stop" or not fresh:
            self._scan_time = min(ages.values())
            self.unknown = []
            return
        self._scan_time = min(fresh)
        seen = [h for k, h in self._headings.items() if k not in self._silent]
        lost = [h for k, h in self._headings.items() if k in self._silent]
        self.unknown = _minus(_arcs(lost), _arcs(seen)) if lost else []

    def _unknown_cm(self, min_distance: float) -> float | None:
        """Where an unknown bin's obstacle lies [cm] (``unknown_as_obstacle``)."""
        if not self.unknown_as_obstacle:
            return None
        p = self.controller.params
        outside = 100.0 * (p.robot_radius + p.margin) + 1.0
        try:
            return max(float(min_distance), outside)
        except (TypeError, ValueError):
            return outside  # the range check refuses the message

    def _supersede(self, key: tuple) -> None:
        """Drop the sectors of ``key``'s sensor (sender and frame) whose every bin
        direction lies within newer sectors of the same sensor: a sensor that moved
        its offsets (one message at a new ``angle_offset`` used to leave the old sector
        to go stale for good, and the table grew without bound). A sector no newer one
        covers stays, and makes the scan stale when it is: directions not seen again are
        never taken for free space."""
        mine = [k for k in self._sectors if k[:2] == key[:2]]
        mine.sort(key=lambda k: self._sectors[k][1])  # oldest first
        for i, old in enumerate(mine[:-1]):
            newer = [self._spans[k] for k in mine[i + 1 :]]
            offset, step, n = self._spans[old]
            if all(_covered((offset + j * step) % 360.0, newer) for j in range(n)):
                del self._sectors[old]
                del self._spans[old]
                del self._headings[old]
                del self._heights[old]

    # -- output

    def link_alive(self, now: float) -> bool:
        """Whether a vehicle HEARTBEAT arrived within ``heartbeat_timeout``."""
        return (
            self.heartbeat_time is not None and now - self.heartbeat_time <= self.heartbeat_timeout
        )

    def stick_world(self, now: float) -> tuple[tuple[float, float], bool]:
        """The stick in NED and whether it is fresh (else it is zero)."""
        if self.stick_time is None or now - self.stick_time > self.stick_timeout:
            return (0.0, 0.0), False
        f, r = self.stick_body
        if self.stick_frame == "ned":
            return (f, r), True
        return body_to_ned(f, r, self.yaw or 0.0), True

    def tick(self, now: float) -> Setpoint:
        """This tick's set-point at bridge time ``now`` [s]; never raises."""
        stick, stick_ok = self.stick_world(now)
        stale = self._stale(now)
        if stale is not None:
            return Setpoint(now, 0.0, 0.0, stale, stick, stick_ok)
        if self.silent_sectors == "mask" and self._sectors:
            silent = frozenset(k for k, (_, t) in self._sectors.items()
                               if now - t > self.max_data_age)  # fmt: skip
            if silent != self._silent:
                self._take_sectors(now)  # a sector fell silent: the scan is handed again
        allowed = _allowed(self.unknown) if self.unknown else None
        where = ", ".join(f"{a:.0f}-{b:.0f}°" for a, b in self.unknown)
        if self.unknown and allowed is None:
            return Setpoint(now, 0.0, 0.0, f"no-data: only a silent sector saw {where}; no "
                            "heading is clear of it", stick, stick_ok)  # fmt: skip
        # no command toward what only a silent sector saw: the stick onto the clear headings
        law_stick = _onto(stick, allowed) if allowed is not None else stick
        scan, self._scan = self._scan, None  # a new scan goes to the controller once
        cmd = self.controller.step(
            law_stick, self.position, self.velocity, obstacles=scan, t=now,
            scan_time=self._scan_time,
        )  # fmt: skip
        self.last_command = cmd
        vx, vy = (float(v) for v in cmd.velocity)
        if not (abs(vx) <= FLOAT32_MAX and abs(vy) <= FLOAT32_MAX):
            # SET_POSITION_TARGET_LOCAL_NED carries float32: a command it cannot hold
            # (an absurd S_c) goes out as zero, never as an exception in the link
            return Setpoint(now, 0.0, 0.0, "internal-error: set-point beyond float32", stick,
                            stick_ok)  # fmt: skip
        status = status_text(cmd.status)
        if allowed is not None:
            if (vx or vy) and not _heading_within(vx, vy, allowed):
                return Setpoint(now, 0.0, 0.0, f"no-data: the law's command heads toward "
                                f"{where}, seen only by a silent sector", stick,
                                stick_ok)  # fmt: skip
            if law_stick != stick:
                status += f" (stick masked: no fresh data toward {where})"
        limit = self._hold_limit((vx, vy), now)
        speed = math.hypot(vx, vy)
        if speed > limit:
            vx, vy = vx * limit / speed, vy * limit / speed
        return Setpoint(now, vx, vy, status, stick, stick_ok, limit)

    @property
    def scan_time(self) -> float | None:
        """When the held scan's oldest sector arrived [s, bridge clock] (None: no scan)."""
        return self._scan_time

    def closest(self) -> float:
        """The distance [m] from the vehicle to the nearest obstacle point of the scan
        (``inf`` with none, or before a position)."""
        if self.position is None or len(self._points) == 0:
            return math.inf
        rel = self._points - np.asarray(self.position)
        return float(np.sqrt(np.min(np.einsum("ij,ij->i", rel, rel))))

    def _hold_limit(self, command: tuple[float, float], now: float) -> float:
        """The speed along ``command`` the vehicle may fly for the link timeout (and the
        law's latency, and the age of the position it was computed from) and still
        brake short of the scan's obstacles (:func:`vsrc.core.hold.hold_speed`)."""
        p = self.controller.params
        return hold_speed(
            self.position, command, self._points,
            hold=self.link_timeout + p.latency + (now - self.position_time),
            a_max=p.a_max, radius=p.robot_radius + p.margin,
        )  # fmt: skip

    def _stale(self, now: float) -> str | None:
        if self.position_time is None:
            return "stale-data: no LOCAL_POSITION_NED"
        if self._jump is not None:
            return f"stale-data: {self._jump}"
        age = now - self.position_time
        if age > self.max_data_age:
            return f"stale-data: LOCAL_POSITION_NED {age:.2f} s old"
        if self.stick_frame == "body":
            if self.yaw_time is None:
                return "stale-data: no ATTITUDE"
            age = now - self.yaw_time
            if age > self.max_data_age:
                return f"stale-data: ATTITUDE {age:.2f} s old"
        return None


class Bridge3D(Bridge):
    """The bridge in 3D (docs/mavlink.md, "In 3D"): the same fail-safes as
    :class:`Bridge`, with the law in space (``RateController(..., dims=3)``) in the NED
    frame itself (x north, y east, z down: the law is the same in any orthonormal
    frame).

    - ``LOCAL_POSITION_NED``'s z and vz are read; a jump is measured in 3D.
    - The stick: ``MANUAL_CONTROL`` x (forward) and y (right) as in 2D, z the throttle
      (PX4's convention: 0..1000, 500 = hold height; up is −z in NED), r the yaw rate
      (±1000 = ``max_yaw_rate``). The yaw rate goes to the vehicle as it is: the law is
      unchanged by yaw.
    - Obstacles: ``OBSTACLE_DISTANCE`` as a horizontal ring at the vehicle's height
      when it was taken (its sectors, silent-sector mask and all, as in 2D: the mask
      acts on the horizontal part of the command); ``OBSTACLE_DISTANCE_3D`` as points
      in ``MAV_FRAME_BODY_FRD`` (relative to the vehicle, rotated by its yaw; other
      frames are ignored and counted): of each sender, one point per direction bin
      (:data:`BIN3` degrees of azimuth and of elevation, from the vehicle) — of one scan
      (``time_boot_ms``) the nearest, a newer scan's replacing it, as ArduPilot's
      ``AP_Proximity_MAV`` keeps the nearest per face of its boundary (``obstacle_id``
      is not used) — each for ``max_data_age``, at most :data:`MAX_POINTS3` bins; one
      outside its ``min_distance`` to ``max_distance`` or not finite is ignored and
      counted. With 3D points, the scan is
      as old as the newest of them and the ring's oldest fresh sector.
    - Set-points carry vx, vy, vz and the yaw rate (:data:`TYPE_MASK_VELOCITY_YAW_RATE`),
      each cut by the link-timeout check in 3D (:func:`vsrc.core.hold.hold_speed`).
    """

    def __init__(self, method: str, params: Params | None = None, *,
                 max_yaw_rate: float = MAX_YAW_RATE, **options):  # fmt: skip
        if not (isinstance(max_yaw_rate, int | float) and math.isfinite(max_yaw_rate)
                and 0 <= max_yaw_rate <= 2 * math.pi * 10):  # fmt: skip
            raise ValueError(
                f"max_yaw_rate must be a number in [0, {20 * math.pi:.1f}] [rad/s], "
                f"got {max_yaw_rate!r}"
            )
        controller = {**(options.pop("controller_options", None) or {}), "dims": 3}
        super().__init__(method, params, controller_options=controller, **options)
        self.max_yaw_rate = float(max_yaw_rate)
        self.type_mask = TYPE_MASK_VELOCITY_YAW_RATE
        self.velocity_z = 0.0
        self.stick_z = 0.0  # climb in [-1, 1] (up positive)
        self.stick_yaw = 0.0  # yaw rate in [-1, 1]
        self._points3: dict[tuple, tuple[np.ndarray, float]] = {}  # key → (point, time)
        self._scan3: dict[tuple, int] = {}  # each direction's scan (time_boot_ms)
        self._range3: dict[tuple, float] = {}  # and its distance [m]
        self._last3: float | None = None  # the newest OBSTACLE_DISTANCE_3D's arrival
        self._manual: Any = None  # the MANUAL_CONTROL being handled

    def warm_up(self) -> None:
        """Compile the 3D law now, not on the first tick."""
        self.controller.step((0.5, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0),
                             np.array([[1.0, 0.1, 0.0]]), t=0.0)  # fmt: skip
        self.controller.reset()

    def handle(self, msg: Any, now: float) -> None:
        kind = msg.get_type()
        if kind == "LOCAL_POSITION_NED":
            if not self._from_vehicle(msg, kind):
                return
            z, vz = float(msg.z), float(msg.vz)
            if not (math.isfinite(z) and math.isfinite(vz)):
                self._ignore("non-finite state", f"LOCAL_POSITION_NED with a non-finite z "
                             f"or vz ({z!r}, {vz!r})")  # fmt: skip
                return
            if self.position_time is not None:  # the jump in 3D: the vertical part first
                dz = z - (self.height + self.velocity_z * (now - self.position_time))
                if abs(dz) > self.max_jump and (self._sectors or self._points3):
                    self.position_time = None  # the 2D check below then does not look
                    self._drop_all(f"position jumped {abs(dz):.2f} m vertically")
            super().handle(msg, now)
            if self.position_time == now:  # taken (finite x, y)
                self.height, self.velocity_z = z, vz
            return
        if kind == "OBSTACLE_DISTANCE_3D":
            if self._from_vehicle(msg, kind):
                self._obstacle3(msg, now)
            return
        self._manual = msg if kind == "MANUAL_CONTROL" else None
        try:
            super().handle(msg, now)
        finally:
            self._manual = None

    def set_stick(self, forward: float, right: float, now: float) -> None:
        """As :meth:`Bridge.set_stick`; from a ``MANUAL_CONTROL`` the bridge took, also
        its throttle (z) and yaw (r) axes."""
        super().set_stick(forward, right, now)
        m = self._manual
        if m is not None:
            z = getattr(m, "z", INT16_MAX)
            self.stick_z = 0.0 if z == INT16_MAX else min(max((z - 500) / 500.0, -1.0), 1.0)
            self.stick_yaw = _axis(getattr(m, "r", INT16_MAX))

    def set_stick3(self, forward: float, right: float, up: float, yaw: float, now: float):
        """Set the stick from a local input: each in [-1, 1] (``up``: climb)."""
        Bridge.set_stick(self, forward, right, now)
        self.stick_z = min(max(up, -1.0), 1.0)
        self.stick_yaw = min(max(yaw, -1.0), 1.0)

    def _jumped(self) -> None:
        self._points3.clear()
        self._scan3.clear()
        self._range3.clear()
        self._last3 = None

    def _obstacle3(self, msg: Any, now: float) -> None:
        if self.position is None or self.yaw is None:
            self.dropped = "OBSTACLE_DISTANCE_3D before the first LOCAL_POSITION_NED/ATTITUDE"
            return
        if msg.frame != MAV_FRAME_BODY_FRD:
            self._ignore("bad OBSTACLE_DISTANCE_3D", f"OBSTACLE_DISTANCE_3D in frame "
                         f"{msg.frame}; only MAV_FRAME_BODY_FRD (12) is read")  # fmt: skip
            return
        x, y, z = float(msg.x), float(msg.y), float(msg.z)
        lo, hi = float(msg.min_distance), float(msg.max_distance)
        r = math.sqrt(x * x + y * y + z * z) if math.isfinite(x + y + z) else math.nan
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi and hi > 0
                and lo <= r <= hi):  # fmt: skip
            self._ignore("bad OBSTACLE_DISTANCE_3D", f"OBSTACLE_DISTANCE_3D at ({x!r}, "
                         f"{y!r}, {z!r}) m, outside its range [{lo!r}, {hi!r}] m")  # fmt: skip
            return
        n, e = body_to_ned(x, y, self.yaw)
        point = np.array([self.position[0] + n, self.position[1] + e, self.height + z])
        src = (msg.get_srcSystem(), msg.get_srcComponent()) if hasattr(msg, "get_srcSystem") \
            else None  # fmt: skip
        # one point per direction bin (5° of azimuth by 5° of elevation, from the vehicle):
        # of one scan (its time_boot_ms) the nearest, and a newer scan replaces it
        az = math.degrees(math.atan2(e, n)) % 360.0
        el = math.degrees(math.atan2(-z, math.hypot(n, e)))
        i_az = int(az // BIN3) % int(360 // BIN3)
        i_el = min(int((el + 90.0) // BIN3), int(180 // BIN3) - 1)
        key: tuple = (src, i_az, i_el)
        scan = int(getattr(msg, "time_boot_ms", 0))
        held = self._points3.get(key)
        if held is not None and self._scan3.get(key) == scan and r >= self._range3[key]:
            return  # a farther point of the same scan in that direction
        if key not in self._points3 and len(self._points3) >= MAX_POINTS3:
            self._ignore("too many 3D points", f"OBSTACLE_DISTANCE_3D from {src} with "
                         f"{MAX_POINTS3} directions held")  # fmt: skip
            return
        self._scan3[key] = scan
        self._range3[key] = r
        self._points3[key] = (point, now)
        self._last3 = now
        self._jump = None

    def _take_sectors(self, now: float) -> None:
        super()._take_sectors(now)
        self._ring = self._ring3()

    def _ring3(self) -> np.ndarray:
        """Every sector's points at the height it was taken, as (M, 3)."""
        if not self._sectors:
            return np.empty((0, 3))
        return np.concatenate([
            np.column_stack([p, np.full(len(p), self._heights[k])])
            for k, (p, _) in self._sectors.items()
        ])  # fmt: skip

    def stick_world3(self, now: float) -> tuple[tuple[float, float, float], bool]:
        """The stick in NED (north, east, down) and whether it is fresh."""
        (n, e), ok = self.stick_world(now)
        return ((n, e, -self.stick_z if ok else 0.0), ok)

    def tick(self, now: float) -> Setpoint:
        """This tick's 3D set-point at bridge time ``now`` [s]; never raises."""
        stick, stick_ok = self.stick_world3(now)
        yaw_rate = self.stick_yaw * self.max_yaw_rate if stick_ok else 0.0
        stale = self._stale(now)
        if stale is None and not self._sectors and self._last3 is None:
            stale = "stale-data"
        if stale is not None:
            return Setpoint(now, 0.0, 0.0, stale, stick[:2], stick_ok, vz=0.0, yaw_rate=0.0)
        if self._sectors:
            silent = frozenset(k for k, (_, t) in self._sectors.items()
                               if now - t > self.max_data_age)  # fmt: skip
            if silent != self._silent or not hasattr(self, "_ring"):
                self._take_sectors(now)
        for k in [k for k, (_, t) in self._points3.items() if now - t > self.max_data_age]:
            del self._points3[k], self._scan3[k], self._range3[k]
        parts = [self._ring if self._sectors else np.empty((0, 3))]
        parts += [p[None] for p, _ in self._points3.values()]
        scan = np.concatenate(parts)
        times = [t for t in (self._scan_time if self._sectors else None, self._last3)
                 if t is not None]  # fmt: skip
        allowed = _allowed(self.unknown) if self.unknown else None
        where = ", ".join(f"{a:.0f}-{b:.0f}°" for a, b in self.unknown)
        if self.unknown and allowed is None:
            return Setpoint(now, 0.0, 0.0, f"no-data: only a silent sector saw {where}; no "
                            "heading is clear of it", stick[:2], stick_ok)  # fmt: skip
        law_stick = stick
        if allowed is not None:
            h = _onto(stick[:2], allowed)
            law_stick = (h[0], h[1], stick[2])
        p3 = (self.position[0], self.position[1], self.height)
        v3 = (self.velocity[0], self.velocity[1], self.velocity_z)
        # the scan is as old as its oldest part (never None here: the check above)
        cmd = self.controller.step(law_stick, p3, v3, obstacles=scan, t=now,
                                   scan_time=min(times))  # fmt: skip
        self.last_command = cmd
        vx, vy, vz = (float(v) for v in cmd.velocity)
        if not max(abs(vx), abs(vy), abs(vz)) <= FLOAT32_MAX:
            return Setpoint(now, 0.0, 0.0, "internal-error: set-point beyond float32",
                            stick[:2], stick_ok)  # fmt: skip
        status = status_text(cmd.status)
        if not status.startswith(("ok", "override")):
            return Setpoint(now, 0.0, 0.0, status, stick[:2], stick_ok)
        if allowed is not None:
            if (vx or vy) and not _heading_within(vx, vy, allowed):
                return Setpoint(now, 0.0, 0.0, f"no-data: the law's command heads toward "
                                f"{where}, seen only by a silent sector", stick[:2],
                                stick_ok)  # fmt: skip
            if law_stick != stick:
                status += f" (stick masked: no fresh data toward {where})"
        p = self.controller.params
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        limit = hold_speed(p3, (vx, vy, vz), scan, hold=self.link_timeout + p.latency
                           + (now - self.position_time), a_max=p.a_max,
                           radius=p.robot_radius + p.margin)  # fmt: skip
        if speed > limit:
            vx, vy, vz = vx * limit / speed, vy * limit / speed, vz * limit / speed
        self._points = scan
        return Setpoint(now, vx, vy, status, stick[:2], stick_ok, limit, vz, yaw_rate,
                        float(stick[2]))  # fmt: skip

    def closest(self) -> float:
        """The distance [m] from the vehicle to the nearest held obstacle point."""
        pts = self._points
        if self.position is None or len(pts) == 0 or pts.shape[1] != 3:
            return math.inf
        rel = pts - np.array([self.position[0], self.position[1], self.height])
        return float(np.sqrt(np.min(np.einsum("ij,ij->i", rel, rel))))


def _covered(angle: float, spans) -> bool:
    """Whether the direction ``angle`` [deg] lies within the bins of a sector
    ``(offset, bin width, bins)`` in ``spans``: from half a bin before its first bin's
    direction to half a bin after its last (a sector of 360° or more covers all)."""
    for offset, step, n in spans:
        width = n * step
        if width >= 360.0 or (angle - (offset - step / 2.0)) % 360.0 <= width + 1e-9:
            return True
    return False


# --- directions without fresh data (a silent sector) ---------------------------------------
# Arcs are (start, end) in degrees of NED heading (clockwise from north), 0 <= start <=
# end <= 360, merged and sorted; a whole circle is [(0.0, 360.0)].


def _arcs(spans) -> list[tuple[float, float]]:
    """The union of arcs ``(start, width)`` [deg] (any start; a width >= 360 is all)."""
    pieces: list[tuple[float, float]] = []
    for start, width in spans:
        if width >= 360.0:
            return [(0.0, 360.0)]
        a = start % 360.0
        b = a + width
        if b <= 360.0:
            pieces.append((a, b))
        else:
            pieces += [(a, 360.0), (0.0, b - 360.0)]
    pieces.sort()
    merged: list[tuple[float, float]] = []
    for a, b in pieces:
        if merged and a <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], b))
        else:
            merged.append((a, b))
    return merged


def _minus(arcs, cut) -> list[tuple[float, float]]:
    """``arcs`` without ``cut`` (both merged lists)."""
    out = []
    for a, b in arcs:
        pieces = [(a, b)]
        for c, d in cut:
            pieces = [q for x, y in pieces for q in ((x, min(y, c)), (max(x, d), y)) if q[1] > q[0]]
        out += pieces
    return out


def _allowed(unknown) -> tuple[float, float] | None:
    """The headings a command may take with ``unknown`` (merged arcs, non-empty): those
    at least 90° from every unknown direction, i.e. with no component toward any of
    them. That set is one arc (each unknown arc forbids more than half the circle, and
    two arcs each less than half a circle meet in one piece) ``(start, width)`` [deg],
    or None when it is empty."""
    forbidden = _arcs((a - 90.0, b - a + 180.0) for a, b in unknown)
    free = _minus([(0.0, 360.0)], forbidden)
    if not free:
        return None
    if len(free) == 2 and free[0][0] == 0.0 and free[1][1] == 360.0:  # wraps through 0°
        return free[1][0], (360.0 - free[1][0]) + free[0][1]
    a, b = free[0]
    return a, b - a


def _heading_within(vx: float, vy: float, arc: tuple[float, float], tol: float = 1e-9) -> bool:
    """Whether the heading of (vx, vy) [NED] lies in ``arc`` ``(start, width)`` [deg]."""
    heading = math.degrees(math.atan2(vy, vx))
    return (heading - arc[0]) % 360.0 <= arc[1] + tol or (heading - arc[0]) % 360.0 >= 360 - tol


def _onto(stick: tuple[float, float], arc: tuple[float, float]) -> tuple[float, float]:
    """The stick projected onto the cone of headings ``arc`` (the nearest stick in it):
    unchanged inside, else onto the nearer edge (zero beyond 90° of both), then scaled
    (direction kept) so that each axis is within [-1, 1]."""
    x, y = stick
    if (x == 0.0 and y == 0.0) or _heading_within(x, y, arc):
        return stick
    edges = [(math.cos(math.radians(e)), math.sin(math.radians(e))) for e in (arc[0], sum(arc))]
    along, ex, ey = max((x * ex + y * ey, ex, ey) for ex, ey in edges)
    best = (along * ex, along * ey) if along > 0.0 else (0.0, 0.0)
    top = max(abs(best[0]), abs(best[1]))
    return (best[0] / top, best[1] / top) if top > 1.0 else best


def _unit(value: float) -> float:
    """A stick axis clipped to [-1, 1] (NaN: 0)."""
    return min(max(float(value), -1.0), 1.0) if value == value else 0.0


def _axis(value: int) -> float:
    """A MANUAL_CONTROL axis (±1000; INT16_MAX = unused) as a stick value in [-1, 1]."""
    if value == INT16_MAX:
        return 0.0
    return min(max(value / 1000.0, -1.0), 1.0)


# --- the simulated vehicle ---------------------------------------------------------------


class SimVehicle:
    """The simulator's robot as a MAVLink vehicle: state, sensor and set-point handling.

    The world's x, y are used as NED x, y (north, east). The dynamics are the
    vehicle's (:mod:`vsrc.sim.plants`; the paper's point mass by default), stepped at
    100 Hz toward the last velocity set-point; a set-point older than
    ``setpoint_timeout`` counts as zero (an autopilot's own offboard-loss fail-safe).
    The walls do not stop it (they are ghosts: how deep it goes is measured). The
    heading ``yaw`` is constant.

    Parameters
    ----------
    world : World
    params : Params, optional
        ``robot_radius`` (for contact and clearance) comes from here; no law runs in
        the vehicle.
    yaw : float
        Constant heading [rad, clockwise from north].
    frame : int
        ``MAV_FRAME_BODY_FRD`` or ``MAV_FRAME_LOCAL_NED`` for ``OBSTACLE_DISTANCE``.
    max_range : float
        The LIDAR's range [m] (72 beams of 5°, no noise).
    setpoint_timeout : float
        [s].
    vehicle : Plant or str, optional
        The vehicle's dynamics (:func:`~vsrc.sim.plants.make_vehicle`).
    """

    BINS = 72
    INCREMENT = 5.0  # [deg]
    MIN_DISTANCE = 10  # [cm]

    def __init__(
        self,
        world,
        params: Params | None = None,
        *,
        yaw: float = 0.0,
        frame: int = MAV_FRAME_BODY_FRD,
        max_range: float = 8.0,
        setpoint_timeout: float = 0.5,
        vehicle=None,
    ):
        from vsrc.sim.geometry import segments
        from vsrc.sim.lidar import Lidar, LidarParams
        from vsrc.sim.plants import make_vehicle

        if frame not in (MAV_FRAME_BODY_FRD, MAV_FRAME_LOCAL_NED):
            raise ValueError(
                f"frame must be MAV_FRAME_BODY_FRD or MAV_FRAME_LOCAL_NED, got {frame}"
            )
        self.world = world
        self.params = Params() if params is None else params
        self.yaw = float(yaw)
        self.frame = frame
        self.max_range = float(max_range)
        self.setpoint_timeout = setpoint_timeout
        self.lidar = Lidar(
            world, LidarParams(beams=self.BINS, range=max_range, noise=0.0, dropout=0.0)
        )
        self._segs = segments(world)
        self.position = (float(world.start[0]), float(world.start[1]))
        self.velocity = (0.0, 0.0)
        self.plant = make_vehicle(vehicle)
        self.plant.reset(np.array(self.position), np.zeros(2))
        self.setpoint = (0.0, 0.0)
        self.setpoint_time: float | None = None
        self.t = 0.0
        self.min_clearance = math.inf
        self.contact = False
        self.setpoints = 0

    def command(self, vx: float, vy: float, now: float) -> None:
        """Take a velocity set-point [m/s, NED] at sim time ``now`` [s]."""
        if math.isfinite(vx) and math.isfinite(vy):
            self.setpoint = (float(vx), float(vy))
            self.setpoint_time = now
            self.setpoints += 1

    def step(self, dt: float = 0.01) -> None:
        """Advance the dynamics by one tick and update clearance and contact."""
        from vsrc.sim.geometry import CONTACT_TOLERANCE, distance_to_segments

        v = self.setpoint
        if self.setpoint_time is None or self.t - self.setpoint_time > self.setpoint_timeout:
            v = (0.0, 0.0)
        p, u = self.plant.step(np.array(v, dtype=np.float64), dt)
        self.position = (float(p[0]), float(p[1]))
        self.velocity = (float(u[0]), float(u[1]))
        self.t += dt
        d = float(distance_to_segments(np.array([self.position]), self._segs)[0])
        self.min_clearance = min(self.min_clearance, d - self.params.robot_radius)
        if d < self.params.robot_radius - CONTACT_TOLERANCE:
            self.contact = True

    def obstacle_distance(self) -> dict:
        """The current LIDAR reading as ``OBSTACLE_DISTANCE`` fields (see the module).

        The beams are cast at multiples of 5° from north; in ``BODY_FRD`` the message
        says so with ``angle_offset = −yaw`` (mod 360°), so any yaw is exact.
        """
        r = self.lidar.ranges(self.position)
        max_cm = int(round(self.max_range * 100))
        # nothing within range is MAVLink's max_distance + 1 ("no obstacle")
        d = np.where(np.isfinite(r), np.round(r * 100.0), max_cm + 1)
        d = np.clip(d, 0, max_cm + 1).astype(int).tolist()
        offset = 0.0 if self.frame == MAV_FRAME_LOCAL_NED else (-math.degrees(self.yaw)) % 360.0
        return {
            "distances": d,
            "increment": int(self.INCREMENT),
            "increment_f": self.INCREMENT,
            "angle_offset": offset,
            "min_distance": self.MIN_DISTANCE,
            "max_distance": max_cm,
            "frame": self.frame,
        }


SIM_BIN3 = 10.0
"""The direction bins of :class:`SimVehicle3D`'s 3D sensor [deg of azimuth and of elevation,
in the local NED frame]: 36 × 18 = 648 on the sphere, each the union of four of the
bridge's :data:`BIN3` bins."""

_ENU_FLIP = np.array([1.0, -1.0, -1.0])
"""World (x, y, z up) ↔ NED: x, −y, −z (a rotation by 180° about x; its own inverse)."""


def world_to_ned(v) -> np.ndarray:
    """A world-frame vector or point (x, y horizontal, z up: :class:`~vsrc.sim.world3d.World3D`)
    in NED as :class:`SimVehicle3D` flies it: north = x, east = −y, down = −z.

    A rotation by 180° about the x axis (not a reflection), so it is its own inverse, a
    right-handed frame stays right-handed, and a world heading θ (counter-clockwise from
    +x seen from above) is the NED yaw −θ (clockwise from north).

    Examples
    --------
    >>> world_to_ned([1.0, 2.0, 3.0]).tolist()
    [1.0, -2.0, -3.0]
    """
    return np.asarray(v, dtype=np.float64) * _ENU_FLIP


class SimVehicle3D:
    """The 3D simulator's robot as a MAVLink vehicle (``vsrc mavlink-sim --dims 3``).

    *Frames.* The world's x, y, z (z up) are NED's x, −y, −z (:func:`world_to_ned`):
    north is the world's +x, east its −y, down its −z. ``position``, ``velocity`` and
    ``yaw`` are NED (yaw clockwise from north; ``world_position`` is the world's).

    *Dynamics.* The paper's point mass in space: every ``step`` the velocity moves
    toward the last velocity set-point by at most ``a_max·dt`` (the change cut to that
    length, direction kept), then the position moves with the new velocity
    (semi-implicit Euler, as :class:`~vsrc.sim.plants.PointMass`); the heading integrates
    the set-point's yaw rate. A set-point older than ``setpoint_timeout`` counts as zero
    (velocity and yaw rate: the autopilot's offboard-loss fail-safe). The surfaces do
    not stop it (ghost walls): how deep it goes is measured, with
    :func:`~vsrc.sim.world3d.distance3` (``min_clearance`` = the least distance to a
    surface less ``robot_radius``; a contact is one below ``−CONTACT_TOLERANCE``).

    *3D sensor* (:meth:`points3`). The perfect map
    (:func:`~vsrc.sim.world3d.obstacle_points3` within ``max_range``: every surface's
    exact closest points to the vehicle and to the law's spine, and a 10 cm lattice),
    reduced to the nearest point per direction bin of ``bin_deg`` × ``bin_deg``
    (azimuth from north, elevation from the horizontal, in NED), relative to the
    vehicle and rotated into ``MAV_FRAME_BODY_FRD`` (x forward, y right, z down). A
    revolution is sent in ``parts`` slices of whole azimuth columns, each from the pose
    it is sent with (:class:`SimLink3D`).

    *Ring* (:meth:`obstacle_distance`). 72 horizontal rays at multiples of 5° from north,
    from the vehicle's centre (:func:`~vsrc.sim.world3d.raycast`), as ``OBSTACLE_DISTANCE``
    fields (``BODY_FRD`` with ``angle_offset = −yaw`` or ``LOCAL_NED``).

    Parameters
    ----------
    world : World3D
    params : Params, optional
        ``robot_radius`` (contact, clearance) and the spine the map's exact points use;
        no law runs in the vehicle.
    yaw : float
        Initial heading [rad, NED, clockwise from north].
    frame : int
        The ring's frame, ``MAV_FRAME_BODY_FRD`` or ``MAV_FRAME_LOCAL_NED``.
    max_range : float
        The sensors' range [m].
    setpoint_timeout : float
        [s].
    a_max : float
        The point mass's acceleration limit [m/s²] (the paper's 35).
    bin_deg : float
        The 3D sensor's direction bins [deg], dividing 180.
    """

    BINS = SimVehicle.BINS
    INCREMENT = SimVehicle.INCREMENT
    MIN_DISTANCE = SimVehicle.MIN_DISTANCE
    dims = 3

    def __init__(
        self,
        world,
        params: Params | None = None,
        *,
        yaw: float = 0.0,
        frame: int = MAV_FRAME_BODY_FRD,
        max_range: float = 8.0,
        setpoint_timeout: float = 0.5,
        a_max: float = 35.0,
        bin_deg: float = SIM_BIN3,
    ):
        from vsrc.sim.world3d import World3D

        if not isinstance(world, World3D):
            raise TypeError(f"SimVehicle3D flies a World3D, got {type(world).__name__}")
        if frame not in (MAV_FRAME_BODY_FRD, MAV_FRAME_LOCAL_NED):
            raise ValueError(
                f"frame must be MAV_FRAME_BODY_FRD or MAV_FRAME_LOCAL_NED, got {frame}"
            )
        for name, value in (("max_range", max_range), ("a_max", a_max)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        n = 180.0 / bin_deg if bin_deg > 0 else math.nan
        if not (math.isfinite(n) and abs(n - round(n)) < 1e-9 and n >= 1):
            raise ValueError(f"bin_deg must divide 180 [deg], got {bin_deg!r}")
        self.world = world
        self.params = Params() if params is None else params
        self.yaw = math.remainder(float(yaw), 2.0 * math.pi)
        self.frame = frame
        self.max_range = float(max_range)
        self.setpoint_timeout = setpoint_timeout
        self.a_max = float(a_max)
        self.bin_deg = float(bin_deg)
        self.n_el = int(round(n))
        self.n_az = 2 * self.n_el
        self.position = tuple(world_to_ned(world.start).tolist())
        self.velocity = (0.0, 0.0, 0.0)
        self.yaw_rate = 0.0
        self.setpoint = (0.0, 0.0, 0.0, 0.0)  # vx, vy, vz [m/s, NED], yaw rate [rad/s]
        self.setpoint_time: float | None = None
        self.t = 0.0
        self.min_clearance = math.inf
        self.contact = False
        self.setpoints = 0
        self._measure()

    @property
    def world_position(self) -> np.ndarray:
        """The position in the world's frame (z up) [m]."""
        return world_to_ned(self.position)

    def command(self, vx: float, vy: float, vz: float, yaw_rate: float, now: float) -> None:
        """Take a set-point: velocity [m/s, NED] and yaw rate [rad/s, clockwise seen from
        above] at sim time ``now`` [s]; a non-finite one is ignored."""
        values = (float(vx), float(vy), float(vz), float(yaw_rate))
        if all(math.isfinite(v) for v in values):
            self.setpoint = values
            self.setpoint_time = now
            self.setpoints += 1

    def step(self, dt: float = 0.01) -> None:
        """Advance the point mass and the heading by one tick; update clearance and contact."""
        sp = self.setpoint
        if self.setpoint_time is None or self.t - self.setpoint_time > self.setpoint_timeout:
            sp = (0.0, 0.0, 0.0, 0.0)
        v = np.array(self.velocity)
        dv = np.array(sp[:3]) - v
        n = math.sqrt(float(dv @ dv))
        limit = self.a_max * dt
        if n > limit:
            dv *= limit / n
        v = v + dv
        self.velocity = tuple(v.tolist())
        self.position = tuple((np.array(self.position) + v * dt).tolist())
        self.yaw_rate = sp[3]
        self.yaw = math.remainder(self.yaw + sp[3] * dt, 2.0 * math.pi)
        self.t += dt
        self._measure()

    def _measure(self) -> None:
        from vsrc.sim.geometry import CONTACT_TOLERANCE
        from vsrc.sim.world3d import distance3

        d = float(distance3(self.world, self.world_position[None])[0])
        self.clearance = d - self.params.robot_radius
        self.min_clearance = min(self.min_clearance, self.clearance)
        if self.clearance < -CONTACT_TOLERANCE:
            self.contact = True

    def points3(self, part: int = 0, parts: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """One slice of the 3D sensor's revolution (class notes), from the current pose.

        Parameters
        ----------
        part, parts : int
            This slice and how many make a revolution: slice ``part`` holds the
            azimuth columns ``i`` (``i·bin_deg`` to ``(i+1)·bin_deg`` from north) with
            ``i·parts // n_az == part``.

        Returns
        -------
        points : ndarray, shape (M, 3)
            The nearest surface point of each direction bin of the slice that has one
            within ``max_range``, relative to the vehicle in ``BODY_FRD`` [m].
        bins : ndarray of int, shape (M,)
            Each point's bin, ``i_az·n_el + i_el`` (``OBSTACLE_DISTANCE_3D.obstacle_id``).
        """
        from vsrc.sim.world3d import obstacle_points3

        if not (0 <= part < parts):
            raise ValueError(f"part must be in [0, parts), got {part} of {parts}")
        pw = self.world_position
        q = obstacle_points3(self.world, pw, world_to_ned(self.velocity), params=self.params,
                             reach=self.max_range)  # fmt: skip
        rel = (q - pw) * _ENU_FLIP  # NED, from the vehicle
        r = np.sqrt(np.einsum("ij,ij->i", rel, rel))
        # within range, and still within it after MAVLink's float32 (the bridge checks)
        keep = r <= self.max_range * (1.0 - 1e-6)
        rel, r = rel[keep], r[keep]
        b = self.bin_deg
        az = np.degrees(np.arctan2(rel[:, 1], rel[:, 0])) % 360.0
        i_az = (az // b).astype(np.int64) % self.n_az
        mine = (i_az * parts) // self.n_az == part  # this slice's columns
        rel, r, i_az = rel[mine], r[mine], i_az[mine]
        el = np.degrees(np.arctan2(-rel[:, 2], np.hypot(rel[:, 0], rel[:, 1])))
        i_el = np.clip(((el + 90.0) // b).astype(np.int64), 0, self.n_el - 1)
        key = i_az * self.n_el + i_el
        order = np.lexsort((r, key))  # by bin, nearest first
        _, first = np.unique(key[order], return_index=True)
        chosen = order[first]
        n, e, d = rel[chosen].T
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        body = np.column_stack([c * n + s * e, -s * n + c * e, d])  # NED → FRD: by −yaw
        return body, key[chosen]

    def obstacle_distance(self) -> dict:
        """The horizontal ring as ``OBSTACLE_DISTANCE`` fields (as :class:`SimVehicle`'s)."""
        from vsrc.sim.world3d import raycast

        a = np.radians(np.arange(self.BINS) * self.INCREMENT)  # NED headings from north
        dirs = np.column_stack([np.cos(a), -np.sin(a), np.zeros(self.BINS)])  # in the world
        r, _ = raycast(self.world, self.world_position, dirs, self.max_range)
        max_cm = int(round(self.max_range * 100))
        d = np.where(np.isfinite(r), np.round(r * 100.0), max_cm + 1)
        d = np.clip(d, 0, max_cm + 1).astype(int).tolist()
        offset = 0.0 if self.frame == MAV_FRAME_LOCAL_NED else (-math.degrees(self.yaw)) % 360.0
        return {
            "distances": d,
            "increment": int(self.INCREMENT),
            "increment_f": self.INCREMENT,
            "angle_offset": offset,
            "min_distance": self.MIN_DISTANCE,
            "max_distance": max_cm,
            "frame": self.frame,
        }


# --- I/O shells --------------------------------------------------------------------------


class LinkError(Exception):
    """A connection cannot be opened or used; the message is one line for the user."""


_URL_PREFIXES = ("udpin:", "udpout:", "udp:", "udpbcast:", "tcp:", "tcpin:")


def check_url(url: str) -> str:
    """Check a pymavlink connection string; return it or raise ValueError (one line).

    Accepted: ``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``udp:``, ``udpbcast:``,
    ``tcp:HOST:PORT``, ``tcpin:HOST:PORT``, or a serial device path (``/dev/…``,
    ``COMn``) optionally with ``,BAUD``.

    Examples
    --------
    >>> check_url("udpin:127.0.0.1:14540")
    'udpin:127.0.0.1:14540'
    >>> check_url("udpin:127.0.0.1:x")
    Traceback (most recent call last):
    ...
    ValueError: connection 'udpin:127.0.0.1:x': the port must be a number 0..65535, got 'x'
    """
    if url.startswith(_URL_PREFIXES):
        rest = url.split(":", 1)[1]
        host, sep, port = rest.rpartition(":")
        if not sep or not host:
            raise ValueError(f"connection {url!r}: expected {url.split(':')[0]}:HOST:PORT")
        if not (port.isdigit() and int(port) <= 65535):
            raise ValueError(
                f"connection {url!r}: the port must be a number 0..65535, got {port!r}"
            )
        return url
    device = url.split(",")[0]
    if device.startswith("/dev/") or device.upper().startswith("COM") or os.path.exists(device):
        import importlib.util

        if importlib.util.find_spec("serial") is None:  # pymavlink's serial links need it
            raise ValueError(
                f"connection {url!r}: a serial link needs pyserial (pip install pyserial)"
            )
        return url
    raise ValueError(
        f"connection {url!r} is not udpin:/udpout:/udp:/tcp:/tcpin:HOST:PORT or a serial device"
    )


def _listens(url: str) -> bool:
    return url.startswith(("udpin:", "udp:", "tcpin:"))


def open_link(url: str, *, source_system: int, source_component: int) -> Any:
    """Open a pymavlink MAVLink 2 connection; errors as :class:`LinkError` (one line)."""
    mavutil = mavlink()
    if _listens(url):
        _probe_port(url)
    try:
        return mavutil.mavlink_connection(
            url,
            source_system=source_system,
            source_component=source_component,
            autoreconnect=False,
            retries=0,
        )
    except Exception as exc:  # OSError, serial errors, pymavlink's own
        text = str(exc).strip() or type(exc).__name__
        if isinstance(exc, OSError) and exc.errno in (98, 48, 10048):
            text = f"address already in use ({text})"
        raise LinkError(f"cannot open {url}: {text}") from None


def _probe_port(url: str) -> None:
    """Raise :class:`LinkError` if a listening URL's port is taken (pymavlink sets
    SO_REUSEADDR, so its own bind would silently share the port)."""
    import socket

    kind, rest = url.split(":", 1)
    host, _, port = rest.rpartition(":")
    if int(port) == 0:
        return
    sock = socket.socket(
        socket.AF_INET, socket.SOCK_STREAM if kind == "tcpin" else socket.SOCK_DGRAM
    )
    try:
        sock.bind((host, int(port)))
    except OSError as exc:
        if exc.errno in (98, 48, 10048):
            raise LinkError(f"cannot open {url}: address already in use") from None
        raise LinkError(f"cannot open {url}: {exc.strerror or exc}") from None
    finally:
        sock.close()


def _bound_port(conn: Any) -> int | None:
    """The local port a UDP/TCP connection is bound to (for ``udpin:…:0``)."""
    sock = getattr(conn, "port", None) or getattr(conn, "listen", None)
    try:
        return int(sock.getsockname()[1])
    except Exception:
        return None


class BridgeLink:
    """Run a :class:`Bridge` on a MAVLink connection (``vsrc mavlink``).

    Every loop pass: read every waiting message into the bridge, read the local
    input if there is one, send a ``HEARTBEAT`` (``MAV_TYPE_ONBOARD_CONTROLLER``)
    each second and a ``SET_POSITION_TARGET_LOCAL_NED`` each ``1/rate`` s, report
    status changes through ``echo``, and every ``summary_every`` s one summary line (the
    set-point rate, the statuses, the messages ignored, the closest obstacle). A
    connection that fails (a socket error, a TCP peer that closes, a serial device
    unplugged) is reported once, closed and reopened with a backoff (0.1 s doubling to
    ``reconnect_delay``) until it works, then said to be back; a vehicle silent for
    :data:`HEARTBEAT_TIMEOUT` is reported (set-points keep flowing: zero, since the data
    is then stale). With ``log``, every set-point's tick is logged (:data:`LOG_COLUMNS`).

    Parameters
    ----------
    url : str
        A pymavlink connection string (:func:`check_url`).
    bridge : Bridge
    rate : float
        Set-point rate [Hz].
    local_input : callable, optional
        ``local_input(now) -> (forward, right) or None``: a stick from a local device
        instead of ``MANUAL_CONTROL`` (None: no reading this pass); for a
        :class:`Bridge3D`, ``(forward, right, climb, yaw)`` (:func:`local_stick` with
        ``dims=3``).
    echo : callable
        Where status lines go.
    clock : callable
        Monotonic clock [s].
    source_system, source_component : int
        The bridge's own MAVLink ids (default 1 and ``MAV_COMP_ID_ONBOARD_COMPUTER``).
    reconnect_delay : float
        The longest wait between attempts to reopen a connection [s].
    on_setpoint : callable, optional
        Called with every :class:`Setpoint` sent (tests, logging).
    log : path, optional
        A Parquet file for the flight log: each tick from the first
        ``LOCAL_POSITION_NED`` on, in :data:`LOG_COLUMNS` (the trial log's ``t, x, y,
        vx, vy, stick_x, stick_y, cmd_x, cmd_y, scale_x, scale_y, risk, risk_x,
        risk_y, status`` and the bridge's own). While the bridge runs the rows go to
        ``FILE.partial.csv`` (flushed every second, readable after a crash); when it
        stops they are written to ``FILE`` (atomically) and the partial file removed.
    summary_every : float
        Seconds between summary lines (0: none).
    """

    def __init__(
        self,
        url: str,
        bridge: Bridge,
        *,
        rate: float = 50.0,
        local_input: Callable[[float], tuple[float, ...] | None] | None = None,
        echo: Callable[[str], None] = print,
        clock: Callable[[], float] = time.monotonic,
        source_system: int = 1,
        source_component: int = MAV_COMP_ID_ONBOARD_COMPUTER,
        reconnect_delay: float = 1.0,
        on_setpoint: Callable[[Setpoint], None] | None = None,
        log: str | os.PathLike | None = None,
        summary_every: float = 5.0,
    ):
        if not (math.isfinite(rate) and 0 < rate <= 1000):
            raise ValueError(f"rate must be in (0, 1000] [Hz], got {rate!r}")
        self.url = check_url(url)
        self.bridge = bridge
        self.period = 1.0 / rate
        self.local_input = local_input
        self.echo = echo
        self.clock = clock
        self.source = (source_system, source_component)
        self.reconnect_delay = reconnect_delay
        self.on_setpoint = on_setpoint
        self.conn: Any = None
        self.sent = 0
        self._status: str | None = None
        self._dropped: str | None = None  # the last reason reported for an ignored message
        self._said_dead = False
        self._said_stick = False
        self._said_vehicle = False
        self._boot = clock()
        self._reopened = self._boot
        self._down: float | None = None  # when the link was lost (None: up)
        self._attempts = 0
        self.summary_every = float(summary_every)
        self._next_summary = self._boot + self.summary_every
        self._window: dict[str, int] = {}  # statuses since the last summary
        self._window_start = self._boot
        self._ignored_said = 0
        self._closest = math.inf
        self.log = None if log is None else FlightLog(log, dims=3 if isinstance(bridge, Bridge3D)
                                                           else 2)  # fmt: skip

    def connect(self) -> None:
        """Open the connection (raises :class:`LinkError`)."""
        self.conn = open_link(
            self.url, source_system=self.source[0], source_component=self.source[1]
        )
        if hasattr(self.conn, "handle_eof"):  # pymavlink's TCP link prints "EOF on TCP
            # socket" on every read after the peer closes, and never reconnects when
            # autoreconnect is off: make the loss an error the loop handles once
            def closed(what: str) -> Callable[[], None]:
                def fail() -> None:
                    raise ConnectionError(what)

                return fail

            self.conn.handle_eof = closed("the peer closed the TCP connection")
            self.conn.handle_disconnect = closed("the TCP connection was reset")

    @property
    def port(self) -> int | None:
        """The local port bound, for ``udpin:…:0`` (tests)."""
        return None if self.conn is None else _bound_port(self.conn)

    def close(self) -> None:
        if self.conn is not None:
            with contextlib.suppress(Exception):
                self.conn.close()
            self.conn = None

    def run(self, duration: float | None = None, stop: Any = None) -> None:
        """Loop for ``duration`` seconds (None: until ``stop.is_set()`` or Ctrl-C)."""
        end = None if duration is None else self.clock() + duration
        next_tick = next_beat = self.clock()
        try:
            while (end is None or self.clock() < end) and not (stop is not None and stop.is_set()):
                now = self.clock()
                if self.conn is None:
                    try:
                        self.connect()
                    except LinkError as exc:
                        self._lost(str(exc), now)
                        self._sleep(self._backoff(), end, stop)
                        continue
                    self._back(now)
                try:
                    self._receive()
                    now = self.clock()
                    if self.local_input is not None:
                        stick = self.local_input(now)
                        if stick is not None and len(stick) == 4:  # a 3D bridge's sticks
                            self.bridge.set_stick3(*stick, now)  # type: ignore[attr-defined]
                        elif stick is not None:
                            self.bridge.set_stick(stick[0], stick[1], now)
                    if now >= next_beat:
                        self.conn.mav.heartbeat_send(
                            MAV_TYPE_ONBOARD_CONTROLLER,
                            MAV_AUTOPILOT_INVALID,
                            0,
                            0,
                            MAV_STATE_ACTIVE,
                        )
                        next_beat += 1.0
                    if now >= next_tick:
                        self._send(self.bridge.tick(now))
                        next_tick += self.period
                        if next_tick < now:  # fell behind: do not burst to catch up
                            next_tick = now + self.period
                except OSError as exc:  # a socket error, ConnectionError, SerialException
                    self.close()
                    self._lost(f"{self.url} failed ({exc})", now)
                    continue
                self._report(now)
                if self.conn is None:
                    continue
                wait = min(next_tick, next_beat) - self.clock()
                if wait > 0:
                    self.conn.select(min(wait, 0.05))  # wake early when a message arrives
        finally:
            self.close()
            if self.log is not None:
                self.log.close()

    def _lost(self, why: str, now: float) -> None:
        """A failed open or a lost link: said once per outage."""
        self._attempts += 1
        if self._down is None:
            self._down = now
            self.echo(f"link: {why}; reconnecting (quietly, every ≤ {self.reconnect_delay:g} s)")

    def _back(self, now: float) -> None:
        if self._down is None and self._attempts == 0:
            self.echo(f"link: {self.url} open")
        else:
            self.echo(
                f"link: {self.url} open again after {now - (self._down or now):.1f} s "
                f"({self._attempts} attempts)"
            )
        self._down, self._attempts = None, 0

    def _backoff(self) -> float:
        return min(self.reconnect_delay, 0.1 * 2 ** min(self._attempts - 1, 20))

    def _sleep(self, seconds: float, end: float | None, stop: Any) -> None:
        if end is not None:
            seconds = min(seconds, max(0.0, end - self.clock()))
        if stop is not None:
            stop.wait(seconds)
        else:
            time.sleep(seconds)

    def _receive(self) -> None:
        while True:
            msg = self.conn.recv_match(blocking=False)
            if msg is None:
                return
            if msg.get_type() != "BAD_DATA":
                self.bridge.handle(msg, self.clock())

    def _send(self, sp: Setpoint) -> None:
        sysid, compid = self.bridge.vehicle or (1, 1)
        ms = int((sp.t - self._boot) * 1000) & 0xFFFFFFFF
        self.conn.mav.set_position_target_local_ned_send(
            ms,
            sysid,
            compid,
            MAV_FRAME_LOCAL_NED,
            self.bridge.type_mask,
            0.0,
            0.0,
            0.0,
            sp.vx,
            sp.vy,
            sp.vz,
            0.0,
            0.0,
            0.0,
            0.0,
            sp.yaw_rate,
        )
        self.sent += 1
        if self.on_setpoint is not None:
            self.on_setpoint(sp)
        b = self.bridge
        if b.vehicle_source and not self._said_vehicle:
            self._said_vehicle = True
            self.echo(f"vehicle: {b.vehicle_source}")
        kind = sp.status.split(":")[0]
        self._window[kind] = self._window.get(kind, 0) + 1
        closest = b.closest()
        self._closest = min(self._closest, closest)
        if self.log is not None and b.position is not None:
            self.log.write(sp, b, sp.t - self._boot, closest)
        key = _NUMBER.sub("#", sp.status)  # "… 0.62 s old" and "… 0.64 s old" are one status
        if key != self._status:
            self.echo(f"status: {sp.status}")
            self._status = key
        dropped = self.bridge.dropped
        if dropped is not None and dropped != self._dropped:
            self.echo(f"ignored: {dropped}")
        self._dropped = dropped
        if sp.stick_ok == self._said_stick and self.local_input is None:
            self._said_stick = not sp.stick_ok
            if not sp.stick_ok:
                self.echo(
                    f"stick: no MANUAL_CONTROL for {self.bridge.stick_timeout:g} s; stick zero"
                )
            else:
                self.echo("stick: MANUAL_CONTROL received")

    def _summary(self, now: float) -> None:
        """One line every ``summary_every`` s: rate, statuses, ignored, closest obstacle."""
        if self.summary_every <= 0 or now < self._next_summary:
            return
        span = max(now - self._window_start, 1e-9)
        n = sum(self._window.values())
        statuses = ", ".join(f"{k} {v}" for k, v in sorted(self._window.items())) or "none"
        ignored = sum(self.bridge.ignored.values())
        why = ", ".join(f"{k} {v}" for k, v in sorted(self.bridge.ignored.items()))
        closest = "none seen" if math.isinf(self._closest) else f"{self._closest:.2f} m"
        self.echo(
            f"summary: {n / span:.1f} set-points/s; {statuses}; ignored "
            f"{ignored - self._ignored_said}{f' (so far: {why})' if why else ''}; closest "
            f"obstacle {closest}"
        )
        self._ignored_said = ignored
        self._window, self._window_start, self._closest = {}, now, math.inf
        self._next_summary = now + self.summary_every

    def _report(self, now: float) -> None:
        """Say when the vehicle falls silent or comes back; reopen a silent outgoing link."""
        self._summary(now)
        b = self.bridge
        if b.link_alive(now):
            if self._said_dead:
                self._said_dead = False
                self.echo("link: vehicle HEARTBEAT back")
            return
        last = max(self._boot, b.heartbeat_time or self._boot, self._reopened)
        if now - last <= b.heartbeat_timeout:
            return
        if not self._said_dead:
            self._said_dead = True
            self.echo(
                f"link: no HEARTBEAT from the vehicle on {self.url} for "
                f"{b.heartbeat_timeout:g} s; "
                "sending zero set-points and still listening"
            )
        self._reopened = now
        if not _listens(self.url):  # an outgoing connection: reopen it, every heartbeat_timeout
            self.echo(f"link: reopening {self.url}")
            self.close()


LOG_COLUMNS = (
    "t", "x", "y", "vx", "vy", "stick_x", "stick_y", "cmd_x", "cmd_y",
    "scale_x", "scale_y", "risk", "risk_x", "risk_y", "status",
    "law_x", "law_y", "hold_limit", "stick_ok", "position_age", "scan_age", "closest",
)  # fmt: skip
"""The bridge's flight log (``vsrc mavlink --log``): ``t`` [s] on the bridge's clock
from its start; ``x, y, vx, vy`` the vehicle's last reported state [m, m/s, NED],
``position_age`` [s] how old it was; ``stick_x, stick_y`` the stick used (NED);
``cmd_x, cmd_y`` the set-point sent [m/s]; ``scale_*``, ``risk*`` the law's
diagnostics (NaN on a tick the law did not run: stale data); ``status``;
``law_x, law_y`` the law's command before the link-timeout cut, ``hold_limit`` [m/s]
the cut; ``stick_ok``; ``scan_age`` [s] the oldest sector's age (NaN: none);
``closest`` [m] the nearest obstacle point (inf: none). The first nine columns are
the trial log's, so ``vsrc tune`` reads the file."""


LOG3_COLUMNS = (
    "t", "x", "y", "z", "vx", "vy", "vz", "stick_x", "stick_y", "stick_z", "cmd_x", "cmd_y",
    "cmd_z", "yaw_rate", "scale_x", "scale_y", "risk", "risk_x", "risk_y", "status",
    "law_x", "law_y", "law_z", "hold_limit", "stick_ok", "position_age", "scan_age", "closest",
)  # fmt: skip
"""The 3D bridge's flight log (``vsrc mavlink --dims 3 --log``): :data:`LOG_COLUMNS` with
the vertical parts, all NED (``z`` down [m], ``vz`` [m/s], ``stick_z`` the stick's down
part, ``cmd_z`` and ``law_z`` the set-point's and the law's vertical velocity), and
``yaw_rate`` [rad/s] the yaw rate sent."""


class FlightLog:
    """The bridge's flight log (:data:`LOG_COLUMNS`, or :data:`LOG3_COLUMNS` with
    ``dims=3``): rows appended to ``PATH.partial.csv`` as the bridge runs (flushed every
    second), converted to ``PATH`` (Parquet, written atomically) by :meth:`close`."""

    def __init__(self, path: str | os.PathLike, dims: int = 2):
        from pathlib import Path

        self.path = Path(path)
        if self.path.suffix != ".parquet":
            raise ValueError(f"--log must name a .parquet file, got {str(path)!r}")
        if not self.path.parent.is_dir():
            raise ValueError(f"--log {str(path)!r}: no directory {str(self.path.parent)!r}")
        self.partial = self.path.with_name(self.path.name + ".partial.csv")
        try:
            self._file = open(self.partial, "w", encoding="utf-8", newline="")  # noqa: SIM115
        except OSError as exc:
            raise ValueError(f"--log {str(path)!r}: cannot write ({exc.strerror})") from None
        self.dims = dims
        self._file.write(",".join(LOG3_COLUMNS if dims == 3 else LOG_COLUMNS) + "\n")
        self._flushed = time.monotonic()
        self.rows = 0

    def write(self, sp: Setpoint, bridge: Bridge, t: float, closest: float) -> None:
        cmd = bridge.last_command
        stale = cmd is None or not sp.status.startswith(("ok", "override"))
        nan = math.nan
        law = (nan,) * self.dims if stale else tuple(float(v) for v in cmd.velocity)
        diag = (nan,) * 5 if stale else (cmd.scale_x, cmd.scale_y, cmd.risk, cmd.risk_x,
                                          cmd.risk_y)  # fmt: skip
        (x, y), (vx, vy) = bridge.position[:2], bridge.velocity[:2]
        scan_age = nan if bridge.scan_time is None else sp.t - bridge.scan_time
        status = '"' + sp.status.replace('"', "'") + '"'
        tail = (sp.hold_limit, int(sp.stick_ok), sp.t - bridge.position_time, scan_age, closest)
        if self.dims == 3:
            z, vz = bridge.height, getattr(bridge, "velocity_z", 0.0)
            values = (
                t, x, y, z, vx, vy, vz, sp.stick[0], sp.stick[1], sp.stick_down, sp.vx, sp.vy,
                sp.vz, sp.yaw_rate, *diag, status, *law, *tail,
            )  # fmt: skip
        else:
            values = (t, x, y, vx, vy, sp.stick[0], sp.stick[1], sp.vx, sp.vy, *diag, status,
                      *law, *tail)  # fmt: skip
        self._file.write(",".join(v if isinstance(v, str) else repr(float(v)) for v in values))
        self._file.write("\n")
        self.rows += 1
        now = time.monotonic()
        if now - self._flushed >= 1.0:
            self._file.flush()
            self._flushed = now

    def close(self) -> None:
        """Write ``PATH`` from the partial file (atomically) and remove the partial."""
        import io

        import pandas as pd

        from vsrc.files import write_atomic

        if self._file.closed:
            return
        self._file.close()
        table = pd.read_csv(self.partial, dtype={"status": str})
        table["stick_ok"] = table["stick_ok"].astype(bool)
        table["status"] = table["status"].fillna("").astype("category")
        buffer = io.BytesIO()
        table.to_parquet(buffer, index=False)
        write_atomic(self.path, buffer.getvalue())
        self.partial.unlink()


class SimLink:
    """Run a :class:`SimVehicle` on a MAVLink connection (``vsrc mavlink-sim``).

    Physics at 100 Hz; ``LOCAL_POSITION_NED`` and ``ATTITUDE`` at ``state_rate``,
    ``OBSTACLE_DISTANCE`` at ``scan_rate``, ``HEARTBEAT`` at 1 Hz, and, when
    ``stick`` is given, ``MANUAL_CONTROL`` at ``state_rate`` (``stick(t)`` → (x
    forward, y right) in [-1, 1] or None for "send nothing"). Every
    ``SET_POSITION_TARGET_LOCAL_NED`` with type mask 3527 is taken as a velocity.
    The switches ``send_obstacles``, ``send_stick`` and ``send_state`` cut those
    streams (tests).

    Parameters
    ----------
    url : str
        A pymavlink connection string to serve on (usually ``udpin:HOST:PORT``; port 0
        picks a free one, see :attr:`port`).
    vehicle : SimVehicle
    stick : callable, optional
        ``stick(t) -> (forward, right)`` in [-1, 1], or None for "send nothing now";
        ``t`` is the vehicle's simulated time [s].
    state_rate, scan_rate : float
        Rates of the state (and stick) messages and of ``OBSTACLE_DISTANCE`` [Hz].
    echo, clock, on_message : callable
        Status lines; the monotonic clock [s]; a hook called with every received
        message and its arrival time.
    """

    def __init__(
        self,
        url: str,
        vehicle: SimVehicle,
        *,
        stick: Callable[[float], tuple[float, float] | None] | None = None,
        state_rate: float = 50.0,
        scan_rate: float = 20.0,
        echo: Callable[[str], None] = print,
        clock: Callable[[], float] = time.monotonic,
        on_message: Callable[[Any, float], None] | None = None,
    ):
        self.url = check_url(url)
        self.vehicle = vehicle
        self.stick = stick
        self.state_period = 1.0 / state_rate
        self.scan_period = 1.0 / scan_rate
        self.echo = echo
        self.clock = clock
        self.on_message = on_message
        self.send_obstacles = True
        self.send_stick = True
        self.send_state = True
        self.conn: Any = None
        self.started = clock()

    def connect(self) -> None:
        self.conn = open_link(self.url, source_system=1, source_component=1)

    @property
    def port(self) -> int | None:
        return None if self.conn is None else _bound_port(self.conn)

    def run(self, duration: float | None = None, stop: Any = None) -> None:
        """Simulate for ``duration`` seconds of wall time (None: until ``stop`` or Ctrl-C)."""
        if self.conn is None:
            self.connect()
        v = self.vehicle
        start = self.clock()
        end = None if duration is None else start + duration
        dt = 0.01
        next_phys = start
        next_state = next_scan = next_beat = start
        try:
            while (end is None or self.clock() < end) and not (stop is not None and stop.is_set()):
                now = self.clock()
                self._receive(now - start)
                while next_phys <= now:  # fixed 100 Hz physics, whatever the loop does
                    v.step(dt)
                    next_phys += dt
                t = v.t
                mav = self.conn.mav
                if now >= next_beat:
                    mav.heartbeat_send(
                        MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_GENERIC, 0, 0, MAV_STATE_ACTIVE
                    )
                    next_beat += 1.0
                if now >= next_state:
                    self._send_state(mav, t)
                    next_state += self.state_period
                if now >= next_scan:
                    if self.send_obstacles:
                        self._send_scan(mav, t)
                    next_scan += self.scan_period
                wait = min(next_phys, next_state, next_scan) - self.clock()
                if wait > 0:
                    self.conn.select(min(wait, 0.05))
        finally:
            self.conn.close()
            self.conn = None

    def _send_state(self, mav: Any, t: float) -> None:
        """``LOCAL_POSITION_NED`` and ``ATTITUDE`` (unless cut), then ``MANUAL_CONTROL``."""
        v = self.vehicle
        ms = int(t * 1000)
        if self.send_state:
            (x, y), (vx, vy) = v.position, v.velocity
            mav.local_position_ned_send(ms, x, y, 0.0, vx, vy, 0.0)
            mav.attitude_send(ms, 0.0, 0.0, v.yaw, 0.0, 0.0, 0.0)
        if self.stick is not None and self.send_stick:
            s = self.stick(t)
            if s is not None:
                x, y = (_unit(v) for v in s[:2])  # MANUAL_CONTROL's axes are int16
                mav.manual_control_send(1, int(round(x * 1000)), int(round(y * 1000)), 500, 0, 0)

    def _send_scan(self, mav: Any, t: float) -> None:
        """The LIDAR's ``OBSTACLE_DISTANCE``."""
        f = self.vehicle.obstacle_distance()
        mav.obstacle_distance_send(
            int(t * 1e6),
            MAV_DISTANCE_SENSOR_LASER,
            f["distances"],
            f["increment"],
            f["min_distance"],
            f["max_distance"],
            f["increment_f"],
            f["angle_offset"],
            f["frame"],
        )

    def _setpoint(self, msg: Any) -> None:
        """A velocity set-point (type mask 3527) to the vehicle."""
        if msg.type_mask == TYPE_MASK_VELOCITY:
            self.vehicle.command(msg.vx, msg.vy, self.vehicle.t)

    def _receive(self, t: float) -> None:
        while True:
            try:
                msg = self.conn.recv_match(blocking=False)
            except OSError:
                return  # udpin before the first peer (ICMP unreachable): nothing to read
            if msg is None:
                return
            kind = msg.get_type()
            if self.on_message is not None:
                self.on_message(msg, self.clock())
            if kind == "SET_POSITION_TARGET_LOCAL_NED":
                self._setpoint(msg)


class SimLink3D(SimLink):
    """Run a :class:`SimVehicle3D` on a MAVLink connection (``vsrc mavlink-sim --dims 3``).

    As :class:`SimLink`, with, at ``state_rate``: ``LOCAL_POSITION_NED`` with z and vz,
    ``ATTITUDE`` with the yaw and the yaw rate, then one slice of the 3D sensor's
    revolution as ``OBSTACLE_DISTANCE_3D`` messages (``MAV_FRAME_BODY_FRD``, one point
    each, ``time_boot_ms`` the slice's time, ``obstacle_id`` its direction bin,
    ``min_distance`` 0, ``max_distance`` the range): a revolution at ``points_rate`` in
    ``round(state_rate / points_rate)`` slices, each sent right after the state it was
    taken at, so the bridge places it with the pose it was seen from. Then
    ``MANUAL_CONTROL`` (``stick(t)`` → (forward, right[, climb[, yaw]]) in [-1, 1]:
    x, y ±1000, z = 500 + 500·climb, r = 1000·yaw). With ``ring``, the horizontal
    ``OBSTACLE_DISTANCE`` at ``scan_rate`` too. A ``SET_POSITION_TARGET_LOCAL_NED`` with
    type mask 1479 (:data:`TYPE_MASK_VELOCITY_YAW_RATE`) is taken as vx, vy, vz and the
    yaw rate, one with 3527 as vx, vy, vz (yaw rate 0). ``send_obstacles`` cuts the 3D
    points and the ring.
    """

    def __init__(self, url: str, vehicle: SimVehicle3D, *, points_rate: float = 10.0,
                 ring: bool = False, **options):  # fmt: skip
        super().__init__(url, vehicle, **options)  # type: ignore[arg-type]
        if not (math.isfinite(points_rate) and points_rate > 0):
            raise ValueError(f"points_rate must be a finite number > 0 [Hz], got {points_rate!r}")
        self.parts = max(1, round(1.0 / (self.state_period * points_rate)))
        self.ring = bool(ring)
        self.points_sent = 0
        self._part = 0

    def _send_state(self, mav: Any, t: float) -> None:
        v = self.vehicle
        ms = int(t * 1000)
        if self.send_state:
            (x, y, z), (vx, vy, vz) = v.position, v.velocity
            mav.local_position_ned_send(ms, x, y, z, vx, vy, vz)
            mav.attitude_send(ms, 0.0, 0.0, v.yaw, 0.0, 0.0, v.yaw_rate)
        if self.send_obstacles:
            points, bins = v.points3(self._part, self.parts)
            hi = float(v.max_range)
            for (px, py, pz), k in zip(points.tolist(), bins.tolist(), strict=True):
                mav.obstacle_distance_3d_send(ms, MAV_DISTANCE_SENSOR_LASER, MAV_FRAME_BODY_FRD,
                                              int(k), px, py, pz, 0.0, hi)  # fmt: skip
            self.points_sent += len(points)
            self._part = (self._part + 1) % self.parts
        if self.stick is not None and self.send_stick:
            s = self.stick(t)
            if s is not None:
                f, r, up, yaw = (_unit(v) for v in (*s, 0.0, 0.0)[:4])
                mav.manual_control_send(1, int(round(f * 1000)), int(round(r * 1000)),
                                        int(round(500 + 500 * up)), int(round(yaw * 1000)),
                                        0)  # fmt: skip

    def _send_scan(self, mav: Any, t: float) -> None:
        if self.ring:
            super()._send_scan(mav, t)

    def _setpoint(self, msg: Any) -> None:
        if msg.type_mask == TYPE_MASK_VELOCITY_YAW_RATE:
            self.vehicle.command(msg.vx, msg.vy, msg.vz, msg.yaw_rate, self.vehicle.t)
        elif msg.type_mask == TYPE_MASK_VELOCITY:
            self.vehicle.command(msg.vx, msg.vy, msg.vz, 0.0, self.vehicle.t)


def local_stick(kind: str, dims: int = 2) -> Callable[[float], tuple[float, ...]]:
    """A local joystick or keyboard (:mod:`vsrc.app.inputs`) as ``f(now) -> (forward,
    right)``, or with ``dims=3`` ``f(now) -> (forward, right, climb, yaw)`` (mode 2: a
    gamepad's two sticks, :data:`vsrc.app.inputs.AXES_3D`; the keyboard's WASD, R/F and
    Q/E; yaw positive to the left).

    Opens pygame (a small window for the keyboard, which needs focus). The input's
    stick is (x right, y forward); a status other than ``"ok"`` (joystick unplugged)
    reads as zero.
    """
    from vsrc.app.inputs import AXES_3D, JoystickInput, KeyboardInput, require_pygame

    if dims not in (2, 3):
        raise ValueError(f"dims must be 2 or 3, got {dims!r}")
    pg = require_pygame()
    pg.init()
    if kind == "keyboard":
        pg.display.set_mode((360, 120))
        pg.display.set_caption("vsrc mavlink: arrows/WASD move the stick"
                               + (", R/F climb, Q/E yaw" if dims == 3 else ""))  # fmt: skip
        device: Any = KeyboardInput(dims=dims)
    elif kind == "joystick":
        device = JoystickInput(axes=AXES_3D) if dims == 3 else JoystickInput()
    else:
        raise ValueError(f"input must be mavlink, joystick or keyboard, got {kind!r}")

    def read(now: float) -> tuple[float, ...]:
        for event in pg.event.get():
            device.handle_event(event)
        state = device.read(now)
        if not state.ok:
            return (0.0,) * (2 * dims - 2)
        if dims == 3:
            return (state.stick[1], state.stick[0], state.climb, state.yaw)
        return (state.stick[1], state.stick[0])

    return read
