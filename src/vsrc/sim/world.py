"""Worlds: walls, start, targets, exit and route, stored as TOML files (docs/method.md §7).

The schema (version 1), every length in metres in the world frame (x right, y up)::

    schema_version = 1                      # required, the integer 1
    name = "hallway-1"                      # required, a non-empty string
    description = "free text"               # required, a string (may be empty)
    start = [1.0, 6.0]                      # required, the robot start position [m]
    walls = [ [[0, 0], [30, 0], [30, 12], [0, 12], [0, 0]], [[x, y], ...] ]
                                            # required, polylines of >= 2 points [m];
                                            # close a loop by repeating its first point
    exit = [[x1, y1], [x2, y2]]             # required, the segment across the hallway
                                            # mouth, two distinct points [m]
    route = [[x, y], ...]                   # optional, >= 2 points: a nominal path
                                            # through the targets [m]

    [[targets]]                             # required, >= 1, in the order to visit
    center = [x, y]                         # required [m]
    radius = 0.2                            # optional, > 0, default 0.2 [m]

Numbers may be written as integers or floats and must be finite (``nan`` and
``inf``, which TOML allows, are refused). Any other key, at the top level or in a
target, is an error. Errors are :class:`WorldError`, whose message names the file,
the field (0-based indices: ``walls[1][3]``, ``targets[2].radius``) and the reason.

Bounds (generous for a room, a building or a campus, and small enough that every
world loads, samples and flies in bounded time and memory)::

    every coordinate (start, walls, exit, route, target centres)   within ±10 000 m
    target radius                                                   0 < r <= 10 000 m
    walls                                                           <= 1 000 polylines
    wall vertices, all walls together                               <= 100 000
    total wall length, all segments together                        <= 20 000 m
    route vertices                                                  <= 100 000
    targets                                                         <= 1 000
    world file                                                      <= 4 MiB

The wall-length bound keeps the perfect-map sensor's 1 cm sampling
(:func:`vsrc.sim.sensors.sample_walls`) at <= 2·10⁶ points (+ one per segment),
about 32 MiB; the built-in worlds have about 120 m of wall.

A world that is well formed can still be impossible to fly. :func:`check_world`
refuses it with the reason (it needs shapely); :func:`load_world` runs it for the
default robot radius 0.2 m (``vsrc.Params().robot_radius``):

* the start and every target centre must be at least the robot radius ``R`` from
  every wall segment (else the robot starts in, or must enter, a wall);
* every target must be reachable from the start by the robot's disk: in the plane
  minus the walls grown by ``R`` (the configuration space's free region), the start
  and a point of each target disk lie in the same connected part. A wall is a line:
  a closed loop encloses its inside only because the grown line has no gap, and a
  gap narrower than ``2R`` is closed.

The built-in worlds ``hallway-1`` … ``hallway-4`` ship with the package; see
:func:`world_names`. In them ``walls[0]`` is the outer boundary, ``walls[1]`` and
``walls[2]`` the hallway's left and right walls (as seen travelling from the start
towards the exit), and ``exit`` runs from the left wall's end to the right wall's,
so that ``geometry.signed_side(p, *world.exit) > 0`` beyond the mouth.

Examples
--------
>>> world = load_world("hallway-1")
>>> world.name, len(world.targets), world.targets[0].radius
('hallway-1', 4, 0.2)
>>> World.from_toml(world.to_toml()) == world
True
"""

from __future__ import annotations

import math
import numbers
import os
import tempfile
import threading
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "DEFAULT_TARGET_RADIUS",
    "MAX_COORDINATE",
    "MAX_FILE_BYTES",
    "MAX_ROUTE_POINTS",
    "MAX_TARGETS",
    "MAX_WALLS",
    "MAX_WALL_LENGTH",
    "MAX_WALL_POINTS",
    "SCHEMA_VERSION",
    "Target",
    "World",
    "WorldError",
    "check_world",
    "load_world",
    "save_world",
    "world_names",
]

SCHEMA_VERSION: int = 1
"""The world-file schema version this module reads and writes."""

DEFAULT_TARGET_RADIUS: float = 0.2
"""Target radius [m] when a target gives none (docs/method.md §7)."""

MAX_COORDINATE: float = 10_000.0
"""Largest absolute value [m] of any coordinate, and largest target radius."""

MAX_WALL_LENGTH: float = 20_000.0
"""Largest total length [m] of all wall segments: <= 2·10⁶ samples at 1 cm."""

MAX_WALLS: int = 1_000
"""Largest number of wall polylines."""

MAX_WALL_POINTS: int = 100_000
"""Largest number of wall vertices, all polylines together."""

MAX_ROUTE_POINTS: int = 100_000
"""Largest number of route vertices."""

MAX_TARGETS: int = 1_000
"""Largest number of targets."""

MAX_FILE_BYTES: int = 4 * 1024 * 1024
"""Largest world file [bytes] :func:`load_world` reads (the built-in ones are ~2 KiB)."""

_TOP_KEYS = ("schema_version", "name", "description", "start", "walls", "exit", "route", "targets")
_REQUIRED_TOP_KEYS = ("schema_version", "name", "description", "start", "walls", "exit", "targets")
_TARGET_KEYS = ("center", "radius")


class WorldError(ValueError):
    """A world file or World value breaks the schema.

    Parameters
    ----------
    source : str or None
        The file (or other origin) of the world; None when built in memory.
    field : str or None
        The offending field, e.g. ``"walls[1][3]"``; None for the whole file.
    reason : str
        What is wrong, with the value where it helps.
    """

    def __init__(self, source: str | None, field: str | None, reason: str) -> None:
        self.source = source
        self.field = field
        self.reason = reason
        where = source if source is not None else "<world>"
        super().__init__(f"{where}: {field}: {reason}" if field else f"{where}: {reason}")

    def __reduce__(self):
        # The default (``cls(*self.args)``) would pass the message alone to __init__;
        # rebuild from the three parts so the error crosses process pools intact.
        return (type(self), (self.source, self.field, self.reason))


class _FieldError(Exception):
    """Internal: a field breaks a rule; turned into a WorldError with the source."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(field, reason)
        self.field = field
        self.reason = reason


# --- value checks: each names the field it checks -----------------------------------------


def _show(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut short so that a message stays one readable line."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        return f"an integer of about {int(value.bit_length() * 0.30103)} digits"
    try:
        text = repr(value)
    except (ValueError, RecursionError):  # huge ints, deeply nested lists
        text = f"<{type(value).__name__}>"
    text = " ".join(text.split())  # one line
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _key(key: Any) -> str:
    """A table key as a field name: itself when it is a plain one-line name, else its
    :func:`_show` (a key may be any string, a newline included)."""
    if isinstance(key, str) and key and key.isprintable() and key.strip() == key:
        return key if len(key) <= 60 else _show(key)
    return _show(key)


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _number(value: Any, field: str) -> float:
    if not _is_number(value):
        raise _FieldError(field, f"must be a number, got {_show(value)}")
    try:
        x = float(value)
    except (OverflowError, ValueError, TypeError):  # an int beyond the float range
        raise _FieldError(field, f"is too large for a float, got {_show(value)}") from None
    if not math.isfinite(x):
        raise _FieldError(field, f"must be finite, got {_show(value)}")
    return x


def _coordinate(value: Any, field: str) -> float:
    x = _number(value, field)
    if abs(x) > MAX_COORDINATE:
        raise _FieldError(field, f"must be within ±{MAX_COORDINATE:g} m, got {_show(value)}")
    return x


def _point(value: Any, field: str) -> np.ndarray:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise _FieldError(field, f"must be a point [x, y] of 2 numbers [m], got {_show(value)}")
    return np.array([_coordinate(value[0], f"{field}[0]"), _coordinate(value[1], f"{field}[1]")])


def _points(value: Any, field: str, min_points: int, max_points: int | None = None) -> np.ndarray:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple):
        raise _FieldError(field, f"must be a list of points [[x, y], ...] [m], got {_show(value)}")
    if len(value) < min_points:
        raise _FieldError(field, f"must have at least {min_points} points, got {len(value)}")
    if max_points is not None and len(value) > max_points:
        raise _FieldError(field, f"must have at most {max_points} points, got {len(value)}")
    return np.array([_point(v, f"{field}[{i}]") for i, v in enumerate(value)]).reshape(-1, 2)


def _text(value: Any, field: str, *, nonempty: bool) -> str:
    if not isinstance(value, str):
        raise _FieldError(field, f"must be a string, got {_show(value)}")
    if nonempty and not value.strip():
        raise _FieldError(field, "must not be empty")
    return value


def _wall_length(walls: tuple[np.ndarray, ...]) -> float:
    """Total length [m] of every segment of every polyline."""
    return float(sum(np.hypot(*np.diff(w, axis=0).T).sum() for w in walls))


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


# --- the data --------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Target:
    """A disk the operator must reach and confirm with the button (docs/method.md §8).

    Parameters
    ----------
    center : array_like, shape (2,)
        Centre [m]; stored as a read-only float array.
    radius : float
        Radius [m], ``> 0``; a press counts when the robot centre is within it.

    Raises
    ------
    WorldError
        If ``center`` is not a finite point or ``radius`` is not a finite number > 0.
    """

    center: np.ndarray
    radius: float = DEFAULT_TARGET_RADIUS

    def __post_init__(self) -> None:
        try:
            center = _point(self.center, "center")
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
        if not isinstance(other, Target):
            return NotImplemented
        return bool(np.array_equal(self.center, other.center)) and self.radius == other.radius

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Target(center={self.center.tolist()}, radius={self.radius})"


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class World:
    """A 2D world: walls, a start position, targets in order, the exit and a route.

    Construct one from a file with :func:`load_world`, or directly; the fields are
    validated and converted to read-only float arrays either way.

    Parameters
    ----------
    name : str
        Short non-empty name, e.g. ``"hallway-1"``.
    description : str
        Free text.
    start : array_like, shape (2,)
        Robot start position [m].
    walls : sequence of array_like, each shape (K, 2) with K ≥ 2
        Wall polylines [m]; stored as a tuple of arrays. May be empty.
    exit : array_like, shape (2, 2)
        The segment across the hallway mouth [m], two distinct points.
    targets : sequence of Target
        At least one target, in the order they are to be reached.
    route : array_like, shape (M, 2) with M ≥ 2, or None
        A nominal path through the targets [m], for synthetic pilots.
    source : path-like or None
        The file the world came from, used in error messages; stored as a
        ``Path``. Not part of equality: a world equals its saved-and-reloaded copy.

    Raises
    ------
    WorldError
        If a field breaks the schema or a bound (``MAX_*``, module docstring); the
        message names source, field and reason. Whether the world can be flown is
        not checked here (see :func:`check_world`).
    """

    name: str
    description: str
    start: np.ndarray
    walls: tuple[np.ndarray, ...]
    exit: np.ndarray
    targets: tuple[Target, ...]
    route: np.ndarray | None = None
    source: Path | None = None

    def __post_init__(self) -> None:
        path = None if self.source is None else Path(self.source)
        object.__setattr__(self, "source", path)
        source = None if path is None else str(path)
        try:
            name = _text(self.name, "name", nonempty=True)
            description = _text(self.description, "description", nonempty=False)
            start = _point(self.start, "start")
            raw_walls = list(self.walls) if isinstance(self.walls, np.ndarray) else self.walls
            if not isinstance(raw_walls, list | tuple):
                raise _FieldError("walls", f"must be a list of polylines, got {_show(self.walls)}")
            if len(raw_walls) > MAX_WALLS:
                raise _FieldError(
                    "walls", f"must have at most {MAX_WALLS} polylines, got {len(raw_walls)}"
                )
            n_vertices = sum(len(w) for w in raw_walls if isinstance(w, list | tuple | np.ndarray))
            if n_vertices > MAX_WALL_POINTS:
                raise _FieldError(
                    "walls",
                    f"must have at most {MAX_WALL_POINTS} vertices in all, got {n_vertices}",
                )
            walls = tuple(
                _frozen(_points(w, f"walls[{i}]", min_points=2)) for i, w in enumerate(raw_walls)
            )
            length = _wall_length(walls)
            if length > MAX_WALL_LENGTH:
                raise _FieldError(
                    "walls",
                    f"total length {length:.6g} m exceeds {MAX_WALL_LENGTH:g} m (the perfect-map "
                    f"sensor would sample {length / 0.01:.3g} points at 1 cm)",
                )
            exit_ = _points(self.exit, "exit", min_points=2)
            if exit_.shape[0] != 2:
                raise _FieldError("exit", f"must be exactly 2 points, got {exit_.shape[0]}")
            if np.array_equal(exit_[0], exit_[1]):
                raise _FieldError("exit", f"has zero length: both ends are {exit_[0].tolist()}")
            if not isinstance(self.targets, list | tuple):
                raise _FieldError(
                    "targets", f"must be a list of targets, got {_show(self.targets)}"
                )
            if len(self.targets) == 0:
                raise _FieldError("targets", "must list at least one target, got none")
            if len(self.targets) > MAX_TARGETS:
                raise _FieldError(
                    "targets", f"must list at most {MAX_TARGETS} targets, got {len(self.targets)}"
                )
            for i, t in enumerate(self.targets):
                if not isinstance(t, Target):
                    raise _FieldError(f"targets[{i}]", f"must be a Target, got {_show(t)}")
            route = (
                None
                if self.route is None
                else _points(self.route, "route", min_points=2, max_points=MAX_ROUTE_POINTS)
            )
        except _FieldError as e:
            raise WorldError(source, e.field, e.reason) from None
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "description", description)
        object.__setattr__(self, "start", _frozen(start))
        object.__setattr__(self, "walls", walls)
        object.__setattr__(self, "exit", _frozen(exit_))
        object.__setattr__(self, "targets", tuple(self.targets))
        object.__setattr__(self, "route", None if route is None else _frozen(route))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, World):
            return NotImplemented
        same_route = (self.route is None and other.route is None) or (
            self.route is not None
            and other.route is not None
            and bool(np.array_equal(self.route, other.route))
        )
        return (
            self.name == other.name
            and self.description == other.description
            and bool(np.array_equal(self.start, other.start))
            and len(self.walls) == len(other.walls)
            and all(np.array_equal(a, b) for a, b in zip(self.walls, other.walls, strict=True))
            and bool(np.array_equal(self.exit, other.exit))
            and self.targets == other.targets
            and same_route
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        n_segments = sum(len(w) - 1 for w in self.walls)
        return (
            f"World(name={self.name!r}, {len(self.walls)} walls / {n_segments} segments, "
            f"{len(self.targets)} targets, route={'yes' if self.route is not None else 'no'})"
        )

    # --- conversion ---------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str | os.PathLike | None = None) -> World:
        """Build a world from the parsed contents of a world file.

        Parameters
        ----------
        data : dict
            The TOML document as a dict (see the module docstring for the schema).
        source : str or path-like, optional
            Where the data came from, for error messages.

        Raises
        ------
        WorldError
            On any breach of the schema; the message names source, field and reason.
        """
        src = None if source is None else str(source)
        if not isinstance(data, dict):
            raise WorldError(src, None, f"a world must be a table of keys, got {_show(data)}")
        unknown = [k for k in data if k not in _TOP_KEYS]
        if unknown:
            raise WorldError(
                src, _key(unknown[0]), f"unknown key; allowed keys are {', '.join(_TOP_KEYS)}"
            )
        for key in _REQUIRED_TOP_KEYS:
            if key not in data:
                raise WorldError(src, key, "missing required key")
        version = data["schema_version"]
        if not isinstance(version, int) or isinstance(version, bool) or version != SCHEMA_VERSION:
            raise WorldError(
                src,
                "schema_version",
                f"unsupported schema version {_show(version)}; "
                f"this vsrc reads version {SCHEMA_VERSION}",
            )
        raw_targets = data["targets"]
        if not isinstance(raw_targets, list):
            raise WorldError(
                src, "targets", f"must be an array of tables [[targets]], got {_show(raw_targets)}"
            )
        if len(raw_targets) > MAX_TARGETS:
            raise WorldError(
                src, "targets", f"must list at most {MAX_TARGETS} targets, got {len(raw_targets)}"
            )
        targets = []
        for i, t in enumerate(raw_targets):
            field = f"targets[{i}]"
            if not isinstance(t, dict):
                raise WorldError(src, field, f"must be a table with a center, got {_show(t)}")
            unknown = [k for k in t if k not in _TARGET_KEYS]
            if unknown:
                raise WorldError(
                    src,
                    f"{field}.{_key(unknown[0])}",
                    f"unknown key; allowed keys are {', '.join(_TARGET_KEYS)}",
                )
            if "center" not in t:
                raise WorldError(src, f"{field}.center", "missing required key")
            try:
                targets.append(Target(t["center"], t.get("radius", DEFAULT_TARGET_RADIUS)))
            except WorldError as e:
                raise WorldError(src, f"{field}.{e.field}", e.reason) from None
        return cls(
            name=data["name"],
            description=data["description"],
            start=data["start"],
            walls=data["walls"],
            exit=data["exit"],
            targets=tuple(targets),
            route=data.get("route"),
            source=src,
        )

    @classmethod
    def from_toml(cls, text: str, *, source: str | os.PathLike | None = None) -> World:
        """Build a world from the text of a world file.

        Raises
        ------
        WorldError
            On a TOML syntax error (the message gives line and column) or any
            breach of the schema.
        """
        src = None if source is None else str(source)
        if not isinstance(text, str):
            raise WorldError(src, None, f"a world file's text must be a str, got {_show(text)}")
        if len(text) > MAX_FILE_BYTES:
            raise WorldError(
                src, None, f"too large: {len(text)} characters, the limit is {MAX_FILE_BYTES}"
            )
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise WorldError(src, None, f"invalid TOML: {e}") from None
        except RecursionError:
            raise WorldError(
                src, None, "invalid TOML: arrays or tables nested too deeply"
            ) from None
        except ValueError as e:  # e.g. an integer of more than 4300 digits
            raise WorldError(src, None, f"invalid TOML: {' '.join(str(e).split())}") from None
        return cls.from_dict(data, source=src)

    def to_dict(self) -> dict[str, Any]:
        """Return the world as plain Python data, in the schema's layout."""
        data: dict[str, Any] = {
            "schema_version": SCHEMA_VERSION,
            "name": self.name,
            "description": self.description,
            "start": self.start.tolist(),
            "walls": [w.tolist() for w in self.walls],
            "exit": self.exit.tolist(),
        }
        if self.route is not None:
            data["route"] = self.route.tolist()
        data["targets"] = [{"center": t.center.tolist(), "radius": t.radius} for t in self.targets]
        return data

    def to_toml(self) -> str:
        """Return the world as the text of a world file; ``from_toml`` reads it back equal."""
        lines = [
            f"schema_version = {SCHEMA_VERSION}",
            f"name = {_toml_string(self.name)}",
            f"description = {_toml_string(self.description)}",
            f"start = {_toml_point(self.start)}",
            f"exit = {_toml_points(self.exit)}",
            "walls = [",
            *(f"    {_toml_points(w)}," for w in self.walls),
            "]",
        ]
        if self.route is not None:
            lines.append(f"route = {_toml_points(self.route)}")
        for t in self.targets:
            lines += ["", "[[targets]]", f"center = {_toml_point(t.center)}"]
            lines.append(f"radius = {_toml_float(t.radius)}")
        return "\n".join(lines) + "\n"


# --- TOML writing (tomllib reads only) -------------------------------------------------------

_TOML_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f"}
_TOML_ESCAPES["\r"] = "\\r"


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
    return repr(float(x))  # shortest text that reads back to the same float


def _toml_point(p: np.ndarray) -> str:
    return f"[{_toml_float(p[0])}, {_toml_float(p[1])}]"


def _toml_points(points: np.ndarray) -> str:
    return "[" + ", ".join(_toml_point(p) for p in points) + "]"


# --- files -------------------------------------------------------------------------------------


def _builtin_dir() -> Any:
    return resources.files("vsrc.sim").joinpath("worlds")


def world_names() -> tuple[str, ...]:
    """Return the names of the built-in worlds, sorted.

    Examples
    --------
    >>> world_names()
    ('hallway-1', 'hallway-2', 'hallway-3', 'hallway-4')
    """
    return tuple(
        sorted(
            p.name[: -len(".toml")] for p in _builtin_dir().iterdir() if p.name.endswith(".toml")
        )
    )


def load_world(name_or_path: str | os.PathLike, *, check: bool = True) -> World:
    """Load a built-in world by name, or a world file by path.

    Parameters
    ----------
    name_or_path : str or path-like
        A built-in name from :func:`world_names` (e.g. ``"hallway-2"``), or the
        path of a ``.toml`` world file.
    check : bool
        Run :func:`check_world` for the default robot radius (the default). Pass
        False to read a well-formed but impossible world, e.g. to draw it.

    Returns
    -------
    World
        The validated world; ``source`` holds the file it was read from.

    Raises
    ------
    WorldError
        If the name is neither built in nor an existing file, the file is a
        directory, cannot be read, is larger than :data:`MAX_FILE_BYTES`, is not
        valid TOML (the message gives the line), breaks the schema, or is
        impossible to fly for the default robot radius (:func:`check_world`).
    """
    if isinstance(name_or_path, str) and name_or_path in world_names():
        res = _builtin_dir().joinpath(f"{name_or_path}.toml")
        world = World.from_toml(res.read_text(encoding="utf-8"), source=str(res))
        if check:
            check_world(world)
        return world
    if not isinstance(name_or_path, str | os.PathLike):
        raise WorldError(None, None, f"a world is a name or a path, got {_show(name_or_path)}")
    path = Path(name_or_path)
    if path.is_dir():
        raise WorldError(str(path), None, "is a directory, not a world file")
    if not path.is_file():
        if isinstance(name_or_path, str) and path.suffix != ".toml" and len(path.parts) == 1:
            reason = (
                f"no built-in world {name_or_path!r} (built-in: {', '.join(world_names())}) "
                "and no such file"
            )
        else:
            reason = "no such file"
        raise WorldError(str(path), None, reason)
    try:
        with path.open("rb") as f:  # read one byte past the limit, never more
            raw = f.read(MAX_FILE_BYTES + 1)
        if len(raw) > MAX_FILE_BYTES:
            raise WorldError(
                str(path), None, f"too large: over {MAX_FILE_BYTES} bytes (a world file is text)"
            )
        text = raw.decode("utf-8")
    except OSError as e:
        raise WorldError(str(path), None, f"cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise WorldError(str(path), None, f"not UTF-8 text: {e}") from None
    world = World.from_toml(text, source=path)
    if check:
        check_world(world)
    return world


def save_world(world: World, path: str | os.PathLike) -> Path:
    """Write a world file atomically (temporary file, then rename over ``path``).

    Parameters
    ----------
    world : World
        The world to write.
    path : str or path-like
        Destination file; its directory must exist. An existing file is replaced
        whole or not at all.

    Returns
    -------
    Path
        ``path``; ``load_world(path)`` returns a world equal to ``world``.
    """
    path = Path(path)
    text = world.to_toml()
    mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, mode)  # mkstemp makes 0o600; keep the usual mode of a data file
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


# --- feasibility: can the robot's disk fly this world at all? ---------------------------------

_CHECK_CACHE: dict[tuple, tuple[str, str] | None] = {}
_CHECK_LOCK = threading.Lock()
_CHECK_CACHE_SIZE = 256  # worlds × radii remembered; a study uses a handful
_QUAD_SEGS = 16  # buffer arcs as 64-gons: the grown walls are at most 0.25 mm thin at R = 0.2 m
_MIN_BUFFER = 1e-6  # [m]: a robot of radius 0 still cannot cross a wall (a line)


def _default_robot_radius() -> float:
    from vsrc.core.params import Params

    return float(Params().robot_radius)


def check_world(world: World, robot_radius: float | None = None) -> None:
    """Refuse a world that a robot disk of radius ``robot_radius`` cannot fly.

    Two rules, checked in this order (see the module docstring):

    1. the start and every target centre are at least ``robot_radius`` from every
       wall segment;
    2. every target is reachable from the start: in the free region of the
       configuration space (a bounding box 1 m + 2R larger than the world on every
       side, minus the union of the walls grown by ``R``), the part holding the start
       meets the target's disk.

    Walls are grown with shapely 2 (``buffer``, 16 segments per quarter circle): the
    grown walls are polygons inscribed in the true ones, thinner by at most
    ``R·(1 − cos(π/64))`` (0.24 mm at R = 0.2 m), so a gap passes if it is wider than
    ``2R`` less about half a millimetre.

    The result is cached per world contents and radius (the source file is not part
    of the key), so calling it again, e.g. for another ``robot_radius`` or for every
    trial of a study, costs a dictionary look-up (~25 µs). Uncached, it takes about
    0.6 ms for a built-in world (15 segments, 4 targets) on this project's 2-core
    machine, plus ~25 ms once per process to import shapely.

    Parameters
    ----------
    world : World
        A validated world.
    robot_radius : float, optional
        The robot radius ``R`` [m], finite and >= 0; ``vsrc.Params().robot_radius``
        (0.2 m) when omitted. A radius of 0 grows the walls by 1 µm so that they
        still divide the plane.

    Raises
    ------
    WorldError
        Naming the world's source, the point (``start``, ``targets[i]``) and the reason:
        the wall (``walls[j]``) and the distance, or that the target cannot be
        reached.
    ValueError
        If ``robot_radius`` is not a finite number >= 0 or is larger than
        :data:`MAX_COORDINATE`.

    Examples
    --------
    >>> world = World("room", "", [0.5, 0.5], [[[0, 0], [4, 0], [4, 2], [0, 2], [0, 0]]],
    ...               [[3, 0], [3, 2]], [Target([3.5, 1.5])])
    >>> check_world(world)  # the default radius 0.2 m: fine
    >>> check_world(world, robot_radius=0.6)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    vsrc.sim.world.WorldError: <world>: start: is 0.5 m from walls[0], closer than the robot ...
    """
    R = _default_robot_radius() if robot_radius is None else robot_radius
    if isinstance(R, bool) or not isinstance(R, numbers.Real):
        raise ValueError(f"robot_radius must be a number [m], got {R!r}")
    R = float(R)
    if not (math.isfinite(R) and 0 <= R <= MAX_COORDINATE):
        raise ValueError(f"robot_radius must be finite and in [0, {MAX_COORDINATE:g}] m, got {R!r}")
    key = (
        R,
        world.start.tobytes(),
        tuple(w.tobytes() for w in world.walls),
        tuple((t.center.tobytes(), t.radius) for t in world.targets),
    )
    with _CHECK_LOCK:
        cached = key in _CHECK_CACHE
        found = _CHECK_CACHE.get(key)
    if not cached:
        found = _infeasibility(world, R)
        with _CHECK_LOCK:
            if len(_CHECK_CACHE) >= _CHECK_CACHE_SIZE:
                _CHECK_CACHE.pop(next(iter(_CHECK_CACHE)))  # the oldest entry
            _CHECK_CACHE[key] = found
    if found is not None:
        source = None if world.source is None else str(world.source)
        raise WorldError(source, *found)


def _infeasibility(world: World, R: float) -> tuple[str, str] | None:
    """The first broken rule as (field, reason), or None when the world can be flown."""
    from vsrc.sim.geometry import distance_to_segments

    points = [("start", world.start)] + [
        (f"targets[{i}]", t.center) for i, t in enumerate(world.targets)
    ]
    if world.walls:
        centres = np.array([p for _, p in points])
        # distance (points, walls): each wall's segments at once
        d = np.column_stack(
            [distance_to_segments(centres, np.hstack([w[:-1], w[1:]])) for w in world.walls]
        )
        for k, (field, _) in enumerate(points):
            j = int(np.argmin(d[k]))
            if d[k, j] < R:
                what = "on" if d[k, j] == 0 else f"{d[k, j]:.9g} m from"
                return field, f"is {what} walls[{j}], closer than the robot radius {R:g} m"
    else:
        return None  # no walls: the whole plane is free

    import shapely

    grow = max(R, _MIN_BUFFER)
    lines = [
        shapely.points(w[0]) if np.all(w == w[0]) else shapely.linestrings(w) for w in world.walls
    ]
    blocked = shapely.union_all(shapely.buffer(lines, grow, quad_segs=_QUAD_SEGS))
    everything = np.vstack(
        [*world.walls, world.start[None]]
        + [np.vstack([t.center - t.radius, t.center + t.radius]) for t in world.targets]
    )
    pad = 2 * grow + 1.0
    lo, hi = everything.min(axis=0) - pad, everything.max(axis=0) + pad
    box = shapely.box(lo[0], lo[1], hi[0], hi[1])
    parts = shapely.get_parts(shapely.difference(box, blocked))
    if len(parts) == 0:  # cannot happen after rule 1 (the start is free); be safe
        return "start", f"has no free space around it for a disk of radius {R:g} m"
    start = shapely.points(world.start)
    at_start = shapely.intersects(parts, start)
    if not at_start.any():  # the start on the grown walls' edge, lost in rounding
        at_start = shapely.distance(parts, start) <= 1e-9 * max(1.0, float(np.abs(lo).max()))
    reach = shapely.union_all(parts[at_start])
    disks = shapely.buffer(
        shapely.points([t.center for t in world.targets]),
        [t.radius for t in world.targets],
        quad_segs=_QUAD_SEGS,
    )
    shells = shapely.polygons(shapely.get_exterior_ring(parts))  # each part with its holes filled
    for i, ok in enumerate(shapely.intersects(reach, disks)):
        if ok:
            continue
        there = parts[shapely.intersects(parts, disks[i])]
        if shapely.contains(shapely.union_all(shells[at_start]), shapely.union_all(there)):
            why = "walls enclose the target"
        elif shapely.contains(shapely.union_all(shapely.polygons(shapely.get_exterior_ring(there))),
                              reach):  # fmt: skip
            why = "walls enclose the start"
        else:
            why = "walls separate it from the start"
        return (
            f"targets[{i}]",
            f"is not reachable from the start by a disk of radius {R:g} m "
            f"({why}, with no gap wider than {2 * R:g} m)",
        )
    return None
