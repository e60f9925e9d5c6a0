"""World files refused with one clear WorldError, never a crash or a hang.

Pins: non-finite and out-of-range numbers in every field (TOML allows ``nan`` and
``inf``; ints beyond the float range crashed with OverflowError), TOML that makes
tomllib raise something other than TOMLDecodeError, the stated bounds on sizes
(``MAX_*`` in :mod:`vsrc.sim.world`), directories and huge files, and WorldError
surviving pickling (a process pool re-raises it in the parent).
"""

from __future__ import annotations

import contextlib
import math
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vsrc.sim import world as world_module
from vsrc.sim.world import (
    MAX_COORDINATE,
    MAX_FILE_BYTES,
    MAX_ROUTE_POINTS,
    MAX_TARGETS,
    MAX_WALL_LENGTH,
    MAX_WALL_POINTS,
    MAX_WALLS,
    Target,
    World,
    WorldError,
    load_world,
)

VALID = """\
schema_version = 1
name = "tiny"
description = "a small valid world"
start = [1, 1]
walls = [
    [[0, 0], [4, 0], [4, 3], [0, 3], [0, 0]],
    [[2, 0], [2, 2]],
]
exit = [[2, 2], [2, 3]]
route = [[1, 1], [1, 2], [3, 2]]

[[targets]]
center = [1, 2]
radius = 0.3

[[targets]]
center = [3, 2]
"""

HUGE_INT = "1" + "0" * 400  # a TOML integer beyond the float range (tomllib reads any size)

# (field as the message names it, the text it replaces, the text with a {} for the value)
FIELDS = [
    ("start[0]", "start = [1, 1]", "start = [{}, 1]"),
    ("start[1]", "start = [1, 1]", "start = [1, {}]"),
    ("walls[0][2][0]", "[[0, 0], [4, 0], [4, 3],", "[[0, 0], [4, 0], [{}, 3],"),
    ("walls[1][1][1]", "[[2, 0], [2, 2]]", "[[2, 0], [2, {}]]"),
    ("exit[0][1]", "exit = [[2, 2], [2, 3]]", "exit = [[2, {}], [2, 3]]"),
    ("exit[1][0]", "exit = [[2, 2], [2, 3]]", "exit = [[2, 2], [{}, 3]]"),
    ("route[2][0]", "route = [[1, 1], [1, 2], [3, 2]]", "route = [[1, 1], [1, 2], [{}, 2]]"),
    ("targets[0].center[0]", "center = [1, 2]", "center = [{}, 2]"),
    ("targets[1].center[1]", "center = [3, 2]", "center = [3, {}]"),
    ("targets[0].radius", "radius = 0.3", "radius = {}"),
]

# (TOML value, words of the reason)
BAD_NUMBERS = [
    ("nan", "must be finite, got nan"),
    ("+nan", "must be finite, got nan"),
    ("-nan", "must be finite, got nan"),
    ("inf", "must be finite, got inf"),
    ("-inf", "must be finite, got -inf"),
    (HUGE_INT, "is too large for a float, got an integer of about 400 digits"),
    ("-" + HUGE_INT, "is too large for a float"),
    ("1e300", "must be within ±10000 m, got 1e+300"),  # finite, but overflows in geometry
    ("-10000.5", "must be within ±10000 m, got -10000.5"),
]


def write(tmp_path, text, name="world.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(("value", "reason"), BAD_NUMBERS, ids=[v[:8] for v, _ in BAD_NUMBERS])
@pytest.mark.parametrize(("field", "old", "new"), FIELDS, ids=[f[0] for f in FIELDS])
def test_a_non_finite_or_out_of_range_number_in_any_field_is_a_world_error_naming_it(
    tmp_path, field, old, new, value, reason
):
    if field == "targets[0].radius" and "within" in reason:
        reason = "must be <= 10000 m" if not value.startswith("-") else "must be > 0 [m]"
    text = VALID.replace(old, new.format(value), 1)
    assert text != VALID
    path = write(tmp_path, text)
    with pytest.raises(WorldError) as info:
        load_world(path)
    assert info.value.field == field
    assert str(info.value).startswith(f"{path}: {field}: "), str(info.value)
    assert reason in str(info.value)
    assert "\n" not in str(info.value)


def test_coordinates_on_the_stated_bound_are_accepted():
    text = VALID.replace(
        "[[2, 0], [2, 2]]", "[[2, 0], [2, 2]], [[-10000, 10000], [-10000.0, 9999]]"
    )
    world = World.from_toml(text)
    assert world.walls[2][0].tolist() == [-MAX_COORDINATE, MAX_COORDINATE]


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("a = 1" + "0" * 5000, "invalid TOML: Exceeds the limit (4300 digits)"),  # ValueError
        ("a = " + "[" * 3000 + "]" * 3000, "invalid TOML: arrays or tables nested too deeply"),
    ],
    ids=["5000-digit integer", "arrays nested 3000 deep"],
)
def test_toml_that_makes_tomllib_raise_other_errors_is_a_world_error(tmp_path, text, reason):
    path = write(tmp_path, text)
    with pytest.raises(WorldError) as info:
        load_world(path)
    assert str(info.value).startswith(f"{path}: {reason}")
    assert "\n" not in str(info.value)


def test_a_world_file_over_the_size_bound_is_refused_without_being_parsed(tmp_path):
    path = tmp_path / "huge.toml"
    with path.open("w") as f:
        f.write(VALID)
        f.write(("# padding" + " " * 1014 + "\n") * (MAX_FILE_BYTES // 1024))
    assert path.stat().st_size > MAX_FILE_BYTES
    with pytest.raises(WorldError, match=r"too large: over 4194304 bytes") as info:
        load_world(path)
    assert info.value.source == str(path) and info.value.field is None
    with pytest.raises(WorldError, match="too large"):
        World.from_toml(path.read_text())


def test_a_directory_is_refused_as_a_directory_not_as_missing(tmp_path):
    folder = tmp_path / "worlds.toml"
    folder.mkdir()
    with pytest.raises(WorldError, match=r"worlds.toml: is a directory, not a world file$"):
        load_world(folder)


def square(x0, y0, side=1.0):
    return [[x0, y0], [x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side], [x0, y0]]


def build(walls=(), targets=None, route=None):
    targets = [Target([0.5, 0.5])] if targets is None else targets
    return World("w", "", [0.5, 0.5], list(walls), [[0, 0], [1, 0]], targets, route=route)


@pytest.mark.parametrize(
    ("make", "field", "reason"),
    [
        (
            lambda: build(walls=[[[0, 0], [0, 1e-3]]] * (MAX_WALLS + 1)),
            "walls",
            f"must have at most {MAX_WALLS} polylines, got {MAX_WALLS + 1}",
        ),
        (
            lambda: build(walls=[[[0, 0]] * (MAX_WALL_POINTS // 2 + 1)] * 2),
            "walls",
            f"must have at most {MAX_WALL_POINTS} vertices in all, got {MAX_WALL_POINTS + 2}",
        ),
        (
            lambda: build(walls=[[[-5000, y], [5000, y]] for y in (0, 1, 2)]),
            "walls",
            "total length 30000 m exceeds 20000 m (the perfect-map sensor would sample 3e+06",
        ),
        (
            lambda: build(targets=[Target([0, 0])] * (MAX_TARGETS + 1)),
            "targets",
            f"must list at most {MAX_TARGETS} targets, got {MAX_TARGETS + 1}",
        ),
        (
            lambda: build(route=[[0, 0]] * (MAX_ROUTE_POINTS + 1)),
            "route",
            f"must have at most {MAX_ROUTE_POINTS} points, got {MAX_ROUTE_POINTS + 1}",
        ),
        (lambda: Target([0, 0], 1e5), "radius", "must be <= 10000 m, got 100000.0"),
    ],
    ids=["walls", "wall vertices", "wall length", "targets", "route", "target radius"],
)
def test_size_bounds_are_world_errors_naming_the_field_and_the_bound(make, field, reason):
    with pytest.raises(WorldError) as info:
        make()
    assert info.value.field == field
    assert reason in str(info.value), str(info.value)


def test_a_world_at_the_wall_length_bound_is_accepted():
    world = build(walls=[[[-5000, 0], [5000, 0]], [[-5000, 3], [5000, 3]]])
    assert sum(np.hypot(*np.diff(w, axis=0).T).sum() for w in world.walls) == MAX_WALL_LENGTH


def test_the_targets_count_is_checked_before_any_target_is_built(tmp_path, monkeypatch):
    monkeypatch.setattr(world_module, "MAX_TARGETS", 2)
    text = VALID + "\n[[targets]]\ncenter = [3, 1]\n"
    with pytest.raises(WorldError, match=r"targets: must list at most 2 targets, got 3"):
        World.from_toml(text)


# --- WorldError crosses process boundaries ------------------------------------------------


@pytest.mark.parametrize(
    ("source", "field", "reason"),
    [("w.toml", "targets[2].radius", "must be > 0 [m], got -1"), (None, None, "no such file")],
)
def test_world_error_survives_pickling_with_source_field_reason_and_message(source, field, reason):
    e = WorldError(source, field, reason)
    again = pickle.loads(pickle.dumps(e))
    assert type(again) is WorldError
    assert (again.source, again.field, again.reason) == (source, field, reason)
    assert str(again) == str(e) and again.args == e.args


def test_a_world_error_from_loading_survives_pickling(tmp_path):
    path = write(tmp_path, VALID.replace("radius = 0.3", "radius = nan"))
    with pytest.raises(WorldError) as info:
        load_world(path)
    again = pickle.loads(pickle.dumps(info.value))
    assert str(again) == f"{path}: targets[0].radius: must be finite, got nan"


# --- property: garbage in any field is a WorldError, nothing else -------------------------

SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**500), max_value=10**500),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)
GARBAGE = st.recursive(
    SCALARS,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner, max_size=3)
    ),
    max_leaves=12,
)
PATHS = [
    ("name",),
    ("description",),
    ("start",),
    ("start", 0),
    ("walls",),
    ("walls", 0),
    ("walls", 1, 1),
    ("walls", 0, 2, 1),
    ("exit",),
    ("exit", 1),
    ("exit", 0, 0),
    ("route",),
    ("route", 1, 0),
    ("targets",),
    ("targets", 0),
    ("targets", 1, "center"),
    ("targets", 1, "center", 0),
    ("targets", 0, "radius"),
    ("schema_version",),
    ("extra",),
]


def valid_dict():
    import tomllib

    return tomllib.loads(VALID)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(PATHS), value=GARBAGE)
def test_garbage_in_any_world_field_raises_only_world_error(path, value):
    data = valid_dict()
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    try:
        world = World.from_dict(data, source="g.toml")
    except WorldError as e:
        assert str(e).startswith("g.toml: ") and "\n" not in str(e)
        pickle.loads(pickle.dumps(e))
        return
    # accepted: then it is a well-formed world within the bounds, and it checks cleanly
    # or with a WorldError
    for p in [world.start, *world.walls, world.exit, *(t.center for t in world.targets)]:
        assert np.all(np.isfinite(p)) and np.all(np.abs(p) <= MAX_COORDINATE)
    with contextlib.suppress(WorldError):
        world_module.check_world(world)


@settings(max_examples=200, deadline=None)
@given(
    text=st.text(
        alphabet=st.sampled_from(list("[]{}=.,\"'#\n 0123456789aeinftrux-+_")), max_size=80
    )
)
def test_random_text_as_a_world_file_raises_only_world_error(text):
    try:
        World.from_toml(VALID + text, source="t.toml")
    except WorldError as e:
        assert str(e).startswith("t.toml: ")


def test_finite_numbers_are_still_floats_exactly():
    world = World.from_toml(VALID.replace("start = [1, 1]", "start = [0.1, 9999.999999999998]"))
    assert world.start.tolist() == [0.1, 9999.999999999998]
    assert math.isfinite(world.start[1])


@pytest.mark.parametrize("where", ["top", "target"])
def test_an_unknown_key_with_a_newline_is_named_on_one_line(where):
    """(Found by the property test above: a target table {"\\n": None}.)"""
    data = valid_dict()
    (data if where == "top" else data["targets"][0])["\n"] = None
    with pytest.raises(WorldError) as e:
        World.from_dict(data, source="g.toml")
    assert "\n" not in str(e.value) and "'\\n': unknown key" in str(e.value)
