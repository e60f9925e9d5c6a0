"""The paper's four trial metrics, computed from a trial log (docs/method.md §9, paper §III-E)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from vsrc.sim.dynamics import DT
from vsrc.sim.geometry import crossed_segment
from vsrc.sim.world import World

__all__ = ["TrialMetrics", "overshoot", "trial_metrics"]


@dataclass(frozen=True, slots=True)
class TrialMetrics:
    """The four metrics of one trial; lower is better for each.

    Attributes
    ----------
    t_trial : float
        Time from the first stick command to the last button press [s].
    d_total : float
        Path length of the robot over the trial [m].
    t_collision : float
        Time the robot disk was in contact with a wall [s].
    d_overshoot : float
        How far the robot went past the last target after leaving the hallway [m].
    """

    t_trial: float
    d_total: float
    t_collision: float
    d_overshoot: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def overshoot(positions: np.ndarray, world: World) -> float:
    """``d_overshoot`` [m] of a path of shape (K, 2) in ``world`` (docs/method.md §9).

    With ``t_exit`` the first tick whose move crosses the exit segment going out,
    ``g`` and ``r`` the last target's centre and radius and ``ê`` the unit vector
    from the exit segment's midpoint to ``g``: ``max(0, max_{t ≥ t_exit}
    (p(t) − g)·ê − r)``; 0 if the path never exits.

    Examples
    --------
    >>> from vsrc.sim.world import load_world
    >>> w = load_world("hallway-1")
    >>> overshoot(np.array([w.start, w.start]), w)  # never leaves the hallway
    0.0
    """
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    if len(p) < 2:
        return 0.0
    a, b = world.exit
    crossed = np.asarray(crossed_segment(p[:-1], p[1:], a, b), dtype=bool)
    if not crossed.any():
        return 0.0
    k_exit = int(np.argmax(crossed))
    g = world.targets[-1].center
    r = world.targets[-1].radius
    e_hat = g - (a + b) / 2.0
    e_hat = e_hat / np.linalg.norm(e_hat)
    beyond = (p[k_exit:] - g) @ e_hat - r
    return float(max(0.0, beyond.max()))


def trial_metrics(log, world: World, dt: float = DT) -> TrialMetrics:
    """The four metrics of a trial log: a DataFrame or a mapping of columns holding at
    least ``t, x, y, contact``.

    ``t_trial`` is the last row's ``t`` (rows start at the trial's first command);
    ``d_total`` sums ``|p_{k+1} − p_k|`` over the rows; ``t_collision`` is ``dt`` times
    the rows in contact; ``d_overshoot`` is :func:`overshoot` of the path. An empty
    log (the pilot never moved the stick) gives NaN for every metric.
    """
    t = np.asarray(log["t"], dtype=float)
    if len(t) == 0:
        return TrialMetrics(np.nan, np.nan, np.nan, np.nan)
    p = np.column_stack([np.asarray(log["x"], dtype=float), np.asarray(log["y"], dtype=float)])
    steps = np.diff(p, axis=0)
    return TrialMetrics(
        t_trial=float(t[-1]),
        d_total=float(np.sqrt((steps * steps).sum(axis=1)).sum()),
        t_collision=float(dt * np.count_nonzero(np.asarray(log["contact"], dtype=bool))),
        d_overshoot=overshoot(p, world),
    )
