"""The overhead plan of a 3D world, drawn with pygame for a flight in progress.

The plan is the world seen from above, to scale: the floor light, walls black (their
openings — windows, doors — a blue line with their heights beside them), boxes filled
in a shade that darkens with their top's height (their heights written on them when
there is room; the boxes at the robot's height outlined thick, frame by frame), the
exit a dashed line (or a dashed rectangle when it is level, as the shaft's). Each
frame adds the targets (the current one filled and ringed, with its height), the
robot (a green disk of radius ``R`` to scale, with its heading and the first-person
camera's field of view as a wedge) and, with the overlay, the critical region's
footprint (the capsule's plan, red) inside the potential-field band (grey), and the
riskiest point ``q*``. A gauge at the side shows the robot's height between floor and
ceiling beside the current target's.

The whole world fits the rectangle (the ``top`` view), or is drawn at a fixed scale
and follows the robot, north up (``follow``, the ``split`` view's plan).

Everything static is drawn once into a surface (:attr:`Plan3D.background`); a frame
blits it and draws a few shapes, so it costs well under a millisecond of drawing.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vsrc.app.inputs import require_pygame
from vsrc.app.render import COLORS, Text, _capsule, _capsule_outline
from vsrc.app.view3d import DEFAULT_FOV, Region3, scene_bounds

__all__ = ["PLAN_COLORS", "Plan3D", "PlanView3D"]

PLAN_COLORS: dict[str, tuple[int, int, int]] = {
    "floor": (250, 250, 248),
    "outside": (226, 229, 234),
    "opening": (60, 140, 230),
    "box_low": (200, 214, 234),
    "box_high": (70, 100, 150),
    "fov": (46, 170, 72),
    "gauge": (205, 208, 214),
}
"""The plan's own colours (RGB); the rest are :data:`vsrc.app.render.COLORS`."""

_GAUGE_WIDTH = 72  # px


class PlanView3D:
    """The map from a 3D world's plan (x, y) [m] to pixels inside a rectangle.

    Parameters
    ----------
    world : World3D
    rect : (int, int, int, int)
        ``(left, top, width, height)`` [px].
    margin : float
        Free space around the world's extent [px].
    """

    def __init__(self, world, rect: tuple[int, int, int, int], margin: float = 16,
                 scale: float | None = None) -> None:  # fmt: skip
        lo, hi = scene_bounds(world)
        span = np.maximum(hi[:2] - lo[:2], 1e-6)
        left, top, width, height = rect
        fit = float(min((width - 2 * margin) / span[0], (height - 2 * margin) / span[1]))
        self.scale = fit if scale is None else float(scale)
        """Pixels per metre [px/m]: the world fits the rectangle, or ``scale``."""
        self._x0 = left + (width - span[0] * self.scale) / 2 - lo[0] * self.scale
        self._y0 = top + (height - span[1] * self.scale) / 2 + hi[1] * self.scale

    def to_px(self, point) -> tuple[float, float]:
        """The pixel of a world point's ``(x, y)`` [m] (z is ignored)."""
        return (self._x0 + float(point[0]) * self.scale, self._y0 - float(point[1]) * self.scale)

    def length(self, metres: float) -> float:
        """A length [m] in pixels."""
        return metres * self.scale


class Plan3D:
    """Draws the plan of a 3D flight into ``rect`` of a surface.

    Parameters
    ----------
    world : World3D
    rect : pygame.Rect or (int, int, int, int)
        Where on the target surface the plan goes [px].
    params : Params
        The robot radius (and the law's parameters for the critical region).
    text : Text
    gauge : bool
        Keep room at the right for the height gauge.
    fov : float
        The first-person camera's horizontal field of view [degrees] (the wedge).
    """

    def __init__(self, world, rect, params, text: Text, *, gauge: bool = True,
                 fov: float = DEFAULT_FOV, follow: float | None = None) -> None:  # fmt: skip
        pg = self.pg = require_pygame()
        self.world = world
        self.params = params
        self.text = text
        self.fov = float(fov)
        self.rect = pg.Rect(rect)
        self.gauge_rect = None
        plan_rect = self.rect.copy()
        if gauge:
            plan_rect.width -= _GAUGE_WIDTH
            self.gauge_rect = pg.Rect(plan_rect.right, self.rect.top, _GAUGE_WIDTH,
                                      self.rect.height)  # fmt: skip
        self.plan_rect = plan_rect
        lo, hi = scene_bounds(world)
        self.follow = follow
        if follow is None:  # the whole world fits the rectangle
            size = plan_rect.size
            self.view = PlanView3D(world, (0, 0, *size))
        else:  # the whole world at ``follow`` px/m, shown around the robot
            margin = 40.0
            scale = min(float(follow), 4096 / max(float(hi[0] - lo[0]), float(hi[1] - lo[1]), 1.0))
            size = (int((hi[0] - lo[0]) * scale + 2 * margin) + 1,
                    int((hi[1] - lo[1]) * scale + 2 * margin) + 1)  # fmt: skip
            self.view = PlanView3D(world, (0, 0, *size), margin=margin, scale=scale)
        self.z_range = (
            float(lo[2]) if world.floor is None else float(world.floor),
            float(hi[2]) if world.ceiling is None else float(world.ceiling),
        )
        self._boxes = [
            (
                _plan_corners(b),
                float(b.center[2] - b.size[2] / 2),
                float(b.center[2] + b.size[2] / 2),
            )
            for b in world.boxes
        ]
        self.background = self._static_layer(size)
        self._scratch = pg.Surface(plan_rect.size)
        self._scratch.set_colorkey((255, 0, 255))
        self._scratch.set_alpha(105)
        self._shift = plan_rect.topleft

    def to_px(self, point) -> tuple[float, float]:
        """The screen pixel of a world point's plan position in the last frame drawn."""
        x, y = self.view.to_px(point)
        return (x + self._shift[0], y + self._shift[1])

    # --- the static layer ----------------------------------------------------------------

    def _static_layer(self, size) -> Any:
        pg, view, world = self.pg, self.view, self.world
        surface = pg.Surface(size)
        if pg.display.get_surface() is not None:
            surface = surface.convert()
        surface.fill(PLAN_COLORS["outside"])
        px = view.to_px
        lo, hi = scene_bounds(world)
        a, b = px((lo[0], hi[1])), px((hi[0], lo[1]))
        pg.draw.rect(surface, PLAN_COLORS["floor"], pg.Rect(a, (b[0] - a[0], b[1] - a[1])))
        z0, z1 = self.z_range
        for box in sorted(world.boxes, key=lambda b: float(b.center[2] + b.size[2] / 2)):
            top = float(box.center[2] + box.size[2] / 2)
            f = 0.0 if z1 <= z0 else min(max((top - z0) / (z1 - z0), 0.0), 1.0)
            lo_c, hi_c = np.array(PLAN_COLORS["box_low"]), np.array(PLAN_COLORS["box_high"])
            color = tuple(int(v) for v in lo_c + f * (hi_c - lo_c))
            pts = [px(c) for c in _plan_corners(box)]
            pg.draw.polygon(surface, color, pts)
            pg.draw.polygon(surface, COLORS["text"], pts, 1)
            bottom = float(box.center[2] - box.size[2] / 2)
            label = f"{bottom:.1f}–{top:.1f} m"
            img = self.text.render(label, 16, COLORS["text"])
            xs, ys = [p[0] for p in pts], [p[1] for p in pts]
            if max(xs) - min(xs) > img.get_width() + 4 and max(ys) - min(ys) > img.get_height():
                surface.blit(img, img.get_rect(center=(sum(xs) / 4, sum(ys) / 4)))
        width = max(3, round(view.length(0.06)))
        for wall in world.walls:
            pts = [px(p) for p in wall.points]
            pg.draw.lines(surface, COLORS["wall"], False, pts, width)
            for p in pts:
                pg.draw.circle(surface, COLORS["wall"], p, width / 2)
            for op in wall.openings:
                a2, b2 = wall.points[op.segment], wall.points[op.segment + 1]
                d = (b2 - a2) / max(float(np.linalg.norm(b2 - a2)), 1e-12)
                u0, u1 = op.span
                p0, p1 = px(a2 + u0 * d), px(a2 + u1 * d)
                pg.draw.line(surface, PLAN_COLORS["opening"], p0, p1, width + 2)
                z = op.z
                label = self.text.render(f"{z[0]:.1f}–{z[1]:.1f} m", 16, PLAN_COLORS["opening"])
                mid = ((p0[0] + p1[0]) / 2, (p0[1] + p1[1]) / 2)
                surface.blit(label, label.get_rect(midleft=(mid[0] + width + 4, mid[1])))
        self._exit(surface, px)
        return surface

    def _exit(self, surface: Any, px) -> None:
        a, b, c = (np.asarray(p, dtype=float) for p in self.world.exit)
        d = a + c - b
        ring = [a, b, c, d]
        pts = [px(p) for p in ring]
        level = abs(float(self.world.exit_normal[2])) > 0.7
        for i in range(4 if level else 1):
            _dashed(self.pg, surface, pts[i], pts[(i + 1) % 4])

    # --- one frame ------------------------------------------------------------------------

    def draw(self, surface: Any, flight, *, region: Region3 | None = None,
             riskiest=None) -> None:  # fmt: skip
        """Draw the plan of ``flight`` (a Flight3D) onto ``surface`` at :attr:`rect`.

        ``region``: draw the critical region's footprint and band (the overlay);
        ``riskiest``: mark ``q*`` [m] (3D; its plan position).
        """
        pg = self.pg
        p = np.asarray(flight.position, dtype=float)
        if self.follow is None:
            self._shift = self.plan_rect.topleft
        else:
            x, y = self.view.to_px(p)
            self._shift = (round(self.plan_rect.centerx - x), round(self.plan_rect.centery - y))
        clip = surface.get_clip()
        surface.set_clip(self.plan_rect)
        if self.follow is not None:
            surface.fill(PLAN_COLORS["outside"], self.plan_rect)
        surface.blit(self.background, self._shift)
        to_px = self.to_px
        z, reach = float(p[2]), self.params.robot_radius + 0.05
        for pts, lo_z, hi_z in self._boxes:  # what is at the robot's height: outlined
            if lo_z - reach <= z <= hi_z + reach:
                pg.draw.polygon(surface, COLORS["text"], [to_px(q) for q in pts], 3)
        if region is not None:
            self._region(surface, region)
        scale = self.view.scale
        for i, t in enumerate(self.world.targets):
            c = to_px(t.center)
            r = max(3.0, scale * float(t.radius))
            if i < flight.target:
                pg.draw.circle(surface, COLORS["target_done"], c, r, 2)
                continue
            current = i == flight.target
            if current:
                pg.draw.circle(surface, COLORS["target"], c, r * 2.1, 3)
                pg.draw.circle(surface, COLORS["target"], c, r)
            else:
                pg.draw.circle(surface, COLORS["target"], c, r, 2)
            label = f"{i + 1}  z {float(t.center[2]):.1f}"
            self.text.blit(surface, label, (c[0], c[1] - (r * 2.1 if current else r) - 2),
                           size=18, color=COLORS["text"], bold=current,
                           anchor="midbottom")  # fmt: skip
        c = to_px(p)
        r = max(3.0, scale * self.params.robot_radius)
        yaw = float(flight.yaw)
        half = math.radians(self.fov) / 2
        reach = max(40.0, scale * 1.5)
        for side in (-half, half):
            end = (c[0] + reach * math.cos(yaw + side), c[1] - reach * math.sin(yaw + side))
            pg.draw.line(surface, PLAN_COLORS["fov"], c, end, 1)
        pg.draw.circle(surface, COLORS["robot"], c, r)
        pg.draw.circle(surface, COLORS["robot_edge"], c, r, 2)
        nose = (c[0] + (r + 8) * math.cos(yaw), c[1] - (r + 8) * math.sin(yaw))
        pg.draw.line(surface, COLORS["robot_edge"], c, nose, 3)
        if riskiest is not None:
            q = to_px(riskiest)
            pg.draw.line(surface, COLORS["banner"], (q[0] - 5, q[1] - 5), (q[0] + 5, q[1] + 5), 2)
            pg.draw.line(surface, COLORS["banner"], (q[0] - 5, q[1] + 5), (q[0] + 5, q[1] - 5), 2)
        if self.follow is not None:
            self.text.blit(surface, "north up, following the robot",
                           (self.plan_rect.left + 10, self.plan_rect.bottom - 8), size=16,
                           color=COLORS["muted"], anchor="bottomleft")  # fmt: skip
        surface.set_clip(clip)
        if self.gauge_rect is not None:
            self._gauge(surface, flight)

    def _region(self, surface: Any, region: Region3) -> None:
        pg = self.pg
        a, b = self.to_px(region.start), self.to_px(region.end)
        scale = self.view.scale
        r_cr = scale * region.radius
        r_band = scale * (region.radius + region.field_width)
        off = self.plan_rect.topleft
        la, lb = (a[0] - off[0], a[1] - off[1]), (b[0] - off[0], b[1] - off[1])
        scratch = self._scratch
        scratch.fill((255, 0, 255))
        _capsule(pg, scratch, COLORS["band"], la, lb, r_band)
        _capsule(pg, scratch, COLORS["critical"], la, lb, r_cr)
        surface.blit(scratch, off)
        pg.draw.aalines(surface, COLORS["band_edge"], True, _capsule_outline(a, b, r_band))
        pg.draw.polygon(surface, COLORS["critical"], _capsule_outline(a, b, r_cr), 2)

    def _gauge(self, surface: Any, flight) -> None:
        pg, text = self.pg, self.text
        g = self.gauge_rect
        pg.draw.rect(surface, COLORS["panel"], g)
        pg.draw.line(surface, COLORS["panel_edge"], g.topleft, g.bottomleft, 1)
        z0, z1 = self.z_range
        top, bottom = g.top + 40, g.bottom - 40
        x = g.left + 18

        def y_of(z: float) -> float:
            f = 0.0 if z1 <= z0 else (z - z0) / (z1 - z0)
            return bottom - min(max(f, -0.05), 1.05) * (bottom - top)

        pg.draw.line(surface, COLORS["muted"], (x, top), (x, bottom), 3)
        text.blit(surface, f"{z1:.1f}", (x, top - 4), size=16, color=COLORS["muted"],
                  anchor="midbottom")  # fmt: skip
        text.blit(surface, f"{z0:.1f}", (x, bottom + 4), size=16, color=COLORS["muted"],
                  anchor="midtop")  # fmt: skip
        text.blit(surface, "z [m]", (g.centerx, g.top + 6), size=16, color=COLORS["muted"],
                  anchor="midtop")  # fmt: skip
        if flight.target < len(self.world.targets):
            ty = y_of(float(self.world.targets[flight.target].center[2]))
            pg.draw.line(surface, COLORS["target"], (x - 10, ty), (x + 10, ty), 3)
        z = float(flight.position[2])
        y = y_of(z)
        pg.draw.polygon(surface, COLORS["robot"], [(x + 3, y), (x + 17, y - 7), (x + 17, y + 7)])
        text.blit(surface, f"{z:.2f}", (x + 19, y), size=16, color=COLORS["text"],
                  anchor="midleft")  # fmt: skip


def _plan_corners(box) -> list[np.ndarray]:
    """A box's four corners in plan, in order around it."""
    yaw = math.radians(float(box.yaw))
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = float(box.size[0]) / 2, float(box.size[1]) / 2
    ex, ey = np.array([c, s]) * hx, np.array([-s, c]) * hy
    o = np.asarray(box.center[:2], dtype=float)
    return [o - ex - ey, o + ex - ey, o + ex + ey, o - ex + ey]


def _dashed(pg: Any, surface: Any, a, b, dash: float = 7.0, gap: float = 6.0) -> None:
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    length = math.hypot(dx, dy)
    if length == 0:
        return
    ux, uy = dx / length, dy / length
    s = 0.0
    while s < length:
        e = min(s + dash, length)
        pg.draw.line(surface, COLORS["exit"], (ax + ux * s, ay + uy * s),
                     (ax + ux * e, ay + uy * e), 2)  # fmt: skip
        s += dash + gap
