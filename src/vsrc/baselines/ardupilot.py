"""ArduPilot simple avoidance ("AP-AVOID"), the proximity-sensor path, one tick.

Source
------
ArduPilot ``libraries/AC_Avoidance/AC_Avoid.cpp`` at commit
``00b94dd73eab224b3d5ae793c8fd0053466ff353`` (master): ``AC_Avoid::adjust_velocity``
(back-away merge), ``adjust_velocity_proximity``, ``limit_velocity_3D`` →
``limit_velocity_2D``, ``calc_backup_velocity_2D``, ``find_max_quadrant_velocity``,
``get_max_speed``, ``get_stopping_distance``, the parameter table ``var_info``
(``AVOID_MARGIN`` 2 m, ``AVOID_BEHAVE`` slide for Copter, ``AVOID_BACKUP_SPD``
0.75 m/s, ``AVOID_BACKUP_DZ`` 0.1 m, ``AVOID_ACCEL_MAX`` 3 m/s², sized here to 35) and
``AC_AVOID_ACCEL_CMSS_MAX`` = 100 cm/s² of ``AC_Avoid.h``; ``sqrt_controller`` of
``libraries/AP_Math/control.cpp``; ``point_on_line_closest_to_other_point``,
``segment_to_segment_closest_point`` and ``segment_plane_intersect`` of
``libraries/AP_Math/vector3.cpp``; the obstacle boundary of
``libraries/AP_Proximity/AP_Proximity_Boundary_3D.cpp`` (``get_face``,
``set_face_attributes`` → ``update_boundary`` per face, ``convert_obstacle_num_to_face``,
``get_obstacle``, ``closest_point_from_segment_to_obstacle``) with
``PROXIMITY_BOUNDARY_DIST_MIN`` 0.6 m and ``PROXIMITY_BOUNDARY_DIST_DEFAULT`` 100 m
(``AP_Proximity_Boundary_3D.h``). That boundary file is the version that goes with
this ``AC_Avoid.cpp`` (it has ``closest_point_from_segment_to_obstacle``); it was
read from a stored copy whose commit the index did not name. ArduPilot
``016ad353`` holds an older one (``update_middle_boundary`` over all sectors,
``distance_to_obstacle``), not transcribed.

What it does (transcribed; arithmetic in cm like the source)
-------------------------------------------------------------
1. The scan fills 8 sectors of 45° (sector ``s`` centred on ``45·s°`` clockwise, see
   *Body frame* below) with the nearest range. The boundary has a point on each sector *edge* (at
   ``45·s + 22.5°``) at the shorter distance of the two sectors it separates (at
   least 0.6 m; 100 m where neither has data; "cup" points next to empty sectors),
   built by ``update_boundary`` on every sector with data, in sector order.
2. Obstacle ``s`` (valid when sector ``s``, ``s+1`` or ``s+2`` has data) is the
   point of the boundary segment between edge points ``s+1`` and ``s`` closest to
   the vehicle.
3. Slide (``AVOID_BEHAVE`` 0): for each obstacle in turn, the component of the
   desired velocity toward it is cut to ``get_max_speed(kP, accel, |o| − margin)``
   (a sqrt controller: linear ``kP·d`` near, ``sqrt(2·a·(d − a/(2kP²)))`` far,
   never above ``d/dt``); the tangential component is kept. Stop (1): if the
   segment from the vehicle to the stopping point (plus margin) meets the
   obstacle's boundary line, the whole velocity is limited along the closest
   point's direction, or zeroed within the margin.
4. Back away: for every obstacle closer than the margin by more than
   ``AVOID_BACKUP_DZ``, a velocity away from it of ``get_max_speed(kP, 0.4·accel,
   breach)``; the largest component per quadrant is kept, the sum limited to
   ``AVOID_BACKUP_SPD`` and merged per axis into the command (the pilot may back
   away faster). A back-away vector exactly on an axis (a component exactly zero)
   falls in no quadrant and is dropped, as in the source.

5. ``limit_accel`` (the one stateful step modelled; ``adjust_velocity`` calls it
   last, on the desired velocity before avoidance ``original`` and after it
   ``modified``)::

       if original == modified or is_zero(AVOID_ACCEL_MAX) or !is_positive(dt): return
       if millis() - _last_limit_time > AC_AVOID_ACCEL_TIMEOUT_MS (200):
           _prev_avoid_vel = original              // avoidance was off a while: reset
       accel = (modified - _prev_avoid_vel) / dt
       if |accel| > AVOID_ACCEL_MAX: modified = accel/|accel| · AVOID_ACCEL_MAX · dt
                                                + _prev_avoid_vel
       _prev_avoid_vel = modified

   and then, in ``adjust_velocity``, ``_last_limit_time = millis()`` whenever the
   final ``modified != original``. ``==`` is ArduPilot's ``Vector3::operator==``
   (``is_equal`` per component: closer than ``FLT_EPSILON``, in cm/s). So the
   avoidance's output may move away from the previous tick's output by at most
   ``AVOID_ACCEL_MAX·dt`` per tick while it acts; when it has not acted for more
   than 200 ms, the ramp starts from the pilot's own velocity. Read at
   ``00b94dd7`` (``AC_Avoid::limit_accel`` and the end of ``adjust_velocity``);
   ``AC_AVOID_ACCEL_TIMEOUT_MS`` and the members ``_last_limit_time`` (zero at
   construction) and ``_prev_avoid_vel`` in ``AC_Avoid.h`` (stored at ArduPilot
   ``92775c33``); ``Vector3::operator==`` in ``libraries/AP_Math/vector3.cpp``
   (stored at ``063394c9``).

   The state is a float64 array of :data:`STATE_LEN` (zeros: a fresh
   ``AC_Avoid``, never limited): ``[has_limited, ms since the last limit,
   _prev_avoid_vel.x, .y]`` (velocities in cm/s, like the source). The clock
   ``millis()`` advances by ``dt`` (``APParams.dt``, in ms) per call: the kernel is
   called once per control tick of ``dt``. A fresh state behaves as a vehicle
   long in flight (``millis() − 0 > 200``: the first limit starts from
   ``original``).

The braking acceleration is ``min(accel, AC_AVOID_ACCEL_CMSS_MAX)``: ArduPilot caps
it at 1 m/s² whatever the vehicle can do; this transcription keeps the cap.

6. ``PRX_FILT``: each face's distance passes a first-order low-pass before
   ``update_boundary`` (``AP_Proximity_Boundary_3D::set_filtered_distance``;
   :func:`filter_faces`), and the desired velocity is fed either fresh each tick
   (``input_mode="guided"``) or by Copter's Loiter (``"loiter"``,
   ``AC_Loiter::calc_desired_velocity``; :func:`loiter_desired`): docs/baselines.md.

Not modelled: the face time-outs (a face's validity is the fresh scan's).

*Body frame.* ArduPilot computes in the vehicle's body frame, FRD: x forward, y to the
right, so bearings, sectors and obstacles run clockwise (sector ``s`` centred ``45·s°``
clockwise from the nose) and the slide takes the obstacles in that order. The robot
faces world +x, so that frame is the world mirrored in the x axis: :meth:`Filter.run`
(and the compiled tick, ``vsrc.baselines._tick``) run :func:`kernel` on the mirrored
inputs (y → −y) and mirror the command back. The kernel itself is written in the body
frame's coordinates; its sectors are found with the counter-clockwise bin rule on
mirrored points, which is the clockwise rule on the world's (vsrc 0.2 ran it on the
world's points, a mirror-image ArduPilot: the projections' order matters).

Sizing to this robot
--------------------
``AVOID_MARGIN`` (shipped 2 m, documented range 1–10 m) = 0.3 m: the robot radius
plus 0.1 m, measured from the centre as ArduPilot does. ``accel`` (the position
controller's horizontal acceleration the vehicle code passes in) = 35 m/s², the
robot's; it is then capped at 1 m/s² as above. ``PSC_POSXY_P`` (kP) 1.0 /s as
shipped; ``dt`` = 0.01 s (this loop; Copter passes its 400 Hz ``G_Dt``). Sensor range
8 m, minimum 0.

What it promises: with slide, the speed toward each boundary obstacle is one from
which the sqrt-controller deceleration stops at the margin; motion along the
boundary is free. Obstacles between the 8 boundary segments are only as close as
the boundary's construction makes them.
"""

from __future__ import annotations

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

__all__ = ["APParams", "Filter", "STATE_LEN", "step"]

FLT_EPSILON = 1.1920928955078125e-07
NS = 8  # PROXIMITY_NUM_SECTORS
SECTOR_DEG = 45.0

BCOS, BSIN = boundary_vectors([22.5, 67.5])  # sector edges inside the first quadrant

_VX, _VY, _BACKING, _BX, _BY, _LIM, _LIMD, _NVALID, _ACCLIM = range(9)
_N_OUT = 9

AC_AVOID_ACCEL_TIMEOUT_MS = 200.0  # AC_Avoid.h
PROXIMITY_FILT_RESET_TIME = 1000.0  # [ms] AP_Proximity_Boundary_3D.h
GRAVITY_MSS = 9.80665  # [m/s²] AP_Math/definitions.h
INPUT_MODES = ("guided", "loiter")
"""The values of :attr:`APParams.input_mode`."""
STATE_LEN = 33
"""Length of the kernel's ``state`` (every memory of AC_Avoid, AP_Proximity's filter and
AC_Loiter the kernel models; zeros = fresh, see the module docstring)."""
_S_HAS, _S_SINCE, _S_PVX, _S_PVY = range(4)  # limit_accel
_S_FILT = 4  # 8 filtered sector distances [m]
_S_AGE = 12  # 8 ms since each face's last update
_S_SEEN = 20  # 8 flags: the face has had a distance (its filter is initialised)
_S_LVX, _S_LVY, _S_BRAKE, _S_BSINCE, _S_BHAS = 28, 29, 30, 31, 32  # AC_Loiter


@dataclass(frozen=True, slots=True)
class APParams:
    """ArduPilot AC_Avoid parameters, ArduPilot's names; defaults sized to this robot.

    Parameters
    ----------
    AVOID_MARGIN : float
        Distance to keep from objects [m] [shipped 2.0]. 0.3 here.
    AVOID_BEHAVE : int
        0 slide (Copter default), 1 stop (Rover default).
    AVOID_BACKUP_SPD : float
        Largest back-away speed [m/s] (0.75); 0 disables backing away.
    AVOID_BACKUP_DZ : float
        Breach of the margin below which it does not back away [m] (0.10).
    AVOID_ACCEL_MAX : float
        ``limit_accel``: the largest change of the avoidance output [m/s²] per
        second while avoidance acts; 0 disables the limit. 35 (this robot's
        acceleration, as ``accel``); shipped 3.0, sized for a copter whose position
        controller shapes the pilot's velocity at a few m/s². Against a stick mapped
        straight to a velocity, as here, the shipped value lets the robot reach a
        wall before the avoidance can act (docs/baselines.md, AP-AVOID).
    PSC_POSXY_P : float
        kP of the sqrt controller [1/s] (1.0).
    accel : float
        The horizontal acceleration the vehicle passes in [m/s²]: 35 (this robot).
    AC_AVOID_ACCEL_CMSS_MAX : float
        Cap on that acceleration [m/s²] (1.0, i.e. 100 cm/s² in ``AC_Avoid.h``).
    dt : float
        The caller's loop period [s] (0.01 here).
    S_c : float
        Stick gain [m/s per unit stick] (5).
    PROXIMITY_BOUNDARY_DIST_MIN, PROXIMITY_BOUNDARY_DIST_DEFAULT : float
        Boundary distances [m] (0.6 and 100).
    sensor_min_distance, sensor_max_distance : float
        Sensor range [m] (0 and 8).
    PRX_FILT : float
        Cutoff [Hz] of the first-order low-pass filter on each face's distance
        (``AP_Proximity`` ``PRX_FILT``, shipped 0.25; 0 passes the raw distance).
        The boundary is built from the filtered distances (``update_boundary``).
    input_mode : {"guided", "loiter"}
        What feeds ``adjust_velocity`` (module docstring): ``"guided"`` a fresh
        desired velocity ``S_c·stick`` every tick (the default, as before 0.3);
        ``"loiter"`` Copter's Loiter, whose desired velocity is its own state (last
        tick's avoided velocity) moved by the stick's acceleration, drag and braking
        (``AC_Loiter::calc_desired_velocity``).
    LOIT_ACC_MAX : float
        Loiter's correction acceleration [m/s²] (shipped 5.0), the ``accel`` Loiter
        passes to ``adjust_velocity`` (then capped by ``AC_AVOID_ACCEL_CMSS_MAX``).
    loiter_pilot_accel : float
        Loiter's ``pilot_acceleration_max`` [m/s²] at full stick: ``g·tan(angle max)``
        upstream (3.57 for a copter with the shipped ``ANGLE_MAX`` 30°, ``LOIT_ANG_MAX``
        0); 35 here, this robot's acceleration.
    LOIT_SPEED : float
        Loiter's speed limit ``gnd_speed_limit`` [m/s] (shipped 12.5); 5 here, ``S_c``
        (the full-stick steady speed is ``LOIT_SPEED``).
    LOIT_BRK_ACCEL, LOIT_BRK_JERK, LOIT_BRK_DELAY : float
        Loiter's braking with the stick centred: acceleration [m/s²] (2.5), jerk
        [m/s³] (5.0) and start delay [s] (1.0), as shipped.
    PSC_VELXY_P : float
        Velocity-loop P gain [1/s] (2.0, Copter's shipped): Loiter's brake gain is half.
    """

    AVOID_MARGIN: float = 0.3
    AVOID_BEHAVE: int = 0
    AVOID_BACKUP_SPD: float = 0.75
    AVOID_BACKUP_DZ: float = 0.10
    AVOID_ACCEL_MAX: float = 35.0
    PSC_POSXY_P: float = 1.0
    accel: float = 35.0
    AC_AVOID_ACCEL_CMSS_MAX: float = 1.0
    dt: float = 0.01
    S_c: float = 5.0
    PROXIMITY_BOUNDARY_DIST_MIN: float = 0.6
    PROXIMITY_BOUNDARY_DIST_DEFAULT: float = 100.0
    sensor_min_distance: float = 0.0
    sensor_max_distance: float = 8.0
    PRX_FILT: float = 0.25
    input_mode: str = "guided"
    LOIT_ACC_MAX: float = 5.0
    loiter_pilot_accel: float = 35.0
    LOIT_SPEED: float = 5.0
    LOIT_BRK_ACCEL: float = 2.5
    LOIT_BRK_JERK: float = 5.0
    LOIT_BRK_DELAY: float = 1.0
    PSC_VELXY_P: float = 2.0

    def __post_init__(self) -> None:
        if self.AVOID_BEHAVE not in (0, 1) or isinstance(self.AVOID_BEHAVE, bool):
            raise ValueError(
                f"APParams.AVOID_BEHAVE must be 0 (slide) or 1 (stop), got {self.AVOID_BEHAVE!r}"
            )
        if not (isinstance(self.input_mode, str) and self.input_mode in INPUT_MODES):
            raise ValueError(
                f"APParams.input_mode must be 'guided' or 'loiter', got {self.input_mode!r}"
            )
        behave, mode = int(self.AVOID_BEHAVE), self.input_mode
        object.__setattr__(self, "AVOID_BEHAVE", 0.0)
        object.__setattr__(self, "input_mode", 0.0)
        check_fields(self, _RULES)
        object.__setattr__(self, "AVOID_BEHAVE", behave)
        object.__setattr__(self, "input_mode", mode)
        if self.sensor_max_distance <= self.sensor_min_distance:
            raise ValueError("APParams.sensor_max_distance must exceed sensor_min_distance")


_RULES = {
    "AVOID_MARGIN": (lambda v: v >= 0, ">= 0", "m"),
    "AVOID_BEHAVE": (lambda v: True, "", ""),
    "AVOID_BACKUP_SPD": (lambda v: v >= 0, ">= 0", "m/s"),
    "AVOID_BACKUP_DZ": (lambda v: v >= 0, ">= 0", "m"),
    "AVOID_ACCEL_MAX": (lambda v: v >= 0, ">= 0", "m/s²"),
    "PSC_POSXY_P": (lambda v: v >= 0, ">= 0", "1/s"),
    "accel": (lambda v: v > 0, "> 0", "m/s²"),
    "AC_AVOID_ACCEL_CMSS_MAX": (lambda v: v > 0, "> 0", "m/s²"),
    "dt": (lambda v: v >= 0, ">= 0", "s"),
    "S_c": (lambda v: v >= 0, ">= 0", "m/s per unit stick"),
    "PROXIMITY_BOUNDARY_DIST_MIN": (lambda v: v >= 0, ">= 0", "m"),
    "PROXIMITY_BOUNDARY_DIST_DEFAULT": (lambda v: v > 0, "> 0", "m"),
    "sensor_min_distance": (lambda v: v >= 0, ">= 0", "m"),
    "sensor_max_distance": (lambda v: v > 0, "> 0", "m"),
    "PRX_FILT": (lambda v: 0 <= v <= 20, "in [0, 20]", "Hz"),
    "input_mode": (lambda v: True, "", ""),
    "LOIT_ACC_MAX": (lambda v: v > 0, "> 0", "m/s²"),
    "loiter_pilot_accel": (lambda v: v > 0, "> 0", "m/s²"),
    "LOIT_SPEED": (lambda v: v >= 0.2, ">= 0.2 (LOITER_SPEED_MIN)", "m/s"),
    "LOIT_BRK_ACCEL": (lambda v: v >= 0, ">= 0", "m/s²"),
    "LOIT_BRK_JERK": (lambda v: v >= 0, ">= 0", "m/s³"),
    "LOIT_BRK_DELAY": (lambda v: v >= 0, ">= 0", "s"),
    "PSC_VELXY_P": (lambda v: v >= 0, ">= 0", "1/s"),
}


@njit(cache=True, inline="always")
def _is_zero(x):
    return abs(x) < FLT_EPSILON


@njit(cache=True, inline="always")
def _is_positive(x):
    return x >= FLT_EPSILON


@njit(cache=True, inline="always")
def _is_negative(x):
    return x <= -FLT_EPSILON


@njit(cache=True, inline="always")
def _is_equal(a, b):
    """AP_Math ``is_equal`` for floats: ``fabsf(a - b) < FLT_EPSILON``."""
    return abs(a - b) < FLT_EPSILON


@njit(cache=True, error_model="numpy")
def limit_accel(ovx, ovy, mvx, mvy, accel_max_m, dt, state):
    """``AC_Avoid::limit_accel`` and the ``_last_limit_time`` update that follows it in
    ``adjust_velocity`` (cm/s in and out, ``accel_max_m`` [m/s²], ``dt`` [s]).

    ``(ovx, ovy)`` is the velocity before avoidance, ``(mvx, mvy)`` after it; returns
    the limited velocity and whether it was pulled back, and updates ``state``
    (:data:`STATE_LEN`: has-limited flag, ms since the last limit, previous output).
    """
    since = state[_S_SINCE] + dt * 1000.0 if state[_S_HAS] != 0.0 else math.inf
    pulled = False
    if (
        not (_is_equal(ovx, mvx) and _is_equal(ovy, mvy))
        and not _is_zero(accel_max_m)
        and _is_positive(dt)
    ):
        if since > AC_AVOID_ACCEL_TIMEOUT_MS:  # avoidance was off: start from original
            state[_S_PVX] = ovx
            state[_S_PVY] = ovy
        ax = (mvx - state[_S_PVX]) / dt
        ay = (mvy - state[_S_PVY]) / dt
        max_accel_cm = accel_max_m * 100.0
        alen = math.sqrt(ax * ax + ay * ay)
        if alen > max_accel_cm:
            mvx = (ax / alen * max_accel_cm) * dt + state[_S_PVX]
            mvy = (ay / alen * max_accel_cm) * dt + state[_S_PVY]
            pulled = True
        state[_S_PVX] = mvx
        state[_S_PVY] = mvy
    if not (_is_equal(ovx, mvx) and _is_equal(ovy, mvy)):  # _last_limit_time = now
        state[_S_HAS] = 1.0
        state[_S_SINCE] = 0.0
    elif state[_S_HAS] != 0.0:
        state[_S_SINCE] = since
    return mvx, mvy, pulled


@njit(cache=True, error_model="numpy")
def sqrt_controller(error, p, second_ord_lim, dt):
    """AP_Math ``sqrt_controller(float error, float p, float second_ord_lim, float dt)``."""
    if _is_negative(second_ord_lim) or _is_zero(second_ord_lim):
        correction = error * p
    elif _is_zero(p):
        if _is_positive(error):
            correction = math.sqrt(max(0.0, 2.0 * second_ord_lim * error))
        elif _is_negative(error):
            correction = -math.sqrt(max(0.0, 2.0 * second_ord_lim * (-error)))
        else:
            correction = 0.0
    else:
        linear_dist = second_ord_lim / (p * p)
        if error > linear_dist:
            correction = math.sqrt(max(0.0, 2.0 * second_ord_lim * (error - linear_dist / 2.0)))
        elif error < -linear_dist:
            correction = -math.sqrt(max(0.0, 2.0 * second_ord_lim * (-error - linear_dist / 2.0)))
        else:
            correction = error * p
    if _is_positive(dt):
        lim = abs(error) / dt
        return min(max(correction, -lim), lim)
    return correction


@njit(cache=True, error_model="numpy")
def get_max_speed(kP, accel, distance, dt):
    """``AC_Avoid::get_max_speed`` (same units in, same out)."""
    if _is_zero(kP):
        return math.sqrt(max(0.0, 2.0 * distance * accel))
    return sqrt_controller(distance, kP, accel, dt)


@njit(cache=True, error_model="numpy")
def get_stopping_distance(kP, accel, speed):
    """``AC_Avoid::get_stopping_distance``."""
    if accel <= 0.0 or _is_zero(speed):
        return 0.0
    if kP <= 0.0:
        return 0.5 * speed * speed / accel
    if speed < accel / kP:
        return speed / kP
    return accel / (2.0 * kP * kP) + (speed * speed) / (2.0 * accel)


@njit(cache=True, error_model="numpy")
def _closest_on_segment(ax, ay, bx, by, px, py):
    """``Vector3f::point_on_line_closest_to_other_point(w1=a, w2=b, p)`` in 2D."""
    lx = bx - ax
    ly = by - ay
    ln = math.sqrt(lx * lx + ly * ly)
    if _is_zero(ln):
        return 0.0, 0.0
    s = 1.0 / ln
    ux, uy = lx * s, ly * s
    dot = ux * (px - ax) * s + uy * (py - ay) * s
    dot = min(max(dot, 0.0), 1.0)
    return lx * dot + ax, ly * dot + ay


@njit(cache=True, error_model="numpy")
def _seg_seg_closest(p1x, p1y, p2x, p2y, p3x, p3y, p4x, p4y):
    """``Vector3f::segment_to_segment_closest_point`` (AP_Math vector3.cpp, after
    geomalgorithms.com a07) in 2D: the point of segment p3–p4 closest to p1–p2."""
    l1x, l1y = p2x - p1x, p2y - p1y
    l2x, l2y = p4x - p3x, p4y - p3y
    dfx, dfy = p1x - p3x, p1y - p3y
    a = l1x * l1x + l1y * l1y
    b = l1x * l2x + l1y * l2y
    c = l2x * l2x + l2y * l2y
    d = l1x * dfx + l1y * dfy
    e = l2x * dfx + l2y * dfy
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
    # (the source also recomputes sN here; only the point on segment 2 is returned)
    tc = 0.0 if abs(tN) < FLT_EPSILON else tN / tD
    return p3x + l2x * tc, p3y + l2y * tc


@njit(cache=True, error_model="numpy")
def _segment_plane_intersect(sx, sy, ex, ey, nx, ny, qx, qy):
    """``Vector3f::segment_plane_intersect(seg_start, seg_end, normal, plane_point)`` in 2D."""
    ux, uy = ex - sx, ey - sy
    wx, wy = sx - qx, sy - qy
    D = nx * ux + ny * uy
    N = -(nx * wx + ny * wy)
    if abs(D) < FLT_EPSILON:
        return _is_zero(N)  # segment parallel to the plane: inside it or not at all
    sI = N / D
    return not (sI < 0.0 or sI > 1.0)


@njit(cache=True, error_model="numpy")
def _limit_velocity_2d(kP, accel, vx, vy, dx, dy, dist, dt):
    max_speed = get_max_speed(kP, accel, dist, dt)
    speed = vx * dx + vy * dy
    if speed > max_speed:
        vx += dx * (max_speed - speed)
        vy += dy * (max_speed - speed)
    return vx, vy


@njit(cache=True, error_model="numpy")
def _limit_velocity_3d(kP, accel, vx, vy, ox, oy, margin, dt):
    """``limit_velocity_3D`` with z = 0: returns the limited velocity."""
    if _is_zero(vx) and _is_zero(vy):  # Vector3f::is_zero
        return vx, vy
    on = math.sqrt(ox * ox + oy * oy)
    if _is_zero(ox) and _is_zero(oy):
        return vx, vy
    dist = max(on - margin, 0.0)  # |margin_vector.xy| = margin when z = 0
    return _limit_velocity_2d(kP, accel, vx, vy, ox / on, oy / on, dist, dt)


@njit(cache=True, error_model="numpy")
def _quadrant(bx, by, q):
    """``find_max_quadrant_velocity``: q is (4, 2)."""
    if _is_zero(bx) and _is_zero(by):
        return
    if _is_positive(bx) and _is_positive(by):
        q[0, 0] = max(q[0, 0], bx)
        q[0, 1] = max(q[0, 1], by)
    if _is_negative(bx) and _is_positive(by):
        q[1, 0] = min(q[1, 0], bx)
        q[1, 1] = max(q[1, 1], by)
    if _is_negative(bx) and _is_negative(by):
        q[2, 0] = min(q[2, 0], bx)
        q[2, 1] = min(q[2, 1], by)
    if _is_positive(bx) and _is_negative(by):
        q[3, 0] = max(q[3, 0], bx)
        q[3, 1] = min(q[3, 1], by)


@njit(cache=True, error_model="numpy")
def fill_sectors(dist, valid, px, py, pts, min_d, max_d):
    """Nearest range per 45° sector [m] (``get_face`` + the backends' min per sector).

    ``get_face``'s ``wrap_360(yaw + 22.5) / 45`` is found without atan2 by
    :func:`quadrant_bin` against the edges at 22.5° and 67.5°.
    """
    for s in range(NS):
        dist[s] = math.inf
        valid[s] = False
    for k in range(pts.shape[0]):
        dx = pts[k, 0] - px
        dy = pts[k, 1] - py
        r = math.sqrt(dx * dx + dy * dy)
        if not (r > min_d) or not (r < max_d):
            continue
        q, c = quadrant_bin(dx, dy, BCOS, BSIN)  # sector = floor((θ + 22.5°) / 45°)
        s = (2 * q + c) % NS
        if r < dist[s]:
            dist[s] = r
        valid[s] = True


@njit(cache=True, error_model="numpy")
def build_boundary(bnd, dist, valid, dmin, ddef):
    """``init`` then ``update_boundary`` on every valid sector, in order [cm]."""
    for s in range(NS):
        a = (s * SECTOR_DEG + SECTOR_DEG / 2.0) * (math.pi / 180.0)
        bnd[s, 0] = 100.0 * math.cos(a) * ddef
        bnd[s, 1] = 100.0 * math.sin(a) * ddef
    for s in range(NS):
        if not valid[s]:
            continue
        nxt = (s + 1) % NS
        prv = (s + NS - 1) % NS
        shortest = ddef
        if valid[s] and valid[nxt]:
            shortest = min(dist[s], dist[nxt])
        elif valid[s]:
            shortest = dist[s]
        elif valid[nxt]:
            shortest = dist[nxt]
        if shortest < dmin:
            shortest = dmin
        _set_edge(bnd, s, shortest)
        if not valid[nxt]:
            _set_edge(bnd, nxt, shortest)
        shortest = ddef
        if valid[prv] and valid[s]:
            shortest = min(dist[prv], dist[s])
        elif valid[prv]:
            shortest = dist[prv]
        elif valid[s]:
            shortest = dist[s]
        _set_edge(bnd, prv, shortest)
        pccw = (prv + NS - 1) % NS
        if not valid[pccw]:
            _set_edge(bnd, pccw, shortest)


@njit(cache=True, inline="always")
def _set_edge(bnd, s, d):
    a = (s * SECTOR_DEG + SECTOR_DEG / 2.0) * (math.pi / 180.0)
    bnd[s, 0] = 100.0 * math.cos(a) * d
    bnd[s, 1] = 100.0 * math.sin(a) * d


@njit(cache=True, error_model="numpy")
def filter_faces(dist, valid, state, filt_hz, dt_ms):
    """``set_filtered_distance`` on every face with a distance this tick, into ``state``.

    Each face's first-order low-pass (``LowPassFilter::apply(sample, dt)``: ``out +=
    (sample − out)·alpha``, ``alpha = calc_lowpass_alpha_dt(dt, PRX_FILT)`` = ``dt/(dt +
    1/(2π·f))``, 1 for ``f`` = 0) runs with ``dt`` the time since that face's last update;
    a face not updated for ``PROXIMITY_FILT_RESET_TIME`` (1 s), or never, is reset to the
    new distance. Faces without a distance this tick keep their filter and age."""
    for s in range(NS):
        if state[_S_SEEN + s] != 0.0:
            state[_S_AGE + s] += dt_ms
    for s in range(NS):
        if not valid[s]:
            continue
        age = state[_S_AGE + s]
        if state[_S_SEEN + s] != 0.0 and age < PROXIMITY_FILT_RESET_TIME:
            dt = age * 0.001
            if _is_zero(filt_hz):
                alpha = 1.0
            elif _is_zero(dt):
                alpha = 0.0
            else:
                alpha = dt / (dt + 1.0 / (2.0 * math.pi * filt_hz))
            state[_S_FILT + s] += (dist[s] - state[_S_FILT + s]) * alpha
        else:  # reset: the last distance was long ago (or never)
            state[_S_FILT + s] = dist[s]
        state[_S_SEEN + s] = 1.0
        state[_S_AGE + s] = 0.0


@njit(cache=True, error_model="numpy")
def loiter_desired(sx, sy, state, pilot_accel, speed_max, brk_accel, brk_jerk, brk_delay,
                   vel_p, dt):  # fmt: skip
    """``AC_Loiter::calc_desired_velocity`` up to ``adjust_velocity`` [cm/s]: the last
    tick's desired velocity (``state``) moved by the pilot's acceleration, then drag and
    braking, limited to the speed limit. Updates the braking state."""
    dt_ms = dt * 1000.0
    pa = pilot_accel * 100.0
    ax = pa * sx  # desired_accel (= predicted_accel: no attitude lag)
    ay = pa * sy
    gnd = max(speed_max * 100.0, 20.0)  # LOITER_SPEED_MIN
    since = state[_S_BSINCE] + dt_ms if state[_S_BHAS] != 0.0 else math.inf
    state[_S_BSINCE] = since
    vx = state[_S_LVX] + ax * dt
    vy = state[_S_LVY] + ay * dt
    speed = math.sqrt(vx * vx + vy * vy)
    if not _is_zero(speed):
        nx = vx / speed
        ny = vy / speed
        drag = pa * speed / gnd
        brake = 0.0
        if _is_zero(ax) and _is_zero(ay):  # sticks centred
            if since > brk_delay * 1000.0:
                jerk = brk_jerk * 100.0
                brake = min(max(sqrt_controller(speed, vel_p * 0.5, jerk, dt), 0.0),
                            brk_accel * 100.0)  # fmt: skip
        else:
            state[_S_BHAS] = 1.0
            state[_S_BSINCE] = 0.0
        step = brk_jerk * 100.0 * dt
        state[_S_BRAKE] += min(max(brake - state[_S_BRAKE], -step), step)
        speed = max(speed - (drag + state[_S_BRAKE]) * dt, 0.0)
        vx = nx * speed
        vy = ny * speed
    n = math.sqrt(vx * vx + vy * vy)
    if n > gnd:
        vx = vx * gnd / n
        vy = vy * gnd / n
    return vx, vy


@njit(cache=True, error_model="numpy")
def kernel(
    out,
    obs,
    dist,
    valid,
    bnd,
    quads,
    vhx_m,
    vhy_m,
    px,
    py,
    pts,
    margin_m,
    behave,
    backup_spd,
    backup_dz,
    kP,
    accel_m,
    accel_cap_m,
    dt,
    dmin,
    ddef,
    min_d,
    max_d,
    accel_max_m,
    state,
    filt_hz,
    mode,
    loit_acc_m,
    pilot_accel,
    loit_speed,
    brk_accel,
    brk_jerk,
    brk_delay,
    vel_p,
    sx,
    sy,
):
    """One tick of ``adjust_velocity`` (proximity only, then ``limit_accel``); cm
    inside, m/s out. ``state`` (:data:`STATE_LEN`, zeros = fresh) is read and
    updated: ``limit_accel``'s memory, the faces' filters and Loiter's velocity.
    ``mode`` 0 feeds ``V_H`` (guided), 1 Loiter's desired velocity from the stick
    ``(sx, sy)``."""
    fill_sectors(dist, valid, px, py, pts, min_d, max_d)
    filter_faces(dist, valid, state, filt_hz, dt * 1000.0)
    build_boundary(bnd, state[_S_FILT : _S_FILT + NS], valid, dmin, ddef)
    nvalid = 0
    for s in range(NS):  # convert_obstacle_num_to_face + get_obstacle
        ok = valid[s] or valid[(s + 1) % NS] or valid[(s + 2) % NS]
        obs[s, 2] = 1.0 if ok else 0.0
        if ok:
            nvalid += 1
            st = (s + 1) % NS
            ox, oy = _closest_on_segment(bnd[st, 0], bnd[st, 1], bnd[s, 0], bnd[s, 1], 0.0, 0.0)
            obs[s, 0] = ox
            obs[s, 1] = oy
    if mode == 0:
        dvx = vhx_m * 100.0
        dvy = vhy_m * 100.0
        accel_in = accel_m
    else:
        dvx, dvy = loiter_desired(sx, sy, state, pilot_accel, loit_speed, brk_accel, brk_jerk,
                                  brk_delay, vel_p, dt)  # fmt: skip
        accel_in = loit_acc_m
    accel = min(accel_in * 100.0, accel_cap_m * 100.0)  # accel_cmss_limited
    margin = max(margin_m * 100.0, 0.0)
    quads[:, :] = 0.0
    svx, svy = dvx, dvy
    desired_zero = _is_zero(dvx) and _is_zero(dvy)
    spx = 0.0
    spy = 0.0
    if not desired_zero:
        speed = math.sqrt(svx * svx + svy * svy)
        f = (2.0 + margin + get_stopping_distance(kP, accel, speed)) / speed
        spx, spy = svx * f, svy * f
    lim = -1
    limd = math.inf
    returned = False
    for i in range(NS):
        if obs[i, 2] == 0.0:
            continue
        ox, oy = obs[i, 0], obs[i, 1]
        d = math.sqrt(ox * ox + oy * oy)
        if _is_zero(d):
            continue
        if _is_negative(d - margin):
            breach = margin - d
            deadzone = max(0.0, backup_dz) * 100.0
            if breach > deadzone:
                back_speed = get_max_speed(kP, 0.4 * accel, abs(breach), dt)
                _quadrant(-ox / d * back_speed, -oy / d * back_speed, quads)
        if desired_zero:
            continue
        bx0, by0 = svx, svy
        if behave == 0:
            svx, svy = _limit_velocity_3d(kP, accel, svx, svy, ox, oy, margin, dt)
        else:
            st = (i + 1) % NS
            cx, cy = _seg_seg_closest(
                0.0, 0.0, spx, spy, bnd[st, 0], bnd[st, 1], bnd[i, 0], bnd[i, 1]
            )
            if cx == bnd[st, 0] and cy == bnd[st, 1]:
                hit = _segment_plane_intersect(0.0, 0.0, spx, spy, cx, cy, bnd[i, 0], bnd[i, 1])
            else:
                hit = _segment_plane_intersect(0.0, 0.0, spx, spy, cx, cy, bnd[st, 0], bnd[st, 1])
            if hit:
                ld = math.sqrt(cx * cx + cy * cy)
                if _is_zero(ld):
                    # adjust_velocity_proximity returns: the velocity and the
                    # back-away velocity are left as they came in (no change, no backing)
                    returned = True
                    break
                if ld <= margin:
                    svx, svy = 0.0, 0.0
                else:
                    svx, svy = _limit_velocity_3d(kP, accel, svx, svy, cx, cy, margin, dt)
        if (svx != bx0 or svy != by0) and d < limd:
            lim = i
            limd = d
    if returned:
        svx, svy = dvx, dvy
        quads[:, :] = 0.0
        lim = -1
        limd = math.inf
    # adjust_velocity: the proximity back-away vector (the sum of its quadrants) is
    # split into quadrants once more (find_max_quadrant_velocity_3D) and summed again: a
    # sum with a component within FLT_EPSILON of zero falls in no quadrant and is dropped
    bkx = quads[0, 0] + quads[1, 0] + quads[2, 0] + quads[3, 0]
    bky = quads[0, 1] + quads[1, 1] + quads[2, 1] + quads[3, 1]
    quads[:, :] = 0.0
    _quadrant(bkx, bky, quads)
    bkx = quads[0, 0] + quads[1, 0] + quads[2, 0] + quads[3, 0]
    bky = quads[0, 1] + quads[1, 1] + quads[2, 1] + quads[3, 1]
    backing = 0.0
    vx, vy = svx, svy
    mb = backup_spd * 100.0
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
    vx, vy, pulled = limit_accel(dvx, dvy, vx, vy, accel_max_m, dt, state)
    if mode != 0:  # Loiter keeps the avoided velocity as its desired velocity
        state[_S_LVX] = vx
        state[_S_LVY] = vy
    out[_ACCLIM] = 1.0 if pulled else 0.0
    out[_VX] = vx * 0.01
    out[_VY] = vy * 0.01
    out[_BACKING] = backing
    out[_BX] = bkx * 0.01
    out[_BY] = bky * 0.01
    out[_LIM] = lim
    out[_LIMD] = limd * 0.01
    out[_NVALID] = nvalid


_DEFAULT = APParams()


class Filter:
    """ArduPilot simple avoidance as an object: its parameters and its own scratch
    buffers (sectors, boundary, obstacles, quadrants, the kernel's output), so that
    instances (one per :class:`~vsrc.core.controller.RateController`) share no
    mutable state.

    It also owns ``state`` (:data:`STATE_LEN` floats), ``limit_accel``'s memory
    across ticks (the previous output and the time since avoidance last acted):
    successive :meth:`run` calls are successive ticks of ``dt``; :meth:`reset`
    zeroes it (a fresh ``AC_Avoid``).

    :meth:`run` computes one tick on validated inputs; :meth:`diagnostics` describes
    the last one. :func:`step` is a new ``Filter`` per call (one tick from rest).
    """

    __slots__ = ("params", "out", "obs", "dist", "valid", "bnd", "quads", "state", "_vh")

    def __init__(self, params: APParams | None = None):
        p = _DEFAULT if params is None else params
        if not isinstance(p, APParams):
            raise ValueError(f"params must be an APParams, got {type(p).__name__}")
        self.params = p
        self.out = np.empty(_N_OUT)
        self.obs = np.zeros((NS, 3))
        self.dist = np.empty(NS)
        self.valid = np.zeros(NS, dtype=np.bool_)
        self.bnd = np.empty((NS, 2))
        self.quads = np.zeros((4, 2))
        self.state = np.zeros(STATE_LEN)
        self._vh = (0.0, 0.0)

    def reset(self) -> None:
        """Forget every memory (a fresh ``AC_Avoid``, proximity filter and Loiter)."""
        self.state[:] = 0.0

    def run(self, sx, sy, px, py, vx, vy, q) -> tuple[float, float, float]:
        """One tick on checked inputs (stick clipped to [-1, 1], floats, ``q`` a float64
        (N, 2) array): the command [m/s] and ``Diagnostics.scale``. ``vx, vy`` unused."""
        p = self.params
        out = self.out
        vhx, vhy = p.S_c * sx, p.S_c * sy
        self._vh = (vhx, vhy)
        # ArduPilot's body frame, FRD (x forward = world +x, y right): the world mirrored
        kernel(
            out,
            self.obs,
            self.dist,
            self.valid,
            self.bnd,
            self.quads,
            vhx,
            -vhy,
            px,
            -py,
            mirror_points(q),
            p.AVOID_MARGIN,
            p.AVOID_BEHAVE,
            p.AVOID_BACKUP_SPD,
            p.AVOID_BACKUP_DZ,
            p.PSC_POSXY_P,
            p.accel,
            p.AC_AVOID_ACCEL_CMSS_MAX,
            p.dt,
            p.PROXIMITY_BOUNDARY_DIST_MIN,
            p.PROXIMITY_BOUNDARY_DIST_DEFAULT,
            p.sensor_min_distance,
            p.sensor_max_distance,
            p.AVOID_ACCEL_MAX,
            self.state,
            p.PRX_FILT,
            INPUT_MODES.index(p.input_mode),
            p.LOIT_ACC_MAX,
            p.loiter_pilot_accel,
            p.LOIT_SPEED,
            p.LOIT_BRK_ACCEL,
            p.LOIT_BRK_JERK,
            p.LOIT_BRK_DELAY,
            p.PSC_VELXY_P,
            sx,
            -sy,
        )
        cx, cy = float(out[_VX]), -float(out[_VY])
        return cx, cy, speed_scale(cx, cy, vhx, vhy)

    def diagnostics(self) -> Diagnostics:
        """The :class:`Diagnostics` of the last :meth:`run`: sectors, faces and obstacles
        numbered clockwise from world +x (ArduPilot's body frame); vectors in the world
        frame."""
        p, out, obs = self.params, self.out, self.obs
        vhx, vhy = self._vh
        lim = int(out[_LIM])
        if lim >= 0:
            ox, oy = float(obs[lim, 0]), -float(obs[lim, 1])
            n = math.hypot(ox, oy)
            ldir = (ox / n, oy / n)
            ldist = float(out[_LIMD])
        else:
            ldir, ldist = (0.0, 0.0), math.inf
        backing = bool(out[_BACKING])
        changed = lim >= 0
        reason = "backing-up" if backing else ("slide" if p.AVOID_BEHAVE == 0 else "stop")
        if not changed and not backing:
            reason = "free"
        return Diagnostics(
            scale=speed_scale(float(out[_VX]), float(out[_VY]), vhx, vhy),
            limiting_distance=ldist,
            limiting_direction=ldir,
            reason=reason,
            extra={
                "obstacle": lim,
                "backup_velocity": (float(out[_BX]), -float(out[_BY])),
                "obstacles_m": obs[:, :2] * np.array([0.01, -0.01]),
                "obstacle_valid": obs[:, 2].astype(bool),
                "sector_distances": self.dist.copy(),
                "filtered_distances": self.state[_S_FILT : _S_FILT + NS].copy(),
                "loiter_velocity": (
                    float(self.state[_S_LVX]) * 0.01,
                    -float(self.state[_S_LVY]) * 0.01,
                ),
                "accel_limited": bool(out[_ACCLIM]),
                "prev_avoid_velocity": (
                    float(self.state[_S_PVX]) * 0.01,
                    -float(self.state[_S_PVY]) * 0.01,
                ),
            },
        )


def step(stick, position, velocity, points, params: APParams | None = None):
    """One tick of ArduPilot simple avoidance: ``(command [m/s, world], Diagnostics)``.

    ``velocity`` is accepted for the common signature; ArduPilot's avoidance uses
    only the desired velocity ``S_c·stick`` and the obstacles. A new
    :class:`Filter` per call: one tick of a fresh ``AC_Avoid``, so ``limit_accel``
    starts from the pilot's velocity (use a :class:`Filter` for successive ticks).

    Examples
    --------
    A post 1 m ahead becomes an octagon of inradius ``cos 22.5°`` in the boundary;
    the speed toward it is cut to the sqrt controller's linear zone
    ``kP·(cos 22.5° − 0.3)`` m/s — without ``limit_accel``:

    >>> cmd, diag = step((1, 0), (0, 0), (0, 0), [(1.0, 0.0)], APParams(AVOID_ACCEL_MAX=0))
    >>> round(float(cmd[0]), 6), abs(round(float(cmd[1]), 6)), diag.reason
    (0.62388, 0.0, 'slide')

    With it (the default 35 m/s², this robot's), the first tick may move only
    ``35·dt`` = 0.35 m/s away from the pilot's 5 m/s; with the shipped 3 m/s², 0.03:

    >>> round(float(step((1, 0), (0, 0), (0, 0), [(1.0, 0.0)])[0][0]), 6)
    4.65
    >>> shipped = APParams(AVOID_ACCEL_MAX=3.0)
    >>> round(float(step((1, 0), (0, 0), (0, 0), [(1.0, 0.0)], shipped)[0][0]), 6)
    4.97
    """
    f = Filter(params)
    cx, cy, _ = f.run(*prepare(stick, position, velocity, points))
    return np.array([cx, cy]), f.diagnostics()
