"""PX4 Collision Prevention ("PX4-CP") in 3D: the horizontal filter on the points a ring
sensor sees, the vertical set-point passed unchanged.

What PX4 does in 3D (read, not modelled on guesswork)
-----------------------------------------------------
PX4's Collision Prevention is a filter of the *horizontal* set-point only. In the
version transcribed by :mod:`vsrc.baselines.px4` (``CollisionPrevention.cpp`` at
Holybro/PX4-Autopilot ``2f96440c7ec8d63b1e38c36b0d51158524975488``):

* ``_calculateConstrainedSetpoint(Vector2f &setpoint, const Vector2f &curr_pos, const
  Vector2f &curr_vel)`` takes and returns 2-vectors; its caller (Position mode,
  ``StickAccelerationXY``) hands it the xy set-point. The vertical set-point never
  reaches it: the altitude controller and the land detector handle the ground, and
  nothing in Collision Prevention looks up or down.
* ``_updateObstacleMap`` skips distance sensors facing up or down
  (``orientation != ROTATION_DOWNWARD_FACING && orientation != ROTATION_UPWARD_FACING``);
  ``_addDistanceSensorData`` scales a reading by ``cos θ`` of the sensor's pitch
  (``sensor_dist_scale = cosf(Eulerf(attitude_sensor_frame).theta())``), i.e. it
  projects the range onto the horizontal plane; ``obstacle_distance`` messages are
  72 horizontal bins with no elevation at all.

So the obstacle map is a ring: what a horizontal sensor sees, as horizontal distances.
A 3D sensor reaches it through a companion computer that compresses elevation into
the ring: PX4's own PX4/PX4-Avoidance ``local_planner``, ``compressHistogramElevation``
(``local_planner/src/nodes/planner_functions.cpp``, stored at ``9690888f`` and
``00a93176``), keeps for each azimuth the nearest cell whose elevation lies within
``vertical_FOV_range_sensor = 20.0`` degrees, i.e. ±10° of the horizontal, and sends
that as ``OBSTACLE_DISTANCE``. That band is the one modelled (``vertical_fov_deg``,
20° wide by default): a point at bearing θ and elevation ε from the robot centre is in
the map iff ``|ε| ≤ vertical_fov_deg/2``, at its horizontal distance (the point
projected onto the plane ``z = p_z``, the ``cos θ`` projection above). A 2D ring lidar
is the same with a thinner band.

The 3D form is then: the points in the band, projected, run through the 2D filter
(:class:`vsrc.baselines.px4.Filter`, every rule of it: bins, guidance, braking
curve, data age) on the stick's horizontal part; the vertical command is the
operator's, ``S_c·stick_z``, whatever the map holds (also when the 2D filter stops
for stale data: PX4 zeroes the horizontal set-point only).

**PX4-CP does not protect ceilings or floors.** A ceiling or floor enters the ring
only where it lies within ±10° of the horizontal (far away: at height ``h`` above or
below, beyond ``h/tan 10° = 5.7·h``), and then only as a horizontal obstacle; a climb
or descent into it is never cut. The 3D attack measures it (docs/baselines.md, "In 3D").

With every z equal (points, position) the band holds every point, the projection is
the identity, and the command's xy is the 2D filter's to the bit (tested); its z is
``S_c·stick_z``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from vsrc.baselines._common import Diagnostics, check_fields, prepare3, speed_scale3
from vsrc.baselines.px4 import _RULES as _RULES2
from vsrc.baselines.px4 import Filter, PX4Params

__all__ = ["Filter3D", "PX4Params3D", "band_points", "step3"]


@dataclass(frozen=True, slots=True)
class PX4Params3D(PX4Params):
    """:class:`~vsrc.baselines.PX4Params` and the 3D sensor's band (module docstring).

    Parameters
    ----------
    vertical_fov_deg : float
        Full width of the elevation band the ring map is built from [deg], in (0, 180):
        a point is seen iff its elevation from the robot centre is within half of it
        (20: ±10°, PX4-Avoidance's ``vertical_FOV_range_sensor``).
    """

    vertical_fov_deg: float = 20.0

    def __post_init__(self) -> None:
        check_fields(self, _RULES)
        inc = self.INTERNAL_MAP_INCREMENT_DEG
        if abs(90.0 / inc - round(90.0 / inc)) > 1e-9:
            raise ValueError(f"PX4Params3D.INTERNAL_MAP_INCREMENT_DEG must divide 90, got {inc}")
        if self.sensor_max_distance <= self.sensor_min_distance:
            raise ValueError("PX4Params3D.sensor_max_distance must exceed sensor_min_distance")


_RULES = {
    **_RULES2,
    "vertical_fov_deg": (lambda v: 0 < v < 180, "in (0, 180)", "deg"),
}


@njit(cache=True, error_model="numpy")
def band_points(out, px, py, pz, pts, tan_half):
    """Write into ``out`` (N, 2) the xy of the points whose elevation from the robot
    centre ``(px, py, pz)`` is within ``atan(tan_half)`` (``|dz| <= tan_half·|dxy|``; a
    point at the centre's height always, a NaN never); returns how many. The xy is the
    point projected onto the plane ``z = pz``, so its distance from the centre there is
    the horizontal one (the ``cos θ``-scaled range)."""
    m = 0
    for k in range(pts.shape[0]):
        dx = pts[k, 0] - px
        dy = pts[k, 1] - py
        dz = pts[k, 2] - pz
        if dz == 0.0 or abs(dz) <= tan_half * math.sqrt(dx * dx + dy * dy):
            out[m, 0] = pts[k, 0]
            out[m, 1] = pts[k, 1]
            m += 1
    return m


class Filter3D:
    """PX4 Collision Prevention in 3D (module docstring): a 2D
    :class:`~vsrc.baselines.px4.Filter` on the band's projected points, and the
    vertical command passed.

    :meth:`run` computes one tick on checked inputs; :meth:`diagnostics` describes the
    last one (the 2D filter's, with the band's size in ``extra``).
    """

    __slots__ = ("params", "_f2", "_buf", "_tan", "_last")

    def __init__(self, params: PX4Params | None = None):
        p = PX4Params3D() if params is None else params
        if not isinstance(p, PX4Params):
            raise ValueError(f"params must be a PX4Params3D (or PX4Params), got {type(p).__name__}")
        if not isinstance(p, PX4Params3D):
            p = as_3d(p)
        self.params: PX4Params3D = p
        self._f2 = Filter(p)
        self._buf = np.empty((0, 2))
        self._tan = math.tan(math.radians(p.vertical_fov_deg / 2.0))
        self._last: tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0)

    def reset(self) -> None:
        """Nothing to forget: the filter has no memory across ticks."""

    def run(self, stick, position, velocity, q, data_age=0.0):
        """One tick on checked inputs (:func:`~vsrc.baselines._common.prepare3`'s:
        the stick clipped, 3-tuples of floats, ``q`` a float64 (N, 3) array):
        ``(command (3-tuple) [m/s], Diagnostics.scale)``. ``data_age`` [s] as for the 2D
        filter."""
        p = self.params
        sx, sy, sz = stick
        px, py, pz = position
        vx, vy, _ = velocity
        n = q.shape[0]
        if self._buf.shape[0] < n:
            self._buf = np.empty((n + n // 4, 2))
        m = band_points(self._buf, px, py, pz, q, self._tan)
        ring = self._buf[:m]
        cx, cy, _ = self._f2.run(sx, sy, px, py, vx, vy, ring, data_age=data_age)
        cmd = (cx, cy, p.S_c * sz)
        vh = (p.S_c * sx, p.S_c * sy, p.S_c * sz)
        self._last = (cmd, vh, m)
        return cmd, speed_scale3(cmd, vh)

    def diagnostics(self) -> Diagnostics:
        """The :class:`Diagnostics` of the last :meth:`run`: the 2D filter's (bins
        clockwise from world +x), the scale of the 3D command, the limiting direction
        with z = 0, and ``extra["band_points"]`` (the points in the ring)."""
        d = self._f2.diagnostics()
        cmd, vh, m = self._last
        lx, ly = d.limiting_direction[0], d.limiting_direction[1]
        return Diagnostics(
            scale=speed_scale3(cmd, vh),
            limiting_distance=d.limiting_distance,
            limiting_direction=(lx, ly, 0.0),
            reason=d.reason,
            extra={**d.extra, "band_points": int(m), "vertical": "passed"},
        )


def as_3d(params: PX4Params) -> PX4Params3D:
    """``params`` with the 3D band's default (a :class:`PX4Params3D` as it is)."""
    if isinstance(params, PX4Params3D):
        return params
    from dataclasses import fields

    return PX4Params3D(**{f.name: getattr(params, f.name) for f in fields(PX4Params)})


def step3(stick, position, velocity, points, params: PX4Params | None = None, data_age=0.0):
    """One tick of PX4 Collision Prevention in 3D: ``(command [m/s, world], Diagnostics)``.

    Examples
    --------
    A ceiling 0.5 m above, stick up: nothing in the ring, the climb passes at 5 m/s; a
    wall 1 m ahead at the robot's height: the 2D filter's 0.665 m/s:

    >>> ceiling = [(x / 10, y / 10, 1.5) for x in range(-20, 21) for y in range(-20, 21)]
    >>> cmd, diag = step3((0, 0, 1), (0, 0, 1), (0, 0, 0), ceiling)
    >>> cmd.tolist(), diag.extra["band_points"]
    ([0.0, 0.0, 5.0], 0)
    >>> wall = [(1.0, y / 100, 1.0) for y in range(-300, 301)]
    >>> round(float(step3((1, 0, 0), (0, 0, 1), (0, 0, 0), wall)[0][0]), 6)
    0.665
    """
    age = float(data_age)
    if not (0.0 <= age < math.inf):
        raise ValueError(f"data_age must be a finite number >= 0 [s], got {data_age!r}")
    f = Filter3D(params)
    cmd, _ = f.run(*prepare3(stick, position, velocity, points), data_age=age)
    return np.array(cmd), f.diagnostics()
