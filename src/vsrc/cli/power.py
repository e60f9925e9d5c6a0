"""``vsrc study power``: the power of the paper's findings, or of a contrast, from the
synthetic population (docs/power.md; :mod:`vsrc.analysis.power`)."""

from __future__ import annotations

from pathlib import Path

import click

from vsrc.cli.options import worker_timeout_from, worker_timeout_option
from vsrc.study.protocol import MAX_JOBS

__all__ = ["power_cmd"]

HELP = "Power of a finding at N subjects from the synthetic population (docs/power.md)."


@click.command("power", help=HELP)
@click.option("--finding", "findings", multiple=True, required=True, metavar="KEY",
              help="A paper finding's key (e.g. time_R2_gt_R3), anova:METRIC (the rANOVA "
              "significant) or pair:METRIC:A>B (Tukey's A > B significant); repeat for "
              "several (they share the flights).")  # fmt: skip
@click.option("--subjects", default="6,10,15,20,30", show_default=True, metavar="N,N,...",
              help="Numbers of subjects per study (each from 2).")  # fmt: skip
@click.option("--seeds", type=click.IntRange(1, 10_000), default=50, show_default=True,
              help="Simulated studies per number of subjects.")  # fmt: skip
@click.option("--seed", type=click.IntRange(0, 2**63 - 1), default=5000, show_default=True,
              help="First study seed: study i has the seed SEED + i (5000-5019: the "
              "development set; the lockbox seeds are refused).")  # fmt: skip
@click.option("--methods", default=None, help="Comma-separated methods [default: C,H,R1,R2,R3].")
@click.option("--worlds", default=None, help="Comma-separated worlds [default: hallway-1..4].")
@click.option(
    "--population",
    default=None,
    metavar="NAME[:FIELD=VALUE,...]",
    help="The synthetic population, as for vsrc study simulate [default: paper].",
)
@click.option("--jobs", type=click.IntRange(1, MAX_JOBS), default=None,
              help=f"Worker processes, 1…{MAX_JOBS} [default: all cores]; results do not "
              "change.")  # fmt: skip
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run the seeds on an existing Dask distributed cluster (e.g. "
              "tcp://host:8786) instead of local processes.")  # fmt: skip
@worker_timeout_option
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Power directory (created; resumed if it holds this analysis).")  # fmt: skip
def power_cmd(findings, subjects, seeds, seed, methods, worlds, population, jobs, scheduler,
              worker_timeout, no_progress, out) -> None:  # fmt: skip
    import os

    from vsrc.analysis.power import parse_subjects, power, power_table, study_seeds
    from vsrc.cli.options import config_from
    from vsrc.cli.study import _csv_list
    from vsrc.population.lockbox import lockbox_seeds
    from vsrc.sim.world import WorldError, world_names
    from vsrc.study.simulate import StudyConfig

    if scheduler is not None and jobs is not None:
        raise click.BadParameter(
            "--jobs sets local processes; with --scheduler the cluster's workers run the "
            "seeds: give one of the two",
            param_hint="'--jobs' / '--scheduler'",
        )
    worker_timeout = worker_timeout_from(worker_timeout, scheduler)
    jobs = jobs or min(os.cpu_count() or 1, MAX_JOBS)
    try:
        n_subjects = parse_subjects(subjects)
        locked = sorted(set(study_seeds(seed, seeds)) & set(lockbox_seeds()))
        if locked:
            raise click.BadParameter(
                f"seeds {seed}…{seed + seeds - 1} include the lockbox seed(s) "
                f"{', '.join(map(str, locked[:3]))}{' …' if len(locked) > 3 else ''}, which "
                "are opened once per population release (docs/calibration.md); choose "
                "another --seed",
                param_hint="'--seed'",
            )
        methods, worlds = _csv_list(methods), _csv_list(worlds)
        config = StudyConfig(
            population=config_from().population_spec(population),
            **({"methods": methods} if methods else {}),
            **({"worlds": worlds} if worlds else {"worlds": world_names()}),
        )
        result = power(out, findings, subjects=n_subjects, seeds=seeds, seed=seed,
                       config=config, jobs=jobs, scheduler=scheduler,
                       worker_timeout=worker_timeout, progress=not no_progress)  # fmt: skip
    except (ValueError, RuntimeError, WorldError, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    click.echo(power_table(result.doc))
    timing = result.doc["timing"]
    rate = timing["studies_per_s"]
    spent = f"; {timing['wall_s']:.1f} s, {rate:.3g} studies/s" if result.n_flown and rate else ""
    click.echo(
        f"\n{result.n_flown} seed(s) flown now, {seeds - result.n_flown} from the journal"
        f"{spent}. Wrote {out / 'power.csv'}, power.json, power.png (.svg, .pdf)."
    )
