"""Solid surfaces in 3D: the contact rule of :mod:`vsrc.sim.contact` for a sphere among a
3D world's walls, boxes, floor and ceiling (docs/worlds3d.md, "Solid surfaces").

After each vehicle step, :func:`resolve3` moves the sphere's centre out of every surface
it has come closer to than ``r_s = R − 1 mm`` and takes away the velocity's component
into that surface (the robot stops against it and slides along it, as the 2D rule
does). Per pass it takes the deepest offending primitive — the surface point ``q``
closest to the centre ``p`` at distance ``d < r_s`` — and sets ``p ← q + n·r_s`` with
``n`` the unit vector from ``q`` to ``p`` (from ``p`` to ``q`` when ``p`` is inside a
solid box), then ``v ← v − min(0, v·n)·n``; the floor pushes up and the ceiling down.
Passes repeat until nothing is closer than ``r_s`` (a corner of three faces takes
three), at most :data:`MAX_PASSES`.

Why a projection and not the 2D rule's sweep: a command is at most ``S_c·√3`` = 8.7 m/s
(a full stick on three axes), 8.7 cm a tick, under half of ``r_s`` (0.199 m for the
default R), so a centre that starts clear cannot pass through a surface within one
tick; the projection then ends where a sweep into one face would, and slides along it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vsrc.sim._raycast import COS, FLAT, HX, HY, HZ, SIN, _to_local, closest_point

__all__ = ["MAX_PASSES", "resolve3"]

MAX_PASSES = 8
"""Passes of :func:`resolve3` over the surfaces in one tick (three faces meet in a corner)."""


@njit(cache=True)
def _face_normal(prims, j, x, y, z):
    """The outward normal of primitive ``j``'s face through a point on its surface: the
    local axis on which the point lies furthest out relative to the half-size (a flat
    wall's own normal: its half-thickness is 0), signed as the point's side."""
    lx, ly, lz = _to_local(prims, j, x, y, z)
    best = -1.0
    axis = 0
    for k, (v, h) in enumerate(((lx, prims[j, HX]), (ly, prims[j, HY]), (lz, prims[j, HZ]))):
        r = math.inf if h <= 0.0 else abs(v) / h
        if r > best:
            best = r
            axis = k
    sign = -1.0 if (lx, ly, lz)[axis] < 0.0 else 1.0
    c = prims[j, COS]
    s = prims[j, SIN]
    if axis == 0:
        return sign * c, sign * s, 0.0
    if axis == 1:
        return -sign * s, sign * c, 0.0
    return 0.0, 0.0, sign


@njit(cache=True)
def _resolve(prims, floor, ceiling, p, v, r_s):
    touched = False
    for _ in range(MAX_PASSES):
        worst = r_s
        nx = 0.0
        ny = 0.0
        nz = 0.0
        qx = 0.0
        qy = 0.0
        qz = 0.0
        for j in range(prims.shape[0]):
            if prims[j, FLAT] == 2.0:  # the floor and the ceiling: below
                continue
            x, y, z, d = closest_point(prims, j, p[0], p[1], p[2])
            if d < worst:
                dx = p[0] - x
                dy = p[1] - y
                dz = p[2] - z
                n = math.sqrt(dx * dx + dy * dy + dz * dz)
                worst = d
                if n <= 1e-12:  # on the surface itself: out along the face's normal
                    nx, ny, nz = _face_normal(prims, j, p[0], p[1], p[2])
                else:
                    s = 1.0 if d >= 0.0 else -1.0  # inside a box: out through q
                    nx = s * dx / n
                    ny = s * dy / n
                    nz = s * dz / n
                qx = x
                qy = y
                qz = z
        if not math.isnan(floor) and p[2] - floor < worst:
            worst = p[2] - floor
            nx, ny, nz = 0.0, 0.0, 1.0
            qx, qy, qz = p[0], p[1], floor
        if not math.isnan(ceiling) and ceiling - p[2] < worst:
            worst = ceiling - p[2]
            nx, ny, nz = 0.0, 0.0, -1.0
            qx, qy, qz = p[0], p[1], ceiling
        if worst >= r_s:
            break
        touched = True
        p[0] = qx + nx * r_s
        p[1] = qy + ny * r_s
        p[2] = qz + nz * r_s
        vn = v[0] * nx + v[1] * ny + v[2] * nz
        if vn < 0.0:
            v[0] -= vn * nx
            v[1] -= vn * ny
            v[2] -= vn * nz
    return touched


def resolve3(geometry, position, velocity, r_s: float) -> tuple[np.ndarray, np.ndarray, bool]:
    """Where a step that ended at ``position`` with ``velocity`` ends among solid
    surfaces (module notes): ``(position, velocity, touched)``, new arrays.

    Parameters
    ----------
    geometry : Geometry3D
        The world's surfaces (:attr:`World3D.geometry`).
    position, velocity : array_like, shape (3,)
    r_s : float
        The least distance of the centre to a surface [m] (``R − 1 mm``).
    """
    p = np.array(position, dtype=np.float64)
    v = np.array(velocity, dtype=np.float64)
    floor = math.nan if geometry.floor is None else float(geometry.floor)
    ceiling = math.nan if geometry.ceiling is None else float(geometry.ceiling)
    touched = _resolve(geometry.prims, floor, ceiling, p, v, float(r_s))
    return p, v, bool(touched)
