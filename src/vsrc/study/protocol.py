"""The study protocol: counterbalanced method orders and trial plans (docs/method.md §10)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from vsrc.engine.trial import MAX_TIME  # the owner; re-exported for the study's bounds

__all__ = [
    "MAX_JOBS",
    "MAX_REPETITIONS",
    "MAX_SEED",
    "MAX_SUBJECTS",
    "MAX_TIME",
    "TrialSpec",
    "check_design",
    "carryover_counts",
    "position_counts",
    "subject_order",
    "subject_plan",
    "trial_seed",
    "williams_design",
]


MAX_REPETITIONS: int = 100
"""Most flights of each world per method block a design may ask for."""
MAX_SUBJECTS: int = 1000
"""Most synthetic subjects in one simulated study."""
MAX_SEED: int = 2**63
"""Study seeds are integers ``0 <= seed < MAX_SEED``."""
MAX_JOBS: int = 256
"""Most worker processes of one simulated study."""


def _check_names(value, name: str) -> None:
    if not isinstance(value, tuple | list) or not all(isinstance(v, str) for v in value):
        raise ValueError(f"{name} must be a tuple of strings, got {value!r}")


def check_design(methods: tuple[str, ...], worlds: tuple[str, ...], repetitions: int) -> None:
    """``ValueError`` saying what is wrong with a study's methods, worlds or repetitions.

    ``methods`` and ``worlds`` must be tuples (or lists) of strings, ``repetitions``
    an integer from 1 to :data:`MAX_REPETITIONS`; every message begins with the
    field's name.
    """
    from vsrc.core.controller import ALL_METHODS

    _check_names(methods, "methods")
    _check_names(worlds, "worlds")
    if not isinstance(repetitions, int) or isinstance(repetitions, bool):
        raise ValueError(f"repetitions must be an integer, got {repetitions!r}")
    if not methods:
        raise ValueError("methods must name at least one method")
    if len(set(methods)) != len(methods):
        raise ValueError(f"methods must not repeat, got {','.join(methods)}")
    unknown = [m for m in methods if m not in ALL_METHODS]
    if unknown:
        known = ", ".join(ALL_METHODS)
        raise ValueError(f"methods: unknown method(s) {', '.join(unknown)}; known: {known}")
    if not worlds:
        raise ValueError("worlds must name at least one world")
    if not 1 <= repetitions <= MAX_REPETITIONS:
        raise ValueError(f"repetitions must be 1 … {MAX_REPETITIONS}, got {repetitions}")


def williams_design(k: int) -> list[list[int]]:
    """Williams orders of ``k`` conditions: each row an order of ``range(k)``.

    For even ``k`` one Latin square of ``k`` rows; for odd ``k`` two squares (the
    rows and their reverses), ``2k`` rows. In either design each condition stands
    in each position equally often and each condition follows each other one
    equally often (once for even ``k``, twice for odd), which balances first-order
    carry-over (Williams 1949).

    Examples
    --------
    >>> williams_design(4)
    [[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]
    >>> len(williams_design(5))
    10
    """
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    first = [0]
    lo, hi = 1, k - 1
    while len(first) < k:  # 0, 1, k-1, 2, k-2, ...
        first.append(lo)
        lo += 1
        if len(first) < k:
            first.append(hi)
            hi -= 1
    square = [[(c + i) % k for c in first] for i in range(k)]
    if k % 2 == 0:
        return square
    return square + [row[::-1] for row in square]


def position_counts(orders: list[list[int]]) -> np.ndarray:
    """``counts[c, j]``: how often condition ``c`` stands in position ``j``."""
    k = len(orders[0])
    counts = np.zeros((k, k), dtype=int)
    for row in orders:
        for j, c in enumerate(row):
            counts[c, j] += 1
    return counts


def carryover_counts(orders: list[list[int]]) -> np.ndarray:
    """``counts[a, b]``: how often condition ``b`` directly follows ``a``."""
    k = len(orders[0])
    counts = np.zeros((k, k), dtype=int)
    for row in orders:
        for a, b in zip(row, row[1:], strict=False):
            counts[a, b] += 1
    return counts


def subject_order(subject: int, methods: tuple[str, ...]) -> list[str]:
    """The method order of ``subject`` (from 1): Williams row ``(subject − 1) mod rows``."""
    if subject < 1:
        raise ValueError(f"subject numbers start at 1, got {subject}")
    orders = williams_design(len(methods))
    return [methods[c] for c in orders[(subject - 1) % len(orders)]]


def trial_seed(study_seed: int, subject: int, block: int, trial: int) -> int:
    """A seed for one trial, a pure function of its place in the study."""
    ss = np.random.SeedSequence([study_seed, subject, block, trial])
    return int(ss.generate_state(1, dtype=np.uint32)[0])


@dataclass(frozen=True, slots=True)
class TrialSpec:
    """One planned trial.

    Attributes
    ----------
    subject : int
        Subject number, from 1.
    block : int
        Method block, from 1 (presentation order).
    trial : int
        Trial within the block, from 1.
    method : str
    label : str
        What the subject is told: ``"Method <block>"``.
    world : str
    repetition : int
        1 or 2: the world's first or second flight in this block.
    seed : int
        Seed of the trial (the pilot's randomness).
    """

    subject: int
    block: int
    trial: int
    method: str
    label: str
    world: str
    repetition: int
    seed: int

    @property
    def key(self) -> tuple[int, int, int]:
        return (self.subject, self.block, self.trial)

    def as_dict(self) -> dict:
        return asdict(self)


def subject_plan(
    subject: int,
    methods: tuple[str, ...],
    worlds: tuple[str, ...],
    *,
    seed: int = 0,
    repetitions: int = 2,
) -> list[TrialSpec]:
    """Every trial of one subject in order (docs/method.md §10).

    Methods in the subject's Williams order; within each method block every world
    ``repetitions`` times, in an order shuffled by a generator seeded from
    ``(seed, subject, block)``.
    """
    plan = []
    for block, method in enumerate(subject_order(subject, methods), start=1):
        rng = np.random.default_rng([seed, subject, block, 0xB10C])
        flights = [w for w in worlds for _ in range(repetitions)]
        order = rng.permutation(len(flights))
        seen: dict[str, int] = {}
        for trial, i in enumerate(order, start=1):
            world = flights[i]
            seen[world] = seen.get(world, 0) + 1
            plan.append(
                TrialSpec(
                    subject=subject,
                    block=block,
                    trial=trial,
                    method=method,
                    label=f"Method {block}",
                    world=world,
                    repetition=seen[world],
                    seed=trial_seed(seed, subject, block, trial),
                )
            )
    return plan
