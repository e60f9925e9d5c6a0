"""What the 3D views draw, as plain numbers: the camera, the scene's triangles, the
critical region in space and the HUD's values (no pygame, no OpenGL here).

The first-person renderer (:mod:`vsrc.app.fpv`) uploads :func:`scene_mesh` and
:func:`sphere_mesh` once and draws them through :class:`Camera`'s matrices; the HUD
and the overhead plan (:mod:`vsrc.app.plan3d`) read :func:`hud_values` and
:func:`region3`. Everything here is testable without a window.

Conventions: the world frame is z up (docs/worlds3d.md); the robot's heading ``yaw``
[rad] is from +x counter-clockwise, its forward ``(cos ψ, sin ψ, 0)`` and its right
``(sin ψ, −cos ψ, 0)`` (:func:`vsrc.engine.flight3d.world_stick`). The camera sits at
the robot's centre, level, looking along the heading. Screen pixels have their origin
at the top left, x to the right and y down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vsrc.core.params import Params

__all__ = [
    "DEFAULT_FOV",
    "KIND",
    "Camera",
    "HudValues",
    "Region3",
    "exit_frame",
    "hud_values",
    "region3",
    "scene_bounds",
    "scene_mesh",
    "sphere_mesh",
]

DEFAULT_FOV: float = 90.0
"""The first-person camera's horizontal field of view [degrees]."""

KIND: dict[str, float] = {"wall": 0.0, "box": 1.0, "floor": 2.0, "ceiling": 3.0,
                          "target": 4.0, "exit": 5.0}  # fmt: skip
"""What a vertex belongs to (the shader's ``kind``): surfaces 0–3 are gridded and
tinted by the risk; targets and the exit are drawn as they are."""

SURFACE_COLORS: dict[str, tuple[float, float, float]] = {
    "wall": (0.86, 0.84, 0.79),
    "box": (0.42, 0.56, 0.74),
    "floor": (0.58, 0.60, 0.62),
    "ceiling": (0.80, 0.84, 0.90),
    "exit": (0.20, 0.80, 0.45),
}
"""Base colours (linear RGB, 0–1) of the surfaces."""

_BEYOND = 60.0  # how far an infinite surface is drawn beyond the world's extent [m]
_FLOATS = 10  # per vertex: position (3), normal (3), colour (3), kind (1)


# --- the camera ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Camera:
    """A level perspective camera at ``position`` looking along the heading ``yaw``.

    Parameters
    ----------
    position : array_like, shape (3,)
        The eye [m, world frame].
    yaw : float
        Heading [rad], from +x counter-clockwise.
    size : (int, int)
        The image's width and height [px].
    fov : float
        Horizontal field of view [degrees], in (0, 170).
    near, far : float
        Clip distances [m], ``0 < near < far``.

    Examples
    --------
    >>> cam = Camera((0.0, 0.0, 1.0), 0.0, (1280, 720))
    >>> cam.project([[2.0, 0.0, 1.0], [2.0, 2.0, 1.0]])[0].round(1).tolist()  # ahead; 45° left
    [[640.0, 360.0], [-0.0, 360.0]]
    """

    position: Any
    yaw: float
    size: tuple[int, int]
    fov: float = DEFAULT_FOV
    near: float = 0.02
    far: float = 400.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", np.asarray(self.position, dtype=np.float64))
        if not 0.0 < self.fov < 170.0:
            raise ValueError(f"fov must be in (0, 170) degrees, got {self.fov!r}")
        if not 0.0 < self.near < self.far:
            raise ValueError(f"need 0 < near < far [m], got near={self.near}, far={self.far}")

    @property
    def forward(self) -> np.ndarray:
        return np.array([math.cos(self.yaw), math.sin(self.yaw), 0.0])

    @property
    def right(self) -> np.ndarray:
        return np.array([math.sin(self.yaw), -math.cos(self.yaw), 0.0])

    @property
    def focal(self) -> float:
        """The focal length [px]: half the width over ``tan(fov/2)``."""
        return 0.5 * self.size[0] / math.tan(math.radians(self.fov) / 2.0)

    def view(self) -> np.ndarray:
        """The 4×4 world-to-eye matrix (OpenGL's: x right, y up, looking down −z)."""
        r, u, f = self.right, np.array([0.0, 0.0, 1.0]), self.forward
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = r, u, -f
        m[:3, 3] = -m[:3, :3] @ self.position
        return m

    def projection(self, flip_y: bool = False) -> np.ndarray:
        """The 4×4 perspective matrix (OpenGL clip space); ``flip_y`` puts the first row
        of the rendered image at the top (for reading it straight into a surface)."""
        w, h = self.size
        fx = 1.0 / math.tan(math.radians(self.fov) / 2.0)
        fy = fx * w / h
        n, f = self.near, self.far
        m = np.zeros((4, 4))
        m[0, 0], m[1, 1] = fx, -fy if flip_y else fy
        m[2, 2], m[2, 3] = (f + n) / (n - f), 2.0 * f * n / (n - f)
        m[3, 2] = -1.0
        return m

    def eye(self, points) -> np.ndarray:
        """Points (N, 3) in the camera's frame: (right, up, ahead) [m]."""
        d = np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.position
        return np.column_stack([d @ self.right, d[:, 2], d @ self.forward])

    def project(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) of world points (N, 3), and whether each is in front of the
        camera (beyond ``near``); a point behind has no meaningful pixel."""
        e = self.eye(points)
        ahead = e[:, 2] > self.near
        z = np.where(ahead, e[:, 2], 1.0)
        w, h = self.size
        px = np.column_stack([w / 2 + self.focal * e[:, 0] / z, h / 2 - self.focal * e[:, 1] / z])
        return px, ahead


# --- the scene -------------------------------------------------------------------------------


def scene_bounds(world) -> tuple[np.ndarray, np.ndarray]:
    """The box (lo, hi) [m] of a world's finite parts: the finite extents of its
    primitives, the start, the targets and the exit."""
    prims = world.geometry.prims
    pts = [np.asarray(world.start, dtype=float)[None], np.asarray(world.exit, dtype=float)]
    pts += [np.asarray(t.center, dtype=float)[None] for t in world.targets]
    for row in prims:
        corners = _corners(row, clamp=None)
        if corners is not None:
            pts.append(corners)
    allp = np.vstack(pts)
    allp = allp[np.isfinite(allp).all(axis=1)]
    return allp.min(axis=0), allp.max(axis=0)


def _corners(row, clamp) -> np.ndarray | None:
    """The 8 corners of a primitive, or None when a half-size is infinite and
    ``clamp`` is None (``clamp = (lo, hi)``: infinite sizes are cut to that box)."""
    cx, cy, cz, c, s, hx, hy, hz, _ = (float(v) for v in row)
    centre, half = np.array([cx, cy, cz]), np.array([hx, hy, hz])
    if not np.isfinite(half).all():
        if clamp is None:
            return None
        centre, half = _clamped(row, clamp)
    ax = _axes(c, s)
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    return centre + (signs * half) @ ax


def _axes(c: float, s: float) -> np.ndarray:
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def _clamped(row, clamp) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half-sizes of a primitive with its infinite sizes cut to ``clamp``:
    along each infinite local axis, centred on the clamp box's centre, as long as its
    diagonal plus :data:`_BEYOND`."""
    lo, hi = clamp
    mid = 0.5 * (np.asarray(lo) + np.asarray(hi))
    reach = 0.5 * float(np.linalg.norm(np.asarray(hi) - np.asarray(lo))) + _BEYOND
    cx, cy, cz, c, s, hx, hy, hz, _ = (float(v) for v in row)
    centre, half = np.array([cx, cy, cz]), np.array([hx, hy, hz])
    ax = _axes(c, s)
    for k in range(3):
        if math.isinf(half[k]):
            shift = float((mid - centre) @ ax[k])
            centre = centre + shift * ax[k]
            half[k] = reach
    return centre, half


def _box_triangles(centre, half, ax, color, kind: float, faces=None) -> list[np.ndarray]:
    """The triangles (as vertex rows) of a box's faces with a non-zero area, wound
    counter-clockwise seen from outside; ``faces`` picks some as ``(axis, sign)``."""
    out = []
    for k in range(3):
        for sign in (1.0, -1.0):
            if faces is not None and (k, sign) not in faces:
                continue
            i, j = [a for a in range(3) if a != k]
            if half[i] == 0.0 or half[j] == 0.0:
                continue  # a flat box's edge: no area
            n = sign * ax[k]
            u, v = half[i] * ax[i], half[j] * ax[j]
            if np.dot(np.cross(u, v), n) < 0:
                u, v = v, u
            c0 = centre + half[k] * n
            quad = [c0 - u - v, c0 + u - v, c0 + u + v, c0 - u + v]
            for tri in ((0, 1, 2), (0, 2, 3)):
                for t in tri:
                    out.append(np.array([*quad[t], *n, *color, kind]))
    return out


def scene_mesh(world) -> np.ndarray:
    """Every surface of a 3D world as triangles: float32 rows ``(x, y, z, nx, ny, nz,
    r, g, b, kind)``, three per triangle, wound counter-clockwise seen from the side
    their normal points to.

    Walls' pieces, boxes (6 faces), the floor (its top) and the ceiling (its
    underside) come from :attr:`World3D.geometry`; a flat piece of wall has both its
    sides; an infinite size is drawn to :data:`_BEYOND` m past the world's extent
    (:func:`scene_bounds`). Then the exit's frame (:func:`exit_frame`).

    Examples
    --------
    >>> from vsrc.sim.world3d import load_world3d
    >>> mesh = scene_mesh(load_world3d("window"))
    >>> mesh.shape[1], mesh.shape[0] % 3, bool(set(mesh[:, 9]) >= {0.0, 2.0, 3.0, 5.0})
    (10, 0, True)
    """
    geo = world.geometry
    clamp = scene_bounds(world)
    rows: list[np.ndarray] = []
    for row, label in zip(geo.prims, geo.labels, strict=True):
        name = label.split("[")[0]
        kind = {"walls": "wall", "boxes": "box"}.get(name, name)
        cx, cy, cz, c, s, hx, hy, hz, _ = (float(v) for v in row)
        centre, half = np.array([cx, cy, cz]), np.array([hx, hy, hz])
        if not np.isfinite(half).all():
            centre, half = _clamped(row, clamp)
        faces = {"floor": {(2, 1.0)}, "ceiling": {(2, -1.0)}}.get(kind)
        if faces is not None:
            half[2] = 0.0
        rows += _box_triangles(centre, half, _axes(c, s), SURFACE_COLORS[kind], KIND[kind], faces)
    rows += list(exit_frame(world))
    return np.asarray(rows, dtype=np.float32).reshape(-1, _FLOATS)


def exit_frame(world, bar: float = 0.025) -> np.ndarray:
    """The exit rectangle's four edges as thin bars (``bar`` [m] thick), as mesh rows."""
    a, b, c = (np.asarray(p, dtype=float) for p in world.exit)
    d = a + c - b
    n = world.exit_normal
    rows: list[np.ndarray] = []
    for p, q in ((a, b), (b, c), (c, d), (d, a)):
        along = q - p
        length = float(np.linalg.norm(along))
        ex = along / length
        ez = n
        ey = np.cross(ez, ex)
        ax = np.array([ex, ey, ez])
        half = np.array([length / 2 + bar, bar, bar])
        rows += _box_triangles((p + q) / 2, half, ax, SURFACE_COLORS["exit"], KIND["exit"])
    return np.asarray(rows, dtype=np.float32).reshape(-1, _FLOATS)


def sphere_mesh(rings: int = 12, segments: int = 20) -> np.ndarray:
    """A unit sphere (centre 0, radius 1) as triangles: float32 rows as
    :func:`scene_mesh`'s (colour white, kind ``target``), outward normals."""
    rows = []
    for i in range(rings):
        t0, t1 = math.pi * i / rings, math.pi * (i + 1) / rings
        for j in range(segments):
            p0, p1 = 2 * math.pi * j / segments, 2 * math.pi * (j + 1) / segments

            def vertex(t, p):
                return (math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t))

            a, b, c, d = vertex(t0, p0), vertex(t1, p0), vertex(t1, p1), vertex(t0, p1)
            for tri in ((a, b, c), (a, c, d)):
                if len({tuple(round(x, 9) for x in v) for v in tri}) < 3:
                    continue  # a pole's degenerate triangle
                for v in tri:
                    rows.append((*v, *v, 1.0, 1.0, 1.0, KIND["target"]))
    return np.asarray(rows, dtype=np.float32)


# --- the critical region in space ------------------------------------------------------------


@dataclass(frozen=True)
class Region3:
    """The critical region in 3D: the capsule of ``radius`` about ``start → end``, and
    the potential-field band ``field_width`` beyond it (docs/method.md §3, in space)."""

    start: np.ndarray
    end: np.ndarray
    radius: float
    braking_distance: float
    field_width: float

    def signed_distance(self, points) -> np.ndarray:
        """``d_o(q)`` [m] for points (..., 3): the distance to the capsule, negative inside."""
        q = np.asarray(points, dtype=np.float64)
        s = self.end - self.start
        L2 = float(s @ s)
        t = np.zeros(q.shape[:-1]) if L2 == 0 else np.clip(((q - self.start) @ s) / L2, 0, 1)
        c = self.start + t[..., None] * s
        return np.linalg.norm(q - c, axis=-1) - self.radius

    def risk(self, points) -> np.ndarray:
        """Point risk ``C(q) = clip(1 − d_o/d, 0, 1)`` for points (..., 3)."""
        return np.clip(1.0 - self.signed_distance(points) / self.field_width, 0.0, 1.0)


def region3(position, velocity, params: Params | None = None) -> Region3:
    """The critical region of a robot at ``position`` [m] moving at ``velocity`` [m/s]
    in 3D: spine ``p → p + b·V/|V|`` with ``b = |V|²/(2 a_max) + |V|·latency``,
    radius ``R + margin``, band ``d = d_c + s_d·|V|`` (the 2D
    :func:`~vsrc.core.region.critical_region` in space).

    Examples
    --------
    >>> r = region3((0, 0, 1), (0, 3, 4))
    >>> r.end.round(4).tolist(), round(r.field_width, 6)
    ([0.0, 0.2143, 1.2857], 5.3)
    """
    p = Params() if params is None else params
    pos = np.asarray(position, dtype=np.float64).reshape(3)
    v = np.asarray(velocity, dtype=np.float64).reshape(3)
    speed = float(np.linalg.norm(v))
    b = speed * speed / (2.0 * p.a_max) + speed * p.latency
    end = pos + b * v / speed if speed > 0 else pos.copy()
    return Region3(pos, end, p.robot_radius + p.margin, b, p.d_c + p.s_d * speed)


# --- the HUD's values ------------------------------------------------------------------------


@dataclass(frozen=True)
class HudValues:
    """What the 3D HUD shows, read from a :class:`~vsrc.engine.flight3d.Flight3D`.

    Attributes
    ----------
    speed, vertical_speed : float
        ``|V|`` and ``V_z`` [m/s].
    command : float
        The law's commanded speed ``|V_d|`` [m/s].
    scale_x, scale_y, risk : float
        The last command's scales and risk (0 before the first command).
    heading : float
        Heading [degrees, 0–360, from +x counter-clockwise].
    altitude : float or None
        Height above the floor [m] (None: the world has no floor).
    to_ceiling : float or None
        Distance to the ceiling [m] (None: no ceiling).
    clearance : float
        Distance to the nearest surface less ``R`` [m].
    target : int
        The current target (0-based; ``== len(targets)`` once all are reached).
    targets : int
        How many targets the world has.
    target_distance : float or None
        From the robot's centre to the current target's centre [m].
    in_target : bool
        The robot's centre is inside the current target (the button counts).
    time : float or None
        Trial time [s] from the first command (None before it).
    status : str
        The law's status (``ok``, ``override``, ``stale-data`` …).
    """

    speed: float
    vertical_speed: float
    command: float
    scale_x: float
    scale_y: float
    risk: float
    heading: float
    altitude: float | None
    to_ceiling: float | None
    clearance: float
    target: int
    targets: int
    target_distance: float | None
    in_target: bool
    time: float | None
    status: str

    def lines(self) -> dict[str, str]:
        """The HUD's strings, by item: ``speed``, ``vs``, ``command``, ``scale_x``,
        ``scale_y``, ``risk``, ``heading``, ``altitude``, ``ceiling``, ``clearance``,
        ``target``, ``time``.

        Examples
        --------
        >>> v = HudValues(2.5, -0.25, 3.0, 0.5, 0.75, 0.25, 90.0, 1.5, 1.0, 0.8, 1, 3,
        ...               2.0, False, 4.25, "ok")
        >>> v.lines()["speed"], v.lines()["altitude"], v.lines()["target"]
        ('SPD 2.50 m/s', 'ALT 1.50 m', 'TGT 2/3  2.0 m')
        """
        if self.target >= self.targets:
            target = f"TGT all {self.targets} reached"
        else:
            dist = "" if self.target_distance is None else f"  {self.target_distance:.1f} m"
            target = f"TGT {self.target + 1}/{self.targets}{dist}"
        return {
            "speed": f"SPD {self.speed:.2f} m/s",
            "vs": f"VS {self.vertical_speed:+.2f} m/s",
            "command": f"CMD {self.command:.2f} m/s",
            "scale_x": f"scale x {self.scale_x:.2f}",
            "scale_y": f"scale y {self.scale_y:.2f}",
            "risk": f"risk {self.risk:.2f}",
            "heading": f"HDG {round(self.heading) % 360:03d}°",
            "altitude": "ALT —" if self.altitude is None else f"ALT {self.altitude:.2f} m",
            "ceiling": "CLG —" if self.to_ceiling is None else f"CLG {self.to_ceiling:.2f} m",
            "clearance": f"CLR {self.clearance:.2f} m",
            "target": target,
            "time": "t —" if self.time is None else f"t {self.time:.1f} s",
        }


def hud_values(flight) -> HudValues:
    """The HUD's values now, from a :class:`~vsrc.engine.flight3d.Flight3D` (its
    position, velocity, heading, clearance, target, the last command)."""
    from vsrc.sim.dynamics import DT

    world = flight.world
    p = np.asarray(flight.position, dtype=float)
    v = np.asarray(flight.velocity, dtype=float)
    cmd = flight.last
    n = len(world.targets)
    dist = None
    inside = False
    if flight.target < n:
        t = world.targets[flight.target]
        dist = float(np.linalg.norm(p - t.center))
        inside = dist <= t.radius
    return HudValues(
        speed=float(np.linalg.norm(v)),
        vertical_speed=float(v[2]),
        command=float(np.linalg.norm(flight.command)),
        scale_x=0.0 if cmd is None else float(cmd.scale_x),
        scale_y=0.0 if cmd is None else float(cmd.scale_y),
        risk=0.0 if cmd is None else float(cmd.risk),
        heading=math.degrees(flight.yaw) % 360.0,
        altitude=None if world.floor is None else float(p[2] - world.floor),
        to_ceiling=None if world.ceiling is None else float(world.ceiling - p[2]),
        clearance=float(flight.clearance),
        target=int(flight.target),
        targets=n,
        target_distance=dist,
        in_target=inside,
        time=(flight.k - flight.k0) * DT if flight.started and flight.k0 is not None else None,
        status=str(flight.status),
    )
