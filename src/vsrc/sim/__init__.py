"""The simulated world: world files, wall geometry, sensors, vehicles and solid walls.

``world`` (TOML worlds), ``geometry`` (wall segments, distances), ``sensors`` (the
perfect map) and ``lidar`` (a simulated 2D LIDAR), ``plants`` (vehicles: the
:class:`Plant` protocol and the built-in ones), ``contact`` (the solid walls' rule),
``dynamics`` (the clock and the wall models), ``metrics`` (a trial's four metrics).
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
    Plant,
    PointMass,
    PointMassParams,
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
    "Plant",
    "PointMass",
    "PointMassParams",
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
