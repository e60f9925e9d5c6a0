"""vsrc.analysis.comparison: the comparison metrics on hand-worked logs, and in analyze."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vsrc.analysis.comparison import COMPARISON_METRICS, comparison_metrics, comparison_stats

DT = 0.01


def _log(n=100, stick=(0.5, 0.0), cmd=None, v=(1.0, 0.0), clearance=None):
    sx = np.broadcast_to(np.asarray(stick[0], float), (n,)).copy()
    sy = np.broadcast_to(np.asarray(stick[1], float), (n,)).copy()
    if cmd is None:
        cmd = (5.0 * sx, 5.0 * sy)
    cx = np.broadcast_to(np.asarray(cmd[0], float), (n,)).copy()
    cy = np.broadcast_to(np.asarray(cmd[1], float), (n,)).copy()
    return pd.DataFrame({
        "t": np.arange(n) * DT,
        "vx": np.broadcast_to(np.asarray(v[0], float), (n,)).copy(),
        "vy": np.broadcast_to(np.asarray(v[1], float), (n,)).copy(),
        "stick_x": sx, "stick_y": sy, "cmd_x": cx, "cmd_y": cy,
        "clearance": np.linspace(0.5, 0.2, n) if clearance is None else clearance,
    })  # fmt: skip


def test_command_equal_to_the_intent_has_fidelity_0_and_no_jerk():
    m = comparison_metrics(_log(stick=(0.6, -0.3)))
    assert m["intent_fidelity"] == pytest.approx(0.0, abs=1e-15)
    assert m["jerk_rms"] == pytest.approx(0.0, abs=1e-9)
    assert m["time_blocked"] == 0.0
    assert m["min_clearance"] == pytest.approx(0.2)
    assert set(m) == set(COMPARISON_METRICS)


def test_zero_command_gives_fidelity_1_half_command_one_half():
    assert comparison_metrics(_log(cmd=(0.0, 0.0)))["intent_fidelity"] == pytest.approx(1.0)
    half = _log(stick=(0.8, 0.6))
    half["cmd_x"] *= 0.5
    half["cmd_y"] *= 0.5
    assert comparison_metrics(half)["intent_fidelity"] == pytest.approx(0.5)
    # Opposed to the intent: |−V_H − V_H| / |V_H| = 2.
    assert comparison_metrics(_log(cmd=(-2.5, 0.0)))["intent_fidelity"] == pytest.approx(2.0)


def test_fidelity_counts_deflected_ticks_only_and_uses_S_c():
    log = _log(n=10, stick=(0.5, 0.0), cmd=(0.0, 0.0))
    log.loc[:4, ["stick_x", "cmd_x"]] = [0.04, 3.0]  # below 0.05: not counted
    assert comparison_metrics(log)["intent_fidelity"] == pytest.approx(1.0)
    log = _log(n=10, stick=(0.5, 0.0), cmd=(2.5, 0.0))
    assert comparison_metrics(log, S_c=2.5)["intent_fidelity"] == pytest.approx(1.0)
    idle = _log(n=10, stick=(0.0, 0.0), cmd=(1.0, 0.0))
    assert np.isnan(comparison_metrics(idle)["intent_fidelity"])


def test_a_blocked_stick_for_50_ticks_is_half_a_second():
    log = _log(n=120, stick=(0.9, 0.0), cmd=(0.0, 0.0), v=(0.0, 0.0))
    log.loc[50:, "vx"] = 1.0  # moving: not blocked
    log.loc[100:, ["stick_x", "vx"]] = [0.2, 0.0]  # slow but stick below 0.3: not blocked
    assert comparison_metrics(log)["time_blocked"] == pytest.approx(0.5)
    log.loc[:49, "vy"] = 0.049  # still below 0.05 m/s
    assert comparison_metrics(log)["time_blocked"] == pytest.approx(0.5)


def test_jerk_of_linear_and_quadratic_commands():
    n = 200
    t = np.arange(n) * DT
    linear = _log(n=n, cmd=(1.0 + 3.0 * t, -2.0 * t))
    assert comparison_metrics(linear)["jerk_rms"] == pytest.approx(0.0, abs=1e-6)
    quad = _log(n=n, cmd=(4.0 * t**2, 0.0 * t))  # d²V/dt² = 8 m/s³ everywhere
    assert comparison_metrics(quad)["jerk_rms"] == pytest.approx(8.0)
    step = _log(n=n, cmd=(np.where(np.arange(n) < 100, 0.0, 1.0), 0.0 * t))
    # Two second differences of ±1 m/s / dt² among n − 2 = 198.
    assert comparison_metrics(step)["jerk_rms"] == pytest.approx(np.sqrt(2 / 198) / DT**2)
    assert np.isnan(comparison_metrics(_log(n=2))["jerk_rms"])


def test_empty_log_gives_nan_and_zero_blocked():
    m = comparison_metrics(_log(n=0))
    assert np.isnan(m["min_clearance"]) and np.isnan(m["intent_fidelity"])
    assert np.isnan(m["jerk_rms"]) and m["time_blocked"] == 0.0


def test_comparison_stats_per_method_and_world():
    rows = []
    for s in (1, 2, 3):
        for w in ("a", "b"):
            rows.append((s, "R3", w, True, 0.1 * s, 0.5, 0.0, 100.0))
            rows.append((s, "CBF", w, False, 0.05, 0.1 * s + (w == "b"), 1.0, 50.0 + s))
    frame = pd.DataFrame(rows, columns=["subject", "method", "world", "completed",
                                        *COMPARISON_METRICS])  # fmt: skip
    metrics, by_world = comparison_stats(frame, ["R3", "CBF", "SERVO"])
    f = metrics["intent_fidelity"]
    assert f["means"]["R3"] == pytest.approx(0.5)
    assert f["means"]["CBF"] == pytest.approx(0.2 + 0.5)  # every trial, completed or not
    assert f["n"] == {"R3": 3, "CBF": 3, "SERVO": 0}
    assert f["completed_only"] is False and "anova" in f and len(f["tukey"]) == 1
    assert by_world["b"]["CBF"]["intent_fidelity"] == pytest.approx(1.2)
    assert list(by_world["a"]) == ["R3", "CBF"]


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    """3 subjects, R3 and SERVO, the doorway world once per block: ~2 s of simulation."""
    from vsrc.study.simulate import StudyConfig, simulate_study

    doorway = Path(__file__).resolve().parents[2] / "src/vsrc/sim/worlds/baselines/doorway.toml"
    d = tmp_path_factory.mktemp("cmp") / "study"
    config = StudyConfig(subjects=3, seed=0, methods=("R3", "SERVO"), worlds=(str(doorway),),
                         repetitions=1, max_time=30.0)  # fmt: skip
    simulate_study(d, config, jobs=1, progress=False)
    return d


@pytest.mark.slow
def test_analyze_writes_the_comparison_metrics(tiny_study, tmp_path):
    from vsrc.analysis.report import analyze

    doc = analyze(tiny_study, tmp_path / "report")
    stats = json.loads((tmp_path / "report" / "stats.json").read_text())
    for key in ("t_trial", "d_total", "t_collision", "d_overshoot", *COMPARISON_METRICS):
        assert key in stats["metrics"]
    for metric in COMPARISON_METRICS:
        entry = stats["metrics"][metric]
        assert set(entry["means"]) == {"R3", "SERVO"} and entry["n"]["SERVO"] == 3
        assert "anova" in entry and len(entry["tukey"]) == 1
    world = next(iter(stats["comparison_by_world"]))
    assert world == "doorway"  # the world's name, not its path (trials.csv says the same)
    assert set(stats["comparison_by_world"][world]) == {"R3", "SERVO"}
    assert doc["metrics"]["min_clearance"]["means"]["R3"] >= -0.001


def test_analyze_without_logs_notes_the_absence(tiny_study, tmp_path):
    import shutil

    from vsrc.analysis.report import analyze

    d = tmp_path / "nologs"
    shutil.copytree(tiny_study, d, ignore=shutil.ignore_patterns("logs", "report"))
    trials = pd.read_csv(d / "trials.csv").drop(columns="log")
    trials.to_csv(d / "trials.csv", index=False)
    doc = analyze(d)
    assert not set(COMPARISON_METRICS) & set(doc["metrics"])
    assert "comparison_by_world" not in doc
    assert any("comparison metrics" in n for n in doc["notes"])
    assert list(doc["metrics"]) == ["t_trial", "d_total", "t_collision", "d_overshoot"]
