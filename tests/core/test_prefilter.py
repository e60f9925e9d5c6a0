"""The kernel's prefilters and its allocation-free controller path are exact (issue 11).

Pass 1 computes ``sqrt`` and the division of ``C(q)`` only for the points of a chunk
that can matter: a chunk is skipped when its nearest point cannot beat the riskiest
point so far, and inside a chunk only points within ``t_m`` of the nearest one are
evaluated (``vsrc.core._kernels``, module docstring). Pass 2 over a scan keeps only
the points in two boxes around the capsule. These tests put points at each of those
thresholds (to the ulp), across chunk boundaries and in exact ties, and compare every
discrete choice with the full-scan reference bit for bit; they also drive
``RateController.step`` through the path that copies the scan inside the kernel.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.core import strategies as S
from tests.core.reference import reference_command
from vsrc import METHODS, Params, RateController, evaluate
from vsrc.core import _kernels as K
from vsrc.core.law import N_OUT

TOL = 1e-9
CHUNK = K.CHUNK


def check(method, stick, position, velocity, q, params=None):
    """The law equals the reference: risk and q* bit for bit, the command to 1e-9."""
    q = np.asarray(q, dtype=float).reshape(-1, 2)
    cmd = evaluate(method, stick, position, velocity, q, params)
    want, diag = reference_command(method, stick, position, velocity, q, params)
    np.testing.assert_allclose(cmd.velocity, want, rtol=0, atol=TOL)
    assert cmd.risk == diag["risk"]
    if method in ("R2", "R3") and diag["risk"] > 0:
        np.testing.assert_array_equal(cmd.riskiest_point, diag["riskiest_point"])
        np.testing.assert_array_equal(cmd.x_axis, diag["x_axis"])
    return cmd


def ulps(x: float, k: int) -> list[float]:
    """``x`` and its ``k`` floating-point neighbours on each side."""
    out, lo, hi = [x], x, x
    for _ in range(k):
        lo, hi = math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)
        out += [lo, hi]
    return out


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("velocity", [(0.0, 0.0), (2.0, 0.0), (0.3, -1.7)])
def test_points_at_the_edge_of_the_field_to_the_ulp(method, velocity):
    """C(q) > 0 flips at d_o = d: points there, ±8 ulps, alone and behind a far chunk."""
    speed = math.hypot(*velocity)
    R, d = 0.2, 0.3 + speed
    b = speed * speed / 70.0
    u = (-velocity[1] / speed, velocity[0] / speed) if speed else (0.0, 1.0)  # ⊥ spine
    for scale in ulps(R + d, 8):
        q = [(scale * u[0], scale * u[1])]
        check(method, (0.8, 0.3), (0.0, 0.0), velocity, q)
        far = [(50.0 + k, 50.0) for k in range(CHUNK + 3)]  # a chunk that is skipped
        check(method, (0.8, 0.3), (0.0, 0.0), velocity, far + q + far)
    # Beyond the spine's end, along it.
    if speed:
        for r in ulps(b + R + d, 8):
            check(method, (0.8, -0.3), (0.0, 0.0), velocity,
                  [(r * velocity[0] / speed, r * velocity[1] / speed)])  # fmt: skip


@pytest.mark.parametrize("method", ["R1", "R2", "R3"])
def test_tie_in_signed_distance_goes_to_the_lowest_index_not_the_nearest(method):
    """Deep inside the capsule fl(|q - c| - R) is the same for different |q - c|: the
    reference then takes the lowest index, although a later point is nearer. The chunk's
    nearest point must not hide the earlier one (the t_m bound)."""
    for a, b in [(1.2e-17, 0.5e-17), (1.2e-17, 0.0), (1e-9, 1e-9 * (1 - 2**-52))]:
        q = [(a, 0.0), (b, 0.0)]
        cmd = check(method, (1.0, 0.5), (0.0, 0.0), (0.0, 0.0), q)
        if method != "R1" and a < 1e-16:  # both have d_o = fl(a - R) = -R exactly
            assert cmd.riskiest_point.tolist() == [a, 0.0]
        # The same across a chunk boundary, and with the nearer point first.
        filler = [(40.0, 40.0)] * (CHUNK - 1)
        check(method, (1.0, 0.5), (0.0, 0.0), (0.0, 0.0), q[:1] + filler + q[1:])
        check(method, (1.0, 0.5), (0.0, 0.0), (0.0, 0.0), q[::-1] + filler + q)


@settings(max_examples=300, deadline=None)
@given(
    S.methods,
    S.sticks,
    S.vectors,
    S.velocities,
    st.tuples(st.floats(-2, 2), st.floats(-2, 2)),  # centre of a cluster of near-ties
    st.integers(1, 40),  # ulps between the cluster's points
    st.integers(0, 2**32 - 1),
)
def test_clusters_of_near_ties_across_chunks(method, stick, position, velocity, centre, k, seed):
    """Points a few ulps apart (d2 within the t_m band and just beyond it), shuffled into
    a cloud that spans several chunks, with exact duplicates: q* and every risk agree."""
    rng = np.random.default_rng(seed)
    cx, cy = centre
    cluster = [(cx, cy)]
    for _ in range(8):
        x, y = cluster[-1]
        for _ in range(k):
            x = math.nextafter(x, math.inf)
        cluster.append((x, y))
    cluster += cluster[:3]  # exact duplicates: lowest index wins
    cloud = rng.uniform(-6, 6, (int(rng.integers(0, 3 * CHUNK)), 2))
    q = np.concatenate([cloud, np.asarray(cluster)])
    q = q[rng.permutation(len(q))]
    check(method, stick, position, velocity, q)


@settings(max_examples=150, deadline=None)
@given(S.methods, S.sticks, S.vectors, S.velocities, st.integers(0, 2**32 - 1),
       st.sampled_from([1, CHUNK - 1, CHUNK, CHUNK + 1, 2 * CHUNK + 1, 1080]))  # fmt: skip
def test_large_random_scans_equal_the_reference(method, stick, position, velocity, seed, n):
    """Clouds of up to 1,080 points around the robot (many chunks; points on the
    spine's grid of quarter metres make ties common)."""
    rng = np.random.default_rng(seed)
    q = np.asarray(position) + rng.uniform(-3, 3, (n, 2))
    q[: n // 3] = np.round(q[: n // 3] * 4) / 4  # snapped: ties and points on the spine
    check(method, stick, position, velocity, q)
    check(method, stick, position, velocity, q, Params(margin=0.05, latency=0.1))


@pytest.mark.parametrize("method", ["R2", "R3"])
@pytest.mark.parametrize("stick", [(1.0, 0.4), (-1.0, -0.4), (0.3, -1.0)])
def test_points_at_the_edges_of_the_pass_2_boxes_to_the_ulp(method, stick):
    """At rest x̂ = (1, 0) from q* = (0.45, 0); the boxes end where d_ox = d (and d_oy =
    d): points in the slabs there, ±8 ulps, and on the slabs' own edges y = ±R."""
    R, d = 0.2, 0.3
    q = [(0.45, 0.0)]
    for x in ulps(R + d, 8) + ulps(-(R + d), 8):
        for y in ulps(R, 2) + ulps(-R, 2) + [0.0, 0.1]:
            q.append((x, y))
            q.append((y, x))
    check(method, stick, (0.0, 0.0), (0.0, 0.0), q)
    check(method, stick, (0.0, 0.0), (0.0, 0.0), q[:1] + [(60.0, 0.0)] * CHUNK + q[1:])


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning")  # the reference's d2
def test_non_finite_and_huge_points_in_any_chunk():
    """A bad point in a later chunk is still found (its row named); a finite point beyond
    1e154 m (d2 overflows) is not bad and has no risk."""
    q = np.full((3 * CHUNK, 2), 30.0)
    q[CHUNK + 5] = (1e200, 1e200)
    check("R3", (1.0, 0.0), (0.0, 0.0), (1.0, 0.0), q)
    q[2 * CHUNK + 7] = (np.nan, 0.0)
    with pytest.raises(ValueError, match=f"at row {2 * CHUNK + 7}"):
        evaluate("R3", (1.0, 0.0), (0.0, 0.0), (1.0, 0.0), q)
    q[2 * CHUNK + 7] = (0.0, -np.inf)
    ctl = RateController("R3")
    cmd = ctl.step((1.0, 0.0), (0.0, 0.0), (1.0, 0.0), q)
    assert cmd.status == "invalid-input" and cmd.detail.endswith(f"row {2 * CHUNK + 7}")


# --- the controller's allocation-free path --------------------------------------------


@pytest.mark.slow
@settings(max_examples=300, deadline=None)
@given(S.methods, S.sticks, S.vectors, S.velocities, S.obstacle_lists, st.integers(0, 2**32 - 1))
def test_step_with_an_array_scan_copied_in_the_kernel_equals_the_reference(
    method, stick, position, velocity, map_, seed
):
    """A float64 array scan takes the path where the kernel copies it into the held
    buffer while reading it; a list takes the converting path. Both equal the reference
    on map + scan, and so does the next step on the held copy."""
    rng = np.random.default_rng(seed)
    scan = np.asarray(position) + rng.uniform(-3, 3, (int(rng.integers(0, 2 * CHUNK)), 2))
    union = np.concatenate([np.asarray(map_, dtype=float).reshape(-1, 2), scan])
    want, diag = reference_command(method, stick, position, velocity, union)
    ctl = RateController(method, obstacles=map_)
    out = np.empty(N_OUT)
    for given_scan in (scan.copy(), scan.tolist()):
        status = ctl.step_into(out, stick, position, velocity, given_scan)
        assert status == "ok"
        np.testing.assert_allclose(out[:2], want, rtol=0, atol=TOL)
        assert out[K.RISK] == diag["risk"]
        if isinstance(given_scan, np.ndarray):
            given_scan[:] = 1e6  # the caller reuses its buffer: the held copy is unchanged
        cmd = ctl.step(stick, position, velocity)  # the held scan
        np.testing.assert_allclose(cmd.velocity, want, rtol=0, atol=TOL)


def test_a_scan_taken_on_a_step_that_does_not_run_the_law_is_still_copied():
    """Stale data and invalid input stop before the kernel: the scan is held all the
    same (as before), a copy made at once, not a reference to the caller's buffer."""
    wall = np.column_stack([np.full(301, 0.3), np.linspace(-1.5, 1.5, 301)])
    want = evaluate("H", (1.0, 0.0), (0.0, 0.0), (0.0, 0.0), wall).risk
    assert want > 0.6  # 2/3 (d_o = 0.1 m, d = 0.3 m)
    ctl = RateController("R3", max_data_age=0.1)
    scan = wall.copy()
    cmd = ctl.step((1.0, 0.0), (0.0, 0.0), (0.0, 0.0), scan, t=1.0, scan_time=0.5)
    assert cmd.status == "stale-data"
    scan[:] = 1e6
    cmd = ctl.step((1.0, 0.0), (0.0, 0.0), (0.0, 0.0), t=1.0, override=True)  # H on the held scan
    assert cmd.status == "override" and cmd.risk == want

    ctl = RateController("R3")
    scan = wall.copy()
    cmd = ctl.step((1.0, 0.0), (0.0, 0.0), (1e300, 0.0), scan)
    assert cmd.status == "invalid-input"
    scan[:] = 1e6
    assert ctl.step((1.0, 0.0), (0.0, 0.0), (0.0, 0.0)).risk == want


def test_scan_buffer_grows_and_shrinks_and_every_layout_is_accepted():
    """Scans of changing length reuse one buffer; Fortran-ordered, read-only, float32
    and strided scans take the converting path with the same result."""
    rng = np.random.default_rng(5)
    ctl = RateController("R3", obstacles=rng.uniform(-4, 4, (500, 2)))
    for n in (10, 2000, 3, 0, 700, 2500):
        scan = rng.uniform(-2, 2, (n, 2))
        union = np.concatenate([rng.uniform(-4, 4, (0, 2)), scan])
        want = evaluate("R3", (0.7, -0.4), (0.1, 0.2), (1.0, 0.5), union)
        variants = [scan, np.asfortranarray(scan), scan.astype(np.float32).astype(float)]
        ro = scan.copy()
        ro.flags.writeable = False
        variants.append(ro)
        variants.append(np.repeat(scan, 2, axis=0)[::2])  # strided view
        for v in variants:
            RateController("R3").step((0.7, -0.4), (0.1, 0.2), (1.0, 0.5), v)
            got = RateController("R3").step((0.7, -0.4), (0.1, 0.2), (1.0, 0.5), v)
            np.testing.assert_allclose(got.velocity, want.velocity, rtol=0, atol=TOL)
        ctl.step((0.7, -0.4), (0.1, 0.2), (1.0, 0.5), scan)


def test_step_into_accepts_any_float64_out_and_refuses_nothing_new():
    """``out`` arrays of the kernel's type take the undispatched entry; a view with a
    stride takes numba's checked dispatch; the results are the same."""
    ctl = RateController("R2", obstacles=[(0.5, 0.1)])
    a = np.empty(N_OUT)
    b = np.empty(2 * N_OUT)[::2]
    assert ctl.step_into(a, (1.0, 0.0), (0.0, 0.0), (1.0, 0.0)) == "ok"
    assert ctl.step_into(b, (1.0, 0.0), (0.0, 0.0), (1.0, 0.0)) == "ok"
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("speed", [2.6e-77, 1e-77, 3e-77, 1e-160, 0.0])
def test_spines_so_short_that_one_over_L2_overflows(speed):
    """For L2 below 2^-1024 the prefilter's 1/L2 is inf: pass 1 falls back to the
    division for every point; tiny spines are still exact."""
    rng = np.random.default_rng(1)
    q = rng.uniform(-0.6, 0.6, (600, 2))
    q[:5] = [(0.0, 0.0), (1e-78, 0.0), (0.2, 0.0), (0.5, 0.0), (-0.5, 0.0)]
    for method in METHODS:
        check(method, (0.9, -0.2), (0.0, 0.0), (speed, speed / 3), q)


@settings(max_examples=200, deadline=None)
@given(S.methods, S.sticks, S.vectors, st.floats(0.05, 8.0), st.floats(0, 2 * math.pi),
       st.integers(0, 2**32 - 1))  # fmt: skip
def test_points_beside_a_long_spine_where_the_prefilters_t_differs(
    method, stick, position, speed, angle, seed
):
    """Points whose projection falls inside a long spine (0 < t < 1), where
    dot·(1/L2) and dot/L2 round differently: q* and the risks still agree."""
    rng = np.random.default_rng(seed)
    v = (speed * math.cos(angle), speed * math.sin(angle))
    b = speed * speed / 70.0
    along = rng.uniform(0, 1, 700) * b
    side = rng.uniform(-1.0, 1.0, 700)
    ux, uy = math.cos(angle), math.sin(angle)
    q = np.column_stack(
        [position[0] + along * ux - side * uy, position[1] + along * uy + side * ux]
    )
    check(method, stick, position, v, q)


def test_step_into_allocates_no_array_per_call_in_the_steady_state():
    """The documented allocation-free entry: with a reused ``out`` and a float64 scan,
    the traced peak memory of 200 steps stays below one copy of the scan (17 kB) and
    one output vector; ``step`` itself builds a Command (one list of floats; its arrays
    only when read) each call."""
    import tracemalloc

    rng = np.random.default_rng(2)
    scan = rng.uniform(-8, 8, (1080, 2))
    ctl = RateController("R3-RL", obstacles=rng.uniform(-8, 8, (2000, 2)))
    out = np.empty(N_OUT)
    for k in range(5):  # warm: buffers grown, entry compiled
        ctl.step_into(out, (0.8, 0.3), (0.0, 0.0), (2.0, 0.5), scan, t=0.01 * k)
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()
        for k in range(5, 205):
            status = ctl.step_into(out, (0.8, 0.3), (0.0, 0.0), (2.0, 0.5), scan, t=0.01 * k)
            assert status == "ok"
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    assert peak < 1024, peak


@pytest.mark.parametrize(
    ("args", "detail"),
    [
        (((math.nan, 0.0), (0.0, 0.0), (0.0, 0.0)), "stick must be finite, got [nan, 0.0]"),
        (((0.0, 0.0), (0.0, math.inf), (0.0, 0.0)), "position must be finite, got [0.0, inf]"),
        (((0.0, 0.0), (0.0, 0.0), (-math.inf, 0.0)), "velocity must be finite, got [-inf, 0.0]"),
        (((0.0, 0.0), (1e308, 1e308), (0.0, 0.0)), ""),  # finite: x - x == 0 even here
        (((0.0, 0.0), (0.0, 0.0), (1e300, 0.0)), "velocity is too large to square"),
    ],
)
def test_the_one_expression_check_of_three_float_tuples(args, detail):
    """Tuples of plain floats are checked in one expression (x - x is NaN for inf and
    NaN); a failure falls back to the per-vector check and its message."""
    cmd = RateController("R3").step(*args, np.zeros((0, 2)))
    if detail:
        assert cmd.status == "invalid-input" and cmd.detail.startswith(detail), cmd.detail
    else:
        assert cmd.status == "ok"
