"""The Nav2 Collision Monitor ("NAV2-CM"): stop, slowdown and approach, one tick.

Source
------
ros-navigation/navigation2 at commit ``a3a97043ee93d92fe8d70ec56d183933169beb1c``
(``nav2_collision_monitor`` 1.5.0): ``src/collision_monitor_node.cpp``
(``CollisionMonitor::process``, ``processStopSlowdownLimit``, ``processApproach``),
``src/polygon.cpp`` (``Polygon::getPointsInside``, ``isTriggered`` with
``min_points``, ``getCollisionTime``), ``src/circle.cpp`` (``getPointsInside``:
``x² + y² < r²``), ``src/kinematics.cpp`` (``projectState``, ``transformPoints``),
``include/nav2_collision_monitor/types.hpp`` (``Velocity::operator<`` compares
``x² + y² + tw²``), ``nav2_util/geometry_utils.hpp`` (``isPointInsidePolygon``, ray
crossing), and the example parameters ``params/collision_monitor_params.yaml``.

What it does (transcribed)
--------------------------
The polygons are processed in order; the action starts as "do nothing" with the
input velocity. A *stop* polygon with at least ``min_points`` points inside sets the
velocity to zero and ends the loop; a *slowdown* polygon so triggered proposes
``slowdown_ratio·v``; an *approach* footprint is moved along the input velocity in
steps of ``simulation_time_step`` (``for time = 0; time <= time_before_collision;
time += step``: project, then test — so a hit on the first step reports time 0)
and proposes ``v·time/time_before_collision`` for the first step with
``min_points`` inside (0 if the footprint already holds them, nothing if no hit).
A proposal replaces the current one only if it is slower (``Velocity::operator<``).
The velocity is scaled, never turned.

Mapping to this robot
---------------------
The monitor works in the robot's base frame (``base_frame_id``, x forward): the
polygons are fixed in it, the points are transformed into it
(``transformPoints``), and the approach footprint is moved along the input
velocity expressed in it (``projectState``). A stop or slowdown polygon reacts to
the points inside it whatever the direction of the command, so moving away from a
point in the stop polygon is stopped too. This robot is a disk that does not turn
(no yaw): its base frame is the world frame translated to its centre (x right, y
up), fixed in orientation as the base frame of a holonomic robot that never
rotates is. That is the default, ``polygon_frame="base"``, as upstream. The
variant of vsrc 0.2, ``polygon_frame="velocity"``, lays the polygons along the
commanded velocity ``V_H`` (world frame when ``V_H`` is zero) — the polygons look
where the operator pushes, as a robot that turned to face its command would see
them; it is not upstream's and favours the monitor (a push away from a point in
the stop polygon is free there). The example's polygons are kept as
shipped, being sized for a robot of about this size (its ``stopped`` footprint is
0.25 m half-width; ours has radius 0.2): ``PolygonStop`` the box
``[[0.3, 0.3], [0.3, −0.3], [0.0, −0.3], [0.0, 0.3]]`` (``min_points`` 4),
``PolygonSlow`` ``±0.4`` m square with ``slowdown_ratio`` 0.3 (``min_points`` 4),
``FootprintApproach`` with ``time_before_collision`` 2.0 s, ``simulation_time_step``
0.1 s, ``min_points`` 6, whose footprint (from the costmap in the example) is this
robot's disk, radius 0.2 m. The shipped yaml enables only ``PolygonStop`` in its
``polygons`` list; here all three are on by default (``polygons``), as the
brief's comparison needs. ``PolygonLimit`` and the velocity polygons are not
transcribed. Sources: the points given, fresh every tick (``source_timeout`` never
fires).

What it promises: nothing dynamic for stop and slowdown (they react to points
already inside the zone, whatever the speed); approach keeps the simulated time to
the first footprint overlap at constant velocity at least
``time_before_collision`` in proportion — i.e. the speed falls linearly with the
time-to-contact, sampled at ``simulation_time_step``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from vsrc.baselines._common import Diagnostics, prepare, speed_scale

__all__ = ["Filter", "Nav2Params", "step"]

_ACTIONS = ("free", "stop", "slowdown", "approach")
FRAMES = ("base", "velocity")
"""The values of :attr:`Nav2Params.polygon_frame`."""


@dataclass(frozen=True, slots=True)
class Nav2Params:
    """Collision Monitor parameters, Nav2's names, example defaults (see module doc).

    Parameters
    ----------
    PolygonStop_points, PolygonSlow_points : tuple of (x, y)
        Polygon vertices [m] in the base frame (x along ``V_H``).
    PolygonStop_min_points, PolygonSlow_min_points, FootprintApproach_min_points : int
        Points inside needed to trigger (4, 4, 6).
    PolygonSlow_slowdown_ratio : float
        Slowdown factor (0.3).
    FootprintApproach_radius : float
        Radius of the circular footprint [m] (0.2, this robot).
    FootprintApproach_time_before_collision : float
        [s] (2.0).
    FootprintApproach_simulation_time_step : float
        [s] (0.1).
    polygons : tuple of str
        Which of ``"PolygonStop"``, ``"PolygonSlow"``, ``"FootprintApproach"`` are
        active, in processing order (all three; the shipped yaml lists only
        ``PolygonStop``).
    S_c : float
        Stick gain [m/s per unit stick] (5).
    polygon_frame : {"base", "velocity"}
        The frame the polygons are fixed in: ``"base"`` the robot's base frame, here
        the world axes at the robot's centre (upstream; the default), or
        ``"velocity"`` x along ``V_H`` (vsrc 0.2's variant; module docstring).
    """

    PolygonStop_points: tuple = ((0.3, 0.3), (0.3, -0.3), (0.0, -0.3), (0.0, 0.3))
    PolygonStop_min_points: int = 4
    PolygonSlow_points: tuple = ((0.4, 0.4), (0.4, -0.4), (-0.4, -0.4), (-0.4, 0.4))
    PolygonSlow_min_points: int = 4
    PolygonSlow_slowdown_ratio: float = 0.3
    FootprintApproach_radius: float = 0.2
    FootprintApproach_min_points: int = 6
    FootprintApproach_time_before_collision: float = 2.0
    FootprintApproach_simulation_time_step: float = 0.1
    polygons: tuple = ("PolygonStop", "PolygonSlow", "FootprintApproach")
    S_c: float = 5.0
    polygon_frame: str = "base"

    def __post_init__(self) -> None:
        if not (isinstance(self.polygon_frame, str) and self.polygon_frame in FRAMES):
            raise ValueError(
                f"Nav2Params.polygon_frame must be 'base' or 'velocity', got {self.polygon_frame!r}"
            )
        for name in ("PolygonStop_points", "PolygonSlow_points"):
            pts = np.asarray(getattr(self, name), dtype=np.float64)
            if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3 or not np.isfinite(pts).all():
                raise ValueError(f"Nav2Params.{name} must be >= 3 finite (x, y) vertices [m]")
            object.__setattr__(self, name, tuple(tuple(map(float, p)) for p in pts))
        for name in (
            "PolygonStop_min_points",
            "PolygonSlow_min_points",
            "FootprintApproach_min_points",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"Nav2Params.{name} must be an integer >= 1, got {v!r}")
        polys = tuple(self.polygons)
        for name in polys:
            if name not in ("PolygonStop", "PolygonSlow", "FootprintApproach"):
                raise ValueError(f"Nav2Params.polygons: unknown polygon {name!r}")
        object.__setattr__(self, "polygons", polys)
        for name, (rule, text, unit) in _RULES.items():
            v = getattr(self, name)
            ok = isinstance(v, int | float) and not isinstance(v, bool)
            if not ok or not math.isfinite(v) or not rule(v):
                raise ValueError(f"Nav2Params.{name} must be {text} [{unit}], got {v!r}")
            object.__setattr__(self, name, float(v))


_RULES = {
    "PolygonSlow_slowdown_ratio": (lambda v: 0 <= v <= 1, "in [0, 1]", "-"),
    "FootprintApproach_radius": (lambda v: v > 0, "> 0", "m"),
    "FootprintApproach_time_before_collision": (lambda v: v > 0, "> 0", "s"),
    "FootprintApproach_simulation_time_step": (lambda v: v > 0, "> 0", "s"),
    "S_c": (lambda v: v >= 0, ">= 0", "m/s per unit stick"),
}


@njit(cache=True, error_model="numpy")
def point_in_polygon(px, py, poly):
    """``nav2_util::geometry_utils::isPointInsidePolygon`` (ray crossing)."""
    n = poly.shape[0]
    res = False
    i = n - 1
    for j in range(n):
        if (py <= poly[i, 1]) == (py > poly[j, 1]):
            x_inter = poly[i, 0] + (py - poly[i, 1]) * (poly[j, 0] - poly[i, 0]) / (
                poly[j, 1] - poly[i, 1]
            )
            if x_inter > px:
                res = not res
        i = j
    return res


@njit(cache=True, error_model="numpy")
def _count_inside(bx, by, n, poly):
    """Points of ``bx[:n], by[:n]`` inside ``poly``. A point outside the polygon's
    band ``[min y, max y]`` fails every edge test of the ray crossing, so it is
    skipped without changing the count."""
    ylo = poly[0, 1]
    yhi = poly[0, 1]
    for i in range(1, poly.shape[0]):
        ylo = min(ylo, poly[i, 1])
        yhi = max(yhi, poly[i, 1])
    cnt = 0
    for k in range(n):
        if ylo <= by[k] <= yhi and point_in_polygon(bx[k], by[k], poly):
            cnt += 1
    return cnt


@njit(cache=True, error_model="numpy")
def kernel(
    out,
    bx,
    by,
    vhx,
    vhy,
    px,
    py,
    pts,
    stop_poly,
    stop_min,
    slow_poly,
    slow_min,
    slow_ratio,
    r,
    app_min,
    tbc,
    dt,
    use_stop,
    use_slow,
    use_app,
    order,
    aligned,
):
    """Points to the base frame, then the polygons in ``order``; writes ``out``.
    ``aligned``: the frame has x along ``V_H`` (``polygon_frame="velocity"``); else
    the world axes (``"base"``)."""
    speed = math.sqrt(vhx * vhx + vhy * vhy)
    if aligned and speed > 0.0:
        c, s = vhx / speed, vhy / speed
    else:
        c, s = 1.0, 0.0
    n = 0
    for k in range(pts.shape[0]):
        dx = pts[k, 0] - px
        dy = pts[k, 1] - py
        if not (math.isfinite(dx) and math.isfinite(dy)):
            continue
        if aligned:
            bx[n] = dx * c + dy * s
            by[n] = -dx * s + dy * c
        else:
            bx[n] = dx
            by[n] = dy
        n += 1
    if aligned:
        vel_x, vel_y = speed, 0.0  # cmd_vel_in in the base frame
    else:
        vel_x, vel_y = vhx, vhy
    req_x, req_y = vel_x, vel_y
    action = 0
    ctime = -1.0
    for o in range(order.shape[0]):
        kind = order[o]
        if action == 1:
            break
        if kind == 0 and use_stop:
            cnt = _count_inside(bx, by, n, stop_poly)
            if cnt >= stop_min:
                action = 1
                req_x, req_y = 0.0, 0.0
        elif kind == 1 and use_slow:
            cnt = _count_inside(bx, by, n, slow_poly)
            if cnt >= slow_min:
                sx, sy = vel_x * slow_ratio, vel_y * slow_ratio
                if sx * sx + sy * sy < req_x * req_x + req_y * req_y:
                    action = 2
                    req_x, req_y = sx, sy
        elif kind == 2 and use_app:
            r2 = r * r
            t_hit = -1.0
            cnt = 0
            for k in range(n):
                if bx[k] * bx[k] + by[k] * by[k] < r2:
                    cnt += 1
            if cnt >= app_min:
                t_hit = 0.0
            else:
                cx = np.empty(n)
                cy = np.empty(n)
                m = 0
                if aligned:
                    # Only points with y² < r² can ever be inside: the footprint moves
                    # along x (vel_y = 0, so pose_y stays 0.0 and qy = y exactly), and a
                    # sum of non-negative floats is >= each term (exact pruning).
                    for k in range(n):
                        if by[k] * by[k] < r2:
                            cx[m] = bx[k]
                            cy[m] = by[k]
                            m += 1
                else:
                    # The poses lie on the line along (vel_x, vel_y) through 0 (to
                    # rounding): a point farther from it than r (plus a relative 1e-9)
                    # is never inside (conservative pruning: the count is unchanged).
                    reach = r * (1.0 + 1e-9) + 1e-12
                    for k in range(n):
                        if speed > 0.0:
                            off = abs(bx[k] * vel_y - by[k] * vel_x) / speed
                        else:
                            off = math.sqrt(bx[k] * bx[k] + by[k] * by[k])
                        if off < reach:
                            cx[m] = bx[k]
                            cy[m] = by[k]
                            m += 1
                pose_x, pose_y = 0.0, 0.0
                time = 0.0
                while time <= tbc:
                    pose_x = pose_x + vel_x * dt
                    pose_y = pose_y + vel_y * dt
                    cnt = 0
                    for k in range(m):
                        qx = cx[k] - pose_x
                        qy = cy[k] - pose_y
                        if qx * qx + qy * qy < r2:
                            cnt += 1
                    if cnt >= app_min:
                        t_hit = time
                        break
                    time += dt
            if t_hit >= 0.0:
                ratio = t_hit / tbc
                sx, sy = vel_x * ratio, vel_y * ratio
                if sx * sx + sy * sy < req_x * req_x + req_y * req_y:
                    action = 3
                    req_x, req_y = sx, sy
                    ctime = t_hit
    # back to the world frame
    out[0] = req_x * c - req_y * s
    out[1] = req_x * s + req_y * c
    out[2] = action
    out[3] = ctime


_DEFAULT = Nav2Params()
_ORDER = {"PolygonStop": 0, "PolygonSlow": 1, "FootprintApproach": 2}


@functools.lru_cache(maxsize=64)
def _constants(p: Nav2Params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The two polygons and the processing order of ``p`` (read, never written)."""
    order = np.array([_ORDER[n] for n in p.polygons], dtype=np.int64)
    return np.array(p.PolygonStop_points), np.array(p.PolygonSlow_points), order


class Filter:
    """The Nav2 Collision Monitor as an object: its parameters, their constants and its
    own scratch buffers (the points in the base frame, grown as needed, and the
    kernel's output), so that instances (one per
    :class:`~vsrc.core.controller.RateController`) share no mutable state.

    :meth:`run` computes one tick on validated inputs; :meth:`diagnostics` describes
    the last one. :func:`step` is a new ``Filter`` per call.
    """

    __slots__ = ("params", "stop_poly", "slow_poly", "order", "flags", "out", "bx", "by", "_vh")

    def __init__(self, params: Nav2Params | None = None):
        p = _DEFAULT if params is None else params
        if not isinstance(p, Nav2Params):
            raise ValueError(f"params must be a Nav2Params, got {type(p).__name__}")
        self.params = p
        self.stop_poly, self.slow_poly, self.order = _constants(p)
        self.flags = tuple(n in p.polygons for n in _ORDER)  # stop, slow, approach used
        self.out = np.empty(4)
        self.bx = np.empty(0)
        self.by = np.empty(0)
        self._vh = (0.0, 0.0)

    def run(self, sx, sy, px, py, vx, vy, q) -> tuple[float, float, float]:
        """One tick on checked inputs (stick clipped to [-1, 1], floats, ``q`` a float64
        (N, 2) array): the command [m/s] and ``Diagnostics.scale``. ``vx, vy`` unused."""
        p = self.params
        n = q.shape[0]
        if self.bx.shape[0] < n:
            self.bx = np.empty(2 * n)
            self.by = np.empty(2 * n)
        vhx, vhy = p.S_c * sx, p.S_c * sy
        self._vh = (vhx, vhy)
        out = self.out
        use_stop, use_slow, use_app = self.flags
        kernel(
            out,
            self.bx,
            self.by,
            vhx,
            vhy,
            px,
            py,
            q,
            self.stop_poly,
            p.PolygonStop_min_points,
            self.slow_poly,
            p.PolygonSlow_min_points,
            p.PolygonSlow_slowdown_ratio,
            p.FootprintApproach_radius,
            p.FootprintApproach_min_points,
            p.FootprintApproach_time_before_collision,
            p.FootprintApproach_simulation_time_step,
            use_stop,
            use_slow,
            use_app,
            self.order,
            p.polygon_frame == "velocity",
        )
        cx, cy = float(out[0]), float(out[1])
        return cx, cy, speed_scale(cx, cy, vhx, vhy)

    def diagnostics(self) -> Diagnostics:
        """The :class:`Diagnostics` of the last :meth:`run`."""
        out = self.out
        vhx, vhy = self._vh
        action = int(out[2])
        return Diagnostics(
            scale=speed_scale(float(out[0]), float(out[1]), vhx, vhy),
            reason=_ACTIONS[action],
            extra={"collision_time": float(out[3]), "action": _ACTIONS[action]},
        )


def step(stick, position, velocity, points, params: Nav2Params | None = None):
    """One tick of the Nav2 Collision Monitor: ``(command [m/s, world], Diagnostics)``.

    ``velocity`` is accepted for the common signature; the monitor uses the input
    command only.

    Examples
    --------
    A wall 1 m ahead at full stick (5 m/s): the footprint, moved 0.5 m per 0.1 s
    step, first overlaps the wall at the second step, ``time`` = 0.1 s, so the
    speed is ``5·0.1/2.0 = 0.25`` m/s.

    >>> wall = [(1.0, y / 100) for y in range(-300, 301)]
    >>> cmd, diag = step((1, 0), (0, 0), (0, 0), wall)
    >>> cmd.round(6).tolist(), diag.reason, round(diag.extra["collision_time"], 9)
    ([0.25, 0.0], 'approach', 0.1)
    """
    f = Filter(params)
    cx, cy, _ = f.run(*prepare(stick, position, velocity, points))
    return np.array([cx, cy]), f.diagnostics()
