"""vsrc.population.questionnaires: the paper's questionnaire findings and the loss."""

import json
import math

import pytest

from tests.study.test_simquest import PLAIN, _many
from vsrc.population.questionnaires import questionnaire_findings, questionnaire_loss
from vsrc.study.questionnaires import RANKING_QUESTIONS


def test_questionnaire_findings_counts_first_and_last_choices():
    tlx, ranks = _many(PLAIN, n=15)
    f = questionnaire_findings(tlx, ranks)
    for q in RANKING_QUESTIONS:
        assert sum(f["first"][q].values()) == 15 == sum(f["last"][q].values())
        assert f["n_subjects"][q] == 15
        assert all(sum(c) == 15 for c in f["counts"][q].values())
    assert math.isfinite(f["tlx_F"]) and 0 <= f["tlx_p_gg"] <= 1
    none = questionnaire_findings(None, None)
    assert none["first"] == {} and math.isnan(none["tlx_F"])


def test_the_calibration_loss_is_zero_at_the_papers_results():
    paper = {
        "first": {"favorite": {"C": 1, "H": 1, "R1": 2, "R2": 2, "R3": 9},
                  "complex": {"C": 3, "H": 1, "R1": 2, "R2": 2, "R3": 7},
                  "quick": {"C": 7, "H": 0, "R1": 0, "R2": 3, "R3": 5}},
        "last": {"favorite": {"R1": 8}, "quick": {"R1": 14}},
        "counts": {"favorite": {"R3": [9, 6, 0, 0, 0]}, "complex": {"R3": [7, 8, 0, 0, 0]}},
        "n_subjects": {"quick": 15},
        "tlx_p_gg": 0.4,
    }  # fmt: skip
    assert questionnaire_loss([paper]) == 0.0
    worse = json.loads(json.dumps(paper))
    worse["first"]["quick"].update(C=3, H=4)  # H among the quick leaders, C too few
    worse["tlx_p_gg"] = 0.01
    assert questionnaire_loss([worse]) == pytest.approx((16 + 16 + 6 + 4) / 1)
    assert questionnaire_loss([paper, worse]) == pytest.approx(21.0)
    tlx, ranks = _many(PLAIN, n=15)
    assert questionnaire_loss([questionnaire_findings(tlx, ranks)]) > 0
