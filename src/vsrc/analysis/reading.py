"""Read a study directory: its tables, protocol, trial logs and worlds.

The reading side of ``vsrc study analyze DIR`` (:func:`vsrc.analysis.report.analyze`);
nothing here computes a statistic or draws. The directory has the same layout for
simulated and real studies::

    DIR/trials.csv      one row per trial (subject, block, method, world, repetition,
                        t_trial, d_total, t_collision, d_overshoot, completed, log, ...)
    DIR/logs/…parquet   each trial's 100 Hz log (x, y [m], …), named by the log column
    DIR/tlx.csv         optional: subject, block, method and the six TLX subscales
    DIR/rankings.csv    optional: subject, question, method, rank
    DIR/protocol.json   optional: the method order (``methods`` or ``config.methods``),
                        the laws' parameters (``config.params``) and the plan (``trials``)
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd

from vsrc.analysis.consistency import check_unique
from vsrc.analysis.exitprofile import PROFILE_COLUMNS, exit_profile
from vsrc.analysis.stats import study_methods
from vsrc.core.params import Params
from vsrc.study.storage import StudyDirError, read_trials

__all__ = [
    "Study",
    "TrialLogs",
    "load_logs",
    "load_study",
    "load_trajectories",
    "load_worlds",
    "logged_worlds",
    "study_params",
    "study_scale_rate",
    "study_worlds",
    "world_sources",
]

_MAX_PATH_POINTS = 800


@dataclass(frozen=True)
class Study:
    """The files of a study directory, read.

    Attributes
    ----------
    directory : pathlib.Path
    trials : pandas.DataFrame
        ``trials.csv`` as :func:`~vsrc.study.storage.read_trials` reads it (every
        column kept; index = CSV line − 2).
    tlx, rankings : pandas.DataFrame or None
        ``tlx.csv`` and ``rankings.csv``, None when absent.
    protocol : dict or None
        ``protocol.json``, None when absent (its ``trials``, if any, is the plan:
        :func:`~vsrc.analysis.consistency.compare_with_plan`).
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


def _read_table(path: Path, required: Sequence[str]) -> pd.DataFrame:
    """``tlx.csv`` or ``rankings.csv``; ``trials.csv`` is read by :func:`read_trials`."""
    try:
        frame = pd.read_csv(path, dtype={"method": str})
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: cannot be read as CSV: {e}") from None
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)}")
    return frame


def _read_protocol(path: Path) -> dict | None:
    if not path.is_file():
        return None
    try:
        protocol = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not valid JSON: {e}") from None
    return protocol if isinstance(protocol, dict) else None


def load_study(study_dir: str | os.PathLike) -> Study:
    """Read a study directory's files.

    Parameters
    ----------
    study_dir : str or path-like

    Returns
    -------
    Study
        ``trials`` as :func:`~vsrc.study.storage.read_trials` reads it (index = CSV
        line − 2).

    Raises
    ------
    FileNotFoundError
        If ``trials.csv`` is missing.
    StudyDirError
        If ``trials.csv`` cannot be read, lacks a column, has a bad cell, no rows, or
        two rows of one trial (:func:`~vsrc.analysis.consistency.check_unique`): one line
        naming the file and the column and row(s).
    ValueError
        If another file cannot be parsed or lacks a required column (the message
        names the file and the columns).
    """
    d = Path(study_dir)
    path = d / "trials.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file (is {d} a study directory?)")
    trials = read_trials(d)
    if trials.empty:
        raise StudyDirError(f"{path}: no trials")
    check_unique(trials, path)
    tlx = rankings = None
    if (d / "tlx.csv").is_file():
        tlx = _read_table(d / "tlx.csv", ("subject", "method"))
    if (d / "rankings.csv").is_file():
        rankings = _read_table(d / "rankings.csv", ("subject", "question", "method", "rank"))
    return Study(d, trials, tlx, rankings, _read_protocol(d / "protocol.json"))


def study_worlds(study: Study) -> list[str]:
    """The study's worlds as its trials name them, in the protocol's order (then sorted)."""
    if "world" not in study.trials.columns:
        return []
    present = sorted(dict.fromkeys(study.trials["world"].dropna().astype(str)))
    label_of = {v["entry"]: label for label, v in world_sources(study).items()}
    declared = [label_of.get(w, w) for w in study.declared_worlds or present]
    return list(study_methods(present, declared))


def logged_worlds(study: Study) -> list[str]:
    """The study's worlds (in order) that have at least one trial with a log."""
    trials = study.trials
    if "log" not in trials.columns:
        return []
    logged = set(trials.loc[trials["log"].notna(), "world"].astype(str))
    return [w for w in study_worlds(study) if w in logged]


def world_sources(study: Study) -> dict[str, dict]:
    """Where each world of a simulated study was read from, by the name its trials
    record: ``{label: {"entry": …, "source": …, "sha256": …}}`` from ``protocol.json``'s
    ``world_hashes`` (the entry as given to ``--worlds``, a built-in name or a path;
    the file it was read from; its content hash). Empty when the protocol has none."""
    recorded = (study.protocol or {}).get("world_hashes")
    if not isinstance(recorded, dict):
        return {}
    out = {}
    for entry, record in recorded.items():
        if not isinstance(record, dict):
            continue
        name = record.get("name")
        label = name if isinstance(name, str) and name else entry
        out[label] = {"entry": entry, "source": record.get("source"),
                      "sha256": record.get("sha256")}  # fmt: skip
    return out


def _candidates(name: str, study_dir: Path, source: dict | None) -> list[str | Path]:
    """The built-in name or the files to try for a world, in order: the recorded
    entry and source (from the study directory, then as given), else ``name``."""
    from vsrc.sim.world import world_names
    from vsrc.sim.world3d import world3d_names

    builtin = (*world_names(), *world3d_names())
    tries: list[str | Path] = []
    for given in [source.get("entry"), source.get("source")] if source else [name]:
        if not isinstance(given, str) or not given:
            continue
        if given in builtin:
            tries.append(given)
        elif Path(given).is_absolute():
            tries.append(Path(given))
        else:
            tries += [study_dir / given, Path(given)]
    return list(dict.fromkeys(tries)) or [name]


def load_worlds(
    names: Iterable[str], study_dir: str | os.PathLike, sources: dict[str, dict] | None = None
) -> tuple[dict, list[str]]:
    """Load each world by built-in name or by path (relative paths from the study).

    Parameters
    ----------
    names : iterable of str
        The worlds as the trials name them.
    study_dir : str or path-like
    sources : dict, optional
        :func:`world_sources`: where a simulated study read each world (a world
        recorded by its ``name`` is found through it); a world whose file no longer
        has the recorded content is drawn as it is now, with a note.

    Returns
    -------
    worlds : dict of str to World, World3D or None
        None for a world that cannot be loaded (a 3D world is a
        :class:`~vsrc.sim.world3d.World3D`).
    notes : list of str
        One per world that could not be loaded, with the reason.
    """
    from vsrc.sim.world import WorldError
    from vsrc.sim.world3d import load_any_world
    from vsrc.study.storage import world_sha256

    worlds, notes = {}, []
    for name in names:
        source = (sources or {}).get(name)
        worlds[name], problem = None, ""
        for target in _candidates(name, Path(study_dir), source):
            try:
                worlds[name] = load_any_world(target)
                break
            except (WorldError, OSError) as e:
                problem = problem or str(e)
        if worlds[name] is None:
            notes.append(f"world {name!r} not drawn: {problem}")
        elif source and source.get("sha256") not in (None, world_sha256(worlds[name])):
            notes.append(f"world {name!r}: {worlds[name].source} has changed since the "
                         "study ran; drawn as it is now")  # fmt: skip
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
        Each trial's :func:`~vsrc.analysis.exitprofile.exit_profile` (columns ``s``,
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
        is here, not None and 2D. None: paths only.
    params : Params, optional
        The laws' parameters for the profile's risk scale (:func:`study_params`);
        Table I defaults if omitted.
    progress : bool
        Show a progress bar (tqdm) while reading.

    Returns
    -------
    TrialLogs
        Only the columns needed are read: ``x, y`` and, for a trial with a world,
        :data:`~vsrc.analysis.exitprofile.PROFILE_COLUMNS`.
    """
    from vsrc.sim.world import World as World2D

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
        if world is not None and not isinstance(world, World2D):
            world = None  # a 3D world: its plan path is drawn, no exit profile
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
    return TrialLogs(paths, profiles, _log_notes(missing, unreadable, bare))


def _log_notes(missing: int, unreadable: int, bare: int) -> list[str]:
    """What :func:`load_logs` could not use, counted."""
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
    return notes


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
