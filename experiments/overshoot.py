"""Does the rate limiter cut the overshoot at the hallway exit, and for which operators?

Run with ``make overshoot`` (or ``python experiments/overshoot.py --out-dir out/overshoot``).
For each operator population below it simulates the paper's study (15 subjects, 4 worlds
× 2, Williams orders) with every risk law beside its rate-limited twin, and tabulates per
method the mean ``d_overshoot`` (the mean over subjects of each subject's mean), the
share of trials that overshoot at all, and ``t_trial``; for each pair X / X-RL the change
and a paired t-test over subjects. Every study directory is kept and resumed, so a run
that is stopped goes on where it was.

The populations (``vsrc study simulate --population``): the default ``paper``
population, fitted to the paper's results (``docs/calibration.md``), the ``careful`` one
(no error-making traits), and the paper population's median subject moved along the
traits that decide whether a scale jump at the exit turns into an overshoot (each a
plausible human, not a fit):

* ``paper`` — the default population;
* ``careful`` — the documented careful subject (``docs/pilot.md`` §1–5);
* ``slow`` — ``delay=0.45``: a slow visuomotor reaction (top of the 0.2–0.45 s range);
* ``adapting`` — ``correction_gain=6``: re-learns the stick gain in about 0.2 s;
* ``late-braking`` — ``brake_decel=8,homing_time=0.2``: brakes late and hard;
* ``sloppy`` — ``motor_noise=0.15,lag=0.2``: a noisy, sluggish hand.

Three parts, every study 15 subjects:

1. every population, :data:`METHODS` (each risk law and its rate-limited twin) at the
   default rate :data:`~vsrc.core.controller.DEFAULT_SCALE_RATE`, seed 0;
2. the limiter's rate: every population, R1, R1-RL, R3, R3-RL at each of
   :data:`RATES` (``--scale-rate``), seed 0 (the default rate comes from part 1);
3. a held-out check of the default rate (chosen from part 2): the issue's own
   design, ``--methods C,H,R1,R2,R3,R3-RL``, every population, seed 1.

Nothing is asserted; the findings are recorded in ``docs/overshoot.md``.
"""

from __future__ import annotations

import argparse
import math
import platform
import time
from pathlib import Path

import numpy as np
import pandas as pd

from vsrc.analysis.report import rate_limited_pairs, rate_limited_tests
from vsrc.analysis.stats import subject_means
from vsrc.core.controller import DEFAULT_SCALE_RATE
from vsrc.study.executors import WORKER_TIMEOUT
from vsrc.study.simulate import StudyConfig, simulate_study
from vsrc.study.storage import read_trials

POPULATIONS: dict[str, str | None] = {
    "paper": None,
    "careful": "careful",
    "slow": "paper:delay=0.45",
    "adapting": "paper:correction_gain=6",
    "late-braking": "paper:brake_decel=8,homing_time=0.2",
    "sloppy": "paper:motor_noise=0.15,lag=0.2",
}
"""Name → ``--population`` spec of each operator population."""

METHODS = ("C", "H", "R1", "R1-RL", "R2", "R2-RL", "R3", "R3-RL")
RATES = (0.125, 0.25, 0.5, 1.0, 2.0)
"""Rise limits [1/s] of the rate sweep (part 2)."""
RATE_METHODS = ("R1", "R1-RL", "R3", "R3-RL")
CHECK_METHODS = ("C", "H", "R1", "R2", "R3", "R3-RL")
"""The issue's design (``vsrc study simulate --methods C,H,R1,R2,R3,R3-RL``), part 3."""
CHECK_SEED = 1


def summarize(trials: pd.DataFrame) -> tuple[pd.DataFrame, list[dict]]:
    """Per-method means over subjects, and each X / X-RL pair's change and paired test.

    The means and tests are the study analysis's own (:func:`subject_means`, completed
    trials only for these metrics; :func:`rate_limited_tests`).
    """
    means = subject_means(trials)
    done = trials[trials["completed"].astype(bool)]
    share = done.assign(over=done["d_overshoot"] > 0).groupby("method")["over"].mean()
    table = means.groupby("method")[["d_overshoot", "t_trial"]].mean().assign(share=share)
    present = [m for m in METHODS if m in table.index]
    pairs = rate_limited_pairs(present)
    tests = rate_limited_tests(means, pairs)
    rows = []
    for base, limited in pairs:
        row = {"pair": f"{base} → {limited}"}
        for metric in ("d_overshoot", "t_trial"):
            test = tests[limited][metric]
            ma, mb = test["mean_x"], test["mean_rl"]
            row[f"{metric}_change"] = (mb - ma) / ma if ma else float("nan")
            row[f"{metric}_p"] = float("nan") if test["p"] is None else test["p"]
        rows.append(row)
    return table.reindex(present), rows


def _pct(x: float) -> str:
    return "—" if not np.isfinite(x) else f"{100 * x:+.0f} %"


def _p(x: float) -> str:
    return "—" if not np.isfinite(x) else ("< 0.001" if x < 0.001 else f"{x:.3f}")


def markdown(results: dict[str, tuple[pd.DataFrame, list[dict]]], seconds: float) -> str:
    lines = [
        "# Overshoot at the hallway exit, by operator population",
        "",
        f"15 subjects × 8 trials per method, seed 0, rate-limited methods at "
        f"{DEFAULT_SCALE_RATE:g}/s; {platform.node()}, {seconds:.0f} s for this run of all "
        "three parts (studies already finished are read, not run again). "
        "d_overshoot in mm (mean over subjects of the subject means); share: trials "
        "with any overshoot.",
        "",
    ]
    for name, (table, pairs) in results.items():
        spec = POPULATIONS[name] or "the defaults"
        lines += [f"## {name} ({spec})", "", "| method | d_overshoot [mm] | share | t_trial [s] |",
                  "|---|---|---|---|"]  # fmt: skip
        for m, r in table.iterrows():
            lines.append(
                f"| {m} | {1000 * r.d_overshoot:.1f} | {100 * r.share:.0f} % | {r.t_trial:.2f} |"
            )
        lines += ["", "| pair | d_overshoot change | p | t_trial change | p |",
                  "|---|---|---|---|---|"]  # fmt: skip
        for row in pairs:
            lines.append(
                f"| {row['pair']} | {_pct(row['d_overshoot_change'])} | {_p(row['d_overshoot_p'])}"
                f" | {_pct(row['t_trial_change'])} | {_p(row['t_trial_p'])} |"
            )
        lines.append("")
    return "\n".join(lines)


def rate_markdown(
    rates: dict[tuple[str, float], tuple[pd.DataFrame, list[dict]]], title: str, note: str
) -> str:
    """A table of each X-RL's means and change against X, per population and rate."""
    lines = [f"## {title}", "", note,
             "d_overshoot in mm (share of trials); the change of X-RL against X, paired t p.",
             "",
             "| population | rate [1/s] | pair | d_overshoot X → X-RL | change | p "
             "| t_trial X → X-RL [s] | change | p |",
             "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for (name, rate), (table, pairs) in rates.items():
        for row in pairs:
            x, y = row["pair"].split(" → ")
            if x not in table.index or y not in table.index:
                continue
            a, b = table.loc[x], table.loc[y]
            lines.append(
                f"| {name} | {rate:g} | {row['pair']} | {1000 * a.d_overshoot:.1f} "
                f"({100 * a.share:.0f} %) → {1000 * b.d_overshoot:.1f} ({100 * b.share:.0f} %) "
                f"| {_pct(row['d_overshoot_change'])} | {_p(row['d_overshoot_p'])} "
                f"| {a.t_trial:.2f} → {b.t_trial:.2f} | {_pct(row['t_trial_change'])} "
                f"| {_p(row['t_trial_p'])} |"
            )
    return "\n".join([*lines, ""])


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out-dir", type=Path, default=Path("out/overshoot"),
                    help="where the study directories and overshoot.md go")  # fmt: skip
    ap.add_argument("--subjects", type=int, default=15)
    ap.add_argument("--only", default=None, help="comma-separated population names")
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run the trials on this Dask distributed scheduler")  # fmt: skip
    ap.add_argument("--worker-timeout", type=float, default=WORKER_TIMEOUT, metavar="S",
                    help="with --scheduler: stop once it has had no worker for S seconds "
                    f"(default {WORKER_TIMEOUT:g})")  # fmt: skip
    args = ap.parse_args(argv)
    if args.jobs is not None and args.scheduler is not None:
        ap.error("give --jobs (local processes) or --scheduler (a Dask cluster), not both")
    if not (math.isfinite(args.worker_timeout) and args.worker_timeout > 0):
        ap.error(f"--worker-timeout must be a finite number > 0, got {args.worker_timeout:g}")
    names = args.only.split(",") if args.only else list(POPULATIONS)
    unknown = [n for n in names if n not in POPULATIONS]
    if unknown:
        ap.error(f"unknown population(s) {', '.join(unknown)}; known: {', '.join(POPULATIONS)}")
    t0 = time.perf_counter()

    def run(dirname: str, **config) -> tuple[pd.DataFrame, list[dict]]:
        study = args.out_dir / dirname
        simulate_study(study, StudyConfig(subjects=args.subjects, **config), jobs=args.jobs,
                       scheduler=args.scheduler, progress=False,
                       worker_timeout=args.worker_timeout)  # fmt: skip
        print(f"{dirname}: done ({time.perf_counter() - t0:.0f} s)", flush=True)
        return summarize(read_trials(study))

    default = DEFAULT_SCALE_RATE
    results = {
        name: run(name, seed=0, methods=METHODS, population=POPULATIONS[name], scale_rate=default)
        for name in names
    }
    rates = {}
    for name in names:
        for rate in RATES:
            if rate == default:  # part 1's study, its R1 and R3 pairs
                table, pairs = results[name]
                rows = [p for p in pairs if p["pair"].startswith(("R1 ", "R3 "))]
                rates[name, rate] = (
                    table.reindex([m for m in RATE_METHODS if m in table.index]),
                    rows,
                )
                continue
            rates[name, rate] = run(f"{name}-rate-{rate:g}", seed=0, methods=RATE_METHODS,
                                    population=POPULATIONS[name], scale_rate=rate)  # fmt: skip
    checks = {
        (name, default): run(
            f"{name}-check",
            seed=CHECK_SEED,
            methods=CHECK_METHODS,
            population=POPULATIONS[name],
            scale_rate=default,
        )  # fmt: skip
        for name in names
    }
    text = "\n".join([
        markdown(results, time.perf_counter() - t0),
        rate_markdown(rates, "The limiter's rate", "R1, R1-RL, R3, R3-RL; seed 0.\n"),
        rate_markdown(checks, "Held-out check of the default rate",
                      f"The issue's design ({', '.join(CHECK_METHODS)}), seed {CHECK_SEED}.\n"),
    ])  # fmt: skip
    args.out_dir.mkdir(parents=True, exist_ok=True)
    (args.out_dir / "overshoot.md").write_text(text + "\n")
    print(text)
    return text


if __name__ == "__main__":
    try:
        main()
    except (ValueError, OSError) as exc:  # a study directory that holds another study, …
        raise SystemExit(f"overshoot: {exc}") from None
