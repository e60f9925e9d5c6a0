"""vsrc.adapters.bag_example (`vsrc bag example`): a small bag in the topics and types
`vsrc bag filter` reads by default, of a robot driven into a wall; the filter on it
brings the twist to ~0 near the wall while the operator's command stays at 3 m/s; and
docs/bag.md's quick start runs as written."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags")

from click.testing import CliRunner
from rosbags.rosbag2 import Reader

from vsrc.adapters.bag import read_filtered, typestore
from vsrc.adapters.bag_example import (
    CEILING,
    DURATION,
    START_NS,
    WALL_X,
    write_example,
    write_example3d,
)
from vsrc.cli import main
from vsrc.core.params import ROBOT_RADIUS

DOCS = Path(__file__).resolve().parents[2] / "docs" / "bag.md"


def test_the_example_is_joy_odom_and_scan_for_4_s(tmp_path):
    made = write_example(tmp_path / "ex")
    with Reader(tmp_path / "ex") as r:
        types = {c.topic: c.msgtype for c in r.connections}
        assert (r.start_time, r.end_time - 1) == (START_NS, START_NS + int(DURATION * 1e9))
        counts = {c.topic: c.msgcount for c in r.connections}
    assert types == {"/joy": "sensor_msgs/msg/Joy", "/odom": "nav_msgs/msg/Odometry",
                     "/scan": "sensor_msgs/msg/LaserScan"}  # fmt: skip
    assert counts == made.messages == {"/joy": 81, "/odom": 201, "/scan": 41}  # 20, 50, 10 Hz
    assert made.duration == DURATION and 100_000 < made.size < 400_000
    assert (tmp_path / "ex" / "ex.mcap").is_file()
    assert 2.5 < made.contact_time < 3.0  # unfiltered, it reaches the wall
    write_example(tmp_path / "again" / "ex")  # the same seed, the same bytes
    for name in ("ex.mcap", "metadata.yaml"):
        assert (tmp_path / "ex" / name).read_bytes() == (tmp_path / "again/ex" / name).read_bytes()


def test_the_filter_stops_the_robot_short_of_the_wall_on_the_example(tmp_path):
    """R3 on the example: far from the wall the filtered twist is the operator's 3 m/s;
    it falls as the recorded robot nears the wall, to ~0 within 0.2 m of it, while the
    raw (operator's, method H) command stays at 3 m/s."""
    runner = CliRunner()
    res = runner.invoke(main, ["bag", "example", "--out", str(tmp_path / "ex")])
    assert res.exit_code == 0, res.output
    assert "4 s of a robot driven at a wall 6 m ahead (/joy 81, /odom 201, /scan 41" in res.output
    res = runner.invoke(main, ["bag", "filter", str(tmp_path / "ex"), "--out",
                               str(tmp_path / "r3")])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "81 Joy messages filtered onto /cmd_vel_safe and /vsrc/status (status: ok 81)" in (
        res.output
    )
    path, status = read_filtered(tmp_path / "r3")
    clearance = WALL_X - ROBOT_RADIUS - np.interp(status["t"], path["t"], path["x"])
    moving = status["operator_speed"] > 2.9
    far, near = moving & (clearance > 4.0), moving & (clearance < 0.2)
    assert far.sum() >= 5 and near.sum() >= 20
    np.testing.assert_allclose(status["speed"][far], status["operator_speed"][far], atol=0.05)
    assert status["speed"][near].max() < 0.05  # the filter: ~0 near the wall
    assert status["operator_speed"][near].min() > 2.9  # the raw command: not
    assert (status["speed"][clearance < 1.0] < 1.0).all()  # slowed before the last metre


def test_the_example_refuses_an_existing_out_in_one_line(tmp_path):
    (tmp_path / "ex").mkdir()
    res = CliRunner().invoke(main, ["bag", "example", "--out", str(tmp_path / "ex")])
    assert res.exit_code == 1
    assert res.output == f"Error: {tmp_path / 'ex'}: already exists; choose a new --out\n"
    assert list(tmp_path.iterdir()) == [tmp_path / "ex"]


def test_the_docs_quick_start_runs_as_written(tmp_path, monkeypatch):
    """docs/bag.md's first code block, each `vsrc …` line run in an empty directory."""
    block = re.search(r"```\n(.*?)```", DOCS.read_text(), re.S).group(1)
    lines = [line for line in block.splitlines() if line.startswith("vsrc ")]
    assert [shlex.split(line)[1:3] for line in lines] == [
        ["bag", "example"], ["bag", "filter"], ["bag", "plot"]]  # fmt: skip
    monkeypatch.chdir(tmp_path)
    for line in lines:
        res = CliRunner().invoke(main, shlex.split(line)[1:])
        assert res.exit_code == 0, (line, res.output)
    assert (tmp_path / "example-r3.png").stat().st_size > 10_000


def test_the_3d_example_is_joy_odom_and_points_for_4_s(tmp_path):
    """`vsrc bag example --dims 3`: /joy, /odom (with z), /points (PointCloud2, an organized
    19 × 36 cloud); unfiltered, the robot reaches the ceiling at 1.69 s; the same bytes
    for the same seed."""
    made = write_example3d(tmp_path / "ex")
    with Reader(tmp_path / "ex") as r:
        types = {c.topic: c.msgtype for c in r.connections}
        conns = [c for c in r.connections if c.topic == "/points"]
        _, _, raw = next(r.messages(conns))
    assert types == {"/joy": "sensor_msgs/msg/Joy", "/odom": "nav_msgs/msg/Odometry",
                     "/points": "sensor_msgs/msg/PointCloud2"}  # fmt: skip
    assert made.messages == {"/joy": 81, "/odom": 201, "/points": 41}
    cloud = typestore().deserialize_cdr(raw, "sensor_msgs/msg/PointCloud2")
    assert (cloud.height, cloud.width, cloud.point_step) == (19, 36, 16)
    assert [f.name for f in cloud.fields] == ["x", "y", "z", "intensity"]
    assert made.contact_time == pytest.approx(1.69) and 400_000 < made.size < 900_000
    write_example3d(tmp_path / "again" / "ex")
    for name in ("ex.mcap", "metadata.yaml"):
        assert (tmp_path / "ex" / name).read_bytes() == (tmp_path / "again/ex" / name).read_bytes()


def test_the_3d_filter_stops_the_climb_short_of_the_ceiling_on_the_example(tmp_path):
    """R3 in 3D on the 3D example (`--joy-axes 1,0,4`): the operator climbs at 1.5 m/s
    (3.35 m/s in all) into the ceiling; the filtered climb is at most half of it within
    1.1 m of the ceiling, ≤ 0.05 m/s within 0.1 m, and the whole twist ~0 once the
    recorded robot is pressed on the ceiling, while the raw command stays at 3.35 m/s."""
    runner = CliRunner()
    res = runner.invoke(main, ["bag", "example", "--dims", "3", "--out", str(tmp_path / "ex")])
    assert res.exit_code == 0, res.output
    assert "driven up into a ceiling 2.5 m high and on at a wall 6 m ahead" in res.output
    assert "--joy-axes 1,0,4" in res.output
    res = runner.invoke(main, ["bag", "filter", str(tmp_path / "ex"), "--out",
                               str(tmp_path / "r3"), "--joy-axes", "1,0,4"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "81 Joy messages filtered in 3D (from /points)" in res.output
    _, status = read_filtered(tmp_path / "r3")
    with Reader(tmp_path / "r3") as r:
        conns = [c for c in r.connections if c.topic == "/odom"]
        odom = [(t, typestore().deserialize_cdr(raw, c.msgtype).pose.pose.position.z)
                for c, t, raw in r.messages(conns)]  # fmt: skip
    t_odom = (np.array([t for t, _ in odom]) - START_NS) / 1e9
    ceiling = CEILING - ROBOT_RADIUS - np.interp(status["t"], t_odom, [z for _, z in odom])
    moving = status["operator_speed"] > 3.3
    assert (status["cmd_z"][moving & (ceiling < 1.1)] <= 0.75).all()
    assert (status["cmd_z"][moving & (ceiling < 0.1)] <= 0.05).all()
    pressed = moving & (ceiling < 0.01)
    assert pressed.sum() >= 40 and status["speed"][pressed].max() < 0.05
