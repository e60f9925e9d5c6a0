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
