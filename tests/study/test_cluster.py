"""Studies on a Dask distributed cluster (``--scheduler``): a real ``LocalCluster`` of
worker processes on 127.0.0.1, byte-identical results, and a worker killed mid-run.

Every network step is on loopback and bounded in time; the cluster is closed by the
fixture.
"""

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
