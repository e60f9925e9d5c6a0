"""Speed of the simulator: simulated time ÷ wall time for single trials, one core.

Run with ``make bench`` (or ``python benchmarks/bench_sim.py``). Each row flies the
default synthetic pilot through a built-in world under one method, with the
perfect map (every wall sampled at 1 cm, about 12,000 points) or the simulated
LIDAR, and reports the trial's simulated duration divided by the wall time of
``run_trial`` (median of repeats). Nothing is asserted.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from pathlib import Path

from vsrc.pilots.synthetic import SyntheticPilot
from vsrc.sim.lidar import LidarParams
from vsrc.sim.trial import run_trial
from vsrc.sim.world import load_world


def measure(world, method, sensor=None, repeats=3, seed=1):
    speeds, durations, per_tick = [], [], []
    for r in range(repeats):
        t0 = time.perf_counter()
        trial = run_trial(world, method, SyntheticPilot(), seed=seed + r, max_time=300,
                          sensor=sensor)  # fmt: skip
        wall = time.perf_counter() - t0
        sim = float(trial.log["t"].iloc[-1])
        speeds.append(sim / wall)
        durations.append(sim)
        per_tick.append(wall / max(len(trial.log), 1) * 1e6)
    return statistics.median(speeds), statistics.median(durations), statistics.median(per_tick)


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="write the Markdown table here too")
    args = ap.parse_args(argv)
    run_trial("hallway-1", "R3", SyntheticPilot(), seed=0, max_time=2)  # compile / load caches
    rows = [
        "| world | method | sensor | trial [s] | µs per tick | × real time |",
        "|---|---|---|---:|---:|---:|",
    ]
    cases = [(w, m, None) for w in ("hallway-1", "hallway-3") for m in ("C", "R1", "R3")]
    cases += [("hallway-1", "R3", LidarParams())]
    for name, method, sensor in cases:
        speed, duration, tick = measure(load_world(name), method, sensor)
        label = "map" if sensor is None else "lidar (360 beams, 20 Hz)"
        rows.append(f"| {name} | {method} | {label} | {duration:.1f} | {tick:.0f} | {speed:.0f}× |")
        print(rows[-1], flush=True)
    machine = f"{platform.processor() or platform.machine()}, Python {platform.python_version()}"
    table = "\n".join(rows) + f"\n\nMachine: {machine}, one core.\n"
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table)
    return table


if __name__ == "__main__":
    main()
