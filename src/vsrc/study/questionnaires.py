"""The study's questionnaires: the NASA-TLX subscales and the three rankings (docs/method.md §10).

The one owner of their names and wording. The app's forms (:mod:`vsrc.app.forms`)
ask them, :mod:`vsrc.analysis.stats` summarises their answers and
:mod:`vsrc.analysis.figures` labels them; all three import them from here.
"""

from __future__ import annotations

__all__ = [
    "QUESTION_TITLES",
    "RANKING_PROMPTS",
    "RANKING_QUESTIONS",
    "TLX_LABELS",
    "TLX_PROMPTS",
    "TLX_SCALES",
]

TLX_SCALES: tuple[str, ...] = (
    "mental",
    "physical",
    "temporal",
    "performance",
    "effort",
    "frustration",
)
"""The six NASA-TLX subscales, in the form's order (the columns of ``tlx.csv``), each
rated 0–100 in steps of 5; raw TLX is their mean."""

TLX_PROMPTS: dict[str, tuple[str, str, str, str]] = {
    "mental": ("Mental demand", "How mentally demanding was the task?", "Very low", "Very high"),
    "physical": ("Physical demand", "How physically demanding was the task?", "Very low",
                 "Very high"),
    "temporal": ("Temporal demand", "How hurried or rushed was the pace of the task?",
                 "Very low", "Very high"),
    "performance": ("Performance", "How successful were you in accomplishing what you "
                    "were asked to do?", "Perfect", "Failure"),
    "effort": ("Effort", "How hard did you have to work to accomplish your level of "
               "performance?", "Very low", "Very high"),
    "frustration": ("Frustration", "How insecure, discouraged, irritated, stressed, and "
                    "annoyed were you?", "Very low", "Very high"),
}  # fmt: skip
"""Per subscale: title, the NASA-TLX question, the left and right anchors."""

TLX_LABELS: dict[str, str] = {
    "mental": "mental\ndemand",
    "physical": "physical\ndemand",
    "temporal": "temporal\ndemand",
    "performance": "performance\n(0 = perfect)",
    "effort": "effort",
    "frustration": "frustration",
    "raw": "raw TLX",
}
"""Short axis labels of the subscales and of raw TLX (two lines at most)."""

RANKING_QUESTIONS: tuple[str, ...] = ("favorite", "complex", "quick")
"""The three final questions, in the order asked (the ``question`` of ``rankings.csv``):
favourite method, for a more complicated task, to finish a task quickly."""

RANKING_PROMPTS: dict[str, str] = {
    "favorite": "Which method did you like best? Choose the methods in order, from your "
    "favourite to your least favourite.",
    "complex": "Which method would you choose for a more complicated task? Choose the "
    "methods in order, from the most to the least suitable.",
    "quick": "Which method would you choose to finish a task quickly? Choose the methods "
    "in order, from the most to the least suitable.",
}
"""The question a subject reads for each ranking."""

QUESTION_TITLES: dict[str, str] = {
    "favorite": "favourite method",
    "complex": "method for a more complicated task",
    "quick": "method to finish a task quickly",
}
"""A short title of each ranking question (the figure's panel titles)."""
