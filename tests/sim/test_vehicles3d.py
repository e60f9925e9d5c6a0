"""vsrc.sim.vehicles3d and Flight3D's vehicle=: the built-in vehicles' 3D forms by the
2D spec grammar, one ValueError line for a bad one."""

import numpy as np
import pytest

from vsrc.engine.flight3d import Flight3D
from vsrc.sim.lag3d import Lag3D
from vsrc.sim.px4like3d import Px4Like3D
from vsrc.sim.vehicles3d import PointMass3D, make_vehicle3
from vsrc.sim.world3d import load_world3d


def test_specs_build_the_3d_forms_with_their_options():
    assert make_vehicle3("point-mass") is None
    assert make_vehicle3("point-mass:a_max=35") is None
    pm = make_vehicle3("point-mass:a_max=10")
    assert isinstance(pm, PointMass3D) and pm.params.a_max == 10.0
    lag = make_vehicle3("lag:tau=0.2,delay=0.1")
    assert isinstance(lag, Lag3D) and (lag.params.tau, lag.params.delay) == (0.2, 0.1)
    px4 = make_vehicle3("px4-like:acc_hor=2,acc_up=2.5")
    assert isinstance(px4, Px4Like3D) and (px4.params.acc_hor, px4.params.acc_up) == (2.0, 2.5)
    assert make_vehicle3(px4.spec).params == px4.params


def test_the_point_mass_at_another_a_max_is_flight3ds_own_step():
    """PointMass3D at 35 m/s² flies as Flight3D's built-in point mass, to the bit."""
    world = load_world3d("window")
    own = Flight3D(world, "R3")
    other = Flight3D(world, "R3", vehicle=PointMass3D())
    for _ in range(120):
        own.tick_world((1.0, 0.3, 0.5))
        other.tick_world((1.0, 0.3, 0.5))
    assert own.position.tolist() == other.position.tolist()
    assert own.velocity.tolist() == other.velocity.tolist()


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("jet", "unknown 3D vehicle 'jet'; known: point-mass, lag, px4-like, rotorpy:SET"),
        ("lag:tau=x", "vehicle lag: tau must be a number, got 'x'"),
        ("px4-like:acc_up=0", "px4-like: acc_up must be a number (inf: no limit) > 0"),
        ("px4-like:speed=3", "vehicle px4-like: unknown option 'speed=3'; known: vel_p"),
        ("point-mass:a_max=-1", "point-mass: a_max must be a finite number > 0"),
        ("rotorpy:loop=p", "vehicle rotorpy: give the parameter set first"),
    ],
)
def test_bad_specs_are_one_line(spec, message):
    with pytest.raises(ValueError) as err:
        make_vehicle3(spec)
    text = str(err.value)
    assert text.startswith(message) and "\n" not in text, text
    with pytest.raises(ValueError) as err:
        Flight3D(load_world3d("window"), "R3", vehicle=spec)
    assert str(err.value) == text


def test_flight3d_flies_the_named_vehicle_from_the_start():
    """vehicle="px4-like" in Flight3D: reset at the world's start, at rest; at full
    forward stick its speed after 0.5 s is px4-like's (MPC_ACC_HOR 3 m/s², jerk 8 m/s³:
    under 1 m/s), not the point mass's 5 m/s."""
    world = load_world3d("hallway-1-3d")
    flight = Flight3D(world, "C", vehicle="px4-like")
    assert isinstance(flight.vehicle, Px4Like3D)
    assert flight.vehicle.position.tolist() == list(world.start)
    for _ in range(50):
        flight.tick_world((1.0, 0.0, 0.0))
    assert 0.2 < flight.velocity[0] < 1.0 and flight.position[2] == world.start[2]
    with pytest.raises(ValueError, match="vehicle must be a 3D vehicle spec"):
        Flight3D(world, "C", vehicle=3)


def test_flight3d_flies_rotorpy_from_the_starts_height():
    pytest.importorskip("rotorpy")
    from vsrc.sim.rotorpy_vehicle import Rotorpy3D

    world = load_world3d("window")
    flight = Flight3D(world, "C", vehicle="rotorpy:hummingbird")
    assert isinstance(flight.vehicle, Rotorpy3D)
    assert np.array_equal(flight.vehicle.state["x"], world.start)
    for _ in range(30):
        flight.tick_world((0.0, 0.0, 1.0))
    assert flight.velocity[2] > 0.5
