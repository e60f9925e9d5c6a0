"""NASA-TLX and ranking forms, filled with keys, mouse and joystick."""

import os

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
pygame = pytest.importorskip("pygame")

from vsrc.app.fly import Display  # noqa: E402
from vsrc.app.forms import (  # noqa: E402
    RANKING_QUESTIONS,
    TLX_SCALES,
    RankingForm,
    TlxForm,
)
from vsrc.app.inputs import ScriptedInput  # noqa: E402


def run_form(form, events_at=None, script=None, max_frames=600):
    """Show ``form`` headless; ``events_at[frame]`` lists events posted after that frame."""
    events_at = events_at or {}

    def on_frame(display, screen):
        for event in events_at.get(display.frames, []):
            pygame.event.post(event)

    inputs = ScriptedInput(script or (lambda now: ((0.0, 0.0), False)))
    display = Display(inputs, headless=True, frame_dt=0.05, max_frames=max_frames,
                      on_frame=on_frame)  # fmt: skip
    try:
        return display.run(form)
    finally:
        display.close()


def keys(*ks):
    return [pygame.event.Event(pygame.KEYDOWN, key=k, mod=0, unicode="") for k in ks]


def test_scales_and_questions_match_the_analysis():
    """The form writes the columns vsrc.analysis.stats reads."""
    from vsrc.analysis import stats

    assert TLX_SCALES == stats.TLX_SCALES
    assert RANKING_QUESTIONS == stats.RANKING_QUESTIONS


def test_tlx_by_keyboard():
    """Right marks 50 then steps by 5; Down/Enter move on; Continue needs all six."""
    R, L, D, E = pygame.K_RIGHT, pygame.K_LEFT, pygame.K_DOWN, pygame.K_RETURN
    form = TlxForm("Method 1")
    events = {
        1: keys(R, R, R, D),  # mental 60
        2: keys(R, *[L] * 12, E),  # physical 0 (clamped), Enter moves on too
        3: keys(R, D, D, D, D),  # temporal 50; skip performance, effort; on Continue
        4: keys(E),  # incomplete: jumps to the first unmarked scale (performance)
        5: keys(R, *[R] * 20, D, R, D, R, L, D, E),  # performance 100, effort 50, frust. 45
    }
    assert run_form(form, events) == "done"
    assert form.result == {"mental": 60, "physical": 0, "temporal": 50, "performance": 100,
                           "effort": 50, "frustration": 45}  # fmt: skip


def test_tlx_by_mouse():
    """A click on a scale sets the nearest multiple of 5; a click on Continue submits."""
    form = TlxForm("Method 3")
    frames = {}

    def click(pos):
        return [pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=pos)]

    # the layout is known after the first draw
    def events_after_draw():
        bars = form._bars
        out = {}
        for i, bar in enumerate(bars):  # 0, 20, 40, 60, 80, 100 (nudged off the exact point)
            x = bar.left + bar.width * (20 * i) / 100 + (1 if i < 5 else 0)
            out.setdefault(2 + i, []).extend(click((round(x), bar.centery)))
        out[9] = click(form._button.center)
        return out

    def on_frame(display, screen):
        if display.frames == 1:
            frames.update(events_after_draw())
        for event in frames.get(display.frames, []):
            pygame.event.post(event)

    display = Display(ScriptedInput(lambda now: ((0, 0), False)), headless=True, max_frames=50,
                      on_frame=on_frame)  # fmt: skip
    try:
        assert display.run(form) == "done"
    finally:
        display.close()
    assert [form.result[s] for s in TLX_SCALES] == [0, 20, 40, 60, 80, 100]


def test_tlx_by_joystick():
    """Stick right sets the value (with repeat), the button moves on, stick back goes down."""
    form = TlxForm("Method 2")

    def script(now):
        if now < 0.2:
            return (1.0, 0.0), False  # right: mark mental at 50
        if 0.4 <= now < 0.5:
            return (0.0, 0.0), True  # the button: on to physical
        if 0.7 <= now < 0.9:
            return (0.0, -1.0), False  # stick back: down the list, to temporal
        return (0.0, 0.0), False

    assert run_form(form, script=script, max_frames=25) == "frames"
    assert form.values["mental"] == 50 and form.values["physical"] is None
    assert form.selected == 2
    # held right for 1 s: 50 at once, then +5 after 0.45 s and every 0.15 s
    form2 = TlxForm("Method 2")
    run_form(form2, script=lambda now: ((1.0, 0.0), False), max_frames=21)
    assert form2.values["mental"] == 50 + 5 * 4


def test_ranking_by_keys():
    """Enter gives the selected method the next rank; again takes it back."""
    D, U, E = pygame.K_DOWN, pygame.K_UP, pygame.K_RETURN
    form = RankingForm("favorite", ["Method 1", "Method 2", "Method 3"])
    events = {
        1: keys(D, D, E),  # Method 3 first; the selection goes to the first free one, Method 1
        2: keys(E),  # Method 1 second; the selection moves on to Method 2
        3: keys(U, U, E),  # back up to Method 1 and take it back: Method 3 alone, first
        4: keys(E),  # the selection moved on to Method 2: second
        5: keys(E),  # Method 1: third, complete; the selection is on Continue
        6: keys(E),  # Continue
    }
    assert run_form(form, events) == "done"
    assert form.order == [2, 1, 0]
    assert form.result == {2: 1, 1: 2, 0: 3}


def test_ranking_rejects_an_unknown_question():
    with pytest.raises(ValueError, match="question must be one of"):
        RankingForm("fastest", ["Method 1"])
