"""A real study session: one subject flies every method block (docs/method.md §10).

The session follows the protocol of ``vsrc study simulate`` with a person at the
stick:

1. the consent text, when the study gives one (:class:`~vsrc.app.forms.ConsentScreen`):
   a refusal ends the session with **nothing written** — no file, no directory;
2. a welcome card (on a resume: where the session goes on);
3. the demographics form (:class:`~vsrc.app.forms.DemographicsForm`), one item a page;
4. a practice flight (``practice_world``, method C, ``practice_seconds``; not logged);
5. per method block, in the subject's Williams order (:func:`subject_order`), every
   world ``repetitions`` times in the order of :func:`subject_plan`: an instruction
   card ("Trial 3 of 8 with Method 2 — press the button to start"), then the flight;
6. after each block, the NASA-TLX form (:class:`~vsrc.app.forms.TlxForm`), then a
   free-text comment (:class:`~vsrc.app.forms.CommentForm`);
7. at the end, the three rankings (:class:`~vsrc.app.forms.RankingForm`) and a last
   comment.

The subject sees methods only as "Method 1" … "Method k", by presentation order;
no screen names a method, its scales or its risks (no HUD, no overlay).

Everything goes into the study directory of :mod:`vsrc.study.storage`, each file
written atomically the moment its trial or form ends::

    DIR/protocol.json     kind "real"; the design; per subject its orders, consent,
                          demographics form, practice, sessions
    DIR/trials.csv        TRIAL_COLUMNS, every subject's rows (this subject's are added)
    DIR/logs/*.parquet    one 100 Hz log per trial (log_name)
    DIR/tlx.csv           subject, block, method, mental, physical, temporal,
                          performance, effort, frustration
    DIR/rankings.csv      subject, question, method, rank   (question: favorite,
                          complex, quick; rank 1 = first choice)
    DIR/demographics.csv  subject, item, answer, text  (one row per subject and item)
    DIR/comments.csv      subject, block, method, text, time  (block and method empty
                          for the comment at the end)

A session that crashes or is quit loses at most the trial or form in progress:
running it again with the same arguments goes on at the next unfinished step
(:func:`remaining_steps` reads the files to find it); consent and demographics are
asked once.

With ``lsl`` (:class:`vsrc.app.lsl.LslStreams`) the session sends its events as Lab
Streaming Layer markers and every flight's 100 Hz state as a second stream — from the
moment consent is given, never before.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd

from vsrc import __version__
from vsrc.app.forms import (
    RANKING_QUESTIONS,
    TLX_SCALES,
    CommentForm,
    ConsentScreen,
    DemographicsForm,
    RankingForm,
    TlxForm,
)
from vsrc.app.inputs import Input
from vsrc.app.intake import (
    DEFAULT_DEMOGRAPHICS,
    Consent,
    Demographics,
    load_consent,
    load_demographics,
)
from vsrc.core.law import METHODS
from vsrc.core.params import Params
from vsrc.engine.output import log_parquet_bytes
from vsrc.engine.trial import Flight, Trial
from vsrc.files import write_atomic
from vsrc.sim.world import load_world, world_names
from vsrc.study.protocol import TrialSpec, check_design, subject_order, subject_plan
from vsrc.study.storage import (
    LOCK_NAME,
    StudyDirError,
    log_name,
    read_protocol,
    read_trials,
    study_lock,
    write_protocol,
    write_trials,
)

__all__ = [
    "COMMENT_COLUMNS",
    "DEMOGRAPHICS_COLUMNS",
    "RANKING_COLUMNS",
    "TLX_COLUMNS",
    "SessionConfig",
    "SessionResult",
    "Step",
    "StudySession",
    "read_comments",
    "read_demographics",
    "read_rankings",
    "read_tlx",
    "remaining_steps",
    "run_session",
    "session_steps",
]

TLX_COLUMNS: tuple[str, ...] = ("subject", "block", "method", *TLX_SCALES)
"""Columns of ``tlx.csv``: one row per subject and method block."""

RANKING_COLUMNS: tuple[str, ...] = ("subject", "question", "method", "rank")
"""Columns of ``rankings.csv``: one row per subject, question and method."""

DEMOGRAPHICS_COLUMNS: tuple[str, ...] = ("subject", "item", "answer", "text")
"""Columns of ``demographics.csv``: one row per subject and form item, in the form's
order. ``item`` is the item's ``id``, ``answer`` the label of the choice (as in the
form file), ``text`` what the subject typed for the ``other`` choice ("" otherwise)."""

COMMENT_COLUMNS: tuple[str, ...] = ("subject", "block", "method", "text", "time")
"""Columns of ``comments.csv``: one row per subject and method block, and one with
``block`` and ``method`` empty for the comment at the end; ``text`` as typed (may be
empty), ``time`` when it was saved (ISO 8601, UTC)."""

NO_CONSENT: dict[str, str] = {"how": "outside the app"}
"""The consent record of a subject whose session shows no consent text."""


def _dims_of(worlds) -> int:
    """2 when every world is a 2D one, 3 when every world is 3D; else ValueError."""
    from vsrc.sim.world3d import World3D, load_any_world

    kinds = {w: isinstance(load_any_world(w, check=False), World3D) for w in worlds}
    if len(set(kinds.values())) > 1:
        two = [w for w, k in kinds.items() if not k]
        three = [w for w, k in kinds.items() if k]
        raise ValueError(f"worlds: mixes 2D worlds ({', '.join(two)}) and 3D worlds "
                         f"({', '.join(three)}); a study flies one kind")  # fmt: skip
    return 3 if all(kinds.values()) else 2


@dataclass(frozen=True)
class SessionConfig:
    """One subject's session and the study design it belongs to.

    Attributes
    ----------
    subject : int
        Subject number, from 1 (picks the Williams row).
    methods : tuple of str
        The study's methods, in the order the Williams design numbers them.
    worlds : tuple of str
        World names or TOML paths.
    seed : int
        Seeds the world orders (and the trials' recorded seeds).
    repetitions : int
        Flights of each world per method block (the paper: 2).
    practice_seconds : float
        Length of the practice flight [s]; 0 for none.
    practice_world : str
        The practice world (flown under method C).
    max_time : float
        Time limit of a trial from its first command [s]; it then ends incomplete.
    params : Params
        Law and robot parameters (Table I).
    consent : Consent or path, optional
        The consent text shown first (:func:`~vsrc.app.intake.load_consent`); None: no
        consent screen (consent is taken outside the app, and recorded so).
    demographics : Demographics, path, "default" or None
        The demographics form (:func:`~vsrc.app.intake.load_demographics`; "default":
        the shipped one); None: none.
    comments : bool
        Ask for a free-text comment after each block and at the end.
    view : {"top", "fpv", "split"}, optional
        How the flights are shown. 2D worlds: the overhead view only (``top``). 3D
        worlds (every world of the study 3D, flown as
        :class:`~vsrc.engine.flight3d.Flight3D`): the robot's camera (``fpv``, the
        default), the plan (``top``) or both (``split``); a 3D study's practice world
        is ``hallway-1-3d`` unless another 3D world is given.
    fov : float
        The camera's horizontal field of view [degrees] (3D).
    render_scale : float
        The camera view's rendering scale (:data:`vsrc.app.fpv.DEFAULT_SCALE`; 3D).

    Raises
    ------
    ValueError
        A field that is wrong (:class:`~vsrc.app.intake.IntakeError` for the consent
        and demographics files), the message naming it.
    """

    subject: int
    methods: tuple[str, ...] = METHODS
    worlds: tuple[str, ...] = field(default_factory=world_names)
    seed: int = 0
    repetitions: int = 2
    practice_seconds: float = 60.0
    practice_world: str = "hallway-1"
    max_time: float = 300.0
    params: Params = field(default_factory=Params)
    consent: Consent | str | os.PathLike | None = None
    demographics: Demographics | str | os.PathLike | None = DEFAULT_DEMOGRAPHICS
    comments: bool = True
    view: str | None = None
    fov: float = 90.0
    render_scale: float = 0.5
    dims: int = field(init=False, default=2, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "methods", tuple(self.methods))
        object.__setattr__(self, "worlds", tuple(self.worlds))
        if self.consent is not None and not isinstance(self.consent, Consent):
            object.__setattr__(self, "consent", load_consent(self.consent))
        if self.demographics is not None and not isinstance(self.demographics, Demographics):
            object.__setattr__(self, "demographics", load_demographics(self.demographics))
        if self.subject < 1:
            raise ValueError(f"subject numbers start at 1, got {self.subject}")
        check_design(self.methods, self.worlds, self.repetitions)
        if not (math.isfinite(self.practice_seconds) and self.practice_seconds >= 0):
            raise ValueError(f"practice_seconds must be >= 0 [s], got {self.practice_seconds}")
        if not (math.isfinite(self.max_time) and self.max_time > 0):
            raise ValueError(f"max_time must be > 0 [s], got {self.max_time}")
        dims = _dims_of(self.worlds)
        object.__setattr__(self, "dims", dims)
        if self.view not in (None, "top", "fpv", "split"):
            raise ValueError(f"view must be top, fpv or split, got {self.view!r}")
        if dims == 2 and self.view not in (None, "top"):
            raise ValueError(f"view {self.view} needs 3D worlds; the study's worlds are 2D "
                             "(fly 3D worlds, e.g. hallway-1-3d, or use the view top)")  # fmt: skip
        if dims == 3:
            from vsrc.core.controller import RateController

            for method in dict.fromkeys(("C", *self.methods)):
                try:
                    RateController(method, self.params, dims=3)
                except ValueError as exc:
                    raise ValueError(f"methods: {exc}") from None
            object.__setattr__(self, "view", self.view or "fpv")
            if self.practice_world == "hallway-1":
                object.__setattr__(self, "practice_world", "hallway-1-3d")
            if self.practice_seconds > 0 and _dims_of((self.practice_world,)) != 3:
                raise ValueError(f"practice_world: a 3D study needs a 3D practice world, got "
                                 f"{self.practice_world!r} (a 2D world)")  # fmt: skip
        else:
            object.__setattr__(self, "view", "top")
        if not (math.isfinite(self.fov) and 30 <= self.fov <= 150):
            raise ValueError(f"fov must be 30 … 150 degrees, got {self.fov}")
        if not (math.isfinite(self.render_scale) and 0 < self.render_scale <= 1):
            raise ValueError(f"render_scale must be in (0, 1], got {self.render_scale}")

    def design(self) -> dict:
        """What every subject of one study directory must share, as JSON values (a 3D
        study adds ``dims`` 3 and its ``view``)."""
        design = {
            "methods": list(self.methods),
            "worlds": list(self.worlds),
            "seed": self.seed,
            "repetitions": self.repetitions,
            "max_time": self.max_time,
            "params": asdict(self.params),
        }
        if self.dims == 3:
            design.update(dims=3, view=self.view)
        return design

    def plan(self) -> list[TrialSpec]:
        """Every trial of this subject, in order (:func:`subject_plan`)."""
        return subject_plan(
            self.subject, self.methods, self.worlds, seed=self.seed, repetitions=self.repetitions
        )

    def labels(self) -> dict[str, str]:
        """``{"Method 1": method, ...}`` in this subject's presentation order."""
        order = subject_order(self.subject, self.methods)
        return {f"Method {k}": m for k, m in enumerate(order, start=1)}


@dataclass(frozen=True)
class Step:
    """One step of a session: consent, demographics, the practice, a trial, a TLX form,
    a comment or a ranking.

    Attributes
    ----------
    kind : {"consent", "demographics", "practice", "trial", "tlx", "comment", "ranking"}
    spec : TrialSpec or None
        The trial (``kind == "trial"``).
    block : int or None
        The method block (``"trial"``, ``"tlx"``, ``"comment"``; None for the comment
        at the end).
    question : str or None
        The ranking question (``"ranking"``).
    """

    kind: str
    spec: TrialSpec | None = None
    block: int | None = None
    question: str | None = None

    def describe(self) -> str:
        """A short description, e.g. ``"trial 3 of block 2"``."""
        if self.kind == "trial":
            return f"trial {self.spec.trial} of block {self.block}"
        if self.kind == "tlx":
            return f"NASA-TLX of block {self.block}"
        if self.kind == "ranking":
            return f"ranking '{self.question}'"
        if self.kind == "comment":
            return "final comment" if self.block is None else f"comment on block {self.block}"
        return self.kind  # consent, demographics, practice


def session_steps(config: SessionConfig) -> list[Step]:
    """Every step of a session in order: consent and demographics (when the config has
    them), the practice (when ``practice_seconds > 0``), the blocks, the rankings."""
    steps = [Step("consent")] if config.consent is not None else []
    steps += [Step("demographics")] if config.demographics is not None else []
    steps += [Step("practice")] if config.practice_seconds > 0 else []
    plan = config.plan()
    for block in range(1, len(config.methods) + 1):
        steps += [Step("trial", spec=s, block=block) for s in plan if s.block == block]
        steps.append(Step("tlx", block=block))
        steps += [Step("comment", block=block)] if config.comments else []
    steps += [Step("ranking", question=q) for q in RANKING_QUESTIONS]
    steps += [Step("comment")] if config.comments else []
    return steps


def read_tlx(study_dir: str | os.PathLike) -> pd.DataFrame:
    """``tlx.csv`` (columns :data:`TLX_COLUMNS`), empty when there is none yet."""
    return _read_table(Path(study_dir) / "tlx.csv", TLX_COLUMNS)


def read_rankings(study_dir: str | os.PathLike) -> pd.DataFrame:
    """``rankings.csv`` (columns :data:`RANKING_COLUMNS`), empty when there is none yet."""
    return _read_table(Path(study_dir) / "rankings.csv", RANKING_COLUMNS)


def read_demographics(study_dir: str | os.PathLike) -> pd.DataFrame:
    """``demographics.csv`` (:data:`DEMOGRAPHICS_COLUMNS`; text as text, ``subject`` int),
    empty when there is none yet."""
    return _read_text_table(Path(study_dir) / "demographics.csv", DEMOGRAPHICS_COLUMNS)


def read_comments(study_dir: str | os.PathLike) -> pd.DataFrame:
    """``comments.csv`` (:data:`COMMENT_COLUMNS`; ``block`` a nullable integer, NA for
    the comment at the end; text as typed), empty when there is none yet."""
    frame = _read_text_table(Path(study_dir) / "comments.csv", COMMENT_COLUMNS)
    frame["block"] = _parse_ints(frame["block"], Path(study_dir) / "comments.csv", "block",
                                 nullable=True)  # fmt: skip
    return frame


def _read_text_table(path: Path, columns: tuple[str, ...]) -> pd.DataFrame:
    """A CSV of free text: every cell a string as written ("" stays ""), ``subject`` int."""
    if not path.exists():
        return pd.DataFrame({c: pd.Series(dtype="int64" if c == "subject" else object)
                             for c in columns})  # fmt: skip
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise StudyDirError(f"{path}: cannot be read as CSV: {exc}") from None
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise StudyDirError(f"{path}: missing column(s): {', '.join(missing)}")
    frame["subject"] = _parse_ints(frame["subject"], path, "subject")
    return frame


def _parse_ints(column: pd.Series, path: Path, name: str, *, nullable: bool = False):
    values = []
    for i, cell in enumerate(column):
        text = str(cell).strip()
        if nullable and text in ("", "<NA>", "nan"):
            values.append(pd.NA)
            continue
        try:
            values.append(int(text))
        except ValueError:
            raise StudyDirError(
                f"{path}: column {name}, row {i + 2}: not an integer: {cell!r}"
            ) from None
    return pd.array(values, dtype="Int64" if nullable else "int64")


def _read_table(path: Path, columns: tuple[str, ...]) -> pd.DataFrame:
    if not path.exists():
        return pd.DataFrame(columns=list(columns))
    try:
        frame = pd.read_csv(path, dtype={"method": str, "question": str})
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise StudyDirError(f"{path}: cannot be read as CSV: {exc}") from None
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise StudyDirError(f"{path}: missing column(s): {', '.join(missing)}")
    return frame


def _write_table(path: Path, columns: tuple[str, ...], frame: pd.DataFrame) -> None:
    buffer = io.StringIO()
    frame.loc[:, list(columns)].to_csv(buffer, index=False)
    write_atomic(path, buffer.getvalue())


def _append(frame: pd.DataFrame, new: pd.DataFrame) -> pd.DataFrame:
    return pd.concat([frame, new], ignore_index=True) if len(frame) else new


def _done_trials(study: Path, subject: int) -> set[tuple[int, int, int]]:
    if not (study / "trials.csv").exists():
        return set()
    frame = read_trials(study)
    frame = frame[frame["subject"] == subject]
    return {
        (int(r.subject), int(r.block), int(r.trial))
        for r in frame.itertuples()
        if isinstance(r.log, str) and (study / r.log).exists()
    }


def remaining_steps(study_dir: str | os.PathLike, config: SessionConfig) -> list[Step]:
    """The steps of ``config``'s session not yet saved in ``study_dir``, in order.

    Consent is done when the subject's record in ``protocol.json`` has it (accepted
    in the app, or taken outside it); demographics when ``demographics.csv`` has the
    subject's rows; a trial when ``trials.csv`` has its row and its log exists; a TLX
    block when ``tlx.csv`` has its row; a comment when ``comments.csv`` has its row; a
    ranking when ``rankings.csv`` ranks every method for its question; the practice
    when ``protocol.json`` says so, or when a trial of the subject is done.

    Reads only: a directory that does not exist has every step left.
    """
    study = Path(study_dir)
    s = config.subject
    protocol = read_protocol(study) or {}
    record = protocol.get("subjects", {}).get(str(s), {})
    consent = record.get("consent") or {}
    consent_done = bool(consent.get("accepted")) or consent.get("how") == NO_CONSENT["how"]
    demo = read_demographics(study) if config.demographics is not None else None
    demo_done = demo is not None and bool((demo["subject"] == s).any())
    comments = read_comments(study) if config.comments else None
    comment_done: set[int | None] = set()
    if comments is not None:
        mine = comments[comments["subject"] == s]
        comment_done = {None if pd.isna(b) else int(b) for b in mine["block"]}
    trials = _done_trials(study, s)
    tlx = read_tlx(study)
    tlx_done = {int(b) for b in tlx.loc[tlx["subject"] == s, "block"]}
    ranks = read_rankings(study)
    ranks = ranks[ranks["subject"] == s]
    rank_done = {
        q for q in RANKING_QUESTIONS if (ranks["question"] == q).sum() >= len(config.methods)
    }
    practice = record.get("practice", {})
    practice_done = bool(practice.get("done")) or bool(trials)
    todo = []
    for step in session_steps(config):
        if step.kind == "consent" and consent_done:
            continue
        if step.kind == "demographics" and demo_done:
            continue
        if step.kind == "comment" and step.block in comment_done:
            continue
        if step.kind == "practice" and practice_done:
            continue
        if step.kind == "trial" and step.spec.key in trials:
            continue
        if step.kind == "tlx" and step.block in tlx_done:
            continue
        if step.kind == "ranking" and step.question in rank_done:
            continue
        todo.append(step)
    return todo


def _now_iso() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


@dataclass(frozen=True)
class SessionResult:
    """What a call of :func:`run_session` did.

    Attributes
    ----------
    status : {"finished", "stopped", "refused"}
        Every step is saved; the session was quit (or hit ``max_frames``) first; or
        the subject did not consent (then nothing was written).
    done : list of str
        The steps finished and saved by this call (:meth:`Step.describe`).
    remaining : list of str
        The steps still to do.
    frames : int
        Frames drawn.
    """

    status: str
    done: list[str]
    remaining: list[str]
    frames: int


class StudySession:
    """One subject's session in a study directory: its files and its screens.

    Parameters
    ----------
    study_dir : path
        The study directory (created when missing).
    config : SessionConfig
    input_name : str
        The input used (``joystick``, ``keyboard``, ``replay:FILE``), recorded in
        ``protocol.json``.
    lsl : LslStreams, optional
        Where to send the markers and the flight state (:mod:`vsrc.app.lsl`).

    Attributes
    ----------
    flight : Flight, AppFlight3D or None
        The flight in progress (for tests and tools that drive the stick).
    """

    def __init__(
        self,
        study_dir: str | os.PathLike,
        config: SessionConfig,
        *,
        input_name: str = "joystick",
        lsl: Any = None,
    ) -> None:
        if lsl is not None and config.dims == 3:
            raise ValueError("LSL streams carry 2D flights only; a 3D study runs without --lsl")
        self.study = Path(study_dir)
        self.config = config
        self.input_name = input_name
        self.lsl = lsl
        self.display: Any = None
        self.plan = config.plan()
        self.labels = config.labels()
        self.flight: Any = None
        if config.dims == 3:
            from vsrc.sim.world3d import load_world3d

            self._worlds = {w: load_world3d(w) for w in dict.fromkeys(config.worlds)}
            self._practice_world = load_world3d(config.practice_world)
        else:
            self._worlds = {w: load_world(w) for w in dict.fromkeys(config.worlds)}
            self._practice_world = load_world(config.practice_world)

    # --- files -------------------------------------------------------------------------------

    def check(self) -> list[Step]:
        """The steps left to do, reading the directory only (nothing is written).

        Raises
        ------
        StudyDirError
            If the directory holds a simulated study, a real one of another design, or
            a file that cannot be read.
        """
        remaining = remaining_steps(self.study, self.config)
        self._protocol()
        return remaining

    def open(self, consent: dict | None = None) -> list[Step]:
        """Record the session in ``protocol.json``; the steps left to do (consent aside).

        Parameters
        ----------
        consent : dict, optional
            The subject's consent as just given in the app (``accepted``, ``sha256``,
            ``file``); without it, a subject with no consent record and no consent
            text in the config gets :data:`NO_CONSENT`.

        Raises
        ------
        StudyDirError
            If the directory holds a simulated study, or a real one of another design.
        """
        (self.study / "logs").mkdir(parents=True, exist_ok=True)
        remaining = remaining_steps(self.study, self.config)
        protocol = self._protocol()
        subject = protocol["subjects"][str(self.config.subject)]
        if consent is not None:
            subject["consent"] = {"how": "in the app", **consent}
        elif self.config.consent is None and not subject.get("consent"):
            subject["consent"] = {**NO_CONSENT, "noted": _now_iso()}
        subject["sessions"].append({
            "started": _now_iso(),
            "input": self.input_name,
            "from": remaining[0].describe() if remaining else "finished",
        })  # fmt: skip
        write_protocol(self.study, protocol)
        return [step for step in remaining if step.kind != "consent"]

    def _protocol(self) -> dict:
        path = self.study / "protocol.json"
        design = json.loads(json.dumps(self.config.design()))
        existing = read_protocol(self.study)
        if existing is None:
            protocol = {
                "schema_version": 1,
                "kind": "real",
                "vsrc_version": __version__,
                "config": design,
                "design": "Williams (two Latin squares for an odd number of methods)",
                "method_orders": {},
                "world_orders": {},
                "trials": [],
                "subjects": {},
            }
        else:
            protocol = existing
            if existing.get("kind") != "real":
                raise StudyDirError(
                    f"{path}: this directory holds a {existing.get('kind', 'unknown')!s} study; "
                    "record real sessions in a directory of their own"
                )
            if existing.get("config") != design:
                changed = sorted(
                    k for k in design | existing.get("config", {})
                    if design.get(k) != existing.get("config", {}).get(k)
                )  # fmt: skip
                raise StudyDirError(
                    f"{path}: this study was set up with other {', '.join(changed)} "
                    f"({ {k: existing.get('config', {}).get(k) for k in changed} }); "
                    "run the session with the study's settings or use a new directory"
                )
        s, c = str(self.config.subject), self.config
        protocol.setdefault("method_orders", {})[s] = list(self.labels.values())
        protocol.setdefault("world_orders", {})[s] = [
            [t.world for t in self.plan if t.block == b] for b in range(1, len(c.methods) + 1)
        ]
        others = [t for t in protocol.get("trials", []) if t.get("subject") != c.subject]
        trials = others + [t.as_dict() for t in self.plan]
        protocol["trials"] = sorted(trials, key=lambda t: (t["subject"], t["block"], t["trial"]))
        subject = protocol.setdefault("subjects", {}).setdefault(s, {})
        subject["labels"] = self.labels
        practice = subject.setdefault("practice", {"done": False})
        practice.update(world=c.practice_world, method="C", seconds=c.practice_seconds)
        subject.setdefault("sessions", [])
        subject.setdefault("finished", None)
        return protocol

    def _update_subject(self, **changes: Any) -> None:
        protocol = read_protocol(self.study)
        subject = protocol["subjects"][str(self.config.subject)]
        for key, value in changes.items():
            if isinstance(value, dict):
                subject.setdefault(key, {}).update(value)
            else:
                subject[key] = value
        write_protocol(self.study, protocol)

    def save_trial(self, spec: TrialSpec, trial: Trial) -> str:
        """Write a trial's log and its ``trials.csv`` row (replacing an older one).

        Returns the log's path relative to the study directory.
        """
        rel = log_name(spec.subject, spec.block, spec.trial, spec.method, spec.world)
        write_atomic(self.study / rel, log_parquet_bytes(trial.log))
        rows = []
        if (self.study / "trials.csv").exists():
            rows = [
                r
                for r in read_trials(self.study).to_dict("records")
                if (r["subject"], r["block"], r["trial"]) != spec.key
            ]
        rows.append(
            {**spec.as_dict(), **trial.metrics.as_dict(), "completed": trial.completed, "log": rel}
        )
        write_trials(self.study, rows)
        return rel

    def save_trial3(self, spec: TrialSpec, trial: Any) -> str:
        """Write a 3D trial (:class:`~vsrc.app.fly3d.Trial3D`): its log
        (:data:`~vsrc.engine.flight3d.LOG3_COLUMNS`) and its ``trials.csv`` row, the
        contact time as ``t_collision``. Returns the log's path relative to the study."""
        rel = log_name(spec.subject, spec.block, spec.trial, spec.method, spec.world)
        write_atomic(self.study / rel, log_parquet_bytes(trial.log))
        rows = []
        if (self.study / "trials.csv").exists():
            rows = [
                r
                for r in read_trials(self.study).to_dict("records")
                if (r["subject"], r["block"], r["trial"]) != spec.key
            ]
        rows.append({**spec.as_dict(), **trial.row(), "completed": trial.completed, "log": rel})
        write_trials(self.study, rows)
        return rel

    def _flight_screen(self, display: Any, world, method: str, **kwargs) -> Any:
        """A new flight of ``world`` under ``method`` (:attr:`flight`) and its screen: the
        2D overhead view, or a 3D flight in the study's view."""
        c = self.config
        if c.dims == 3:
            from vsrc.app.fly3d import AppFlight3D, Flight3DScreen, Renderer3D

            self.flight = AppFlight3D(world, method, c.params)
            renderer = Renderer3D(display.size, world, c.params, display.text, view=c.view,
                                  fov=c.fov, render_scale=c.render_scale,
                                  like=display.surface)  # fmt: skip
            if not kwargs.get("hints"):
                kwargs["hints"] = ("W A S D: move   R/F: climb/descend   Q/E: yaw   "
                                   "Space: button")  # fmt: skip
            return Flight3DScreen(self.flight, renderer, toggles=False, **kwargs)
        from vsrc.app.fly import FlightScreen
        from vsrc.app.render import Renderer

        self.flight = Flight(world, method, c.params)
        return FlightScreen(self.flight, Renderer(display.size, world, c.params, display.text),
                            toggles=False, **kwargs)  # fmt: skip

    def save_tlx(self, block: int, values: dict[str, int]) -> None:
        """Write one block's NASA-TLX row to ``tlx.csv`` (replacing an older one)."""
        s = self.config.subject
        frame = read_tlx(self.study)
        frame = frame[~((frame["subject"] == s) & (frame["block"] == block))]
        row = {"subject": s, "block": block, "method": self.labels[f"Method {block}"], **values}
        frame = _append(frame, pd.DataFrame([row], columns=list(TLX_COLUMNS)))
        frame = frame.sort_values(["subject", "block"], kind="stable")
        _write_table(self.study / "tlx.csv", TLX_COLUMNS, frame)

    def save_ranking(self, question: str, ranks: dict[int, int]) -> None:
        """Write one question's ranking to ``rankings.csv``; ``ranks`` maps block → rank."""
        s = self.config.subject
        frame = read_rankings(self.study)
        frame = frame[~((frame["subject"] == s) & (frame["question"] == question))]
        rows = [
            {"subject": s, "question": question, "method": self.labels[f"Method {b}"], "rank": r}
            for b, r in sorted(ranks.items(), key=lambda kv: kv[1])
        ]
        frame = _append(frame, pd.DataFrame(rows, columns=list(RANKING_COLUMNS)))
        order = {q: i for i, q in enumerate(RANKING_QUESTIONS)}
        frame = frame.assign(_q=frame["question"].map(order))
        frame = frame.sort_values(["subject", "_q", "rank"], kind="stable")
        _write_table(self.study / "rankings.csv", RANKING_COLUMNS, frame)

    def save_demographics(self, answers: dict[str, tuple[str, str]]) -> None:
        """Write the subject's demographics to ``demographics.csv`` (replacing older rows)
        and the form they answered (source, sha256) to their record."""
        form = self.config.demographics
        s = self.config.subject
        self._update_subject(demographics={"form": form.source, "sha256": form.sha256,
                                           "saved": _now_iso()})  # fmt: skip
        frame = read_demographics(self.study)
        frame = frame[frame["subject"] != s]
        rows = [{"subject": s, "item": item.id, "answer": answers[item.id][0],
                 "text": answers[item.id][1]} for item in form.items]  # fmt: skip
        frame = _append(frame, pd.DataFrame(rows, columns=list(DEMOGRAPHICS_COLUMNS)))
        frame = frame.sort_values(["subject"], kind="stable")
        _write_table(self.study / "demographics.csv", DEMOGRAPHICS_COLUMNS, frame)

    def save_comment(self, block: int | None, text: str) -> None:
        """Write one comment to ``comments.csv`` (replacing an older one): after method
        block ``block``, or at the end (None)."""
        s = self.config.subject
        frame = read_comments(self.study)
        same = (frame["subject"] == s) & (
            frame["block"].isna() if block is None else frame["block"].eq(block).fillna(False)
        )
        frame = frame[~same.astype(bool)]
        method = "" if block is None else self.labels[f"Method {block}"]
        row = {"subject": s, "block": block, "method": method, "text": text, "time": _now_iso()}
        new = pd.DataFrame([row], columns=list(COMMENT_COLUMNS))
        new["block"] = pd.array([block], dtype="Int64")
        frame = _append(frame, new) if len(frame) else new
        frame = frame.assign(_end=frame["block"].isna())
        frame = frame.sort_values(["subject", "_end", "block"], kind="stable")
        _write_table(self.study / "comments.csv", COMMENT_COLUMNS, frame)

    # --- markers -----------------------------------------------------------------------------

    def mark(self, event: str, **fields: Any) -> None:
        """Send an LSL marker now (nothing without ``lsl``)."""
        if self.lsl is not None:
            self.lsl.marker(event, self.display.now(), subject=self.config.subject, **fields)

    def _streamer(self, flight: Flight, block: int, trial: int, **fields: Any):
        if self.lsl is None:
            return None
        from vsrc.app.lsl import FlightStreamer

        return FlightStreamer(self.lsl, flight, block=block, trial=trial,
                              subject=self.config.subject, **fields)  # fmt: skip

    # --- screens -----------------------------------------------------------------------------

    def ask_consent(self, display: Any) -> str:
        """Show the consent text; ``"accepted"``, ``"refused"`` or ``"stopped"`` (quit).

        Writes nothing: the caller records an acceptance (:meth:`open`).
        """
        screen = ConsentScreen(self.config.consent)
        if display.run(screen) != "done":
            return "stopped"
        if screen.result == "refused":
            from vsrc.app.fly import MessageScreen

            display.run(MessageScreen(
                "Thank you", ["You have chosen not to take part. Nothing has been recorded.",
                              "Please tell the researcher."],
                footer="Press Enter to close",
            ))  # fmt: skip
        return screen.result

    def run(self, display: Any, *, consent: dict | None = None) -> SessionResult:
        """Show the remaining steps on ``display`` (a :class:`vsrc.app.fly.Display`).

        ``consent``: the subject's consent as just given (:meth:`ask_consent`), recorded
        by :meth:`open`; the consent step itself is never shown here.
        """
        from vsrc.app.fly import MessageScreen, warm_up

        c = self.config
        self.display = display
        if self.lsl is not None:
            self.lsl.sync(display.now())
        remaining = self.open(consent)
        done: list[str] = []
        per_block = len(c.worlds) * c.repetitions
        total = len(self.plan)
        self.mark("session_start", **{"from": remaining[0].describe() if remaining else
                                      "finished"})  # fmt: skip

        def result(status: str, left: list[Step]) -> SessionResult:
            self.mark("session_end", status=status)
            return SessionResult(status, done, [s.describe() for s in left], display.frames)

        def show(screen) -> bool:
            return display.run(screen) == "done"

        def form(screen, name: str, **fields) -> bool:
            self.mark("form_shown", form=name, **fields)
            ok = show(screen)
            if ok:
                self.mark("form_done", form=name, **fields)
            return ok

        if not remaining:
            show(MessageScreen(f"Subject {c.subject}", ["This session is already complete."],
                               footer="Press the button to close"))  # fmt: skip
            return result("finished", [])
        if c.dims == 3:
            from vsrc.app.fly3d import Trial3D, warm_up3

            warm = warm_up3
        else:
            warm = warm_up
        for method in dict.fromkeys(("C", *c.methods)):
            warm(next(iter(self._worlds.values())), method, c.params)
        first = remaining[0]
        steps = [st for st in session_steps(c) if st.kind != "consent"]
        if len(remaining) == len(steps):
            welcome = [
                "Thank you for taking part. You will fly a simulated robot through hallways "
                f"with {len(c.methods)} control methods, one after the other, and answer a few "
                "questions about each.",
            ]
        else:
            welcome = [f"Welcome back. The session goes on with the {_plain(first)}."]
        if not show(MessageScreen(f"Subject {c.subject}", welcome,
                                  footer="Press the button to begin")):  # fmt: skip
            return result("stopped", remaining)
        for i, step in enumerate(remaining):
            left = remaining[i:]
            if step.kind == "demographics":
                screen = DemographicsForm(c.demographics)
                if not form(screen, "demographics"):
                    return result("stopped", left)
                self.save_demographics(screen.result)
            elif step.kind == "practice":
                if not show(MessageScreen("Practice", [
                    "Fly the green robot with the stick to get used to it. Fly into the "
                    "filled red target and press the button, then on to the next.",
                    f"This practice flight lasts {c.practice_seconds:g} s and is not "
                    "recorded.",
                ], footer="Press the button to start")):  # fmt: skip
                    return result("stopped", left)
                world = self._practice_world
                hints = "Enter: end the practice"
                if c.dims == 3:
                    hints = f"W A S D: move   R/F: climb/descend   Q/E: yaw   {hints}"
                screen = self._flight_screen(
                    display,
                    world,
                    "C",
                    title="Practice",
                    time_limit=c.practice_seconds,
                    finish_key=True,
                    hints=hints,
                )
                screen.on_tick = self._streamer(self.flight, 0, 0, practice=True)
                self.mark("practice_start", world=world.name)
                ok = show(screen)
                self.mark("practice_end", outcome=screen.outcome if ok else "quit")
                _release(screen)
                self.flight = None
                if not ok:
                    return result("stopped", left)
                self._update_subject(practice={"done": True, "at": _now_iso()})
            elif step.kind == "trial":
                spec = step.spec
                lines = []
                if spec.trial == 1:
                    lines.append(
                        f"Now a new method: {spec.label}. It may respond differently from "
                        "the one before." if spec.block > 1 else
                        f"The first method is {spec.label}."
                    )  # fmt: skip
                lines += [
                    "Fly to the red targets in order and press the button in each. The "
                    "trial starts when you move the stick and ends in the last target.",
                    f"Trial {(spec.block - 1) * per_block + spec.trial} of {total} in all.",
                ]
                title = f"Trial {spec.trial} of {per_block} with {spec.label}"
                if not show(MessageScreen(title, lines, footer="Press the button to start")):
                    return result("stopped", left)
                world = self._worlds[spec.world]
                fields = {"block": spec.block, "trial": spec.trial, "method": spec.method,
                          "world": spec.world, "label": spec.label}  # fmt: skip
                screen = self._flight_screen(
                    display,
                    world,
                    spec.method,
                    title=f"Trial {spec.trial} of {per_block}   {spec.label}",
                    max_time=c.max_time,
                    hints="",
                )
                screen.on_tick = self._streamer(
                    self.flight,
                    spec.block,
                    spec.trial,
                    **{k: v for k, v in fields.items() if k not in ("block", "trial")},
                )  # fmt: skip
                self.mark("trial_ready", **fields)
                ok = show(screen)
                _release(screen)
                trial = Trial3D.of(self.flight) if c.dims == 3 else self.flight.result(spec.seed)
                self.mark("trial_end", outcome=screen.outcome if ok else "quit",
                          t_trial=trial.metrics.t_trial, completed=trial.completed,
                          **fields)  # fmt: skip
                self.flight = None
                if not ok:
                    return result("stopped", left)
                if c.dims == 3:
                    self.save_trial3(spec, trial)
                else:
                    self.save_trial(spec, trial)
            elif step.kind == "tlx":
                screen = TlxForm(f"Method {step.block}")
                if not form(screen, "tlx", block=step.block):
                    return result("stopped", left)
                self.save_tlx(step.block, screen.result)
            elif step.kind == "comment":
                if step.block is None:
                    screen = CommentForm("Any last comments on the session?",
                                         "Anything you would like to tell us about the "
                                         "methods, the task or the session.")  # fmt: skip
                else:
                    screen = CommentForm(f"Any comments on Method {step.block}?",
                                         "Anything you noticed while flying with Method "
                                         f"{step.block} — or nothing at all.")  # fmt: skip
                extra = {} if step.block is None else {"block": step.block}
                if not form(screen, "comment", **extra):
                    return result("stopped", left)
                self.save_comment(step.block, screen.result)
            elif step.kind == "ranking":
                if step.question == RANKING_QUESTIONS[0] and not show(MessageScreen(
                    "Almost done", ["Three last questions: order the methods you flew."],
                    footer="Press the button to go on",
                )):  # fmt: skip
                    return result("stopped", left)
                screen = RankingForm(step.question, list(self.labels))
                if not form(screen, "ranking", question=step.question):
                    return result("stopped", left)
                self.save_ranking(step.question, {b + 1: r for b, r in screen.result.items()})
            done.append(step.describe())
        self._update_subject(finished=_now_iso())
        out = result("finished", [])
        show(MessageScreen("Thank you!", ["The session is complete."],
                           footer="Press the button to close"))  # fmt: skip
        return out


def _release(screen: Any) -> None:
    """Free a finished flight screen's OpenGL objects (a 3D camera view), if it has any."""
    release = getattr(screen.renderer, "release", None)
    if release is not None:
        release()


def _plain(step: Step) -> str:
    if step.kind == "trial":
        return f"trial {step.spec.trial} with {step.spec.label}"
    if step.kind == "tlx":
        return f"questions about Method {step.block}"
    if step.kind == "comment":
        return "last comment" if step.block is None else f"comment on Method {step.block}"
    if step.kind == "ranking":
        return "last questions"
    if step.kind == "demographics":
        return "questions about you"
    return "practice"


def run_session(
    study_dir: str | os.PathLike,
    config: SessionConfig,
    inputs: Input,
    *,
    input_name: str = "joystick",
    headless: bool = False,
    size: tuple[int, int] | None = None,
    frame_dt: float | None = None,
    fps: float | None = None,
    on_frame: Callable[[Any, Any], None] | None = None,
    max_frames: int | None = None,
    record_text: bool = False,
    session_hook: Callable[[StudySession], None] | None = None,
    lsl: Any = None,
) -> SessionResult:
    """Run (or resume) one subject's session in a window (``vsrc study run``).

    The study directory is checked before the window opens. When the config has a
    consent text the subject has not yet accepted, it comes first, before anything is
    written: a refusal (or a quit) leaves the directory as it was — not even created
    when it did not exist.

    Parameters
    ----------
    study_dir : path
        The study directory.
    config : SessionConfig
    inputs : Input
    input_name : str
        Recorded in ``protocol.json``.
    headless : bool
        No window; a fixed ``frame_dt`` of loop time per frame (tests).
    size : (int, int), optional
        Window size [px].
    frame_dt : float, optional
        Loop time per frame when headless [s] (default 1/60).
    fps : float, optional
        Frame rate cap [frames/s].
    on_frame : callable, optional
        ``on_frame(display, screen)`` after every frame.
    max_frames : int, optional
        Stop (as if quit) after this many frames.
    record_text : bool
        Keep every string drawn (``display.text.seen``).
    session_hook : callable, optional
        Called with the :class:`StudySession` before it starts (tests reach its
        ``flight`` through it).
    lsl : LslStreams, optional
        Send markers and the flight state to Lab Streaming Layer (:mod:`vsrc.app.lsl`);
        the caller opens and closes the streams.

    Returns
    -------
    SessionResult

    Raises
    ------
    StudyDirError
        The directory holds another study, a file that cannot be read, or another run
        holds it.
    """
    from vsrc.app.fly import DEFAULT_SIZE, FRAME_DT, Display

    session = StudySession(study_dir, config, input_name=input_name, lsl=lsl)
    if session_hook is not None:
        session_hook(session)
    remaining = session.check()
    study = session.study
    with contextlib.ExitStack() as stack:
        locked = (study / LOCK_NAME).exists()
        if locked:  # an existing study: held from the start (nothing is created)
            stack.enter_context(study_lock(study))
        display = Display(
            inputs,
            size=size or DEFAULT_SIZE,
            headless=headless,
            frame_dt=frame_dt or FRAME_DT,
            fps=fps,
            title=f"vsrc study: subject {config.subject}",
            on_frame=on_frame,
            max_frames=max_frames,
            confirm_quit=True,
            record_text=record_text,
        )
        stack.callback(display.close)
        consent = None
        if remaining and remaining[0].kind == "consent":
            answer = session.ask_consent(display)
            if answer != "accepted":
                left = [st.describe() for st in remaining]
                return SessionResult(answer, [], left, display.frames)
            consent = {"accepted": _now_iso(), "sha256": config.consent.sha256,
                       "file": config.consent.path}  # fmt: skip
        study.mkdir(parents=True, exist_ok=True)
        if not locked:
            stack.enter_context(study_lock(study))  # one session (or simulated run) at a time
        return session.run(display, consent=consent)
