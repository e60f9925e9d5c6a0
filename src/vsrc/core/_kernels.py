"""Compiled kernel of the five laws (docs/method.md §3–5): one call per control tick.

The kernel walks the obstacle points in two passes. Pass 1 finds every point's risk
``C(q)`` as the reference computes it, and so the overall risk ``C_r`` and the
riskiest point ``q*``, which fixes the local frame. Pass 2 (R2 and R3 only) computes
the directional risks. Points come from two sources, evaluated as one list: a
*scan* array (index ``n_map + j``) and a *static map* stored in a uniform grid
(:mod:`vsrc.core.index`, original index kept for the tie-break); of the map, only
the cells that can matter are visited. :func:`evaluate` is the public entry;
:func:`evaluate_packed` is the same law with its scalars in one array, no
allocation, and the copy of a new scan made while it is read (the controller's).

Every quantity that decides a discrete choice (``C(q) > 0``, the argmax and its
tie-break, set membership, sides, clipping) is computed with exactly the
arithmetic of the plain reference in ``tests/core/reference.py``, so the two agree
bit for bit on those choices and to rounding on the command. The loops over points
are written elementwise over chunks of CHUNK points so that LLVM vectorises them;
vector ``sqrt`` and division are correctly rounded, like their scalar forms, so
this changes no result. ``fastmath`` is never used.

The pass-1 prefilter, and why it is exact
-----------------------------------------
Write ``fl`` for a correctly rounded operation, ``u = 2^-53``. The reference's
risk of a point is ``C = fl(1 - fl(fl(fl(sqrt(d2)) - R) / d))`` with its squared
distance ``d2`` to the spine (``_d2``), then ``q*`` is the point greatest in the
order (C, then smaller ``d_o = fl(fl(sqrt(d2)) - R)``, then lower index).

1. *Monotonicity.* Each of ``sqrt``, ``- R``, ``/ d`` (d > 0) and ``1 -`` is
   monotone, and so is rounding to nearest; hence ``C`` and ``d_o`` are monotone
   functions of ``d2``: ``d2' >= d2`` gives ``C' <= C`` and ``d_o' >= d_o``, with
   no error term.
2. *The vectorised distance.* A chunk first computes, for every point, ``a2``: the
   reference's ``d2`` except that ``t`` is ``fl(dot·fl(1/L2))`` instead of
   ``fl(dot/L2)`` (``dot`` itself is computed identically). The two ``t`` differ
   by at most ``3.01u·|dot/L2|``, and by nothing once both are clipped to the same
   end, so by ``δt <= 6.1u`` after clipping (clipping is 1-Lipschitz; a raw value
   beyond 2 clips the same in both). Following the rounding through ``c = p +
   t·s``, ``q - c`` and the sum of squares: ``|sqrt(a2) - sqrt(d2)| <= 16u·A +
   5u·max(sqrt(a2), sqrt(d2))``, ``A = |px| + |py| + |sx| + |sy|``. The kernel
   uses ``E = 2^-40`` for the relative and ``M = E·(1 + A)`` for the absolute
   part, both over a thousand times the bound and the rounding of the few
   operations that apply them: ``lo(a2) = ((sqrt(a2)(1 - E) - M)⁺)²(1 - E) <= d2
   <= up(a2) = (sqrt(a2)(1 + E) + M)²(1 + E)``, and the same with ``a2`` and ``d2``
   swapped. (A point whose ``a2`` is not finite is either non-finite itself,
   reported as bad, or beyond 1e154 m, where ``C = 0``; it is never selected.)
3. *Skipping a chunk.* First, cheaper still: every spine point is within ``L/2``
   of the spine's midpoint ``o``, so ``|q - o| - L/2`` is a lower bound on ``q``'s
   distance to the spine; the chunk's least ``|q - o|²`` (three operations a point),
   less ``L/2`` and the slack ``E``, ``M`` (which also cover the rounding of ``o``
   and of the reference's ``d2``, item 2), bounds every point's ``d2`` from below,
   and the chunk is skipped by the test below without computing ``a2`` at all.
   Otherwise, let ``m`` be the chunk's least ``a2``. Every point has
   ``d2 >= lo(a2) >= lo(m)``, so by (1) its ``C`` is at most ``C(lo(m))``,
   computed the same way; if that is not above 0, or is below the best ``C`` so
   far, no point of the chunk could pass the reference's ``C > 0`` or change
   ``q*``: the chunk is skipped. Exactly the points the old full computation
   rejected are rejected; none that it kept.
4. *Ties inside a chunk.* Let ``k`` be the chunk's point of least exact ``d2``
   (``m_e``), ``s = fl(sqrt(m_e))``, and ``t_m = (s + δ)²`` with ``δ = 2^-40(s +
   R)``. A point with ``d2 > t_m`` has ``fl(sqrt(d2)) > s + δ(1 - 3u) - 3us``, and
   two values that round to the same ``d_o`` differ by at most ``2u(fl(sqrt(d2)) +
   R)`` before rounding; so its ``d_o`` is strictly greater than ``k``'s (for ``s +
   R = 0``: ``t_m = 0`` and any ``d2 > 0`` has ``d_o > 0``), and its ``C`` is not
   greater (1): ``k`` beats it in the order, so it cannot be ``q*``. Only the points
   with ``d2 <= t_m`` matter, and ``k`` is among them. As ``m_e <= up(m)`` and the
   computed ``t_m`` is monotone, every such point has ``a2 <= band = up(t_m(up(m)))``:
   the kernel runs the reference's exact arithmetic (``_d2`` with the division,
   ``sqrt``, ``C``, the comparison) on the points with ``a2 <= band`` only, a
   superset. In a typical chunk that is one point. This is what lets a later point
   of equal ``d_o`` but smaller ``d2`` lose to an earlier one, as in the reference
   (deep inside the capsule ``fl(|q - c| - R)`` is ``-R`` for a whole range).
   ``tests/core/test_prefilter.py`` puts points at each threshold to the ulp.

Non-finite points are found in every chunk, skipped or not, from ``|q - o|²`` (not
finite for a non-finite ``q``), so a bad point is always reported.

The pass-2 boxes for a scan
---------------------------
A point of ``Q_x`` outside the capsule has ``d_ox = |w·x̂| >= dist(q·x̂, [xlo,
xhi])``, the capsule's extent along x̂, because the boundary point ``b(q)`` lies in
the capsule. So if ``q·x̂`` is more than ``d`` outside that extent, ``C_x(q) = 0``;
likewise for ``Q_y`` along ŷ. Pass 2 over a scan therefore evaluates only the
points in ``Q_x`` with ``q·x̂`` within ``d + margin`` of the x̂ extent, or in ``Q_y``
with ``q·ŷ`` within ``d + margin`` of the ŷ extent (two boxes in the local frame);
the others add only zeros to the maxima. The margin (below) exceeds the rounding of
the projections of every point near a box, whose coordinates are bounded by
``|p| + L + 2R + d``; points far from the boxes are far beyond the rounding.

The pass-2 radius, and why pruning there is exact
-------------------------------------------------
Let ``R`` be the robot radius, ``d`` the field width and ``L`` the spine length.
Let ``q`` be in ``Q_x`` and outside the capsule, ``b(q)`` its closest boundary
point and ``w = q - b(q)``, so ``|w| = d_o(q)``. Both ``q·ŷ`` and ``b(q)·ŷ`` lie in
the capsule's extent along ``ŷ``, whose length is ``|(e - p)·ŷ| + 2R <= L + 2R``;
so ``|w·ŷ| <= L + 2R``. If ``C_x(q) > 0`` then ``|w·x̂| < d``, hence
``d_o² = (w·x̂)² + (w·ŷ)² < d² + (L + 2R)²``. So every point with ``C_x > 0``
(and, by symmetry, ``C_y > 0``) lies within ``r2 = R + sqrt(d² + (L + 2R)²)`` of
the spine, and points inside the capsule within ``R <= r2``; the others add only
zeros to the maxima. A margin ``m = 1e-9·(1 + |p| + L + R + d)`` [m], far above the
rounding error of these sums, keeps the computed test conservative. The bound is
needed: such a point can have ``d_o`` well beyond ``d`` (docs/method.md §5.4; a test pins one).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# The kernel's code of each law (the ``method`` argument of :func:`evaluate`).
C_CODE, H_CODE, R1_CODE, R2_CODE, R3_CODE = range(5)
METHOD_CODES = {"C": C_CODE, "H": H_CODE, "R1": R1_CODE, "R2": R2_CODE, "R3": R3_CODE}

# Layout of the kernel's output vector.
VX, VY, SCALE_X, SCALE_Y, RISK, RISK_X, RISK_Y = range(7)
XAX, YAX, QSTAR = 7, 9, 11  # two slots each
HAS_QSTAR, BAD_ROW, LIMIT = 13, 14, 15  # LIMIT: the controller's rate-limit factor (1 here)
N_OUT = 16

CHUNK = 256  # points per vectorised block of pass 1
WORK = CHUNK + 1  # floats of scratch space the passes need


@njit(cache=True, inline="always", error_model="numpy")
def _closest(qx, qy, px, py, sx, sy, L2):
    """Closest point of the spine ``p + t·s`` (t in [0, 1]) to ``q``."""
    if L2 > 0.0:
        t = ((qx - px) * sx + (qy - py) * sy) / L2
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
        return px + t * sx, py + t * sy
    return px, py


@njit(cache=True, inline="always", error_model="numpy")
def _clip01(v):
    if v < 0.0:
        return 0.0
    if v > 1.0:
        return 1.0
    return v


@njit(cache=True, error_model="numpy", inline="always")
def _pass1(pts, dst, ids, lo, hi, offset, geom, state, work):
    """Risk of every point of ``pts[lo:hi]``; returns the updated ``state``.

    ``state`` is (best C, its d_o, its index, q*x, q*y, first bad index). A point's
    index is ``ids[k]`` if ``ids`` is non-empty, else ``offset + k``. ``geom`` is
    (px, py, sx, sy, L2, R, d, r2²). If ``dst`` is not empty, ``pts[lo:hi]`` is copied into
    ``dst[lo:hi]`` on the way (the controller's held scan: one pass over memory).
    ``work`` is a scratch array of WORK floats.

    Each chunk first computes, vectorised, every point's squared distance to the
    spine with ``t`` from a multiplication by ``1/L2`` instead of the reference's
    division (``a2``, within a proven bound of the reference's ``d2``), and the
    chunk's minimum; it is skipped when even a lower bound on its nearest point's
    ``d2`` cannot beat q*; otherwise only the points whose ``a2`` is within the band
    of the nearest get the reference's exact arithmetic (module docstring, "the
    pass-1 prefilter", proves both steps exact).
    """
    px, py, sx, sy, L2, R, d, r2sq = geom
    best_c, best_do, best_i, qsx, qsy, bad = state
    use_ids = ids.shape[0] > 0
    copy = dst.shape[0] > 0
    den = L2 if L2 > 0.0 else 1.0  # L2 == 0: the spine is the point p, t = 0
    tmax = 1.0 if L2 > 0.0 else 0.0
    inv = 1.0 / den
    if not (inv < np.inf):  # L2 below 2^-1024: the prefilter's t is the exact one
        inv = np.nan
    E = _REL
    M = _REL * (1.0 + abs(px) + abs(py) + abs(sx) + abs(sy))  # [m]
    mx = px + 0.5 * sx  # the spine's midpoint
    my = py + 0.5 * sy
    half = 0.5 * math.sqrt(L2) * (1.0 + E) + M  # [m], at least half the spine's length
    bd2 = work[:CHUNK]
    bits = work.view(np.int64)  # a2's memory: a2 >= +0 orders like its bit pattern
    flat = pts.reshape(pts.shape[0] * 2)  # x0, y0, x1, y1, ...: a view
    hflat = dst.reshape(dst.shape[0] * 2)
    for c0 in range(lo, hi, CHUNK):
        n = min(c0 + CHUNK, hi) - c0
        g = flat[2 * c0 : 2 * (c0 + n)]  # a 1-D chunk: LLVM vectorises its strided loads
        if copy:
            h = hflat[2 * c0 : 2 * (c0 + n)]
            for k in range(2 * n):
                h[k] = g[k]
        # First the cheapest bound: the squared distance to the spine's midpoint
        # (every spine point is within L/2 of it), enough to skip most chunks.
        for j in range(n):  # elementwise: vectorised
            dx = g[2 * j] - mx
            dy = g[2 * j + 1] - my
            bd2[j] = dx * dx + dy * dy
        lo_b, hi_b = _minmax_bits(bits, n)
        if hi_b >= _INF_BITS:
            # a non-finite point (reported), or one beyond 1e154 m (C = 0): never selected
            for j in range(n):
                if not (bd2[j] < np.inf) and not (
                    math.isfinite(g[2 * j]) and math.isfinite(g[2 * j + 1])
                ):
                    i = ids[c0 + j] if use_ids else offset + c0 + j
                    if bad < 0 or i < bad:
                        bad = i
            lo_b = _minbits(bits, n)  # NaN sorts above inf
            if lo_b >= _INF_BITS:
                continue
        r = math.sqrt(_float(work, lo_b)) * (1.0 - E) - half - M
        if not _may_beat(r, E, R, d, best_c):
            continue
        # The chunk may matter: the vectorised distance to the spine itself.
        if inv == inv:
            for j in range(n):  # elementwise: vectorised, no division
                x = g[2 * j]
                y = g[2 * j + 1]
                t = ((x - px) * sx + (y - py) * sy) * inv
                t = min(max(t, 0.0), tmax)
                dx = x - (px + t * sx)
                dy = y - (py + t * sy)
                bd2[j] = dx * dx + dy * dy
        else:
            for j in range(n):
                bd2[j] = _d2(g[2 * j], g[2 * j + 1], px, py, sx, sy, den, tmax)
        lo_b = _minbits(bits, n)  # non-finite a2 (NaN, inf) sort above every finite one
        if lo_b >= _INF_BITS:
            continue
        # Skip the chunk if no point can have C > 0 and C >= best_c: C of a lower
        # bound on every point's d2, computed as each point's C(q) is (monotone).
        m = _float(work, lo_b)
        if not _may_beat(math.sqrt(m) * (1.0 - E) - M, E, R, d, best_c):
            continue
        # Band: the nearest point's d2 is at most m_hi; every point beyond t_m of it
        # is dominated by it; a point with a2 > band has d2 > t_m.
        r = math.sqrt(m) * (1.0 + E) + M
        s_m = math.sqrt(r * r * (1.0 + E))
        z = s_m + _TIE * (s_m + R)
        r = math.sqrt(z * z) * (1.0 + E) + M
        band = r * r * (1.0 + E)
        for j in range(n):
            if bd2[j] <= band:  # the exact arithmetic of the reference, for the few left
                x = g[2 * j]
                y = g[2 * j + 1]
                d2 = _d2(x, y, px, py, sx, sy, den, tmax)
                c = 1.0 - (math.sqrt(d2) - R) / d
                if c > 0.0 and min(c, 1.0) >= best_c:
                    c = min(c, 1.0)
                    d_o = math.sqrt(d2) - R
                    i = ids[c0 + j] if use_ids else offset + c0 + j
                    if c > best_c or d_o < best_do or (d_o == best_do and i < best_i):
                        best_c, best_do, best_i, qsx, qsy = c, d_o, i, x, y
    return best_c, best_do, best_i, qsx, qsy, bad


@njit(cache=True, inline="always", error_model="numpy")
def _d2(x, y, px, py, sx, sy, den, tmax):
    """Squared distance from ``(x, y)`` to the spine: the reference's operations."""
    t = ((x - px) * sx + (y - py) * sy) / den
    t = min(max(t, 0.0), tmax)
    dx = x - (px + t * sx)
    dy = y - (py + t * sy)
    return dx * dx + dy * dy


_REL = 2.0**-40  # relative (and, scaled by |p| + |s|, absolute) slack of the prefilter
_TIE = 2.0**-40  # width of the band of possible ties in d_o, relative to |q - c| + R


@njit(cache=True, inline="always", error_model="numpy")
def _minbits(bits, n):
    """Least of ``bits[:n] & _ABS_MASK``: for floats >= +0 (and NaN of either sign,
    which sorts above inf) the bit pattern of the least; an integer reduction, which
    LLVM vectorises (a float one it does not without fastmath)."""
    lo_b = _INF_BITS
    for j in range(n):
        lo_b = min(lo_b, bits[j] & _ABS_MASK)
    return lo_b


@njit(cache=True, inline="always", error_model="numpy")
def _minmax_bits(bits, n):
    """Least and greatest of ``bits[:n] & _ABS_MASK`` (see :func:`_minbits`)."""
    lo_b = _INF_BITS
    hi_b = np.int64(0)
    for j in range(n):
        b = bits[j] & _ABS_MASK
        lo_b = min(lo_b, b)
        hi_b = max(hi_b, b)
    return lo_b, hi_b


@njit(cache=True, inline="always", error_model="numpy")
def _may_beat(r, E, R, d, best_c):
    """Whether a point at least ``r`` [m] (``r`` a lower bound, possibly negative)
    from the spine could have C > 0 and C >= ``best_c``: C of the lower bound on its
    d2, ``((r)⁺)²(1 - E)``, computed as every point's C(q) is (monotone in d2)."""
    m_lo = r * r * (1.0 - E) if r > 0.0 else 0.0
    c_m = 1.0 - (math.sqrt(m_lo) - R) / d
    return c_m > 0.0 and min(c_m, 1.0) >= best_c


_ABS_MASK = np.int64(0x7FFFFFFFFFFFFFFF)
_INF_BITS = np.int64(0x7FF0000000000000)


@njit(cache=True, inline="always", error_model="numpy")
def _bits(work, v):
    """The bit pattern of the float ``v`` as an int64 (through ``work[WORK - 1]``)."""
    work[WORK - 1] = v
    return work.view(np.int64)[WORK - 1]


@njit(cache=True, inline="always", error_model="numpy")
def _float(work, b):
    """The float whose bit pattern is the int64 ``b`` (through ``work[WORK - 1]``)."""
    work.view(np.int64)[WORK - 1] = b
    return work[WORK - 1]


@njit(cache=True, inline="always", error_model="numpy")
def _directional(qx, qy, geom, frame, inv_d, acc):
    """Add point ``q`` (outside the capsule) to ``acc`` = (max C_x on the +x̂ and −x̂
    sides, max C_y on the +ŷ and −ŷ sides) if it is in ``Q_x`` or ``Q_y``."""
    px, py, sx, sy, L2, R, d, r2sq = geom
    xx, xy, yx, yy, xlo, xhi, ylo, yhi = frame
    rxp, rxn, ryp, ryn = acc
    proj_y = qx * yx + qy * yy
    proj_x = qx * xx + qy * xy
    in_qx = ylo <= proj_y <= yhi
    in_qy = xlo <= proj_x <= xhi
    if not (in_qx or in_qy):
        return acc
    cx, cy = _closest(qx, qy, px, py, sx, sy, L2)
    dx = qx - cx
    dy = qy - cy
    # w = q - b(q), b(q) the closest boundary point; dist > R: no candidate is
    # inside. Here (unlike pass 1) no discrete choice hangs on the last bit, so
    # one division serves both axes: C_x, C_y differ from the reference's by ulps.
    f = R / math.sqrt(dx * dx + dy * dy)
    wx = qx - (cx + dx * f)
    wy = qy - (cy + dy * f)
    if in_qx:
        wl = wx * xx + wy * xy
        c = _clip01(1.0 - abs(wl) * inv_d)
        if wl > 0.0:
            rxp = max(rxp, c)
        else:
            rxn = max(rxn, c)
    if in_qy:
        wl = wx * yx + wy * yy
        c = _clip01(1.0 - abs(wl) * inv_d)
        if wl > 0.0:
            ryp = max(ryp, c)
        else:
            ryn = max(ryn, c)
    return rxp, rxn, ryp, ryn


@njit(cache=True, error_model="numpy")
def _pass2(gpts, cand, nc, geom, frame, acc):
    """Directional risks (see :func:`_directional`) over the map candidates
    ``gpts[cand[:nc]]``, none of them inside the capsule, added to ``acc``.

    ``frame`` is (x̂x, x̂y, ŷx, ŷy, Q_y extent lo, hi along x̂, Q_x extent lo, hi along ŷ).
    A point in neither ``Q_x`` nor ``Q_y`` adds nothing and is passed over before
    the costly part.
    """
    inv_d = 1.0 / geom[6]
    for k in range(nc):
        i = cand[k]
        acc = _directional(gpts[i, 0], gpts[i, 1], geom, frame, inv_d, acc)
    return acc


@njit(cache=True, error_model="numpy")
def _scan_pass2(pts, geom, frame, reach, work, acc):
    """Directional risks over the scan points ``pts``, none of them inside the
    capsule, added to ``acc``; ``reach`` = d + margin [m].

    A second pass over the points (the first cannot know the frame): each chunk
    first tests, vectorised, whether a point lies in the box ``Q_x`` ∩ {``q·x̂``
    within ``reach`` of the capsule's extent along x̂} or the box ``Q_y`` ∩ {``q·ŷ``
    within ``reach`` of its extent along ŷ}; only those points get the exact
    arithmetic. The others add only zeros (module docstring, "pass 2 boxes").
    """
    xx, xy, yx, yy, xlo, xhi, ylo, yhi = frame
    inv_d = 1.0 / geom[6]
    # The boxes as centre ± half-width, widened by ``slack`` for the rounding of
    # ``|q·x̂ - centre|`` (a superset: _directional's own tests then decide).
    slack = 1e-9 * (1.0 + abs(xlo) + abs(xhi) + abs(ylo) + abs(yhi))
    cx = 0.5 * (xlo + xhi)
    cy = 0.5 * (ylo + yhi)
    hx = 0.5 * (xhi - xlo) + slack
    hy = 0.5 * (yhi - ylo) + slack
    hx2 = hx + reach
    hy2 = hy + reach
    flag = work.view(np.uint8)[:CHUNK]  # one byte a point, eight to a word
    words = work.view(np.int64)[: CHUNK // 8]
    flat = pts.reshape(pts.shape[0] * 2)
    for c0 in range(0, pts.shape[0], CHUNK):
        n = min(c0 + CHUNK, pts.shape[0]) - c0
        g = flat[2 * c0 : 2 * (c0 + n)]
        count = np.int64(0)
        for j in range(n):  # elementwise: vectorised
            ax = abs(g[2 * j] * xx + g[2 * j + 1] * xy - cx)
            ay = abs(g[2 * j] * yx + g[2 * j + 1] * yy - cy)
            f = np.uint8(((ay <= hy) & (ax <= hx2)) | ((ax <= hx) & (ay <= hy2)))
            flag[j] = f
            count += f
        if count == 0:
            continue
        for j in range(n, min(CHUNK, (n + 7) // 8 * 8)):
            flag[j] = 0
        for w in range((n + 7) // 8):  # eight points at a time: most words are zero
            if words[w] != 0:
                for j in range(8 * w, 8 * w + 8):
                    if flag[j] != 0:
                        acc = _directional(g[2 * j], g[2 * j + 1], geom, frame, inv_d, acc)
    return acc


@njit(cache=True, inline="always", error_model="numpy")
def _cell_range(lo, hi, origin, h, n):
    """Cells ``[i0, i1)`` of a grid axis of ``n`` cells that overlap ``[lo, hi]``.

    Clamped to ``[0, n]`` in floating point first, so far-away queries never
    overflow an integer; an empty range has ``i0 == i1``.
    """
    f0 = min(max((lo - origin) / h, 0.0), float(n))
    f1 = min(max((hi - origin) / h + 1.0, 0.0), float(n))
    i0 = int(math.floor(f0))
    i1 = int(math.floor(f1))
    if i1 < i0:
        i1 = i0
    return i0, i1


@njit(cache=True, inline="always", error_model="numpy")
def _cell_bound(gbox, c, px, py, sx, sy, L2, margin):
    """A lower bound [m] on the distance from any point of cell ``c`` to the spine.

    ``gbox[c]`` is the bounding box (x0, x1, y0, y1) of the cell's points; every point
    is within half its diagonal of its centre.
    """
    x0, x1, y0, y1 = gbox[c, 0], gbox[c, 1], gbox[c, 2], gbox[c, 3]
    cx = 0.5 * (x0 + x1)
    cy = 0.5 * (y0 + y1)
    half = 0.5 * math.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2)
    qx, qy = _closest(cx, cy, px, py, sx, sy, L2)
    return math.sqrt((cx - qx) ** 2 + (cy - qy) ** 2) - half - margin


@njit(cache=True, inline="always", error_model="numpy")
def _box_meets(gbox, c, ux, uy, lo, hi, margin):
    """Whether the projections on (ux, uy) of cell ``c``'s points can meet [lo, hi]."""
    x0, x1, y0, y1 = gbox[c, 0], gbox[c, 1], gbox[c, 2], gbox[c, 3]
    a = x0 * ux if ux >= 0 else x1 * ux
    b = x1 * ux if ux >= 0 else x0 * ux
    a += y0 * uy if uy >= 0 else y1 * uy
    b += y1 * uy if uy >= 0 else y0 * uy
    return a - margin <= hi and b + margin >= lo


@njit(cache=True, error_model="numpy")
def _map_pass1(gpts, gidx, gstart, gbox, gx0, gy0, gh, gnx, gny, geom, ex, ey, margin, st, work):
    """Pass 1 over the gridded map, exactly as over all its points but faster.

    Cells are visited in square rings around the robot's cell. A cell whose
    points are all at least ``lb`` from the spine has no point with risk above
    ``1 - (lb - R)/d``; it is skipped when that bound is below the best risk so
    far (a tie must still be visited, for the tie-break), and the ring loop stops
    when a whole ring is that far. ``lb`` is the distance from the cell's centre
    to the spine less its half-diagonal and the margin, so the bound holds (the box
    of the cell's own points, not the cell: far tighter for walls).
    """
    px, py, sx, sy, L2, R, d, r2sq = geom
    r1 = R + d + margin  # no point farther from the spine has C > 0
    ix0, ix1 = _cell_range(min(px, ex) - r1, max(px, ex) + r1, gx0, gh, gnx)
    iy0, iy1 = _cell_range(min(py, ey) - r1, max(py, ey) + r1, gy0, gh, gny)
    if ix0 >= ix1 or iy0 >= iy1:
        return st
    icx = int(math.floor(min(max((px - gx0) / gh, -1.0), float(gnx))))
    icy = int(math.floor(min(max((py - gy0) / gh, -1.0), float(gny))))
    last = max(icx - ix0, ix1 - 1 - icx, icy - iy0, iy1 - 1 - icy)
    spine = math.sqrt(L2)
    nodst = work[:0].reshape(0, 2)  # no copy (writeable: the map may be a constant)
    for ring in range(0, last + 1):
        # Every cell of this ring is at least (ring - 1)·gh from p.
        if ring >= 2 and 1.0 - ((ring - 1) * gh - spine - R - margin) / d < st[0]:
            break
        for iy in range(max(icy - ring, iy0), min(icy + ring, iy1 - 1) + 1):
            edge = iy == icy - ring or iy == icy + ring
            step = 1 if edge else 2 * ring
            ix = icx - ring
            while ix <= icx + ring:
                if ix0 <= ix < ix1:
                    c = iy * gnx + ix
                    lo = gstart[c]
                    hi = gstart[c + 1]
                    if hi > lo:
                        lb = _cell_bound(gbox, c, px, py, sx, sy, L2, margin)
                        if 1.0 - (lb - R) / d >= st[0]:
                            st = _pass1(gpts, nodst, gidx, lo, hi, 0, geom, st, work)
                ix += step if step > 0 else 1
    return st


@njit(cache=True, error_model="numpy")
def _map_candidates(gpts, gstart, gbox, gnx, ix0, ix1, iy0, iy1, geom, frame, r2, margin,
                    cand, nc):  # fmt: skip
    """Append to ``cand`` the map points in the ``Q_x`` or the ``Q_y`` slab, from the
    cells within ``r2`` of the spine whose points' box meets a slab; return the count."""
    px, py, sx, sy, L2, R, d, r2sq = geom
    xx, xy, yx, yy, xlo, xhi, ylo, yhi = frame
    for iy in range(iy0, iy1):
        for ix in range(ix0, ix1):
            c = iy * gnx + ix
            lo = gstart[c]
            hi = gstart[c + 1]
            if hi == lo:
                continue
            if not (
                _box_meets(gbox, c, yx, yy, ylo, yhi, margin)
                or _box_meets(gbox, c, xx, xy, xlo, xhi, margin)
            ):
                continue
            if _cell_bound(gbox, c, px, py, sx, sy, L2, margin) <= r2:
                for k in range(lo, hi):  # keep the points in a slab (same test as _pass2)
                    qx = gpts[k, 0]
                    qy = gpts[k, 1]
                    proj_y = qx * yx + qy * yy
                    proj_x = qx * xx + qy * xy
                    cand[nc] = k
                    nc += np.int64((ylo <= proj_y <= yhi) or (xlo <= proj_x <= xhi))
    return nc


@njit(cache=True, error_model="numpy")
def evaluate(out, law, Px, Py, px, py, vx, vy, scan):
    """Evaluate a law on the scan points and the gridded map, into ``out``.

    ``law`` is a :class:`vsrc.core.law.LawArgs`: the method code, the parameters
    ``(S_c, P_c, R, a_max, d_c, s_d, latency)`` — ``R`` the critical region's radius
    (robot radius plus margin) [m], ``latency`` the delay [s] whose flight distance
    lengthens the spine — and the map's :class:`~vsrc.core.index.GridArgs`: ``points``
    (N, 2) sorted by cell, ``ids`` their original indices, ``start`` (nx·ny + 1) the
    cell offsets, ``box`` (nx·ny, 4) each cell's points' bounding box (x0, x1, y0,
    y1), the grid origin ``x0, y0`` [m] and the cell size ``cell`` [m]. ``scan`` is
    (M, 2). ``out`` (N_OUT,) receives the result (see the layout constants);
    ``out[BAD_ROW] >= 0`` flags a non-finite point.
    """
    S_c, P_c, R, a_max, d_c, s_d, latency = law.params
    g = law.grid
    evaluate_args(out, law.code, Px, Py, px, py, vx, vy, S_c, P_c, R, a_max, d_c, s_d,
                   latency, scan, g.points, g.ids, g.start, g.box, g.x0, g.y0, g.cell, g.nx,
                   g.ny)  # fmt: skip


@njit(cache=True, error_model="numpy")
def evaluate_args(
    out, method, Px, Py, px, py, vx, vy, S_c, P_c, R, a_max, d_c, s_d, latency,
    scan, gpts, gidx, gstart, gbox, gx0, gy0, gh, gnx, gny,
):  # fmt: skip
    """:func:`evaluate` with the :class:`~vsrc.core.law.LawArgs` unpacked: what a compiled
    loop calls every tick after unpacking the bundle once (compiled apart: inlined into a
    function whose arguments are tuples, the law runs ~50 % slower)."""
    _evaluate(out, method, Px, Py, px, py, vx, vy, S_c, P_c, R, a_max, d_c, s_d, latency,
              scan, np.empty((0, 2)), gpts, gidx, gstart, gbox, gx0, gy0, gh, gnx, gny,
              np.empty(0, dtype=np.int64), np.empty(WORK))  # fmt: skip


# Layout of :func:`evaluate_packed`'s input vector ``inp``: the method code, the
# stick, position [m] and velocity [m/s], the law's parameters in :func:`evaluate`'s
# order, the map's grid (origin [m], cell [m], cells along x and y), then a slot the
# kernel sets to the candidate capacity it needed, then scratch space.
IN_CODE, IN_STICK, IN_POS, IN_VEL = 0, 1, 3, 5  # two slots each from IN_STICK on
IN_PARAMS = 7  # S_c, P_c, R, a_max, d_c, s_d, latency
IN_GRID = 14  # gx0, gy0, gh, gnx, gny
IN_NEED = 19
IN_WORK = 20
N_IN = IN_WORK + WORK


@njit(cache=True, error_model="numpy")
def evaluate_packed(out, inp, scan, hold, cand, gpts, gidx, gstart, gbox):
    """:func:`evaluate` with its scalars packed in ``inp`` and no allocation.

    ``inp`` (N_IN,) holds the scalars (layout ``IN_*``) and the scratch space;
    ``cand`` (int64) is the candidate buffer, reused; if it is too small the kernel
    allocates one for this call and sets ``inp[IN_NEED]`` to the size it needed (it
    always sets it), so the caller can grow its own. If ``hold`` is not empty
    (M, 2), ``scan`` is copied into it while it is read, and the law then reads
    the copy. Same results as :func:`evaluate`, bit for bit.
    """
    need = _evaluate(out, int(inp[IN_CODE]), inp[IN_STICK], inp[IN_STICK + 1], inp[IN_POS],
              inp[IN_POS + 1], inp[IN_VEL], inp[IN_VEL + 1], inp[IN_PARAMS], inp[IN_PARAMS + 1],
              inp[IN_PARAMS + 2], inp[IN_PARAMS + 3], inp[IN_PARAMS + 4], inp[IN_PARAMS + 5],
              inp[IN_PARAMS + 6], scan, hold, gpts, gidx, gstart, gbox, inp[IN_GRID],
              inp[IN_GRID + 1], inp[IN_GRID + 2], int(inp[IN_GRID + 3]), int(inp[IN_GRID + 4]),
              cand, inp[IN_WORK:])  # fmt: skip
    inp[IN_NEED] = need


_NO_PTS = np.zeros((0, 2))
_NO_INT = np.zeros(0, dtype=np.int64)
_NO_START = np.zeros(1, dtype=np.int64)
_NO_BOX = np.zeros((0, 4))


@njit(cache=True, error_model="numpy")
def evaluate_scan(out, inp, scan, hold):
    """:func:`evaluate_packed` without a map: four arguments (each array argument costs
    about 60 ns to pass from Python), no candidate buffer (it holds map points only).
    ``inp``'s grid slots are not read. Returns whether a scan point was bad
    (``out[BAD_ROW] >= 0``), so the caller need not read it back."""
    need = _evaluate(out, int(inp[IN_CODE]), inp[IN_STICK], inp[IN_STICK + 1], inp[IN_POS],
                     inp[IN_POS + 1], inp[IN_VEL], inp[IN_VEL + 1], inp[IN_PARAMS],
                     inp[IN_PARAMS + 1], inp[IN_PARAMS + 2], inp[IN_PARAMS + 3],
                     inp[IN_PARAMS + 4], inp[IN_PARAMS + 5], inp[IN_PARAMS + 6], scan, hold,
                     _NO_PTS, _NO_INT, _NO_START, _NO_BOX, 0.0, 0.0, 1.0, 0, 0,
                     inp.view(np.int64)[:0], inp[IN_WORK:])  # fmt: skip
    inp[IN_NEED] = need
    return out[BAD_ROW] >= 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _evaluate(
    out, method, Px, Py, px, py, vx, vy, S_c, P_c, R, a_max, d_c, s_d, latency,
    scan, hold, gpts, gidx, gstart, gbox, gx0, gy0, gh, gnx, gny, cand, work,
):  # fmt: skip
    """The law (see :func:`evaluate`); ``hold``, ``cand``, ``work``: see
    :func:`evaluate_packed`. Returns the candidate capacity it needed."""
    out[:] = 0.0
    out[LIMIT] = 1.0
    n_map = gpts.shape[0]
    Px = min(max(Px, -1.0), 1.0)  # docs/method.md §2: each stick axis clipped to [-1, 1]
    Py = min(max(Py, -1.0), 1.0)

    # Spine and field width (docs/method.md §3).
    speed = math.sqrt(vx * vx + vy * vy)
    b = speed * speed / (2.0 * a_max) + speed * latency  # braking + distance flown in the delay
    ex = px
    ey = py
    if speed > 0.0:
        ex = px + b * (vx / speed)
        ey = py + b * (vy / speed)
    sx = ex - px
    sy = ey - py
    L2 = sx * sx + sy * sy
    d = d_c + s_d * speed
    margin = 1e-9 * (1.0 + abs(px) + abs(py) + b + R + d)
    r2 = R + math.sqrt(d * d + (b + 2.0 * R) ** 2) + margin
    geom = (px, py, sx, sy, L2, R, d, r2 * r2)
    collect = method >= R2_CODE

    # The map cells within r2 of the spine bound the candidate buffer's size.
    ix0, ix1 = _cell_range(min(px, ex) - r2, max(px, ex) + r2, gx0, gh, gnx)
    iy0, iy1 = _cell_range(min(py, ey) - r2, max(py, ey) + r2, gy0, gh, gny)
    capacity = 0
    if n_map > 0 and collect:
        for iy in range(iy0, iy1):
            capacity += gstart[iy * gnx + ix1] - gstart[iy * gnx + ix0]
    need = capacity + 1 if collect and n_map > 0 else 0  # cand holds map points only
    if cand.shape[0] < need:
        cand = np.empty(need, dtype=np.int64)
    pts = scan  # pass 2 reads what pass 1 read (it cannot change during the call)

    # Pass 1: overall risk and the riskiest point; the scan in full, the map cell
    # by cell outward from the robot, skipping the cells that cannot beat q*.
    st = (0.0, 0.0, -1, 0.0, 0.0, -1)
    st = _pass1(scan, hold, gidx[:0], 0, scan.shape[0], n_map, geom, st, work)
    if n_map > 0:
        st = _map_pass1(gpts, gidx, gstart, gbox, gx0, gy0, gh, gnx, gny, geom, ex, ey,
                        margin, st, work)  # fmt: skip
    C_r, best_do, _, qsx, qsy, bad = st
    out[BAD_ROW] = bad

    # Human scale (docs/method.md §5).
    P_norm = math.sqrt(Px * Px + Py * Py)
    S_h = min(1.0, P_norm / P_c)

    out[RISK] = C_r
    out[XAX] = 1.0
    out[YAX + 1] = 1.0
    out[QSTAR] = np.nan
    out[QSTAR + 1] = np.nan
    if C_r > 0.0:
        out[HAS_QSTAR] = 1.0
        out[QSTAR] = qsx
        out[QSTAR + 1] = qsy

    if method == C_CODE:
        out[SCALE_X] = 1.0
        out[SCALE_Y] = 1.0
        out[VX] = S_c * Px
        out[VY] = S_c * Py
        return need
    if method == H_CODE:
        out[SCALE_X] = S_h
        out[SCALE_Y] = S_h
        out[VX] = S_c * S_h * Px
        out[VY] = S_c * S_h * Py
        return need
    if method == R1_CODE:
        s = S_h * (1.0 - C_r)
        out[SCALE_X] = s
        out[SCALE_Y] = s
        out[RISK_X] = C_r
        out[RISK_Y] = C_r
        out[VX] = S_c * s * Px
        out[VY] = S_c * s * Py
        return need
    if C_r <= 0.0:  # R2, R3 with nothing within reach
        out[SCALE_X] = S_h
        out[SCALE_Y] = S_h
        out[VX] = S_c * S_h * Px
        out[VY] = S_c * S_h * Py
        return need

    # Local frame (docs/method.md §5.1).
    csx, csy = _closest(qsx, qsy, px, py, sx, sy, L2)
    fx = qsx - csx
    fy = qsy - csy
    n = math.sqrt(fx * fx + fy * fy)
    if n == 0.0:
        fx = qsx - px
        fy = qsy - py
        n = math.sqrt(fx * fx + fy * fy)
    if n == 0.0:
        fx = Px
        fy = Py
        n = P_norm
    if n == 0.0:
        fx = 1.0
        fy = 0.0
        n = 1.0
    xx = fx / n
    xy = fy / n
    yx = -xy
    yy = xx
    # Extents of the capsule along x̂ (for Q_y) and ŷ (for Q_x).
    a_x = px * xx + py * xy
    e_x = ex * xx + ey * xy
    a_y = px * yx + py * yy
    e_y = ex * yx + ey * yy
    frame = (xx, xy, yx, yy, min(a_x, e_x) - R, max(a_x, e_x) + R,
             min(a_y, e_y) - R, max(a_y, e_y) + R)  # fmt: skip

    # Pass 2: directional risks (docs/method.md §5.2) over the candidates. A point inside the
    # capsule (d_o <= 0) has C = 1, the maximum, and wins every tie on C by its
    # d_o, so there is one exactly when q* has d_o <= 0; it counts on every side.
    inside = 1.0 if best_do <= 0.0 else 0.0
    rxp = rxn = ryp = ryn = 0.0
    if inside == 0.0:
        acc = (0.0, 0.0, 0.0, 0.0)
        if n_map > 0:
            nc = _map_candidates(gpts, gstart, gbox, gnx, ix0, ix1, iy0, iy1, geom, frame, r2,
                                 margin, cand, 0)  # fmt: skip
            acc = _pass2(gpts, cand, nc, geom, frame, acc)
        if pts.shape[0] > 0:
            acc = _scan_pass2(pts, geom, frame, d + margin, work, acc)
        rxp, rxn, ryp, ryn = acc
    Pxl = Px * xx + Py * xy
    Pyl = Px * yx + Py * yy
    if method == R2_CODE:  # both sides count
        C_rx = max(rxp, rxn, inside)
        C_ry = max(ryp, ryn, inside)
    else:  # R3: only the side the stick pushes toward
        C_rx = 0.0
        if Pxl > 0.0:
            C_rx = max(rxp, inside)
        elif Pxl < 0.0:
            C_rx = max(rxn, inside)
        C_ry = 0.0
        if Pyl > 0.0:
            C_ry = max(ryp, inside)
        elif Pyl < 0.0:
            C_ry = max(ryn, inside)
    sxl = S_h * (1.0 - C_rx)
    syl = S_h * (1.0 - C_ry)
    out[SCALE_X] = sxl
    out[SCALE_Y] = syl
    out[RISK_X] = C_rx
    out[RISK_Y] = C_ry
    out[XAX] = xx
    out[XAX + 1] = xy
    out[YAX] = yx
    out[YAX + 1] = yy
    out[VX] = S_c * (sxl * Pxl * xx + syl * Pyl * yx)
    out[VY] = S_c * (sxl * Pxl * xy + syl * Pyl * yy)
    return need


@njit(cache=True, error_model="numpy")
def copy_finite(dst, src):
    """Copy the (M, 2) points ``src`` into ``dst[:M]``; the first row with a non-finite
    coordinate, or -1 (the copy a controller running a baseline filter holds: one pass
    that copies and checks the scan)."""
    bad = -1
    for i in range(src.shape[0]):
        x = src[i, 0]
        y = src[i, 1]
        dst[i, 0] = x
        dst[i, 1] = y
        if bad < 0 and not (x - x == 0.0 and y - y == 0.0):
            bad = i
    return bad
