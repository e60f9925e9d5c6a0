"""Speed of the five baseline filters beside R3, one tick each, in the same run.

Run with ``python benchmarks/bench_baselines.py``. Two workloads, 1,080 points each:
a 360-beam-like scan of random points around the robot (as ``bench_core``), and the
hallway walls sampled at 1 cm near the robot. Every filter sees the same states;
each figure is the best of several timing blocks of ``vsrc.baselines.step``
(for the baselines) and ``vsrc.command`` (for R3). Nothing is asserted.

A second table times each filter as a method of ``RateController`` (``step``, which
returns a ``Command``, and ``step_into``), a new 1,080-point scan every call, beside
R3's: the median of interleaved timing blocks (``--rounds``), so every method saw the
same minutes of this shared machine.

A third table (``--trials``) times whole simulated trials on the compiled loop: the
synthetic pilot (seed 1) flies every paper world and the baselines' four, with the
perfect map and with the LIDAR, under R3 and each baseline (at most 60 s); per method
the median over interleaved repeats of the wall time per logged tick, and its ratio
to R3's in the same rounds (issue 13's "no trial slower than 2× R3's").
"""

from __future__ import annotations

import argparse
import statistics
import timeit
from pathlib import Path

import numpy as np

from vsrc import RateController, command
from vsrc.baselines import BASELINES, step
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


def controller_rows(cases: dict[str, tuple], rounds: int) -> list[str]:
    """``RateController(method).step`` / ``step_into`` with a new scan every call, R3
    and the five filters, medians of ``rounds`` interleaved blocks [µs/call]."""
    from vsrc.core.law import N_OUT

    stick, pos, vel, scan = cases["scan"]
    out = np.empty(N_OUT)
    fns = {}
    for name in ("R3", *BASELINES):
        ctl = RateController(name)
        fns[name, "step"] = lambda c=ctl: c.step(stick, pos, vel, scan)
        fns[name, "step_into"] = lambda c=ctl: c.step_into(out, stick, pos, vel, scan)
    times: dict = {k: [] for k in fns}
    for _ in range(rounds):
        for k, fn in fns.items():
            times[k].append(per_call(fn, repeats=1, number=2000))
    med = {k: statistics.median(v) for k, v in times.items()}
    rows = [
        "| method | `step` [µs] | `step_into` [µs] | `step` ÷ R3's |",
        "|---|---:|---:|---:|",
    ]
    r3 = med["R3", "step"]
    for name in ("R3", *BASELINES):
        rows.append(
            f"| {name} | {med[name, 'step']:.1f} | {med[name, 'step_into']:.1f} "
            f"| {med[name, 'step'] / r3:.1f} |"
        )
    return rows


def trial_rows(repeats: int = 5) -> list[str]:
    """Whole trials per method and world, µs per logged tick (see the docstring)."""
    import time

    from vsrc.engine.trial import run_trial
    from vsrc.pilots.synthetic import SyntheticPilot
    from vsrc.sim.lidar import LidarParams
    from vsrc.sim.world import world_names

    base = Path(__file__).resolve().parents[1] / "src/vsrc/sim/worlds/baselines"
    worlds = [*world_names(), *(base / f"{w}.toml" for w in ("pillars", "doorway", "corridor",
                                                               "field"))]  # fmt: skip
    methods = ("R3", *BASELINES)
    rows = [
        "| world | sensor | " + " | ".join(f"{m} µs/tick (÷ R3)" for m in methods) + " |",
        "|---|---|" + "---:|" * len(methods),
    ]
    worst = dict.fromkeys(BASELINES, 0.0)
    for path in worlds:
        world = load_world(path)
        name = getattr(path, "stem", path)
        for sensor in (None, LidarParams()):
            ctls = {m: RateController(m, obstacles=sample_walls(world)) for m in methods}
            times: dict[str, list[float]] = {m: [] for m in methods}
            for _ in range(repeats):  # interleaved: every method in the same minutes
                for m in methods:
                    ctl = None if sensor is not None else ctls[m]
                    t0 = time.perf_counter()
                    trial = run_trial(world, m, SyntheticPilot(), seed=1, controller=ctl,
                                      sensor=sensor, engine="compiled", max_time=60.0)  # fmt: skip
                    wall = time.perf_counter() - t0
                    times[m].append(wall / len(trial.columns["t"]) * 1e6)
            med = {m: statistics.median(v) for m, v in times.items()}
            cells = [f"{med[m]:.1f} ({med[m] / med['R3']:.2f})" for m in methods]
            for m in BASELINES:
                worst[m] = max(worst[m], med[m] / med["R3"])
            rows.append(f"| {name} | {'LIDAR' if sensor else 'map'} | " + " | ".join(cells) + " |")
            print(rows[-1], flush=True)
    rows += ["", "Largest ÷ R3 over the worlds and sensors: "
             + ", ".join(f"{m} {v:.2f}" for m, v in worst.items())]  # fmt: skip
    return rows


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="write the Markdown table here too")
    ap.add_argument("--rounds", type=int, default=9, help="interleaved rounds (controller)")
    ap.add_argument("--trials", action="store_true", help="only the whole-trial table")
    args = ap.parse_args(argv)
    if args.trials:
        table = "\n".join(trial_rows()) + "\n"
        if args.out:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(table)
        return table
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
    rows += ["", "RateController, a new 1,080-point scan every call (medians):", ""]
    rows += controller_rows(cases, args.rounds)
    rows += ["", "Whole trials on the compiled loop, the synthetic pilot (medians):", ""]
    rows += trial_rows()
    table = "\n".join(rows) + "\n"
    print(table)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table)
    return table


if __name__ == "__main__":
    main()
