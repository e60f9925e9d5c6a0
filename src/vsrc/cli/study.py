"""``vsrc study …``: simulate a study, run a real session, analyse a study directory."""

from __future__ import annotations

from pathlib import Path

import click

from vsrc.cli.lazy import LazyGroup
from vsrc.cli.options import (
    FiniteFloatRange,
    config_from,
    filter_options,
    filter_options_from,
    param_options,
    params_from,
    vehicle_option,
    walls_option,
    worker_timeout_from,
    worker_timeout_option,
)
from vsrc.core.controller import DEFAULT_SCALE_RATE
from vsrc.sim.world import WorldError, world_names
from vsrc.study.protocol import MAX_JOBS, MAX_REPETITIONS, MAX_SEED, MAX_SUBJECTS, MAX_TIME

__all__ = ["study"]


def _csv_list(value: str | None) -> tuple[str, ...] | None:
    if value is None:
        return None
    items = tuple(s.strip() for s in value.split(",") if s.strip())
    if not items:
        raise click.BadParameter("must name at least one item, comma-separated")
    return items


@click.group(
    "study",
    cls=LazyGroup,
    lazy={
        "run": (
            "vsrc.cli.app:run",
            "Run one subject's study session (docs/method.md §10), or resume it.",
        ),
        "power": (
            "vsrc.cli.power:power_cmd",
            "Power of a finding at N subjects from the synthetic population (docs/power.md).",
        ),
    },
)
def study() -> None:
    """The paper's user study: simulate it, run it with people, analyse it."""


@study.command("simulate")
@click.option("--subjects", type=click.IntRange(1, MAX_SUBJECTS), default=15, show_default=True,
              help=f"Number of synthetic subjects, 1…{MAX_SUBJECTS}.")  # fmt: skip
@click.option("--seed", type=click.IntRange(0, MAX_SEED - 1), default=0, show_default=True,
              help="Seed of the whole study, an integer 0 ≤ seed < 2**63.")  # fmt: skip
@click.option("--methods", default=None, help="Comma-separated methods [default: C,H,R1,R2,R3].")
@click.option("--worlds", default=None, help="Comma-separated worlds [default: hallway-1..4].")
@click.option("--jobs", type=click.IntRange(1, MAX_JOBS), default=None,
              help=f"Worker processes, 1…{MAX_JOBS} [default: all cores]; results do not "
              "change.")  # fmt: skip
@click.option("--max-time", type=FiniteFloatRange(0, MAX_TIME, min_open=True), default=300.0,
              show_default=True,
              help=f"Time limit of one trial [s], 0 < max-time ≤ {MAX_TIME:g}.")  # fmt: skip
@click.option(
    "--sensor",
    default=None,
    help="'lidar[:beams=360,range=8,noise=0.01,dropout=0.02,rate=20]' [default: map].",
)
@click.option(
    "--scale-rate",
    type=FiniteFloatRange(min=0, min_open=True),
    default=None,
    help="Rise limit of the R1-RL, R2-RL, R3-RL risk scale [1/s], finite and > 0 "
    f"[default: {DEFAULT_SCALE_RATE:g}].",
)
@click.option(
    "--population",
    default=None,
    metavar="NAME[:FIELD=VALUE,...]",
    help="The synthetic population: 'paper' (fitted to the paper's results; "
    "docs/calibration.md), 'careful', or a population .json file; ':FIELD=VALUE,...' moves "
    "its median subject, e.g. 'paper:delay=0.35' (PilotParams fields; docs/pilot.md) "
    "[default: paper].",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Run the trials on an existing Dask distributed cluster (e.g. tcp://host:8786) "
    "instead of local processes; results are the same. Needs vsrc[cluster] here and on "
    "the workers.",
)
@worker_timeout_option
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@walls_option
@vehicle_option
@filter_options
@param_options
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Study directory (created; resumed if it holds this study).")  # fmt: skip
def simulate_cmd(
    subjects,
    seed,
    methods,
    worlds,
    jobs,
    max_time,
    sensor,
    scale_rate,
    population,
    scheduler,
    worker_timeout,
    no_progress,
    out,
    walls,
    vehicle,
    **param_values,
) -> None:
    """Run the simulated within-subject study (docs/method.md §10) into OUT."""
    from vsrc.study.simulate import StudyConfig, simulate_study
    from vsrc.study.storage import StudyDirError

    params = params_from(param_values)
    options = filter_options_from(param_values)
    if scale_rate is None:
        scale_rate = options.get("scale_rate")
    if scheduler is not None and jobs is not None:
        raise click.BadParameter(
            "--jobs sets local processes; with --scheduler the cluster's workers run the "
            "trials: give one of the two",
            param_hint="'--jobs' / '--scheduler'",
        )
    worker_timeout = worker_timeout_from(worker_timeout, scheduler)
    try:
        population = config_from().population_spec(population)
        methods = _csv_list(methods)
        worlds = _csv_list(worlds)
        config = StudyConfig(
            subjects=subjects,
            seed=seed,
            max_time=max_time,
            sensor=sensor,
            scale_rate=scale_rate,
            population=population,
            walls=walls,
            vehicle=vehicle,
            shaper=options.get("shaper"),
            region_speed=options.get("region_speed", "current"),
            params=params,
            **({"methods": methods} if methods else {}),
            **({"worlds": worlds} if worlds else {"worlds": world_names()}),
        )
        summary = simulate_study(out, config, jobs=jobs, scheduler=scheduler,
                                 progress=not no_progress,
                                 worker_timeout=worker_timeout)  # fmt: skip
    except (ValueError, WorldError, StudyDirError, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    click.echo(
        f"{summary.n_trials} trials in {out} ({summary.n_run} run now, "
        f"{summary.n_trials - summary.n_run} already done); "
        f"{summary.n_completed} reached the last target."
    )
    if summary.n_run:
        import time

        from vsrc.cli.main import START

        whole = time.perf_counter() - START
        click.echo(
            f"Simulated {summary.simulated_time:,.0f} s of trials in {summary.wall_time:,.1f} s "
            f"wall time: {summary.speed:,.0f}× real time; the whole command {whole:,.1f} s: "
            f"{summary.simulated_time / whole:,.0f}× real time."
        )


@study.command("plan")
@click.option("--subjects", type=click.IntRange(1, MAX_SUBJECTS), default=15, show_default=True,
              help=f"Number of subjects, 1…{MAX_SUBJECTS}.")  # fmt: skip
@click.option("--methods", default=None, help="Comma-separated methods [default: C,H,R1,R2,R3].")
@click.option("--worlds", default=None, help="Comma-separated worlds [default: hallway-1..4].")
@click.option("--seed", type=click.IntRange(0, MAX_SEED - 1), default=0, show_default=True,
              help="Seed of the world orders (as given to study run / simulate).")  # fmt: skip
@click.option("--repetitions", type=click.IntRange(1, MAX_REPETITIONS), default=2,
              show_default=True, help="Flights of each world per method block.")  # fmt: skip
@click.option("--out", "out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="The sheet: FILE.pdf (a table to print) or FILE.csv (docs/app.md).")  # fmt: skip
def plan_cmd(subjects, methods, worlds, seed, repetitions, out) -> None:
    """Each subject's method order and world orders, as `study run` will give them."""
    from vsrc.sim.world import load_world
    from vsrc.study.plan import make_plan, write_plan
    from vsrc.study.storage import world_labels

    if out.suffix.lower() not in (".pdf", ".csv"):
        raise click.BadParameter(f"{out}: give a .pdf or .csv file", param_hint="'--out'")
    try:
        worlds = _csv_list(worlds) or world_names()
        labels = world_labels({w: load_world(w) for w in dict.fromkeys(worlds)})
        plan = make_plan(subjects, _csv_list(methods) or ("C", "H", "R1", "R2", "R3"), worlds,
                         seed=seed, repetitions=repetitions, labels=labels)  # fmt: skip
        for warning in plan.warnings:
            click.echo(f"Warning: {warning}.", err=True)
        pages = write_plan(out, plan)
    except (ValueError, WorldError, ImportError) as exc:
        raise click.ClickException(str(exc)) from None
    except OSError as exc:
        raise click.ClickException(f"cannot write {out}: {exc.strerror or exc}") from None
    where = f"{pages} page(s)" if out.suffix.lower() == ".pdf" else f"{len(plan.rows)} rows"
    click.echo(f"Plan of {subjects} subjects, {plan.n_orders} method orders: {out} ({where})")


EXPORTS = ("wide",)
"""``--export`` values (:data:`vsrc.analysis.export.EXPORTS`, not imported: pandas)."""


@study.command("analyze")
@click.argument("study_dir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Report directory [default: STUDY_DIR/report].")  # fmt: skip
@click.option("--title", default=None,
              help="The report's title [default: protocol.json's title, else one made from "
              "the protocol].")  # fmt: skip
@click.option("--paper-comparison/--no-paper-comparison", "paper_comparison", default=None,
              help="Score the study against the paper's findings, or not [default: only when "
              "it is the paper's experiment: its methods, worlds, repetitions, laws and "
              "robot; else the headline says what the study found].")  # fmt: skip
@click.option("--export", "export", type=click.Choice(EXPORTS), multiple=True,
              help="Also write 'wide': one subject x method CSV per metric, TLX and "
              "rankings, for SPSS/JASP, in REPORT/wide/ (with codebook.csv).")  # fmt: skip
def analyze_cmd(study_dir, out, title, paper_comparison, export) -> None:
    """Statistics, figures and an HTML report of a study directory (docs/report.md)."""
    from vsrc.analysis.report import analyze
    from vsrc.study.storage import StudyDirError

    out = out or study_dir / "report"
    try:
        doc = analyze(study_dir, out, title=title, paper_comparison=paper_comparison, export=export)
    except (ValueError, FileNotFoundError, StudyDirError, WorldError) as exc:
        raise click.ClickException(str(exc)) from None
    except OSError as exc:
        raise click.ClickException(str(exc)) from None
    click.echo(f"Report: {out / 'report.html'} (statistics in {out / 'stats.json'})")
    if doc.get("exports"):
        click.echo(f"Wide tables for SPSS/JASP: {out / 'wide'} ({len(doc['exports'])} files)")


@study.command("calibrate")
@click.option(
    "--out",
    "out",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="Calibration directory (created; resumed if it holds this calibration).",
)
@click.option(
    "--budget",
    type=click.IntRange(1, 100_000),
    default=60,
    show_default=True,
    help="Candidate populations to evaluate in all (a resumed run does the rest).",
)
@click.option(
    "--seeds",
    type=click.IntRange(1, 100),
    default=2,
    show_default=True,
    help="Calibration seeds (whole simulated studies) per candidate.",
)
@click.option(
    "--jobs",
    type=click.IntRange(1, MAX_JOBS),
    default=None,
    help="Worker processes [default: all cores].",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Run the subjects on an existing Dask distributed cluster "
    "(e.g. tcp://host:8786) instead of local processes.",
)
@worker_timeout_option
@click.option(
    "--validate",
    "n_validate",
    type=click.IntRange(0, 1000),
    default=20,
    show_default=True,
    help="Held-out seeds to validate the fitted population on at the end (0: none).",
)
@click.option("--no-progress", is_flag=True, help="No progress lines.")
def calibrate_cmd(
    out, budget, seeds, jobs, scheduler, worker_timeout, n_validate, no_progress
) -> None:
    """Fit the synthetic population to the paper's results (docs/calibration.md)."""  # noqa: D401
    import json
    import os

    from vsrc.files import write_atomic
    from vsrc.pilots.population import load_population
    from vsrc.population.calibrate import (
        calibrate,
        fit_questionnaires,
        population_values,
        validate,
        validation_markdown,
    )
    from vsrc.population.directory import calibration_lock
    from vsrc.study.executors import check_scheduler

    if scheduler is not None and jobs is not None:
        raise click.BadParameter(
            "--jobs sets local processes; with --scheduler the cluster's workers run the "
            "subjects: give one of the two",
            param_hint="'--jobs' / '--scheduler'",
        )
    cluster = {
        "scheduler": scheduler,
        "worker_timeout": worker_timeout_from(worker_timeout, scheduler),
    }
    jobs = jobs or min(os.cpu_count() or 1, MAX_JOBS)
    try:
        if scheduler is not None:
            check_scheduler(scheduler)  # refused before the directory is made
        start = population_values(load_population("paper"))  # the shipped fit goes first
        with calibration_lock(out):  # the whole run: its three stages
            doc = calibrate(out, budget=budget, seeds=seeds, jobs=jobs,
                            progress=not no_progress, start=start, **cluster)  # fmt: skip
            doc = fit_questionnaires(out, jobs=jobs, **cluster)
            if n_validate:
                population = load_population(out / "population.json")
                report = validate(population, seeds=n_validate, jobs=jobs, **cluster)
                write_atomic(
                    out / "validation.json", (json.dumps(report, indent=1) + "\n").encode()
                )
                write_atomic(out / "validation.md", validation_markdown(report).encode())
    except (ValueError, RuntimeError, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    click.echo(
        f"Calibration: loss {doc['loss']:.2f} after {doc['candidates_evaluated']} "
        f"candidates; {out / 'calibration.json'}, {out / 'population.json'}, "
        f"{out / 'calibration.png'}" + (f", {out / 'validation.json'}" if n_validate else "")
    )
