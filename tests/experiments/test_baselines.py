"""experiments/baselines.py: the attack cells, the delayed controller and the tables."""

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

_PATH = Path(__file__).resolve().parents[2] / "experiments" / "baselines.py"
_spec = importlib.util.spec_from_file_location("baselines_experiment", _PATH)
baselines = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(baselines)


@pytest.fixture(scope="module")
def tiny_attack(tmp_path_factory):
    out = tmp_path_factory.mktemp("attack")
    frame = baselines.run_attack(
        out, jobs=1, worlds=["doorway"], methods=("C", "R3"), conditions=("map",)
    )
    return out, frame


def test_attack_cells_c_touches_r3_does_not(tiny_attack):
    out, frame = tiny_attack
    assert len(frame) == 2 * 19 and set(frame["world"]) == {"doorway"}
    c, r3 = frame[frame.method == "C"], frame[frame.method == "R3"]
    assert c["contact"].sum() >= 5 and c["min_clearance"].min() < 0  # ghost walls: inside
    assert not r3["contact"].any() and (r3["min_clearance"] > -0.001).all()
    # Cached: read back, not flown again.
    again = baselines.run_attack(out, jobs=1, worlds=["doorway"], methods=("C", "R3"),
                                 conditions=("map",))  # fmt: skip
    pd.testing.assert_frame_equal(again, pd.read_csv(out / "attack.csv"))


def test_attack_tables_and_markdown(tiny_attack):
    _, frame = tiny_attack
    tables = baselines.attack_tables(frame)
    by = tables["method"]
    assert by.loc["R3", "contact_trials"] == 0 and by.loc["C", "trials"] == 19
    assert by.loc["C", "contact_time"] == pytest.approx(
        frame[frame.method == "C"].contact_time.sum()
    )
    text = baselines.markdown(frame, None, 1.0)
    assert "| R3 | — | 0 / 19 |" not in text  # map is the first condition column
    assert "| R3 | 0 / 19 | — | — |" in text
    stats = {
        "methods": ["R3", "CBF"],
        "trials_per_method": {"R3": {"n": 4, "completed": 4}, "CBF": {"n": 4, "completed": 2}},
        "metrics": {
            "t_trial": {"means": {"R3": 10.0, "CBF": 12.0}, "sds": {"R3": 1.0, "CBF": 2.0}},
            "t_collision": {"means": {"R3": 0.0, "CBF": 0.0}, "sds": {"R3": 0.0, "CBF": 0.0}},
            "intent_fidelity": {"means": {"R3": 0.4, "CBF": 0.1}, "sds": {"R3": 0.1, "CBF": 0.0}},
            "time_blocked": {"means": {"R3": 0.0, "CBF": 1.5}, "sds": {"R3": 0.0, "CBF": 0.5}},
        },
    }
    head = baselines.headline(stats, by)
    assert head.loc["R3", "attack_contacts"] == 0 and head.loc["R3", "attack_trials"] == 19
    assert np.isnan(head.loc["CBF", "attack_contacts"]) and head.loc["CBF", "completed"] == 0.5
    text = baselines.markdown(frame, stats, 1.0)
    assert "| R3 | 10.00 | 100 % | 0 / 19 | 0 · — · — · — |" in text
    assert "| CBF | 12.00 | 50 % | — | — · — · — · — | — |" in text


def test_delayed_controller_sees_the_state_ten_ticks_late():
    seen = []

    class Inner:
        method, params, detail = "R3", None, ""

        def reset(self):
            seen.clear()

        def step_into(self, out, stick, position, velocity, scan, **kw):
            seen.append(position)
            return "ok"

    ctl = baselines.DelayedController(Inner(), ticks=10)
    for k in range(15):
        ctl.step_into(None, (1, 0), (float(k), 0.0), (0.0, 0.0), None, t=0.01 * k)
    assert [p[0] for p in seen] == [0.0] * 11 + [1.0, 2.0, 3.0, 4.0]
    ctl.reset()
    assert not seen and not ctl._states
    assert np.isfinite(baselines.DELAY_TICKS)


def test_condition_params_give_every_method_the_same_latency_and_margin():
    """delay: each method's own latency compensation at 0.1 s (the laws' latency,
    PX4-CP's CP_DELAY, the CBFs' tau); delay-margin: and a 0.1 m margin beyond the
    radius (the laws' margin, the CBFs' delta, SERVO's and NAV2-CM's radius + 0.1)."""
    law, bp = baselines.condition_params("R3", "delay")
    assert (law.latency, law.margin, bp) == (0.1, 0.0, None)
    assert baselines.condition_params("R3", "map")[0].latency == 0.0
    assert baselines.condition_params("PX4-CP", "delay")[1].CP_DELAY == 0.1
    assert baselines.condition_params("CBF", "delay")[1].tau == 0.1
    _, ecbf = baselines.condition_params("CBF-ECBF", "delay-margin")
    assert (ecbf.tau, ecbf.delta) == (0.1, 0.1)
    assert baselines.condition_params("R3", "delay-margin")[0].margin == 0.1
    assert baselines.condition_params("SERVO", "delay-margin")[1].robot_radius == 0.2 + 0.1
    nav2 = baselines.condition_params("NAV2-CM", "delay-margin")[1]
    assert nav2.FootprintApproach_radius == 0.2 + 0.1
    assert baselines.condition_params("AP-AVOID", "delay")[1] is None  # no compensation
    with pytest.raises(ValueError, match="condition"):
        baselines.condition_params("R3", "fog")
