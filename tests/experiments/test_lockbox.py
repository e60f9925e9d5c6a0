"""experiments/lockbox.py: a candidate's run is reported apart from the releases'."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _module():
    spec = importlib.util.spec_from_file_location(
        "lockbox_exp", ROOT / "experiments" / "lockbox.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _run(sha, yes, release=True, **extra):
    scoring = {"shares": {"a": {"yes": yes}, "b": {"yes": 1.0}},
               "claims": {"a": "finding a", "b": "finding b"},
               "counted": {"a": True, "b": False}}  # fmt: skip
    run = {"date": "2026-12-25", "commit": "abc", "population": "paper",
           "population_sha256": sha, "scores": {"as-stated": scoring}, **extra}  # fmt: skip
    if not release:
        run |= {"release": False, "candidate": "experiments/candidates/x.json", "decided_at": "d1"}
    return run


def test_the_table_keeps_the_release_and_lists_the_candidate_apart():
    mod = _module()
    ledger = {"runs": [_run("f" * 64, 0.8), _run("e" * 64, 0.1, release=False,
                       overshooters={"R2": {"median": 9.0, "min": 4.0, "max": 12.0}})]}  # fmt: skip
    lines = mod._candidate_lines(ledger, ["a", "b"], {"a": "finding a", "b": "finding b"},
                                 {"a": True, "b": False})  # fmt: skip
    text = "\n".join(lines)
    assert "`experiments/candidates/x.json` (eeeeeeeeeeee): decided at commit d1" in text
    assert "| finding a | 80% | 10% |" in text
    assert "| finding b (by construction, not counted) | 100% | 100% |" in text
    assert "lockbox, `paper`: 1 of 1; lockbox, `x`: 0 of 1" in text
    assert "| lockbox, `x` | — | — | — | 9 (4–12) | — |" in text
    assert mod._candidate_lines({"runs": [_run("f" * 64, 0.8)]}, ["a"], {"a": "a"},
                                {"a": True}) == []  # fmt: skip
