"""The flight loop: physics at a fixed 100 Hz, drawing at the display's rate.

A :class:`Display` owns the window, the loop clock and the input, and runs one
*screen* at a time (a flight, a message, a form) until it is done. Each frame it

1. takes every pending pygame event: Q/Esc and closing the window quit (a session
   asks first), the screen takes its keys, every other event goes to the input;
2. lets the screen advance to the frame's time — a :class:`FlightScreen` runs as many
   :class:`~vsrc.engine.trial.Flight` ticks of ``DT`` = 10 ms as the time since the last
   frame demands (an accumulator), at most :data:`MAX_TICKS_PER_FRAME`; each tick
   reads the input once;
3. draws the screen and flips the display, then waits for the next frame.

The clock is real time (``time.perf_counter``), frames paced to the display's
refresh rate, or — headless — a fixed ``frame_dt`` (1/60 s) per frame, so that a
headless run is reproducible to the tick whatever the machine's speed.

Latency follows from this order: an event that arrives during frame *n* is taken at
the start of frame *n + 1*, whose first tick uses it and whose picture shows its
effect — at most one frame period later (16.7 ms at 60 Hz), plus the time to draw
it (see ``docs/app.md`` for the measured figures).

:func:`fly` is the whole of ``vsrc fly``: one flight, the metrics at the end, an
optional log and screenshot.
"""

from __future__ import annotations

import io
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from vsrc.app.inputs import DISCONNECTED, NO_JOYSTICK, Input, InputState, require_pygame
from vsrc.app.render import COLORS, Renderer, Text, draw_banner, draw_card
from vsrc.core.params import Params
from vsrc.engine.trial import Flight, Trial
from vsrc.files import write_atomic
from vsrc.sim.dynamics import DT
from vsrc.sim.lidar import LidarParams
from vsrc.sim.world import World, load_world

__all__ = [
    "DEFAULT_SIZE",
    "FRAME_DT",
    "MAX_TICKS_PER_FRAME",
    "Display",
    "FlightScreen",
    "FlyResult",
    "MessageScreen",
    "Screen",
    "banner_text",
    "fly",
    "metric_lines",
    "warm_up",
]

DEFAULT_SIZE: tuple[int, int] = (1280, 720)
"""Default window size [px]."""

FRAME_DT: float = 1.0 / 60.0
"""Loop time per frame in headless mode [s]."""

MAX_TICKS_PER_FRAME: int = 10
"""Most physics ticks one frame runs (100 ms of flight). When a frame takes longer
(the machine stalls), the rest of the backlog is dropped: the flight slows down for a
moment instead of jumping ahead."""

_EPS = 1e-9  # keeps 0.1 s / 0.01 s from counting as 9.999... ticks


class Screen(Protocol):
    """One thing the display shows until it is done: a flight, a message, a form."""

    done: bool

    def start(self, display: Display, now: float) -> None:
        """The screen is shown from loop time ``now`` [s]."""

    def handle_event(self, event: Any) -> bool:
        """Take an event; True when it was the screen's (the input does not get it)."""

    def update(self, now: float) -> None:
        """Advance to loop time ``now`` [s]."""

    def draw(self, surface: Any) -> None:
        """Draw the current picture."""


# --- the display -----------------------------------------------------------------------------


class Display:
    """The window, the loop clock, the input and the frame loop shared by every screen.

    Parameters
    ----------
    inputs : Input
        The operator's input device (see :mod:`vsrc.app.inputs`).
    size : (int, int)
        Window size [px].
    headless : bool
        No window (``SDL_VIDEODRIVER=dummy``) and a fixed ``frame_dt`` per frame.
    frame_dt : float
        Loop time per frame when headless [s].
    fps : float, optional
        Frame rate cap when not headless [frames/s]; the display's refresh rate (60
        when unknown) by default.
    title : str
        Window title.
    on_frame : callable, optional
        ``on_frame(display, screen)`` after every flip (tests post events from it).
    max_frames : int, optional
        Stop (as if quit) after this many frames in all.
    confirm_quit : bool
        Q/Esc first pauses and asks; a second Q/Esc quits (a study session).
    record_text : bool
        Keep every string drawn in ``display.text.seen``.

    Attributes
    ----------
    frames : int
        Frames drawn so far.
    flip_times : list of float
        ``time.perf_counter()`` after each flip [s], for the frame rate.
    """

    def __init__(
        self,
        inputs: Input,
        *,
        size: tuple[int, int] = DEFAULT_SIZE,
        headless: bool = False,
        frame_dt: float = FRAME_DT,
        fps: float | None = None,
        title: str = "vsrc",
        on_frame: Callable[[Display, Screen], None] | None = None,
        max_frames: int | None = None,
        confirm_quit: bool = False,
        record_text: bool = False,
    ) -> None:
        if not frame_dt > 0:
            raise ValueError(f"frame_dt must be > 0 [s], got {frame_dt!r}")
        if max_frames is not None and max_frames < 1:
            raise ValueError(f"max_frames must be >= 1, got {max_frames!r}")
        pg = self.pg = require_pygame()
        _init_display(pg, headless)
        self.surface = pg.display.set_mode(tuple(int(v) for v in size))
        pg.display.set_caption(title)
        self.size = self.surface.get_size()
        self.inputs = inputs
        self.headless = headless
        self.frame_dt = float(frame_dt)
        self.fps = float(fps) if fps else _refresh_rate(pg)
        self.text = Text(record=record_text)
        self.on_frame = on_frame
        self.max_frames = max_frames
        self.confirm_quit = confirm_quit
        self.paused = False
        self.frames = 0
        self.flip_times: list[float] = []
        self._clock = pg.time.Clock()
        self._t0 = time.perf_counter()

    def now(self) -> float:
        """Loop time [s]: frames × ``frame_dt`` when headless, else real time."""
        if self.headless:
            return self.frames * self.frame_dt
        return time.perf_counter() - self._t0

    def run(self, screen: Screen) -> str:
        """Show ``screen`` until it is done; ``"done"``, ``"quit"`` or ``"frames"``."""
        pg = self.pg
        self.inputs.reset()
        self.paused = False
        screen.start(self, self.now())
        while True:
            now = self.now()
            swallow_text = False  # the letter that ended a pause is not typed
            for event in pg.event.get():
                # Q is a letter while typing, and yaw left in a 3D flight: then only Esc
                typing = getattr(screen, "takes_text", False) or getattr(screen, "keeps_q", False)
                quit_keys = (pg.K_ESCAPE,) if typing else (pg.K_ESCAPE, pg.K_q)
                if event.type == pg.QUIT:
                    return "quit"
                if event.type == pg.KEYDOWN and event.key in quit_keys:
                    if self.paused or not self.confirm_quit:
                        return "quit"
                    self.paused = True
                    continue
                if self.paused:
                    if event.type in (pg.KEYDOWN, pg.MOUSEBUTTONDOWN, pg.JOYBUTTONDOWN):
                        self.paused = False
                        swallow_text = event.type == pg.KEYDOWN
                        getattr(screen, "resume", lambda now: None)(now)
                    else:
                        self.inputs.handle_event(event)  # keep hot-plug state current
                    continue
                if swallow_text and event.type == pg.TEXTINPUT:
                    swallow_text = False
                    continue
                if not screen.handle_event(event):
                    self.inputs.handle_event(event)
            if not self.paused:
                screen.update(now)
            screen.draw(self.surface)
            if self.paused:
                typing = getattr(screen, "takes_text", False) or getattr(screen, "keeps_q", False)
                draw_card(
                    self.surface,
                    self.text,
                    "Paused",
                    [f"Press {'Esc' if typing else 'Q or Esc'} again to quit: running the "
                     "same command later goes on where this session stopped (a trial in "
                     "progress is flown again)."],
                    footer="Any other key: go on",
                )  # fmt: skip
            pg.display.flip()
            self.frames += 1
            self.flip_times.append(time.perf_counter())
            if self.on_frame is not None:
                self.on_frame(self, screen)
            if screen.done:
                return "done"
            if self.max_frames is not None and self.frames >= self.max_frames:
                return "frames"
            if not self.headless:
                self._clock.tick(self.fps)

    def frame_rate(self, skip: int = 1) -> float:
        """Frames per second of wall-clock time over the frames drawn, the first ``skip`` left
        out (they include start-up work)."""
        times = self.flip_times[skip:]
        if len(times) < 2 or times[-1] == times[0]:
            return math.nan
        return (len(times) - 1) / (times[-1] - times[0])

    def screenshot(self, path: str | os.PathLike) -> Path:
        """Save the last frame drawn as a PNG, atomically; its path."""
        path = Path(path)
        buffer = io.BytesIO()
        self.pg.image.save(self.surface, buffer, "png")
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, buffer.getvalue())
        return path

    def close(self) -> None:
        """Close the window."""
        self.pg.display.quit()


def _init_display(pg: Any, headless: bool) -> None:
    """Start SDL's video; headless with the dummy driver, leaving the environment as it was."""
    if not headless:
        pg.display.init()
        return
    if pg.display.get_init() and pg.display.get_driver() != "dummy":
        pg.display.quit()
    saved = os.environ.get("SDL_VIDEODRIVER")
    os.environ["SDL_VIDEODRIVER"] = "dummy"
    try:
        pg.display.init()
    finally:
        if saved is None:
            del os.environ["SDL_VIDEODRIVER"]
        else:
            os.environ["SDL_VIDEODRIVER"] = saved


def _refresh_rate(pg: Any) -> float:
    try:
        rates = pg.display.get_desktop_refresh_rates()
    except (AttributeError, pg.error):
        rates = []
    rate = rates[0] if rates else 0
    return float(rate) if rate and rate >= 30 else 60.0


# --- screens ---------------------------------------------------------------------------------


def banner_text(status: str) -> str | None:
    """What the red banner says for an input status; None when the input works.

    Examples
    --------
    >>> banner_text("ok") is None, banner_text("joystick disconnected")
    (True, 'Joystick disconnected: the stick reads zero. Reconnect it to go on.')
    """
    if status == "ok":
        return None
    if status == DISCONNECTED:
        return "Joystick disconnected: the stick reads zero. Reconnect it to go on."
    if status == NO_JOYSTICK:
        return "No joystick connected: plug one in (or use --input keyboard)."
    return f"Input: {status}"


# The safety filter's states a pilot must see at once (the controller's status).
_FILTER_BANNERS = {
    "stale-data": "STOPPED: obstacle data is stale — waiting for a fresh scan",
    "override": "OVERRIDE — risk scaling bypassed (release V / thumb button to end)",
    "invalid-input": "STOPPED: the safety filter rejected its input",
    "internal-error": "STOPPED: safety filter error",
}


class FlightScreen:
    """A flight in progress: ticks at 100 Hz from the loop clock, draws every frame.

    Parameters
    ----------
    flight : Flight
        The trial to advance (its ``tick`` is called once per 10 ms of loop time).
    renderer : Renderer
    hud, overlay : bool
        Show the HUD; draw the critical region and field band.
    toggles : bool
        H and O switch the HUD and overlay (off in a study session).
    title : str
        The panel's title line.
    max_time : float, optional
        Time limit from the first command [s]; the flight then ends incomplete.
    time_limit : float, optional
        Time limit from the screen's start [s] (a practice flight).
    hints : str, optional
        The panel's hint line; a default naming the keys when omitted.
    finish_key : bool
        Enter ends the flight early (a practice flight).
    on_tick : callable, optional
        ``on_tick(t, position, velocity, target, state)`` after every tick: its loop
        time [s], the state it started from, the target before it and the input it
        read (the LSL streams, :class:`vsrc.app.lsl.FlightStreamer`).

    Attributes
    ----------
    outcome : str or None
        ``"completed"``, ``"timeout"`` (``max_time``), ``"time"`` (``time_limit``),
        ``"finished"`` (Enter) once done.
    state : InputState
        The last input reading.
    ticks : int
        Ticks run by this screen.
    ticks_per_frame : list of int
        Ticks run in each frame.
    """

    def __init__(
        self,
        flight: Flight,
        renderer: Renderer,
        *,
        hud: bool = False,
        overlay: bool = False,
        toggles: bool = True,
        title: str = "",
        max_time: float | None = None,
        time_limit: float | None = None,
        hints: str | None = None,
        finish_key: bool = False,
        on_tick: Callable[..., None] | None = None,
    ) -> None:
        self.flight = flight
        self.on_tick = on_tick
        self.renderer = renderer
        self.hud = hud
        self.overlay = overlay
        self.toggles = toggles
        self.title = title
        self.max_time = max_time
        self.time_limit = time_limit
        self.finish_key = finish_key
        if hints is None:
            hints = "H: HUD   O: overlay   V (hold): override   Q/Esc: quit" if toggles else ""
        self.hints = hints
        self.done = False
        self.outcome: str | None = None
        self.state = InputState()
        self.ticks = 0
        self.ticks_per_frame: list[int] = []
        self.display: Display | None = None
        self._acc = 0.0
        self._last = 0.0
        self._t = 0.0
        self._v_held = False  # the V key: the operator's override, while held

    def start(self, display: Display, now: float) -> None:
        self.display = display
        self._last = self._t = now
        self._acc = 0.0

    def resume(self, now: float) -> None:
        """Go on after a pause without catching up the paused time."""
        self._last = now
        self._acc = 0.0

    def handle_event(self, event: Any) -> bool:
        pg = self.renderer.pg
        if event.type in (pg.KEYDOWN, pg.KEYUP) and event.key == pg.K_v:
            self._v_held = event.type == pg.KEYDOWN
            return True
        if event.type != pg.KEYDOWN:
            return False
        if self.toggles and event.key == pg.K_h:
            self.hud = not self.hud
            return True
        if self.toggles and event.key == pg.K_o:
            self.overlay = not self.overlay
            return True
        if self.finish_key and event.key in (pg.K_RETURN, pg.K_KP_ENTER):
            self._finish("finished")
            return True
        return False

    def _finish(self, outcome: str) -> None:
        self.done = True
        self.outcome = outcome

    def _tick(self, state: InputState) -> None:
        """One physics tick of the flight with this input reading."""
        self.flight.tick(state.stick, state.button)

    def update(self, now: float) -> None:
        self._acc += max(0.0, now - self._last)
        self._last = now
        n = int(self._acc / DT + _EPS)
        if n > MAX_TICKS_PER_FRAME:
            n, self._acc = MAX_TICKS_PER_FRAME, 0.0
        else:
            self._acc = max(0.0, self._acc - n * DT)
        flight = self.flight
        ran = 0
        for _ in range(n):
            if self.done:
                break
            self.state = self.display.inputs.read(self._t)
            t = self._t
            self._t += DT
            flight.override = self._v_held or self.state.override
            before = (flight.position, flight.velocity, flight.target)
            self._tick(self.state)
            if self.on_tick is not None:
                self.on_tick(t, *before, self.state)
            ran += 1
            self.ticks += 1
            if flight.completed:
                self._finish("completed")
            elif (
                self.max_time is not None
                and flight.started
                and (flight.k - flight.k0) * DT >= self.max_time - _EPS
            ):
                self._finish("timeout")
            elif self.time_limit is not None and self.ticks * DT >= self.time_limit - _EPS:
                self._finish("time")
        self.ticks_per_frame.append(ran)

    @property
    def banner(self) -> str | None:
        """The banner shown now (the input's or the safety filter's state), or None."""
        text = banner_text(self.state.status)
        if text is None and self.flight.started:
            text = _FILTER_BANNERS.get(self.flight.status)
        return text

    def draw(self, surface: Any) -> None:
        self.renderer.draw(
            surface,
            self.flight,
            self.state,
            hud=self.hud,
            overlay=self.overlay,
            title=self.title,
            hints=self.hints,
            banner=self.banner,
        )


class MessageScreen:
    """A card with a title and some lines, until the button (or Enter, Space, a click).

    A red banner above it shows when the input is in trouble (a joystick unplugged).

    The button must be seen up on this screen before a press counts, so a press
    still held from the screen before does not skip it.

    Parameters
    ----------
    title : str
    lines : sequence of str
    footer : str or None
        The call to action; None for a card that only waits for ``duration``.
    backdrop : callable, optional
        ``backdrop(surface)`` draws what lies behind the card (e.g. the last frame of
        the flight); a plain grey screen when omitted.
    min_time : float
        Presses in the first ``min_time`` seconds are ignored [s].
    duration : float, optional
        Close by itself after this long [s].
    """

    def __init__(
        self,
        title: str,
        lines: tuple[str, ...] | list[str] = (),
        *,
        footer: str | None = "Press the button to continue",
        backdrop: Callable[[Any], None] | None = None,
        min_time: float = 0.4,
        duration: float | None = None,
    ) -> None:
        self.title = title
        self.lines = list(lines)
        self.footer = footer
        self.backdrop = backdrop
        self.min_time = min_time
        self.duration = duration
        self.done = False
        self.display: Display | None = None
        self.state = InputState()
        self._t0 = 0.0
        self._now = 0.0
        self._armed = False

    def start(self, display: Display, now: float) -> None:
        self.display = display
        self._t0 = self._now = now
        self._armed = False

    def _press(self) -> None:
        if self.footer is not None and self._now - self._t0 >= self.min_time - _EPS:
            self.done = True

    def handle_event(self, event: Any) -> bool:
        pg = self.display.pg
        if event.type == pg.KEYDOWN and event.key in (pg.K_RETURN, pg.K_KP_ENTER, pg.K_SPACE):
            self._press()
            return True
        if event.type == pg.MOUSEBUTTONDOWN and event.button == 1:
            self._press()
            return True
        return False

    def update(self, now: float) -> None:
        self._now = now
        state = self.state = self.display.inputs.read(now)
        if not state.button:
            self._armed = True
        elif self._armed:
            self._press()
        if self.duration is not None and now - self._t0 >= self.duration - _EPS:
            self.done = True

    def draw(self, surface: Any) -> None:
        if self.backdrop is not None:
            self.backdrop(surface)
        else:
            surface.fill(COLORS["screen"])
        draw_card(surface, self.display.text, self.title, self.lines, footer=self.footer)
        message = banner_text(self.state.status)
        if message:
            draw_banner(surface, self.display.text, message)


# --- vsrc fly --------------------------------------------------------------------------------


def warm_up(world: World, method: str, params: Params) -> None:
    """Compile the law before the first frame (numba compiles on its first call).

    Flies one tick of a throwaway flight, so that the real one never stalls.
    """
    scratch = Flight(world, method, params)
    scratch.tick((1.0, 0.0), False)


def metric_lines(trial: Trial) -> list[str]:
    """The four metrics of a trial as lines of text, with units."""
    m = trial.metrics

    def fmt(v: float, unit: str) -> str:
        return "n/a" if not math.isfinite(v) else f"{v:.2f} {unit}"

    return [
        f"trial time  {fmt(m.t_trial, 's')}",
        f"distance  {fmt(m.d_total, 'm')}",
        f"collision time  {fmt(m.t_collision, 's')}",
        f"overshoot  {fmt(m.d_overshoot, 'm')}",
    ]


@dataclass(frozen=True)
class FlyResult:
    """What :func:`fly` did.

    Attributes
    ----------
    trial : Trial or None
        The flight (None when the stick never moved).
    outcome : str
        How the flight ended: ``"completed"``, ``"timeout"``, ``"quit"`` or ``"frames"``.
    frames : int
        Frames drawn.
    frame_rate : float
        Frames per second of wall-clock time [1/s] (the first frame left out).
    ticks_per_frame : list of int
        Physics ticks run in each frame of the flight.
    paths : dict of str to Path
        Files written (``log``, ``metrics``, ``figure``, ``screenshot``).
    """

    trial: Trial | None
    outcome: str
    frames: int
    frame_rate: float
    ticks_per_frame: list[int] = field(default_factory=list)
    paths: dict[str, Path] = field(default_factory=dict)

    @property
    def completed(self) -> bool:
        return self.trial is not None and self.trial.completed


def fly(
    world: World | str | os.PathLike,
    method: str,
    inputs: Input,
    *,
    params: Params | None = None,
    hud: bool = False,
    overlay: bool = False,
    headless: bool = False,
    frames: int | None = None,
    screenshot: str | os.PathLike | None = None,
    log_dir: str | os.PathLike | None = None,
    size: tuple[int, int] = DEFAULT_SIZE,
    max_time: float = 300.0,
    frame_dt: float = FRAME_DT,
    fps: float | None = None,
    on_frame: Callable[[Display, Screen], None] | None = None,
    sensor: LidarParams | None = None,
    walls: str = "solid",
    vehicle=None,
    controller_options=None,
    lsl=None,
) -> FlyResult:
    """Fly one trial in a window (``vsrc fly``): the flight, then its metrics.

    Parameters
    ----------
    world : World, or a built-in name or TOML path
    method : str
        A :data:`vsrc.core.controller.ALL_METHODS` name.
    inputs : Input
    params : Params, optional
        Table I defaults when omitted.
    hud, overlay : bool
        Start with the HUD / the critical-region overlay on (H and O toggle them).
    headless : bool
        No window; a fixed ``frame_dt`` of loop time per frame.
    frames : int, optional
        Stop after this many frames (the flight and the metrics card together).
    screenshot : path, optional
        Save the last frame as a PNG.
    log_dir : path, optional
        Save the flight (if it started) with :func:`vsrc.engine.output.save_trial`:
        ``log.parquet``, ``metrics.json`` and, with matplotlib, ``trajectory.png``.
    size : (int, int)
        Window size [px].
    max_time : float
        Time limit from the first command [s].
    frame_dt : float
        Loop time per frame when headless [s].
    fps : float, optional
        Frame rate cap [frames/s]; the display's refresh rate by default.
    on_frame : callable, optional
        ``on_frame(display, screen)`` after every frame.
    sensor : LidarParams, optional
        Fly on a simulated LIDAR instead of the perfect map; a stale scan stops the
        robot and the banner says so.
    walls : {"solid", "ghost"}
        Solid walls (default) stop the robot; ghost walls let it pass
        (:class:`~vsrc.engine.trial.Flight`).
    vehicle : Plant or str, optional
        The vehicle flown (:func:`~vsrc.sim.plants.make_vehicle`); the paper's point
        mass by default.
    controller_options : dict, optional
        The law's vehicle options (``shaper``, ``region_speed``; docs/vehicles.md).
    lsl : LslStreams, optional
        Send the flight's markers and 100 Hz state to Lab Streaming Layer
        (:mod:`vsrc.app.lsl`).

    Returns
    -------
    FlyResult
    """
    world = world if isinstance(world, World) else load_world(world)
    params = Params() if params is None else params
    flight = Flight(world, method, params, sensor=sensor, walls=walls, vehicle=vehicle,
                    controller_options=controller_options)  # fmt: skip
    warm_up(world, method, params)
    display = Display(
        inputs,
        size=size,
        headless=headless,
        frame_dt=frame_dt,
        fps=fps,
        title=f"vsrc fly: {world.name}, method {method}",
        on_frame=on_frame,
        max_frames=frames,
    )
    paths: dict[str, Path] = {}
    on_tick = None
    fields = {"method": method, "world": world.name}
    if lsl is not None:
        from vsrc.app.lsl import FlightStreamer

        lsl.sync(display.now())
        on_tick = FlightStreamer(lsl, flight, **fields)
    try:
        renderer = Renderer(display.size, world, params, display.text)
        screen = FlightScreen(
            flight,
            renderer,
            hud=hud,
            overlay=overlay,
            title=f"{world.name}   method {method}",
            max_time=max_time,
            on_tick=on_tick,
        )
        if lsl is not None:
            lsl.marker("trial_ready", display.now(), **fields)
        how = display.run(screen)
        outcome = screen.outcome if how == "done" else how
        if lsl is not None:
            t = flight.result().metrics.t_trial if flight.started else math.nan
            lsl.marker("trial_end", display.now(), outcome=outcome, t_trial=t, **fields)
        if how == "done":
            trial = flight.result()
            title = "All targets reached" if flight.completed else "Time is up"
            end = MessageScreen(
                title, metric_lines(trial), footer="Q or Esc: quit", backdrop=screen.draw
            )
            display.run(end)
        if screenshot is not None:
            paths["screenshot"] = display.screenshot(screenshot)
        frame_rate = display.frame_rate()
        n_frames = display.frames
    finally:
        display.close()
    trial = flight.result() if flight.started else None
    if log_dir is not None and trial is not None:
        paths.update(_save(trial, log_dir))
    return FlyResult(
        trial=trial,
        outcome=outcome,
        frames=n_frames,
        frame_rate=frame_rate,
        ticks_per_frame=screen.ticks_per_frame,
        paths=paths,
    )


def _save(trial: Trial, log_dir: str | os.PathLike) -> dict[str, Path]:
    from vsrc.engine.output import save_trial

    try:
        import matplotlib  # noqa: F401

        figure = True
    except ImportError:
        figure = False
    return save_trial(trial, log_dir, figure=figure)
