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
