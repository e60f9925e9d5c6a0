"""The laws in 3D: one ``vsrc.command`` call and one ``RateController(dims=3).step``
with a new scan, beside the 2D call on the same points' x, y, in one run (the ratios
matter on a shared machine, not the µs). Run with ``python benchmarks/bench_law3d.py``.

The points are uniform in a 10 m cube with the robot at its centre, stick (1, 0.2,
0.1), velocity (2, 0.5, 0.3) [m/s] (docs/performance.md, "The laws in 3D")."""

from __future__ import annotations

import time

import numpy as np

from vsrc import RateController, command


def best(f, number=200, repeat=7) -> float:
    """The best of ``repeat`` runs of ``number`` calls [µs a call]."""
    f()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            f()
        times.append((time.perf_counter() - t0) / number * 1e6)
    return min(times)


def main() -> None:
    rng = np.random.default_rng(0)
    P, p, V = (1.0, 0.2, 0.1), (0.0, 0.0, 0.0), (2.0, 0.5, 0.3)
    print("| points | R1, 3D | R3, 3D | R3 3D step | 2D `command` (R3) | R3 3D / 2D |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n in (1_080, 10_000):
        Q = np.ascontiguousarray(rng.uniform(-5.0, 5.0, (n, 3)))
        Q2 = np.ascontiguousarray(Q[:, :2])
        ctl = RateController("R3", dims=3)
        r1 = best(lambda: command("R1", P, p, V, Q))  # noqa: B023
        r3 = best(lambda: command("R3", P, p, V, Q))  # noqa: B023
        step = best(lambda: ctl.step(P, p, V, Q))  # noqa: B023
        two = best(lambda: command("R3", P[:2], p[:2], V[:2], Q2))  # noqa: B023
        print(f"| {n:,} | {r1:.1f} µs | {r3:.1f} µs | {step:.1f} µs | {two:.1f} µs | "
              f"{r3 / two:.1f} |")  # fmt: skip


if __name__ == "__main__":
    main()
