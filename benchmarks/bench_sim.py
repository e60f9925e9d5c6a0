"""Speed of the simulator: simulated time ÷ wall time, and where a tick's time goes.

Run with ``make bench`` (or ``python benchmarks/bench_sim.py``). Nothing is asserted;
every figure is the best of several repeats, and the ratios are measured in the same
run, which holds better than absolute times on a shared machine.

1. *Single trials, one core*: the default synthetic pilot through a built-in world
   under one method, with the perfect map (every wall at 1 cm, ~12,000 points) or the
   simulated LIDAR (360 beams, 20 Hz), the controller reused as a study reuses it;
   the compiled loop (``engine="compiled"``) against the Python ``Flight`` stepper.
2. *Per-tick breakdown* of the compiled R3 trial: the pilot's tick and the law's
   kernel timed alone on the trial's own recorded states, the rest of the loop by
   difference, and the per-trial work after the loop (log columns with contact and
   clearance, metrics, the Parquet bytes).
"""

from __future__ import annotations

import argparse
import platform
import time
from functools import partial
from pathlib import Path

import numpy as np
from numba import njit

from vsrc.core import _kernels as K
from vsrc.core.controller import RateController
from vsrc.engine.output import log_parquet_bytes
from vsrc.engine.trial import run_trial
from vsrc.pilots import _kernel as P
from vsrc.pilots.synthetic import SyntheticPilot
from vsrc.sim.geometry import segments
from vsrc.sim.lidar import LidarParams
from vsrc.sim.sensors import sample_walls
from vsrc.sim.world import load_world

REPEATS = 7


def best(fn, repeats=REPEATS):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def controller_for(world, method, sensor):
    if sensor is None:
        return RateController(method, obstacles=sample_walls(world))
    return RateController(method, max_data_age=3.0 / sensor.rate)


def single_trials() -> list[str]:
    rows = [
        "| world | method | sensor | trial [s] | compiled: µs/tick | × real time "
        "| Python: µs/tick | × real time | compiled ÷ Python |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    cases = [(w, m, None) for w in ("hallway-1", "hallway-3") for m in ("C", "R1", "R3")]
    cases += [("hallway-1", m, LidarParams()) for m in ("C", "R3")]
    for name, method, sensor in cases:
        world = load_world(name)
        ctl = controller_for(world, method, sensor)
        pilot = SyntheticPilot()
        result = {}
        for engine in ("compiled", "python"):
            wall, trial = best(
                partial(
                    run_trial,
                    world,
                    method,
                    pilot,
                    seed=1,
                    sensor=sensor,
                    controller=ctl,
                    engine=engine,
                ),  # fmt: skip
                REPEATS if engine == "compiled" else 3,
            )
            ticks = len(trial.columns["t"])
            result[engine] = (wall / ticks * 1e6, trial.duration / wall, trial.duration)
        (c_tick, c_speed, dur), (p_tick, p_speed, _) = result["compiled"], result["python"]
        label = "map" if sensor is None else "lidar"
        rows.append(
            f"| {name} | {method} | {label} | {dur:.1f} | {c_tick:.2f} | {c_speed:,.0f}× "
            f"| {p_tick:.1f} | {p_speed:,.0f}× | {p_tick / c_tick:.1f}× |"
        )
        print(rows[-1], flush=True)
    return rows


@njit(cache=True)
def _kernel_loop(log, law, scan):
    out = np.empty(K.N_OUT)
    acc = 0.0
    for i in range(log.shape[0]):
        K.evaluate(out, law, log[i, 5], log[i, 6], log[i, 1], log[i, 2], log[i, 3], log[i, 4],
                   scan)  # fmt: skip
        acc += out[0]
    return acc


@njit(cache=True)
def _pilot_loop(obs, state, rng):
    acc = 0.0
    for i in range(obs.shape[0]):
        sx, sy, b = P.act(obs[i, 0], obs[i, 1], obs[i, 2], obs[i, 3], obs[i, 4], int(obs[i, 5]),
                          state, rng)  # fmt: skip
        acc += sx
    return acc


def breakdown(method: str = "R3", name: str = "hallway-1") -> list[str]:
    from vsrc.engine.trial import _log_columns
    from vsrc.sim.metrics import trial_metrics

    world = load_world(name)
    ctl = controller_for(world, method, None)
    pilot = SyntheticPilot()
    wall, trial = best(lambda: run_trial(world, method, pilot, seed=1, controller=ctl))
    c = trial.columns
    n = len(c["t"])
    log = np.column_stack([c["t"], c["x"], c["y"], c["vx"], c["vy"], c["stick_x"],
                           c["stick_y"]])  # fmt: skip
    scan = np.zeros((0, 2))
    args = (ctl.loop_filter().law, scan)  # the law's code, parameters, map grid
    _kernel_loop(log, *args)
    kernel, _ = best(lambda: _kernel_loop(log, *args))
    obs = np.column_stack([c["t"], c["x"], c["y"], c["vx"], c["vy"], c["target"]])

    def pilot_run():
        pilot.reset(world, np.random.default_rng(1))
        return _pilot_loop(obs, pilot.state, pilot.rng)

    pilot_run()
    act, _ = best(pilot_run)
    segs = segments(world)
    rows = np.column_stack([log, np.zeros((n, 7))])
    post, _ = best(
        lambda: trial_metrics(
            _log_columns(rows, c["target"], c["button"], np.zeros(n, dtype=np.int8), segs, 0.2),
            world,
        )
    )
    parquet, _ = best(lambda: log_parquet_bytes(c))
    per = 1e6 / n
    loop_rest = (wall - post) - kernel - act
    lines = [
        f"Compiled {method} trial in {name}, map, {n} ticks ({trial.duration:.1f} s): "
        f"{wall * 1e3:.2f} ms, {wall / n * 1e6:.2f} µs per tick, {trial.duration / wall:,.0f}× "
        "real time.",
        "",
        "| part | µs per tick | share |",
        "|---|---:|---:|",
        f"| law kernel (`_kernels.evaluate`, map) | {kernel * per:.2f} | {kernel / wall:.0%} |",
        f"| pilot tick (`pilots._kernel.act`) | {act * per:.2f} | {act / wall:.0%} |",
        f"| rest of the loop (clock, dynamics, rules, log rows) | {loop_rest * per:.2f} "
        f"| {loop_rest / wall:.0%} |",
        f"| after the loop: log columns, contact, metrics | {post * per:.2f} | {post / wall:.0%} |",
        f"| (in a study) Parquet bytes of the log | {parquet * per:.2f} | — |",
    ]
    for line in lines:
        print(line, flush=True)
    return lines


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="write the Markdown tables here too")
    args = ap.parse_args(argv)
    run_trial("hallway-1", "R3", SyntheticPilot(), seed=0, max_time=2)  # compile / load caches
    run_trial("hallway-1", "R3", SyntheticPilot(), seed=0, max_time=2, sensor=LidarParams())
    lines = single_trials() + [""] + breakdown()
    machine = f"{platform.processor() or platform.machine()}, Python {platform.python_version()}"
    table = "\n".join(lines) + f"\n\nMachine: {machine}, one core.\n"
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table)
    return table


if __name__ == "__main__":
    main()
