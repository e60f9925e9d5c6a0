"""vsrc.sim.lag3d: the lag vehicle in space equals the 2D lag when every z is 0."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc.sim.lag import LagParams
from vsrc.sim.lag3d import Lag3D
from vsrc.sim.plants import make_vehicle

DT = 0.01


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-8, 8), st.floats(-8, 8)), min_size=1, max_size=6),
    st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
    st.sampled_from(["lag", "lag:tau=0.3,delay=0.08", "lag:a_max=inf,j_max=inf,delay=0"]),
)
def test_with_z_zero_it_flies_as_the_2d_lag(legs, v0, spec):
    flat = make_vehicle(spec)
    space = Lag3D(flat.params)
    flat.reset(np.array([1.0, -2.0]), np.array(v0))
    space.reset(np.array([1.0, -2.0, 0.0]), np.array([*v0, 0.0]))
    for cx, cy in legs:
        for _ in range(30):
            p, v = flat.step(np.array([cx, cy]), DT)
            q, w = space.step(np.array([cx, cy, 0.0]), DT)
            assert np.abs(q[:2] - p).max() <= 1e-12 and np.abs(w[:2] - v).max() <= 1e-12
            assert q[2] == 0.0 and w[2] == 0.0


def test_the_vertical_is_one_more_axis():
    """A pure climb command is the 2D lag along x, turned to z (the lag is isotropic)."""
    params = LagParams(tau=0.2)
    flat = make_vehicle("lag:tau=0.2")
    space = Lag3D(params)
    flat.reset(np.zeros(2), np.zeros(2))
    space.reset(np.array([0.0, 0.0, 1.0]), np.zeros(3))
    for _ in range(80):
        p, v = flat.step(np.array([3.0, 0.0]), DT)
        q, w = space.step(np.array([0.0, 0.0, 3.0]), DT)
        assert abs(q[2] - 1.0 - p[0]) <= 1e-12 and abs(w[2] - v[0]) <= 1e-12
