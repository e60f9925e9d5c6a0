"""vsrc.critical_region: the capsule and the point risk of docs/method.md §3–4."""

import numpy as np
import pytest
from hypothesis import given, settings

from tests.core import strategies as S
from vsrc import Params, critical_region, evaluate


def test_length_and_width_paper_eqs_5_6():
    """|V| = 5 m/s, a_max = 35: b = 25/70 m, L_cr = 0.4 + b, d = 0.3 + 5 (Table I)."""
    cr = critical_region((0, 0), (3, 4))
    assert cr.braking_distance == pytest.approx(25 / 70)
    assert cr.length == pytest.approx(0.4 + 25 / 70)
    assert cr.field_width == pytest.approx(5.3)


def test_signed_distance_inside_on_and_beyond():
    cr = critical_region((0, 0), (0, 0), Params(robot_radius=0.2))
    np.testing.assert_allclose(cr.signed_distance([(0, 0), (0.2, 0), (1, 0)]), [-0.2, 0, 0.8])
    np.testing.assert_allclose(cr.risk([(0, 0), (0.35, 0), (1, 0)]), [1, 0.5, 0])


@settings(max_examples=300, deadline=None)
@given(S.vectors, S.velocities, S.obstacle_lists)
def test_max_point_risk_is_the_laws_overall_risk(position, velocity, obstacles):
    """``C_r`` of every law is the maximum of ``critical_region(...).risk`` (docs/method.md §4)."""
    cr = critical_region(position, velocity)
    want = float(cr.risk(np.asarray(obstacles).reshape(-1, 2)).max()) if obstacles else 0.0
    assert evaluate("R1", (1, 0), position, velocity, obstacles).risk == pytest.approx(want)
