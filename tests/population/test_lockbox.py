"""The lockbox's seeds follow their written rule, lie apart from every other seed set,
and only aggregate shares come out."""

import hashlib

from vsrc.population.calibrate import VALIDATION_SEED0
from vsrc.population.lockbox import DEVELOPMENT_SEEDS, RULE, lockbox_seeds, shares


def test_the_seeds_follow_the_rule_written_down():
    by_hand = []
    i = 0
    while len(by_hand) < 20:
        d = hashlib.sha256(f"vsrc lockbox {i}".encode()).digest()
        s = 1_000_000 + int.from_bytes(d[:4], "big") % 1_000_000
        if s not in by_hand:
            by_hand.append(s)
        i += 1
    assert lockbox_seeds() == by_hand and by_hand[:2] == [1998524, 1249793]
    assert "vsrc lockbox" in RULE and "first 20 distinct" in RULE


def test_the_lockbox_is_apart_from_the_calibration_and_the_development_set():
    box = set(lockbox_seeds())
    assert not box & set(DEVELOPMENT_SEEDS) and not box & set(range(0, 100_000))
    assert tuple(range(VALIDATION_SEED0, VALIDATION_SEED0 + 20)) == DEVELOPMENT_SEEDS


def test_only_shares_come_out():
    out = shares({"a": ["yes", "no", "yes", "partly"], "b": ["untestable"] * 2})
    assert out == {"a": {"yes": 0.5, "partly": 0.25, "no": 0.25, "untestable": 0.0},
                   "b": {"yes": 0.0, "partly": 0.0, "no": 0.0, "untestable": 1.0}}  # fmt: skip


def test_overshooter_counts_are_aggregates_over_the_studies():
    from types import SimpleNamespace as Ns

    from vsrc.population.lockbox import overshooter_counts

    def study(r1, r2):
        return Ns(metrics={"d_overshoot": Ns(n_positive={"R1": r1, "R2": r2})})

    out = overshooter_counts([study(14, 2), study(12, 9), study(15, 4)])
    assert out == {"R1": {"median": 14.0, "min": 12.0, "max": 15.0},
                   "R2": {"median": 4.0, "min": 2.0, "max": 9.0}}  # fmt: skip
