"""The screens a subject answers in a session (docs/app.md, docs/method.md §10).

* :class:`ConsentScreen` — the consent text, scrollable; Y / *I agree* (once the end
  was shown), N / *I do not agree*;
* :class:`DemographicsForm` — the demographics items, one single choice a page, an
  optional typed ``other``;
* :class:`TlxForm` — NASA-TLX (raw): six unlabelled 21-tick scales;
* :class:`CommentForm` — a free-text comment (empty allowed);
* :class:`RankingForm` — the methods in order, for one question.

Each is a screen for :class:`vsrc.app.fly.Display` and can be answered with the
keyboard, the mouse and (but for typing and consent) the joystick:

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

A TLX scale starts unmarked (the first change puts the mark on the middle tick); the
form is done only when all six are marked. It shows no numbers — ticks and the NASA
form's anchors only — but stores whole multiples of 5 in [0, 100] (tick *i* of 0…20
is 5·*i*). The ranking lists the methods only as "Method 1" … "Method k" (their
presentation order). The screens that take typed text (:class:`CommentForm`, and
:class:`DemographicsForm` while ``other`` is chosen) set ``takes_text``: the display
then lets Q through as a letter and pauses only on Esc.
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
    "CommentForm",
    "ConsentScreen",
    "DemographicsForm",
    "RankingForm",
    "TlxForm",
    "wrap_text",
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
        self._swallow = ""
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
            "Mark each scale where it fits. Left/Right or the stick: move the mark; "
            "Up/Down: choose the scale; Enter or the button: next. Or click on the scale.",
            (card.left + 32, card.top + 62),
            size=21,
            color=COLORS["muted"],
        )
        top = card.top + 98
        row_h = (card.bottom - 80 - top) // len(TLX_SCALES)
        bar_left = card.left + 470
        bar_w = card.right - 90 - bar_left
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
            bar = pg.Rect(bar_left, row.top + row_h // 2 - 8, bar_w, 3)
            self._bars.append(bar)
            _draw_scale(pg, surface, bar, self.values[scale])
            text.blit(surface, low, (bar.left, bar.centery + 18), size=18,
                      color=COLORS["muted"], anchor="midtop")  # fmt: skip
            text.blit(surface, high, (bar.right, bar.centery + 18), size=18,
                      color=COLORS["muted"], anchor="midtop")  # fmt: skip
            mark = (bar.right + 45, bar.centery)
            if self.values[scale] is None:
                pg.draw.circle(surface, COLORS["panel_edge"], mark, 9, 2)
            else:
                _draw_check(pg, surface, mark, COLORS["accent"])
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


def _draw_scale(pg, surface, bar, value: int | None) -> None:
    """A NASA-TLX line: 21 ticks (0, 5, … 100; the ends and the middle taller), no
    numbers, and the subject's mark (a filled disc on its tick) once there is one."""
    pg.draw.rect(surface, COLORS["text"], bar)
    for k in range(0, 101, STEP):
        x = round(bar.left + bar.width * k / 100)
        tall = 15 if k in (0, 50, 100) else 9
        pg.draw.line(surface, COLORS["text"], (x, bar.centery - tall), (x, bar.centery), 2)
    if value is not None:
        x = round(bar.left + bar.width * value / 100)
        pg.draw.line(surface, COLORS["accent"], (x, bar.centery - 20), (x, bar.centery + 8), 4)
        pg.draw.circle(surface, COLORS["accent"], (x, bar.centery), 9)


def _draw_check(pg, surface, center, color) -> None:
    """A check mark (drawn, not a glyph: every font has it then)."""
    x, y = center
    pg.draw.lines(surface, color, False, [(x - 9, y), (x - 3, y + 7), (x + 10, y - 8)], 4)


def _draw_button(pg, text, surface, center, label, *, enabled, selected, note, width=240,
                 fill=None) -> Any:  # fmt: skip
    rect = pg.Rect(0, 0, width, 50)
    rect.center = center
    fill = (fill or COLORS["accent"]) if enabled else COLORS["panel_edge"]
    pg.draw.rect(surface, fill, rect, border_radius=10)
    if selected:
        pg.draw.rect(surface, COLORS["text"], rect.inflate(8, 8), width=3, border_radius=13)
    text.blit(surface, label, rect.center, size=28, bold=True, color=(255, 255, 255),
              anchor="center")  # fmt: skip
    if note:
        text.blit(surface, note, (rect.right + 24, rect.centery), size=20,
                  color=COLORS["muted"], anchor="midleft")  # fmt: skip
    return rect


# --- text ------------------------------------------------------------------------------------


def wrap_text(text_obj: Any, value: str, size: int, width: int) -> list[str]:
    """Split typed text into lines no wider than ``width`` [px], breaking inside a word
    that is wider than a line on its own; spaces are kept as typed."""
    font = text_obj.font(size)
    lines: list[str] = []
    for paragraph in value.split("\n"):
        line = ""
        for word in paragraph.split(" "):
            trial = f"{line} {word}" if line else word
            if font.size(trial)[0] <= width:
                line = trial
                continue
            if line:
                lines.append(line)
            line = ""
            while font.size(word)[0] > width:  # hard break a very long word
                n = next(i for i in range(1, len(word) + 1) if font.size(word[:i])[0] > width)
                lines.append(word[: max(1, n - 1)])
                word = word[max(1, n - 1) :]
            line = word
        lines.append(line)
    return lines


class _TextField:
    """What a subject types: TEXTINPUT adds, Backspace removes, at most ``limit`` chars."""

    def __init__(self, limit: int) -> None:
        self.value = ""
        self.limit = limit

    def handle(self, event: Any, pg: Any) -> bool:
        """Take a TEXTINPUT or Backspace; True when the event was one."""
        if event.type == pg.TEXTINPUT:
            add = "".join(c for c in event.text if c.isprintable())
            self.value = (self.value + add)[: self.limit]
            return True
        if event.type == pg.KEYDOWN and event.key == pg.K_BACKSPACE:
            if event.mod & (pg.KMOD_CTRL | pg.KMOD_ALT):  # a word at a time
                self.value = self.value.rstrip()
                cut = self.value.rfind(" ")
                self.value = self.value[: cut + 1] if cut >= 0 else ""
            else:
                self.value = self.value[:-1]
            return True
        return False

    def draw(self, surface: Any, text: Any, rect: Any, now: float, *, size: int = 24,
             active: bool = True, placeholder: str = "") -> None:  # fmt: skip
        pg = text.pg
        pg.draw.rect(surface, COLORS["card"], rect, border_radius=8)
        edge = COLORS["accent"] if active else COLORS["panel_edge"]
        pg.draw.rect(surface, edge, rect, width=2, border_radius=8)
        line_h = round(size * 1.3)
        inner = rect.inflate(-24, -16)
        lines = wrap_text(text, self.value, size, inner.width - 6)
        rows = max(1, inner.height // line_h)
        shown = lines[-rows:]  # the end of a long text stays in view
        if rows == 1:  # a one-line field: the line in the middle
            inner.top = rect.centery - line_h // 2
        glyphs = text.font(size).get_height()
        pad = (line_h - glyphs) // 2  # each line centred in its row
        if not self.value and placeholder:
            text.blit(surface, placeholder, (inner.left, inner.top + pad), size=size,
                      color=COLORS["muted"])  # fmt: skip
        for j, line in enumerate(shown):
            if line:
                text.blit(surface, line, (inner.left, inner.top + pad + j * line_h), size=size)
        if active and (now % 1.0) < 0.6:  # the caret, blinking
            last = shown[-1] if shown else ""
            x = inner.left + text.font(size).size(last)[0] + 2
            y = inner.top + pad + (len(shown) - 1) * line_h
            pg.draw.line(surface, COLORS["text"], (x, y + 1), (x, y + glyphs - 1), 2)


class CommentForm:
    """A free-text comment: type, then Enter (or the Submit button) — empty is allowed.

    Q types a q here (only Esc pauses the session). Every key goes to the text, none
    moves the stick; the joystick's button submits too (so a joystick-only subject can
    go on with an empty comment).

    Parameters
    ----------
    title : str
        E.g. ``"Any comments on Method 2?"``.
    prompt : str
        The line under it.

    Attributes
    ----------
    result : str or None
        The comment once submitted (surrounding spaces removed).
    """

    takes_text = True

    def __init__(self, title: str, prompt: str = "") -> None:
        from vsrc.app.intake import MAX_TEXT

        self.title = title
        self.prompt = prompt
        self.field = _TextField(MAX_TEXT)
        self.done = False
        self.result: str | None = None
        self.display: Any = None
        self._armed = False
        self._now = 0.0
        self._button: Any = None

    def start(self, display: Any, now: float) -> None:
        self.display = display
        self._now = now
        self._armed = False
        display.pg.key.start_text_input()

    def _submit(self) -> None:
        self.result = self.field.value.strip()
        self.done = True
        self.display.pg.key.stop_text_input()

    def handle_event(self, event: Any) -> bool:
        pg = self.display.pg
        if event.type == pg.KEYDOWN and event.key in (pg.K_RETURN, pg.K_KP_ENTER):
            self._submit()
            return True
        if self.field.handle(event, pg):
            return True
        if event.type == pg.MOUSEBUTTONDOWN and event.button == 1:
            if self._button is not None and self._button.collidepoint(event.pos):
                self._submit()
            return True
        return event.type in (pg.KEYDOWN, pg.KEYUP)  # no key moves the stick here

    def update(self, now: float) -> None:
        self._now = now
        state = self.display.inputs.read(now)
        if not state.button:
            self._armed = True
        elif self._armed:
            self._armed = False
            self._submit()

    def draw(self, surface: Any) -> None:
        pg, text = self.display.pg, self.display.text
        surface.fill(COLORS["screen"])
        w, h = surface.get_size()
        card = pg.Rect(40, 20, w - 80, h - 40)
        pg.draw.rect(surface, COLORS["card"], card, border_radius=14)
        y = card.top + 28
        for line in text.wrap(self.title, 34, card.width - 64, bold=True):
            text.blit(surface, line, (card.left + 32, y), size=34, bold=True)
            y += 42
        for line in text.wrap(self.prompt, 23, card.width - 64):
            text.blit(surface, line, (card.left + 32, y + 4), size=23, color=COLORS["muted"])
            y += 30
        box = pg.Rect(card.left + 32, y + 24, card.width - 64, card.bottom - 120 - (y + 24))
        self.field.draw(surface, text, box, self._now, size=26,
                        placeholder="Type here, or leave it empty.")  # fmt: skip
        n = len(self.field.value)
        text.blit(surface, f"{n} / {self.field.limit}", (box.right, box.bottom + 8), size=17,
                  color=COLORS["muted"], anchor="topright")  # fmt: skip
        self._button = _draw_button(
            pg, text, surface, (card.centerx, card.bottom - 48), "Submit", enabled=True,
            selected=False, note="Enter: submit (an empty comment is fine)",
        )  # fmt: skip


# --- consent ---------------------------------------------------------------------------------


_CONSENT_SIZES = {"h1": (32, True, 42), "h2": (27, True, 36), "p": (24, False, 32),
                  "li": (24, False, 32)}  # fmt: skip
"""Per block kind: font size, bold, line height [px]."""


class ConsentScreen:
    """The consent text, wrapped and scrollable, with "I agree" and "I do not agree".

    The subject reads the researcher's text (:func:`vsrc.app.intake.load_consent`) and
    answers with a key or a button: **Y** or *I agree* accepts — only once the end of
    the text has been on the screen, so the decision follows the whole text — and
    **N** or *I do not agree* refuses, at any time. Tab or Left/Right choose a
    button, Enter presses the chosen one (none at first, so a stray Enter decides
    nothing); a click presses one. The joystick scrolls but decides nothing.

    Scrolling: Up/Down (a line), Page Up/Page Down and Space (a page), Home/End, the
    mouse wheel, the stick forward/back.

    Parameters
    ----------
    consent : vsrc.app.intake.Consent

    Attributes
    ----------
    result : {"accepted", "refused"} or None
    seen_end : bool
        The end of the text has been shown.
    """

    _LINE = 40  # [px] one arrow key's scroll
    _STICK_SPEED = 700.0  # [px/s] the scroll at full stick

    def __init__(self, consent: Any) -> None:
        from vsrc.app.intake import consent_blocks

        self.consent = consent
        self.blocks = consent_blocks(consent.text)
        self.done = False
        self.result: str | None = None
        self.selected: int | None = None  # 0: agree, 1: do not agree
        self.scroll = 0.0
        self.seen_end = False
        self.display: Any = None
        self._layout: tuple[int, list[tuple[int, str, int, bool, int]], int] | None = None
        self._view: Any = None
        self._buttons: list[Any] = []
        self._now = 0.0
        self._page = 400
        self._nudge = -10.0  # [s] when the subject last tried to agree too early

    def start(self, display: Any, now: float) -> None:
        self.display = display
        self._now = now

    def _decide(self, choice: int) -> None:
        if choice == 0 and not self.seen_end:
            self._nudge = self._now
            return
        self.result = "accepted" if choice == 0 else "refused"
        self.done = True

    def _scroll_by(self, dy: float) -> None:
        self.scroll += dy

    def handle_event(self, event: Any) -> bool:
        pg = self.display.pg
        if event.type == pg.KEYDOWN:
            key = event.key
            steps = {pg.K_UP: -self._LINE, pg.K_DOWN: self._LINE, pg.K_PAGEUP: -self._page,
                     pg.K_PAGEDOWN: self._page, pg.K_SPACE: self._page,
                     pg.K_HOME: -1e9, pg.K_END: 1e9}  # fmt: skip
            if key in steps:
                self._scroll_by(steps[key])
            elif key == pg.K_y:
                self._decide(0)
            elif key == pg.K_n:
                self._decide(1)
            elif key in (pg.K_TAB, pg.K_LEFT, pg.K_RIGHT):
                self.selected = 0 if self.selected is None else 1 - self.selected
            elif key in (pg.K_RETURN, pg.K_KP_ENTER) and self.selected is not None:
                self._decide(self.selected)
            return True
        if event.type == pg.MOUSEWHEEL:
            self._scroll_by(-event.y * 3 * self._LINE)
            return True
        if event.type == pg.MOUSEBUTTONDOWN and event.button == 1:
            for i, rect in enumerate(self._buttons):
                if rect.collidepoint(event.pos):
                    self.selected = i
                    self._decide(i)
            return True
        return event.type == pg.KEYUP

    def update(self, now: float) -> None:
        dt = max(0.0, now - self._now)
        self._now = now
        state = self.display.inputs.read(now)
        y = state.stick[1]
        if abs(y) > 0.2:
            self._scroll_by(-y * self._STICK_SPEED * dt)

    def _lines(self, width: int) -> tuple[list[tuple[int, str, int, bool, int]], int]:
        """Every line to draw: (y, text, size, bold, x offset), and the text's height [px]."""
        if self._layout is not None and self._layout[0] == width:
            return self._layout[1], self._layout[2]
        text = self.display.text
        lines = []
        y = 0
        for n, (kind, content) in enumerate(self.blocks):
            size, bold, height = _CONSENT_SIZES[kind]
            indent = 28 if kind == "li" else 0
            if kind in ("h1", "h2") and n:
                y += 10
            for j, line in enumerate(text.wrap(content, size, width - indent, bold=bold)):
                if kind == "li" and j == 0:
                    lines.append((y, "•", size, False, 6))
                lines.append((y, line, size, bold, indent))
                y += height
            y += 6 if kind == "li" else 14
        self._layout = (width, lines, y)
        return lines, y

    def draw(self, surface: Any) -> None:
        pg, text = self.display.pg, self.display.text
        surface.fill(COLORS["screen"])
        w, h = surface.get_size()
        card = pg.Rect(40, 20, w - 80, h - 40)
        pg.draw.rect(surface, COLORS["card"], card, border_radius=14)
        text.blit(surface, "Information and consent", (card.left + 32, card.top + 16), size=22,
                  color=COLORS["muted"], bold=True)  # fmt: skip
        width = min(card.width - 110, 900)  # [px] lines of 80-100 characters read best
        view = self._view = pg.Rect(card.centerx - width // 2 - 11, card.top + 52, width,
                                    card.height - 52 - 124)  # fmt: skip
        for y in (view.top - 6, view.bottom + 6):
            pg.draw.line(surface, COLORS["panel_edge"], (card.left + 20, y), (card.right - 20, y))
        lines, height = self._lines(view.width)
        self._page = max(self._LINE, view.height - self._LINE)
        top = max(0.0, height - view.height + 16)
        self.scroll = min(max(self.scroll, 0.0), top)
        if self.scroll >= top - 1:
            self.seen_end = True
        surface.set_clip(view)
        for y, line, size, bold, x in lines:
            y_px = view.top + 8 + y - round(self.scroll)
            if view.top - 50 < y_px < view.bottom + 10:
                text.blit(surface, line, (view.left + x, y_px), size=size, bold=bold)
        surface.set_clip(None)
        hint = "Please read this carefully."
        if top > 0:
            hint += " Arrow keys, Page Up/Down, the mouse wheel or the stick: scroll."
        text.blit(surface, hint, (card.right - 32, card.top + 18), size=19,
                  color=COLORS["muted"], anchor="topright")  # fmt: skip
        if top > 0:  # the scroll bar
            track = pg.Rect(view.right + 14, view.top, 8, view.height)
            pg.draw.rect(surface, COLORS["panel"], track, border_radius=4)
            knob_h = max(30, round(track.height * view.height / (height + 16)))
            knob_y = track.top + round((track.height - knob_h) * self.scroll / top)
            pg.draw.rect(surface, COLORS["muted"], (track.left, knob_y, 8, knob_h),
                         border_radius=4)  # fmt: skip
        y = card.bottom - 44
        agree = _draw_button(
            pg, text, surface, (card.centerx - 170, y), "I agree  (Y)", enabled=self.seen_end,
            selected=self.selected == 0, note=None, width=300,
        )  # fmt: skip
        refuse = _draw_button(
            pg, text, surface, (card.centerx + 170, y), "I do not agree  (N)", enabled=True,
            selected=self.selected == 1, note=None, width=300, fill=COLORS["muted"],
        )  # fmt: skip
        self._buttons = [agree, refuse]
        if not self.seen_end:
            color = COLORS["banner"] if self._now - self._nudge < 1.5 else COLORS["muted"]
            text.blit(surface, "Scroll to the end of the text to agree.",
                      (card.centerx, view.bottom + 12), size=19, color=color,
                      anchor="midtop")  # fmt: skip


# --- demographics ----------------------------------------------------------------------------


class DemographicsForm:
    """The demographics questions, one item a page (:class:`vsrc.app.intake.Demographics`).

    =============  ============================================================
    choose         Up/Down, the number keys 1–9, the stick forward/back, a click
    type           on the ``other`` choice: type; Backspace removes a letter
    next           Enter, the button, *Next* (once the item is answered)
    back           Left (not while typing), Page Up, the stick left, *Back*
    =============  ============================================================

    Every item must be answered; ``other`` needs a typed answer.

    Parameters
    ----------
    form : vsrc.app.intake.Demographics

    Attributes
    ----------
    page : int
        The item shown (index into ``form.items``).
    chosen : dict of str to int
        The option chosen per item id (index into ``item.options``).
    result : dict of str to (str, str) or None
        Once done: per item id, the answer's label and the typed text ("" unless
        ``other``).
    """

    def __init__(self, form: Any) -> None:
        from vsrc.app.intake import MAX_TEXT

        self.form = form
        self.page = 0
        self.chosen: dict[str, int] = {}
        self.texts = {item.id: _TextField(min(MAX_TEXT, 200)) for item in form.items}
        self.done = False
        self.result: dict[str, tuple[str, str]] | None = None
        self.display: Any = None
        self._nav = _Nav()
        self._armed = False
        self._now = 0.0
        self._rows: list[Any] = []
        self._next: Any = None
        self._back: Any = None
        self._nudge = -10.0
        self._swallow = ""

    @property
    def item(self) -> Any:
        return self.form.items[self.page]

    def _on_other(self) -> bool:
        item = self.item
        return item.other is not None and self.chosen.get(item.id) == len(item.options) - 1

    @property
    def takes_text(self) -> bool:
        """The ``other`` choice is chosen: keys type (Q too)."""
        return self._on_other()

    @property
    def answered(self) -> bool:
        """The item shown has an answer (``other``: with some text)."""
        if self.item.id not in self.chosen:
            return False
        return not self._on_other() or bool(self.texts[self.item.id].value.strip())

    def start(self, display: Any, now: float) -> None:
        self.display = display
        self._now = now
        self._armed = False
        display.pg.key.start_text_input()

    def _choose(self, i: int) -> None:
        self.chosen[self.item.id] = min(max(i, 0), len(self.item.options) - 1)

    def _step(self, d: int) -> None:
        current = self.chosen.get(self.item.id)
        self._choose(0 if current is None and d > 0 else (current or 0) + d)

    def _forward(self) -> None:
        if not self.answered:
            self._nudge = self._now
            return
        if self.page + 1 < len(self.form.items):
            self.page += 1
            return
        self.result = {}
        for item in self.form.items:
            i = self.chosen[item.id]
            other = item.other is not None and i == len(item.options) - 1
            self.result[item.id] = (item.options[i],
                                    self.texts[item.id].value.strip() if other else "")  # fmt: skip
        self.done = True
        self.display.pg.key.stop_text_input()

    def _backward(self) -> None:
        self.page = max(0, self.page - 1)

    def handle_event(self, event: Any) -> bool:
        pg = self.display.pg
        if event.type == pg.KEYDOWN:
            key = event.key
            if key in (pg.K_RETURN, pg.K_KP_ENTER):
                self._forward()
            elif key == pg.K_UP:
                self._step(-1)
            elif key in (pg.K_DOWN, pg.K_TAB):
                self._step(+1)
            elif key == pg.K_PAGEUP or (key == pg.K_LEFT and not self.takes_text):
                self._backward()
            elif self.takes_text:
                self.texts[self.item.id].handle(event, pg)
            elif pg.K_1 <= key <= pg.K_9 and key - pg.K_1 < len(self.item.options):
                self._choose(key - pg.K_1)
                if self.takes_text:  # its own TEXTINPUT follows: not typed into "other"
                    self._swallow = str(key - pg.K_1 + 1)
            return True
        if event.type == pg.TEXTINPUT:
            if self._swallow and event.text == self._swallow:
                self._swallow = ""
            elif self.takes_text:
                self.texts[self.item.id].handle(event, pg)
            return True
        if event.type == pg.MOUSEBUTTONDOWN and event.button == 1:
            for i, row in enumerate(self._rows):
                if row.collidepoint(event.pos):
                    self._choose(i)
            if self._next is not None and self._next.collidepoint(event.pos):
                self._forward()
            elif self._back is not None and self._back.collidepoint(event.pos):
                self._backward()
            return True
        return event.type == pg.KEYUP

    def update(self, now: float) -> None:
        self._now = now
        self._swallow = ""
        state = self.display.inputs.read(now)
        dx, dy = self._nav.steps(state.stick, now)
        if dy:
            self._step(-dy)  # forward = up the list
        if dx < 0:
            self._backward()
        if not state.button:
            self._armed = True
        elif self._armed:
            self._armed = False
            self._forward()

    def draw(self, surface: Any) -> None:
        pg, text = self.display.pg, self.display.text
        surface.fill(COLORS["screen"])
        w, h = surface.get_size()
        card = pg.Rect(40, 20, w - 80, h - 40)
        pg.draw.rect(surface, COLORS["card"], card, border_radius=14)
        item, n = self.item, len(self.form.items)
        text.blit(surface, f"{self.form.title} — question {self.page + 1} of {n}",
                  (card.left + 32, card.top + 18), size=22, color=COLORS["muted"],
                  bold=True)  # fmt: skip
        y = card.top + 50
        if self.page == 0 and self.form.intro:
            for line in text.wrap(self.form.intro, 21, card.width - 64):
                text.blit(surface, line, (card.left + 32, y), size=21, color=COLORS["muted"])
                y += 26
            y += 6
        for line in text.wrap(item.question, 32, card.width - 64, bold=True):
            text.blit(surface, line, (card.left + 32, y), size=32, bold=True)
            y += 40
        y += 10
        options = item.options
        spare = card.bottom - 110 - y - (58 if item.other else 0)
        row_h = max(34, min(52, spare // max(1, len(options))))
        chosen = self.chosen.get(item.id)
        self._rows = []
        for i, label in enumerate(options):
            row = pg.Rect(card.left + 60, y, min(760, card.width - 120), row_h - 6)
            self._rows.append(row)
            on = chosen == i
            pg.draw.rect(surface, COLORS["select"] if on else COLORS["panel"], row,
                         border_radius=10)  # fmt: skip
            pg.draw.rect(surface, COLORS["accent"] if on else COLORS["panel_edge"], row,
                         width=2, border_radius=10)  # fmt: skip
            dot = (row.left + 26, row.centery)
            pg.draw.circle(surface, COLORS["accent"] if on else COLORS["muted"], dot, 10, 2)
            if on:
                pg.draw.circle(surface, COLORS["accent"], dot, 5)
            key = f"{i + 1}" if i < 9 else ""
            text.blit(surface, key, (row.right - 16, row.centery), size=18,
                      color=COLORS["muted"], anchor="midright")  # fmt: skip
            text.blit(surface, label, (row.left + 50, row.centery), size=25, bold=on,
                      anchor="midleft")  # fmt: skip
            y += row_h
        if item.other is not None:
            box = pg.Rect(card.left + 110, y + 2, min(710, card.width - 170), 46)
            self.texts[item.id].draw(surface, text, box, self._now, size=24,
                                     active=self._on_other(),
                                     placeholder="choose the last option to type")  # fmt: skip
        by = card.bottom - 50
        self._back = None
        if self.page > 0:
            self._back = _draw_button(pg, text, surface, (card.left + 170, by), "Back",
                                      enabled=True, selected=False, note=None,
                                      fill=COLORS["muted"])  # fmt: skip
        last = self.page + 1 == n
        self._next = _draw_button(pg, text, surface, (card.right - 170, by),
                                  "Done" if last else "Next", enabled=self.answered,
                                  selected=False, note=None)  # fmt: skip
        hint = ("↑/↓, 1–9 or the stick: choose    Enter or the button: next    "
                + ("Page Up: back" if self.takes_text else "←: back"))  # fmt: skip
        nudge = self._now - self._nudge < 1.5
        if nudge:
            hint = "Please answer this question first (or type your answer)."
        text.blit(
            surface,
            hint,
            (card.centerx, by),
            size=19,
            color=COLORS["banner"] if nudge else COLORS["muted"],
            anchor="center",
        )
