"""Are a study's trials consistent: with each other, and with the plan?

Checks of ``trials.csv`` (as :func:`vsrc.study.storage.read_trials` reads it, index =
CSV line − 2) that need more than one row:

- :func:`check_unique` — no trial twice: not two rows with the same subject, block
  and trial, nor with the same subject, method, world and repetition.
- :func:`missing_trials` — the trials ``protocol.json`` planned (its ``trials``) that
  ``trials.csv`` lacks; a row the plan does not have is an error.
  :func:`compare_with_plan` gives the result as ``stats.json`` holds it.

Errors are :class:`~vsrc.study.storage.StudyDirError`, one line naming the file and
the rows (CSV line numbers, header = line 1).
"""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from vsrc.study.storage import StudyDirError

__all__ = [
    "PLAN_KEYS",
    "check_unique",
    "compare_with_plan",
    "missing_trials",
    "planned_trials",
]

_SAME_TRIAL = ("subject", "block", "trial")
_SAME_FLIGHT = ("subject", "method", "world", "repetition")

PLAN_KEYS: tuple[str, ...] = ("subject", "block", "trial", "method", "world")
"""What a planned trial must say, and what :func:`missing_trials` reports of one."""


def check_unique(trials: pd.DataFrame, path: str | os.PathLike) -> None:
    """``StudyDirError`` if two rows of ``trials`` are the same trial or the same flight.

    Parameters
    ----------
    trials : pandas.DataFrame
        From :func:`~vsrc.study.storage.read_trials` (index = CSV line − 2).
    path : str or path-like
        The file, for the message.

    Raises
    ------
    StudyDirError
        ``"{path}: rows 2 and 6 are the same trial (subject 1, block 1, trial 1)"``, or
        ``"… the same flight (subject 1, method R3, world hallway-1, repetition 1)"``;
        the first repeated row in file order, with the row it repeats. The same
        trial is checked only when the file has a ``trial`` column.
    """
    for keys, what in ((_SAME_TRIAL, "trial"), (_SAME_FLIGHT, "flight")):
        if not set(keys) <= set(trials.columns):
            continue
        again = trials.duplicated(list(keys), keep="first")
        if not again.any():
            continue
        second = trials.index[again.to_numpy()][0]
        row = trials.loc[second, list(keys)]
        same = (trials[list(keys)] == row).all(axis=1)
        first = trials.index[same.to_numpy()][0]
        named = ", ".join(f"{k} {row[k]}" for k in keys)
        raise StudyDirError(
            f"{path}: rows {first + 2} and {second + 2} are the same {what} ({named})"
        )


def planned_trials(plan: object, path: str | os.PathLike) -> pd.DataFrame | None:
    """``protocol.json``'s ``trials`` as a frame of :data:`PLAN_KEYS`, or None without a plan.

    Parameters
    ----------
    plan : object
        The protocol's ``trials`` entry: a list of ``{subject, block, trial, method,
        world, ...}``. None or an empty list: no plan (a real session may list none).
    path : str or path-like
        ``protocol.json``, for the message.

    Raises
    ------
    StudyDirError
        If ``plan`` is not a list of such objects: ``"{path}: trials[3]: no world"``.
    """
    if plan is None or (isinstance(plan, list) and not plan):
        return None
    if not isinstance(plan, list):
        raise StudyDirError(f"{path}: trials: not a list of planned trials")
    rows = []
    for i, entry in enumerate(plan):
        if not isinstance(entry, dict):
            raise StudyDirError(f"{path}: trials[{i}]: not an object")
        missing = [k for k in PLAN_KEYS if entry.get(k) is None]
        if missing:
            raise StudyDirError(f"{path}: trials[{i}]: no {', '.join(missing)}")
        rows.append({k: entry[k] for k in PLAN_KEYS})
    frame = pd.DataFrame(rows, columns=list(PLAN_KEYS))
    for k in _SAME_TRIAL:
        bad = frame[k].map(lambda v: not isinstance(v, int) or isinstance(v, bool))
        if bad.any():
            i = int(bad.to_numpy().nonzero()[0][0])
            raise StudyDirError(f"{path}: trials[{i}].{k}: not an integer: {plan[i][k]!r}")
    return frame.astype({"subject": "int64", "block": "int64", "trial": "int64",
                         "method": str, "world": str})  # fmt: skip


def missing_trials(
    trials: pd.DataFrame, planned: pd.DataFrame, path: str | os.PathLike
) -> list[dict]:
    """The planned trials that ``trials`` lacks; every row of ``trials`` must be planned.

    A row is a planned trial when the plan has its subject, block, trial, method and
    world (:data:`PLAN_KEYS`).

    Parameters
    ----------
    trials : pandas.DataFrame
        From :func:`~vsrc.study.storage.read_trials` (index = CSV line − 2), with a
        ``trial`` column.
    planned : pandas.DataFrame
        From :func:`planned_trials`.
    path : str or path-like
        ``trials.csv``, for the message.

    Returns
    -------
    list of dict
        ``{subject, block, trial, method, world}`` per missing trial, in plan order.

    Raises
    ------
    StudyDirError
        ``"{path}: row 7 (subject 5, block 1, trial 2, method C, world hallway-1) is
        not in protocol.json's plan"``, for the first such row.
    """
    keys = list(PLAN_KEYS)
    done = trials[keys].astype({"method": str, "world": str})
    merged = done.merge(planned.drop_duplicates(), how="left", on=keys, indicator=True)
    unplanned = (merged["_merge"] == "left_only").to_numpy()
    if unplanned.any():
        first = trials.index[unplanned.nonzero()[0][0]]
        named = ", ".join(f"{k} {done.loc[first, k]}" for k in keys)
        raise StudyDirError(f"{path}: row {first + 2} ({named}) is not in protocol.json's plan")
    seen = set(done.itertuples(index=False, name=None))
    return [
        {k: _plain(v) for k, v in zip(keys, row, strict=True)}
        for row in planned.itertuples(index=False, name=None)
        if row not in seen
    ]


def _plain(v):
    """A JSON-ready Python scalar (numpy's int64 is not)."""
    return v.item() if hasattr(v, "item") else v


def compare_with_plan(
    trials: pd.DataFrame, protocol: dict | None, directory: str | os.PathLike
) -> tuple[dict, list[str]]:
    """``trials.csv`` against ``protocol.json``'s plan, for ``stats.json``.

    Parameters
    ----------
    trials : pandas.DataFrame
        From :func:`~vsrc.study.storage.read_trials`.
    protocol : dict or None
        ``protocol.json``; its ``trials`` is the plan (:func:`planned_trials`).
    directory : str or path-like
        The study directory, for the messages.

    Returns
    -------
    plan : dict
        ``{"n_planned": int or None, "missing_trials": [...]}`` (:func:`missing_trials`);
        None and ``[]`` without a plan.
    notes : list of str
        Why a plan was not compared, if it was not.

    Raises
    ------
    StudyDirError
        As :func:`planned_trials` and :func:`missing_trials`.
    """
    d = Path(directory)
    planned = planned_trials((protocol or {}).get("trials"), d / "protocol.json")
    if planned is None:
        return {"n_planned": None, "missing_trials": []}, []
    out = {"n_planned": len(planned), "missing_trials": []}
    if "trial" not in trials.columns:
        return out, ["trials.csv has no trial column: not compared with protocol.json's plan"]
    out["missing_trials"] = missing_trials(trials, planned, d / "trials.csv")
    return out, []
