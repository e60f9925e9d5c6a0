"""The baseline safety filters against the paper's laws: safety under attack, and a study.

Run with ``make baselines`` (or ``python experiments/baselines.py --out-dir out/baselines``).
Two parts; the tables go to ``OUT/baselines.md``, the figures to ``OUT/*.png``:

1. **Safety under attack.** The adversarial stick sequences of the safety tests
   (:func:`vsrc.pilots.adversarial.adversarial_pilots`: full deflection into walls at
   every 45°, diagonal dives with ``|stick| = √2``, reversals at speed, random bang-bang
   input, a reckless pursuit of the route; 19 sequences, the random ones seeded by the
   world's index as in ``tests/sim/test_safety.py``) in every world (the paper's four
   hallways and the four comparison worlds), for every method of :data:`ATTACK_METHODS`,
   under four conditions (:data:`CONDITIONS`):

   * ``map`` — the perfect map (the walls sampled at 1 cm);
   * ``lidar`` — the simulated LIDAR (``lidar``: 360 beams, 8 m, 1 cm noise, 2 %
     dropouts, 20 Hz), no map;
   * ``delay`` — the perfect map, but the controller sees the robot's position and
     velocity as they were 0.1 s (10 ticks) earlier (a real 0.1 s delay of the state
     data; the map is static, so only the state's age matters), and every method is
     given its own latency compensation at the same 0.1 s (:func:`condition_params`:
     the laws' ``latency``, PX4-CP's ``CP_DELAY``, the CBFs' ``tau``; AP-AVOID, NAV2-CM
     and SERVO have none);
   * ``delay-margin`` — the same, and every method's margin beyond the robot's radius
     0.1 m (:data:`MARGIN`).

   **Ghost walls** (``walls="ghost"``): a filter that lets the robot reach a wall is
   seen passing into it (contact: the centre closer than ``R − 1 mm`` to a wall;
   the smallest clearance is how deep it went), where solid walls would stop it and
   hide how far it would have gone. Each trial lasts the sequence plus 1 s.
   Reported: trials with contact, total contact time [s], smallest clearance [m].

2. **The comparison study.** ``vsrc study simulate --subjects 15 --seed S --methods
   R3,R3-RL,PX4-CP,AP-AVOID,NAV2-CM,SERVO,CBF,CBF-ECBF --worlds <the four comparison
   worlds> --max-time 60`` for each seed of :data:`STUDY_SEEDS` (solid walls, perfect
   map, the paper's population; a 60 s time limit, not 300 s, because some filters
   stall for good and would spend the run waiting) and ``vsrc study analyze``; the
   study directories are kept and resumed, and the attack table (``attack.csv``) is
   read back: only the cells it lacks are flown.

Nothing is asserted; the findings are recorded in ``docs/baselines.md``.
"""

from __future__ import annotations

import argparse
import platform
import time
from collections import deque
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

import vsrc
from vsrc.core.controller import BASELINE_METHODS

LAWS = ("C", "H", "R1", "R2", "R3", "R3-RL")
ATTACK_METHODS = (*LAWS, *BASELINE_METHODS)
STUDY_METHODS = ("R3", "R3-RL", *BASELINE_METHODS)
HALLWAYS = ("hallway-1", "hallway-2", "hallway-3", "hallway-4")
COMPARISON_WORLDS = ("pillars", "doorway", "corridor", "field")
CONDITIONS = ("map", "lidar", "delay", "delay-margin")
DELAY_TICKS = 10
"""The state delay of the ``delay`` conditions [ticks of 0.01 s]."""
LATENCY = 0.1
"""The latency compensation every method is given in the ``delay`` conditions [s]: the
state delay itself (docs/baselines.md, "Fairness")."""
MARGIN = 0.1
"""The margin beyond the robot's radius every method is given in ``delay-margin`` [m]."""
STUDY_SUBJECTS = 15
STUDY_MAX_TIME = 60.0
STUDY_SEEDS = (0, 1, 2)
"""The comparison study's seeds (a study per seed; the figures are seed 0's)."""


def condition_params(method: str, condition: str):
    """``(Params, baseline_params or None)`` of ``method`` under ``condition``.

    ``map`` and ``lidar``: the defaults. ``delay``: every method's own latency
    compensation given :data:`LATENCY` (the laws' ``latency``, PX4-CP's ``CP_DELAY``, the
    CBFs' ``tau``; AP-AVOID, NAV2-CM and SERVO have none). ``delay-margin``: the same,
    and every method's margin beyond the robot's radius set to :data:`MARGIN` (the laws'
    ``margin``; PX4-CP's ``CP_DIST`` and AP-AVOID's ``AVOID_MARGIN`` from the centre, R +
    0.1 = 0.3, their defaults; the CBFs' ``delta``; SERVO and NAV2-CM's approach footprint
    the robot's radius + 0.1; C and H read no map)."""
    import dataclasses

    from vsrc.baselines import PARAMS
    from vsrc.core.params import Params

    if condition in ("map", "lidar"):
        return Params(), None
    delayed = condition in ("delay", "delay-margin")
    if not delayed:
        raise ValueError(f"condition must be one of {', '.join(CONDITIONS)}, got {condition!r}")
    margin = MARGIN if condition == "delay-margin" else None
    law = Params(latency=LATENCY, margin=0.0 if margin is None else margin)
    if method not in PARAMS:
        return law, None
    bp = PARAMS[method]()
    change: dict = {}
    radius = law.robot_radius
    if method == "PX4-CP":
        change["CP_DELAY"] = LATENCY
        if margin is not None:
            change["CP_DIST"] = radius + margin
    elif method == "AP-AVOID" and margin is not None:
        change["AVOID_MARGIN"] = radius + margin
    elif method in ("CBF", "CBF-ECBF"):
        change["tau"] = LATENCY
        if margin is not None:
            change["delta"] = margin
    elif method == "SERVO" and margin is not None:
        change["robot_radius"] = radius + margin
    elif method == "NAV2-CM" and margin is not None:
        change["FootprintApproach_radius"] = radius + margin
    return law, dataclasses.replace(bp, **change) if change else None


def world_path(name: str) -> str:
    """A comparison world's TOML path (absolute), or a built-in hallway's name."""
    if name in COMPARISON_WORLDS:
        return str(Path(vsrc.__file__).resolve().parent / "sim/worlds/baselines" / f"{name}.toml")
    return name


def short(world: str) -> str:
    """A world's short name (``doorway`` for ``…/baselines/doorway.toml``)."""
    return Path(world).stem if world.endswith(".toml") else world


class DelayedController:
    """A controller that sees the robot's state ``ticks`` ticks late (see ``delay``)."""

    def __init__(self, inner, ticks: int = DELAY_TICKS):
        self.inner = inner
        self.method = inner.method
        self.params = inner.params
        self.ticks = ticks
        self._states: deque = deque()

    @property
    def detail(self) -> str:
        return self.inner.detail

    def reset(self) -> None:
        self.inner.reset()
        self._states.clear()

    def step_into(self, out, stick, position, velocity, scan, **kw):
        self._states.append((position, velocity))
        if len(self._states) > self.ticks + 1:
            self._states.popleft()
        old_position, old_velocity = self._states[0]  # before the start: at rest there
        return self.inner.step_into(out, stick, old_position, old_velocity, scan, **kw)


def attack_cell(world: str, method: str, condition: str, seed: int) -> list[dict]:
    """Fly every adversarial sequence once in ``world`` under ``method`` and ``condition``."""
    from vsrc.core.controller import RateController
    from vsrc.engine.trial import run_trial
    from vsrc.pilots.adversarial import adversarial_pilots, pilot_seconds
    from vsrc.sim.lidar import parse_sensor_spec
    from vsrc.sim.sensors import sample_walls
    from vsrc.sim.world import load_world

    w = load_world(world)
    sensor = parse_sensor_spec("lidar") if condition == "lidar" else None
    params, bp = condition_params(method, condition)
    controller = None
    if sensor is None:
        kw = {} if bp is None else {"baseline_params": bp}
        controller = RateController(method, params, sample_walls(w), **kw)
        if condition.startswith("delay"):
            controller = DelayedController(controller)
    rows = []
    for name, pilot in adversarial_pilots(seed=seed):
        trial = run_trial(
            w, method, pilot, params=params, seed=0, sensor=sensor, controller=controller,
            max_time=pilot_seconds(pilot) + 1.0, walls="ghost",
        )  # fmt: skip
        contact = np.asarray(trial.columns["contact"], dtype=bool)
        rows.append({
            "world": short(world), "method": method, "condition": condition, "pilot": name,
            "contact": bool(contact.any()), "contact_time": 0.01 * int(contact.sum()),
            "min_clearance": float(np.min(trial.columns["clearance"])),
        })  # fmt: skip
    return rows


def run_attack(
    out: Path, jobs: int, worlds=None, methods=ATTACK_METHODS, conditions=CONDITIONS
) -> pd.DataFrame:
    """Every attack cell, in ``jobs`` processes; cached in ``out/attack.csv`` (only the
    cells it lacks are flown; delete rows to fly them again)."""
    worlds = [*HALLWAYS, *COMPARISON_WORLDS] if worlds is None else list(worlds)
    cache = out / "attack.csv"
    want = {(short(world_path(w)), m, c) for w in worlds for m in methods for c in conditions}
    done = pd.DataFrame()
    have: set = set()
    if cache.is_file():
        done = pd.read_csv(cache)
        have = set(map(tuple, done[["world", "method", "condition"]].to_numpy().tolist()))
        if want <= have:
            keys = done[["world", "method", "condition"]].apply(tuple, axis=1)
            return done[keys.isin(want)].reset_index(drop=True)
    cells = [(world_path(w), m, c, i) for i, w in enumerate(worlds) for m in methods
             for c in conditions if (short(world_path(w)), m, c) not in have]  # fmt: skip
    rows: list[dict] = done.to_dict("records") if len(done) else []
    if jobs <= 1:
        for cell in cells:
            rows += attack_cell(*cell)
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for part in pool.map(attack_cell, *zip(*cells, strict=True)):
                rows += part
    from vsrc.files import write_atomic

    frame = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(cache, frame.to_csv(index=False, float_format="%.6g"))
    keys = frame[["world", "method", "condition"]].apply(tuple, axis=1)
    return frame[keys.isin(want)].reset_index(drop=True)


def attack_tables(attack: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """Per method and condition, and per method and world: trials with contact (of how
    many), total contact time [s], smallest clearance [m]."""

    def agg(by):
        g = attack.groupby(by, sort=False)
        return pd.DataFrame({
            "contact_trials": g["contact"].sum().astype(int),
            "trials": g["contact"].size(),
            "contact_time": g["contact_time"].sum(),
            "min_clearance": g["min_clearance"].min(),
        })  # fmt: skip

    return {
        "method": agg(["method"]),
        "condition": agg(["method", "condition"]),
        "world": agg(["method", "world"]),
    }


def study_dir(out: Path, seed: int) -> Path:
    """Where the study of ``seed`` lives (seed 0: ``out/study``, as before 0.3)."""
    return out / "study" if seed == 0 else out / f"study-seed{seed}"


def run_study(out: Path, jobs: int, subjects: int = STUDY_SUBJECTS, seed: int = 0) -> dict:
    """The comparison study of one seed (simulated, resumed if present), its ``stats.json``."""
    from vsrc.analysis.report import analyze
    from vsrc.study.simulate import StudyConfig, simulate_study

    config = StudyConfig(
        subjects=subjects, seed=seed, methods=STUDY_METHODS,
        worlds=tuple(world_path(w) for w in COMPARISON_WORLDS), max_time=STUDY_MAX_TIME,
    )  # fmt: skip
    simulate_study(study_dir(out, seed), config, jobs=jobs, progress=False)
    return analyze(study_dir(out, seed), dpi=80)


def _study_value(st: dict, m: str, key: str):
    """One study's value of ``key`` for method ``m`` (None when it has none)."""
    if key == "completed":
        n = st["trials_per_method"][m]
        return n["completed"] / n["n"] if n["n"] else None
    return (st["metrics"].get(key) or {}).get("means", {}).get(m)


def seed_spread(all_stats: list[dict]) -> pd.DataFrame:
    """Per method, across the seeds' studies: the mean and the range (min–max) of the
    time of completed trials, the share completed, study contact, intent deviation and
    time blocked."""
    rows = []
    for m in all_stats[0]["methods"]:
        r: dict = {"method": m}
        for key in ("t_trial", "completed", "intent_fidelity", "time_blocked", "t_collision"):
            vals = [_study_value(st, m, key) for st in all_stats]
            vals = [float(v) for v in vals if v is not None and np.isfinite(v)]
            r[key] = float(np.mean(vals)) if vals else np.nan
            r[key + "_lo"] = float(np.min(vals)) if vals else np.nan
            r[key + "_hi"] = float(np.max(vals)) if vals else np.nan
            r[key + "_n"] = len(vals)
        rows.append(r)
    return pd.DataFrame(rows).set_index("method")


def headline(
    stats: dict, attack_by_method: pd.DataFrame, by_condition: pd.DataFrame | None = None
) -> pd.DataFrame:
    """Per study method: trial time (completed trials), share completed, contacts under
    attack, intent deviation and time blocked (means over subjects)."""
    rows = []
    metrics = stats["metrics"]
    for m in stats["methods"]:
        n = stats["trials_per_method"][m]
        a = attack_by_method.loc[m] if m in attack_by_method.index else None
        rows.append({
            "method": m,
            "t_trial": metrics["t_trial"]["means"].get(m),
            "completed": n["completed"] / n["n"] if n["n"] else np.nan,
            "attack_contacts": None if a is None else int(a.contact_trials),
            "attack_trials": None if a is None else int(a.trials),
            "attack_contact_time": None if a is None else float(a.contact_time),
            "attack_by_condition": " · ".join(
                str(int(by_condition.loc[(m, c)].contact_trials))
                if by_condition is not None and (m, c) in by_condition.index else "—"
                for c in CONDITIONS
            ),
            "t_collision": metrics["t_collision"]["means"].get(m),
            "intent_fidelity": (metrics.get("intent_fidelity") or {}).get("means", {}).get(m),
            "time_blocked": (metrics.get("time_blocked") or {}).get("means", {}).get(m),
        })  # fmt: skip
    return pd.DataFrame(rows).set_index("method")


def _count(k, n) -> str:
    ok = all(x is not None and np.isfinite(x) for x in (k, n))
    return f"{int(k)} / {int(n)}" if ok else "—"


def _mm(x) -> str:
    return "—" if x is None else f"{1000 * x:.0f}"


def _f(x, fmt="{:.2f}") -> str:
    return "—" if x is None or (isinstance(x, float) and not np.isfinite(x)) else fmt.format(x)


def _range(r, key, fmt="{:.2f}", k=1.0) -> str:
    """``mean (lo–hi)`` of a :func:`seed_spread` row."""
    mean, lo, hi = r[key], r[key + "_lo"], r[key + "_hi"]
    if not np.isfinite(mean):
        return "—"
    if r[key + "_n"] <= 1 or lo == hi:
        return fmt.format(k * mean)
    return f"{fmt.format(k * mean)} ({fmt.format(k * lo)}–{fmt.format(k * hi)})"


def spread_markdown(spread: pd.DataFrame, seeds) -> list[str]:
    """The headline's study columns over the seeds: mean (min–max)."""
    lines = [
        f"## Across the seeds ({len(seeds)} studies: seeds {', '.join(map(str, seeds))})",
        "",
        "Mean over the seeds' studies (min–max across them) of each study's value (itself "
        "a mean over its subjects).",
        "",
        "| method | time [s] | completed | study contact [s/trial] | intent deviation "
        "| time blocked [s] |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for m, r in spread.iterrows():
        lines.append(
            f"| {m} | {_range(r, 't_trial')} | {_range(r, 'completed', '{:.0f} %', 100.0)} | "
            f"{_range(r, 't_collision', '{:.3f}')} | {_range(r, 'intent_fidelity')} | "
            f"{_range(r, 'time_blocked')} |"
        )
    lines.append("")
    return lines


def markdown(
    attack: pd.DataFrame,
    stats: dict | None,
    seconds: float,
    *,
    subjects: int = STUDY_SUBJECTS,
    spread: pd.DataFrame | None = None,
    seeds=STUDY_SEEDS,
) -> str:
    """``baselines.md``: the headline, the attack tables, the study tables."""
    tables = attack_tables(attack)
    n_pilots = attack["pilot"].nunique()
    n_worlds = attack["world"].nunique()
    lines = [
        "# Baseline safety filters against the paper's laws",
        "",
        f"{platform.node()}, {seconds:.0f} s for this run (parts already on disk are read, "
        "not run again).",
        "",
    ]
    if stats is not None:
        head = headline(stats, tables["method"], tables["condition"])
        lines += [
            "## Headline",
            "",
            f"Study: {subjects} synthetic subjects × 4 comparison worlds × 2 flights per "
            f"method, solid walls, perfect map, {STUDY_MAX_TIME:g} s limit; time = mean over "
            "subjects of the completed trials' t_trial; intent deviation = "
            "mean |V − V_H|/|V_H| over deflected ticks (0 = the command is the stick's "
            "intent), time blocked = s per trial with |stick| > 0.3 and speed < 0.05 m/s "
            "(means over subjects of every trial). Attack: trials with contact of "
            f"{n_pilots} adversarial sequences × {n_worlds} worlds × {len(CONDITIONS)} "
            "conditions (ghost walls), all and per condition (of a quarter as many each), "
            "and their total contact time. Study columns: seed 0's study.",
            "",
            "| method | time [s] | completed | contacts under attack | map · LIDAR · delay "
            "· delay+margin | contact time under attack [s] | study contact [s/trial] "
            "| intent deviation | time blocked [s] |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for m, r in head.iterrows():
            lines.append(
                f"| {m} | {_f(r.t_trial)} | {_f(100 * r.completed, '{:.0f} %')} | "
                f"{_count(r.attack_contacts, r.attack_trials)} | {r.attack_by_condition} | "
                f"{_f(r.attack_contact_time, '{:.1f}')}"
                f" | {_f(r.t_collision, '{:.3f}')} | {_f(r.intent_fidelity)} | "
                f"{_f(r.time_blocked)} |"
            )
        lines.append("")
    if spread is not None:
        lines += spread_markdown(spread, seeds)
    lines += [
        "## Safety under attack",
        "",
        f"{n_pilots} adversarial stick sequences (vsrc.pilots.adversarial) × {n_worlds} "
        "worlds per method and condition; ghost walls (contact: centre closer than "
        "R − 1 mm to a wall; a negative clearance is how deep into the wall). "
        "Conditions: map = perfect map; lidar = simulated 360-beam LIDAR at 20 Hz; delay = "
        "perfect map, the controller sees the state 0.1 s late, every method's latency "
        "compensation given 0.1 s; delay-margin = the same with every method's margin "
        "0.1 m beyond the radius (experiments/baselines.py condition_params).",
        "",
        "| method | " + " | ".join(f"{c}: contact trials" for c in CONDITIONS) + " | "
        + " | ".join(f"{c}: contact time [s]" for c in CONDITIONS) + " | "
        + " | ".join(f"{c}: min clearance [mm]" for c in CONDITIONS) + " |",
        "|---|" + "---:|" * (3 * len(CONDITIONS)),
    ]  # fmt: skip
    cond = tables["condition"]
    methods = [m for m in ATTACK_METHODS if m in set(attack["method"])]
    present = [c for c in CONDITIONS if c in set(attack["condition"])]
    for m in methods:
        cells = []
        for what in ("contact_trials", "contact_time", "min_clearance"):
            for c in CONDITIONS:
                if c not in present or (m, c) not in cond.index:
                    cells.append("—")
                    continue
                r = cond.loc[(m, c)]
                if what == "contact_trials":
                    cells.append(f"{int(r.contact_trials)} / {int(r.trials)}")
                elif what == "contact_time":
                    cells.append(f"{r.contact_time:.1f}")
                else:
                    cells.append(f"{1000 * r.min_clearance:.0f}")
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    worlds = list(dict.fromkeys(attack["world"]))
    lines += [
        "",
        "Trials with contact per world (all conditions):",
        "",
        "| method | " + " | ".join(worlds) + " |",
        "|---|" + "---:|" * len(worlds),
    ]
    wt = tables["world"]
    for m in methods:
        cells = [
            str(int(wt.loc[(m, w)].contact_trials)) if (m, w) in wt.index else "—" for w in worlds
        ]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    lines.append("")
    if stats is not None:
        lines += _study_markdown(stats)
    return "\n".join(lines)


def _study_markdown(stats: dict) -> list[str]:
    from vsrc.analysis.comparison import COMPARISON_METRICS

    metrics = stats["metrics"]
    names = ["t_trial", "d_total", "t_collision", *COMPARISON_METRICS]
    units = {"t_trial": "s", "d_total": "m", "t_collision": "s", "min_clearance": "mm",
             "intent_fidelity": "1", "time_blocked": "s", "jerk_rms": "m/s³"}  # fmt: skip
    lines = [
        "## The comparison study",
        "",
        "Means (sd) over subjects of the subject means; t_trial and d_total over completed "
        "trials, the others over every trial. rANOVA over every method (p, "
        "Greenhouse–Geisser corrected) in the last row.",
        "",
        "| method | " + " | ".join(f"{n} [{units[n]}]" for n in names if n in metrics) + " |",
        "|---|" + "---:|" * sum(n in metrics for n in names),
    ]
    for m in stats["methods"]:
        cells = []
        for n in names:
            if n not in metrics:
                continue
            k = 1000.0 if n == "min_clearance" else 1.0
            mean, sd = metrics[n]["means"].get(m), metrics[n]["sds"].get(m)
            fmt = "{:.0f}" if n == "jerk_rms" else "{:.3f}" if n == "t_collision" else "{:.2f}"
            cells.append(
                f"{_f(None if mean is None else k * mean, fmt)} "
                f"({_f(None if sd is None else k * sd, fmt)})"
            )
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    ps = []
    for n in names:
        if n not in metrics:
            continue
        a = metrics[n].get("anova") or {}
        p = a.get("p_gg")
        ps.append("—" if p is None else ("< 0.001" if p < 0.001 else f"{p:.3f}"))
    lines += ["| rANOVA p_GG | " + " | ".join(ps) + " |", ""]
    by_world = stats.get("comparison_by_world") or {}
    if by_world:
        lines += [
            "Per world (mean over subjects): intent deviation / time blocked [s] / "
            "smallest clearance [mm].",
            "",
            "| method | " + " | ".join(short(w) for w in by_world) + " |",
            "|---|" + "---:|" * len(by_world),
        ]
        for m in stats["methods"]:
            cells = []
            for w in by_world:
                r = by_world[w].get(m)
                cells.append(
                    "—"
                    if r is None
                    else f"{_f(r['intent_fidelity'])} / {_f(r['time_blocked'])} / "
                    f"{_mm(r['min_clearance'])}"
                )
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
        lines.append("")
    lines.append(f"Notes: {'; '.join(stats.get('notes') or []) or 'none'}")
    lines.append("")
    return lines


# --- figures -----------------------------------------------------------------------------


ZOOM = {"doorway": (4.2, 7.8, 1.9, 4.1)}
"""The part of a world the trajectory figure shows (x0, x1, y0, y1) [m]; whole otherwise."""


def _walls(ax, segs: np.ndarray, radius: float) -> None:
    """Walls in black, and in grey where the robot's centre would touch (within R)."""
    import matplotlib.patches as mpatches

    for x0, y0, x1, y1 in segs:
        d = np.array([x1 - x0, y1 - y0])
        n = np.array([-d[1], d[0]]) / max(float(np.hypot(*d)), 1e-12) * radius
        quad = [(x0 + n[0], y0 + n[1]), (x1 + n[0], y1 + n[1]), (x1 - n[0], y1 - n[1]),
                (x0 - n[0], y0 - n[1])]  # fmt: skip
        ax.add_patch(mpatches.Polygon(quad, color="0.88", lw=0, zorder=0))
        for x, y in ((x0, y0), (x1, y1)):
            ax.add_patch(mpatches.Circle((x, y), radius, color="0.88", lw=0, zorder=0))
        ax.plot([x0, x1], [y0, y1], color="k", lw=1.0, zorder=1)


def trajectories_figure(study_dir: Path, world_name: str, dpi: int = 80) -> bytes:
    """Every trial's path in one world, a panel per method (zoomed as :data:`ZOOM`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vsrc.analysis.reading import _read_log
    from vsrc.core.params import Params
    from vsrc.sim.geometry import segments
    from vsrc.sim.world import load_world

    trials = pd.read_csv(study_dir / "trials.csv")
    trials["short"] = trials["world"].map(short)
    methods = [m for m in STUDY_METHODS if m in set(trials["method"])]
    world = load_world(world_path(world_name))
    segs = segments(world)
    radius = Params().robot_radius
    zoom = ZOOM.get(world_name)
    xs, ys = segs[:, [0, 2]], segs[:, [1, 3]]
    full = (xs.min() - 0.3, xs.max() + 0.3, ys.min() - 0.3, ys.max() + 0.3)
    x0, x1, y0, y1 = zoom or full
    cols = 4
    rows_n = -(-(len(methods) + 1) // cols)
    width = 3.4 * cols
    height = rows_n * ((width / cols) * (y1 - y0) / (x1 - x0) + 0.75) + 1.0
    fig, axes = plt.subplots(rows_n, cols, figsize=(width, height), squeeze=False,
                             layout="constrained")  # fmt: skip
    flat = axes.ravel()
    for ax, m in zip(flat, methods, strict=False):
        _walls(ax, segs, radius)
        rows = trials[(trials["short"] == world_name) & (trials["method"] == m)]
        for r in rows.itertuples():
            log = _read_log(study_dir / r.log, ("x", "y"))
            ok = bool(r.completed)
            ax.plot(log["x"], log["y"], lw=0.6, alpha=0.45 if ok else 0.6,
                    color="tab:blue" if ok else "tab:red", zorder=2)  # fmt: skip
        for t in world.targets:
            ax.add_patch(plt.Circle(t.center, t.radius, fill=False, color="tab:green", lw=1.2,
                                    zorder=3))  # fmt: skip
        done = int(rows["completed"].astype(bool).sum())
        ax.set_title(f"{m}: {done} of {len(rows)} trials completed", fontsize=10)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    key = flat[len(methods)]
    if zoom is not None:  # the whole world, with the zoomed part marked
        _walls(key, segs, radius)
        key.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, color="tab:orange",
                                    lw=1.5))  # fmt: skip
        key.plot(*np.asarray(world.route).T, color="tab:green", lw=0.8, ls="--")
        for t in world.targets:
            key.add_patch(plt.Circle(t.center, t.radius, fill=False, color="tab:green", lw=1.0))
        key.set_xlim(full[0], full[1])
        key.set_ylim(full[2], full[3])
        key.set_aspect("equal")
        key.set_title("whole world, route dashed (orange: shown)", fontsize=10)
        key.tick_params(labelsize=7)
    else:
        key.axis("off")
    for ax in flat[len(methods) + 1 :]:
        ax.axis("off")
    fig.supxlabel("x [m]", fontsize=9)
    fig.supylabel("y [m]", fontsize=9)
    fig.suptitle(
        f"Comparison study, world '{world_name}': every trial's path "
        f"({trials['subject'].nunique()} subjects × 2 flights)\nblue: completed; red: not "
        f"completed within {STUDY_MAX_TIME:g} s; green circles: targets; grey: within "
        "R = 0.2 m of a wall (the robot's centre there is in contact)",
        fontsize=11,
    )
    return _png(fig, dpi)


def boxplot_figure(study_dir: Path, dpi: int = 80) -> bytes:
    """Box plots of the subject means per method: t_trial and the comparison metrics."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vsrc.analysis.comparison import (
        COMPARISON_METRICS,
        COMPARISON_NAMES,
        comparison_subject_means,
        study_comparison,
    )
    from vsrc.analysis.reading import load_study

    study = load_study(study_dir)
    frame, _ = study_comparison(study)
    means = comparison_subject_means(frame)
    done = study.trials[study.trials["completed"].astype(bool)]
    t_means = done.groupby(["subject", "method"])["t_trial"].mean().reset_index()
    methods = [m for m in STUDY_METHODS if m in set(frame["method"])]
    panels = [("t_trial", "trial time (completed) [s]", t_means)] + [
        (
            n,
            f"{COMPARISON_NAMES[n]} [{u}]"
            + ("\n(0: the command is the stick's)" if n == "intent_fidelity" else ""),
            means,
        )
        for n, u in zip(COMPARISON_METRICS, ("mm", "1", "s", "m/s³"), strict=True)
    ]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.0 * len(panels), 3.4), layout="constrained")
    for ax, (n, label, data) in zip(axes, panels, strict=True):
        k = 1000.0 if n == "min_clearance" else 1.0
        values = [k * data.loc[data["method"] == m, n].dropna().to_numpy() for m in methods]
        ax.boxplot(values, showfliers=True)
        ax.set_xticks(range(1, len(methods) + 1), methods, rotation=60, fontsize=8)
        ax.set_title(label, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
        if n == "jerk_rms":
            ax.set_yscale("log")
    fig.suptitle(
        "Comparison study: subject means per method (one point per subject; 4 worlds × 2 "
        "flights each)",
        fontsize=10,
    )
    return _png(fig, dpi)


def attack_figure(attack: pd.DataFrame, dpi: int = 80) -> bytes:
    """Trials with contact per method and world under attack, a panel per condition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = [m for m in ATTACK_METHODS if m in set(attack["method"])]
    worlds = list(dict.fromkeys(attack["world"]))
    conditions = [c for c in CONDITIONS if c in set(attack["condition"])]
    total = int(attack.groupby(["method", "world", "condition"]).size().max())
    labels = {"map": "perfect map", "lidar": "LIDAR (20 Hz)",
              "delay": "state 0.1 s late,\nlatency compensation 0.1 s",
              "delay-margin": "state 0.1 s late,\nlatency 0.1 s and margin 0.1 m"}  # fmt: skip
    fig, axes = plt.subplots(1, len(conditions), figsize=(4.3 * len(conditions) + 1.0, 5.2),
                             squeeze=False, layout="constrained", sharey=True)  # fmt: skip
    im = None
    for ax, c in zip(axes[0], conditions, strict=True):
        part = attack[attack["condition"] == c]
        table = part.pivot_table(index="method", columns="world", values="contact", aggfunc="sum")
        table = table.reindex(index=methods, columns=worlds)
        im = ax.imshow(table.to_numpy(dtype=float), cmap="Reds", vmin=0, vmax=total,
                       aspect="auto")  # fmt: skip
        for i in range(len(methods)):
            for j in range(len(worlds)):
                v = table.iat[i, j]
                text = "—" if not np.isfinite(v) else f"{int(v)}"
                color = "white" if v > total / 2 else "black"
                ax.text(j, i, text, ha="center", va="center", fontsize=8, color=color)
        ax.set_xticks(range(len(worlds)), worlds, rotation=45, fontsize=8, ha="right")
        ax.set_yticks(range(len(methods)), methods, fontsize=9)
        ax.set_title(labels.get(c, c), fontsize=10)
    fig.colorbar(im, ax=axes[0, -1], label=f"trials with contact (of {total} sequences)")
    fig.suptitle(
        f"Safety under attack: of {total} adversarial stick sequences per world, how many "
        "touched a wall (ghost walls)",
        fontsize=11,
    )
    return _png(fig, dpi)


def _png(fig, dpi: int) -> bytes:
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue()


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out-dir", type=Path, default=Path("out/baselines"))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--subjects", type=int, default=STUDY_SUBJECTS)
    parser.add_argument("--dpi", type=int, default=80)
    parser.add_argument(
        "--seeds",
        default=",".join(map(str, STUDY_SEEDS)),
        help="the comparison study's seeds (the first gives the figures)",
    )
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs must be >= 1, got {args.jobs}")
    from vsrc.files import write_atomic

    out = args.out_dir
    out.mkdir(parents=True, exist_ok=True)
    parser_seeds = tuple(int(x) for x in args.seeds.split(","))
    start = time.perf_counter()
    attack = run_attack(out, args.jobs)
    all_stats = [run_study(out, args.jobs, args.subjects, seed) for seed in parser_seeds]
    stats = all_stats[0]
    spread = seed_spread(all_stats)
    write_atomic(out / "seeds.csv", spread.to_csv(float_format="%.6g"))
    figures = {
        "trajectories-doorway": trajectories_figure(out / "study", "doorway", dpi=args.dpi),
        "trajectories-pillars": trajectories_figure(out / "study", "pillars", dpi=args.dpi),
        "metrics": boxplot_figure(out / "study", dpi=args.dpi),
        "attack": attack_figure(attack, dpi=args.dpi),
    }
    for name, png in figures.items():
        write_atomic(out / f"{name}.png", png)
    text = markdown(attack, stats, time.perf_counter() - start, subjects=args.subjects,
                    spread=spread, seeds=parser_seeds)  # fmt: skip
    write_atomic(out / "baselines.md", text)
    print(f"The tables are in {out / 'baselines.md'}; figures {', '.join(figures)}.png")


if __name__ == "__main__":
    try:
        main()
    except (ValueError, OSError) as exc:  # a study directory that holds another study, …
        raise SystemExit(f"baselines: {exc}") from None
