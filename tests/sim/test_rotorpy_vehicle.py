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


# --- in 3D (Rotorpy3D) ---------------------------------------------------------------


@pytest.mark.parametrize("loop", ["p", "cmd_vel"])
def test_3d_at_zero_climb_from_1_m_it_flies_as_the_2d_vehicle(loop):
    """From the 2D vehicle's height with vz command 0: the same horizontal positions and
    velocities (to 1e-12), and the same height (the 2D hold is the 3D lock at 1 m)."""
    from vsrc.sim.vehicles3d import make_vehicle3

    flat = make_vehicle(f"rotorpy:hummingbird:loop={loop}")
    space = make_vehicle3(f"rotorpy:hummingbird:loop={loop}")
    flat.reset(np.array([1.0, 2.0]), np.zeros(2))
    space.reset(np.array([1.0, 2.0, ALTITUDE]), np.zeros(3))
    rng = np.random.default_rng(4)
    for _ in range(4):
        c = rng.uniform(-5.0, 5.0, 2)
        for _ in range(40):
            p, v = flat.step(c, DT)
            q, w = space.step(np.array([c[0], c[1], 0.0]), DT)
            assert np.abs(q[:2] - p).max() <= 1e-12 and np.abs(w[:2] - v).max() <= 1e-12
            assert abs(q[2] - flat.state["x"][2]) <= 1e-12


def _climb(loop, n_up=150, n_hold=250, z0=2.0):
    from vsrc.sim.rotorpy_vehicle import Rotorpy3D

    plant = Rotorpy3D("hummingbird", make_vehicle(f"rotorpy:hummingbird:loop={loop}").params)
    plant.reset(np.array([0.0, 0.0, z0]), np.zeros(3))
    up = np.array([plant.step(np.array([0.0, 0.0, 3.0]), DT)[1][2] for _ in range(n_up)])
    hold = np.array([plant.step(np.zeros(3), DT)[0][2] for _ in range(n_hold)])
    return plant, up, hold


def test_3d_vertical_step_p_loop():
    """3 m/s up from hover at 2 m (the start's height, not 1 m): the P loop (8 1/s) gets
    within the rotor drag's steady error of it in 1.5 s; then the stick centred, it stops
    and holds a height above where it was commanded to stop, level."""
    plant, up, hold = _climb("p")
    assert up[0] > 0.0 and 2.4 < up[-1] < 3.0
    assert abs(hold[-1] - hold[-50]) < 2e-3 and hold[-1] > 2.0 + 3.0 * 0.5
    assert plant.tilt() < 1.0


def test_3d_vertical_step_px4_loop_keeps_its_limits():
    """The px4 loop: 3 m/s up is MPC_Z_VEL_MAX_UP; the set-point rises at most at
    MPC_ACC_UP_MAX = 4 m/s², so after 0.5 s the climb rate is under 2 m/s (the P loop is
    well past it). Centred, the altitude lock takes hold and the vehicle comes back
    toward it, slowly: PX4's vertical integrator (2 1/s²) wound up against rotorpy's
    drag in the climb, as the horizontal one does in 2D (docs/vehicles.md)."""
    from vsrc.sim.px4like3d import _LOCK, _ZLOCK

    plant, up, hold = _climb("px4", n_hold=600)
    _, fast, _ = _climb("p", n_hold=1)
    assert up[49] < 2.0 < fast[49]
    assert up.max() <= 3.0 + 0.05
    lock = plant._ctl3[_ZLOCK]
    assert plant._ctl3[_LOCK] == 1.0
    assert hold.max() - lock < 0.25 and abs(hold[-1] - lock) < hold.max() - lock


def test_3d_stopping_a_fast_descent_does_not_turn_it_over():
    """Down at 5 m/s then stop: the P loop would ask for thrust pointing down; the
    vertical thrust is held at 0.24 g at least, so the vehicle stays upright."""
    from vsrc.sim.rotorpy_vehicle import Rotorpy3D

    plant = Rotorpy3D()
    plant.reset(np.array([0.0, 0.0, 10.0]), np.zeros(3))
    for _ in range(100):
        plant.step(np.array([0.0, 0.0, -5.0]), DT)
    tilt = []
    for _ in range(100):
        plant.step(np.array([0.0, 0.0, 5.0]), DT)
        tilt.append(plant.tilt())
    assert max(tilt) < 5.0
