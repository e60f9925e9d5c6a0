"""The questionnaires of a study session: NASA-TLX and the three rankings (docs/method.md §10).

Both forms are screens for :class:`vsrc.app.fly.Display` and can be filled with
the mouse, the keyboard or the joystick:

=============  =======================================  ==============================
               NASA-TLX                                 ranking
=============  =======================================  ==============================
choose row     Up/Down, W/S, Tab, stick forward/back    Up/Down, W/S, Tab, stick
change         Left/Right, A/D, stick left/right (±5)   —
confirm        Enter, Space, the button: next row;      Enter, Space, the button: give
               on "Continue": done                      the method the next rank (again:
                                                        take it back); "Continue": done
mouse          click or drag on a scale                 click a method, then "Continue"
=============  =======================================  ==============================

A scale starts unmarked (the first change puts it at 50); the form is done only when
all six are marked. Values are whole multiples of 5 in [0, 100]. The ranking lists
the methods only as "Method 1" … "Method k" (their presentation order).
"""

from __future__ import annotations

from typing import Any

from vsrc.app.render import COLORS
from vsrc.study.questionnaires import (
    RANKING_PROMPTS,
    RANKING_QUESTIONS,
    TLX_PROMPTS,
    TLX_SCALES,
)

__all__ = [
    "RANKING_PROMPTS",
    "RANKING_QUESTIONS",
    "TLX_PROMPTS",
    "TLX_SCALES",
    "RankingForm",
    "TlxForm",
]

STEP: int = 5
"""TLX resolution: values are multiples of 5 in [0, 100]."""

_STICK_ON = 0.6  # stick deflection that counts as a push in the forms
_REPEAT_FIRST = 0.45  # [s] from a push to its first repeat
_REPEAT_NEXT = 0.15  # [s] between repeats while the stick is held


class _Nav:
    """Turns a stick held beyond ±0.6 into repeated steps, like a held arrow key."""

    def __init__(self) -> None:
        self._dir = (0, 0)
        self._next = 0.0

    def steps(self, stick: tuple[float, float], now: float) -> tuple[int, int]:
        d = (
            1 if stick[0] > _STICK_ON else -1 if stick[0] < -_STICK_ON else 0,
            1 if stick[1] > _STICK_ON else -1 if stick[1] < -_STICK_ON else 0,
        )
        if d == (0, 0):
            self._dir = d
            return d
        if d != self._dir:
            self._dir, self._next = d, now + _REPEAT_FIRST
            return d
        if now >= self._next:
            self._next = now + _REPEAT_NEXT
            return d
        return (0, 0)


class _Form:
    """What both forms share: keys, stick, button and the Display protocol."""

    n_rows: int

    def __init__(self) -> None:
        self.done = False
        self.selected = 0
        self.display: Any = None
        self._nav = _Nav()
        self._armed = False
        self._now = 0.0

    def start(self, display: Any, now: float) -> None:
        self.display = display
        self._now = now
        self._armed = False

    # subclass hooks
    def _change(self, step: int) -> None:
        pass

    def _confirm(self) -> None:
        pass

    def _click(self, pos: tuple[int, int], drag: bool) -> None:
        pass

    def _move(self, step: int) -> None:
        self.selected = min(max(self.selected + step, 0), self.n_rows - 1)

    def handle_event(self, event: Any) -> bool:
        pg = self.display.pg
        if event.type == pg.KEYDOWN:
            key = event.key
            if key in (pg.K_UP, pg.K_w):
                self._move(-1)
            elif key in (pg.K_DOWN, pg.K_s, pg.K_TAB):
                self._move(+1)
            elif key in (pg.K_LEFT, pg.K_a):
                self._change(-1)
            elif key in (pg.K_RIGHT, pg.K_d):
                self._change(+1)
            elif key in (pg.K_RETURN, pg.K_KP_ENTER, pg.K_SPACE):
                self._confirm()
            else:
                return False
            return True
        if event.type == pg.MOUSEBUTTONDOWN and event.button == 1:
            self._click(event.pos, drag=False)
            return True
        if event.type == pg.MOUSEMOTION and event.buttons and event.buttons[0]:
            self._click(event.pos, drag=True)
            return True
        return False

    def update(self, now: float) -> None:
        self._now = now
        state = self.display.inputs.read(now)
        dx, dy = self._nav.steps(state.stick, now)
        if dy:
            self._move(-dy)  # stick forward = up the list
        if dx:
            self._change(dx)
        if not state.button:
            self._armed = True
        elif self._armed:
            self._armed = False
            self._confirm()


class TlxForm(_Form):
    """NASA-TLX (raw): six subscales rated 0–100 in steps of 5.

    Parameters
    ----------
    label : str
        The method as the subject knows it, e.g. ``"Method 2"``.

    Attributes
    ----------
    values : dict of str to int or None
        The ratings so far, keyed by :data:`TLX_SCALES` (None: not marked yet).
    result : dict of str to int or None
        The six ratings once the form is done.
    """

    n_rows = len(TLX_SCALES) + 1  # the scales, then "Continue"

    def __init__(self, label: str) -> None:
        super().__init__()
        self.label = label
        self.values: dict[str, int | None] = dict.fromkeys(TLX_SCALES)
        self.result: dict[str, int] | None = None
        self._bars: list[Any] = []
        self._button: Any = None

    @property
    def complete(self) -> bool:
        """Every scale is marked."""
        return all(v is not None for v in self.values.values())

    def _change(self, step: int) -> None:
        if self.selected >= len(TLX_SCALES):
            return
        scale = TLX_SCALES[self.selected]
        v = self.values[scale]
        self.values[scale] = 50 if v is None else min(max(v + step * STEP, 0), 100)

    def _confirm(self) -> None:
        if self.selected < len(TLX_SCALES):
            self.selected += 1
        elif self.complete:
            self.result = {k: int(v) for k, v in self.values.items()}
            self.done = True
        else:  # go to the first unmarked scale
            self.selected = next(i for i, k in enumerate(TLX_SCALES) if self.values[k] is None)

    def _click(self, pos: tuple[int, int], drag: bool) -> None:
        for i, bar in enumerate(self._bars):
            if bar.inflate(24, 30).collidepoint(pos):
                fraction = min(max((pos[0] - bar.left) / bar.width, 0.0), 1.0)
                self.values[TLX_SCALES[i]] = int(round(fraction * 100 / STEP) * STEP)
                self.selected = i
                return
        if not drag and self._button is not None and self._button.collidepoint(pos):
            self.selected = len(TLX_SCALES)
            self._confirm()

    def draw(self, surface: Any) -> None:
        pg, text = self.display.pg, self.display.text
        surface.fill(COLORS["screen"])
        w, h = surface.get_size()
        card = pg.Rect(40, 20, w - 80, h - 40)
        pg.draw.rect(surface, COLORS["card"], card, border_radius=14)
        text.blit(surface, f"How was flying with {self.label}?", (card.left + 32, card.top + 18),
                  size=34, bold=True)  # fmt: skip
        text.blit(
            surface,
            "Rate each scale (NASA-TLX). Arrows or stick: choose and set; Enter or the "
            "button: next; mouse: click the scale.",
            (card.left + 32, card.top + 62),
            size=21,
            color=COLORS["muted"],
        )
        top = card.top + 98
        row_h = (card.bottom - 80 - top) // len(TLX_SCALES)
        bar_left = card.left + 470
        bar_w = card.right - 110 - bar_left
        self._bars = []
        for i, scale in enumerate(TLX_SCALES):
            title, question, low, high = TLX_PROMPTS[scale]
            row = pg.Rect(card.left + 12, top + i * row_h, card.width - 24, row_h - 4)
            if i == self.selected:
                pg.draw.rect(surface, COLORS["select"], row, border_radius=8)
            text.blit(surface, title, (row.left + 20, row.top + 8), size=25, bold=True)
            for j, line in enumerate(text.wrap(question, 19, bar_left - row.left - 50)[:2]):
                text.blit(surface, line, (row.left + 20, row.top + 36 + 20 * j), size=19,
                          color=COLORS["muted"])  # fmt: skip
            bar = pg.Rect(bar_left, row.top + row_h // 2 - 6, bar_w, 4)
            self._bars.append(bar)
            pg.draw.rect(surface, COLORS["panel_edge"], bar)
            for k in range(0, 101, STEP):
                x = bar.left + bar.width * k / 100
                tall = 14 if k in (0, 50, 100) else 7
                pg.draw.line(surface, COLORS["muted"], (x, bar.centery - tall),
                             (x, bar.centery + tall), 1)  # fmt: skip
            text.blit(surface, low, (bar.left, bar.centery + 16), size=18,
                      color=COLORS["muted"])  # fmt: skip
            text.blit(surface, high, (bar.right, bar.centery + 16), size=18,
                      color=COLORS["muted"], anchor="topright")  # fmt: skip
            value = self.values[scale]
            if value is None:
                text.blit(surface, "—", (bar.right + 50, bar.centery), size=24,
                          color=COLORS["muted"], anchor="center")  # fmt: skip
            else:
                x = bar.left + bar.width * value / 100
                pg.draw.circle(surface, COLORS["accent"], (x, bar.centery), 10)
                text.blit(surface, str(value), (bar.right + 50, bar.centery), size=26,
                          bold=True, anchor="center")  # fmt: skip
        self._button = _draw_button(
            pg, text, surface, (card.centerx, card.bottom - 40), "Continue",
            enabled=self.complete, selected=self.selected == len(TLX_SCALES),
            note=None if self.complete else "Mark all six scales to continue",
        )  # fmt: skip


class RankingForm(_Form):
    """Order the methods for one question: each confirm gives the next rank.

    Parameters
    ----------
    question : str
        One of :data:`RANKING_QUESTIONS`.
    labels : sequence of str
        The methods as the subject knows them (``"Method 1"`` …), in presentation order.

    Attributes
    ----------
    order : list of int
        Indices into ``labels``, best first, as chosen so far.
    result : dict of int to int or None
        ``{label index: rank}`` (rank 1 = best) once the form is done.
    """

    def __init__(self, question: str, labels: list[str] | tuple[str, ...]) -> None:
        super().__init__()
        if question not in RANKING_PROMPTS:
            raise ValueError(f"question must be one of {RANKING_QUESTIONS}, got {question!r}")
        self.question = question
        self.labels = list(labels)
        self.n_rows = len(self.labels) + 1  # the methods, then "Continue"
        self.order: list[int] = []
        self.result: dict[int, int] | None = None
        self._rows: list[Any] = []
        self._button: Any = None

    @property
    def complete(self) -> bool:
        return len(self.order) == len(self.labels)

    def _toggle(self, i: int) -> None:
        if i in self.order:
            self.order.remove(i)
        else:
            self.order.append(i)

    def _confirm(self) -> None:
        if self.selected < len(self.labels):
            self._toggle(self.selected)
            if self.complete:
                self.selected = len(self.labels)
            else:  # move on to the next method not yet ranked
                free = [i for i in range(len(self.labels)) if i not in self.order]
                later = [i for i in free if i > self.selected]
                self.selected = (later or free)[0]
        elif self.complete:
            self.result = {i: rank for rank, i in enumerate(self.order, start=1)}
            self.done = True

    def _click(self, pos: tuple[int, int], drag: bool) -> None:
        if drag:
            return
        for i, row in enumerate(self._rows):
            if row.collidepoint(pos):
                self.selected = i
                self._toggle(i)
                return
        if self._button is not None and self._button.collidepoint(pos):
            self.selected = len(self.labels)
            self._confirm()

    def draw(self, surface: Any) -> None:
        pg, text = self.display.pg, self.display.text
        surface.fill(COLORS["screen"])
        w, h = surface.get_size()
        card = pg.Rect(40, 20, w - 80, h - 40)
        pg.draw.rect(surface, COLORS["card"], card, border_radius=14)
        n = RANKING_QUESTIONS.index(self.question) + 1
        text.blit(surface, f"Question {n} of {len(RANKING_QUESTIONS)}",
                  (card.left + 32, card.top + 18), size=22, color=COLORS["muted"])  # fmt: skip
        y = card.top + 48
        for line in text.wrap(RANKING_PROMPTS[self.question], 30, card.width - 64, bold=True):
            text.blit(surface, line, (card.left + 32, y), size=30, bold=True)
            y += 38
        text.blit(
            surface,
            "Arrows or stick: choose; Enter or the button: give the next rank (again: take "
            "it back); mouse: click.",
            (card.left + 32, y + 6),
            size=21,
            color=COLORS["muted"],
        )
        top = y + 48
        row_h = min(64, (card.bottom - 100 - top) // max(1, len(self.labels)))
        self._rows = []
        for i, label in enumerate(self.labels):
            row = pg.Rect(card.centerx - 260, top + i * row_h, 520, row_h - 8)
            self._rows.append(row)
            ranked = i in self.order
            fill = COLORS["select"] if i == self.selected else COLORS["panel"]
            pg.draw.rect(surface, fill, row, border_radius=10)
            edge = COLORS["accent"] if i == self.selected else COLORS["panel_edge"]
            pg.draw.rect(surface, edge, row, width=2, border_radius=10)
            badge = pg.Rect(0, 0, row.height - 14, row.height - 14)
            badge.midleft = (row.left + 12, row.centery)
            if ranked:
                pg.draw.rect(surface, COLORS["accent"], badge, border_radius=8)
                text.blit(surface, str(self.order.index(i) + 1), badge.center, size=26,
                          bold=True, color=(255, 255, 255), anchor="center")  # fmt: skip
            else:
                pg.draw.rect(surface, COLORS["panel_edge"], badge, width=2, border_radius=8)
            text.blit(surface, label, (badge.right + 20, row.centery), size=28,
                      bold=ranked, anchor="midleft")  # fmt: skip
        self._button = _draw_button(
            pg, text, surface, (card.centerx, card.bottom - 40), "Continue",
            enabled=self.complete, selected=self.selected == len(self.labels),
            note=None if self.complete else "Rank every method to continue",
        )  # fmt: skip


def _draw_button(pg, text, surface, center, label, *, enabled, selected, note) -> Any:
    rect = pg.Rect(0, 0, 240, 50)
    rect.center = center
    fill = COLORS["accent"] if enabled else COLORS["panel_edge"]
    pg.draw.rect(surface, fill, rect, border_radius=10)
    if selected:
        pg.draw.rect(surface, COLORS["text"], rect.inflate(8, 8), width=3, border_radius=13)
    text.blit(surface, label, rect.center, size=28, bold=True, color=(255, 255, 255),
              anchor="center")  # fmt: skip
    if note:
        text.blit(surface, note, (rect.right + 24, rect.centery), size=20,
                  color=COLORS["muted"], anchor="midleft")  # fmt: skip
    return rect
