"""trials.csv against protocol.json's plan: missing trials reported at the top of the
report and in stats.json, rows the plan lacks refused, no notice without a plan."""

import json

import pandas as pd
import pytest

from tests.analysis.synthetic import write_synthetic_study
from vsrc.analysis.consistency import compare_with_plan, missing_trials, planned_trials
from vsrc.analysis.html import describe_missing
from vsrc.analysis.report import analyze
from vsrc.study.storage import StudyDirError

pytest.importorskip("matplotlib")
pytest.importorskip("pingouin")


def _plan(*keys):
    return [{"subject": s, "block": b, "trial": t, "method": m, "world": "hallway-1",
             "label": f"Method {b}", "repetition": 1} for s, b, t, m in keys]  # fmt: skip


def _trials(*keys):
    """A read_trials-like frame: index = CSV line − 2."""
    rows = [{"subject": s, "block": b, "trial": t, "method": m, "world": "hallway-1"}
            for s, b, t, m in keys]  # fmt: skip
    return pd.DataFrame(rows)


PLAN = _plan((1, 1, 1, "C"), (1, 1, 2, "C"), (1, 2, 1, "R3"), (2, 1, 1, "R3"))


def test_missing_trials_are_the_planned_ones_without_a_row_in_plan_order(tmp_path):
    trials = _trials((1, 2, 1, "R3"), (1, 1, 1, "C"))
    got = missing_trials(trials, planned_trials(PLAN, "protocol.json"), tmp_path / "trials.csv")
    assert got == [
        {"subject": 1, "block": 1, "trial": 2, "method": "C", "world": "hallway-1"},
        {"subject": 2, "block": 1, "trial": 1, "method": "R3", "world": "hallway-1"},
    ]
    assert all(type(t["subject"]) is int for t in got)  # JSON-ready


@pytest.mark.parametrize(
    ("row", "named"),
    [
        ((3, 1, 1, "C"), "row 3 (subject 3, block 1, trial 1, method C, world hallway-1)"),
        ((1, 1, 2, "H"), "row 3 (subject 1, block 1, trial 2, method H, world hallway-1)"),
    ],
)
def test_a_row_the_plan_does_not_have_is_an_error_naming_the_row(tmp_path, row, named):
    """Not planned at all (subject 3), or planned with another method: one line."""
    trials = _trials((1, 1, 1, "C"), row)
    with pytest.raises(StudyDirError) as info:
        missing_trials(trials, planned_trials(PLAN, "p.json"), tmp_path / "trials.csv")
    assert str(info.value) == f"{tmp_path / 'trials.csv'}: {named} is not in protocol.json's plan"


def test_no_plan_or_an_empty_one_is_no_plan(tmp_path):
    trials = _trials((1, 1, 1, "C"))
    for protocol in (None, {}, {"trials": []}):
        assert compare_with_plan(trials, protocol, tmp_path) == (
            {"n_planned": None, "missing_trials": []},
            [],
        )


def test_a_malformed_plan_names_protocol_json_and_the_entry(tmp_path):
    bad = [*PLAN[:2], {"subject": 1, "block": 2, "trial": 1, "method": "R3"}]
    with pytest.raises(StudyDirError, match=r"protocol\.json: trials\[2\]: no world"):
        compare_with_plan(_trials((1, 1, 1, "C")), {"trials": bad}, tmp_path)
    bad = [dict(PLAN[0], trial="one")]
    with pytest.raises(StudyDirError, match=r"trials\[0\]\.trial: not an integer: 'one'"):
        compare_with_plan(_trials((1, 1, 1, "C")), {"trials": bad}, tmp_path)


def test_missing_trials_are_described_compactly():
    missing = [{"subject": 3, "block": 2, "trial": t} for t in (1, 2, 3, 4)]
    missing += [{"subject": 4, "block": b, "trial": t} for b in range(1, 6) for t in range(1, 9)]
    missing += [{"subject": 6, "block": 1, "trial": 8}, {"subject": 6, "block": 5, "trial": 1}]
    assert describe_missing(missing) == (
        "subject 3 block 2 trials 1–4; subject 4 blocks 1–5 trials 1–8; "
        "subject 6 block 1 trial 8 and block 5 trial 1"
    )
    many = [{"subject": s, "block": 1, "trial": 1} for s in range(1, 12)]
    assert describe_missing(many, max_subjects=3).endswith(
        "subject 3 block 1 trial 1; … (8 more subjects)"
    )


# --- through analyze --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def planned_study(tmp_path_factory):
    """The synthetic study with its plan in protocol.json, then 4 + 8 trials lost."""
    d = write_synthetic_study(tmp_path_factory.mktemp("plan") / "s", n_subjects=4, plan=True,
                              logs_for=0, tlx=False, rankings=False)  # fmt: skip
    trials = pd.read_csv(d / "trials.csv")
    lost = ((trials["subject"] == 3) & (trials["block"] == 2) & (trials["trial"] <= 4)) | (
        (trials["subject"] == 4) & (trials["block"] == 5)
    )
    trials[~lost].to_csv(d / "trials.csv", index=False)
    return d, trials[lost]


def test_the_report_opens_with_the_missing_trials_and_stats_json_lists_them(planned_study):
    d, lost = planned_study
    doc = analyze(d)
    page = (d / "report" / "report.html").read_text(encoding="utf-8")
    notice = (
        '<p class="missing"><b>12 of 160 planned trials are missing:</b> '
        "subject 3 block 2 trials 1–4; subject 4 block 5 trials 1–8.</p>"
    )
    assert notice in page
    assert page.index(notice) < page.index('<p class="lead">')  # the page opens with it
    assert doc["n_planned"] == 160 and len(doc["missing_trials"]) == 12
    expected = lost[["subject", "block", "trial", "method", "world"]].to_dict("records")
    assert sorted(doc["missing_trials"], key=str) == sorted(expected, key=str)
    assert json.loads((d / "report" / "stats.json").read_text())["n_planned"] == 160
    assert doc["n_trials"] == 148


def test_a_study_without_a_plan_gets_no_notice(tmp_path):
    d = write_synthetic_study(tmp_path / "s", n_subjects=3, logs_for=0, tlx=False,
                              rankings=False)  # fmt: skip
    doc = analyze(d)
    assert doc["n_planned"] is None and doc["missing_trials"] == []
    assert 'class="missing"' not in (d / "report" / "report.html").read_text(encoding="utf-8")


def test_analyze_refuses_a_row_that_was_not_planned(tmp_path):
    """A row of trials.csv that protocol.json's plan lacks: one line naming the row."""
    d = write_synthetic_study(tmp_path / "s", n_subjects=3, plan=True, logs_for=0, tlx=False,
                              rankings=False)  # fmt: skip
    protocol = json.loads((d / "protocol.json").read_text())
    gone = protocol["trials"].pop(7)
    (d / "protocol.json").write_text(json.dumps(protocol))
    trials = pd.read_csv(d / "trials.csv")
    same = trials[["subject", "block", "trial"]] == [gone[k] for k in ("subject", "block", "trial")]
    line = int(same.all(axis=1).to_numpy().nonzero()[0][0]) + 2  # header = line 1
    with pytest.raises(
        StudyDirError, match=rf"trials\.csv: row {line} \(subject 1, .*\) is not in"
    ):
        analyze(d)
    assert not (d / "report").exists()
