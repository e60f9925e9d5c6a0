"""vsrc.analysis.findings.study_headline: what a study found, from its numbers only."""

from vsrc.analysis.findings import study_headline


def _doc():
    """A small stats document: an effect on trial time, none on distance, contact under C,
    an overshoot rANOVA that could not be run, TLX and one ranking question with a tie."""
    return {
        "methods": ["C", "R3", "R3-RL"],
        "metrics": {
            "t_trial": {
                "means": {"C": 20.0, "R3": 22.5, "R3-RL": 31.25},
                "anova": {"F": 40.0, "df1": 2, "df2": 18, "p_gg": 0.0001, "significant": True,
                          "partial_eta_squared": 0.8163, "methods": ["C", "R3", "R3-RL"]},
                "tukey": [{"significant": True}, {"significant": False}, {"significant": True}],
            },
            "d_total": {
                "means": {"C": 25.0, "R3": 25.1, "R3-RL": 25.2},
                "anova": {"F": 0.5, "df1": 2, "df2": 18, "p_gg": 0.6, "significant": False,
                          "partial_eta_squared": 0.053, "methods": ["C", "R3", "R3-RL"]},
                "tukey": [{"significant": False}] * 3,
            },
            "t_collision": {
                "means": {"C": 0.25, "R3": 0.0, "R3-RL": 0.0},
                "n": {"C": 10, "R3": 10, "R3-RL": 10},
                "n_positive": {"C": 4, "R3": 0, "R3-RL": 0},
                "ttest_C_H": {"t": None, "note": "H absent"},
            },
            "d_overshoot": {
                "means": {"R3": 0.0},
                "anova": {"F": None, "note": "needs at least 2 methods, got 1", "methods": ["R3"]},
            },
        },
        "tlx": {"friedman": {"raw": {"chi2": 1.2, "df": 2, "p": 0.55, "kendall_w": 0.06,
                                     "significant": False}}},
        "rankings": {
            "questions": ["favorite"],
            "counts": {"favorite": {"C": [4, 3, 3], "R3": [4, 4, 2], "R3-RL": [2, 3, 5]}},
            "n_subjects": {"favorite": 10},
            "friedman": {"favorite": {"chi2": 6.2, "df": 2, "p": 0.045, "kendall_w": 0.31,
                                      "significant": True}},
        },
    }  # fmt: skip


def test_each_part_of_the_study_gets_one_sentence_from_its_numbers():
    lines = study_headline(_doc())["lines"]
    assert lines == [
        "Trial time: the method had an effect (F(2, 18) = 40.00, p_GG < 0.001, η²p = 0.82); "
        "lowest with C (20.0 s), highest with R3-RL (31.2 s); 2 of 3 Tukey pairs differ.",
        "Total distance: no significant effect (F(2, 18) = 0.50, p_GG = 0.600, η²p = 0.053); "
        "lowest with C (25.0 m), highest with R3-RL (25.2 m).",
        "Collision time: contact with C (4 of 10 subjects, mean 0.250 s); none with R3, R3-RL.",
        "Overshoot distance (R3): no rANOVA (needs at least 2 methods, got 1).",
        "Raw NASA-TLX: no significant effect (Friedman χ²(2) = 1.20, p = 0.550, W = 0.060).",
        "Favourite method: C and R3 first for 4 of 10 subjects; the methods' ranks differ "
        "(Friedman χ²(2) = 6.20, p = 0.045, W = 0.31).",
    ]
    assert study_headline(_doc())["text"] == " ".join(lines)


def test_a_study_without_questionnaires_has_no_sentence_for_them():
    doc = _doc()
    doc["tlx"] = doc["rankings"] = None
    lines = study_headline(doc)["lines"]
    assert len(lines) == 4 and not any("TLX" in line or "Favourite" in line for line in lines)
