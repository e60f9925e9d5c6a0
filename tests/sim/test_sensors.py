"""The perfect-map sensor (docs/method.md §7): every wall sampled at <= 1 cm, endpoints included."""

import math

import numpy as np
import pytest

from vsrc.sim import Target, World, distance_to_segments, load_world, sample_walls, segments
from vsrc.sim.sensors import DEFAULT_SPACING, MAX_SAMPLES

BUILTINS = ("hallway-1", "hallway-2", "hallway-3", "hallway-4")


def world_with(walls):
    return World("w", "", [0, 0], walls, [[0, 1], [1, 1]], [Target([5, 5])])


def test_a_short_wall_is_cut_into_the_fewest_equal_pieces():
    # 2.5 cm at <= 1 cm spacing needs ceil(2.5) = 3 gaps of 2.5/3 cm: 4 points (hand calculation)
    q = sample_walls(world_with([[[0, 0], [0.025, 0]]]), spacing=0.01)
    np.testing.assert_allclose(q[:, 0], [0.0, 0.025 / 3, 0.05 / 3, 0.025], atol=1e-15)
    assert q[:, 1].tolist() == [0.0] * 4


def test_a_closed_square_has_no_duplicate_corner():
    # 4 sides of 1 m at 0.1 m: 10 gaps each, 40 distinct points (the closing vertex once)
    square = [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]
    q = sample_walls(world_with([square]), spacing=0.1)
    assert q.shape == (40, 2)
    assert [0.0, 0.0] in q.tolist() and [1.0, 1.0] in q.tolist()


def test_a_wall_ending_on_another_walls_vertex_adds_no_duplicate():
    q = sample_walls(world_with([[[0, 0], [1, 0]], [[1, 0], [1, 1]]]), spacing=0.5)
    assert q.tolist() == [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]]


def test_a_world_without_walls_senses_nothing():
    assert sample_walls(world_with([])).shape == (0, 2)


@pytest.mark.parametrize("spacing", [0.0, -0.01, math.inf, math.nan, "1cm", True])
def test_spacing_must_be_a_positive_finite_number(spacing):
    with pytest.raises(ValueError, match="spacing"):
        sample_walls(world_with([[[0, 0], [1, 0]]]), spacing=spacing)


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_walls_are_sampled_at_most_one_centimetre_apart_with_every_endpoint(name):
    world = load_world(name)
    q = sample_walls(world)  # the default: 1 cm (docs/method.md §7)
    assert len(np.unique(q, axis=0)) == len(q)  # no duplicates
    present = {tuple(p) for p in q.tolist()}
    for wall in world.walls:
        for vertex in wall.tolist():
            assert tuple(vertex) in present
    for ax, ay, bx, by in segments(world):
        a, b = np.array([ax, ay]), np.array([bx, by])
        d = (b - a) / np.linalg.norm(b - a)
        on = q[distance_to_segments(q, [[ax, ay, bx, by]]) < 1e-9]
        s = np.sort((on - a) @ d)
        assert s[0] == pytest.approx(0.0, abs=1e-12)
        assert s[-1] == pytest.approx(np.linalg.norm(b - a), abs=1e-12)
        assert np.diff(s).max() <= 0.01 + 1e-12


@pytest.mark.parametrize("name", BUILTINS)
def test_every_wall_point_is_within_half_a_spacing_of_a_sample(name):
    from scipy.spatial import cKDTree

    world = load_world(name)
    q = sample_walls(world, spacing=0.01)
    segs = segments(world)
    rng = np.random.default_rng(5)
    pick = segs[rng.integers(0, len(segs), 5000)]
    t = rng.uniform(0, 1, size=(5000, 1))
    on_walls = pick[:, :2] + t * (pick[:, 2:] - pick[:, :2])
    gap, _ = cKDTree(q).query(on_walls)
    assert gap.max() <= 0.005 + 1e-12


# --- the stated bound: never allocate beyond MAX_SAMPLES ---------------------------------


class _FakeWorld:
    """A world-like object that skips World's validation (any walls at all)."""

    def __init__(self, walls):
        self.walls = tuple(np.asarray(w, dtype=float) for w in walls)


def test_a_wall_a_billion_metres_long_is_refused_naming_length_spacing_and_count():
    """The tester's case: 10⁹ m at 1 cm made sample_walls try to allocate 745 GiB."""
    with pytest.raises(ValueError) as info:
        sample_walls(_FakeWorld([[[0, 0], [1e9, 0]]]), spacing=0.01)
    message = str(info.value)
    assert "total length 1e+09 m" in message
    assert "every 0.01 m" in message
    assert "1e+11 points" in message
    assert f"more than the {MAX_SAMPLES}" in message


@pytest.mark.parametrize(
    "walls",
    [
        [[[0, 0], [1e308, 0]], [[-1e308, 0], [0, 0]]],  # lengths overflow to inf
        [[[0, 0], [15_000, 0]], [[0, 1], [15_000, 1]]],  # 3·10⁶ gaps + 2 ends: just over
    ],
    ids=["overflowing", "just over"],
)
def test_overflowing_or_too_long_walls_are_refused_before_sampling(walls):
    with pytest.raises(ValueError, match="points, more than the 3000000"):
        sample_walls(_FakeWorld(walls))


def test_non_finite_walls_of_an_unchecked_world_are_refused():
    with pytest.raises(ValueError, match=r"walls\[1\] has a vertex that is not finite"):
        sample_walls(_FakeWorld([[[0, 0], [1, 0]], [[0, 0], [np.nan, 1]]]))


def test_a_tiny_spacing_on_a_built_in_world_is_refused_not_attempted():
    with pytest.raises(ValueError, match=r"total length 114 m every 1e-09 m would make 1.14e\+11"):
        sample_walls(load_world("hallway-1"), spacing=1e-9)


def test_every_world_that_loads_fits_the_bound_at_one_centimetre():
    """20 km of wall at 1 cm is 2·10⁶ gaps; each of ≤ 10⁵ vertices adds at most one point."""
    from vsrc.sim.world import MAX_WALL_LENGTH, MAX_WALL_POINTS

    assert MAX_WALL_LENGTH / DEFAULT_SPACING + 2 * MAX_WALL_POINTS <= MAX_SAMPLES


def test_the_bound_is_exact_a_count_at_it_passes_one_over_fails(monkeypatch):
    square = [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]  # 4 × 10 gaps + 1 closing point = 41
    monkeypatch.setattr("vsrc.sim.sensors.MAX_SAMPLES", 41)
    assert sample_walls(world_with([square]), spacing=0.1).shape == (40, 2)
    monkeypatch.setattr("vsrc.sim.sensors.MAX_SAMPLES", 40)
    with pytest.raises(ValueError, match="would make 41 points"):
        sample_walls(world_with([square]), spacing=0.1)
