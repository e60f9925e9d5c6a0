"""Score populations on the development set (5000–5019) as the paper states its findings,
with what issue 25's third item asks for: a candidate against the shipped population.

For each population (``paper``, a population JSON file, or either with its median
subject moved, ``NAME:field=value,...``): per finding the share of
the 20 development seeds with each verdict (``vsrc.analysis.paper.compare_with_paper``,
scoring ``SCORING``), how many of the counted findings hold at ≥ 2 of 3 seeds, and per
method the number of the 15 subjects who overshoot the last target at each seed (their
mean ``d_overshoot`` above 0, as the paper's counts are scored) with its median. Only
the development set: the lockbox is never opened here (docs/calibration.md, "The
lockbox"). Writes one JSON document.

    python experiments/candidates/evaluate_dev.py --jobs 2 \\
        --out experiments/candidates/push-20261225-development.json \\
        paper experiments/candidates/push-20261225.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from statistics import median

METHODS = ("C", "H", "R1", "R2", "R3")


def evaluate(population, seeds, jobs):
    """The shares, the counted findings held, and the overshoot counts per seed."""
    from vsrc.analysis.paper import SCORING, compare_with_paper
    from vsrc.population.calibrate import seed_stats
    from vsrc.population.lockbox import shares

    verdicts: dict[str, list[str]] = {}
    claims: dict[str, str] = {}
    counted: dict[str, bool] = {}
    overshooters: dict[str, list[int]] = {m: [] for m in METHODS}
    for st in seed_stats(population, list(seeds), jobs=jobs):
        for c in compare_with_paper(st):
            verdicts.setdefault(c.key, []).append(c.agrees)
            claims[c.key] = c.claim
            counted[c.key] = bool(getattr(c, "counted", True))
        positive = st.metrics["d_overshoot"].n_positive
        for m in METHODS:
            overshooters[m].append(int(positive.get(m, 0)))
    sh = shares(verdicts)
    held = [k for k in sh if counted[k] and sh[k]["yes"] >= 2 / 3]
    return {
        "scoring": SCORING,
        "shares": sh,
        "claims": claims,
        "counted": counted,
        "held": held,
        "held_count": f"{len(held)} of {sum(counted.values())}",
        "overshooters": overshooters,
        "overshooters_median": {m: float(median(v)) for m, v in overshooters.items()},
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "populations",
        nargs="+",
        help="paper, careful or a population .json, optionally NAME:field=value,...",
    )
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f"--jobs must be at least 1, got {args.jobs}")

    from vsrc.files import write_atomic
    from vsrc.pilots.population import resolve_population
    from vsrc.population.lockbox import DEVELOPMENT_SEEDS

    doc = {"seeds": list(DEVELOPMENT_SEEDS), "populations": {}}
    for name in args.populations:
        try:
            population = resolve_population(name)
        except ValueError as exc:
            print(f"evaluate_dev: {exc}", file=sys.stderr)
            return 1
        result = evaluate(population, DEVELOPMENT_SEEDS, args.jobs)
        result["sha256"] = population.sha256
        doc["populations"][name] = result
        print(f"{name}: {result['held_count']} counted findings hold; overshooters (median of "
              f"15): {result['overshooters_median']}", flush=True)  # fmt: skip
    write_atomic(args.out, (json.dumps(doc, indent=1, ensure_ascii=False) + "\n").encode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
