"""3D flights in the app: the screen ticks Flight3D with the four sticks, each view draws,
Q yaws (Esc quits), the override, fly3d's files."""

import json
import os

import numpy as np
import pandas as pd
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
pygame = pytest.importorskip("pygame")

from tests.app import record_replay3  # noqa: E402
from vsrc.app import fpv  # noqa: E402
from vsrc.app.fly import Display  # noqa: E402
from vsrc.app.fly3d import (  # noqa: E402
    VIEWS,
    AppFlight3D,
    Flight3DScreen,
    Renderer3D,
    Trial3D,
    fly3d,
    metric_lines3,
)
from vsrc.app.inputs import InputState, Replay3DInput, ScriptedInput  # noqa: E402
from vsrc.core.params import Params  # noqa: E402
from vsrc.engine.flight3d import LOG3_COLUMNS, Flight3D, Sticks  # noqa: E402
from vsrc.sim.world3d import load_world3d  # noqa: E402

WINDOW = load_world3d("window")


def has_gl() -> bool:
    try:
        fpv.gl_context()
    except (ImportError, fpv.FpvError):
        return False
    return True


GL = pytest.mark.skipif(not has_gl(), reason="needs moderngl and an EGL context")


def needs_gl(view: str):
    return pytest.param(view, marks=GL) if view in ("fpv", "split") else view


@pytest.fixture(scope="module")
def window_replay(tmp_path_factory):
    """A 3D replay of the route follower flying window under R3 (it completes it)."""
    path = tmp_path_factory.mktemp("replay3") / "window-R3.csv"
    record_replay3(path, "window", "R3")
    return path


def forward(now):
    """Full forward and a little climb and yaw to the left, no button."""
    return InputState((0.0, 1.0), False, "ok", False, 0.3, 0.5)


@pytest.mark.parametrize("view", [needs_gl(v) for v in VIEWS])
def test_each_view_draws_a_frame_of_the_display_size(view):
    """Headless, each view fills a 1280×720 display with a picture of many colours (not
    a blank or a single fill), with the HUD and overlay on."""
    display = Display(ScriptedInput(forward), headless=True, max_frames=20)
    try:
        flight = AppFlight3D(WINDOW, "R3")
        renderer = Renderer3D(display.size, WINDOW, Params(), display.text, view=view,
                              like=display.surface)  # fmt: skip
        screen = Flight3DScreen(flight, renderer, hud=True, overlay=True, title="t")
        assert display.run(screen) == "frames"
        assert display.surface.get_size() == (1280, 720)
        pixels = pygame.surfarray.array3d(display.surface).reshape(-1, 3)
        colours = np.unique(pixels[::7], axis=0)
        assert len(colours) > 50
        renderer.release()
    finally:
        display.close()


def test_an_unknown_view_is_refused():
    display = Display(ScriptedInput(forward), headless=True, max_frames=1)
    try:
        with pytest.raises(ValueError, match="unknown view 'side'"):
            Renderer3D(display.size, WINDOW, Params(), display.text, view="side")
    finally:
        display.close()


def test_the_screen_ticks_the_flight_with_the_four_sticks():
    """Every tick gets the input's reading as Sticks(forward, right, climb, yaw): the log's
    stick columns are the script's; the robot climbs and turns left."""
    display = Display(ScriptedInput(forward), headless=True, max_frames=30)
    try:
        flight = AppFlight3D(WINDOW, "R3")
        screen = Flight3DScreen(flight, Renderer3D(display.size, WINDOW, Params(), display.text,
                                                   view="top"))  # fmt: skip
        display.run(screen)
    finally:
        display.close()
    log = flight.log()
    assert len(log) == screen.ticks == 48  # the 30th frame is at 29/60 s = 0.483 s: 48 ticks
    assert (log[["stick_forward", "stick_right", "stick_climb", "stick_yaw"]]
            .eq([1.0, 0.0, 0.3, 0.5]).all().all())  # fmt: skip
    assert flight.position[2] > WINDOW.start[2] and flight.yaw > 0


def test_a_3d_replay_in_the_app_is_the_trial_flown_offline(window_replay):
    """The app's loop flies the same trial as Flight3D does on its own with the same
    sticks, tick for tick, whatever the frame rate."""
    rows = Replay3DInput.from_file(window_replay).rows
    offline = Flight3D(WINDOW, "R3")
    for f, r, c, y, b in rows:
        offline.tick(Sticks(f, r, c, y), bool(b))
        if offline.completed:
            break
    assert offline.completed
    for frame_dt in (1 / 60, 0.05):
        display = Display(Replay3DInput.from_file(window_replay), headless=True,
                          frame_dt=frame_dt, max_frames=5000)  # fmt: skip
        try:
            flight = AppFlight3D(WINDOW, "R3")
            screen = Flight3DScreen(flight, Renderer3D(display.size, WINDOW, Params(),
                                                       display.text, view="top"))  # fmt: skip
            assert display.run(screen) == "done" and screen.outcome == "completed"
        finally:
            display.close()
        pd.testing.assert_frame_equal(flight.log(), offline.log())
        assert flight.metrics() == offline.metrics()


def test_q_yaws_and_esc_quits_in_a_3d_flight():
    """Q is yaw left in 3D (the keyboard's left stick): it turns the robot and does not
    quit; Esc quits."""
    from vsrc.app.inputs import KeyboardInput

    keys = {2: (pygame.KEYDOWN, pygame.K_q), 40: (pygame.KEYUP, pygame.K_q),
            45: (pygame.KEYDOWN, pygame.K_ESCAPE)}  # fmt: skip

    def on_frame(display, screen):
        if display.frames in keys:
            kind, key = keys[display.frames]
            pygame.event.post(pygame.event.Event(kind, key=key, mod=0))

    display = Display(KeyboardInput(dims=3), headless=True, max_frames=200, on_frame=on_frame)
    try:
        flight = AppFlight3D(WINDOW, "R3")
        screen = Flight3DScreen(flight, Renderer3D(display.size, WINDOW, Params(), display.text,
                                                   view="top"))  # fmt: skip
        assert display.run(screen) == "quit"
        assert display.frames == 45  # Esc, posted after frame 45, quits the next one
    finally:
        display.close()
    # turned left for ~0.6 s at up to 90°/s; a yaw alone does not start the trial
    assert flight.yaw > 0.5 and not flight.started
    assert "Esc: quit" in screen.hints and "Q/E: yaw" in screen.hints


def test_the_override_key_bypasses_the_risk_scaling_in_3d():
    """V held: the log's status reads override; released: ok again."""

    def on_frame(display, screen):
        if display.frames == 5:
            pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_v, mod=0))
        if display.frames == 10:
            pygame.event.post(pygame.event.Event(pygame.KEYUP, key=pygame.K_v, mod=0))

    display = Display(ScriptedInput(forward), headless=True, max_frames=15, on_frame=on_frame)
    try:
        flight = AppFlight3D(WINDOW, "R3")
        screen = Flight3DScreen(flight, Renderer3D(display.size, WINDOW, Params(), display.text,
                                                   view="top"))  # fmt: skip
        display.run(screen)
    finally:
        display.close()
    status = flight.log()["status"].tolist()
    assert "override" in status and status[0] == "ok" and status[-1] == "ok"


@pytest.mark.parametrize("view", [needs_gl(v) for v in VIEWS])
def test_fly3d_headless_writes_the_screenshot_log_and_metrics(tmp_path, window_replay, view):
    shot = tmp_path / f"{view}.png"
    result = fly3d("window", "R3", Replay3DInput.from_file(window_replay), view=view,
                   headless=True, frames=240, hud=True, overlay=True, screenshot=shot,
                   log_dir=tmp_path / "log")  # fmt: skip
    assert result.outcome == "frames" and result.frames == 240
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert pygame.image.load(str(shot)).get_size() == (1280, 720)
    log = pd.read_parquet(tmp_path / "log" / "log.parquet")
    assert tuple(log.columns) == LOG3_COLUMNS and len(log) == len(result.trial.log)
    metrics = json.loads((tmp_path / "log" / "metrics.json").read_text())
    assert metrics["dims"] == 3 and metrics["t_trial"] == pytest.approx(log.t.iloc[-1])
    assert not metrics["completed"]


def test_fly3d_to_the_end_shows_the_metrics(window_replay):
    """The replay completes window: the outcome, the metrics card, a Trial3D."""
    result = fly3d("window", "R3", Replay3DInput.from_file(window_replay), view="top",
                   headless=True, frames=3000, frame_dt=0.05)  # fmt: skip
    assert result.completed and result.outcome == "completed"
    assert isinstance(result.trial, Trial3D)
    lines = metric_lines3(result.trial)
    assert lines[0].startswith("trial time ") and "contact time  0.00 s" in lines
    assert result.trial.row()["t_collision"] == result.trial.metrics.t_contact == 0.0
