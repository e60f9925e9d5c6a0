"""A population of synthetic subjects: individual :class:`PilotParams` drawn around the defaults.

The paper's 15 subjects were young adults (21–27 years, all right-handed). Each
simulated subject gets its own reaction delay, neuromuscular lag, noise, perceptual
acuity, style (how fast and how boldly it flies) and press habits, drawn from the
distributions of :data:`DISTRIBUTIONS` (documented with their sources in
``docs/pilot.md``). Every factor is a *truncated normal* on a log scale (a truncated
lognormal) centred on the :class:`PilotParams` default, cut at ``±2`` standard
deviations, except ``press_fraction`` (a truncated normal on the linear scale).

One latent factor, *boldness* ``b ~ N(0, 1)`` cut at ±2, is shared by the fields of
flying style, so that a subject who cruises fast also brakes harder, keeps less
margin to the walls and homes in more briskly: ``cruise_speed``, ``brake_decel``
and ``homing_time`` / ``steer_time`` (the last two fall as boldness rises). Every
other field has its own independent factor. The internal model's
``expected_scale`` and ``expected_accel`` are not varied: they are the task's own
values, learned in training.

Draws are reproducible from the generator, and *prefix-stable*: the first ``k``
subjects of ``draw_population(n, default_rng(s))`` are ``draw_population(k,
default_rng(s))`` for any ``k ≤ n``.

Examples
--------
>>> import numpy as np
>>> pop = draw_population(15, np.random.default_rng(0))
>>> len(pop), all(0.18 <= p.delay <= 0.35 for p in pop)
(15, True)
>>> draw_population(3, np.random.default_rng(0)) == pop[:3]
True
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np
from scipy.special import ndtr, ndtri

from vsrc.pilots.params import FIELD_RANGES, PilotParams, params_from_options, parse_options

__all__ = ["DISTRIBUTIONS", "Spread", "draw_population", "population_center"]

_CUT = 2.0  # truncation of every factor [standard deviations]


@dataclass(frozen=True, slots=True)
class Spread:
    """How one :class:`PilotParams` field varies between subjects.

    Attributes
    ----------
    sd : float
        Standard deviation of the factor: of ``log(value)`` when ``log`` is true
        (so ``0.12`` is about ±12 %), else of the value itself [field unit].
    factor : str
        Which standard-normal factor drives the field: ``"own"`` (independent) or
        ``"boldness"`` (shared by the fields of flying style).
    sign : float
        ``+1`` if the field rises with the factor, ``-1`` if it falls.
    log : bool
        Whether the spread is on the log scale (a lognormal) or linear.
    """

    sd: float
    factor: str = "own"
    sign: float = 1.0
    log: bool = True


DISTRIBUTIONS: dict[str, Spread] = {
    "delay": Spread(0.12),  # 0.25 s, ±2 sd → 0.20–0.32 s
    "lag": Spread(0.2),  # 0.12 s → 0.08–0.18 s
    "motor_noise": Spread(0.35),  # 0.05 → 0.025–0.10
    "tremor": Spread(0.4),  # 0.005 → 0.002–0.011
    "position_noise": Spread(0.3),  # 0.01 m → 0.005–0.018 m
    "speed_weber": Spread(0.25),  # 0.08 → 0.05–0.13
    "cruise_speed": Spread(0.12, "boldness"),  # 3.5 m/s → 2.8–4.45 m/s
    "steer_time": Spread(0.2, "boldness", -1.0),  # 0.1 s → 0.067–0.15 s
    "brake_decel": Spread(0.25, "boldness"),  # 4 m/s² → 2.4–6.6 m/s²
    "homing_time": Spread(0.15, "boldness", -1.0),  # 0.3 s → 0.22–0.40 s
    "look_time": Spread(0.2),  # 0.35 s → 0.23–0.52 s
    "correction_gain": Spread(0.3),  # 1 /s → 0.55–1.8 /s
    "correction_memory": Spread(0.3),  # 3 s → 1.6–5.5 s
    "press_speed": Spread(0.25),  # 0.15 m/s → 0.09–0.25 m/s
    "press_fraction": Spread(0.1, log=False),  # 0.5 → 0.3–0.7
    "press_duration": Spread(0.2),  # 0.15 s → 0.10–0.22 s
}
"""Between-subject spread of each varied field, around the :class:`PilotParams` default."""

_OWN = [name for name, s in DISTRIBUTIONS.items() if s.factor == "own"]


def draw_population(
    n: int, rng: np.random.Generator, center: PilotParams | None = None
) -> list[PilotParams]:
    """Draw ``n`` individual synthetic subjects.

    Parameters
    ----------
    n : int
        Number of subjects, ``≥ 0``.
    rng : numpy.random.Generator
        The only source of randomness; the same state gives the same subjects.
    center : PilotParams, optional
        The median subject the population is drawn around; the :class:`PilotParams`
        defaults when omitted. A sensitivity analysis moves it (``vsrc study
        simulate --population``); each subject keeps the same factors, so subject
        ``k`` of two populations differs only by the move of the centre.

    Returns
    -------
    list of PilotParams
        One per subject; fields not in :data:`DISTRIBUTIONS` keep ``center``'s values.

    Raises
    ------
    ValueError
        If ``n`` is not an integer ``≥ 0``.

    Notes
    -----
    Each factor is ``z = Φ⁻¹(U)`` with ``U`` uniform on ``[Φ(−2), Φ(2)]`` (a standard
    normal truncated at ±2 by inversion, so every subject uses the same number of
    draws); a field is ``default · exp(sign · sd · z)`` (log scale) or ``default +
    sign · sd · z`` (linear), cut at the field's upper bound (``delay ≤ 0.5 s``,
    ``press_fraction ≤ 1``) when a moved centre lies near it. One row of
    ``1 + len(own factors)`` uniforms per subject, boldness first.
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise ValueError(f"n must be an integer >= 0 (subjects), got {n!r}")
    n = int(n)
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if center is not None and not isinstance(center, PilotParams):
        raise ValueError(f"center must be a PilotParams, got {type(center).__name__}")
    lo, hi = ndtr(-_CUT), ndtr(_CUT)
    u = rng.random((n, 1 + len(_OWN)))
    z = ndtri(lo + (hi - lo) * u)
    defaults = PilotParams() if center is None else center
    out = []
    for row in z:
        factors = {"boldness": row[0]}
        own = dict(zip(_OWN, row[1:], strict=True))
        values = {}
        for f in fields(PilotParams):
            spread = DISTRIBUTIONS.get(f.name)
            base = getattr(defaults, f.name)
            if spread is None:
                continue
            zf = own[f.name] if spread.factor == "own" else factors[spread.factor]
            shift = spread.sign * spread.sd * float(zf)
            value = base * float(np.exp(shift)) if spread.log else base + shift
            values[f.name] = min(value, FIELD_RANGES[f.name][2])  # a centre near a bound
        out.append(replace(defaults, **values))
    return out


def population_center(spec: str | None) -> PilotParams:
    """The median subject a ``--population`` spec names: ``field=value,...``.

    Parameters
    ----------
    spec : str or None
        Comma-separated :class:`PilotParams` fields and values (in the field's unit);
        None or ``""`` for the defaults.

    Raises
    ------
    ValueError
        For an unknown field, a value that is not a number in range, or a malformed
        item; the message names it.

    Examples
    --------
    >>> population_center("delay=0.35, correction_gain=3").delay
    0.35
    >>> population_center(None) == PilotParams()
    True
    >>> population_center("seed=3")
    Traceback (most recent call last):
    ...
    ValueError: population spec 'seed=3': seed picks one subject, not a population centre
    """
    if spec is None or not spec.strip():
        return PilotParams()
    try:
        options = parse_options(spec, "population spec")
    except ValueError:
        raise ValueError(f"population spec {spec!r}: use field=value,field=value") from None
    if "seed" in options:
        raise ValueError(
            f"population spec {spec!r}: seed picks one subject, not a population centre"
        )
    try:
        return params_from_options(PilotParams(), options)
    except ValueError as e:
        raise ValueError(f"population spec {spec!r}: synthetic pilot: {e}") from None
