"""The 3D guarantee attacked in the built-in 3D worlds (docs/method.md §15, "In the 3D
worlds"): R1, R2, R3 (and C, which must hit) fly the paper's point mass in space
(|ΔV| ≤ a_max·dt) under adversarial stick programs, through ``RateController(dims=3)``
fed the perfect 3D map of the world (``vsrc.sim.world3d.obstacle_points3``) every tick.
A trial is a contact when the centre comes closer than R − 1 mm to a surface
(``distance3``).

The baselines' 3D forms (docs/baselines.md, "In 3D": PX4-CP, AP-AVOID, SERVO, CBF,
CBF-ECBF) fly the same programs through the same ``Flight3D``, each fed the perfect map
within its sensor's range, :data:`BASELINE_RANGE` (8 m, the range of the 2D baselines'
sensor), every tick (the laws' map stops at the law's reach, which is shorter than what
PX4's and ArduPilot's braking reads), and with its own point-mass sizing (no vehicle
options: those are the laws').

Programs, from the world's start: full stick (each axis in [-1, 1]) toward each target
for 6 s (straight at it, through whatever lies between); the 26 directions of a cube for
3 s; level flight for 0.8 s then a turn up, down or into a diagonal; and three random
programs (a new stick every 0.3 s). Run ``python experiments/attack3d.py [--worlds a,b]
[--methods R1,R2,R3,C,PX4-CP,...] [--jobs 2]``; it prints a table (contacts / trials,
least clearance [mm]) and writes ``out/attack3d.csv``.

``--vehicle`` flies another vehicle's 3D form instead of the point mass
(``vsrc.sim.vehicles3d``: ``lag``, ``px4-like``, ``rotorpy:hummingbird``, at their
default parameters) with its recommended options in 3D (``recommended(vehicle,
dims=3)``; docs/vehicles.md, "In 3D").
"""

from __future__ import annotations

import argparse
import csv
import itertools
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

DT = 0.01
VEHICLES = ("point-mass", "lag", "px4-like", "rotorpy:hummingbird")
"""The vehicles flown (their 3D forms, ``vsrc.sim.vehicles3d``, at their default
parameters, with their recommended 3D options)."""

from vsrc.engine.flight3d import BASELINE_RANGE  # noqa: E402  (8 m: a baseline's sensor range)


class PerfectMap3D:
    """The perfect 3D map as a sensor that a baseline's ``Flight3D`` reads every tick:
    ``obstacle_points3`` within :data:`BASELINE_RANGE` of the robot (the exact closest
    points and the 10 cm lattice), with the scan's time (so ``max_data_age``, three
    periods, never stops it)."""

    period = DT

    def __init__(self, world):
        self.world = world

    def scan(self, position, rng=None, yaw=0.0, t=0.0):
        from types import SimpleNamespace

        from vsrc.sim.world3d import obstacle_points3

        return SimpleNamespace(points=obstacle_points3(self.world, position, reach=BASELINE_RANGE))


def programs(world, seed: int = 0) -> list[tuple[str, list]]:
    """The adversarial stick programs for ``world`` (name, [(seconds, stick), …])."""
    out = []
    for i, target in enumerate(world.targets):
        e = np.asarray(target.center, float) - world.start
        e = e / np.max(np.abs(e))
        out.append((f"at target {i + 1}", [(6.0, tuple(e))]))
    for s in itertools.product((-1.0, 0.0, 1.0), repeat=3):
        if any(s):
            out.append((f"constant {s}", [(3.0, s)]))
    level = ((1, 0, 0), (0, 1, 0), (-1, 0, 0), (0, -1, 0))
    turns = ((0, 0, 1), (0, 0, -1), (1, 1, 1), (1, -1, -1))
    for a, b in itertools.product(level, turns):
        out.append((f"level {a} then {b}", [(0.8, a), (2.0, b)]))
    rng = np.random.default_rng(seed)
    for k in range(3):
        out.append((f"random {k}", [(0.3, tuple(rng.uniform(-1, 1, 3))) for _ in range(10)]))
    return out


def fly(world_name: str, method: str, program: list, vehicle: str = "point-mass") -> float:
    """The least clearance [m] (distance to a surface less R) over one program, flown by
    :class:`vsrc.engine.flight3d.Flight3D` (the stick given in the world frame, each
    axis in [-1, 1]: ``tick_world``) on ``vehicle`` with its recommended options
    (docs/vehicles.md; the paper's for the point mass). A baseline (``vsrc.baselines.
    FILTERS3``) flies with none of those options and reads :class:`PerfectMap3D`."""
    from vsrc.baselines import FILTERS3
    from vsrc.engine.flight3d import Flight3D
    from vsrc.sim.vehicle_options import recommended
    from vsrc.sim.world3d import load_world3d

    world = load_world3d(world_name)
    options = recommended(vehicle, dims=3)
    if method in FILTERS3:
        flight = Flight3D(world, method, options.params(), vehicle=vehicle,
                          sensor=PerfectMap3D(world))  # fmt: skip
    else:
        flight = Flight3D(world, method, options.params(), vehicle=vehicle,
                          controller_options=options.controller_options())  # fmt: skip
    least = flight.clearance
    for seconds, stick in program:
        for _ in range(int(round(seconds / DT))):
            flight.tick_world(stick)
            least = min(least, flight.clearance)
    return least


def _job(args):
    world, method, name, program, vehicle = args
    return world, method, name, fly(world, method, program, vehicle)


def main() -> None:
    from vsrc.sim.world3d import load_world3d, world3d_names

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--worlds", default=",".join(world3d_names()))
    ap.add_argument("--methods", default="R1,R2,R3,C",
                    help="laws and/or baselines with a 3D form (PX4-CP, AP-AVOID, SERVO, "
                         "CBF, CBF-ECBF)")  # fmt: skip
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--vehicle", default="point-mass", choices=VEHICLES)
    ap.add_argument("--out", default="out/attack3d.csv")
    a = ap.parse_args()
    worlds = [w for w in a.worlds.split(",") if w]
    methods = [m for m in a.methods.split(",") if m]
    jobs = [(w, m, name, prog, a.vehicle) for w in worlds
            for name, prog in programs(load_world3d(w)) for m in methods]  # fmt: skip
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max(1, a.jobs)) as pool:
        rows = list(pool.map(_job, jobs, chunksize=4))
    seconds = time.perf_counter() - t0
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    with tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["world", "method", "program", "least_clearance_m"])
        w.writerows(rows)
    os.replace(tmp, out)
    print(f"{len(rows)} trials on {a.vehicle} in {seconds:.0f} s ({a.jobs} jobs); wrote {out}")
    print("| world | " + " | ".join(methods) + " |")
    print("|---|" + "---|" * len(methods))
    for world in worlds:
        cells = []
        for m in methods:
            least = [r[3] for r in rows if r[0] == world and r[1] == m]
            hits = sum(x < -1e-3 for x in least)
            cells.append(f"{hits} / {len(least)} ({1000 * min(least):.1f} mm)")
        print(f"| {world} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
