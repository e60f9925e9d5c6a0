"""hold_speed: the largest speed that can be held for a while and then braked from,
checked against a brute-force sweep of the disc along its path."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc.core.hold import hold_speed, reach


def _touches(position, e, points, distance, radius):
    """Whether the disc swept ``distance`` along unit ``e`` comes within ``radius`` of a point
    (its centre every 0.2 mm)."""
    s = np.linspace(0.0, distance, max(100, int(distance / 2e-4)))[:, None]
    centres = np.asarray(position) + s * e
    d = np.linalg.norm(centres[:, None, :] - points[None, :, :], axis=2)
    return bool((d < radius - 1e-9).any())


def test_a_wall_straight_ahead_by_hand():
    # room 2.8 m (a point 3 m ahead, radius 0.2); hold 1 s, a_max 35: v + v²/70 = 2.8
    v = hold_speed((0, 0), (1, 0), [[3.0, 0.0]], hold=1.0, a_max=35.0, radius=0.2)
    assert v == pytest.approx(35 * (math.sqrt(1 + 5.6 / 35) - 1))
    assert reach(v, 1.0, 35.0) == pytest.approx(2.8)
    # no hold: the braking distance alone
    v0 = hold_speed((0, 0), (2, 0), [[3.0, 0.0]], hold=0.0, a_max=35.0, radius=0.2)
    assert v0 == pytest.approx(math.sqrt(2 * 35 * 2.8))


def test_nothing_in_the_way_inside_or_behind():
    pts = np.array([[0.0, 0.5], [-1.0, 0.0], [3.0, -0.3]])  # beside, behind, off the path
    assert hold_speed((0, 0), (1, 0), pts, hold=3, a_max=35, radius=0.2) == math.inf
    assert hold_speed((0, 0), (0, 0), [[0.1, 0]], hold=3, a_max=35, radius=0.2) == math.inf
    assert hold_speed((0, 0), (1, 0), np.empty((0, 2)), hold=3, a_max=35, radius=0.2) == math.inf
    assert hold_speed((0, 0), (1, 0), [[0.1, 0.05]], hold=3, a_max=35, radius=0.2) == 0.0
    assert hold_speed((0, 0), (1, 0), [[-0.1, 0.0]], hold=3, a_max=35, radius=0.2) == 0.0
    # beside and behind, just outside the disc: moving on never reaches it (hypothesis
    # found (0.21875, 0) with the direction at 2 rad; it used to give 0)
    e = (math.cos(2.0), math.sin(2.0))
    assert hold_speed((0, 0), e, [[0.21875, 0.0]], hold=0, a_max=1, radius=0.2) == math.inf


@settings(max_examples=150, deadline=None)
@given(
    pts=st.lists(st.tuples(st.floats(-4, 4), st.floats(-4, 4)), min_size=1, max_size=12),
    angle=st.floats(0, 2 * math.pi),
    hold=st.floats(0, 5),
    a_max=st.floats(0.5, 40),
)
def test_the_reach_at_that_speed_is_just_free(pts, angle, hold, a_max):
    """At the speed given, the disc's path (hold, then braking) touches no point; 2 %
    faster and 1 mm further, it touches one (when a point is in the way at all)."""
    points = np.array(pts)
    e = np.array([math.cos(angle), math.sin(angle)])
    r = 0.2
    if (np.linalg.norm(points, axis=1) < r).any():
        return  # already touching: 0 by definition, checked above
    v = hold_speed((0, 0), e, points, hold=hold, a_max=a_max, radius=r)
    if v == math.inf:
        assert not _touches((0, 0), e, points, 12.0, r)
        return
    d = reach(v, hold, a_max)
    assert not _touches((0, 0), e, points, d, r)
    assert _touches((0, 0), e, points, max(reach(1.02 * v, hold, a_max), d + 1e-3), r)
