"""The perfect-map sensor (SPEC §7): every wall sampled at <= 1 cm, endpoints included."""

import math

import numpy as np
import pytest

from vsrc.sim import Target, World, distance_to_segments, load_world, sample_walls, segments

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
    q = sample_walls(world)  # the default: 1 cm (SPEC §7)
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
