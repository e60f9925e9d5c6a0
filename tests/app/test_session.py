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

from tests.app import SessionDriver, drive_session  # noqa: E402
from vsrc.app.session import (  # noqa: E402
    RANKING_COLUMNS,
    TLX_COLUMNS,
    SessionConfig,
    StudySession,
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


def test_steps_of_a_session():
    config = SessionConfig(subject=2, **SHORT)
    kinds = [s.describe() for s in session_steps(config)]
    assert kinds == ["practice", "trial 1 of block 1", "NASA-TLX of block 1",
                     "trial 1 of block 2", "NASA-TLX of block 2", "ranking 'favorite'",
                     "ranking 'complex'", "ranking 'quick'"]  # fmt: skip
    full = SessionConfig(subject=1)
    assert len([s for s in session_steps(full) if s.kind == "trial"]) == 40  # 5 x 4 x 2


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
    assert kinds == ["MessageScreen", "MessageScreen", "FlightScreen",  # welcome, practice
                     "MessageScreen", "FlightScreen", "TlxForm",  # block 1
                     "MessageScreen", "FlightScreen", "TlxForm",  # block 2
                     "MessageScreen", "RankingForm", "RankingForm", "RankingForm",
                     "MessageScreen"]  # fmt: skip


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
           "PYTHONPATH": str(ROOT)}  # fmt: skip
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
    assert [s["from"] for s in sessions] == ["practice", "NASA-TLX of block 1"]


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
