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
