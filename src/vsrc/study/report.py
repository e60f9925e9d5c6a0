"""Analyse a study directory: ``stats.json``, the figures and one HTML page.

:func:`analyze` is the library side of ``vsrc study analyze DIR``. It reads the
study directory (the same layout for simulated and real studies)::

    DIR/trials.csv      one row per trial (subject, block, method, world, repetition,
                        t_trial, d_total, t_collision, d_overshoot, completed, log, ...)
    DIR/logs/…parquet   each trial's 100 Hz log (x, y [m], …), named by the log column
    DIR/tlx.csv         optional: subject, block, method and the six TLX subscales
    DIR/rankings.csv    optional: subject, question, method, rank
    DIR/protocol.json   optional: the method order (``methods`` or ``config.methods``)
                        and the laws' parameters (``config.params``)

and writes to the report directory (default ``DIR/report``)::

    stats.json          StudyStats.to_dict() plus the comparison with the paper
    subject_means.csv   each subject's mean of each metric per method
    metrics.png         the paper's Fig. 5
    trajectories.png    every trial's path, per world and method (when logs exist)
    exit.png            paths at the hallway exit under each X and X-RL (when both exist)
    exit_profile.png    risk scale and speed against distance past the exit, per method
                        (when logs with stick and command columns exist)
    tlx.png             NASA-TLX (when tlx.csv exists)
    rankings.png        the rankings (when rankings.csv exists)
    report.html         one self-contained page: figures embedded, no external files

Every file is written atomically (a temporary file, then a rename).
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vsrc.core.params import Params
from vsrc.files import write_atomic
from vsrc.study.exitprofile import (
    PROFILE_COLUMNS,
    ExitProfile,
    binned_profile,
    exit_profile,
    target_span,
)
from vsrc.study.paper import Comparison, compare_with_paper
from vsrc.study.stats import (
    ALPHA,
    INCOMPLETE_POLICY,
    METRIC_NAMES,
    METRIC_UNITS,
    METRICS,
    jsonable,
    study_methods,
    study_stats,
)

__all__ = [
    "Study",
    "TrialLogs",
    "analyze",
    "exit_profiles",
    "load_logs",
    "load_study",
    "load_trajectories",
    "load_worlds",
    "rate_limited_pairs",
    "rate_limited_tests",
    "render_html",
    "study_params",
    "study_scale_rate",
]

_MAX_PATH_POINTS = 800


@dataclass(frozen=True)
class Study:
    """The files of a study directory, read.

    Attributes
    ----------
    directory : pathlib.Path
    trials : pandas.DataFrame
        ``trials.csv`` as read (every column kept).
    tlx, rankings : pandas.DataFrame or None
        ``tlx.csv`` and ``rankings.csv``, None when absent.
    protocol : dict or None
        ``protocol.json``, None when absent.
    """

    directory: Path
    trials: pd.DataFrame
    tlx: pd.DataFrame | None = None
    rankings: pd.DataFrame | None = None
    protocol: dict | None = None

    @property
    def declared_methods(self) -> list[str] | None:
        """The method order the protocol declares, if it declares one."""
        p = self.protocol or {}
        for methods in (p.get("methods"), (p.get("config") or {}).get("methods")):
            if isinstance(methods, list) and all(isinstance(m, str) for m in methods):
                return methods
        return None

    @property
    def declared_worlds(self) -> list[str] | None:
        """The world order the protocol declares, if it declares one."""
        p = self.protocol or {}
        for worlds in (p.get("worlds"), (p.get("config") or {}).get("worlds")):
            if isinstance(worlds, list) and all(isinstance(w, str) for w in worlds):
                return worlds
        return None

    @property
    def kind(self) -> str:
        """``"simulated"`` or ``"real"`` when the protocol says so, else ``"user"``."""
        kind = (self.protocol or {}).get("kind")
        return kind if isinstance(kind, str) and kind else "user"


def _read_csv(path: Path, required: Sequence[str]) -> pd.DataFrame:
    try:
        frame = pd.read_csv(path, dtype={"method": str, "world": str, "log": str})
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: cannot be read as CSV: {e}") from None
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)}")
    return frame


def load_study(study_dir: str | os.PathLike) -> Study:
    """Read a study directory's files.

    Parameters
    ----------
    study_dir : str or path-like

    Returns
    -------
    Study

    Raises
    ------
    FileNotFoundError
        If ``trials.csv`` is missing.
    ValueError
        If a file cannot be parsed or lacks a required column (the message names
        the file and the columns), or ``trials.csv`` has no rows.
    """
    d = Path(study_dir)
    path = d / "trials.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file (is {d} a study directory?)")
    trials = _read_csv(path, ("subject", "method", "completed", *METRICS))
    if trials.empty:
        raise ValueError(f"{path}: no trials")
    tlx = rankings = protocol = None
    if (d / "tlx.csv").is_file():
        tlx = _read_csv(d / "tlx.csv", ("subject", "method"))
    if (d / "rankings.csv").is_file():
        rankings = _read_csv(d / "rankings.csv", ("subject", "question", "method", "rank"))
    if (d / "protocol.json").is_file():
        try:
            protocol = json.loads((d / "protocol.json").read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise ValueError(f"{d / 'protocol.json'}: not valid JSON: {e}") from None
        if not isinstance(protocol, dict):
            protocol = None
    return Study(d, trials, tlx, rankings, protocol)


def _world_order(study: Study) -> list[str]:
    if "world" not in study.trials.columns:
        return []
    present = sorted(dict.fromkeys(study.trials["world"].dropna().astype(str)))
    return list(study_methods(present, study.declared_worlds or present))


def _logged_worlds(study: Study) -> list[str]:
    """The study's worlds (in order) that have at least one trial with a log."""
    trials = study.trials
    if "log" not in trials.columns:
        return []
    logged = set(trials.loc[trials["log"].notna(), "world"].astype(str))
    return [w for w in _world_order(study) if w in logged]


def load_worlds(names: Iterable[str], study_dir: str | os.PathLike) -> tuple[dict, list[str]]:
    """Load each world by built-in name or by path (relative paths from the study).

    Returns
    -------
    worlds : dict of str to World or None
        None for a world that cannot be loaded.
    notes : list of str
        One per world that could not be loaded, with the reason.
    """
    from vsrc.sim.world import WorldError, load_world, world_names

    worlds, notes = {}, []
    builtin = set(world_names())
    for name in names:
        target: str | Path = name
        if name not in builtin and not Path(name).is_absolute():
            target = Path(study_dir) / name
        try:
            worlds[name] = load_world(target)
        except (WorldError, OSError) as e:
            worlds[name] = None
            notes.append(f"world {name!r} not drawn: {e}")
    return worlds, notes


def study_params(study: Study) -> tuple[Params, list[str]]:
    """The laws' parameters the study ran with, from ``protocol.json``'s ``config.params``.

    Returns
    -------
    params : Params
        The recorded parameters, or the Table I defaults when the protocol records
        none (or records values Params rejects).
    notes : list of str
        Empty when the recorded parameters were used, else one note saying why not.
    """
    p = study.protocol or {}
    recorded = (p.get("config") or {}).get("params", p.get("params"))
    if not isinstance(recorded, dict):
        return Params(), ["protocol.json records no law parameters: the exit profile uses "
                          "the Table I defaults (Params())"]  # fmt: skip
    known = {f.name for f in fields(Params)}
    try:
        return Params(**{k: v for k, v in recorded.items() if k in known}), []
    except (TypeError, ValueError) as e:
        return Params(), [f"protocol.json's law parameters rejected ({e}): the exit profile "
                          "uses the Table I defaults (Params())"]  # fmt: skip


def study_scale_rate(study: Study) -> float:
    """The rise limit [1/s] of the study's rate-limited methods, from ``protocol.json``
    (``config.scale_rate``); :data:`~vsrc.core.controller.DEFAULT_SCALE_RATE` when it
    records none."""
    from vsrc.core.controller import DEFAULT_SCALE_RATE

    rate = ((study.protocol or {}).get("config") or {}).get("scale_rate")
    if isinstance(rate, int | float) and not isinstance(rate, bool) and math.isfinite(rate):
        return float(rate) if rate > 0 else DEFAULT_SCALE_RATE
    return DEFAULT_SCALE_RATE


@dataclass(frozen=True)
class TrialLogs:
    """What :func:`load_logs` took from the trial logs, by ``(world, method)``.

    Attributes
    ----------
    paths : dict of (str, str) to list of ndarray, shape (N, 2)
        Each trial's positions [m], thinned to at most 800 points.
    profiles : dict of (str, str) to list of pandas.DataFrame
        Each trial's :func:`~vsrc.study.exitprofile.exit_profile` (columns ``s``,
        ``sigma``, ``speed``), for trials whose world loaded and whose log has the
        stick and command columns.
    notes : list of str
        Logs that are missing, unreadable or without those columns, counted.
    """

    paths: dict[tuple[str, str], list[np.ndarray]]
    profiles: dict[tuple[str, str], list[pd.DataFrame]]
    notes: list[str]


def _read_log(path: Path, wanted: Sequence[str]) -> pd.DataFrame:
    """The columns of ``wanted`` that the parquet log has, in one read."""
    import pyarrow.parquet as pq

    log = pq.ParquetFile(path)
    names = set(log.schema_arrow.names)
    return log.read(columns=[c for c in wanted if c in names]).to_pandas()


def _thin(xy: np.ndarray) -> np.ndarray:
    if len(xy) <= _MAX_PATH_POINTS:
        return xy
    return xy[np.unique(np.linspace(0, len(xy) - 1, _MAX_PATH_POINTS).astype(int))]


def load_logs(
    study: Study,
    worlds: dict | None = None,
    params: Params | None = None,
    *,
    progress: bool = False,
) -> TrialLogs:
    """Read every trial's log once: its path and, where possible, its exit profile.

    Parameters
    ----------
    study : Study
    worlds : dict of str to World or None, optional
        From :func:`load_worlds`; a trial gets an exit profile only when its world
        is here and not None. None: paths only.
    params : Params, optional
        The laws' parameters for the profile's risk scale (:func:`study_params`);
        Table I defaults if omitted.
    progress : bool
        Show a progress bar (tqdm) while reading.

    Returns
    -------
    TrialLogs
        Only the columns needed are read: ``x, y`` and, for a trial with a world,
        :data:`~vsrc.study.exitprofile.PROFILE_COLUMNS`.
    """
    trials = study.trials
    if "log" not in trials.columns or "world" not in trials.columns:
        return TrialLogs({}, {}, ["no log column in trials.csv: no trajectories"])
    worlds = worlds or {}
    rows = trials[trials["log"].notna()]
    rows_iter: Iterable = rows.itertuples(index=False)
    if progress:
        from tqdm import tqdm

        rows_iter = tqdm(rows_iter, total=len(rows), desc="reading logs", unit="log")
    paths: dict[tuple[str, str], list[np.ndarray]] = {}
    profiles: dict[tuple[str, str], list[pd.DataFrame]] = {}
    missing, unreadable, bare = 0, 0, 0
    for row in rows_iter:
        path = study.directory / str(row.log)
        key = (str(row.world), str(row.method))
        world = worlds.get(key[0])
        if not path.is_file():
            missing += 1
            continue
        try:
            log = _read_log(path, PROFILE_COLUMNS if world is not None else ("x", "y"))
            xy = log[["x", "y"]].to_numpy(dtype=float)
        except Exception:  # noqa: BLE001 - any unreadable log is skipped and counted
            unreadable += 1
            continue
        paths.setdefault(key, []).append(_thin(xy))
        if world is None:
            continue
        if set(PROFILE_COLUMNS) <= set(log.columns):
            profiles.setdefault(key, []).append(exit_profile(log, world, params, key[1]))
        else:
            bare += 1
    notes = []
    if missing:
        notes.append(f"{missing} trial log(s) missing: their paths are not drawn")
    if unreadable:
        notes.append(f"{unreadable} trial log(s) unreadable (no x, y columns?): not drawn")
    if bare:
        notes.append(
            f"{bare} trial log(s) without the columns {', '.join(PROFILE_COLUMNS)}: "
            "left out of the exit profile"
        )
    return TrialLogs(paths, profiles, notes)


def load_trajectories(
    study: Study, *, progress: bool = False
) -> tuple[dict[tuple[str, str], list[np.ndarray]], list[str]]:
    """Every trial's path from its log, thinned to at most 800 points.

    Parameters
    ----------
    study : Study
    progress : bool
        Show a progress bar (tqdm) while reading.

    Returns
    -------
    paths : dict of (world, method) to list of ndarray, shape (N, 2)
        Positions [m].
    notes : list of str
        Logs that are missing or unreadable, counted.

    See Also
    --------
    load_logs : the paths and the exit profiles in one read.
    """
    logs = load_logs(study, progress=progress)
    return logs.paths, logs.notes


def exit_profiles(
    profiles: dict[tuple[str, str], list[pd.DataFrame]], methods: Sequence[str]
) -> dict[str, ExitProfile]:
    """Each method's trials, pooled over the worlds and binned (default bins).

    Parameters
    ----------
    profiles : dict of (world, method) to list of pandas.DataFrame
        :attr:`TrialLogs.profiles`.
    methods : sequence of str
        The order of the result; methods without a profile are left out.

    Returns
    -------
    dict of str to ExitProfile
        From :func:`~vsrc.study.exitprofile.binned_profile`.
    """
    out = {}
    for m in methods:
        frames = [f for (_, method), fs in profiles.items() if method == m for f in fs]
        if frames:
            out[m] = binned_profile(frames)
    return out


def rate_limited_pairs(methods: Sequence[str]) -> list[tuple[str, str]]:
    """Every ``(X, X-RL)`` with both present, in the order of ``X`` in ``methods``.

    Examples
    --------
    >>> rate_limited_pairs(["C", "R1", "R3", "R3-RL", "R1-RL", "R2-RL"])
    [('R1', 'R1-RL'), ('R3', 'R3-RL')]
    """
    present = set(methods)
    return [(m, f"{m}-RL") for m in methods if f"{m}-RL" in present]


def rate_limited_tests(
    subject_means: pd.DataFrame, pairs: Sequence[tuple[str, str]]
) -> dict[str, dict[str, dict]]:
    """A paired t-test over subjects of X-RL against X, per pair and metric.

    Tukey's comparisons answer for every pair of methods at once; this is the direct
    test of the one question a rate-limited method asks (the change it makes to its
    own law), and the only one for ``d_overshoot``, which Tukey leaves out.

    Returns
    -------
    dict
        ``{"X-RL": {metric: {"n", "mean_x", "mean_rl", "t", "p"}}}`` over the
        subjects with both methods; ``t`` and ``p`` are None when every paired
        difference is the same (e.g. no overshoot under either).

    Examples
    --------
    >>> means = pd.DataFrame({"subject": [1, 1, 2, 2, 3, 3],
    ...                       "method": ["R1", "R1-RL"] * 3,
    ...                       "t_trial": [20.0, 21.0, 22.0, 22.5, 21.0, 22.5],
    ...                       "d_total": 25.0, "d_overshoot": 0.0})
    >>> r = rate_limited_tests(means, [("R1", "R1-RL")])["R1-RL"]
    >>> r["t_trial"]["mean_rl"], round(r["t_trial"]["p"], 4), r["d_overshoot"]["p"]
    (22.0, 0.0742, None)
    """
    from scipy import stats as sps

    out: dict[str, dict[str, dict]] = {}
    for base, limited in pairs:
        x = subject_means[subject_means["method"] == base].set_index("subject")
        y = subject_means[subject_means["method"] == limited].set_index("subject")
        both = x.index.intersection(y.index)
        tests = {}
        for metric in ("t_trial", "d_total", "d_overshoot"):
            a = x.loc[both, metric].to_numpy(dtype=float)
            b = y.loc[both, metric].to_numpy(dtype=float)
            ok = np.isfinite(a) & np.isfinite(b)
            a, b = a[ok], b[ok]
            t = p = None
            if len(a) > 1 and np.ptp(b - a) > 0:
                res = sps.ttest_rel(b, a)
                t, p = float(res.statistic), float(res.pvalue)
            tests[metric] = {
                "n": int(len(a)),
                "mean_x": float(a.mean()) if len(a) else None,
                "mean_rl": float(b.mean()) if len(b) else None,
                "t": t,
                "p": p,
            }
        out[limited] = tests
    return out


# --- HTML -----------------------------------------------------------------------------------

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; max-width: 70rem;
       margin: 2rem auto; padding: 0 1.5rem; color: #222; line-height: 1.45; }
h1 { font-size: 1.7rem; margin-bottom: .2rem; } h2 { margin-top: 2.2rem;
     border-bottom: 1px solid #ddd; padding-bottom: .2rem; } h3 { margin-top: 1.4rem; }
.lead { font-size: 1.05rem; color: #444; }
table { border-collapse: collapse; margin: .6rem 0 1rem; font-size: .9rem; }
th, td { border: 1px solid #ddd; padding: .25rem .55rem; text-align: left; vertical-align: top; }
th { background: #f5f5f5; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1rem 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: .9rem; color: #444; margin-top: .3rem; }
.yes { background: #e3f4e1; } .no { background: #fbe3e1; } .partly { background: #fdf3d7; }
.na { background: #eee; color: #666; } .note { color: #555; font-size: .88rem; }
.sig { font-weight: 600; }
"""


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _f(x: Any, digits: int = 3) -> str:
    """A number to ``digits`` significant digits; '–' for None/NaN."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if abs(x) >= 10**digits:
        return f"{x:.0f}"
    text = f"{x:#.{digits}g}"  # keep trailing zeros: 60.0, 0.500
    return text.rstrip(".") if "e" not in text else f"{x:.{digits}g}"


def _p(p: Any) -> str:
    if p is None or not math.isfinite(p):
        return "–"
    return "&lt; 0.001" if p < 0.001 else f"{p:.3f}"


def _dfs(x: Any) -> str:
    if x is None:
        return "?"
    return f"{x:.0f}" if float(x).is_integer() else f"{x:.2f}"


def _table(header: Sequence[str], rows: Iterable[Sequence[str]], num_from: int = 1) -> str:
    """An HTML table; cells are HTML already; columns from ``num_from`` right-aligned."""
    out = ["<table><thead><tr>", *(f"<th>{h}</th>" for h in header), "</tr></thead><tbody>"]
    for row in rows:
        out.append("<tr>")
        for i, cell in enumerate(row):
            cls = ' class="num"' if i >= num_from else ""
            out.append(f"<td{cls}>{cell}</td>")
        out.append("</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def _figure(png: bytes | None, alt: str, caption: str) -> str:
    if not png:
        return ""
    data = base64.b64encode(png).decode("ascii")
    return (
        f'<figure><img src="data:image/png;base64,{data}" alt="{_e(alt)}">'
        f"<figcaption>{caption}</figcaption></figure>"
    )


def _anova_cells(a: dict | None) -> list[str]:
    if not a:
        return ["–"] * 6
    F = (
        "–"
        if a.get("F") is None
        else f"F({_dfs(a.get('df1'))}, {_dfs(a.get('df2'))}) = {a['F']:.2f}"
    )
    sig = a.get("significant")
    return [
        ", ".join(a.get("methods") or []),
        str(a.get("n_subjects", "–")),
        F,
        _p(a.get("p")),
        _f(a.get("eps_gg")),
        f'<span class="sig">{_p(a.get("p_gg"))}</span>' if sig else _p(a.get("p_gg")),
    ]


def _tukey_table(pairs: list[dict], unit: str) -> str:
    rows = []
    for t in pairs:
        sig = "yes" if t.get("significant") else "no"
        ci = "–"
        if t.get("ci_low") is not None:
            ci = f"[{_f(t['ci_low'])}, {_f(t['ci_high'])}]"
        rows.append(
            [
                f"{_e(t['a'])} − {_e(t['b'])}",
                _f(t.get("diff")),
                _f(t.get("se")),
                _f(t.get("q")),
                _dfs(t.get("df")) if t.get("df") is not None else "–",
                _p(t.get("p")),
                ci,
                f'<span class="sig">{sig}</span>' if sig == "yes" else sig,
            ]
        )
    return _table(
        [
            "pair a − b",
            f"diff [{unit}]",
            f"se [{unit}]",
            "q",
            "df",
            "p",
            f"{100 * (1 - ALPHA):.0f}% CI [{unit}]",
            "significant",
        ],
        rows,
    )


def _notes_of(doc: dict) -> list[str]:
    notes = list(doc.get("notes") or [])
    for name, m in (doc.get("metrics") or {}).items():
        for n in m.get("notes") or []:
            notes.append(f"{name}: {n}")
        for key in ("anova", "ttest_C_H"):
            if (m.get(key) or {}).get("note"):
                notes.append(f"{name} {key}: {m[key]['note']}")
        for t in m.get("tukey") or []:
            if t.get("note"):
                notes.append(f"{name} Tukey {t['a']}–{t['b']}: {t['note']}")
    for part in ("tlx", "rankings"):
        sub = doc.get(part) or {}
        notes += [f"{part}: {n}" for n in sub.get("notes") or []]
        if (sub.get("anova") or {}).get("note"):
            notes.append(f"{part} anova: {sub['anova']['note']}")
    return list(dict.fromkeys(notes))


class _Figures:
    """Figures of the page, numbered in the order they are placed (absent ones skipped)."""

    def __init__(self, pngs: dict[str, bytes]) -> None:
        self.pngs = pngs
        self.count = 0

    def __call__(self, name: str, alt: str, caption: str) -> str:
        if not self.pngs.get(name):
            return ""
        self.count += 1
        return _figure(self.pngs[name], alt, f"<b>Fig. {self.count}.</b> {caption}")


_EXIT_PROFILE_ALT = "risk scale and speed past the hallway exit, per method"
_EXIT_PROFILE_CAPTION = (
    "The risk scale σ = |V| / |V_0| (top: the commanded speed as a share of what the same "
    "law would command with no risk for the same stick, V_0 = S_c·S_h·P, or S_c·P for C; "
    "C and H are 1, a risk law its scale) and "
    "the robot's speed (bottom) against the distance past the hallway exit, along the "
    "direction from the exit's midpoint to the last target, on every trial's last leg, "
    "pooled over worlds and subjects: median over the 100 Hz ticks in 0.25 m bins (line; "
    "dashed: rate-limited methods) and quartiles (band); ticks with |V_0| &lt; 0.05 m/s "
    "(stick near centre) are left out of σ. Dashed line: the exit; red: the last target; "
    "triangles, if any: medians above the σ axis. <b>Reading it:</b> a jump of σ at 0 is what the "
    "limiter removes; a flat σ ≈ 1 means there is no jump to limit."
)


def _exit_profile_table(profile: dict, methods: Sequence[str], from_s: float = -0.5) -> str:
    """σ's median per method in the bins from ``from_s`` [m] on (where any method has data)."""
    methods = [m for m in methods if m in profile]
    if not methods:
        return ""
    s = profile[methods[0]]["s"]
    has_data = [
        any(profile[m]["sigma_median"][i] is not None for m in methods) for i in range(len(s))
    ]
    cols = [i for i, x in enumerate(s) if x >= from_s and has_data[i]]

    def cell(x: float | None) -> str:
        return "–" if x is None else f"{x:.2f}"

    rows = [[_e(m), *(cell(profile[m]["sigma_median"][i]) for i in cols)] for m in methods]
    return (
        '<p class="note">Median σ [1] by distance past the exit (bin centres [m]); '
        "the numbers behind the top panel, also in stats.json (exit_profile).</p>"
        + _table(["method", *(f"{s[i]:+.3f}" for i in cols)], rows)
    )


def _pair_rows(doc: dict, a: str, b: str) -> list[list[str]]:
    """The rows of one (X, X-RL) block: each metric's means, change and Tukey p."""
    rows = []
    for metric in ("t_trial", "d_total", "d_overshoot"):
        m = doc["metrics"].get(metric, {})
        means = m.get("means", {})
        x, y = means.get(a), means.get(b)
        change = "—"
        if x is not None and y is not None and x != 0:
            change = f"{100 * (y - x) / x:+.1f} %"
        elif x == 0 and y == 0:
            change = "no change (both 0)"
        pair = next((t for t in m.get("tukey", []) if {t["a"], t["b"]} == {a, b}), None)
        paired = (doc.get("rate_limited") or {}).get(b, {}).get(metric) or {}
        label = f"<b>{_e(a)} → {_e(b)}</b>" if not rows else ""
        cells = [_f(x), _f(y), change, _p(pair["p"]) if pair else "—",
                 _p(paired["p"]) if paired.get("p") is not None else "—"]  # fmt: skip
        rows.append([label, f"{metric} [{METRIC_UNITS[metric]}]", *cells])
    return rows


def _rate_limit_section(doc: dict, pairs: Sequence[tuple[str, str]], fig: _Figures) -> list[str]:
    """Each X against X-RL (the paper's proposed fix for overshoot), from the numbers."""
    title = ", ".join(f"{_e(a)} against {_e(b)}" for a, b in pairs)
    limited = ", ".join(_e(b) for _, b in pairs)
    rows = [row for a, b in pairs for row in _pair_rows(doc, a, b)]
    share = doc.get("overshoot_share", {})
    parts = [
        f"<h2>Rate-limited scale: {title}</h2>",
        "<p>X-RL is law X with a rate-limited risk scale: the scale may fall at once but "
        f"rise at most {doc.get('scale_rate', 1.0):g} per second (the paper's proposed fix "
        "for the overshoot at the "
        f"hallway exit); here {limited}. Means over subjects; the change is X-RL relative "
        "to X; p from the Tukey comparison of all methods, and from a paired t-test of "
        "X-RL against X over subjects (the only test of d_overshoot here; — where every "
        "paired difference is the same, e.g. no overshoot under either).</p>",
        _table(
            ["pair", "metric", "X", "X-RL", "change", "Tukey p", "paired t p"], rows, num_from=2
        ),  # fmt: skip
    ]
    if share:
        parts.append(
            "<p>Trials that overshot the last target: "
            + ", ".join(f"{_e(m)} {100 * v:.0f} %" for m, v in share.items())
            + ".</p>"
        )
    shown = ", ".join(_e(m) for pair in pairs for m in pair)
    parts.append(
        fig(
            "exit",
            f"paths at the hallway exit, {shown}",
            f"Every trial's path near the hallway exit under {shown}.",
        )
    )
    parts.append(fig("exit_profile", _EXIT_PROFILE_ALT, _EXIT_PROFILE_CAPTION))
    if fig.pngs.get("exit_profile"):
        parts.append(_exit_profile_table(doc.get("exit_profile") or {}, doc["methods"]))
    return parts


def _exit_profile_section(doc: dict, fig: _Figures) -> list[str]:
    """The exit profile on its own, for a study without rate-limited methods."""
    if not fig.pngs.get("exit_profile"):
        return []
    return [
        "<h2>Scale at the hallway exit</h2>",
        "<p>The paper saw subjects overshoot the last target just past the hallway exit, "
        "where the risk scale jumps up as the hallway opens. This shows whether the scale "
        "does jump there under each method.</p>",
        fig("exit_profile", _EXIT_PROFILE_ALT, _EXIT_PROFILE_CAPTION),
        _exit_profile_table(doc.get("exit_profile") or {}, doc["methods"]),
    ]


def render_html(
    doc: dict,
    comparisons: Sequence[Comparison],
    figures: dict[str, bytes],
    *,
    title: str,
    kind: str = "user",
) -> str:
    """The report page: one self-contained HTML document.

    Parameters
    ----------
    doc : dict
        The ``stats.json`` document.
    comparisons : sequence of Comparison
        From :func:`~vsrc.study.paper.compare_with_paper`.
    figures : dict of str to bytes
        PNG data by name (``metrics``, ``trajectories``, ``exit``, ``exit_profile``,
        ``tlx``, ``rankings``); missing names are left out. Figures are numbered in
        the order they appear.
    title : str
        The study's name.
    kind : str
        ``simulated`` for a simulated study (changes the wording only).

    Returns
    -------
    str
        HTML with the figures as base64 data URIs, inline CSS and no scripts.
    """
    methods = doc["methods"]
    metrics = doc["metrics"]
    fig = _Figures(figures)
    n_trials, n_done = doc.get("n_trials", 0), doc.get("n_completed", 0)
    share = 100 * n_done / n_trials if n_trials else math.nan
    who = "simulated subjects" if kind == "simulated" else "subjects"
    shows = "simulation shows" if kind == "simulated" else "this study shows"
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>Study report: {_e(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>Study report: {_e(title)}</h1>",
        f'<p class="lead">{"Simulated" if kind == "simulated" else "User"} study of '
        f"variable-scaling rate control: {doc['n_subjects']} {who}, {len(methods)} methods "
        f"({_e(', '.join(methods))}), {n_trials} trials, of which {n_done} completed "
        f"({share:.1f}%).</p>",
    ]

    # --- trials
    per = doc.get("trials_per_method") or {}
    rows = []
    for m in methods:
        c = per.get(m, {})
        n_m, done_m = c.get("n", 0), c.get("completed", 0)
        subjects = metrics["t_collision"]["n"].get(m, 0)
        rows.append([_e(m), str(subjects), str(n_m), str(done_m), str(n_m - done_m)])
    parts += [
        "<h2>Trials</h2>",
        _table(["method", "subjects", "trials", "completed", "incomplete"], rows),
        f'<p class="note"><b>Incomplete trials.</b> {_e(INCOMPLETE_POLICY)}</p>',
    ]

    # --- performance
    parts += [
        "<h2>Performance</h2>",
        fig(
            "metrics",
            "box plots of the four metrics by method",
            "(a) trial time, (b) total distance, (c) collision time, (d) "
            "overshoot distance, by method. Boxes: quartiles of the subject means, "
            "whiskers 1.5 IQR, points: one subject's mean each. Brackets: significant "
            "pairwise differences (Tukey's test after a significant rANOVA; collision time: "
            "paired t-test C vs H; overshoot: among R1–R3 only); * p &lt; 0.05, "
            "** p &lt; 0.01, *** p &lt; 0.001. Lower is better for every metric.",
        ),
        "<h3>Means per method</h3>",
        '<p class="note">Mean ± sd over subjects of each subject\'s mean; n = subjects.</p>',
    ]
    rows = []
    for name in METRICS:
        m = metrics[name]
        cells = [f"{METRIC_NAMES[name]} [{METRIC_UNITS[name]}]"]
        for method in methods:
            mean, sd, n = m["means"].get(method), m["sds"].get(method), m["n"].get(method, 0)
            cells.append(f"{_f(mean)} ± {_f(sd)} <span class='note'>({n})</span>")
        rows.append(cells)
    parts.append(_table(["metric", *map(_e, methods)], rows))

    rows = []
    for name in METRICS:
        m = metrics[name]
        if "anova" in m:
            rows.append([f"{METRIC_NAMES[name]}", *_anova_cells(m["anova"])])
    if doc.get("tlx") and doc["tlx"].get("anova"):
        rows.append(["raw TLX", *_anova_cells(doc["tlx"]["anova"])])
    parts += [
        "<h3>Repeated-measures ANOVA</h3>",
        '<p class="note">One-way, method within subjects, complete cases; ε_GG: '
        "Greenhouse–Geisser ε; p_GG: p with both degrees of freedom scaled by ε (bold: "
        f"significant at α = {ALPHA}).</p>",
        _table(["metric", "methods", "subjects", "F", "p", "ε_GG", "p_GG"], rows, num_from=2),
        "<h3>Tukey's pairwise comparisons</h3>",
        '<p class="note">As MATLAB\'s multcompare on a repeated-measures model: diff = '
        "mean(a) − mean(b) of the subject means, se = sd(d)/√n of the paired differences d, "
        "q = |diff|/se·√2, p from the studentized range with k methods and n − 1 degrees "
        "of freedom.</p>",
    ]
    for name in METRICS:
        m = metrics[name]
        if m.get("tukey"):
            parts.append(f"<h4>{METRIC_NAMES[name]}</h4>")
            parts.append(_tukey_table(m["tukey"], METRIC_UNITS[name]))
    t = metrics["t_collision"].get("ttest_C_H") or {}
    if t.get("t") is not None:
        line = (
            f"t({_dfs(t['df'])}) = {t['t']:.3f}, p = {_p(t['p'])}; mean C − H = "
            f"{_f(t.get('mean_diff'))} s over {t.get('n_subjects')} subjects "
            f"({'significant' if t.get('significant') else 'not significant'} at α = {ALPHA})."
        )
    else:
        line = f"Not computed: {_e(t.get('note') or 'no C and H data')}."
    parts += ["<h3>Collision time: paired t-test C vs H</h3>", f"<p>{line}</p>"]

    # --- the paper
    rows = []
    for c in comparisons:
        cls = "na" if c.agrees == "n/a" else c.agrees
        rows.append(
            [
                _e(c.claim),
                _e(c.paper) + f' <span class="note">({_e(c.source)})</span>',
                _e(c.study),
                f'<span class="{cls}">&nbsp;{_e(c.agrees)}&nbsp;</span>',
            ]
        )
    parts += [
        "<h2>Against the paper</h2>",
        '<p class="note">Each finding of the paper (its §III-E; SPEC §11) checked by a '
        "fixed rule on this study's numbers: a difference counts when Tukey's test "
        f"(after a significant rANOVA) gives p &lt; {ALPHA}; “partly” means some parts of "
        "a finding hold, or the direction holds without significance.</p>",
        _table(["finding", "paper says", shows, "agrees"], rows, num_from=99),
    ]
    departures = [c for c in comparisons if c.agrees != "yes" and c.explanation]
    if departures:
        parts.append("<h3>Where the study departs from the paper</h3>")
        for c in departures:
            parts.append(f"<p><b>{_e(c.claim)}</b> ({_e(c.agrees)}). {_e(c.explanation)}</p>")
    unchecked = [c for c in comparisons if c.agrees == "n/a" and not c.explanation]
    if unchecked:
        parts.append(
            '<p class="note">Not checked (no data): '
            + _e("; ".join(f"{c.claim} — {c.study}" for c in unchecked))
            + ".</p>"
        )

    # --- trajectories
    if figures.get("trajectories"):
        parts += [
            "<h2>Trajectories</h2>",
            fig(
                "trajectories",
                "every trial's path per world and method",
                "Every trial's path (thin lines) over its world; rows: worlds, "
                "columns: methods. Targets in red, numbered in visiting order; the exit "
                "dashed; the start in green.",
            ),
        ]

    # --- the scale at the exit: each X against X-RL, or the profile alone
    pairs = rate_limited_pairs(methods)
    if pairs:
        parts += _rate_limit_section(doc, pairs, fig)
    else:
        parts += _exit_profile_section(doc, fig)

    # --- questionnaires
    tlx = doc.get("tlx")
    parts.append("<h2>NASA-TLX</h2>")
    if tlx:
        parts.append(
            fig(
                "tlx",
                "NASA-TLX bars per method",
                "NASA-TLX ratings per method, mean ± sd over subjects; raw "
                "TLX is the mean of the six subscales. Lower is less workload "
                "(performance: 0 = perfect).",
            )
        )
        rows = []
        for m in tlx["methods"]:
            rows.append(
                [_e(m), str(tlx["n"][m])]
                + [f"{_f(tlx['means'][m][s])} ± {_f(tlx['sds'][m][s])}" for s in tlx["scales"]]
            )
        parts.append(_table(["method", "n", *map(_e, tlx["scales"])], rows))
        a = tlx.get("anova") or {}
        if a.get("F") is not None:
            parts.append(
                f"<p>rANOVA on raw TLX: F({_dfs(a['df1'])}, {_dfs(a['df2'])}) = {a['F']:.2f}, "
                f"p = {_p(a['p'])}, p_GG = {_p(a['p_gg'])}.</p>"
            )
    else:
        parts.append('<p class="note">No tlx.csv in this study.</p>')
    rk = doc.get("rankings")
    parts.append("<h2>Rankings</h2>")
    if rk:
        parts.append(
            fig(
                "rankings",
                "ranking histograms",
                "How many subjects gave each rank to each method: (a) "
                "favourite, (b) for a more complicated task, (c) to finish a task quickly.",
            )
        )
        for q in rk["questions"]:
            rows = [
                [_e(m), *map(str, rk["counts"][q][m]), _f(rk["mean_rank"][q][m])]
                for m in rk["methods"]
            ]
            ranks = [f"rank {r}" for r in range(1, rk["n_ranks"] + 1)]
            parts.append(f"<h4>{_e(q)} (n = {rk['n_subjects'][q]})</h4>")
            parts.append(_table(["method", *ranks, "mean rank"], rows))
    else:
        parts.append('<p class="note">No rankings.csv in this study.</p>')

    notes = _notes_of(doc)
    if notes:
        parts += ["<h2>Notes</h2>", "<ul>", *(f"<li>{_e(n)}</li>" for n in notes), "</ul>"]
    from vsrc import __version__

    parts.append(
        f'<hr><p class="note">Made by vsrc {_e(__version__)}; the numbers are in '
        "stats.json and subject_means.csv beside this page.</p></body></html>"
    )
    return "\n".join(p for p in parts if p)


# --- the whole analysis ----------------------------------------------------------------------


def _png(make: Callable[[], Any], dpi: int) -> bytes:
    fig = make()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def analyze(
    study_dir: str | os.PathLike,
    out_dir: str | os.PathLike | None = None,
    *,
    progress: bool = False,
    dpi: int = 150,
) -> dict:
    """Analyse a study directory and write its report.

    Parameters
    ----------
    study_dir : str or path-like
        The study directory (``trials.csv`` and, optionally, logs, ``tlx.csv``,
        ``rankings.csv``, ``protocol.json``).
    out_dir : str or path-like, optional
        Where to write; default ``study_dir/report``; created if needed.
    progress : bool
        Show a progress bar while reading the trial logs.
    dpi : int
        Resolution of the PNG figures.

    Returns
    -------
    dict
        The ``stats.json`` document (as ``json.load`` would return it): the shape of
        :meth:`~vsrc.study.stats.StudyStats.to_dict` plus ``paper_comparison`` (one
        row per finding), ``exit_profile`` (per method with profiled logs,
        :meth:`~vsrc.study.exitprofile.ExitProfile.to_dict`: bin centres ``s`` [m],
        ``sigma_median``, ``sigma_q1``, ``sigma_q3`` [1], ``speed_median``,
        ``speed_q1``, ``speed_q3`` [m/s], ``n``, ``n_sigma``, ``n_trials``; NaN as
        null), ``overshoot_share``, ``figures`` (the PNG files written) and the notes.

    Raises
    ------
    FileNotFoundError, ValueError
        As :func:`load_study`.
    """
    from vsrc.study import figures as fg

    study = load_study(study_dir)
    out = Path(out_dir) if out_dir is not None else study.directory / "report"
    out.mkdir(parents=True, exist_ok=True)
    try:
        stats = study_stats(
            study.trials, tlx=study.tlx, rankings=study.rankings, methods=study.declared_methods
        )
    except ValueError as e:
        raise ValueError(f"{study.directory}: {e}") from None
    worlds, world_notes = load_worlds(_logged_worlds(study), study.directory)
    params, param_notes = study_params(study)
    logs = load_logs(study, worlds, params, progress=progress)
    paths = logs.paths
    drawn = {w: world for w, world in worlds.items() if any(k[0] == w for k in paths)}
    profiles = exit_profiles(logs.profiles, stats.methods)
    pairs = rate_limited_pairs(stats.methods)

    pngs: dict[str, bytes] = {"metrics": _png(lambda: fg.metrics_figure(stats), dpi)}
    if paths:
        pngs["trajectories"] = _png(
            lambda: fg.trajectories_figure(paths, drawn, stats.methods), dpi
        )
    if paths and pairs:
        shown = [m for pair in pairs for m in pair]
        pngs["exit"] = _png(
            lambda: fg.exit_figure(paths, drawn, shown, color_order=stats.methods), dpi
        )
    if profiles:
        spans = [target_span(worlds[w]) for w in dict.fromkeys(w for w, _ in logs.profiles)]
        pngs["exit_profile"] = _png(
            lambda: fg.exit_profile_figure(profiles, stats.methods, target_spans=spans), dpi
        )
    if stats.tlx is not None:
        pngs["tlx"] = _png(lambda: fg.tlx_figure(stats.tlx), dpi)
    if stats.rankings is not None:
        pngs["rankings"] = _png(lambda: fg.rankings_figure(stats.rankings), dpi)

    comparisons = compare_with_paper(stats)
    doc = stats.to_dict()
    doc["notes"] = [*doc["notes"], *logs.notes, *world_notes]
    if profiles:
        doc["notes"] += param_notes
    doc["exit_profile"] = {m: p.to_dict() for m, p in profiles.items()}
    doc["rate_limited"] = jsonable(rate_limited_tests(stats.subject_means, pairs))
    doc["scale_rate"] = study_scale_rate(study)
    doc["paper_comparison"] = [c.as_dict() for c in comparisons]
    done = study.trials[study.trials["completed"].astype(bool)]
    doc["overshoot_share"] = {
        m: float((done.loc[done["method"] == m, "d_overshoot"] > 0).mean())
        for m in stats.methods
        if (done["method"] == m).any()
    }
    doc["figures"] = [f"{name}.png" for name in pngs]

    for name, png in pngs.items():
        write_atomic(out / f"{name}.png", png)
    buf = io.StringIO()
    stats.subject_means.to_csv(buf, index=False, float_format="%.6g")
    write_atomic(out / "subject_means.csv", buf.getvalue())
    text = json.dumps(doc, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    write_atomic(out / "stats.json", text)
    title = (study.protocol or {}).get("name") or study.directory.resolve().name
    page = render_html(doc, comparisons, pngs, title=str(title), kind=study.kind)
    write_atomic(out / "report.html", page)
    return json.loads(text)
