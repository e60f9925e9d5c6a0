"""Latency and output rate of the MAVLink bridge (``vsrc mavlink``) over loopback UDP.

Run with ``python benchmarks/bench_mavlink.py`` (needs ``vsrc[mavlink]``). A bench
"vehicle" (plain pymavlink on ``udpin:127.0.0.1:0``) streams HEARTBEAT (1 Hz),
LOCAL_POSITION_NED and ATTITUDE (50 Hz), OBSTACLE_DISTANCE (10 Hz, 72 bins with an
obstacle 3 m to the right, out of the set-points' way, so that the bridge's
link-timeout check runs but does not cut them) and MANUAL_CONTROL (about 20 Hz, at
random 40–60 ms intervals so that it is not phase-locked to the bridge's tick, a new x
value each message); the bridge
(:class:`vsrc.adapters.mavlink.BridgeLink`, method C so that each set-point's vx names
the stick it came from, ``vx = S_c·x/1000``) runs in a thread and sends
SET_POSITION_TARGET_LOCAL_NED at ``--rate``.

*Latency* = time from sending a MANUAL_CONTROL to receiving the first set-point that
carries it, both on the bench's monotonic clock; it includes the wait for the
bridge's next tick (the bridge sends at a fixed rate, not per message), so its median
is about half a tick. *Rate* = set-points received per second, and the spread of the
intervals between them. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import platform
import threading
import time
from pathlib import Path

import numpy as np

from vsrc.adapters.mavlink import (
    MAV_FRAME_BODY_FRD,
    Bridge,
    BridgeLink,
    mavlink,
)


def measure(rate: float, seconds: float, method: str = "C") -> dict:
    mavutil = mavlink()
    vehicle = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=1, source_component=1)
    port = vehicle.port.getsockname()[1]
    bridge = Bridge(method, max_data_age=0.5, stick_frame="ned")
    bridge.warm_up()
    link = BridgeLink(f"udpout:127.0.0.1:{port}", bridge, rate=rate, echo=lambda s: None)
    stop = threading.Event()
    thread = threading.Thread(target=link.run, kwargs={"stop": stop, "duration": seconds + 5})
    thread.start()
    clock = time.monotonic
    sent: dict[float, float] = {}  # expected vx -> send time
    latencies: list[float] = []
    arrivals: list[float] = []
    bins = [801] * 72  # max_distance + 1: no obstacle
    bins[18] = 300  # 90° right of the heading: east, beside the northward set-points
    start = clock()
    next_state = next_scan = next_stick = next_beat = start
    k = 0
    rng = np.random.default_rng(0)
    mav = vehicle.mav
    while clock() - start < seconds:
        now = clock()
        if now >= next_beat:
            mav.heartbeat_send(2, 0, 0, 0, 4)
            next_beat += 1.0
        if now >= next_state:
            mav.local_position_ned_send(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            mav.attitude_send(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            next_state += 0.02
        if now >= next_scan:
            mav.obstacle_distance_send(0, 0, bins, 5, 10, 800, 5.0, 0.0, MAV_FRAME_BODY_FRD)
            next_scan += 0.1
        if now >= next_stick and now - start > 1.0:  # after the link is up
            x = 100 + 7 * (k % 100)
            k += 1
            mav.manual_control_send(1, x, 0, 500, 0, 0)
            sent[round(5.0 * x / 1000.0, 6)] = clock()
            next_stick += rng.uniform(0.04, 0.06)  # not phase-locked to the bridge's tick
        while (msg := vehicle.recv_match(blocking=False)) is not None:
            if msg.get_type() != "SET_POSITION_TARGET_LOCAL_NED":
                continue
            t = clock()
            arrivals.append(t)
            t_sent = sent.pop(round(msg.vx, 6), None)
            if t_sent is not None:
                latencies.append(t - t_sent)
        vehicle.select(0.001)
    stop.set()
    thread.join(timeout=10)
    vehicle.close()
    window = [t for t in arrivals if t - start > 1.5]
    gaps = np.diff(window) if len(window) > 1 else np.array([np.nan])
    lat = np.array(latencies) * 1e3
    return {
        "rate": rate,
        "n": len(lat),
        "median_ms": float(np.median(lat)) if len(lat) else float("nan"),
        "p95_ms": float(np.percentile(lat, 95)) if len(lat) else float("nan"),
        "max_ms": float(lat.max()) if len(lat) else float("nan"),
        "achieved_hz": (len(window) - 1) / (window[-1] - window[0]) if len(window) > 1 else 0.0,
        "gap_p95_ms": float(np.percentile(gaps, 95) * 1e3),
        "gap_max_ms": float(np.max(gaps) * 1e3),
    }


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", default="50,200", help="set-point rates to measure [Hz]")
    ap.add_argument("--seconds", type=float, default=16.0, help="per rate [s]")
    ap.add_argument("--out", type=Path, help="write the Markdown table here too")
    args = ap.parse_args(argv)
    rows = [measure(float(r), args.seconds) for r in args.rates.split(",")]
    lines = [
        f"Bridge latency and rate, loopback UDP, {platform.python_implementation()} "
        f"{platform.python_version()}, {platform.machine()}",
        "",
        "| --rate [Hz] | messages | latency median [ms] | p95 [ms] | max [ms] "
        "| achieved rate [Hz] | interval p95 [ms] | interval max [ms] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['rate']:g} | {r['n']} | {r['median_ms']:.1f} | {r['p95_ms']:.1f} | "
            f"{r['max_ms']:.1f} | {r['achieved_hz']:.1f} | {r['gap_p95_ms']:.1f} | "
            f"{r['gap_max_ms']:.1f} |"
        )
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    return text


if __name__ == "__main__":
    main()
