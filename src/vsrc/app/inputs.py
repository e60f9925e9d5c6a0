"""Operator input behind one small interface: joystick, keyboard, replay, script.

Every input is an object with three methods::

    handle_event(event)  # a pygame event from the window's queue (ignore what is not yours)
    read(now)            # -> InputState(stick, button, status); called once per 100 Hz tick
    reset()              # a new screen or flight begins: forget held keys, restart a replay

``now`` [s] is the time of the tick on the app's loop clock (it grows by exactly
``DT`` = 0.01 s from one tick to the next). ``stick`` is the normalised deflection
``(x, y)``, each axis in [-1, 1], x right and y forward/up; ``button`` is whether the
"reached" button is down; ``status`` is ``"ok"`` or a short sentence for the banner
(``"joystick disconnected"``), in which case the stick is zero.

* :class:`JoystickInput` — any SDL joystick (the paper's Logitech Extreme 3D Pro);
  hot-plug, configurable axes, inversion and dead zone; trigger = button 0.
* :class:`KeyboardInput` — arrows or WASD, ramping to full deflection in 0.3 s; space.
* :class:`ReplayInput` — a recorded stick and button sequence, one row per tick.
* :class:`ScriptedInput` — the in-memory stand-in for tests: a function of time.

Joysticks are reached through a *bus* (``count()``, ``open(device_index)``):
:class:`PygameJoysticks` by default, or :class:`MemoryJoysticks`, an in-memory bus
whose :class:`MemoryJoystick` devices a test can plug, move and unplug.

Nothing here imports pygame at module import time; the classes that need it call
:func:`require_pygame`, whose ImportError says which extra to install.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

__all__ = [
    "AXES_3D",
    "DISCONNECTED",
    "NO_JOYSTICK",
    "OK",
    "Input",
    "InputState",
    "JoystickInput",
    "KeyboardInput",
    "MemoryJoystick",
    "MemoryJoysticks",
    "PygameJoysticks",
    "REPLAY3_COLUMNS",
    "Replay3DInput",
    "ReplayInput",
    "ScriptedInput",
    "apply_dead_zone",
    "make_input",
    "require_pygame",
]

OK = "ok"
"""The status of an input that works."""

DISCONNECTED = "joystick disconnected"
"""The status after the joystick in use was unplugged (the stick reads zero)."""

NO_JOYSTICK = "no joystick connected"
"""The status of a joystick input that has never seen a joystick."""

AXES_3D: tuple[int, int, int, int] = (3, 4, 0, 1)
"""The joystick axes of a 3D flight by default (mode 2): the right stick's x and y,
the left stick's x (yaw) and y (climb), as SDL numbers a gamepad's (Xbox, PlayStation)."""


def require_pygame() -> Any:
    """Import and return pygame (pygame-ce), or say which extra to install.

    Raises
    ------
    ImportError
        ``the vsrc app needs pygame-ce: pip install 'vsrc[app]'`` when it is missing.
    """
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as exc:
        raise ImportError("the vsrc app needs pygame-ce: pip install 'vsrc[app]'") from exc
    return pygame


@dataclass(frozen=True, slots=True)
class InputState:
    """One reading of an input.

    Attributes
    ----------
    stick : (float, float)
        Normalised deflection ``(x, y)``, each axis in [-1, 1]; x right, y forward (up
        on the screen).
    button : bool
        The "reached" button is down (or was pressed since the last reading).
    status : str
        :data:`OK`, or why the input is not usable (then ``stick`` is zero).
    override : bool
        The operator holds the override button (bypass the risk scaling).
    climb, yaw : float
        The left stick of a 3D flight (mode 2), each in [-1, 1]: climb up positive,
        yaw positive to the left (counter-clockwise seen from above); 0 in 2D.
    """

    stick: tuple[float, float] = (0.0, 0.0)
    button: bool = False
    status: str = OK
    override: bool = False
    climb: float = 0.0
    yaw: float = 0.0

    def sticks(self) -> Any:
        """The mode-2 :class:`~vsrc.engine.flight3d.Sticks` of this reading: forward =
        ``stick[1]``, right = ``stick[0]``, climb, yaw.

        Examples
        --------
        >>> InputState((0.25, 1.0), climb=-0.5, yaw=1.0).sticks()
        Sticks(forward=1.0, right=0.25, climb=-0.5, yaw=1.0)
        """
        from vsrc.engine.flight3d import Sticks

        return Sticks(self.stick[1], self.stick[0], self.climb, self.yaw)

    @property
    def ok(self) -> bool:
        """True when the input works."""
        return self.status == OK


class Input(Protocol):
    """What the app needs from an input device (see the module docstring)."""

    def handle_event(self, event: Any) -> None:
        """Take note of one pygame event; ignore the ones that are not for this input."""

    def read(self, now: float) -> InputState:
        """The stick and button for the tick at loop time ``now`` [s]."""

    def reset(self) -> None:
        """Start afresh: a new screen or flight begins."""


def apply_dead_zone(value: float, dead_zone: float) -> float:
    """Remove a dead zone from one axis reading and rescale the rest to [-1, 1].

    ``|value| <= dead_zone`` reads 0; beyond it the reading grows linearly from 0 to 1
    at full deflection, so there is no jump at the edge of the dead zone.

    Parameters
    ----------
    value : float
        Raw axis reading (clipped to [-1, 1] first).
    dead_zone : float
        Half-width of the dead zone, in [0, 1).

    Examples
    --------
    >>> apply_dead_zone(0.04, 0.05), apply_dead_zone(-1.0, 0.05), apply_dead_zone(0.75, 0.5)
    (0.0, -1.0, 0.5)
    >>> apply_dead_zone(0.3, 0.0)
    0.3
    """
    v = min(max(float(value), -1.0), 1.0)
    if abs(v) <= dead_zone:
        return 0.0
    return math.copysign((abs(v) - dead_zone) / (1.0 - dead_zone), v)


# --- joysticks -------------------------------------------------------------------------------


class PygameJoysticks:
    """The joystick bus of SDL, through pygame's joystick module."""

    def __init__(self) -> None:
        self._pg = require_pygame()
        self._pg.joystick.init()

    def count(self) -> int:
        """Number of joysticks connected now."""
        return self._pg.joystick.get_count()

    def open(self, device_index: int) -> Any:
        """Open the joystick at ``device_index`` (a ``pygame.joystick.JoystickType``)."""
        return self._pg.joystick.Joystick(device_index)


@dataclass(eq=False)
class MemoryJoystick:
    """An in-memory joystick for tests: set ``axes`` and ``buttons`` by hand.

    It has the methods of ``pygame.joystick.JoystickType`` that :class:`JoystickInput`
    uses; once unplugged (``connected`` false) reading it raises, as a vanished SDL
    device does.

    Examples
    --------
    >>> js = MemoryJoystick(instance_id=7, axes=[0.0, -1.0])
    >>> js.get_axis(1), js.get_button(0), js.get_numaxes()
    (-1.0, False, 2)
    """

    instance_id: int = 0
    name: str = "memory joystick"
    axes: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0])
    buttons: list[bool] = field(default_factory=lambda: [False] * 12)
    connected: bool = True

    def _check(self) -> None:
        if not self.connected:
            raise RuntimeError(f"{self.name} (instance {self.instance_id}) is unplugged")

    def get_instance_id(self) -> int:
        return self.instance_id

    def get_name(self) -> str:
        return self.name

    def get_numaxes(self) -> int:
        return len(self.axes)

    def get_numbuttons(self) -> int:
        return len(self.buttons)

    def get_axis(self, i: int) -> float:
        self._check()
        return float(self.axes[i])

    def get_button(self, i: int) -> bool:
        self._check()
        return bool(self.buttons[i])


class MemoryJoysticks:
    """An in-memory joystick bus: plug and unplug :class:`MemoryJoystick` devices.

    :meth:`plug` and :meth:`unplug` return the pygame event SDL would post
    (``JOYDEVICEADDED`` with ``device_index``, ``JOYDEVICEREMOVED`` with
    ``instance_id``); post it or hand it to :meth:`JoystickInput.handle_event`.
    """

    def __init__(self, *joysticks: MemoryJoystick) -> None:
        self._pg = require_pygame()
        self.devices: list[MemoryJoystick] = list(joysticks)

    def count(self) -> int:
        return len(self.devices)

    def open(self, device_index: int) -> MemoryJoystick:
        return self.devices[device_index]

    def plug(self, joystick: MemoryJoystick) -> Any:
        """Connect a joystick; returns its ``JOYDEVICEADDED`` event."""
        joystick.connected = True
        self.devices.append(joystick)
        return self._pg.event.Event(self._pg.JOYDEVICEADDED, device_index=len(self.devices) - 1)

    def unplug(self, joystick: MemoryJoystick) -> Any:
        """Disconnect a joystick; returns its ``JOYDEVICEREMOVED`` event."""
        joystick.connected = False
        self.devices.remove(joystick)
        return self._pg.event.Event(self._pg.JOYDEVICEREMOVED, instance_id=joystick.instance_id)


class JoystickInput:
    """Stick and button from an SDL joystick, with hot-plug.

    The first joystick connected (and still connected) is used. Unplugging it
    (``JOYDEVICEREMOVED``, or a read that fails) makes the stick read zero at once
    with status :data:`DISCONNECTED`; plugging one in (``JOYDEVICEADDED``) goes on
    with it.

    Parameters
    ----------
    axes : (int, int) or (int, int, int, int)
        Joystick axes giving stick x and stick y; for a 3D flight (mode 2) four:
        the right stick's x and y, then the left stick's x (yaw) and y (climb) —
        :data:`AXES_3D` (``3,4,0,1``, a gamepad's layout under SDL) by default.
    invert : (bool, bool)
        Negate the x or y axis (in 3D: both sticks' x, or both sticks' y). SDL reads a
        stick pushed forward as negative (so does the Logitech Extreme 3D Pro), hence
        y is inverted by default: forward = +y, and in 3D the left stick pushed up
        climbs. The left stick's x is read as yaw to the right (so ``yaw`` is its
        negative: positive yaw turns left).
    dead_zone : float
        Per-axis dead zone in [0, 1) (see :func:`apply_dead_zone`).
    button : int
        The joystick button that means "reached" (0 is the Extreme 3D Pro's trigger).
    override_button : int
        The button that, held, overrides the risk scaling (1: the thumb button).
    bus : object, optional
        Where joysticks come from: ``count()`` and ``open(device_index)``;
        :class:`PygameJoysticks` when omitted, :class:`MemoryJoysticks` in tests.

    Notes
    -----
    A press of the button is latched: a press and release between two ticks still
    reads as down on the next tick, so a quick click is never lost.
    """

    def __init__(
        self,
        *,
        axes: tuple[int, int] = (0, 1),
        invert: tuple[bool, bool] = (False, True),
        dead_zone: float = 0.05,
        button: int = 0,
        override_button: int = 1,
        bus: Any = None,
    ) -> None:
        if len(axes) not in (2, 4) or min(axes) < 0:
            raise ValueError(f"axes must be two (2D) or four (3D) axis numbers >= 0, got {axes!r}")
        if not 0.0 <= dead_zone < 1.0:
            raise ValueError(f"dead_zone must be in [0, 1), got {dead_zone!r}")
        if button < 0:
            raise ValueError(f"button must be a button number >= 0, got {button!r}")
        self._pg = require_pygame()
        self.axes = tuple(int(a) for a in axes)
        self.invert = (bool(invert[0]), bool(invert[1]))
        self.dead_zone = float(dead_zone)
        self.button = int(button)
        self.override_button = int(override_button)
        self.bus = PygameJoysticks() if bus is None else bus
        self._devices: dict[int, Any] = {}  # instance id -> device, in plug order
        self._seen_one = False
        self._latched = False
        for i in range(self.bus.count()):
            self._open(i)

    @property
    def name(self) -> str | None:
        """The name of the joystick in use, or None."""
        device = self._active()
        return None if device is None else device.get_name()

    def _active(self) -> Any:
        return next(iter(self._devices.values()), None)

    def _open(self, device_index: int) -> None:
        try:
            device = self.bus.open(device_index)
            iid = device.get_instance_id()
        except (self._pg.error, IndexError, RuntimeError):
            return
        if iid not in self._devices:
            self._devices[iid] = device
            self._seen_one = True

    def _drop(self, iid: int) -> None:
        if self._devices and next(iter(self._devices)) == iid:
            self._latched = False
        self._devices.pop(iid, None)

    def handle_event(self, event: Any) -> None:
        pg = self._pg
        if event.type == pg.JOYDEVICEADDED:
            self._open(event.device_index)
        elif event.type == pg.JOYDEVICEREMOVED:
            self._drop(event.instance_id)
        elif event.type == pg.JOYBUTTONDOWN and event.button == self.button:
            device = self._active()
            if device is not None and getattr(event, "instance_id", None) in (
                None,
                device.get_instance_id(),
            ):
                self._latched = True

    def read(self, now: float) -> InputState:
        device = self._active()
        if device is None:
            return InputState((0.0, 0.0), False, DISCONNECTED if self._seen_one else NO_JOYSTICK)
        try:
            raw = [device.get_axis(a) if a < device.get_numaxes() else 0.0 for a in self.axes]
            n_buttons = device.get_numbuttons()
            down = self.button < n_buttons and bool(device.get_button(self.button))
            held = self.override_button < n_buttons and bool(
                device.get_button(self.override_button)
            )
        except (self._pg.error, RuntimeError):  # vanished before its event arrived
            self._drop(device.get_instance_id())
            return self.read(now)
        inv = self.invert * (len(raw) // 2)
        stick = [
            apply_dead_zone(-v if i else v, self.dead_zone) for v, i in zip(raw, inv, strict=True)
        ]
        button = down or self._latched
        self._latched = False
        if len(stick) == 4:  # mode 2: the left stick's x to the right is a yaw to the right
            return InputState((stick[0], stick[1]), button, OK, held, stick[3], -stick[2] + 0.0)
        return InputState((stick[0], stick[1]), button, OK, held)

    def reset(self) -> None:
        self._latched = False


# --- keyboard --------------------------------------------------------------------------------


class KeyboardInput:
    """Stick from the arrow keys or WASD, button from the space bar.

    A held key moves its axis toward full deflection at a constant rate, reaching it
    in ``ramp_time``; released, the axis returns to zero at the same rate (opposite
    keys cancel). Holding Shift aims at ``fine`` instead of full deflection, for
    small, precise moves.

    With ``dims=3`` (a 3D flight, mode 2) W/S and A/D (or the arrows) are the right
    stick — forward/back and left/right in the robot's frame — R/F climb and descend,
    Q/E yaw left and right (the left stick); each ramps the same way.

    Parameters
    ----------
    ramp_time : float
        Time from rest to full deflection and back [s].
    fine : float
        Deflection aimed at while Shift is held, in (0, 1].
    dims : {2, 3}
        The 2D keys, or the 3D ones as well.
    """

    def __init__(self, *, ramp_time: float = 0.3, fine: float = 0.4, dims: int = 2) -> None:
        if not ramp_time > 0:
            raise ValueError(f"ramp_time must be > 0 [s], got {ramp_time!r}")
        if not 0 < fine <= 1:
            raise ValueError(f"fine must be in (0, 1], got {fine!r}")
        if dims not in (2, 3):
            raise ValueError(f"dims must be 2 or 3, got {dims!r}")
        pg = self._pg = require_pygame()
        self.ramp_time = float(ramp_time)
        self.fine = float(fine)
        self.dims = dims
        # key -> (axis, sign); axes: 0 stick x (right), 1 stick y (forward), 2 climb, 3 yaw
        self._dirs = {
            pg.K_LEFT: (0, -1), pg.K_a: (0, -1), pg.K_RIGHT: (0, 1), pg.K_d: (0, 1),
            pg.K_UP: (1, 1), pg.K_w: (1, 1), pg.K_DOWN: (1, -1), pg.K_s: (1, -1),
        }  # fmt: skip
        if dims == 3:
            self._dirs.update({pg.K_r: (2, 1), pg.K_f: (2, -1), pg.K_q: (3, 1), pg.K_e: (3, -1)})
        self._n = 4 if dims == 3 else 2
        self._shift = (pg.K_LSHIFT, pg.K_RSHIFT)
        self.reset()

    def reset(self) -> None:
        self._held: set[int] = set()
        self._space = False
        self._latched = False
        self._value = [0.0] * self._n
        self._last: float | None = None

    def handle_event(self, event: Any) -> None:
        pg = self._pg
        if event.type == pg.KEYDOWN:
            if event.key in self._dirs or event.key in self._shift:
                self._held.add(event.key)
            elif event.key == pg.K_SPACE:
                self._space = self._latched = True
        elif event.type == pg.KEYUP:
            self._held.discard(event.key)
            if event.key == pg.K_SPACE:
                self._space = False
        elif event.type == getattr(pg, "WINDOWFOCUSLOST", None):
            self._held.clear()
            self._space = False

    def read(self, now: float) -> InputState:
        dt = 0.0 if self._last is None else max(0.0, now - self._last)
        self._last = now
        reach = self.fine if any(k in self._held for k in self._shift) else 1.0
        target = [0.0] * self._n
        for key in self._held:
            if key in self._dirs:
                axis, sign = self._dirs[key]
                target[axis] += sign
        step = dt / self.ramp_time
        for axis in range(self._n):
            goal = max(-1.0, min(1.0, target[axis])) * reach
            v = self._value[axis]
            self._value[axis] = min(v + step, goal) if goal > v else max(v - step, goal)
        button = self._space or self._latched
        self._latched = False
        v = self._value
        if self._n == 4:
            return InputState((v[0], v[1]), button, OK, False, v[2], v[3])
        return InputState((v[0], v[1]), button, OK)


# --- replay and script -----------------------------------------------------------------------


class ReplayInput:
    """Play back a recorded stick and button sequence: row ``k`` at the ``k``-th read.

    After the last row the stick rests at zero (and :attr:`ended` is true); the status
    stays ``"ok"``: the end of a recording is no trouble worth a banner.

    Parameters
    ----------
    pilot : vsrc.pilots.ReplayPilot
        The recording (see :meth:`from_file`).
    """

    def __init__(self, pilot: Any) -> None:
        self.pilot = pilot
        self.reset()

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> ReplayInput:
        """Read a replay CSV (``stick_x, stick_y, button``) or a trial's ``log.parquet``.

        Raises
        ------
        ValueError
            Naming the file, the column or row and the problem.
        """
        from vsrc.pilots import ReplayPilot

        return cls(ReplayPilot.from_file(path))

    def reset(self) -> None:
        self.pilot.reset(None, None)
        self._k = 0

    def handle_event(self, event: Any) -> None:
        pass

    @property
    def ended(self) -> bool:
        """Every row has been played."""
        return self._k >= len(self.pilot)

    def read(self, now: float) -> InputState:
        stick, button = self.pilot.act(None)
        self._k += 1
        return InputState((float(stick[0]), float(stick[1])), bool(button), OK)


REPLAY3_COLUMNS: tuple[str, ...] = (
    "stick_forward", "stick_right", "stick_climb", "stick_yaw", "button",
)  # fmt: skip
"""The columns of a 3D replay (a 3D trial's log has them,
:data:`vsrc.engine.flight3d.LOG3_COLUMNS`)."""


class Replay3DInput:
    """Play back a recorded mode-2 sequence in a 3D flight: row ``k`` at the ``k``-th read.

    The file is a CSV with the columns :data:`REPLAY3_COLUMNS` (each stick in
    [-1, 1], the button 0/1 or true/false), or a 3D trial's ``log.parquet``, one row
    per 10 ms tick. After the last row the sticks rest at zero (:attr:`ended`).

    Parameters
    ----------
    rows : array_like, shape (K, 5)
        ``forward, right, climb, yaw, button`` per tick.
    """

    def __init__(self, rows) -> None:
        a = np.asarray(rows, dtype=np.float64).reshape(-1, 5)
        self.rows = a
        self.reset()

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> Replay3DInput:
        """Read a 3D replay (CSV or ``.parquet``).

        Raises
        ------
        ValueError
            One line naming the file and, where it applies, the column and the row.
        """
        import pandas as pd

        from vsrc.pilots.replay import MAX_REPLAY_BYTES

        p = Path(path)
        if p.is_dir():
            raise ValueError(f"{p}: is a directory, not a replay file")
        try:
            size = p.stat().st_size
        except FileNotFoundError:
            raise ValueError(f"{p}: no such replay file") from None
        except OSError as exc:
            raise ValueError(f"{p}: cannot read: {exc.strerror or exc}") from None
        if size > MAX_REPLAY_BYTES:
            raise ValueError(f"{p}: too large for a replay: {size} bytes, the limit is "
                             f"{MAX_REPLAY_BYTES}")  # fmt: skip
        try:
            if p.suffix == ".parquet":
                frame = pd.read_parquet(p)
            else:
                frame = pd.read_csv(p, skipinitialspace=True, encoding="utf-8-sig")
        except (OSError, ValueError, UnicodeDecodeError, pd.errors.ParserError) as exc:
            raise ValueError(f"{p}: cannot be read as a replay: {exc}") from None
        frame.columns = [str(c).strip() for c in frame.columns]
        missing = [c for c in REPLAY3_COLUMNS if c not in frame.columns]
        if missing:
            raise ValueError(f"{p}: missing column(s) {', '.join(missing)}; a 3D replay needs "
                             f"{', '.join(REPLAY3_COLUMNS)}")  # fmt: skip
        out = np.empty((len(frame), 5))
        for j, name in enumerate(REPLAY3_COLUMNS):
            col = frame[name]
            if name == "button":
                text = col.astype(str).str.strip().str.lower()
                values = text.map({"1": 1.0, "0": 0.0, "true": 1.0, "false": 0.0,
                                   "1.0": 1.0, "0.0": 0.0})  # fmt: skip
            else:
                values = pd.to_numeric(col, errors="coerce")
            bad = values.isna() | ~np.isfinite(values.astype(float))
            if name != "button":
                bad |= values.abs() > 1.0
            if bad.any():
                i = int(np.argmax(bad.to_numpy()))
                rule = "0/1 or true/false" if name == "button" else "a number in [-1, 1]"
                cell = col.iloc[i]
                shown = repr(cell) if isinstance(cell, str) else f"{cell}"
                raise ValueError(f"{p}: row {i + 1}, column {name}: must be {rule}, got "
                                 f"{shown}")  # fmt: skip
            out[:, j] = values.astype(float).to_numpy()
        return cls(out)

    def reset(self) -> None:
        self._k = 0

    def handle_event(self, event: Any) -> None:
        pass

    @property
    def ended(self) -> bool:
        """Every row has been played."""
        return self._k >= len(self.rows)

    def read(self, now: float) -> InputState:
        k = self._k
        self._k += 1
        if k >= len(self.rows):
            return InputState((0.0, 0.0), False, OK)
        f, r, c, y, b = (float(v) for v in self.rows[k])
        return InputState((r, f), b > 0.5, OK, False, c, y)


class ScriptedInput:
    """The in-memory stand-in for tests: the stick and button as a function of time.

    Parameters
    ----------
    script : callable or sequence
        ``script(now) -> (stick, button)`` or ``-> InputState``; or a sequence of
        ``(stick, button)`` rows, row ``k`` at the ``k``-th read (zero after the end).
    status : str
        The status reported while the script gives no :class:`InputState` itself;
        a test may change it (the stick then reads zero, as for a real device).

    Attributes
    ----------
    events : list
        Every event handed to :meth:`handle_event`, for tests to inspect.
    reads : int
        Reads since the last :meth:`reset`.

    Examples
    --------
    >>> inp = ScriptedInput([((0.5, 0.0), False), ((1.0, 0.0), True)])
    >>> [(s.stick, s.button, s.status) for s in (inp.read(0.01 * k) for k in range(3))]
    [((0.5, 0.0), False, 'ok'), ((1.0, 0.0), True, 'ok'), ((0.0, 0.0), False, 'ok')]
    """

    def __init__(self, script: Callable[[float], Any] | Sequence, *, status: str = OK) -> None:
        self.script = script
        self.status = status
        self.events: list[Any] = []
        self.reads = 0

    def reset(self) -> None:
        self.reads = 0

    def handle_event(self, event: Any) -> None:
        self.events.append(event)

    def read(self, now: float) -> InputState:
        k = self.reads
        self.reads += 1
        if callable(self.script):
            value = self.script(now)
        else:
            value = self.script[k] if k < len(self.script) else ((0.0, 0.0), False)
        if isinstance(value, InputState):
            return value
        if self.status != OK:
            return InputState((0.0, 0.0), False, self.status)
        stick, button = value
        return InputState((float(stick[0]), float(stick[1])), bool(button), OK)


def make_input(
    spec: str,
    *,
    axes: tuple[int, ...] | None = None,
    invert: tuple[bool, bool] = (False, True),
    dead_zone: float = 0.05,
    button: int = 0,
    dims: int = 2,
) -> Input:
    """Build the input an ``--input`` spec names: ``joystick``, ``keyboard`` or ``replay:FILE``.

    The keyword arguments configure a joystick (see :class:`JoystickInput`); ``axes``
    defaults to ``(0, 1)`` in 2D and :data:`AXES_3D` in 3D. ``dims=3`` gives the mode-2
    keyboard (:class:`KeyboardInput`), a four-axis joystick and a 3D replay
    (:class:`Replay3DInput`).

    Raises
    ------
    ValueError
        For an unknown spec, axes that do not fit ``dims``, or a replay file that cannot
        be read (the message names the file and the problem).
    """
    kind, _, arg = spec.partition(":")
    kind = kind.strip().lower()
    if dims not in (2, 3):
        raise ValueError(f"dims must be 2 or 3, got {dims!r}")
    if kind == "joystick" and not arg:
        if axes is None:
            axes = AXES_3D if dims == 3 else (0, 1)
        want = 4 if dims == 3 else 2
        if len(axes) != want:
            raise ValueError(
                "a 3D flight needs four joystick axes: RIGHT_X,RIGHT_Y,YAW,CLIMB (e.g. 3,4,0,1)"
                if dims == 3 else "a 2D flight needs two joystick axes: X,Y (e.g. 0,1)"
            )  # fmt: skip
        return JoystickInput(axes=tuple(axes), invert=invert, dead_zone=dead_zone, button=button)
    if kind == "keyboard" and not arg:
        return KeyboardInput(dims=dims)
    if kind == "replay":
        if not arg:
            raise ValueError("input 'replay' needs a file: replay:FILE.csv")
        return Replay3DInput.from_file(arg) if dims == 3 else ReplayInput.from_file(arg)
    raise ValueError(f"unknown input {spec!r}; use joystick, keyboard or replay:FILE.csv")
