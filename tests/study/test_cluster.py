"""Studies on a Dask distributed cluster (``--scheduler``): a real ``LocalCluster`` of
worker processes on 127.0.0.1, byte-identical results, and a worker killed mid-run.

Every network step is on loopback and bounded in time; the cluster is closed by the
fixture.
"""

import math
import os
import signal
import threading
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")

from vsrc.study.executors import ExecutionError, map_unordered  # noqa: E402
from vsrc.study.simulate import StudyConfig, simulate_study  # noqa: E402
from vsrc.study.storage import StudyDirError  # noqa: E402

CONFIG = StudyConfig(
    subjects=2, seed=4, methods=("C", "R3"), worlds=("hallway-1", "hallway-2"), max_time=60.0
)  # fmt: skip  (2 subjects × 2 methods × 2 worlds × 2 = 16)


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        worker_dashboard_address=None,
    ) as local:
        yield local


def files(study: Path) -> dict[str, bytes]:
    out = {"trials.csv": (study / "trials.csv").read_bytes()}
    for path in sorted((study / "logs").glob("*")):
        out[f"logs/{path.name}"] = path.read_bytes()
    return out


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    d = tmp_path_factory.mktemp("serial")
    simulate_study(d, CONFIG, jobs=1, progress=False)
    return files(d)


@pytest.mark.slow
def test_cluster_results_are_byte_identical_to_one_job(cluster, serial, tmp_path):
    summary = simulate_study(tmp_path / "s", CONFIG, scheduler=cluster.scheduler_address,
                             progress=False)  # fmt: skip
    assert summary.n_run == 16 and summary.n_completed == 16
    assert files(tmp_path / "s") == serial


def _worker_pids(address: str) -> list[int]:
    with distributed.Client(address, timeout=20) as client:
        return list(client.run(os.getpid).values())


def test_a_worker_killed_mid_run_costs_only_its_trials(cluster, serial, tmp_path):
    """SIGKILL one worker process once a few trials are saved: the scheduler reruns its
    in-flight trials elsewhere (the nanny restarts the worker) and the study completes,
    byte-identical."""
    study = tmp_path / "s"
    victim = _worker_pids(cluster.scheduler_address)[0]
    killed = threading.Event()

    def kill_when_running():
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not killed.is_set():
            if len(list((study / "logs").glob("*.json"))) >= 3:
                os.kill(victim, signal.SIGKILL)
                killed.set()
                return
            time.sleep(0.005)

    killer = threading.Thread(target=kill_when_running, daemon=True)
    killer.start()
    summary = simulate_study(study, CONFIG, scheduler=cluster.scheduler_address, progress=False)
    killer.join(timeout=5)
    assert killed.is_set(), "the worker was not killed mid-run"
    assert summary.n_completed == 16
    assert files(study) == serial


def test_a_client_killed_mid_run_resumes(cluster, serial, tmp_path):
    """The client's own crash: a run stopped after some trials resumes and completes."""
    study = tmp_path / "s"
    simulate_study(study, CONFIG, scheduler=cluster.scheduler_address, progress=False)
    for path in sorted((study / "logs").glob("s02-*")):
        path.unlink()  # as if the client had died before these trials came back
    (study / "trials.csv").unlink()
    summary = simulate_study(study, CONFIG, scheduler=cluster.scheduler_address, progress=False)
    assert summary.n_run == 8  # subject 2's trials, and only them
    assert files(study) == serial


@pytest.mark.slow
def test_an_unreachable_scheduler_is_one_line(tmp_path, monkeypatch):
    import vsrc.study.executors as executors

    monkeypatch.setattr(executors, "CONNECT_TIMEOUT", 1.0)
    with pytest.raises(StudyDirError, match="cannot reach the Dask scheduler") as info:
        simulate_study(tmp_path / "s", CONFIG, scheduler="tcp://127.0.0.1:9", progress=False)
    assert "\n" not in str(info.value)
    assert not (tmp_path / "s").exists()  # refused before anything was written


def _fails_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three is bad")
    return x * x


def test_map_unordered_on_a_cluster_names_the_failed_item(cluster):
    got = {}
    with pytest.raises(ExecutionError, match="item 3: failed: ValueError: three is bad"):
        for x, y in map_unordered(_fails_on_three, range(6), scheduler=cluster.scheduler_address,
                                  describe=lambda x: f"item {x}", retries=0):  # fmt: skip
            got[x] = y
    assert all(got[x] == x * x for x in got)


@pytest.mark.slow
def test_the_calibration_runs_its_candidates_on_a_cluster(cluster):
    """`vsrc study calibrate --scheduler`: a candidate's studies flown on the cluster
    give the same findings as in this process."""
    from vsrc.pilots.population import load_population
    from vsrc.population.calibrate import simulate_trials

    paper = load_population("paper")
    here = simulate_trials(paper, [7, 8], jobs=1, config=CONFIG)
    there = simulate_trials(paper, [7, 8], scheduler=cluster.scheduler_address, config=CONFIG)
    for a, b in zip(here, there, strict=True):
        assert a.reset_index(drop=True).equals(b.reset_index(drop=True))


# --- a cluster that cannot do the work: one line, never a wait without end (issue 26) -----

IN_PROCESS = dict(processes=False, protocol="tcp", host="127.0.0.1", threads_per_worker=1,
                  dashboard_address="127.0.0.1:0", worker_dashboard_address=None)  # fmt: skip


def _slow_square(x: int) -> int:
    time.sleep(0.2)
    return x * x


def test_a_scheduler_without_workers_stops_after_the_worker_timeout(capfd):
    """No worker ever joins: the run stops once worker_timeout has passed (it waited
    without end), in one line, and distributed's log stays out of stderr."""
    with distributed.LocalCluster(n_workers=0, **IN_PROCESS) as local:
        capfd.readouterr()
        with pytest.raises(ExecutionError) as info:
            list(map_unordered(_slow_square, range(3), scheduler=local.scheduler_address,
                               worker_timeout=0.5))  # fmt: skip
    assert str(info.value) == (
        f"the Dask scheduler at {local.scheduler_address!r} has had no worker for 0.5 s "
        f"(start workers: dask worker {local.scheduler_address}; or give them longer: "
        "--worker-timeout)"
    )
    assert "distributed" not in capfd.readouterr().err


def test_the_last_worker_leaving_mid_run_stops_after_the_worker_timeout():
    with distributed.LocalCluster(n_workers=1, **IN_PROCESS) as local:
        got = []
        with pytest.raises(ExecutionError, match="has had no worker for 0.5 s"):
            for x, y in map_unordered(_slow_square, range(8), scheduler=local.scheduler_address,
                                      worker_timeout=0.5):  # fmt: skip
                got.append((x, y))
                if len(got) == 1:
                    local.scale(0)  # the only worker leaves
    assert got and all(y == x * x for x, y in got)


def test_a_scheduler_that_dies_mid_run_is_one_line_not_a_silent_success(capfd):
    """distributed cancels every item when the link to the scheduler breaks: that was
    taken for the end of the run (a study reported its trials run and saved none);
    it is one line, without distributed's tracebacks on stderr."""
    local = distributed.LocalCluster(n_workers=1, **IN_PROCESS)
    got = []
    capfd.readouterr()
    with pytest.raises(ExecutionError) as info:
        for x, _y in map_unordered(_slow_square, range(8), scheduler=local.scheduler_address,
                                   worker_timeout=30.0):  # fmt: skip
            got.append(x)
            if len(got) == 1:
                threading.Thread(target=local.close, daemon=True).start()
    assert str(info.value) == (
        f"lost the connection to the Dask scheduler at {local.scheduler_address!r} (it "
        "stopped, or the network failed): the items not finished did not run"
    )
    assert len(got) < 8
    err = capfd.readouterr().err
    assert "Traceback" not in err and "distributed" not in err


def test_a_bad_worker_timeout_is_refused():
    for bad in (0, -1.0, math.nan, math.inf, True, "60"):
        with pytest.raises(ValueError, match="worker timeout must be a finite number > 0"):
            list(map_unordered(_slow_square, [1], scheduler="tcp://127.0.0.1:9",
                               worker_timeout=bad))  # fmt: skip


def test_the_study_commands_take_worker_timeout_with_scheduler_only(tmp_path):
    from click.testing import CliRunner

    from vsrc.cli import main

    with distributed.LocalCluster(n_workers=0, **IN_PROCESS) as local:
        result = CliRunner().invoke(main, [
            "study", "simulate", "--subjects", "1", "--methods", "C", "--worlds", "hallway-1",
            "--scheduler", local.scheduler_address, "--worker-timeout", "0.5", "--no-progress",
            "--out", str(tmp_path / "s"),
        ])  # fmt: skip
    assert result.exit_code == 1, result.output
    assert result.output.splitlines() == [
        f"Error: the Dask scheduler at {local.scheduler_address!r} has had no worker for "
        f"0.5 s (start workers: dask worker {local.scheduler_address}; or give them longer: "
        "--worker-timeout)"
    ]
    for command in (["study", "simulate"], ["study", "calibrate"]):
        for args, why in ((["--worker-timeout", "5"], "give it with --scheduler"),
                          (["--worker-timeout", "0", "--scheduler", "tcp://127.0.0.1:9"],
                           "0.0 is not in the range"),
                          (["--worker-timeout", "nan", "--scheduler", "tcp://127.0.0.1:9"],
                           "not a finite number")):  # fmt: skip
            result = CliRunner().invoke(main, [*command, *args, "--out", str(tmp_path / "x")])
            assert result.exit_code == 2 and why in result.output, (command, args, result.output)
    assert not (tmp_path / "x").exists()


_ADDRESSES = """
import socket, sys, threading

_lookup = socket.getaddrinfo


def getaddrinfo(host, *args, **kwargs):  # a DNS server that never answers, for *.invalid
    if isinstance(host, str) and host.endswith(".invalid"):
        threading.Event().wait(600)
    return _lookup(host, *args, **kwargs)


socket.getaddrinfo = getaddrinfo
import click

import vsrc.study.executors as executors
from vsrc.cli import main

executors.CONNECT_TIMEOUT = 2.0
for address in sys.argv[2:]:
    try:
        main(["study", "simulate", "--subjects", "1", "--methods", "C", "--worlds", "hallway-1",
              "--no-progress", "--scheduler", address, "--out", sys.argv[1]],
             standalone_mode=False)
    except click.ClickException as exc:
        print(exc.format_message(), flush=True)
"""


def _environment() -> dict[str, str]:
    src = str(Path(__file__).resolve().parents[2] / "src")
    return {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}


@pytest.mark.slow
def test_malformed_and_unreachable_addresses_are_one_line_each_and_nothing_at_exit(tmp_path):
    """A malformed address, a refused port, a listener that never answers (any TCP
    server but Dask), a name whose lookup never ends: one line each, then the process
    exits at once, with nothing on stderr (it hung for minutes on the listener, and at
    exit on the lookup; "Exception ignored" was reported after such runs)."""
    import socket
    import subprocess
    import sys

    silent = socket.create_server(("127.0.0.1", 0))  # accepts, says nothing
    refused = socket.create_server(("127.0.0.1", 0))
    closed_port = refused.getsockname()[1]
    refused.close()
    silent_port = silent.getsockname()[1]
    addresses = ["foo", "tcp://127.0.0.1:abc", "inproc://x", f"tcp://127.0.0.1:{closed_port}",
                 f"tcp://127.0.0.1:{silent_port}", "tcp://scheduler.invalid:8786"]  # fmt: skip
    command = [sys.executable, "-c", _ADDRESSES, str(tmp_path / "s"), *addresses]
    try:
        run = subprocess.run(command, capture_output=True, text=True, timeout=120,
                             env=_environment())  # fmt: skip
    finally:
        silent.close()
    lines = run.stdout.splitlines()
    assert run.returncode == 0 and run.stderr == "", run.stderr[-3000:]
    assert len(lines) == len(addresses), lines
    for address, line in zip(addresses, lines, strict=True):
        assert line.startswith(f"cannot reach the Dask scheduler at {address!r}: "), line
    assert "not an address Dask can use" in lines[0]
    assert "no answer as a Dask scheduler within 2 s" in lines[4]
    assert not (tmp_path / "s").exists()


def test_a_malformed_address_exits_1_with_one_line_on_stderr(tmp_path):
    import subprocess
    import sys

    run = subprocess.run(
        [sys.executable, "-c", "from vsrc.cli.main import run; run()", "study", "simulate",
         "--scheduler", "tcp://127.0.0.1:abc", "--out", str(tmp_path / "s")],
        capture_output=True, text=True, timeout=120, env=_environment(),
    )  # fmt: skip
    assert run.returncode == 1 and run.stdout == ""
    assert run.stderr.splitlines() == [
        "Error: cannot reach the Dask scheduler at 'tcp://127.0.0.1:abc': not an address Dask "
        "can use: ValueError: invalid literal for int() with base 10: 'abc'"
    ]


@pytest.mark.slow
def test_a_scheduler_killed_mid_study_is_one_line_and_the_study_resumes(tmp_path):
    """`dask scheduler` and one `dask worker` as processes; SIGKILL the scheduler once
    the study has saved a trial: exit 1 and one line (was exit 0, "600 trials … run
    now" with none saved, after 35 lines of distributed's tracebacks)."""
    import json
    import subprocess
    import sys

    env = _environment()
    file = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m"]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    scheduler = subprocess.Popen([*dask, "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--no-dashboard", "--scheduler-file", str(file)],
                                 **quiet)  # fmt: skip
    worker = None
    try:
        deadline = time.monotonic() + 60.0
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.2)  # the file complete
        address = json.loads(file.read_text())["address"]
        worker = subprocess.Popen([*dask, "distributed.cli.dask_worker", address, "--nthreads", "1",
                                   "--no-nanny", "--no-dashboard"], **quiet)  # fmt: skip
        study = tmp_path / "s"
        run = subprocess.Popen(
            [sys.executable, "-c", "from vsrc.cli.main import run; run()", "study", "simulate",
             "--subjects", "15", "--scheduler", address, "--worker-timeout", "30",
             "--no-progress", "--out", str(study)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        )  # fmt: skip
        killed = False
        deadline = time.monotonic() + 300.0  # the first subject's session, on a busy machine
        while not killed and run.poll() is None and time.monotonic() < deadline:
            if (study / "logs").is_dir() and any((study / "logs").glob("*.json")):
                scheduler.kill()
                killed = True
            time.sleep(0.01)
        out, err = run.communicate(timeout=300)
    finally:
        for process in (scheduler, worker):
            if process is not None and process.poll() is None:
                process.kill()
                process.wait(timeout=30)
    assert killed, "the scheduler was not killed mid-run"
    assert run.returncode == 1, (out, err[-3000:])
    assert err.splitlines() == [
        f"Error: lost the connection to the Dask scheduler at {address!r} (it stopped, or the "
        "network failed): the items not finished did not run"
    ], err[-3000:]
    saved = len(list((study / "logs").glob("*.json")))
    summary = simulate_study(study, StudyConfig(subjects=15), jobs=1, progress=False)
    assert summary.n_run == summary.n_trials - saved  # what was saved is kept
