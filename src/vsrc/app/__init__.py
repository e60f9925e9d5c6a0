"""The teleoperation app: fly a world with a joystick, run a study session (pygame).

* :func:`fly` — one flight in a window (``vsrc fly``);
* :func:`run_session` — one subject's study session (``vsrc study run``);
* inputs behind one small interface (:class:`Input`): :class:`JoystickInput`,
  :class:`KeyboardInput`, :class:`ReplayInput`, and :class:`ScriptedInput` for tests;
* the pieces they are made of: :class:`Display` (window, clock, frame loop),
  :class:`FlightScreen` (100 Hz physics from the loop clock), :class:`Renderer`,
  :class:`ConsentScreen`, :class:`DemographicsForm`, :class:`TlxForm`,
  :class:`CommentForm`, :class:`RankingForm`;
* :mod:`vsrc.app.intake` (the consent text and demographics form files) and
  :mod:`vsrc.app.lsl` (Lab Streaming Layer output; pylsl loads only when used).

Importing :mod:`vsrc.app` does not import pygame: it loads when a window, font or
device is made, and a missing pygame-ce raises ``ImportError`` with the fix,
``pip install 'vsrc[app]'``. See ``docs/app.md`` for the controls and the files a
session writes.
"""

from vsrc.app.fly import Display, FlightScreen, FlyResult, MessageScreen, fly
from vsrc.app.forms import CommentForm, ConsentScreen, DemographicsForm, RankingForm, TlxForm
from vsrc.app.inputs import (
    Input,
    InputState,
    JoystickInput,
    KeyboardInput,
    MemoryJoystick,
    MemoryJoysticks,
    ReplayInput,
    ScriptedInput,
    make_input,
    require_pygame,
)
from vsrc.app.render import Renderer
from vsrc.app.session import SessionConfig, SessionResult, StudySession, run_session

__all__ = [
    "CommentForm",
    "ConsentScreen",
    "DemographicsForm",
    "Display",
    "FlightScreen",
    "FlyResult",
    "Input",
    "InputState",
    "JoystickInput",
    "KeyboardInput",
    "MemoryJoystick",
    "MemoryJoysticks",
    "MessageScreen",
    "RankingForm",
    "Renderer",
    "ReplayInput",
    "ScriptedInput",
    "SessionConfig",
    "SessionResult",
    "StudySession",
    "TlxForm",
    "fly",
    "make_input",
    "require_pygame",
    "run_session",
]
