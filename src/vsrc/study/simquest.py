"""Simulated questionnaires: each synthetic subject's NASA-TLX and rankings.

A real session (``vsrc study run``) ends each method block with the NASA-TLX form and
the session with three rankings; it writes ``tlx.csv`` and ``rankings.csv``. A
simulated subject has no opinion, so this module gives it one, built only from what
the subject experienced in its own trials, in three steps:

1. :func:`trial_experience` — per trial, a few features of the flight from its log
   and metrics: time, contact, overshoot, how often the stick sat at its stop
   (effort), how often the robot would not move although the stick was deflected
   (blocked), and how much faster the robot went than the stick "usually" gives
   (surprise).
2. :func:`answer_questionnaires` — per subject, from the mean experience of each
   method: a random-utility ranking model (Thurstone 1927; Luce 1959; McFadden 1974)
   with subject-specific weights and Gumbel noise, one set of weights per question,
   and NASA-TLX ratings as a large subject baseline plus small method-dependent
   terms and rating noise (Hart & Staveland 1988; Hart 2006), on the form's 0–100
   scale in steps of 5.
3. :func:`write_questionnaires` — the two files, in the session's format, so that
   ``vsrc study analyze`` treats a simulated study like a real one.

The paper's questionnaire findings measured on the answers, and the loss a calibration
of :class:`QuestionnaireModel` (bounds :data:`QUESTIONNAIRE_SPACE`) fits, are
:mod:`vsrc.population.questionnaires`.

Everything random comes from the ``rng`` passed in; nothing here imports pygame. The
model, its sources and its calibration are described in docs/questionnaires.md.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vsrc.files import write_atomic
from vsrc.study.questionnaires import RANKING_QUESTIONS, TLX_SCALES

__all__ = [
    "EXPERIENCE_FEATURES",
    "add_questionnaires",
    "study_experiences",
    "QUESTIONNAIRE_SPACE",
    "RANKING_COLUMNS",
    "TLX_COLUMNS",
    "QuestionnaireModel",
    "answer_questionnaires",
    "method_costs",
    "trial_experience",
    "write_questionnaires",
]

TLX_COLUMNS: tuple[str, ...] = ("subject", "block", "method", *TLX_SCALES)
"""Columns of ``tlx.csv``, as :data:`vsrc.app.session.TLX_COLUMNS` (a test pins them
equal; defined here so that :mod:`vsrc.study` does not import the app)."""

RANKING_COLUMNS: tuple[str, ...] = ("subject", "question", "method", "rank")
"""Columns of ``rankings.csv``, as :data:`vsrc.app.session.RANKING_COLUMNS`."""

EXPERIENCE_FEATURES: tuple[str, ...] = (
    "t_trial",
    "d_total",
    "t_collision",
    "d_overshoot",
    "stop_share",
    "blocked_share",
    "near_share",
    "surprise",
    "completed",
)
"""The features :func:`trial_experience` returns, in its order."""

STOP_DEFLECTION = 0.95
"""The stick is at its stop when ``max(|stick_x|, |stick_y|) ≥`` this [stick units]."""

BLOCKED_DEFLECTION = 0.3
"""A tick is *blocked* when the stick deflection exceeds this [stick units] …"""

BLOCKED_SPEED = 0.05
"""… while the robot's speed is below this [m/s]."""

NEAR_CLEARANCE = 0.25
"""A tick is a *close call* when the robot's clearance to the nearest wall is below
this [m] (the log's ``clearance``) …"""

NEAR_SPEED = 1.0
"""… while it moves faster than this [m/s] (creeping along a wall is no close call)."""

SURPRISE_DEFLECTION = 0.2
"""Ticks with at least this stick deflection [stick units] define the stick's gain."""

SURPRISE_QUANTILE = 0.98
"""The gain a subject is surprised by: this quantile of the trial's gains (robust to a
few ticks of transients), relative to the median gain."""


# --- per trial ----------------------------------------------------------------------------


def trial_experience(columns: Mapping[str, Any], metrics: Any, world: Any) -> dict[str, float]:
    """What a subject experienced in one trial, as a few numbers.

    Parameters
    ----------
    columns : mapping of str to numpy.ndarray
        The trial's log columns (:data:`vsrc.engine.trial.LOG_COLUMNS`; at least ``t, vx,
        vy, stick_x, stick_y, target, button``), one entry per 100 Hz tick; or a 3D log's
        (:data:`vsrc.engine.flight3d.LOG3_COLUMNS`: the stick is ``stick_forward,
        stick_right, stick_climb``, the velocity ``vx, vy, vz``).
    metrics : TrialMetrics
        ``t_trial, d_total, t_collision, d_overshoot`` of the trial (anything with
        those attributes, or a mapping with those keys).
    world : World or None
        The trial's world; used to decide ``completed`` (the last tick presses the
        button inside the last target). None: ``completed`` is whether the last tick
        presses the button on the last target index seen.

    Returns
    -------
    dict of str to float
        :data:`EXPERIENCE_FEATURES`:

        ``t_trial, d_total, t_collision, d_overshoot``
            The metrics [s, m, s, m]; a missing (NaN) ``t_trial`` is the time flown
            (the log's last ``t``), other missing metrics 0.
        ``stop_share``
            Share of ticks with the stick at its stop (``max(|stick_x|, |stick_y|) ≥``
            :data:`STOP_DEFLECTION`): the physical effort of holding it there.
        ``blocked_share``
            Share of ticks with the stick deflected more than
            :data:`BLOCKED_DEFLECTION` but the robot slower than :data:`BLOCKED_SPEED`
            m/s: asking to move and not moving.
        ``near_share``
            Share of ticks with the robot closer to a wall than :data:`NEAR_CLEARANCE`
            (the log's ``clearance``; 0 without that column) and faster than
            :data:`NEAR_SPEED`: close calls, the risk a subject sees short of contact.
        ``surprise``
            How much faster the robot went, per unit of stick, than the stick usually
            gives: ``q98(g) / median(g) − 1`` (≥ 0) of the gain ``g = speed /
            deflection`` over the ticks with deflection ≥ :data:`SURPRISE_DEFLECTION`
            [1]. 0 for a constant gain (method C); large when the scale jumps up, as
            at the hallway exit under a risk-scaled method.
        ``completed``
            1.0 when the trial reached its last target, else 0.0.

    Examples
    --------
    >>> import numpy as np
    >>> n = 100
    >>> cols = {"t": np.arange(n) / 100, "vx": np.full(n, 2.5), "vy": np.zeros(n),
    ...         "stick_x": np.full(n, 0.5), "stick_y": np.zeros(n),
    ...         "target": np.zeros(n, int), "button": np.r_[np.zeros(n - 1, bool), True]}
    >>> m = {"t_trial": 1.0, "d_total": 2.5, "t_collision": 0.0, "d_overshoot": 0.0}
    >>> e = trial_experience(cols, m, None)
    >>> e["stop_share"], e["surprise"], e["completed"]
    (0.0, 0.0, 1.0)
    """
    if "stick_forward" in columns:  # a 3D log: the mode-2 sticks and the 3D speed
        sticks = [np.asarray(columns[c], dtype=float)
                  for c in ("stick_forward", "stick_right", "stick_climb")]  # fmt: skip
        vel = [np.asarray(columns[c], dtype=float) for c in ("vx", "vy", "vz")]
    else:
        sticks = [np.asarray(columns[c], dtype=float) for c in ("stick_x", "stick_y")]
        vel = [np.asarray(columns[c], dtype=float) for c in ("vx", "vy")]
    n = sticks[0].size
    out = {
        name: _metric(metrics, name)
        for name in ("t_trial", "d_total", "t_collision", "d_overshoot")
    }
    if not math.isfinite(out["t_trial"]) and n:  # no metric: the time flown
        out["t_trial"] = float(np.asarray(columns["t"])[-1])
    out = {k: v if math.isfinite(v) else 0.0 for k, v in out.items()}
    if n == 0:
        zeros = ("stop_share", "blocked_share", "near_share", "surprise", "completed")
        return out | dict.fromkeys(zeros, 0.0)
    deflection = np.max(np.abs(np.vstack(sticks)), axis=0)
    speed = np.hypot(vel[0], vel[1]) if len(vel) == 2 else np.linalg.norm(np.vstack(vel), axis=0)
    out["stop_share"] = float(np.count_nonzero(deflection >= STOP_DEFLECTION)) / n
    blocked = (deflection > BLOCKED_DEFLECTION) & (speed < BLOCKED_SPEED)
    out["blocked_share"] = float(np.count_nonzero(blocked)) / n
    clearance = columns.get("clearance")
    out["near_share"] = (
        0.0
        if clearance is None
        else float(
            np.count_nonzero(
                (np.asarray(clearance, dtype=float) < NEAR_CLEARANCE) & (speed > NEAR_SPEED)
            )
        )
        / n
    )
    moving = deflection >= SURPRISE_DEFLECTION
    surprise = 0.0
    m = int(np.count_nonzero(moving))
    if m >= 10:
        gain = speed[moving] / deflection[moving]
        i_lo, i_hi = (m - 1) // 2, int(SURPRISE_QUANTILE * (m - 1))
        part = np.partition(gain, (i_lo, i_hi))
        lo, hi = float(part[i_lo]), float(part[i_hi])
        if lo > 1e-9:
            surprise = max(0.0, hi / lo - 1.0)
    out["surprise"] = surprise
    out["completed"] = float(_completed(columns, world))
    return out


def _metric(metrics: Any, name: str) -> float:
    value = metrics[name] if isinstance(metrics, Mapping) else getattr(metrics, name)
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _completed(columns: Mapping[str, Any], world: Any) -> bool:
    target = np.asarray(columns["target"])
    button = np.asarray(columns["button"])
    if target.size == 0 or not bool(button[-1]):
        return False
    if world is None:
        return bool(target[-1] == target.max())
    last = len(world.targets) - 1
    if int(target[-1]) != last:
        return False
    center, radius = world.targets[last].center, world.targets[last].radius
    here = [float(columns[c][-1]) for c in ("x", "y", "z") if c in columns][: len(center)]
    return math.dist(here, [float(c) for c in center]) <= radius + 1e-9


# --- the model ---------------------------------------------------------------------------

_COSTS: tuple[str, ...] = ("time", "effort", "risk", "surprise", "blocked", "failed")
"""The costs of a method to a subject (:func:`method_costs`), in the weights' order."""


@dataclass(frozen=True)
class QuestionnaireModel:
    """The parameters of the simulated questionnaires (docs/questionnaires.md).

    A subject's *costs* of a method come from the mean of its experiences over the
    method's trials (:func:`method_costs`): ``time`` (how much slower than the
    subject's own fastest method, 0.1 = 10 % slower), ``effort`` (``stop_share``),
    ``risk`` (``near_share + contact_risk · t_collision / t_trial``), ``surprise``
    (``surprise + overshoot_surprise · d_overshoot``), ``blocked``
    (``blocked_share``) and ``failed`` (the share of trials not completed).

    Rankings (a random-utility model: Thurstone 1927; Luce 1959; McFadden 1974).
    The utility of a method for a question is ``U = −Σ_k w_k · cost_k`` with the
    subject's own weights ``w_k = w̄_k(question) · exp(weight_sd · z)``, ``z ~ N(0,
    1)`` drawn per subject, question and cost; the subject ranks the methods by ``U
    + ranking_noise · ε``, ``ε`` standard Gumbel per method (which makes the first
    choice a multinomial logit). ``w̄`` is ``time_q, effort_q, risk_q, surprise_q``
    for the question ``q`` (``quick``, ``complex``, ``favorite``) and the shared
    ``blocked_weight``, ``failed_weight``.

    NASA-TLX (Hart & Staveland 1988; Hart 2006). The rating of subscale ``s`` after
    a block flown with method ``m`` is ``tlx_mean + tlx_subject_sd · z_subject +
    tlx_scale_sd · z_(subject, s) + tlx_block_sd · z_block + term_s(m) + tlx_noise ·
    z_rating``, clipped to 0–100 and rounded to the form's steps of 5, where the
    method terms are: mental ← ``tlx_surprise · surprise``; physical ←
    ``tlx_effort · effort``; temporal ← ``tlx_time · time``; performance ←
    ``tlx_risk · risk + tlx_failed · failed``; effort ← ``tlx_effort · effort +
    tlx_blocked · blocked``; frustration ← ``tlx_risk · risk + tlx_blocked ·
    blocked + tlx_surprise · surprise``.

    Raises
    ------
    ValueError
        If a parameter is not a finite number ≥ 0.
    """

    # rankings: the mean weights per question (fitted, docs/questionnaires.md)
    time_quick: float = 27.0
    effort_quick: float = 9.6
    risk_quick: float = 25.0
    surprise_quick: float = 2.8
    time_complex: float = 0.44
    effort_complex: float = 31.0
    risk_complex: float = 22.0
    surprise_complex: float = 10.0
    time_favorite: float = 1.2
    effort_favorite: float = 11.0
    risk_favorite: float = 25.0
    surprise_favorite: float = 0.22
    blocked_weight: float = 5.0
    failed_weight: float = 5.0
    weight_sd: float = 1.1
    ranking_noise: float = 0.61
    # the costs
    contact_risk: float = 5.0
    overshoot_surprise: float = 1.0
    # NASA-TLX
    tlx_mean: float = 40.0
    tlx_subject_sd: float = 15.0
    tlx_scale_sd: float = 10.0
    tlx_block_sd: float = 6.0
    tlx_noise: float = 8.0
    tlx_time: float = 5.0
    tlx_effort: float = 10.0
    tlx_risk: float = 10.0
    tlx_blocked: float = 20.0
    tlx_surprise: float = 1.0
    tlx_failed: float = 30.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            ok = isinstance(value, (int, float)) and math.isfinite(value) and value >= 0
            if not ok:
                raise ValueError(
                    f"QuestionnaireModel.{f.name} must be a finite number >= 0, got {value!r}"
                )

    def weights(self, question: str) -> dict[str, float]:
        """The mean weights ``w̄`` of the costs for one ranking question.

        Parameters
        ----------
        question : str
            One of :data:`~vsrc.study.questionnaires.RANKING_QUESTIONS`.

        Returns
        -------
        dict of str to float
            Keys ``time, effort, risk, surprise, blocked, failed``.

        Raises
        ------
        ValueError
            For an unknown question.
        """
        if question not in RANKING_QUESTIONS:
            raise ValueError(f"unknown ranking question {question!r}; have {RANKING_QUESTIONS}")
        return {
            "time": getattr(self, f"time_{question}"),
            "effort": getattr(self, f"effort_{question}"),
            "risk": getattr(self, f"risk_{question}"),
            "surprise": getattr(self, f"surprise_{question}"),
            "blocked": self.blocked_weight,
            "failed": self.failed_weight,
        }


QUESTIONNAIRE_SPACE: dict[str, tuple[float, float]] = {
    "time_quick": (0.0, 60.0),
    "effort_quick": (0.0, 60.0),
    "risk_quick": (0.0, 100.0),
    "surprise_quick": (0.0, 10.0),
    "time_complex": (0.0, 30.0),
    "effort_complex": (0.0, 60.0),
    "risk_complex": (0.0, 100.0),
    "surprise_complex": (0.0, 10.0),
    "time_favorite": (0.0, 60.0),
    "effort_favorite": (0.0, 60.0),
    "risk_favorite": (0.0, 100.0),
    "surprise_favorite": (0.0, 10.0),
    "weight_sd": (0.0, 2.0),
    "ranking_noise": (0.05, 3.0),
    "tlx_subject_sd": (0.0, 25.0),
    "tlx_block_sd": (0.0, 15.0),
    "tlx_noise": (0.0, 20.0),
    "tlx_time": (0.0, 40.0),
    "tlx_effort": (0.0, 60.0),
    "tlx_risk": (0.0, 60.0),
    "tlx_surprise": (0.0, 20.0),
}
"""Bounds of the :class:`QuestionnaireModel` parameters a calibration may fit (the
others are fixed: ``tlx_mean``, ``tlx_scale_sd``, and the weights of outcomes the
paper's subjects did not have: ``blocked_*``, ``failed_*``, ``contact_risk``,
``overshoot_surprise``)."""


def method_costs(
    experiences: pd.DataFrame,
    model: QuestionnaireModel = QuestionnaireModel(),  # noqa: B008 - frozen, immutable
) -> pd.DataFrame:
    """One subject's costs of each method, from its trials' experiences.

    Parameters
    ----------
    experiences : pandas.DataFrame
        One row per trial: ``method`` and the features of :func:`trial_experience`
        (a missing feature counts as 0, a missing ``completed`` as 1).
    model : QuestionnaireModel
        For ``contact_risk`` and ``overshoot_surprise``.

    Returns
    -------
    pandas.DataFrame
        Indexed by method in the order of first appearance; columns ``time, effort,
        risk, surprise, blocked, failed`` (:class:`QuestionnaireModel`).
    """
    frame = experiences.assign(method=experiences["method"].astype(str))
    for name in EXPERIENCE_FEATURES:
        if name not in frame.columns:
            frame[name] = 1.0 if name == "completed" else 0.0
    order = list(dict.fromkeys(frame["method"]))
    mean = frame.groupby("method", sort=False)[list(EXPERIENCE_FEATURES)].mean()
    mean = mean.reindex(order).astype(float).fillna(0.0)
    t = mean["t_trial"].to_numpy()
    fastest = float(np.min(t[t > 0])) if np.any(t > 0) else 1.0
    contact_share = np.divide(mean["t_collision"].to_numpy(), t, out=np.zeros_like(t), where=t > 0)
    return pd.DataFrame(
        {
            "time": np.maximum(t / fastest - 1.0, 0.0),
            "effort": mean["stop_share"].to_numpy(),
            "risk": mean["near_share"].to_numpy() + model.contact_risk * contact_share,
            "surprise": mean["surprise"].to_numpy()
            + model.overshoot_surprise * mean["d_overshoot"].to_numpy(),
            "blocked": mean["blocked_share"].to_numpy(),
            "failed": np.clip(1.0 - mean["completed"].to_numpy(), 0.0, 1.0),
        },
        index=pd.Index(order, name="method"),
    )


def answer_questionnaires(
    subject: int,
    experiences: pd.DataFrame,
    rng: np.random.Generator,
    model: QuestionnaireModel = QuestionnaireModel(),  # noqa: B008 - frozen, immutable
) -> tuple[list[dict], list[dict]]:
    """One simulated subject's NASA-TLX forms and rankings.

    Parameters
    ----------
    subject : int
        The subject's number (written into every row).
    experiences : pandas.DataFrame
        One row per trial of this subject: ``subject, block, method, world`` and the
        features of :func:`trial_experience`. Each block holds one method.
    rng : numpy.random.Generator
        The only source of randomness: the subject's weights, baseline and noise,
        drawn in a fixed order (the same ``rng`` state gives the same answers).
    model : QuestionnaireModel
        The model's parameters.

    Returns
    -------
    tlx_rows : list of dict
        One per block, in block order, keys exactly :data:`TLX_COLUMNS`; the
        subscales are ints 0–100 in steps of 5.
    ranking_rows : list of dict
        Per question of :data:`~vsrc.study.questionnaires.RANKING_QUESTIONS` (in that
        order) one row per method, by rank, keys exactly :data:`RANKING_COLUMNS`;
        a question's ranks are a permutation of 1 … k.

    Raises
    ------
    ValueError
        If ``experiences`` is empty, lacks ``block`` or ``method``, or has a block
        with more than one method.
    """
    for col in ("block", "method"):
        if col not in experiences.columns:
            have = list(experiences.columns)
            raise ValueError(f"experiences: missing column {col!r}; have {have}")
    if experiences.empty:
        raise ValueError(f"subject {subject}: no experiences")
    block_of = experiences["block"].to_numpy()
    method_of = experiences["method"].astype(str).to_numpy()
    blocks: dict[int, str] = {}
    for b in np.unique(block_of):
        held = set(method_of[block_of == b])
        if len(held) > 1:
            raise ValueError(f"subject {subject}: block {b} holds more than one method: {held}")
        blocks[int(b)] = held.pop()
    costs = method_costs(experiences, model)
    methods = list(costs.index)
    values = costs.loc[:, list(_COSTS)].to_numpy(dtype=float)
    ranking_rows: list[dict] = []
    for question in RANKING_QUESTIONS:
        mean_w = model.weights(question)
        w = np.array([mean_w[c] for c in _COSTS])
        w = w * np.exp(model.weight_sd * rng.standard_normal(len(_COSTS)))
        utility = -(values @ w) + model.ranking_noise * rng.gumbel(size=len(methods))
        for rank, i in enumerate(np.argsort(-utility, kind="stable"), start=1):
            ranking_rows.append(
                {"subject": int(subject), "question": question, "method": methods[i], "rank": rank}
            )
    base = model.tlx_mean + model.tlx_subject_sd * rng.standard_normal()
    scale_base = base + model.tlx_scale_sd * rng.standard_normal(len(TLX_SCALES))
    tlx_rows: list[dict] = []
    row_of = {m: i for i, m in enumerate(methods)}
    for block, method in blocks.items():
        terms = _tlx_terms(dict(zip(_COSTS, values[row_of[method]], strict=True)), model)
        block_shift = model.tlx_block_sd * rng.standard_normal()
        noise = model.tlx_noise * rng.standard_normal(len(TLX_SCALES))
        row: dict[str, Any] = {"subject": int(subject), "block": block, "method": method}
        for j, s in enumerate(TLX_SCALES):
            value = scale_base[j] + block_shift + terms[s] + noise[j]
            row[s] = int(5 * round(min(max(value, 0.0), 100.0) / 5))
        tlx_rows.append(row)
    return tlx_rows, ranking_rows


def _tlx_terms(c: Mapping[str, float], model: QuestionnaireModel) -> dict[str, float]:
    """The method-dependent part of each TLX subscale (see :class:`QuestionnaireModel`)."""
    return {
        "mental": model.tlx_surprise * c["surprise"],
        "physical": model.tlx_effort * c["effort"],
        "temporal": model.tlx_time * c["time"],
        "performance": model.tlx_risk * c["risk"] + model.tlx_failed * c["failed"],
        "effort": model.tlx_effort * c["effort"] + model.tlx_blocked * c["blocked"],
        "frustration": model.tlx_risk * c["risk"]
        + model.tlx_blocked * c["blocked"]
        + model.tlx_surprise * c["surprise"],
    }


# --- the files ---------------------------------------------------------------------------


def write_questionnaires(
    study_dir: str | os.PathLike, tlx_rows: list[dict], ranking_rows: list[dict]
) -> None:
    """Write ``tlx.csv`` and ``rankings.csv`` as a real session writes them.

    Parameters
    ----------
    study_dir : str or path-like
        The study directory (must exist).
    tlx_rows, ranking_rows : list of dict
        Every subject's rows from :func:`answer_questionnaires`.

    Notes
    -----
    The format is :meth:`vsrc.app.session.StudySession.save_tlx` /
    ``save_ranking``'s: the columns :data:`TLX_COLUMNS` and :data:`RANKING_COLUMNS`
    in that order, pandas' CSV without an index, rows sorted by subject then block
    (TLX) or by subject, question (in the order asked) and rank. Each file is
    written atomically (:func:`vsrc.files.write_atomic`).
    """
    d = Path(study_dir)
    tlx = pd.DataFrame(tlx_rows, columns=list(TLX_COLUMNS))
    tlx = tlx.sort_values(["subject", "block"], kind="stable")
    ranks = pd.DataFrame(ranking_rows, columns=list(RANKING_COLUMNS))
    order = {q: i for i, q in enumerate(RANKING_QUESTIONS)}
    ranks = ranks.assign(_q=ranks["question"].map(order))
    ranks = ranks.sort_values(["subject", "_q", "rank"], kind="stable")
    for name, frame, columns in (
        ("tlx.csv", tlx, TLX_COLUMNS),
        ("rankings.csv", ranks, RANKING_COLUMNS),
    ):
        buffer = io.StringIO()
        frame.loc[:, list(columns)].to_csv(buffer, index=False)
        write_atomic(d / name, buffer.getvalue())


# --- a study directory -----------------------------------------------------------------


def study_experiences(study_dir: str | os.PathLike) -> pd.DataFrame:
    """Every trial's experience of a study directory, from ``trials.csv`` and its logs.

    Parameters
    ----------
    study_dir : str or path-like
        A study directory whose ``trials.csv`` rows name their Parquet logs (``log``).

    Returns
    -------
    pandas.DataFrame
        One row per trial with a log: ``subject, block, method, world`` and the
        features of :func:`trial_experience`, in ``trials.csv`` order.

    Raises
    ------
    StudyDirError
        As :func:`vsrc.study.storage.read_trials`.
    FileNotFoundError, ValueError
        As :func:`vsrc.engine.output.load_trial_log` for a missing or broken log.
    """
    from vsrc.engine.output import load_trial_log
    from vsrc.sim.world import load_world
    from vsrc.study.storage import read_trials

    d = Path(study_dir)
    trials = read_trials(d)
    worlds: dict[str, Any] = {}
    rows = []
    for r in trials.to_dict("records"):
        log = r.get("log")
        if not isinstance(log, str) or not log:
            continue
        frame = load_trial_log(d / log)
        columns = {c: frame[c].to_numpy() for c in frame.columns if c != "status"}
        name = str(r["world"])
        if name not in worlds:
            try:
                worlds[name] = load_world(name)
            except (OSError, ValueError):  # a world file that moved: no target check
                worlds[name] = None
        e = trial_experience(columns, r, worlds[name])
        rows.append(
            {"subject": int(r["subject"]), "block": int(r["block"]), "method": str(r["method"]),
             "world": name, **e}
        )  # fmt: skip
    return pd.DataFrame(rows, columns=["subject", "block", "method", "world", *EXPERIENCE_FEATURES])


def questionnaire_model(params: Mapping[str, float]) -> QuestionnaireModel:
    """A :class:`QuestionnaireModel` from a population file's ``questionnaire`` table;
    ``ValueError`` naming an unknown field or a value that is not a finite number."""
    known = {f.name for f in fields(QuestionnaireModel)}
    for key, value in params.items():
        if key not in known:
            raise ValueError(
                f"questionnaire: unknown field {key!r}; known: {', '.join(sorted(known))}"
            )
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise ValueError(f"questionnaire.{key} must be a finite number, got {value!r}")
    return QuestionnaireModel(**{k: float(v) for k, v in params.items()})


def simulated_answers(
    experiences: pd.DataFrame,
    seed: int,
    model: QuestionnaireModel = QuestionnaireModel(),  # noqa: B008 - frozen, immutable
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every subject's NASA-TLX and rankings from a study's experiences.

    Parameters
    ----------
    experiences : pandas.DataFrame
        One row per trial (:func:`study_experiences`).
    seed : int
        The study's seed: subject ``s`` answers with its own generator
        ``numpy.random.default_rng([seed, 0x7A1, s])``, so a subject's answers do not
        depend on the others.
    model : QuestionnaireModel

    Returns
    -------
    tlx, rankings : pandas.DataFrame
        In the columns of ``tlx.csv`` and ``rankings.csv``.
    """
    tlx_rows: list[dict] = []
    ranking_rows: list[dict] = []
    for subject, rows in experiences.groupby("subject", sort=True):
        rng = np.random.default_rng([int(seed), 0x7A1, int(subject)])
        tlx, ranks = answer_questionnaires(int(subject), rows, rng, model)
        tlx_rows += tlx
        ranking_rows += ranks
    return (
        pd.DataFrame(tlx_rows, columns=list(TLX_COLUMNS)),
        pd.DataFrame(ranking_rows, columns=list(RANKING_COLUMNS)),
    )


def add_questionnaires(
    study_dir: str | os.PathLike,
    seed: int = 0,
    model: QuestionnaireModel = QuestionnaireModel(),  # noqa: B008 - frozen, immutable
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Answer the questionnaires for every subject of a simulated study and write them.

    Parameters
    ----------
    study_dir : str or path-like
        A study directory with ``trials.csv`` and the trial logs.
    seed : int
        The study's seed (:func:`simulated_answers`).
    model : QuestionnaireModel
        The model's parameters.

    Returns
    -------
    tlx, rankings : pandas.DataFrame
        The rows written to ``tlx.csv`` and ``rankings.csv``
        (:func:`write_questionnaires`).
    """
    tlx, rankings = simulated_answers(study_experiences(study_dir), seed, model)
    write_questionnaires(study_dir, tlx.to_dict("records"), rankings.to_dict("records"))
    return tlx, rankings
