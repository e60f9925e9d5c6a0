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

import hashlib
import json
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.special import ndtr, ndtri, stdtr, stdtrit

from vsrc.pilots.params import FIELD_RANGES, PilotParams, params_from_options, parse_options

__all__ = [
    "CALIBRATED",
    "DEFAULT_POPULATION",
    "DISTRIBUTIONS",
    "POPULATIONS",
    "Population",
    "Spread",
    "draw_population",
    "load_population",
    "population_center",
    "resolve_population",
]

_CUT = 2.0  # truncation of every normal factor [standard deviations]
_TAIL_CUT = 3.5  # truncation of a Student-t factor (scaled to the normal's quartiles)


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

POPULATIONS: tuple[str, ...] = ("paper", "careful")
"""The named populations shipped with vsrc (``src/vsrc/pilots/populations/NAME.json``):
``paper``, fitted to the paper's results by ``vsrc study calibrate``
(``docs/calibration.md``), and ``careful``, the documented median subject with the
spreads of :data:`DISTRIBUTIONS` and none of the error-making traits."""

CALIBRATED = "vsrc study calibrate"
"""``provenance.source`` of a population fitted by ``vsrc study calibrate``: its file
must hold the questionnaire model fitted with it (stage 2), or it is refused."""

DEFAULT_POPULATION = "paper"
"""The population a simulated study draws its subjects from unless told otherwise."""


@dataclass(frozen=True)
class Population:
    """A population of synthetic subjects: its median subject and its spreads.

    Attributes
    ----------
    name : str
        ``paper``, ``careful``, or a file's name.
    center : PilotParams
        The median subject.
    spreads : dict of str to Spread
        Between-subject spread of each varied field (the others are ``center``'s).
    tail : float or None
        Degrees of freedom of a Student-t factor distribution (heavier tails than
        the normal: a few subjects far from the median), scaled to the standard
        normal's quartiles (the same middle 50 %) and cut at ±3.5; None: the normal
        cut at ±2, as :data:`DISTRIBUTIONS` always was.
    questionnaire : dict
        Parameters of the simulated questionnaires' model
        (``vsrc.study.simquest.QuestionnaireModel`` fields; the model's defaults for
        those absent), fitted with the population.
    provenance : dict
        Where it comes from (for ``paper``: the calibration's budget, seeds, loss
        and vsrc version), recorded as the file has it.
    sha256 : str
        Hash of the population's canonical JSON (recorded in ``protocol.json``).
    """

    name: str
    center: PilotParams
    spreads: dict[str, Spread]
    tail: float | None = None
    questionnaire: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict, compare=False)
    sha256: str = ""

    def as_dict(self) -> dict:
        """The population as its JSON file holds it (without the hash)."""
        return {
            "name": self.name,
            "center": {f.name: getattr(self.center, f.name) for f in fields(PilotParams)},
            "spreads": {
                k: {"sd": v.sd, "factor": v.factor, "sign": v.sign, "log": v.log}
                for k, v in self.spreads.items()
            },
            "tail": self.tail,
            "questionnaire": dict(self.questionnaire),
            "provenance": self.provenance,
        }

    def moved(self, center: PilotParams) -> Population:
        """The same population around another median subject."""
        return replace(self, center=center)


def _hash(doc: dict) -> str:
    body = {k: v for k, v in doc.items() if k != "provenance"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def population_from_dict(doc: dict, source: str) -> Population:
    """A :class:`Population` from its JSON document; ``ValueError`` naming ``source``
    and the field for anything malformed."""
    if not isinstance(doc, dict):
        raise ValueError(f"{source}: a population must be a JSON object")
    known = {f.name for f in fields(PilotParams)}
    center_doc = doc.get("center", {})
    if not isinstance(center_doc, dict):
        raise ValueError(f"{source}: center must be an object of PilotParams fields")
    unknown = sorted(set(center_doc) - known)
    if unknown:
        raise ValueError(f"{source}: center: unknown field(s) {', '.join(unknown)}")
    try:
        center = PilotParams(**center_doc)
    except ValueError as e:
        raise ValueError(f"{source}: center: {e}") from None
    spreads_doc = doc.get("spreads", {})
    if not isinstance(spreads_doc, dict):
        raise ValueError(f"{source}: spreads must be an object")
    spreads = {}
    for name, sp in spreads_doc.items():
        if name not in known:
            raise ValueError(f"{source}: spreads: unknown field {name!r}")
        if not isinstance(sp, dict) or not isinstance(sp.get("sd"), int | float):
            raise ValueError(f"{source}: spreads.{name}: needs a number sd")
        factor = sp.get("factor", "own")
        if factor not in ("own", "boldness"):
            raise ValueError(f"{source}: spreads.{name}.factor must be own or boldness")
        sd = float(sp["sd"])
        if not (0.0 <= sd <= 5.0):
            raise ValueError(f"{source}: spreads.{name}.sd must be 0 … 5, got {sd!r}")
        sign = float(sp.get("sign", 1.0))
        if sign not in (1.0, -1.0):
            raise ValueError(f"{source}: spreads.{name}.sign must be 1 or -1")
        spreads[name] = Spread(sd, factor, sign, bool(sp.get("log", True)))
    tail = doc.get("tail")
    if tail is not None and (not isinstance(tail, int | float) or not 1.0 <= tail <= 1e6):
        raise ValueError(f"{source}: tail must be null or degrees of freedom 1 … 1e6")
    questionnaire = doc.get("questionnaire", {})
    if not isinstance(questionnaire, dict) or not all(
        isinstance(k, str) and isinstance(v, int | float) and not isinstance(v, bool)
        for k, v in questionnaire.items()
    ):
        raise ValueError(f"{source}: questionnaire must be an object of numbers")
    provenance = doc.get("provenance", {})
    if (
        isinstance(provenance, dict)
        and provenance.get("source") == CALIBRATED
        and not questionnaire
    ):
        raise ValueError(
            f"{source}: a calibrated population without its questionnaire model (stage 2 of "
            "vsrc study calibrate did not finish): run the calibration again to complete it"
        )
    name = str(doc.get("name", Path(source).stem))
    return Population(
        name, center, spreads, None if tail is None else float(tail),
        {k: float(v) for k, v in questionnaire.items()}, provenance, _hash(doc),
    )  # fmt: skip


def load_population(name: str | Path) -> Population:
    """A named population (:data:`POPULATIONS`) or a population JSON file.

    Raises
    ------
    ValueError
        For an unknown name, an unreadable file or a malformed document; the
        message names the file and the field.
    """
    text_name = str(name)
    if text_name in POPULATIONS:
        ref = resources.files("vsrc.pilots") / "populations" / f"{text_name}.json"
        source, text = f"population {text_name}", ref.read_text()
    else:
        path = Path(text_name)
        if path.suffix != ".json":
            known = ", ".join(POPULATIONS)
            raise ValueError(
                f"population {text_name!r}: not a known population ({known}) nor a .json file"
            )
        try:
            text = path.read_text()
        except OSError as e:
            raise ValueError(f"population {text_name}: cannot read: {e.strerror}") from None
        source = str(path)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{source}: not JSON: {e.msg} at line {e.lineno}") from None
    return population_from_dict(doc, source)


def resolve_population(spec: str | None) -> Population:
    """The population a study's ``--population`` names.

    ``spec`` is ``NAME`` (``paper``, ``careful`` or a ``.json`` file), ``NAME:field=
    value,...`` (that population with its median subject moved), ``field=value,...``
    (the default population, moved), or None / ``""`` (:data:`DEFAULT_POPULATION`).

    Examples
    --------
    >>> resolve_population("careful").name
    'careful'
    >>> resolve_population("careful:delay=0.35").center.delay
    0.35
    """
    if spec is None or not str(spec).strip():
        return load_population(DEFAULT_POPULATION)
    spec = str(spec).strip()
    head, colon, tail = spec.partition(":")
    if colon:
        name, moves = head.strip(), tail
    elif "=" in spec:
        name, moves = DEFAULT_POPULATION, spec
    else:
        name, moves = spec, ""
    population = load_population(name)
    if moves.strip():
        population = population.moved(population_center(moves, population.center))
    return population


_OWN = [name for name, s in DISTRIBUTIONS.items() if s.factor == "own"]


def draw_population(
    n: int,
    rng: np.random.Generator,
    center: PilotParams | None = None,
    population: Population | None = None,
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
        defaults when omitted (or ``population``'s centre). A sensitivity analysis
        moves it (``vsrc study simulate --population``); each subject keeps the same
        factors, so subject ``k`` of two populations differs only by the move of the
        centre.
    population : Population, optional
        Draw from this population's spreads and tail instead of
        :data:`DISTRIBUTIONS` (the ``careful`` population, cut normal factors).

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
    spreads = DISTRIBUTIONS if population is None else population.spreads
    if center is None and population is not None:
        center = population.center
    tail = None if population is None else population.tail
    # in PilotParams' field order, whatever the order of a file's spreads
    own = [f.name for f in fields(PilotParams) if f.name in spreads
           and spreads[f.name].factor == "own"]  # fmt: skip
    u = rng.random((n, 1 + len(own)))
    if tail is None:
        lo, hi = ndtr(-_CUT), ndtr(_CUT)
        z = ndtri(lo + (hi - lo) * u)
    else:
        # Scaled to the normal's quartiles (the same middle, heavier tails), then cut.
        # (stdtr and stdtrit are the Student-t cdf and ppf: what scipy.stats.t calls,
        # without importing scipy.stats, ~0.5 s.)
        scale = float(ndtri(0.75) / stdtrit(tail, 0.75))
        lo, hi = (stdtr(tail, c / scale) for c in (-_TAIL_CUT, _TAIL_CUT))
        z = scale * stdtrit(tail, lo + (hi - lo) * u)
    defaults = PilotParams() if center is None else center
    out = []
    for row in z:
        factors = {"boldness": row[0]}
        own_z = dict(zip(own, row[1:], strict=True))
        values = {}
        for f in fields(PilotParams):
            spread = spreads.get(f.name)
            base = getattr(defaults, f.name)
            if spread is None:
                continue
            zf = own_z[f.name] if spread.factor == "own" else factors[spread.factor]
            shift = spread.sign * spread.sd * float(zf)
            value = base * float(np.exp(shift)) if spread.log else base + shift
            low, low_open, high = FIELD_RANGES[f.name]
            if value < low or (low_open and value <= low):  # a linear spread past 0
                value = low if not low_open else base
            values[f.name] = min(value, high)  # a centre near a bound
        out.append(replace(defaults, **values))
    return out


def population_center(spec: str | None, base: PilotParams | None = None) -> PilotParams:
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
    base = PilotParams() if base is None else base
    if spec is None or not spec.strip():
        return base
    try:
        options = parse_options(spec, "population spec")
    except ValueError:
        raise ValueError(f"population spec {spec!r}: use field=value,field=value") from None
    if "seed" in options:
        raise ValueError(
            f"population spec {spec!r}: seed picks one subject, not a population centre"
        )
    try:
        return params_from_options(base, options)
    except ValueError as e:
        raise ValueError(f"population spec {spec!r}: synthetic pilot: {e}") from None
