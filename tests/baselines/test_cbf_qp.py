"""The CBF filter's closed-form QP solver ``cbf.qp2``: against DAQP and the exact
enumeration of ``reference.qp_exact``, on random polygons, on the filter's own
constraint rows and on degenerate ones; property tests of feasibility, KKT
optimality and the reported active set; and the ``CBFParams.solver`` switch."""

from __future__ import annotations

import math

import daqp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from tests.baselines import reference as ref
from vsrc.baselines import CBFParams, cbf

AGREE = 1e-9
"""Agreement with the references, relative to ``max(1, |V_H|)``."""
FEAS = 1e-9
"""The feasibility qp2 promises: ``G u <= h + FEAS·(|g|_∞ + |h|)``, which is within
``FEAS·(1 + |h|)`` for rows with ``|g| <= 1``."""


def solve(G, h, v):
    G = np.ascontiguousarray(G, dtype=np.float64).reshape(-1, 2)
    h = np.ascontiguousarray(h, dtype=np.float64)
    act = np.full(2, -1, dtype=np.int64)
    ux, uy, n = cbf.qp2(G, h, G.shape[0], float(v[0]), float(v[1]), act)
    return np.array([ux, uy]), act[:n].copy()


def daqp_solve(G, h, v):
    m = G.shape[0]
    x, _f, flag, _info = daqp.solve(
        np.eye(2),
        -np.asarray(v, dtype=np.float64),
        np.ascontiguousarray(G, dtype=np.float64),
        np.ascontiguousarray(h, dtype=np.float64),
        np.full(m, -1e30),
        np.zeros(m, dtype=np.intc),
    )
    assert flag >= 1
    return np.asarray(x)


def check_kkt(G, h, v, u, act):
    """Feasible; ``u = V_H − Σ λ_k g_k`` over the reported rows with ``λ > 0``; those
    rows active; ``|u| <= |V_H|``."""
    v = np.asarray(v, dtype=np.float64)
    scale = max(1.0, float(np.hypot(*v)))
    nz = np.einsum("ij,ij->i", G, G) > 1e-24
    assert np.all((G @ u <= h + FEAS * (np.max(np.abs(G), axis=1) + np.abs(h)))[nz])
    assert np.hypot(*u) <= np.hypot(*v) * (1 + 1e-12) + 1e-12
    assert len(act) <= 2 and len(set(act.tolist())) == len(act)
    if len(act) == 0:
        np.testing.assert_allclose(u, v, atol=AGREE * scale, rtol=0)
        return
    A = G[act]  # (n, 2)
    np.testing.assert_allclose(A @ u, h[act], atol=AGREE * scale, rtol=0)
    if len(act) == 2:
        lam = np.linalg.solve(A.T, v - u)
    else:
        lam = np.array([(v - u) @ A[0] / (A[0] @ A[0])])
    assert np.all(lam > -AGREE * scale)
    # backward error: two nearly opposite rows at a sharp corner need huge multipliers
    big = 1.0 + float(np.max(np.abs(lam) * np.hypot(A[:, 0], A[:, 1])))
    np.testing.assert_allclose(u + A.T @ lam, v, atol=AGREE * scale * big, rtol=0)


def agree(G, h, v):
    u, act = solve(G, h, v)
    scale = max(1.0, float(np.hypot(*v)))
    exact = ref.qp_exact(np.asarray(v, dtype=np.float64), G, h)
    np.testing.assert_allclose(u, exact, atol=AGREE * scale, rtol=0)
    np.testing.assert_allclose(u, daqp_solve(G, h, v), atol=AGREE * scale, rtol=0)
    check_kkt(G, h, v, u, act)
    return u, act


def unit_rows(angles):
    a = np.asarray(angles, dtype=np.float64)
    return np.c_[np.cos(a), np.sin(a)]


# ------------------------------------------------------------------ random polygons
@pytest.mark.slow
def test_qp2_agrees_with_enumeration_and_daqp_on_random_polygons():
    rng = np.random.default_rng(11)
    n_act = [0, 0, 0]
    for _ in range(3000):
        m = int(rng.integers(1, 33))
        G = unit_rows(rng.uniform(0, 2 * np.pi, m)) * rng.uniform(0.5, 2.0, (m, 1))
        h = rng.uniform(0, 3, m) * (rng.random(m) > 0.2)  # a fifth through the origin
        v = rng.uniform(-7, 7, 2)
        _, act = agree(G, h, v)
        n_act[len(act)] += 1
    assert min(n_act) > 100  # all three cases exercised


@pytest.mark.slow
def test_qp2_agrees_on_the_filters_own_constraint_rows():
    """The rows ``cbf.constraints`` builds on random scenes (pruned, as the filter
    solves them), and the unpruned sector rows of the reference."""
    rng = np.random.default_rng(5)
    p = CBFParams()
    solved = 0
    for _ in range(400):
        pts = rng.uniform(-2, 2, (int(rng.integers(1, 60)), 2))
        pts = pts[np.hypot(pts[:, 0], pts[:, 1]) > 0.22]
        stick = rng.uniform(-1, 1, 2)
        vel = rng.uniform(-4, 4, 2)
        vh, G, h, _ids, _dmin, _b = cbf.constraints(stick, (0, 0), vel, pts, p)
        if G.shape[0] and np.any(G @ vh > h):
            agree(G, h, vh)
            solved += 1
        G2, h2 = ref.cbf_constraints((0, 0), vel, pts, p)
        if G2.shape[0]:
            agree(G2, h2, vh)
    assert solved > 150


# -------------------------------------------------------------------- degeneracies
def test_qp2_zero_command_and_feasible_command():
    G = unit_rows([0.0, 1.0, 2.5])
    h = np.array([0.0, 0.3, 1.0])
    u, act = solve(G, h, (0.0, 0.0))
    assert u.tolist() == [0.0, 0.0] and len(act) == 0
    u, act = solve(G, h, (-1.0, -0.2))  # inside: V_H itself
    assert u.tolist() == [-1.0, -0.2] and len(act) == 0
    u, act = solve(G[:0], h[:0], (3.0, 4.0))  # no constraints
    assert u.tolist() == [3.0, 4.0] and len(act) == 0


def test_qp2_one_constraint_and_lines_through_the_origin():
    u, act = agree(np.array([[1.0, 0.0]]), np.array([2.0]), (5.0, 1.0))
    np.testing.assert_allclose(u, [2.0, 1.0], atol=1e-15)
    assert act.tolist() == [0]
    u, act = agree(unit_rows([0.0, np.pi / 2]), np.zeros(2), (5.0, 1.0))
    np.testing.assert_allclose(u, [0.0, 0.0], atol=1e-15)
    assert act.tolist() == [0, 1]
    u, act = agree(unit_rows([0.0, np.pi / 2]), np.zeros(2), (5.0, -1.0))  # slides
    np.testing.assert_allclose(u, [0.0, -1.0], atol=1e-15)
    assert act.tolist() == [0]
    rng = np.random.default_rng(2)
    for _ in range(300):  # all rows through the origin: a cone
        m = int(rng.integers(1, 10))
        agree(unit_rows(rng.uniform(0, 2 * np.pi, m)), np.zeros(m), rng.uniform(-5, 5, 2))


def test_qp2_duplicate_parallel_and_opposite_rows():
    rng = np.random.default_rng(3)
    for _ in range(500):
        m = int(rng.integers(1, 6))
        G = unit_rows(rng.uniform(0, 2 * np.pi, m))
        h = rng.uniform(0, 2, m)
        k = int(rng.integers(0, m))
        G = np.vstack([G, G[k], G[k], 2.0 * G[k], -G[k], G[k]])  # copies, scaled, opposite
        h = np.concatenate([h, [h[k], h[k] + 0.5, 2.0 * h[k], rng.uniform(0, 2), 0.0]])
        _, act = agree(G, h, rng.uniform(-6, 6, 2))
        assert len(act) <= 2


def test_qp2_skips_zero_rows():
    G = np.array([[0.0, 0.0], [1.0, 0.0], [1e-14, -1e-14], [0.0, 1.0]])
    h = np.array([0.0, 1.0, 0.0, 2.0])
    u, act = solve(G, h, (3.0, 3.0))
    np.testing.assert_allclose(u, [1.0, 2.0], atol=1e-15)
    assert sorted(act.tolist()) == [1, 3]
    u, act = solve(G[[0, 2]], h[[0, 2]], (3.0, 3.0))  # only zero rows: unconstrained
    assert u.tolist() == [3.0, 3.0] and len(act) == 0


@pytest.mark.parametrize("eps", [1e-3, 1e-6, 1e-9])
def test_qp2_nearly_parallel_rows(eps):
    rng = np.random.default_rng(int(-math.log10(eps)))
    for _ in range(300):
        a = rng.uniform(0, 2 * np.pi)
        G = unit_rows([a, a + eps, a - 2 * eps, rng.uniform(0, 2 * np.pi)])
        h = np.array([1.0, 1.0 + rng.uniform(0, 1e-3), 1.0, rng.uniform(0, 2)])
        v = rng.uniform(-6, 6, 2)
        u, act = solve(G, h, v)
        check_kkt(G, h, v, u, act)
        # qp2's answer is KKT-certified (above). The enumeration accepts candidates up
        # to 1e-9 outside a row, which at angle eps moves its corner by ~1e-9/eps (at
        # 1e-9 it took a corner 5e-10 outside a row, 9e-9 from qp2's certified point),
        # and DAQP stops within its primal tolerance (1e-6; 2e-7 outside a row here)
        exact = ref.qp_exact(v, G, h)
        tol = AGREE * max(1.0, np.hypot(*v)) * max(1.0, 1e-7 / eps)
        np.testing.assert_allclose(u, exact, atol=tol, rtol=0)
        np.testing.assert_allclose(u, daqp_solve(G, h, v), atol=1e-6, rtol=0)


@pytest.mark.slow
def test_qp2_thirty_two_constraints():
    """The filter's largest case: all 32 sector rows, every sector occupied."""
    S = 16
    w = 2 * np.pi / S
    rng = np.random.default_rng(4)
    G = unit_rows(np.r_[np.arange(S) * w, (np.arange(S) + 0.5) * w])
    for _ in range(500):
        b = rng.uniform(0, 4, S) * (rng.random(S) > 0.1)
        h = np.r_[np.minimum(b, np.roll(b, 1)), b * math.cos(w / 2)]
        v = rng.uniform(-1, 1, 2) * 5
        agree(G, h, v)


def test_qp2_nearly_duplicate_rows_found_by_hypothesis():
    """x ≤ 0, x ≤ 1e-9 and a line through the origin at 3 rad: the optimum is the
    origin (the enumeration's 1e-9 tolerance takes the corner (1e-9, 7e-9))."""
    G = unit_rows([0.0, 3.0, 0.0])
    h = np.array([0.0, 0.0, 1e-9])
    u, act = solve(G, h, (0.0, 1.0))
    check_kkt(G, h, (0.0, 1.0), u, act)
    np.testing.assert_allclose(u, [0.0, 0.0], atol=1e-15)
    assert sorted(act.tolist()) == [0, 1]


def test_qp2_fail_safe_on_an_empty_polygon():
    """Not a case the filter meets (its h >= 0): with no feasible candidate, (0, 0)."""
    G = np.array([[1.0, 0.0], [-1.0, 0.0]])
    h = np.array([-1.0, -1.0])  # x <= -1 and x >= 1
    u, act = solve(G, h, (2.0, 0.0))
    assert u.tolist() == [0.0, 0.0] and len(act) == 0


# ------------------------------------------------------------------ property tests
angles = st.floats(0.0, 2 * math.pi, allow_nan=False)
bounds = st.one_of(st.just(0.0), st.floats(0.0, 5.0, allow_nan=False))
commands = st.tuples(st.floats(-8, 8, allow_nan=False), st.floats(-8, 8, allow_nan=False))


@settings(max_examples=400, deadline=None)
@given(rows=st.lists(st.tuples(angles, bounds), min_size=1, max_size=32), v=commands)
def test_qp2_is_feasible_optimal_and_reports_its_active_set(rows, v):
    G = unit_rows([a for a, _ in rows])
    h = np.array([b for _, b in rows])
    u, act = solve(G, h, v)
    check_kkt(G, h, v, u, act)  # the certificate: u is the optimum
    assert_agrees_with_enumeration(G, h, v, u)


def assert_agrees_with_enumeration(G, h, v, u):
    """Agreement with ``ref.qp_exact`` to ``AGREE``, or else the enumeration's answer
    ``e`` is no feasible point cheaper than ``u``. ``u`` is proved optimal by
    :func:`check_kkt`; the enumeration takes candidates up to 1e-9 outside a row and
    drops corners with ``|det| <= 1e-12``, so on nearly parallel or tiny rows (found
    by hypothesis: x ≤ 0 with x ≤ 1e-9; two lines through the origin 1.2e-7 rad apart)
    it can return a point outside the polygon, cheaper than the optimum and 1e-7 from
    it, or miss the optimal corner."""
    v = np.asarray(v, dtype=np.float64)
    e = ref.qp_exact(v, G, h)
    scale = max(1.0, float(np.hypot(*v)))
    if np.all(np.abs(u - e) <= AGREE * scale):
        return
    nz = np.einsum("ij,ij->i", G, G) > 1e-24
    e_feasible = np.all((G @ e <= h)[nz])  # exactly: rows may be tiny (|g| = 1e-6)
    cheaper = np.sum((e - v) ** 2) < np.sum((u - v) ** 2) - AGREE * scale**2
    assert not (e_feasible and cheaper), (u, e)


@settings(max_examples=200, deadline=None)
@given(
    rows=st.lists(st.tuples(angles, bounds), min_size=1, max_size=6),
    dup=st.integers(0, 5),
    v=commands,
)
def test_qp2_with_repeated_rows(rows, dup, v):
    rows = rows + [rows[dup % len(rows)]] * 2
    G = unit_rows([a for a, _ in rows])
    h = np.array([b for _, b in rows])
    u, act = solve(G, h, v)
    check_kkt(G, h, v, u, act)
    assert_agrees_with_enumeration(G, h, v, u)
    # not against DAQP: on such inputs it stops within its primal tolerance (1e-6 on a
    # row), which can be further in position (it returned V_H = (1e-6, 0) against
    # x <= 0, and (0, 4.0e-6) for the corner (-1e-6, 8.0e-6) of rows 0.125 rad apart)
    x = daqp_solve(G, h, v)
    assert np.max(G @ x - h) <= cbf.SOLVER_TOL


# ----------------------------------------------------- compiled callers, the filter
@njit(cache=False)
def _loop(G, h, m, vs, out):
    act = np.zeros(2, dtype=np.int64)
    for t in range(vs.shape[0]):
        ux, uy, _n = cbf.qp2(G, h, m, vs[t, 0], vs[t, 1], act)
        out[t, 0] = ux
        out[t, 1] = uy


def test_qp2_is_callable_from_compiled_code():
    G = unit_rows([0.0, 0.5, 2.0])
    h = np.array([1.0, 0.5, 0.0])
    vs = np.random.default_rng(0).uniform(-5, 5, (50, 2))
    out = np.empty_like(vs)
    _loop(G, h, 3, vs, out)
    for t in range(50):
        np.testing.assert_array_equal(out[t], solve(G, h, vs[t])[0])


def test_solver_field():
    assert CBFParams().solver == "exact"
    assert CBFParams(solver="daqp").solver == "daqp"
    for bad in ["DAQP", "", None, 1]:
        with pytest.raises(ValueError, match="CBFParams.solver"):
            CBFParams(solver=bad)
    with pytest.raises(ValueError, match="CBFParams.n_sectors"):
        CBFParams(n_sectors=6, solver="daqp")


def test_filter_exact_and_daqp_give_the_same_commands_and_diagnostics():
    rng = np.random.default_rng(9)
    exact, dq = CBFParams(), CBFParams(solver="daqp")
    barrier = 0
    for _ in range(300):
        pts = rng.uniform(-2, 2, (40, 2))
        pts = pts[np.hypot(pts[:, 0], pts[:, 1]) > 0.25]
        stick, vel = rng.uniform(-1, 1, 2), rng.uniform(-4, 4, 2)
        c1, d1 = cbf.step(stick, (0, 0), vel, pts, exact)
        c2, d2 = cbf.step(stick, (0, 0), vel, pts, dq)
        np.testing.assert_allclose(c1, c2, atol=AGREE * 5, rtol=0)
        assert d1.reason == d2.reason
        assert d1.extra["n_constraints"] == d2.extra["n_constraints"]
        if d1.reason == "barrier":
            barrier += 1
            # DAQP's multipliers of ties may differ; the exact rows are active
            vh, G, h, ids, _, _ = cbf.constraints(stick, (0, 0), vel, pts, exact)
            rows = [int(np.nonzero(ids == k)[0][0]) for k in d1.extra["active"]]
            np.testing.assert_allclose(G[rows] @ c1, h[rows], atol=1e-9)
            assert 1 <= len(rows) <= 2
        # the daqp path still returns DAQP's own answer
        vh, G, h, _, _, _ = cbf.constraints(stick, (0, 0), vel, pts, dq)
        if d2.reason == "barrier":
            np.testing.assert_array_equal(c2, daqp_solve(G, h, vh))
    assert barrier > 100
