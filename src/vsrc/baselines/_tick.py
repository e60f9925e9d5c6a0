"""One control tick of a baseline filter in compiled code, from a map tree and a scan.

:func:`tick` is what :class:`~vsrc.baselines.BaselineController` runs in a
step and what the synthetic pilot's compiled trial loop (:mod:`vsrc.engine.loop`)
runs per tick, so both simulator paths fly a baseline the same to the bit. It takes
the points that can move the filter — from the static map's :class:`MapTree` and
from the held scan (:mod:`vsrc.baselines._gather`) — and runs the filter's own
kernel on them, as its ``Filter.run`` does; the command equals the filter's on the
whole map and scan (``tests/baselines/test_tick.py``).

What each filter is given
-------------------------
*PX4-CP, AP-AVOID, CBF, SERVO*: the nearest accepted point of each of the filter's
bins, over the map (the tree's search) and the scan (a pass over it), for the
filter's accepted distances ``(min_d, max_d)``: PX4's and ArduPilot's sensor range;
for the CBF every finite point nearer than :func:`cbf_reach` (a sector whose nearest
point is farther has bounds ``>= |V_H|``, so its constraints are dropped); for Servo
the points nearer than ``robot_radius + scene_collision_proximity_threshold`` (a
farther nearest point leaves the scale at 1). PX4-CP searches only the bins its
``constrain`` can read this tick (:func:`_px4_bins_read`), and none for a stick at
rest.
*NAV2-CM*: every point of the region its polygons and swept footprint can hold (the
polygons' circumscribed disc, and the capsule of the footprint's radius around the
sweep along ``V_H`` for ``time_before_collision`` plus two simulation steps), from
the map, then the whole scan.

The filters are numbered by :data:`CODES`; :func:`filter_arguments` packs one
filter's parameters and constants into the fixed-type tuple :func:`tick` takes.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from vsrc.baselines import ardupilot, cbf, nav2, px4, servo
from vsrc.baselines._common import mirror_points
from vsrc.baselines._gather import MapTree, TreeArgs, bin_of, in_region, nearest_per_bin
from vsrc.core import _kernels as K

__all__ = [
    "CODES",
    "MIRRORED",
    "NO_FILTER",
    "FilterArgs",
    "Scratch",
    "ScratchArgs",
    "cbf_reach",
    "fill_out",
    "filter_arguments",
    "no_filter",
    "tick",
]

CODES = {"PX4-CP": 0, "AP-AVOID": 1, "NAV2-CM": 2, "SERVO": 3, "CBF": 4}
"""Baseline name -> the code :func:`tick` dispatches on."""
NO_FILTER = -1
"""The code of "no baseline" (a law runs instead)."""
PX4, AP, NAV2, SERVO, CBF = range(5)
MIRRORED = (PX4, AP)
"""The codes of the filters that compute in their vehicle's body frame, FRD (x forward,
y right: bearings clockwise), the vehicle facing world +x: PX4-CP's bins and
ArduPilot's sectors are numbered clockwise, as in their sources. :func:`tick` runs
their kernels on the world mirrored in the x axis (y -> -y; their tree holds the
mirrored map, the scan is read mirrored) and mirrors the command back; ``Scratch.points``
returns the points read in the world frame."""

_EMPTY1 = np.zeros(0)
_EMPTYB = np.zeros(0, dtype=np.bool_)
_EMPTY2 = np.zeros((0, 2))
_EMPTYI = np.zeros(0, dtype=np.int64)
_MARGIN = 1e-6  # [m] added to a reach: more points read, never fewer
STATE_MAX = max(ardupilot.STATE_LEN, servo.STATE_LEN)
"""Length of :attr:`ScratchArgs.state`: the memory of AP-AVOID or SERVO (the first
``STATE_LEN`` floats of the filter's own ``state``)."""


class FilterArgs(NamedTuple):
    """One filter as :func:`tick` takes it (:func:`filter_arguments`).

    Attributes
    ----------
    code : int
        :data:`CODES` of the filter; :data:`NO_FILTER` for none (a law runs).
    fp, ip : ndarray
        The filter's float and integer parameters, in the order its kernel takes them.
    gcos, gsin : ndarray
        Its bin boundaries (cosines and sines of their angles).
    fov : ndarray of bool
        PX4's field of view per bin.
    poly_a, poly_b : ndarray, shape (K, 2)
        Two constant tables: Nav2's stop and slowdown polygons [m]; PX4's bin
        directions in ``poly_a``.
    order : ndarray of int64
        Nav2's processing order of its polygons.
    tree : TreeArgs
        The static map's tree (:attr:`~vsrc.baselines._gather.MapTree.args`).
    """

    code: int
    fp: np.ndarray
    ip: np.ndarray
    gcos: np.ndarray
    gsin: np.ndarray
    fov: np.ndarray
    poly_a: np.ndarray
    poly_b: np.ndarray
    order: np.ndarray
    tree: TreeArgs


class ScratchArgs(NamedTuple):
    """The buffers one filter's :func:`tick` writes (:class:`Scratch`); each field is
    described where :class:`Scratch` makes it. Only ``state`` lives across ticks."""

    buf: np.ndarray
    bmin: np.ndarray
    barg: np.ndarray
    sarg: np.ndarray
    bx: np.ndarray
    by: np.ndarray
    kout: np.ndarray
    iwork: np.ndarray
    gwork: np.ndarray
    hwork: np.ndarray
    dwork: np.ndarray
    ework: np.ndarray
    vwork: np.ndarray
    live: np.ndarray
    owork: np.ndarray
    awork: np.ndarray
    state: np.ndarray


def filter_arguments(method: str | None, params, tree: MapTree | None) -> FilterArgs:
    """The :class:`FilterArgs` :func:`tick` takes for one filter.

    ``fp`` holds the filter's float parameters and ``ip`` its integers (in the
    order its kernel takes them), ``gcos, gsin`` its bin boundaries, ``fov`` PX4's
    field of view, ``poly_a, poly_b`` two constant tables (Nav2's stop and slowdown
    polygons; PX4's bin directions in ``poly_a``) and
    ``order`` their processing order. ``method`` None gives the arguments of no
    filter (``code`` -1), for a law's loop.
    """
    t = (tree if tree is not None else MapTree.build(_EMPTY2)).args
    if method is None:
        return FilterArgs(NO_FILTER, _EMPTY1, _EMPTYI, _EMPTY1, _EMPTY1, _EMPTYB, _EMPTY2,
                          _EMPTY2, _EMPTYI, t)  # fmt: skip
    code = CODES[method]
    if code in MIRRORED and tree is not None and len(tree):
        t = MapTree.build(mirror_points(tree.points)).args
    p = params
    fov, pa, pb, order = _EMPTYB, _EMPTY2, _EMPTY2, _EMPTYI
    if code == PX4:
        fov, gcos, gsin, pa = px4._constants(p)
        nb = p.n_bins
        fp = [p.S_c, p.INTERNAL_MAP_INCREMENT_DEG, p.CP_DIST, p.CP_DELAY, p.CP_GUIDE_ANG,
              float(p.CP_GO_NO_DATA), p.MPC_XY_P, p.MPC_JERK_MAX, p.MPC_ACC_HOR,
              p.sensor_min_distance, p.sensor_max_distance]  # fmt: skip
        ip = [nb // 4, nb]
    elif code == AP:
        gcos, gsin = ardupilot.BCOS, ardupilot.BSIN
        fp = [p.S_c, p.AVOID_MARGIN, float(p.AVOID_BEHAVE), p.AVOID_BACKUP_SPD,
              p.AVOID_BACKUP_DZ, p.PSC_POSXY_P, p.accel, p.AC_AVOID_ACCEL_CMSS_MAX, p.dt,
              p.PROXIMITY_BOUNDARY_DIST_MIN, p.PROXIMITY_BOUNDARY_DIST_DEFAULT,
              p.sensor_min_distance, p.sensor_max_distance, p.AVOID_ACCEL_MAX, p.PRX_FILT,
              float(ardupilot.INPUT_MODES.index(p.input_mode)), p.LOIT_ACC_MAX,
              p.loiter_pilot_accel, p.LOIT_SPEED, p.LOIT_BRK_ACCEL, p.LOIT_BRK_JERK,
              p.LOIT_BRK_DELAY, p.PSC_VELXY_P]  # fmt: skip
        ip = [2, ardupilot.NS]
    elif code == NAV2:
        pa, pb, order = nav2._constants(p)
        gcos = gsin = _EMPTY1
        use = [n in p.polygons for n in ("PolygonStop", "PolygonSlow", "FootprintApproach")]
        fp = [p.S_c, p.PolygonSlow_slowdown_ratio, p.FootprintApproach_radius,
              p.FootprintApproach_time_before_collision,
              p.FootprintApproach_simulation_time_step]  # fmt: skip
        ip = [p.PolygonStop_min_points, p.PolygonSlow_min_points,
              p.FootprintApproach_min_points, *map(int, use),
              int(p.polygon_frame == "velocity")]  # fmt: skip
    elif code == SERVO:
        gcos = gsin = _EMPTY1
        fp = [p.S_c, p.robot_radius, p.scene_collision_proximity_threshold,
              float(p.check_period_ticks), p.butterworth_filter_coeff]  # fmt: skip
        ip = [0, 1, int(p.check_collisions), int(p.use_smoothing)]
    else:
        if p.solver != "exact":
            raise ValueError(f"CBF: only the exact solver runs compiled, got {p.solver!r}")
        gcos, gsin = cbf._boundaries(p.n_sectors)
        # the centre constraints' factor cos(Δ/2), a hair smaller: for the reach only
        ch = math.cos(math.pi / p.n_sectors) * (1.0 - 1e-12)
        fp = [p.S_c, p.robot_radius, p.alpha_brake * p.a_max, p.tau, p.delta, ch]
        ip = [p.n_sectors // 4, p.n_sectors]
    gcos = np.ascontiguousarray(gcos, dtype=np.float64)
    gsin = np.ascontiguousarray(gsin, dtype=np.float64)
    return FilterArgs(
        code,
        np.array(fp, dtype=np.float64),
        np.array(ip, dtype=np.int64),
        gcos,
        gsin,
        np.ascontiguousarray(fov, dtype=np.bool_),
        np.ascontiguousarray(pa, dtype=np.float64).reshape(-1, 2),
        np.ascontiguousarray(pb, dtype=np.float64).reshape(-1, 2),
        np.ascontiguousarray(order, dtype=np.int64),
        t,
    )


@functools.cache
def no_filter() -> FilterArgs:
    """:func:`filter_arguments` of no filter (code :data:`NO_FILTER`), built once: what
    a law's loop passes for the baseline it does not run."""
    return filter_arguments(None, None, None)


class Scratch:
    """The buffers one filter's :func:`tick` writes (one per controller or trial):
    ``args`` is the :class:`ScratchArgs` :func:`tick` takes, sized for ``n_map``
    map points and scans of up to ``n_scan`` points (Nav2 reads them all).

    The last buffer, ``state``, is the one that lives across ticks: the memory of
    AP-AVOID (``limit_accel``, the faces' ``PRX_FILT`` filters, Loiter's velocity:
    ``ardupilot.STATE_LEN`` floats) or SERVO (the last collision check and the
    smoothing: ``servo.STATE_LEN``), zeros = fresh; a new ``Scratch`` is a fresh filter,
    and ``BaselineController.reset`` zeroes it. The others are rewritten every tick."""

    __slots__ = ("args", "_mirrored")

    def __init__(self, fa: FilterArgs, n_map: int, n_scan: int):
        code, ip = fa.code, fa.ip
        self._mirrored = code in MIRRORED
        nb = int(ip[1]) if code in (PX4, AP, SERVO, CBF) else 1
        n_pts = n_map + n_scan if code == NAV2 else nb
        self.args = ScratchArgs(
            np.empty((max(n_pts, 1), 2)),  # buf: the points the kernel reads
            np.empty(nb),  # bmin: per bin, the nearest distance
            np.full(nb, -1, dtype=np.int64),  # barg: per bin, the nearest map point (seed)
            np.empty(nb, dtype=np.int64),  # sarg: per bin, the nearest scan point
            np.empty(max(n_pts, 1)),  # bx: Nav2's points in the base frame
            np.empty(max(n_pts, 1)),  # by
            np.empty(max(px4._N_OUT, ardupilot._N_OUT, 4)),  # kout: the kernel's output
            np.empty(2 * nb + 2, dtype=np.int64),  # iwork: PX4's bins; CBF's ids, active
            np.empty((2 * nb, 2)),  # gwork: CBF's G
            np.empty(2 * nb),  # hwork: CBF's h
            np.empty(nb),  # dwork: AP's and CBF's per-sector distances
            np.empty(nb),  # ework: CBF's per-sector bounds
            np.zeros(nb, dtype=np.bool_),  # vwork: AP's valid sectors
            np.ones(nb, dtype=np.bool_),  # live: the bins searched this tick
            np.zeros((nb, 3)),  # owork: AP's obstacles
            np.empty((nb + 4, 2)),  # awork: AP's boundary, then its quadrants
            np.zeros(STATE_MAX),  # state: a stateful filter's memory (kept)
        )

    def points(self, n: int) -> np.ndarray:
        """The points the kernel read on the last :func:`tick` (its ``n`` output), in the
        world frame (a mirrored copy for the :data:`MIRRORED` filters)."""
        if self._mirrored:
            return mirror_points(self.args.buf[:n])
        return self.args.buf[:n]


def cbf_reach(vhx: float, vhy: float, vx: float, vy: float, fp) -> float:
    """Distance [m] from the robot beyond which a point cannot make a CBF constraint
    (Python, for tests; :func:`tick` computes the same)."""
    return _cbf_reach(vhx, vhy, vx, vy, fp)


@njit(cache=True, inline="always")
def _cbf_reach(vhx, vhy, vx, vy, fp):
    # A sector's three constraints are dropped when its bound b, and its centre's
    # b·cos(Δ/2), are >= U = |V_H|: when d - tau·v_n⁺ - delta >= U²/(2·a_b·cos²(Δ/2)),
    # with v_n <= |v| and d = r - R.
    U = math.hypot(vhx, vhy)
    ch = fp[5]
    return fp[1] + U * U / (2.0 * fp[2] * ch * ch) + fp[3] * math.hypot(vx, vy) + fp[4] + _MARGIN


@njit(cache=True)
def fill_out(out, cx, cy, scale):
    """A kernel output vector for a baseline's command, as the controller fills it
    (``BaselineController`` notes: the command, ``scale`` and ``1 - scale``, the world
    frame, no riskiest point)."""
    out[:] = 0.0
    out[K.XAX] = 1.0
    out[K.YAX + 1] = 1.0
    out[K.QSTAR] = np.nan
    out[K.QSTAR + 1] = np.nan
    out[K.BAD_ROW] = -1.0
    out[K.LIMIT] = 1.0
    out[K.VX] = cx
    out[K.VY] = cy
    out[K.SCALE_X] = scale
    out[K.SCALE_Y] = scale
    out[K.RISK] = 1.0 - scale
    out[K.RISK_X] = 1.0 - scale
    out[K.RISK_Y] = 1.0 - scale


@njit(cache=True, inline="always")
def _speed_scale(cx, cy, vhx, vhy):
    """``_common.speed_scale``: ``|cmd| / |V_H|`` clipped to [0, 1] (1 when V_H is 0)."""
    n = math.hypot(vhx, vhy)
    if n == 0.0:
        return 1.0
    return min(1.0, max(0.0, math.hypot(cx, cy) / n))


@njit(cache=True)
def _binned(buf, bmin, barg, sarg, active, gcos, gsin, per_q, tpts, tstart, tend, tbox, tc0,
            tc1, n_roots, held, px, py, min_d, max_d, ysign):  # fmt: skip
    """The nearest accepted point per (active) bin of the map and the scan into ``buf``.
    ``ysign`` -1: the scan is read mirrored (y -> -y), as the tree of a mirrored filter
    holds the map (:data:`MIRRORED`); ``buf`` then holds mirrored points."""
    nb = bmin.shape[0]
    nearest_per_bin(buf, bmin, barg, active, gcos, gsin, per_q, tpts, tstart, tend, tbox,
                    tc0, tc1, n_roots, px, py, min_d, max_d)  # fmt: skip
    for b in range(nb):
        sarg[b] = -1
    for m in range(held.shape[0]):
        dx = held[m, 0] - px
        dy = ysign * held[m, 1] - py
        r = math.sqrt(dx * dx + dy * dy)
        if r > min_d and r < max_d:
            b = bin_of(dx, dy, gcos, gsin, per_q, nb)
            if r < bmin[b]:
                bmin[b] = r
                sarg[b] = m
    n = 0
    for b in range(nb):
        if sarg[b] >= 0:
            buf[n, 0] = held[sarg[b], 0]
            buf[n, 1] = ysign * held[sarg[b], 1]
            n += 1
        elif barg[b] >= 0:
            buf[n, 0] = tpts[barg[b], 0]
            buf[n, 1] = tpts[barg[b], 1]
            n += 1
    return n


@njit(cache=True)
def _px4_bins_read(active, dirx, diry, inc, guide_ang, bdir):
    """The PX4 bins ``constrain`` can read this tick (``px4.constrain``): the guidance
    window ``sp ± (g + 1)`` around the setpoint's bin ``sp``, and every bin in front
    (``d·b > 0``) of a direction it can adopt — the setpoint's own, or a bin's of
    ``sp ± g`` — with a hair of slack. The others' distances cannot change the
    command (nor the bin count, which does not depend on the points)."""
    n = active.shape[0]
    deg = math.atan2(diry, dirx) * (180.0 / math.pi)  # as constrain: the same sp
    if deg < 0.0:
        deg += 360.0
    sp = np.int64(math.floor(deg / inc))
    if sp >= n:
        sp = n - 1
    g = np.int64(math.floor(guide_ang / inc))
    for i in range(n):
        active[i] = dirx * bdir[i, 0] + diry * bdir[i, 1] > -1e-9
    for j in range(sp - g - 1, sp + g + 2):
        active[px4._wrap_bin(j, n)] = True
    for j in range(sp - g, sp + g + 1):
        cx = bdir[px4._wrap_bin(j, n), 0]
        cy = bdir[px4._wrap_bin(j, n), 1]
        for i in range(n):
            if cx * bdir[i, 0] + cy * bdir[i, 1] > -1e-9:
                active[i] = True


@njit(cache=True)
def tick(fa, sa, held, data_age, sx, sy, px, py, vx, vy):
    """One tick of the filter ``fa``: ``(cmd_x, cmd_y, scale, n)``.

    ``fa`` the filter's :class:`FilterArgs` (:func:`filter_arguments`), ``sa`` its
    :class:`ScratchArgs` (``Scratch.args``), the held scan ``held`` (M, 2) [m,
    finite], the age of the points ``data_age`` [s] (read by PX4-CP only: 0 for the
    static map), the stick (clipped by the caller), position [m] and velocity [m/s].
    AP-AVOID and SERVO read and update ``sa.state``. ``n`` is the number of points the
    kernel read (``sa.buf[:n]``).
    """
    code, fp, ip, gcos, gsin, fov, poly_a, poly_b, order, tree = fa
    tpts, tstart, tend, tbox, tc0, tc1, n_roots = tree
    (buf, bmin, barg, sarg, bx, by, kout, iwork, gwork, hwork, dwork, ework, vwork, live,
     owork, awork, state) = sa  # fmt: skip
    return _tick(code, fp, ip, gcos, gsin, fov, poly_a, poly_b, order, tpts, tstart, tend,
                 tbox, tc0, tc1, n_roots, buf, bmin, barg, sarg, bx, by, kout, iwork, gwork,
                 hwork, dwork, ework, vwork, live, owork, awork, state, held, data_age, sx,
                 sy, px, py, vx, vy)  # fmt: skip


@njit(cache=True)
def _tick(
    code, fp, ip, gcos, gsin, fov, poly_a, poly_b, order,
    tpts, tstart, tend, tbox, tc0, tc1, n_roots,
    buf, bmin, barg, sarg, bx, by, kout, iwork, gwork, hwork, dwork, ework, vwork, live,
    owork, awork, state, held, data_age, sx, sy, px, py, vx, vy,
):  # fmt: skip
    """:func:`tick` with its bundles unpacked, compiled apart (compiled inside a function
    whose arguments are tuples, array-heavy kernels run markedly slower)."""
    vhx = fp[0] * sx
    vhy = fp[0] * sy
    if code == NAV2:
        speed = math.sqrt(vhx * vhx + vhy * vhy)
        if speed > 0.0:
            c, s = vhx / speed, vhy / speed
        else:
            c, s = 1.0, 0.0
        rp = 0.0
        if ip[3]:
            for i in range(poly_a.shape[0]):
                rp = max(rp, math.hypot(poly_a[i, 0], poly_a[i, 1]))
        if ip[4]:
            for i in range(poly_b.shape[0]):
                rp = max(rp, math.hypot(poly_b[i, 0], poly_b[i, 1]))
        length = 0.0
        width = 0.0
        if ip[5]:
            length = speed * (fp[3] + 2.0 * fp[4])
            width = fp[2] + _MARGIN
            rp = max(rp, width)
        n = in_region(buf, tpts, tstart, tend, tbox, tc0, tc1, n_roots, px, py,
                      rp + _MARGIN, px + c * length, py + s * length, width)  # fmt: skip
        for m in range(held.shape[0]):
            buf[n, 0] = held[m, 0]
            buf[n, 1] = held[m, 1]
            n += 1
        nav2.kernel(kout, bx, by, vhx, vhy, px, py, buf[:n], poly_a, ip[0], poly_b, ip[1],
                    fp[1], fp[2], ip[2], fp[3], fp[4], ip[3] != 0, ip[4] != 0, ip[5] != 0,
                    order, ip[6] != 0)  # fmt: skip
        cx = kout[0]
        cy = kout[1]
        return cx, cy, _speed_scale(cx, cy, vhx, vhy), n
    ysign = 1.0
    if code in (PX4, AP):  # in their body frame, FRD: the world mirrored (MIRRORED)
        ysign = -1.0
        py = -py
        vy = -vy
        vhy = -vhy
        sy = -sy
    if code == PX4:
        min_d, max_d = fp[9], fp[10]
    elif code == AP:
        min_d, max_d = fp[11], fp[12]
    elif code == SERVO:
        min_d, max_d = -1.0, fp[1] + fp[2] + _MARGIN
    else:
        min_d, max_d = -1.0, _cbf_reach(vhx, vhy, vx, vy, fp)
    nb = ip[1]
    active = live  # which bins the command can depend on (all but for PX4)
    active[:] = True
    if code == PX4:
        length = math.sqrt(vhx * vhx + vhy * vhy)
        if not (length > 0.001):  # the kernel passes V_H without reading its map
            px4.kernel(kout, iwork[:nb], gcos, gsin, poly_a, vhx, vhy, px, py, vx, vy, buf[:0],
                       fov, fp[1], fp[2], fp[3], fp[4], fp[5] != 0.0, fp[6], fp[7], fp[8],
                       fp[9], fp[10], data_age)  # fmt: skip
            cx = kout[px4._VX]
            cy = -kout[px4._VY]
            return cx, cy, _speed_scale(cx, cy, vhx, vhy), 0
        _px4_bins_read(active, vhx / length, vhy / length, fp[1], fp[4], poly_a)
    n = _binned(buf, bmin, barg, sarg, active, gcos, gsin, ip[0], tpts, tstart, tend,
                tbox, tc0, tc1, n_roots, held, px, py, min_d, max_d, ysign)  # fmt: skip
    q = buf[:n]
    if code == PX4:
        px4.kernel(kout, iwork[:nb], gcos, gsin, poly_a, vhx, vhy, px, py, vx, vy, q, fov,
                   fp[1], fp[2], fp[3], fp[4], fp[5] != 0.0, fp[6], fp[7], fp[8], fp[9],
                   fp[10], data_age)  # fmt: skip
        cx = kout[px4._VX]
        cy = -kout[px4._VY]
        return cx, cy, _speed_scale(cx, cy, vhx, vhy), n
    if code == AP:
        ns = ardupilot.NS
        ardupilot.kernel(kout, owork, dwork, vwork, awork[:ns], awork[ns : ns + 4],
                         vhx, vhy, px, py, q, fp[1], fp[2], fp[3], fp[4], fp[5], fp[6], fp[7],
                         fp[8], fp[9], fp[10], fp[11], fp[12], fp[13], state, fp[14],
                         int(fp[15]), fp[16], fp[17], fp[18], fp[19], fp[20], fp[21], fp[22],
                         sx, sy)  # fmt: skip
        cx = kout[ardupilot._VX]
        cy = -kout[ardupilot._VY]
        return cx, cy, _speed_scale(cx, cy, vhx, vhy), n
    if code == SERVO:
        cx, cy = servo.tick(state, vhx, vhy, px, py, q, fp[1], fp[2], ip[2] != 0, fp[3],
                            ip[3] != 0, fp[4])  # fmt: skip
        if vhx or vhy:
            return cx, cy, _speed_scale(cx, cy, vhx, vhy), n
        return cx, cy, state[0], n
    # CBF
    S = nb
    U = math.hypot(vhx, vhy)
    m, free = cbf.build(gwork, hwork, iwork[: 2 * S], dwork, ework, px, py, vx, vy, q, gcos,
                        gsin, fp[1], fp[2], fp[3], fp[4], vhx, vhy, U)  # fmt: skip
    if U == 0.0:
        cx, cy = 0.0, 0.0
    elif free:
        cx, cy = vhx, vhy
    else:
        cx, cy, _ = cbf.qp2(gwork, hwork, m, vhx, vhy, iwork[2 * S :])
    return cx, cy, _speed_scale(cx, cy, vhx, vhy), n
