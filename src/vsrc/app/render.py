"""Drawing the overhead view, the HUD, banners and message cards with pygame.

The view follows the paper's user study: a full overhead view of the world, walls
black on white, the robot a green disk of radius ``R`` to scale, the targets red
circles (the current one filled and ringed, the reached ones grey), the exit a
light dashed line. Below the world a panel shows what the operator is doing; with
the HUD on it adds speed, scales, risk and a stick crosshair box. The overlay draws
the critical region (red, translucent) and the potential-field band (grey) around
the robot, as in the paper's Fig. 1.

Everything static (background, walls, exit) is drawn once into a surface that each
frame starts from, so a frame costs one blit plus a few circles and strings.

pygame is imported when a :class:`Renderer` or :class:`Text` is made, never at
module import time.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vsrc.app.inputs import InputState, require_pygame
from vsrc.core.law import OUT
from vsrc.core.params import Params
from vsrc.core.region import critical_region
from vsrc.sim.dynamics import DT
from vsrc.sim.world import World

__all__ = [
    "COLORS",
    "PANEL_HEIGHT",
    "Renderer",
    "Text",
    "WorldView",
    "draw_banner",
    "draw_card",
]

COLORS: dict[str, tuple[int, int, int]] = {
    "background": (255, 255, 255),
    "wall": (0, 0, 0),
    "exit": (185, 185, 185),
    "robot": (46, 170, 72),
    "robot_edge": (12, 96, 36),
    "target": (214, 30, 36),
    "target_done": (160, 160, 160),
    "critical": (235, 40, 40),
    "band": (140, 140, 140),
    "band_edge": (150, 150, 150),
    "panel": (243, 244, 246),
    "panel_edge": (205, 208, 214),
    "text": (22, 24, 28),
    "muted": (105, 110, 120),
    "banner": (196, 28, 36),
    "accent": (36, 104, 200),
    "screen": (228, 231, 236),
    "card": (255, 255, 255),
    "select": (222, 234, 252),
}
"""The app's colours (RGB)."""

PANEL_HEIGHT: int = 150
"""Height of the panel below the world [px]."""

_FONT_NAMES = "dejavusans,liberationsans,arial,helvetica,freesans"  # first one found
_FONT_SCALE = 0.72  # a system font's point size per "size" unit (pygame's own font: 1)
_OVERLAY_ALPHA = 105  # 0..255: how opaque the critical region and band are
_COLORKEY = (255, 0, 255)


class Text:
    """Fonts and a cache of rendered strings.

    Parameters
    ----------
    record : bool
        Keep every string drawn in :attr:`seen` (tests check what a subject saw).
    """

    def __init__(self, *, record: bool = False) -> None:
        self.pg = require_pygame()
        if not self.pg.font.get_init():
            self.pg.font.init()
        self._fonts: dict[tuple[int, bool], Any] = {}
        self._cache: dict[tuple, Any] = {}
        self.seen: set[str] | None = set() if record else None

    def font(self, size: int, bold: bool = False) -> Any:
        """A sans-serif font of about ``size`` pixels line height (DejaVu Sans when found)."""
        key = (size, bold)
        if key not in self._fonts:
            pg = self.pg
            path = pg.font.match_font(_FONT_NAMES, bold=bold)
            if path:
                font = pg.font.Font(path, max(6, round(size * _FONT_SCALE)))
            else:  # pygame's own font, sized in its own way
                font = pg.font.Font(None, size)
                font.set_bold(bold)
            self._fonts[key] = font
        return self._fonts[key]

    def render(self, text: str, size: int = 22, color=COLORS["text"], bold: bool = False) -> Any:
        """``text`` rendered anti-aliased, from the cache when it was drawn before."""
        if self.seen is not None:
            self.seen.add(text)
        key = (text, size, color, bold)
        surface = self._cache.get(key)
        if surface is None:
            if len(self._cache) > 2000:
                self._cache.clear()
            surface = self._cache[key] = self.font(size, bold).render(text, True, color)
        return surface

    def blit(
        self,
        target: Any,
        text: str,
        pos: tuple[float, float],
        *,
        size: int = 22,
        color=COLORS["text"],
        bold: bool = False,
        anchor: str = "topleft",
    ) -> Any:
        """Draw ``text`` with its ``anchor`` (a pygame Rect attribute) at ``pos``; its Rect."""
        surface = self.render(text, size, color, bold)
        rect = surface.get_rect(**{anchor: (round(pos[0]), round(pos[1]))})
        target.blit(surface, rect)
        return rect

    def wrap(self, text: str, size: int, width: int, bold: bool = False) -> list[str]:
        """Split ``text`` into lines no wider than ``width`` [px]."""
        font = self.font(size, bold)
        lines: list[str] = []
        line = ""
        for word in text.split():
            trial = f"{line} {word}".strip()
            if line and font.size(trial)[0] > width:
                lines.append(line)
                line = word
            else:
                line = trial
        if line:
            lines.append(line)
        return lines


class WorldView:
    """The map from world coordinates [m] to pixels in a rectangle of the window.

    The world's extent (walls, start, targets) is fitted into ``rect`` keeping the
    aspect ratio, centred, world y pointing up the screen.

    Parameters
    ----------
    world : World
    rect : (int, int, int, int)
        ``(left, top, width, height)`` of the area to draw in [px].
    margin : float
        Free space kept around the world's extent [px].

    Examples
    --------
    >>> from vsrc.sim.world import load_world
    >>> view = WorldView(load_world("hallway-1"), (0, 0, 1000, 500), margin=0)
    >>> view.scale, view.to_px((0.0, 0.0)), view.to_px((25.0, 10.0))
    (40.0, (0, 450), (1000, 50))
    """

    def __init__(self, world: World, rect: tuple[int, int, int, int], margin: float = 14) -> None:
        targets = [t.center[None] for t in world.targets]
        pts = np.vstack([*world.walls, world.start[None, :], *targets])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        span = np.maximum(hi - lo, 1e-6)
        left, top, width, height = rect
        self.scale = float(min((width - 2 * margin) / span[0], (height - 2 * margin) / span[1]))
        """Pixels per metre [px/m]."""
        self._x0 = left + (width - span[0] * self.scale) / 2 - lo[0] * self.scale
        self._y0 = top + (height - span[1] * self.scale) / 2 + hi[1] * self.scale

    def to_px(self, point) -> tuple[int, int]:
        """The pixel of a world point ``(x, y)`` [m]."""
        return (round(self._x0 + point[0] * self.scale), round(self._y0 - point[1] * self.scale))

    def to_px_f(self, point) -> tuple[float, float]:
        """Like :meth:`to_px`, without rounding."""
        return (self._x0 + point[0] * self.scale, self._y0 - point[1] * self.scale)

    def length(self, metres: float) -> float:
        """A length [m] in pixels."""
        return metres * self.scale


def draw_card(
    surface: Any,
    text: Text,
    title: str,
    lines: list[str] | tuple[str, ...] = (),
    *,
    footer: str | None = None,
    width: int = 760,
    center: tuple[int, int] | None = None,
) -> Any:
    """A white card with a title, wrapped lines and a footer, centred; returns its Rect."""
    pg = text.pg
    wrapped: list[str] = []
    for line in lines:
        wrapped.extend(text.wrap(line, 26, width - 64) if line else [""])
    title_lines = text.wrap(title, 36, width - 64, bold=True)
    height = 40 + 40 * len(title_lines) + 14 + 32 * len(wrapped) + (56 if footer else 16) + 24
    rect = pg.Rect(0, 0, width, height)
    rect.center = center or surface.get_rect().center
    shadow = rect.move(0, 4)
    pg.draw.rect(surface, (200, 203, 210), shadow, border_radius=14)
    pg.draw.rect(surface, COLORS["card"], rect, border_radius=14)
    pg.draw.rect(surface, COLORS["panel_edge"], rect, width=1, border_radius=14)
    y = rect.top + 34
    for line in title_lines:
        text.blit(surface, line, (rect.centerx, y), size=36, bold=True, anchor="midtop")
        y += 40
    y += 14
    for line in wrapped:
        text.blit(surface, line, (rect.centerx, y), size=26, anchor="midtop")
        y += 32
    if footer:
        y += 16
        text.blit(surface, footer, (rect.centerx, y), size=24, color=COLORS["accent"],
                  bold=True, anchor="midtop")  # fmt: skip
    return rect


class Renderer:
    """Draws one frame of a flight: world, robot, targets, overlay, panel, banner.

    Parameters
    ----------
    size : (int, int)
        Window size [px].
    world : World
    params : Params
        For the robot radius and the critical region.
    text : Text
        Fonts and string cache (shared with the other screens).
    panel_height : int
        Height of the panel below the world [px].
    """

    def __init__(
        self,
        size: tuple[int, int],
        world: World,
        params: Params,
        text: Text,
        *,
        panel_height: int = PANEL_HEIGHT,
    ) -> None:
        pg = self.pg = require_pygame()
        self.size = (int(size[0]), int(size[1]))
        self.world = world
        self.params = params
        self.text = text
        w, h = self.size
        self.world_rect = pg.Rect(0, 0, w, h - panel_height)
        self.panel_rect = pg.Rect(0, h - panel_height, w, panel_height)
        self.view = WorldView(world, tuple(self.world_rect))
        self.background = self._static_layer()
        self._scratch = pg.Surface(self.size)
        self._scratch.set_colorkey(_COLORKEY)
        self._scratch.set_alpha(_OVERLAY_ALPHA)
        self._scratch.fill(_COLORKEY)
        self._labels = [text.render(str(i + 1), 20, COLORS["text"], True) for i in range(99)]

    # --- static layer ----------------------------------------------------------------------

    def _static_layer(self) -> Any:
        pg, view = self.pg, self.view
        surface = pg.Surface(self.size)
        if pg.display.get_surface() is not None:
            surface = surface.convert()  # the display's pixel format: the fastest blit
        surface.fill(COLORS["background"])
        pg.draw.rect(surface, COLORS["panel"], self.panel_rect)
        pg.draw.line(surface, COLORS["panel_edge"], self.panel_rect.topleft,
                     self.panel_rect.topright, 1)  # fmt: skip
        self._dashed(surface, view.to_px_f(self.world.exit[0]), view.to_px_f(self.world.exit[1]))
        width = max(3, round(view.length(0.06)))
        for wall in self.world.walls:
            pts = [view.to_px(p) for p in wall]
            pg.draw.lines(surface, COLORS["wall"], False, pts, width)
            for p in pts:  # round joints
                pg.draw.circle(surface, COLORS["wall"], p, width / 2)
        return surface

    def _dashed(self, surface: Any, a, b, dash: float = 7.0, gap: float = 6.0) -> None:
        ax, ay = a
        dx, dy = b[0] - ax, b[1] - ay
        length = math.hypot(dx, dy)
        if length == 0:
            return
        ux, uy = dx / length, dy / length
        s = 0.0
        while s < length:
            e = min(s + dash, length)
            self.pg.draw.line(surface, COLORS["exit"], (ax + ux * s, ay + uy * s),
                              (ax + ux * e, ay + uy * e), 2)  # fmt: skip
            s += dash + gap

    # --- one frame -------------------------------------------------------------------------

    def draw(
        self,
        surface: Any,
        flight: Any,
        state: InputState | None,
        *,
        hud: bool = False,
        overlay: bool = False,
        title: str = "",
        hints: str = "",
        banner: str | None = None,
    ) -> None:
        """Draw a frame of ``flight`` (a :class:`vsrc.engine.trial.Flight`) onto ``surface``.

        Parameters
        ----------
        state : InputState or None
            The last input reading, for the HUD's stick box.
        hud, overlay : bool
            Show the HUD values and stick box; draw the critical region and band.
        title : str
            The panel's first line (e.g. the world and method, or "Trial 3 of 8").
        hints : str
            A small grey line of key hints.
        banner : str or None
            A red banner across the top of the world (e.g. the joystick is gone).
        """
        surface.blit(self.background, (0, 0))
        if overlay:
            self._overlay(surface, flight)
        self._targets(surface, flight.target)
        self._robot(surface, flight.position)
        self._panel(surface, flight, state, hud=hud, title=title, hints=hints)
        if banner:
            self.draw_banner(surface, banner)

    def _targets(self, surface: Any, current: int) -> None:
        pg, view = self.pg, self.view
        for i, target in enumerate(self.world.targets):
            c = view.to_px(target.center)
            r = max(3.0, view.length(target.radius))
            label = self._labels[i] if i < len(self._labels) else None
            if i < current:
                pg.draw.circle(surface, COLORS["target_done"], c, r, 2)
            elif i == current:
                pg.draw.circle(surface, COLORS["target"], c, r * 2.1, 3)
                pg.draw.circle(surface, COLORS["target"], c, r)
                if label is not None:
                    surface.blit(label, label.get_rect(midbottom=(c[0], c[1] - r * 2.1 - 2)))
            else:
                pg.draw.circle(surface, COLORS["target"], c, r, 2)
                if label is not None:
                    surface.blit(label, label.get_rect(midbottom=(c[0], c[1] - r - 3)))

    def _robot(self, surface: Any, position) -> None:
        pg, view = self.pg, self.view
        c = view.to_px_f(position)
        r = max(3.0, view.length(self.params.robot_radius))
        aacircle = getattr(pg.draw, "aacircle", None)
        if aacircle is not None:
            aacircle(surface, COLORS["robot"], c, r)
            aacircle(surface, COLORS["robot_edge"], c, r, 2)
        else:  # pragma: no cover - older pygame-ce
            pg.draw.circle(surface, COLORS["robot"], c, r)
            pg.draw.circle(surface, COLORS["robot_edge"], c, r, 2)

    def _overlay(self, surface: Any, flight: Any) -> None:
        """The critical region (red) inside the potential-field band (grey), translucent."""
        pg, view = self.pg, self.view
        region = critical_region(flight.position, flight.velocity, self.params)
        a = view.to_px_f(region.start)
        b = view.to_px_f(region.end)
        r_cr = view.length(region.radius)
        r_band = view.length(region.radius + region.field_width)
        box = pg.Rect(0, 0, 0, 0)
        box.left = math.floor(min(a[0], b[0]) - r_band) - 2
        box.top = math.floor(min(a[1], b[1]) - r_band) - 2
        box.width = math.ceil(abs(a[0] - b[0]) + 2 * r_band) + 5
        box.height = math.ceil(abs(a[1] - b[1]) + 2 * r_band) + 5
        box = box.clip(self.world_rect)
        if box.width <= 0 or box.height <= 0:
            return
        scratch = self._scratch
        scratch.fill(_COLORKEY, box)
        _capsule(pg, scratch, COLORS["band"], a, b, r_band)
        _capsule(pg, scratch, COLORS["critical"], a, b, r_cr)
        surface.blit(scratch, box.topleft, area=box)
        pg.draw.aalines(surface, COLORS["band_edge"], True, _capsule_outline(a, b, r_band))
        pg.draw.polygon(surface, COLORS["critical"], _capsule_outline(a, b, r_cr), 2)
        d = flight.diagnostics
        if d[OUT.HAS_RISKIEST_POINT] and d[OUT.RISK] > 0:
            q = view.to_px((d[OUT.RISKIEST_POINT], d[OUT.RISKIEST_POINT + 1]))
            pg.draw.line(surface, COLORS["banner"], (q[0] - 5, q[1] - 5), (q[0] + 5, q[1] + 5), 2)
            pg.draw.line(surface, COLORS["banner"], (q[0] - 5, q[1] + 5), (q[0] + 5, q[1] - 5), 2)

    def _panel(self, surface: Any, flight: Any, state, *, hud: bool, title: str, hints: str):
        text, rect = self.text, self.panel_rect
        x, y = rect.left + 22, rect.top + 18
        text.blit(surface, title, (x, y), size=30, bold=True)
        n = len(self.world.targets)
        if flight.completed:
            progress = f"All {n} targets reached"
        else:
            progress = f"Target {flight.target + 1} of {n}"
        if flight.started:
            progress += f"     t = {(flight.k - flight.k0) * DT:.1f} s"
        else:
            progress += "     move the stick to start"
        text.blit(surface, progress, (x, y + 40), size=26)
        if hints:
            text.blit(surface, hints, (x, rect.bottom - 16), size=20, color=COLORS["muted"],
                      anchor="bottomleft")  # fmt: skip
        if hud:
            self._hud(surface, flight, state)

    def _hud(self, surface: Any, flight: Any, state: InputState | None) -> None:
        pg, text, rect = self.pg, self.text, self.panel_rect
        d = flight.diagnostics
        vx, vy = flight.velocity
        speed = math.hypot(vx, vy)
        command = math.hypot(d[OUT.VX], d[OUT.VY])
        x0 = rect.left + 520
        rows = [
            ("speed", f"{speed:4.2f} m/s", None),
            ("command", f"{command:4.2f} m/s", None),
            ("scale x", f"{d[OUT.SCALE_X]:4.2f}", d[OUT.SCALE_X]),
            ("scale y", f"{d[OUT.SCALE_Y]:4.2f}", d[OUT.SCALE_Y]),
            ("risk", f"{d[OUT.RISK]:4.2f}", d[OUT.RISK]),
        ]
        y = rect.top + 14
        for label, value, bar in rows:
            text.blit(surface, label, (x0, y), size=22, color=COLORS["muted"])
            text.blit(surface, value, (x0 + 190, y), size=22, anchor="topright")
            if bar is not None:
                frame = pg.Rect(x0 + 205, y + 3, 140, 12)
                pg.draw.rect(surface, COLORS["panel_edge"], frame, 1)
                fill = frame.inflate(-2, -2)
                fill.width = round(fill.width * min(max(bar, 0.0), 1.0))
                color = COLORS["banner"] if label == "risk" else COLORS["accent"]
                if fill.width > 0:
                    pg.draw.rect(surface, color, fill)
            y += 24
        # the stick box: a crosshair, the P_c circle and the stick as a dot
        side = rect.height - 28
        box = pg.Rect(0, 0, side, side)
        box.topright = (rect.right - 22, rect.top + 14)
        pg.draw.rect(surface, COLORS["card"], box)
        pg.draw.rect(surface, COLORS["panel_edge"], box, 1)
        cx, cy = box.center
        half = side / 2 - 6
        pg.draw.line(surface, COLORS["panel_edge"], (box.left + 4, cy), (box.right - 5, cy))
        pg.draw.line(surface, COLORS["panel_edge"], (cx, box.top + 4), (cx, box.bottom - 5))
        pg.draw.circle(surface, COLORS["panel_edge"], (cx, cy), half * self.params.P_c, 1)
        stick = state.stick if state is not None else (0.0, 0.0)
        sx = cx + half * min(max(stick[0], -1.0), 1.0)
        sy = cy - half * min(max(stick[1], -1.0), 1.0)
        pg.draw.line(surface, COLORS["accent"], (cx, cy), (sx, sy), 2)
        pg.draw.circle(surface, COLORS["accent"], (sx, sy), 6)
        text.blit(surface, "stick", (box.left - 10, box.top), size=20, color=COLORS["muted"],
                  anchor="topright")  # fmt: skip
        text.blit(surface, f"x {stick[0]:+.2f}", (box.left - 10, box.top + 24), size=20,
                  anchor="topright")  # fmt: skip
        text.blit(surface, f"y {stick[1]:+.2f}", (box.left - 10, box.top + 46), size=20,
                  anchor="topright")  # fmt: skip

    def draw_banner(self, surface: Any, message: str) -> None:
        """A red banner with ``message`` across the top of the world."""
        draw_banner(surface, self.text, message)


def draw_banner(surface: Any, text: Text, message: str) -> None:
    """A red banner with ``message`` across the top of ``surface``."""
    band = text.pg.Rect(0, 0, surface.get_width(), 50)
    text.pg.draw.rect(surface, COLORS["banner"], band)
    text.blit(surface, message, band.center, size=30, color=(255, 255, 255), bold=True,
              anchor="center")  # fmt: skip


def _capsule(pg: Any, surface: Any, color, a, b, radius: float) -> None:
    """Fill the capsule of ``radius`` [px] around the segment ``a → b`` [px]."""
    pg.draw.circle(surface, color, a, radius)
    dx, dy = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dx, dy)
    if length < 0.5:
        return
    pg.draw.circle(surface, color, b, radius)
    nx, ny = -dy / length * radius, dx / length * radius
    pg.draw.polygon(
        surface,
        color,
        [(a[0] + nx, a[1] + ny), (b[0] + nx, b[1] + ny), (b[0] - nx, b[1] - ny),
         (a[0] - nx, a[1] - ny)],
    )  # fmt: skip


def _capsule_outline(a, b, radius: float, n: int = 24) -> list[tuple[float, float]]:
    """Points around the capsule of ``radius`` [px] about ``a → b`` [px], in order."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    heading = math.atan2(dy, dx) if (dx or dy) else 0.0
    points = []
    for centre, start in ((b, heading - math.pi / 2), (a, heading + math.pi / 2)):
        for i in range(n + 1):
            angle = start + math.pi * i / n
            points.append(
                (centre[0] + radius * math.cos(angle), centre[1] + radius * math.sin(angle))
            )
    return points
