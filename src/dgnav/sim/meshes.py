"""Low-polygon visual meshes for curved parts.

pybullet's TinyRenderer spends its time per triangle, for every triangle of the scene in
every view (there is no culling), and its built-in cylinders and spheres are finely
tessellated. Visual cylinders are therefore octagonal prisms and spheres icosahedra; the
collision shapes stay exact.
"""

from __future__ import annotations

import math

import numpy as np


def prism(radius: float, half_height: float, sides: int = 8):
    """Vertices, triangle indices and normals of a ``sides``-gon prism about the z axis."""
    angles = 2 * math.pi * (np.arange(sides) + 0.5) / sides
    ring = np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)
    verts, norms, idx = [], [], []
    for k in range(sides):  # side quads, flat normals
        a, b = ring[k], ring[(k + 1) % sides]
        mid = (a + b) / np.linalg.norm(a + b)
        n = (mid[0], mid[1], 0.0)
        base = len(verts)
        verts += [(a[0], a[1], -half_height), (b[0], b[1], -half_height),
                  (b[0], b[1], half_height), (a[0], a[1], half_height)]
        norms += [n] * 4
        idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    for z, sign in ((half_height, 1.0), (-half_height, -1.0)):  # caps as fans
        base = len(verts)
        verts += [(x, y, z) for x, y in ring]
        norms += [(0.0, 0.0, sign)] * sides
        for k in range(1, sides - 1):
            tri = [base, base + k, base + k + 1]
            idx += tri if sign > 0 else tri[::-1]
    return [list(map(float, v)) for v in verts], idx, [list(map(float, n)) for n in norms]


def icosahedron(radius: float):
    """Vertices, triangle indices and (smooth) normals of an icosahedron."""
    t = (1 + math.sqrt(5)) / 2
    v = np.array([(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
                  (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)], float)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
             (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
             (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    return (v * radius).tolist(), [i for f in faces for i in f], v.tolist()
