"""Worlds: walls, start, targets, exit and route, stored as TOML files (SPEC §7).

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

Numbers may be written as integers or floats and must be finite. Any other key, at
the top level or in a target, is an error. Errors are :class:`WorldError`, whose
message names the file, the field (0-based indices: ``walls[1][3]``,
``targets[2].radius``) and the reason.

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
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "DEFAULT_TARGET_RADIUS",
    "SCHEMA_VERSION",
    "Target",
    "World",
    "WorldError",
    "load_world",
    "save_world",
    "world_names",
]

SCHEMA_VERSION: int = 1
"""The world-file schema version this module reads and writes."""

DEFAULT_TARGET_RADIUS: float = 0.2
"""Target radius [m] when a target gives none (SPEC §7)."""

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


class _FieldError(Exception):
    """Internal: a field breaks a rule; turned into a WorldError with the source."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(field, reason)
        self.field = field
        self.reason = reason


# --- value checks: each names the field it checks -----------------------------------------


def _show(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut short so that a message stays one readable line."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _number(value: Any, field: str) -> float:
    if not _is_number(value):
        raise _FieldError(field, f"must be a number, got {_show(value)}")
    x = float(value)
    if not math.isfinite(x):
        raise _FieldError(field, f"must be finite, got {_show(value)}")
    return x


def _point(value: Any, field: str) -> np.ndarray:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise _FieldError(field, f"must be a point [x, y] of 2 numbers [m], got {_show(value)}")
    return np.array([_number(value[0], f"{field}[0]"), _number(value[1], f"{field}[1]")])


def _points(value: Any, field: str, min_points: int) -> np.ndarray:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple):
        raise _FieldError(field, f"must be a list of points [[x, y], ...] [m], got {_show(value)}")
    if len(value) < min_points:
        raise _FieldError(field, f"must have at least {min_points} points, got {len(value)}")
    return np.array([_point(v, f"{field}[{i}]") for i, v in enumerate(value)]).reshape(-1, 2)


def _text(value: Any, field: str, *, nonempty: bool) -> str:
    if not isinstance(value, str):
        raise _FieldError(field, f"must be a string, got {_show(value)}")
    if nonempty and not value.strip():
        raise _FieldError(field, "must not be empty")
    return value


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


# --- the data --------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Target:
    """A disk the operator must reach and confirm with the button (SPEC §8).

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
        If a field breaks the schema; the message names source, field and reason.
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
            walls = tuple(
                _frozen(_points(w, f"walls[{i}]", min_points=2)) for i, w in enumerate(raw_walls)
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
            for i, t in enumerate(self.targets):
                if not isinstance(t, Target):
                    raise _FieldError(f"targets[{i}]", f"must be a Target, got {_show(t)}")
            route = None if self.route is None else _points(self.route, "route", min_points=2)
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
                src, unknown[0], f"unknown key; allowed keys are {', '.join(_TOP_KEYS)}"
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
        targets = []
        for i, t in enumerate(raw_targets):
            field = f"targets[{i}]"
            if not isinstance(t, dict):
                raise WorldError(src, field, f"must be a table with a center, got {_show(t)}")
            unknown = [k for k in t if k not in _TARGET_KEYS]
            if unknown:
                raise WorldError(
                    src,
                    f"{field}.{unknown[0]}",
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
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise WorldError(src, None, f"invalid TOML: {e}") from None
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


def load_world(name_or_path: str | os.PathLike) -> World:
    """Load a built-in world by name, or a world file by path.

    Parameters
    ----------
    name_or_path : str or path-like
        A built-in name from :func:`world_names` (e.g. ``"hallway-2"``), or the
        path of a ``.toml`` world file.

    Returns
    -------
    World
        The validated world; ``source`` holds the file it was read from.

    Raises
    ------
    WorldError
        If the name is neither built in nor an existing file, the file cannot be
        read, is not valid TOML (the message gives the line) or breaks the schema.
    """
    if isinstance(name_or_path, str) and name_or_path in world_names():
        res = _builtin_dir().joinpath(f"{name_or_path}.toml")
        return World.from_toml(res.read_text(encoding="utf-8"), source=str(res))
    path = Path(name_or_path)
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
        text = path.read_bytes().decode("utf-8")
    except OSError as e:
        raise WorldError(str(path), None, f"cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise WorldError(str(path), None, f"not UTF-8 text: {e}") from None
    return World.from_toml(text, source=path)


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
