"""Flying a 3D world in the app: the first-person view, the overhead plan, or both.

A 3D flight is a :class:`~vsrc.engine.flight3d.Flight3D` (the point mass in space,
mode-2 sticks, the 3D law) advanced at 100 Hz by :class:`Flight3DScreen` — the 2D
:class:`~vsrc.app.fly.FlightScreen`'s loop, ticking with the four sticks of the
input (:meth:`~vsrc.app.inputs.InputState.sticks`) — and drawn by :class:`Renderer3D`
in one of three views (:data:`VIEWS`):

``fpv``
    the robot's camera (:class:`~vsrc.app.fpv.FpvRenderer`, OpenGL) with the HUD
    (:func:`~vsrc.app.hud3d.draw_fpv_hud`);
``top``
    the overhead plan (:class:`~vsrc.app.plan3d.Plan3D`, pygame) with a side panel of
    the same numbers (:func:`~vsrc.app.hud3d.draw_hud_panel`);
``split``
    the camera on the left (60 % of the width), the plan on the right.

In a 3D flight Q is yaw left, so only Esc quits (or pauses a session).

:func:`fly3d` is ``vsrc fly`` for a 3D world: one flight, its metrics, an optional log
(``log.parquet`` with :data:`~vsrc.engine.flight3d.LOG3_COLUMNS`, ``metrics.json``) and
screenshot.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from vsrc.app.fly import (
    DEFAULT_SIZE,
    FRAME_DT,
    Display,
    FlightScreen,
    FlyResult,
    MessageScreen,
    Screen,
)
from vsrc.app.inputs import Input, InputState, require_pygame
from vsrc.app.render import Text, draw_banner
from vsrc.app.view3d import DEFAULT_FOV, hud_values, region3
from vsrc.core.params import Params
from vsrc.engine.flight3d import Flight3D, Metrics3D, Sticks
from vsrc.files import write_atomic

__all__ = [
    "SPLIT_FRACTION",
    "VIEWS",
    "AppFlight3D",
    "Flight3DScreen",
    "Renderer3D",
    "Trial3D",
    "fly3d",
    "metric_lines3",
    "save_trial3",
    "warm_up3",
]

VIEWS: tuple[str, ...] = ("fpv", "top", "split")
"""The views of a 3D flight."""

SPLIT_FRACTION: float = 0.6
"""The first-person view's share of the width in the ``split`` view."""

SPLIT_PLAN_SCALE: float = 36.0
"""The ``split`` view's plan scale [px/m]: it follows the robot, north up."""

TOP_PANEL_WIDTH: int = 300
"""Width of the ``top`` view's side panel [px]."""


AppFlight3D = Flight3D
"""The app's 3D flight: :class:`~vsrc.engine.flight3d.Flight3D`, whose ``override`` (the
operator's override: the law's risk scaling bypassed, the log's ``status`` reads
``override``) the app sets while the override key is held."""


@dataclass(frozen=True)
class Trial3D:
    """A finished (or abandoned) 3D flight: its ``log`` (a DataFrame with
    :data:`~vsrc.engine.flight3d.LOG3_COLUMNS`), ``metrics`` and ``completed``."""

    log: Any
    metrics: Metrics3D
    completed: bool

    @classmethod
    def of(cls, flight: Flight3D) -> Trial3D:
        return cls(flight.log(), flight.metrics(), bool(flight.completed))

    def row(self) -> dict[str, Any]:
        """The metrics under the names of a study's ``trials.csv`` (``t_contact`` is
        ``t_collision`` there)."""
        m = self.metrics
        return {"t_trial": m.t_trial, "d_total": m.d_total, "t_collision": m.t_contact,
                "d_overshoot": m.d_overshoot}  # fmt: skip


def metric_lines3(trial: Trial3D) -> list[str]:
    """The metrics of a 3D trial as lines of text, with units."""
    m = trial.metrics

    def fmt(v: float, unit: str) -> str:
        return "n/a" if not math.isfinite(v) else f"{v:.2f} {unit}"

    return [
        f"trial time  {fmt(m.t_trial, 's')}",
        f"distance (3D)  {fmt(m.d_total, 'm')}",
        f"contact time  {fmt(m.t_contact, 's')}",
        f"overshoot  {fmt(m.d_overshoot, 'm')}",
        f"least clearance  {fmt(m.least_clearance, 'm')}",
    ]


def warm_up3(world, method: str, params: Params) -> None:
    """Compile the 3D law and geometry before the first frame (one throwaway tick)."""
    scratch = Flight3D(world, method, params)
    scratch.tick(Sticks(1.0, 0.0, 0.0, 0.0), False)


# --- drawing ---------------------------------------------------------------------------------


class Renderer3D:
    """Draws one frame of a 3D flight in a view (:data:`VIEWS`).

    Parameters
    ----------
    size : (int, int)
        Window size [px].
    world : World3D
    params : Params
    text : Text
    view : {"fpv", "top", "split"}
    fov : float
        The camera's horizontal field of view [degrees].
    render_scale : float
        The camera view's rendering scale (:class:`~vsrc.app.fpv.FpvRenderer`'s
        ``scale``; :data:`~vsrc.app.fpv.DEFAULT_SCALE` when None).
    like : pygame.Surface, optional
        The display surface (the picture takes its pixel format).

    Raises
    ------
    ValueError
        For an unknown view.
    ImportError, vsrc.app.fpv.FpvError
        For ``fpv`` and ``split`` without moderngl or an OpenGL context.
    """

    def __init__(self, size, world, params: Params, text: Text, *, view: str = "fpv",
                 fov: float = DEFAULT_FOV, render_scale: float | None = None,
                 like: Any = None) -> None:  # fmt: skip
        if view not in VIEWS:
            raise ValueError(f"unknown view {view!r}; use {', '.join(VIEWS)}")
        pg = self.pg = require_pygame()
        self.size = (int(size[0]), int(size[1]))
        self.world = world
        self.params = params
        self.text = text
        self.view = view
        w, h = self.size
        self.fpv = None
        self.plan = None
        self.fpv_rect = None
        self.panel_rect = None
        if view in ("fpv", "split"):
            from vsrc.app.fpv import DEFAULT_SCALE, FpvRenderer

            fw = w if view == "fpv" else round(w * SPLIT_FRACTION)
            self.fpv_rect = pg.Rect(0, 0, fw, h)
            scale = DEFAULT_SCALE if render_scale is None else render_scale
            self.fpv = FpvRenderer(world, self.fpv_rect.size, like=like, fov=fov, scale=scale)
        if view == "top":
            from vsrc.app.plan3d import Plan3D

            self.panel_rect = pg.Rect(w - TOP_PANEL_WIDTH, 0, TOP_PANEL_WIDTH, h)
            self.plan = Plan3D(world, (0, 0, w - TOP_PANEL_WIDTH, h), params, text, fov=fov)
        elif view == "split":
            from vsrc.app.plan3d import Plan3D

            left = self.fpv_rect.right
            self.plan = Plan3D(world, (left, 0, w - left, h), params, text, fov=fov,
                               follow=SPLIT_PLAN_SCALE)  # fmt: skip

    def draw(self, surface: Any, flight, state: InputState | None, *, hud: bool = False,
             overlay: bool = False, title: str = "", hints: str = "",
             banner: str | None = None) -> None:  # fmt: skip
        """Draw a frame of ``flight`` (a Flight3D) onto ``surface``.

        ``hud``: the law's numbers and the sticks; ``overlay``: the critical region (on
        the surfaces in the camera view, its footprint in the plan) and ``q*``.
        """
        values = hud_values(flight)
        region = region3(flight.position, flight.velocity, self.params) if overlay else None
        riskiest = None
        cmd = flight.last
        if overlay and cmd is not None and cmd.risk > 0:
            riskiest = cmd.riskiest_point
        if self.fpv is not None:
            image = self.fpv.render(flight.position, flight.yaw, target=flight.target,
                                    region=region)  # fmt: skip
            surface.blit(image, self.fpv_rect.topleft)
            from vsrc.app.hud3d import draw_fpv_hud

            draw_fpv_hud(surface, self.fpv_rect, self.text, values, self.fpv.camera, self.world,
                         flight.velocity, state=state, hud=hud, riskiest=riskiest, title=title,
                         hints=hints)  # fmt: skip
        if self.plan is not None:
            self.plan.draw(surface, flight, region=region, riskiest=riskiest)
        if self.panel_rect is not None:
            from vsrc.app.hud3d import draw_hud_panel

            draw_hud_panel(surface, self.panel_rect, self.text, values, hud=hud, title=title,
                           hints=hints)  # fmt: skip
        if banner:
            draw_banner(surface, self.text, banner)

    def release(self) -> None:
        """Free the camera view's OpenGL objects."""
        if self.fpv is not None:
            self.fpv.release()
            self.fpv = None


class Flight3DScreen(FlightScreen):
    """A 3D flight in progress: :class:`~vsrc.app.fly.FlightScreen` ticking a Flight3D
    with the input's four sticks. Q is yaw left here, so only Esc quits (``keeps_q``)."""

    keeps_q = True

    def __init__(self, flight: Flight3D, renderer: Renderer3D, **kwargs) -> None:
        if kwargs.get("hints") is None and kwargs.get("toggles", True):
            kwargs["hints"] = ("W A S D: move   R/F: climb/descend   Q/E: yaw   Space: button   "
                               "H: HUD   O: overlay   V: override   Esc: quit")  # fmt: skip
        super().__init__(flight, renderer, **kwargs)

    def _tick(self, state: InputState) -> None:
        self.flight.tick(state.sticks(), state.button)


# --- vsrc fly in 3D --------------------------------------------------------------------------


def fly3d(
    world,
    method: str,
    inputs: Input,
    *,
    view: str = "fpv",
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
    fov: float = DEFAULT_FOV,
    render_scale: float | None = None,
    on_frame: Callable[[Display, Screen], None] | None = None,
    controller_options: dict | None = None,
    vehicle=None,
) -> FlyResult:
    """Fly one 3D trial in a window (``vsrc fly`` on a 3D world): the flight, its metrics.

    Parameters
    ----------
    world : World3D, or a built-in name or TOML path (loaded by ``load_world3d``)
    method : str
    inputs : Input
        A 3D input (``make_input(..., dims=3)``): the four sticks.
    view : {"fpv", "top", "split"}
    params, hud, overlay, headless, frames, screenshot, size, max_time, frame_dt, fps,
    on_frame
        As :func:`vsrc.app.fly.fly`.
    log_dir : path, optional
        Save the flight (if it started): ``log.parquet`` (LOG3_COLUMNS) and
        ``metrics.json``.
    fov : float
        The camera's horizontal field of view [degrees].
    render_scale : float, optional
        The camera view's rendering scale, in (0, 1] (:data:`vsrc.app.fpv.DEFAULT_SCALE`).
    controller_options : dict, optional
        More keywords for the controller (``shaper``, …).
    vehicle : "point-mass", "lag" or a vehicle, optional
        What :class:`~vsrc.engine.flight3d.Flight3D` flies (the point mass by default;
        :class:`~vsrc.sim.lag3d.Lag3D`).

    Returns
    -------
    FlyResult
        ``trial`` a :class:`Trial3D` (None when the sticks never moved).
    """
    from vsrc.sim.world3d import World3D, load_world3d

    world = world if isinstance(world, World3D) else load_world3d(world)
    params = Params() if params is None else params
    flight = AppFlight3D(world, method, params, controller_options=controller_options,
                         vehicle=vehicle)  # fmt: skip
    warm_up3(world, method, params)
    display = Display(
        inputs,
        size=size,
        headless=headless,
        frame_dt=frame_dt,
        fps=fps,
        title=f"vsrc fly: {world.name}, method {method}, {view}",
        on_frame=on_frame,
        max_frames=frames,
    )
    paths: dict[str, Path] = {}
    renderer = None
    try:
        renderer = Renderer3D(display.size, world, params, display.text, view=view, fov=fov,
                              render_scale=render_scale, like=display.surface)  # fmt: skip
        screen = Flight3DScreen(
            flight,
            renderer,
            hud=hud,
            overlay=overlay,
            title=f"{world.name}   method {method}",
            max_time=max_time,
        )
        how = display.run(screen)
        outcome = screen.outcome if how == "done" else how
        if how == "done":
            trial = Trial3D.of(flight)
            title = "All targets reached" if flight.completed else "Time is up"
            end = MessageScreen(title, metric_lines3(trial), footer="Q or Esc: quit",
                                backdrop=screen.draw)  # fmt: skip
            display.run(end)
        if screenshot is not None:
            paths["screenshot"] = display.screenshot(screenshot)
        frame_rate = display.frame_rate()
        n_frames = display.frames
    finally:
        if renderer is not None:
            renderer.release()
        display.close()
    trial = Trial3D.of(flight) if flight.started else None
    if log_dir is not None and trial is not None:
        paths.update(save_trial3(trial, log_dir))
    return FlyResult(trial=trial, outcome=outcome, frames=n_frames, frame_rate=frame_rate,
                     ticks_per_frame=screen.ticks_per_frame, paths=paths)  # fmt: skip


def save_trial3(trial: Trial3D, log_dir: str | os.PathLike) -> dict[str, Path]:
    """Write a 3D trial into ``log_dir``: ``log.parquet`` and ``metrics.json``, atomically."""
    from vsrc.engine.output import log_parquet_bytes

    out = Path(log_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = out / "log.parquet"
    write_atomic(log, log_parquet_bytes(trial.log))
    metrics = out / "metrics.json"
    data = {**asdict(trial.metrics), "dims": 3}
    write_atomic(metrics, json.dumps(data, indent=2, allow_nan=True) + "\n")
    return {"log": log, "metrics": metrics}
