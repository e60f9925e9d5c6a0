"""experiments/sensitivity.py: a tiny sweep end to end, and the parameter checks."""

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

_PATH = Path(__file__).resolve().parents[2] / "experiments" / "sensitivity.py"
_spec = importlib.util.spec_from_file_location("sensitivity_experiment", _PATH)
sensitivity = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sensitivity)


def test_every_sweep_value_is_valid_and_the_default_is_swept():
    todo = sensitivity.tasks()
    assert len(todo) == sum(len(v) for ps in sensitivity.SWEEPS.values() for v in ps.values())
    for name, by_param in sensitivity.SWEEPS.items():
        for parameter, values in by_param.items():
            assert sensitivity.default_value(name, parameter) in values
    with pytest.raises(ValueError):
        sensitivity.baseline_params("PX4-CP", "CP_DELAY", 2.0)  # in [0, 1]
    with pytest.raises(ValueError):
        sensitivity.baseline_params("CBF", "no_such_parameter", 1.0)


def test_tiny_sweep_writes_csv_markdown_and_figure(tmp_path):
    sensitivity.main([
        "--out-dir", str(tmp_path), "--jobs", "1", "--filters", "SERVO",
        "--parameter", "scene_collision_proximity_threshold", "--values", "0.72",
        "--attack-worlds", "doorway", "--progress-worlds", "doorway", "--pilots", "2",
        "--seeds", "1", "--max-time", "5", "--no-variants",
    ])  # fmt: skip
    frame = pd.read_csv(tmp_path / "sensitivity.csv")
    assert list(frame.columns) == list(sensitivity.COLUMNS)
    assert len(frame) == 1
    row = frame.iloc[0]
    assert row["filter"] == "SERVO" and row["value"] == 0.72 and bool(row["default"])
    assert row["attack_trials"] == 2 * len(sensitivity.ATTACK_CONDITIONS)
    assert row["attack_contacts"] == row["attack_contacts_map"] + row["attack_contacts_delay"]
    assert row["progress_trials"] == 1 and 0.0 <= row["completed"] <= 1.0
    assert row["completed_by_world"] == f"doorway {int(row['completed'])}/1"
    assert row["intent_deviation"] >= 0.0 and row["time_blocked"] >= 0.0
    text = (tmp_path / "sensitivity.md").read_text(encoding="utf-8")
    assert "## SERVO" in text and "| scene_collision_proximity_threshold | **0.72** |" in text
    png = (tmp_path / "sensitivity.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    names = sorted(p.name for p in tmp_path.iterdir())  # atomic writes: no temporary left
    assert names == ["sensitivity.csv", "sensitivity.md", "sensitivity.png"]


def test_every_variant_is_valid_and_the_first_is_the_default():
    from vsrc.baselines import PARAMS

    for name, variants in sensitivity.VARIANTS.items():
        assert variants[0][1] == {}
        for _, changes in variants:
            PARAMS[name](**changes)  # raises on a bad name or value
    with pytest.raises(ValueError, match="no parameter"):
        sensitivity.measure("SERVO", {"no_such_parameter": 1.0})


def test_tiny_variants_write_their_table(tmp_path):
    """A variant changes a string field too (AP-AVOID's input_mode), flown like a sweep."""
    variants = {"AP-AVOID": (("default", {}), ("loiter", {"input_mode": "loiter"}))}
    frame = sensitivity.run_variants(
        1, variants, attack_worlds=("doorway",), n_pilots=1, progress_worlds=("doorway",),
        seeds=(0,), max_time=3.0,
    )  # fmt: skip
    assert list(frame["variant"]) == ["default", "loiter"]
    assert list(frame["changes"]) == ["(defaults)", "input_mode=loiter"]
    assert (frame["attack_trials"] == 2).all() and (frame["progress_trials"] == 1).all()
    assert (frame["mean_speed"] >= 0).all()
    text = sensitivity.variants_markdown(frame, progress_worlds=("doorway",), seeds=(0,))
    assert "### AP-AVOID" in text and "| loiter | " in text
