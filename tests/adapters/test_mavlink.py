"""vsrc.adapters.mavlink: NED geometry, the bridge's fail-safes, and the bridge
against the simulated vehicle over loopback UDP (127.0.0.1, bounded runs)."""

from __future__ import annotations

import contextlib
import math
import threading
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("pymavlink")

from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc import Params, command
from vsrc.adapters.mavlink import (
    LOG_COLUMNS,
    MAV_FRAME_BODY_FRD,
    MAV_FRAME_LOCAL_NED,
    MAX_SECTORS,
    UINT16_MAX,
    Bridge,
    Bridge3D,
    BridgeLink,
    FlightLog,
    LinkError,
    Setpoint,
    SimLink,
    SimLink3D,
    SimVehicle,
    SimVehicle3D,
    _allowed,
    _arcs,
    _minus,
    _onto,
    body_to_ned,
    check_url,
    obstacle_points,
    open_link,
    world_to_ned,
)
from vsrc.sim.world import load_world
from vsrc.sim.world3d import distance3, load_world3d


def msg(kind, **fields):
    return SimpleNamespace(get_type=lambda: kind, **fields)


def empty_bins():
    """72 bins with no obstacle (above max_distance: MAVLink's max_distance + 1)."""
    return [1001] * 72


# --- geometry, by hand ---------------------------------------------------------------------


def test_body_obstacle_at_yaw_90_lies_east():
    """Yaw 90° (facing east), 2 m ahead in BODY_FRD → 2 m east of the vehicle (NED y)."""
    d = empty_bins()
    d[0] = 200
    pts = obstacle_points(
        d,
        increment=5,
        min_distance=10,
        max_distance=1000,
        frame=MAV_FRAME_BODY_FRD,
        position=(3.0, 4.0),
        yaw=math.pi / 2,
    )
    np.testing.assert_allclose(pts, [[3.0, 6.0]], atol=1e-12)


def test_bin_angles_clockwise_from_forward_and_north():
    """Bin 18 at 5° = 90° clockwise: right of the vehicle (body) / east (LOCAL_NED).

    Facing east (yaw 90°), the vehicle's right is south: −x in NED.
    """
    d = empty_bins()
    d[18] = 100
    body = obstacle_points(
        d,
        increment=5,
        min_distance=10,
        max_distance=1000,
        frame=MAV_FRAME_BODY_FRD,
        yaw=math.pi / 2,
    )
    ned = obstacle_points(
        d,
        increment=5,
        min_distance=10,
        max_distance=1000,
        frame=MAV_FRAME_LOCAL_NED,
        yaw=math.pi / 2,
    )
    np.testing.assert_allclose(body, [[-1.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(ned, [[0.0, 1.0]], atol=1e-12)


def test_increment_f_and_offset_and_skipped_bins():
    """increment_f wins over increment; offset shifts bin 0; 65535 and > max are skipped;
    a reading below min_distance, 0 ("practically touching") included, is an obstacle
    that close, never free space (MAVLink's OBSTACLE_DISTANCE; issue: closer than
    min_distance read as free space let the vehicle fly 5 m/s at a wall 0.4 m ahead)."""
    d = empty_bins()
    d[1] = 150  # at −10 + 1·2.5 = −7.5°
    d[2] = 2000  # beyond max_distance: nothing seen
    d[3] = 5  # below min_distance: an obstacle at 5 cm
    d[4] = 0  # touching
    pts = obstacle_points(
        d,
        increment=5,
        increment_f=2.5,
        angle_offset=-10.0,
        min_distance=10,
        max_distance=1000,
        frame=MAV_FRAME_LOCAL_NED,
    )
    want = [(1.5, -7.5), (0.05, -2.5), (0.0, 0.0)]
    np.testing.assert_allclose(
        pts, [[r * math.cos(math.radians(a)), r * math.sin(math.radians(a))] for r, a in want],
        atol=1e-12,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("lo", "hi", "offset"), [(500, 100, 0.0), (10, 0, 0.0), (-1, 100, 0.0), (10, 100, math.nan)]
)
def test_a_bad_range_or_offset_is_refused_not_read_as_free_space(lo, hi, offset):
    d = empty_bins()
    d[0] = 40
    with pytest.raises(ValueError, match="OBSTACLE_DISTANCE (range|angle_offset)"):
        obstacle_points(d, increment=5, angle_offset=offset, min_distance=lo, max_distance=hi,
                        frame=MAV_FRAME_LOCAL_NED)  # fmt: skip
    b = Bridge("R3")
    b.handle(msg("LOCAL_POSITION_NED", x=0.0, y=0.0, vx=0.0, vy=0.0), 0.0)
    b.handle(msg("OBSTACLE_DISTANCE", distances=d, increment=5, increment_f=0.0,
                 angle_offset=offset, min_distance=lo, max_distance=hi,
                 frame=MAV_FRAME_LOCAL_NED), 0.0)  # fmt: skip
    assert b.dropped.startswith("OBSTACLE_DISTANCE")
    assert b.tick(0.01).status.startswith("stale-data")  # no scan: zero, not free space


def test_unknown_frame_is_an_error_naming_it():
    with pytest.raises(ValueError, match="frame must be .* got 8"):
        obstacle_points(empty_bins(), increment=5, min_distance=0, max_distance=100, frame=8)


def test_stick_body_frame_rotates_by_yaw():
    """PX4-style mapping: at yaw 90° forward is east, right is south."""
    np.testing.assert_allclose(body_to_ned(1.0, 0.0, math.pi / 2), (0.0, 1.0), atol=1e-12)
    np.testing.assert_allclose(body_to_ned(0.0, 1.0, math.pi / 2), (-1.0, 0.0), atol=1e-12)


# --- the bridge without sockets ------------------------------------------------------------


def fed_bridge(method="R3", yaw=0.0, stick_frame="body", t=0.0, **kw):
    b = Bridge(method, max_data_age=0.5, stick_frame=stick_frame, **kw)
    b.handle(msg("HEARTBEAT", type=2, autopilot=0), t)
    b.handle(msg("LOCAL_POSITION_NED", x=1.0, y=2.0, vx=1.0, vy=0.5), t)
    b.handle(msg("ATTITUDE", yaw=yaw), t)
    d = empty_bins()
    d[0] = 120
    d[10] = 300
    b.handle(
        msg(
            "OBSTACLE_DISTANCE",
            distances=d,
            increment=5,
            increment_f=0.0,
            angle_offset=0.0,
            min_distance=10,
            max_distance=800,
            frame=MAV_FRAME_BODY_FRD,
        ),
        t,
    )
    b.handle(msg("MANUAL_CONTROL", x=800, y=-300), t)
    return b


def test_bridge_equals_the_law_on_hand_transformed_inputs():
    """The set-point is vsrc.command on the NED stick and the scan placed by hand."""
    yaw = math.radians(30)
    b = fed_bridge(yaw=yaw)
    sp = b.tick(0.01)
    stick = (0.8 * math.cos(yaw) + 0.3 * math.sin(yaw), 0.8 * math.sin(yaw) - 0.3 * math.cos(yaw))
    a = yaw + math.radians(50)
    scan = [
        (1.0 + 1.2 * math.cos(yaw), 2.0 + 1.2 * math.sin(yaw)),
        (1.0 + 3.0 * math.cos(a), 2.0 + 3.0 * math.sin(a)),
    ]
    expected = command("R3", stick, (1.0, 2.0), (1.0, 0.5), scan)
    assert sp.status == "ok"
    np.testing.assert_allclose((sp.vx, sp.vy), expected, atol=1e-9)


def test_bridge_stale_position_scan_and_stick():
    """Position older than max_data_age, scan older than it → zero; no stick 0.5 s → zero stick."""
    b = fed_bridge(method="C")
    assert b.tick(0.4).status == "ok"
    b.handle(msg("LOCAL_POSITION_NED", x=1.45, y=2.225, vx=1.0, vy=0.5), 0.45)
    b.handle(msg("ATTITUDE", yaw=0.0), 0.45)
    sp = b.tick(0.51)  # scan 0.51 s old
    assert (sp.vx, sp.vy, sp.status) == (0.0, 0.0, "stale-data")
    b = fed_bridge(method="C")
    b.handle(msg("LOCAL_POSITION_NED", x=1.0, y=2.0, vx=1.0, vy=0.5), 0.3)
    sp = b.tick(0.6)  # attitude 0.6 s old
    assert sp.status.startswith("stale-data: ATTITUDE") and (sp.vx, sp.vy) == (0.0, 0.0)
    b = fed_bridge(method="C")
    sp = b.tick(0.49)
    assert sp.stick_ok and sp.vx != 0
    b.handle(msg("LOCAL_POSITION_NED", x=1.0, y=2.0, vx=1.0, vy=0.5), 0.5)
    b.handle(msg("ATTITUDE", yaw=0.0), 0.5)
    b.handle(
        msg(
            "OBSTACLE_DISTANCE",
            distances=empty_bins(),
            increment=5,
            increment_f=0.0,
            angle_offset=0.0,
            min_distance=10,
            max_distance=800,
            frame=MAV_FRAME_BODY_FRD,
        ),
        0.5,
    )
    sp = b.tick(0.51)  # MANUAL_CONTROL 0.51 s old
    assert not sp.stick_ok and (sp.vx, sp.vy) == (0.0, 0.0) and sp.status == "ok"


def half_sweep(offset, distance_cm):
    d = [distance_cm] * 72
    return msg("OBSTACLE_DISTANCE", distances=d, increment=0, increment_f=2.5,
               angle_offset=offset, min_distance=10, max_distance=800,
               frame=MAV_FRAME_LOCAL_NED)  # fmt: skip


def test_a_144_bin_sweep_in_two_messages_is_seen_whole_and_each_half_must_stay_fresh():
    """Two sectors (offsets 0° and 180°, 72 bins of 2.5° each): the law sees both halves;
    when one half stops arriving the data is stale after max_data_age."""
    b = Bridge("R3", max_data_age=0.5, stick_frame="ned", link_timeout=0.0)
    b.handle(msg("LOCAL_POSITION_NED", x=0.0, y=0.0, vx=0.0, vy=-1.0), 0.0)
    b.handle(half_sweep(0.0, 100), 0.0)  # a circle of radius 1 m, front half
    b.handle(half_sweep(180.0, 60), 0.0)  # back half at 0.6 m
    b.handle(msg("MANUAL_CONTROL", x=-1000, y=-300), 0.0)
    sp = b.tick(0.01)
    a = np.radians(np.arange(72) * 2.5)
    pts = np.concatenate([np.column_stack([np.cos(a), np.sin(a)]),
                          0.6 * np.column_stack([-np.cos(a), -np.sin(a)])])  # fmt: skip
    expected = command("R3", (-1.0, -0.3), (0.0, 0.0), (0.0, -1.0), pts)
    np.testing.assert_allclose((sp.vx, sp.vy), expected, atol=1e-9)
    assert sp.status == "ok" and sp.hold_limit > math.hypot(sp.vx, sp.vy)  # not cut
    b.handle(msg("LOCAL_POSITION_NED", x=0.0, y=0.0, vx=0.0, vy=-1.0), 0.4)
    b.handle(msg("MANUAL_CONTROL", x=-1000, y=-300), 0.4)
    b.handle(half_sweep(0.0, 100), 0.4)  # only the front half is refreshed
    assert b.tick(0.45).status == "ok"
    # the back half is 0.55 s old: no heading is clear of it (each is within 90° of it)
    assert b.tick(0.55).status.startswith("no-data: only a silent sector saw 179-359°")
    strict = Bridge("R3", max_data_age=0.5, stick_frame="ned", silent_sectors="stop")
    for t in (0.0, 0.4):
        strict.handle(msg("LOCAL_POSITION_NED", x=0.0, y=0.0, vx=0.0, vy=-1.0), t)
        strict.handle(msg("MANUAL_CONTROL", x=-1000, y=-300), t)
        strict.handle(half_sweep(0.0, 100), t)
        if t == 0.0:
            strict.handle(half_sweep(180.0, 60), t)
    assert strict.tick(0.45).status == "ok" and strict.tick(0.55).status == "stale-data"


def test_bridge_ignores_ground_station_heartbeats():
    b = Bridge("R3")
    b.handle(msg("HEARTBEAT", type=6, autopilot=8), 0.0)
    assert not b.link_alive(0.0)
    b.handle(msg("HEARTBEAT", type=2, autopilot=12), 0.0)
    assert b.link_alive(1.0) and not b.link_alive(3.5)


def test_state_from_another_system_or_a_second_autopilot_is_ignored():
    """Once the vehicle's HEARTBEAT is heard, LOCAL_POSITION_NED and ATTITUDE from another
    system id are ignored (issue: a second system's position at (50, 50) was used), and a
    second autopilot's HEARTBEAT does not retarget the set-points."""

    b = Bridge("R3")
    b.handle(_beat(1), 0.0)
    b.handle(_from(1, "LOCAL_POSITION_NED", x=1.0, y=2.0, vx=0.0, vy=0.0), 0.0)
    b.handle(_from(7, "LOCAL_POSITION_NED", x=50.0, y=50.0, vx=0.0, vy=0.0), 0.1)
    assert b.position == (1.0, 2.0) and "system 7" in b.dropped
    b.handle(_from(7, "ATTITUDE", yaw=1.0), 0.1)
    b.handle(_beat(7), 0.2)
    assert b.vehicle == (1, 1) and "HEARTBEAT from system 7, not the vehicle's 1" in b.dropped
    assert b.ignored == {"other system": 3}
    second = _beat(1)
    second.get_srcComponent = lambda: 2  # the same system, another autopilot component
    b.handle(second, 0.3)
    assert b.vehicle == (1, 1) and "second autopilot (1, 2)" in b.dropped


@pytest.mark.parametrize("bad", [math.inf, -math.inf, math.nan])
def test_a_non_finite_attitude_or_position_is_dropped_and_never_raises(bad):
    """ATTITUDE with yaw = ±inf or NaN (issue: math domain error, the bridge exited) is
    dropped; with no valid yaw the data goes stale and the set-point is zero."""
    b = Bridge("R3")
    b.handle(msg("LOCAL_POSITION_NED", x=0.0, y=0.0, vx=0.0, vy=0.0), 0.0)
    b.handle(msg("ATTITUDE", yaw=bad), 0.0)
    assert b.yaw is None and "non-finite yaw" in b.dropped
    b.handle(msg("LOCAL_POSITION_NED", x=bad, y=0.0, vx=0.0, vy=0.0), 0.0)
    assert b.position == (0.0, 0.0) and "non-finite" in b.dropped
    b.handle(msg("MANUAL_CONTROL", x=1000, y=0), 0.0)
    sp = b.tick(0.01)
    assert (sp.vx, sp.vy) == (0.0, 0.0) and sp.status != "ok"


def test_a_sensor_that_moves_its_offsets_is_not_locked_out_and_a_silent_one_stops():
    """One OBSTACLE_DISTANCE at a new angle_offset used to lock the vehicle out for good
    (the odd sector went stale forever) and the sector table grew with every new offset:
    a sector whose directions newer sectors of the same sensor cover is dropped. Parts
    of a sweep that cover different directions are all kept, so one that falls silent
    still stops the vehicle (half a sweep silent: no heading is clear of it)."""

    def sweep(offset, n=72, step=5.0):
        d = [300] * n
        return msg("OBSTACLE_DISTANCE", distances=d, increment=int(step), increment_f=step,
                   angle_offset=offset, min_distance=10, max_distance=1000,
                   frame=MAV_FRAME_LOCAL_NED)  # fmt: skip

    def state(b, t):
        b.handle(msg("LOCAL_POSITION_NED", x=0.0, y=0.0, vx=0.0, vy=0.0), t)
        b.handle(msg("ATTITUDE", yaw=0.0), t)
        b.handle(msg("MANUAL_CONTROL", x=500, y=0), t)

    b = Bridge("R3", max_data_age=0.5)
    for k in range(30):  # a full 360° sweep; once, at k = 3, a glitch at offset 2.5°
        t = 0.1 * k
        state(b, t)
        b.handle(sweep(2.5 if k == 3 else 0.0), t)
        status = b.tick(t + 0.01).status
    assert status == "ok" and len(b._sectors) == 1
    for k in range(30):  # offsets that move on every message
        t = 3.0 + 0.1 * k
        state(b, t)
        b.handle(sweep(0.37 * k), t)
    assert b.tick(t + 0.01).status == "ok" and len(b._sectors) == 1
    halves = Bridge("R3", max_data_age=0.5)  # 144 bins of 2.5° in two halves
    for k in range(10):
        t = 0.1 * k
        state(halves, t)
        halves.handle(sweep(0.0, n=72, step=2.5), t)
        if k < 3:  # the back half falls silent after 0.2 s
            halves.handle(sweep(180.0, n=72, step=2.5), t)
    assert len(halves._sectors) == 2 and halves.tick(1.0).status.startswith("no-data")


def test_check_url_and_port_in_use():
    """A bad URL and a port already bound are one-line errors naming the URL."""
    assert check_url("tcp:127.0.0.1:5760") == "tcp:127.0.0.1:5760"
    with pytest.raises(ValueError, match="'udpin:nowhere'"):
        check_url("udpin:nowhere")
    first = open_link("udpin:127.0.0.1:0", source_system=1, source_component=1)
    try:
        port = first.port.getsockname()[1]
        with pytest.raises(LinkError, match=f"cannot open udpin:127.0.0.1:{port}: address already"):
            open_link(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1)
    finally:
        first.close()


# --- the bridge against mavlink-sim over loopback UDP --------------------------------------


SENSOR_MARGIN = Params(margin=0.01)
"""OBSTACLE_DISTANCE reports whole centimetres, so a wall can seem up to 5 mm farther
than it is. With the paper's margin of 0 the robot then stops within ±7 mm of contact
(measured: −7 mm at yaw 90° in LOCAL_NED); a 1 cm margin covers the rounding
(measured clearance ≈ 12 mm in all four yaw/frame cases). docs/mavlink.md says so."""


def fly(
    world,
    method,
    seconds,
    *,
    stick=(1.0, 0.0),
    yaw=0.0,
    frame=MAV_FRAME_BODY_FRD,
    cut=None,
    rate=50.0,
    params=None,
    received=None,
    plant=None,
    controller_options=None,
    log=None,
    echo=None,
):
    """Run mavlink-sim and the bridge in two threads for ``seconds``; ``cut(sim)`` at half time."""
    vehicle = SimVehicle(load_world(world), yaw=yaw, frame=frame, vehicle=plant)
    hook = None if received is None else (lambda m, t: received.append((m.to_dict(), t)))
    sim = SimLink("udpin:127.0.0.1:0", vehicle, stick=lambda t: stick, echo=lambda s: None,
                  on_message=hook)  # fmt: skip
    sim.connect()
    bridge = Bridge(method, params, max_data_age=0.5, controller_options=controller_options,
                    link_timeout=vehicle.setpoint_timeout)  # fmt: skip
    bridge.warm_up()
    setpoints = []
    link = BridgeLink(
        f"udpout:127.0.0.1:{sim.port}",
        bridge,
        rate=rate,
        echo=echo or (lambda s: None),
        on_setpoint=setpoints.append,
        log=log,
    )
    threads = [
        threading.Thread(target=sim.run, args=(seconds,)),
        threading.Thread(target=link.run, args=(seconds,)),
    ]
    for th in threads:
        th.start()
    cut_at = None
    if cut is not None:
        threading.Event().wait(seconds / 2)
        cut_at = cut(sim, bridge)
    for th in threads:
        th.join(timeout=seconds + 10)
        assert not th.is_alive()
    return vehicle, bridge, setpoints, cut_at


@pytest.mark.slow
def test_r3_stops_short_of_the_wall_and_so_does_c_held_by_the_link_timeout(box_world):
    """Full forward stick toward a wall 4 m ahead (yaw 0: forward = north = world +x).
    R3 stops short by its law; C, which knows no walls, is stopped by the bridge's
    check that every set-point can be held for the link timeout (0.5 s here)."""
    vehicle, _, sps, _ = fly(box_world, "R3", 4.0, params=SENSOR_MARGIN)
    assert not vehicle.contact and vehicle.min_clearance > -1e-3
    assert vehicle.position[0] > 4.0  # it went most of the way
    assert abs(vehicle.velocity[0]) < 0.05  # and stopped (near the wall the hold check
    # slows the last approach: the room left shrinks with a time constant ≈ the timeout)
    assert any(sp.status == "ok" for sp in sps)
    vehicle, _, sps, _ = fly(box_world, "C", 2.5, params=SENSOR_MARGIN)
    assert not vehicle.contact and vehicle.position[0] > 4.0
    assert any(sp.hold_limit < 4.0 and math.hypot(sp.vx, sp.vy) == pytest.approx(sp.hold_limit)
               for sp in sps)  # fmt: skip


@pytest.mark.slow
def test_on_a_vehicle_that_lags_the_bridge_needs_the_vehicles_options(box_world):
    """mavlink-sim flying px4-like (PX4's velocity chain and limits): with the paper's
    options R3's set-points drive it into the wall 4 m ahead; with px4-like's
    recommended options (shaper, region on the larger speed, latency, margin) through
    the bridge it stops short."""
    import dataclasses

    from vsrc.sim.vehicle_options import recommended

    vehicle, _, _, _ = fly(box_world, "R3", 6.0, params=SENSOR_MARGIN, plant="px4-like")
    assert vehicle.contact
    opts = recommended("px4-like")
    params = dataclasses.replace(opts.params(), margin=opts.margin + SENSOR_MARGIN.margin)
    vehicle, _, sps, _ = fly(box_world, "R3", 6.0, params=params, plant="px4-like",
                             controller_options=opts.controller_options())  # fmt: skip
    assert not vehicle.contact and vehicle.min_clearance > 0.0
    assert vehicle.position[0] > 2.5  # it went most of the way
    assert any(sp.status == "ok" for sp in sps)


@pytest.mark.slow
def test_what_goes_on_the_wire(box_world):
    """The vehicle receives SET_POSITION_TARGET_LOCAL_NED in MAV_FRAME_LOCAL_NED, type mask
    3527, vz = 0, aimed at it, at --rate; and a MAV_TYPE_ONBOARD_CONTROLLER HEARTBEAT at 1 Hz."""
    received = []
    fly(box_world, "R3", 2.2, params=SENSOR_MARGIN, received=received, rate=40.0)
    sps = [(m, t) for m, t in received if m["mavpackettype"] == "SET_POSITION_TARGET_LOCAL_NED"]
    beats = [t for m, t in received if m["mavpackettype"] == "HEARTBEAT"]
    assert {(m["coordinate_frame"], m["type_mask"], m["vz"]) for m, _ in sps} == {(1, 3527, 0.0)}
    assert {(m["target_system"], m["target_component"]) for m, _ in sps[5:]} == {(1, 1)}
    assert any(m["vx"] > 1.0 for m, _ in sps)
    times = np.array([t for _, t in sps])
    assert 30 < (len(times) - 1) / (times[-1] - times[0]) < 45  # about 40 Hz
    assert all(m["type"] == 18 for m, _ in received if m["mavpackettype"] == "HEARTBEAT")
    assert 2 <= len(beats) <= 4 and all(0.8 < dt < 1.3 for dt in np.diff(beats))


@pytest.mark.slow
@pytest.mark.parametrize("frame", [MAV_FRAME_BODY_FRD, MAV_FRAME_LOCAL_NED])
def test_yawed_vehicle_stops_short(box_world, frame):
    """Yaw 90°: stick forward flies east (world +y); the scan, in BODY_FRD (rotated by
    yaw) or LOCAL_NED, must stop it before the wall at y = 3."""
    vehicle, _, _, _ = fly(box_world, "R3", 2.0, yaw=math.pi / 2, frame=frame, params=SENSOR_MARGIN)
    assert vehicle.position[1] > 2.3 and abs(vehicle.position[0] - 1.0) < 0.05
    assert not vehicle.contact


def cut_obstacles(sim, bridge):
    sim.send_obstacles = False
    return "scan"


def cut_stick(sim, bridge):
    sim.send_stick = False
    return "stick"


@pytest.mark.slow
def test_cut_obstacle_stream_zeroes_setpoints_within_max_data_age():
    """After the last OBSTACLE_DISTANCE, set-points are zero from max_data_age + one tick on."""
    _, bridge, sps, _ = fly("hallway-1", "R3", 2.0, cut=cut_obstacles)
    last_scan = bridge._scan_time
    after = [sp for sp in sps if sp.t > last_scan + 0.5 + 1 / 50]
    assert after and all(sp.vx == 0 and sp.vy == 0 and sp.status == "stale-data" for sp in after)
    assert any(sp.vx > 0.5 for sp in sps if sp.t < last_scan)


@pytest.mark.slow
def test_cut_stick_stream_zeroes_setpoints_within_half_a_second():
    _, bridge, sps, _ = fly("hallway-1", "R3", 2.0, cut=cut_stick)
    last_stick = bridge.stick_time
    after = [sp for sp in sps if sp.t > last_stick + 0.5 + 1 / 50]
    assert after and all(sp.vx == 0 and sp.vy == 0 and not sp.stick_ok for sp in after)
    assert any(sp.vx > 0.5 for sp in sps if sp.t < last_stick)


@pytest.mark.slow
def test_dead_link_is_reported_and_retried():
    """Nobody answers: after heartbeat_timeout the bridge says so, reopens, and sends zeros."""
    lines: list[str] = []
    setpoints = []
    bridge = Bridge("R3", heartbeat_timeout=0.3)
    quiet = open_link("udpin:127.0.0.1:0", source_system=9, source_component=1)  # never replies
    port = quiet.port.getsockname()[1]
    link = BridgeLink(f"udpout:127.0.0.1:{port}", bridge, rate=50, echo=lines.append,
                      reconnect_delay=0.1, on_setpoint=setpoints.append)  # fmt: skip
    try:
        link.run(1.0)
    finally:
        quiet.close()
    dead = [s for s in lines if "no HEARTBEAT from the vehicle" in s]
    assert dead and "still listening" in dead[0]
    assert sum("open" in s for s in lines) >= 2  # reopened after the silence
    assert setpoints and all((sp.vx, sp.vy) == (0.0, 0.0) for sp in setpoints)


@pytest.mark.slow
def test_cli_mavlink_and_mavlink_sim_as_processes(box_world, tmp_path):
    """`vsrc mavlink-sim --stick-file` and `vsrc mavlink` over loopback: R3 stops short."""
    import socket
    import subprocess
    import sys

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    sock.close()
    script = tmp_path / "stick.csv"
    script.write_text("t,x,y\n0,1.0,0.0\n30,1.0,0.0\n")
    vsrc = [sys.executable, "-c", "from vsrc.cli import main; main()"]
    sim = subprocess.Popen(
        [*vsrc, "mavlink-sim", "--listen", f"udpin:127.0.0.1:{port}", "--world", str(box_world),
         "--stick-file", str(script), "--duration", "7.5"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        bridge = subprocess.run(
            [*vsrc, "mavlink", "--connect", f"udpout:127.0.0.1:{port}", "--method", "R3",
             "--margin", "0.01", "--duration", "5.5"],
            capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        out, err = sim.communicate(timeout=60)
    finally:
        if sim.poll() is None:
            sim.kill()
    assert bridge.returncode == 0, bridge.stderr
    assert "status: ok" in bridge.stdout
    assert sim.returncode == 0, err
    end = [s for s in out.splitlines() if s.startswith("end:")][0]
    assert "contact no" in end
    x = float(end.split("position ")[1].split(",")[0])
    assert x > 4.0  # flew most of the 4 m to the wall, stopped short of it


def test_local_keyboard_and_joystick_inputs(monkeypatch):
    """--input keyboard: the up arrow is forward (ramping); --input joystick with none
    connected reads zero."""
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    import pygame

    from vsrc.adapters.mavlink import local_stick

    read = local_stick("keyboard")
    read(0.0)
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_UP, mod=0))
    forward, right = read(0.15)
    assert forward == pytest.approx(0.5) and right == 0.0
    assert local_stick("joystick")(0.2) == (0.0, 0.0)
    pygame.quit()


def test_local_inputs_in_3d_give_the_climb_and_the_yaw(monkeypatch):
    """--dims 3 with --input keyboard: R climbs, Q yaws left (each ramping), W forward;
    the link hands the four axes to the 3D bridge (set_stick3); a joystick with none
    connected reads four zeros."""
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    import pygame

    from vsrc.adapters.mavlink import local_stick

    read = local_stick("keyboard", dims=3)
    read(0.0)
    for key in (pygame.K_w, pygame.K_r, pygame.K_q):
        pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key, mod=0))
    forward, right, climb, yaw = read(0.15)
    assert (forward, right, climb, yaw) == pytest.approx((0.5, 0.0, 0.5, 0.5))
    assert local_stick("joystick", dims=3)(0.2) == (0.0, 0.0, 0.0, 0.0)
    pygame.quit()
    b = Bridge3D("C", stick_frame="ned")
    b.set_stick3(forward, right, climb, yaw, 0.2)
    assert (b.stick_z, b.stick_yaw) == (0.5, 0.5)
    with pytest.raises(ValueError, match="dims must be 2 or 3"):
        local_stick("keyboard", dims=4)


def test_extreme_options_and_a_serial_url_are_one_line_or_safe(monkeypatch):
    """mavlink-sim --range beyond uint16 centimetres, a serial URL without pyserial: one
    line, no traceback; --yaw 1e300 is wrapped (ATTITUDE.yaw is a float32); a command
    float32 cannot hold (--S-c 1e39) goes out as zero with a status."""
    import importlib.util

    from click.testing import CliRunner

    from vsrc import Params
    from vsrc.cli import main

    out = CliRunner().invoke(main, ["mavlink-sim", "--listen", "udpout:127.0.0.1:9",
                                    "--range", "1e9", "--duration", "0.1"])  # fmt: skip
    assert out.exit_code == 2 and "must be at most 655 [m]" in out.output
    assert "Traceback" not in out.output
    out = CliRunner().invoke(main, ["mavlink-sim", "--listen", "udpout:127.0.0.1:9",
                                    "--yaw", "1e300", "--duration", "0.2"])  # fmt: skip
    assert out.exit_code == 0, out.output
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "serial" else real(name, *a))  # fmt: skip
    with pytest.raises(ValueError, match="a serial link needs pyserial"):
        check_url("/dev/ttyUSB0")
    monkeypatch.undo()
    b = Bridge("C", Params(S_c=1e39))
    b.handle(msg("LOCAL_POSITION_NED", x=0.0, y=0.0, vx=0.0, vy=0.0), 0.0)
    b.handle(msg("ATTITUDE", yaw=0.0), 0.0)
    b.handle(msg("OBSTACLE_DISTANCE", distances=empty_bins(), increment=5, increment_f=0.0,
                 angle_offset=0.0, min_distance=10, max_distance=1000,
                 frame=MAV_FRAME_LOCAL_NED), 0.0)  # fmt: skip
    b.handle(msg("MANUAL_CONTROL", x=1000, y=0), 0.0)
    sp = b.tick(0.01)
    assert (sp.vx, sp.vy) == (0.0, 0.0) and "beyond float32" in sp.status


# --- when the bridge dies ------------------------------------------------------------------


def fly_until_killed(world, kill_at, *, vehicle_hold, bridge_hold, method="R3", stick=(1.0, 0.0)):
    """The bridge and a vehicle in one loop, without sockets (the vehicle's messages
    handed to the bridge as they are made): vehicle physics at 100 Hz, state and stick at
    50 Hz, the scan at 20 Hz, set-points at 50 Hz. At ``kill_at`` [s] the bridge stops
    (as under kill -9: nothing more is sent); the vehicle flies its last set-point for
    ``vehicle_hold`` [s], then brakes, and is flown until it has stopped."""
    vehicle = SimVehicle(load_world(world), setpoint_timeout=vehicle_hold)
    bridge = Bridge(method, SENSOR_MARGIN, max_data_age=0.5, link_timeout=bridge_hold)
    end = kill_at + vehicle_hold + 3.0
    k = 0
    while k * 0.01 < end:
        t = k * 0.01
        if t < kill_at:
            if k % 2 == 0:
                (x, y), (vx, vy) = vehicle.position, vehicle.velocity
                bridge.handle(msg("LOCAL_POSITION_NED", x=x, y=y, vx=vx, vy=vy), t)
                bridge.handle(msg("ATTITUDE", yaw=vehicle.yaw), t)
                bridge.handle(msg("MANUAL_CONTROL", x=int(stick[0] * 1000),
                                  y=int(stick[1] * 1000)), t)  # fmt: skip
            if k % 5 == 0:
                bridge.handle(msg("OBSTACLE_DISTANCE", **vehicle.obstacle_distance()), t)
            if k % 2 == 0:
                sp = bridge.tick(t)
                vehicle.command(sp.vx, sp.vy, t)
        vehicle.step(0.01)
        k += 1
    assert math.hypot(*vehicle.velocity) < 1e-6  # it stopped
    return vehicle


MOMENTS = np.linspace(0.2, 7.8, 20)
"""20 moments of a full-stick approach to the wall 4 m ahead [s]."""


@pytest.mark.parametrize("hold", [1.0, 3.0])  # PX4's COM_OF_LOSS_T, ArduPilot's GUID_TIMEOUT
def test_killed_at_20_moments_the_vehicle_stops_short(box_world, hold):
    """The bridge killed at 20 moments of a full-stick approach, against a vehicle that
    flies the last set-point for ``hold`` seconds and then brakes: no contact, when the
    bridge's --link-timeout is the vehicle's."""
    for kill_at in MOMENTS:
        v = fly_until_killed(box_world, kill_at, vehicle_hold=hold, bridge_hold=hold)
        assert not v.contact and v.min_clearance > -1e-3, (hold, kill_at, v.min_clearance)
    assert v.position[0] > 3.0  # by the last moments it had flown most of the way


def test_a_bridge_that_assumes_a_shorter_hold_lets_the_vehicle_hit(box_world):
    """The test above can fail: a bridge told 0 s, on a vehicle that holds for 1 s."""
    hits = [fly_until_killed(box_world, t, vehicle_hold=1.0, bridge_hold=0.0).contact
            for t in MOMENTS]  # fmt: skip
    assert sum(hits) >= 3


def test_link_timeout_is_checked():
    from click.testing import CliRunner

    from vsrc.cli import main

    for bad in (-1.0, math.nan, math.inf, 61.0, True, "1"):
        with pytest.raises(ValueError, match="link_timeout must be a number in"):
            Bridge("R3", link_timeout=bad)
    for cmd, url in (("mavlink", "--connect"), ("mavlink-sim", "--listen")):
        for bad in ("-1", "nan", "1e9"):
            out = CliRunner().invoke(main, [cmd, url, "udpout:127.0.0.1:9",
                                            "--link-timeout", bad])  # fmt: skip
            assert out.exit_code == 2 and "'--link-timeout'" in out.output, out.output
            assert "must be a number in [0, 60] [s]" in out.output
            assert "Traceback" not in out.output


def kill_bridge_process(world, after, *, hold=0.5, bridge_hold=None):
    """`vsrc mavlink` as a process against mavlink-sim's vehicle (in a thread, holding
    set-points for ``hold`` s), killed with SIGKILL ``after`` seconds after its first
    set-point; the vehicle is flown on until 3 s after the kill. The bridge's
    --link-timeout is ``bridge_hold`` (default: ``hold``)."""
    import signal
    import subprocess
    import sys
    import time

    vehicle = SimVehicle(load_world(world), setpoint_timeout=hold)
    first = []

    def hook(m, t):
        if not first and m.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
            first.append(t)

    sim = SimLink("udpin:127.0.0.1:0", vehicle, stick=lambda t: (1.0, 0.0),
                  echo=lambda s: None, on_message=hook)  # fmt: skip
    sim.connect()
    stop = threading.Event()
    thread = threading.Thread(target=sim.run, kwargs={"stop": stop})
    thread.start()
    vsrc = [sys.executable, "-c", "from vsrc.cli import main; main()"]
    bridge = subprocess.Popen(
        [*vsrc, "mavlink", "--connect", f"udpout:127.0.0.1:{sim.port}", "--method", "R3",
         "--margin", "0.01", "--link-timeout", str(hold if bridge_hold is None else bridge_hold),
         "--duration", "60"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not first and time.monotonic() < deadline:
            time.sleep(0.01)
        assert first, "the bridge sent no set-point"
        time.sleep(max(0.0, first[0] + after - time.monotonic()))
        bridge.send_signal(signal.SIGKILL)
        bridge.wait(timeout=10)
        time.sleep(3.0)
    finally:
        if bridge.poll() is None:
            bridge.kill()
        stop.set()
        thread.join(timeout=10)
    return vehicle


@pytest.mark.slow
@pytest.mark.parametrize("after", [0.4, 1.2, 2.0])
def test_kill_9_of_the_bridge_process_leaves_the_vehicle_short_of_the_wall(box_world, after):
    vehicle = kill_bridge_process(box_world, after)
    assert not vehicle.contact and vehicle.min_clearance > -1e-3, vehicle.min_clearance
    assert math.hypot(*vehicle.velocity) < 0.05 and vehicle.position[0] > 1.5


# --- one vehicle, unknown bins, position jumps ----------------------------------------------


def _from(system, kind, **fields):
    m = msg(kind, **fields)
    m.get_srcSystem = lambda: system
    m.get_srcComponent = lambda: 1
    return m


def _beat(system):
    return _from(system, "HEARTBEAT", type=2, autopilot=12)


def test_target_system_fixes_the_vehicle_and_counts_what_it_ignores():
    b = Bridge("C", Params(margin=0.01), link_timeout=0.0, stick_frame="ned", target_system=7)
    b.handle(_beat(1), 0.0)  # an autopilot, but not ours
    assert b.vehicle is None and b.ignored == {"other system": 1}
    b.handle(_from(1, "LOCAL_POSITION_NED", x=50.0, y=50.0, vx=0.0, vy=0.0), 0.0)
    assert b.position is None and b.ignored["other system"] == 2
    b.handle(_beat(7), 0.0)
    assert b.vehicle == (7, 1) and "--target-system" in b.vehicle_source
    b.handle(_from(7, "LOCAL_POSITION_NED", x=1.0, y=2.0, vx=0.0, vy=0.0), 0.0)
    b.handle(_from(7, "OBSTACLE_DISTANCE", distances=empty_bins(), increment=5, increment_f=0.0,
                   angle_offset=0.0, min_distance=10, max_distance=1000,
                   frame=MAV_FRAME_LOCAL_NED), 0.0)  # fmt: skip
    b.handle(_from(255, "MANUAL_CONTROL", target=1, x=1000, y=0), 0.0)  # for another vehicle
    assert b.stick_time is None and b.ignored["other system"] == 3
    b.handle(_from(255, "MANUAL_CONTROL", target=7, x=1000, y=0), 0.0)
    sp = b.tick(0.01)
    assert b.position == (1.0, 2.0) and sp.status == "ok" and sp.vx == pytest.approx(5.0)
    for bad in (0, 256, True, 1.5):
        with pytest.raises(ValueError, match="target_system must be"):
            Bridge("C", target_system=bad)


def test_without_target_system_the_first_autopilot_is_the_vehicle_and_is_said():
    b = Bridge("C")
    b.handle(_beat(3), 0.0)
    assert b.vehicle == (3, 1) and b.vehicle_source == (
        "system 3 component 1 (the first autopilot HEARTBEAT)"
    )
    b.handle(_from(4, "OBSTACLE_DISTANCE", distances=empty_bins(), increment=5, increment_f=0.0,
                   angle_offset=0.0, min_distance=10, max_distance=1000,
                   frame=MAV_FRAME_LOCAL_NED), 0.0)  # fmt: skip
    assert b.ignored == {"other system": 1}


def _scan_with_unknown(front_unknown=True):
    """72 LOCAL_NED bins, nothing in range, bins 0 (north) ± 2 unknown."""
    d = empty_bins()
    if front_unknown:
        for i in (70, 71, 0, 1, 2):
            d[i] = UINT16_MAX
    return msg("OBSTACLE_DISTANCE", distances=d, increment=5, increment_f=0.0, angle_offset=0.0,
               min_distance=10, max_distance=1000, frame=MAV_FRAME_LOCAL_NED)  # fmt: skip


@pytest.mark.parametrize("unknown_as_obstacle", [True, False])
def test_unknown_bins_are_not_free_space_by_default(unknown_as_obstacle):
    """MAVLink's UINT16_MAX ("unknown/not used") toward north: by default the vehicle does
    not move north (it can move south and east); with unknown_as_obstacle off it can."""
    out = {}
    for name, stick in (("north", (1.0, 0.0)), ("south", (-1.0, 0.0)), ("east", (0.0, 1.0))):
        b = Bridge("R3", Params(margin=0.01), stick_frame="ned", link_timeout=0.5,
                   unknown_as_obstacle=unknown_as_obstacle)  # fmt: skip
        b.handle(msg("LOCAL_POSITION_NED", x=0.0, y=0.0, vx=0.0, vy=0.0), 0.0)
        b.handle(_scan_with_unknown(), 0.0)
        b.handle(msg("MANUAL_CONTROL", x=int(stick[0] * 1000), y=int(stick[1] * 1000)), 0.0)
        sp = b.tick(0.01)
        assert sp.status == "ok"
        out[name] = math.hypot(sp.vx, sp.vy)
    assert out["south"] == pytest.approx(5.0) and out["east"] == pytest.approx(5.0)
    if unknown_as_obstacle:
        assert out["north"] < 0.05  # the unknown bins stand 21 cm away: nothing to hold
    else:
        assert out["north"] == pytest.approx(5.0)
    pts = obstacle_points([UINT16_MAX, 1001, 50], increment=5, min_distance=10,
                          max_distance=1000, unknown=30.0)  # fmt: skip
    np.testing.assert_allclose(pts, [[0.3, 0.0], [0.5 * math.cos(math.radians(10)),
                                                  0.5 * math.sin(math.radians(10))]])  # fmt: skip


def test_a_position_jump_drops_the_held_scan_until_a_new_one():
    """An estimator reset moves the vehicle's position 3 m: the walls held from before are
    no longer where the scan put them, so the data is stale until the next scan."""
    b = Bridge("R3", Params(margin=0.01), stick_frame="ned", link_timeout=0.0)
    b.handle(msg("LOCAL_POSITION_NED", x=0.0, y=0.0, vx=1.0, vy=0.0), 0.0)
    b.handle(_scan_with_unknown(False), 0.0)
    b.handle(msg("MANUAL_CONTROL", x=1000, y=0), 0.0)
    assert b.tick(0.01).status == "ok"
    b.handle(msg("LOCAL_POSITION_NED", x=0.02, y=0.0, vx=1.0, vy=0.0), 0.02)  # as predicted
    assert b.tick(0.03).status == "ok"
    b.handle(msg("LOCAL_POSITION_NED", x=3.0, y=0.0, vx=1.0, vy=0.0), 0.04)  # a reset
    sp = b.tick(0.05)
    assert (sp.vx, sp.vy) == (0.0, 0.0)
    assert sp.status == "stale-data: position jumped 2.96 m; waiting for a new OBSTACLE_DISTANCE"
    b.handle(_scan_with_unknown(False), 0.06)
    assert b.tick(0.07).status == "ok"
    with pytest.raises(ValueError, match="max_jump must be"):
        Bridge("R3", max_jump=0.0)


def test_a_bad_obstacle_header_is_counted():
    b = fed_bridge()
    b.handle(msg("OBSTACLE_DISTANCE", distances=empty_bins(), increment=5, increment_f=0.0,
                 angle_offset=0.0, min_distance=900, max_distance=100,
                 frame=MAV_FRAME_LOCAL_NED), 0.0)  # fmt: skip
    assert b.ignored == {"bad OBSTACLE_DISTANCE": 1} and "min_distance <= max_distance" in b.dropped


# --- the flight log, the summary, the link's loss ---------------------------------------


@pytest.mark.slow
def test_the_flight_log_has_the_trial_logs_columns_and_vsrc_tune_reads_it(box_world, tmp_path):
    import pandas as pd

    from vsrc.tune import read_flight_log

    lines: list[str] = []
    path = tmp_path / "flight.parquet"
    vehicle, bridge, sps, _ = fly(box_world, "R3", 3.5, params=SENSOR_MARGIN, log=path,
                                  echo=lines.append)  # fmt: skip
    table = pd.read_parquet(path)
    assert tuple(table.columns) == LOG_COLUMNS
    assert not (tmp_path / "flight.parquet.partial.csv").exists()
    assert len(table) >= 0.8 * len(sps) and table["t"].is_monotonic_increasing
    ok = table[table["status"] == "ok"]
    assert len(ok) > 50 and ok["cmd_x"].max() > 2.0 and ok["risk"].notna().all()
    assert (table["x"].iloc[-1] - vehicle.position[0]) < 0.05
    assert table["closest"].iloc[-1] < 1.0 and (table["hold_limit"] > 0).all()
    flight = read_flight_log(path)  # vsrc tune's reader takes it as it is
    assert flight is not None
    assert any(s.startswith("vehicle: system 1 component 1") for s in lines)


def test_a_log_path_is_checked(tmp_path):
    for bad, why in ((tmp_path / "x.csv", "must name a .parquet file"),
                     (tmp_path / "no" / "x.parquet", "no directory")):  # fmt: skip
        with pytest.raises(ValueError, match=why):
            FlightLog(bad)


def test_the_summary_line_counts_rate_statuses_ignored_and_the_closest_obstacle():
    lines: list[str] = []
    bridge = fed_bridge(method="C")
    clock = iter(np.arange(0.0, 100.0, 0.02))
    link = BridgeLink("udpout:127.0.0.1:9", bridge, echo=lines.append,
                      clock=lambda: float(next(clock)), summary_every=1.0)  # fmt: skip
    link.conn = SimpleNamespace(
        mav=SimpleNamespace(set_position_target_local_ned_send=lambda *a: None)
    )
    bridge.ignored = {"other system": 4}
    for _ in range(60):
        now = link.clock()
        link._send(bridge.tick(0.01))
        link._report(now)
    summary = [s for s in lines if s.startswith("summary:")]
    assert summary, lines
    assert "set-points/s; ok " in summary[0] and "ignored 4 (so far: other system 4)" in summary[0]
    assert "closest obstacle 1.20 m" in summary[0]


def test_a_tcp_peer_that_closes_is_reported_once_and_reconnected(capfd):
    """pymavlink printed "EOF on TCP socket" on every read after the peer closed (523k
    lines in 6 s) and never reconnected; now one line, then the link is reopened."""
    import socket

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    port = server.getsockname()[1]
    lines: list[str] = []

    def serve():
        for _ in range(2):  # accept, close at once (a crashed router), twice
            try:
                conn, _ = server.accept()
            except OSError:
                return
            conn.close()

    thread = threading.Thread(target=serve)
    thread.start()
    link = BridgeLink(f"tcp:127.0.0.1:{port}", Bridge("R3"), echo=lines.append,
                      reconnect_delay=0.2, summary_every=0)  # fmt: skip
    try:
        link.run(1.5)
    finally:
        server.close()
        thread.join(timeout=5)
    out = capfd.readouterr().out
    assert "EOF on TCP socket" not in out
    # the peer's close reads as EOF or, if the bridge wrote first, as a reset: either is a loss
    lost = [s for s in lines if "the peer closed the TCP connection" in s
            or "the TCP connection was reset" in s]  # fmt: skip
    assert 1 <= len(lost) <= 2, lines  # once per outage
    assert any("open again after" in s for s in lines), lines
    assert len(lines) < 20, lines


def test_the_new_options_are_checked_in_one_line(tmp_path):
    from click.testing import CliRunner

    from vsrc.adapters.mavlink import MAX_JUMP
    from vsrc.cli import adapters as cli_adapters
    from vsrc.cli import main

    assert cli_adapters.MAX_JUMP_DEFAULT == MAX_JUMP
    base = ["mavlink", "--connect", "udpout:127.0.0.1:9", "--duration", "0.2"]
    cases = (
        (["--target-system", "0"], "'--target-system'"),
        (["--max-jump", "-1"], "'--max-jump'"),
        (["--log", str(tmp_path / "x.csv")], "must name a .parquet file"),
        (["--log", str(tmp_path / "no" / "x.parquet")], "no directory"),
    )
    for extra, hint in cases:
        out = CliRunner().invoke(main, base + extra)
        assert out.exit_code == 2 and hint in out.output and "Traceback" not in out.output, (
            out.output
        )
    out = CliRunner().invoke(main, [*base, "--log", str(tmp_path / "f.parquet")])
    assert out.exit_code == 0, out.output
    assert (
        "margin 0.01 m" in out.output and f"wrote {tmp_path / 'f.parquet'} (0 ticks)" in out.output
    )
    out = CliRunner().invoke(main, [*base, "--margin", "0"])
    assert "margin 0 m" in out.output


def test_a_serial_device_that_goes_away_is_reported_once():
    """A pseudo-terminal as the serial link, closed under the bridge (a USB cable
    pulled): one line, then quiet attempts to reopen it."""
    import os

    pytest.importorskip("serial")
    master, slave = os.openpty()
    lines: list[str] = []
    link = BridgeLink(f"{os.ttyname(slave)},57600", Bridge("R3"), echo=lines.append,
                      reconnect_delay=0.2, summary_every=0)  # fmt: skip

    def pull():
        threading.Event().wait(0.5)
        os.close(master)
        os.close(slave)

    thread = threading.Thread(target=pull)
    thread.start()
    link.run(1.5)
    thread.join(timeout=5)
    failed = [s for s in lines if "failed" in s or "cannot open" in s]
    assert len(failed) == 1 and "reconnecting" in failed[0], lines
    assert len(lines) < 10, lines


# --- a silent sector: no command toward what only it saw ----------------------------------


def quarter(offset, cm=300):
    """18 bins of 5° (a quarter) from ``offset`` [deg, from north], all at ``cm``."""
    return msg("OBSTACLE_DISTANCE", distances=[cm] * 18, increment=5, increment_f=5.0,
               angle_offset=offset, min_distance=10, max_distance=800,
               frame=MAV_FRAME_LOCAL_NED)  # fmt: skip


def test_arcs_by_hand():
    assert _arcs([(350.0, 20.0), (10.0, 5.0), (100.0, 30.0)]) == [
        (0.0, 15.0), (100.0, 130.0), (350.0, 360.0)]  # fmt: skip
    assert _arcs([(-10.0, 400.0)]) == [(0.0, 360.0)]
    assert _minus([(0.0, 360.0)], [(10.0, 20.0)]) == [(0.0, 10.0), (20.0, 360.0)]
    assert _minus([(0.0, 90.0)], [(0.0, 360.0)]) == []
    # a quarter unknown (NW, 270°-360°): the headings 90° or more from all of it, E to S
    assert _allowed([(270.0, 360.0)]) == (90.0, 90.0)
    # 10° either side of north: the clear headings wrap through nothing, 100°-260°
    assert _allowed([(0.0, 10.0), (350.0, 360.0)]) == (100.0, 160.0)
    # 10° either side of west: 10°-170°; of south: 280° through 0° to 80°
    assert _allowed([(260.0, 280.0)]) == (10.0, 160.0)
    assert _allowed([(170.0, 190.0)]) == (280.0, 160.0)
    assert _allowed([(0.0, 180.0)]) is None and _allowed([(0.0, 1.0), (180.0, 181.0)]) is None


def test_a_stick_onto_the_clear_headings_by_hand():
    clear = (90.0, 90.0)  # east to south
    assert _onto((0.0, 1.0), clear) == (0.0, 1.0)  # east: inside, unchanged
    # north-east (45°): onto the east edge, its component along east
    np.testing.assert_allclose(_onto((0.5, 0.5), clear), (0.0, 0.5), atol=1e-15)
    np.testing.assert_allclose(_onto((-0.6, -0.2), clear), (-0.6, 0.0), atol=1e-15)  # SSW
    assert _onto((0.6, -0.6), clear) == (0.0, 0.0)  # north-west: 135° from both edges
    # a long push onto an edge between the axes is scaled back into the square, its
    # direction kept: (1, 0.9) (42°) onto 20° is 1.2475 long, 1.172 north → scaled to 1
    edge = math.radians(20.0)
    x, y = _onto((1.0, 0.9), (0.0, 20.0))
    assert max(abs(x), abs(y)) == pytest.approx(1.0) and math.atan2(y, x) == pytest.approx(edge)


def test_a_silent_quarter_masks_its_headings_and_the_rest_still_flies():
    """Four sensors of a quarter each; the north-west one falls silent. The law goes on
    with the others (the silent one's points kept), and no set-point has a component
    toward 270°-360° (half a bin either side: 267.5°-357.5°): a push into it slides
    along the clear headings' edge, a push away flies as before."""
    b = Bridge("R3", max_data_age=0.5, stick_frame="ned", link_timeout=0.0)
    for k in range(12):
        t = 0.1 * k
        b.handle(msg("LOCAL_POSITION_NED", x=0.0, y=0.0, vx=0.0, vy=0.0), t)
        for offset in (0.0, 90.0, 180.0, 270.0):
            if offset != 270.0 or k < 3:
                b.handle(quarter(offset), t)
        b.handle(msg("MANUAL_CONTROL", x=0, y=1000), t)
        assert b.tick(t + 0.01).status == "ok"  # east: clear of it, silent or not
    assert b.unknown == [(267.5, 357.5)] and len(b._points) == 72
    fresh = Bridge("R3", stick_frame="ned", link_timeout=0.0)  # every sector fresh
    fresh.handle(msg("LOCAL_POSITION_NED", x=0.0, y=0.0, vx=0.0, vy=0.0), t)
    for offset in (0.0, 90.0, 180.0, 270.0):
        fresh.handle(quarter(offset), t)
    for x, y in [(0, 1000), (-1000, 1000), (-300, 1000)]:  # E, SE, SSE: clear
        for bridge in (b, fresh):
            bridge.handle(msg("MANUAL_CONTROL", x=x, y=y), t)
        sp, ref = b.tick(t + 0.02), fresh.tick(t + 0.02)
        assert sp.status == "ok" and (sp.vx, sp.vy) == pytest.approx((ref.vx, ref.vy))
    b.handle(msg("MANUAL_CONTROL", x=1000, y=300), t)  # NNE: slides onto east
    sp = b.tick(t + 0.03)
    assert sp.status == "ok (stick masked: no fresh data toward 268-358°)"
    assert sp.vy > 1.0 and math.degrees(math.atan2(sp.vy, sp.vx)) == pytest.approx(87.5)
    b.handle(msg("MANUAL_CONTROL", x=700, y=-700), t)  # straight into it: nothing
    sp = b.tick(t + 0.04)
    assert (sp.vx, sp.vy) == (0.0, 0.0) and "stick masked" in sp.status
    for offset in (270.0,):  # it speaks again: nothing masked
        b.handle(quarter(offset), t + 0.05)
    assert b.unknown == [] and b.tick(t + 0.06).status == "ok"


@settings(max_examples=150, deadline=None)
@given(
    silent=st.lists(st.booleans(), min_size=4, max_size=4),
    offsets=st.lists(st.floats(0.0, 360.0), min_size=4, max_size=4),
    cm=st.lists(st.integers(80, 700), min_size=4, max_size=4),
    stick=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)),
    method=st.sampled_from(["C", "H", "R1", "R2", "R3"]),
)
def test_no_set_point_heads_toward_what_only_a_silent_sector_saw(
    silent, offsets, cm, stick, method
):
    """Property: with any sectors silent, every set-point is zero or has no component
    toward a heading only silent sectors covered (sampled every 0.25° of them)."""
    b = Bridge(method, max_data_age=0.5, stick_frame="ned", link_timeout=0.0)
    for t in (0.0, 0.6):
        b.handle(msg("LOCAL_POSITION_NED", x=0.0, y=0.0, vx=0.0, vy=0.0), t)
        b.handle(msg("MANUAL_CONTROL", x=int(1000 * stick[0]), y=int(1000 * stick[1])), t)
        for i, offset in enumerate(offsets):
            if t == 0.0 or not silent[i]:
                b.handle(quarter(offset, cm[i]), t)
    sp = b.tick(0.61)
    for a, z in b.unknown:
        h = np.radians(np.arange(a, z + 1e-9, 0.25))
        toward = sp.vx * np.cos(h) + sp.vy * np.sin(h)
        assert np.all(toward <= 1e-9 * (1.0 + math.hypot(sp.vx, sp.vy))), sp.status
    if not any(silent):
        assert b.unknown == [] and "masked" not in sp.status


def test_a_hidden_obstacle_behind_a_silent_sector_is_never_approached():
    """Closed loop (the set-points integrated at 100 Hz): a wall post 9 m to the
    north-west, beyond the range (8 m) of the north-west sensor, which reports nothing
    and then falls silent. The pilot pushes toward the post, and 100° either side of it,
    for 4 s (at 5 m/s that would reach it). Once the sensor is silent (0.5 s) the
    distance never falls, yet the vehicle moves: it slides along the clear headings."""
    b = Bridge("R3", max_data_age=0.5, stick_frame="ned", link_timeout=0.0)
    p = np.zeros(2)
    post = 9.0 * np.array([math.cos(math.radians(315.0)), math.sin(math.radians(315.0))])
    nearest, path, masked = [], 0.0, None
    for k in range(400):
        t = 0.01 * k
        b.handle(msg("LOCAL_POSITION_NED", x=p[0], y=p[1], vx=0.0, vy=0.0), t)
        if k % 10 == 0:
            for offset in (0.0, 90.0, 180.0, 270.0):  # nothing within 8 m; NW then silent
                if offset != 270.0 or k == 0:
                    b.handle(quarter(offset, 801), t)
        turn = math.radians(315.0 + 100.0 * math.sin(k / 40.0))
        b.handle(msg("MANUAL_CONTROL", x=int(1000 * math.cos(turn)),
                     y=int(1000 * math.sin(turn))), t)  # fmt: skip
        sp = b.tick(t)
        if masked is None and b.unknown:
            masked, path = k, 0.0
        step = 0.01 * np.array([sp.vx, sp.vy])
        p, path = p + step, path + float(np.linalg.norm(step))
        nearest.append(float(np.linalg.norm(post - p)))
    assert b.unknown == [(267.5, 357.5)] and masked == 51  # 0.5 s after its only message
    after = nearest[masked - 1 :]
    assert min(after) >= after[0] - 1e-9 and path > 1.0


def test_the_sector_table_is_bounded():
    """A sensor sending one 0.5° bin at a new offset every message (no newer one ever
    covers an older one): the table stops at MAX_SECTORS, the rest is ignored and
    counted, and the offsets it could not hold are never taken for free space (they
    were never seen: the law sees the held ones)."""
    b = Bridge("R3", max_data_age=0.5, stick_frame="ned")
    b.handle(msg("LOCAL_POSITION_NED", x=0.0, y=0.0, vx=0.0, vy=0.0), 0.0)
    for i in range(MAX_SECTORS + 40):
        b.handle(msg("OBSTACLE_DISTANCE", distances=[500], increment=1, increment_f=0.5,
                     angle_offset=float(i), min_distance=10, max_distance=800,
                     frame=MAV_FRAME_LOCAL_NED), 0.0)  # fmt: skip
    assert len(b._sectors) == MAX_SECTORS and b.ignored == {"too many sectors": 40}
    assert "256 sectors held" in b.dropped and len(b._points) == MAX_SECTORS


# --- the bridge in 3D ------------------------------------------------------------------------


def _o3(x, y, z, oid=1, lo=0.1, hi=10.0, frame=MAV_FRAME_BODY_FRD):
    return msg("OBSTACLE_DISTANCE_3D", x=x, y=y, z=z, obstacle_id=oid, frame=frame,
               min_distance=lo, max_distance=hi, sensor_type=0)  # fmt: skip


def _state3(b, t, p=(0.0, 0.0, -1.0), v=(0.0, 0.0, 0.0), yaw=0.0):
    b.handle(msg("LOCAL_POSITION_NED", x=p[0], y=p[1], z=p[2], vx=v[0], vy=v[1], vz=v[2]), t)
    b.handle(msg("ATTITUDE", yaw=yaw), t)


def test_3d_stick_axes_points_and_set_points_by_hand():
    """Throttle 500 holds height, 1000 climbs (NED −z), INT16_MAX is unused (0); the yaw
    axis is a yaw rate of ±150 °/s at ±1000; an OBSTACLE_DISTANCE_3D point in BODY_FRD is
    rotated by yaw (1 m ahead at yaw 90° is 1 m east) and placed at the vehicle's height
    plus its z; the law runs in 3D on it."""
    b = Bridge3D("R3", max_data_age=0.5, stick_frame="ned", link_timeout=0.0)
    _state3(b, 0.0, yaw=math.pi / 2)
    assert b.tick(0.0).status == "stale-data"  # no obstacle data yet
    b.handle(_o3(1.0, 0.0, -0.5), 0.0)
    ((point, _),) = b._points3.values()
    assert point == pytest.approx([0.0, 1.0, -1.5])
    for z, r, want_vz, want_yaw in [
        (1000, 0, -5.0, 0.0),
        (500, 1000, 0.0, math.radians(150)),
        (0, -500, 5.0, -math.radians(75)),
        (32767, 0, 0.0, 0.0),
    ]:
        b.handle(msg("MANUAL_CONTROL", x=0, y=0, z=z, r=r), 0.0)
        sp = b.tick(0.01)
        want = command("R3", (0.0, 0.0, want_vz / 5.0), (0.0, 0.0, -1.0), (0.0, 0.0, 0.0),
                       [[0.0, 1.0, -1.5]])  # fmt: skip
        assert (sp.vx, sp.vy, sp.vz) == pytest.approx(tuple(want), abs=1e-12)
        assert sp.yaw_rate == pytest.approx(want_yaw) and sp.status == "ok"
    assert b.type_mask == 1479


def test_the_3d_flight_log_holds_the_vertical_parts(tmp_path):
    """With --dims 3 the log has LOG3_COLUMNS: z, vz (NED), the stick's down part, the
    vertical set-point and the law's, the yaw rate, one row per set-point."""
    import pandas as pd

    from vsrc.adapters.mavlink import LOG3_COLUMNS

    b = Bridge3D("R3", max_data_age=0.5, stick_frame="ned", link_timeout=0.0)
    _state3(b, 0.0, yaw=0.0)
    b.handle(_o3(3.0, 0.0, -0.5), 0.0)
    log = FlightLog(tmp_path / "f.parquet", dims=3)
    for k, z in enumerate((1000, 500, 0)):
        b.handle(msg("MANUAL_CONTROL", x=0, y=0, z=z, r=200), 0.01 * k)
        sp = b.tick(0.01 * k)
        log.write(sp, b, 0.01 * k, b.closest())
    log.close()
    table = pd.read_parquet(tmp_path / "f.parquet")
    assert tuple(table.columns) == LOG3_COLUMNS and len(table) == 3
    assert table["stick_z"].tolist() == pytest.approx([-1.0, 0.0, 1.0])  # climb is NED −z
    assert table["cmd_z"].iloc[0] < 0 < table["cmd_z"].iloc[2]
    assert (table["law_z"] == table["cmd_z"]).all() and (table["yaw_rate"] > 0).all()
    assert (table["z"] == b.height).all() and (table["status"] == "ok").all()


def test_3d_points_are_checked_binned_and_age_out():
    """Bad frames, ranges and values are ignored and counted; of one scan the nearest
    point in a direction bin (5° × 5°) is kept, a newer scan replaces it; the bins bound
    the table whatever is sent; points older than max_data_age are dropped, and with
    none left the data is stale."""
    b = Bridge3D("R3", max_data_age=0.5, stick_frame="ned")
    _state3(b, 0.0)
    b.handle(_o3(1.0, 0.0, 0.0, frame=MAV_FRAME_LOCAL_NED), 0.0)
    b.handle(_o3(20.0, 0.0, 0.0), 0.0)  # beyond max_distance 10 m
    b.handle(_o3(math.nan, 0.0, 0.0), 0.0)
    assert b.ignored == {"bad OBSTACLE_DISTANCE_3D": 3} and not b._points3
    for r in (3.0, 1.0, 2.0):  # one scan, one direction: the nearest
        b.handle(SimpleNamespace(**vars(_o3(r, 0.01, 0.0)), time_boot_ms=7), 0.0)
    assert len(b._points3) == 1 and next(iter(b._points3.values()))[0][0] == pytest.approx(1.0)
    b.handle(SimpleNamespace(**vars(_o3(2.5, 0.01, 0.0)), time_boot_ms=8), 0.1)  # newer
    assert next(iter(b._points3.values()))[0][0] == pytest.approx(2.5)
    rng = np.random.default_rng(0)
    for v in rng.normal(size=(20_000, 3)):  # every direction
        b.handle(_o3(*(2.0 * v / np.linalg.norm(v))), 0.1)
    assert 2_000 < len(b._points3) <= 72 * 36
    b.handle(msg("MANUAL_CONTROL", x=1000, y=0, z=500, r=0), 0.2)
    assert b.tick(0.2).status == "ok"
    _state3(b, 0.7)
    b.handle(msg("MANUAL_CONTROL", x=1000, y=0, z=500, r=0), 0.7)
    late = b.tick(0.7)  # every point older than 0.5 s: dropped, the data stale
    assert late.status == "stale-data" and (late.vx, late.vy, late.vz) == (0.0, 0.0, 0.0)
    assert not b._points3


def test_a_vertical_jump_drops_the_held_points():
    b = Bridge3D("R3", max_data_age=0.5, stick_frame="ned")
    _state3(b, 0.0)
    b.handle(_o3(0.0, 0.0, -1.0), 0.0)
    _state3(b, 0.05, p=(0.0, 0.0, -3.0))  # 2 m up in 50 ms at rest: an estimator reset
    sp = b.tick(0.06)
    assert sp.status.startswith("stale-data: position jumped 2.00 m vertically")
    assert not b._points3 and (sp.vx, sp.vy, sp.vz) == (0.0, 0.0, 0.0)


def test_the_3d_link_sends_vz_and_the_yaw_rate():
    sent = []
    link = BridgeLink.__new__(BridgeLink)
    link.bridge = Bridge3D("C", stick_frame="ned")
    link.conn = SimpleNamespace(mav=SimpleNamespace(
        set_position_target_local_ned_send=lambda *a: sent.append(a)))  # fmt: skip
    link._boot, link.sent, link.on_setpoint = 0.0, 0, None
    link.bridge.vehicle = None
    with contextlib.suppress(AttributeError):  # the bookkeeping after the send: not here
        link._send(Setpoint(0.5, 1.0, 2.0, "ok", (0.0, 0.0), True, 9.0, -3.0, 0.25))
    assert sent[0][4] == 1479 and sent[0][8:11] == (1.0, 2.0, -3.0) and sent[0][15] == 0.25


@pytest.mark.parametrize("method", ["R1", "R2", "R3", "C", "SERVO"])
def test_a_3d_flight_under_a_ceiling_and_at_a_wall_keeps_off_them(method):
    """Closed loop in NED (the point mass, 100 Hz, yaw 0.4 rad so the body rotation is
    exercised): a ceiling 1.2 m above and a wall 2.5 m north, each sent as
    OBSTACLE_DISTANCE_3D points (10 cm grid, those within 3 m, one obstacle_id each);
    the pilot climbs and pushes north-up at full stick for 3 s. R1–R3 never bring the
    sphere within R − 1 mm of them; C does (so the test can fail). A baseline with a 3D
    form flies the same loop through the bridge (SERVO keeps off; CBF, whose barriers
    read only the points sent at 20 Hz, touched the ceiling by 88 mm: docs/mavlink.md)."""
    yaw = 0.4
    g = np.arange(-3.0, 3.0001, 0.1)
    a, c = np.meshgrid(g, g, indexing="ij")
    ceiling = np.column_stack([a.ravel(), c.ravel(), np.full(a.size, -2.2)])  # NED z up 1.2
    wall = np.column_stack([np.full(a.size, 2.5), a.ravel(), -1.0 + c.ravel()])
    scene = np.concatenate([ceiling, wall])
    b = Bridge3D(method, max_data_age=0.5, stick_frame="ned", link_timeout=0.0)
    p, v = np.array([0.0, 0.0, -1.0]), np.zeros(3)
    least = math.inf
    for k in range(300):
        t = 0.01 * k
        _state3(b, t, p=tuple(p), v=tuple(v), yaw=yaw)
        if k % 5 == 0:
            rel = scene - p
            near = np.flatnonzero(np.linalg.norm(rel, axis=1) < 3.0)
            cy, sy = math.cos(yaw), math.sin(yaw)
            for i in near:  # NED → body FRD: rotate by −yaw about z
                n, e, d = rel[i]
                b.handle(_o3(cy * n + sy * e, -sy * n + cy * e, d, oid=int(i)), t)
        b.handle(msg("MANUAL_CONTROL", x=1000 if k > 100 else 0, y=0, z=1000, r=0), t)
        sp = b.tick(t)
        vd = np.array([sp.vx, sp.vy, sp.vz])
        dv = vd - v
        n_dv = np.linalg.norm(dv)
        if n_dv > 35.0 * 0.01:
            dv *= 35.0 * 0.01 / n_dv
        v = v + dv
        p = p + v * 0.01
        least = min(least, float(np.min(np.linalg.norm(scene - p, axis=1))) - 0.2)
    if method == "C":
        assert least < -1e-3
    else:
        assert least >= -1e-3, least


# --- mavlink-sim in 3D -------------------------------------------------------------------


def test_world_to_ned_is_a_rotation_and_turns_headings():
    """NED = world (x, −y, −z): a rotation by 180° about x (determinant +1, its own
    inverse); a world heading θ (counter-clockwise from +x, z up) is the NED yaw −θ."""
    m = np.array([world_to_ned(e) for e in np.eye(3)]).T
    assert np.linalg.det(m) == pytest.approx(1.0) and np.allclose(m @ m, np.eye(3))
    theta = 0.6
    n, e, d = world_to_ned([math.cos(theta), math.sin(theta), 0.0])
    assert (math.atan2(e, n), d) == pytest.approx((-theta, 0.0))
    assert world_to_ned([0.0, 0.0, 2.5]).tolist() == [0.0, 0.0, -2.5]  # up is −z in NED


def test_the_3d_point_mass_and_its_heading_by_hand(room3d):
    """|ΔV| ≤ a_max·dt toward the set-point, then p += v·dt; the yaw integrates the yaw
    rate; a set-point older than the timeout is zero (the vehicle brakes); a non-finite
    one is ignored."""
    v = SimVehicle3D(load_world3d(room3d), yaw=0.2, setpoint_timeout=0.05)
    assert v.position == (1.0, -1.5, -1.0)  # the world start (1, 1.5, 1) in NED
    v.command(1.0, 0.0, -2.0, 0.5, 0.0)
    v.step(0.01)
    want = np.array([1.0, 0.0, -2.0]) * 0.35 / math.sqrt(5.0)  # 35 m/s² for 10 ms
    assert v.velocity == pytest.approx(tuple(want), abs=1e-15)
    assert v.position == pytest.approx((1.0 + 0.01 * want[0], -1.5, -1.0 + 0.01 * want[2]))
    assert v.yaw == pytest.approx(0.205) and v.yaw_rate == 0.5
    v.command(math.nan, 0.0, 0.0, 0.0, 0.01)  # ignored
    assert v.setpoint == (1.0, 0.0, -2.0, 0.5) and v.setpoints == 1
    for _ in range(20):  # past the 50 ms timeout: zero set-point, it brakes to rest
        v.step(0.01)
    assert v.velocity == (0.0, 0.0, 0.0) and v.yaw_rate == 0.0
    assert v.min_clearance == pytest.approx(0.8) and not v.contact  # the floor 1 m below


def test_the_3d_sensor_by_hand_one_nearest_point_per_bin_and_the_slices(room3d):
    """Facing east (NED yaw 90°) at the start: the wall y = 0 (east, 1.5 m) is straight
    ahead (body (1.5, 0, 0)), the wall x = 0 (south, 1 m) on the right (0, 1, 0), the
    ceiling 1.5 m up (z −1.5: BODY_FRD's z is down), the floor 1 m down. Every point lies
    on a surface, within range, one per 10° bin; five slices partition a revolution."""
    world = load_world3d(room3d)
    v = SimVehicle3D(world, yaw=math.pi / 2, max_range=2.5)
    body, bins = v.points3()
    for want in ([1.5, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.5], [0.0, 0.0, 1.0]):
        assert np.min(np.linalg.norm(body - want, axis=1)) < 1e-9, want
    assert len(np.unique(bins)) == len(bins) and np.all(np.linalg.norm(body, axis=1) <= 2.5)
    ned = np.column_stack([-body[:, 1], body[:, 0], body[:, 2]])  # FRD → NED at yaw 90°
    on = distance3(world, world_to_ned(ned) + v.world_position)
    assert np.max(np.abs(on)) < 1e-9
    slices = [v.points3(k, 5)[1] for k in range(5)]
    assert sorted(np.concatenate(slices).tolist()) == sorted(bins.tolist())
    columns = [set((s // v.n_el).tolist()) for s in slices]  # whole azimuth columns each
    assert all(not (a & b) for i, a in enumerate(columns) for b in columns[i + 1 :])
    ring = v.obstacle_distance()  # the horizontal ring: north (bin 0) 3 m off, beyond range
    assert ring["angle_offset"] == 270.0 and ring["distances"][0] == 251
    assert ring["distances"][18] == 150 and ring["distances"][36] == 100  # east, south


class _Wire:
    """A MAVLink connection without sockets: what SimLink3D sends is handed to a bridge
    as messages (floats as float32, as on the wire)."""

    def __init__(self, bridge):
        self.bridge, self.now, self.sent = bridge, 0.0, []

    def _put(self, kind, **fields):
        self.sent.append(kind)
        self.bridge.handle(msg(kind, **{k: float(np.float32(v)) if isinstance(v, float) else v
                                        for k, v in fields.items()}), self.now)  # fmt: skip

    def local_position_ned_send(self, ms, x, y, z, vx, vy, vz):
        self._put("LOCAL_POSITION_NED", x=x, y=y, z=z, vx=vx, vy=vy, vz=vz)

    def attitude_send(self, ms, roll, pitch, yaw, rr, pr, yr):
        self._put("ATTITUDE", yaw=yaw)

    def obstacle_distance_3d_send(self, ms, sensor, frame, oid, x, y, z, lo, hi):
        self._put("OBSTACLE_DISTANCE_3D", time_boot_ms=ms, sensor_type=sensor, frame=frame,
                  obstacle_id=oid, x=x, y=y, z=z, min_distance=lo, max_distance=hi)  # fmt: skip

    def manual_control_send(self, target, x, y, z, r, buttons):
        self._put("MANUAL_CONTROL", target=target, x=x, y=y, z=z, r=r)

    def obstacle_distance_send(self, us, sensor, distances, inc, lo, hi, inc_f, offset, frame):
        self._put("OBSTACLE_DISTANCE", distances=distances, increment=inc, increment_f=inc_f,
                  angle_offset=offset, min_distance=lo, max_distance=hi, frame=frame)  # fmt: skip


def fly3(world, method, seconds, *, stick=(1.0, 0.0, 1.0), bridge_hold=0.0, yaw=0.0,
         ring=False):  # fmt: skip
    """SimLink3D's messages to a Bridge3D in one loop, no sockets: physics at 100 Hz,
    state, 3D slices and stick at 50 Hz (a revolution in 5 slices, 10 Hz), set-points at
    50 Hz; the vehicle holds a set-point 0.5 s, the bridge is told ``bridge_hold``."""
    vehicle = SimVehicle3D(load_world3d(world), yaw=yaw, setpoint_timeout=0.5)
    link = SimLink3D("udpin:127.0.0.1:0", vehicle, stick=lambda t: stick, ring=ring)
    bridge = Bridge3D(method, SENSOR_MARGIN, max_data_age=0.5, link_timeout=bridge_hold)
    wire = _Wire(bridge)
    for k in range(round(seconds / 0.01)):
        t = k * 0.01
        wire.now = t
        if k % 2 == 0:
            link._send_state(wire, t)
            if ring and k % 10 == 0:
                link._send_scan(wire, t)
            sp = bridge.tick(t)
            vehicle.command(sp.vx, sp.vy, sp.vz, sp.yaw_rate, t)
        vehicle.step(0.01)
    return vehicle, bridge, link, wire


def test_what_the_3d_sim_sends_in_a_state_tick(room3d):
    """Position (z, vz), attitude, one slice of OBSTACLE_DISTANCE_3D points (BODY_FRD,
    min 0, max the range, time_boot_ms the slice's), then the stick: climb 0.5 is
    MANUAL_CONTROL z = 750, yaw 0.25 is r = 250; a revolution covers every bin once."""
    sent = []
    mav = SimpleNamespace(
        local_position_ned_send=lambda *a: sent.append(("pos", a)),
        attitude_send=lambda *a: sent.append(("att", a)),
        obstacle_distance_3d_send=lambda *a: sent.append(("o3", a)),
        manual_control_send=lambda *a: sent.append(("stick", a)),
    )
    vehicle = SimVehicle3D(load_world3d(room3d), max_range=4.0)
    link = SimLink3D("udpin:127.0.0.1:0", vehicle, stick=lambda t: (0.5, -0.2, 0.5, 0.25))
    assert link.parts == 5
    for k in range(5):
        link._send_state(mav, 0.02 * k)
    kinds = [kind for kind, _ in sent]
    assert kinds[:2] == ["pos", "att"] and kinds[-1] == "stick"
    assert sent[0][1] == (0, 1.0, -1.5, -1.0, 0.0, 0.0, 0.0)
    points = [a for kind, a in sent if kind == "o3"]
    assert {(a[1], a[2], a[7], a[8]) for a in points} == {(0, 12, 0.0, 4.0)}
    assert sorted({a[0] for a in points}) == [0, 20, 40, 60, 80]  # one time per slice
    assert sorted(a[3] for a in points) == sorted(vehicle.points3()[1].tolist())
    assert [a for kind, a in sent if kind == "stick"][0] == (1, 500, -200, 750, 250, 0)


def test_3d_closed_loop_r3_keeps_off_the_ceiling_and_the_wall_and_c_does_not(room3d):
    """mavlink-sim's vehicle, its 3D points and Bridge3D in one loop (no sockets): full
    stick forward and up in a room, the wall 3 m ahead, the ceiling 1.5 m up. R3's
    set-points never bring the sphere within 1 mm of either (it ends in the corner's
    reach); C (held only by the bridge's braking check, the bridge told a hold of 0)
    goes in, so the test can fail."""
    vehicle, bridge, link, wire = fly3(room3d, "R3", 3.0)
    assert not vehicle.contact and vehicle.min_clearance > -1e-3, vehicle.min_clearance
    x, _, z = vehicle.world_position
    assert x > 3.0 and z > 1.9  # it flew most of the way to both
    assert bridge.ignored == {} and link.points_sent > 1000
    vehicle, *_ = fly3(room3d, "C", 3.0)
    assert vehicle.contact and vehicle.min_clearance < -1e-3


def test_3d_closed_loop_with_a_yaw_rate_and_the_ring(room3d):
    """With a yaw stick the heading turns (0.3 · 150 °/s for 2 s = 90°) and the body
    frame with it; the ring is sent and read too; R3 keeps off every surface."""
    vehicle, bridge, _, wire = fly3(room3d, "R3", 2.0, stick=(0.6, 0.4, 0.6, 0.3), ring=True)
    assert "OBSTACLE_DISTANCE" in wire.sent and bridge._sectors
    assert vehicle.yaw == pytest.approx(math.radians(90.0) - math.radians(45) * 0.02, abs=0.02)
    assert not vehicle.contact and vehicle.min_clearance > -1e-3


def test_the_dialect_has_obstacle_distance_3d():
    """The links use the ardupilotmega dialect: OBSTACLE_DISTANCE_3D (ArduPilot's; not in
    common) is encoded and parsed back (with common, a socket saw no 3D points)."""
    from vsrc.adapters.mavlink import mavlink

    dialect = mavlink().mavlink
    enc = dialect.MAVLink(None, srcSystem=1, srcComponent=1)
    enc.robust_parsing = True
    buf = enc.obstacle_distance_3d_encode(7, 0, 12, 3, 1.5, -0.25, 0.5, 0.0, 8.0).pack(enc)
    dec = dialect.MAVLink(None)
    (m,) = dec.parse_buffer(buf)
    assert (m.get_type(), m.time_boot_ms, m.frame, m.x, m.y, m.z) == (
        "OBSTACLE_DISTANCE_3D",
        7,
        12,
        1.5,
        -0.25,
        0.5,
    )


@pytest.mark.slow
def test_3d_loopback_r3_keeps_off_the_ceiling_and_the_wall_and_c_hits(room3d):
    """Bridge3D (R3) and `mavlink-sim --dims 3`'s vehicle over loopback UDP in two
    threads, 3 s of full stick forward and up in the room: no contact (clearance ≥ −1 mm);
    C with the same stick (the bridge told a hold of 0) hits. Set-points carry type mask
    1479; the 3D points come through the socket (the dialect)."""
    for method, hits in (("R3", False), ("C", True)):
        vehicle = SimVehicle3D(load_world3d(room3d), setpoint_timeout=0.5)
        masks: set[int] = set()

        def heard(m, t, masks=masks):
            if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
                masks.add(m.type_mask)

        sim = SimLink3D("udpin:127.0.0.1:0", vehicle, stick=lambda t: (1.0, 0.0, 1.0),
                        echo=lambda s: None, on_message=heard)  # fmt: skip
        sim.connect()
        bridge = Bridge3D(method, SENSOR_MARGIN, max_data_age=0.5, link_timeout=0.0)
        bridge.warm_up()
        link = BridgeLink(f"udpout:127.0.0.1:{sim.port}", bridge, echo=lambda s: None)
        threads = [threading.Thread(target=sim.run, args=(3.0,)),
                   threading.Thread(target=link.run, args=(3.0,))]  # fmt: skip
        for th in threads:
            th.start()
        for th in threads:
            th.join(timeout=15)
            assert not th.is_alive()
        assert vehicle.contact == hits, (method, vehicle.min_clearance)
        assert masks == {1479}
        assert sim.points_sent > 1000 and bridge.ignored == {}
        if not hits:
            assert vehicle.min_clearance >= -1e-3
            x, _, z = vehicle.world_position
            assert x > 3.0 and z > 1.9


def test_mavlink_sim_3d_options_are_checked_in_one_line(room3d, tmp_path):
    """A 3D world without --dims 3, a 2D vehicle or --a-max in 3D, a climb axis or --ring
    in 2D, a bad stick or stick file: one line, exit 2; a 2D world with --dims 3 is
    lifted and flies (0.2 s)."""
    from click.testing import CliRunner

    from vsrc.cli import main

    base = ["mavlink-sim", "--listen", "udpin:127.0.0.1:0", "--duration", "0.2"]
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,z\n0,1,0,up\n")
    cases = (
        (["--world", "low-beam"], "low-beam is a 3D world (schema 2): fly it with --dims 3"),
        (["--world", str(room3d)], "is a 3D world (schema 2): fly it with --dims 3"),
        (["--world", "low-beam", "--dims", "3", "--vehicle", "lag"], "the other vehicles are 2D"),
        (["--world", "low-beam", "--dims", "3", "--a-max", "9"], "'--a-max'"),
        (["--stick", "1,0,1"], "has a climb or yaw axis: give X,Y, or fly --dims 3"),
        (["--ring"], "is for --dims 3"),
        (["--dims", "3", "--stick", "1,0,1,0,0"], "is not X,Y, X,Y,Z or X,Y,Z,R"),
        (["--dims", "3", "--stick", "1,nan,0"], "must be finite numbers"),
        (["--dims", "3", "--stick-file", str(bad)], "t,x,y,z must be finite numbers"),
        (["--dims", "3", "--world", "nowhere"], "no built-in world 'nowhere'"),
    )
    for extra, text in cases:
        out = CliRunner().invoke(main, base + extra)
        assert out.exit_code == 2 and text in out.output, (extra, out.output)
        errors = [s for s in out.output.splitlines() if s.startswith("Error")]
        assert "Traceback" not in out.output and len(errors) == 1 and text in errors[0]
    fly = ["--dims", "3", "--world", "hallway-1", "--ring", "--stick", "1,0,0.5,0.1",
           "--vehicle", "point-mass:a_max=20"]  # fmt: skip
    out = CliRunner().invoke(main, [*base, *fly])
    assert out.exit_code == 0, out.output
    assert "hallway-1 in 3D (NED = world x, -y, -z)" in out.output
    assert "end: position 2.000,3.000,1.000 m (world, z up)" in out.output  # the lifted start


def test_a_3d_stick_file_reads_z_and_r_when_present(tmp_path):
    from vsrc.cli.adapters import _stick_file

    path = tmp_path / "s.csv"
    path.write_text("t,x,y,z\n0,1,0,0.5\n2,0,0.25,-1\n")
    stick = _stick_file(path, 3)
    assert stick(1.0) == (1.0, 0.0, 0.5, 0.0) and stick(2.0) == (0.0, 0.25, -1.0, 0.0)
    assert stick(2.5) is None and _stick_file(path)(1.0) == (1.0, 0.0)  # 2D: t,x,y only


@pytest.mark.slow
def test_cli_mavlink_and_mavlink_sim_in_3d_as_processes(room3d, tmp_path):
    """`vsrc mavlink-sim --dims 3 --stick-file` (forward and up) and `vsrc mavlink --dims
    3` over loopback: R3 keeps the vehicle off the ceiling and the wall."""
    import socket
    import subprocess
    import sys

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    sock.close()
    script = tmp_path / "stick.csv"
    script.write_text("t,x,y,z\n0,1.0,0.0,1.0\n30,1.0,0.0,1.0\n")
    vsrc = [sys.executable, "-c", "from vsrc.cli import main; main()"]
    sim = subprocess.Popen(
        [*vsrc, "mavlink-sim", "--listen", f"udpin:127.0.0.1:{port}", "--world", str(room3d),
         "--dims", "3", "--stick-file", str(script), "--duration", "6.5"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        bridge = subprocess.run(
            [*vsrc, "mavlink", "--connect", f"udpout:127.0.0.1:{port}", "--dims", "3",
             "--link-timeout", "0.5", "--duration", "4.5"],
            capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        out, err = sim.communicate(timeout=60)
    finally:
        if sim.poll() is None:
            sim.kill()
    assert bridge.returncode == 0, bridge.stderr
    assert "status: ok" in bridge.stdout
    assert sim.returncode == 0, err
    end = [s for s in out.splitlines() if s.startswith("end:")][0]
    assert "contact no" in end, end
    x, _, z = (float(v) for v in end.split("position ")[1].split(" m")[0].split(","))
    assert x > 2.5 and z > 1.9, end  # flew up to the ceiling and on toward the wall
