"""The safety property: under R1, R2, R3 the robot never touches a wall (paper §II).

Adversarial stick sequences (full deflection into walls, diagonal dives beyond the
unit circle, reversals at speed, random bang-bang input, and a reckless pursuit of
the route into the hallway's convex and concave corners) in every built-in world.
C and H, which ignore risk, do make contact under the same inputs.
"""

import pytest

from vsrc.engine.trial import run_trial
from vsrc.pilots.adversarial import adversarial_pilots
from vsrc.sim.world import world_names


# hallway-1 stays in the fast tier (`make check`); the other worlds are slow.
@pytest.mark.parametrize(
    "world",
    [pytest.param(w, marks=[] if w == "hallway-1" else [pytest.mark.slow]) for w in world_names()],
)
def test_risk_methods_never_touch_a_wall_and_c_h_do(world):
    seen = {m: [] for m in ("C", "H", "R1", "R2", "R3")}
    for name, pilot in adversarial_pilots(seed=world_names().index(world)):
        for method in seen:
            log = run_trial(world, method, pilot, max_time=30.0).log
            seen[method].append((name, bool(log["contact"].any()), float(log["clearance"].min())))
    for method in ("R1", "R2", "R3"):
        touched = [(n, c) for n, hit, c in seen[method] if hit]
        assert not touched, f"{method} touched a wall in {world}: {touched}"
    for method in ("C", "H"):
        assert sum(hit for _, hit, _ in seen[method]) >= 5, f"{method} hardly touched in {world}"
