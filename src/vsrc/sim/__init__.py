"""The simulated world: world files, wall geometry and the perfect-map sensor.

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
    "Target",
    "World",
    "WorldError",
    "check_world",
    "clearance",
    "crossed_segment",
    "distance_to_segments",
    "in_contact",
    "load_world",
    "offset_polyline",
    "sample_walls",
    "save_world",
    "segments",
    "signed_side",
    "world_names",
]
