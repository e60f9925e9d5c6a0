"""The flight loop: fixed 100 Hz physics from the loop clock, the screens, ``fly()``."""

import json
import os

import numpy as np
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
pygame = pytest.importorskip("pygame")

from tests.app import RouteFollower, record_replay  # noqa: E402
from vsrc.app.fly import (  # noqa: E402
    MAX_TICKS_PER_FRAME,
    Display,
    FlightScreen,
    MessageScreen,
    banner_text,
    fly,
)
from vsrc.app.inputs import (  # noqa: E402
    DISCONNECTED,
    JoystickInput,
    KeyboardInput,
    MemoryJoystick,
    MemoryJoysticks,
    ReplayInput,
    ScriptedInput,
)
from vsrc.app.render import Renderer  # noqa: E402
from vsrc.core.params import Params  # noqa: E402
from vsrc.engine.trial import Flight, run_trial  # noqa: E402
from vsrc.pilots import ReplayPilot  # noqa: E402
from vsrc.sim.dynamics import DT  # noqa: E402
from vsrc.sim.world import load_world  # noqa: E402

WORLD = load_world("hallway-1")


@pytest.fixture(scope="module")
def replay_csv(tmp_path_factory):
    """A replay of a route follower flying hallway-1 under C (completes it)."""
    path = tmp_path_factory.mktemp("replay") / "hallway-1-C.csv"
    record_replay(path, "hallway-1", "C")
    return path


def flight_screen(inputs, *, frame_dt=0.05, method="C", max_frames=4000, on_frame=None, **kw):
    display = Display(inputs, headless=True, frame_dt=frame_dt, max_frames=max_frames,
                      on_frame=on_frame)  # fmt: skip
    flight = Flight(WORLD, method, Params())
    screen = FlightScreen(flight, Renderer(display.size, WORLD, Params(), display.text), **kw)
    return display, flight, screen


def test_scripted_route_follower_flies_hallway_1_to_the_end():
    """A closed-loop scripted input completes hallway-1 in the loop; every tick is logged."""
    follower = RouteFollower()
    follower.reset(WORLD)
    holder = {}
    inputs = ScriptedInput(lambda now: follower.act(holder["flight"].observation()))
    display, flight, screen = flight_screen(inputs, method="R3")
    holder["flight"] = flight
    try:
        assert display.run(screen) == "done"
    finally:
        display.close()
    assert screen.outcome == "completed" and flight.completed
    assert flight.target == len(WORLD.targets)
    trial = flight.result()
    # the same pilot in run_trial gives the same trial: one physics for both
    reference = run_trial(WORLD, "R3", RouteFollower())
    assert trial.metrics == reference.metrics
    assert np.array_equal(trial.log[["x", "y"]].to_numpy(), reference.log[["x", "y"]].to_numpy())


def test_physics_runs_at_100_hz_whatever_the_frame_rate(replay_csv):
    """The same replay at 60, 25 and 11 frames/s flies the same ticks (accumulator)."""
    logs = []
    for frame_dt in (1 / 60, 1 / 25, 1 / 11):
        display, flight, screen = flight_screen(
            ReplayInput.from_file(replay_csv), frame_dt=frame_dt, max_frames=int(3 / frame_dt)
        )
        try:
            display.run(screen)
        finally:
            display.close()
        # loop time elapsed = frames x frame_dt; one tick per 10 ms of it (the first
        # frame starts the clock)
        assert screen.ticks == int((display.frames - 1) * frame_dt / DT + 1e-9)
        assert max(screen.ticks_per_frame) <= MAX_TICKS_PER_FRAME
        logs.append(flight.log())
    n = min(len(log) for log in logs)
    for log in logs[1:]:
        assert log.iloc[:n].equals(logs[0].iloc[:n])


def test_a_slow_frame_runs_at_most_the_tick_cap():
    """A frame of 0.5 s runs 10 ticks, not 50: the flight slows instead of jumping."""
    display, flight, screen = flight_screen(
        ScriptedInput(lambda now: ((1.0, 0.0), False)), frame_dt=0.5, max_frames=5
    )
    try:
        display.run(screen)
    finally:
        display.close()
    assert screen.ticks_per_frame == [0] + [MAX_TICKS_PER_FRAME] * 4


def test_an_event_is_used_by_the_first_tick_of_the_next_frame():
    """Input latency: a key pressed after frame n drives the first tick of frame n + 1."""
    posted = {}

    def on_frame(display, screen):
        if display.frames == 5:
            posted["ticks"] = screen.ticks
            pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_RIGHT, mod=0))

    display, flight, screen = flight_screen(KeyboardInput(), frame_dt=1 / 60, max_frames=8,
                                            on_frame=on_frame)  # fmt: skip
    try:
        display.run(screen)
    finally:
        display.close()
    assert flight.started
    assert flight.k0 == posted["ticks"]  # the trial's first command is that very tick
    assert flight.log()["stick_x"].iloc[0] == pytest.approx(DT / 0.3)


def test_joystick_disconnect_zeroes_the_stick_and_shows_the_banner():
    """Unplugged mid-flight: the next tick commands zero and the banner says so."""
    js = MemoryJoystick(instance_id=2, axes=[1.0, 0.0, 0.0, 0.0])
    bus = MemoryJoysticks(js)
    seen = []

    def on_frame(display, screen):
        seen.append((display.frames, screen.state, screen.banner, screen.flight.k))
        if display.frames == 30:
            pygame.event.post(bus.unplug(js))
        if display.frames == 45:
            js2 = MemoryJoystick(instance_id=4, axes=[0.0, 0.0, 0.0, 0.0])
            pygame.event.post(bus.plug(js2))

    display, flight, screen = flight_screen(
        JoystickInput(bus=bus), frame_dt=1 / 60, max_frames=60, on_frame=on_frame
    )
    try:
        display.run(screen)
    finally:
        display.close()
    by_frame = {f: (state, banner, k) for f, state, banner, k in seen}
    assert by_frame[30][0].stick == (1.0, 0.0) and by_frame[30][1] is None
    assert by_frame[31][0].stick == (0.0, 0.0) and by_frame[31][0].status == DISCONNECTED
    assert by_frame[31][1] == banner_text(DISCONNECTED)
    assert "disconnected" in by_frame[31][1].lower()
    log = flight.log()
    first_zero = by_frame[30][2] - flight.k0  # the first tick of frame 31 in the log
    assert (log["stick_x"].iloc[:first_zero] == 1.0).all()
    assert (log["stick_x"].iloc[first_zero:] == 0.0).all()
    assert log["cmd_x"].iloc[first_zero] == 0.0  # the command is zero at once
    assert by_frame[46][1] is None and by_frame[46][0].status == "ok"


def test_h_and_o_toggle_the_hud_and_overlay_and_q_quits():
    states = []

    def on_frame(display, screen):
        states.append((screen.hud, screen.overlay))
        keys = {2: pygame.K_h, 3: pygame.K_o, 4: pygame.K_h, 6: pygame.K_q}
        if display.frames in keys:
            pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=keys[display.frames], mod=0))

    display, flight, screen = flight_screen(ScriptedInput(lambda now: ((0.5, 0.5), False)),
                                            max_frames=50, on_frame=on_frame)  # fmt: skip
    try:
        assert display.run(screen) == "quit"
    finally:
        display.close()
    assert states[:5] == [(False, False), (False, False), (True, False), (True, True),
                          (False, True)]  # fmt: skip
    assert display.frames == 6  # the Q posted after frame 6 ends the loop before frame 7


def test_message_screen_ignores_a_button_still_held_from_before():
    """The press that ended the flight does not also skip the next card."""
    inputs = ScriptedInput(lambda now: ((0.0, 0.0), now < 1.0 or now > 1.5))
    display = Display(inputs, headless=True, frame_dt=0.05, max_frames=200)
    screen = MessageScreen("Next", ["a line"], min_time=0.0)
    try:
        assert display.run(screen) == "done"
    finally:
        display.close()
    assert display.frames == pytest.approx(1.5 / 0.05 + 1, abs=1)


def test_fly_replays_a_flight_to_the_end_and_saves_it(tmp_path, replay_csv):
    """``fly()`` with a replay: the same trial as run_trial, the metrics card, the files."""
    shots = tmp_path / "shot.png"
    result = fly("hallway-1", "C", ReplayInput.from_file(replay_csv), headless=True,
                 frames=1500, frame_dt=0.05, hud=True, overlay=True, screenshot=shots,
                 log_dir=tmp_path / "run")  # fmt: skip
    assert result.completed and result.outcome == "completed"
    reference = run_trial("hallway-1", "C", ReplayPilot.from_file(replay_csv))
    assert result.trial.metrics == reference.metrics
    assert (tmp_path / "run" / "log.parquet").exists()
    record = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert record["completed"] is True
    assert record["t_trial"] == pytest.approx(reference.metrics.t_trial)
    assert pygame.image.load(str(shots)).get_size() == (1280, 720)


def test_fly_shows_the_four_metrics_at_the_end(replay_csv):
    texts = {}

    def on_frame(display, screen):
        texts["seen"] = set(display.text.seen) if display.text.seen is not None else set()
        if isinstance(screen, MessageScreen):
            texts["card"] = (screen.title, list(screen.lines))

    fly("hallway-1", "C", ReplayInput.from_file(replay_csv), headless=True, frames=400,
        frame_dt=0.05, on_frame=on_frame)  # fmt: skip
    title, lines = texts["card"]
    assert title == "All targets reached"
    assert [line.split()[0] for line in lines] == ["trial", "distance", "collision", "overshoot"]
    assert all(line.endswith((" s", " m")) for line in lines)


def test_message_cards_show_the_joystick_banner_too():
    """Between trials an unplugged joystick is as visible as during a flight."""
    display = Display(JoystickInput(bus=MemoryJoysticks()), headless=True, max_frames=3,
                      record_text=True)  # fmt: skip
    screen = MessageScreen("Trial 2 of 8 with Method 1", ["a line"])
    try:
        assert display.run(screen) == "frames"
    finally:
        display.close()
    assert screen.state.status == "no joystick connected"
    assert banner_text(screen.state.status) in display.text.seen


def test_holding_v_overrides_the_risk_scaling_and_it_is_logged_and_shown():
    """V down after frame 3, up after frame 8: those ticks log status "override"."""
    banners = []

    def on_frame(display, screen):
        banners.append(screen.banner)
        if display.frames == 3:
            pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_v, mod=0))
        if display.frames == 8:
            pygame.event.post(pygame.event.Event(pygame.KEYUP, key=pygame.K_v, mod=0))
        if display.frames == 12:
            pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_q, mod=0))

    inputs = ScriptedInput(lambda now: ((0.5, 0.5), False))
    display, flight, screen = flight_screen(inputs, method="R3", max_frames=50, on_frame=on_frame)
    try:
        display.run(screen)
    finally:
        display.close()
    status = flight.log()["status"].astype(str).tolist()
    assert "override" in status and status[0] == "ok" and status[-1] == "ok"
    first, last = status.index("override"), len(status) - 1 - status[::-1].index("override")
    assert set(status[first : last + 1]) == {"override"}  # one held stretch
    assert any(b and b.startswith("OVERRIDE") for b in banners)


def test_stale_data_shows_a_banner():
    display, flight, screen = flight_screen(ScriptedInput(lambda now: ((0.5, 0.0), False)))
    display.close()
    flight.started = True
    flight.status = "stale-data"
    assert screen.banner.startswith("STOPPED: obstacle data is stale")
    flight.status = "ok"
    assert screen.banner is None


def test_joystick_override_button_is_read():
    stick = MemoryJoystick()
    js = JoystickInput(bus=MemoryJoysticks(stick))
    assert not js.read(0.0).override
    stick.buttons[1] = True
    assert js.read(0.01).override


@pytest.mark.parametrize("method", ["PX4-CP", "AP-AVOID", "NAV2-CM", "SERVO", "CBF"])
def test_the_app_flies_and_draws_every_baseline(method):
    """A baseline filter flies in the app like a law: the HUD and the overlay draw its
    (speed-ratio) scale, and the flight logs every tick."""
    follower = RouteFollower()
    follower.reset(WORLD)
    holder = {}
    inputs = ScriptedInput(lambda now: follower.act(holder["flight"].observation()))
    display, flight, screen = flight_screen(inputs, method=method, max_frames=120)
    holder["flight"] = flight
    try:
        display.run(screen)
    finally:
        display.close()
    assert flight.k > 100 and flight.started
    log = flight.log()
    assert len(log) > 50 and np.isfinite(log[["cmd_x", "cmd_y"]].to_numpy()).all()
