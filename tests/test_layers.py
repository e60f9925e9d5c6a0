"""The import order of the package: core ← sim ← pilots ← study ← app ← adapters ← cli.

A module may import from its own layer and the layers below it, never above, at
module level or inside a function (a lazy import is still a dependency). Read from
the source with :mod:`ast`, so the check needs no optional package installed.
"""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "vsrc"

LAYERS: dict[str, int] = {
    "core": 0,
    "files": 1,  # atomic writes: below everything that writes a file
    "points": 1,  # obstacle CSV files
    "sim": 1,
    "pilots": 2,
    "study": 3,
    "app": 4,
    "adapters": 5,
    "envs": 5,
    "config": 2,  # configuration files: Params and the population
    "cli": 6,
}
"""Layer of each top-level module or subpackage of ``vsrc``."""

ROOT_NAMES = {"load_world": "sim", "run_trial": "sim"}
"""Names the package root re-exports from above the core (lazily)."""


def _modules() -> list[Path]:
    return sorted(p for p in SRC.rglob("*.py") if p != SRC / "__init__.py")


def _layer_of(path: Path) -> str:
    return path.relative_to(SRC).parts[0].removesuffix(".py")


def _imported(tree: ast.AST, module: str) -> list[tuple[int, str]]:
    """(line, top-level vsrc part) of every vsrc import in ``tree``."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "vsrc" and len(parts) > 1:
                    found.append((node.lineno, parts[1]))
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            parts = node.module.split(".")
            if parts[0] != "vsrc":
                continue
            if len(parts) > 1:
                found.append((node.lineno, parts[1]))
            else:  # from vsrc import X: the root's names are the core's, but for a few
                for alias in node.names:
                    found.append((node.lineno, ROOT_NAMES.get(alias.name, "core")))
    return found


def test_every_module_has_a_layer():
    unknown = {_layer_of(p) for p in _modules()} - set(LAYERS)
    assert not unknown, f"modules without a layer in tests/test_layers.py: {unknown}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(SRC)))
def test_imports_point_down_the_layers(path):
    own = _layer_of(path)
    tree = ast.parse(path.read_text(encoding="utf-8"))
    upward = [
        f"line {line}: imports vsrc.{part} ({part} is above {own})"
        for line, part in _imported(tree, own)
        if part in LAYERS and LAYERS[part] > LAYERS[own]
    ]
    assert not upward, f"{path.relative_to(SRC)}: " + "; ".join(upward)


def test_the_check_catches_an_upward_import():
    """The checker itself: an import of the app from the study layer is found."""
    tree = ast.parse("def f():\n    from vsrc.app.fly import fly\n")
    assert _imported(tree, "study") == [(2, "app")]
