"""experiments/overshoot.py: the per-method means and the X / X-RL comparison."""

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

_PATH = Path(__file__).resolve().parents[2] / "experiments" / "overshoot.py"
_spec = importlib.util.spec_from_file_location("overshoot_experiment", _PATH)
overshoot = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(overshoot)


def _trials(rows):
    columns = ["subject", "method", "d_overshoot", "t_trial", "completed"]
    return pd.DataFrame(rows, columns=columns).assign(d_total=25.0, t_collision=0.0)


def test_means_over_subject_means_share_and_paired_change():
    rows = []
    for s, (a, b) in enumerate([(0.10, 0.05), (0.30, 0.10), (0.20, 0.15)], start=1):
        rows += [(s, "R1", a, 20.0, True), (s, "R1", a, 22.0, True)]  # two trials each
        rows += [(s, "R1-RL", b, 21.0 + s, True), (s, "R1-RL", 0.0, 21.0 + s, True)]
    rows.append((1, "R1", 9.9, 99.0, False))  # an incomplete trial does not count
    table, pairs = overshoot.summarize(_trials(rows))
    assert table.loc["R1", "d_overshoot"] == pytest.approx(0.2)
    assert table.loc["R1-RL", "d_overshoot"] == pytest.approx((0.05 + 0.10 + 0.15) / 6)
    assert table.loc["R1", "t_trial"] == pytest.approx(21.0)
    assert table.loc["R1-RL", "share"] == pytest.approx(0.5)
    assert [p["pair"] for p in pairs] == ["R1 → R1-RL"]  # pairs without both halves skipped
    assert pairs[0]["d_overshoot_change"] == pytest.approx(0.05 / 0.2 - 1)
    diffs = np.array([0.025, 0.05, 0.075]) - np.array([0.10, 0.30, 0.20])
    t = diffs.mean() / (diffs.std(ddof=1) / np.sqrt(3))
    from scipy import stats

    assert pairs[0]["d_overshoot_p"] == pytest.approx(2 * stats.t.sf(abs(t), 2))
    assert pairs[0]["t_trial_change"] == pytest.approx(23.0 / 21.0 - 1)  # 22, 23, 24 vs 21


def test_no_overshoot_to_cut_gives_no_change():
    rows = [(s, m, 0.0, 14.0 + s, True) for s in (1, 2) for m in ("R3", "R3-RL")]
    _, pairs = overshoot.summarize(_trials(rows))
    assert np.isnan(pairs[0]["d_overshoot_change"]) and np.isnan(pairs[0]["d_overshoot_p"])
    assert "| R3 → R3-RL | — | — | +0 % | — |" in overshoot.markdown(
        {"paper": (overshoot.summarize(_trials(rows))[0], pairs)}, 1.0
    )
