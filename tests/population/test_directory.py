"""The calibration directory (vsrc.population.directory): one run at a time, a lock left
by a dead run taken over, and a damaged journal named by file and line (issue 26)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from vsrc.population.calibrate import calibrate
from vsrc.population.directory import (
    CalibrationLockError,
    calibration_lock,
    open_journal,
)
from vsrc.study.simulate import StudyConfig

TINY = StudyConfig(subjects=3, worlds=("hallway-1",), repetitions=1, max_time=60.0)

_HOLD = """
import sys
from vsrc.population.directory import calibration_lock
with calibration_lock(sys.argv[1]):
    print("held", flush=True)
    sys.stdin.read()  # until the test closes it (or kills this process)
"""


def _environment() -> dict[str, str]:
    src = str(Path(__file__).resolve().parents[2] / "src")
    return {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}


def _holder(out: Path) -> subprocess.Popen:
    """Another process holding the calibration lock of ``out`` (it says "held" once)."""
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, str(out)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env=_environment())  # fmt: skip
    assert holder.stdout is not None and holder.stdout.readline() == "held\n"
    return holder


def _release(holder: subprocess.Popen) -> None:
    if holder.poll() is None:
        holder.communicate(timeout=60)  # closes its stdin: it releases and ends


def test_a_second_run_is_one_line_naming_the_pid_that_holds_the_directory(tmp_path):
    """There was no lock: a second run on the directory interleaved its candidates with
    the first's in one journal and overwrote its results."""
    from click.testing import CliRunner

    from vsrc.cli import main

    out = tmp_path / "cal"
    holder = _holder(out)
    try:
        with pytest.raises(CalibrationLockError) as info:
            calibrate(out, budget=1, seeds=1, config=TINY, progress=False)
        assert str(info.value) == (
            f"{out} is being calibrated by pid {holder.pid}; wait for it to end or stop it"
        )
        result = CliRunner().invoke(main, ["study", "calibrate", "--out", str(out), "--budget",
                                           "1", "--validate", "0", "--no-progress"])  # fmt: skip
        assert result.exit_code == 1
        assert result.output == f"Error: {info.value}\n"
        assert sorted(p.name for p in out.iterdir()) == [".lock"]  # nothing else written
    finally:
        _release(holder)
    with calibration_lock(out):  # released when its holder ended
        pass


def test_a_lock_left_by_a_killed_run_is_taken_over_and_said(tmp_path, capsys):
    out = tmp_path / "cal"
    holder = _holder(out)
    holder.send_signal(signal.SIGKILL)
    holder.wait(timeout=60)
    with calibration_lock(out):
        assert (out / ".lock").read_text() == f"{os.getpid()}\n"
    assert capsys.readouterr().err == (
        f"note: {out}: took over the lock of pid {holder.pid}, which ended without releasing "
        "it (killed?)\n"
    )
    assert (out / ".lock").read_text() == ""  # released cleanly
    with calibration_lock(out):
        pass
    assert capsys.readouterr().err == ""  # nothing to take over after a clean release


def test_the_lock_is_taken_again_by_its_own_process_but_not_by_another(tmp_path):
    out = tmp_path / "cal"
    with calibration_lock(out), calibration_lock(out):  # the command, then a stage
        probe = subprocess.run(
            [sys.executable, "-c", "import sys\nfrom vsrc.population.directory import "
             "calibration_lock\ntry:\n    with calibration_lock(sys.argv[1]): pass\n"
             "except RuntimeError as e:\n    print(e)", str(out)],
            capture_output=True, text=True, timeout=60, env=_environment(),
        )  # fmt: skip
        assert probe.stdout == f"{out} is being calibrated by pid {os.getpid()}; wait for it " \
            "to end or stop it\n"  # fmt: skip
        assert (out / ".lock").read_text() == f"{os.getpid()}\n"  # the inner end kept it


def _journal(out: Path, candidates: int = 2) -> list[str]:
    """A journal of the calibration's Optuna study with ``candidates`` told trials; its
    lines."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out.mkdir(parents=True, exist_ok=True)
    storage = JournalStorage(JournalFileBackend(str(out / "journal.log")))
    study = optuna.create_study(study_name="vsrc-population", storage=storage)
    for _ in range(candidates):
        trial = study.ask()
        trial.suggest_float("x", 0.0, 1.0)
        study.tell(trial, 1.0)
    return (out / "journal.log").read_text().splitlines(keepends=True)


@pytest.mark.parametrize(
    ("bad", "why"),
    [
        ("garbage\n", "not JSON (Expecting value)"),
        ("\n", "not JSON (Expecting value)"),
        ("[1]\n", "not a journal record (a JSON object with an integer op_code)"),
        ('{"op_code": "5"}\n', "not a journal record (a JSON object with an integer op_code)"),
    ],
)
def test_a_bad_journal_line_names_the_file_and_the_line(tmp_path, bad, why):
    """Optuna's error named neither ("Expecting value: line 1 column 1 (char 0)")."""
    out = tmp_path / "cal"
    lines = _journal(out)
    (out / "journal.log").write_text("".join(lines[:3]) + bad + "".join(lines[3:]))
    with pytest.raises(ValueError) as info:
        calibrate(out, budget=1, seeds=1, config=TINY, progress=False)
    assert str(info.value) == (
        f"{out / 'journal.log'}: line 4: {why}; the journal is damaged: restore it, or move it "
        "away to start afresh"
    )


def test_a_bad_last_line_is_named_too(tmp_path):
    """Optuna skips a bad last line on reading, then appends after it: the journal
    would no longer load once the run had gone on."""
    out = tmp_path / "cal"
    lines = _journal(out)
    (out / "journal.log").write_text("".join(lines) + "garbage\n")
    with pytest.raises(ValueError, match=f"line {len(lines) + 1}: not JSON"):
        open_journal(out)


def test_a_record_optuna_cannot_replay_names_its_line(tmp_path):
    out = tmp_path / "cal"
    lines = _journal(out)
    record = json.dumps({"op_code": 5, "worker_id": "x"}) + "\n"  # a trial's value, no trial
    (out / "journal.log").write_text("".join(lines[:3]) + record + "".join(lines[3:]))
    with pytest.raises(ValueError) as info:
        calibrate(out, budget=1, seeds=1, config=TINY, progress=False)
    assert str(info.value) == (
        f"{out / 'journal.log'}: line 4: a record Optuna cannot replay (KeyError: 'trial_id'); "
        "the journal is damaged: restore it, or move it away to start afresh"
    )


def test_a_record_cut_short_at_the_end_is_dropped_and_said(tmp_path, capsys):
    """A kill while Optuna appended leaves a last line without its newline; Optuna
    ignores it on reading but appends its next record to it, after which the journal
    no longer loads. It is dropped first."""
    import optuna
    from optuna.storages import JournalStorage

    out = tmp_path / "cal"
    lines = _journal(out)
    (out / "journal.log").write_text("".join(lines) + '{"op_code": 5, "wor')
    backend = open_journal(out)
    assert capsys.readouterr().err == (
        f"note: {out / 'journal.log'}: dropped line {len(lines) + 1}, a record cut short (a "
        "run killed while writing it)\n"
    )
    assert (out / "journal.log").read_text() == "".join(lines)
    study = optuna.load_study(study_name="vsrc-population", storage=JournalStorage(backend))
    study.tell(study.ask(), 0.5)  # appends
    again = optuna.load_study(
        study_name="vsrc-population", storage=JournalStorage(open_journal(out))
    )
    assert len(again.trials) == 3


def test_an_empty_journal_alone_starts_afresh_and_says_so(tmp_path, capsys):
    """A run killed as it began leaves an empty journal and nothing else: nothing is
    lost by starting again (Optuna did so silently)."""
    out = tmp_path / "cal"
    out.mkdir()
    (out / "journal.log").write_bytes(b"")
    open_journal(out)
    assert capsys.readouterr().err == (
        f"note: {out / 'journal.log'} is empty (no candidate recorded: a run stopped as it "
        "began); starting afresh\n"
    )


@pytest.mark.parametrize("journal", [b"", None], ids=["empty", "missing"])
def test_a_lost_journal_beside_a_calibration_is_refused(tmp_path, journal):
    """Starting afresh would overwrite calibration.json with a new calibration's first
    candidates: refused, in one line."""
    out = tmp_path / "cal"
    out.mkdir()
    (out / "calibration.json").write_text("{}")
    if journal is not None:
        (out / "journal.log").write_bytes(journal)
    with pytest.raises(ValueError) as info:
        calibrate(out, budget=1, seeds=1, config=TINY, progress=False)
    state = "empty" if journal is not None else "missing"
    assert str(info.value) == (
        f"{out / 'journal.log'}: {state}, but {out / 'calibration.json'} holds a calibration: "
        "the record of its candidates is lost; restore journal.log, or move both away to "
        "start afresh"
    )
    assert (out / "calibration.json").read_text() == "{}"
