"""vsrc.pilots.adversarial: the attack programs the safety tests and the tables fly."""

import numpy as np

from vsrc.engine import run_trial
from vsrc.pilots.adversarial import adversarial_pilots, pilot_seconds, straight


def test_the_nineteen_sequences_and_their_lengths():
    pilots = dict(adversarial_pilots(seed=0))
    assert len(pilots) == 19 and pilot_seconds(pilots["straight-0deg"]) == 6.0
    assert pilot_seconds(pilots["route-pursuit"]) == 30.0
    assert pilot_seconds(pilots["random-0"]) >= 8.0


def test_the_random_sequences_follow_the_seed():
    a = dict(adversarial_pilots(seed=3))["random-1"]
    b = dict(adversarial_pilots(seed=3))["random-1"]
    c = dict(adversarial_pilots(seed=4))["random-1"]
    assert a._sticks == b._sticks and a._sticks != c._sticks


def test_a_replayed_attack_flies_compiled_and_in_python_the_same():
    """The replay programs fly in the engine's compiled loop; the Python stepper gives the
    same trial to the bit (hallway-1, full stick at 45 degrees into the walls, under C)."""
    pilot = straight(np.pi / 4)
    a = run_trial("hallway-1", "C", pilot, seed=0, max_time=7.0, engine="compiled")
    b = run_trial("hallway-1", "C", pilot, seed=0, max_time=7.0, engine="python")
    for name in ("x", "y", "vx", "vy", "cmd_x", "cmd_y", "contact", "clearance"):
        assert np.array_equal(a.columns[name], b.columns[name]), name
    assert a.columns["contact"].any()  # C lets it hit
