"""The input interface: joystick (with hot-plug), keyboard ramp, replay, script."""

import os
import subprocess
import sys

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
pygame = pytest.importorskip("pygame")

from vsrc.app.inputs import (  # noqa: E402
    DISCONNECTED,
    NO_JOYSTICK,
    OK,
    InputState,
    JoystickInput,
    KeyboardInput,
    MemoryJoystick,
    MemoryJoysticks,
    ReplayInput,
    ScriptedInput,
    apply_dead_zone,
    make_input,
    require_pygame,
)
from vsrc.sim.dynamics import DT  # noqa: E402


def key(kind, k):
    return pygame.event.Event(kind, key=k, mod=0, unicode="")


def test_importing_the_app_loads_no_pygame():
    """``import vsrc.app`` and its CLI module leave pygame unloaded (lazy import)."""
    code = (
        "import sys, vsrc, vsrc.app, vsrc.cli.app, vsrc.app.session;"
        "print(any(m.startswith('pygame') for m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_missing_pygame_names_the_extra(monkeypatch):
    """Without pygame the error says how to install the app extra."""
    monkeypatch.setitem(sys.modules, "pygame", None)
    with pytest.raises(ImportError, match=r"pip install 'vsrc\[app\]'"):
        require_pygame()


def test_dead_zone_is_continuous_and_reaches_full_deflection():
    assert apply_dead_zone(0.05, 0.05) == 0.0
    assert apply_dead_zone(0.050001, 0.05) == pytest.approx(0.0, abs=1e-5)
    assert apply_dead_zone(1.0, 0.05) == 1.0
    assert apply_dead_zone(-2.0, 0.1) == -1.0  # clipped first


# --- joystick --------------------------------------------------------------------------------


def test_joystick_inverts_y_by_default_so_forward_is_positive():
    """The Extreme 3D Pro reads forward as -1 on axis 1: the input gives stick y = +1."""
    js = MemoryJoystick(instance_id=3, axes=[0.5, -1.0, 0.0, 0.0])
    inp = JoystickInput(bus=MemoryJoysticks(js), dead_zone=0.0)
    state = inp.read(0.0)
    assert state == InputState((0.5, 1.0), False, OK)


def test_joystick_axes_inversion_dead_zone_and_button_are_configurable():
    js = MemoryJoystick(axes=[0.0, 0.0, 0.3, -0.6], buttons=[False, False, True])
    inp = JoystickInput(bus=MemoryJoysticks(js), axes=(3, 2), invert=(True, False),
                        dead_zone=0.1, button=2)  # fmt: skip
    state = inp.read(0.0)
    assert state.stick == pytest.approx(((0.6 - 0.1) / 0.9, (0.3 - 0.1) / 0.9))
    assert state.button is True


def test_joystick_unplugged_reads_zero_at_once_and_says_so():
    """JOYDEVICEREMOVED: the very next read is zero stick, no button, 'joystick disconnected'."""
    js = MemoryJoystick(instance_id=5, axes=[1.0, -1.0], buttons=[True])
    bus = MemoryJoysticks(js)
    inp = JoystickInput(bus=bus)
    assert inp.read(0.0).stick == (1.0, 1.0)
    inp.handle_event(bus.unplug(js))
    assert inp.read(DT) == InputState((0.0, 0.0), False, DISCONNECTED)
    # plugged in again (a new instance id, as SDL gives): on with it
    js2 = MemoryJoystick(instance_id=6, axes=[0.0, -0.5])
    inp.handle_event(bus.plug(js2))
    assert inp.read(2 * DT) == InputState((0.0, pytest.approx(0.5 / 0.95 - 0.05 / 0.95)), False, OK)


def test_joystick_that_vanishes_before_its_event_reads_zero():
    """A read that fails (device gone, event not yet handled) is a disconnect, not a crash."""
    js = MemoryJoystick(axes=[1.0, 0.0])
    inp = JoystickInput(bus=MemoryJoysticks(js))
    js.connected = False
    assert inp.read(0.0).status == DISCONNECTED


def test_no_joystick_at_all():
    inp = JoystickInput(bus=MemoryJoysticks())
    assert inp.read(0.0) == InputState((0.0, 0.0), False, NO_JOYSTICK)
    inp.handle_event(pygame.event.Event(pygame.JOYDEVICEADDED, device_index=0))  # nothing there
    assert inp.read(0.0).status == NO_JOYSTICK


def test_joystick_click_between_two_ticks_is_not_lost():
    js = MemoryJoystick(instance_id=1)
    inp = JoystickInput(bus=MemoryJoysticks(js))
    inp.handle_event(pygame.event.Event(pygame.JOYBUTTONDOWN, button=0, instance_id=1, joy=0))
    # released again before the tick: the latch still reports it once
    assert inp.read(0.0).button is True
    assert inp.read(DT).button is False


def test_joystick_added_twice_is_used_once():
    js = MemoryJoystick(instance_id=9)
    bus = MemoryJoysticks(js)
    inp = JoystickInput(bus=bus)
    inp.handle_event(pygame.event.Event(pygame.JOYDEVICEADDED, device_index=0))  # SDL at start-up
    inp.handle_event(bus.unplug(js))
    assert inp.read(0.0).status == DISCONNECTED


# --- keyboard --------------------------------------------------------------------------------


def test_keyboard_ramps_to_full_deflection_in_0_3_s_and_back():
    inp = KeyboardInput()
    inp.read(0.0)
    inp.handle_event(key(pygame.KEYDOWN, pygame.K_RIGHT))
    xs = [inp.read(k * DT).stick[0] for k in range(1, 41)]
    assert xs[0] == pytest.approx(DT / 0.3)
    assert xs[14] == pytest.approx(0.5)  # 0.15 s: half way
    assert xs[29] == pytest.approx(1.0)  # 0.30 s: full
    assert max(xs) == 1.0
    inp.handle_event(key(pygame.KEYUP, pygame.K_RIGHT))
    back = [inp.read(0.4 + k * DT).stick[0] for k in range(1, 41)]
    assert back[14] == pytest.approx(0.5) and back[29] == pytest.approx(0.0, abs=1e-12)


def test_keyboard_wasd_opposites_shift_and_space():
    inp = KeyboardInput()
    inp.read(0.0)
    for k in (pygame.K_w, pygame.K_a, pygame.K_d):  # up, and left + right cancel
        inp.handle_event(key(pygame.KEYDOWN, k))
    state = [inp.read(k * DT) for k in range(1, 61)][-1]
    assert state.stick == (0.0, 1.0)
    inp.handle_event(key(pygame.KEYDOWN, pygame.K_LSHIFT))  # fine mode: aim at 0.4
    assert [inp.read(0.6 + k * DT) for k in range(1, 61)][-1].stick == (0.0, pytest.approx(0.4))
    inp.handle_event(key(pygame.KEYDOWN, pygame.K_SPACE))
    inp.handle_event(key(pygame.KEYUP, pygame.K_SPACE))
    assert inp.read(1.3).button is True  # a tap between ticks is latched
    assert inp.read(1.31).button is False
    inp.reset()
    assert inp.read(2.0).stick == (0.0, 0.0)


# --- replay, script, specs -------------------------------------------------------------------


def test_replay_plays_one_row_per_read_then_rests(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("stick_x,stick_y,button\n0.5,0,0\n1,0.25,1\n")
    inp = ReplayInput.from_file(path)
    states = []
    for k in range(3):
        assert inp.ended is (k == 2)
        states.append(inp.read(k * DT))
    assert [s.stick for s in states] == [(0.5, 0.0), (1.0, 0.25), (0.0, 0.0)]
    assert [s.button for s in states] == [False, True, False]
    assert {s.status for s in states} == {OK}
    inp.reset()
    assert not inp.ended and inp.read(0.0).stick == (0.5, 0.0)


def test_scripted_input_function_and_status():
    inp = ScriptedInput(lambda now: ((now, -now), now > 0.5))
    assert inp.read(0.25) == InputState((0.25, -0.25), False, OK)
    inp.status = DISCONNECTED
    assert inp.read(0.75) == InputState((0.0, 0.0), False, DISCONNECTED)


def test_make_input_specs(tmp_path):
    assert isinstance(make_input("keyboard"), KeyboardInput)
    assert isinstance(make_input("joystick"), JoystickInput)
    with pytest.raises(ValueError, match="unknown input 'mouse'"):
        make_input("mouse")
    with pytest.raises(ValueError, match="needs a file"):
        make_input("replay:")
    with pytest.raises(ValueError, match="no such replay file"):
        make_input(f"replay:{tmp_path / 'missing.csv'}")


# --- 3D: mode 2 ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("keys", "sticks"),
    [
        ((pygame.K_w,), (1.0, 0.0, 0.0, 0.0)),
        ((pygame.K_s,), (-1.0, 0.0, 0.0, 0.0)),
        ((pygame.K_a,), (0.0, -1.0, 0.0, 0.0)),
        ((pygame.K_d,), (0.0, 1.0, 0.0, 0.0)),
        ((pygame.K_UP, pygame.K_RIGHT), (1.0, 1.0, 0.0, 0.0)),
        ((pygame.K_r,), (0.0, 0.0, 1.0, 0.0)),
        ((pygame.K_f,), (0.0, 0.0, -1.0, 0.0)),
        ((pygame.K_q,), (0.0, 0.0, 0.0, 1.0)),  # yaw left: counter-clockwise, positive
        ((pygame.K_e,), (0.0, 0.0, 0.0, -1.0)),
        ((pygame.K_q, pygame.K_e, pygame.K_r, pygame.K_w), (1.0, 0.0, 1.0, 0.0)),
    ],
)
def test_the_3d_keyboard_gives_the_mode_2_sticks(keys, sticks):
    """WASD (or the arrows) are the right stick, R/F climb and descend, Q/E yaw left and
    right; each ramps to full in 0.3 s; opposite keys cancel."""
    inp = KeyboardInput(dims=3)
    inp.read(0.0)
    for k in keys:
        inp.handle_event(key(pygame.KEYDOWN, k))
    half = [inp.read(k * DT) for k in range(1, 16)][-1]  # 0.15 s: half way
    assert tuple(half.sticks()) == pytest.approx(tuple(0.5 * s for s in sticks))
    full = [inp.read(0.15 + k * DT) for k in range(1, 31)][-1]
    assert tuple(full.sticks()) == sticks
    for k in keys:
        inp.handle_event(key(pygame.KEYUP, k))
    rest = [inp.read(0.45 + k * DT) for k in range(1, 41)][-1]
    assert tuple(rest.sticks()) == pytest.approx((0.0, 0.0, 0.0, 0.0), abs=1e-12)


def test_the_2d_keyboard_ignores_the_3d_keys():
    """In 2D, R, F, Q and E move nothing (Q is the quit key there)."""
    inp = KeyboardInput()
    inp.read(0.0)
    for k in (pygame.K_r, pygame.K_f, pygame.K_q, pygame.K_e):
        inp.handle_event(key(pygame.KEYDOWN, k))
    state = [inp.read(k * DT) for k in range(1, 40)][-1]
    assert state.stick == (0.0, 0.0) and (state.climb, state.yaw) == (0.0, 0.0)
    with pytest.raises(ValueError, match="dims"):
        KeyboardInput(dims=4)


def test_a_four_axis_joystick_is_mode_2():
    """Axes 3, 4, 0, 1 (a gamepad under SDL): the right stick's x is right, its y pushed
    forward (negative under SDL) is forward; the left stick pushed up (negative) climbs,
    pushed right yaws right (a negative yaw). --invert-x flips both x axes."""
    js = MemoryJoystick(axes=[0.5, -1.0, 0.0, 0.25, -0.5, 0.0])
    inp = JoystickInput(axes=(3, 4, 0, 1), dead_zone=0.0, bus=MemoryJoysticks(js))
    s = inp.read(0.0)
    assert tuple(s.sticks()) == (0.5, 0.25, 1.0, -0.5)
    flipped = JoystickInput(axes=(3, 4, 0, 1), invert=(True, True), dead_zone=0.0,
                            bus=MemoryJoysticks(js))  # fmt: skip
    assert tuple(flipped.read(0.0).sticks()) == (0.5, -0.25, 1.0, 0.5)
    with pytest.raises(ValueError, match="two .2D. or four .3D."):
        JoystickInput(axes=(0, 1, 2), bus=MemoryJoysticks(js))


def test_make_input_in_3d():
    from vsrc.app.inputs import AXES_3D

    keyboard = make_input("keyboard", dims=3)
    assert isinstance(keyboard, KeyboardInput) and keyboard.dims == 3
    joystick = make_input("joystick", dims=3)
    assert joystick.axes == AXES_3D == (3, 4, 0, 1)
    assert make_input("joystick").axes == (0, 1)
    with pytest.raises(ValueError, match="four joystick axes"):
        make_input("joystick", axes=(0, 1), dims=3)
    with pytest.raises(ValueError, match="two joystick axes"):
        make_input("joystick", axes=(3, 4, 0, 1))


def test_a_3d_replay_plays_one_row_per_read(tmp_path):
    from vsrc.app.inputs import Replay3DInput

    path = tmp_path / "r3.csv"
    path.write_text("stick_forward,stick_right,stick_climb,stick_yaw,button\n"
                    "1,0.5,-0.25,0,0\n0,0,0,1,true\n")  # fmt: skip
    inp = make_input(f"replay:{path}", dims=3)
    assert isinstance(inp, Replay3DInput)
    states = [inp.read(k * DT) for k in range(3)]
    assert [tuple(s.sticks()) for s in states] == [(1.0, 0.5, -0.25, 0.0), (0.0, 0.0, 0.0, 1.0),
                                                   (0.0, 0.0, 0.0, 0.0)]  # fmt: skip
    assert [s.button for s in states] == [False, True, False] and inp.ended
    inp.reset()
    assert tuple(inp.read(0.0).sticks()) == (1.0, 0.5, -0.25, 0.0)


def test_a_3d_replay_reads_a_3d_trials_log(tmp_path):
    from vsrc.app.inputs import Replay3DInput
    from vsrc.engine.flight3d import Flight3D, Sticks
    from vsrc.engine.output import log_parquet_bytes
    from vsrc.sim.world3d import load_world3d

    f = Flight3D(load_world3d("window"), "R3")
    for k in range(30):
        f.tick(Sticks(0.5, 0.1 * (k % 3), 0.2, -0.3), k == 20)
    path = tmp_path / "log.parquet"
    path.write_bytes(log_parquet_bytes(f.log()))
    rows = Replay3DInput.from_file(path).rows
    assert rows.shape == (30, 5)
    assert rows[1].tolist() == [0.5, 0.1, 0.2, -0.3, 0.0] and rows[20, 4] == 1.0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("stick_forward,stick_right,button\n0,0,0\n", "missing column.s. stick_climb, stick_yaw"),
        ("stick_forward,stick_right,stick_climb,stick_yaw,button\n0,0,2,0,0\n",
         r"row 1, column stick_climb: must be a number in \[-1, 1\], got 2"),
        ("stick_forward,stick_right,stick_climb,stick_yaw,button\n0,0,0,0,0\n0,x,0,0,0\n",
         "row 2, column stick_right: must be a number"),
        ("stick_forward,stick_right,stick_climb,stick_yaw,button\n0,0,0,0,maybe\n",
         "row 1, column button: must be 0/1 or true/false"),
    ],
)  # fmt: skip
def test_a_bad_3d_replay_is_one_line_naming_the_file_row_and_column(tmp_path, text, message):
    from vsrc.app.inputs import Replay3DInput

    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as info:
        Replay3DInput.from_file(path)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)
    with pytest.raises(ValueError, match="no such replay file"):
        Replay3DInput.from_file(tmp_path / "none.csv")
