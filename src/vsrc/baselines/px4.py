"""PX4 Collision Prevention ("PX4-CP"), the velocity-setpoint version, one tick.

Source
------
PX4-Autopilot ``src/lib/collision_prevention/CollisionPrevention.cpp``,
``CollisionPrevention::_calculateConstrainedSetpoint(Vector2f &setpoint, const
Vector2f &curr_pos, const Vector2f &curr_vel)`` and ``_adaptSetpointDirection``, the
version that limits the *velocity* setpoint of Position mode (the one PX4 releases
shipped before the acceleration-based rewrite of pull request #23507, merged in
November 2024: the PX4 user guide for v1.13 and v1.15 describes this version and the
guide for v1.16 the rewrite, so v1.13–v1.15, v1.14 among them, ship it; that this
commit's function is the v1.14.0 tag's line for line was not checked). Read at
commit ``2f96440c7ec8d63b1e38c36b0d51158524975488`` of the Holybro/PX4-Autopilot fork
(its function matches a second stored copy of the velocity version line for line; the
fork adds a ``constrainAccelerationSetpoint``, not used here). The upstream file at
PX4/PX4-Autopilot ``970e500d`` has since replaced it by an acceleration-setpoint
version, ``_constrainAccelerationSetpoint``, that a velocity-command robot cannot use.
The braking curve is ``math::trajectory::computeMaxSpeedFromDistance`` of
``src/lib/mathlib/math/TrajMath.hpp``; the defaults ``CP_DELAY``, ``CP_GUIDE_ANG``,
``CP_GO_NO_DATA`` and ``CP_DIST`` are those of ``collisionprevention_params.c``
(upstream ``25ed6b67``); ``MPC_XY_P``, ``MPC_JERK_MAX``, ``MPC_ACC_HOR`` those of
``mc_pos_control_params.c``.

What it does (transcribed)
--------------------------
The obstacle map has ``360 / INTERNAL_MAP_INCREMENT_DEG`` bins; the version read has
``INTERNAL_MAP_INCREMENT_DEG = 10`` (36 bins of 10°; the MAVLink ``OBSTACLE_DISTANCE``
message carries 72 bins of 5°, of which the internal map keeps every second).
Bin ``i`` points at ``i·10°`` *clockwise* from the nose (PX4's body frame is FRD: x
forward, y to the right; the robot faces world +x, so :meth:`Filter.run` and the
compiled tick run :func:`kernel` on the world mirrored in the x axis and mirror the
command back; docs/baselines.md, "Body frames") and holds the distance in whole centimetres
(``uint16(100·d + 0.5)``), ``max_distance + 1 cm`` when the sensor saw nothing in
range, ``UINT16_MAX`` when the bin is outside the sensor's field of view (no data).

1. The setpoint direction is moved by at most ``CP_GUIDE_ANG`` to the neighbouring
   bin of least cost ``CP_DIST·50·|Δi| − mean3(d) − d`` (``_adaptSetpointDirection``;
   distances in cm), i.e. toward free space; the direction snaps to that bin's angle.
2. For every bin with data and ``bin·setpoint_dir > 0``: the stopping distance is
   ``max(0, d − max(min_distance, CP_DIST) − v∥·CP_DELAY)`` with ``v∥ = max(0,
   curr_vel·bin)``; the speed limit is ``min(MPC_XY_P·stop, v_smooth(stop))`` where
   ``v_smooth = ½(−b + sqrt(b² + 8·a·stop))``, ``b = 4a²/j`` (jerk-limited braking),
   divided by the projection ``bin·dir`` when it exceeds 0.01.
3. A setpoint pointing into a bin without data is cut to zero unless
   ``CP_GO_NO_DATA``; with no bin in the field of view nothing may move.
4. The output is ``dir · min(|setpoint|, limits)``: the direction is kept (after
   guidance), only the speed is cut, so motion along a wall is slowed as well.

A perfect map or a LIDAR scan gives the bin distances here: bin ``floor(θ/10°)`` of
each point at bearing θ (clockwise) from the robot centre takes the nearest range (the
bin assignment of ``_addDistanceSensorData``). PX4 computes in ``float``; this
transcription computes in double (results differ by float rounding).

Data age (transcribed; ``data_age`` [s], the age of the points: 0 for a static map)
----------------------------------------------------------------------------------
In the version read, ``_calculateConstrainedSetpoint`` uses the age of the data
three ways (``RANGE_STREAM_TIMEOUT_US`` = 500 ms and ``TIMEOUT_HOLD_US`` = 5 s are
``CollisionPrevention.hpp`` constants at the same commit)::

    if ((constrain_time - _obstacle_map_body_frame.timestamp) < RANGE_STREAM_TIMEOUT_US) {
        ...
        for each bin i:
            const hrt_abstime data_age = constrain_time - _data_timestamps[i];
            if (data_age > RANGE_STREAM_TIMEOUT_US) distances[i] = UINT16_MAX;  // no data
            ...
            float delay_distance = curr_vel_parallel * col_prev_dly;
            if (distance < max_range)
                delay_distance += curr_vel_parallel * (data_age * 1e-6f);
            const float stop_distance = max(0, distance - min_dist_to_keep - delay_distance);
        ...
    } else {
        setpoint = setpoint * 0;         // "allow no movement"
        // and, after TIMEOUT_HOLD_US of stale data (warning at most once a second,
        // CP active for longer than that): _publishVehicleCmdDoLoiter()
    }

So (1) every bin that holds an obstacle (``distance < max_range``: not the
"nothing in range" value ``max + 1 cm``) adds ``v∥·data_age`` to the delay
distance: the robot may have moved toward it since the data was taken; (2) data
older than 500 ms is no data; (3) a map older than 500 ms stops the vehicle (the
setpoint times 0, whatever its length), and after 5 s PX4 switches to Loiter. The
upstream acceleration version (PX4/PX4-Autopilot, stored at ``001d722a``,
``_getVelocityCompensationAcceleration``) keeps the same ``v∥·data_age`` term.

Here the points have one age, ``data_age`` (the fused map's timestamp is the scan's,
and every bin's timestamp is too), so (3) comes first: ``data_age >= 0.5`` gives a
zero command (reason ``stale``), and (2) can then never act (a bin older than 0.5 s
only exists with per-bin timestamps). (1) is applied as in the source, in seconds.
The Loiter switch is not modelled: Loiter holds position, i.e. the zero command
the filter already gives from 0.5 s; the latch (the pilot must switch mode back)
is what the controller's own stale-data stop, ``max_data_age``, provides outside
the filter (``STALE_DATA``, zero) — set ``max_data_age=5.0`` for PX4's hold time.

Sizing to this robot (0.2 m disk, 35 m/s², 100 Hz, S_c = 5 m/s)
-------------------------------------------------------------------
``CP_DIST`` (shipped −1, i.e. off) = 0.3 m: the robot radius plus 0.1 m, the
distance kept from the centre. ``MPC_ACC_HOR`` (shipped 3 m/s²) = 35 m/s², the
robot's acceleration. ``MPC_JERK_MAX`` (shipped 8 m/s³) = 3500 m/s³: the simulated
robot reaches full acceleration within one 10 ms tick, so ``a/dt``; the braking
curve's ramp delay ``2a/j`` is then one tick. The setpoint is ``V_H = S_c·stick``
(PX4 maps the stick to ``MPC_VEL_MANUAL``, shipped 10 m/s). ``CP_DELAY`` 0.4 s,
``CP_GUIDE_ANG`` 30°, ``CP_GO_NO_DATA`` 0 and ``MPC_XY_P`` 0.95 /s are kept as
shipped. The sensor: range 8 m (``vsrc.sim.lidar`` default), minimum 0 m, full 360°
field of view (set ``fov_width_deg`` < 360 for a forward sensor).

What it promises: the velocity toward every bin is at most what a jerk- and
acceleration-limited stop (and the position loop's P-gain) can kill before
``CP_DIST``, after the sensor-plus-tracking delay ``CP_DELAY``. It says nothing
about obstacles between bin directions, or about the robot's own footprint.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from vsrc.baselines._common import (
    Diagnostics,
    boundary_vectors,
    check_fields,
    mirror_points,
    prepare,
    quadrant_bin,
    speed_scale,
)

__all__ = ["Filter", "PX4Params", "step"]

UINT16_MAX = 65535

# output slots of the kernel
_VX, _VY, _VMAX, _SPLEN, _LIMBIN, _SPIDX0, _SPIDX, _NFOV, _REASON = range(9)
_N_OUT = 9
_REASONS = ("free", "braking", "no-data", "no-fov", "zero-stick", "stale")

RANGE_STREAM_TIMEOUT = 0.5  # [s] RANGE_STREAM_TIMEOUT_US (CollisionPrevention.hpp)
TIMEOUT_HOLD = 5.0  # [s] TIMEOUT_HOLD_US: the Loiter switch (not modelled, see above)


@dataclass(frozen=True, slots=True)
class PX4Params:
    """PX4 Collision Prevention parameters, PX4's names; defaults sized to this robot.

    Shipped PX4 defaults in brackets where they differ (see the module docstring).

    Parameters
    ----------
    CP_DIST : float
        Minimum distance to keep from obstacles [m], measured from the centre
        [shipped −1: off]. 0.3 here (robot radius 0.2 + 0.1).
    CP_DELAY : float
        Sensor plus tracking delay [s] (shipped 0.4).
    CP_GUIDE_ANG : float
        Largest change of the setpoint direction toward free space [deg] (30).
    CP_GO_NO_DATA : bool
        Allow moving into bins without sensor data (False).
    MPC_XY_P : float
        Position-loop P gain used as a second speed limit ``P·stop`` [1/s] (0.95).
    MPC_JERK_MAX : float
        Jerk of the braking curve [m/s³] [shipped 8]. 3500 here (a_max per tick).
    MPC_ACC_HOR : float
        Deceleration of the braking curve [m/s²] [shipped 3]. 35 here.
    S_c : float
        Stick gain: setpoint ``S_c·stick`` [m/s per unit stick] (vsrc's 5).
    INTERNAL_MAP_INCREMENT_DEG : float
        Bin width [deg]; must divide 90 (PX4: 360) and be >= 5 (10, as in the source).
    sensor_min_distance, sensor_max_distance : float
        Sensor range [m] (0 and 8): returns at or below the minimum are discarded,
        bins with nothing within the maximum read ``max + 1 cm``.
    fov_start_deg, fov_width_deg : float
        Sensor field of view, clockwise from the nose: bin ``i`` has data iff
        ``(i·inc − start) mod 360 < width`` [deg] (0 and 360: all round).
    """

    CP_DIST: float = 0.3
    CP_DELAY: float = 0.4
    CP_GUIDE_ANG: float = 30.0
    CP_GO_NO_DATA: bool = False
    MPC_XY_P: float = 0.95
    MPC_JERK_MAX: float = 3500.0
    MPC_ACC_HOR: float = 35.0
    S_c: float = 5.0
    INTERNAL_MAP_INCREMENT_DEG: float = 10.0
    sensor_min_distance: float = 0.0
    sensor_max_distance: float = 8.0
    fov_start_deg: float = 0.0
    fov_width_deg: float = 360.0

    def __post_init__(self) -> None:
        check_fields(self, _RULES)
        inc = self.INTERNAL_MAP_INCREMENT_DEG
        if abs(90.0 / inc - round(90.0 / inc)) > 1e-9:
            raise ValueError(f"PX4Params.INTERNAL_MAP_INCREMENT_DEG must divide 90, got {inc}")
        if self.sensor_max_distance <= self.sensor_min_distance:
            raise ValueError("PX4Params.sensor_max_distance must exceed sensor_min_distance")

    @property
    def n_bins(self) -> int:
        return int(round(360.0 / self.INTERNAL_MAP_INCREMENT_DEG))

    def boundaries(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors of the bin boundaries inside the first quadrant."""
        inc = self.INTERNAL_MAP_INCREMENT_DEG
        return boundary_vectors([j * inc for j in range(1, self.n_bins // 4)])

    def fov_mask(self) -> np.ndarray:
        """Which bins are in the sensor's field of view, shape (n_bins,)."""
        inc = self.INTERNAL_MAP_INCREMENT_DEG
        ang = np.arange(self.n_bins) * inc
        return ((ang - self.fov_start_deg) % 360.0) < self.fov_width_deg


_RULES = {
    "CP_DIST": (lambda v: v > 0, "> 0 (PX4's negative value disables the filter)", "m"),
    "CP_DELAY": (lambda v: 0 <= v <= 1, "in [0, 1]", "s"),
    "CP_GUIDE_ANG": (lambda v: 0 <= v <= 90, "in [0, 90]", "deg"),
    "CP_GO_NO_DATA": (bool, "", ""),
    "MPC_XY_P": (lambda v: v > 0, "> 0", "1/s"),
    "MPC_JERK_MAX": (lambda v: v > 0, "> 0", "m/s³"),
    "MPC_ACC_HOR": (lambda v: v > 0, "> 0", "m/s²"),
    "S_c": (lambda v: v >= 0, ">= 0", "m/s per unit stick"),
    "INTERNAL_MAP_INCREMENT_DEG": (lambda v: 5 <= v <= 90, "in [5, 90]", "deg"),
    "sensor_min_distance": (lambda v: v >= 0, ">= 0", "m"),
    "sensor_max_distance": (lambda v: 0 < v < 655.0, "in (0, 655)", "m"),
    "fov_start_deg": (lambda v: True, "finite", "deg"),
    "fov_width_deg": (lambda v: 0 <= v <= 360, "in [0, 360]", "deg"),
}


@njit(cache=True, error_model="numpy")
def compute_max_speed_from_distance(jerk, accel, braking_distance, final_speed):
    """``math::trajectory::computeMaxSpeedFromDistance`` [m/s]
    (``src/lib/mathlib/math/TrajMath.hpp``)."""
    b = 4.0 * accel * accel / jerk
    c = -2.0 * accel * braking_distance - final_speed * final_speed
    max_speed = 0.5 * (-b + math.sqrt(b * b - 4.0 * c))
    return max(max_speed, final_speed)


@njit(cache=True, error_model="numpy")
def _wrap_bin(i, n):
    i = i % n
    while i < 0:
        i += n
    return i


@njit(cache=True, error_model="numpy")
def fill_bins(dist, px, py, pts, bcos, bsin, fov, min_d, max_d):
    """Bin distances [cm]: nearest in-range return per bin (the internal obstacle map).

    The bin of a point at bearing θ is ``floor(θ / inc)`` (``_addDistanceSensorData``),
    found without atan2 by :func:`quadrant_bin`.
    """
    n = dist.shape[0]
    per_q = n // 4
    max_cm = np.int64(100.0 * max_d + 0.5)
    for i in range(n):
        dist[i] = max_cm + 1 if fov[i] else UINT16_MAX
    for k in range(pts.shape[0]):
        dx = pts[k, 0] - px
        dy = pts[k, 1] - py
        r = math.sqrt(dx * dx + dy * dy)
        if not (r > min_d) or not (r < max_d):  # also skips NaN / inf
            continue
        q, c = quadrant_bin(dx, dy, bcos, bsin)
        b = q * per_q + c
        if not fov[b]:
            continue
        cm = np.int64(100.0 * r + 0.5)
        if cm < dist[b]:
            dist[b] = cm


@njit(cache=True, error_model="numpy")
def bin_directions(n, inc):
    """Unit vectors (n, 2) of the bins' start angles ``i·inc`` [deg]: the ``cos``/``sin``
    :func:`constrain` reads for each bin (computed once, with the source's arithmetic)."""
    d = np.empty((n, 2))
    for i in range(n):
        ang = (i * inc) * (math.pi / 180.0)
        d[i, 0] = math.cos(ang)
        d[i, 1] = math.sin(ang)
    return d


@njit(cache=True, error_model="numpy")
def constrain(
    out,
    bdir,
    vhx,
    vhy,
    vx,
    vy,
    dist,
    fov,
    inc,
    cp_dist,
    cp_delay,
    guide_ang,
    go_no_data,
    xy_p,
    jerk,
    acc,
    min_d,
    max_d,
    data_age,
):
    """``_calculateConstrainedSetpoint`` on a filled map; writes the kernel's output.
    ``bdir`` is :func:`bin_directions` ``(n, inc)``; ``data_age`` [s] the age of the
    map's data (module docstring, "Data age")."""
    n = dist.shape[0]
    out[:] = 0.0
    out[_LIMBIN] = -1.0
    length = math.sqrt(vhx * vhx + vhy * vhy)
    out[_SPLEN] = length
    num_fov = 0
    for i in range(n):
        if dist[i] < UINT16_MAX:
            num_fov += 1
    out[_NFOV] = num_fov
    if not (data_age < RANGE_STREAM_TIMEOUT):  # stale map: "allow no movement"
        out[_VX] = vhx * 0.0
        out[_VY] = vhy * 0.0
        out[_REASON] = 5
        out[_SPIDX0] = -1.0
        out[_SPIDX] = -1.0
        return
    if not (length > 0.001):
        out[_VX] = vhx
        out[_VY] = vhy
        out[_VMAX] = length
        out[_REASON] = 4
        out[_SPIDX0] = -1.0
        out[_SPIDX] = -1.0
        return
    dirx = vhx / length
    diry = vhy / length
    vel_max = length
    min_cm = np.int64(100.0 * min_d + 0.5) if min_d > 0.0 else np.int64(0)
    min_keep = max(min_cm / 100.0, cp_dist)
    max_cm = np.int64(100.0 * max_d + 0.5)  # _data_maxranges: the sensor's range [cm]
    deg = math.atan2(diry, dirx) * (180.0 / math.pi)
    if deg < 0.0:
        deg += 360.0
    sp = np.int64(math.floor(deg / inc))
    if sp >= n:
        sp = n - 1
    out[_SPIDX0] = sp
    # _adaptSetpointDirection
    g = np.int64(math.floor(guide_ang / inc))
    best = 9999.0
    new_sp = sp
    for i in range(sp - g, sp + g + 1):
        mean = 0.0
        for j in range(i - 1, i + 2):
            bj = _wrap_bin(j, n)
            mean += cp_dist * 100.0 if dist[bj] == UINT16_MAX else float(dist[bj])
        bi = _wrap_bin(i, n)
        mean = mean / 3.0
        cost = cp_dist * 50.0 * abs(i - sp) - mean - float(dist[bi])
        if cost < best and dist[bi] != UINT16_MAX:
            best = cost
            new_sp = bi
    if new_sp != sp:
        dirx = bdir[new_sp, 0]
        diry = bdir[new_sp, 1]
        sp = new_sp
    out[_SPIDX] = sp
    reason = 0
    for i in range(n):
        bx = bdir[i, 0]
        by = bdir[i, 1]
        if dist[i] > min_cm and dist[i] < UINT16_MAX:
            if dirx * bx + diry * by > 0.0:
                distance = dist[i] * 0.01
                vpar = max(0.0, vx * bx + vy * by)
                delay = vpar * cp_delay
                if dist[i] < max_cm:  # distance < max_range: an obstacle, not "none"
                    delay += vpar * data_age
                stop = max(0.0, distance - min_keep - delay)
                v_pos = xy_p * stop
                v_smooth = compute_max_speed_from_distance(jerk, acc, stop, 0.0)
                proj = bx * dirx + by * diry
                v_bin = vel_max
                if proj > 0.01:
                    v_bin = min(v_pos, v_smooth) / proj
                if v_bin >= 0.0 and v_bin < vel_max:
                    vel_max = v_bin
                    out[_LIMBIN] = i
                    reason = 1
        elif dist[i] == UINT16_MAX and i == sp and not go_no_data:
            # an out-of-FOV bin never had data (_data_fov = 0): CP_GO_NO_DATA decides
            vel_max = 0.0
            out[_LIMBIN] = i
            reason = 2
    if num_fov == 0:
        vel_max = 0.0
        reason = 3
    out[_VX] = dirx * vel_max
    out[_VY] = diry * vel_max
    out[_VMAX] = vel_max
    out[_REASON] = reason


@njit(cache=True, error_model="numpy")
def kernel(
    out,
    dist,
    bcos,
    bsin,
    bdir,
    vhx,
    vhy,
    px,
    py,
    vx,
    vy,
    pts,
    fov,
    inc,
    cp_dist,
    cp_delay,
    guide_ang,
    go_no_data,
    xy_p,
    jerk,
    acc,
    min_d,
    max_d,
    data_age,
):
    """One tick: fill the map from ``pts`` (data ``data_age`` [s] old), then constrain
    the setpoint."""
    fill_bins(dist, px, py, pts, bcos, bsin, fov, min_d, max_d)
    constrain(
        out,
        bdir,
        vhx,
        vhy,
        vx,
        vy,
        dist,
        fov,
        inc,
        cp_dist,
        cp_delay,
        guide_ang,
        go_no_data,
        xy_p,
        jerk,
        acc,
        min_d,
        max_d,
        data_age,
    )


_DEFAULT = PX4Params()


@functools.lru_cache(maxsize=64)
def _constants(params: PX4Params) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The field-of-view mask, the bin boundaries and the bins' directions of ``params``
    (read, never written)."""
    bdir = bin_directions(params.n_bins, params.INTERNAL_MAP_INCREMENT_DEG)
    return (params.fov_mask(), *params.boundaries(), bdir)


class Filter:
    """PX4 Collision Prevention as an object: its parameters, their constants and its
    own scratch buffers (the bin map, the kernel's output), so that instances (one per
    :class:`~vsrc.core.controller.RateController`) share no mutable state.

    :meth:`run` computes one tick on validated inputs; :meth:`diagnostics` describes
    the last one. :func:`step` is a new ``Filter`` per call.
    """

    __slots__ = ("params", "fov", "bcos", "bsin", "bdir", "dist", "out", "_vh")

    def __init__(self, params: PX4Params | None = None):
        p = _DEFAULT if params is None else params
        if not isinstance(p, PX4Params):
            raise ValueError(f"params must be a PX4Params, got {type(p).__name__}")
        self.params = p
        self.fov, self.bcos, self.bsin, self.bdir = _constants(p)
        self.dist = np.empty(p.n_bins, dtype=np.int64)
        self.out = np.empty(_N_OUT)
        self._vh = (0.0, 0.0)

    def run(self, sx, sy, px, py, vx, vy, q, data_age=0.0) -> tuple[float, float, float]:
        """One tick on checked inputs (stick clipped to [-1, 1], floats, ``q`` a float64
        (N, 2) array): the command [m/s] and ``Diagnostics.scale``. ``data_age`` [s] is
        the age of the points (0: fresh, e.g. the static map; >= 0.5: stale, zero)."""
        p = self.params
        out = self.out
        vhx, vhy = p.S_c * sx, p.S_c * sy
        self._vh = (vhx, vhy)
        # PX4's body frame, FRD (x forward = world +x, y right): the world mirrored
        kernel(
            out,
            self.dist,
            self.bcos,
            self.bsin,
            self.bdir,
            vhx,
            -vhy,
            px,
            -py,
            vx,
            -vy,
            mirror_points(q),
            self.fov,
            p.INTERNAL_MAP_INCREMENT_DEG,
            p.CP_DIST,
            p.CP_DELAY,
            p.CP_GUIDE_ANG,
            p.CP_GO_NO_DATA,
            p.MPC_XY_P,
            p.MPC_JERK_MAX,
            p.MPC_ACC_HOR,
            p.sensor_min_distance,
            p.sensor_max_distance,
            float(data_age),
        )
        cx, cy = float(out[_VX]), -float(out[_VY])
        return cx, cy, speed_scale(cx, cy, vhx, vhy)

    def diagnostics(self) -> Diagnostics:
        """The :class:`Diagnostics` of the last :meth:`run` (bins numbered clockwise from
        world +x, as PX4's body frame numbers them; directions in the world frame)."""
        p, out, dist = self.params, self.out, self.dist
        vhx, vhy = self._vh
        limbin = int(out[_LIMBIN])
        if limbin >= 0:
            ang = math.radians(limbin * p.INTERNAL_MAP_INCREMENT_DEG)
            d = dist[limbin]
            ldist = math.inf if d == UINT16_MAX else float(d) * 0.01
            ldir = (math.cos(ang), -math.sin(ang))
        else:
            ldist, ldir = math.inf, (0.0, 0.0)
        return Diagnostics(
            scale=speed_scale(float(out[_VX]), float(out[_VY]), vhx, vhy),
            limiting_distance=ldist,
            limiting_direction=ldir,
            reason=_REASONS[int(out[_REASON])],
            extra={
                "bin": limbin,
                "setpoint_bin": int(out[_SPIDX0]),
                "guided_bin": int(out[_SPIDX]),
                "fov_bins": int(out[_NFOV]),
                "bins_cm": dist.copy(),
            },
        )


def step(stick, position, velocity, points, params: PX4Params | None = None, data_age=0.0):
    """One tick of PX4 Collision Prevention: ``(command [m/s, world], Diagnostics)``.

    Parameters
    ----------
    stick : array_like, shape (2,)
        Stick, each axis clipped to [-1, 1]; the setpoint is ``S_c·stick``.
    position, velocity : array_like, shape (2,)
        Robot centre [m] and actual velocity [m/s], world frame (the robot faces +x; its
        body frame FRD is the world mirrored in the x axis).
    points : array_like, shape (N, 2)
        Obstacle points [m, world frame]; N may be 0 (nothing in range).
    params : PX4Params, optional
    data_age : float, optional
        Age of the points [s] (0: fresh); see the module docstring, "Data age".

    Examples
    --------
    A wall 1 m ahead, at rest: the limit is ``MPC_XY_P·(1 − CP_DIST) = 0.665`` m/s.

    >>> wall = [(1.0, y / 100) for y in range(-300, 301)]
    >>> cmd, diag = step((1, 0), (0, 0), (0, 0), wall)
    >>> cmd.round(6).tolist(), diag.reason, diag.extra["bin"]
    ([0.665, 0.0], 'braking', 0)
    """
    age = float(data_age)
    if not (0.0 <= age < math.inf):
        raise ValueError(f"data_age must be a finite number >= 0 [s], got {data_age!r}")
    f = Filter(params)
    sx, sy, px, py, vx, vy, q = prepare(stick, position, velocity, points)
    cx, cy, _ = f.run(sx, sy, px, py, vx, vy, q, data_age=age)
    return np.array([cx, cy]), f.diagnostics()
