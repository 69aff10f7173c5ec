"""Mean curvature per vertex of a triangle mesh: the cotangent Laplacian.

The Laplace-Beltrami operator applied to the position is -2 H n (H the mean curvature,
n the unit normal); its discrete form at vertex i (Meyer, Desbrun, Schroeder & Barr 2003,
"Discrete Differential-Geometry Operators for Triangulated 2-Manifolds", eq. 8, with the
barycentric area in place of the mixed Voronoi area) is

    (1 / (2 A_i)) sum_j (cot alpha_ij + cot beta_ij) (p_j - p_i),

A_i a third of the area of the triangles around i. So H_i = -(that . n_i) / 2: 1 / R on a
sphere of radius R with outward normals, positive where the surface is convex, negative
where concave, 0 on a plane. Vertices at bitwise-equal positions are one vertex (UV and
normal seams do not cut the surface); a vertex on an open border gets 0.
"""

from __future__ import annotations

import numpy as np


def vertex_mean_curvature(positions: np.ndarray, triangles: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(n,) float32 signed mean curvature (1 / length; convex > 0 about ``normals``) at each vertex.

    Parameters
    ----------
    positions : (n, 3) float
    triangles : (m, 3) int
    normals : (n, 3) float unit, the side that counts as outside
    """
    p32 = np.ascontiguousarray(positions, np.float32)
    n_vertices = p32.shape[0]
    if n_vertices == 0:
        return np.zeros(0, np.float32)
    _, weld = np.unique(p32.view(np.dtype((np.void, 12))).reshape(-1), return_inverse=True)
    weld = weld.reshape(-1)
    k = int(weld.max()) + 1
    p = np.zeros((k, 3))
    p[weld] = p32.astype(np.float64)
    tri = weld[np.asarray(triangles, np.int64)]
    tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])]
    corners = p[tri]  # (m, 3, 3)
    twice = np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    lap = np.zeros((k, 3))
    for a in range(3):  # the corner a's cotangent weighs the opposite edge b-c, for b and for c
        b, c = (a + 1) % 3, (a + 2) % 3
        u, v = corners[:, b] - corners[:, a], corners[:, c] - corners[:, a]
        cot = (u * v).sum(1) / np.maximum(twice, 1e-300)
        for j in range(3):
            edge = cot * (corners[:, c, j] - corners[:, b, j])
            lap[:, j] += np.bincount(tri[:, b], edge, k) - np.bincount(tri[:, c], edge, k)
    area = np.bincount(tri.reshape(-1), np.repeat(twice / 6.0, 3), k)
    # open borders: an edge used by one triangle
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    keys, counts = np.unique(edges[:, 0] * k + edges[:, 1], return_counts=True)  # one int64 per edge
    single = keys[counts == 1]
    border = np.zeros(k, bool)
    border[single // k] = True
    border[single % k] = True
    given = np.asarray(normals, np.float64)
    nrm = np.stack([np.bincount(weld, given[:, j], k) for j in range(3)], axis=1)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    h = -0.5 * (lap * nrm).sum(1) / np.maximum(2.0 * area, 1e-300)
    h[border | (area <= 0)] = 0.0
    return h[weld].astype(np.float32)
