"""The lockbox: validation seeds chosen by a rule written down before their first use,
opened once per population release, and never used to choose between candidates
(docs/calibration.md, "The lockbox").

**The rule** (:data:`RULE`, :func:`lockbox_seeds`), fixed on 2026-12-25 before any
study was flown at these seeds: seed ``i`` is ``1,000,000 + (the first 4 bytes of
SHA-256("vsrc lockbox i"), big-endian) mod 1,000,000`` for ``i = 0, 1, …``, keeping
the first 20 distinct values. They lie in [1,000,000, 2,000,000), apart from the
calibration's seeds (0–99) and the development set (5000–5019).

**Protocol.** Model selection uses only the development set (5000–5019, which is
what it became: choices were made after looking at it). :func:`open_lockbox` flies
the population at the lockbox seeds and returns only aggregate shares (per finding,
the share of seeds with each verdict); ``experiments/lockbox.py`` (``make lockbox``)
records them in ``docs/data/lockbox.json`` with the population's hash and the commit,
and refuses to open the lockbox a second time for the same population.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["DEVELOPMENT_SEEDS", "N_SEEDS", "RULE", "lockbox_seeds", "open_lockbox",
           "overshooter_counts", "shares"]  # fmt: skip

N_SEEDS = 20
RULE = (
    "seed_i = 1000000 + int.from_bytes(sha256(f'vsrc lockbox {i}'.encode()).digest()[:4], "
    "'big') % 1000000 for i = 0, 1, ...; the first 20 distinct values (fixed 2026-12-25, "
    "before first use)"
)
"""The lockbox's seed rule, as recorded in the ledger."""

DEVELOPMENT_SEEDS: tuple[int, ...] = tuple(range(5000, 5020))
"""The former held-out seeds, now the development set: model choices were made after
looking at them."""


def lockbox_seeds(n: int = N_SEEDS) -> list[int]:
    """The lockbox's seeds by :data:`RULE`.

    >>> lockbox_seeds()[:3] == lockbox_seeds(3)
    True
    >>> all(1_000_000 <= s < 2_000_000 for s in lockbox_seeds())
    True
    """
    out: list[int] = []
    i = 0
    while len(out) < n:
        digest = hashlib.sha256(f"vsrc lockbox {i}".encode()).digest()
        seed = 1_000_000 + int.from_bytes(digest[:4], "big") % 1_000_000
        if seed not in out:
            out.append(seed)
        i += 1
    return out


def shares(verdicts: dict[str, list[str]]) -> dict[str, dict[str, float]]:
    """Per finding, the share of seeds with each verdict (only aggregates)."""
    out = {}
    for key, vs in verdicts.items():
        out[key] = {v: round(vs.count(v) / len(vs), 4) for v in ("yes", "partly", "no",
                                                                   "untestable")}  # fmt: skip
    return out


def overshooter_counts(stats: Sequence[Any]) -> dict[str, dict[str, float]]:
    """Per method, how many subjects overshoot the last target (their mean
    ``d_overshoot`` above 0, as the paper's counts are scored), aggregated over the
    studies: ``{"median", "min", "max"}`` (nothing per seed)."""
    from statistics import median

    counts: dict[str, list[int]] = {}
    for st in stats:
        for method, k in st.metrics["d_overshoot"].n_positive.items():
            counts.setdefault(method, []).append(int(k))
    return {m: {"median": float(median(v)), "min": float(min(v)), "max": float(max(v))}
            for m, v in counts.items()}  # fmt: skip


def open_lockbox(
    population,
    seeds: Sequence[int],
    scorers: dict[str, Callable[[Any], list]],
    *,
    jobs: int = 1,
) -> dict[str, Any]:
    """Fly ``population`` at ``seeds`` and score each study with every scorer
    (``name → compare_with_paper``-like function); return ``{"scores": {scorer: {the
    shares of each verdict per finding, the claims, which findings it counts}},
    "overshooters": the subjects who overshoot per method}`` (:func:`overshooter_counts`).
    Nothing per seed is returned."""
    from vsrc.population.calibrate import seed_stats

    stats = seed_stats(population, list(seeds), jobs=jobs)
    out: dict[str, Any] = {}
    for name, score in scorers.items():
        verdicts: dict[str, list[str]] = {}
        claims: dict[str, str] = {}
        counted: dict[str, bool] = {}
        for st in stats:
            for c in score(st):
                verdicts.setdefault(c.key, []).append(c.agrees)
                claims[c.key] = c.claim
                counted[c.key] = bool(getattr(c, "counted", True))
        out[name] = {"shares": shares(verdicts), "claims": claims, "counted": counted}
    return {"scores": out, "overshooters": overshooter_counts(stats)}
