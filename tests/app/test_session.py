"""A real study session: the flow, the files it writes, resume after a kill."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
pygame = pytest.importorskip("pygame")

from tests.app import SessionDriver, drive_session, full_config  # noqa: E402
from vsrc.app.session import (  # noqa: E402
    COMMENT_COLUMNS,
    DEMOGRAPHICS_COLUMNS,
    RANKING_COLUMNS,
    TLX_COLUMNS,
    SessionConfig,
    StudySession,
    read_comments,
    read_demographics,
    read_rankings,
    read_tlx,
    remaining_steps,
    session_steps,
)
from vsrc.engine.output import load_trial_log  # noqa: E402
from vsrc.study.protocol import subject_order  # noqa: E402
from vsrc.study.storage import TRIAL_COLUMNS, StudyDirError, read_trials  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SHORT = {"methods": ("R3", "C"), "worlds": ("hallway-1",), "repetitions": 1,
         "practice_seconds": 1.0}  # fmt: skip
METHOD_WORD = re.compile(r"\b(C|H|R1|R2|R3|R3-RL)\b")


def check_study_files(study: Path, config: SessionConfig) -> None:
    """Every file of a finished session, as `vsrc study analyze` will read it."""
    trials = read_trials(study)
    mine = trials[trials["subject"] == config.subject]
    assert list(pd.read_csv(study / "trials.csv").columns) == list(TRIAL_COLUMNS)
    plan = config.plan()
    assert [tuple(r) for r in mine[["block", "trial", "method", "world"]].to_numpy()] == [
        (s.block, s.trial, s.method, s.world) for s in plan
    ]
    assert mine["completed"].all()
    assert (mine["label"] == [f"Method {s.block}" for s in plan]).all()
    for rel in mine["log"]:
        log = load_trial_log(study / rel)
        assert len(log) > 100 and int(log["target"].iloc[-1]) == 3
    tlx = read_tlx(study)
    assert list(tlx.columns) == list(TLX_COLUMNS)
    tlx = tlx[tlx["subject"] == config.subject]
    order = subject_order(config.subject, config.methods)
    assert list(tlx["block"]) == [1, 2] and list(tlx["method"]) == order
    for row in tlx.itertuples():
        expected = SessionDriver.tlx_values(row.block)
        assert {k: getattr(row, k) for k in expected} == expected
    ranks = read_rankings(study)
    assert list(ranks.columns) == list(RANKING_COLUMNS)
    ranks = ranks[ranks["subject"] == config.subject]
    assert list(ranks["question"]) == ["favorite"] * 2 + ["complex"] * 2 + ["quick"] * 2
    # the driver puts "Method 2" first: the method flown second gets rank 1
    assert list(ranks["method"]) == [order[1], order[0]] * 3
    assert list(ranks["rank"]) == [1, 2] * 3
    protocol = json.loads((study / "protocol.json").read_text())
    assert protocol["kind"] == "real"
    s = str(config.subject)
    assert protocol["method_orders"][s] == order
    assert protocol["world_orders"][s] == [["hallway-1"], ["hallway-1"]]
    assert protocol["subjects"][s]["labels"] == {"Method 1": order[0], "Method 2": order[1]}
    assert protocol["subjects"][s]["practice"]["done"] is True
    assert protocol["subjects"][s]["finished"]
    assert remaining_steps(study, config) == []
    consent = protocol["subjects"][s]["consent"]
    if config.consent is None:
        assert consent["how"] == "outside the app"
    else:
        assert consent["how"] == "in the app" and consent["sha256"] == config.consent.sha256
        assert consent["accepted"] <= protocol["subjects"][s]["finished"]
    assert list(pd.read_csv(study / "demographics.csv").columns) == list(DEMOGRAPHICS_COLUMNS)
    demo = read_demographics(study)
    demo = demo[demo["subject"] == config.subject]
    expected = SessionDriver.demographic_answers(config.demographics)
    assert list(demo["item"]) == [item.id for item in config.demographics.items]
    assert {r.item: (r.answer, r.text) for r in demo.itertuples()} == expected
    assert protocol["subjects"][s]["demographics"]["sha256"] == config.demographics.sha256
    assert list(pd.read_csv(study / "comments.csv").columns) == list(COMMENT_COLUMNS)
    comments = read_comments(study)
    comments = comments[comments["subject"] == config.subject]
    blocks = [None if pd.isna(b) else int(b) for b in comments["block"]]
    assert blocks == [1, 2, None]  # one row each: no duplicates after a resume
    assert list(comments["method"]) == [*order, ""]
    assert list(comments["text"]) == [SessionDriver.comment(b) for b in blocks]
    for name in ("trials.csv", "tlx.csv", "rankings.csv", "demographics.csv", "comments.csv"):
        frame = pd.read_csv(study / name)
        assert not frame.duplicated().any(), name
    assert not list(study.glob("**/.*.tmp"))


def test_steps_of_a_session():
    config = SessionConfig(subject=2, **SHORT)
    kinds = [s.describe() for s in session_steps(config)]
    assert kinds == ["demographics", "practice", "trial 1 of block 1", "NASA-TLX of block 1",
                     "comment on block 1", "trial 1 of block 2", "NASA-TLX of block 2",
                     "comment on block 2", "ranking 'favorite'", "ranking 'complex'",
                     "ranking 'quick'", "final comment"]  # fmt: skip
    full = SessionConfig(subject=1)
    assert len([s for s in session_steps(full) if s.kind == "trial"]) == 40  # 5 x 4 x 2
    bare = SessionConfig(subject=2, **SHORT, demographics=None, comments=False)
    assert [s.kind for s in session_steps(bare)] == [
        "practice",
        "trial",
        "tlx",
        "trial",
        "tlx",
        "ranking",
        "ranking",
        "ranking",
    ]


def test_consent_comes_first_and_is_asked_once(tmp_path):
    config = full_config(tmp_path / "study")
    assert [s.kind for s in session_steps(config)][:3] == ["consent", "demographics", "practice"]
    assert remaining_steps(tmp_path / "study", config)[0].kind == "consent"
    assert not (tmp_path / "study").exists()  # reading what is left creates nothing
    session = StudySession(tmp_path / "study", config)
    left = session.open({"accepted": "2026-01-01T00:00:00+00:00", "sha256": "ab", "file": "c"})
    assert [s.kind for s in left][:2] == ["demographics", "practice"]  # consent aside
    assert remaining_steps(tmp_path / "study", config)[0].kind == "demographics"


def test_config_errors_name_the_field():
    with pytest.raises(ValueError, match="unknown method"):
        SessionConfig(subject=1, methods=("C", "X"))
    with pytest.raises(ValueError, match="subject numbers start at 1"):
        SessionConfig(subject=0)
    with pytest.raises(ValueError, match="practice_seconds"):
        SessionConfig(subject=1, practice_seconds=-1)


def test_a_full_short_session(tmp_path):
    """2 methods x 1 world x 1 repetition: practice, trials, TLX, rankings, all saved."""
    config = SessionConfig(subject=1, **SHORT)
    result, driver, display = drive_session(tmp_path, config)
    assert result.status == "finished" and result.remaining == []
    assert result.done == [s.describe() for s in session_steps(config)]
    check_study_files(tmp_path, config)
    # the subject never sees a method's name: only "Method 1", "Method 2"
    leaks = sorted(t for t in display.text.seen if METHOD_WORD.search(t))
    assert leaks == []
    assert "Trial 1 of 1 with Method 2" in display.text.seen
    kinds = [type(s).__name__ for s in driver.screens]
    assert kinds == ["MessageScreen", "DemographicsForm",  # welcome, about you
                     "MessageScreen", "FlightScreen",  # practice
                     "MessageScreen", "FlightScreen", "TlxForm", "CommentForm",  # block 1
                     "MessageScreen", "FlightScreen", "TlxForm", "CommentForm",  # block 2
                     "MessageScreen", "RankingForm", "RankingForm", "RankingForm",
                     "CommentForm", "MessageScreen"]  # fmt: skip


def test_subjects_share_one_directory(tmp_path):
    """A second subject's rows are added; the first subject's stay as they were."""
    c1 = SessionConfig(subject=1, **SHORT)
    drive_session(tmp_path, c1)
    before = {name: (tmp_path / name).read_text() for name in ("tlx.csv", "rankings.csv")}
    s2 = StudySession(tmp_path, SessionConfig(subject=2, **SHORT))
    s2.open()
    s2.save_tlx(1, dict.fromkeys(SessionDriver.tlx_values(1), 5))
    s2.save_ranking("favorite", {1: 1, 2: 2})
    tlx = read_tlx(tmp_path)
    assert list(tlx["subject"]) == [1, 1, 2]
    assert tlx.iloc[:2].to_csv(index=False) == before["tlx.csv"]
    ranks = read_rankings(tmp_path)
    assert list(ranks["subject"]) == [1] * 6 + [2] * 2
    protocol = json.loads((tmp_path / "protocol.json").read_text())
    assert sorted(protocol["subjects"]) == ["1", "2"]
    assert protocol["method_orders"]["2"] == subject_order(2, SHORT["methods"])
    assert sorted({t["subject"] for t in protocol["trials"]}) == [1, 2]
    # saving a form again replaces its rows
    s2.save_tlx(1, dict.fromkeys(SessionDriver.tlx_values(1), 10))
    tlx = read_tlx(tmp_path)
    assert list(tlx["subject"]) == [1, 1, 2] and tlx.iloc[2]["mental"] == 10
    check_study_files(tmp_path, c1)


def test_a_directory_of_another_design_is_refused(tmp_path):
    StudySession(tmp_path, SessionConfig(subject=1, **SHORT)).open()
    other = SessionConfig(subject=2, **{**SHORT, "worlds": ("hallway-2",)})
    with pytest.raises(StudyDirError, match="other worlds"):
        StudySession(tmp_path, other).open()
    sim = tmp_path / "sim"
    sim.mkdir()
    (sim / "protocol.json").write_text(json.dumps({"kind": "simulated", "config": {}}))
    with pytest.raises(StudyDirError, match="simulated study"):
        StudySession(sim, SessionConfig(subject=1, **SHORT)).open()


@pytest.mark.slow
def test_resume_after_a_kill(tmp_path):
    """Killed after the first trial is saved: the rerun goes on at the TLX of block 1."""
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy",
           "PYTHONPATH": os.pathsep.join((str(ROOT / "src"), str(ROOT)))}  # fmt: skip
    code = "import sys; from tests.app import killable_session; killable_session(sys.argv[1])"
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], cwd=ROOT,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not (tmp_path / "trials.csv").exists():
            if proc.poll() is not None:
                pytest.fail(f"the session ended early: {proc.stderr.read().decode()[-2000:]}")
            if time.monotonic() > deadline:
                pytest.fail("no trial was saved within 60 s")
            time.sleep(0.05)
        time.sleep(0.2)  # it is now blocked in its frame hook, mid-session
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    config = SessionConfig(subject=1, **SHORT)
    trials = read_trials(tmp_path)
    assert len(trials) == 1 and trials["block"].tolist() == [1]
    first_log = (tmp_path / trials["log"].iloc[0]).read_bytes()
    assert not (tmp_path / "tlx.csv").exists()
    assert not list(tmp_path.glob("**/.*.tmp"))  # no half-written file left behind
    todo = [s.describe() for s in remaining_steps(tmp_path, config)]
    assert todo[0] == "NASA-TLX of block 1" and "practice" not in todo

    result, driver, display = drive_session(tmp_path, config)
    assert result.status == "finished"
    assert result.done == todo  # nothing flown twice
    assert "Welcome back. The session goes on with the questions about Method 1." in (
        display.text.seen
    )
    assert (tmp_path / trials["log"].iloc[0]).read_bytes() == first_log
    check_study_files(tmp_path, config)
    sessions = json.loads((tmp_path / "protocol.json").read_text())["subjects"]["1"]["sessions"]
    assert [s["from"] for s in sessions] == ["demographics", "NASA-TLX of block 1"]


def test_quitting_mid_trial_loses_only_that_trial(tmp_path):
    """Q twice during the second trial: the rerun flies that trial again."""
    config = SessionConfig(subject=3, **SHORT)
    driver = SessionDriver()
    quit_posted = []

    def on_frame(display, screen):
        driver.on_frame(display, screen)
        flight = driver.session.flight
        if (flight is not None and flight.started and read_tlx(tmp_path).shape[0] == 1
                and not quit_posted):  # fmt: skip
            for _ in range(2):
                pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_q, mod=0))
            quit_posted.append(display.frames)

    from vsrc.app.inputs import ScriptedInput
    from vsrc.app.session import run_session

    result = run_session(tmp_path, config, ScriptedInput(driver.script), headless=True,
                         frame_dt=0.05, on_frame=on_frame, max_frames=5000,
                         session_hook=driver.hook)  # fmt: skip
    assert quit_posted and result.status == "stopped"
    assert result.remaining[0] == "trial 1 of block 2"
    assert len(read_trials(tmp_path)) == 1
    result, _, _ = drive_session(tmp_path, config)
    assert result.done[0] == "trial 1 of block 2"
    check_study_files(tmp_path, config)


def test_a_session_refuses_a_study_directory_another_run_holds(tmp_path):
    """A real session takes the study directory's lock, as a simulated run does: while
    another process holds it, the session stops at once with one line (issue 10)."""
    from vsrc.app.inputs import ScriptedInput
    from vsrc.app.session import SessionConfig, run_session
    from vsrc.study.storage import StudyDirError, study_lock

    config = SessionConfig(subject=1, methods=("C",), worlds=("hallway-1",), repetitions=1,
                           practice_seconds=0)  # fmt: skip
    with study_lock(tmp_path), pytest.raises(StudyDirError, match="another run holds"):
        run_session(tmp_path, config, ScriptedInput([]), headless=True, max_frames=5)
    assert not (tmp_path / "trials.csv").exists()


# --- consent, demographics, comments -------------------------------------------------------------


def _snapshot(root: Path) -> dict[str, bytes | None]:
    """Every file and directory under ``root``: its bytes (None for a directory)."""
    return {str(p.relative_to(root)): None if p.is_dir() else p.read_bytes()
            for p in sorted(root.rglob("*"))}  # fmt: skip


def test_a_refusal_records_nothing(tmp_path):
    """N on the consent screen: the session ends, and no file or directory is made —
    neither in a new study directory (not created) nor in one with another subject."""
    study = tmp_path / "new" / "study"
    config = full_config(study, consent=tmp_path / "consent.md")
    result, driver, display = drive_session(study, config, refuse=True)
    assert result.status == "refused" and result.done == []
    assert result.remaining[0] == "consent"
    assert not (tmp_path / "new").exists()
    assert [type(s).__name__ for s in driver.screens] == ["ConsentScreen", "MessageScreen"]
    assert "You have chosen not to take part. Nothing has been recorded." in display.text.seen

    shared = tmp_path / "shared"
    c1 = full_config(shared, subject=1)
    drive_session(shared, c1)
    before = _snapshot(shared)
    result, _, _ = drive_session(shared, full_config(shared, subject=2), refuse=True)
    assert result.status == "refused"
    assert _snapshot(shared) == before  # not a byte changed, nothing added
    check_study_files(shared, c1)


def test_quitting_on_the_consent_screen_records_nothing(tmp_path):
    study = tmp_path / "study"

    def quit_twice(display, screen):
        if display.frames == 3:
            for _ in range(2):
                pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE, mod=0))

    result, _, _ = drive_session(study, full_config(study), wait=50, also=quit_twice)
    assert result.status == "stopped" and result.remaining[0] == "consent"
    assert not study.exists()


def test_a_crash_mid_session_resumes_without_asking_again(tmp_path):
    """An exception on the block-2 comment (as a crash would): the rerun asks neither
    consent nor demographics again, goes on at that comment, and writes no row twice."""
    study = tmp_path / "study"
    config = full_config(study)

    class CrashError(RuntimeError):
        pass

    def crash(display, screen):
        if type(screen).__name__ == "CommentForm" and read_tlx(study).shape[0] == 2:
            raise CrashError("the power went")

    with pytest.raises(CrashError):
        drive_session(study, config, also=crash)
    todo = [s.describe() for s in remaining_steps(study, config)]
    assert todo[0] == "comment on block 2" and "consent" not in todo
    assert "demographics" not in todo
    first = {n: (study / n).read_bytes() for n in ("demographics.csv", "trials.csv")}
    result, driver, display = drive_session(study, config)
    assert result.status == "finished" and result.done == todo
    kinds = [type(s).__name__ for s in driver.screens]
    assert "ConsentScreen" not in kinds and "DemographicsForm" not in kinds
    assert "Welcome back. The session goes on with the comment on Method 2." in display.text.seen
    assert {n: (study / n).read_bytes() for n in first} == first
    check_study_files(study, config)
    sessions = json.loads((study / "protocol.json").read_text())["subjects"]["1"]["sessions"]
    assert [s["from"] for s in sessions] == ["consent", "comment on block 2"]


def test_typing_q_in_a_comment_does_not_quit(tmp_path):
    """Q is a letter in a text box: Q pressed on every comment form pauses nothing, the
    session goes on (Esc still pauses there)."""
    study = tmp_path / "study"
    config = SessionConfig(subject=1, **{**SHORT, "practice_seconds": 0}, demographics=None)
    pressed = []

    def q_in_comment(display, screen):
        if type(screen).__name__ == "CommentForm" and id(screen) not in pressed:
            pressed.append(id(screen))
            for _ in range(2):
                pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_q, mod=0))

    result, driver, _ = drive_session(study, config, also=q_in_comment)
    assert result.status == "finished" and len(pressed) == 3
    assert list(read_comments(study)["text"]) == [SessionDriver.comment(b) for b in (1, 2, None)]


@pytest.mark.slow
def test_a_full_session_resumes_after_a_kill(tmp_path):
    """Consent, demographics, comments: SIGKILL once the first comment is saved; the
    rerun (no consent, no demographics asked) completes the directory, no row twice."""
    study = tmp_path / "study"
    config = full_config(study)
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy",
           "PYTHONPATH": os.pathsep.join((str(ROOT / "src"), str(ROOT)))}  # fmt: skip
    code = ("import sys; from tests.app import killable_session; "
            "killable_session(sys.argv[1], full=True)")  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-c", code, str(study)], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not (study / "comments.csv").exists():
            if proc.poll() is not None:
                pytest.fail(f"the session ended early: {proc.stderr.read().decode()[-2000:]}")
            if time.monotonic() > deadline:
                pytest.fail("no comment was saved within 60 s")
            time.sleep(0.05)
        time.sleep(0.2)  # blocked in its frame hook, mid-session
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    todo = [s.describe() for s in remaining_steps(study, config)]
    assert todo[0] == "trial 1 of block 2"
    assert {"consent", "demographics", "practice", "comment on block 1"}.isdisjoint(todo)
    result, driver, display = drive_session(study, config)
    assert result.status == "finished" and result.done == todo
    kinds = [type(s).__name__ for s in driver.screens]
    assert "ConsentScreen" not in kinds and "DemographicsForm" not in kinds
    check_study_files(study, config)


# --- 3D sessions -----------------------------------------------------------------------------


def _gl() -> bool:
    from vsrc.app import fpv

    try:
        fpv.gl_context()
    except (ImportError, fpv.FpvError):
        return False
    return True


SHORT_3D = {"methods": ("R3", "C"), "worlds": ("window",), "repetitions": 1,
            "practice_seconds": 1.0, "demographics": None, "comments": False}  # fmt: skip


@pytest.mark.parametrize(
    "view", ["top", pytest.param("fpv", marks=pytest.mark.skipif(not _gl(), reason="OpenGL"))]
)
def test_a_3d_session_flies_flight3d_and_writes_3d_trials(tmp_path, view):
    """3D worlds: every flight a Flight3D in the study's view (the practice on
    hallway-1-3d); trials.csv has a row per trial (the contact time as t_collision), each
    log the 3D columns; no method's name is shown, no law's number (no HUD in a session)."""
    from vsrc.app.fly3d import Flight3DScreen
    from vsrc.engine.flight3d import LOG3_COLUMNS

    config = SessionConfig(subject=1, view=view, **SHORT_3D)
    assert (config.dims, config.view, config.practice_world) == (3, view, "hallway-1-3d")
    result, driver, display = drive_session(tmp_path, config)
    assert result.status == "finished", result
    kinds = [type(s).__name__ for s in driver.screens]
    assert kinds.count("Flight3DScreen") == 3 and "FlightScreen" not in kinds
    assert all(s.renderer.view == view for s in driver.screens if isinstance(s, Flight3DScreen))
    trials = read_trials(tmp_path)
    assert list(pd.read_csv(tmp_path / "trials.csv").columns) == list(TRIAL_COLUMNS)
    assert trials["completed"].all() and (trials["world"] == "window").all()
    assert sorted(trials["method"]) == ["C", "R3"]
    for row in trials.itertuples():
        log = pd.read_parquet(tmp_path / row.log)
        assert tuple(log.columns) == LOG3_COLUMNS and int(log["target"].iloc[-1]) == 2
        assert row.t_trial == pytest.approx(log["t"].iloc[-1])  # the 2D rule
        assert row.t_collision == pytest.approx((log["clearance"] < -1e-3).sum() * 0.01, abs=0.011)
    protocol = json.loads((tmp_path / "protocol.json").read_text())
    assert protocol["config"]["dims"] == 3 and protocol["config"]["view"] == view
    assert protocol["subjects"]["1"]["practice"]["world"] == "hallway-1-3d"
    assert sorted(t for t in display.text.seen if METHOD_WORD.search(t)) == []
    assert not [t for t in display.text.seen if t.startswith(("scale", "risk", "CMD"))]


def test_a_2d_sessions_design_is_unchanged():
    """A 2D study's design has no dims or view (its protocol.json as before)."""
    config = SessionConfig(subject=1, **SHORT)
    assert (config.dims, config.view) == (2, "top")
    assert set(config.design()) == {"methods", "worlds", "seed", "repetitions", "max_time",
                                    "params"}  # fmt: skip


def test_3d_config_errors_name_the_field():
    with pytest.raises(ValueError, match=r"worlds: mixes 2D worlds \(hallway-1\)"):
        SessionConfig(subject=1, worlds=("hallway-1", "window"))
    with pytest.raises(ValueError, match="view fpv needs 3D worlds"):
        SessionConfig(subject=1, worlds=("hallway-1",), view="fpv")
    with pytest.raises(ValueError, match="view must be top, fpv or split"):
        SessionConfig(subject=1, worlds=("window",), view="side")
    with pytest.raises(ValueError, match="practice_world: a 3D study needs a 3D practice"):
        SessionConfig(subject=1, worlds=("window",), practice_world="hallway-2")
    with pytest.raises(ValueError, match="render_scale"):
        SessionConfig(subject=1, worlds=("window",), render_scale=0)
