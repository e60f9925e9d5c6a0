"""The guarantee in 3D, attacked: R1–R3 fly the paper's point mass (|ΔV| ≤ a_max·dt in
space) at full stick into a ceiling, a floor, a beam, a window's frame and the corner
of three faces; no program brings the sphere closer than R − 1 mm to an obstacle
point. C, flown the same way, hits (so the test can fail)."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc import Params, command

DT = 0.01
H = 0.04  # sampling of the surfaces [m]


def _plane(origin, u, v, nu, nv):
    o, u, v = (np.asarray(a, float) for a in (origin, u, v))
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    return (o + i[..., None] * H * u + j[..., None] * H * v).reshape(-1, 3)


def _scenes():
    """Point clouds around a robot starting at (0, 0, 1)."""
    ceiling = _plane((-2, -2, 2.2), (1, 0, 0), (0, 1, 0), 101, 101)
    floor = _plane((-2, -2, 0.0), (1, 0, 0), (0, 1, 0), 101, 101)
    beam = np.array([(1.5, y, 1.0 + dz) for y in np.arange(-2, 2, H) for dz in (-0.02, 0.02)])
    wall = _plane((1.5, -2, 0), (0, 1, 0), (0, 0, 1), 101, 63)
    window = wall[~((np.abs(wall[:, 1]) < 0.35) & (np.abs(wall[:, 2] - 1.0) < 0.35))]
    corner = np.concatenate([
        _plane((1.2, -1, 0), (0, 1, 0), (0, 0, 1), 56, 56),      # x = 1.2
        _plane((-1, 1.2, 0), (1, 0, 0), (0, 0, 1), 56, 56),      # y = 1.2
        _plane((-1, -1, 2.0), (1, 0, 0), (0, 1, 0), 56, 56),     # z = 2.0
    ])  # fmt: skip
    return {"ceiling": ceiling, "floor": floor, "beam": beam, "window": window,
            "corner": corner}  # fmt: skip


SCENES = _scenes()
STICKS = [s for s in itertools.product((-1.0, 0.0, 1.0), repeat=3) if any(s)]
"""Full stick in the 26 directions of a cube: up, down, into each face, the edges, the
diagonal into a corner."""


def fly(method, points, stick, seconds=2.5, params=None):
    """The least clearance [m] of a point mass flown at a constant stick."""
    return fly_program(method, points, [(seconds, stick)], params)


@pytest.mark.parametrize("scene", sorted(SCENES))
@pytest.mark.parametrize("method", ["R1", "R2", "R3"])
def test_r1_r3_keep_the_sphere_off_every_3d_obstacle(method, scene):
    pts = SCENES[scene]
    least = {s: fly(method, pts, s) for s in STICKS}
    hits = {s: round(v, 4) for s, v in least.items() if v < -1e-3}
    assert not hits, f"{method} in the {scene}: {hits}"


@pytest.mark.parametrize("scene", sorted(SCENES))
def test_c_flown_the_same_way_hits(scene):
    pts = SCENES[scene]
    assert min(fly("C", pts, s) for s in STICKS) < -1e-3


def fly_program(method, points, program, params=None):
    """The least clearance [m] under a stick program: a list of (seconds, stick)."""
    params = params or Params()
    p = np.array([0.0, 0.0, 1.0])
    v = np.zeros(3)
    least = np.inf
    for seconds, stick in program:
        for _ in range(int(round(seconds / DT))):
            vd = command(method, stick, p, v, points, params)
            dv = vd - v
            n = np.linalg.norm(dv)
            if n > params.a_max * DT:
                dv *= params.a_max * DT / n
            v = v + dv
            p = p + v * DT
            d = float(np.min(np.linalg.norm(points - p, axis=1))) - params.robot_radius
            least = min(least, d)
    return least


def _dives(seed):
    """Fly level at full stick for 0.6 s, then turn up, down or into a corner; and
    three random programs (a new stick every 0.3 s)."""
    level = ((1, 0, 0), (0, 1, 0), (1, 1, 0), (-1, 0, 0))
    turns = ((0, 0, 1), (0, 0, -1), (1, 0, 1), (1, 1, 1), (0, 1, 1), (1, 0, -1))
    out = [[(0.6, a), (1.5, b)] for a in level for b in turns]
    rng = np.random.default_rng(seed)
    for _ in range(3):
        out.append([(0.3, tuple(rng.uniform(-1, 1, 3))) for _ in range(8)])
    return out


@pytest.mark.parametrize(
    "scene", [pytest.param(s, marks=[] if s == "corner" else [pytest.mark.slow])
              for s in sorted(SCENES)],
)  # fmt: skip
@pytest.mark.parametrize("method", ["R1", "R2", "R3"])
def test_turns_and_random_programs_do_not_reach_an_obstacle_either(method, scene):
    pts = SCENES[scene]
    least = [fly_program(method, pts, prog) for prog in _dives(sorted(SCENES).index(scene))]
    hits = [(i, round(v, 4)) for i, v in enumerate(least) if v < -1e-3]
    assert not hits, f"{method} in the {scene}: {hits}"


@settings(max_examples=25, deadline=None)
@given(
    boxes=st.lists(st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(-0.5, 2.5),
                             st.floats(0.05, 0.6)), min_size=1, max_size=4),
    program=st.lists(st.tuples(st.sampled_from([0.2, 0.4, 0.8]),
                               st.tuples(*(st.floats(-1, 1),) * 3)), min_size=1, max_size=4),
    method=st.sampled_from(["R1", "R2", "R3"]),
)  # fmt: skip
def test_random_boxes_and_sticks(boxes, program, method):
    """Cubes (the surface sampled at 4 cm) anywhere around the start, any stick
    program: the sphere never reaches a point. Cubes that already hold the start are
    moved aside."""
    clouds = []
    for cx, cy, cz, half in boxes:
        centre = np.array([cx, cy, cz])
        if np.max(np.abs(centre - (0, 0, 1))) < half + 0.25:
            centre = centre + (0, 0, half + 0.5 + 2.0)  # clear of the start
        g = np.arange(-half, half + 1e-9, H)
        a, b = np.meshgrid(g, g, indexing="ij")
        a, b = a.ravel(), b.ravel()
        for axis in range(3):
            for side in (-half, half):
                face = np.insert(np.column_stack([a, b]), axis, side, axis=1)
                clouds.append(face + centre)
    pts = np.concatenate(clouds)
    assert fly_program(method, pts, program) >= -1e-3
