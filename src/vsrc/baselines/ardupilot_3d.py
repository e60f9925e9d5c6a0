"""ArduPilot simple avoidance ("AP-AVOID") in 3D: the 3D proximity boundary's five pitch
layers, ``limit_velocity_3D``'s vertical part, the vertical back-away and
``adjust_velocity_z`` under an upward rangefinder.

Sources
-------
The 2D transcription's (:mod:`vsrc.baselines.ardupilot`), read for their 3D parts.
ArduPilot ``libraries/AC_Avoidance/AC_Avoid.cpp`` at
``00b94dd73eab224b3d5ae793c8fd0053466ff353``: ``adjust_velocity`` (the 3D back-away
merge with ``AVOID_BACKZ_SPD``, shipped 0.75 m/s), ``adjust_velocity_proximity`` (the
body-frame loop over ``get_obstacle_count()`` = 5 × 8 obstacles, ``margin_vector``,
``calc_backup_velocity_3D``), ``limit_velocity_3D`` (horizontal part with the margin's
xy length, vertical part with ``kP_z`` and ``accel_cmss_z``), ``adjust_velocity_fence``
→ ``adjust_velocity_z`` (its proximity branch: ``get_upward_distance − AVOID_MARGIN``;
``ALT_MIN`` fences are fences, none here), ``find_max_quadrant_velocity_3D``,
``limit_accel`` on the 3-vector; the parameter table (``AVOID_ALT_MIN``, shipped 0: off).
``libraries/AP_Proximity/AP_Proximity_Boundary_3D.cpp`` at
``d7e24da3407cf6c22232dec41975d5c5181fe309`` and its header
(``PROXIMITY_NUM_LAYERS`` 5, ``PROXIMITY_PITCH_WIDTH_DEG`` 30, ``_pitch_middle_deg``
{−60, −30, 0, 30, 60}): ``init`` (each layer's edge vectors
``offset_bearing(edge, pitch_middle, 100)``, ``Vector3::offset_bearing`` z = ``sin(pitch)·d``:
up), ``get_face`` (layer ``(constrain(pitch, −75, 74.9) + 75)/30``), ``update_boundary``
per layer, ``convert_obstacle_num_to_face`` (obstacle ``i`` is layer ``i/8``, sector
``i%8``), ``get_obstacle``, ``closest_point_from_segment_to_obstacle``,
``AP_Proximity_Temp_Boundary::update_3D_boundary`` (faces set layer by layer, sector by
sector). ``AP_Proximity_MAV::handle_obstacle_distance_3d_msg`` (stored copy): a 3D
point in FRD is turned to FRU, ``pitch = 90° − atan2(|xy|, z)`` (its elevation), refused
by ``ignore_reading`` or kept as the face's nearest. ``AP_Proximity_Utils.cpp`` at
``0957e06b``: ``check_obstacle_near_ground`` (``PRX_IGN_GND``, Copter default 1, "ignore
proximity data that is within 1 meter of the ground below the vehicle. This requires a
downward facing rangefinder"; a reading is dropped when, in NED, its depth ``z > −0.5``
and ``alt − PRX_ALT_MIN < z``, ``alt`` the downward rangefinder's). Copter: guided
velocity control calls ``adjust_velocity`` on the 3D velocity target; Loiter calls it
on ``{desired_vel.x, desired_vel.y, 0}`` (``AC_Loiter::calc_desired_velocity``) and its
climb rate goes through ``Mode::get_avoidance_adjusted_climbrate`` →
``adjust_velocity_z(kP_z, accel_z, climb, dt)`` (stored copies; commits not named by
the index).

What it does in 3D (the 2D module's steps, each in 3D)
-----------------------------------------------------
1. *Sensors.* A 3D proximity sensor (range ``sensor_min_distance``–``sensor_max_distance``,
   8 m): every point's face is (layer by its elevation ε from the robot centre, the
   boundaries at −45°, −15°, 15°, 45°; sector by its bearing, clockwise, as in 2D), the
   face keeps the nearest range; faces pass ``PRX_FILT``'s low-pass. An upward and a
   downward rangefinder (``upward_rangefinder``, ``downward_rangefinder``; their reading
   the nearest point within ``rangefinder_half_angle_deg`` of straight up/down, range
   ``rangefinder_max_distance``): up gives ``get_upward_distance``, down the altitude
   ``alt`` for ``PRX_IGN_GND`` (points more than ``alt − PRX_ALT_MIN`` below the robot
   ignored) and ``AVOID_ALT_MIN`` (below it the boundary avoidance is off; 0: never).
2. *Boundary and obstacles* per layer as in 2D, with edge vectors at the layer's pitch
   (a layer's boundary points lie on its cone), 40 obstacles.
3. *Slide* (``limit_velocity_3D``): for each obstacle, the desired velocity's
   horizontal component toward the obstacle's xy is cut to ``get_max_speed(kP, accel,
   |o_xy| − |m_xy|)``, ``m = margin·v/|v|`` (a climb shortens the horizontal margin);
   then, if the velocity and the obstacle are on the same vertical side, ``|v_z|`` is
   cut to ``get_max_speed(kP_z, accel_z, |o_z| − |m_z|)`` (0 at or inside it) keeping its
   sign. ``accel_z`` (``accel_z``, 35 m/s², the robot's; Copter passes
   ``get_max_accel_U_cmss``) is **not** capped at 1 m/s² there (only the horizontal
   ``accel`` is, in ``adjust_velocity``); ``adjust_velocity_z`` caps it. *Stop*: the
   2D rule with 3D segments and planes.
4. *Back away*: a breach of the margin by more than ``AVOID_BACKUP_DZ`` gives the 2D
   back-away on the breach vector's xy length, and a vertical one
   ``get_max_speed(kP_z, 0.4·accel_z, |breach_z|)`` away from the obstacle, kept as the
   largest up and down components; the vertical sum is clamped to ``AVOID_BACKZ_SPD``
   and merged like the horizontal one.
5. ``adjust_velocity_z`` (inside ``adjust_velocity_fence``): with an upward reading
   ``u``, ``max_alt_diff = u − AVOID_MARGIN``; at or below 0 the climb is cut to ≤ 0
   and a back-away down of ``get_max_speed(kP_z, min(accel_z, 1 m/s²), −diff)`` (≤
   ``AVOID_BACKZ_SPD``) merged; above, the climb is cut to
   ``get_max_speed(kP_z, min(accel_z, 1 m/s²), diff)``. A level command (climb 0) is
   left alone. **Nothing limits a descent**: AC_Avoid's floor is a fence (``FENCE_ALT_MIN``)
   or nothing; the proximity boundary's lower layers see the floor only where
   ``PRX_IGN_GND`` lets them (not within 1 m of it, with the downward rangefinder).
6. ``limit_accel`` on the 3-vector, as in 2D.

``input_mode="loiter"``: the horizontal velocity is Loiter's (the 2D rules), avoided in
3D with z = 0 (its vertical back-away discarded, as Loiter keeps only xy); the climb is
``S_c·stick_z`` (vsrc's stick gain; Copter's ``PILOT_SPEED_UP``, 2.5 m/s shipped) through
``adjust_velocity_z`` with its back-away merged (``adjust_velocity_z``'s four-argument
form).

With every z equal (points, position) and ``stick_z`` 0: every point is in the middle
layer, the rangefinders see nothing, no vertical part acts, and the command is the 2D
filter's to the bit (tested; ``|m_xy| = margin·|v_xy|/|v|``, exactly the margin then);
its z is 0. Body frame: FRU here (the boundary's, x forward = world +x, y right, z up),
so the world is mirrored in the x axis as in 2D and z is kept.

Parameters sized as in 2D; new ones: ``PSC_POSZ_P`` (kP_z) 1.0 /s as shipped;
``accel_z`` 35 m/s² (this robot; Copter's ``PILOT_ACCEL_Z`` shipped 2.5 m/s²);
``AVOID_BACKZ_SPD`` 0.75 m/s shipped; ``PRX_IGN_GND`` 1 and ``PRX_ALT_MIN`` 1 m shipped;
``AVOID_ALT_MIN`` 0 shipped; rangefinders present, 5° half-angle, 8 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from vsrc.baselines._common import Diagnostics, check_fields, prepare3, quadrant_bin, speed_scale3
from vsrc.baselines.ardupilot import (
    _RULES as _RULES2,
)
from vsrc.baselines.ardupilot import (
    AC_AVOID_ACCEL_TIMEOUT_MS,
    BCOS,
    BSIN,
    FLT_EPSILON,
    INPUT_MODES,
    NS,
    PROXIMITY_FILT_RESET_TIME,
    SECTOR_DEG,
    STATE_LEN,
    APParams,
    _is_equal,
    _is_negative,
    _is_positive,
    _is_zero,
    _limit_velocity_2d,
    _quadrant,
    get_max_speed,
    get_stopping_distance,
    loiter_desired,
)

__all__ = ["APParams3D", "Filter3D", "STATE3_LEN", "step3"]

NL = 5  # PROXIMITY_NUM_LAYERS
NF = NL * NS  # faces (and obstacles)
PITCH_MIDDLE_DEG = (-60.0, -30.0, 0.0, 30.0, 60.0)
LAYER_EDGES_DEG = (-45.0, -15.0, 15.0, 45.0)  # get_face's layer boundaries
_LCOS = np.array([math.cos(math.radians(b)) for b in LAYER_EDGES_DEG])
_LSIN = np.array([math.sin(math.radians(b)) for b in LAYER_EDGES_DEG])
_PCOS = np.array([math.cos(math.radians(b)) for b in PITCH_MIDDLE_DEG])
_PSIN = np.array([math.sin(math.radians(b)) for b in PITCH_MIDDLE_DEG])

STATE3_LEN = 5 + 3 * NF
"""Length of the 3D kernel's ``state``: ``[has_limited, ms since the last limit,
_prev_avoid_vel x, y, z]`` then, per face (layer-major), the filtered distances [m], the
ms since each face's update and whether it has had one (zeros = fresh). Loiter's state
is a 2D :data:`~vsrc.baselines.ardupilot.STATE_LEN` array of its own."""
_HAS, _SINCE, _PV = 0, 1, 2
_FILT, _AGE, _SEEN = 5, 5 + NF, 5 + 2 * NF

# the kernel's output slots
(_VX, _VY, _VZ, _BACKING, _BX, _BY, _BZ, _LIM, _LIMD, _NVALID, _ACCLIM, _ALT, _ALT_OK, _UP,
 _UP_OK, _PROX_ON) = range(16)  # fmt: skip
_N_OUT = 16

# the packed configuration (APParams3D → a float64 vector, see _config)
(C_MARGIN, C_BEHAVE, C_BACKUP_SPD, C_BACKUP_DZ, C_KP, C_ACCEL, C_CAP, C_DT, C_DMIN, C_DDEF,
 C_MIN_D, C_MAX_D, C_ACCEL_MAX, C_FILT, C_MODE, C_LOIT_ACC, C_PILOT_ACC, C_LOIT_SPEED,
 C_BRK_ACCEL, C_BRK_JERK, C_BRK_DELAY, C_VEL_P, C_KPZ, C_ACCEL_Z, C_BACKZ, C_IGN_GND,
 C_ALT_MIN, C_AVOID_ALT_MIN, C_RF_DOWN, C_RF_UP, C_RF_TAN, C_RF_MAX, C_SC) = range(33)  # fmt: skip
_N_CFG = 33


@dataclass(frozen=True, slots=True)
class APParams3D(APParams):
    """:class:`~vsrc.baselines.APParams` and the 3D parts (module docstring).

    Parameters
    ----------
    PSC_POSZ_P : float
        kP of the vertical sqrt controller ``kP_z`` [1/s] (1.0, shipped).
    accel_z : float
        The vertical acceleration the vehicle passes in, ``accel_cmss_z`` [m/s²] (35,
        this robot's); capped at ``AC_AVOID_ACCEL_CMSS_MAX`` in ``adjust_velocity_z`` only.
    AVOID_BACKZ_SPD : float
        Largest vertical back-away speed [m/s] (0.75, shipped); 0 disables it.
    PRX_IGN_GND : bool
        Ignore proximity readings near the ground (True, Copter's shipped 1).
    PRX_ALT_MIN : float
        Their height above the ground [m] (1.0, shipped).
    AVOID_ALT_MIN : float
        Below this rangefinder altitude the boundary avoidance is off [m] (0: never,
        shipped).
    upward_rangefinder, downward_rangefinder : bool
        The vehicle has them (True): up gives ``get_upward_distance``, down the altitude.
    rangefinder_half_angle_deg : float
        Their beams' half-angle [deg] (5): the nearest point within it is the reading.
    rangefinder_max_distance : float
        Their range [m] (8).
    """

    PSC_POSZ_P: float = 1.0
    accel_z: float = 35.0
    AVOID_BACKZ_SPD: float = 0.75
    PRX_IGN_GND: bool = True
    PRX_ALT_MIN: float = 1.0
    AVOID_ALT_MIN: float = 0.0
    upward_rangefinder: bool = True
    downward_rangefinder: bool = True
    rangefinder_half_angle_deg: float = 5.0
    rangefinder_max_distance: float = 8.0

    def __post_init__(self) -> None:
        if self.AVOID_BEHAVE not in (0, 1) or isinstance(self.AVOID_BEHAVE, bool):
            raise ValueError(
                f"APParams3D.AVOID_BEHAVE must be 0 (slide) or 1 (stop), got {self.AVOID_BEHAVE!r}"
            )
        if not (isinstance(self.input_mode, str) and self.input_mode in INPUT_MODES):
            raise ValueError(
                f"APParams3D.input_mode must be 'guided' or 'loiter', got {self.input_mode!r}"
            )
        behave, mode = int(self.AVOID_BEHAVE), self.input_mode
        object.__setattr__(self, "AVOID_BEHAVE", 0.0)
        object.__setattr__(self, "input_mode", 0.0)
        check_fields(self, _RULES)
        object.__setattr__(self, "AVOID_BEHAVE", behave)
        object.__setattr__(self, "input_mode", mode)
        if self.sensor_max_distance <= self.sensor_min_distance:
            raise ValueError("APParams3D.sensor_max_distance must exceed sensor_min_distance")


_RULES = {
    **_RULES2,
    "PSC_POSZ_P": (lambda v: v >= 0, ">= 0", "1/s"),
    "accel_z": (lambda v: v > 0, "> 0", "m/s²"),
    "AVOID_BACKZ_SPD": (lambda v: v >= 0, ">= 0", "m/s"),
    "PRX_IGN_GND": (bool, "", ""),
    "PRX_ALT_MIN": (lambda v: v >= 0, ">= 0", "m"),
    "AVOID_ALT_MIN": (lambda v: v >= 0, ">= 0", "m"),
    "upward_rangefinder": (bool, "", ""),
    "downward_rangefinder": (bool, "", ""),
    "rangefinder_half_angle_deg": (lambda v: 0 <= v < 90, "in [0, 90)", "deg"),
    "rangefinder_max_distance": (lambda v: v > 0, "> 0", "m"),
}


def as_3d(params: APParams) -> APParams3D:
    """``params`` with the 3D parts' defaults (an :class:`APParams3D` as it is)."""
    if isinstance(params, APParams3D):
        return params
    return APParams3D(**{f.name: getattr(params, f.name) for f in fields(APParams)})


def _config(p: APParams3D) -> np.ndarray:
    c = np.zeros(_N_CFG)
    c[C_MARGIN], c[C_BEHAVE], c[C_BACKUP_SPD] = p.AVOID_MARGIN, p.AVOID_BEHAVE, p.AVOID_BACKUP_SPD
    c[C_BACKUP_DZ], c[C_KP], c[C_ACCEL] = p.AVOID_BACKUP_DZ, p.PSC_POSXY_P, p.accel
    c[C_CAP], c[C_DT] = p.AC_AVOID_ACCEL_CMSS_MAX, p.dt
    c[C_DMIN], c[C_DDEF] = p.PROXIMITY_BOUNDARY_DIST_MIN, p.PROXIMITY_BOUNDARY_DIST_DEFAULT
    c[C_MIN_D], c[C_MAX_D] = p.sensor_min_distance, p.sensor_max_distance
    c[C_ACCEL_MAX], c[C_FILT] = p.AVOID_ACCEL_MAX, p.PRX_FILT
    c[C_MODE] = INPUT_MODES.index(p.input_mode)
    c[C_LOIT_ACC], c[C_PILOT_ACC], c[C_LOIT_SPEED] = (p.LOIT_ACC_MAX, p.loiter_pilot_accel,
                                                      p.LOIT_SPEED)  # fmt: skip
    c[C_BRK_ACCEL], c[C_BRK_JERK], c[C_BRK_DELAY] = (p.LOIT_BRK_ACCEL, p.LOIT_BRK_JERK,
                                                     p.LOIT_BRK_DELAY)  # fmt: skip
    c[C_VEL_P], c[C_KPZ], c[C_ACCEL_Z] = p.PSC_VELXY_P, p.PSC_POSZ_P, p.accel_z
    c[C_BACKZ], c[C_IGN_GND], c[C_ALT_MIN] = p.AVOID_BACKZ_SPD, p.PRX_IGN_GND, p.PRX_ALT_MIN
    c[C_AVOID_ALT_MIN] = p.AVOID_ALT_MIN
    c[C_RF_DOWN], c[C_RF_UP] = p.downward_rangefinder, p.upward_rangefinder
    c[C_RF_TAN] = math.tan(math.radians(p.rangefinder_half_angle_deg))
    c[C_RF_MAX], c[C_SC] = p.rangefinder_max_distance, p.S_c
    return c


@njit(cache=True, error_model="numpy")
def rangefinders(px, py, pz, pts, tan_half, max_d):
    """``(down, down_ok, up, up_ok)``: the nearest range [m] within the half-angle
    ``atan(tan_half)`` of straight down and of straight up (``0 < r < max_d``)."""
    down = math.inf
    up = math.inf
    for k in range(pts.shape[0]):
        dx = pts[k, 0] - px
        dy = pts[k, 1] - py
        dz = pts[k, 2] - pz
        h = math.sqrt(dx * dx + dy * dy)
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if not (r > 0.0 and r < max_d):
            continue
        if dz < 0.0 and h <= tan_half * (-dz) and r < down:
            down = r
        elif dz > 0.0 and h <= tan_half * dz and r < up:
            up = r
    return down, down < math.inf, up, up < math.inf


@njit(cache=True, error_model="numpy")
def fill_faces(dist, valid, px, py, pz, pts, min_d, max_d, ign_gnd, alt, alt_min):
    """Nearest range per face [m] (layer-major, ``layer·8 + sector``): the sector as in
    2D (:func:`vsrc.baselines.ardupilot.fill_sectors`), the layer by the elevation
    (``get_face``); points near the ground dropped when ``ign_gnd``
    (``check_obstacle_near_ground`` for a level vehicle: NED depth ``−dz``)."""
    for f in range(NF):
        dist[f] = math.inf
        valid[f] = False
    for k in range(pts.shape[0]):
        dx = pts[k, 0] - px
        dy = pts[k, 1] - py
        dz = pts[k, 2] - pz
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if not (r > min_d) or not (r < max_d):
            continue
        if ign_gnd:
            depth = -dz
            if depth > -0.5 and (alt - alt_min) < depth:
                continue
        h = math.sqrt(dx * dx + dy * dy)
        layer = 0
        for j in range(4):
            layer += dz * _LCOS[j] >= h * _LSIN[j]
        q, c = quadrant_bin(dx, dy, BCOS, BSIN)
        f = layer * NS + (2 * q + c) % NS
        if r < dist[f]:
            dist[f] = r
        valid[f] = True


@njit(cache=True, error_model="numpy")
def filter_faces(dist, valid, state, filt_hz, dt_ms):
    """:func:`vsrc.baselines.ardupilot.filter_faces` on the 40 faces (state slots
    ``_FILT``, ``_AGE``, ``_SEEN``)."""
    for f in range(NF):
        if state[_SEEN + f] != 0.0:
            state[_AGE + f] += dt_ms
    for f in range(NF):
        if not valid[f]:
            continue
        age = state[_AGE + f]
        if state[_SEEN + f] != 0.0 and age < PROXIMITY_FILT_RESET_TIME:
            dt = age * 0.001
            if _is_zero(filt_hz):
                alpha = 1.0
            elif _is_zero(dt):
                alpha = 0.0
            else:
                alpha = dt / (dt + 1.0 / (2.0 * math.pi * filt_hz))
            state[_FILT + f] += (dist[f] - state[_FILT + f]) * alpha
        else:
            state[_FILT + f] = dist[f]
        state[_SEEN + f] = 1.0
        state[_AGE + f] = 0.0


@njit(cache=True, inline="always")
def _set_edge(bnd, layer, s, d):
    a = (s * SECTOR_DEG + SECTOR_DEG / 2.0) * (math.pi / 180.0)
    f = layer * NS + s
    bnd[f, 0] = 100.0 * math.cos(a) * _PCOS[layer] * d
    bnd[f, 1] = 100.0 * math.sin(a) * _PCOS[layer] * d
    bnd[f, 2] = 100.0 * _PSIN[layer] * d


@njit(cache=True, error_model="numpy")
def build_boundary(bnd, dist, valid, dmin, ddef):
    """``init`` then ``update_boundary`` on every valid face, layer by layer and sector
    by sector (``update_3D_boundary``) [cm]; :func:`vsrc.baselines.ardupilot.
    build_boundary` per layer, with the layer's edge vectors."""
    for layer in range(NL):
        for s in range(NS):
            _set_edge(bnd, layer, s, ddef)
    for layer in range(NL):
        o = layer * NS
        for s in range(NS):
            if not valid[o + s]:
                continue
            nxt = (s + 1) % NS
            prv = (s + NS - 1) % NS
            shortest = ddef
            if valid[o + s] and valid[o + nxt]:
                shortest = min(dist[o + s], dist[o + nxt])
            elif valid[o + s]:
                shortest = dist[o + s]
            elif valid[o + nxt]:
                shortest = dist[o + nxt]
            if shortest < dmin:
                shortest = dmin
            _set_edge(bnd, layer, s, shortest)
            if not valid[o + nxt]:
                _set_edge(bnd, layer, nxt, shortest)
            shortest = ddef
            if valid[o + prv] and valid[o + s]:
                shortest = min(dist[o + prv], dist[o + s])
            elif valid[o + prv]:
                shortest = dist[o + prv]
            elif valid[o + s]:
                shortest = dist[o + s]
            _set_edge(bnd, layer, prv, shortest)
            pccw = (prv + NS - 1) % NS
            if not valid[o + pccw]:
                _set_edge(bnd, layer, pccw, shortest)


@njit(cache=True, error_model="numpy")
def _closest_on_segment(ax, ay, az, bx, by, bz):
    """``Vector3f::point_on_line_closest_to_other_point(w1=a, w2=b, p=0)``."""
    lx, ly, lz = bx - ax, by - ay, bz - az
    ln = math.sqrt(lx * lx + ly * ly + lz * lz)
    if _is_zero(ln):
        return 0.0, 0.0, 0.0
    s = 1.0 / ln
    ux, uy, uz = lx * s, ly * s, lz * s
    dot = ux * (0.0 - ax) * s + uy * (0.0 - ay) * s + uz * (0.0 - az) * s
    dot = min(max(dot, 0.0), 1.0)
    return lx * dot + ax, ly * dot + ay, lz * dot + az


@njit(cache=True, error_model="numpy")
def _seg_seg_closest(p2x, p2y, p2z, p3x, p3y, p3z, p4x, p4y, p4z):
    """``Vector3f::segment_to_segment_closest_point`` for the segment from the origin to
    ``p2`` and the segment ``p3``–``p4``: the point of the second closest to the first
    (:func:`vsrc.baselines.ardupilot._seg_seg_closest` in 3D)."""
    l1x, l1y, l1z = p2x, p2y, p2z
    l2x, l2y, l2z = p4x - p3x, p4y - p3y, p4z - p3z
    dfx, dfy, dfz = 0.0 - p3x, 0.0 - p3y, 0.0 - p3z
    a = l1x * l1x + l1y * l1y + l1z * l1z
    b = l1x * l2x + l1y * l2y + l1z * l2z
    c = l2x * l2x + l2y * l2y + l2z * l2z
    d = l1x * dfx + l1y * dfy + l1z * dfz
    e = l2x * dfx + l2y * dfy + l2z * dfz
    disc = a * c - b * b
    sD = disc
    tD = disc
    if disc < FLT_EPSILON:
        sN = 0.0
        sD = 1.0
        tN = e
        tD = c
    else:
        sN = b * e - c * d
        tN = a * e - b * d
        if sN < 0.0:
            sN = 0.0
            tN = e
            tD = c
        elif sN > sD:
            sN = sD
            tN = e + b
            tD = c
    if tN < 0.0:
        tN = 0.0
    elif tN > tD:
        tN = tD
    tc = 0.0 if abs(tN) < FLT_EPSILON else tN / tD
    return p3x + l2x * tc, p3y + l2y * tc, p3z + l2z * tc


@njit(cache=True, error_model="numpy")
def _segment_plane_intersect(ex, ey, ez, nx, ny, nz, qx, qy, qz):
    """``Vector3f::segment_plane_intersect(seg_start=0, seg_end=e, normal=n, plane_point=q)``."""
    ux, uy, uz = ex, ey, ez
    wx, wy, wz = 0.0 - qx, 0.0 - qy, 0.0 - qz
    D = nx * ux + ny * uy + nz * uz
    N = -(nx * wx + ny * wy + nz * wz)
    if abs(D) < FLT_EPSILON:
        return _is_zero(N)
    sI = N / D
    return not (sI < 0.0 or sI > 1.0)


@njit(cache=True, error_model="numpy")
def limit_velocity_3d(kP, accel, kPz, accel_z, vx, vy, vz, ox, oy, oz, margin, dt):
    """``AC_Avoid::limit_velocity_3D`` (cm, cm/s): the limited velocity."""
    if _is_zero(vx) and _is_zero(vy) and _is_zero(vz):  # Vector3f::is_zero
        return vx, vy, vz
    vn = math.sqrt(vx * vx + vy * vy + vz * vz)
    vxy = math.sqrt(vx * vx + vy * vy)
    m_xy = margin * (vxy / vn)  # |margin_vector.xy|, margin_vector = v/|v|·margin
    m_z = vz / vn * margin
    if not (_is_zero(ox) and _is_zero(oy)):
        on = math.sqrt(ox * ox + oy * oy)
        dist_xy = max(on - m_xy, 0.0)
        vx, vy = _limit_velocity_2d(kP, accel, vx, vy, ox / on, oy / on, dist_xy, dt)
    if _is_zero(vz) or _is_zero(oz):
        return vx, vy, vz
    if _is_positive(vz) != _is_positive(oz):
        return vx, vy, vz
    vz0 = vz
    z_speed = abs(vz)
    dist_z = max(abs(oz) - abs(m_z), 0.0)
    vz = 0.0 if _is_zero(dist_z) else min(get_max_speed(kPz, accel_z, dist_z, dt), z_speed)
    if _is_negative(vz0):
        vz = -vz
    return vx, vy, vz


@njit(cache=True, error_model="numpy")
def adjust_velocity_z(kPz, accel_cmss, climb, margin_m, up_ok, up_m, backz_m, cap_m, dt):
    """``AC_Avoid::adjust_velocity_z(kP, accel_cmss, climb_rate_cms, backup_speed, dt)``
    with the proximity's upward distance the only limit (cm/s): ``(climb, backup)``."""
    backup = 0.0
    if _is_zero(climb):
        return climb, backup
    accel_lim = min(accel_cmss, cap_m * 100.0)
    if not up_ok:
        return climb, backup
    max_alt_diff = up_m - margin_m
    max_back = backz_m * 100.0
    if max_alt_diff <= 0.0:
        climb = min(climb, 0.0)
        if _is_positive(max_back):
            backup = -1.0 * get_max_speed(kPz, accel_lim, -max_alt_diff * 100.0, dt)
            backup = max(backup, -max_back)
        return climb, backup
    climb = min(get_max_speed(kPz, accel_lim, max_alt_diff * 100.0, dt), climb)
    return climb, backup


@njit(cache=True, error_model="numpy")
def limit_accel3(ovx, ovy, ovz, mvx, mvy, mvz, accel_max_m, dt, state):
    """:func:`vsrc.baselines.ardupilot.limit_accel` on 3-vectors (state slots ``_HAS``,
    ``_SINCE``, ``_PV``)."""
    since = state[_SINCE] + dt * 1000.0 if state[_HAS] != 0.0 else math.inf
    pulled = False
    same = _is_equal(ovx, mvx) and _is_equal(ovy, mvy) and _is_equal(ovz, mvz)
    if not same and not _is_zero(accel_max_m) and _is_positive(dt):
        if since > AC_AVOID_ACCEL_TIMEOUT_MS:
            state[_PV] = ovx
            state[_PV + 1] = ovy
            state[_PV + 2] = ovz
        ax = (mvx - state[_PV]) / dt
        ay = (mvy - state[_PV + 1]) / dt
        az = (mvz - state[_PV + 2]) / dt
        max_accel_cm = accel_max_m * 100.0
        alen = math.sqrt(ax * ax + ay * ay + az * az)
        if alen > max_accel_cm:
            mvx = (ax / alen * max_accel_cm) * dt + state[_PV]
            mvy = (ay / alen * max_accel_cm) * dt + state[_PV + 1]
            mvz = (az / alen * max_accel_cm) * dt + state[_PV + 2]
            pulled = True
        state[_PV] = mvx
        state[_PV + 1] = mvy
        state[_PV + 2] = mvz
    if not (_is_equal(ovx, mvx) and _is_equal(ovy, mvy) and _is_equal(ovz, mvz)):
        state[_HAS] = 1.0
        state[_SINCE] = 0.0
    elif state[_HAS] != 0.0:
        state[_SINCE] = since
    return mvx, mvy, mvz, pulled


@njit(cache=True, error_model="numpy")
def kernel3(out, obs, dist, valid, bnd, quads, vh, p, pts, cfg, state, lstate, stick):
    """One tick of ``adjust_velocity`` in 3D (module docstring) in the body frame (the
    caller mirrors y); cm inside, m/s out. ``vh``, ``p``, ``stick`` are 3-arrays,
    ``cfg`` the packed parameters, ``state`` (:data:`STATE3_LEN`) and ``lstate``
    (Loiter's, 2D layout) are read and updated."""
    margin = max(cfg[C_MARGIN] * 100.0, 0.0)
    kP, kPz, dt = cfg[C_KP], cfg[C_KPZ], cfg[C_DT]
    # sensors
    tan_half = cfg[C_RF_TAN]
    down, down_ok, up, up_ok = rangefinders(p[0], p[1], p[2], pts, tan_half, cfg[C_RF_MAX])
    down_ok = down_ok and cfg[C_RF_DOWN] != 0.0
    up_ok = up_ok and cfg[C_RF_UP] != 0.0
    ign = cfg[C_IGN_GND] != 0.0 and down_ok
    fill_faces(dist, valid, p[0], p[1], p[2], pts, cfg[C_MIN_D], cfg[C_MAX_D], ign, down,
               cfg[C_ALT_MIN])  # fmt: skip
    filter_faces(dist, valid, state, cfg[C_FILT], dt * 1000.0)
    build_boundary(bnd, state[_FILT : _FILT + NF], valid, cfg[C_DMIN], cfg[C_DDEF])
    nvalid = 0
    for i in range(NF):  # convert_obstacle_num_to_face + get_obstacle
        o = (i // NS) * NS
        s = i % NS
        ok = valid[o + s] or valid[o + (s + 1) % NS] or valid[o + (s + 2) % NS]
        obs[i, 3] = 1.0 if ok else 0.0
        if ok:
            nvalid += 1
            st = o + (s + 1) % NS
            e = o + s
            ox, oy, oz = _closest_on_segment(bnd[st, 0], bnd[st, 1], bnd[st, 2], bnd[e, 0],
                                             bnd[e, 1], bnd[e, 2])  # fmt: skip
            obs[i, 0] = ox
            obs[i, 1] = oy
            obs[i, 2] = oz
    mode = cfg[C_MODE]
    if mode == 0:
        dvx, dvy, dvz = vh[0] * 100.0, vh[1] * 100.0, vh[2] * 100.0
        accel_in = cfg[C_ACCEL]
    else:
        dvx, dvy = loiter_desired(stick[0], stick[1], lstate, cfg[C_PILOT_ACC],
                                  cfg[C_LOIT_SPEED], cfg[C_BRK_ACCEL], cfg[C_BRK_JERK],
                                  cfg[C_BRK_DELAY], cfg[C_VEL_P], dt)  # fmt: skip
        dvz = 0.0
        accel_in = cfg[C_LOIT_ACC]
    accel = min(accel_in * 100.0, cfg[C_CAP] * 100.0)  # accel_cmss_limited
    accel_z = cfg[C_ACCEL_Z] * 100.0
    prox_on = not (cfg[C_AVOID_ALT_MIN] > 0.0 and down_ok and down < cfg[C_AVOID_ALT_MIN])
    quads[:, :] = 0.0
    svx, svy, svz = dvx, dvy, dvz
    desired_zero = _is_zero(dvx) and _is_zero(dvy) and _is_zero(dvz)
    spx = spy = spz = 0.0
    if not desired_zero:
        speed = math.sqrt(svx * svx + svy * svy + svz * svz)
        f = (2.0 + margin + get_stopping_distance(kP, accel, speed)) / speed
        spx, spy, spz = svx * f, svy * f, svz * f
    lim = -1
    limd = math.inf
    returned = False
    max_bz = 0.0
    min_bz = 0.0
    for i in range(NF if prox_on else 0):
        if obs[i, 3] == 0.0:
            continue
        ox, oy, oz = obs[i, 0], obs[i, 1], obs[i, 2]
        d = math.sqrt(ox * ox + oy * oy + oz * oz)
        if _is_zero(d):
            continue
        if _is_negative(d - margin):
            breach = margin - d
            deadzone = max(0.0, cfg[C_BACKUP_DZ]) * 100.0
            if breach > deadzone:  # calc_backup_velocity_3D
                xy_back = breach * (math.sqrt(ox * ox + oy * oy) / d)
                z_back = oz / d * breach
                if _is_positive(xy_back) and not (_is_zero(ox) and _is_zero(oy)):
                    back_speed = get_max_speed(kP, 0.4 * accel, abs(xy_back), dt)
                    on = math.sqrt(ox * ox + oy * oy)
                    _quadrant(-ox / on * back_speed, -oy / on * back_speed, quads)
                if not _is_zero(z_back):
                    bsz = get_max_speed(kPz, 0.4 * accel_z, abs(z_back), dt)
                    if _is_positive(z_back):
                        bsz *= -1.0
                    if bsz < min_bz:
                        min_bz = bsz
                    if bsz > max_bz:
                        max_bz = bsz
        if desired_zero:
            continue
        b0x, b0y, b0z = svx, svy, svz
        if cfg[C_BEHAVE] == 0.0:
            svx, svy, svz = limit_velocity_3d(kP, accel, kPz, accel_z, svx, svy, svz, ox, oy, oz,
                                              margin, dt)  # fmt: skip
        else:
            o = (i // NS) * NS
            st = o + (i % NS + 1) % NS
            e = o + i % NS
            cx, cy, cz = _seg_seg_closest(spx, spy, spz, bnd[st, 0], bnd[st, 1], bnd[st, 2],
                                          bnd[e, 0], bnd[e, 1], bnd[e, 2])  # fmt: skip
            if cx == bnd[st, 0] and cy == bnd[st, 1] and cz == bnd[st, 2]:
                hit = _segment_plane_intersect(spx, spy, spz, cx, cy, cz, bnd[e, 0], bnd[e, 1],
                                               bnd[e, 2])  # fmt: skip
            else:
                hit = _segment_plane_intersect(spx, spy, spz, cx, cy, cz, bnd[st, 0],
                                               bnd[st, 1], bnd[st, 2])  # fmt: skip
            if hit:
                ld = math.sqrt(cx * cx + cy * cy + cz * cz)
                if _is_zero(ld):
                    returned = True
                    break
                if ld <= margin:
                    svx, svy, svz = 0.0, 0.0, 0.0
                else:
                    svx, svy, svz = limit_velocity_3d(kP, accel, kPz, accel_z, svx, svy, svz, cx,
                                                      cy, cz, margin, dt)  # fmt: skip
        if (svx != b0x or svy != b0y or svz != b0z) and d < limd:
            lim = i
            limd = d
    if returned:
        svx, svy, svz = dvx, dvy, dvz
        quads[:, :] = 0.0
        max_bz = min_bz = 0.0
        lim = -1
        limd = math.inf
    # adjust_velocity: find_max_quadrant_velocity_3D of the proximity's back-away vector
    bkx = quads[0, 0] + quads[1, 0] + quads[2, 0] + quads[3, 0]
    bky = quads[0, 1] + quads[1, 1] + quads[2, 1] + quads[3, 1]
    bkz = max_bz + min_bz
    quads[:, :] = 0.0
    _quadrant(bkx, bky, quads)
    back_up = 0.0
    back_down = 0.0
    if _is_positive(bkz) and bkz > back_up:
        back_up = bkz
    if _is_negative(bkz) and bkz < back_down:
        back_down = bkz
    # adjust_velocity_fence → adjust_velocity_z (the upward distance; no fences)
    svz, fence_bz = adjust_velocity_z(kPz, accel_z, svz, cfg[C_MARGIN], up_ok, up, cfg[C_BACKZ],
                                      cfg[C_CAP], dt)  # fmt: skip
    if _is_positive(fence_bz) and fence_bz > back_up:
        back_up = fence_bz
    if _is_negative(fence_bz) and fence_bz < back_down:
        back_down = fence_bz
    bkx = quads[0, 0] + quads[1, 0] + quads[2, 0] + quads[3, 0]
    bky = quads[0, 1] + quads[1, 1] + quads[2, 1] + quads[3, 1]
    bkz = back_down + back_up
    backing = 0.0
    vx, vy, vz = svx, svy, svz
    mb = cfg[C_BACKUP_SPD] * 100.0
    if not (_is_zero(bkx) and _is_zero(bky)) and _is_positive(mb):
        backing = 1.0
        n = math.sqrt(bkx * bkx + bky * bky)
        if n > mb:
            bkx *= mb / n
            bky *= mb / n
        if not _is_zero(bkx):
            vx = max(vx, bkx) if _is_positive(bkx) else min(vx, bkx)
        if not _is_zero(bky):
            vy = max(vy, bky) if _is_positive(bky) else min(vy, bky)
    mbz = cfg[C_BACKZ] * 100.0
    if not _is_zero(bkz) and _is_positive(mbz):
        backing = 1.0
        bkz = min(max(bkz, -mbz), mbz)
        if not _is_zero(bkz):
            vz = max(vz, bkz) if _is_positive(bkz) else min(vz, bkz)
    vx, vy, vz, pulled = limit_accel3(dvx, dvy, dvz, vx, vy, vz, cfg[C_ACCEL_MAX], dt, state)
    if mode != 0:  # Loiter keeps xy; its climb rate goes through adjust_velocity_z
        lstate[28] = vx  # ardupilot._S_LVX
        lstate[29] = vy  # ardupilot._S_LVY
        climb, cbz = adjust_velocity_z(kPz, accel_z, cfg[C_SC] * stick[2] * 100.0, cfg[C_MARGIN],
                                       up_ok, up, cfg[C_BACKZ], cfg[C_CAP], dt)  # fmt: skip
        if not _is_zero(cbz):
            climb = min(climb, cbz) if _is_negative(cbz) else max(climb, cbz)
        vz = climb
    out[_ACCLIM] = 1.0 if pulled else 0.0
    out[_VX] = vx * 0.01
    out[_VY] = vy * 0.01
    out[_VZ] = vz * 0.01
    out[_BACKING] = backing
    out[_BX] = bkx * 0.01
    out[_BY] = bky * 0.01
    out[_BZ] = bkz * 0.01
    out[_LIM] = lim
    out[_LIMD] = limd * 0.01
    out[_NVALID] = nvalid
    out[_ALT] = down
    out[_ALT_OK] = 1.0 if down_ok else 0.0
    out[_UP] = up
    out[_UP_OK] = 1.0 if up_ok else 0.0
    out[_PROX_ON] = 1.0 if prox_on else 0.0


def _mirror3(q: np.ndarray) -> np.ndarray:
    """A copy of (N, 3) points mirrored in the x axis (y → −y): the body frame FRU."""
    out = np.array(q, dtype=np.float64, order="C").reshape(-1, 3)
    out[:, 1] = -out[:, 1]
    return out


class Filter3D:
    """ArduPilot simple avoidance in 3D (module docstring): parameters, scratch buffers
    and memory (``state``, :data:`STATE3_LEN`, and Loiter's ``lstate``); successive
    :meth:`run` calls are ticks of ``dt``; :meth:`reset` is a fresh ``AC_Avoid``."""

    __slots__ = ("params", "cfg", "out", "obs", "dist", "valid", "bnd", "quads", "state",
                 "lstate", "_vh", "_p", "_s")  # fmt: skip

    def __init__(self, params: APParams | None = None):
        p = APParams3D() if params is None else params
        if not isinstance(p, APParams):
            raise ValueError(f"params must be an APParams3D (or APParams), got {type(p).__name__}")
        self.params: APParams3D = as_3d(p)
        self.cfg = _config(self.params)
        self.out = np.zeros(_N_OUT)
        self.obs = np.zeros((NF, 4))
        self.dist = np.empty(NF)
        self.valid = np.zeros(NF, dtype=np.bool_)
        self.bnd = np.empty((NF, 3))
        self.quads = np.zeros((4, 2))
        self.state = np.zeros(STATE3_LEN)
        self.lstate = np.zeros(STATE_LEN)
        self._vh = np.zeros(3)
        self._p = np.zeros(3)
        self._s = np.zeros(3)

    def reset(self) -> None:
        """Forget every memory (a fresh ``AC_Avoid``, proximity filter and Loiter)."""
        self.state[:] = 0.0
        self.lstate[:] = 0.0

    def run(self, stick, position, velocity, q, data_age=0.0):
        """One tick on checked inputs (3-tuples, ``q`` a float64 (N, 3) array):
        ``(command (3-tuple) [m/s], Diagnostics.scale)``; ``velocity`` unused."""
        p = self.params
        sx, sy, sz = stick
        # the body frame (x forward = world +x, y right, z up): the world mirrored in x
        self._vh[:] = (p.S_c * sx, -(p.S_c * sy), p.S_c * sz)
        self._p[:] = (position[0], -position[1], position[2])
        self._s[:] = (sx, -sy, sz)
        kernel3(self.out, self.obs, self.dist, self.valid, self.bnd, self.quads, self._vh,
                self._p, _mirror3(q), self.cfg, self.state, self.lstate, self._s)  # fmt: skip
        out = self.out
        cmd = (float(out[_VX]), -float(out[_VY]), float(out[_VZ]))
        vh = (p.S_c * sx, p.S_c * sy, p.S_c * sz)
        return cmd, speed_scale3(cmd, vh)

    def diagnostics(self) -> Diagnostics:
        """The :class:`Diagnostics` of the last :meth:`run`: obstacles numbered
        ``layer·8 + sector`` (sectors clockwise from world +x, layers from the bottom);
        vectors in the world frame."""
        p, out, obs = self.params, self.out, self.obs
        vh = (self._vh[0], -self._vh[1], self._vh[2])
        cmd = (float(out[_VX]), -float(out[_VY]), float(out[_VZ]))
        lim = int(out[_LIM])
        if lim >= 0:
            o = np.array([obs[lim, 0], -obs[lim, 1], obs[lim, 2]])
            n = float(np.linalg.norm(o))
            ldir = (float(o[0] / n), float(o[1] / n), float(o[2] / n))
            ldist = float(out[_LIMD])
        else:
            ldir, ldist = (0.0, 0.0, 0.0), math.inf
        backing = bool(out[_BACKING])
        reason = "backing-up" if backing else ("slide" if p.AVOID_BEHAVE == 0 else "stop")
        if lim < 0 and not backing:
            reason = "free"
        up = float(out[_UP]) if out[_UP_OK] else math.inf
        alt = float(out[_ALT]) if out[_ALT_OK] else math.inf
        return Diagnostics(
            scale=speed_scale3(cmd, vh),
            limiting_distance=ldist,
            limiting_direction=ldir,
            reason=reason,
            extra={
                "obstacle": lim,
                "backup_velocity": (float(out[_BX]), -float(out[_BY]), float(out[_BZ])),
                "obstacles_m": obs[:, :3] * np.array([0.01, -0.01, 0.01]),
                "obstacle_valid": obs[:, 3].astype(bool),
                "face_distances": self.dist.reshape(NL, NS).copy(),
                "upward_distance": up,
                "rangefinder_alt": alt,
                "proximity_on": bool(out[_PROX_ON]),
                "accel_limited": bool(out[_ACCLIM]),
            },
        )


def step3(stick, position, velocity, points, params: APParams | None = None):
    """One tick of ArduPilot simple avoidance in 3D: ``(command [m/s], Diagnostics)``;
    a fresh :class:`Filter3D` per call.

    Examples
    --------
    A ceiling 0.5 m above (a 10 cm grid), stick up, without ``limit_accel``: the upward
    rangefinder reads 0.5 m and ``adjust_velocity_z`` would allow ``0.5 − 0.3`` = 0.2
    m/s, but the boundary binds first. Layer 3 (elevations 15°–45°) holds the ceiling's
    nearest point below 45°, the grid point (0.5, 0.1, 0.5) away, ``sqrt(0.51)`` = 0.714
    m; its boundary points lie on the layer's 30° cone, ``0.714·sin 30°`` = 0.357 m up,
    so the climb is cut to ``0.357 − 0.3`` = 0.057 m/s (the sqrt controller's linear
    zone, ``kP_z`` = 1):

    >>> ceiling = [(x / 10, y / 10, 1.5) for x in range(-30, 31) for y in range(-30, 31)]
    >>> p = APParams3D(AVOID_ACCEL_MAX=0.0)
    >>> cmd, diag = step3((0, 0, 1), (0, 0, 1), (0, 0, 0), ceiling, p)
    >>> round(float(cmd[2]), 6), diag.extra["upward_distance"], diag.extra["obstacle"]
    (0.057071, 0.5, 24)
    """
    f = Filter3D(params)
    cmd, _ = f.run(*prepare3(stick, position, velocity, points))
    return np.array(cmd), f.diagnostics()
