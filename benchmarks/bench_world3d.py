"""Speed of the 3D geometry: rays per second of the sensors, and the perfect map in 3D.

Run with ``python benchmarks/bench_world3d.py``. Nothing is asserted; every figure is
the best of several repeats, and the ratios are measured in the same run, which holds
better than absolute times on a shared machine.

1. *Rays per second* of :class:`~vsrc.sim.sensors3d.DepthCamera` (848 × 480 and
   downsampled) and :class:`~vsrc.sim.sensors3d.Lidar3D` (VLP-16, 0.2° and 0.4°) in
   three built-in worlds of growing size (16, 10 and 26 primitives), the whole
   ``scan`` (cast, noise, dropout, points) and the compiled cast alone.
2. *The perfect map in 3D*: :func:`~vsrc.sim.world3d.obstacle_points3`'s points and
   time along a route, at rest and at 3 m/s, for lattice steps of 5, 10 and 20 cm, and
   the 3D law's call (R3) on those points.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

import vsrc
from vsrc.sim import _raycast as K
from vsrc.sim.sensors3d import DepthCamera, DepthCameraParams, Lidar3D, Lidar3DParams
from vsrc.sim.world3d import load_world3d, obstacle_points3

REPEATS = 5


def best(fn, repeats=REPEATS):
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def sensors(worlds):
    rng = np.random.default_rng(0)
    rows = []
    setups = [
        ("D435 848×480", lambda w: DepthCamera(w)),
        ("D435 /4 (212×120)", lambda w: DepthCamera(w, DepthCameraParams(downsample=4))),
        ("D435 /8 (106×60)", lambda w: DepthCamera(w, DepthCameraParams(downsample=8))),
        ("VLP-16 0.2°", lambda w: Lidar3D(w)),
        ("VLP-16 0.4°", lambda w: Lidar3D(w, Lidar3DParams(azimuth_step=0.4))),
    ]
    for name in worlds:
        world = load_world3d(name)
        p = np.asarray(world.route[len(world.route) // 2], dtype=float)
        for label, make in setups:
            s = make(world)
            dirs = s.directions()
            rng_ = getattr(s, "_cast_range", s.params.max_range)
            K.cast(p, dirs, world.geometry.prims, rng_)  # compile
            t_cast, _ = best(lambda: K.cast(p, dirs, world.geometry.prims, rng_))  # noqa: B023
            t_scan, scan = best(lambda: s.scan(p, rng))  # noqa: B023
            rows.append(
                (name, len(world.geometry.prims), label, s.n_rays, t_cast, t_scan, len(scan.points))
            )
    print("\n| world (primitives) | sensor | rays | cast | rays/s (cast) | scan | returns |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for name, n_prims, label, n, tc, ts, m in rows:
        print(
            f"| {name} ({n_prims}) | {label} | {n:,} | {tc * 1e3:.2f} ms | "
            f"{n / tc / 1e6:.1f} M | {ts * 1e3:.2f} ms | {m:,} |"
        )


def perfect_map(worlds):
    print("\n| world | speed | spacing | points (median, max) | obstacle_points3 | R3 3D call |")
    print("|---|---:|---:|---:|---:|---:|")
    for name in worlds:
        world = load_world3d(name)
        route = world.route
        ts = np.linspace(0, 1, 9)[1:-1]
        legs = np.diff(route, axis=0)
        lengths = np.linalg.norm(legs, axis=1)
        s = np.concatenate([[0], np.cumsum(lengths)])
        poses = []
        for t in ts:
            k = min(int(np.searchsorted(s, t * s[-1]) - 1), len(legs) - 1)
            f = (t * s[-1] - s[k]) / lengths[k]
            poses.append((route[k] + f * legs[k], legs[k] / lengths[k]))
        for speed in (0.0, 3.0):
            for spacing in (0.05, 0.1, 0.2):
                counts, t_map, t_law = [], [], []
                for p, u in poses:
                    v = speed * u
                    obstacle_points3(world, p, v, spacing=spacing)
                    tm, q = best(lambda: obstacle_points3(world, p, v, spacing=spacing))  # noqa: B023
                    vsrc.command("R3", (1.0, 0.0, 0.1), p, v, q)
                    tl, _ = best(lambda: vsrc.command("R3", (1.0, 0.0, 0.1), p, v, q))  # noqa: B023
                    counts.append(len(q))
                    t_map.append(tm)
                    t_law.append(tl)
                print(
                    f"| {name} | {speed:g} m/s | {spacing * 100:g} cm | "
                    f"{int(np.median(counts)):,}, {max(counts):,} | "
                    f"{np.median(t_map) * 1e3:.2f} ms | {np.median(t_law) * 1e3:.2f} ms |"
                )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", default="hallway-1-3d,window,warehouse")
    args = parser.parse_args()
    worlds = args.worlds.split(",")
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}")
    sensors(worlds)
    perfect_map(worlds)


if __name__ == "__main__":
    main()
