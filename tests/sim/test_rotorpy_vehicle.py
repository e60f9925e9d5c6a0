"""rotorpy:SET: rotorpy's quadrotor as a vehicle (the [vehicles] extra)."""

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from vsrc.sim.plants import make_vehicle, vehicle_spec  # noqa: E402
from vsrc.sim.rotorpy_vehicle import ALTITUDE, RotorpyVehicle, rotorpy_sets  # noqa: E402

DT = 0.01


def _fly(plant, command, n, v0=(0.0, 0.0)):
    plant.reset(np.zeros(2), np.array(v0, dtype=float))
    tilt = []
    rows = []
    for _ in range(n):
        p, v = plant.step(np.array(command, dtype=float), DT)
        rows.append((*p, *v))
        tilt.append(plant.tilt())
    return np.array(rows), np.array(tilt)


def test_it_hovers_at_rest_and_holds_its_height():
    plant = make_vehicle("rotorpy:hummingbird")
    rows, tilt = _fly(plant, (0.0, 0.0), 100)
    assert np.abs(rows).max() < 1e-3
    assert abs(plant.state["x"][2] - ALTITUDE) < 1e-3
    assert tilt.max() < 0.1


def test_the_default_loop_keeps_the_tilt_limit_and_rotorpys_own_does_not():
    """5 m/s commanded at rest: rotorpy's cmd_vel loop tilts past 55° (the issue's
    measurement); vsrc's default P loop stays within 45° (+ the attitude loop's
    overshoot) and still reaches the speed."""
    rows, tilt = _fly(make_vehicle("rotorpy:hummingbird"), (5.0, 0.0), 150)
    assert tilt.max() < 47.0
    assert abs(rows[-1, 2] - 5.0) < 0.35  # the P loop's steady error against drag
    _, raw = _fly(make_vehicle("rotorpy:hummingbird:loop=cmd_vel"), (5.0, 0.0), 60)
    assert raw.max() > 55.0


def test_the_px4_loop_is_slower_than_the_p_loop():
    fast, _ = _fly(make_vehicle("rotorpy:hummingbird"), (4.0, 0.0), 80)
    slow, _ = _fly(make_vehicle("rotorpy:hummingbird:loop=px4"), (4.0, 0.0), 80)
    assert slow[-1, 2] < fast[-1, 2] - 1.0


def test_wind_pushes_it():
    still, _ = _fly(make_vehicle("rotorpy:hummingbird"), (0.0, 0.0), 100)
    windy, _ = _fly(make_vehicle("rotorpy:hummingbird:loop=p,wind_x=5"), (0.0, 0.0), 100)
    assert windy[-1, 0] > still[-1, 0] + 0.01


def test_specs_and_bad_specs():
    plant = make_vehicle("rotorpy:crazyflie:tilt_max=30")
    assert isinstance(plant, RotorpyVehicle) and plant.name == "crazyflie"
    again = make_vehicle(vehicle_spec(plant))
    assert again.params == plant.params and again.name == "crazyflie"
    assert "hummingbird" in rotorpy_sets()
    for spec, message in (
        ("rotorpy:jet", "vehicle rotorpy: unknown parameter set 'jet'; known: "),
        ("rotorpy:hummingbird:loop=fast", "rotorpy: loop must be one of p, px4, cmd_vel"),
        ("rotorpy:tilt_max=30", "vehicle rotorpy: give the parameter set first"),
        ("rotorpy:hummingbird:wind_x=inf", "rotorpy: wind_x must be a finite number"),
    ):
        with pytest.raises(ValueError) as err:
            make_vehicle(spec)
        assert str(err.value).startswith(message), str(err.value)


def test_a_correction_keeps_its_attitude():
    plant = make_vehicle("rotorpy:hummingbird")
    _fly(plant, (3.0, 0.0), 30)
    q = plant.state["q"].copy()
    plant.correct(np.array([1.0, 2.0]), np.array([0.0, 0.0]))
    assert plant.state["x"][:2].tolist() == [1.0, 2.0]
    assert np.array_equal(plant.state["q"], q)
