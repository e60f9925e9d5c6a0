"""Speed of the core laws against the plain reference, measured in one run.

Run with ``make bench`` (or ``python benchmarks/bench_core.py``). Prints a Markdown
table and, with ``--out FILE``, writes it there. Times are medians of repeated
blocks of calls; speed-ups are ratios within this run, so they hold on a noisy,
shared machine better than the absolute times. Nothing here is asserted.

Workloads
---------
* ``command`` at N random points: uniform in a 16 m square around a robot at the
  origin moving at (2, 0.5) m/s, none inside the critical region (a robot inside
  an obstacle stops at once and would flatter the figures).
* ``RateController.step`` with a static map of about 10⁶ points: a 100 m × 100 m
  building of 2 m rooms, every wall sampled at 1 cm (the perfect-map sensor),
  stepped from random positions at least 0.3 m from the walls with random
  velocities up to 5 m/s, plus a 1,080-point live scan for the scan+map figure.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for tests.core.reference

from tests.core.reference import reference_command  # noqa: E402
from vsrc import RateController, command  # noqa: E402

STICK, POS, VEL = (0.8, 0.3), (0.0, 0.0), (2.0, 0.5)


def per_call(fn, min_time: float = 0.2, blocks: int = 5) -> float:
    """Median seconds per call of ``fn()`` over ``blocks`` blocks of ~``min_time`` s."""
    fn()
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        dt = time.perf_counter() - t0
        if dt >= min_time / blocks:
            break
        n *= 2
    times = []
    for _ in range(blocks):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        times.append((time.perf_counter() - t0) / n)
    return statistics.median(times)


def random_points(n: int, rng) -> np.ndarray:
    q = rng.uniform(-8, 8, (2 * n + 100, 2))
    keep = np.hypot(q[:, 0], q[:, 1]) > 0.5  # outside the critical region (R + b < 0.3 m)
    return np.ascontiguousarray(q[keep][:n])


def building_map(size: float = 100.0, room: float = 2.0, spacing: float = 0.01) -> np.ndarray:
    lines = np.arange(0.0, size + room / 2, room)
    along = np.arange(0.0, size + spacing / 2, spacing)
    xs = [np.column_stack([np.full_like(along, x), along]) for x in lines]
    ys = [np.column_stack([along, np.full_like(along, y)]) for y in lines]
    return np.concatenate(xs + ys)


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="write the Markdown table here too")
    ap.add_argument("--quick", action="store_true", help="short timing blocks")
    args = ap.parse_args(argv)
    min_time = 0.05 if args.quick else 0.3
    rng = np.random.default_rng(0)
    rows = [
        "| workload | N | vsrc [µs/call] | reference [µs/call] | speed-up |",
        "|---|---:|---:|---:|---:|",
    ]
    for method in ("R1", "R3"):
        for n in (72, 1_080, 10_000, 100_000):
            q = random_points(n, rng)
            fast = per_call(lambda q=q, m=method: command(m, STICK, POS, VEL, q), min_time)
            ref = per_call(lambda q=q, m=method: reference_command(m, STICK, POS, VEL, q), min_time)
            rows.append(
                f"| `command` {method} | {n:,} | {fast * 1e6:.1f} | {ref * 1e6:.1f} "
                f"| {ref / fast:.0f}× |"
            )
            print(rows[-1], flush=True)

    map_ = building_map()
    t0 = time.perf_counter()
    controllers = {m: RateController(m, obstacles=map_) for m in ("R1", "R3")}
    build = (time.perf_counter() - t0) / 2
    # Random states in the rooms, at least 0.3 m from every wall (walls every 2 m).
    states = []
    while len(states) < 200:
        p = rng.uniform(0.3, 99.7, 2)
        if np.all(np.abs((p + 1.0) % 2.0 - 1.0) >= 0.3):
            states.append((rng.uniform(-1, 1, 2), p, rng.uniform(-5, 5, 2) * rng.uniform(0, 1)))
    scan_offsets = random_points(1_080, rng) * 0.5
    for method, ctl in controllers.items():
        i = iter(range(10**12))

        def step(ctl=ctl, i=i):
            s, p, v = states[next(i) % len(states)]
            return ctl.step(s, p, v)

        def step_scan(ctl=ctl, i=i):
            s, p, v = states[next(i) % len(states)]
            return ctl.step(s, p, v, scan_offsets + p)

        # The reference on the full 10⁶-point map, a few calls only.
        s, p, v = states[0]
        ref = per_call(lambda s=s, p=p, v=v, m=method: reference_command(m, s, p, v, map_), 0.5, 3)
        fast = per_call(step, min_time)
        rows.append(
            f"| `RateController.step` {method}, map | {len(map_):,} | {fast * 1e6:.1f} | "
            f"{ref * 1e6:.0f} | {ref / fast:.0f}× |"
        )
        print(rows[-1], flush=True)
        fast = per_call(step_scan, min_time)
        rows.append(
            f"| `RateController.step` {method}, map + 1,080-point scan | {len(map_) + 1080:,} | "
            f"{fast * 1e6:.1f} | — | — |"
        )
        print(rows[-1], flush=True)
    machine = f"{platform.processor() or platform.machine()}, Python {platform.python_version()}"
    footer = f"\nMap index build (10⁶ points): {build:.2f} s. Machine: {machine}.\n"
    table = "\n".join(rows) + "\n" + footer
    print(footer)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table)
    return table


if __name__ == "__main__":
    main()
