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


def text(s):
    return [pygame.event.Event(pygame.TEXTINPUT, text=s)]


def test_tlx_shows_no_numbers():
    """The scales are unlabelled: ticks and anchors only, whatever is marked."""
    R, D = pygame.K_RIGHT, pygame.K_DOWN
    form = TlxForm("Method 2")
    events = {1: keys(R, R, R, D, R, *[pygame.K_LEFT] * 5, D, R, *[R] * 10)}

    def on_frame(display, screen):
        for event in events.get(display.frames, []):
            pygame.event.post(event)

    display = Display(ScriptedInput(lambda now: ((0, 0), False)), headless=True, max_frames=4,
                      on_frame=on_frame, record_text=True)  # fmt: skip
    try:
        display.run(form)
    finally:
        display.close()
    assert form.values["mental"] == 60 and form.values["physical"] == 25
    assert form.values["temporal"] == 100
    shown = display.text.seen
    assert not [t for t in shown if any(c.isdigit() for c in t) and t != "How was flying with "
                "Method 2?"]  # fmt: skip
    assert {"Very low", "Very high", "Perfect", "Failure"} <= shown


# --- comment ---------------------------------------------------------------------------------


def test_comment_typed_with_backspace_and_q():
    from vsrc.app.forms import CommentForm

    form = CommentForm("Any comments on Method 1?")
    events = {1: text("quick, ") + text("fun!x"),
              2: [pygame.event.Event(pygame.KEYDOWN, key=pygame.K_BACKSPACE, mod=0),
                  pygame.event.Event(pygame.KEYDOWN, key=pygame.K_q, mod=0)],
              3: text("  ") + keys(pygame.K_RETURN)}  # fmt: skip
    assert _run_confirming(form, events) == "done"
    assert form.result == "quick, fun!"  # Q typed nothing and quit nothing; spaces trimmed


def test_comment_may_be_empty_and_the_button_submits():
    from vsrc.app.forms import CommentForm

    form = CommentForm("Any last comments?")
    script = lambda now: ((0.0, 0.0), 0.2 <= now < 0.3)  # noqa: E731
    assert run_form(form, script=script, max_frames=20) == "done"
    assert form.result == ""


def test_comment_is_capped_and_ctrl_backspace_removes_a_word():
    from vsrc.app.forms import CommentForm
    from vsrc.app.intake import MAX_TEXT

    form = CommentForm("?")
    ctrl_bs = pygame.event.Event(pygame.KEYDOWN, key=pygame.K_BACKSPACE, mod=pygame.KMOD_LCTRL)
    events = {1: text("a" * (MAX_TEXT + 50)), 2: [ctrl_bs] + text("one two") + [ctrl_bs],
              3: keys(pygame.K_RETURN)}  # fmt: skip
    assert run_form(form, events) == "done"
    assert form.result == "one"


def _run_confirming(form, events_at, max_frames=60):
    """Like run_form, with a session's confirm_quit: a first Q/Esc would pause."""

    def on_frame(display, screen):
        for event in events_at.get(display.frames, []):
            pygame.event.post(event)

    display = Display(ScriptedInput(lambda now: ((0, 0), False)), headless=True,
                      max_frames=max_frames, on_frame=on_frame, confirm_quit=True)  # fmt: skip
    try:
        return display.run(form)
    finally:
        display.close()


def test_esc_still_pauses_a_text_screen():
    from vsrc.app.forms import CommentForm

    form = CommentForm("?")
    esc = pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE, mod=0)
    assert _run_confirming(form, {1: [esc, esc]}) == "quit"


# --- consent ---------------------------------------------------------------------------------


def _consent(n_paragraphs=1):
    from vsrc.app.intake import Consent

    body = "\n\n".join(f"Paragraph {i}: " + "words to read " * 30 for i in range(n_paragraphs))
    return Consent(path="c.md", text=f"# Consent\n\n{body}\n", sha256="0" * 64)


def test_consent_cannot_be_given_before_the_end_was_shown():
    """Y does nothing until the end of a long text has been on screen; End, then Y."""
    from vsrc.app.forms import ConsentScreen

    screen = ConsentScreen(_consent(20))
    events = {1: keys(pygame.K_y, pygame.K_RETURN), 3: keys(pygame.K_TAB, pygame.K_RETURN),
              5: keys(pygame.K_END), 7: keys(pygame.K_y)}  # fmt: skip
    seen = {}

    def on_frame(display, s):
        seen.setdefault(display.frames, (s.done, s.seen_end))
        for event in events.get(display.frames, []):
            pygame.event.post(event)

    display = Display(ScriptedInput(lambda now: ((0, 0), False)), headless=True, max_frames=20,
                      on_frame=on_frame)  # fmt: skip
    try:
        assert display.run(screen) == "done"
    finally:
        display.close()
    assert seen[4] == (False, False)  # Y, Enter, Tab + Enter on "I agree": not yet
    assert screen.result == "accepted" and screen.seen_end


def test_consent_refused_at_once_and_scrolled_by_wheel_and_stick():
    from vsrc.app.forms import ConsentScreen

    screen = ConsentScreen(_consent(20))
    wheel = pygame.event.Event(pygame.MOUSEWHEEL, x=0, y=-2, flipped=False)
    assert run_form(screen, {1: [wheel]}, max_frames=3) == "frames"
    assert screen.scroll == 2 * 3 * 40 and not screen.done
    screen = ConsentScreen(_consent(20))
    assert run_form(screen, script=lambda now: ((0.0, -1.0), False), max_frames=11) == "frames"
    assert screen.scroll == pytest.approx(700 * 0.5)  # 10 frames of 0.05 s at full stick
    screen = ConsentScreen(_consent(20))
    assert run_form(screen, {1: keys(pygame.K_n)}) == "done"
    assert screen.result == "refused"


def test_consent_buttons_by_mouse_and_a_short_text():
    """A text that fits is seen at once: a click on "I agree" accepts."""
    from vsrc.app.forms import ConsentScreen

    screen = ConsentScreen(_consent(1))
    frames = {}

    def on_frame(display, s):
        if display.frames == 1:
            frames[2] = [pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1,
                                            pos=s._buttons[0].center)]  # fmt: skip
        for event in frames.get(display.frames, []):
            pygame.event.post(event)

    display = Display(ScriptedInput(lambda now: ((0, 0), False)), headless=True, max_frames=10,
                      on_frame=on_frame)  # fmt: skip
    try:
        assert display.run(screen) == "done"
    finally:
        display.close()
    assert screen.result == "accepted"


# --- demographics ----------------------------------------------------------------------------


def _form():
    from vsrc.app.intake import parse_demographics

    return parse_demographics(
        '[[item]]\nid = "age"\nquestion = "Age?"\nchoices = ["18-30", "31+", "no answer"]\n'
        '[[item]]\nid = "gender"\nquestion = "Gender?"\nchoices = ["W", "M"]\n'
        'other = "Other:"\n'
        '[[item]]\nid = "hand"\nquestion = "Hand?"\nchoices = ["L", "R"]\n'
    )


def test_demographics_by_keyboard_with_back_and_other():
    from vsrc.app.forms import DemographicsForm

    D, U, E, L = pygame.K_DOWN, pygame.K_UP, pygame.K_RETURN, pygame.K_LEFT
    q = pygame.event.Event(pygame.KEYDOWN, key=pygame.K_q, mod=0)
    form = DemographicsForm(_form())
    events = {
        1: keys(E, D, D, D, U, E),  # Enter unanswered: stays; "31+"; next
        2: keys(pygame.K_3, E),  # 3 = "Other:": it needs text, Enter stays
        3: [q] + text("q-ish") + keys(E),  # typing: Q is a letter (and quits nothing)
        4: keys(pygame.K_PAGEUP, pygame.K_PAGEUP, L),  # back twice, Left: stays on page 1
        5: keys(E, E, pygame.K_2, E),  # forward (answers kept), "R", done
    }
    assert _run_confirming(form, events) == "done"
    assert form.result == {"age": ("31+", ""), "gender": ("Other:", "q-ish"), "hand": ("R", "")}


def test_demographics_by_stick_and_button():
    from vsrc.app.forms import DemographicsForm

    def script(now):
        if now < 0.1:
            return (0.0, -1.0), False  # back on the stick: the first choice
        if 0.3 <= now < 0.4 or 0.6 <= now < 0.7:
            return (0.0, 0.0), True  # the button: next, then (gender unanswered) nothing
        return (0.0, 0.0), False

    form = DemographicsForm(_form())
    assert run_form(form, script=script, max_frames=40) == "frames"
    assert form.chosen == {"age": 0} and form.page == 1  # gender unanswered: no next
    form = DemographicsForm(_form())

    def script2(now):
        if now < 0.1 or 0.5 <= now < 0.6 or 0.9 <= now < 1.0:
            return (0.0, -1.0), False
        if 0.3 <= now < 0.4 or 0.7 <= now < 0.8 or 1.1 <= now < 1.2:
            return (0.0, 0.0), True
        return (0.0, 0.0), False

    assert run_form(form, script=script2, max_frames=40) == "done"
    assert form.result == {"age": ("18-30", ""), "gender": ("W", ""), "hand": ("L", "")}


def test_demographics_by_mouse():
    from vsrc.app.forms import DemographicsForm

    form = DemographicsForm(_form())
    plan = []

    def on_frame(display, s):
        if display.frames % 2 == 1 and not s.done:
            target = s._rows[-1].center if len(plan) % 2 == 0 else s._next.center
            plan.append(target)
            pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=target))
            if s.takes_text and len(plan) % 2 == 0:
                pygame.event.post(pygame.event.Event(pygame.TEXTINPUT, text="x"))

    display = Display(ScriptedInput(lambda now: ((0, 0), False)), headless=True, max_frames=30,
                      on_frame=on_frame)  # fmt: skip
    try:
        assert display.run(form) == "done"
    finally:
        display.close()
    assert form.result == {"age": ("no answer", ""), "gender": ("Other:", "x"), "hand": ("R", "")}
