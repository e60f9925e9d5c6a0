"""``vsrc mavlink``, ``vsrc mavlink-sim`` and ``vsrc bag …``: click commands over
:mod:`vsrc.adapters`.

Importing this module imports none of the optional extras (pymavlink, rosbags);
a command whose extra is missing says in one line which one to install.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from pathlib import Path

import click

from vsrc.cli.options import (
    config_from,
    filter_options,
    filter_options_from,
    param_options,
    params_from,
    vehicle_option,
    world_from,
)
from vsrc.core.controller import ALL_METHODS, BASELINE_METHODS
from vsrc.core.params import Params

__all__ = ["bag", "mavlink_cmd", "mavlink_sim_cmd"]


MAX_JUMP_DEFAULT = 0.5
"""``vsrc mavlink --max-jump`` [m] (vsrc.adapters.mavlink.MAX_JUMP)."""

BRIDGE_MARGIN = 0.01
"""``vsrc mavlink``'s default ``--margin`` [m]: the sensor's centimetre resolution."""

MAX_SIM_RANGE = 655.0
"""[m] the longest range OBSTACLE_DISTANCE's uint16 centimetres hold (65534 cm, less a
margin for max_distance + 1)."""


def _require(module: str, extra: str, what: str):
    from vsrc.adapters import MissingExtraError, require

    try:
        return require(module, extra, what)
    except MissingExtraError as exc:
        raise click.ClickException(str(exc)) from None


def _positive(ctx, param, value):
    if value is not None and not (math.isfinite(value) and value > 0):
        raise click.BadParameter(f"must be a finite number > 0, got {value!r}")
    return value


def _link_timeout(ctx, param, value):
    from vsrc.adapters.mavlink import MAX_LINK_TIMEOUT

    if not (math.isfinite(value) and 0 <= value <= MAX_LINK_TIMEOUT):
        raise click.BadParameter(
            f"must be a number in [0, {MAX_LINK_TIMEOUT:g}] [s], got {value!r}"
        )
    return value


def _url(ctx, param, value: str) -> str:
    from vsrc.adapters.mavlink import check_url

    try:
        return check_url(value)
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from None


# --- vsrc mavlink ------------------------------------------------------------------------


@click.command("mavlink")
@click.option(
    "--connect",
    "url",
    required=True,
    callback=_url,
    metavar="URL",
    help="pymavlink connection string: udpin:HOST:PORT, udpout:HOST:PORT, "
    "tcp:HOST:PORT or a serial port (/dev/ttyACM0,57600).",
)
@click.option(
    "--method",
    type=click.Choice(ALL_METHODS),
    default="R3",
    show_default=True,
    help="The law.",
)
@click.option(
    "--input",
    "input_kind",
    type=click.Choice(["mavlink", "joystick", "keyboard"]),
    default="mavlink",
    show_default=True,
    help="The stick: MANUAL_CONTROL on the same link, or a local device.",
)
@click.option(
    "--rate",
    type=float,
    default=50.0,
    show_default=True,
    callback=_positive,
    help="Set-point rate [Hz].",
)
@click.option(
    "--max-data-age",
    type=float,
    default=0.5,
    show_default=True,
    callback=_positive,
    help="Oldest position/attitude/obstacle data the law may use [s].",
)
@click.option(
    "--stick-frame",
    type=click.Choice(["body", "ned"]),
    default="body",
    show_default=True,
    help="Stick forward/right along the vehicle's body axes rotated by yaw, or along north/east.",
)
@click.option(
    "--link-timeout",
    type=float,
    default=3.0,
    show_default=True,
    callback=_link_timeout,
    help="How long the vehicle keeps flying the last set-point when they stop [s] (PX4 "
    "COM_OF_LOSS_T, ArduPilot GUID_TIMEOUT): every set-point can be flown that long and "
    "still brake short of the obstacles seen.",
)
@click.option(
    "--target-system",
    type=click.IntRange(1, 255),
    default=None,
    help="The vehicle's MAVLink system id. [default: the first autopilot HEARTBEAT's, then fixed]",
)
@click.option(
    "--unknown-as-obstacle/--no-unknown-as-obstacle",
    default=True,
    show_default=True,
    help="OBSTACLE_DISTANCE bins of UINT16_MAX (unknown) block motion toward them, as "
    "PX4's CP_GO_NO_DATA=0 does; off: they are free space.",
)
@click.option(
    "--dims",
    type=click.Choice(["2", "3"]),
    default="2",
    show_default=True,
    help="2: the law in the horizontal plane, vz = 0. 3: in space (z, vz, OBSTACLE_DISTANCE_3D; "
    "set-points with vz and the yaw rate; docs/mavlink.md, 'In 3D').",
)
@click.option(
    "--max-yaw-rate",
    type=click.FloatRange(0.0, 3600.0),
    default=150.0,
    show_default=True,
    help="With --dims 3: the yaw rate of a full MANUAL_CONTROL r axis [deg/s] (PX4 MPC_MAN_Y_MAX).",
)
@click.option(
    "--silent-sectors",
    type=click.Choice(["mask", "stop"]),
    default="mask",
    show_default=True,
    help="When one OBSTACLE_DISTANCE sector (a sensor, a part of a sweep) falls silent: "
    "mask = no command toward the headings only it saw (the rest flies), stop = zero "
    "set-points until it speaks again.",
)
@click.option(
    "--max-jump",
    type=float,
    default=MAX_JUMP_DEFAULT,
    show_default=True,
    callback=_positive,
    help="A position this far [m] from where the last one predicts (an estimator reset) "
    "drops the held scan until a new one.",
)
@click.option(
    "--log",
    "log_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    metavar="FILE.parquet",
    help="Log every tick (inputs, set-point, status, the vehicle's state) to this file; "
    "vsrc tune reads it.",
)
@click.option(
    "--duration",
    type=float,
    default=None,
    callback=_positive,
    help="Stop after this many seconds. [default: run until Ctrl-C]",
)
@filter_options
@param_options
def mavlink_cmd(
    url, method, input_kind, rate, max_data_age, stick_frame, link_timeout, target_system,
    unknown_as_obstacle, dims, max_yaw_rate, silent_sectors, max_jump, log_path, duration,
    **param_values,
):  # fmt: skip
    """Safety-filter a pilot's stick into velocity set-points for a MAVLink autopilot.

    Reads HEARTBEAT, LOCAL_POSITION_NED, ATTITUDE, OBSTACLE_DISTANCE (and
    MANUAL_CONTROL with --input mavlink) from the vehicle; sends HEARTBEAT at 1 Hz
    and SET_POSITION_TARGET_LOCAL_NED (velocity only, type mask 3527) at --rate.
    World frame = local NED x, y. See docs/mavlink.md.
    """
    margin_given = param_values.get("margin") is not None
    params = params_from(param_values)
    if not margin_given and "margin" not in config_from().law:
        # OBSTACLE_DISTANCE holds whole centimetres: at margin 0, 24 of 120 runs over
        # mavlink-sim touched the wall (to -2.7 mm); at 0.01 m none (docs/mavlink.md)
        params = dataclasses.replace(params, margin=BRIDGE_MARGIN)
    options = filter_options_from(param_values)
    if rate > 1000:
        raise click.BadParameter(f"must be at most 1000 [Hz], got {rate:g}", param_hint="'--rate'")
    if dims == "3" and method in BASELINE_METHODS:
        from vsrc.baselines import NO_3D_FORM

        if method in NO_3D_FORM:
            raise click.BadParameter(NO_3D_FORM[method],
                                     param_hint="'--method'")  # fmt: skip
    _require("pymavlink.mavutil", "mavlink", "vsrc mavlink")
    from vsrc.adapters.mavlink import Bridge, Bridge3D, BridgeLink, LinkError, local_stick

    kind = Bridge3D if dims == "3" else Bridge
    extra = {"max_yaw_rate": math.radians(max_yaw_rate)} if dims == "3" else {}
    bridge = kind(method, params, max_data_age=max_data_age, stick_frame=stick_frame,
                  link_timeout=link_timeout, target_system=target_system,
                  unknown_as_obstacle=unknown_as_obstacle, max_jump=max_jump,
                  silent_sectors=silent_sectors, controller_options=options,
                  **extra)  # fmt: skip
    local = None
    if input_kind != "mavlink":
        try:
            local = local_stick(input_kind, dims=int(dims))
        except (ImportError, ValueError) as exc:
            raise click.ClickException(str(exc)) from None
    bridge.warm_up()
    try:
        link = BridgeLink(url, bridge, rate=rate, local_input=local, echo=click.echo,
                          log=log_path)  # fmt: skip
    except ValueError as exc:
        raise click.BadParameter(str(exc).removeprefix("--log "), param_hint="'--log'") from None
    click.echo(
        f"vsrc mavlink: {method} on {url}, set-points at {rate:g} Hz, each safe to hold for "
        f"{link_timeout:g} s, margin {params.margin:g} m (Ctrl-C stops)"
    )
    if url.startswith(("udpin:", "udp:", "tcpin:")):
        try:  # a port we cannot listen on is a setup error, not a link to wait for
            link.connect()
        except LinkError as exc:
            raise click.ClickException(str(exc)) from None
        click.echo(f"link: {url} open")
    try:
        link.run(duration)
    except KeyboardInterrupt:
        click.echo("stopped")
    if log_path is not None:
        click.echo(f"wrote {log_path} ({link.log.rows} ticks)")


# --- vsrc mavlink-sim --------------------------------------------------------------------


def _stick_file(path: Path, dims: int = 2):
    """A CSV ``t,x,y`` (seconds, forward, right), in 3D also ``z`` (climb) and ``r`` (yaw)
    when present: piecewise-constant; None after the end."""
    import numpy as np
    import pandas as pd

    try:
        table = pd.read_csv(path)
    except Exception as exc:
        raise click.BadParameter(
            f"cannot read {path}: {exc}", param_hint="'--stick-file'"
        ) from None
    missing = [c for c in ("t", "x", "y") if c not in table.columns]
    if missing:
        raise click.BadParameter(
            f"{path}: missing column(s) {', '.join(missing)} (need t,x,y)",
            param_hint="'--stick-file'",
        )
    columns = ["t", "x", "y"]
    if dims == 3:
        columns += [c for c in ("z", "r") if c in table.columns]
    try:
        data = table[columns].to_numpy(dtype=float)
    except (TypeError, ValueError):
        data = np.array([[math.nan]])
    if len(data) == 0 or not np.isfinite(data).all() or (np.diff(data[:, 0]) < 0).any():
        raise click.BadParameter(
            f"{path}: {','.join(columns)} must be finite numbers with t increasing",
            param_hint="'--stick-file'",
        )
    t_end = data[-1, 0]
    axes = ["x", "y", "z", "r"] if dims == 3 else ["x", "y"]
    where = [columns.index(a) if a in columns else None for a in axes]

    def stick(t: float):
        if t < data[0, 0] or t > t_end:
            return None
        k = int(np.searchsorted(data[:, 0], t, side="right")) - 1
        return tuple(0.0 if j is None else float(data[k, j]) for j in where)

    return stick


class _Stick(click.ParamType):
    """``X,Y`` or, with ``--dims 3``, ``X,Y,Z`` or ``X,Y,Z,R``: finite numbers."""

    name = "X,Y[,Z[,R]]"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        parts = str(value).split(",")
        try:
            numbers = tuple(float(part) for part in parts)
        except ValueError:
            numbers = ()
        if not 2 <= len(numbers) <= 4:
            self.fail(f"{value!r} is not X,Y, X,Y,Z or X,Y,Z,R (numbers separated by commas)",
                      param, ctx)  # fmt: skip
        if not all(math.isfinite(v) for v in numbers):
            self.fail(f"{value!r} must be finite numbers", param, ctx)
        return numbers


def _world_for(value: str, dims: int):
    """The ``--world`` for ``--dims``: a 2D world, or a 3D one (a 2D world lifted);
    a 3D world without ``--dims 3`` is one line."""
    from vsrc.sim.world import WorldError
    from vsrc.sim.world3d import World3D, load_any_world, load_world3d

    if dims == 3:
        try:
            return load_world3d(value)
        except WorldError as exc:
            raise click.BadParameter(str(exc), param_hint="'--world'") from None
    try:
        return world_from(value)
    except click.BadParameter:
        try:
            three = isinstance(load_any_world(value, check=False), World3D)
        except WorldError:
            three = False
        if three:
            raise click.BadParameter(
                f"{value} is a 3D world (schema 2): fly it with --dims 3", param_hint="'--world'"
            ) from None
        raise


def _point_mass_a_max(spec: str) -> float:
    """The ``a_max`` of a ``--vehicle`` that is the point mass (the only 3D vehicle)."""
    from vsrc.sim.plants import PointMass, make_vehicle

    plant = make_vehicle(spec)
    if type(plant) is not PointMass:
        raise click.BadParameter(
            f"{spec}: with --dims 3 the vehicle is the point mass in space "
            "(point-mass or point-mass:a_max=A); the other vehicles are 2D",
            param_hint="'--vehicle'",
        )
    return float(plant.params.a_max)  # type: ignore[attr-defined]


@click.command("mavlink-sim")
@click.option(
    "--listen",
    "url",
    required=True,
    callback=_url,
    metavar="URL",
    help="pymavlink connection string to serve on, e.g. udpin:127.0.0.1:14540.",
)
@click.option(
    "--world",
    default="hallway-1",
    show_default=True,
    help="A built-in world name or a world TOML path; its x, y are NED x, y (with --dims 3 "
    "a 3D world or a 2D one lifted; NED = world x, -y, -z).",
)
@click.option(
    "--dims",
    type=click.Choice(["2", "3"]),
    default="2",
    show_default=True,
    help="2: a 2D world and its LIDAR ring. 3: a 3D world, z and vz, the yaw rate, and "
    "OBSTACLE_DISTANCE_3D points (docs/mavlink.md, 'In 3D').",
)
@click.option(
    "--yaw",
    "yaw_deg",
    type=float,
    default=0.0,
    show_default=True,
    help="The vehicle's heading [deg, clockwise from north]: constant in 2D, the start's "
    "in 3D (then it follows the yaw-rate set-points).",
)
@click.option(
    "--frame",
    type=click.Choice(["body", "local"]),
    default="body",
    show_default=True,
    help="OBSTACLE_DISTANCE frame: MAV_FRAME_BODY_FRD or MAV_FRAME_LOCAL_NED.",
)
@click.option(
    "--range",
    "max_range",
    type=float,
    default=8.0,
    show_default=True,
    callback=_positive,
    help="The LIDAR's range [m] (72 bins of 5°; in 3D also the 3D points').",
)
@click.option(
    "--ring/--no-ring",
    default=False,
    show_default=True,
    help="With --dims 3: also send the horizontal OBSTACLE_DISTANCE ring (20 Hz).",
)
@click.option(
    "--stick",
    type=_Stick(),
    default=None,
    metavar="X,Y[,Z[,R]]",
    help="Also send MANUAL_CONTROL with this constant stick (x forward, y right; with "
    "--dims 3 also z climb and r yaw rate), each in [-1, 1].",
)
@click.option(
    "--stick-file",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="Or a CSV t,x,y [s, forward, right] (with --dims 3 also z, r when present); "
    "nothing after the last row.",
)
@click.option(
    "--link-timeout",
    type=float,
    default=0.5,
    show_default=True,
    callback=_link_timeout,
    help="The vehicle flies the last set-point this long after they stop, then brakes [s].",
)
@click.option(
    "--duration",
    type=float,
    default=None,
    callback=_positive,
    help="Stop after this many seconds. [default: run until Ctrl-C]",
)
@vehicle_option
@param_options
def mavlink_sim_cmd(
    url, world, dims, yaw_deg, frame, max_range, ring, stick, stick_file, link_timeout,
    duration, vehicle, **param_values,
):  # fmt: skip
    """A simulated MAVLink vehicle for `vsrc mavlink`: the simulator's robot and LIDAR.

    Sends HEARTBEAT, LOCAL_POSITION_NED, ATTITUDE, OBSTACLE_DISTANCE; follows
    SET_POSITION_TARGET_LOCAL_NED velocity set-points (zero --link-timeout after the
    last one) with the --vehicle's dynamics. No law runs here: of the law's options only
    --robot-radius is read (for contact). With --dims 3: a 3D world, the point mass in
    space, z, vz and the yaw rate, and OBSTACLE_DISTANCE_3D points (docs/mavlink.md).
    """
    params = params_from(param_values)
    if params.a_max != Params().a_max:
        raise click.BadParameter(
            "the simulated vehicle's acceleration is its own: use --vehicle "
            f"point-mass:a_max={params.a_max:g} (--a-max is the law's, and no law runs here)",
            param_hint="'--a-max'",
        )
    if not math.isfinite(yaw_deg):
        raise click.BadParameter(f"must be finite, got {yaw_deg!r}", param_hint="'--yaw'")
    yaw_deg = math.remainder(yaw_deg, 360.0)  # ATTITUDE.yaw is a float32 in (-π, π]
    if max_range > MAX_SIM_RANGE:
        raise click.BadParameter(
            f"must be at most {MAX_SIM_RANGE:g} [m] (OBSTACLE_DISTANCE holds uint16 "
            f"centimetres), got {max_range:g}",
            param_hint="'--range'",
        )
    if stick is not None and stick_file is not None:
        raise click.UsageError("give --stick or --stick-file, not both")
    three = dims == "3"
    if not three and stick is not None and len(stick) > 2:
        given = ",".join(f"{v:g}" for v in stick)
        raise click.BadParameter(f"{given} has a climb or yaw axis: give X,Y, or fly --dims 3",
                                 param_hint="'--stick'")  # fmt: skip
    if not three and ring:
        raise click.BadParameter("is for --dims 3 (in 2D the LIDAR is the ring)",
                                 param_hint="'--ring'")  # fmt: skip
    a_max = _point_mass_a_max(vehicle) if three else None
    w = _world_for(world, 3 if three else 2)
    _require("pymavlink.mavutil", "mavlink", "vsrc mavlink-sim")
    from vsrc.adapters.mavlink import (
        MAV_FRAME_BODY_FRD,
        MAV_FRAME_LOCAL_NED,
        LinkError,
        SimLink,
        SimLink3D,
        SimVehicle,
        SimVehicle3D,
    )

    script = None
    if stick is not None:
        script = lambda t: stick  # noqa: E731
    elif stick_file is not None:
        script = _stick_file(stick_file, 3 if three else 2)
    mav_frame = MAV_FRAME_BODY_FRD if frame == "body" else MAV_FRAME_LOCAL_NED
    sim: SimLink
    if three:
        vehicle = SimVehicle3D(w, params, yaw=math.radians(yaw_deg), frame=mav_frame,
                               max_range=max_range, setpoint_timeout=link_timeout,
                               a_max=a_max)  # fmt: skip
        sim = SimLink3D(url, vehicle, stick=script, echo=click.echo, ring=ring)
    else:
        vehicle = SimVehicle(w, params, yaw=math.radians(yaw_deg), max_range=max_range,
                             frame=mav_frame, setpoint_timeout=link_timeout,
                             vehicle=vehicle)  # fmt: skip
        sim = SimLink(url, vehicle, stick=script, echo=click.echo)
    try:
        sim.connect()
    except LinkError as exc:
        raise click.ClickException(str(exc)) from None
    where = " in 3D (NED = world x, -y, -z)" if three else ""
    click.echo(f"vsrc mavlink-sim: {w.name}{where} on {url} (port {sim.port}); Ctrl-C stops")
    with contextlib.suppress(KeyboardInterrupt):
        sim.run(duration)
    if three:
        x, y, z = vehicle.world_position
        click.echo(
            f"end: position {x:.3f},{y:.3f},{z:.3f} m (world, z up), min clearance "
            f"{vehicle.min_clearance:.3f} m, contact {'yes' if vehicle.contact else 'no'}, "
            f"{vehicle.setpoints} set-points, {sim.points_sent} 3D points sent"  # type: ignore[attr-defined]
        )
        return
    x, y = vehicle.position
    click.echo(
        f"end: position {x:.3f},{y:.3f} m, min clearance {vehicle.min_clearance:.3f} m, "
        f"contact {'yes' if vehicle.contact else 'no'}, {vehicle.setpoints} set-points"
    )


# --- vsrc bag ----------------------------------------------------------------------------


def _triple(ctx, param, value: str) -> tuple[float, float, float]:
    parts = str(value).split(",")
    try:
        x, y, yaw = (float(p) for p in parts)
    except ValueError:
        raise click.BadParameter(f"{value!r} is not X,Y,YAW (three numbers)") from None
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise click.BadParameter(f"{value!r} must be three finite numbers")
    return x, y, yaw


def _axes(ctx, param, value: str) -> tuple[int, ...]:
    parts = str(value).split(",")
    try:
        axes = tuple(int(p) for p in parts)
    except ValueError:
        axes = ()
    if len(axes) not in (2, 3, 4):
        raise click.BadParameter(
            f"{value!r} is not I,J, I,J,K or I,J,K,L (two to four axis numbers)"
        )
    if min(axes) < 0:
        raise click.BadParameter(f"axis numbers must be >= 0, got {value!r}")
    return axes


def _pose6(ctx, param, value: str) -> tuple[float, ...]:
    parts = str(value).split(",")
    try:
        pose = tuple(float(p) for p in parts)
    except ValueError:
        pose = ()
    if len(pose) != 6:
        raise click.BadParameter(f"{value!r} is not X,Y,Z,ROLL,PITCH,YAW (six numbers)")
    if not all(math.isfinite(v) for v in pose):
        raise click.BadParameter(f"{value!r} must be six finite numbers")
    return pose


@click.group("bag")
def bag() -> None:
    """Safety-filter and plot recorded ROS 2 bags (rosbag2: SQLite3 or MCAP)."""


@bag.command("filter")
@click.argument("src", metavar="IN", type=click.Path(path_type=Path))
@click.option(
    "--out",
    "dst",
    required=True,
    type=click.Path(path_type=Path),
    help="The output bag (a new directory).",
)
@click.option("--method", type=click.Choice(ALL_METHODS), default="R3", show_default=True)
@click.option("--joy", default="/joy", show_default=True, help="sensor_msgs/msg/Joy topic.")
@click.option(
    "--joy-axes",
    default="1,0",
    show_default=True,
    callback=_axes,
    metavar="I,J[,K[,L]]",
    help="Joy axes for body x (forward), body y (left) and, in 3D (--points), up and the yaw rate.",
)
@click.option(
    "--max-yaw-rate",
    type=float,
    default=90.0,
    show_default=True,
    callback=_positive,
    help="In 3D with a yaw axis (the 4th of --joy-axes): the Twist's angular.z at full "
    "yaw stick [deg/s].",
)
@click.option("--odom", default="/odom", show_default=True, help="nav_msgs/msg/Odometry topic.")
@click.option(
    "--scan",
    default="/scan",
    show_default=True,
    help="sensor_msgs/msg/LaserScan topic (optional in the bag).",
)
@click.option(
    "--scan-pose",
    default="0,0,0",
    show_default=True,
    callback=_triple,
    metavar="X,Y,YAW",
    help="The scanner's pose in the body frame [m, m, rad].",
)
@click.option(
    "--points",
    default="/points",
    show_default=True,
    help="sensor_msgs/msg/PointCloud2 topic (optional in the bag): when the bag has it, "
    "the law runs in 3D on the clouds (and --scan as a ring at the robot's height).",
)
@click.option(
    "--points-pose",
    default="0,0,0,0,0,0",
    show_default=True,
    callback=_pose6,
    metavar="X,Y,Z,ROLL,PITCH,YAW",
    help="The point-cloud sensor's pose in the body frame [m, rad] (a camera's optical "
    "frame: 0,0,0,-1.5708,0,-1.5708).",
)
@click.option(
    "--cmd-vel",
    default="/cmd_vel_safe",
    show_default=True,
    help="Output geometry_msgs/msg/Twist topic (body frame).",
)
@click.option(
    "--status-topic",
    default="/vsrc/status",
    show_default=True,
    help="Output diagnostic_msgs/msg/DiagnosticArray topic.",
)
@click.option(
    "--max-data-age",
    type=float,
    default=0.5,
    show_default=True,
    help="Oldest odometry or scan the law may use [s, bag time].",
)
@click.option(
    "--storage",
    type=click.Choice(["sqlite3", "mcap"]),
    default=None,
    help="Output storage. [default: the input's]",
)
@filter_options
@param_options
def bag_filter(
    src,
    dst,
    method,
    joy,
    joy_axes,
    odom,
    scan,
    scan_pose,
    points,
    points_pose,
    cmd_vel,
    status_topic,
    max_data_age,
    storage,
    max_yaw_rate,
    **param_values,
):
    """Write IN with a filtered Twist and a status per Joy message to --out.

    The law runs in the odom frame, in 3D when the bag has --points; every other topic
    is copied unchanged. See docs/bag.md for the frames, pairing and fail-safe rules.
    """
    params = params_from(param_values)
    options = filter_options_from(param_values)
    _require("rosbags.rosbag2", "ros", "vsrc bag")
    from vsrc.adapters.bag import BagError, check_outputs, filter_bag

    try:  # outputs that would mix with the inputs: a usage error, before reading the bag
        check_outputs(src, dst, joy=joy, odom=odom, scan=scan, cmd_vel=cmd_vel,
                      status_topic=status_topic, points=points)  # fmt: skip
    except BagError as exc:
        raise click.UsageError(str(exc)) from None
    try:
        summary = filter_bag(
            src,
            dst,
            method=method,
            params=params,
            joy=joy,
            joy_axes=joy_axes,
            odom=odom,
            scan=scan,
            scan_pose=scan_pose,
            cmd_vel=cmd_vel,
            status_topic=status_topic,
            max_data_age=max_data_age,
            max_yaw_rate=math.radians(max_yaw_rate),
            storage=storage,
            controller_options=options,
            points=points,
            points_pose=points_pose,
        )
    except BagError as exc:
        raise click.ClickException(str(exc)) from None
    for text in summary.warnings:
        click.echo(f"warning: {text}", err=True)
    counts = ", ".join(f"{k} {v}" for k, v in sorted(summary.statuses.items())) or "none"
    where = f" in 3D (from {points})" if summary.dims == 3 else ""
    click.echo(
        f"{dst}: {summary.n_joy} Joy messages filtered{where} onto {cmd_vel} and "
        f"{status_topic} (status: {counts}); {summary.n_copied} other messages copied"
    )


@bag.command("plot")
@click.argument("src", metavar="IN", type=click.Path(path_type=Path))
@click.option("--out", required=True, type=click.Path(path_type=Path), help="Image file.")
@click.option("--odom", default="/odom", show_default=True, help="nav_msgs/msg/Odometry topic.")
@click.option(
    "--status-topic",
    default="/vsrc/status",
    show_default=True,
    help="The status topic `vsrc bag filter` wrote.",
)
@click.option("--dpi", type=click.IntRange(50, 600), default=120, show_default=True)
def bag_plot(src, out, odom, status_topic, dpi):
    """Plot a filtered bag: the path, the operator's and filtered speeds, the scales."""
    _require("rosbags.rosbag2", "ros", "vsrc bag")
    _require("matplotlib", "plot", "vsrc bag plot")
    from vsrc.adapters.bag import BagError, plot_filtered, read_filtered
    from vsrc.cli.options import save_figure

    try:
        path_df, status_df = read_filtered(src, odom=odom, status_topic=status_topic)
    except BagError as exc:
        raise click.ClickException(str(exc)) from None
    if not len(status_df):
        raise click.ClickException(
            f"{src}: no vsrc status on {status_topic}: nothing to plot (the bag has no Joy "
            "message `vsrc bag filter` filtered)"
        )
    method = status_df["method"].iloc[0]
    fig = plot_filtered(path_df, status_df, title=f"{src.name}: {method}")
    save_figure(fig, out, dpi)
    click.echo(str(out))


@bag.command("example")
@click.option(
    "--out",
    "dst",
    required=True,
    type=click.Path(path_type=Path),
    help="The bag to write (a new directory).",
)
@click.option(
    "--dims",
    type=click.Choice(["2", "3"]),
    default="2",
    show_default=True,
    help="2: /scan (LaserScan), a robot driven into a wall. 3: /points (PointCloud2) and "
    "odometry with z, a robot driven up into a ceiling and on into a wall.",
)
def bag_example(dst, dims):
    """Write a small ROS 2 bag of a robot driven into a wall, to try `vsrc bag filter` on.

    /joy (sensor_msgs/Joy, 20 Hz), /odom (nav_msgs/Odometry, 50 Hz) and /scan
    (sensor_msgs/LaserScan, 10 Hz) for 4 s: the operator holds the stick forward and
    the robot, unfiltered, drives into the wall 6 m ahead (made with the simulator;
    MCAP). With --dims 3, /points (sensor_msgs/PointCloud2, 10 Hz) instead of /scan: the
    robot climbs into a 2.5 m ceiling and slides on into the wall. See docs/bag.md.
    """
    _require("rosbags.rosbag2", "ros", "vsrc bag")
    from vsrc.adapters.bag import BagError
    from vsrc.adapters.bag_example import CEILING, WALL_X, write_example, write_example3d

    try:
        made = write_example3d(dst) if dims == "3" else write_example(dst)
    except BagError as exc:
        raise click.ClickException(str(exc)) from None
    counts = ", ".join(f"{topic} {n}" for topic, n in made.messages.items())
    what = (f"driven up into a ceiling {CEILING:g} m high and on at a wall {WALL_X:g} m ahead"
            if dims == "3" else f"driven at a wall {WALL_X:g} m ahead")  # fmt: skip
    click.echo(
        f"{dst}: {made.duration:g} s of a robot {what} ({counts} messages; MCAP, "
        f"{made.size / 1024:.0f} KiB)"
    )
    axes = " --joy-axes 1,0,4" if dims == "3" else ""
    click.echo(
        f"try: vsrc bag filter {dst} --out {dst}-r3{axes} && vsrc bag plot {dst}-r3 --out "
        f"{dst}-r3.png"
    )
