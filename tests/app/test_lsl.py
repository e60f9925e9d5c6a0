"""Lab Streaming Layer output: a full session's markers and state, read by a local inlet."""

import json
import os
import subprocess
import sys
import uuid

import numpy as np
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
pygame = pytest.importorskip("pygame")

from tests.app import drive_session, full_config  # noqa: E402
from vsrc.app.lsl import MARKER_EVENTS, STATE_CHANNELS, require_pylsl  # noqa: E402
from vsrc.engine.output import load_trial_log  # noqa: E402
from vsrc.sim.world import load_world  # noqa: E402
from vsrc.study.storage import read_trials  # noqa: E402

TIMEOUT = 5.0  # [s] every wait on the network is bounded by this


def _pylsl():
    try:
        return require_pylsl()
    except ImportError as exc:  # pylsl or its liblsl cannot load here
        pytest.skip(str(exc))


def test_importing_the_lsl_module_loads_no_pylsl():
    code = "import sys, vsrc.app, vsrc.app.lsl, vsrc.app.session; print('pylsl' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_without_pylsl_the_error_names_the_extra(monkeypatch):
    from vsrc.app.lsl import LslStreams

    monkeypatch.setitem(sys.modules, "pylsl", None)
    with pytest.raises(ImportError, match=r"pip install 'vsrc\[lsl\]'"):
        LslStreams("vsrc-test")


def _open(name: str):
    """Outlets with a unique source id, and an inlet on each, connected."""
    pl = _pylsl()
    from vsrc.app.lsl import LslStreams

    sid = f"vsrc-test-{uuid.uuid4().hex[:12]}"
    streams = LslStreams(name, source_id=sid, info={"subject": 1})
    inlets = {}
    for kind in ("markers", "state"):
        found = pl.resolve_byprop("source_id", f"{sid}-{kind}", 1, TIMEOUT)
        assert found, f"the {kind} stream was not found on localhost within {TIMEOUT} s"
        inlet = pl.StreamInlet(found[0], max_buflen=360, recover=False)
        inlet.open_stream(timeout=TIMEOUT)
        inlets[kind] = inlet
    return streams, inlets


def _pull_all(inlet, n_channels_dtype=None):
    """Every sample the inlet holds: (samples, timestamps), stopping when none comes."""
    samples, stamps = [], []
    while True:
        chunk, ts = inlet.pull_chunk(timeout=0.5, max_samples=100_000)
        if not ts:
            break
        samples += chunk
        stamps += ts
    return samples, stamps


def test_a_full_session_sends_its_markers_and_state(tmp_path):
    """Consent, demographics, practice, two blocks, comments, slider TLX, rankings: every
    event arrives as a JSON marker in order, and the state stream's samples of each trial
    are its log's rows, tick for tick, 10 ms apart."""
    streams, inlets = _open("vsrc-test")
    study = tmp_path / "study"
    config = full_config(study)
    try:
        result, _, _ = drive_session(study, config, lsl=streams)
        assert result.status == "finished"
        markers, marker_ts = _pull_all(inlets["markers"])
        states, state_ts = _pull_all(inlets["state"])
        desc = inlets["state"].info(timeout=TIMEOUT).desc()
    finally:
        for inlet in inlets.values():
            inlet.close_stream()
        streams.close()

    events = [json.loads(m[0]) for m in markers]
    names = [e["event"] for e in events]
    assert set(names) <= set(MARKER_EVENTS)
    assert names[0] == "session_start" and names[-1] == "session_end"
    assert events[-1]["status"] == "finished"
    assert all(e["subject"] == 1 for e in events)
    forms = [(e["form"], e.get("block"), e.get("question")) for e in events
             if e["event"] == "form_shown"]  # fmt: skip
    assert forms == [("demographics", None, None), ("tlx", 1, None), ("comment", 1, None),
                     ("tlx", 2, None), ("comment", 2, None), ("ranking", None, "favorite"),
                     ("ranking", None, "complex"), ("ranking", None, "quick"),
                     ("comment", None, None)]  # fmt: skip
    assert names.count("form_done") == len(forms)
    assert names.count("practice_start") == names.count("practice_end") == 1
    trials = read_trials(study)
    for row in trials.itertuples():
        mine = [e for e in events if e.get("block") == row.block and e.get("trial") == row.trial
                and e["event"] not in ("form_shown", "form_done")]  # fmt: skip
        kinds = [e["event"] for e in mine]
        assert kinds[:2] == ["trial_ready", "trial_start"] and kinds[-1] == "trial_end"
        n = len(load_world(row.world).targets)
        assert [e["target"] for e in mine if e["event"] == "target_reached"] == [*range(1, n + 1)]
        assert kinds.count("contact") == kinds.count("contact_end") + (kinds[-2] == "contact")
        assert mine[0]["method"] == row.method and mine[0]["world"] == row.world
        end = mine[-1]
        assert end["outcome"] == "completed" and end["t_trial"] == pytest.approx(row.t_trial)
    assert np.all(np.diff(marker_ts) >= 0)  # markers in time order

    labels = []
    ch = desc.child("channels").child("channel")
    while not ch.empty():
        labels.append((ch.child_value("label"), ch.child_value("unit")))
        ch = ch.next_sibling()
    assert labels == [(label, unit) for label, unit, _ in STATE_CHANNELS]

    state = np.array(states)
    stamps = np.array(state_ts)
    col = {label: i for i, (label, _, _) in enumerate(STATE_CHANNELS)}
    assert state.shape[1] == len(STATE_CHANNELS)
    for row in trials.itertuples():
        log = load_trial_log(study / row.log)
        mask = ((state[:, col["block"]] == row.block) & (state[:, col["trial"]] == row.trial)
                & ~np.isnan(state[:, col["trial_time"]]))  # fmt: skip
        mine = state[mask]
        assert len(mine) == len(log)  # one sample per logged tick
        for name in (
            "x",
            "y",
            "vx",
            "vy",
            "stick_x",
            "stick_y",
            "cmd_x",
            "cmd_y",
            "scale_x",
            "scale_y",
            "risk",
            "target",
            "clearance",
        ):
            np.testing.assert_allclose(mine[:, col[name]], log[name].to_numpy(dtype=float),
                                       rtol=0, atol=1e-12, err_msg=name)  # fmt: skip
        np.testing.assert_array_equal(mine[:, col["contact"]], log["contact"].to_numpy(float))
        np.testing.assert_array_equal(mine[:, col["button"]], log["button"].to_numpy(float))
        np.testing.assert_allclose(mine[:, col["trial_time"]], log["t"], atol=1e-9)
        np.testing.assert_allclose(np.diff(stamps[mask]), 0.01, atol=1e-6)  # the tick's time
    practice = state[state[:, col["block"]] == 0]
    assert len(practice) == 100  # the 1 s practice: 100 ticks


def test_vsrc_fly_sends_markers_and_state(tmp_path):
    """fly(..., lsl=streams): trial_ready, trial_start, trial_end, and 100 Hz state."""
    from vsrc.app.fly import fly
    from vsrc.app.inputs import ScriptedInput

    streams, inlets = _open("vsrc-fly-test")
    try:
        result = fly("hallway-1", "R3", ScriptedInput(lambda now: ((0.5, 0.0), False)),
                     headless=True, frames=60, lsl=streams)  # fmt: skip
        markers, _ = _pull_all(inlets["markers"])
        states, _ = _pull_all(inlets["state"])
    finally:
        for inlet in inlets.values():
            inlet.close_stream()
        streams.close()
    names = [json.loads(m[0])["event"] for m in markers]
    assert names[:2] == ["trial_ready", "trial_start"] and names[-1] == "trial_end"
    assert json.loads(markers[-1][0])["outcome"] == "frames"
    assert len(states) == result.trial.log.shape[0] + sum(  # ticks before the first command
        1 for s in states if np.isnan(s[0])
    )
    assert len(states) == sum(result.ticks_per_frame)
