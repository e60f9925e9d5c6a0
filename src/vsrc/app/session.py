"""A real study session: one subject flies every method block (docs/method.md §10).

The session follows the protocol of ``vsrc study simulate`` with a person at the
stick:

1. a welcome card (on a resume: where the session goes on);
2. a practice flight (``practice_world``, method C, ``practice_seconds``; not logged);
3. per method block, in the subject's Williams order (:func:`subject_order`), every
   world ``repetitions`` times in the order of :func:`subject_plan`: an instruction
   card ("Trial 3 of 8 with Method 2 — press the button to start"), then the flight;
4. after each block, the NASA-TLX form (:class:`~vsrc.app.forms.TlxForm`);
5. at the end, the three rankings (:class:`~vsrc.app.forms.RankingForm`).

The subject sees methods only as "Method 1" … "Method k", by presentation order;
no screen names a method, its scales or its risks (no HUD, no overlay).

Everything goes into the study directory of :mod:`vsrc.study.storage`, each file
written atomically the moment its trial or form ends::

    DIR/protocol.json   kind "real"; the design; per subject its orders, practice, sessions
    DIR/trials.csv      TRIAL_COLUMNS, every subject's rows (this subject's are added)
    DIR/logs/*.parquet  one 100 Hz log per trial (log_name)
    DIR/tlx.csv         subject, block, method, mental, physical, temporal,
                        performance, effort, frustration
    DIR/rankings.csv    subject, question, method, rank   (question: favorite,
                        complex, quick; rank 1 = first choice)

A session that crashes or is quit loses at most the trial or form in progress:
running it again with the same arguments goes on at the next unfinished step
(:func:`remaining_steps` reads the files to find it).
"""

from __future__ import annotations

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
from vsrc.app.forms import RANKING_QUESTIONS, TLX_SCALES, RankingForm, TlxForm
from vsrc.app.inputs import Input
from vsrc.core.law import METHODS
from vsrc.core.params import Params
from vsrc.engine.output import log_parquet_bytes
from vsrc.engine.trial import Flight, Trial
from vsrc.files import write_atomic
from vsrc.sim.world import load_world, world_names
from vsrc.study.protocol import TrialSpec, check_design, subject_order, subject_plan
from vsrc.study.storage import (
    StudyDirError,
    log_name,
    read_protocol,
    read_trials,
    study_lock,
    write_protocol,
    write_trials,
)

__all__ = [
    "RANKING_COLUMNS",
    "TLX_COLUMNS",
    "SessionConfig",
    "SessionResult",
    "Step",
    "StudySession",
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

    def __post_init__(self) -> None:
        object.__setattr__(self, "methods", tuple(self.methods))
        object.__setattr__(self, "worlds", tuple(self.worlds))
        if self.subject < 1:
            raise ValueError(f"subject numbers start at 1, got {self.subject}")
        check_design(self.methods, self.worlds, self.repetitions)
        if not (math.isfinite(self.practice_seconds) and self.practice_seconds >= 0):
            raise ValueError(f"practice_seconds must be >= 0 [s], got {self.practice_seconds}")
        if not (math.isfinite(self.max_time) and self.max_time > 0):
            raise ValueError(f"max_time must be > 0 [s], got {self.max_time}")

    def design(self) -> dict:
        """What every subject of one study directory must share, as JSON values."""
        return {
            "methods": list(self.methods),
            "worlds": list(self.worlds),
            "seed": self.seed,
            "repetitions": self.repetitions,
            "max_time": self.max_time,
            "params": asdict(self.params),
        }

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
    """One step of a session: the practice, a trial, a TLX form or a ranking.

    Attributes
    ----------
    kind : {"practice", "trial", "tlx", "ranking"}
    spec : TrialSpec or None
        The trial (``kind == "trial"``).
    block : int or None
        The method block (``"trial"``, ``"tlx"``).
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
        return "practice"


def session_steps(config: SessionConfig) -> list[Step]:
    """Every step of a session in order (practice first when ``practice_seconds > 0``)."""
    steps = [Step("practice")] if config.practice_seconds > 0 else []
    plan = config.plan()
    for block in range(1, len(config.methods) + 1):
        steps += [Step("trial", spec=s, block=block) for s in plan if s.block == block]
        steps.append(Step("tlx", block=block))
    steps += [Step("ranking", question=q) for q in RANKING_QUESTIONS]
    return steps


def read_tlx(study_dir: str | os.PathLike) -> pd.DataFrame:
    """``tlx.csv`` (columns :data:`TLX_COLUMNS`), empty when there is none yet."""
    return _read_table(Path(study_dir) / "tlx.csv", TLX_COLUMNS)


def read_rankings(study_dir: str | os.PathLike) -> pd.DataFrame:
    """``rankings.csv`` (columns :data:`RANKING_COLUMNS`), empty when there is none yet."""
    return _read_table(Path(study_dir) / "rankings.csv", RANKING_COLUMNS)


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

    A trial is done when ``trials.csv`` has its row and its log exists; a TLX block
    when ``tlx.csv`` has its row; a ranking when ``rankings.csv`` ranks every method
    for its question; the practice when ``protocol.json`` says so, or when a trial
    of the subject is done.
    """
    study = Path(study_dir)
    s = config.subject
    trials = _done_trials(study, s)
    tlx = read_tlx(study)
    tlx_done = {int(b) for b in tlx.loc[tlx["subject"] == s, "block"]}
    ranks = read_rankings(study)
    ranks = ranks[ranks["subject"] == s]
    rank_done = {
        q for q in RANKING_QUESTIONS if (ranks["question"] == q).sum() >= len(config.methods)
    }
    protocol = read_protocol(study) or {}
    practice = protocol.get("subjects", {}).get(str(s), {}).get("practice", {})
    practice_done = bool(practice.get("done")) or bool(trials)
    todo = []
    for step in session_steps(config):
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
    status : {"finished", "stopped"}
        Every step is saved, or the session was quit (or hit ``max_frames``) first.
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

    Attributes
    ----------
    flight : Flight or None
        The flight in progress (for tests and tools that drive the stick).
    """

    def __init__(
        self, study_dir: str | os.PathLike, config: SessionConfig, *, input_name: str = "joystick"
    ) -> None:
        self.study = Path(study_dir)
        self.config = config
        self.input_name = input_name
        self.plan = config.plan()
        self.labels = config.labels()
        self.flight: Flight | None = None
        self._worlds = {w: load_world(w) for w in dict.fromkeys(config.worlds)}
        self._practice_world = load_world(config.practice_world)

    # --- files -------------------------------------------------------------------------------

    def open(self) -> list[Step]:
        """Check and record the session in ``protocol.json``; the steps left to do.

        Raises
        ------
        StudyDirError
            If the directory holds a simulated study, or a real one of another design.
        """
        (self.study / "logs").mkdir(parents=True, exist_ok=True)
        remaining = remaining_steps(self.study, self.config)
        protocol = self._protocol()
        subject = protocol["subjects"][str(self.config.subject)]
        subject["sessions"].append({
            "started": _now_iso(),
            "input": self.input_name,
            "from": remaining[0].describe() if remaining else "finished",
        })  # fmt: skip
        write_protocol(self.study, protocol)
        return remaining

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

    # --- screens -----------------------------------------------------------------------------

    def run(self, display: Any) -> SessionResult:
        """Show the remaining steps on ``display`` (a :class:`vsrc.app.fly.Display`)."""
        from vsrc.app.fly import FlightScreen, MessageScreen, warm_up
        from vsrc.app.render import Renderer

        c = self.config
        remaining = self.open()
        done: list[str] = []
        per_block = len(c.worlds) * c.repetitions
        total = len(self.plan)

        def result(status: str, left: list[Step]) -> SessionResult:
            return SessionResult(status, done, [s.describe() for s in left], display.frames)

        def show(screen) -> bool:
            return display.run(screen) == "done"

        if not remaining:
            show(MessageScreen(f"Subject {c.subject}", ["This session is already complete."],
                               footer="Press the button to close"))  # fmt: skip
            return result("finished", [])
        for method in dict.fromkeys(("C", *c.methods)):
            warm_up(next(iter(self._worlds.values())), method, c.params)
        first = remaining[0]
        if len(remaining) == len(session_steps(c)):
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
            if step.kind == "practice":
                if not show(MessageScreen("Practice", [
                    "Fly the green robot with the stick to get used to it. Fly into the "
                    "filled red target and press the button, then on to the next.",
                    f"This practice flight lasts {c.practice_seconds:g} s and is not "
                    "recorded.",
                ], footer="Press the button to start")):  # fmt: skip
                    return result("stopped", left)
                world = self._practice_world
                self.flight = Flight(world, "C", c.params)
                screen = FlightScreen(
                    self.flight,
                    Renderer(display.size, world, c.params, display.text),
                    toggles=False,
                    title="Practice",
                    time_limit=c.practice_seconds,
                    finish_key=True,
                    hints="Enter: end the practice",
                )
                ok = show(screen)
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
                self.flight = Flight(world, spec.method, c.params)
                screen = FlightScreen(
                    self.flight,
                    Renderer(display.size, world, c.params, display.text),
                    toggles=False,
                    title=f"Trial {spec.trial} of {per_block}   {spec.label}",
                    max_time=c.max_time,
                    hints="",
                )
                ok = show(screen)
                trial = self.flight.result(spec.seed)
                self.flight = None
                if not ok:
                    return result("stopped", left)
                self.save_trial(spec, trial)
            elif step.kind == "tlx":
                form = TlxForm(f"Method {step.block}")
                if not show(form):
                    return result("stopped", left)
                self.save_tlx(step.block, form.result)
            elif step.kind == "ranking":
                if step.question == RANKING_QUESTIONS[0] and not show(MessageScreen(
                    "Almost done", ["Three last questions: order the methods you flew."],
                    footer="Press the button to go on",
                )):  # fmt: skip
                    return result("stopped", left)
                form = RankingForm(step.question, list(self.labels))
                if not show(form):
                    return result("stopped", left)
                self.save_ranking(step.question, {b + 1: r for b, r in form.result.items()})
            done.append(step.describe())
        self._update_subject(finished=_now_iso())
        show(MessageScreen("Thank you!", ["The session is complete."],
                           footer="Press the button to close"))  # fmt: skip
        return result("finished", [])


def _plain(step: Step) -> str:
    if step.kind == "trial":
        return f"trial {step.spec.trial} with {step.spec.label}"
    if step.kind == "tlx":
        return f"questions about Method {step.block}"
    if step.kind == "ranking":
        return "last questions"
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
) -> SessionResult:
    """Run (or resume) one subject's session in a window (``vsrc study run``).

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

    Returns
    -------
    SessionResult
    """
    from vsrc.app.fly import DEFAULT_SIZE, FRAME_DT, Display

    session = StudySession(study_dir, config, input_name=input_name)
    if session_hook is not None:
        session_hook(session)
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
    try:
        session.study.mkdir(parents=True, exist_ok=True)
        with study_lock(session.study):  # one session (or simulated run) at a time
            return session.run(display)
    finally:
        display.close()
