"""The simulated world: world files, wall geometry, sensors, vehicles and solid walls.

``world`` (TOML worlds), ``geometry`` (wall segments, distances), ``sensors`` (the
perfect map) and ``lidar`` (a simulated 2D LIDAR), ``plants`` (vehicles: the
:class:`Plant` protocol and the built-in ones), ``contact`` (the solid walls' rule),
``dynamics`` (the clock and the wall models), ``metrics`` (a trial's four metrics),
``vehicle_options`` (the filter's recommended options per vehicle); rotorpy's quadrotor
is :mod:`vsrc.sim.rotorpy_vehicle` (the ``[vehicles]`` extra, imported only when used).
The trial loop that puts them together is :mod:`vsrc.engine`.

Drawing lives in :mod:`vsrc.sim.graphics`, which needs matplotlib
(``pip install 'vsrc[plot]'``); nothing imported here needs it.
"""

from vsrc.sim.geometry import (
    CONTACT_TOLERANCE,
    clearance,
    crossed_segment,
    distance_to_segments,
    in_contact,
    offset_polyline,
    segments,
    signed_side,
)
from vsrc.sim.plants import (
    Lag,
    LagParams,
    Plant,
    PointMass,
    PointMassParams,
    Px4Like,
    Px4LikeParams,
    make_vehicle,
    vehicle_names,
)
from vsrc.sim.sensors import sample_walls
from vsrc.sim.world import (
    Target,
    World,
    WorldError,
    check_world,
    load_world,
    save_world,
    world_names,
)

__all__ = [
    "CONTACT_TOLERANCE",
    "Lag",
    "LagParams",
    "Plant",
    "PointMass",
    "PointMassParams",
    "Px4Like",
    "Px4LikeParams",
    "Target",
    "World",
    "WorldError",
    "check_world",
    "clearance",
    "crossed_segment",
    "distance_to_segments",
    "in_contact",
    "load_world",
    "make_vehicle",
    "offset_polyline",
    "sample_walls",
    "save_world",
    "segments",
    "signed_side",
    "vehicle_names",
    "world_names",
]
