"""One owner of the questionnaires' names: vsrc.study.questionnaires."""

import re
from pathlib import Path

import pytest

import vsrc.study
from vsrc.analysis import figures, stats
from vsrc.study import questionnaires


def test_stats_and_figures_use_the_questionnaires_constants_themselves():
    """Not copies: the very objects of vsrc.study.questionnaires."""
    assert stats.TLX_SCALES is questionnaires.TLX_SCALES
    assert stats.RANKING_QUESTIONS is questionnaires.RANKING_QUESTIONS
    assert figures.TLX_LABELS is questionnaires.TLX_LABELS
    assert figures.QUESTION_TITLES is questionnaires.QUESTION_TITLES


def test_the_app_forms_import_them_from_the_study():
    pytest.importorskip("pygame")
    from vsrc.app import forms

    for name in ("TLX_SCALES", "TLX_PROMPTS", "RANKING_QUESTIONS", "RANKING_PROMPTS"):
        assert getattr(forms, name) is getattr(questionnaires, name), name


def test_every_scale_and_question_has_its_wording():
    q = questionnaires
    assert set(q.TLX_PROMPTS) == set(q.TLX_SCALES)
    assert set(q.TLX_LABELS) == {*q.TLX_SCALES, "raw"}
    assert set(q.RANKING_PROMPTS) == set(q.QUESTION_TITLES) == set(q.RANKING_QUESTIONS)


def test_the_study_package_never_imports_the_app():
    """Dependencies point one way (docs/develop.md): study ← app, never study → app."""
    package = Path(vsrc.study.__file__).parent
    for path in sorted(package.glob("*.py")):
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"^\s*(from|import)\s+vsrc\.app\b", text, re.M), path.name
