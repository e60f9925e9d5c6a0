"""Tests of the teleoperation app, and the helpers they share.

:class:`RouteFollower` is a simple closed-loop pilot that flies a world's route
(straight at each waypoint, slowing into each target and pressing the button there):
it completes hallway-1 under every method, so it can stand in for a person at the
stick, through :func:`follower_input`, in tests of the flight loop and the session.
:class:`RouteFollower3D` does the same in a 3D world with mode-2 sticks (it turns to
face the next waypoint first, as a pilot flying first-person does).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vsrc.sim.world import World

__all__ = [
    "CONSENT_TEXT",
    "RouteFollower",
    "RouteFollower3D",
    "SessionDriver",
    "drive_session",
    "killable_session",
    "record_replay",
    "record_replay3",
]

CONSENT_TEXT = """# Consent to take part

You are invited to take part in a study of how people fly a simulated robot with a
joystick. The session takes about an hour.

## What you will do

- Fly a robot through four hallways with five control methods.
- Answer a few questions after each method.

## Your rights

Taking part is voluntary. You may stop at any time without giving a reason, and your
data will then be deleted. Your answers are stored under a subject number only.

By choosing **I agree** you confirm that you have read this text and agree to take part.
"""
"""A consent text for the tests (two screens long at 1280x720 once wrapped: no)."""


class RouteFollower:
    """A :class:`vsrc.pilots.base.Pilot` that flies the route and presses in each target.

    Parameters
    ----------
    cruise : float
        Speed aimed at between waypoints [m/s].
    decel : float
        Deceleration planned into a target [m/s²] (speed ``sqrt(2·decel·distance)``).
    """

    def __init__(self, cruise: float = 2.5, decel: float = 6.0) -> None:
        self.cruise = cruise
        self.decel = decel

    def reset(self, world: World, rng=None) -> None:
        route = (
            world.route
            if world.route is not None
            else np.vstack([world.start] + [t.center for t in world.targets])
        )
        self.route = [tuple(map(float, p)) for p in route]
        self.centers = [tuple(map(float, t.center)) for t in world.targets]
        self.i = 1
        self.last_target = 0
        self.pressed = False

    def act(self, obs) -> tuple[tuple[float, float], bool]:
        if obs.target > self.last_target:  # the press counted: on to the next waypoint
            self.last_target = obs.target
            self.i += 1
            self.pressed = False
        if obs.target >= len(self.centers) or self.i >= len(self.route):
            return (0.0, 0.0), False
        (px, py), (vx, vy) = obs.position, obs.velocity
        wx, wy = self.route[self.i]
        is_target = math.dist((wx, wy), self.centers[obs.target]) < 1e-6
        d = math.hypot(wx - px, wy - py)
        if not is_target and d < 0.25:
            self.i += 1
            return self.act(obs)
        if is_target and d < 0.1 and math.hypot(vx, vy) < 0.3:
            press = not self.pressed
            self.pressed = True
            return (0.0, 0.0), press
        self.pressed = False
        speed = min(self.cruise, math.sqrt(2 * self.decel * d)) if is_target else self.cruise
        ux, uy = ((wx - px) / d, (wy - py) / d) if d > 0 else (0.0, 0.0)
        dvx, dvy = ux * speed, uy * speed
        sx, sy = (2 * dvx - vx) / 5.0, (2 * dvy - vy) / 5.0
        m = max(abs(sx), abs(sy), 1.0)
        return (sx / m, sy / m), False


def record_replay(path, world="hallway-1", method="C", max_time=120.0) -> int:
    """Fly ``world`` with a :class:`RouteFollower` and save its sticks as a replay CSV.

    Returns the number of rows (ticks). The flight is deterministic, so replaying
    the file under the same method flies the same trial.
    """
    from vsrc.engine.trial import run_trial

    trial = run_trial(world, method, RouteFollower(), max_time=max_time)
    assert trial.completed, f"the route follower did not finish {world} under {method}"
    frame = trial.log[["stick_x", "stick_y", "button"]].astype({"button": int})
    frame.to_csv(path, index=False, float_format="%.17g")
    return len(frame)


class RouteFollower3D:
    """A mode-2 pilot for a :class:`~vsrc.engine.flight3d.Flight3D`: it flies the world's
    route, turning to face each waypoint, and presses the button at each target's centre.

    :meth:`act` reads the flight (position, heading) and returns ``(Sticks, button)``;
    :meth:`state` the same as an :class:`~vsrc.app.inputs.InputState`.
    """

    def __init__(self, world, gain: float = 0.5, top: float = 0.6) -> None:
        self.route = [np.asarray(p, dtype=float) for p in world.route[1:]]
        self.centres = [np.asarray(t.center, dtype=float) for t in world.targets]
        self.gain, self.top = gain, top
        self.i = 0
        self.pressed = False

    def act(self, flight):
        from vsrc.engine.flight3d import Sticks

        if self.i >= len(self.route):
            return Sticks(0.0, 0.0), False
        p, wp = flight.position, self.route[self.i]
        d = wp - p
        dist = float(np.linalg.norm(d))
        heading = math.atan2(d[1], d[0]) if math.hypot(d[0], d[1]) > 0.05 else flight.yaw
        err = (heading - flight.yaw + math.pi) % (2 * math.pi) - math.pi
        c, s = math.cos(flight.yaw), math.sin(flight.yaw)
        fwd, right = d[0] * c + d[1] * s, d[0] * s - d[1] * c
        lim = self.top if dist > 1.0 else max(0.08, self.top * dist)
        if dist > 0.6:
            lim *= max(0.0, math.cos(err)) ** 4

        def clip(v: float) -> float:
            return float(min(max(v, -lim), lim))

        sticks = Sticks(clip(self.gain * fwd), clip(self.gain * right),
                        clip(self.gain * d[2]), float(min(max(1.5 * err, -1.0), 1.0)))  # fmt: skip
        if not flight.started and sticks == (0.0, 0.0, 0.0, 0.0):
            sticks = Sticks(0.01, 0.0)
        is_target = any(np.allclose(wp, q) for q in self.centres)
        button = False
        if self.pressed:
            self.pressed = False
            self.i += 1
        elif is_target and dist < 0.08:
            button = self.pressed = True
        elif not is_target and dist < 0.35:
            self.i += 1
        return sticks, button

    def state(self, flight):
        from vsrc.app.inputs import InputState

        sticks, button = self.act(flight)
        return InputState((sticks.right, sticks.forward), button, "ok", False, sticks.climb,
                          sticks.yaw)  # fmt: skip


def record_replay3(path, world="window", method="R3", max_ticks=6000) -> int:
    """Fly a 3D ``world`` with a :class:`RouteFollower3D` and save its sticks as a 3D
    replay CSV; returns the number of rows. Replayed under ``method``, it flies the same
    trial."""
    import pandas as pd

    from vsrc.engine.flight3d import Flight3D
    from vsrc.sim.world3d import load_world3d

    w = load_world3d(world)
    flight = Flight3D(w, method)
    pilot = RouteFollower3D(w)
    rows = []
    while not flight.completed and len(rows) < max_ticks:
        sticks, button = pilot.act(flight)
        flight.tick(sticks, button)
        rows.append((*sticks, int(button)))
    assert flight.completed, f"the 3D route follower did not finish {world} under {method}"
    frame = pd.DataFrame(rows, columns=["stick_forward", "stick_right", "stick_climb",
                                        "stick_yaw", "button"])  # fmt: skip
    frame.to_csv(path, index=False, float_format="%.17g")
    return len(frame)


class SessionDriver:
    """Drives a study session the way a subject would, for tests.

    The stick: a :class:`RouteFollower` per flight (through a ScriptedInput that
    reads the session's ``flight``). The rest by posted pygame key and text events,
    once a screen has been up ``wait`` frames: Enter on every message card; on the
    consent screen End, then Y (or N with ``refuse``); on the demographics form the
    answers of :meth:`demographic_keys`; on each TLX form the ratings of
    :meth:`tlx_values`; on each comment form the text of :meth:`comment` and Enter;
    on each ranking form "Method 2 first" (Down, then Enter until complete, then
    Enter on Continue).

    Parameters
    ----------
    stop_after_first_trial : bool
        Block forever once ``trials.csv`` exists (a test then kills the process).
    stop_after : str, optional
        Block forever once this file of the study directory exists (``comments.csv``).
    refuse : bool
        Refuse consent.
    """

    def __init__(self, *, wait: int = 10, stop_after_first_trial: bool = False,
                 stop_after: str | None = None, refuse: bool = False) -> None:  # fmt: skip
        self.wait = wait
        self.stop_after = "trials.csv" if stop_after_first_trial else stop_after
        self.refuse = refuse
        self.session = None
        self.screens: list = []  # every screen shown, in order (kept alive: ids stay unique)
        self._frames: dict[int, int] = {}
        self._followers: dict[int, Any] = {}

    @staticmethod
    def tlx_values(block: int) -> dict[str, int]:
        """The ratings the driver gives in block ``block`` (a different set per block)."""
        from vsrc.app.forms import TLX_SCALES

        return {s: 50 + 5 * ((i + block) % 5) for i, s in enumerate(TLX_SCALES)}

    @staticmethod
    def comment(block: int | None) -> str:
        """The comment the driver types after block ``block`` (None: at the end); a q, a
        comma and quotes in it (Q must type, the CSV must quote), block 2's empty."""
        if block is None:
            return "quite good, thanks — q"
        return "" if block == 2 else f'block {block}: "smooth", quick'

    @staticmethod
    def demographic_answers(form) -> dict[str, tuple[str, str]]:
        """What the driver answers: item i gets option i mod n, ``other`` when it has one
        (typed: "self-described")."""
        out = {}
        for i, item in enumerate(form.items):
            if item.other:
                out[item.id] = (item.other, "self-described")
            else:
                out[item.id] = (item.options[i % len(item.options)], "")
        return out

    @classmethod
    def demographic_keys(cls, form) -> list:
        """The events that give :meth:`demographic_answers`: a number key on even items,
        Down presses on odd ones, Down to ``other`` and text; Enter after each."""
        import pygame

        events = []
        for i, item in enumerate(form.items):
            label, typed = cls.demographic_answers(form)[item.id]
            k = item.options.index(label)
            if typed:
                events += [_key(pygame.K_DOWN)] * (k + 1)
                events.append(pygame.event.Event(pygame.TEXTINPUT, text=typed))
            elif i % 2 == 0 and k < 9:
                events.append(_key(pygame.K_1 + k))
            else:
                events += [_key(pygame.K_DOWN)] * (k + 1)
            events.append(_key(pygame.K_RETURN))
        return events

    def hook(self, session) -> None:
        self.session = session

    def script(self, now: float):
        flight = None if self.session is None else self.session.flight
        if flight is None or flight.completed:
            return (0.0, 0.0), False
        if hasattr(flight, "yaw"):  # a 3D flight: mode-2 sticks
            follower3 = self._followers.get(id(flight))
            if follower3 is None:
                follower3 = self._followers[id(flight)] = RouteFollower3D(flight.world)
                self._flight_refs = getattr(self, "_flight_refs", []) + [flight]
            return follower3.state(flight)
        follower = self._followers.get(id(flight))
        if follower is None:
            follower = self._followers[id(flight)] = RouteFollower()
            follower.reset(flight.world)
            self._flight_refs = getattr(self, "_flight_refs", []) + [flight]
        return follower.act(flight.observation())

    def on_frame(self, display, screen) -> None:
        import pygame

        from vsrc.app.fly import MessageScreen
        from vsrc.app.forms import (
            CommentForm,
            ConsentScreen,
            DemographicsForm,
            RankingForm,
            TlxForm,
        )

        if self.stop_after and (self.session.study / self.stop_after).exists():
            import time

            time.sleep(600)  # wait to be killed
        key = id(screen)
        if key not in self._frames:
            self.screens.append(screen)
        n = self._frames[key] = self._frames.get(key, 0) + 1
        if n != self.wait:
            return

        def post(*keys):
            for k in keys:
                pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=k, mod=0, unicode=""))
                pygame.event.post(pygame.event.Event(pygame.KEYUP, key=k, mod=0, unicode=""))

        if isinstance(screen, MessageScreen):
            post(pygame.K_RETURN)
        elif isinstance(screen, TlxForm):
            block = int(screen.label.split()[-1])
            for value in self.tlx_values(block).values():
                post(pygame.K_RIGHT, *[pygame.K_RIGHT] * ((value - 50) // 5), pygame.K_DOWN)
            post(pygame.K_RETURN)
        elif isinstance(screen, RankingForm):
            post(pygame.K_DOWN, *[pygame.K_RETURN] * len(screen.labels), pygame.K_RETURN)
        elif isinstance(screen, ConsentScreen):
            post(pygame.K_END, pygame.K_n if self.refuse else pygame.K_y)
        elif isinstance(screen, DemographicsForm):
            for event in self.demographic_keys(screen.form):
                pygame.event.post(event)
        elif isinstance(screen, CommentForm):
            block = None if "last" in screen.title else int(screen.title.split()[-1][:-1])
            pygame.event.post(pygame.event.Event(pygame.TEXTINPUT, text=self.comment(block)))
            post(pygame.K_RETURN)


def _key(k):
    import pygame

    return pygame.event.Event(pygame.KEYDOWN, key=k, mod=0, unicode="")


def drive_session(study_dir, config, *, frame_dt: float = 0.05, lsl=None, also=None,
                  max_frames: int = 20000, **driver_options):  # fmt: skip
    """Run a headless session with a :class:`SessionDriver`; its result, driver and display.

    ``also(display, screen)`` runs after the driver on every frame (a test injects a
    crash or a quit there); ``lsl`` goes to :func:`~vsrc.app.session.run_session`.
    """
    from vsrc.app.inputs import ScriptedInput
    from vsrc.app.session import run_session

    driver = SessionDriver(**driver_options)
    seen = {}

    def on_frame(display, screen):
        seen["display"] = display
        driver.on_frame(display, screen)
        if also is not None:
            also(display, screen)

    result = run_session(
        study_dir,
        config,
        ScriptedInput(driver.script),
        input_name="scripted",
        headless=True,
        frame_dt=frame_dt,
        on_frame=on_frame,
        max_frames=max_frames,
        record_text=True,
        session_hook=driver.hook,
        lsl=lsl,
    )
    return result, driver, seen["display"]


def full_config(study_dir, subject: int = 1, consent=None):
    """The short session of the full-session tests: consent (:data:`CONSENT_TEXT`,
    written to ``consent`` or to ``study_dir``'s sibling ``consent.md``), the default
    demographics, comments, two methods on hallway-1 once each, a 1 s practice."""
    from pathlib import Path

    from vsrc.app.session import SessionConfig

    consent = Path(consent) if consent else Path(study_dir).parent / "consent.md"
    if not consent.exists():
        consent.write_text(CONSENT_TEXT, encoding="utf-8")
    return SessionConfig(subject=subject, methods=("R3", "C"), worlds=("hallway-1",),
                         repetitions=1, practice_seconds=1.0, consent=consent)  # fmt: skip


def killable_session(study_dir, full: bool = False) -> None:
    """The short session of the resume test, blocking once its first trial is saved
    (``full``: the :func:`full_config` session, blocking once the first comment is).

    Run it in a subprocess (``python -c "from tests.app import killable_session; ..."``)
    and kill that.
    """
    from vsrc.app.session import SessionConfig

    if full:
        drive_session(study_dir, full_config(study_dir), stop_after="comments.csv")
        return
    config = SessionConfig(subject=1, methods=("R3", "C"), worlds=("hallway-1",),
                           repetitions=1, practice_seconds=1.0)  # fmt: skip
    drive_session(study_dir, config, stop_after_first_trial=True)
