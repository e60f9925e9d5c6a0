"""How the baseline filters' main safety parameters change their safety and progress.

Run with ``make sensitivity`` (or ``python experiments/sensitivity.py --out-dir
out/sensitivity [--jobs N]``). For each filter of ``docs/baselines.md``, one or two
safety parameters (:data:`SWEEPS`) are varied over a few values around the default,
one at a time, the others at their defaults. Each setting is measured twice:

* **Safety under attack** — the adversarial stick sequences of
  ``experiments/baselines.py`` (:func:`vsrc.pilots.adversarial.adversarial_pilots`,
  the random ones seeded by the world's index as there, so the defaults' rows are
  the ``make baselines`` numbers) in :data:`ATTACK_WORLDS`, ghost walls, conditions
  ``map`` (perfect map) and ``delay`` (the controller sees the state 0.1 s late:
  :class:`baselines.DelayedController`, every method's latency compensation given 0.1 s
  as ``make baselines`` does, :func:`baselines.condition_params`; a swept parameter keeps
  its swept value); each trial lasts the sequence plus 1 s. Reported: trials with contact
  (of how many), total contact time, smallest clearance (negative: how deep into
  the wall).
* **Progress** — the synthetic pilot (``SyntheticPilot()``, default parameters)
  flying :data:`PROGRESS_WORLDS` with seeds :data:`PROGRESS_SEEDS`, solid walls,
  the perfect map, a :data:`MAX_TIME` limit. Reported: share completed, mean trial
  time of the completed trials, and the means over the trials of the study's
  intent deviation and time blocked (:func:`vsrc.analysis.comparison.comparison_metrics`).

Then the **variants** (:data:`VARIANTS`, unless ``--no-variants``): AP-AVOID's and
SERVO's named changes from the defaults (a filter, an input mode, a cap, the smoothing,
the check rate), measured the same way but with progress in :data:`VARIANT_WORLDS`
(hallway-1 and the comparison study's four worlds): what explains their completion.

Output: ``OUT/sensitivity.csv`` (one row per setting), ``OUT/variants.csv`` (one row
per variant), ``OUT/sensitivity.md`` (one table per filter, then the variants) and
``OUT/sensitivity.png``. Nothing is asserted; the findings
are recorded in ``docs/baselines.md`` ("Parameter sensitivity").
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baselines import (  # noqa: E402 - the sibling experiment, importable from here
    COMPARISON_WORLDS,
    HALLWAYS,
    DelayedController,
    condition_params,
    short,
    world_path,
)

SWEEPS: dict[str, dict[str, tuple[float, ...]]] = {
    "PX4-CP": {"CP_DIST": (0.25, 0.3, 0.4, 0.5), "CP_DELAY": (0.0, 0.2, 0.4)},
    "AP-AVOID": {
        "AVOID_MARGIN": (0.25, 0.3, 0.5),
        "AVOID_ACCEL_MAX": (3.0, 10.0, 35.0),
        "PRX_FILT": (0.0, 0.25, 2.0),
        "AC_AVOID_ACCEL_CMSS_MAX": (1.0, 5.0, 35.0),
    },
    "NAV2-CM": {"FootprintApproach_time_before_collision": (1.0, 2.0, 3.0)},
    "SERVO": {"scene_collision_proximity_threshold": (0.02, 0.36, 0.72, 1.0)},
    "CBF": {"alpha_brake": (0.3, 0.5, 0.8), "delta": (0.005, 0.02, 0.05)},
    "CBF-ECBF": {"gamma": (3.0, 10.0, 30.0)},
}
"""Filter -> parameter -> the values flown (each one with the others at their defaults)."""
VARIANTS: dict[str, tuple[tuple[str, dict], ...]] = {
    "AP-AVOID": (
        ("default: guided input, PRX_FILT 0.25 Hz, the 1 m/s² cap", {}),
        ("PRX_FILT 0 (the raw faces, vsrc 0.2)", {"PRX_FILT": 0.0}),
        ("no 1 m/s² cap (AC_AVOID_ACCEL_CMSS_MAX 35)", {"AC_AVOID_ACCEL_CMSS_MAX": 35.0}),
        ("no back-away (AVOID_BACKUP_SPD 0)", {"AVOID_BACKUP_SPD": 0.0}),
        ("input_mode loiter", {"input_mode": "loiter"}),
        ("loiter, PRX_FILT 0", {"input_mode": "loiter", "PRX_FILT": 0.0}),
        ("loiter, no cap", {"input_mode": "loiter", "AC_AVOID_ACCEL_CMSS_MAX": 35.0}),
    ),
    "SERVO": (
        ("default: threshold 0.72 m, checked at 10 Hz, Butterworth smoothing", {}),
        ("no smoothing (use_smoothing false)", {"use_smoothing": False}),
        ("checked every tick (collision_check_rate 100)", {"collision_check_rate": 100.0}),
        ("threshold 0.36 m (sized for 5 m/s, vsrc 0.2)",
         {"scene_collision_proximity_threshold": 0.36}),
        ("vsrc 0.2: 0.36 m, every tick, no smoothing",
         {"scene_collision_proximity_threshold": 0.36, "collision_check_rate": 100.0,
          "use_smoothing": False}),
    ),
}  # fmt: skip
"""Filter -> (label, parameter changes) flown to explain its completion: each variant
changes one thing (or a named combination) from the defaults."""
VARIANT_WORLDS = ("hallway-1", *COMPARISON_WORLDS)
"""The worlds of the variants' progress trials: hallway-1 and the comparison study's."""
ATTACK_WORLDS = ("hallway-1", "doorway")
ATTACK_CONDITIONS = ("map", "delay")
PROGRESS_WORLDS = ("hallway-1", "doorway")
PROGRESS_SEEDS = (0, 1, 2, 3, 4)
MAX_TIME = 60.0
COLUMNS = (
    "filter", "parameter", "value", "default",
    "attack_trials", "attack_contacts", "attack_contacts_map", "attack_contacts_delay",
    "attack_contact_time", "attack_min_clearance",
    "progress_trials", "completed", "completed_by_world", "t_trial", "intent_deviation",
    "time_blocked", "progress_min_clearance",
)  # fmt: skip


def baseline_params(name: str, parameter: str, value: float):
    """The filter's params with ``parameter = value``, the rest at their defaults
    (raises ``ValueError`` if the params class rejects the value)."""
    from vsrc.baselines import PARAMS

    cls = PARAMS[name]
    if parameter not in {f.name for f in dataclasses.fields(cls)}:
        raise ValueError(f"{cls.__name__} has no parameter {parameter!r}")
    return cls(**{parameter: value})


def default_value(name: str, parameter: str) -> float:
    from vsrc.baselines import PARAMS

    return float(getattr(PARAMS[name](), parameter))


def _seed(world: str) -> int:
    """The seed ``experiments/baselines.py`` gives a world's random sequences (its index)."""
    return [*HALLWAYS, *COMPARISON_WORLDS].index(world)


def run_setting(name: str, parameter: str, value: float, **kw) -> dict:
    """One setting of one filter: its attack and progress measures (a row of the CSV)."""
    row = measure(name, {parameter: value}, **kw)
    return {"filter": name, "parameter": parameter, "value": float(value),
            "default": bool(np.isclose(value, default_value(name, parameter))), **row}  # fmt: skip


def measure(
    name: str,
    changes: dict,
    *,
    attack_worlds=ATTACK_WORLDS,
    conditions=ATTACK_CONDITIONS,
    n_pilots: int | None = None,
    progress_worlds=PROGRESS_WORLDS,
    seeds=PROGRESS_SEEDS,
    max_time: float = MAX_TIME,
) -> dict:
    """The attack and progress measures of ``name`` with its parameters ``changes`` from
    the defaults (the changed values win over a condition's own setting)."""
    from vsrc.analysis.comparison import comparison_metrics
    from vsrc.baselines import PARAMS
    from vsrc.core.controller import RateController
    from vsrc.engine.trial import run_trial
    from vsrc.pilots import SyntheticPilot
    from vsrc.pilots.adversarial import adversarial_pilots, pilot_seconds
    from vsrc.sim.sensors import sample_walls
    from vsrc.sim.world import load_world

    fields = {f.name for f in dataclasses.fields(PARAMS[name])}
    if set(changes) - fields:
        raise ValueError(
            f"{PARAMS[name].__name__} has no parameter {sorted(set(changes) - fields)}"
        )
    bp = PARAMS[name](**changes)
    contacts = {c: 0 for c in conditions}
    n_attack, contact_time, min_clear = 0, 0.0, np.inf
    for world in attack_worlds:
        w = load_world(world_path(world))
        pilots = adversarial_pilots(seed=_seed(world))[:n_pilots]
        for condition in conditions:
            params, cbp = condition_params(name, condition)  # as make baselines
            bpc = bp if cbp is None else dataclasses.replace(cbp, **changes)
            controller = RateController(name, params, sample_walls(w), baseline_params=bpc)
            if condition.startswith("delay"):
                controller = DelayedController(controller)
            for _, pilot in pilots:
                trial = run_trial(
                    w, name, pilot, params=params, seed=0, controller=controller,
                    max_time=pilot_seconds(pilot) + 1.0, walls="ghost",
                )  # fmt: skip
                contact = np.asarray(trial.columns["contact"], dtype=bool)
                n_attack += 1
                contacts[condition] += bool(contact.any())
                contact_time += 0.01 * int(contact.sum())
                min_clear = min(min_clear, float(np.min(trial.columns["clearance"])))
    done_times, deviations, blocked, clear, by_world, speeds = [], [], [], [], [], []
    n_progress = 0
    for world in progress_worlds:
        done_before = len(done_times)
        w = load_world(world_path(world))
        controller = RateController(name, obstacles=sample_walls(w), baseline_params=bp)
        for seed in seeds:
            trial = run_trial(w, name, SyntheticPilot(), seed=seed, controller=controller,
                              max_time=max_time)  # fmt: skip
            n_progress += 1
            if trial.completed:
                done_times.append(float(trial.metrics.t_trial))
            m = comparison_metrics(trial.columns, S_c=bp.S_c)
            speeds.append(float(np.mean(np.hypot(trial.columns["vx"], trial.columns["vy"]))))
            deviations.append(m["intent_fidelity"])
            blocked.append(m["time_blocked"])
            clear.append(m["min_clearance"])
        by_world.append(f"{short(world)} {len(done_times) - done_before}/{len(seeds)}")

    def mean(xs) -> float:
        xs = np.asarray(xs, dtype=float)
        return float(np.nanmean(xs)) if np.isfinite(xs).any() else np.nan

    return {
        "attack_trials": n_attack, "attack_contacts": int(sum(contacts.values())),
        "attack_contacts_map": contacts.get("map", 0),
        "attack_contacts_delay": contacts.get("delay", 0),
        "attack_contact_time": contact_time,
        "attack_min_clearance": float(min_clear) if n_attack else np.nan,
        "progress_trials": n_progress,
        "completed": len(done_times) / n_progress if n_progress else np.nan,
        "completed_by_world": " · ".join(by_world),
        "t_trial": mean(done_times), "intent_deviation": mean(deviations),
        "time_blocked": mean(blocked),
        "progress_min_clearance": float(np.nanmin(clear)) if n_progress else np.nan,
        "mean_speed": mean(speeds),
    }  # fmt: skip


def tasks(sweeps=SWEEPS) -> list[tuple[str, str, float]]:
    """Every (filter, parameter, value), each value checked by its params class first."""
    out = []
    for name, by_param in sweeps.items():
        for parameter, values in by_param.items():
            for value in values:
                baseline_params(name, parameter, value)  # fail here, not in a worker
                out.append((name, parameter, float(value)))
    return out


def _run_task(task: tuple[str, str, float], kw: dict) -> dict:
    return run_setting(*task, **kw)


def run_sweeps(jobs: int = 2, sweeps=SWEEPS, **kw) -> pd.DataFrame:
    """Every setting of ``sweeps``, in ``jobs`` processes (``kw`` to :func:`run_setting`)."""
    todo = tasks(sweeps)
    if jobs <= 1:
        rows = [_run_task(t, kw) for t in todo]
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            rows = list(pool.map(_run_task, todo, [kw] * len(todo)))
    return pd.DataFrame(rows, columns=list(COLUMNS))


def _run_variant(task: tuple[str, str, dict], kw: dict) -> dict:
    name, label, changes = task
    row = measure(name, changes, **kw)
    text = ", ".join(f"{k}={v}" for k, v in changes.items()) or "(defaults)"
    return {"filter": name, "variant": label, "changes": text, **row}


def run_variants(jobs: int = 2, variants=VARIANTS, **kw) -> pd.DataFrame:
    """Every variant of ``variants`` (``kw`` to :func:`measure`; progress in
    :data:`VARIANT_WORLDS` unless given)."""
    kw.setdefault("progress_worlds", VARIANT_WORLDS)
    todo = [(name, label, changes) for name, vs in variants.items() for label, changes in vs]
    if jobs <= 1:
        rows = [_run_variant(t, kw) for t in todo]
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            rows = list(pool.map(_run_variant, todo, [kw] * len(todo)))
    return pd.DataFrame(rows)


def variants_markdown(frame: pd.DataFrame, *, progress_worlds=VARIANT_WORLDS,
                      seeds=PROGRESS_SEEDS, max_time: float = MAX_TIME) -> str:  # fmt: skip
    """The variants' tables: what explains AP-AVOID's and SERVO's completion."""
    lines = [
        "## What explains the completion: variants",
        "",
        "Each row changes one thing (or a named set) from the defaults. Attack as above "
        f"(map · delay). Progress: SyntheticPilot() × {', '.join(map(short, progress_worlds))} "
        f"× seeds {min(seeds)}–{max(seeds)}, solid walls, perfect map, {max_time:g} s limit; "
        "mean speed = mean |v| over every tick of every trial.",
        "",
    ]
    for name in dict.fromkeys(frame["filter"]):
        part = frame[frame["filter"] == name]
        lines += [
            f"### {name}",
            "",
            "| variant | contacts under attack (map · delay) | completed | per world "
            "| time [s] | mean speed [m/s] | time blocked [s] | least clearance [mm] |",
            "|---|---:|---:|---|---:|---:|---:|---:|",
        ]
        for r in part.itertuples():
            lines.append(
                f"| {r.variant} | {r.attack_contacts_map} · {r.attack_contacts_delay} | "
                f"{_f(100 * r.completed, '{:.0f} %')} | {r.completed_by_world} | "
                f"{_f(r.t_trial)} | {_f(r.mean_speed)} | {_f(r.time_blocked)} | "
                f"{_f(1000 * r.progress_min_clearance, '{:.0f}')} |"
            )
        lines.append("")
    return "\n".join(lines)


def _f(x, fmt="{:.2f}") -> str:
    return "—" if x is None or not np.isfinite(x) else fmt.format(x)


def markdown(frame: pd.DataFrame, seconds: float, *, jobs: int, conditions=ATTACK_CONDITIONS,
             attack_worlds=ATTACK_WORLDS, progress_worlds=PROGRESS_WORLDS,
             seeds=PROGRESS_SEEDS, max_time: float = MAX_TIME) -> str:  # fmt: skip
    """``sensitivity.md``: one table per filter, a row per setting (default in bold)."""
    lines = [
        "# Sensitivity of the baseline filters to their safety parameters",
        "",
        f"{platform.node()}, {seconds:.0f} s for this run ({jobs} jobs), {len(frame)} settings.",
        "",
        f"Attack: the adversarial sequences × {', '.join(map(short, attack_worlds))} × "
        f"conditions {' and '.join(conditions)} (ghost walls; delay = the state 0.1 s late); "
        "contacts = trials with contact (map · delay), smallest clearance negative = how "
        f"deep into a wall. Progress: SyntheticPilot() × {', '.join(progress_worlds)} × "
        f"seeds {min(seeds)}–{max(seeds)}, solid walls, perfect map, {max_time:g} s limit; "
        "time = mean t_trial of the completed trials; intent deviation = mean "
        "|V − V_H|/|V_H| over deflected ticks, time blocked = s per trial with "
        "|stick| > 0.3 and speed < 0.05 m/s (means over the trials). One parameter "
        "varied at a time, the others at their defaults; **bold**: the default.",
        "",
    ]
    for name in dict.fromkeys(frame["filter"]):
        part = frame[frame["filter"] == name]
        lines += [
            f"## {name}",
            "",
            "| parameter | value | contacts under attack | map · delay | contact time [s] "
            "| smallest clearance [mm] | completed | per world | time [s] | intent deviation "
            "| time blocked [s] |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for r in part.itertuples():
            value = f"{r.value:g}"
            value = f"**{value}**" if r.default else value
            lines.append(
                f"| {r.parameter} | {value} | {r.attack_contacts} / {r.attack_trials} | "
                f"{r.attack_contacts_map} · {r.attack_contacts_delay} | "
                f"{_f(r.attack_contact_time, '{:.1f}')} | "
                f"{_f(1000 * r.attack_min_clearance, '{:.0f}')} | "
                f"{_f(100 * r.completed, '{:.0f} %')} | {r.completed_by_world} | {_f(r.t_trial)} | "
                f"{_f(r.intent_deviation)} | {_f(r.time_blocked)} |"
            )
        lines.append("")
    return "\n".join(lines)


def figure(frame: pd.DataFrame, dpi: int = 80) -> bytes:
    """A panel per (filter, parameter): contacts under attack (bars, left axis) and the
    share completed (line, right axis) against the parameter's value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = list(dict.fromkeys(zip(frame["filter"], frame["parameter"], strict=True)))
    cols = min(3, len(groups))
    rows_n = -(-len(groups) // cols)
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.4 * cols, 3.3 * rows_n), squeeze=False,
                             layout="constrained")  # fmt: skip
    total = int(frame["attack_trials"].max())
    for ax, (name, parameter) in zip(axes.ravel(), groups, strict=False):
        part = frame[(frame["filter"] == name) & (frame["parameter"] == parameter)]
        x = np.arange(len(part))
        ax.bar(x - 0.2, part["attack_contacts_map"], 0.4, color="tab:red", alpha=0.85,
               label="contacts, map")  # fmt: skip
        ax.bar(x + 0.2, part["attack_contacts_delay"], 0.4, color="tab:orange", alpha=0.85,
               label="contacts, state 0.1 s late")  # fmt: skip
        ax.set_ylim(0, max(total / 2, 1.0))
        ax.set_ylabel(f"trials with contact (of {total // 2} each)", fontsize=8)
        labels = [f"{v:g}" + (" (default)" if d else "")
                  for v, d in zip(part["value"], part["default"], strict=True)]  # fmt: skip
        ax.set_xticks(x, labels, fontsize=8)
        ax.set_xlabel(parameter, fontsize=8)
        ax.set_title(f"{name}: {parameter}", fontsize=9)
        ax.tick_params(axis="y", labelsize=8)
        twin = ax.twinx()
        twin.plot(x, 100 * part["completed"], "o-", color="tab:blue", label="completed")
        twin.set_ylim(-5, 105)
        twin.set_ylabel("completed [%]", fontsize=8, color="tab:blue")
        twin.tick_params(axis="y", labelsize=8, colors="tab:blue")
    for ax in axes.ravel()[len(groups) :]:
        ax.axis("off")
    handles = [*axes[0, 0].get_legend_handles_labels()[0],
               plt.Line2D([], [], marker="o", color="tab:blue")]  # fmt: skip
    fig.legend(handles, ["contacts under attack, perfect map",
                         "contacts under attack, state 0.1 s late",
                         "synthetic pilot: trials completed [%]"],
               loc="outside lower center", ncol=3, fontsize=9)  # fmt: skip
    fig.suptitle(
        "Baseline filters: one safety parameter varied at a time — adversarial sequences "
        "touching a wall (bars, ghost walls)\nand the synthetic pilot's completed trials "
        "(line, solid walls)",
        fontsize=10,
    )
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue()


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out-dir", type=Path, default=Path("out/sensitivity"))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--dpi", type=int, default=80)
    parser.add_argument("--filters", default=None,
                        help="comma-separated filters (default: all of SWEEPS)")  # fmt: skip
    parser.add_argument("--parameter", default=None, help="only this parameter")
    parser.add_argument(
        "--values", default=None, help="comma-separated values of --parameter (default: its sweep)"
    )
    parser.add_argument("--attack-worlds", default=",".join(ATTACK_WORLDS))
    parser.add_argument("--progress-worlds", default=",".join(PROGRESS_WORLDS))
    parser.add_argument(
        "--pilots",
        type=int,
        default=None,
        help="only the first N adversarial sequences (default: all)",
    )
    parser.add_argument("--seeds", type=int, default=len(PROGRESS_SEEDS),
                        help="progress seeds 0..N-1")  # fmt: skip
    parser.add_argument("--max-time", type=float, default=MAX_TIME)
    parser.add_argument("--variant-worlds", default=",".join(VARIANT_WORLDS),
                        help="the variants' progress worlds")  # fmt: skip
    parser.add_argument("--no-variants", action="store_true",
                        help="leave out the variants that explain AP-AVOID's and SERVO's "
                        "completion")  # fmt: skip
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs must be >= 1, got {args.jobs}")
    from vsrc.files import write_atomic

    sweeps = {k: v for k, v in SWEEPS.items()
              if args.filters is None or k in args.filters.split(",")}  # fmt: skip
    if args.filters is not None and set(args.filters.split(",")) - set(SWEEPS):
        parser.error(f"--filters: unknown filter; known: {', '.join(SWEEPS)}")
    if args.parameter is not None:
        sweeps = {k: {p: v for p, v in ps.items() if p == args.parameter}
                  for k, ps in sweeps.items()}  # fmt: skip
        sweeps = {k: ps for k, ps in sweeps.items() if ps}
        if not sweeps:
            parser.error(f"--parameter {args.parameter!r} is in none of the chosen filters")
        if args.values is not None:
            values = tuple(float(v) for v in args.values.split(","))
            sweeps = {k: {p: values for p in ps} for k, ps in sweeps.items()}
    elif args.values is not None:
        parser.error("--values needs --parameter")
    kw = {
        "attack_worlds": tuple(w for w in args.attack_worlds.split(",") if w),
        "progress_worlds": tuple(w for w in args.progress_worlds.split(",") if w),
        "n_pilots": args.pilots,
        "seeds": tuple(range(args.seeds)),
        "max_time": args.max_time,
    }
    out = args.out_dir
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    frame = run_sweeps(args.jobs, sweeps, **kw)
    variants = None
    if not args.no_variants:
        chosen = {k: v for k, v in VARIANTS.items() if k in sweeps}
        if chosen:
            vworlds = tuple(w for w in args.variant_worlds.split(",") if w)
            variants = run_variants(args.jobs, chosen, **{**kw, "progress_worlds": vworlds})
    seconds = time.perf_counter() - start
    write_atomic(out / "sensitivity.csv", frame.to_csv(index=False, float_format="%.6g"))
    text = markdown(frame, seconds, jobs=args.jobs, conditions=ATTACK_CONDITIONS,
                    attack_worlds=kw["attack_worlds"], progress_worlds=kw["progress_worlds"],
                    seeds=kw["seeds"], max_time=args.max_time)  # fmt: skip
    if variants is not None:
        write_atomic(out / "variants.csv", variants.to_csv(index=False, float_format="%.6g"))
        text += "\n" + variants_markdown(variants, progress_worlds=vworlds, seeds=kw["seeds"],
                                         max_time=args.max_time)  # fmt: skip
    write_atomic(out / "sensitivity.md", text)
    write_atomic(out / "sensitivity.png", figure(frame, dpi=args.dpi))
    print(f"{len(frame)} settings in {seconds:.0f} s; the tables are in {out / 'sensitivity.md'}")


if __name__ == "__main__":
    try:
        main()
    except (ValueError, OSError) as exc:  # a study directory that holds another study, …
        raise SystemExit(f"sensitivity: {exc}") from None
