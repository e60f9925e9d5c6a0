"""A vehicle through the engine: any Plant flies run_trial, a study and the log."""

import numpy as np
import pytest

from tests.engine.user_plants import Broken, EulerPointMass, FirstOrderLag
from vsrc.engine import run_trial
from vsrc.pilots import make_pilot
from vsrc.pilots.adversarial import straight
from vsrc.sim.plants import PointMass, PointMassParams


def _same(a, b, names=("x", "y", "vx", "vy", "cmd_x", "cmd_y", "contact", "clearance")):
    for name in names:
        assert np.array_equal(a.columns[name], b.columns[name]), name


def test_a_plant_without_a_twin_flies_the_built_in_point_mass_to_the_bit():
    """The paper's point mass written as a plain Python plant takes the general path
    (plant.step, then the contact rule) and gives the trial the built-in one gives on
    the compiled path: the walls' rule and the log do not depend on how a plant is made."""
    for method, pilot in (("C", straight(np.pi / 4)), ("R3", make_pilot("synthetic:seed=3"))):
        built_in = run_trial("hallway-1", method, pilot, seed=1, engine="compiled")
        mine = run_trial("hallway-1", method, pilot, seed=1, vehicle=EulerPointMass())
        _same(built_in, mine)
        assert mine.vehicle == "tests.engine.user_plants:EulerPointMass"
        assert built_in.vehicle == "point-mass:a_max=35.0"
    assert built_in.completed
    c = run_trial("hallway-1", "C", straight(np.pi / 4), seed=1)
    assert c.columns["contact"].any()  # C pushes into the walls: the rule acted


def test_a_users_plant_flies_and_its_state_is_the_log():
    """A first-order lag of 0.3 s: the log's x, y, vx, vy are the plant's own states, one
    tick behind its steps (row k holds the state at the start of tick k)."""
    plant = FirstOrderLag(tau=0.3)
    states = []
    original = plant.step

    def step(command, dt):
        p, v = original(command, dt)
        states.append((*p, *v))
        return p, v

    plant.step = step
    trial = run_trial("hallway-1", "R3", make_pilot("synthetic:seed=3"), seed=2, vehicle=plant,
                      max_time=20.0)  # fmt: skip
    logged = np.column_stack([trial.columns[c] for c in ("x", "y", "vx", "vy")])
    n = min(len(states), len(logged) - 1)
    assert n > 100
    assert np.allclose(logged[1 : n + 1], np.array(states[:n]), rtol=0, atol=1e-12)
    # a lag is not the point mass: the same pilot flies another path
    point = run_trial("hallway-1", "R3", make_pilot("synthetic:seed=3"), seed=2, max_time=20.0)
    assert not np.array_equal(point.columns["x"][:n], trial.columns["x"][:n])


def test_solid_walls_stop_any_plant_and_tell_it():
    """Full stick into a wall under C (no risk scaling): a lagging plant pushed into
    the wall stays out of it (clearance ≥ −1 mm + rounding) and is reset by the rule."""
    plant = FirstOrderLag(tau=0.1)
    trial = run_trial("hallway-1", "C", straight(-np.pi / 2), seed=0, vehicle=plant,
                      max_time=6.0)  # fmt: skip
    assert trial.columns["contact"].any()
    assert trial.columns["clearance"].min() >= -1e-3 - 1e-9
    assert plant.resets > 1  # the start, then every corrected step
    ghost = run_trial("hallway-1", "C", straight(-np.pi / 2), seed=0,
                      vehicle=FirstOrderLag(tau=0.1), max_time=6.0, walls="ghost")  # fmt: skip
    assert ghost.columns["clearance"].min() < -0.19  # without the walls its centre crosses one


def test_a_plant_that_returns_nan_stops_the_trial_with_one_line():
    with pytest.raises(ValueError, match="vehicle Broken: step returned a non-finite state"):
        run_trial("hallway-1", "C", straight(0.0), vehicle=Broken(), max_time=1.0)


def test_the_vehicles_physics_is_its_own_not_the_laws():
    """Params.a_max is the law's assumption; the point mass's a_max its physics. A law
    that assumes 20 m/s² still flies a 35 m/s² vehicle (the same speed-up from rest)."""
    from vsrc import Params

    pilot = straight(0.0, seconds=1.0)
    a = run_trial("hallway-1", "C", pilot, params=Params(a_max=20.0), max_time=0.2)
    b = run_trial("hallway-1", "C", pilot, max_time=0.2)
    assert np.array_equal(a.columns["vx"], b.columns["vx"])
    slow = run_trial("hallway-1", "C", pilot, max_time=0.2,
                     vehicle=PointMass(PointMassParams(a_max=20.0)))  # fmt: skip
    assert slow.columns["vx"][1] == pytest.approx(0.2) and b.columns["vx"][1] == pytest.approx(0.35)


def test_a_bad_vehicle_is_refused_before_the_trial():
    with pytest.raises(ValueError, match="unknown vehicle 'jet'"):
        run_trial("hallway-1", "C", straight(0.0), vehicle="jet", max_time=1.0)
