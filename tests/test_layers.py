"""The import order of the package, from the bottom up:

core, baselines ← files, points, sim ← pilots, config ← engine ← study ← analysis ←
population ← app ← adapters, envs ← cli

A module may import from its own layer and the layers below it, never above, at
module level or inside a function (a lazy import is still a dependency). Read from
the source with :mod:`ast`, so the check needs no optional package installed. The old
paths of moved modules (``vsrc._moved``) hold only a forwarder and are checked apart.
"""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "vsrc"

LAYERS: dict[str, int] = {
    "core": 0,  # the laws: pure numerics
    "baselines": 0,  # the filters people fly, beside the laws (same API)
    "_moved": 0,  # the forwarder of moved modules' old paths
    "files": 1,  # atomic writes: below everything that writes a file
    "points": 1,  # obstacle CSV files
    "sim": 1,  # worlds, geometry, sensors, vehicles, solid walls
    "pilots": 2,  # who moves the stick
    "config": 2,  # configuration files: Params and the population
    "engine": 3,  # the one trial loop: pilot, filter, vehicle
    "study": 4,  # running a study
    "analysis": 5,  # analysing one
    "population": 6,  # fitting the synthetic population (runs and scores studies)
    "app": 7,
    "adapters": 8,
    "envs": 8,
    "tune": 8,  # a vehicle from its flight log (reads bags like the adapters)
    "cli": 9,
}
"""Layer of each top-level module or subpackage of ``vsrc``."""

ROOT_NAMES = {"load_world": "sim", "run_trial": "engine", "make_vehicle": "sim", "Plant": "sim"}
"""Names the package root re-exports from above the core (lazily)."""


def _shims() -> set[Path]:
    """The old paths of moved modules (``vsrc._moved.MOVED``), as files."""
    from vsrc._moved import MOVED

    out = set()
    for old in MOVED:
        rel = Path(*old.split(".")[1:])
        out.add(SRC / (rel / "__init__.py" if (SRC / rel).is_dir() else rel.with_suffix(".py")))
    return out


def _modules() -> list[Path]:
    shims = _shims()
    return sorted(p for p in SRC.rglob("*.py") if p != SRC / "__init__.py" and p not in shims)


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
                    found.append((node.lineno, ROOT_NAMES.get(alias.name, alias.name)))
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
        if LAYERS.get(part, 0) > LAYERS[own]
    ]
    assert not upward, f"{path.relative_to(SRC)}: " + "; ".join(upward)


def test_the_check_catches_an_upward_import():
    """The checker itself: an import of the app from the study layer is found."""
    tree = ast.parse("def f():\n    from vsrc.app.fly import fly\n")
    assert _imported(tree, "study") == [(2, "app")]
    assert LAYERS["app"] > LAYERS["study"]


def test_the_new_packages_sit_where_the_layout_says():
    """The order docs/develop.md describes: the engine above the world, the pilots and
    the filters; running, analysing and fitting a study in that order."""
    assert LAYERS["core"] == LAYERS["baselines"] < LAYERS["sim"] < LAYERS["pilots"]
    assert LAYERS["pilots"] < LAYERS["engine"] < LAYERS["study"] < LAYERS["analysis"]
    assert LAYERS["analysis"] < LAYERS["population"] < LAYERS["app"]
    for package in ("baselines", "engine", "analysis", "population"):
        assert (SRC / package / "__init__.py").is_file(), package


@pytest.mark.parametrize("path", sorted(_shims()), ids=lambda p: str(p.relative_to(SRC)))
def test_an_old_path_holds_only_its_forwarder(path):
    """A moved module's old path is a docstring, the import of the forwarder and
    ``__getattr__ = forward(__name__)``: it can neither grow code nor import upward."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    body = tree.body
    assert len(body) == 3, ast.dump(tree)
    assert isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
    assert ast.unparse(body[1]) == "from vsrc._moved import forward"
    assert ast.unparse(body[2]) == "__getattr__ = forward(__name__)"


def test_an_old_path_still_works_and_warns():
    import importlib

    old = importlib.import_module("vsrc.sim.trial")
    with pytest.warns(DeprecationWarning, match="vsrc.sim.trial.run_trial moved to vsrc.engine"):
        run_trial = old.run_trial
    from vsrc.engine import run_trial as new

    assert run_trial is new
    with pytest.raises(AttributeError):
        _ = old.no_such_name
