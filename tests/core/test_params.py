"""vsrc.Params: the Table I defaults and validation (docs/method.md §2)."""

import dataclasses

import pytest

from vsrc import Params


def test_defaults_are_table_i():
    assert dataclasses.astuple(Params()) == (5.0, 0.5, 0.2, 35.0, 0.3, 1.0, 0.0, 0.0)


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        Params().S_c = 1.0


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("S_c", -1.0, "Params.S_c must be >= 0 [m/s per unit stick], got -1.0"),
        ("P_c", 0.0, "Params.P_c must be > 0 [stick units], got 0.0"),
        ("robot_radius", -0.1, "Params.robot_radius must be >= 0 [m], got -0.1"),
        ("a_max", 0, "Params.a_max must be > 0 [m/s²], got 0"),
        ("d_c", -0.3, "Params.d_c must be > 0 [m], got -0.3"),
        ("s_d", -1, "Params.s_d must be >= 0 [s], got -1"),
        ("S_c", float("nan"), "Params.S_c must be a finite number"),
        ("a_max", "35", "Params.a_max must be a finite number [m/s²], got '35'"),
        ("d_c", True, "Params.d_c must be a finite number"),
    ],
)
def test_bad_values_name_field_rule_and_value(field, value, message):
    with pytest.raises(ValueError) as info:
        Params(**{field: value})
    assert str(info.value) == message or message in str(info.value)


def test_boundary_values_are_allowed():
    """Zero is allowed where the rule says >= 0."""
    p = Params(S_c=0, robot_radius=0, s_d=0)
    assert (p.S_c, p.robot_radius, p.s_d) == (0.0, 0.0, 0.0)
    assert isinstance(Params(a_max=10).a_max, float)
