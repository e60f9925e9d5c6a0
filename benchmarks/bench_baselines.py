"""Speed of the five baseline filters beside R3, one tick each, in the same run.

Run with ``python benchmarks/bench_baselines.py``. Two workloads, 1,080 points each:
a 360-beam-like scan of random points around the robot (as ``bench_core``), and the
hallway walls sampled at 1 cm near the robot. Every filter sees the same states;
each figure is the best of several timing blocks of ``vsrc.core.baselines.step``
(for the baselines) and ``vsrc.command`` (for R3). Nothing is asserted.

A second table times each filter as a method of ``RateController`` (``step``, which
returns a ``Command``, and ``step_into``), a new 1,080-point scan every call, beside
R3's: the median of interleaved timing blocks (``--rounds``), so every method saw the
same minutes of this shared machine.

A third table (``--trials``) times whole simulated trials: the synthetic pilot (seed 1)
flies a hallway and the doorway world with the perfect map under R3 on the compiled
loop, R3 on the Python ``Flight`` loop and each baseline (Python loop: they have no
compiled one), best of three; µs per tick and each ÷ R3's on either path.
"""

from __future__ import annotations

import argparse
import statistics
import timeit
from pathlib import Path

import numpy as np

from vsrc import RateController, command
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


def trial_rows(worlds=("hallway-1", "doorway"), repeats: int = 3) -> list[str]:
    """Whole trials per method, µs per tick, best of ``repeats`` (see the docstring)."""
    import time

    from vsrc.pilots.synthetic import SyntheticPilot
    from vsrc.sim.trial import run_trial

    base = Path(__file__).resolve().parents[1] / "src/vsrc/sim/worlds/baselines"
    rows = [
        "| world | method | path | trial [s] | µs/tick | ÷ R3 Python (tick) "
        "| ÷ R3 compiled (tick) | ÷ R3 compiled (trial) |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for name in worlds:
        world = load_world(name if name.startswith("hallway") else base / f"{name}.toml")
        result = {}
        cases = [("R3", "compiled"), ("R3", "python")] + [(m, "python") for m in BASELINES]
        for method, engine in cases:
            ctl = RateController(method, obstacles=sample_walls(world))
            best = (float("inf"), None)
            for _ in range(repeats):
                t0 = time.perf_counter()
                trial = run_trial(world, method, SyntheticPilot(), seed=1, controller=ctl,
                                  engine=engine, max_time=120.0)  # fmt: skip
                best = min(best, (time.perf_counter() - t0, trial), key=lambda b: b[0])
            wall, trial = best
            ticks = len(trial.columns["t"])
            result[method, engine] = (wall / ticks * 1e6, wall, trial.duration)
        py, comp = result["R3", "python"][0], result["R3", "compiled"][0]
        comp_trial = result["R3", "compiled"][1]
        for (method, engine), (tick, wall, dur) in result.items():
            rows.append(
                f"| {name} | {method} | {engine} | {dur:.1f} | {tick:.1f} | {tick / py:.2f} "
                f"| {tick / comp:.1f} | {wall / comp_trial:.1f} |"
            )
            print(rows[-1], flush=True)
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
    rows += ["", "Whole trials, the synthetic pilot (best of three):", ""]
    rows += trial_rows()
    table = "\n".join(rows) + "\n"
    print(table)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table)
    return table


if __name__ == "__main__":
    main()
