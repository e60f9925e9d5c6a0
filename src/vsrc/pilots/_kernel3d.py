"""The synthetic pilot's tick in 3D, compiled (numba): :mod:`vsrc.pilots._kernel` in space.

:class:`~vsrc.pilots.synthetic3d.SyntheticPilot3D` calls :func:`act3` once per tick.
The model is the 2D pilot's (:mod:`vsrc.pilots.synthetic`, ``docs/pilot.md``), every
vector given a third component, plus a heading (docs/pilot.md, "In 3D"):

- **the same arithmetic in the plane.** Each 2D step is transcribed in the same order,
  with the z terms added last (``a + b`` becomes ``a + b + c``): with every z zero and
  the vertical noise off, the horizontal stick is the 2D kernel's to the bit (tested on
  replayed observations). The perceptual and motor noise of the horizontal axes come
  from the 2D block ``z`` at the 2D places; the vertical axis and the yaw have their own
  block ``z3`` (5 normals a tick: position, velocity, hand, drift, yaw hand), from a
  generator of their own, so adding the third axis does not change the draws of the
  first two.
- **the route and the walls in space.** The legs are 3D polylines (``lseg``: ``ax, ay,
  az, ux, uy, uz, length, s0``); the distance off the route is ``|û × w|`` (in the plane,
  the 2D ``|lateral|``); backing away from a wall heads away from the nearest surface
  point (:func:`vsrc.sim._raycast.closest_points` on the world's primitives, floor and
  ceiling included).
- **the stick's limit.** ``"world"`` sticks (the paper's overhead joystick with a third
  axis: ``Flight3D.tick_world``): the intended stick saturates at ``max |axis| = 1``
  (direction kept), as in 2D. ``"mode2"`` sticks (a drone pilot's): the intention is
  turned into the body frame by the heading the pilot believes, and saturates at
  ``max(|(forward, right)|, |climb|) = 1`` (the right stick's disc, the left stick's
  travel), direction kept; the hand's noise, lag and drift act on the physical axes.
- **the heading** (``"mode2"`` only). The pilot turns to face where it wants to go:
  the yaw stick is ``wrap(ψ_d − ψ̂) / (ω_max·T)``, clipped to [-1, 1], with ``ψ_d`` the
  heading of the horizontal desired velocity (held below 0.3 m/s), ``ψ̂`` the heading it
  believes (the one seen a delay ago plus the turn its own yaw commands asked for since:
  the efference copy, as for position), ``ω_max`` the vehicle's full-stick yaw rate and
  ``T`` the pursuit's look-ahead time (the heading is steered to be reached as the route
  point is). The yaw passes the same hand (lag, signal-dependent noise).

State layout: ``f`` holds the 2D kernel's float state at the 2D indices (the x and y
parts; the slow process's nodes at ``W0``), then the z parts and the heading
(:data:`NPZ` …); ``ring`` one row per tick of the delay line (:data:`RING3`
columns); ``c`` the 2D constants then :data:`C_MODE2`, :data:`C_YAW_GAIN`,
:data:`C_MAX_YAW_RATE`; ``lseg``, ``lmeta``, ``lend``, ``lprof`` the legs; ``prims`` the
world's primitives; ``centers`` (T, 3) and ``radii``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from vsrc.pilots._kernel import (
    _BOOST_MAX,
    _CHECK_AFTER,
    _ESCAPE_SPEED,
    _ESCAPE_TIME,
    _GAIN_MAX,
    _GAIN_MIN,
    _HOME_RADIUS,
    _INV_DS,
    _JUDGE_SPEED2,
    _LOOK_MIN,
    _MAP_JUDGE_SPEED2,
    _RETRY_SHRINK,
    _RETURN_MAX,
    _SLOW_MAX,
    _SLOW_MIN,
    _SPEED_NOISE_FLOOR,
    _STALL_PUSH2,
    _STALL_SPEED,
    _STUCK_PUSH,
    _STUCK_SPEED,
    _STUCK_TIME,
    _SURPRISE_MIN_SPEED2,
    BUTTON,
    C_ALPHA,
    C_CRUISE,
    C_DELAY,
    C_DRIFT_C,
    C_DRIFT_RHO,
    C_DV_MAX,
    C_GAIN_DT,
    C_HOMING,
    C_INV_S,
    C_JUDGE_ACCEL,
    C_KAPPA,
    C_LAPSE_GUARD,
    C_LAPSE_TIME,
    C_LAPSE_Z,
    C_LEAK,
    C_LOOK,
    C_M,
    C_MOTOR,
    C_POS_NOISE,
    C_PRESS_DURATION,
    C_PRESS_SPEED,
    C_RC,
    C_RHO,
    C_SCALE,
    C_SLOW_DT,
    C_SLOW_LEAK,
    C_SLOW_LOCAL,
    C_SQRT2B,
    C_STEER,
    C_STYLE,
    C_SURPRISE_GAIN,
    C_SURPRISE_LEAK,
    C_SURPRISE_Z,
    C_TREMOR,
    C_WEBER,
    C_WINDUP,
    C_ZNEED,
    CHECK_J,
    CHECK_T,
    CREEP,
    DIST,
    DRX,
    DRY,
    DT,
    ESCAPE_T,
    ESCAPE_X,
    ESCAPE_Y,
    FX,
    FY,
    GAIN,
    HX,
    HY,
    LAPSE_END,
    LOST,
    MPX,
    MPY,
    MVX,
    MVY,
    N_C,
    N_F,
    NEXT_PRESS_T,
    NOISE_BLOCK,
    NPX,
    NPY,
    NVX,
    NVY,
    RELEASE_T,
    SATURATED,
    SEG,
    SLOW,
    STUCK_T,
    SX_OUT,
    SY_OUT,
    ULAST,
    ZI,
    ZLEN,
    J,
    K,
    _learn_at,
    slow_at,
)  # fmt: skip
from vsrc.sim._raycast import closest_points

__all__ = ["NOISE3", "RING3", "PilotState3", "act3", "needs_normals3"]

# float state beyond the 2D kernel's (which keeps its indices, the slow nodes included)
(NPZ, NVZ, DRZ, HZ, FZ, MVZ, MPZ, ESCAPE_Z, SZ_OUT, HYAW, MYAW, YAW_OUT) = range(N_F, N_F + 12)
N_F3 = N_F + 12
# integer state beyond the 2D kernel's
ZI3, ZLEN3 = 8, 9
N_I3 = 10
# constants beyond the 2D kernel's
C_MODE2, C_YAW_GAIN, C_MAX_YAW_RATE = N_C, N_C + 1, N_C + 2
N_C3 = N_C + 3
# the delay line's columns
RING3 = ("px", "py", "pz", "vx", "vy", "vz", "target", "mvx", "mvy", "mvz", "mpx", "mpy",
         "mpz", "u", "ex", "ey", "ez", "yaw", "myaw")  # fmt: skip
N_RING3 = len(RING3)
NOISE3 = 5
"""Normals of the vertical block a tick: position, velocity, hand, drift, yaw hand."""
_YAW_MIN_SPEED = 0.3  # horizontal desired speed below which the heading is held [m/s]


class PilotState3(NamedTuple):
    """Everything :func:`act3` reads and writes (see the module docstring)."""

    f: np.ndarray
    i: np.ndarray
    c: np.ndarray
    ring: np.ndarray
    frac: np.ndarray
    z: np.ndarray
    z3: np.ndarray
    lseg: np.ndarray
    lmeta: np.ndarray
    lend: np.ndarray
    lprof: np.ndarray
    prims: np.ndarray
    centers: np.ndarray
    radii: np.ndarray


def needs_normals3(state: PilotState3) -> tuple[bool, bool]:
    """Whether the next :func:`act3` starts a new block of the horizontal normals
    (``state.z``) and of the vertical ones (``state.z3``)."""
    i = state.i
    return (bool(i[ZI] + state.c[C_ZNEED] > i[ZLEN]), bool(i[ZI3] + NOISE3 > i[ZLEN3]))


@njit(cache=True)
def _big(x, y, z, mode2):
    """The stick's size for its limit: ``max |axis|`` (world sticks) or
    ``max(|(x, y)|, |z|)`` (mode 2: the right stick's disc, the left stick's travel)."""
    if mode2:
        b = math.sqrt(x * x + y * y)
    else:
        b = -x if x < 0.0 else x
        by = -y if y < 0.0 else y
        if by > b:
            b = by
    bz = -z if z < 0.0 else z
    if bz > b:
        b = bz
    return b


@njit(cache=True)
def _start_escape3(f, prims, t, ex, ey, ez):
    """Begin backing away from the surface nearest the believed position [m]."""
    p = np.empty(3)
    p[0] = ex
    p[1] = ey
    p[2] = ez
    pts, dist = closest_points(prims, p, p)
    if pts.shape[0] == 0:
        return
    best = math.inf
    bx = 0.0
    by = 0.0
    bz = 0.0
    for w in range(pts.shape[0]):
        wx = ex - pts[w, 0]
        wy = ey - pts[w, 1]
        wz = ez - pts[w, 2]
        d2 = wx * wx + wy * wy + wz * wz
        if d2 < best:
            best = d2
            bx = wx
            by = wy
            bz = wz
    n = math.sqrt(best)
    if not (n > 1e-12 and math.isfinite(n)):
        return
    f[ESCAPE_X] = bx / n
    f[ESCAPE_Y] = by / n
    f[ESCAPE_Z] = bz / n
    f[ESCAPE_T] = t + _ESCAPE_TIME
    f[STUCK_T] = 0.0
    f[GAIN] = 1.0
    f[LOST] = 0.0


@njit(cache=True)
def _along(lseg, r, ex, ey, ez):
    """The believed position relative to segment row ``r``: (wx, wy, wz, along)."""
    wx = ex - lseg[r, 0]
    wy = ey - lseg[r, 1]
    wz = ez - lseg[r, 2]
    return wx, wy, wz, wx * lseg[r, 3] + wy * lseg[r, 4] + wz * lseg[r, 5]


@njit(cache=True)
def _guide3(s_i, ex, ey, ez, cx, cy, cz, dist, seg0, nseg, prof0, end, lseg, lprof, c):
    """Pure pursuit along a leg (or homing) in space: (vdx, vdy, vdz, homing, segment)."""
    last = nseg - 1
    i = s_i
    wx, wy, wz, along = _along(lseg, seg0 + i, ex, ey, ez)
    if along > lseg[seg0 + i, 6] and i < last:
        while along > lseg[seg0 + i, 6] and i < last:
            i += 1
            wx, wy, wz, along = _along(lseg, seg0 + i, ex, ey, ez)
    elif along < 0.0 and i > 0:
        i -= 1
        wx, wy, wz, along = _along(lseg, seg0 + i, ex, ey, ez)
    ux = lseg[seg0 + i, 3]
    uy = lseg[seg0 + i, 4]
    uz = lseg[seg0 + i, 5]
    length_i = lseg[seg0 + i, 6]
    s = lseg[seg0 + i, 7] + (0.0 if along < 0.0 else length_i if along > length_i else along)
    homing = dist < _HOME_RADIUS or s >= end - 1e-9
    tx = cx - ex
    ty = cy - ey
    tz = cz - ez
    style = c[C_STYLE]
    if homing:
        speed = dist / c[C_HOMING]
        cap = c[C_SQRT2B] * math.sqrt(dist)
        if cap < speed:
            speed = cap
        if c[C_CRUISE] < speed:
            speed = c[C_CRUISE]
        speed *= style
        if dist > 1e-9:
            return speed * tx / dist, speed * ty / dist, speed * tz / dist, homing, i
        return 0.0, 0.0, 0.0, homing, i
    idx = int(s * _INV_DS)
    # the distance off the route, |û × w| (in the plane: the 2D |lateral|, to the bit)
    ox = uy * wz - uz * wy
    oy = uz * wx - ux * wz
    oz = ux * wy - uy * wx
    off = math.sqrt(ox * ox + oy * oy + oz * oz)
    steer_time = c[C_STEER]
    look_time = c[C_LOOK]
    speed = (lprof[prof0 + idx, 1] - off) / steer_time * style
    if speed < CREEP:
        speed = CREEP
    if lprof[prof0 + idx, 0] * style < speed:
        speed = lprof[prof0 + idx, 0] * style
    look = speed * look_time
    if look < _LOOK_MIN:
        look = _LOOK_MIN
    back = off / look_time
    if back > _RETURN_MAX:
        back = _RETURN_MAX
    if back > speed:
        speed = back
    sc = s + look
    if sc >= end:
        qx = cx - ex
        qy = cy - ey
        qz = cz - ez
    else:
        n = i
        while n < last and lseg[seg0 + n, 7] + lseg[seg0 + n, 6] < sc:
            n += 1
        r = sc - lseg[seg0 + n, 7]
        qx = lseg[seg0 + n, 0] + lseg[seg0 + n, 3] * r - ex
        qy = lseg[seg0 + n, 1] + lseg[seg0 + n, 4] * r - ey
        qz = lseg[seg0 + n, 2] + lseg[seg0 + n, 5] * r - ez
    q = math.sqrt(qx * qx + qy * qy + qz * qz)
    if q > 1e-9:
        return speed * qx / q, speed * qy / q, speed * qz / q, homing, i
    return 0.0, 0.0, 0.0, homing, i


@njit(cache=True)
def _surprise3(f, c, eo, seen, mv, delay, pos_noise):
    """:func:`vsrc.pilots._kernel._surprise` with 3-vectors (``eo`` the believed position
    a delay ago, ``seen`` where it is now seen to have been, ``mv`` the model's velocity
    then)."""
    lost = f[LOST] * (1.0 - c[C_SURPRISE_LEAK])
    expected2 = mv[0] * mv[0] + mv[1] * mv[1] + mv[2] * mv[2]
    if expected2 > _SURPRISE_MIN_SPEED2 and math.isfinite(eo[0]):
        expected = math.sqrt(expected2)
        short = ((eo[0] - seen[0]) * mv[0] + (eo[1] - seen[1]) * mv[1]
                 + (eo[2] - seen[2]) * mv[2]) / expected  # fmt: skip
        noise = pos_noise + (_SPEED_NOISE_FLOOR + c[C_WEBER] * expected) * delay
        excess = short - c[C_SURPRISE_Z] * noise
        if excess > lost:
            lost = excess
    f[LOST] = lost


@njit(cache=True)
def _wrap(a):
    """An angle [rad] in [-π, π)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def act3(t, px, py, pz, vx, vy, vz, yaw, target, state, rng, rng3):
    """One tick of the 3D pilot: ``(s0, s1, s2, s3, button)``.

    ``(s0, s1, s2)`` is the stick (world frame for ``"world"`` sticks, where ``s3`` is 0;
    ``forward, right, climb`` for ``"mode2"``, ``s3`` the yaw stick). ``t`` [s], the
    seen position [m], velocity [m/s] and heading ``yaw`` [rad], the current ``target``;
    ``state`` a :class:`PilotState3`, updated in place; ``rng``/``rng3`` the generators
    of the two noise blocks, or None when the caller has filled the blocks
    (:func:`needs_normals3`).
    """
    (f, i_, c, ring, frac, z, z3, lseg, lmeta, lend, lprof, prims, centers,
     radii) = state  # fmt: skip
    m = int(c[C_M])
    rho = c[C_RHO]
    rc = c[C_RC]
    delay = c[C_DELAY]
    inv_s = c[C_INV_S]
    scale = c[C_SCALE]
    alpha = c[C_ALPHA]
    mode2 = c[C_MODE2] != 0.0
    n_targets = centers.shape[0]
    # 1. Perception.
    k = i_[K]
    if k == 0:
        for r in range(m):
            ring[r, 0] = px
            ring[r, 1] = py
            ring[r, 2] = pz
            ring[r, 3] = vx
            ring[r, 4] = vy
            ring[r, 5] = vz
            ring[r, 6] = target
            for q in range(7, 14):
                ring[r, q] = 0.0
            ring[r, 14] = math.nan
            ring[r, 15] = math.nan
            ring[r, 16] = math.nan
            ring[r, 17] = yaw
            ring[r, 18] = 0.0
    mvx = f[MVX]
    mvy = f[MVY]
    mvz = f[MVZ]
    mpx = f[MPX]
    mpy = f[MPY]
    mpz = f[MPZ]
    w = k % m
    ring[w, 0] = px
    ring[w, 1] = py
    ring[w, 2] = pz
    ring[w, 3] = vx
    ring[w, 4] = vy
    ring[w, 5] = vz
    ring[w, 6] = target
    ring[w, 7] = mvx
    ring[w, 8] = mvy
    ring[w, 9] = mvz
    ring[w, 10] = mpx
    ring[w, 11] = mpy
    ring[w, 12] = mpz
    ring[w, 13] = f[ULAST]
    ring[w, 14] = math.nan
    ring[w, 15] = math.nan
    ring[w, 16] = math.nan
    ring[w, 17] = yaw
    ring[w, 18] = f[MYAW]
    rd = (k + 1) % m
    dpx = ring[rd, 0]
    dpy = ring[rd, 1]
    dpz = ring[rd, 2]
    dvx = ring[rd, 3]
    dvy = ring[rd, 4]
    dvz = ring[rd, 5]
    seen_target = int(ring[rd, 6])
    mvx_old = ring[rd, 7]
    mvy_old = ring[rd, 8]
    mvz_old = ring[rd, 9]
    mpx_old = ring[rd, 10]
    mpy_old = ring[rd, 11]
    mpz_old = ring[rd, 12]
    u_old = ring[rd, 13]
    i_[K] = k + 1
    zi = i_[ZI]
    if zi + c[C_ZNEED] > i_[ZLEN]:
        if rng is not None:
            z[:] = rng.standard_normal(NOISE_BLOCK)
        i_[ZLEN] = NOISE_BLOCK
        zi = 0
    i_[ZI] = zi + 8
    zj = i_[ZI3]
    if zj + NOISE3 > i_[ZLEN3]:
        if rng3 is not None:
            z3[:] = rng3.standard_normal(NOISE_BLOCK)
        i_[ZLEN3] = NOISE_BLOCK
        zj = 0
    i_[ZI3] = zj + NOISE3
    lapse_z = c[C_LAPSE_Z]
    if lapse_z < math.inf:
        zl = z[zi + 8]
        zi += 1
        i_[ZI] = zi + 8
        if t < f[LAPSE_END]:
            return f[SX_OUT], f[SY_OUT], f[SZ_OUT], f[YAW_OUT], i_[BUTTON] != 0
        if zl > lapse_z and i_[BUTTON] == 0 and f[DIST] >= c[C_LAPSE_GUARD]:
            f[LAPSE_END] = t + c[C_LAPSE_TIME]
            return f[SX_OUT], f[SY_OUT], f[SZ_OUT], f[YAW_OUT], False
    npx = f[NPX] = rho * f[NPX] + rc * z[zi]
    npy = f[NPY] = rho * f[NPY] + rc * z[zi + 1]
    npz = f[NPZ] = rho * f[NPZ] + rc * z3[zj]
    nvx = f[NVX] = rho * f[NVX] + rc * z[zi + 2]
    nvy = f[NVY] = rho * f[NVY] + rc * z[zi + 3]
    nvz = f[NVZ] = rho * f[NVZ] + rc * z3[zj + 1]
    sv = _SPEED_NOISE_FLOOR + c[C_WEBER] * math.sqrt(dvx * dvx + dvy * dvy + dvz * dvz)
    svx = dvx + sv * nvx
    svy = dvy + sv * nvy
    svz = dvz + sv * nvz
    pos_noise = c[C_POS_NOISE]
    ex = dpx + pos_noise * npx + mpx - mpx_old + (svx - mvx_old) * delay
    ey = dpy + pos_noise * npy + mpy - mpy_old + (svy - mvy_old) * delay
    ez = dpz + pos_noise * npz + mpz - mpz_old + (svz - mvz_old) * delay
    if c[C_SURPRISE_GAIN] > 0.0:
        eo = np.empty(3)
        eo[0] = ring[rd, 14]
        eo[1] = ring[rd, 15]
        eo[2] = ring[rd, 16]
        seen = np.empty(3)
        seen[0] = dpx + pos_noise * npx
        seen[1] = dpy + pos_noise * npy
        seen[2] = dpz + pos_noise * npz
        mv = np.empty(3)
        mv[0] = mvx_old
        mv[1] = mvy_old
        mv[2] = mvz_old
        _surprise3(f, c, eo, seen, mv, delay, pos_noise)
        ring[w, 14] = ex
        ring[w, 15] = ey
        ring[w, 16] = ez
    # the heading it believes: seen a delay ago, plus the turn it has asked for since
    heading = _wrap(ring[rd, 17] + f[MYAW] - ring[rd, 18])
    seen_speed = math.sqrt(svx * svx + svy * svy + svz * svz)
    wvx = svx + mvx - mvx_old
    wvy = svy + mvy - mvy_old
    wvz = svz + mvz - mvz_old
    press_speed = c[C_PRESS_SPEED]
    still = (seen_speed < press_speed
             and wvx * wvx + wvy * wvy + wvz * wvz < press_speed * press_speed)  # fmt: skip

    # 2. Which target.
    j = i_[J]
    check_t = f[CHECK_T]
    if check_t >= 0.0 and t >= check_t:
        check_t = f[CHECK_T] = -1.0
        if seen_target <= i_[CHECK_J]:
            j = i_[CHECK_J]
            frac[j] *= _RETRY_SHRINK
            i_[SEG] = lmeta[j, 1] - 1
    if check_t < 0.0 and seen_target > j:
        j = seen_target
        i_[SEG] = 0
    if j >= n_targets:
        j = n_targets - 1
    cx = centers[j, 0]
    cy = centers[j, 1]
    cz = centers[j, 2]
    tx = cx - ex
    ty = cy - ey
    tz = cz - ez
    dist = math.sqrt(tx * tx + ty * ty + tz * tz)
    f[DIST] = dist

    # 3. Guidance.
    vdx, vdy, vdz, homing, seg = _guide3(
        i_[SEG], ex, ey, ez, cx, cy, cz, dist, lmeta[j, 0], lmeta[j, 1], lmeta[j, 2], lend[j],
        lseg, lprof, c,
    )  # fmt: skip
    i_[SEG] = seg
    if f[ESCAPE_T] >= 0.0:
        if t < f[ESCAPE_T]:
            vdx = _ESCAPE_SPEED * f[ESCAPE_X]
            vdy = _ESCAPE_SPEED * f[ESCAPE_Y]
            vdz = _ESCAPE_SPEED * f[ESCAPE_Z]
        else:
            f[ESCAPE_T] = -1.0

    # 4. The button.
    button = i_[BUTTON] != 0
    if button:
        if t >= f[RELEASE_T]:
            button = False
            i_[BUTTON] = 0
    elif check_t < 0.0 and t >= f[NEXT_PRESS_T] and dist <= frac[j] * radii[j] and still:
        button = True
        i_[BUTTON] = 1
        jitter = z[zi + 8]
        jitter = -2.0 if jitter < -2.0 else 2.0 if jitter > 2.0 else jitter
        i_[ZI] = zi + 9
        f[RELEASE_T] = t + c[C_PRESS_DURATION] * (1.0 + 0.1 * jitter)
        f[CHECK_T] = f[NEXT_PRESS_T] = t + delay + _CHECK_AFTER
        i_[CHECK_J] = j
        if j + 1 < n_targets:
            j += 1
            i_[SEG] = 0
    i_[J] = j

    # 5. Internal model.
    gain = f[GAIN]
    slow = f[SLOW]
    coef = 0.0
    expected2 = mvx_old * mvx_old + mvy_old * mvy_old + mvz_old * mvz_old
    steady = True
    judge_accel = c[C_JUDGE_ACCEL]
    if judge_accel > 0.0 and m > 1:
        nx = (k + 2) % m
        eax = (ring[nx, 7] - mvx_old) * (1.0 / DT)
        eay = (ring[nx, 8] - mvy_old) * (1.0 / DT)
        eaz = (ring[nx, 9] - mvz_old) * (1.0 / DT)
        steady = eax * eax + eay * eay + eaz * eaz <= judge_accel * judge_accel
    if steady and expected2 > _JUDGE_SPEED2:
        deficit = 1.0 - (svx * mvx_old + svy * mvy_old + svz * mvz_old) / expected2
        deficit = -2.0 if deficit < -2.0 else 1.0 if deficit > 1.0 else deficit
        if deficit < 0.0 or i_[SATURATED] == 0:
            coef = deficit
        elif c[C_WINDUP] > 0.0:
            held = math.sqrt(f[SX_OUT] * f[SX_OUT] + f[SY_OUT] * f[SY_OUT]
                             + f[SZ_OUT] * f[SZ_OUT])  # fmt: skip
            if held > 0.5:
                rho = seen_speed / (scale * held)
                coef = c[C_WINDUP] * (1.0 - gain * rho)
    local = c[C_SLOW_LOCAL]
    if local > 0.0:
        coef_map = coef
        if steady and i_[SATURATED] == 0 and _MAP_JUDGE_SPEED2 < expected2 <= _JUDGE_SPEED2:
            coef_map = 1.0 - (svx * mvx_old + svy * mvy_old + svz * mvz_old) / expected2
            coef_map = -2.0 if coef_map < -2.0 else 1.0 if coef_map > 1.0 else coef_map
        fast = gain - 1.0 - slow_at(f, f[ULAST], local)
        fast += c[C_GAIN_DT] * coef * gain
        fast -= fast * c[C_LEAK]
        _learn_at(f, u_old, local, c[C_SLOW_DT] * coef_map * gain, c[C_SLOW_LEAK])
        u = _big(vdx * inv_s, vdy * inv_s, vdz * inv_s, mode2)
        u = 1.0 if u > 1.0 else u
        f[ULAST] = u
        gain = 1.0 + fast + slow_at(f, u, local)
        gain = _GAIN_MIN if gain < _GAIN_MIN else _GAIN_MAX if gain > _GAIN_MAX else gain
    elif c[C_SLOW_DT] == 0.0 and slow == 0.0:
        if coef != 0.0:
            gain += c[C_GAIN_DT] * coef * gain
        gain += (1.0 - gain) * c[C_LEAK]
        gain = _GAIN_MIN if gain < _GAIN_MIN else _GAIN_MAX if gain > _GAIN_MAX else gain
    else:
        fast = gain - 1.0 - slow
        fast += c[C_GAIN_DT] * coef * gain
        slow += c[C_SLOW_DT] * coef * gain
        fast -= fast * c[C_LEAK]
        slow -= slow * c[C_SLOW_LEAK]
        gain = 1.0 + fast + slow
        gain = _GAIN_MIN if gain < _GAIN_MIN else _GAIN_MAX if gain > _GAIN_MAX else gain
        slow = _SLOW_MIN if slow < _SLOW_MIN else _SLOW_MAX if slow > _SLOW_MAX else slow
        f[SLOW] = slow
    f[GAIN] = gain
    g = gain * inv_s
    if c[C_SURPRISE_GAIN] > 0.0:
        boost = c[C_SURPRISE_GAIN] * f[LOST]
        g *= 1.0 + (_BOOST_MAX if boost > _BOOST_MAX else boost)
    ix = g * vdx
    iy = g * vdy
    iz = g * vdz
    if mode2:  # into the body frame, by the heading it believes
        ch = math.cos(heading)
        sh = math.sin(heading)
        ix, iy = ix * ch + iy * sh, ix * sh - iy * ch
    big = _big(ix, iy, iz, mode2)
    saturated = big > 1.0
    i_[SATURATED] = 1 if saturated else 0
    if f[ESCAPE_T] < 0.0 and (
        (big * scale > _STUCK_PUSH and seen_speed < _STUCK_SPEED)
        or (not homing and seen_speed < _STALL_SPEED
            and mvx * mvx + mvy * mvy + mvz * mvz > _STALL_PUSH2)
    ):  # fmt: skip
        f[STUCK_T] += DT
        if f[STUCK_T] >= _STUCK_TIME:
            _start_escape3(f, prims, t, ex, ey, ez)
    else:
        f[STUCK_T] = 0.0
    if saturated:
        ix /= big
        iy /= big
        iz /= big
    # the heading: turn toward the horizontal desired velocity
    iyaw = 0.0
    if mode2 and vdx * vdx + vdy * vdy > _YAW_MIN_SPEED * _YAW_MIN_SPEED:
        iyaw = _wrap(math.atan2(vdy, vdx) - heading) * c[C_YAW_GAIN]
        iyaw = 1.0 if iyaw > 1.0 else -1.0 if iyaw < -1.0 else iyaw
    # 6. The hand.
    mag = math.sqrt(ix * ix + iy * iy + iz * iz)
    sd = (c[C_MOTOR] * mag + c[C_TREMOR]) * c[C_KAPPA]
    hx = f[HX] = f[HX] + alpha * (ix + sd * z[zi + 4] - f[HX])
    hy = f[HY] = f[HY] + alpha * (iy + sd * z[zi + 5] - f[HY])
    hz = f[HZ] = f[HZ] + alpha * (iz + sd * z3[zj + 2] - f[HZ])
    drx = f[DRX] = c[C_DRIFT_RHO] * f[DRX] + c[C_DRIFT_C] * z[zi + 6]
    dry = f[DRY] = c[C_DRIFT_RHO] * f[DRY] + c[C_DRIFT_C] * z[zi + 7]
    drz = f[DRZ] = c[C_DRIFT_RHO] * f[DRZ] + c[C_DRIFT_C] * z3[zj + 3]
    hx += drx * mag
    hy += dry * mag
    hz += drz * mag
    sx = 1.0 if hx > 1.0 else -1.0 if hx < -1.0 else hx
    sy = 1.0 if hy > 1.0 else -1.0 if hy < -1.0 else hy
    sz = 1.0 if hz > 1.0 else -1.0 if hz < -1.0 else hz
    f[SX_OUT] = sx
    f[SY_OUT] = sy
    f[SZ_OUT] = sz
    syaw = 0.0
    if mode2:
        ay = -iyaw if iyaw < 0.0 else iyaw
        sdy = (c[C_MOTOR] * ay + c[C_TREMOR]) * c[C_KAPPA]
        hyaw = f[HYAW] = f[HYAW] + alpha * (iyaw + sdy * z3[zj + 4] - f[HYAW])
        syaw = 1.0 if hyaw > 1.0 else -1.0 if hyaw < -1.0 else hyaw
        f[MYAW] = f[MYAW] + iyaw * c[C_MAX_YAW_RATE] * DT  # the turn it asked for
    f[YAW_OUT] = syaw
    # The internal model's prediction of the response to the feed-forward (world frame).
    fx = vdx * inv_s
    fy = vdy * inv_s
    fz = vdz * inv_s
    big = _big(fx, fy, fz, mode2)
    if big > 1.0:
        fx /= big
        fy /= big
        fz /= big
    fx = f[FX] = f[FX] + alpha * (fx - f[FX])
    fy = f[FY] = f[FY] + alpha * (fy - f[FY])
    fz = f[FZ] = f[FZ] + alpha * (fz - f[FZ])
    dmx = scale * fx - mvx
    dmy = scale * fy - mvy
    dmz = scale * fz - mvz
    dm2 = dmx * dmx + dmy * dmy + dmz * dmz
    dv_max = c[C_DV_MAX]
    if dm2 > dv_max * dv_max:
        r = dv_max / math.sqrt(dm2)
        dmx *= r
        dmy *= r
        dmz *= r
    mvx += dmx
    mvy += dmy
    mvz += dmz
    f[MVX] = mvx
    f[MVY] = mvy
    f[MVZ] = mvz
    f[MPX] = mpx + mvx * DT
    f[MPY] = mpy + mvy * DT
    f[MPZ] = mpz + mvz * DT
    return sx, sy, sz, syaw, button
