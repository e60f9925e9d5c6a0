"""The four trial metrics on hand-built trajectories with known answers (docs/method.md §9)."""

import numpy as np
import pandas as pd
import pytest

from vsrc.sim.metrics import overshoot, trial_metrics
from vsrc.sim.world import load_world


def log_of(points, contact=None, dt=0.01):
    p = np.asarray(points, dtype=float)
    n = len(p)
    return pd.DataFrame(
        {
            "t": np.arange(n) * dt,
            "x": p[:, 0],
            "y": p[:, 1],
            "contact": np.zeros(n, bool) if contact is None else np.asarray(contact, bool),
        }
    )


def test_path_length_time_and_contact_by_hand():
    """(0,0) → (3,4) → (3,4) → (6,8): 5 + 0 + 5 = 10 m; 4 rows: t_trial = 0.03 s; 2 in contact."""
    w = load_world("hallway-1")
    m = trial_metrics(log_of([(0, 0), (3, 4), (3, 4), (6, 8)], [0, 1, 1, 0]), w)
    assert m.d_total == pytest.approx(10.0)
    assert m.t_trial == pytest.approx(0.03)
    assert m.t_collision == pytest.approx(0.02)


def _exit_frame(world):
    a, b = world.exit
    mid = (a + b) / 2
    g = world.targets[-1].center
    e = (g - mid) / np.linalg.norm(g - mid)
    return mid, g, e


def test_overshoot_is_distance_past_the_last_target_along_the_exit_direction():
    """A straight run through the mouth to 0.5 m past the target's far edge: 0.5 m."""
    w = load_world("hallway-1")
    mid, g, e = _exit_frame(w)
    r = w.targets[-1].radius
    run = np.linspace(-0.5, np.linalg.norm(g - mid) + r + 0.5, 400)
    path = mid + run[:, None] * e
    assert overshoot(path, w) == pytest.approx(0.5, abs=1e-9)
    assert trial_metrics(log_of(path), w).d_overshoot == pytest.approx(0.5, abs=1e-9)


def test_overshoot_zero_when_stopping_inside_the_target_or_never_exiting():
    w = load_world("hallway-1")
    mid, g, e = _exit_frame(w)
    stop = mid + np.linspace(-0.5, np.linalg.norm(g - mid), 200)[:, None] * e
    assert overshoot(stop, w) == 0.0
    inside = mid - np.linspace(0.5, 0.1, 50)[:, None] * e  # approaches, never crosses
    assert overshoot(inside, w) == 0.0


def test_overshoot_counts_only_after_the_first_exit():
    """A path that was far beyond the target *before* it exited does not count (hand case)."""
    w = load_world("hallway-1")
    mid, g, e = _exit_frame(w)
    r = w.targets[-1].radius
    # Back out through the mouth, then out again stopping 0.2 m past the edge.
    back = mid + np.linspace(-0.3, -1.0, 50)[:, None] * e
    out = mid + np.linspace(-1.0, np.linalg.norm(g - mid) + r + 0.2, 200)[:, None] * e
    assert overshoot(np.vstack([back, out]), w) == pytest.approx(0.2, abs=1e-9)


def test_empty_log_gives_nan_metrics():
    m = trial_metrics(log_of(np.zeros((0, 2))), load_world("hallway-1"))
    assert all(np.isnan(v) for v in m.as_dict().values())
