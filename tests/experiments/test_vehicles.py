"""experiments/vehicles.py: the baselines' attack cells on every vehicle, the table's
order and the attack section that ``--baselines-only`` rewrites."""

import importlib.util
import sys
from pathlib import Path

import pandas as pd
import pytest

from vsrc.baselines import CBFParams, ECBFParams, PX4Params
from vsrc.core.controller import BASELINE_METHODS

_DIR = Path(__file__).resolve().parents[2] / "experiments"
sys.path.insert(0, str(_DIR))  # vehicles.py imports its sibling baselines.py
_spec = importlib.util.spec_from_file_location("vehicles_experiment", _DIR / "vehicles.py")
vehicles = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(vehicles)


def test_every_baseline_flies_on_every_vehicle():
    cells = vehicles.attack_cells()
    for vehicle in (*vehicles.COMPILED, *vehicles.ROTORPY):
        methods = {c[2] for c in cells if c[0] == vehicle}
        assert set(BASELINE_METHODS) <= methods, vehicle
    rotor = [c for c in cells if c[0] in vehicles.ROTORPY and c[2] in BASELINE_METHODS]
    assert {c[3] for c in rotor} == {"map"}  # rotorpy: the perfect map only
    assert {c[1] for c in rotor} == set(vehicles.ROTORPY_WORLDS)
    only = vehicles.attack_cells(BASELINE_METHODS)
    assert only and {c[2] for c in only} == set(BASELINE_METHODS)
    assert all(c[4] == "paper" for c in only)  # no recommended options for the baselines


def test_baselines_get_their_latency_compensation_under_delay(monkeypatch):
    """Under delay a baseline gets make baselines' condition_params (CP_DELAY, tau 0.1 s)."""
    seen = {}

    def spy(method, params, obstacles=None, **options):
        seen[method] = options.get("baseline_params")
        raise RuntimeError("stop here")

    import vsrc.core.controller as C

    monkeypatch.setattr(C, "make_controller", spy)
    for method in ("PX4-CP", "CBF", "CBF-ECBF", "SERVO"):
        with pytest.raises(RuntimeError, match="stop here"):
            vehicles.attack_cell("point-mass", "hallway-1", method, "delay", "paper")
    assert seen["PX4-CP"] == PX4Params(CP_DELAY=0.1)
    assert seen["CBF"] == CBFParams(tau=0.1)
    assert seen["CBF-ECBF"] == ECBFParams(tau=0.1)
    assert seen["SERVO"] is None  # no latency compensation: its defaults
    with pytest.raises(RuntimeError, match="stop here"):
        vehicles.attack_cell("point-mass", "hallway-1", "CBF", "map", "paper")
    assert seen["CBF"] is None


def _rows(vehicle, method, options, n=2, contact=False):
    return [{"vehicle": vehicle, "options": options, "world": "hallway-1", "method": method,
             "condition": c, "pilot": f"p{k}", "contact": contact and k == 0,
             "min_clearance": 0.05 - 0.01 * k, "wall_per_tick": 1e-6}
            for c in vehicles.CONDITIONS for k in range(n)]  # fmt: skip


def test_attack_order_puts_reflown_baselines_back_in_place():
    rows = (_rows("point-mass", "R3", "paper") + _rows("lag", "R3", "paper")
            + _rows("lag", "R3", "recommended") + _rows("lag", "CBF", "paper", contact=True)
            + _rows("point-mass", "CBF-ECBF", "paper"))  # fmt: skip
    frame = vehicles.attack_order(pd.DataFrame(rows))
    keys = list(dict.fromkeys(zip(frame.vehicle, frame.method, frame.options, strict=True)))
    assert keys == [("point-mass", "R3", "paper"), ("point-mass", "CBF-ECBF", "paper"),
                    ("lag", "R3", "paper"), ("lag", "R3", "recommended"),
                    ("lag", "CBF", "paper")]  # fmt: skip
    lines = vehicles.attack_markdown(frame)
    assert lines[0] == vehicles.ATTACKS
    assert "| `lag` | CBF | paper | 1/2 · 1/2 · 1/2 | 40.0 · 40.0 · 40.0 |" in lines


def test_replace_attacks_rewrites_only_the_attack_section():
    frame = pd.DataFrame(_rows("point-mass", "CBF-ECBF", "paper"))
    page = "# head\n\nsteps\n\n### The attacks\n\nold table\n\n### Flyability: x\n\nlegs\n"
    new = vehicles.replace_attacks(page, frame)
    assert new.startswith("# head\n\nsteps\n\n### The attacks\n\n")
    assert new.endswith("\n\n### Flyability: x\n\nlegs\n") and "old table" not in new
    assert "| `point-mass` | CBF-ECBF | paper |" in new
    with pytest.raises(SystemExit, match="attack section"):
        vehicles.replace_attacks("# no such section\n", frame)
