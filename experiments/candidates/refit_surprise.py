"""Re-fit the population with the surprise push (issue 25, item 3): a candidate, not a release.

``vsrc study calibrate``'s three stages (the search on the calibration seeds, the
questionnaire model, the development-set validation) with two changes, made in this
process only (``vsrc.population.calibrate`` is not edited):

- the target "nearly all overshoot under R2" (``n_overshoot_R2``) counts with weight 1.
  It had weight 0 because no trait blind to the method could reach it; the surprise
  push (docs/pilot.md §6) is such a trait, so the fit may now be asked for it. R2's
  longest path (``z_d_total_R2_*``) stays at weight 0: validated, not fitted;
- a second first candidate besides the shipped population: the shipped population
  with the surprise push on (``surprise_gain`` 3 /m, ``surprise_memory`` 2 s,
  ``surprise_threshold`` 6 sd), the setting an exploration at the calibration seeds
  (1000, 1001) found, so that the search starts from both.

Model selection uses only the calibration seeds (stage 1 and 2) and the development
set (5000–5019, ``--validate``); the lockbox is never opened here. Resumable: run the
same command again and it goes on. docs/calibration.md, "A candidate with the surprise
push", gives the run and its results.

    python experiments/candidates/refit_surprise.py --out /tmp/op_cal --budget 60 --seeds 2 --jobs 2
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

SECOND_START = {"surprise_gain": 3.0, "surprise_gain_sd": 0.3, "surprise_memory": 2.0,
                "surprise_threshold": 6.0}  # fmt: skip
"""Moves of the shipped population's point for the second first candidate."""
FITTED_WEIGHT_ONE = ("n_overshoot_R2",)
"""Targets of ``TARGETS`` at weight 0 that this refit counts with weight 1."""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--budget", type=int, default=60)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--validate", type=int, default=20)
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f"--jobs must be at least 1, got {args.jobs}")

    import vsrc.population.calibrate as cal
    from vsrc.files import write_atomic
    from vsrc.pilots.population import load_population

    cal.TARGETS = tuple(dataclasses.replace(t, weight=1.0) if t.key in FITTED_WEIGHT_ONE
                        else t for t in cal.TARGETS)  # fmt: skip
    start = cal.population_values(load_population("paper"))
    second = {**start, **SECOND_START}
    opened = cal._open_study

    def open_with_second_start(*a, **k):
        study = opened(*a, **k)
        if not study.trials:  # a fresh run: the shipped population (enqueued next) and this
            study.enqueue_trial(second)
        return study

    cal._open_study = open_with_second_start
    try:
        with cal.calibration_lock(args.out):
            doc = cal.calibrate(args.out, budget=args.budget, seeds=args.seeds, jobs=args.jobs,
                                start=start)  # fmt: skip
            doc = cal.fit_questionnaires(args.out, jobs=args.jobs)
            doc["weights"] = {t.key: t.weight for t in cal.TARGETS}
            doc["refit"] = {"script": "experiments/candidates/refit_surprise.py",
                            "weight_one": list(FITTED_WEIGHT_ONE),
                            "second_start": SECOND_START}  # fmt: skip
            write_atomic(args.out / "calibration.json", (json.dumps(doc, indent=1) + "\n").encode())
            if args.validate:
                population = load_population(args.out / "population.json")
                report = cal.validate(population, seeds=args.validate, jobs=args.jobs)
                write_atomic(args.out / "validation.json",
                             (json.dumps(report, indent=1) + "\n").encode())  # fmt: skip
                write_atomic(args.out / "validation.md", cal.validation_markdown(report).encode())
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"refit: {exc}", file=sys.stderr)
        return 1
    print(
        f"refit: loss {doc['loss']:.2f} after {doc['candidates_evaluated']} candidates; "
        f"{args.out / 'population.json'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
