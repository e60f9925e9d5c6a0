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
* The safety filter on a live scan alone (no map), a new scan of N points every
  call (the points of ``command``'s workload): ``RateController.step`` (returns a
  ``Command``) and the allocation-free ``RateController.step_into(out, ...)``, and
  a per-call cost breakdown of ``step`` at each N (``--breakdown``).

``--baseline REV`` measures the live-scan workloads (``command``, ``step``,
``step_into``) also on the code of git revision REV (exported with ``git archive``
into a temporary directory) in interleaved subprocess rounds, and prints the
ratios: old and new on the same machine in the same minutes.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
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


LIVE_N = (1_080, 100_000)


def live_workloads() -> dict[str, object]:
    """The live-scan workloads, by name: only the API that every revision since
    issue 10 has (``command``, ``RateController.step``, ``step_into``)."""
    from vsrc.core.law import N_OUT

    rng = np.random.default_rng(0)
    out = np.empty(N_OUT)
    work: dict[str, object] = {}
    for n in LIVE_N:
        q = random_points(n, rng)
        ctl = RateController("R3")
        work[f"command R3 {n}"] = lambda q=q: command("R3", STICK, POS, VEL, q)
        work[f"step R3 {n}"] = lambda q=q, c=ctl: c.step(STICK, POS, VEL, q)
        work[f"step_into R3 {n}"] = lambda q=q, c=ctl: c.step_into(out, STICK, POS, VEL, q)
    return work


def measure_live(min_time: float) -> dict[str, float]:
    """Seconds per call of each live workload (median of blocks)."""
    return {name: per_call(fn, min_time) for name, fn in live_workloads().items()}


def baseline_rows(rev: str, rounds: int, min_time: float) -> list[str]:
    """Old (``rev``) against new (this tree) on the live workloads, in ``rounds``
    interleaved subprocess rounds; the medians of the rounds and their ratio."""
    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(root), "archive", rev, "src"],
                                 check=True, capture_output=True).stdout  # fmt: skip
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        trees = {"old": Path(tmp) / "src", "new": root / "src"}
        runs: dict[str, list[dict[str, float]]] = {"old": [], "new": []}
        for r in range(rounds + 1):  # round 0 warms the caches (numba compiles REV once)
            for which in ("old", "new") if r % 2 else ("new", "old"):
                env = dict(os.environ, PYTHONPATH=str(trees[which]))
                res = subprocess.run(
                    [sys.executable, __file__, "--worker", "--min-time", str(min_time)],
                    check=True, capture_output=True, text=True, env=env, cwd=root,
                )  # fmt: skip
                if r:
                    runs[which].append(json.loads(res.stdout.splitlines()[-1]))
    rows = [
        f"| workload | N | `{rev}` [µs/call] | this tree [µs/call] | speed-up |",
        "|---|---:|---:|---:|---:|",
    ]
    for name in runs["new"][0]:
        old = statistics.median(x[name] for x in runs["old"])
        new = statistics.median(x[name] for x in runs["new"])
        what, method, n = name.rsplit(" ", 2)
        rows.append(f"| `{what}` {method} | {int(n):,} | {old * 1e6:.1f} | {new * 1e6:.1f} "
                    f"| {old / new:.1f}× |")  # fmt: skip
        print(rows[-1], flush=True)
    return rows


def breakdown_rows(min_time: float) -> list[str]:
    """Where a ``step`` of R3 on a new N-point scan (no map) spends its time: the
    compiled law (``evaluate_scan``) measured through its entry directly, the rest
    by difference."""
    from vsrc.core.law import _scan_entry

    entry = _scan_entry()
    rows = [
        "| N | `step` | `step_into` | Command | Python checks, clock, scan | call (4 args) "
        "| scan copy | pass 1 | pass 2 |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    rng = np.random.default_rng(0)
    for n in LIVE_N:
        rows.append(_breakdown_row(random_points(n, rng), entry, min_time))
        print(rows[-1], flush=True)
    return rows


def _breakdown_row(q: np.ndarray, entry, min_time: float) -> str:
    from vsrc.core import _kernels as K
    from vsrc.core.law import N_OUT, packed_inputs

    n = q.shape[0]
    hold = np.empty_like(q)
    ctl = RateController("R3")
    out = np.empty(N_OUT)
    empty = np.empty((0, 2))
    inp = {m: packed_inputs(K.METHOD_CODES[m], ctl._kp, ctl._index) for m in ("R1", "R3")}
    for v in inp.values():
        v[K.IN_STICK : K.IN_STICK + 6] = (*STICK, *POS, *VEL)
    t = {
        "step": per_call(lambda: ctl.step(STICK, POS, VEL, q), min_time),
        "into": per_call(lambda: ctl.step_into(out, STICK, POS, VEL, q), min_time),
        "call": per_call(lambda: entry(out, inp["R3"], empty, empty), min_time),
        "R1": per_call(lambda: entry(out, inp["R1"], q, empty), min_time),
        "R3": per_call(lambda: entry(out, inp["R3"], q, empty), min_time),
        "R3c": per_call(lambda: entry(out, inp["R3"], q, hold), min_time),
    }
    us = {k: v * 1e6 for k, v in t.items()}
    return (
        f"| {n:,} | {us['step']:.1f} | {us['into']:.1f} | {us['step'] - us['into']:.1f} "
        f"| {us['into'] - us['R3c']:.1f} | {us['call']:.1f} | {us['R3c'] - us['R3']:.1f} "
        f"| {us['R1'] - us['call']:.1f} | {us['R3'] - us['R1']:.1f} |"
    )


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="write the Markdown table here too")
    ap.add_argument("--quick", action="store_true", help="short timing blocks")
    ap.add_argument("--baseline", metavar="REV", help="also measure git revision REV")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds for --baseline")
    ap.add_argument("--live-only", action="store_true", help="only the live-scan workloads")
    ap.add_argument("--breakdown", action="store_true", help="per-call cost breakdown of step")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--min-time", type=float, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    min_time = args.min_time or (0.05 if args.quick else 0.3)
    if args.worker:  # one round of --baseline, in the tree on PYTHONPATH
        print(json.dumps(measure_live(min_time)))
        return ""
    extra: list[str] = []
    if args.baseline:
        extra += ["", *baseline_rows(args.baseline, args.rounds, min_time)]
    if args.breakdown:
        extra += ["", *breakdown_rows(min_time)]
    if args.live_only:
        live = ["| workload | N | vsrc [µs/call] |", "|---|---:|---:|"]
        for name, sec in measure_live(min_time).items():
            what, method, n = name.rsplit(" ", 2)
            live.append(f"| `{what}` {method} | {int(n):,} | {sec * 1e6:.1f} |")
            print(live[-1], flush=True)
        table = "\n".join(live + extra) + "\n"
        if args.out:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(table)
        return table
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
    for name, sec in measure_live(min_time).items():
        what, method, n = name.rsplit(" ", 2)
        if what != "command":
            rows.append(f"| `RateController.{what}` {method}, new scan every call | {int(n):,} "
                        f"| {sec * 1e6:.1f} | — | — |")  # fmt: skip
            print(rows[-1], flush=True)
    machine = f"{platform.processor() or platform.machine()}, Python {platform.python_version()}"
    footer = f"\nMap index build (10⁶ points): {build:.2f} s. Machine: {machine}.\n"
    table = "\n".join(rows + extra) + "\n" + footer
    print(footer)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table)
    return table


if __name__ == "__main__":
    main()
