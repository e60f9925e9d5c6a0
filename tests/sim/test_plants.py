"""vsrc.sim.plants: the Plant protocol, the paper's point mass and vehicle specs."""

import math

import numpy as np
import pytest

from tests.engine.user_plants import FirstOrderLag
from vsrc.sim.plants import (
    DEFAULT_VEHICLE,
    Plant,
    PointMass,
    PointMassParams,
    make_vehicle,
    plant_step,
    vehicle_names,
    vehicle_spec,
)


def test_the_point_mass_from_rest_gains_a_max_dt_a_tick():
    """Hand-computed: toward 5 m/s at 35 m/s², 0.35 m/s a tick; after 0.1 s (10 ticks)
    it moves at 3.5 m/s and has flown 0.35·0.01·(1 + 2 + … + 10) = 0.1925 m."""
    plant = PointMass()
    plant.reset(np.zeros(2), np.zeros(2))
    for _ in range(10):
        p, v = plant.step(np.array([5.0, 0.0]), 0.01)
    assert v[0] == pytest.approx(3.5, abs=1e-12) and v[1] == 0.0
    assert p[0] == pytest.approx(0.1925, abs=1e-12)
    for _ in range(10):  # then it holds the command: 5 m/s, reached after 15 ticks
        p, v = plant.step(np.array([5.0, 0.0]), 0.01)
    assert v.tolist() == [5.0, 0.0]


def test_the_point_mass_cuts_the_change_keeping_its_direction():
    plant = PointMass(PointMassParams(a_max=10.0))
    plant.reset(np.array([1.0, 2.0]), np.array([0.0, 0.0]))
    p, v = plant.step(np.array([3.0, 4.0]), 0.01)  # |Δv| = 5 > 0.1: cut to 0.1 along (3, 4)
    assert v == pytest.approx([0.06, 0.08], abs=1e-15)
    assert p == pytest.approx([1.0006, 2.0008], abs=1e-15)


def test_the_compiled_twin_is_the_same_step():
    """PointMass.step and plant_step on its twin are one kernel: the same numbers, and the
    twin's state is the plant's."""
    a, b = PointMass(), PointMass()
    a.reset(np.array([0.5, -1.0]), np.array([1.0, 2.0]))
    b.reset(np.array([0.5, -1.0]), np.array([1.0, 2.0]))
    rng = np.random.default_rng(0)
    for _ in range(100):
        c = rng.uniform(-7, 7, 2)
        p, v = a.step(c, 0.01)
        assert [*plant_step(b.compiled(), c[0], c[1], 0.01)] == [*p.tolist(), *v.tolist()]
        assert a.compiled().state.tolist() == [*p.tolist(), *v.tolist()]


def test_point_mass_params_are_validated():
    for bad in (0, -1.0, math.nan, math.inf, True, "35"):
        with pytest.raises(ValueError, match="point-mass: a_max"):
            PointMassParams(a_max=bad)
    assert PointMassParams(a_max=20).a_max == 20.0  # an int is taken as a float


def test_specs_name_the_built_in_vehicles():
    assert vehicle_names()[0] == DEFAULT_VEHICLE == "point-mass"
    assert make_vehicle(None).params == PointMassParams()
    assert make_vehicle("point-mass").params == PointMassParams()
    assert make_vehicle("point-mass:a_max=20").params.a_max == 20.0
    assert vehicle_spec(make_vehicle("point-mass")) == "point-mass:a_max=35.0"
    spec = vehicle_spec(make_vehicle("point-mass:a_max=12.5"))
    assert vehicle_spec(make_vehicle(spec)) == spec == "point-mass:a_max=12.5"


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("jet", "unknown vehicle 'jet'; known: point-mass"),
        ("point-mass:tau=1", "vehicle point-mass: unknown option 'tau=1'; known: a_max"),
        ("point-mass:a_max=fast", "vehicle point-mass: a_max must be a number, got 'fast'"),
        ("point-mass:a_max=-3", "point-mass: a_max must be a finite number > 0"),
        ("point-mass:a_max=nan", "point-mass: a_max must be a finite number > 0"),
        ("no_such_module:Plant", "vehicle no_such_module:Plant: cannot import it"),
        ("tests.engine.user_plants:Nope", "vehicle tests.engine.user_plants:Nope: cannot import"),
        ("math:pi", "vehicle math:pi: cannot build it"),
        ("collections:OrderedDict", "not a Plant"),
    ],
)
def test_a_bad_spec_is_one_line_naming_it(spec, message):
    with pytest.raises(ValueError, match=message) as info:
        make_vehicle(spec)
    assert "\n" not in str(info.value)


def test_a_users_plant_by_object_or_import_path():
    mine = FirstOrderLag()
    assert isinstance(mine, Plant) and make_vehicle(mine) is mine
    built = make_vehicle("tests.engine.user_plants:FirstOrderLag")
    assert type(built).__name__ == "FirstOrderLag"
    assert vehicle_spec(built) == "tests.engine.user_plants:FirstOrderLag"
    with pytest.raises(ValueError, match="vehicle must be a name"):
        make_vehicle(42)
