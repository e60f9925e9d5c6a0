"""3D worlds: floor, ceiling, walls with openings, boxes, stored as TOML files (docs/worlds3d.md).

The schema (version 2), every length in metres in the world frame (x, y horizontal,
z up), every angle in degrees::

    schema_version = 2                      # required, the integer 2
    name = "window"                         # required, a non-empty string
    description = "free text"               # required, a string (may be empty)
    start = [2.0, 4.0, 1.0]                 # required, the robot start [x, y, z] [m]
    floor = 0.0                             # optional: the plane z = floor, solid below
    ceiling = 3.0                           # optional: the plane z = ceiling, solid above;
                                            #   > floor
    exit = [[6, 4.5, 1], [6, 3.5, 1], [6, 3.5, 2]]
                                            # required: three corners a, b, c of a
                                            #   rectangle (b − a ⟂ c − b, both non-zero);
                                            #   the side beyond is along (c − b) × (b − a)
    route = [[x, y, z], ...]                # optional, >= 2 points: a nominal path [m]

    [[walls]]                               # optional, any number
    points = [[0, 0], [12, 0], [12, 8]]     # required, a polyline in plan, >= 2 points [m]
    z = [0.0, 3.0]                          # the wall's bottom and top [m], top > bottom;
                                            #   optional when floor and ceiling are both
                                            #   given (then [floor, ceiling]); [-inf, inf]:
                                            #   unbounded, as in a schema-1 world

    [[walls.openings]]                      # optional: a window or a door in that wall
    segment = 1                             # required: the segment points[k] → points[k+1]
    along = 4.0                             # required: its centre's distance from
                                            #   points[k] along the segment [m]
    width = 1.0                             # required, > 0 [m]
    z = [1.0, 2.0]                          # required: sill and top [m], within the
                                            #   wall's z, top > sill (a door: sill = bottom)

    [[boxes]]                               # optional: solid boxes (shelves, beams, pillars)
    center = [5.0, 3.0, 1.45]               # required [m]
    size = [0.4, 6.0, 0.3]                  # required, each > 0 [m], along the box's axes
    yaw = 0.0                               # optional, default 0: the box's x axis from
                                            #   the world's x, counter-clockwise [degrees]

    [[targets]]                             # required, >= 1, in the order to visit
    center = [x, y, z]                      # required [m]: a sphere
    radius = 0.2                            # optional, > 0, default 0.2 [m]

As in schema 1 (:mod:`vsrc.sim.world`) numbers may be integers or floats and must be
finite — but for a wall's ``z = [-inf, inf]`` — any other key is an error, and errors
are :class:`~vsrc.sim.world.WorldError` naming the file, the field (0-based:
``walls[1].openings[0].along``, ``boxes[2].size[1]``) and the reason. Openings of one
segment must not overlap; an opening must lie wholly on its segment and within its
wall's heights. Bounds: schema 1's (coordinates within ±10 000 m, 1 000 walls, 10⁵
wall vertices, 20 km of wall, 10⁵ route points, 1 000 targets, 4 MiB files), and at
most :data:`MAX_BOXES` boxes and :data:`MAX_OPENINGS` openings.

**A schema-1 world is a 3D world** (:func:`lift_world`): no floor, no ceiling, every
wall extruded from −∞ to +∞ (so that, as in 2D, nothing can pass a wall, whatever its
height), start, targets and route at ``z =`` :data:`FLIGHT_HEIGHT` (1 m), and the exit
the 2D exit's vertical rectangle from z = 0 to 2 m (its plane, what a metric uses, is
the 2D exit's line extruded). :func:`load_world3d` reads both versions.

A well-formed world can still be impossible to fly; :func:`check_world3d` refuses it
(run by :func:`load_world3d` for the default robot radius 0.2 m): the start and every
target centre at least ``R`` from every surface (and above the floor, below the
ceiling by ``R``), and every target reachable from the start by the sphere — shown on
a grid of free cells (docs/worlds3d.md).

The geometry the sensors and the laws see is :attr:`World3D.geometry`: every surface
as a primitive of :mod:`vsrc.sim._raycast` (a wall's pieces around its openings, the
boxes, the floor and the ceiling), with :func:`raycast`, :func:`distance3` and
:func:`obstacle_points3` (the perfect-map sensor in 3D).

Examples
--------
>>> world = load_world3d("window")
>>> world.name, len(world.targets), world.ceiling
('window', 3, 3.0)
>>> World3D.from_toml(world.to_toml()) == world
True
>>> lifted = load_world3d("hallway-1")  # a schema-1 world, lifted
>>> lifted.start.tolist(), lifted.floor, lifted.walls[0].z.tolist()
([2.0, 3.0, 1.0], None, [-inf, inf])
"""

from __future__ import annotations

import math
import numbers
import os
import threading
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from vsrc.sim import _raycast as K
from vsrc.sim.world import (
    _TOML_ESCAPES,
    DEFAULT_TARGET_RADIUS,
    MAX_COORDINATE,
    MAX_FILE_BYTES,
    MAX_ROUTE_POINTS,
    MAX_TARGETS,
    MAX_WALL_LENGTH,
    MAX_WALL_POINTS,
    MAX_WALLS,
    World,
    WorldError,
    _coordinate,
    _FieldError,
    _frozen,
    _key,
    _number,
    _show,
    _text,
    world_names,
)

__all__ = [
    "DEFAULT_SPACING3",
    "FLIGHT_HEIGHT",
    "MAX_BOXES",
    "MAX_OPENINGS",
    "SCHEMA_VERSION_3D",
    "Box",
    "Geometry3D",
    "Opening",
    "Target3D",
    "Wall3D",
    "World3D",
    "check_world3d",
    "distance3",
    "law_reach",
    "lift_world",
    "load_world3d",
    "obstacle_points3",
    "raycast",
    "save_world3d",
    "world3d_names",
]

SCHEMA_VERSION_3D: int = 2
"""The schema version of 3D world files."""

FLIGHT_HEIGHT: float = 1.0
"""Height [m] of a schema-1 world's start, targets and route once lifted to 3D."""

LIFTED_EXIT_Z: tuple[float, float] = (0.0, 2.0)
"""Bottom and top [m] of a lifted schema-1 world's exit rectangle."""

MAX_BOXES: int = 10_000
"""Largest number of boxes."""

MAX_OPENINGS: int = 10_000
"""Largest number of openings, all walls together."""

DEFAULT_SPACING3: float = 0.1
"""Largest lattice step [m] of :func:`obstacle_points3`'s surface samples."""

_TOP_KEYS = (
    "schema_version",
    "name",
    "description",
    "start",
    "floor",
    "ceiling",
    "walls",
    "boxes",
    "exit",
    "route",
    "targets",
)
_REQUIRED_TOP_KEYS = ("schema_version", "name", "description", "start", "exit", "targets")
_WALL_KEYS = ("points", "z", "openings")
_OPENING_KEYS = ("segment", "along", "width", "z")
_BOX_KEYS = ("center", "size", "yaw")
_TARGET_KEYS = ("center", "radius")


# --- value checks --------------------------------------------------------------------------


def _point3(value: Any, field: str) -> np.ndarray:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise _FieldError(field, f"must be a point [x, y, z] of 3 numbers [m], got {_show(value)}")
    return np.array([_coordinate(v, f"{field}[{i}]") for i, v in enumerate(value)])


def _points3(value: Any, field: str, min_points: int, max_points: int) -> np.ndarray:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple):
        raise _FieldError(
            field, f"must be a list of points [[x, y, z], ...] [m], got {_show(value)}"
        )
    if len(value) < min_points:
        raise _FieldError(field, f"must have at least {min_points} points, got {len(value)}")
    if len(value) > max_points:
        raise _FieldError(field, f"must have at most {max_points} points, got {len(value)}")
    return np.array([_point3(v, f"{field}[{i}]") for i, v in enumerate(value)]).reshape(-1, 3)


def _points2(value: Any, field: str) -> np.ndarray:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple):
        raise _FieldError(field, f"must be a list of points [[x, y], ...] [m], got {_show(value)}")
    if len(value) < 2:
        raise _FieldError(field, f"must have at least 2 points, got {len(value)}")
    rows = []
    for i, v in enumerate(value):
        if isinstance(v, np.ndarray):
            v = v.tolist()
        if not isinstance(v, list | tuple) or len(v) != 2:
            raise _FieldError(
                f"{field}[{i}]", f"must be a point [x, y] of 2 numbers [m], got {_show(v)}"
            )
        rows.append([_coordinate(v[0], f"{field}[{i}][0]"), _coordinate(v[1], f"{field}[{i}][1]")])
    return np.array(rows, dtype=float).reshape(-1, 2)


def _positive(value: Any, field: str) -> float:
    x = _number(value, field)
    if x <= 0:
        raise _FieldError(field, f"must be > 0 [m], got {_show(value)}")
    if x > 2 * MAX_COORDINATE:
        raise _FieldError(field, f"must be <= {2 * MAX_COORDINATE:g} m, got {_show(value)}")
    return x


def _heights(value: Any, field: str, *, unbounded: bool) -> np.ndarray:
    """A [bottom, top] pair [m], top > bottom; ``unbounded`` also allows [-inf, inf]."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise _FieldError(field, f"must be [bottom, top], 2 numbers [m], got {_show(value)}")
    infinite = [isinstance(v, float) and math.isinf(v) for v in value]
    if unbounded and infinite == [True, True] and value[0] < 0 < value[1]:
        return np.array([-math.inf, math.inf])
    if unbounded and any(infinite):
        raise _FieldError(
            field, f"must be both finite or exactly [-inf, inf] (unbounded), got {_show(value)}"
        )
    lo = _coordinate(value[0], f"{field}[0]")
    hi = _coordinate(value[1], f"{field}[1]")
    if not hi > lo:
        raise _FieldError(field, f"the top must be above the bottom, got {_show(value)}")
    return np.array([lo, hi])


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _wrap(exc: WorldError, prefix: str) -> _FieldError:
    """A nested value's error (field relative to it) as a field error of the whole."""
    return _FieldError(f"{prefix}.{exc.field}" if exc.field else prefix, exc.reason)


def _unknown(table: dict, allowed: tuple[str, ...], field: str) -> None:
    unknown = [k for k in table if k not in allowed]
    if unknown:
        raise _FieldError(
            f"{field}.{_key(unknown[0])}" if field else _key(unknown[0]),
            f"unknown key; allowed keys are {', '.join(allowed)}",
        )


def _required(table: dict, keys: tuple[str, ...], field: str) -> None:
    for k in keys:
        if k not in table:
            raise _FieldError(f"{field}.{k}" if field else k, "missing required key")


# --- the data --------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Opening:
    """A window or a door: a rectangle cut out of one segment of a wall.

    Parameters
    ----------
    segment : int
        The wall segment ``points[segment] → points[segment + 1]``.
    along : float
        Distance [m] of the opening's centre from ``points[segment]`` along the segment.
    width : float
        Width [m] along the segment, > 0.
    z : array_like, shape (2,)
        Sill and top [m], top > sill. Whether it fits its wall is checked by
        :class:`Wall3D`.
    """

    segment: int
    along: float
    width: float
    z: np.ndarray

    def __post_init__(self) -> None:
        try:
            if not isinstance(self.segment, int | np.integer) or isinstance(self.segment, bool):
                raise _FieldError("segment", f"must be an integer index, got {_show(self.segment)}")
            along = _number(self.along, "along")
            width = _positive(self.width, "width")
            z = _heights(self.z, "z", unbounded=False)
        except _FieldError as e:
            raise WorldError(None, e.field, e.reason) from None
        object.__setattr__(self, "segment", int(self.segment))
        object.__setattr__(self, "along", along)
        object.__setattr__(self, "width", width)
        object.__setattr__(self, "z", _frozen(z))

    @property
    def span(self) -> tuple[float, float]:
        """Where the opening starts and ends along its segment [m]."""
        return self.along - self.width / 2, self.along + self.width / 2

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Opening):
            return NotImplemented
        return (self.segment, self.along, self.width, self.z.tolist()) == (
            other.segment,
            other.along,
            other.width,
            other.z.tolist(),
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"Opening(segment={self.segment}, along={self.along}, width={self.width}, "
            f"z={self.z.tolist()})"
        )


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Wall3D:
    """A wall: a polyline in plan extruded from ``z[0]`` to ``z[1]``, with openings.

    Parameters
    ----------
    points : array_like, shape (K, 2), K >= 2
        The polyline [m].
    z : array_like, shape (2,)
        Bottom and top [m], top > bottom, both finite or exactly ``[-inf, inf]``.
    openings : sequence of Opening
        Windows and doors; each wholly on its segment and within ``z``, none
        overlapping another of the same segment.
    """

    points: np.ndarray
    z: np.ndarray
    openings: tuple[Opening, ...] = ()

    def __post_init__(self) -> None:
        try:
            points = _points2(self.points, "points")
            z = _heights(self.z, "z", unbounded=True)
            if not isinstance(self.openings, list | tuple):
                raise _FieldError(
                    "openings", f"must be a list of openings, got {_show(self.openings)}"
                )
            lengths = np.hypot(*np.diff(points, axis=0).T)
            for k, o in enumerate(self.openings):
                f = f"openings[{k}]"
                if not isinstance(o, Opening):
                    raise _FieldError(f, f"must be an Opening, got {_show(o)}")
                if not 0 <= o.segment < len(points) - 1:
                    raise _FieldError(
                        f"{f}.segment",
                        f"must index a segment of the wall, 0 to "
                        f"{len(points) - 2}, got {o.segment}",
                    )
                lo, hi = o.span
                length = float(lengths[o.segment])
                if lo < 0 or hi > length:
                    raise _FieldError(
                        f,
                        f"lies outside its segment: it spans {lo:g} to {hi:g} m "
                        f"along segment {o.segment}, which is {length:g} m long",
                    )
                if o.z[0] < z[0] or o.z[1] > z[1]:
                    raise _FieldError(
                        f"{f}.z", f"must lie within the wall's z {z.tolist()} m, got {o.z.tolist()}"
                    )
                for m, other in enumerate(self.openings[:k]):
                    if other.segment != o.segment:
                        continue
                    olo, ohi = other.span
                    if lo < ohi and olo < hi and o.z[0] < other.z[1] and other.z[0] < o.z[1]:
                        raise _FieldError(f, f"overlaps openings[{m}] on segment {o.segment}")
        except _FieldError as e:
            raise WorldError(None, e.field, e.reason) from None
        object.__setattr__(self, "points", _frozen(points))
        object.__setattr__(self, "z", _frozen(z))
        object.__setattr__(self, "openings", tuple(self.openings))

    def pieces(self) -> list[tuple[int, float, float, float, float]]:
        """The wall's solid rectangles: ``(segment, u0, u1, z0, z1)``, ``u`` [m] along
        the segment from its first point; a segment with openings is cut into the
        fewest columns, and each column into its pieces below, between and above them."""
        out: list[tuple[int, float, float, float, float]] = []
        lengths = np.hypot(*np.diff(self.points, axis=0).T)
        positive = lengths > 0
        for k, length in enumerate(lengths.tolist()):
            if length == 0 and positive.any():
                continue  # a repeated vertex: the neighbouring segments cover it
            mine = [o for o in self.openings if o.segment == k]
            cuts = sorted({0.0, length, *(min(max(u, 0.0), length) for o in mine for u in o.span)})
            z0, z1 = float(self.z[0]), float(self.z[1])
            columns: list[tuple[float, float, list[tuple[float, float]]]] = []
            for ua, ub in zip(cuts[:-1], cuts[1:], strict=True) if length > 0 else [(0.0, 0.0)]:
                holes = sorted(
                    (float(o.z[0]), float(o.z[1]))
                    for o in mine
                    if o.span[0] <= ua and o.span[1] >= ub
                )
                solid, bottom = [], z0
                for h0, h1 in holes:
                    if h0 > bottom:
                        solid.append((bottom, h0))
                    bottom = max(bottom, h1)
                if bottom < z1:
                    solid.append((bottom, z1))
                if columns and columns[-1][2] == solid and columns[-1][1] == ua:
                    columns[-1] = (columns[-1][0], ub, solid)
                else:
                    columns.append((ua, ub, solid))
            for ua, ub, solid in columns:
                out.extend((k, ua, ub, s0, s1) for s0, s1 in solid)
        return out

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Wall3D):
            return NotImplemented
        return (
            bool(np.array_equal(self.points, other.points))
            and self.z.tolist() == other.z.tolist()
            and self.openings == other.openings
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"Wall3D({len(self.points)} points, z={self.z.tolist()}, {len(self.openings)} openings)"
        )


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Box:
    """A solid box turned about the vertical.

    Parameters
    ----------
    center : array_like, shape (3,)
        Centre [m].
    size : array_like, shape (3,)
        Full lengths [m] along the box's own x, y and z axes, each > 0.
    yaw : float
        The box's x axis from the world's x, counter-clockwise [degrees].
    """

    center: np.ndarray
    size: np.ndarray
    yaw: float = 0.0

    def __post_init__(self) -> None:
        try:
            center = _point3(self.center, "center")
            size = self.size.tolist() if isinstance(self.size, np.ndarray) else self.size
            if not isinstance(size, list | tuple) or len(size) != 3:
                raise _FieldError("size", f"must be [sx, sy, sz], 3 numbers [m], got {_show(size)}")
            size = np.array([_positive(v, f"size[{i}]") for i, v in enumerate(size)])
            yaw = _number(self.yaw, "yaw")
            if abs(yaw) > 360_000:
                raise _FieldError("yaw", f"must be within ±360000 degrees, got {_show(self.yaw)}")
        except _FieldError as e:
            raise WorldError(None, e.field, e.reason) from None
        object.__setattr__(self, "center", _frozen(center))
        object.__setattr__(self, "size", _frozen(size))
        object.__setattr__(self, "yaw", yaw)

    def corners(self) -> np.ndarray:
        """The four corners of the footprint [m], (4, 2), counter-clockwise."""
        a = math.radians(self.yaw)
        c, s = math.cos(a), math.sin(a)
        hx, hy = self.size[0] / 2, self.size[1] / 2
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        rot = np.array([[c, -s], [s, c]])
        return self.center[:2] + local @ rot.T

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Box):
            return NotImplemented
        return (self.center.tolist(), self.size.tolist(), self.yaw) == (
            other.center.tolist(),
            other.size.tolist(),
            other.yaw,
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Box(center={self.center.tolist()}, size={self.size.tolist()}, yaw={self.yaw})"


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Target3D:
    """A sphere the operator must reach and confirm with the button.

    Parameters
    ----------
    center : array_like, shape (3,)
        Centre [m].
    radius : float
        Radius [m], > 0; a press counts when the robot centre is within it.
    """

    center: np.ndarray
    radius: float = DEFAULT_TARGET_RADIUS

    def __post_init__(self) -> None:
        try:
            center = _point3(self.center, "center")
            radius = _number(self.radius, "radius")
            if radius <= 0:
                raise _FieldError("radius", f"must be > 0 [m], got {_show(self.radius)}")
            if radius > MAX_COORDINATE:
                raise _FieldError(
                    "radius", f"must be <= {MAX_COORDINATE:g} m, got {_show(self.radius)}"
                )
        except _FieldError as e:
            raise WorldError(None, e.field, e.reason) from None
        object.__setattr__(self, "center", _frozen(center))
        object.__setattr__(self, "radius", radius)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Target3D):
            return NotImplemented
        return self.center.tolist() == other.center.tolist() and self.radius == other.radius

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Target3D(center={self.center.tolist()}, radius={self.radius})"


class Geometry3D(NamedTuple):
    """A world's surfaces as the compiled kernels take them (:mod:`vsrc.sim._raycast`).

    Attributes
    ----------
    prims : ndarray, shape (P, 9)
        One row per primitive: the walls' pieces, the boxes, the floor, the ceiling.
    labels : tuple of str
        What each primitive is, as a field of the world: ``walls[1]``, ``boxes[0]``,
        ``floor``, ``ceiling``.
    floor, ceiling : float or None
        The heights [m] of the floor and the ceiling (solid below / above).
    """

    prims: np.ndarray
    labels: tuple[str, ...]
    floor: float | None
    ceiling: float | None


@dataclass(frozen=True, eq=False, repr=False)
class World3D:
    """A 3D world: floor, ceiling, walls, boxes, a start, targets, the exit and a route.

    Construct one from a file with :func:`load_world3d`, from a schema-1 world with
    :func:`lift_world`, or directly; the fields are validated either way.

    Parameters
    ----------
    name : str
        Short non-empty name.
    description : str
        Free text.
    start : array_like, shape (3,)
        Robot start [m].
    exit : array_like, shape (3, 3)
        Corners a, b, c of the exit rectangle [m]: ``b − a`` across the mouth,
        ``c − b`` perpendicular to it; beyond the exit is the side
        ``(c − b) × (b − a)`` points to (:attr:`exit_normal`).
    targets : sequence of Target3D
        At least one, in visiting order.
    walls : sequence of Wall3D
        May be empty.
    boxes : sequence of Box
        May be empty.
    floor, ceiling : float or None
        Heights [m] of the floor (solid below) and the ceiling (solid above);
        ``ceiling > floor``.
    route : array_like, shape (M, 3), M >= 2, or None
        A nominal path [m].
    source : path-like or None
        The file it came from (for messages); not part of equality.

    Attributes
    ----------
    geometry : Geometry3D
        Every surface as compiled primitives, made once at construction.

    Raises
    ------
    WorldError
        If a field breaks the schema or a bound; the message names source, field
        and reason.
    """

    name: str
    description: str
    start: np.ndarray
    exit: np.ndarray
    targets: tuple[Target3D, ...]
    walls: tuple[Wall3D, ...] = ()
    boxes: tuple[Box, ...] = ()
    floor: float | None = None
    ceiling: float | None = None
    route: np.ndarray | None = None
    source: Path | None = None
    geometry: Geometry3D = field(init=False, compare=False)

    def __post_init__(self) -> None:
        path = None if self.source is None else Path(self.source)
        object.__setattr__(self, "source", path)
        source = None if path is None else str(path)
        try:
            name = _text(self.name, "name", nonempty=True)
            description = _text(self.description, "description", nonempty=False)
            start = _point3(self.start, "start")
            floor = None if self.floor is None else _coordinate(self.floor, "floor")
            ceiling = None if self.ceiling is None else _coordinate(self.ceiling, "ceiling")
            if floor is not None and ceiling is not None and not ceiling > floor:
                raise _FieldError(
                    "ceiling", f"must be above the floor ({floor:g} m), got {ceiling:g}"
                )
            walls = self._walls()
            boxes = self._boxes()
            exit_ = _points3(self.exit, "exit", 3, 3)
            across, up = exit_[1] - exit_[0], exit_[2] - exit_[1]
            na, nu = float(np.linalg.norm(across)), float(np.linalg.norm(up))
            if na == 0 or nu == 0:
                raise _FieldError("exit", f"has a zero side: corners {exit_.tolist()}")
            if abs(float(across @ up)) > 1e-9 * na * nu:
                raise _FieldError(
                    "exit",
                    "b − a and c − b must be perpendicular (a rectangle), "
                    f"got corners {exit_.tolist()}",
                )
            targets = self._targets()
            route = (
                None if self.route is None else _points3(self.route, "route", 2, MAX_ROUTE_POINTS)
            )
        except _FieldError as e:
            raise WorldError(source, e.field, e.reason) from None
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "description", description)
        object.__setattr__(self, "start", _frozen(start))
        object.__setattr__(self, "floor", floor)
        object.__setattr__(self, "ceiling", ceiling)
        object.__setattr__(self, "walls", walls)
        object.__setattr__(self, "boxes", boxes)
        object.__setattr__(self, "exit", _frozen(exit_))
        object.__setattr__(self, "targets", targets)
        object.__setattr__(self, "route", None if route is None else _frozen(route))
        object.__setattr__(self, "geometry", _compile(self))

    def _walls(self) -> tuple[Wall3D, ...]:
        raw = self.walls
        if not isinstance(raw, list | tuple):
            raise _FieldError("walls", f"must be a list of walls, got {_show(raw)}")
        if len(raw) > MAX_WALLS:
            raise _FieldError("walls", f"must have at most {MAX_WALLS} walls, got {len(raw)}")
        for i, w in enumerate(raw):
            if not isinstance(w, Wall3D):
                raise _FieldError(f"walls[{i}]", f"must be a Wall3D, got {_show(w)}")
        vertices = sum(len(w.points) for w in raw)
        if vertices > MAX_WALL_POINTS:
            raise _FieldError(
                "walls", f"must have at most {MAX_WALL_POINTS} vertices in all, got {vertices}"
            )
        length = float(sum(np.hypot(*np.diff(w.points, axis=0).T).sum() for w in raw))
        if length > MAX_WALL_LENGTH:
            raise _FieldError("walls", f"total length {length:.6g} m exceeds {MAX_WALL_LENGTH:g} m")
        n_open = sum(len(w.openings) for w in raw)
        if n_open > MAX_OPENINGS:
            raise _FieldError(
                "walls", f"must have at most {MAX_OPENINGS} openings in all, got {n_open}"
            )
        return tuple(raw)

    def _boxes(self) -> tuple[Box, ...]:
        raw = self.boxes
        if not isinstance(raw, list | tuple):
            raise _FieldError("boxes", f"must be a list of boxes, got {_show(raw)}")
        if len(raw) > MAX_BOXES:
            raise _FieldError("boxes", f"must have at most {MAX_BOXES} boxes, got {len(raw)}")
        for i, b in enumerate(raw):
            if not isinstance(b, Box):
                raise _FieldError(f"boxes[{i}]", f"must be a Box, got {_show(b)}")
        return tuple(raw)

    def _targets(self) -> tuple[Target3D, ...]:
        raw = self.targets
        if not isinstance(raw, list | tuple):
            raise _FieldError("targets", f"must be a list of targets, got {_show(raw)}")
        if len(raw) == 0:
            raise _FieldError("targets", "must list at least one target, got none")
        if len(raw) > MAX_TARGETS:
            raise _FieldError("targets", f"must list at most {MAX_TARGETS} targets, got {len(raw)}")
        for i, t in enumerate(raw):
            if not isinstance(t, Target3D):
                raise _FieldError(f"targets[{i}]", f"must be a Target3D, got {_show(t)}")
        return tuple(raw)

    @property
    def exit_normal(self) -> np.ndarray:
        """The unit normal of the exit rectangle pointing beyond it: ``(c − b) × (b − a)``."""
        a, b, c = self.exit
        n = np.cross(c - b, b - a)
        return n / np.linalg.norm(n)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, World3D):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"World3D(name={self.name!r}, {len(self.walls)} walls, {len(self.boxes)} boxes, "
            f"floor={self.floor}, ceiling={self.ceiling}, {len(self.targets)} targets)"
        )

    # --- conversion ---------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str | os.PathLike | None = None) -> World3D:
        """Build a world from the parsed contents of a schema-2 file.

        Raises
        ------
        WorldError
            On any breach of the schema; the message names source, field and reason.
        """
        src = None if source is None else str(source)
        if not isinstance(data, dict):
            raise WorldError(src, None, f"a world must be a table of keys, got {_show(data)}")
        try:
            _unknown(data, _TOP_KEYS, "")
            _required(data, _REQUIRED_TOP_KEYS, "")
            version = data["schema_version"]
            if not (
                isinstance(version, int)
                and not isinstance(version, bool)
                and version == SCHEMA_VERSION_3D
            ):
                raise _FieldError(
                    "schema_version",
                    f"unsupported schema version {_show(version)}; "
                    f"a 3D world file has version {SCHEMA_VERSION_3D}",
                )
            floor = None if data.get("floor") is None else _coordinate(data["floor"], "floor")
            ceiling = (
                None if data.get("ceiling") is None else _coordinate(data["ceiling"], "ceiling")
            )
            if floor is not None and ceiling is not None and not ceiling > floor:
                raise _FieldError(
                    "ceiling", f"must be above the floor ({floor:g} m), got {ceiling:g}"
                )
            walls = [
                _wall_from(w, i, floor, ceiling)
                for i, w in enumerate(_tables(data.get("walls", []), "walls", MAX_WALLS))
            ]
            boxes = [
                _box_from(b, i)
                for i, b in enumerate(_tables(data.get("boxes", []), "boxes", MAX_BOXES))
            ]
            targets = [
                _target_from(t, i)
                for i, t in enumerate(_tables(data["targets"], "targets", MAX_TARGETS))
            ]
        except _FieldError as e:
            raise WorldError(src, e.field, e.reason) from None
        return cls(
            name=data["name"],
            description=data["description"],
            start=data["start"],
            exit=data["exit"],
            targets=tuple(targets),
            walls=tuple(walls),
            boxes=tuple(boxes),
            floor=floor,
            ceiling=ceiling,
            route=data.get("route"),
            source=src,
        )

    @classmethod
    def from_toml(cls, text: str, *, source: str | os.PathLike | None = None) -> World3D:
        """Build a world from the text of a schema-2 world file.

        Raises
        ------
        WorldError
            On a TOML syntax error (with line and column) or any breach of the schema.
        """
        src = None if source is None else str(source)
        return cls.from_dict(_parse(text, src), source=src)

    def to_dict(self) -> dict[str, Any]:
        """The world as plain Python data, in the schema's layout (walls with their z)."""
        data: dict[str, Any] = {
            "schema_version": SCHEMA_VERSION_3D,
            "name": self.name,
            "description": self.description,
            "start": self.start.tolist(),
        }
        if self.floor is not None:
            data["floor"] = self.floor
        if self.ceiling is not None:
            data["ceiling"] = self.ceiling
        data["exit"] = self.exit.tolist()
        if self.route is not None:
            data["route"] = self.route.tolist()
        data["walls"] = [
            {
                "points": w.points.tolist(),
                "z": w.z.tolist(),
                "openings": [
                    {"segment": o.segment, "along": o.along, "width": o.width, "z": o.z.tolist()}
                    for o in w.openings
                ],
            }
            for w in self.walls
        ]
        data["boxes"] = [
            {"center": b.center.tolist(), "size": b.size.tolist(), "yaw": b.yaw} for b in self.boxes
        ]
        data["targets"] = [{"center": t.center.tolist(), "radius": t.radius} for t in self.targets]
        return data

    def to_toml(self) -> str:
        """The world as the text of a schema-2 file; ``from_toml`` reads it back equal."""
        lines = [
            f"schema_version = {SCHEMA_VERSION_3D}",
            f"name = {_toml_string(self.name)}",
            f"description = {_toml_string(self.description)}",
            f"start = {_toml_vec(self.start)}",
        ]
        if self.floor is not None:
            lines.append(f"floor = {_toml_float(self.floor)}")
        if self.ceiling is not None:
            lines.append(f"ceiling = {_toml_float(self.ceiling)}")
        lines.append(f"exit = {_toml_vecs(self.exit)}")
        if self.route is not None:
            lines.append(f"route = {_toml_vecs(self.route)}")
        for w in self.walls:
            lines += ["", "[[walls]]", f"points = {_toml_vecs(w.points)}", f"z = {_toml_vec(w.z)}"]
            for o in w.openings:
                lines += [
                    "",
                    "[[walls.openings]]",
                    f"segment = {o.segment}",
                    f"along = {_toml_float(o.along)}",
                    f"width = {_toml_float(o.width)}",
                    f"z = {_toml_vec(o.z)}",
                ]
        for b in self.boxes:
            lines += [
                "",
                "[[boxes]]",
                f"center = {_toml_vec(b.center)}",
                f"size = {_toml_vec(b.size)}",
                f"yaw = {_toml_float(b.yaw)}",
            ]
        for t in self.targets:
            lines += [
                "",
                "[[targets]]",
                f"center = {_toml_vec(t.center)}",
                f"radius = {_toml_float(t.radius)}",
            ]
        return "\n".join(lines) + "\n"


def _tables(value: Any, field: str, limit: int) -> list:
    if not isinstance(value, list):
        raise _FieldError(field, f"must be an array of tables [[{field}]], got {_show(value)}")
    if len(value) > limit:
        raise _FieldError(field, f"must list at most {limit}, got {len(value)}")
    for i, t in enumerate(value):
        if not isinstance(t, dict):
            raise _FieldError(f"{field}[{i}]", f"must be a table, got {_show(t)}")
    return value


def _wall_from(t: dict, i: int, floor: Any, ceiling: Any) -> Wall3D:
    f = f"walls[{i}]"
    _unknown(t, _WALL_KEYS, f)
    _required(t, ("points",), f)
    if "z" in t:
        z = t["z"]
    elif floor is not None and ceiling is not None:
        z = [floor, ceiling]
    else:
        raise _FieldError(
            f"{f}.z", "missing required key (the world has no floor and ceiling to take it from)"
        )
    openings = []
    for k, o in enumerate(_tables(t.get("openings", []), f"{f}.openings", MAX_OPENINGS)):
        g = f"{f}.openings[{k}]"
        _unknown(o, _OPENING_KEYS, g)
        _required(o, _OPENING_KEYS, g)
        try:
            openings.append(Opening(o["segment"], o["along"], o["width"], o["z"]))
        except WorldError as e:
            raise _wrap(e, g) from None
    try:
        return Wall3D(t["points"], z, tuple(openings))
    except WorldError as e:
        if "z" not in t and e.field == "z":
            raise _FieldError(f"{f}.z", f"{e.reason} (from the floor and the ceiling)") from None
        raise _wrap(e, f) from None


def _box_from(t: dict, i: int) -> Box:
    f = f"boxes[{i}]"
    _unknown(t, _BOX_KEYS, f)
    _required(t, ("center", "size"), f)
    try:
        return Box(t["center"], t["size"], t.get("yaw", 0.0))
    except WorldError as e:
        raise _wrap(e, f) from None


def _target_from(t: dict, i: int) -> Target3D:
    f = f"targets[{i}]"
    _unknown(t, _TARGET_KEYS, f)
    _required(t, ("center",), f)
    try:
        return Target3D(t["center"], t.get("radius", DEFAULT_TARGET_RADIUS))
    except WorldError as e:
        raise _wrap(e, f) from None


def _parse(text: Any, src: str | None) -> dict:
    if not isinstance(text, str):
        raise WorldError(src, None, f"a world file's text must be a str, got {_show(text)}")
    if len(text) > MAX_FILE_BYTES:
        raise WorldError(
            src, None, f"too large: {len(text)} characters, the limit is {MAX_FILE_BYTES}"
        )
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise WorldError(src, None, f"invalid TOML: {e}") from None
    except RecursionError:
        raise WorldError(src, None, "invalid TOML: arrays or tables nested too deeply") from None
    except ValueError as e:
        raise WorldError(src, None, f"invalid TOML: {' '.join(str(e).split())}") from None


# --- TOML writing ------------------------------------------------------------------------------


def _toml_string(s: str) -> str:
    out = []
    for ch in s:
        if ch in _TOML_ESCAPES:
            out.append(_TOML_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_float(x: float) -> str:
    x = float(x)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def _toml_vec(v: np.ndarray) -> str:
    return "[" + ", ".join(_toml_float(x) for x in v) + "]"


def _toml_vecs(rows: np.ndarray) -> str:
    return "[" + ", ".join(_toml_vec(r) for r in rows) + "]"


# --- geometry ------------------------------------------------------------------------------


def _compile(world: World3D) -> Geometry3D:
    """Every surface of ``world`` as a primitive row (:mod:`vsrc.sim._raycast`)."""
    rows: list[list[float]] = []
    labels: list[str] = []
    for i, wall in enumerate(world.walls):
        pts = wall.points
        for k, u0, u1, z0, z1 in wall.pieces():
            a, b = pts[k], pts[k + 1]
            d = b - a
            length = float(np.hypot(d[0], d[1]))
            c, s = (float(d[0] / length), float(d[1] / length)) if length > 0 else (1.0, 0.0)
            um = 0.5 * (u0 + u1)
            if math.isinf(z0):
                zc, hz = 0.0, math.inf
            else:
                zc, hz = 0.5 * (z0 + z1), 0.5 * (z1 - z0)
            rows.append([a[0] + um * c, a[1] + um * s, zc, c, s, 0.5 * (u1 - u0), 0.0, hz, 1.0])
            labels.append(f"walls[{i}]")
    for i, box in enumerate(world.boxes):
        yaw = math.radians(box.yaw)
        hx, hy, hz = (0.5 * box.size).tolist()
        rows.append([*box.center.tolist(), math.cos(yaw), math.sin(yaw), hx, hy, hz, -1.0])
        labels.append(f"boxes[{i}]")
    for name, z in (("floor", world.floor), ("ceiling", world.ceiling)):
        if z is not None:
            rows.append([0.0, 0.0, z, 1.0, 0.0, math.inf, math.inf, 0.0, 2.0])
            labels.append(name)
    prims = np.array(rows, dtype=np.float64).reshape(-1, K.N_COLS)
    return Geometry3D(
        _frozen(np.ascontiguousarray(prims)), tuple(labels), world.floor, world.ceiling
    )


def lift_world(world: World, z: float = FLIGHT_HEIGHT) -> World3D:
    """A schema-1 world as a 3D world: no floor or ceiling, every wall from −∞ to +∞.

    The start, targets and route are put at height ``z``; the exit is the 2D exit's
    vertical rectangle from :data:`LIFTED_EXIT_Z` (0 to 2 m), ``a``, ``b`` the 2D ends at
    the bottom and ``c`` above ``b``, so its normal is the 2D "beyond" side
    (``geometry.signed_side > 0``). Unbounded walls make the 3D world mean what the 2D
    one does: nothing passes a wall at any height, and a sensor's ray, up or down,
    meets a wall only where the wall's line is.

    Examples
    --------
    >>> from vsrc.sim.world import load_world
    >>> w = lift_world(load_world("hallway-2"))
    >>> w.targets[0].center[2], w.floor, w.ceiling
    (np.float64(1.0), None, None)
    """
    if not isinstance(world, World):
        raise TypeError(f"lift_world takes a vsrc.sim.world.World, got {type(world).__name__}")
    zf = _number(z, "z") if _is_real(z) else None
    if zf is None:
        raise ValueError(f"z must be a finite number [m], got {z!r}")
    (ax, ay), (bx, by) = world.exit.tolist()
    z0, z1 = LIFTED_EXIT_Z
    lift = lambda pts: np.column_stack([pts, np.full(len(pts), zf)])  # noqa: E731
    return World3D(
        name=world.name,
        description=world.description,
        start=[*world.start.tolist(), zf],
        exit=[[ax, ay, z0], [bx, by, z0], [bx, by, z1]],
        targets=tuple(Target3D([*t.center.tolist(), zf], t.radius) for t in world.targets),
        walls=tuple(Wall3D(w, [-math.inf, math.inf]) for w in world.walls),
        route=None if world.route is None else lift(world.route),
        source=world.source,
    )


# --- files ------------------------------------------------------------------------------------


def _builtin_dir() -> Any:
    return resources.files("vsrc.sim").joinpath("worlds", "3d")


def world3d_names() -> tuple[str, ...]:
    """The names of the built-in 3D worlds (schema 2), sorted.

    The schema-1 worlds (:func:`vsrc.sim.world.world_names`) load as 3D worlds too.

    Examples
    --------
    >>> world3d_names()  # doctest: +NORMALIZE_WHITESPACE
    ('hallway-1-3d', 'hallway-2-3d', 'hallway-3-3d', 'hallway-4-3d', 'low-beam', 'shaft',
     'warehouse', 'window')
    """
    return tuple(
        sorted(
            p.name[: -len(".toml")] for p in _builtin_dir().iterdir() if p.name.endswith(".toml")
        )
    )


def _read(path: Path) -> str:
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
        if len(raw) > MAX_FILE_BYTES:
            raise WorldError(
                str(path), None, f"too large: over {MAX_FILE_BYTES} bytes (a world file is text)"
            )
        return raw.decode("utf-8")
    except OSError as e:
        raise WorldError(str(path), None, f"cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise WorldError(str(path), None, f"not UTF-8 text: {e}") from None


def _from_text(text: str, source: str | os.PathLike) -> World | World3D:
    """A world of either schema from a file's text: version 1 → World, 2 → World3D."""
    src = str(source)
    data = _parse(text, src)
    version = data.get("schema_version") if isinstance(data, dict) else None
    if isinstance(version, int) and not isinstance(version, bool) and version == 1:
        return World.from_dict(data, source=source)
    if isinstance(version, int) and not isinstance(version, bool) and version == SCHEMA_VERSION_3D:
        return World3D.from_dict(data, source=source)
    if isinstance(data, dict) and "schema_version" not in data:
        raise WorldError(src, "schema_version", "missing required key")
    raise WorldError(
        src,
        "schema_version",
        f"unsupported schema version {_show(version)}; this vsrc reads version 1 (2D) and 2 (3D)",
    )


def load_any_world(name_or_path: str | os.PathLike, *, check: bool = True) -> World | World3D:
    """A built-in world of either kind by name, or a world file of either schema.

    Returns a :class:`~vsrc.sim.world.World` for schema 1 (checked by
    :func:`~vsrc.sim.world.check_world`) and a :class:`World3D` for schema 2 (checked
    by :func:`check_world3d`); ``check=False`` skips the check.

    Raises
    ------
    WorldError
        As :func:`~vsrc.sim.world.load_world`, naming the file, field and reason.
    """
    from vsrc.sim.world import check_world, load_world

    if isinstance(name_or_path, str) and name_or_path in world3d_names():
        res = _builtin_dir().joinpath(f"{name_or_path}.toml")
        w3 = World3D.from_toml(res.read_text(encoding="utf-8"), source=str(res))
        if check:
            check_world3d(w3)
        return w3
    if isinstance(name_or_path, str) and name_or_path in world_names():
        return load_world(name_or_path, check=check)
    if not isinstance(name_or_path, str | os.PathLike):
        raise WorldError(None, None, f"a world is a name or a path, got {_show(name_or_path)}")
    path = Path(name_or_path)
    if path.is_dir():
        raise WorldError(str(path), None, "is a directory, not a world file")
    if not path.is_file():
        if isinstance(name_or_path, str) and path.suffix != ".toml" and len(path.parts) == 1:
            names = ", ".join((*world_names(), *world3d_names()))
            reason = f"no built-in world {name_or_path!r} (built-in: {names}) and no such file"
        else:
            reason = "no such file"
        raise WorldError(str(path), None, reason)
    world = _from_text(_read(path), path)
    if check:
        if isinstance(world, World3D):
            check_world3d(world)
        else:
            check_world(world)
    return world


def load_world3d(name_or_path: str | os.PathLike, *, check: bool = True) -> World3D:
    """Load a 3D world: a built-in by name, or a world file; schema 1 is lifted.

    Parameters
    ----------
    name_or_path : str or path-like
        A built-in 3D name (:func:`world3d_names`), a built-in schema-1 name
        (``"hallway-1"``: lifted with :func:`lift_world`), or the path of a world
        file of schema 1 (lifted) or 2.
    check : bool
        Refuse a world that cannot be flown by the default robot radius (the
        default): :func:`check_world3d` for schema 2, the 2D
        :func:`~vsrc.sim.world.check_world` for schema 1.

    Returns
    -------
    World3D

    Raises
    ------
    WorldError
        If the name is not built in and no such file exists, the file cannot be read,
        is too large, is not TOML, breaks its schema, or cannot be flown; the message
        names file, field and reason.
    """
    world = load_any_world(name_or_path, check=check)
    return world if isinstance(world, World3D) else lift_world(world)


def save_world3d(world: World3D, path: str | os.PathLike) -> Path:
    """Write a schema-2 world file atomically; ``load_world3d(path)`` reads it back equal."""
    from vsrc.files import write_atomic

    path = Path(path)
    write_atomic(path, world.to_toml())
    return path


# --- feasibility -----------------------------------------------------------------------------

GRID_STEP: float = 0.05
"""Cell side [m] of :func:`check_world3d`'s reachability grid (larger for big worlds)."""

MAX_GRID_CELLS: int = 4_000_000
"""Most cells of the reachability grid; a larger world gets larger cells."""

_CHECK_CACHE: dict[tuple, tuple[str, str] | None] = {}
_CHECK_LOCK = threading.Lock()
_CHECK_CACHE_SIZE = 64


def _default_robot_radius() -> float:
    from vsrc.core.params import Params

    return float(Params().robot_radius)


def check_world3d(world: World3D, robot_radius: float | None = None) -> None:
    """Refuse a 3D world that a robot sphere of radius ``robot_radius`` cannot fly.

    1. The start and every target centre are at least ``R`` from every surface (not
       inside a box), at least ``R`` above the floor and below the ceiling.
    2. Every target centre is reachable from the start: a grid of cubic cells (side
       :data:`GRID_STEP`, 5 cm; larger when the world would need more than
       :data:`MAX_GRID_CELLS`) over the world; a cell is *free* when its centre is at
       least ``R + h·√3/2`` from every surface, so that the sphere's centre may be
       anywhere in it; the start joins the free cells next to it by a straight segment
       clear by ``R``, so does each target, and free cells join across their faces. A
       path found is a path the sphere can fly; a gap narrower than about
       ``2R + 2.8h`` (0.54 m at R = 0.2 m) may be missed and the world refused.

    Cached per world contents and radius.

    Raises
    ------
    WorldError
        Naming the world's source, the point (``start``, ``targets[i]``) and why.
    ValueError
        If ``robot_radius`` is not a finite number >= 0.
    """
    R = _default_robot_radius() if robot_radius is None else robot_radius
    if isinstance(R, bool) or not isinstance(R, numbers.Real):
        raise ValueError(f"robot_radius must be a number [m], got {R!r}")
    R = float(R)
    if not (math.isfinite(R) and 0 <= R <= MAX_COORDINATE):
        raise ValueError(f"robot_radius must be finite and in [0, {MAX_COORDINATE:g}] m, got {R!r}")
    key = (R, world.to_toml())
    with _CHECK_LOCK:
        cached = key in _CHECK_CACHE
        found = _CHECK_CACHE.get(key)
    if not cached:
        found = _infeasibility3d(world, R)
        with _CHECK_LOCK:
            if len(_CHECK_CACHE) >= _CHECK_CACHE_SIZE:
                _CHECK_CACHE.pop(next(iter(_CHECK_CACHE)))
            _CHECK_CACHE[key] = found
    if found is not None:
        raise WorldError(None if world.source is None else str(world.source), *found)


def _clear_of_planes(z: float, geo: Geometry3D, R: float) -> str | None:
    if geo.floor is not None and z - geo.floor < R:
        where = "below" if z < geo.floor else f"{z - geo.floor:.9g} m above"
        return f"is {where} the floor, closer than the robot radius {R:g} m"
    if geo.ceiling is not None and geo.ceiling - z < R:
        where = "above" if z > geo.ceiling else f"{geo.ceiling - z:.9g} m below"
        return f"is {where} the ceiling, closer than the robot radius {R:g} m"
    return None


def _infeasibility3d(world: World3D, R: float) -> tuple[str, str] | None:
    geo = world.geometry
    points = [("start", world.start)] + [
        (f"targets[{i}]", t.center) for i, t in enumerate(world.targets)
    ]
    solid = np.array([not lab.startswith(("floor", "ceiling")) for lab in geo.labels], dtype=bool)
    prims = np.ascontiguousarray(geo.prims[solid])
    labels = [lab for lab, keep in zip(geo.labels, solid, strict=True) if keep]
    for field_, p in points:
        why = _clear_of_planes(float(p[2]), geo, R)
        if why:
            return field_, why
        if len(prims):
            d, which = K.signed_distance(np.ascontiguousarray(p[None, :], dtype=float), prims)
            if d[0] < R:
                what = labels[int(which[0])]
                if d[0] < 0:
                    return field_, f"is inside {what}"
                near = "on" if d[0] == 0 else f"{d[0]:.9g} m from"
                return field_, f"is {near} {what}, closer than the robot radius {R:g} m"
    if not len(prims):
        return None  # nothing but a floor and a ceiling: all of the slab between is free
    return _unreachable(world, prims, R)


def _grid(world: World3D, prims: np.ndarray, R: float) -> tuple[np.ndarray, float, np.ndarray]:
    """(lo corner, cell side, shape) of the reachability grid."""
    finite = []
    for row in prims:
        cx, cy, cz, c, s, hx, hy, hz, _ = row.tolist()
        corners = []
        for sx in (-1, 1):
            for sy in (-1, 1):
                lx, ly = sx * hx, sy * hy
                if math.isfinite(lx) and math.isfinite(ly):
                    corners.append((cx + c * lx - s * ly, cy + s * lx + c * ly))
        for x, y in corners:
            for z in (cz - hz, cz + hz) if math.isfinite(hz) else ():
                finite.append((x, y, z))
            if not math.isfinite(hz):
                finite.append((x, y, float(world.start[2])))
    finite += [tuple(world.start)] + [tuple(t.center) for t in world.targets]
    pts = np.array(finite, dtype=float)
    pad = 1.0 + 2.0 * (R + GRID_STEP)  # room to fly around every finite solid
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    if world.floor is not None:
        lo[2] = max(lo[2], world.floor)
    if world.ceiling is not None:
        hi[2] = min(hi[2], world.ceiling)
    span = hi - lo
    h = GRID_STEP
    if float(np.prod(np.ceil(span / h))) > MAX_GRID_CELLS:
        h = float(np.cbrt(np.prod(span) / MAX_GRID_CELLS)) * 1.01
        while float(np.prod(np.ceil(span / h))) > MAX_GRID_CELLS:
            h *= 1.05
    shape = np.ceil(span / h).astype(np.int64)
    return lo, h, shape


def _unreachable(world: World3D, prims: np.ndarray, R: float) -> tuple[str, str] | None:
    geo = world.geometry
    lo, h, shape = _grid(world, prims, R)
    grow = R + h * math.sqrt(3) / 2
    nan = math.nan
    blocked = K.blocked_cells(
        prims,
        lo,
        h,
        shape,
        grow,
        nan if geo.floor is None else geo.floor,
        nan if geo.ceiling is None else geo.ceiling,
    )

    def near_cells(p: np.ndarray) -> np.ndarray:
        """Free cells within two of p's cell joined to p by a segment clear by R."""
        idx = np.floor((p - lo) / h).astype(np.int64)
        out = []
        for di in range(-2, 3):
            for dj in range(-2, 3):
                for dk in range(-2, 3):
                    c = idx + (di, dj, dk)
                    if np.any(c < 0) or np.any(c >= shape) or blocked[tuple(c)]:
                        continue
                    centre = lo + (c + 0.5) * h
                    if (
                        K.segment_clearance(prims, p, centre) >= R
                        and _clear_of_planes(float(centre[2]), geo, R) is None
                    ):
                        out.append(int(np.ravel_multi_index(tuple(c), tuple(shape))))
        return np.array(out, dtype=np.int64)

    reached = K.flood(blocked, near_cells(np.asarray(world.start, dtype=float)))
    flat = reached.reshape(-1)
    for i, t in enumerate(world.targets):
        cells = near_cells(np.asarray(t.center, dtype=float))
        if not (len(cells) and flat[cells].any()):
            return (
                f"targets[{i}]",
                f"is not reachable from the start by a sphere of radius "
                f"{R:g} m (no free path on a {h:.3g} m grid: a gap must be wider than about "
                f"{2 * R + 2.8 * h:.2g} m to be found)",
            )
    return None


# --- what the sensors and the laws see ---------------------------------------------------------


def _geometry_of(world: World3D | Geometry3D) -> Geometry3D:
    if isinstance(world, World3D):
        return world.geometry
    if isinstance(world, Geometry3D):
        return world
    raise TypeError(f"expected a World3D or its Geometry3D, got {type(world).__name__}")


def _vec3(value: Any, name: str) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise ValueError(f"{name} must be 3 finite numbers [m], got {value!r}")
    return a


def raycast(
    world: World3D | Geometry3D, origin, directions, max_range: float = math.inf
) -> tuple[np.ndarray, np.ndarray]:
    """Cast rays from ``origin`` against every surface (compiled, :func:`._raycast.cast`).

    Parameters
    ----------
    world : World3D or Geometry3D
    origin : array_like, shape (3,)
        The rays' origin [m].
    directions : array_like, shape (N, 3)
        Directions, normalised here (each must be non-zero and finite).
    max_range : float
        Surfaces farther than this [m] are not seen, > 0.

    Returns
    -------
    ranges : ndarray, shape (N,)
        Distance [m] along each ray to the first surface, ``inf`` when none is within
        ``max_range``.
    points : ndarray, shape (N, 3)
        The hit points [m], ``nan`` where there is none.
    """
    geo = _geometry_of(world)
    o = _vec3(origin, "origin")
    d = np.asarray(directions, dtype=np.float64)
    if d.ndim != 2 or d.shape[1] != 3:
        raise ValueError(f"directions must have shape (N, 3), got {d.shape}")
    norm = np.linalg.norm(d, axis=1)
    if not (np.isfinite(norm).all() and (norm > 0).all()):
        raise ValueError("directions must be finite and non-zero")
    if not (isinstance(max_range, numbers.Real) and max_range > 0):
        raise ValueError(f"max_range must be > 0 [m], got {max_range!r}")
    d = np.ascontiguousarray(d / norm[:, None])
    ranges, _ = K.cast(o, d, geo.prims, float(max_range))
    with np.errstate(invalid="ignore"):
        points = o + ranges[:, None] * d
    points[~np.isfinite(ranges)] = np.nan
    return ranges, points


def distance3(world: World3D | Geometry3D, points) -> np.ndarray:
    """Each point's distance [m] to the nearest surface, negative inside a box or
    below the floor / above the ceiling (the 3D clearance, before the robot radius)."""
    geo = _geometry_of(world)
    q = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    if not np.isfinite(q).all():
        raise ValueError("points must be finite")
    d, _ = K.signed_distance(q, geo.prims)
    if geo.floor is not None:
        d = np.minimum(d, q[:, 2] - geo.floor)
    if geo.ceiling is not None:
        d = np.minimum(d, geo.ceiling - q[:, 2])
    return d


def law_reach(params: Any = None, speed: float = 0.0) -> float:
    """How far [m] from the robot a point can change the law's command this tick.

    A point beyond has zero risk ``C``, ``C_x`` and ``C_y`` for a robot moving at
    ``speed``: with spine length ``L = |V|²/(2·a_max) + |V|·latency``, region radius
    ``R`` and field width ``d = d_c + s_d·|V|``, a point with ``C_x > 0`` has
    ``|w·x̂| < d``, and the part of ``w`` orthogonal to ``x̂`` joins two points of the
    capsule's projection on that plane, at most ``L + 2R`` apart; so ``d_o <
    sqrt(d² + (L + 2R)²)``, and the point is within ``L + R + sqrt(d² + (L + 2R)²)``
    of ``p`` (likewise ``C_y``; ``C > 0`` needs ``d_o < d``). docs/worlds3d.md.

    Parameters
    ----------
    params : vsrc.Params, optional
        The law's parameters (default ``Params()``).
    speed : float
        ``|V|`` [m/s], >= 0.
    """
    from vsrc.core.params import Params

    p = Params() if params is None else params
    v = float(speed)
    if not (math.isfinite(v) and v >= 0):
        raise ValueError(f"speed must be finite and >= 0 [m/s], got {speed!r}")
    L = v * v / (2.0 * p.a_max) + v * p.latency
    R = p.robot_radius + p.margin
    d = p.d_c + p.s_d * v
    reach = L + R + math.hypot(d, L + 2.0 * R)
    return reach * (1.0 + 1e-9) + 1e-9


def obstacle_points3(
    world: World3D | Geometry3D,
    position,
    velocity=None,
    *,
    params: Any = None,
    reach: float | None = None,
    spacing: float = DEFAULT_SPACING3,
    closest: bool = True,
) -> np.ndarray:
    """The perfect-map sensor in 3D: the (N, 3) obstacle points the law needs at ``position``.

    Two kinds of point, every one on a surface (docs/worlds3d.md, "The map in 3D"):

    1. *Exact* (``closest``): for every primitive within ``reach``, its surface point
       closest to the robot's centre ``p`` and, when ``velocity`` is given and not zero,
       its surface point closest to the law's spine ``p → p + b·V/|V|`` (``b`` from
       ``params``, as the law computes it). The risk ``C_r`` of the true surfaces is
       the risk of the point nearest the spine, so with these R1's command is the one
       the continuous surfaces give, the riskiest point and R2/R3's frame are exact,
       and the robot's clearance is measured, not sampled.
    2. *Lattice*: every face's lattice points within ``reach`` (steps ``<= spacing``,
       edges and the frames of openings included, fixed in the world so that they do
       not move with the robot), for R2/R3's directional sets: every surface point
       within ``reach`` is within ``spacing/√2`` of one of them.

    Parameters
    ----------
    world : World3D or Geometry3D
    position : array_like, shape (3,)
        The robot's centre [m].
    velocity : array_like, shape (3,), optional
        Its velocity [m/s] (for the spine's closest points and the default reach).
    params : vsrc.Params, optional
        The law's parameters (default ``Params()``).
    reach : float, optional
        Radius [m] around ``position`` of the points returned; default
        :func:`law_reach` for ``|velocity|``, beyond which no point changes the command.
    spacing : float
        Largest lattice step [m], > 0.
    closest : bool
        Include the exact points (1); False: the lattice alone.

    Returns
    -------
    ndarray, shape (N, 3)
        The exact points first (primitive order), then the lattice, face by face.
    """
    from vsrc.core.params import Params

    geo = _geometry_of(world)
    p = _vec3(position, "position")
    v = np.zeros(3) if velocity is None else _vec3(velocity, "velocity")
    pr = Params() if params is None else params
    speed = float(np.linalg.norm(v))
    r = law_reach(pr, speed) if reach is None else reach
    if isinstance(r, bool) or not isinstance(r, numbers.Real) or not (math.isfinite(r) and r > 0):
        raise ValueError(f"reach must be a finite number > 0 [m], got {reach!r}")
    if (
        isinstance(spacing, bool)
        or not isinstance(spacing, numbers.Real)
        or not (math.isfinite(spacing) and spacing > 0)
    ):
        raise ValueError(f"spacing must be a finite number > 0 [m], got {spacing!r}")
    r, s = float(r), float(spacing)
    parts = []
    if closest and len(geo.prims):
        near, _ = K.closest_points(geo.prims, p, p)
        keep = np.linalg.norm(near - p, axis=1) <= r
        parts.append(near[keep])
        if speed > 0:
            b = speed * speed / (2.0 * pr.a_max) + speed * pr.latency
            e = p + b * v / speed
            spine, _ = K.closest_points(geo.prims, p, e)
            keep = (np.linalg.norm(spine - p, axis=1) <= r) & np.any(spine != near, axis=1)
            parts.append(spine[keep])
    parts.append(K.sample(geo.prims, p, r, s))
    return np.ascontiguousarray(np.vstack(parts))
