"""The synthetic pilot's tick, compiled (numba): the one implementation of ``act``.

:class:`~vsrc.pilots.synthetic.SyntheticPilot` keeps its state in the arrays of a
:class:`PilotState` tuple and calls :func:`act` once per tick, from Python (the
``Flight`` stepper, the app) or from the compiled trial loop
(:mod:`vsrc.engine.loop`), so both paths run the same arithmetic on the same state
and draw the same normals from the same generator. The model itself is described in
:mod:`vsrc.pilots.synthetic` and ``docs/pilot.md``; this module only transcribes it.

State layout (indices below): ``f`` float state, ``i`` integer state, ``c`` the
per-pilot constants, ``ring`` the delay line of observations (one row per tick: the
seen ``px, py, vx, vy, target``, the internal model's ``mvx, mvy, mpx, mpy``, the
feed-forward deflection ``u`` of the command then, and the believed position ``ex, ey``
of that tick, NaN until known or with the surprise push off), ``frac`` the press
fraction per target, ``z`` the block of standard normals, and the route's legs: ``lseg`` (one row
per segment of every leg: ``ax, ay, ux, uy, length, s0``), ``lmeta`` (per leg: first
segment, segment count, first profile sample), ``lend`` (per leg: its length [m]),
``lprof`` (per 5 cm sample: planned speed [m/s], clearance ahead [m]); ``walls`` (per wall segment
``ax, ay, dx, dy, |d|²``), ``centers`` and ``radii``.

The generator is not part of the state: unboxing a ``numpy.random.Generator`` costs
numba about 14 µs a call, more than the tick. The compiled loop passes it to
:func:`act`, which draws a new block of normals when the old one runs out; the Python
driver passes ``None`` and draws the block itself just before, under the same
condition (:func:`needs_normals`), so both take the same numbers from the stream.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = ["PilotState", "act", "needs_normals", "slow_at"]

# float state
(NPX, NPY, NVX, NVY, DRX, DRY, GAIN, HX, HY, FX, FY, MVX, MVY, MPX, MPY, RELEASE_T, CHECK_T,
 NEXT_PRESS_T, STUCK_T, ESCAPE_T, ESCAPE_X, ESCAPE_Y, SLOW, LAPSE_END, SX_OUT,
 SY_OUT, DIST, ULAST, LOST) = range(29)  # fmt: skip
SLOW_NODES = 11  # nodes of the deflection-specific slow process, at u = 0, 0.1, …, 1
W0 = 29  # f[W0 + k]: the deflection-specific slow process's weight at node k
N_F = W0 + SLOW_NODES
# integer state
J, SEG, K, ZI, ZLEN, CHECK_J, BUTTON, SATURATED = range(8)
N_I = 8
# constants
(C_M, C_RHO, C_RC, C_POS_NOISE, C_WEBER, C_DELAY, C_HOMING, C_SQRT2B, C_CRUISE, C_STEER,
 C_LOOK, C_PRESS_SPEED, C_PRESS_DURATION, C_INV_S, C_SCALE, C_GAIN_DT, C_LEAK, C_ALPHA,
 C_KAPPA, C_MOTOR, C_TREMOR, C_DRIFT_RHO, C_DRIFT_C, C_DV_MAX, C_STYLE, C_WINDUP, C_SLOW_DT,
 C_SLOW_LEAK, C_LAPSE_Z, C_LAPSE_TIME, C_ZNEED, C_LAPSE_GUARD, C_JUDGE_ACCEL,
 C_SLOW_LOCAL, C_SURPRISE_GAIN, C_SURPRISE_LEAK, C_SURPRISE_Z) = range(37)  # fmt: skip
N_C = 37

DT = 0.01  # the simulator's tick [s] (vsrc.sim.dynamics.DT; a test ties the two)
DS = 0.05  # sampling of the speed profile along a leg [m]
_INV_DS = 1.0 / DS
_HOME_RADIUS = 0.5  # distance from the target centre where homing takes over [m]
_SPEED_NOISE_FLOOR = 0.02  # perceptual speed noise at rest [m/s]
CREEP = 0.2  # least speed the pilot asks for along the route [m/s]
_LOOK_MIN = 0.3  # shortest look-ahead distance of the pursuit [m]
_RETURN_MAX = 1.0  # largest speed of a return to the route [m/s]
_STUCK_PUSH = 0.5  # speed the pilot's push should give, to count as firm [m/s]
_STUCK_SPEED = 0.1  # seen speed below which the robot is not answering [m/s]
_STALL_SPEED = 0.05  # seen speed of a robot that does not move at all [m/s]
_STALL_PUSH2 = 0.15**2  # (expected speed [m/s])² of a push that should move it
_STUCK_TIME = 0.5  # how long before the pilot notices and backs away [s]
_ESCAPE_SPEED = 1.0  # speed asked for while backing away [m/s]
_ESCAPE_TIME = 0.5  # how long it backs away [s]
_JUDGE_SPEED2 = 1.0**2  # (expected speed above which the pilot judges the response)² [m²/s²]
# (expected speed above which the deflection-specific slow process learns)²: five times
# the perceptual speed noise at rest [m²/s²]
_MAP_JUDGE_SPEED2 = (5.0 * _SPEED_NOISE_FLOOR) ** 2
_GAIN_MIN, _GAIN_MAX = 0.2, 10.0  # range of the push-harder gain [1]
_SLOW_MIN, _SLOW_MAX = -0.5, 1.0  # range of the slow process's share of the gain [1]
_LOCAL_MAX = _GAIN_MAX - 1.0  # upper bound of a deflection-specific weight [1]
_NODE_STEP = 1.0 / (SLOW_NODES - 1)  # spacing of the nodes in deflection [stick units]
# The surprise push (docs/pilot.md §6): the robot seen short of where the pilot believed
# it was, beyond a criterion in standard deviations of its own noise (the trait
# surprise_threshold), is a detected unexpected slow-down (Miller & Elkind 1967).
_SURPRISE_MIN_SPEED2 = 0.1**2  # (expected speed below which nothing is judged)² [m²/s²]
_BOOST_MAX = _GAIN_MAX - 1.0  # largest surprise boost of the push [1]
_CHECK_AFTER = 0.15  # time after the delay at which the pilot judges a press [s]
_RETRY_SHRINK = 0.6  # factor on the press radius after a press that did not count [1]
NOISE_BLOCK = 8 * 1024  # standard normals drawn from the generator at a time


class PilotState(NamedTuple):
    """Everything :func:`act` reads and writes (see the module docstring)."""

    f: np.ndarray
    i: np.ndarray
    c: np.ndarray
    ring: np.ndarray
    frac: np.ndarray
    z: np.ndarray
    lseg: np.ndarray
    lmeta: np.ndarray
    lend: np.ndarray
    lprof: np.ndarray
    walls: np.ndarray
    centers: np.ndarray
    radii: np.ndarray


@njit(cache=True)
def slow_at(f, u, local):
    """The deflection-specific slow process read at feed-forward deflection ``u``
    [stick units]: the kernel-weighted mean of its node weights ``f[W0:]``, with
    Gaussian kernels of width ``1/local`` stick units (Nadaraya–Watson). [1]"""
    num = 0.0
    den = 0.0
    for k in range(SLOW_NODES):
        d = local * (u - k * _NODE_STEP)
        w = math.exp(-0.5 * d * d)
        num += f[W0 + k] * w
        den += w
    return num / den


@njit(cache=True)
def _learn_at(f, u, local, step, leak):
    """Teach the node weights ``step`` [1] learned at deflection ``u``, each node by its
    kernel weight (the local generalisation), then let every node forget by ``leak``."""
    for k in range(SLOW_NODES):
        d = local * (u - k * _NODE_STEP)
        w = f[W0 + k] + step * math.exp(-0.5 * d * d)
        w -= w * leak
        f[W0 + k] = _SLOW_MIN if w < _SLOW_MIN else _LOCAL_MAX if w > _LOCAL_MAX else w


@njit(cache=True)
def _start_escape(f, walls, t, ex, ey):
    """Begin backing away from the wall nearest the believed position (ex, ey) [m]."""
    best = math.inf
    bx = 0.0
    by = 0.0
    for w in range(walls.shape[0]):
        ax = walls[w, 0]
        ay = walls[w, 1]
        dx = walls[w, 2]
        dy = walls[w, 3]
        g = ((ex - ax) * dx + (ey - ay) * dy) / walls[w, 4]
        g = 0.0 if g < 0.0 else 1.0 if g > 1.0 else g
        wx = ex - ax - g * dx
        wy = ey - ay - g * dy
        d2 = wx * wx + wy * wy
        if d2 < best:
            best = d2
            bx = wx
            by = wy
    n = math.sqrt(best)
    if not (n > 1e-12 and math.isfinite(n)):
        return
    f[ESCAPE_X] = bx / n
    f[ESCAPE_Y] = by / n
    f[ESCAPE_T] = t + _ESCAPE_TIME
    f[STUCK_T] = 0.0
    f[GAIN] = 1.0
    f[LOST] = 0.0


@njit(cache=True)
def _guide(s_i, ex, ey, cx, cy, dist, seg0, nseg, prof0, end, lseg, lprof, c):
    """Pure pursuit along leg ``j`` (or homing): (vdx, vdy, homing, new segment index)."""
    last = nseg - 1
    i = s_i
    wx = ex - lseg[seg0 + i, 0]
    wy = ey - lseg[seg0 + i, 1]
    ux = lseg[seg0 + i, 2]
    uy = lseg[seg0 + i, 3]
    along = wx * ux + wy * uy
    if along > lseg[seg0 + i, 4] and i < last:
        while along > lseg[seg0 + i, 4] and i < last:
            i += 1
            wx = ex - lseg[seg0 + i, 0]
            wy = ey - lseg[seg0 + i, 1]
            ux = lseg[seg0 + i, 2]
            uy = lseg[seg0 + i, 3]
            along = wx * ux + wy * uy
    elif along < 0.0 and i > 0:
        i -= 1
        wx = ex - lseg[seg0 + i, 0]
        wy = ey - lseg[seg0 + i, 1]
        ux = lseg[seg0 + i, 2]
        uy = lseg[seg0 + i, 3]
        along = wx * ux + wy * uy
    length_i = lseg[seg0 + i, 4]
    s = lseg[seg0 + i, 5] + (0.0 if along < 0.0 else length_i if along > length_i else along)
    homing = dist < _HOME_RADIUS or s >= end - 1e-9
    tx = cx - ex
    ty = cy - ey
    style = c[C_STYLE]  # this trial's speed factor (practice, trial-to-trial variation)
    if homing:
        speed = dist / c[C_HOMING]
        cap = c[C_SQRT2B] * math.sqrt(dist)
        if cap < speed:
            speed = cap
        if c[C_CRUISE] < speed:
            speed = c[C_CRUISE]
        speed *= style
        if dist > 1e-9:
            return speed * tx / dist, speed * ty / dist, homing, i
        return 0.0, 0.0, homing, i
    idx = int(s * _INV_DS)
    lateral = ux * wy - uy * wx  # signed distance left of the route [m]
    off = -lateral if lateral < 0.0 else lateral
    steer_time = c[C_STEER]
    look_time = c[C_LOOK]
    speed = (lprof[prof0 + idx, 1] - off) / steer_time * style  # the room left (steering law)
    if speed < CREEP:
        speed = CREEP
    if lprof[prof0 + idx, 0] * style < speed:
        speed = lprof[prof0 + idx, 0] * style
    look = speed * look_time
    if look < _LOOK_MIN:
        look = _LOOK_MIN
    back = off / look_time  # off the route, it heads back at least this fast
    if back > _RETURN_MAX:
        back = _RETURN_MAX
    if back > speed:
        speed = back
    sc = s + look
    if sc >= end:
        qx = cx - ex
        qy = cy - ey
    else:
        n = i
        while n < last and lseg[seg0 + n, 5] + lseg[seg0 + n, 4] < sc:
            n += 1
        r = sc - lseg[seg0 + n, 5]
        qx = lseg[seg0 + n, 0] + lseg[seg0 + n, 2] * r - ex
        qy = lseg[seg0 + n, 1] + lseg[seg0 + n, 3] * r - ey
    q = math.sqrt(qx * qx + qy * qy)
    if q > 1e-9:
        return speed * qx / q, speed * qy / q, homing, i
    return 0.0, 0.0, homing, i


@njit(cache=True)
def _surprise(f, c, ex_old, ey_old, px_seen, py_seen, mvx_old, mvy_old, delay, pos_noise):
    """Update the distance the robot has been seen to lose against the pilot's own
    prediction, ``LOST`` [m].

    ``(ex_old, ey_old)`` is where the pilot believed the robot was a delay ago (its
    estimate then), ``(px_seen, py_seen)`` where it now sees it was at that moment;
    the shortfall along the internal model's velocity of that moment, beyond the
    detection criterion (``surprise_threshold`` standard deviations of its own position and
    speed noise over the delay), is a detected unexpected slow-down. ``LOST`` holds
    the largest recent one, fading over ``surprise_memory``."""
    lost = f[LOST] * (1.0 - c[C_SURPRISE_LEAK])
    expected2 = mvx_old * mvx_old + mvy_old * mvy_old
    if expected2 > _SURPRISE_MIN_SPEED2 and math.isfinite(ex_old):
        expected = math.sqrt(expected2)
        short = ((ex_old - px_seen) * mvx_old + (ey_old - py_seen) * mvy_old) / expected
        noise = pos_noise + (_SPEED_NOISE_FLOOR + c[C_WEBER] * expected) * delay
        excess = short - c[C_SURPRISE_Z] * noise
        if excess > lost:
            lost = excess
    f[LOST] = lost


def needs_normals(state: PilotState) -> bool:
    """Whether the next :func:`act` starts a new block of normals (``state.z``)."""
    return bool(state.i[ZI] + state.c[C_ZNEED] > state.i[ZLEN])


@njit(cache=True)
def act(t, px, py, vx, vy, target, state, rng):
    """One tick of the pilot: ``(stick_x, stick_y, button)`` from the observation.

    ``t`` [s], ``(px, py)`` [m] and ``(vx, vy)`` [m/s] are what the subject sees now,
    ``target`` the index of the current target; ``state`` a :class:`PilotState`,
    updated in place. ``rng`` is the trial's generator, or None when the caller has
    already put the new block in ``state.z`` (see the module docstring).
    """
    f, i_, c, ring, frac, z, lseg, lmeta, lend, lprof, walls, centers, radii = state
    m = int(c[C_M])
    rho = c[C_RHO]
    rc = c[C_RC]
    delay = c[C_DELAY]
    inv_s = c[C_INV_S]
    scale = c[C_SCALE]
    alpha = c[C_ALPHA]
    n_targets = centers.shape[0]
    # 1. Perception: what was seen `delay` ago, with noise, extrapolated over the delay.
    k = i_[K]
    if k == 0:
        for r in range(m):
            ring[r, 0] = px
            ring[r, 1] = py
            ring[r, 2] = vx
            ring[r, 3] = vy
            ring[r, 4] = target
            ring[r, 5] = 0.0
            ring[r, 6] = 0.0
            ring[r, 7] = 0.0
            ring[r, 8] = 0.0
            ring[r, 9] = 0.0
            ring[r, 10] = math.nan
            ring[r, 11] = math.nan
    mvx = f[MVX]
    mvy = f[MVY]
    mpx = f[MPX]
    mpy = f[MPY]
    w = k % m
    ring[w, 0] = px
    ring[w, 1] = py
    ring[w, 2] = vx
    ring[w, 3] = vy
    ring[w, 4] = target
    ring[w, 5] = mvx
    ring[w, 6] = mvy
    ring[w, 7] = mpx
    ring[w, 8] = mpy
    ring[w, 9] = f[ULAST]
    ring[w, 10] = math.nan  # the believed position, once it is known (not in a lapse)
    ring[w, 11] = math.nan
    rd = (k + 1) % m
    dpx = ring[rd, 0]
    dpy = ring[rd, 1]
    dvx = ring[rd, 2]
    dvy = ring[rd, 3]
    seen_target = int(ring[rd, 4])
    mvx_old = ring[rd, 5]
    mvy_old = ring[rd, 6]
    mpx_old = ring[rd, 7]
    mpy_old = ring[rd, 8]
    u_old = ring[rd, 9]
    i_[K] = k + 1
    zi = i_[ZI]
    if zi + c[C_ZNEED] > i_[ZLEN]:
        if rng is not None:
            z[:] = rng.standard_normal(NOISE_BLOCK)
        i_[ZLEN] = NOISE_BLOCK
        zi = 0
    i_[ZI] = zi + 8
    # An attention lapse: nothing is perceived and the hand holds the stick where it was.
    lapse_z = c[C_LAPSE_Z]
    if lapse_z < math.inf:
        zl = z[zi + 8]
        zi += 1
        i_[ZI] = zi + 8
        if t < f[LAPSE_END]:
            return f[SX_OUT], f[SY_OUT], i_[BUTTON] != 0
        if zl > lapse_z and i_[BUTTON] == 0 and f[DIST] >= c[C_LAPSE_GUARD]:
            f[LAPSE_END] = t + c[C_LAPSE_TIME]
            return f[SX_OUT], f[SY_OUT], False
    npx = f[NPX] = rho * f[NPX] + rc * z[zi]
    npy = f[NPY] = rho * f[NPY] + rc * z[zi + 1]
    nvx = f[NVX] = rho * f[NVX] + rc * z[zi + 2]
    nvy = f[NVY] = rho * f[NVY] + rc * z[zi + 3]
    sv = _SPEED_NOISE_FLOOR + c[C_WEBER] * math.sqrt(dvx * dvx + dvy * dvy)
    svx = dvx + sv * nvx
    svy = dvy + sv * nvy
    # Where it is now: the seen position, moved on at the seen velocity, plus the change
    # of course its own commands have asked for since (efference copy).
    pos_noise = c[C_POS_NOISE]
    ex = dpx + pos_noise * npx + mpx - mpx_old + (svx - mvx_old) * delay
    ey = dpy + pos_noise * npy + mpy - mpy_old + (svy - mvy_old) * delay
    if c[C_SURPRISE_GAIN] > 0.0:  # where it believed the robot was a delay ago, and now sees it
        _surprise(f, c, ring[rd, 10], ring[rd, 11], dpx + pos_noise * npx, dpy + pos_noise * npy,
                  mvx_old, mvy_old, delay, pos_noise)  # fmt: skip
        ring[w, 10] = ex
        ring[w, 11] = ey
    seen_speed = math.sqrt(svx * svx + svy * svy)
    # Stopped, as far as it can tell: seen so, and its commands since have not changed it.
    wvx = svx + mvx - mvx_old
    wvy = svy + mvy - mvy_old
    press_speed = c[C_PRESS_SPEED]
    still = seen_speed < press_speed and wvx * wvx + wvy * wvy < press_speed * press_speed

    # 2. Which target: judge the last press once its result can have been seen.
    j = i_[J]
    check_t = f[CHECK_T]
    if check_t >= 0.0 and t >= check_t:
        check_t = f[CHECK_T] = -1.0
        if seen_target <= i_[CHECK_J]:  # it did not count: back, aim closer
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
    tx = cx - ex
    ty = cy - ey
    dist = math.sqrt(tx * tx + ty * ty)
    f[DIST] = dist  # (a lapse does not start this close to the target: lapse_guard)

    # 3. Guidance: desired velocity along the leg (pure pursuit), or homing.
    vdx, vdy, homing, seg = _guide(
        i_[SEG], ex, ey, cx, cy, dist, lmeta[j, 0], lmeta[j, 1], lmeta[j, 2], lend[j],
        lseg, lprof, c,
    )  # fmt: skip
    i_[SEG] = seg
    if f[ESCAPE_T] >= 0.0:  # backing away from a wall that holds the robot
        if t < f[ESCAPE_T]:
            vdx = _ESCAPE_SPEED * f[ESCAPE_X]
            vdy = _ESCAPE_SPEED * f[ESCAPE_Y]
        else:
            f[ESCAPE_T] = -1.0

    # 4. The button: press when believed inside and stopped; hold; then move on.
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

    # 5. Internal model: stick = gain · v_des / expected_scale. The gain grows when the
    # robot is seen slower than the model expected for the feed-forward, shrinks when it
    # is seen faster, and relaxes to 1 when there is nothing to judge. With judge_accel,
    # the response is judged only while the expected velocity is steady.
    gain = f[GAIN]
    slow = f[SLOW]
    coef = 0.0
    expected2 = mvx_old * mvx_old + mvy_old * mvy_old
    steady = True
    judge_accel = c[C_JUDGE_ACCEL]
    if judge_accel > 0.0 and m > 1:  # the expectation's acceleration a delay ago
        nx = (k + 2) % m
        eax = (ring[nx, 5] - mvx_old) * (1.0 / DT)
        eay = (ring[nx, 6] - mvy_old) * (1.0 / DT)
        steady = eax * eax + eay * eay <= judge_accel * judge_accel
    if steady and expected2 > _JUDGE_SPEED2:
        deficit = 1.0 - (svx * mvx_old + svy * mvy_old) / expected2
        deficit = -2.0 if deficit < -2.0 else 1.0 if deficit > 1.0 else deficit
        if deficit < 0.0 or i_[SATURATED] == 0:
            coef = deficit
        elif c[C_WINDUP] > 0.0:  # at the stop: it learns how little a full stick gives
            held = math.sqrt(f[SX_OUT] * f[SX_OUT] + f[SY_OUT] * f[SY_OUT])
            if held > 0.5:  # toward the gain 1/rho that would give what it wants
                rho = seen_speed / (scale * held)
                coef = c[C_WINDUP] * (1.0 - gain * rho)
    local = c[C_SLOW_LOCAL]
    if local > 0.0:  # a fast process and a slow mapping over the deflection, summed
        coef_map = coef  # the mapping also learns from slow steady moves
        if steady and i_[SATURATED] == 0 and _MAP_JUDGE_SPEED2 < expected2 <= _JUDGE_SPEED2:
            coef_map = 1.0 - (svx * mvx_old + svy * mvy_old) / expected2
            coef_map = -2.0 if coef_map < -2.0 else 1.0 if coef_map > 1.0 else coef_map
        fast = gain - 1.0 - slow_at(f, f[ULAST], local)
        fast += c[C_GAIN_DT] * coef * gain
        fast -= fast * c[C_LEAK]
        # credited to the deflection of the command whose response was judged
        _learn_at(f, u_old, local, c[C_SLOW_DT] * coef_map * gain, c[C_SLOW_LEAK])
        u = (-vdx if vdx < 0.0 else vdx) * inv_s
        u_y = (-vdy if vdy < 0.0 else vdy) * inv_s
        if u_y > u:
            u = u_y
        u = 1.0 if u > 1.0 else u
        f[ULAST] = u
        gain = 1.0 + fast + slow_at(f, u, local)
        gain = _GAIN_MIN if gain < _GAIN_MIN else _GAIN_MAX if gain > _GAIN_MAX else gain
    elif c[C_SLOW_DT] == 0.0 and slow == 0.0:  # one adaptive process
        if coef != 0.0:
            gain += c[C_GAIN_DT] * coef * gain
        gain += (1.0 - gain) * c[C_LEAK]
        gain = _GAIN_MIN if gain < _GAIN_MIN else _GAIN_MAX if gain > _GAIN_MAX else gain
    else:  # a fast and a slow process (Smith, Ghazizadeh & Shadmehr 2006), summed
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
    if c[C_SURPRISE_GAIN] > 0.0:  # the surprise push: a sudden slow-down makes it push harder
        boost = c[C_SURPRISE_GAIN] * f[LOST]
        g *= 1.0 + (_BOOST_MAX if boost > _BOOST_MAX else boost)
    ix = g * vdx
    iy = g * vdy
    big = -ix if ix < 0.0 else ix
    big_y = -iy if iy < 0.0 else iy
    if big_y > big:
        big = big_y
    saturated = big > 1.0
    i_[SATURATED] = 1 if saturated else 0
    # A firm push the robot does not answer: after a while, back away from the wall.
    # (Or, on the way, any push the robot does not answer at all.)
    if f[ESCAPE_T] < 0.0 and (
        (big * scale > _STUCK_PUSH and seen_speed < _STUCK_SPEED)
        or (not homing and seen_speed < _STALL_SPEED and mvx * mvx + mvy * mvy > _STALL_PUSH2)
    ):
        f[STUCK_T] += DT
        if f[STUCK_T] >= _STUCK_TIME:
            _start_escape(f, walls, t, ex, ey)
    else:
        f[STUCK_T] = 0.0
    if saturated:
        ix /= big
        iy /= big
    # 6. The hand: signal-dependent noise, neuromuscular lag, slow drift, the gate.
    mag = math.sqrt(ix * ix + iy * iy)
    sd = (c[C_MOTOR] * mag + c[C_TREMOR]) * c[C_KAPPA]
    hx = f[HX] = f[HX] + alpha * (ix + sd * z[zi + 4] - f[HX])
    hy = f[HY] = f[HY] + alpha * (iy + sd * z[zi + 5] - f[HY])
    drx = f[DRX] = c[C_DRIFT_RHO] * f[DRX] + c[C_DRIFT_C] * z[zi + 6]
    dry = f[DRY] = c[C_DRIFT_RHO] * f[DRY] + c[C_DRIFT_C] * z[zi + 7]
    hx += drx * mag
    hy += dry * mag
    sx = 1.0 if hx > 1.0 else -1.0 if hx < -1.0 else hx
    sy = 1.0 if hy > 1.0 else -1.0 if hy < -1.0 else hy
    f[SX_OUT] = sx
    f[SY_OUT] = sy
    # The internal model's prediction of the robot's response to the feed-forward.
    fx = vdx * inv_s
    fy = vdy * inv_s
    big = -fx if fx < 0.0 else fx
    big_y = -fy if fy < 0.0 else fy
    if big_y > big:
        big = big_y
    if big > 1.0:
        fx /= big
        fy /= big
    fx = f[FX] = f[FX] + alpha * (fx - f[FX])
    fy = f[FY] = f[FY] + alpha * (fy - f[FY])
    dmx = scale * fx - mvx
    dmy = scale * fy - mvy
    dm2 = dmx * dmx + dmy * dmy
    dv_max = c[C_DV_MAX]
    if dm2 > dv_max * dv_max:
        r = dv_max / math.sqrt(dm2)
        dmx *= r
        dmy *= r
    mvx += dmx
    mvy += dmy
    f[MVX] = mvx
    f[MVY] = mvy
    f[MPX] = mpx + mvx * DT
    f[MPY] = mpy + mvy * DT
    return sx, sy, button
