"""Hypothesis strategies for law inputs: random, and snapped to a coarse grid.

Snapped values make exact ties, points on the spine, sticks exactly at ``P_c`` and
zero velocities common instead of vanishingly rare.
"""

from hypothesis import strategies as st


def coordinate(lo: float, hi: float):
    return st.one_of(
        st.floats(lo, hi, allow_nan=False, allow_infinity=False),
        st.integers(int(lo * 4), int(hi * 4)).map(lambda k: k / 4),
    )


vectors = st.tuples(coordinate(-3.0, 3.0), coordinate(-3.0, 3.0))
sticks = st.tuples(coordinate(-1.25, 1.25), coordinate(-1.25, 1.25))
velocities = st.one_of(st.just((0.0, 0.0)), st.tuples(coordinate(-6.0, 6.0), coordinate(-6.0, 6.0)))
obstacle_lists = st.lists(vectors, min_size=0, max_size=40)
methods = st.sampled_from(["C", "H", "R1", "R2", "R3"])
