"""Analytic low/high pairs for the bake tests: a UV sphere with a mirrored UV layout and its
displaced, finely subdivided copy whose exact normals are known."""

from __future__ import annotations

import numpy as np

from bumpkit.mesh.meshgen import uv_sphere
from bumpkit.mesh.model import Primitive

AMPLITUDE = 0.06


def displacement(d):
    """f(d) and its gradient in R^3 at points d (k, 3)."""
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    f = AMPLITUDE * (np.sin(3 * x) * np.cos(2 * y) + 0.5 * np.sin(4 * z))
    g = AMPLITUDE * np.stack([3 * np.cos(3 * x) * np.cos(2 * y), -2 * np.sin(3 * x) * np.sin(2 * y),
                              2 * np.cos(4 * z)], axis=1)
    return f, g


def exact_normal(points):
    """Unit normal of the surface r(d) = (1 + f(d)) d at the points' directions (k, 3) float64.

    For a radial graph rho(d) d over the unit sphere the normal is parallel to
    d - grad_s(rho) / rho, grad_s the gradient on the sphere (grad minus its radial part).
    """
    d = np.asarray(points, np.float64)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    f, g = displacement(d)
    gs = g - (g * d).sum(1, keepdims=True) * d
    n = d - gs / (1.0 + f)[:, None]
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def mirrored_sphere(n_lat=12, n_lon=24, jitter=0.35, seed=1) -> Primitive:
    """A UV sphere whose two halves (y > 0 side and y < 0 side) are separate charts, the second
    mirrored in u (so its MikkTSpace w is -1): two chart seams and a mirror.

    The interior UVs are jittered by up to ``jitter`` of a cell, so the layout is skewed and
    uneven, as real unwraps are (there MikkTSpace and other tangent methods disagree).
    """
    pos, nrm, uv, tri = uv_sphere(n_lat, n_lon)
    uv = uv.astype(np.float64)
    rng = np.random.default_rng(seed)
    inner = (uv[:, 0] % 0.5 > 1e-6) & (uv[:, 1] > 1e-6) & (uv[:, 1] < 1 - 1e-6)
    inner &= np.abs(pos[:, 2]) < 0.9  # keep the pole fans tidy
    step = np.array([1.0 / n_lon, 1.0 / n_lat])
    uv[inner] += rng.uniform(-1, 1, (int(inner.sum()), 2)) * step * jitter
    half = uv[tri].mean(axis=1)[:, 0] >= 0.5  # per triangle: the second half
    n = len(pos)
    u, v = uv[:, 0].astype(np.float64), uv[:, 1]
    ua = 0.02 + 0.9 * u                    # u in [0, 0.5] -> [0.02, 0.47]
    ub = 0.98 - 0.9 * (u - 0.5)            # u in [0.5, 1] -> [0.98, 0.53], mirrored
    new_uv = np.concatenate([np.stack([ua, v], 1), np.stack([ub, v], 1)]).astype(np.float32)
    tri2 = np.where(half[:, None], tri + n, tri)
    used, inverse = np.unique(tri2, return_inverse=True)
    p2 = np.concatenate([pos, pos])[used]
    return Primitive(positions=p2, triangles=inverse.reshape(-1, 3).astype(np.int32),
                     normals=np.concatenate([nrm, nrm])[used], uvs=new_uv[used], name="low")


def subdivide_displace(prim: Primitive, level: int, displace=True, exact_normals=True) -> Primitive:
    """Each triangle split into level^2 (barycentric grid), projected onto the unit sphere and
    displaced by f; vertex normals are the exact ones. Shared edges get bit-identical points."""
    i, j = np.meshgrid(np.arange(level + 1), np.arange(level + 1), indexing="ij")
    keep = i + j <= level
    i, j = i[keep], j[keep]
    bary = np.stack([level - i - j, i, j], 1).astype(np.float64) / level
    index = -np.ones((level + 1, level + 1), np.int64)
    index[i, j] = np.arange(len(i))
    local = []
    for a in range(level):
        for b in range(level - a):
            local.append((index[a, b], index[a + 1, b], index[a, b + 1]))
            if a + b + 1 < level:
                local.append((index[a + 1, b], index[a + 1, b + 1], index[a, b + 1]))
    local = np.array(local)
    corners = prim.positions.astype(np.float64)[prim.triangles]  # (m, 3, 3)
    pts = np.einsum("gk,mkc->mgc", bary, corners).reshape(-1, 3)
    d = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    f, _ = displacement(d) if displace else (np.zeros(len(d)), None)
    p = d * (1.0 + f)[:, None]
    tris = (np.arange(len(prim.triangles))[:, None, None] * len(bary) + local[None]).reshape(-1, 3)
    normals = exact_normal(p) if exact_normals else None
    return Primitive(positions=p.astype(np.float32), triangles=tris.astype(np.int32),
                     normals=None if normals is None else normals.astype(np.float32), name="high")
