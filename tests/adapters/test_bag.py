"""vsrc.adapters.bag: every filtered Twist equals vsrc.command on inputs transformed by
hand (rotated robot, offset scanner, NaN/inf/out-of-range returns, out-of-order
writes, no scan topic), in both storage formats; other topics are copied unchanged."""

from __future__ import annotations

import math
import re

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
        if r == -math.inf:  # REP-117: too close to measure: an obstacle at range_min
            r = 0.1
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


# --- issue 26: an attack on `vsrc bag` ------------------------------------------------------


def refused_scan_bag(path, bad, good_first=False):
    """Odometry every 0.1 s moving at 2 m/s toward a return 1 m ahead; LaserScans at 0, 0.1,
    … 0.7 s with the valid window ``bad`` = (range_min, range_max) (the first one good if
    ``good_first``); a full-forward Joy at 0.05, 0.25 and 0.75 s."""
    msgs = []
    for k in range(8):
        t = k * NS // 10
        msgs.append(("/odom", "nav_msgs/msg/Odometry", t, odom(0, 0.0, 0.0, 0.0, 2.0, 0.0)))
        sc = laser(0, [1.0] * 9)
        if not (good_first and k == 0):
            sc.range_min, sc.range_max = bad
        msgs.append(("/scan", "sensor_msgs/msg/LaserScan", t, sc))
    for t in (0.05, 0.25, 0.75):
        msgs.append(("/joy", "sensor_msgs/msg/Joy", int(t * NS), joy(0, 0.0, 1.0)))
    write_bag(path, msgs, "mcap")


@pytest.mark.parametrize(
    "bad", [(math.nan, 5.0), (0.1, math.nan), (6.0, 5.0), (0.1, math.inf), (-1.0, 5.0)]
)
def test_a_scan_whose_valid_window_is_not_numbers_is_refused_not_free_space(tmp_path, bad):
    """NaN range_min or range_max, range_min > range_max (…): every such scan is refused and
    counted; with no usable scan the law's data is stale, so each twist is zero with a
    status saying why, never the 5 m/s of "no returns"."""
    refused_scan_bag(tmp_path / "in", bad)
    summary = filter_bag(tmp_path / "in", tmp_path / "out")
    twists = read_topic(tmp_path / "out", "/cmd_vel_safe")
    assert [(tw.linear.x, tw.linear.y) for _, tw, _ in twists] == [(0.0, 0.0)] * 3
    for _, st, _ in read_topic(tmp_path / "out", "/vsrc/status"):
        assert st.status[0].level == 3
        assert st.status[0].message.startswith("stale-data: the latest scan was refused (range_")
    assert summary.n_refused_scans == 8 and summary.statuses == {"stale-data": 3}
    (warning,) = summary.warnings
    assert "8 of 8 LaserScan messages on /scan refused as unusable (the first at 0.000 s" in warning


def test_a_refused_scan_leaves_the_last_usable_one_until_it_is_stale(tmp_path):
    """A good scan at 0 s, then refused ones: the Joy at 0.25 s is filtered with the good
    scan's returns (slowed, ok); the one at 0.75 s, 0.75 s after it, is stale (zero)."""
    refused_scan_bag(tmp_path / "in", (math.nan, math.nan), good_first=True)
    summary = filter_bag(tmp_path / "in", tmp_path / "out")
    twists = [tw for _, tw, _ in read_topic(tmp_path / "out", "/cmd_vel_safe")]
    points = hand_points([1.0] * 9, (0.0, 0.0, 0.0), scan_pose=(0.0, 0.0, 0.0))
    ex = expected_twist((0.0, 1.0), (0.0, 0.0, 0.0), (2.0, 0.0), points)
    np.testing.assert_allclose((twists[1].linear.x, twists[1].linear.y), ex, atol=1e-9)
    assert 0 < math.hypot(*ex) < 4.0  # slowed by the returns, not the 5 m/s of free space
    assert (twists[2].linear.x, twists[2].linear.y) == (0.0, 0.0)
    st = [s.status[0].message for _, s, _ in read_topic(tmp_path / "out", "/vsrc/status")]
    assert st[1] == "ok"
    assert st[2] == (
        "stale-data: the latest scan was refused (range_min must be a finite number >= 0 "
        "[m], got nan)"
    )
    assert summary.n_refused_scans == 7
    res = CliRunner().invoke(main, ["bag", "filter", str(tmp_path / "in"), "--out",
                                    str(tmp_path / "out2")])  # fmt: skip
    assert res.exit_code == 0
    assert "7 of 8 LaserScan messages on /scan refused" in res.output
    assert "status: ok 2, stale-data 1" in res.output


def _enospc(*args, **kwargs):
    import errno

    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
@pytest.mark.parametrize("where", ["write", "close"])
def test_a_full_disk_is_one_line_and_leaves_no_output(tmp_path, monkeypatch, storage, where):
    """The disk fills while messages are written, or inside the writer's close() after
    2 MiB of output: one line naming --out and the error, exit 1, and nothing left beside
    the input (the bag is written in a temporary directory renamed at the end)."""
    import sqlite3

    import rosbags.rosbag2 as rb
    from rosbags.rosbag2.storage_mcap import McapWriter
    from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

    msgs, _ = scenario()
    write_bag(tmp_path / "in", msgs, storage)
    if where == "write":
        calls = []
        original = rb.Writer.write

        def write(self, *args):
            calls.append(1)
            return _enospc() if len(calls) > 5 else original(self, *args)

        monkeypatch.setattr(rb.Writer, "write", write)
    elif storage == "mcap":

        def close(self, *args):
            self.bio.write(b"\0" * 2**21)  # what had been written when the disk filled
            _enospc()

        monkeypatch.setattr(McapWriter, "close", close)
    else:

        def close(self, *args):
            raise sqlite3.OperationalError("database or disk is full")

        monkeypatch.setattr(Sqlite3Writer, "close", close)
    out = tmp_path / "runs" / "out"
    res = CliRunner().invoke(main, ["bag", "filter", str(tmp_path / "in"), "--out", str(out)])
    assert res.exit_code == 1 and not isinstance(res.exception, OSError | sqlite3.Error)
    reason = "database or disk is full" if (storage, where) == ("sqlite3", "close") else (
        "[Errno 28] No space left on device")  # fmt: skip
    assert res.output == f"Error: {out}: cannot write the output bag: {reason} (nothing written)\n"
    assert not out.exists() and list((tmp_path / "runs").iterdir()) == []


def damaged_copies(bag, tmp_path, rng):
    """Copies of the bag directory ``bag``, each with one file (the storage file, or
    metadata.yaml) cut at an offset or with one byte changed, at offsets drawn by ``rng``."""
    import shutil

    out = []
    for f, n_cut, n_flip in (
        (next(p for p in bag.iterdir() if p.suffix in (".mcap", ".db3")), 12, 20),
        (bag / "metadata.yaml", 3, 5),
    ):
        data = f.read_bytes()
        for kind, n in (("cut", n_cut), ("flip", n_flip)):
            for offset in sorted(rng.sample(range(len(data)), n)):
                damaged = bytearray(data)
                if kind == "cut":
                    del damaged[offset:]
                else:
                    damaged[offset] ^= rng.randrange(1, 256)
                case = tmp_path / f"{f.name}-{kind}-{offset}"
                shutil.copytree(bag, case)
                (case / f.name).write_bytes(bytes(damaged))
                out.append((case, kind))
    return out


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_damaged_bag_is_one_line_naming_it_never_a_traceback(tmp_path, monkeypatch, storage):
    """A filtered bag cut at 15 offsets or with one byte changed at 25 (seeded) in its
    storage file or metadata.yaml, given to `bag filter` and `bag plot`: each run either
    works (a changed byte that leaves a valid bag) or is one line naming the bag, exit 1;
    never a traceback; a cut bag never passes; no temporary output is left."""
    import random

    import matplotlib.pyplot as plt

    import vsrc.adapters.bag as bag_module

    # the plot's data is checked in full; drawing it is tested apart (fast here)
    monkeypatch.setattr(bag_module, "plot_filtered", lambda *a, **k: plt.figure(figsize=(1, 1)))
    msgs, _ = scenario()
    write_bag(tmp_path / "in", msgs, storage)
    filter_bag(tmp_path / "in", tmp_path / "filtered")
    runner = CliRunner()
    outcomes = {"filter": [], "plot": []}
    cases = damaged_copies(tmp_path / "filtered", tmp_path / "cases", random.Random(26))
    for i, (case, kind) in enumerate(cases):
        for name, args in (
            ("filter", ["--out", str(tmp_path / f"out{i}"), "--cmd-vel", "/c", "--status-topic",
                        "/s"]),
            ("plot", ["--out", str(tmp_path / f"plot{i}.png")]),
        ):  # fmt: skip
            res = runner.invoke(main, ["bag", name, str(case), *args])
            assert res.exception is None or isinstance(res.exception, SystemExit), (
                case, name, repr(res.exception))  # fmt: skip
            assert res.exit_code in (0, 1) and "Traceback" not in res.output, res.output
            if res.exit_code == 1:
                assert res.output.startswith(f"Error: {case}: "), res.output
                assert res.output.count("\n") == 1, res.output
            assert not (kind == "cut" and res.exit_code == 0), (case, name, res.output)
            outcomes[name].append(res.exit_code)
        plt.close("all")
    for codes in outcomes.values():
        assert codes.count(1) >= 15 + 5  # every cut; some changed bytes are caught too
    assert not list(tmp_path.glob(".*.tmp"))


def test_bag_times_at_or_after_2_31_s_are_refused_in_one_line(tmp_path):
    """rosbag2 bag times are int64 ns, but the status's header.stamp has an int32 sec: a
    Joy at or after 2^31 s (2038) is refused in one line; one just before works, stamped
    to the ns; a bag time past int64 (MCAP's uint64) is refused too."""
    MAX_STAMP_NS = 2**31 * NS  # vsrc.adapters.bag.MAX_STAMP_NS
    for name, t0 in (("before", MAX_STAMP_NS - 2 * NS), ("after", MAX_STAMP_NS)):
        msgs = [
            ("/odom", "nav_msgs/msg/Odometry", t0, odom(0, 0.0, 0.0, 0.0, 0.0, 0.0)),
            ("/scan", "sensor_msgs/msg/LaserScan", t0, laser(0, RANGES)),
            ("/joy", "sensor_msgs/msg/Joy", t0 + NS // 10 + 7, joy(0, 0.0, 1.0)),
        ]
        write_bag(tmp_path / name, msgs, "mcap")
    summary = filter_bag(tmp_path / "before", tmp_path / "out")
    assert summary.statuses == {"ok": 1}
    ((t, st, _),) = read_topic(tmp_path / "out", "/vsrc/status")
    stamp = st.header.stamp
    assert t == stamp.sec * NS + stamp.nanosec == MAX_STAMP_NS - 2 * NS + NS // 10 + 7
    res = CliRunner().invoke(main, ["bag", "filter", str(tmp_path / "after"), "--out",
                                    str(tmp_path / "out2")])  # fmt: skip
    assert res.exit_code == 1 and res.output == (
        f"Error: {tmp_path / 'after'}: a Joy message on /joy is at bag time 2147483648.100 s, "
        "at or after 2^31 s (2038-01-19): the status's header.stamp "
        "(builtin_interfaces/msg/Time, int32 sec) cannot hold it\n"
    )
    assert not (tmp_path / "out2").exists()
    msgs = [("/odom", "nav_msgs/msg/Odometry", 0, odom(0, 0.0, 0.0, 0.0, 0.0, 0.0)),
            ("/joy", "sensor_msgs/msg/Joy", 1, joy(0, 0.0, 1.0)),
            ("/chatter", "std_msgs/msg/String", 2**63 + 5, string(0, "late"))]  # fmt: skip
    write_bag(tmp_path / "huge", msgs, "mcap")
    with pytest.raises(BagError, match=r"/chatter has bag time 9223372036854775813 ns, outside"):
        filter_bag(tmp_path / "huge", tmp_path / "out3")


def test_outputs_must_not_mix_with_the_inputs(tmp_path):
    """--cmd-vel equal to --status-topic, an output topic equal to an input topic (even a
    --scan the bag lacks), an --out inside the input directory: usage errors (exit 2) in
    one line, before anything is written; the library raises the same BagError."""
    msgs, _ = scenario()
    write_bag(tmp_path / "in", msgs, "sqlite3")
    src, out = str(tmp_path / "in"), str(tmp_path / "out")
    runner = CliRunner()
    other = ": choose an output topic the inputs do not use"
    for args, message in (
        (["--cmd-vel", "/both", "--status-topic", "/both"],
         "--cmd-vel and --status-topic are both /both: the Twist and the status need two topics"),
        (["--cmd-vel", "/odom"], "--cmd-vel /odom is also the input topic --odom" + other),
        (["--status-topic", "/joy"], "--status-topic /joy is also the input topic --joy" + other),
        (["--scan", "/lidar", "--cmd-vel", "/lidar"],
         "--cmd-vel /lidar is also the input topic --scan" + other),
    ):  # fmt: skip
        res = runner.invoke(main, ["bag", "filter", src, "--out", out, *args])
        assert res.exit_code == 2 and res.output.endswith(f"\nError: {message}\n"), res.output
    inside = tmp_path / "in" / "filtered"
    res = runner.invoke(main, ["bag", "filter", src, "--out", str(inside)])
    assert res.exit_code == 2 and res.output.endswith(
        f"Error: {inside}: inside the input bag {src}; choose an --out outside the input "
        "directory\n"
    )
    res = runner.invoke(main, ["bag", "filter", f"{src}/in.db3", "--out", str(inside)])
    assert res.exit_code == 2 and "inside the input bag" in res.output  # IN its storage file
    assert sorted(p.name for p in (tmp_path / "in").iterdir()) == ["in.db3", "metadata.yaml"]
    assert not (tmp_path / "out").exists()
    with pytest.raises(BagError, match="are both /x"):
        filter_bag(src, out, cmd_vel="/x", status_topic="/x")
    with pytest.raises(BagError, match="inside the input bag"):
        filter_bag(src, tmp_path / "in" / "a" / "b")


def status_bag(path, values, storage="mcap"):
    """A bag with one Odometry and one vsrc DiagnosticStatus holding ``values``."""
    KV = T["diagnostic_msgs/msg/KeyValue"]
    status = T["diagnostic_msgs/msg/DiagnosticStatus"](
        level=0, name="vsrc", message="ok", hardware_id="",
        values=[KV(key=k, value=v) for k, v in values.items()],
    )  # fmt: skip
    diag = T["diagnostic_msgs/msg/DiagnosticArray"](header=header(0), status=[status])
    write_bag(path, [("/odom", "nav_msgs/msg/Odometry", 0, odom(0, 0.0, 0.0, 0.0, 0.0, 0.0)),
                     ("/vsrc/status", "diagnostic_msgs/msg/DiagnosticArray", 1, diag)],
              storage)  # fmt: skip


FULL_STATUS = {"method": "R3", "stick_x": "1.0", "stick_y": "0.0", "operator_speed": "5.0",
               "cmd_x": "1.0", "cmd_y": "0.0", "scale_x": "0.2", "scale_y": "1.0",
               "risk": "0.8"}  # fmt: skip


def test_bag_plot_errors_are_one_line(tmp_path):
    """The tracebacks `bag plot` gave, each now one line (exit 1; 2 for a usage error):
    a status value that is not a number, a status without the values, a filtered bag
    with no status, an unwritable --out, a bad suffix; and the "run `vsrc bag filter`
    first" hint only when the status topic is missing. (A damaged message or sqlite
    file: test_a_damaged_bag_is_one_line_naming_it_never_a_traceback.)"""
    runner = CliRunner()

    def plot(bag, out="p.png", *args):
        res = runner.invoke(main, ["bag", "plot", str(bag), "--out", str(tmp_path / out), *args])
        assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
        return res

    status_bag(tmp_path / "text", {**FULL_STATUS, "cmd_x": "fast"})
    res = plot(tmp_path / "text")
    assert res.exit_code == 1 and res.output == (
        f"Error: {tmp_path / 'text'}: the vsrc status on /vsrc/status at 1 ns has cmd_x = "
        "'fast', not a number\n"
    )
    status_bag(tmp_path / "few", {"method": "R3", "cmd_x": "1"})
    res = plot(tmp_path / "few")
    assert res.exit_code == 1 and res.output.endswith(
        "has no stick_x, stick_y, operator_speed, cmd_y, scale_x, scale_y, risk (not written "
        "by `vsrc bag filter`?)\n"
    )
    with Writer(tmp_path / "none", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=TS)
        w.add_connection("/vsrc/status", "diagnostic_msgs/msg/DiagnosticArray", typestore=TS)
    res = plot(tmp_path / "none")
    assert res.exit_code == 1 and res.output == (
        f"Error: {tmp_path / 'none'}: no vsrc status on /vsrc/status: nothing to plot (the bag "
        "has no Joy message `vsrc bag filter` filtered)\n"
    )
    status_bag(tmp_path / "good", FULL_STATUS)
    (tmp_path / "file").write_text("")
    res = plot(tmp_path / "good", "file/p.png")
    assert res.exit_code == 1 and res.output.count("\n") == 1
    assert res.output.startswith(f"Error: cannot write {tmp_path}/file/p.png: ")
    res = plot(tmp_path / "good", "p.xyz")
    assert res.exit_code == 2 and "cannot tell the image format" in res.output
    res = plot(tmp_path / "good", "p.png", "--odom", "/nope")
    assert res.exit_code == 1 and "vsrc bag filter" not in res.output
    res = plot(tmp_path / "good", "p.png", "--status-topic", "/nope")
    assert res.exit_code == 1 and res.output.endswith("; run `vsrc bag filter` first\n")


def test_plot_draws_non_finite_values_as_gaps(tmp_path):
    """inf and NaN in a status (`vsrc bag plot` on a bag from elsewhere) are not drawn and
    do not set the axes' limits (an inf limit was a traceback)."""
    status_bag(tmp_path / "inf", {**FULL_STATUS, "cmd_x": "inf", "operator_speed": "nan"})
    res = CliRunner().invoke(main, ["bag", "plot", str(tmp_path / "inf"), "--out",
                                    str(tmp_path / "p.png")])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert (tmp_path / "p.png").stat().st_size > 10_000


def test_minus_inf_is_an_obstacle_at_range_min_and_an_all_nan_scan_is_refused(tmp_path):
    """REP-117: -inf is an object too close to measure (never free space), NaN an
    invalid measurement; a scan of nothing but NaN says nothing, and is refused."""
    from vsrc.adapters.bag import scan_points

    pts = scan_points([float("-inf"), float("inf"), float("nan")], 0.0, 0.5, 0.2, 5.0,
                      (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # fmt: skip
    np.testing.assert_allclose(pts, [[0.2, 0.0]])
    msgs = []
    for k in range(4):
        t = k * NS // 10
        msgs.append(("/odom", "nav_msgs/msg/Odometry", t, odom(0, 0.0, 0.0, 0.0, 2.0, 0.0)))
        msgs.append(("/scan", "sensor_msgs/msg/LaserScan", t, laser(0, [float("nan")] * 9)))
    msgs.append(("/joy", "sensor_msgs/msg/Joy", int(0.35 * NS), joy(0, 0.0, 1.0)))
    write_bag(tmp_path / "in", msgs, "mcap")
    summary = filter_bag(tmp_path / "in", tmp_path / "out")
    (twist,) = read_topic(tmp_path / "out", "/cmd_vel_safe")
    assert (twist[1].linear.x, twist[1].linear.y) == (0.0, 0.0)
    assert summary.n_refused_scans == 4 and summary.statuses == {"stale-data": 1}
    (st,) = read_topic(tmp_path / "out", "/vsrc/status")
    assert "every range is NaN" in st[1].status[0].message


# --- in 3D: a bag with a PointCloud2 ---------------------------------------------------------


def cloud_msg(t, points, *, kind="<f4", extra=0, rows=1, row_pad=0, order="xyz", fields=None):
    """A PointCloud2 of ``points`` (sensor frame): x, y, z in ``kind`` (``<f4``, ``>f8``, …)
    at offsets in the order ``order`` after ``extra`` bytes of another field, ``rows`` rows
    of ``row_pad`` bytes of padding each."""
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    size = np.dtype(kind).itemsize
    step = extra + 3 * size + 4  # and 4 bytes of padding after the coordinates
    offsets = {n: extra + size * order.index(n) for n in "xyz"}
    width = len(pts) // rows
    row = np.zeros((rows, width * step + row_pad), np.uint8)
    for k, p in enumerate(pts):
        r, c = divmod(k, width)
        for i, n in enumerate("xyz"):
            o = c * step + offsets[n]
            row[r, o : o + size] = np.frombuffer(np.array(p[i], kind).tobytes(), np.uint8)
    F = T["sensor_msgs/msg/PointField"]
    dt = {4: 7, 8: 8}[size]
    if fields is None:
        fields = [F(name=n, offset=offsets[n], datatype=dt, count=1) for n in order]
        if extra:
            fields.insert(0, F(name="intensity", offset=0, datatype=7, count=1))
    return T["sensor_msgs/msg/PointCloud2"](
        header=header(t), height=rows, width=width, fields=fields,
        is_bigendian=kind.startswith(">"), point_step=step, row_step=width * step + row_pad,
        data=row.reshape(-1), is_dense=False,
    )  # fmt: skip


def quaternion(roll, pitch, yaw):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return T["geometry_msgs/msg/Quaternion"](
        x=sr * cp * cy - cr * sp * sy, y=cr * sp * cy + sr * cp * sy,
        z=cr * cp * sy - sr * sp * cy, w=cr * cp * cy + sr * sp * sy,
    )  # fmt: skip


def elementary(roll, pitch, yaw):
    """Rz(yaw)·Ry(pitch)·Rx(roll) from the three elementary rotations."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))  # fmt: skip
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def odom3(t, p, rpy, v_body):
    msg = odom(t, p[0], p[1], 0.0, v_body[0], v_body[1])
    msg.pose.pose.position.z = p[2]
    msg.pose.pose.orientation = quaternion(*rpy)
    msg.twist.twist.linear.z = v_body[2]
    return msg


def joy3(t, axes):
    return T["sensor_msgs/msg/Joy"](header=header(t), axes=np.array(axes, np.float32),
                                    buttons=np.zeros(2, np.int32))  # fmt: skip


CLOUD = [[1.2, 0.1, 0.3], [np.nan, 0.0, 0.0], [0.8, -0.4, -0.2], [2.0, 0.5, 1.0], [0.6, 0.0, 0.0],
         [1.0, np.inf, 0.0]]  # fmt: skip


@pytest.mark.parametrize(
    "layout",
    [
        dict(),
        dict(kind="<f8", extra=4),
        dict(kind=">f4", order="zxy"),
        dict(rows=2, row_pad=8, kind=">f8", extra=2),
    ],  # fmt: skip
)
def test_a_cloud_is_read_in_any_layout_and_its_nan_points_skipped(layout):
    from vsrc.adapters.bag import cloud_xyz

    pts = np.array(CLOUD, np.float64)
    want = pts[np.isfinite(pts).all(axis=1)]
    if layout.get("kind", "<f4")[-1] == "4":
        want = want.astype(np.float32).astype(np.float64)
    np.testing.assert_array_equal(cloud_xyz(cloud_msg(0, CLOUD, **layout)), want)


def test_a_cloud_that_cannot_say_where_its_points_are_is_refused_in_one_line():
    from vsrc.adapters.bag import cloud_xyz

    F = T["sensor_msgs/msg/PointField"]

    def fields(**change):
        out = [F(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyz")]
        return [F(name=f.name, **{**dict(offset=f.offset, datatype=f.datatype, count=1),
                                   **change.get(f.name, {})}) for f in out]  # fmt: skip

    good = cloud_msg(0, [[1.0, 0.0, 0.0]] * 4)
    cases = [
        (dict(fields=fields()[:2]), "no field z (it has: x, y)"),
        (dict(fields=fields(z=dict(datatype=3))), "the field z is INT16 (datatype 3), not FLOAT32"),
        (dict(fields=fields(y=dict(offset=14))), "the field y (offset 14, 4 bytes) does not fit"),
        (dict(fields=[*fields(), F(name="x", offset=0, datatype=7, count=1)]), "appears twice"),
        (dict(fields=fields(x=dict(count=0))), "the field x has count 0"),
        (dict(row_step=8), "row_step 8 is less than width 4"),
        (dict(data=good.data[:-1]), "data holds 63 bytes, not row_step × height = 64 × 1"),
        (dict(width=0, row_step=0, data=good.data[:0]), "no finite point (empty"),
    ]
    for change, text in cases:
        bad = T["sensor_msgs/msg/PointCloud2"](**{**{k: getattr(good, k) for k in (
            "header", "height", "width", "fields", "is_bigendian", "point_step", "row_step",
            "data", "is_dense")}, **change})  # fmt: skip
        with pytest.raises(ValueError, match=re.escape(text)):
            cloud_xyz(bad)
    with pytest.raises(ValueError, match="every point NaN"):
        cloud_xyz(cloud_msg(0, [[np.nan, 0.0, 0.0]] * 3))


ROBOT3 = ((1.0, 2.0, 1.5), (0.05, -0.1, 0.7), (1.0, -0.3, 0.2))  # position, rpy, body twist
POINTS_POSE = (0.2, 0.0, 0.1, 0.0, 0.2, 0.3)


def hand_points3(cloud, robot=ROBOT3, pose=POINTS_POSE):
    """Each finite point placed by hand: sensor → body (its pose) → odom (the full attitude)."""
    (p, rpy, _) = robot
    pts = np.array(cloud, np.float32).astype(np.float64)
    pts = pts[np.isfinite(pts).all(axis=1)]
    body = pts @ elementary(*pose[3:]).T + pose[:3]
    return body @ elementary(*rpy).T + p


def expected_twist3(axes3, robot=ROBOT3, points=None, method="R3"):
    """vsrc.command in 3D in odom: the stick (forward, left, up) turned by the yaw only, the
    velocity by the full attitude; the command turned back by the yaw, z as it is."""
    p, rpy, vb = robot
    yaw = rpy[2]
    c, s = math.cos(yaw), math.sin(yaw)
    bx, by, bz = (float(np.float32(a)) for a in axes3)
    stick = (bx * c - by * s, bx * s + by * c, bz)
    vel = elementary(*rpy) @ np.array(vb)
    v = command(method, stick, p, vel, points, Params())
    return v[0] * c + v[1] * s, -v[0] * s + v[1] * c, v[2]


def test_rotation_of_and_rpy_matrix_are_the_elementary_rotations():
    from vsrc.adapters.bag import rotation_of, rpy_matrix, yaw_of

    for rpy in ((0.0, 0.0, 0.0), (0.05, -0.1, 0.7), (-1.5708, 0.0, -1.5708), (0.3, 1.2, -2.9)):
        np.testing.assert_allclose(rotation_of(quaternion(*rpy)), elementary(*rpy), atol=1e-12)
        np.testing.assert_allclose(rpy_matrix(*rpy), elementary(*rpy), atol=1e-12)
        assert yaw_of(quaternion(*rpy)) == pytest.approx(rpy[2])
    zero = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=0.0)
    assert (rotation_of(zero) == np.eye(3)).all()  # read as yaw 0, as yaw_of reads it


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_in_3d_every_twist_equals_the_3d_law_on_hand_transformed_inputs(tmp_path, storage):
    """A bag with /points: the law runs in 3D. A tilted robot (roll 0.05, pitch −0.1, yaw
    0.7 rad) at z 1.5 with a body twist that has a z; a sensor pitched and turned on the
    body; Joy axes (forward, left, up) = (1, 0, 2). Each Twist (linear.x, y in the heading
    frame, linear.z) equals vsrc.command in 3D on the inputs transformed by hand; the
    status carries stick_z and cmd_z."""
    p, rpy, vb = ROBOT3
    msgs = [
        ("/odom", "nav_msgs/msg/Odometry", 0, odom3(0, p, rpy, vb)),
        ("/points", "sensor_msgs/msg/PointCloud2", int(0.05 * NS), cloud_msg(0, CLOUD)),
        ("/joy", "sensor_msgs/msg/Joy", int(0.10 * NS), joy3(0, [0.3, 0.8, 0.5])),
        ("/joy", "sensor_msgs/msg/Joy", int(0.20 * NS), joy3(0, [-0.2, 0.4, -0.6])),
    ]
    write_bag(tmp_path / "in", msgs, storage)
    summary = filter_bag(tmp_path / "in", tmp_path / "out", joy_axes=(1, 0, 2),
                         points_pose=POINTS_POSE)  # fmt: skip
    assert summary.dims == 3 and summary.statuses == {"ok": 2} and summary.warnings == []
    pts = hand_points3(CLOUD)
    want = [expected_twist3((0.8, 0.3, 0.5), points=pts), expected_twist3((0.4, -0.2, -0.6),
                                                                           points=pts)]  # fmt: skip
    twists = read_topic(tmp_path / "out", "/cmd_vel_safe")
    for (_, tw, _), ex in zip(twists, want, strict=True):
        np.testing.assert_allclose((tw.linear.x, tw.linear.y, tw.linear.z), ex, atol=1e-9)
        assert (tw.angular.x, tw.angular.y, tw.angular.z) == (0, 0, 0)
    free = expected_twist3((0.8, 0.3, 0.5), points=np.zeros((0, 3)))
    assert np.linalg.norm(want[0]) < np.linalg.norm(free) - 0.1  # the cloud slowed it
    assert abs(want[0][2]) > 0.1  # a real climb
    _, status = read_filtered(tmp_path / "out")
    assert status["cmd_z"].tolist() == pytest.approx([w[2] for w in want], abs=1e-9)
    assert status["stick_z"].tolist() == pytest.approx([0.5, -0.6])
    first = status.loc[0, ["cmd_x", "cmd_y", "cmd_z"]]
    assert status["speed"].iloc[0] == pytest.approx(math.hypot(*first))


def test_in_3d_a_scan_is_a_ring_at_the_robots_height_and_both_must_be_fresh(tmp_path):
    """With /scan and /points the law sees both: the scan's returns at the robot's z; the
    data is as old as the older of them (a scan 0.6 s old: stale, zero)."""
    p, rpy, vb = (0.0, 0.0, 1.2), (0.0, 0.0, -1.2), (0.5, 0.0, 0.0)
    cloud = [[0.0, 0.0, 0.9], [1.5, 0.2, 0.0]]
    msgs = [
        ("/odom", "nav_msgs/msg/Odometry", 0, odom3(0, p, rpy, vb)),
        ("/scan", "sensor_msgs/msg/LaserScan", 0, laser(0, RANGES)),
        ("/points", "sensor_msgs/msg/PointCloud2", 0, cloud_msg(0, cloud)),
        ("/joy", "sensor_msgs/msg/Joy", int(0.1 * NS), joy3(0, [0.3, 0.8, 0.5])),
        ("/odom", "nav_msgs/msg/Odometry", int(0.55 * NS), odom3(0, p, rpy, vb)),
        ("/points", "sensor_msgs/msg/PointCloud2", int(0.55 * NS), cloud_msg(0, cloud)),
        ("/joy", "sensor_msgs/msg/Joy", int(0.6 * NS), joy3(0, [0.3, 0.8, 0.5])),
    ]
    write_bag(tmp_path / "in", msgs, "mcap")
    filter_bag(tmp_path / "in", tmp_path / "out", joy_axes=(1, 0, 2), scan_pose=SCAN_POSE)
    ring = hand_points(RANGES, (p[0], p[1], rpy[2]))
    pts = np.concatenate([hand_points3(cloud, (p, rpy, vb), (0.0,) * 6),
                          np.column_stack([ring, np.full(len(ring), p[2])])])  # fmt: skip
    (_, first, _), (_, late, _) = read_topic(tmp_path / "out", "/cmd_vel_safe")
    ex = expected_twist3((0.8, 0.3, 0.5), (p, rpy, vb), pts)
    np.testing.assert_allclose((first.linear.x, first.linear.y, first.linear.z), ex, atol=1e-9)
    assert (late.linear.x, late.linear.y, late.linear.z) == (0.0, 0.0, 0.0)
    st = [s.status[0] for _, s, _ in read_topic(tmp_path / "out", "/vsrc/status")]
    assert [s.message for s in st] == ["ok", "stale-data"] and st[1].level == 3


def test_in_3d_refused_clouds_go_stale_never_free_space(tmp_path):
    """A good cloud of a wall 1 m ahead, then clouds with no z field: refused, counted and
    warned about; the law keeps the good one until it is older than --max-data-age, then
    the twist is zero with the refusal named. Never the free-space 5 m/s."""
    msgs = []
    F = T["sensor_msgs/msg/PointField"]
    for k in range(8):
        t = k * NS // 10
        msgs.append(("/odom", "nav_msgs/msg/Odometry", t, odom3(0, (0, 0, 1), (0, 0, 0),
                                                                 (2.0, 0, 0))))  # fmt: skip
        good = cloud_msg(0, [[1.0, y, z] for y in (-0.2, 0.0, 0.2) for z in (-0.2, 0.0, 0.2)])
        if k:
            good.fields = [F(name=n, offset=4 * i, datatype=7, count=1)
                           for i, n in enumerate("xy")]  # fmt: skip
        msgs.append(("/points", "sensor_msgs/msg/PointCloud2", t, good))
    for t in (0.05, 0.25, 0.75):
        msgs.append(("/joy", "sensor_msgs/msg/Joy", int(t * NS), joy3(0, [0.0, 1.0, 0.0])))
    write_bag(tmp_path / "in", msgs, "sqlite3")
    summary = filter_bag(tmp_path / "in", tmp_path / "out", joy_axes=(1, 0, 2))
    assert summary.n_refused_clouds == 7
    assert any("7 of 8 PointCloud2 messages on /points refused" in w and "no field z" in w
               for w in summary.warnings)  # fmt: skip
    twists = [tw.linear for _, tw, _ in read_topic(tmp_path / "out", "/cmd_vel_safe")]
    assert all(math.hypot(v.x, v.y) < 4.0 for v in twists)
    assert (twists[-1].x, twists[-1].y, twists[-1].z) == (0.0, 0.0, 0.0)
    st = [s.status[0].message for _, s, _ in read_topic(tmp_path / "out", "/vsrc/status")]
    assert st[-1] == "stale-data: the latest point cloud was refused (no field z (it has: x, y))"


def test_in_3d_a_baseline_an_axis_and_an_output_topic_are_checked(tmp_path):
    """A 2D-only method on a 3D bag is one line naming why; a bag with /points and two
    Joy axes warns that the climb is 0; a bag without /points and three axes warns that
    the third is unused; --cmd-vel may not be --points."""
    msgs = [
        ("/odom", "nav_msgs/msg/Odometry", 0, odom3(0, (0, 0, 1), (0, 0, 0), (0, 0, 0))),
        ("/points", "sensor_msgs/msg/PointCloud2", 0, cloud_msg(0, [[2.0, 0.0, 0.0]])),
        ("/joy", "sensor_msgs/msg/Joy", 1, joy3(0, [0.0, 1.0, 0.5])),
    ]
    write_bag(tmp_path / "in", msgs, "mcap")
    with pytest.raises(BagError, match="has /points .*filtered in 3D: NAV2-CM has no 3D form"):
        filter_bag(tmp_path / "in", tmp_path / "o1", method="NAV2-CM")
    summary = filter_bag(tmp_path / "in", tmp_path / "o2")
    assert summary.dims == 3 and any("no up axis" in w for w in summary.warnings)
    summary = filter_bag(tmp_path / "in", tmp_path / "o3", points="/none", joy_axes=(1, 0, 2))
    assert summary.dims == 2 and any("the up axis 2 of --joy-axes is not used" in w
                                     for w in summary.warnings)  # fmt: skip
    res = CliRunner().invoke(main, ["bag", "filter", str(tmp_path / "in"), "--out",
                                    str(tmp_path / "o4"), "--cmd-vel", "/points"])  # fmt: skip
    assert res.exit_code == 2 and "--cmd-vel /points is also the input topic --points" in res.output
    for bad, text in (("1,0,2,3,4", "is not I,J, I,J,K or I,J,K,L"),
                      ("1,x", "is not I,J, I,J,K or I,J,K,L")):  # fmt: skip
        res = CliRunner().invoke(main, ["bag", "filter", str(tmp_path / "in"), "--out",
                                        str(tmp_path / "o5"), "--joy-axes", bad])  # fmt: skip
        assert res.exit_code == 2 and text in res.output
    res = CliRunner().invoke(main, ["bag", "filter", str(tmp_path / "in"), "--out",
                                    str(tmp_path / "o6"), "--points-pose", "1,2,3"])  # fmt: skip
    assert res.exit_code == 2 and "is not X,Y,Z,ROLL,PITCH,YAW" in res.output
    res = CliRunner().invoke(main, ["bag", "filter", str(tmp_path / "in"), "--out",
                                    str(tmp_path / "o7"), "--joy-axes", "1,0,2"])  # fmt: skip
    assert res.exit_code == 0 and "filtered in 3D (from /points)" in res.output, res.output


def test_in_3d_a_fourth_axis_is_the_yaw_rate_zero_when_the_law_does_not_fly(tmp_path):
    """joy_axes = (forward, left, up, yaw): the Twist's angular.z is the yaw stick times
    --max-yaw-rate (the law leaves the heading alone) beside the law's linear command,
    and zero on a stale tick (the whole Twist zero); the status has stick_yaw and
    cmd_yaw_rate. A 2D bag with four axes warns that the last two are unused."""
    p, rpy, vb = (0.0, 0.0, 1.2), (0.0, 0.0, 0.4), (0.5, 0.0, 0.0)
    msgs = [
        ("/odom", "nav_msgs/msg/Odometry", 0, odom3(0, p, rpy, vb)),
        ("/points", "sensor_msgs/msg/PointCloud2", 0, cloud_msg(0, [[3.0, 0.0, 0.0]])),
        ("/joy", "sensor_msgs/msg/Joy", int(0.1 * NS), joy3(0, [0.3, 0.8, 0.5, -0.5])),
        ("/joy", "sensor_msgs/msg/Joy", int(0.9 * NS), joy3(0, [0.3, 0.8, 0.5, 1.0])),
    ]
    write_bag(tmp_path / "in", msgs, "mcap")
    filter_bag(tmp_path / "in", tmp_path / "out", joy_axes=(1, 0, 2, 3),
               max_yaw_rate=math.radians(60))  # fmt: skip
    (_, fresh, _), (_, stale, _) = read_topic(tmp_path / "out", "/cmd_vel_safe")
    pts = hand_points3([[3.0, 0.0, 0.0]], (p, rpy, vb), (0.0,) * 6)
    ex = expected_twist3((0.8, 0.3, 0.5), (p, rpy, vb), pts)
    np.testing.assert_allclose((fresh.linear.x, fresh.linear.y, fresh.linear.z), ex, atol=1e-9)
    assert (fresh.angular.x, fresh.angular.y) == (0.0, 0.0)
    assert fresh.angular.z == pytest.approx(-0.5 * math.radians(60))
    assert (stale.linear.x, stale.linear.y, stale.linear.z, stale.angular.z) == (0, 0, 0, 0)
    _, status = read_filtered(tmp_path / "out")
    assert status["stick_yaw"].tolist() == pytest.approx([-0.5, 1.0])
    assert status["cmd_yaw_rate"].tolist() == pytest.approx([-0.5 * math.radians(60), 0.0])
    flat = filter_bag(tmp_path / "in", tmp_path / "o2", points="/none", joy_axes=(1, 0, 2, 3))
    assert any("the up and yaw axes 2,3 of --joy-axes is not used" in w for w in flat.warnings)
    with pytest.raises(BagError, match="--max-yaw-rate must be a finite number > 0"):
        filter_bag(tmp_path / "in", tmp_path / "o3", joy_axes=(1, 0, 2, 3), max_yaw_rate=0.0)
