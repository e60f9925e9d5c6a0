"""A synthetic study directory for the analysis tests, written without the simulator.

:func:`write_synthetic_study` draws per-trial metrics with known method effects and
writes short straight-line logs along each world's route, with a stick and a command
whose risk scale σ is known (:data:`SIGMA_INSIDE` in the hallway, rising to 1 past the
exit).
"""

import json
from pathlib import Path

import numpy as np
import pandas as pd

from vsrc.analysis.exitprofile import exit_axis
from vsrc.analysis.stats import METRICS
from vsrc.sim.world import load_world

METHODS = ("C", "H", "R1", "R2", "R3")
WORLDS = ("hallway-1", "hallway-2", "hallway-3", "hallway-4")

# Mean per method of each metric [s, m, s, m]: the paper's pattern (Fig. 5), with
# t_trial ≈ 25 s for C/H/R3, 60 s for R1 and 35 s for R2.
EFFECTS = {
    "t_trial": {"C": 25.0, "H": 25.5, "R1": 60.0, "R2": 35.0, "R3": 25.5},
    "d_total": {"C": 40.0, "H": 39.6, "R1": 39.4, "R2": 43.0, "R3": 39.5},
    "t_collision": {"C": 0.6, "H": 0.5, "R1": 0.0, "R2": 0.0, "R3": 0.0},
    "d_overshoot": {"C": 0.0, "H": 0.0, "R1": 0.9, "R2": 0.8, "R3": 0.3},
}
NOISE = {"t_trial": 3.0, "d_total": 0.8, "t_collision": 0.3, "d_overshoot": 0.2}

SIGMA_INSIDE = 0.4
"""σ of the synthetic logs of the R methods before the exit (C and H: 1 everywhere)."""


def synthetic_sigma(method: str, s: np.ndarray) -> np.ndarray:
    """The synthetic logs' risk scale at distance ``s`` [m] past the exit: 1 for C and H;
    for X, SIGMA_INSIDE before the exit and 1 after (a jump); for X-RL a ramp of
    0.6 per metre from SIGMA_INSIDE after the exit."""
    if not method.startswith("R"):
        return np.ones_like(s)
    if method.endswith("-RL"):
        return np.clip(SIGMA_INSIDE + 0.6 * s, SIGMA_INSIDE, 1.0)
    return np.where(s < 0, SIGMA_INSIDE, 1.0)


def write_synthetic_study(
    directory: Path,
    *,
    n_subjects: int = 6,
    methods=METHODS,
    seed: int = 0,
    logs_for: int = 2,
    incomplete: int = 1,
    tlx: bool = True,
    rankings: bool = True,
    profile_columns: bool = True,
    plan: bool = False,
) -> Path:
    """Write a study directory: trials.csv, a few logs, tlx.csv, rankings.csv, protocol.json.

    Each subject flies each world twice with each method (8 trials); trial metrics
    are the method's effect + a subject offset + noise, clipped at 0; contact and
    overshoot are zero where the effect is. The first ``logs_for`` subjects get a
    parquet log per trial (the world's route with a little sideways wobble, 0.1 s
    steps); the last ``incomplete`` trials of subject 1 are marked incomplete. With
    ``profile_columns`` the logs have the stick, command and target columns (σ as
    :func:`synthetic_sigma`), without them only ``t, x, y, vx, vy, contact, button``.
    With ``plan`` protocol.json lists every trial written (``trials``, as ``vsrc study
    simulate`` does).
    """
    rng = np.random.default_rng(seed)
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "logs").mkdir(exist_ok=True)
    worlds = {w: load_world(w) for w in WORLDS}
    rows = []
    for s in range(1, n_subjects + 1):
        offset = {m: rng.normal(0, NOISE[m]) for m in METRICS}
        order = [methods[(i + s) % len(methods)] for i in range(len(methods))]
        for block, method in enumerate(order, start=1):
            flights = [w for w in WORLDS for _ in range(2)]
            for trial, i in enumerate(rng.permutation(len(flights)), start=1):
                world = flights[i]
                row = {
                    "subject": s,
                    "block": block,
                    "trial": trial,
                    "method": method,
                    "label": f"Method {block}",
                    "world": world,
                    "repetition": 1 + flights[:i].count(world),
                    "seed": int(rng.integers(1 << 31)),
                }
                for m in METRICS:
                    mean = EFFECTS[m].get(method, EFFECTS[m]["R3"])
                    value = mean + offset[m] * (mean > 0) + rng.normal(0, NOISE[m]) * (mean > 0)
                    row[m] = max(0.0, value)
                row["completed"] = True
                row["log"] = ""
                if s <= logs_for:
                    rel = f"logs/s{s:02d}-b{block}-t{trial}-{method}-{world}.parquet"
                    _write_log(directory / rel, worlds[world], method, rng, profile_columns)
                    row["log"] = rel
                rows.append(row)
    frame = pd.DataFrame(rows)
    if incomplete:
        last = frame.index[frame["subject"] == 1][-incomplete:]
        frame.loc[last, "completed"] = False
        frame.loc[last, "t_trial"] = 300.0  # a time-out: not the task's time
    frame.to_csv(directory / "trials.csv", index=False)
    if tlx:
        scales = ("mental", "physical", "temporal", "performance", "effort", "frustration")
        t = [
            {
                "subject": s,
                "block": b,
                "method": m,
                **{k: int(5 * rng.integers(2, 19)) for k in scales},
            }
            for s in range(1, n_subjects + 1)
            for b, m in enumerate(methods, start=1)
        ]
        pd.DataFrame(t).to_csv(directory / "tlx.csv", index=False)
    if rankings:
        r = []
        for s in range(1, n_subjects + 1):
            for q in ("favorite", "complex", "quick"):
                for rank, m in enumerate(rng.permutation(list(methods)), start=1):
                    r.append({"subject": s, "question": q, "method": m, "rank": rank})
        pd.DataFrame(r).to_csv(directory / "rankings.csv", index=False)
    protocol = {"schema_version": 1, "kind": "simulated", "config": {"methods": list(methods)}}
    if plan:
        keys = ["subject", "block", "trial", "method", "label", "world", "repetition", "seed"]
        protocol["trials"] = frame[keys].to_dict("records")
    (directory / "protocol.json").write_text(json.dumps(protocol))
    return directory


def _write_log(path: Path, world, method: str, rng: np.random.Generator, profile: bool) -> None:
    """A log along the world's route: straight segments, 5 cm steps, a small sideways
    offset; the stick points along the path at full deflection and the command is
    ``synthetic_sigma · S_c · stick`` (Table I's S_c = 5 m/s)."""
    route = world.route
    pieces = []
    for a, b in zip(route[:-1], route[1:], strict=True):
        n = max(2, int(np.hypot(*(b - a)) / 0.05))
        pieces.append(a + np.linspace(0, 1, n, endpoint=False)[:, None] * (b - a))
    xy = np.vstack([*pieces, route[-1:]]) + rng.normal(0, 0.03, size=(1, 2))
    n = len(xy)
    columns = {
        "t": np.arange(n) * 0.1,
        "x": xy[:, 0],
        "y": xy[:, 1],
        "vx": np.gradient(xy[:, 0]) / 0.1,
        "vy": np.gradient(xy[:, 1]) / 0.1,
        "contact": np.zeros(n, dtype=bool),
        "button": np.zeros(n, dtype=bool),
    }
    if profile:
        step = np.gradient(xy, axis=0)
        stick = step / np.linalg.norm(step, axis=1, keepdims=True)
        m, e = exit_axis(world)
        cmd = 5.0 * synthetic_sigma(method, (xy - m) @ e)[:, None] * stick
        columns |= {"stick_x": stick[:, 0], "stick_y": stick[:, 1], "cmd_x": cmd[:, 0],
                    "cmd_y": cmd[:, 1], "target": _targets(xy, world)}  # fmt: skip
    pd.DataFrame(columns).to_parquet(path, index=False)


def _targets(xy: np.ndarray, world) -> np.ndarray:
    """The log's ``target`` column: the index of the target not yet reached at each row."""
    out, k = np.zeros(len(xy), dtype=np.int64), 0
    for i, p in enumerate(xy):
        out[i] = k
        if k < len(world.targets) and np.hypot(*(p - world.targets[k].center)) <= 0.2:
            k += 1
    return out
