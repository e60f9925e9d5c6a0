"""Shared fixtures for the adapter tests: small worlds written to tmp files."""

from __future__ import annotations

import pytest

BOX = """\
schema_version = 1
name = "box"
description = "a 5 m x 3 m box; the wall ahead of the start is at x = 5 m"
start = [1.0, 1.5]
walls = [[[0, 0], [5, 0], [5, 3], [0, 3], [0, 0]]]
exit = [[5, 0], [5, 3]]
[[targets]]
center = [4.0, 1.5]
"""


@pytest.fixture
def box_world(tmp_path):
    """A 5 m x 3 m box, start (1, 1.5): a wall 4 m ahead along +x (north)."""
    path = tmp_path / "box.toml"
    path.write_text(BOX)
    return path


ROOM3D = """\
schema_version = 2
name = "room3d"
description = "a 4 m x 3 m room, 2.5 m high; start (1, 1.5, 1)"
start = [1.0, 1.5, 1.0]
floor = 0.0
ceiling = 2.5
exit = [[4.0, 0.0, 0.0], [4.0, 3.0, 0.0], [4.0, 3.0, 2.5]]

[[walls]]
points = [[0, 0], [4, 0], [4, 3], [0, 3], [0, 0]]

[[targets]]
center = [3.0, 1.5, 1.0]
"""


@pytest.fixture
def room3d(tmp_path):
    """A 4 m x 3 m x 2.5 m room (schema 2), start (1, 1.5, 1): the wall x = 4 is 3 m
    ahead along +x (north), the ceiling 1.5 m above."""
    path = tmp_path / "room3d.toml"
    path.write_text(ROOM3D)
    return path
