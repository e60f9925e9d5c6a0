"""The parameters of one synthetic operator (:class:`PilotParams`) and their rules.

Shared by the pilot model (:mod:`vsrc.pilots.synthetic`) and the population
(:mod:`vsrc.pilots.population`), which both import this module and nothing of each
other's internals: the field ranges (:data:`FIELD_RANGES`) and units
(:data:`FIELD_UNITS`) live here once, with the parser of ``key=value`` options.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

__all__ = ["FIELD_RANGES", "FIELD_UNITS", "PilotParams", "params_from_options", "parse_options"]


@dataclass(frozen=True, slots=True)
class PilotParams:
    """One synthetic operator; defaults are a median young adult (see ``docs/pilot.md``).

    Attributes
    ----------
    delay : float
        Perception-to-action delay [s], ``0 ≤ delay ≤ 0.5``; rounded to whole ticks.
        Visuomotor reaction time to a continuously visible display, 0.2–0.3 s.
    lag : float
        Neuromuscular time constant of the hand on the stick [s], ``≥ 0``; a first-order
        low-pass (0.1–0.2 s).
    motor_noise : float
        Signal-dependent motor noise: standard deviation of the stick per unit of
        intended deflection [1], ``≥ 0`` (Harris & Wolpert 1998).
    tremor : float
        Constant part of the fast stick noise [stick units], ``≥ 0``.
    drift : float
        Slow drift of the hand per unit of intended deflection [1], ``≥ 0``: an
        Ornstein–Uhlenbeck process with a 1 s correlation time, times ``|stick|``
        (a centred, spring-returned stick does not drift).
    position_noise : float
        Standard deviation of the perceived position [m], ``≥ 0``.
    speed_weber : float
        Weber fraction of perceived velocity [1], ``≥ 0``.
    cruise_speed : float
        Preferred speed in open space [m/s], ``> 0``.
    steer_time : float
        Speed cap near walls: ``clearance / steer_time`` [s], ``> 0`` (steering law).
    brake_decel : float
        Deceleration planned before targets and corners [m/s²], ``> 0``.
    homing_time : float
        Time constant of the final approach to a target [s], ``> 0``. The pilot never
        uses less than ``1.25·delay``, which keeps its delayed loop stable.
    look_time : float
        Look-ahead time of the pure-pursuit steering [s], ``> 0``: the pilot heads for
        the route point ``max(0.3 m, speed·look_time)`` ahead (at least
        ``1.25·delay``, like ``homing_time``).
    correction_gain : float
        Rate at which the push-harder gain adapts to a seen velocity error [1/s],
        ``≥ 0``; 0 makes a pilot that never adapts.
    correction_memory : float
        Time constant over which the gain relaxes back to 1 [s], ``> 0``.
    press_speed : float
        Speed below which the pilot counts itself stopped [m/s], ``> 0``: both the
        seen speed and its estimate of the speed now.
    press_fraction : float
        Fraction of the target radius within which it believes it is inside [1],
        ``0 < press_fraction ≤ 1``.
    press_duration : float
        How long the button is held [s], ``> 0``.
    expected_scale : float
        The internal model's stick-to-velocity scale [m/s per unit stick], ``> 0``;
        the paper's ``S_c``.
    expected_accel : float
        The internal model's acceleration limit of the robot [m/s²], ``> 0``; the
        paper's ``a_max``.
    risk_acceptance : float
        Clearance to the walls the pilot is willing to give up [m], ``≥ 0``: its speed
        cap near walls is ``(clearance + risk_acceptance − |e|) / steer_time``, in
        the precomputed profile and on the way. 0 keeps the robot's edge off the
        walls; a subject who accepts risk flies faster near them and grazes them.
    windup : float
        How much the push-harder gain still grows while the stick is at its stop
        [1], ``0 ≤ windup ≤ 1`` (0: not at all, the old anti-windup; 1: as fast as
        off the stop). A robot that stays slow at full stick tells the operator the
        controlled element's gain is low; the gain it learns then is what surges
        the robot when the scale jumps back.
    slow_gain : float
        Learning rate of the slow adaptive process [1/s], ``≥ 0`` (0: none). The
        push-harder gain is the sum of a fast process (``correction_gain``,
        ``correction_memory``) and a slow one that learns less and forgets far more
        slowly (two-state model of motor adaptation), which carries over between
        trials and blocks.
    slow_memory : float
        Retention time constant of the slow process [s of flying], ``> 0``.
    practice : float
        How much slower a novice is on the first trial [1], ``0 ≤ practice < 1``:
        the style fields of trial ``n`` are those of the practised subject scaled by
        ``1 − practice · n^(−practice_exponent)`` (the power law of practice).
    practice_exponent : float
        Exponent of the power law of practice [1], ``≥ 0``.
    lapse_rate : float
        Rate of attention lapses [1/s], ``≥ 0``: during a lapse the pilot stops
        perceiving and its hand holds the stick where it was.
    lapse_duration : float
        Mean duration of a lapse [s], ``≥ 0`` (each lapse ``lapse_duration ·
        exp(0.3·z)``).
    trial_jitter : float
        Trial-to-trial variation of the style [1], ``≥ 0``: the sd of a log factor
        drawn once per trial on ``cruise_speed`` and ``brake_decel`` (and inversely
        on ``steer_time``).
    lapse_guard : float
        Distance to the current target [m] within which no lapse starts, ``0 ≤
        lapse_guard ≤ 10`` (0: lapses start anywhere). Attention is withdrawn from a
        task least when it demands most: the terminal phase of an aimed movement is
        under visual control, and mind wandering falls with task demand.
    judge_accel : float
        Largest acceleration of the expected velocity at which the pilot judges the
        robot's response [m/s²], ``0 ≤ judge_accel ≤ 100`` (0: it judges at any
        acceleration). People are poor judges of acceleration and compare speeds
        over a few hundred milliseconds, so a controlled element's gain is judged in
        steady motion; errors of the transients (starting, braking) then no longer
        drive the adaptive gain.
    slow_locality : float
        How locally the slow adaptive process generalises over the stick [1/stick
        unit], ``0 ≤ slow_locality ≤ 100`` (0: one number for every deflection, the
        two-state model). Above 0 the slow process is a learned mapping: what it
        learns while commanding the feed-forward deflection ``u`` (``|v_des|∞ /
        expected_scale``, capped at 1) reaches deflection ``u′`` with weight
        ``exp(−½ (slow_locality·(u − u′))²)`` (local generalisation of a visuomotor
        remapping), and it also learns from steady moves slower than 1 m/s. A
        static stick-to-speed nonlinearity is learned over a block; a scale that
        follows the walls is learned only as its mean at each deflection.
    surprise_gain : float
        How much harder the pilot pushes per metre the robot was seen short of where
        it believed it was [1/m], ``0 ≤ surprise_gain ≤ 100`` (0: off, the model
        without it, to the bit). The push is ``1 + surprise_gain·L`` times harder
        (at most 10), ``L`` the largest recent shortfall beyond the detection
        criterion: what a person does when the robot slows unexpectedly, and why it
        surges when the scale comes back.
    surprise_memory : float
        Time over which that shortfall fades [s], ``0 < surprise_memory ≤ 60``.
    surprise_threshold : float
        The detection criterion [sd], ``0 ≤ surprise_threshold ≤ 20``: a shortfall
        counts beyond this many standard deviations of the pilot's own position and
        speed noise over its delay (operators detect a change at 2–6 sd).

    Raises
    ------
    ValueError
        If a field is not a finite number in its range; the message names it.
    """

    delay: float = 0.25
    lag: float = 0.12
    motor_noise: float = 0.05
    tremor: float = 0.005
    drift: float = 0.05
    position_noise: float = 0.01
    speed_weber: float = 0.08
    cruise_speed: float = 3.5
    steer_time: float = 0.1
    brake_decel: float = 4.0
    homing_time: float = 0.3
    look_time: float = 0.35
    correction_gain: float = 1.0
    correction_memory: float = 3.0
    press_speed: float = 0.15
    press_fraction: float = 0.5
    press_duration: float = 0.15
    expected_scale: float = 5.0
    expected_accel: float = 35.0
    risk_acceptance: float = 0.0
    windup: float = 0.0
    slow_gain: float = 0.0
    slow_memory: float = 120.0
    practice: float = 0.0
    practice_exponent: float = 0.5
    lapse_rate: float = 0.0
    lapse_duration: float = 0.4
    trial_jitter: float = 0.0
    lapse_guard: float = 0.0
    judge_accel: float = 0.0
    slow_locality: float = 0.0
    surprise_gain: float = 0.0
    surprise_memory: float = 1.0
    surprise_threshold: float = 4.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"PilotParams.{f.name} must be a number, got {value!r}")
            value = float(value)
            low, low_open, high = FIELD_RANGES[f.name]
            unit = FIELD_UNITS[f.name]
            if not math.isfinite(value):
                raise ValueError(f"PilotParams.{f.name} must be finite, got {value!r}")
            if (value <= low) if low_open else (value < low):
                rule = f"> {low:g}" if low_open else f">= {low:g}"
                raise ValueError(f"PilotParams.{f.name} must be {rule} {unit}, got {value!r}")
            if value > high:
                raise ValueError(f"PilotParams.{f.name} must be <= {high:g} {unit}, got {value!r}")
            object.__setattr__(self, f.name, value)


# field -> (low, low bound open?, high)
FIELD_RANGES: dict[str, tuple[float, bool, float]] = {
    "delay": (0.0, False, 0.5),
    "lag": (0.0, False, 2.0),
    "motor_noise": (0.0, False, math.inf),
    "tremor": (0.0, False, math.inf),
    "drift": (0.0, False, math.inf),
    "position_noise": (0.0, False, math.inf),
    "speed_weber": (0.0, False, math.inf),
    "cruise_speed": (0.0, True, math.inf),
    "steer_time": (0.0, True, math.inf),
    "brake_decel": (0.0, True, math.inf),
    "homing_time": (0.0, True, math.inf),
    "look_time": (0.0, True, math.inf),
    "correction_gain": (0.0, False, math.inf),
    "correction_memory": (0.0, True, math.inf),
    "press_speed": (0.0, True, math.inf),
    "press_fraction": (0.0, True, 1.0),
    "press_duration": (0.0, True, math.inf),
    "expected_scale": (0.0, True, math.inf),
    "expected_accel": (0.0, True, math.inf),
    "risk_acceptance": (0.0, False, 0.5),
    "windup": (0.0, False, 1.0),
    "slow_gain": (0.0, False, math.inf),
    "slow_memory": (0.0, True, math.inf),
    "practice": (0.0, False, 0.9),
    "practice_exponent": (0.0, False, 5.0),
    "lapse_rate": (0.0, False, 10.0),
    "lapse_duration": (0.0, False, 5.0),
    "trial_jitter": (0.0, False, 1.0),
    "lapse_guard": (0.0, False, 10.0),
    "judge_accel": (0.0, False, 100.0),
    "slow_locality": (0.0, False, 100.0),
    "surprise_gain": (0.0, False, 100.0),
    "surprise_memory": (0.0, True, 60.0),
    "surprise_threshold": (0.0, False, 20.0),
}
FIELD_UNITS: dict[str, str] = {
    "delay": "[s]", "lag": "[s]", "motor_noise": "[1]", "tremor": "[stick units]", "drift": "[1]",
    "position_noise": "[m]", "speed_weber": "[1]", "cruise_speed": "[m/s]",
    "steer_time": "[s]", "brake_decel": "[m/s²]", "homing_time": "[s]",
    "look_time": "[s]", "correction_gain": "[1/s]", "correction_memory": "[s]",
    "press_speed": "[m/s]", "press_fraction": "[1]", "press_duration": "[s]",
    "expected_scale": "[m/s per unit stick]", "expected_accel": "[m/s²]",
    "risk_acceptance": "[m]", "windup": "[1]", "slow_gain": "[1/s]", "slow_memory": "[s]",
    "practice": "[1]", "practice_exponent": "[1]", "lapse_rate": "[1/s]",
    "lapse_duration": "[s]", "trial_jitter": "[1]", "lapse_guard": "[m]",
    "judge_accel": "[m/s²]", "slow_locality": "[1/stick unit]", "surprise_gain": "[1/s]",
    "surprise_memory": "[s]", "surprise_threshold": "[sd]",
}  # fmt: skip


def parse_options(text: str, what: str) -> dict[str, str]:
    """Split ``"key=value,key=value"`` into a dict of strings; ``ValueError`` naming ``what``.

    Examples
    --------
    >>> parse_options("delay=0.3, lag=0.1", "population spec")
    {'delay': '0.3', 'lag': '0.1'}
    """
    options: dict[str, str] = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise ValueError(f"{what} {text!r}: {item!r} is not key=value")
        options[key.strip()] = value.strip()
    return options


def params_from_options(
    base: PilotParams, options: dict[str, str], *, extra_keys: tuple[str, ...] = ()
) -> PilotParams:
    """``base`` with the fields ``options`` names set from their text (``"0.3"``).

    ``ValueError`` naming the option for an unknown key, a value that is not a number
    or one out of its field's range. ``extra_keys`` are listed as known in the message
    (keys the caller handles itself, such as ``seed``).

    Examples
    --------
    >>> params_from_options(PilotParams(), {"delay": "0.3"}).delay
    0.3
    """
    names = [f.name for f in fields(PilotParams)]
    values: dict[str, float] = {}
    for key, text in options.items():
        if key not in names:
            known = ", ".join((*extra_keys, *names))
            raise ValueError(f"unknown option {key!r}={text!r}; known: {known}")
        try:
            values[key] = float(str(text).strip())
        except ValueError:
            raise ValueError(f"option {key}={text!r} is not a number") from None
    try:
        return replace(base, **values)
    except ValueError as e:
        key = next((k for k in values if f".{k} " in str(e)), None)
        shown = f"{key}={options[key]!r}: " if key else ""
        raise ValueError(f"option {shown}{e}") from None
