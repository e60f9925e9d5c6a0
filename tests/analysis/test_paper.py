"""vsrc.analysis.paper.paper_protocol: which studies are the paper's experiment.

(The findings' rules are pinned in test_report.py, on stats documents.)
"""

import dataclasses

import pytest

from vsrc.analysis.paper import (
    AGREES,
    PAPER_METHODS,
    PAPER_WORLDS,
    Comparison,
    no_comparison_headline,
    paper_headline,
    paper_protocol,
)
from vsrc.sim.world import load_world
from vsrc.study.storage import world_sha256


@pytest.fixture(scope="module")
def hallways():
    return {w: load_world(w) for w in PAPER_WORLDS}


def test_the_paper_s_design_matches_with_or_without_extra_methods(hallways):
    assert paper_protocol(None, PAPER_METHODS, hallways).matches
    assert paper_protocol(None, (*PAPER_METHODS, "R3-RL"), hallways, repetitions=2).matches
    by_hash = {w: world_sha256(world) for w, world in hallways.items()}  # as protocol.json has
    match = paper_protocol({"config": {"repetitions": 2}}, PAPER_METHODS, by_hash)
    assert match.matches and match.differences == ()
    assert match.as_dict() == {"matches": True, "differences": []}


def test_a_copy_of_a_hallway_under_another_name_is_still_the_paper_s(hallways):
    worlds = dict(hallways)
    worlds["my-copy"] = worlds.pop("hallway-1")  # the same content, by another name
    assert paper_protocol(None, PAPER_METHODS, worlds).matches


def test_each_departure_is_named(hallways):
    edited = dataclasses.replace(hallways["hallway-2"], start=hallways["hallway-2"].start + 0.5)
    worlds = {**hallways, "hallway-2": edited, "extra": None}
    config = {"repetitions": 1, "params": {"S_c": 5.0, "latency": 0.1}, "vehicle": "lag",
              "sensor": "lidar", "shaper": {"accel": 2.0}, "region_speed": "max"}  # fmt: skip
    match = paper_protocol({"config": config}, ("C", "H", "R3"), worlds)
    assert not match.matches
    text = " | ".join(match.differences)
    for expected in ("R1, R2 are not in the study", "hallway-2, extra are not the paper's",
                     "hallway-2 are not in the study", "flown 1 time(s)", "latency = 0.1",
                     "vehicle is lag", "sensor lidar", "shaped", "max speed"):  # fmt: skip
        assert expected in text, expected
    assert "S_c" not in text  # Table I's own value is no departure


def test_repetitions_from_the_trials_count_when_the_protocol_has_none(hallways):
    assert not paper_protocol(None, PAPER_METHODS, hallways, repetitions=3).matches
    assert paper_protocol({"config": {}}, PAPER_METHODS, hallways, repetitions=2).matches


def test_the_headline_of_a_study_not_compared_has_the_paper_headline_s_shape():
    rows = [Comparison("a", "t_trial", "A", "", "", "", "yes")]
    head = no_comparison_headline(["the vehicle is lag"])
    assert set(head) == set(paper_headline(rows))
    assert head["text"] == "Not compared with the paper: the vehicle is lag."
    assert head["n_findings"] == 0 and head["counts"] == {v: 0 for v in AGREES}
