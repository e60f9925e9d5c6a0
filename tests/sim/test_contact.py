"""vsrc.sim.contact: the solid walls' rule for any vehicle (docs/method.md §6)."""

import numpy as np
import pytest

from vsrc.sim.contact import nearest_distance, resolve_contact, slide, solid_move

R_S = 0.199  # the trial's r_s: R − 1 mm
FLOOR = np.array([[-10.0, 0.0, 10.0, 0.0]])  # a wall along y = 0
CORNER = np.array([[0.0, 0.0, 10.0, 0.0], [0.0, 0.0, 0.0, 10.0]])
DT = 0.01


def test_an_euler_step_is_resolved_as_the_point_mass_is():
    """p1 = p + v1·dt: the rule is solid_move with v1, to the bit (the point mass)."""
    p, v = (0.3, R_S + 0.01), (2.0, -3.0)
    p1 = (p[0] + v[0] * DT, p[1] + v[1] * DT)
    got = resolve_contact(*p, *p1, *v, DT, FLOOR, R_S)
    assert got[:4] == solid_move(*p, *v, DT, FLOOR, R_S) and got[4] is True
    assert got[1] == R_S and got[3] == 0.0  # stopped on the floor, sliding along x


def test_a_free_step_is_left_exactly_as_the_plant_proposed():
    """Far from the walls, or moving away, the plant's own state stands (no reset)."""
    for p, p1, v1 in [
        ((0.0, 2.0), (0.013, 1.98), (1.3, -2.1)),  # not Euler, far away
        ((0.0, R_S), (0.01, R_S + 0.005), (1.0, 0.5)),
    ]:  # touching, leaving
        assert resolve_contact(*p, *p1, *v1, DT, FLOOR, R_S) == (*p1, *v1, False)


def test_a_general_step_into_a_wall_stops_at_r_s_and_slides():
    """A plant that is not semi-implicit Euler (its own sub-steps) and moves into the
    floor: the centre stops at r_s, and the velocity kept is the plant's, slid along."""
    p = (0.0, R_S + 0.02)
    p1, v1 = (0.031, R_S - 0.04), (3.0, -4.0)  # 6 cm down in a tick: through the surface
    x, y, vx, vy, changed = resolve_contact(*p, *p1, *v1, DT, FLOOR, R_S)
    assert changed and y == pytest.approx(R_S, abs=1e-12)
    assert vx == pytest.approx(3.0, abs=1e-12) and abs(vy) < 1e-12  # the push into it removed
    assert 0.0 < x < p1[0]  # the slide continues the move along the wall


def test_no_step_ends_inside_r_s_on_random_moves_near_a_corner():
    rng = np.random.default_rng(3)
    for _ in range(2000):
        p = rng.uniform(R_S, 0.6, 2)
        p1 = p + rng.uniform(-0.3, 0.3, 2)
        v1 = rng.uniform(-8, 8, 2)
        x, y, vx, vy, _ = resolve_contact(p[0], p[1], p1[0], p1[1], v1[0], v1[1], DT, CORNER, R_S)
        d = nearest_distance(np.array([[x, y]]), CORNER)[0]
        assert d >= R_S - 1e-12


def test_slide_removes_only_the_push_into_touched_walls():
    assert slide(1.0, R_S, 2.0, -3.0, FLOOR, R_S) == (2.0, 0.0)
    assert slide(1.0, R_S, 2.0, 3.0, FLOOR, R_S) == (2.0, 3.0)  # leaving: kept
    assert slide(1.0, 1.0, 2.0, -3.0, FLOOR, R_S) == (2.0, -3.0)  # not touching: kept
    assert slide(R_S, R_S, -1.0, -1.0, CORNER, R_S) == (0.0, 0.0)  # into a corner


def test_a_vanishing_velocity_next_to_a_wall_is_no_move():
    """A lagging vehicle's velocity decays toward zero through denormal numbers
    (1e-160 m/s): its move's square underflows to 0, which must read as no move, not a
    division by zero (found flying the lag vehicle in a study)."""
    import numpy as np

    from vsrc.sim.contact import resolve_contact

    segs = np.array([[0.0, 0.0, 10.0, 0.0]])
    r_s = 0.199
    x, y, vx, vy, _ = resolve_contact(5.0, r_s, 5.0, r_s, 3e-161, -1.5e-160, 0.01, segs, r_s)
    assert (x, y) == (5.0, r_s)
    assert abs(vx) < 1e-150 and abs(vy) < 1e-150
