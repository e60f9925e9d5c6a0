"""vsrc.adapters.bag: every filtered Twist equals vsrc.command on inputs transformed by
hand (rotated robot, offset scanner, NaN/inf/out-of-range returns, out-of-order
writes, no scan topic), in both storage formats; other topics are copied unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rosbags")

from click.testing import CliRunner
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from vsrc import Params, command
from vsrc.adapters.bag import BagError, filter_bag, read_filtered
from vsrc.cli import main

TS = get_typestore(Stores.ROS2_HUMBLE)
T = TS.types
NS = 1_000_000_000


def header(t):
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=t // NS, nanosec=t % NS), frame_id="odom"
    )


def joy(t, ax0, ax1):
    return T["sensor_msgs/msg/Joy"](
        header=header(t), axes=np.array([ax0, ax1, 0.0], np.float32), buttons=np.zeros(2, np.int32)
    )


def odom(t, x, y, yaw, vx, vy):
    P = T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0)
    Q = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    V3 = T["geometry_msgs/msg/Vector3"]
    pose = T["geometry_msgs/msg/PoseWithCovariance"](
        pose=T["geometry_msgs/msg/Pose"](position=P, orientation=Q), covariance=np.zeros(36)
    )
    twist = T["geometry_msgs/msg/TwistWithCovariance"](
        twist=T["geometry_msgs/msg/Twist"](
            linear=V3(x=vx, y=vy, z=0.0), angular=V3(x=0.0, y=0.0, z=0.0)
        ),
        covariance=np.zeros(36),
    )
    return T["nav_msgs/msg/Odometry"](
        header=header(t), child_frame_id="base_link", pose=pose, twist=twist
    )


def laser(t, ranges, angle_min=-1.0, inc=0.25):
    return T["sensor_msgs/msg/LaserScan"](
        header=header(t),
        angle_min=angle_min,
        angle_max=angle_min + inc * (len(ranges) - 1),
        angle_increment=inc,
        time_increment=0.0,
        scan_time=0.1,
        range_min=0.1,
        range_max=5.0,
        ranges=np.array(ranges, np.float32),
        intensities=np.zeros(0, np.float32),
    )


def string(t, text):
    return T["std_msgs/msg/String"](data=text)


def write_bag(path, messages, storage):
    """messages: (topic, msgtype, t_ns, msg), written in the order given (not sorted)."""
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = {}
        for topic, msgtype, t, msg in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=TS)
            w.write(conns[topic], t, TS.serialize_cdr(msg, msgtype))


def read_topic(path, topic):
    with Reader(path) as r:
        conns = [c for c in r.connections if c.topic == topic]
        return [(t, TS.deserialize_cdr(raw, c.msgtype), raw) for c, t, raw in r.messages(conns)]


RANGES = [1.2, float("nan"), 0.05, float("inf"), 2.0, 7.0, 0.9, float("-inf"), 1.5]
SCAN_POSE = (0.3, -0.1, 0.4)


def hand_points(ranges, robot, scan_pose=SCAN_POSE, angle_min=-1.0, inc=0.25):
    """Each valid beam placed by hand: scanner → body → odom, one point at a time."""
    px, py, pyaw = robot
    sx, sy, syaw = scan_pose
    out = []
    for k, r in enumerate(np.array(ranges, np.float32).astype(float)):
        if not (math.isfinite(r) and 0.1 <= r <= 5.0):
            continue
        a = np.float32(angle_min) + k * np.float32(inc)
        bx = sx + r * math.cos(float(a) + syaw)
        by = sy + r * math.sin(float(a) + syaw)
        out.append((px + bx * math.cos(pyaw) - by * math.sin(pyaw),
                    py + bx * math.sin(pyaw) + by * math.cos(pyaw)))  # fmt: skip
    return np.array(out).reshape(-1, 2)


def expected_twist(j, robot, vbody, points, method="R3"):
    """vsrc.command in odom on the Joy's body stick (x=axes[1], y=axes[0]), rotated back."""
    x, y, yaw = robot
    c, s = math.cos(yaw), math.sin(yaw)
    bx, by = float(np.float32(j[1])), float(np.float32(j[0]))
    stick = (bx * c - by * s, bx * s + by * c)
    vel = (vbody[0] * c - vbody[1] * s, vbody[0] * s + vbody[1] * c)
    v = command(method, stick, (x, y), vel, points, Params())
    return v[0] * c + v[1] * s, -v[0] * s + v[1] * c


def scenario():
    """Odom at 0.00 and 0.20 s, scans at 0.05 and 0.25 s, Joy at 0.10, 0.22, 0.30 s; written
    shuffled (a Joy first, odometry last) to pin the bag-time ordering."""
    r1 = (1.0, 2.0, 0.7)
    r2 = (1.2, 2.1, 0.75)
    msgs = [
        ("/joy", "sensor_msgs/msg/Joy", int(0.30 * NS), joy(int(0.30 * NS), -0.2, 0.9)),
        ("/scan", "sensor_msgs/msg/LaserScan", int(0.05 * NS), laser(int(0.05 * NS), RANGES)),
        ("/joy", "sensor_msgs/msg/Joy", int(0.10 * NS), joy(int(0.10 * NS), 0.3, 0.8)),
        ("/chatter", "std_msgs/msg/String", int(0.12 * NS), string(0, "hello")),
        ("/scan", "sensor_msgs/msg/LaserScan", int(0.25 * NS), laser(int(0.25 * NS), RANGES[::-1])),
        ("/joy", "sensor_msgs/msg/Joy", int(0.22 * NS), joy(int(0.22 * NS), 0.0, 1.0)),
        ("/odom", "nav_msgs/msg/Odometry", int(0.20 * NS), odom(0, *r2, 1.5, 0.2)),
        ("/odom", "nav_msgs/msg/Odometry", 0, odom(0, *r1, 1.0, -0.3)),
    ]
    expected = [
        expected_twist((0.3, 0.8), r1, (1.0, -0.3), hand_points(RANGES, r1)),
        expected_twist((0.0, 1.0), r2, (1.5, 0.2), hand_points(RANGES, r1)),
        expected_twist((-0.2, 0.9), r2, (1.5, 0.2), hand_points(RANGES[::-1], r2)),
    ]
    return msgs, expected


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_every_twist_equals_the_law_on_hand_transformed_inputs(tmp_path, storage):
    msgs, expected = scenario()
    src, dst = tmp_path / "in", tmp_path / "out"
    write_bag(src, msgs, storage)
    summary = filter_bag(src, dst, scan_pose=SCAN_POSE)
    assert summary.n_joy == 3 and summary.statuses == {"ok": 3}
    twists = read_topic(dst, "/cmd_vel_safe")
    assert [t for t, _, _ in twists] == [int(0.10 * NS), int(0.22 * NS), int(0.30 * NS)]
    for (_, tw, _), (ex, ey) in zip(twists, expected, strict=True):
        np.testing.assert_allclose((tw.linear.x, tw.linear.y), (ex, ey), atol=1e-9)
        assert (tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z) == (0, 0, 0, 0)
    # the R3 scan actually slowed one of them (the test is not vacuous)
    assert any(math.hypot(*e) < 4.0 for e in expected)
    status = read_topic(dst, "/vsrc/status")
    assert [s.status[0].message for _, s, _ in status] == ["ok"] * 3
    assert all(s.status[0].level == 0 and s.status[0].name == "vsrc" for _, s, _ in status)
    # other topics and the inputs are copied unchanged, byte for byte
    for topic in ("/chatter", "/odom", "/scan", "/joy"):
        a = sorted((t, raw) for t, _, raw in read_topic(src, topic))
        b = sorted((t, raw) for t, _, raw in read_topic(dst, topic))
        assert a == b
    # the output keeps the input's storage format
    assert (dst / f"out.{'mcap' if storage == 'mcap' else 'db3'}").is_file()


def test_storage_option_and_a_bare_mcap_file_as_input(tmp_path):
    """--storage picks the output format; IN may be the .mcap file itself."""
    msgs, expected = scenario()
    write_bag(tmp_path / "in", msgs, "mcap")
    filter_bag(tmp_path / "in" / "in.mcap", tmp_path / "out", storage="sqlite3",
               scan_pose=SCAN_POSE)  # fmt: skip
    assert (tmp_path / "out" / "out.db3").is_file()
    twists = read_topic(tmp_path / "out", "/cmd_vel_safe")
    for (_, tw, _), e in zip(twists, expected, strict=True):
        np.testing.assert_allclose((tw.linear.x, tw.linear.y), e, atol=1e-9)


def test_bag_without_scan_runs_with_no_obstacles_and_warns(tmp_path):
    r = (0.0, 0.0, -1.2)
    msgs = [
        ("/odom", "nav_msgs/msg/Odometry", 0, odom(0, *r, 0.5, 0.0)),
        ("/joy", "sensor_msgs/msg/Joy", NS // 10, joy(NS // 10, 0.5, 0.5)),
    ]
    write_bag(tmp_path / "in", msgs, "mcap")
    summary = filter_bag(tmp_path / "in", tmp_path / "out")
    assert any("no topic /scan" in w for w in summary.warnings)
    ((_, tw, _),) = read_topic(tmp_path / "out", "/cmd_vel_safe")
    ex = expected_twist((0.5, 0.5), r, (0.5, 0.0), np.zeros((0, 2)))
    np.testing.assert_allclose((tw.linear.x, tw.linear.y), ex, atol=1e-9)


def test_stale_odometry_and_scan_give_zero_and_a_stale_status(tmp_path):
    """Joy 0.6 s after the last odometry → zero, STALE (3); before any scan → zero too."""
    msgs = [
        ("/odom", "nav_msgs/msg/Odometry", 0, odom(0, 0, 0, 0, 0, 0)),
        ("/scan", "sensor_msgs/msg/LaserScan", 0, laser(0, RANGES)),
        ("/joy", "sensor_msgs/msg/Joy", int(0.6 * NS), joy(0, 0.0, 1.0)),
        ("/odom", "nav_msgs/msg/Odometry", int(0.7 * NS), odom(0, 0, 0, 0, 0, 0)),
        ("/joy", "sensor_msgs/msg/Joy", int(0.8 * NS), joy(0, 0.0, 1.0)),  # scan 0.8 s old
    ]
    write_bag(tmp_path / "in", msgs, "sqlite3")
    filter_bag(tmp_path / "in", tmp_path / "out")
    twists = read_topic(tmp_path / "out", "/cmd_vel_safe")
    assert all((tw.linear.x, tw.linear.y) == (0.0, 0.0) for _, tw, _ in twists)
    st = [s.status[0] for _, s, _ in read_topic(tmp_path / "out", "/vsrc/status")]
    assert st[0].message.startswith("stale-data: odometry 0.600 s old") and st[0].level == 3
    assert st[1].message == "stale-data" and st[1].level == 3


def test_joy_with_too_few_axes_is_an_invalid_input_status(tmp_path):
    msgs = [
        ("/odom", "nav_msgs/msg/Odometry", 0, odom(0, 0, 0, 0, 0, 0)),
        ("/joy", "sensor_msgs/msg/Joy", 1, T["sensor_msgs/msg/Joy"](
            header=header(1), axes=np.array([0.5], np.float32), buttons=np.zeros(0, np.int32))),
    ]  # fmt: skip
    write_bag(tmp_path / "in", msgs, "sqlite3")
    filter_bag(tmp_path / "in", tmp_path / "out", scan="/none")
    ((_, tw, _),) = read_topic(tmp_path / "out", "/cmd_vel_safe")
    ((_, st, _),) = read_topic(tmp_path / "out", "/vsrc/status")
    assert (tw.linear.x, tw.linear.y) == (0.0, 0.0)
    assert st.status[0].message == "invalid-input: Joy has 1 axes; --joy-axes 1,0 needs axis 1"
    assert st.status[0].level == 2


def test_errors_are_one_line_and_name_the_problem(tmp_path):
    msgs = [
        ("/odom", "std_msgs/msg/String", 0, string(0, "x")),
        ("/joy", "sensor_msgs/msg/Joy", 1, joy(0, 0, 0)),
    ]
    write_bag(tmp_path / "in", msgs, "sqlite3")
    with pytest.raises(BagError, match="topic /odom .* is std_msgs/msg/String, not nav_msgs"):
        filter_bag(tmp_path / "in", tmp_path / "out")
    with pytest.raises(BagError, match="no topic /j .*--joy.*the bag has: /joy, /odom"):
        filter_bag(tmp_path / "in", tmp_path / "out", joy="/j")
    runner = CliRunner()
    res = runner.invoke(
        main, ["bag", "filter", str(tmp_path / "nope"), "--out", str(tmp_path / "o")]
    )
    assert res.exit_code == 1 and "no such bag" in res.output and "Traceback" not in res.output
    res = runner.invoke(
        main, ["bag", "filter", str(tmp_path / "in"), "--out", str(tmp_path / "in")]
    )
    assert "already exists" in res.output
    res = runner.invoke(main, ["bag", "filter", str(tmp_path / "in"), "--out", str(tmp_path / "o"),
                               "--S-c", "nan"])  # fmt: skip
    assert res.exit_code == 2 and "--S-c" in res.output


def test_cli_filter_then_plot(tmp_path):
    msgs, _ = scenario()
    write_bag(tmp_path / "in", msgs, "mcap")
    runner = CliRunner()
    res = runner.invoke(main, ["bag", "filter", str(tmp_path / "in"), "--out",
                               str(tmp_path / "out"), "--scan-pose", "0.3,-0.1,0.4"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "3 Joy messages filtered" in res.output
    path_df, status_df = read_filtered(tmp_path / "out")
    assert len(path_df) == 2 and len(status_df) == 3
    res = runner.invoke(
        main, ["bag", "plot", str(tmp_path / "out"), "--out", str(tmp_path / "p.png")]
    )
    assert res.exit_code == 0, res.output
    assert (tmp_path / "p.png").stat().st_size > 10_000
    res = runner.invoke(
        main, ["bag", "plot", str(tmp_path / "in"), "--out", str(tmp_path / "q.png")]
    )
    assert res.exit_code == 1 and "vsrc bag filter" in res.output


def test_custom_message_types_are_copied_from_a_bare_mcap(tmp_path):
    """A type outside the standard store, in a bare .mcap (no RIHS01 hash stored), is
    copied byte for byte using the bag's own definition."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg("float64 a\nstring b\n", "my_pkg/msg/Thing"))
    msgs, _ = scenario()
    with Writer(tmp_path / "in", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for topic, msgtype, t, msg in msgs:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=TS)
            w.write(conns[topic], t, TS.serialize_cdr(msg, msgtype))
        c = w.add_connection("/thing", "my_pkg/msg/Thing", typestore=store)
        thing = store.types["my_pkg/msg/Thing"](a=1.5, b="x")
        w.write(c, 5, store.serialize_cdr(thing, "my_pkg/msg/Thing"))
    filter_bag(tmp_path / "in" / "in.mcap", tmp_path / "out")
    with Reader(tmp_path / "out") as r:
        conns = [c for c in r.connections if c.topic == "/thing"]
        ((_, t, raw),) = list(r.messages(conns))
    assert t == 5 and store.deserialize_cdr(raw, "my_pkg/msg/Thing").a == 1.5


def test_the_filters_vehicle_options_shape_the_twists(tmp_path):
    """controller_options (vsrc bag filter --shaper): the first Twist is accel·dt long, the
    next ones grow by at most accel·(bag time between Joy messages)."""
    from vsrc import Shaper

    msgs, expected = scenario()
    src, dst = tmp_path / "in", tmp_path / "out"
    write_bag(src, msgs, "mcap")
    filter_bag(src, dst, scan_pose=SCAN_POSE, controller_options={"shaper": Shaper(2.0)})
    twists = read_topic(dst, "/cmd_vel_safe")
    speeds = [math.hypot(tw.linear.x, tw.linear.y) for _, tw, _ in twists]
    assert abs(speeds[0] - 0.02) < 1e-9
    assert speeds[1] - speeds[0] <= 2.0 * 0.12 + 1e-9 and speeds[2] - speeds[1] <= 2.0 * 0.08 + 1e-9
    assert max(math.hypot(*e) for e in expected) > speeds[-1]  # the shaper held them back
