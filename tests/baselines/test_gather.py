"""The map tree finds what reading every point finds (vsrc.baselines._gather)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc.baselines import _gather as G
from vsrc.baselines import ardupilot, cbf, px4
from vsrc.baselines._common import boundary_vectors, quadrant_bin
from vsrc.sim.sensors import sample_walls
from vsrc.sim.world import load_world

HALLWAY = sample_walls(load_world("hallway-1"))


def bins_of(width_deg: float):
    """``(bcos, bsin, per_q, nb)`` of bins of ``width_deg`` from 0°, PX4-style."""
    nb = int(round(360.0 / width_deg))
    bcos, bsin = boundary_vectors([j * width_deg for j in range(1, nb // 4)])
    return bcos, bsin, nb // 4, nb


BINNINGS = {
    "PX4 10°": bins_of(10.0),
    "PX4 7°": bins_of(7.0),
    "AP 45° sectors": (ardupilot.BCOS, ardupilot.BSIN, 2, ardupilot.NS),
    "CBF 16": (*cbf._boundaries(16), 4, 16),
    "CBF 4": (*cbf._boundaries(4), 1, 4),
    "one bin": (np.zeros(0), np.zeros(0), 0, 1),
}


def brute(points, px, py, bcos, bsin, per_q, nb, min_d, max_d):
    """Per bin the nearest accepted distance, reading every point (the filters' rule)."""
    best = np.full(nb, math.inf)
    for qx, qy in points:
        dx, dy = qx - px, qy - py
        r = math.sqrt(dx * dx + dy * dy)
        if r > min_d and r < max_d:
            q, c = quadrant_bin(dx, dy, bcos, bsin)
            b = (q * per_q + c) % nb
            best[b] = min(best[b], r)
    return best


def search(tree, px, py, binning, min_d, max_d, seeds=None):
    bcos, bsin, per_q, nb = binning
    buf = np.empty((nb, 2))
    bmin = np.empty(nb)
    barg = np.full(nb, -1, dtype=np.int64) if seeds is None else seeds.copy()
    active = np.ones(nb, dtype=np.bool_)
    n = G.nearest_per_bin(
        buf, bmin, barg, active, bcos, bsin, per_q, *tree.args, px, py, min_d, max_d
    )
    return buf[:n], bmin, barg


def test_bin_of_is_quadrant_bin():
    rng = np.random.default_rng(0)
    d = rng.normal(size=(4000, 2))
    d[:500] = np.round(d[:500])  # on the axes and diagonals too
    for bcos, bsin, per_q, nb in BINNINGS.values():
        for dx, dy in d:
            q, c = quadrant_bin(dx, dy, bcos, bsin)
            assert G.bin_of(dx, dy, bcos, bsin, per_q, nb) == (q * per_q + c) % nb


def test_the_tree_partitions_the_points_into_boxes():
    tree = G.MapTree.build(HALLWAY)
    assert sorted(map(tuple, tree.points)) == sorted(map(tuple, HALLWAY))
    leaves = np.flatnonzero(tree.child0 == tree.child1)
    covered = np.zeros(len(tree), dtype=int)
    for k in range(tree.start.shape[0]):
        pts = tree.points[tree.start[k] : tree.end[k]]
        x0, x1, y0, y1 = tree.box[k]
        assert pts.shape[0] > 0
        assert (pts[:, 0] >= x0).all() and (pts[:, 0] <= x1).all()
        assert (pts[:, 1] >= y0).all() and (pts[:, 1] <= y1).all()
        kids = range(tree.child0[k], tree.child1[k])
        if len(kids):  # the children split the node's run of points, in order
            assert tree.start[kids[0]] == tree.start[k] and tree.end[kids[-1]] == tree.end[k]
            for a, b in zip(kids, kids[1:], strict=False):
                assert tree.end[a] == tree.start[b]
    for k in leaves:
        covered[tree.start[k] : tree.end[k]] += 1
    assert (covered == 1).all()  # every point in exactly one leaf
    roots = range(tree.n_roots)
    assert tree.start[roots[0]] == 0 and tree.end[roots[-1]] == len(tree)
    assert len(G.MapTree.build(np.zeros((0, 2)))) == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", BINNINGS)
def test_nearest_per_bin_on_the_hallway(name):
    binning = BINNINGS[name]
    tree = G.MapTree.build(HALLWAY)
    rng = np.random.default_rng(1)
    seeds = None
    for px, py in np.column_stack([rng.uniform(-2, 20, 60), rng.uniform(-2, 10, 60)]):
        for min_d, max_d in ((0.0, 8.0), (0.0, 1.7), (-1.0, 0.56), (0.3, 3.0)):
            pts, bmin, barg = search(tree, px, py, binning, min_d, max_d, seeds)
            want = brute(HALLWAY, px, py, *binning, min_d, max_d)
            assert np.array_equal(bmin, want)
            assert pts.shape[0] == np.isfinite(want).sum()
            # the points given are map points realising each bin's minimum
            got = brute(pts, px, py, *binning, min_d, max_d)
            assert np.array_equal(got, want)
            seeds = barg  # the next search starts from these answers


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.sampled_from(list(BINNINGS)),
    st.integers(1, 400),
    st.floats(0.0, 5.0),
    st.booleans(),
)
def test_nearest_per_bin_on_random_points(seed, name, n, max_d, snap):
    binning = BINNINGS[name]
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-3, 3, (n, 2))
    if snap:  # duplicates, collinear runs and points on bin edges
        pts = np.round(pts * 4) / 4
    tree = G.MapTree.build(pts)
    px, py = (0.0, 0.0) if snap else tuple(rng.uniform(-4, 4, 2))
    seeds = rng.integers(-1, n, binning[3])  # any seeds give the same minima
    for min_d in (-1.0, 0.0, 0.5):
        _, bmin, _ = search(tree, px, py, binning, min_d, max_d, seeds)
        assert np.array_equal(bmin, brute(pts, px, py, *binning, min_d, max_d))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.0, 3.0), st.floats(0.01, 1.0))
def test_in_region_holds_every_point_of_the_disc_and_capsule(seed, radius, width):
    rng = np.random.default_rng(seed)
    pts = np.round(rng.uniform(-5, 5, (300, 2)), 2)
    tree = G.MapTree.build(pts)
    px, py = rng.uniform(-5, 5, 2)
    ex, ey = rng.uniform(-6, 6, 2)
    buf = np.empty((300, 2))
    n = G.in_region(buf, *tree.args, px, py, radius, ex, ey, width)
    got = set(map(tuple, buf[:n]))
    assert len(got) <= n <= 300
    seg = np.array([ex - px, ey - py])
    for q in pts:
        d = q - (px, py)
        t = np.clip(d @ seg / max(seg @ seg, 1e-300), 0, 1)
        if np.hypot(*d) <= radius or np.hypot(*(d - t * seg)) <= width:
            assert tuple(q) in got


def test_px4_bins_of_any_increment_are_its_own():
    """The PX4 filter's kernel bins as bin_of does, for every increment it accepts."""
    for inc in (10.0, 5.0, 7.5, 15.0, 45.0):
        p = px4.PX4Params(INTERNAL_MAP_INCREMENT_DEG=inc)
        bcos, bsin = p.boundaries()
        nb = p.n_bins
        assert G.bin_of(1.0, 1e-9, bcos, bsin, nb // 4, nb) == 0
        rng = np.random.default_rng(2)
        pts = rng.uniform(-3, 3, (200, 2))
        want = brute(pts, 0.0, 0.0, bcos, bsin, nb // 4, nb, 0.0, 8.0)
        _, bmin, _ = search(G.MapTree.build(pts), 0.0, 0.0, (bcos, bsin, nb // 4, nb), 0.0, 8.0)
        assert np.array_equal(bmin, want)
