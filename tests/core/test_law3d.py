"""The laws in 3D (docs/method.md §15): the compiled kernel against the plain
reference, the 2D law as the special case, the errors of mixed inputs, invariance
under rotation, and the paper's worked cases turned into a vertical plane."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc import Params, command, evaluate
from vsrc.core import _kernels3 as K3
from vsrc.core.law3d import _run3

from .reference3d import reference_command3

METHODS = ("C", "H", "R1", "R2", "R3")

coord = st.floats(-3, 3, allow_nan=False)
vec3 = st.tuples(coord, coord, coord)
stick3 = st.tuples(*(st.floats(-1.2, 1.2),) * 3)


def _kernel(method, P, p, V, Q, params=None):
    out = _run3(method, P, p, V, Q, params)
    return out[K3.VX : K3.VZ + 1]


@settings(max_examples=300, deadline=None)
@given(P=stick3, p=vec3, V=st.tuples(*(st.floats(-6, 6),) * 3),
       Q=st.lists(vec3, min_size=0, max_size=40), method=st.sampled_from(METHODS),
       latency=st.sampled_from([0.0, 0.2]))  # fmt: skip
def test_the_kernel_equals_the_full_scan_reference(P, p, V, Q, method, latency):
    params = Params(latency=latency)
    got = _kernel(method, P, p, V, np.array(Q).reshape(-1, 3), params)
    want, _ = reference_command3(method, P, p, V, Q, params)
    np.testing.assert_allclose(got, want, atol=1e-9, rtol=0)


@settings(max_examples=300, deadline=None)
@given(P=st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2)),
       p=st.tuples(coord, coord), V=st.tuples(st.floats(-6, 6), st.floats(-6, 6)),
       Q=st.lists(st.tuples(coord, coord), min_size=0, max_size=30),
       method=st.sampled_from(METHODS))  # fmt: skip
def test_with_every_z_zero_the_3d_law_is_the_2d_law(P, p, V, Q, method):
    Q2 = np.array(Q).reshape(-1, 2)
    Q3 = np.column_stack([Q2, np.zeros(len(Q2))])
    want = command(method, P, p, V, Q2)
    # the public 3D call goes to the 2D kernel: the same bits
    got = command(method, (*P, 0.0), (*p, 0.0), (*V, 0.0), Q3)
    assert got[2] == 0.0 and got[:2].tolist() == want.tolist()
    # and the 3D kernel itself agrees to 1e-12 (away from exact ties of set boundaries)
    np.testing.assert_allclose(_kernel(method, (*P, 0.0), (*p, 0.0), (*V, 0.0), Q3),
                               [*want, 0.0], atol=1e-12, rtol=0)  # fmt: skip


def _rotation(a, b, c):
    ca, sa, cb, sb, cc, sc = (math.cos(a), math.sin(a), math.cos(b), math.sin(b),
                              math.cos(c), math.sin(c))  # fmt: skip
    rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rx = np.array([[1, 0, 0], [0, cc, -sc], [0, sc, cc]])
    return rz @ ry @ rx


@settings(max_examples=150, deadline=None)
@given(P=st.tuples(*(st.floats(-0.57, 0.57),) * 3), V=st.tuples(*(st.floats(-4, 4),) * 3),
       Q=st.lists(vec3, min_size=1, max_size=20), method=st.sampled_from(("R1", "R2", "R3")),
       angles=st.tuples(*(st.floats(0, 2 * math.pi),) * 3))  # fmt: skip
def test_the_law_turns_with_the_world(P, V, Q, method, angles):
    """The law is the same in every frame (a stick inside the unit ball, |P| ≤ 0.57·√3 <
    1, so that the per-axis clip does not act after a rotation): rotating every input
    rotates the command."""
    rot = _rotation(*angles)
    Q = np.array(Q)
    base, _ = reference_command3(method, P, (0, 0, 0), V, Q)
    turned = _kernel(method, rot @ P, (0, 0, 0), rot @ V, Q @ rot.T)
    np.testing.assert_allclose(turned, rot @ base, atol=1e-7)


# the paper's worked cases (docs/method.md §5.3) in the x–z plane: 2D y becomes 3D z
CASES = [
    (
        (0.8, 0.3),
        (0, -0.1),
        (2, 0),
        [(x, y) for y in (-0.5, 0.5) for x in np.arange(-1, 3.0001, 0.25)],
    ),
    ((1, 0), (0, 0), (3, 0), [(1.2, 0), (1.2, 0.6), (0, -0.45)]),
    ((-0.6, 0.2), (0, 0), (0, 0), [(0.3, 0), (0.3, 0.3)]),
]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("case", range(3))
def test_the_papers_cases_in_a_vertical_plane(method, case):
    P, p, V, Q = CASES[case]
    up = lambda v: (v[0], 0.0, v[1])  # noqa: E731
    want = command(method, P, p, V, np.array(Q, dtype=float))
    got = command(method, up(P), up(p), up(V), np.array([up(q) for q in Q]))
    np.testing.assert_allclose(got, up(want), atol=1e-12)


def test_mixed_2d_and_3d_inputs_name_the_arguments():
    cases = [
        (((1, 0), (0, 0, 1), (0, 0, 0), None), "position and velocity are 3D but stick is 2D"),
        (((1, 0, 0), (0, 0), (0, 0, 0), None), "stick and velocity are 3D but position is 2D"),
        (((1, 0, 0), (0, 0), (0, 0), None), "stick is 3D but position and velocity are 2D"),
        (((1, 0, 0), (0, 0, 1), (0, 0, 0), [(1.0, 2.0)]),
         "stick and position and velocity are 3D but obstacles is 2D"),
        (((1, 0), (0, 0), (0, 0), [(1.0, 2.0, 3.0)]),
         "obstacles is 3D but stick and position and velocity are 2D"),
    ]  # fmt: skip
    for args, text in cases:
        with pytest.raises(ValueError, match=f"^{text}: give every input in 2D"):
            command("R3", *args)
        with pytest.raises(ValueError, match=f"^{text}"):
            evaluate("R3", *args)
    with pytest.raises(ValueError, match="obstacles must be finite"):
        command("R3", (1, 0, 0), (0, 0, 1), (0, 0, 0), [(1.0, np.nan, 3.0)])
    with pytest.raises(ValueError, match="stick must be finite"):
        command("R3", (1, np.inf, 0), (0, 0, 1), (0, 0, 0), [])
    # 2D calls keep their own messages
    with pytest.raises(ValueError, match=r"position must have shape \(2,\)"):
        command("R3", (1, 0), (0, 0, 0, 0), (0, 0), [])


def test_evaluate_in_3d_gives_the_frame_in_space():
    c = evaluate("R3", (1.0, 0.0, 0.5), (0, 0, 1), (1, 0, 0), [(0.0, 0.0, 1.5)])
    np.testing.assert_allclose(c.x_axis, (0, 0, 1), atol=1e-12)  # toward the ceiling point
    np.testing.assert_allclose(c.y_axis, (1, 0, 0), atol=1e-12)  # the stick's other part
    assert c.velocity.shape == (3,) and c.riskiest_point.tolist() == [0.0, 0.0, 1.5]
    assert 0 < c.risk_x <= 1 and c.risk_y == 0.0
    assert c.velocity[0] == pytest.approx(5.0) and c.velocity[2] < 2.5


# --- the pruned kernel (pass 1's tie band, pass 2's radius and boxes) ----------------------


def _scan(rng, n, p, spread):
    """``n`` points: half spread in a box around ``p``, half near it (members likely)."""
    far = p + rng.uniform(-spread, spread, (n // 2, 3))
    near = p + rng.normal(0.0, 0.5, (n - n // 2, 3))
    return np.ascontiguousarray(np.concatenate([far, near]))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.sampled_from([257, 1000, 3000]),
       method=st.sampled_from(["R1", "R2", "R3"]), speed=st.sampled_from([0.0, 1.0, 5.0]),
       latency=st.sampled_from([0.0, 0.5]))  # fmt: skip
def test_the_pruned_kernel_equals_the_full_scan_on_large_scans(seed, n, method, speed, latency):
    """Scans of hundreds to thousands of points, across several of the kernel's chunks:
    the command to 1e-9 and the discrete choices (risk, riskiest point, directional
    risks) exactly as the full scan makes them."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(-3, 3, 3)
    V = speed * rng.normal(size=3) / math.sqrt(3.0)
    P = rng.uniform(-1.0, 1.0, 3)
    Q = _scan(rng, n, p, 8.0)
    params = Params(latency=latency)
    got = evaluate(method, P, p, V, Q, params)
    want, diag = reference_command3(method, P, p, V, Q, params)
    np.testing.assert_allclose(got.velocity, want, atol=1e-9, rtol=0)
    assert got.risk == diag["risk"]
    if method != "R1" and diag["risk"] > 0:
        assert (got.risk_x, got.risk_y) == (diag["risk_x"], diag["risk_y"])
        assert np.array_equal(got.riskiest_point, diag["riskiest_point"])


def test_ties_in_d_o_go_to_the_first_point_as_in_the_full_scan():
    """Deep inside the capsule fl(|q - c| - R) is -R for a whole range of distances: a
    later point nearer the spine ties an earlier one in d_o and must lose to it (pass
    1's band keeps both; the least d2 alone would pick the later one)."""
    p = np.zeros(3)
    V = np.array([2.0, 0.0, 0.0])
    Q = np.array([[1e-3, 0.0, 1e-18], [2e-3, 0.0, 1e-20], [0.5, 2.0, 1.0]] * 100)
    assert math.sqrt(1e-36) - 0.2 == math.sqrt(1e-40) - 0.2 == -0.2  # a tie in d_o
    c = evaluate("R3", (1.0, 0.5, 0.0), p, V, Q)
    _, diag = reference_command3("R3", (1.0, 0.5, 0.0), p, V, Q)
    assert np.array_equal(c.riskiest_point, Q[0]) and np.array_equal(diag["riskiest_point"], Q[0])


def test_a_member_of_q_x_beyond_the_field_still_counts():
    """SPEC §5.4's warning in 3D: a point of Q_x with d_ox < d can have d_o beyond d.
    At rest (the region is the sphere, d = d_c = 0.3 m), q* 0.49 m behind the robot
    (x̂ = −x) and a point q = (0.47, 0.15, 0.1): its line along x̂ meets the sphere
    (|(0.15, 0.1)| = 0.18 <= R), d_o = |q| − R = 0.3034 m > d, yet d_ox = 0.47·(1 −
    R/|q|) = 0.2833 m < d. Pushing +x, R3 counts it: V = 5·0.2833/0.3; without it 5."""
    q = np.array([[-0.49, 0.0, 0.0], [0.47, 0.15, 0.1]])
    r = math.sqrt(0.47**2 + 0.15**2 + 0.1**2)
    assert r - 0.2 > 0.3 and 0.47 * (1 - 0.2 / r) < 0.3
    got = command("R3", (1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), q)
    assert got[0] == pytest.approx(5.0 * 0.47 * (1 - 0.2 / r) / 0.3, rel=1e-12)
    want, _ = reference_command3("R3", (1.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0), q)
    np.testing.assert_allclose(got, want, atol=1e-12)
    alone = command("R3", (1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), q[:1])
    assert alone[0] == pytest.approx(5.0)
