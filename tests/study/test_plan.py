"""The plan sheet: the orders a session and a simulated study give, and the warnings."""

import csv
import re

import pytest
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

from vsrc.study.plan import (
    PLAN_COLUMNS,
    balance_warnings,
    design_rows,
    make_plan,
    write_plan,
    write_plan_csv,
)
from vsrc.study.protocol import subject_order, subject_plan

METHODS = ("C", "H", "R1", "R2", "R3")
WORLDS = ("hallway-1", "hallway-2", "hallway-3", "hallway-4")


@pytest.mark.parametrize(
    ("subjects", "k", "text"),
    [
        (
            15,
            5,
            "15 subjects fill the 10 orders unevenly: orders 1–5 twice, 6–10 once; 10 or 20 "
            "subjects would balance the positions and carry-over of the methods",
        ),
        (
            11,
            5,
            "11 subjects fill the 10 orders unevenly: order 1 twice, orders 2–10 once; 10 or "
            "20 subjects would",
        ),
        (19, 5, "19 subjects fill the 10 orders unevenly: orders 1–9 twice, order 10 once;"),
        (
            1,
            4,
            "1 subject fills the 4 orders unevenly: order 1 once, orders 2–4 never; 4 "
            "subjects would",
        ),
        (5, 2, "5 subjects fill the 2 orders unevenly: order 1 3 times, order 2 twice; 4 or 6"),
    ],
)
def test_uneven_designs_are_named(subjects, k, text):
    (warning,) = balance_warnings(subjects, k)
    assert warning.startswith(text)


@pytest.mark.parametrize(("subjects", "k"), [(10, 5), (20, 5), (4, 4), (8, 4), (6, 3), (9, 1)])
def test_even_designs_have_no_warning(subjects, k):
    assert balance_warnings(subjects, k) == []


@given(st.integers(1, 60), st.integers(2, 7))
def test_each_order_is_used_as_often_as_the_warning_says(subjects, k):
    """The plan's order column counts: orders 1..r one more time than the rest."""
    from vsrc.core.controller import ALL_METHODS

    methods = ALL_METHODS[:k]
    plan = make_plan(subjects, methods, ("w",), repetitions=1)
    rows = design_rows(k)
    uses = [sum(1 for r in plan.rows if r["order"] == o and r["block"] == 1)
            for o in range(1, rows + 1)]  # fmt: skip
    q, r = divmod(subjects, rows)
    assert uses == [q + 1] * r + [q] * (rows - r)
    assert (plan.warnings == []) == (r == 0)


def test_the_plan_is_what_a_session_and_a_simulated_study_fly():
    """Same method order and world order per block as SessionConfig.plan() and
    simulate's plan_study, for every subject."""
    pytest.importorskip("pygame")  # SessionConfig lives in the app
    from vsrc.app.session import SessionConfig
    from vsrc.study.simulate import StudyConfig, plan_study

    plan = make_plan(12, METHODS, WORLDS, seed=7, repetitions=2)
    specs, _ = plan_study(StudyConfig(subjects=12, seed=7, methods=METHODS, worlds=WORLDS))
    for s in range(1, 13):
        mine = [r for r in plan.rows if r["subject"] == s]
        assert [r["method"] for r in mine] == subject_order(s, METHODS)
        session = SessionConfig(subject=s, methods=METHODS, worlds=WORLDS, seed=7).plan()
        simulated = [t for t in specs if t.subject == s]
        for trials in (session, simulated):
            assert [r["worlds"] for r in mine] == [
                [t.world for t in trials if t.block == b] for b in range(1, 6)
            ]
        assert {r["order"] for r in mine} == {(s - 1) % 10 + 1}


def test_the_csv_reads_back(tmp_path):
    plan = make_plan(3, ("R3", "C"), ("hallway-1", "hallway-2"), seed=1, repetitions=2)
    path = tmp_path / "sheet.csv"
    write_plan_csv(path, plan)
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == PLAN_COLUMNS and len(rows) == 3 * 2
    assert rows[0]["label"] == "Method 1" and rows[1]["block"] == "2"
    expected = subject_plan(2, ("R3", "C"), ("hallway-1", "hallway-2"), seed=1, repetitions=2)
    assert rows[2]["worlds"].split("; ") == [t.world for t in expected if t.block == 1]
    assert not list(tmp_path.glob(".*.tmp"))


def test_the_pdf_has_a_page_per_six_subjects(tmp_path):
    pytest.importorskip("matplotlib")
    plan = make_plan(7, METHODS, WORLDS)
    assert write_plan(tmp_path / "sheet.pdf", plan) == 2  # 5 blocks a subject, 30 lines a page
    data = (tmp_path / "sheet.pdf").read_bytes()
    assert data.startswith(b"%PDF") and len(re.findall(rb"/Type\s*/Page\b", data)) == 2
    with pytest.raises(ValueError, match="as .pdf or .csv"):
        write_plan(tmp_path / "sheet.txt", plan)


def test_study_plan_command(tmp_path):
    from vsrc.cli.study import study

    runner = CliRunner()
    out = runner.invoke(study, ["plan", "--subjects", "15", "--out", str(tmp_path / "s.csv")])
    assert out.exit_code == 0, out.output
    assert "Warning: 15 subjects fill the 10 orders unevenly: orders 1–5 twice, 6–10 once" in (
        out.output
    )
    assert "Plan of 15 subjects, 10 method orders" in out.output
    out = runner.invoke(study, ["plan", "--subjects", "4", "--methods", "C,H,R1,R3",
                                "--out", str(tmp_path / "s4.csv")])  # fmt: skip
    assert out.exit_code == 0 and "Warning" not in out.output
    for args, message in (
        (["--out", str(tmp_path / "s.txt")], "give a .pdf or .csv file"),
        (["--methods", "C,X", "--out", str(tmp_path / "x.csv")], "unknown method(s) X"),
        (["--worlds", "nowhere-9", "--out", str(tmp_path / "x.csv")], "nowhere-9"),
        (["--subjects", "0", "--out", str(tmp_path / "x.csv")], "--subjects"),
    ):
        out = runner.invoke(study, ["plan", *args])
        errors = [line for line in out.output.splitlines() if line.startswith("Error")]
        assert out.exit_code in (1, 2) and len(errors) == 1 and message in errors[0], out.output
        assert not (tmp_path / "x.csv").exists()
