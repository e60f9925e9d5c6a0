"""Adversarial stick sequences for the safety tests (issue: R1–R3 never make contact).

They live in the package (:func:`vsrc.study.comparison.adversarial_pilots`), where the
baseline comparison's attack tables fly the same 19 sequences; re-exported here for
the tests. Each pilot is deterministic given its rng; none reads the method.
"""

from __future__ import annotations

from vsrc.study.comparison import RoutePursuit, adversarial_pilots

__all__ = ["RoutePursuit", "adversarial_pilots"]
