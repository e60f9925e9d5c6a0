"""Speed of the five baseline filters beside R3, one tick each, in the same run.

Run with ``python benchmarks/bench_baselines.py``. Two workloads, 1,080 points each:
a 360-beam-like scan of random points around the robot (as ``bench_core``), and the
hallway walls sampled at 1 cm near the robot. Every filter sees the same states;
each figure is the best of several timing blocks of ``vsrc.core.baselines.step``
(for the baselines) and ``vsrc.command`` (for R3). Nothing is asserted.
"""

from __future__ import annotations

import argparse
import timeit
from pathlib import Path

import numpy as np

from vsrc import command
from vsrc.core.baselines import BASELINES, step
from vsrc.sim.sensors import sample_walls
from vsrc.sim.world import load_world

N = 1080


def workloads() -> dict[str, tuple]:
    rng = np.random.default_rng(0)
    scan = rng.uniform(-8.0, 8.0, (4 * N, 2))
    scan = np.ascontiguousarray(scan[np.hypot(*scan.T) > 0.8][:N])
    walls = sample_walls(load_world("hallway-1"))
    p = np.array([9.0, 5.0])
    near = walls[np.argsort(np.hypot(*(walls - p).T))[:N]]
    return {
        "scan": ((0.6, 0.3), (0.0, 0.0), (2.0, 0.5), scan),
        "hallway": ((1.0, 0.0), tuple(p), (2.0, 0.0), np.ascontiguousarray(near)),
    }


def per_call(fn, repeats=5, number=2000) -> float:
    fn()
    return min(timeit.repeat(fn, number=number, repeat=repeats)) / number * 1e6


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="write the Markdown table here too")
    args = ap.parse_args(argv)
    cases = workloads()
    rows = ["| filter | scan [µs] | hallway [µs] | ÷ R3 (scan) | ÷ R3 (hallway) |",
            "|---|---:|---:|---:|---:|"]  # fmt: skip
    r3 = {k: per_call(lambda a=a: command("R3", *a)) for k, a in cases.items()}
    rows.append(f"| R3 (`vsrc.command`) | {r3['scan']:.1f} | {r3['hallway']:.1f} | 1.0 | 1.0 |")
    for name in BASELINES:
        t = {k: per_call(lambda a=a, n=name: step(n, *a)) for k, a in cases.items()}
        rows.append(
            f"| {name} | {t['scan']:.1f} | {t['hallway']:.1f} | {t['scan'] / r3['scan']:.1f} "
            f"| {t['hallway'] / r3['hallway']:.1f} |"
        )
    table = "\n".join(rows) + "\n"
    print(table)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table)
    return table


if __name__ == "__main__":
    main()
