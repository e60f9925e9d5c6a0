"""Solid surfaces in 3D: the sphere held at r_s from every surface, sliding along."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from vsrc.core.params import Params
from vsrc.engine.flight3d import Flight3D
from vsrc.sim.contact3d import resolve3
from vsrc.sim.world3d import World3D, distance3, load_world3d

R_S = Params().robot_radius - 1e-3  # the rule's least centre distance r_s [m]


def _room() -> World3D:
    """A 4 × 4 m room, floor 0, ceiling 2.5 m, a 1 m box in the middle."""
    return World3D.from_dict({
        "schema_version": 2, "name": "room", "description": "a test room",
        "floor": 0.0, "ceiling": 2.5,
        "walls": [{"points": [[0, 0], [4, 0], [4, 4], [0, 4], [0, 0]]}],
        "boxes": [{"center": [2, 2, 0.5], "size": [1, 1, 1]}],
        "start": [0.5, 0.5, 1.0], "exit": [[4, 1, 0], [4, 2, 0], [4, 2, 2]],
        "targets": [{"center": [3.5, 3.5, 1.0], "radius": 0.3}],
    })  # fmt: skip


def test_the_floor_holds_the_centre_at_r_s_and_keeps_the_sliding_velocity():
    geo = _room().geometry
    p, v, touched = resolve3(geo, [1.0, 1.0, 0.1], [1.0, 0.5, -2.0], R_S)
    assert touched
    assert p.tolist() == [1.0, 1.0, R_S]
    assert v.tolist() == [1.0, 0.5, 0.0]


def test_a_ceiling_and_two_walls_meet_in_a_corner():
    geo = _room().geometry
    p, v, touched = resolve3(geo, [3.9, 3.95, 2.45], [2.0, 3.0, 1.0], R_S)
    assert touched
    np.testing.assert_allclose(p, [4 - R_S, 4 - R_S, 2.5 - R_S], atol=1e-12)
    np.testing.assert_allclose(v, [0.0, 0.0, 0.0], atol=1e-12)


def test_inside_a_box_it_goes_out_through_the_nearest_face():
    geo = _room().geometry
    p, _, touched = resolve3(geo, [2.0, 2.4, 0.5], [0.0, 0.0, 0.0], R_S)
    assert touched
    np.testing.assert_allclose(p, [2.0, 2.5 + R_S, 0.5], atol=1e-12)


def test_exactly_on_a_face_it_goes_out_along_the_face_normal():
    geo = _room().geometry
    p, v, touched = resolve3(geo, [2.0, 2.0, 1.0], [0.3, 0.0, -1.0], R_S)  # the box's top
    assert touched
    np.testing.assert_allclose(p, [2.0, 2.0, 1.0 + R_S], atol=1e-12)
    np.testing.assert_allclose(v, [0.3, 0.0, 0.0], atol=1e-12)


def test_clear_of_every_surface_nothing_changes():
    geo = _room().geometry
    p, v, touched = resolve3(geo, [1.0, 3.0, 1.2], [1.0, 2.0, 3.0], R_S)
    assert not touched and p.tolist() == [1.0, 3.0, 1.2] and v.tolist() == [1.0, 2.0, 3.0]


@settings(max_examples=200, deadline=None)
@given(
    st.tuples(*[st.floats(0.05, 3.95)] * 2, st.floats(0.05, 2.45)),
    st.tuples(*[st.floats(-5.0, 5.0)] * 3),
)
def test_after_the_rule_no_surface_is_closer_than_r_s(position, velocity):
    """From anywhere a flight can be (outside the solid box: a centre that starts clear
    cannot cross a surface in a tick), the rule leaves the centre at least r_s from
    every surface, and never speeds the robot up."""
    world = _room()
    assume(distance3(world, [position])[0] >= 0.0)
    p, v, _ = resolve3(world.geometry, position, velocity, R_S)
    assert distance3(world, [p])[0] >= R_S - 1e-9
    assert np.linalg.norm(v) <= np.linalg.norm(velocity) + 1e-12


def test_a_solid_flight_stops_at_the_ceiling_and_a_ghost_one_passes():
    """C with the stick full up under the 2.5 m ceiling of hallway-1-3d: solid surfaces
    hold it touching (contact time counted), ghost ones let it through."""
    world = load_world3d("hallway-1-3d")
    out = {}
    for walls in ("solid", "ghost"):
        flight = Flight3D(world, "C", walls=walls)
        for _ in range(200):
            flight.tick_world((0.0, 0.0, 1.0))
        out[walls] = flight
    solid, ghost = out["solid"], out["ghost"]
    assert abs(solid.position[2] - (2.5 - R_S)) < 1e-12
    assert solid.metrics().t_contact > 1.0
    assert ghost.position[2] > 2.5
    assert solid.metrics().least_clearance >= -1e-3 - 1e-9
