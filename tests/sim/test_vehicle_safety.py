"""The guarantee on vehicles: R1–R3 under the attack programs, flown on the lag,
px4-like and rotorpy vehicles, with the paper's options (they hit the walls) and with
the vehicle's recommended options (vsrc.sim.vehicle_options.RECOMMENDED: they do not),
also when the filter sees the state 0.1 s late (VehicleOptions.seen_late).

Ghost walls, so that a filter that lets a vehicle reach a wall is seen passing into it:
contact is the centre closer than R − 1 mm to a wall (the smallest clearance < −1 mm).
"""

import dataclasses
from collections import deque

import numpy as np
import pytest

from vsrc import RateController
from vsrc.engine import run_trial
from vsrc.pilots.adversarial import adversarial_pilots, pilot_seconds
from vsrc.sim.sensors import sample_walls
from vsrc.sim.vehicle_options import PAPER, recommended
from vsrc.sim.world import load_world, world_names

LAWS = ("R1", "R2", "R3")


class _SeenLate:
    """A controller that is given the vehicle's state ``ticks`` ticks late."""

    def __init__(self, inner, ticks):
        self.inner, self.method, self.params = inner, inner.method, inner.params
        self._states = deque(maxlen=ticks + 1)

    @property
    def detail(self):
        return self.inner.detail

    def reset(self):
        self.inner.reset()
        self._states.clear()

    def step_into(self, out, stick, position, velocity, scan, **kw):
        self._states.append((np.array(position), np.array(velocity)))
        return self.inner.step_into(out, stick, *self._states[0], scan, **kw)


def _least(world_name, vehicle, options, programs=None, late_ticks=0):
    """The smallest clearance [m] of each (method, program) flown on ``vehicle``."""
    world = load_world(world_name)
    points = sample_walls(world)
    params = options.params()
    out = {}
    for name, pilot in adversarial_pilots(seed=world_names().index(world_name)):
        if programs is not None and name not in programs:
            continue
        for method in LAWS:
            ctl = RateController(method, params, obstacles=points, **options.controller_options())
            if late_ticks:
                ctl = _SeenLate(ctl, late_ticks)
            trial = run_trial(world, method, pilot, params=params, controller=ctl,
                              vehicle=vehicle, walls="ghost",
                              max_time=pilot_seconds(pilot) + 1.0)  # fmt: skip
            out[method, name] = float(np.min(trial.columns["clearance"]))
    return out


def _worlds():
    return [pytest.param(w, marks=[] if w == "hallway-1" else [pytest.mark.slow])
            for w in world_names()[:4]]  # fmt: skip


@pytest.mark.parametrize("world", _worlds())
@pytest.mark.parametrize("vehicle", ["lag", "px4-like"])
def test_the_recommended_options_keep_r1_r3_off_the_walls_and_the_papers_do_not(vehicle, world):
    tuned = _least(world, vehicle, recommended(vehicle))
    hits = {k: round(v, 4) for k, v in tuned.items() if v < -0.001}
    assert not hits, f"{vehicle} in {world}, recommended options: {hits}"
    paper = _least(world, vehicle, PAPER)
    assert sum(v < -0.001 for v in paper.values()) >= len(paper) // 3  # the test can fail


@pytest.mark.parametrize("world", _worlds())
@pytest.mark.parametrize("vehicle", ["lag", "px4-like"])
def test_a_state_seen_late_is_covered_by_seen_late(vehicle, world):
    """The state 0.1 s late: the recommended options ``seen_late(0.1)`` touch nothing."""
    tuned = _least(world, vehicle, recommended(vehicle).seen_late(0.1), late_ticks=10)
    hits = {k: round(v, 4) for k, v in tuned.items() if v < -0.001}
    assert not hits, f"{vehicle} in {world}, state 0.1 s late: {hits}"


def test_latency_alone_does_not_cover_a_state_seen_late():
    """The test above can fail: the delay added to latency only, on lag in hallway-1,
    lets R1 and R3 into a wall."""
    opts = recommended("lag")
    late = dataclasses.replace(opts, latency=opts.latency + 0.1)
    least = _least("hallway-1", "lag", late, ("random-0", "route-pursuit"), late_ticks=10)
    assert min(least.values()) < -0.001


def test_seen_late_adds_the_delay_and_what_the_vehicle_can_gain_in_it():
    opts = recommended("px4-like")
    late = opts.seen_late(0.2)
    assert late.latency == pytest.approx(opts.latency + 0.2)
    assert late.margin == pytest.approx(opts.margin + 3.1 * 0.04)
    assert (late.region_speed, late.a_max, late.shaper) == ("max", opts.a_max, opts.shaper)
    assert PAPER.seen_late(0.0).params() == PAPER.params()
    for bad in (-0.1, float("nan"), float("inf"), True, "0.1"):
        with pytest.raises(ValueError, match="delay must be"):
            opts.seen_late(bad)
    with pytest.raises(ValueError, match="vehicle_accel"):
        dataclasses.replace(opts, vehicle_accel=0.0)


@pytest.mark.slow
def test_the_recommended_options_keep_the_hummingbird_off_the_walls():
    """rotorpy's quadrotor (Python path, ~2 ms a step): into a side wall, the end
    wall and the corners of hallway-1, with both options."""
    pytest.importorskip("rotorpy")
    programs = ("straight-0deg", "straight-90deg", "dive-11")
    tuned = _least("hallway-1", "rotorpy:hummingbird", recommended("rotorpy:hummingbird"),
                   programs)  # fmt: skip
    hits = {k: round(v, 4) for k, v in tuned.items() if v < -0.001}
    assert not hits, f"hummingbird, recommended options: {hits}"
    paper = _least("hallway-1", "rotorpy:hummingbird", PAPER, programs)
    assert sum(v < -0.001 for v in paper.values()) >= len(paper) // 2


def test_in_3d_only_the_hummingbird_needs_other_options():
    """recommended(v, dims=3): the 2D options unless RECOMMENDED3 has the vehicle's 3D
    ones; the Hummingbird's differ from its 2D ones only by a 3 cm margin (found by
    experiments/attack3d.py, docs/vehicles.md "In 3D"); the 2D table is untouched."""
    from vsrc.sim.vehicle_options import RECOMMENDED, RECOMMENDED3

    for name in ("point-mass", "lag", "px4-like"):
        assert recommended(name, dims=3) is RECOMMENDED[name] is recommended(name)
    three = recommended("rotorpy:hummingbird", dims=3)
    assert three is RECOMMENDED3["rotorpy:hummingbird"]
    assert three == dataclasses.replace(recommended("rotorpy:hummingbird"), margin=0.03)
    assert recommended("rotorpy:hummingbird").margin == 0.0
    with pytest.raises(ValueError, match="dims must be 2 or 3, got 4"):
        recommended("lag", dims=4)
    with pytest.raises(ValueError, match="no recommended options for vehicle 'jet'"):
        recommended("jet", dims=3)
