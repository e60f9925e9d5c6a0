"""The parameters of the variable-scaling laws (paper Table I, docs/method.md §2)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

__all__ = ["ROBOT_RADIUS", "Params"]

ROBOT_RADIUS: float = 0.2
"""Radius of the circle circumscribing the robot [m] (paper Table I): the default of
:attr:`Params.robot_radius`, and the one place this number is written."""


@dataclass(frozen=True, slots=True)
class Params:
    """Parameters of the rate-control laws, with the paper's Table I defaults.

    Parameters
    ----------
    S_c : float
        Constant scale factor [m/s per unit stick], ``S_c >= 0``.
    P_c : float
        Stick deflection below which the human scale ``S_h`` falls off linearly
        [stick units], ``P_c > 0``.
    robot_radius : float
        Radius ``R`` of the circle circumscribing the robot [m], ``>= 0``.
    a_max : float
        Maximum acceleration magnitude [m/s²], ``> 0``.
    d_c : float
        Constant part of the potential-field width [m], ``> 0``.
    s_d : float
        Speed-proportional part of the field width [s], ``>= 0``.
    latency : float
        Sensing-plus-actuation delay [s], ``>= 0`` (like PX4's ``CP_DELAY``): the
        critical region's spine grows by ``|V|·latency``, the distance flown before
        a command takes effect. 0 keeps the paper's law.
    margin : float
        Enlargement of the critical region's radius for sensor error [m], ``>= 0``
        (the paper's own suggestion, §V). 0 keeps the paper's law.

    Raises
    ------
    ValueError
        If a field is not a finite number or breaks its rule; the message names
        the field, the rule and the value.

    Examples
    --------
    >>> Params().S_c
    5.0
    >>> Params(a_max=0)
    Traceback (most recent call last):
    ...
    ValueError: Params.a_max must be > 0 [m/s²], got 0
    """

    S_c: float = 5.0
    P_c: float = 0.5
    robot_radius: float = ROBOT_RADIUS
    a_max: float = 35.0
    d_c: float = 0.3
    s_d: float = 1.0
    latency: float = 0.0
    margin: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            rule, rule_text, unit = _RULES[f.name]
            ok_type = isinstance(value, int | float) and not isinstance(value, bool)
            if not ok_type or not math.isfinite(value):
                raise ValueError(f"Params.{f.name} must be a finite number [{unit}], got {value!r}")
            if not rule(value):
                raise ValueError(f"Params.{f.name} must be {rule_text} [{unit}], got {value!r}")
            object.__setattr__(self, f.name, float(value))


# field -> (rule, the rule in words, unit)
_RULES = {
    "S_c": (lambda v: v >= 0, ">= 0", "m/s per unit stick"),
    "P_c": (lambda v: v > 0, "> 0", "stick units"),
    "robot_radius": (lambda v: v >= 0, ">= 0", "m"),
    "a_max": (lambda v: v > 0, "> 0", "m/s²"),
    "d_c": (lambda v: v > 0, "> 0", "m"),
    "s_d": (lambda v: v >= 0, ">= 0", "s"),
    "latency": (lambda v: v >= 0, ">= 0", "s"),
    "margin": (lambda v: v >= 0, ">= 0", "m"),
}
