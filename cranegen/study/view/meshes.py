"""Triangle meshes of a drawing's solids, in the body's frame (m).

A box has its 8 corners and 12 triangles; a cylinder ``2·n`` rim vertices
(``n`` = :data:`CYLINDER_SIDES`) and its side and end triangles; a sphere a
latitude–longitude grid.  Few vertices on purpose: an animation stores every
vertex of every body for every frame.  A point mass has no mesh (it is drawn
as a marker).
"""

from __future__ import annotations

import numpy as np

CYLINDER_SIDES = 10
SPHERE_RINGS, SPHERE_SEGMENTS = 7, 12


def _box(size) -> tuple[np.ndarray, np.ndarray]:
    hx, hy, hz = (float(s) / 2.0 for s in size)
    v = np.array([[sx * hx, sy * hy, sz * hz] for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)])
    # corner k = x + 2 y + 4 z (bits); each face listed clockwise seen from outside, so its triangles reverse it
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tri = [t for a, b, c, d in faces for t in ((a, c, b), (a, d, c))]  # outward: counter-clockwise seen from outside
    return v, np.array(tri)


def _cylinder(radius: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    n = CYLINDER_SIDES
    angle = 2 * np.pi * np.arange(n) / n
    ring = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    v = np.vstack([np.column_stack([ring, np.full(n, -length / 2)]), np.column_stack([ring, np.full(n, length / 2)])])
    tri = []
    for k in range(n):
        a, b = k, (k + 1) % n
        tri += [(a, b, n + b), (a, n + b, n + a)]  # side
    for k in range(1, n - 1):  # ends as fans
        tri += [(0, k + 1, k), (n, n + k, n + k + 1)]
    return v, np.array(tri)


def _sphere(radius: float) -> tuple[np.ndarray, np.ndarray]:
    rings, seg = SPHERE_RINGS, SPHERE_SEGMENTS
    polar = np.pi * np.arange(1, rings + 1) / (rings + 1)
    azimuth = 2 * np.pi * np.arange(seg) / seg
    grid = [[radius * np.sin(p) * np.cos(a), radius * np.sin(p) * np.sin(a), radius * np.cos(p)]
            for p in polar for a in azimuth]
    v = np.array([[0, 0, radius], *grid, [0, 0, -radius]])
    top, bottom = 0, len(v) - 1

    def at(r, s):
        return 1 + r * seg + s % seg

    tri = [(top, at(0, s), at(0, s + 1)) for s in range(seg)]
    for r in range(rings - 1):
        for s in range(seg):
            tri += [(at(r, s), at(r + 1, s), at(r + 1, s + 1)), (at(r, s), at(r + 1, s + 1), at(r, s + 1))]
    tri += [(bottom, at(rings - 1, s + 1), at(rings - 1, s)) for s in range(seg)]
    return v, np.array(tri)


def solid_mesh(shape: dict) -> tuple[np.ndarray, np.ndarray] | None:
    """``(vertices (V, 3) in the body frame, triangles (K, 3))`` of a drawn solid; None for a point mass."""
    if shape["kind"] == "box":
        v, tri = _box(shape["size"])
    elif shape["kind"] == "cylinder":
        v, tri = _cylinder(shape["radius"], shape["length"])
    elif shape["kind"] == "sphere":
        v, tri = _sphere(shape["radius"])
    else:
        return None
    frame = np.asarray(shape["frame"], dtype=float)
    return v @ frame[:3, :3].T + frame[:3, 3], tri
