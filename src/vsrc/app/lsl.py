"""Lab Streaming Layer output: event markers and the 100 Hz flight state (``--lsl``).

A session (``vsrc study run --lsl``) or a flight (``vsrc fly --lsl``) opens two LSL
outlets, so that a recorder (LabRecorder, an EEG or eye-tracker suite) stores the
app's events and state on the same clock as its other streams:

``NAME-markers`` (type ``Markers``, one string channel, irregular rate)
    One marker per event, a JSON object whose first key is ``event``
    (:data:`MARKER_EVENTS`), e.g.
    ``{"event":"trial_start","subject":3,"block":2,"trial":1,"method":"R3","world":"hallway-1"}``.
``NAME-state`` (type ``vsrc-state``, :data:`STATE_CHANNELS` double channels, 100 Hz)
    One sample per physics tick of a flight (practice included; none between
    flights), the channels labelled, with units, in the stream's XML description
    (``desc/channels/channel/{label,unit,type}``).

Timestamps are the app's loop clock mapped onto the LSL clock
(:meth:`LslStreams.sync`): a tick's sample carries the time of that tick, not the time
it was computed (up to one frame later, docs/app.md "Measured input latency"), so
the samples are evenly spaced by 10 ms. A headless run's loop clock is not real
time, and neither are its timestamps.

pylsl is imported when :class:`LslStreams` is made, never when this module is;
without it :func:`require_pylsl` raises ImportError naming the extra,
``pip install 'vsrc[lsl]'``.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from vsrc.core.law import OUT
from vsrc.sim.contact import SOLID_CONTACT, nearest_distance
from vsrc.sim.dynamics import DT

__all__ = [
    "MARKER_EVENTS",
    "STATE_CHANNELS",
    "STATE_RATE",
    "FlightStreamer",
    "LslStreams",
    "require_pylsl",
]

STATE_RATE: float = 1.0 / DT
"""Nominal rate of the state stream [Hz]: one sample per physics tick."""

STATE_CHANNELS: tuple[tuple[str, str, str], ...] = (
    ("trial_time", "s", "time since the trial's first command (NaN before it)"),
    ("block", "", "method block of the trial, from 1 (0: practice or vsrc fly)"),
    ("trial", "", "trial within the block, from 1 (0: practice or vsrc fly)"),
    ("x", "m", "position at the start of the tick"),
    ("y", "m", ""),
    ("vx", "m/s", "velocity at the start of the tick"),
    ("vy", "m/s", ""),
    ("stick_x", "1", "the stick read this tick, in [-1, 1]"),
    ("stick_y", "1", ""),
    ("button", "", "1 while the 'reached' button is down"),
    ("override", "", "1 while the operator's override is held"),
    ("cmd_x", "m/s", "the commanded velocity (NaN before the first command)"),
    ("cmd_y", "m/s", ""),
    ("scale_x", "1", "the law's scales along its local axes (NaN before the first command)"),
    ("scale_y", "1", ""),
    ("risk", "1", "the overall risk C_r (NaN before the first command)"),
    ("target", "", "index of the current target before this tick, from 0"),
    ("contact", "", "1 while touching a wall (the log's contact)"),
    ("clearance", "m", "distance to the nearest wall minus the robot radius"),
)
"""The state stream's channels: ``(label, unit, description)``, in channel order; the
values are the trial log's (``vsrc.engine.columns.LOG_TABLE``) for the same tick."""

MARKER_EVENTS: dict[str, str] = {
    "session_start": "a session opens (subject, from: the first step left)",
    "session_end": "it ends (status: finished or stopped)",
    "form_shown": "a form appears (form: demographics, tlx, comment, ranking; block or question)",
    "form_done": "it is answered and saved (same fields)",
    "practice_start": "the practice flight appears",
    "practice_end": "it ends",
    "trial_ready": "a trial's flight appears, the robot at rest (block, trial, method, "
    "world, label)",
    "trial_start": "the trial's first command: its t = 0 (same fields)",
    "target_reached": "a press inside the current target (target: its number, from 1)",
    "contact": "the robot touches a wall",
    "contact_end": "it leaves the wall",
    "trial_end": "the flight ends (outcome: completed, timeout, quit; t_trial [s])",
}
"""Every marker's ``event`` and when it is sent."""


def require_pylsl() -> Any:
    """Import and return pylsl, or say which extra to install.

    Raises
    ------
    ImportError
        ``the LSL streams need pylsl: pip install 'vsrc[lsl]'`` when it is missing (or
        its liblsl cannot be loaded).
    """
    try:
        import pylsl
    except (ImportError, RuntimeError, OSError) as exc:  # pylsl raises RuntimeError without liblsl
        raise ImportError("the LSL streams need pylsl: pip install 'vsrc[lsl]'") from exc
    return pylsl


class LslStreams:
    """The two LSL outlets of a session or a flight: markers and state.

    Parameters
    ----------
    name : str
        Stream name prefix: the outlets are ``NAME-markers`` and ``NAME-state``.
    source_id : str, optional
        Prefix of the outlets' source ids (``SOURCE-markers``, ``SOURCE-state``), which
        let a recorder pick the streams up again after a restart; ``NAME`` by default.
    info : dict, optional
        Extra fields for the streams' XML description (e.g. ``{"subject": 3}``).

    Raises
    ------
    ImportError
        Without pylsl (:func:`require_pylsl`).
    """

    def __init__(
        self, name: str = "vsrc", *, source_id: str | None = None, info: dict | None = None
    ) -> None:
        from vsrc import __version__

        pl = self._pl = require_pylsl()
        sid = source_id or name
        self.name = name
        markers = pl.StreamInfo(f"{name}-markers", "Markers", 1, pl.IRREGULAR_RATE,
                                pl.cf_string, f"{sid}-markers")  # fmt: skip
        state = pl.StreamInfo(f"{name}-state", "vsrc-state", len(STATE_CHANNELS), STATE_RATE,
                              pl.cf_double64, f"{sid}-state")  # fmt: skip
        for stream in (markers, state):
            desc = stream.desc()
            acq = desc.append_child("acquisition")
            acq.append_child_value("manufacturer", "vsrc")
            acq.append_child_value("version", __version__)
            for key, value in (info or {}).items():
                desc.append_child_value(str(key), str(value))
        channels = state.desc().append_child("channels")
        for label, unit, what in STATE_CHANNELS:
            ch = channels.append_child("channel")
            ch.append_child_value("label", label)
            ch.append_child_value("unit", unit)
            ch.append_child_value("type", "vsrc")
            ch.append_child_value("description", what)
        self.markers = pl.StreamOutlet(markers)
        self.state_outlet = pl.StreamOutlet(state, max_buffered=360)
        self._offset = pl.local_clock()

    def sync(self, loop_now: float) -> None:
        """Tie the loop clock to the LSL clock: loop time ``loop_now`` [s] is LSL's now."""
        self._offset = self._pl.local_clock() - loop_now

    def timestamp(self, loop_time: float) -> float:
        """The LSL time [s] of loop time ``loop_time`` [s]."""
        return self._offset + loop_time

    def marker(self, event: str, loop_time: float, **fields: Any) -> str:
        """Push one marker at loop time ``loop_time`` [s]; the string sent."""
        fields = {k: None if isinstance(v, float) and not math.isfinite(v) else v
                  for k, v in fields.items()}  # fmt: skip
        text = json.dumps({"event": event, **fields}, separators=(",", ":"),
                          ensure_ascii=False, allow_nan=False, default=str)  # fmt: skip
        self.markers.push_sample([text], self.timestamp(loop_time))
        return text

    def state(self, values: list[float], loop_time: float) -> None:
        """Push one state sample (:data:`STATE_CHANNELS` order) at loop time ``loop_time``."""
        self.state_outlet.push_sample(values, self.timestamp(loop_time))

    def close(self) -> None:
        """Close both outlets (recorders see the streams end)."""
        self.markers = self.state_outlet = None  # liblsl destroys an outlet with its handle


class FlightStreamer:
    """A :class:`~vsrc.app.fly.FlightScreen`'s ``on_tick``: state samples and tick markers.

    Per tick it pushes one state sample and the markers of what the tick did:
    ``trial_start`` (the first command), ``target_reached``, ``contact`` and
    ``contact_end``.

    Parameters
    ----------
    streams : LslStreams
    flight : vsrc.engine.trial.Flight
    block, trial : int
        The channels of the same names (0 outside a study trial); in the markers too
        when they are not 0.
    fields : dict
        Added to every marker (subject, method, world, …).
    """

    def __init__(self, streams: LslStreams, flight: Any, *, block: int = 0, trial: int = 0,
                 **fields: Any) -> None:  # fmt: skip
        self.streams = streams
        self.flight = flight
        self.block = float(block)
        self.trial = float(trial)
        self.fields = {**({"block": block, "trial": trial} if block or trial else {}), **fields}
        self._started = False
        self._contact = False
        self._limit = flight.r_s + (SOLID_CONTACT if flight.walls == "solid" else 0.0)
        self._solid = flight.walls == "solid"
        self._point = np.zeros((1, 2))

    def __call__(self, t: float, position, velocity, target: int, state: Any) -> None:
        flight = self.flight
        if flight.started and not self._started:
            self._started = True
            self.streams.marker("trial_start", t, **self.fields)
        self._point[0, 0], self._point[0, 1] = position
        distance = float(nearest_distance(self._point, flight.segments)[0])
        contact = distance <= self._limit if self._solid else distance < self._limit
        if contact != self._contact:
            self._contact = contact
            self.streams.marker("contact" if contact else "contact_end", t, **self.fields)
        if flight.target > target:
            self.streams.marker("target_reached", t, target=target + 1, **self.fields)
        nan = math.nan
        if flight.started:
            d = flight.diagnostics
            law = [d[OUT.VX], d[OUT.VY], d[OUT.SCALE_X], d[OUT.SCALE_Y], d[OUT.RISK]]
            trial_time = (flight.k - 1 - flight.k0) * DT
        else:
            law, trial_time = [nan] * 5, nan
        stick = state.stick
        self.streams.state([
            trial_time, self.block, self.trial, float(position[0]), float(position[1]),
            float(velocity[0]), float(velocity[1]), float(stick[0]), float(stick[1]),
            float(bool(state.button)), float(bool(flight.override)), *law, float(target),
            float(contact), distance - flight.params.robot_radius,
        ], t)  # fmt: skip
