"""The study protocol: Williams designs and subject plans (docs/method.md §10)."""

import itertools

import numpy as np
import pytest

from vsrc.study.protocol import (
    carryover_counts,
    position_counts,
    subject_order,
    subject_plan,
    trial_seed,
    williams_design,
)

METHODS = ("C", "H", "R1", "R2", "R3")
WORLDS = ("hallway-1", "hallway-2", "hallway-3", "hallway-4")


@pytest.mark.parametrize("k", [2, 3, 4, 5, 6, 7, 8])
def test_williams_design_balances_positions_and_first_order_carryover(k):
    """Each condition in each position equally often; each follows each other equally often."""
    orders = williams_design(k)
    assert len(orders) == (k if k % 2 == 0 else 2 * k)
    assert all(sorted(row) == list(range(k)) for row in orders)
    pos = position_counts(orders)
    assert (pos == pos[0, 0]).all()
    carry = carryover_counts(orders)
    off = carry[~np.eye(k, dtype=bool)]
    assert (off == off[0]).all() and off[0] == (1 if k % 2 == 0 else 2)
    assert (np.diag(carry) == 0).all()


def test_five_methods_give_ten_orders_and_subjects_cycle_through_them():
    """The paper's 15 subjects: orders 1–10, then 1–5 again (docs/method.md §10: two squares)."""
    orders = [tuple(subject_order(s, METHODS)) for s in range(1, 16)]
    assert len(set(orders[:10])) == 10
    assert orders[10:] == orders[:5]
    with pytest.raises(ValueError, match="start at 1"):
        subject_order(0, METHODS)


def test_subject_plan_has_each_world_twice_per_block_in_a_shuffled_order():
    plan = subject_plan(3, METHODS, WORLDS, seed=7)
    assert len(plan) == 40
    for block, trials in itertools.groupby(plan, key=lambda s: s.block):
        trials = list(trials)
        assert len(trials) == 8 and len({t.method for t in trials}) == 1
        assert sorted(t.world for t in trials) == sorted(WORLDS * 2)
        assert [t.trial for t in trials] == list(range(1, 9))
        for w in WORLDS:
            assert sorted(t.repetition for t in trials if t.world == w) == [1, 2]
        assert {t.label for t in trials} == {f"Method {block}"}
    assert [t.method for t in plan[::8]] == subject_order(3, METHODS)
    orders = {tuple(t.world for t in plan[i : i + 8]) for i in range(0, 40, 8)}
    assert len(orders) > 1  # shuffled per block, not one fixed order


def test_plans_and_seeds_are_pure_functions_of_their_place():
    assert subject_plan(2, METHODS, WORLDS, seed=1) == subject_plan(2, METHODS, WORLDS, seed=1)
    assert subject_plan(2, METHODS, WORLDS, seed=1) != subject_plan(2, METHODS, WORLDS, seed=2)
    seeds = {trial_seed(0, s, b, t) for s in range(1, 16) for b in range(1, 6) for t in range(1, 9)}
    assert len(seeds) == 600  # no two trials share a seed
