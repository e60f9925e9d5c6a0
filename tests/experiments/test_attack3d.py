"""experiments/attack3d.py: the 3D guarantee attacked in the built-in 3D worlds — R1–R3
flown through RateController(dims=3) on the perfect 3D map never reach a surface, and
C, flown the same way, does (so the check can fail). The whole table is `python
experiments/attack3d.py` (docs/method.md §15)."""

import importlib.util
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[2] / "experiments" / "attack3d.py"
_spec = importlib.util.spec_from_file_location("attack3d_experiment", _PATH)
attack3d = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(attack3d)


@pytest.mark.parametrize("world", ["window", "low-beam"])
def test_r1_r3_reach_no_surface_and_c_does(world):
    from vsrc.sim.world3d import load_world3d

    progs = attack3d.programs(load_world3d(world))
    chosen = [p for name, p in progs if name.startswith(("at target", "random"))]
    for method in ("R1", "R2", "R3"):
        least = [attack3d.fly(world, method, p) for p in chosen]
        assert min(least) >= -1e-3, (method, least)
    assert min(attack3d.fly(world, "C", p) for p in chosen) < -1e-3


def test_the_baselines_fly_through_the_same_fly():
    """A baseline's 3D form flies the same programs (on an 8 m perfect map): PX4-CP passes
    a descent into the floor (it filters the horizontal set-point only), the CBF stops
    above it."""
    from vsrc.sim.world3d import load_world3d

    progs = dict(attack3d.programs(load_world3d("window")))
    down = progs["constant (0.0, 0.0, -1.0)"]
    assert attack3d.fly("window", "PX4-CP", down) < -1e-3
    assert attack3d.fly("window", "CBF", down) >= -1e-3


@pytest.mark.slow
@pytest.mark.parametrize("world", ["shaft", "window"])
def test_r1_r3_keep_px4_like_off_the_surfaces_in_3d(world):
    """On px4-like's 3D form (PX4's vertical chain, vsrc.sim.px4like3d) with its
    recommended options (in 3D: recommended(vehicle, dims=3)), the programs that came
    closest in the full table (straight at the far targets, and the dive to the floor)
    touch nothing; C, flown the same way, goes through."""
    from vsrc.sim.world3d import load_world3d

    progs = dict(attack3d.programs(load_world3d(world)))
    chosen = [progs[name] for name in ("at target 2", "at target 3", "constant (0.0, 0.0, -1.0)")]
    for method in ("R1", "R2", "R3"):
        least = [attack3d.fly(world, method, p, "px4-like") for p in chosen]
        assert min(least) >= -1e-3, (method, least)
    assert min(attack3d.fly(world, "C", p, "px4-like") for p in chosen) < -1e-3
