"""The first-person HUD, drawn with pygame over the rendered camera view.

Flight instruments, always shown (they say nothing of the law, so a study session
shows them too):

* the **horizon** line across the view and the aircraft symbol at its centre (the
  camera is level, so the horizon stays at mid-height: the line shows where level
  is), and the **flight-path marker** — a circle with wings where the velocity
  points, above the horizon when climbing, below when descending;
* the **heading** tape at the top (degrees from +x, counter-clockwise; its marks sit
  over the directions they name);
* **speed** and vertical speed at the left; **altitude** above the floor, the distance
  to the ceiling and the clearance to the nearest surface at the right;
* the current **target**: a ring around it with its number and distance, or an
  arrow at the edge of the view pointing to it when it is out of sight, and
  *IN TARGET — press the button* when the robot is inside it;
* the world, the target count and the trial time at the top left.

With the HUD on (``H``): the law's commanded speed, ``scale x``, ``scale y`` and the
risk as bars at the bottom, and the two sticks (mode 2). With the overlay on (``O``):
the riskiest point ``q*`` as a red cross (the critical region itself is painted on
the surfaces by :mod:`vsrc.app.fpv`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vsrc.app.render import COLORS, Text
from vsrc.app.view3d import Camera, HudValues

__all__ = ["HUD_COLORS", "draw_fpv_hud", "draw_hud_panel"]

HUD_COLORS: dict[str, tuple[int, int, int]] = {
    "ink": (20, 230, 90),  # the instruments' green
    "shadow": (8, 30, 14),
    "warn": (255, 190, 40),
    "risk": (240, 50, 40),
    "box": (16, 20, 24),
    "target": (255, 70, 70),
}
"""The HUD's colours (RGB)."""


def _shadowed(text: Text, surface, s: str, pos, *, size=22, color=None, bold=False,
              anchor="topleft") -> Any:  # fmt: skip
    """Text with a dark 1 px shadow, readable on any background."""
    color = HUD_COLORS["ink"] if color is None else color
    x, y = pos
    text.blit(surface, s, (x + 1, y + 1), size=size, color=HUD_COLORS["shadow"], bold=bold,
              anchor=anchor)  # fmt: skip
    return text.blit(surface, s, (x, y), size=size, color=color, bold=bold, anchor=anchor)


def _plate(pg, surface, rect) -> None:
    """Darken ``rect`` (a multiply blend, no alpha surface): the HUD's numbers stay
    readable over a light wall."""
    surface.fill((105, 110, 108), pg.Rect(rect), special_flags=pg.BLEND_MULT)


def _line(pg, surface, color, a, b, width=2) -> None:
    pg.draw.line(surface, HUD_COLORS["shadow"], (a[0] + 1, a[1] + 1), (b[0] + 1, b[1] + 1), width)
    pg.draw.line(surface, color, a, b, width)


def _heading_tape(pg, surface, text: Text, rect, camera: Camera, heading: float,
                  half_width: float) -> None:  # fmt: skip
    ink = HUD_COLORS["ink"]
    cx = rect.centerx
    y = rect.top + 34
    half_width = max(half_width, 60.0)
    _line(pg, surface, ink, (cx - half_width, y), (cx + half_width, y), 1)
    f = camera.focal
    for mark in range(0, 360, 10):
        delta = (mark - heading + 180.0) % 360.0 - 180.0  # > 0: to the left
        if abs(delta) >= 80:
            continue
        x = cx - f * math.tan(math.radians(delta))
        if abs(x - cx) > half_width:
            continue
        tall = mark % 30 == 0
        _line(pg, surface, ink, (x, y), (x, y - (10 if tall else 5)), 2 if tall else 1)
        if tall:
            _shadowed(text, surface, f"{mark:03d}", (x, y - 12), size=18, anchor="midbottom")
    box = pg.Rect(0, 0, 64, 26)
    box.midtop = (cx, y + 4)
    pg.draw.rect(surface, HUD_COLORS["box"], box, border_radius=4)
    pg.draw.rect(surface, ink, box, 1, border_radius=4)
    text.blit(surface, f"{round(heading) % 360:03d}°", box.center, size=20, color=ink,
              bold=True, anchor="center")  # fmt: skip


def _horizon(pg, surface, rect, camera: Camera, velocity) -> None:
    ink = HUD_COLORS["ink"]
    cx, cy = rect.center
    gap = 70
    _line(pg, surface, ink, (rect.left + 20, cy), (cx - gap - 40, cy), 2)
    _line(pg, surface, ink, (cx + gap + 40, cy), (rect.right - 20, cy), 2)
    # the aircraft symbol (the camera's axis): a W at the centre
    w = [(cx - 34, cy), (cx - 14, cy), (cx - 7, cy + 8), (cx, cy), (cx + 7, cy + 8),
         (cx + 14, cy), (cx + 34, cy)]  # fmt: skip
    pg.draw.lines(surface, HUD_COLORS["shadow"], False, [(x + 1, y + 1) for x, y in w], 2)
    pg.draw.lines(surface, ink, False, w, 2)
    v = np.asarray(velocity, dtype=float)
    if float(np.linalg.norm(v)) < 0.05:
        return
    (pt,), (ahead,) = camera.project((camera.position + v / np.linalg.norm(v))[None])
    px, py = float(pt[0]) + rect.left, float(pt[1]) + rect.top
    if not bool(ahead) or not rect.inflate(-40, -40).collidepoint(px, py):
        return
    pg.draw.circle(surface, HUD_COLORS["shadow"], (px + 1, py + 1), 8, 2)
    pg.draw.circle(surface, ink, (px, py), 8, 2)
    for sx in (-1, 1):
        _line(pg, surface, ink, (px + sx * 8, py), (px + sx * 20, py), 2)
    _line(pg, surface, ink, (px, py - 8), (px, py - 16), 2)


def _target_marker(pg, surface, text: Text, rect, camera: Camera, world, values: HudValues):
    if values.target >= values.targets:
        return
    t = world.targets[values.target]
    color = HUD_COLORS["target"]
    (pt,), (ahead,) = camera.project(np.asarray(t.center, dtype=float)[None])
    x, y = float(pt[0]) + rect.left, float(pt[1]) + rect.top
    inner = rect.inflate(-70, -150)
    label = f"{values.target + 1}  {values.target_distance:.1f} m"
    if ahead and inner.collidepoint(x, y):
        e = camera.eye(np.asarray(t.center, dtype=float)[None])[0]
        r = max(14.0, camera.focal * float(t.radius) / max(float(e[2]), 1e-3) + 8)
        if r < min(rect.width, rect.height) * 0.4:
            diamond = [(x, y - r), (x + r, y), (x, y + r), (x - r, y)]
            pg.draw.polygon(surface, HUD_COLORS["shadow"], [(a + 1, b + 1) for a, b in diamond], 2)
            pg.draw.polygon(surface, color, diamond, 2)
            _shadowed(text, surface, label, (x, y - r - 4), size=20, color=color, bold=True,
                      anchor="midbottom")  # fmt: skip
        return
    # out of sight: an arrow at the edge pointing to it
    e = camera.eye(np.asarray(t.center, dtype=float)[None])[0]
    dx, dy = float(e[0]), -float(e[1])  # right, down on the screen
    if e[2] > 0:
        dx, dy = x - rect.centerx, y - rect.centery
    n = math.hypot(dx, dy)
    ux, uy = (dx / n, dy / n) if n > 1e-9 else (0.0, 1.0)
    cx, cy = rect.center
    s = min((inner.width / 2) / max(abs(ux), 1e-9), (inner.height / 2) / max(abs(uy), 1e-9))
    ax, ay = cx + ux * s, cy + uy * s
    tip = (ax + ux * 18, ay + uy * 18)
    base = [(ax - uy * 12, ay + ux * 12), (ax + uy * 12, ay - ux * 12)]
    pg.draw.polygon(surface, color, [tip, *base])
    _shadowed(text, surface, label, (ax - ux * 24, ay - uy * 24), size=20, color=color, bold=True,
              anchor="center")  # fmt: skip


def _bar(pg, surface, text: Text, x, y, label: str, value: float, color) -> None:
    _shadowed(text, surface, label, (x, y), size=20)
    frame = pg.Rect(x + 120, y + 4, 150, 13)
    pg.draw.rect(surface, HUD_COLORS["box"], frame)
    pg.draw.rect(surface, HUD_COLORS["ink"], frame, 1)
    fill = frame.inflate(-2, -2)
    fill.width = round(fill.width * min(max(value, 0.0), 1.0))
    if fill.width > 0:
        pg.draw.rect(surface, color, fill)


def _stick_box(pg, surface, text: Text, rect, x, y, label: str, sx: float, sy: float) -> None:
    box = pg.Rect(x, y, 74, 74)
    pg.draw.rect(surface, HUD_COLORS["box"], box)
    pg.draw.rect(surface, HUD_COLORS["ink"], box, 1)
    cx, cy = box.center
    pg.draw.line(surface, (60, 90, 70), (box.left + 3, cy), (box.right - 4, cy))
    pg.draw.line(surface, (60, 90, 70), (cx, box.top + 3), (cx, box.bottom - 4))
    half = 31
    px = cx + half * min(max(sx, -1.0), 1.0)
    py = cy - half * min(max(sy, -1.0), 1.0)
    pg.draw.line(surface, HUD_COLORS["ink"], (cx, cy), (px, py), 2)
    pg.draw.circle(surface, HUD_COLORS["ink"], (px, py), 5)
    _shadowed(text, surface, label, (box.centerx, box.bottom + 2), size=16, anchor="midtop")


def draw_fpv_hud(surface: Any, rect, text: Text, values: HudValues, camera: Camera, world,
                 velocity, *, state=None, hud: bool = False, riskiest=None, title: str = "",
                 hints: str = "") -> None:  # fmt: skip
    """Draw the first-person HUD over the view in ``rect`` of ``surface`` (module notes).

    Parameters
    ----------
    values : HudValues
        The numbers shown (:func:`vsrc.app.view3d.hud_values`).
    camera : Camera
        The view's camera (for the markers' pixels).
    velocity : array_like, shape (3,)
        The robot's velocity [m/s] (the flight-path marker).
    state : InputState, optional
        The sticks (drawn with ``hud``).
    hud : bool
        Show the law's numbers and the sticks.
    riskiest : array_like, shape (3,), optional
        ``q*`` [m]: a red cross where it is.
    """
    pg = text.pg
    lines = values.lines()
    clip = surface.get_clip()
    surface.set_clip(rect)
    x0, xr, y0 = rect.left + 18, rect.right - 18, rect.centery - 70
    status = f"{lines['target']}   {lines['time']}"
    block = max(text.font(20).size(status)[0],
                text.font(22, bold=True).size(title)[0] if title else 0) + 16  # fmt: skip
    _horizon(pg, surface, rect, camera, velocity)
    tape = min(rect.width * 0.3, 360.0, rect.centerx - (x0 + block) - 24)
    _heading_tape(pg, surface, text, rect, camera, values.heading, tape)
    _target_marker(pg, surface, text, rect, camera, world, values)
    if riskiest is not None:
        (q,), (ahead,) = camera.project(np.asarray(riskiest, dtype=float)[None])
        if ahead:
            x, y = float(q[0]) + rect.left, float(q[1]) + rect.top
            for d in (1, -1):
                _line(pg, surface, HUD_COLORS["risk"], (x - 8, y - 8 * d), (x + 8, y + 8 * d), 3)
    _plate(pg, surface, (x0 - 8, y0 - 6, 176, 64))
    _plate(pg, surface, (xr - 168, y0 - 6, 176, 90))
    _shadowed(text, surface, lines["speed"], (x0, y0), size=24, bold=True)
    _shadowed(text, surface, lines["vs"], (x0, y0 + 30), size=22)
    _shadowed(text, surface, lines["altitude"], (xr, y0), size=24, bold=True, anchor="topright")
    _shadowed(text, surface, lines["ceiling"], (xr, y0 + 30), size=22, anchor="topright")
    warn = values.clearance < 0.3
    _shadowed(text, surface, lines["clearance"], (xr, y0 + 56), size=22, anchor="topright",
              color=HUD_COLORS["warn"] if warn else None)  # fmt: skip
    top = rect.top + 10
    _plate(pg, surface, (x0 - 8, top - 4, block, (26 if title else 0) + 52))
    if title:
        _shadowed(text, surface, title, (x0, top), size=22, bold=True)
        top += 26
    _shadowed(text, surface, status, (x0, top), size=20)
    if values.time is None:
        _shadowed(text, surface, "move a stick to start", (x0, top + 24), size=20,
                  color=HUD_COLORS["warn"])  # fmt: skip
    if values.in_target:
        _shadowed(text, surface, "IN TARGET — press the button", (rect.centerx, rect.centery + 60),
                  size=28, bold=True, color=HUD_COLORS["target"], anchor="midtop")  # fmt: skip
    if hud:
        y = rect.bottom - 118
        _plate(pg, surface, (x0 - 8, y - 6, 296, 100))
        _shadowed(text, surface, lines["command"], (x0, y), size=20)
        _bar(pg, surface, text, x0, y + 24, lines["scale_x"], values.scale_x, (40, 150, 240))
        _bar(pg, surface, text, x0, y + 48, lines["scale_y"], values.scale_y, (40, 150, 240))
        _bar(pg, surface, text, x0, y + 72, lines["risk"], values.risk, HUD_COLORS["risk"])
        if state is not None:
            bx = rect.right - 18 - 74 * 2 - 14
            by = rect.bottom - 118
            _stick_box(pg, surface, text, rect, bx, by, "yaw / climb", -state.yaw, state.climb)
            _stick_box(pg, surface, text, rect, bx + 88, by, "right / fwd", state.stick[0],
                       state.stick[1])  # fmt: skip
    if hints:
        _shadowed(text, surface, hints, (rect.centerx, rect.bottom - 8), size=16,
                  color=(200, 230, 210), anchor="midbottom")  # fmt: skip
    surface.set_clip(clip)


def draw_hud_panel(surface: Any, rect, text: Text, values: HudValues, *, hud: bool = False,
                   title: str = "", hints: str = "") -> None:  # fmt: skip
    """The overhead view's side panel: the same numbers as the first-person HUD, as text."""
    pg = text.pg
    pg.draw.rect(surface, COLORS["panel"], rect)
    pg.draw.line(surface, COLORS["panel_edge"], rect.topleft, rect.bottomleft, 1)
    lines = values.lines()
    x, y = rect.left + 18, rect.top + 16
    if title:
        for part in text.wrap(title, 26, rect.width - 30, bold=True):
            text.blit(surface, part, (x, y), size=26, bold=True)
            y += 30
    rows = [lines["target"], lines["time"], "", lines["speed"], lines["vs"], lines["heading"],
            lines["altitude"], lines["ceiling"], lines["clearance"]]  # fmt: skip
    if values.time is None:
        rows.insert(2, "move a stick to start")
    if values.in_target:
        rows.insert(2, "IN TARGET: press the button")
    if hud:
        rows += ["", lines["command"], lines["scale_x"], lines["scale_y"], lines["risk"]]
    for row in rows:
        if row:
            text.blit(
                surface,
                row,
                (x, y),
                size=22,
                color=COLORS["banner"] if row.startswith("IN TARGET") else COLORS["text"],
            )
        y += 26
    if hints:
        for part in reversed(text.wrap(hints, 18, rect.width - 30)):
            text.blit(surface, part, (x, rect.bottom - 12), size=18, color=COLORS["muted"],
                      anchor="bottomleft")  # fmt: skip
            rect = rect.copy()
            rect.height -= 22
