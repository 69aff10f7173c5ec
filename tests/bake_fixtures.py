"""Analytic low/high pairs for the bake tests: a UV sphere with a mirrored UV layout and its
displaced, finely subdivided copy whose exact normals are known."""

from __future__ import annotations

import numpy as np

from bumpkit.mesh.meshgen import uv_sphere
from bumpkit.mesh.model import Primitive

AMPLITUDE = 0.06


def displacement(d, amplitude=None):
    """f(d) and its gradient in R^3 at points d (k, 3)."""
    a = AMPLITUDE if amplitude is None else amplitude
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    f = a * (np.sin(3 * x) * np.cos(2 * y) + 0.5 * np.sin(4 * z))
    g = a * np.stack([3 * np.cos(3 * x) * np.cos(2 * y), -2 * np.sin(3 * x) * np.sin(2 * y),
                      2 * np.cos(4 * z)], axis=1)
    return f, g


def exact_normal(points, amplitude=None):
    """Unit normal of the surface r(d) = (1 + f(d)) d at the points' directions (k, 3) float64.

    For a radial graph rho(d) d over the unit sphere the normal is parallel to
    d - grad_s(rho) / rho, grad_s the gradient on the sphere (grad minus its radial part).
    """
    d = np.asarray(points, np.float64)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    f, g = displacement(d, amplitude)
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


def barycentric_grid(level: int):
    """A triangle split into level^2: (g, 3) barycentric points and (level^2, 3) local triangles."""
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
    return bary, local


def subdivide_displace(prim: Primitive, level: int, amplitude=None) -> Primitive:
    """Each triangle split into level^2 (barycentric grid), projected onto the unit sphere and
    displaced by f; vertex normals are the exact ones. Shared edges get bit-identical points."""
    bary, local = barycentric_grid(level)
    corners = prim.positions.astype(np.float64)[prim.triangles]  # (m, 3, 3)
    pts = np.einsum("gk,mkc->mgc", bary, corners).reshape(-1, 3)
    d = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    f, _ = displacement(d, amplitude)
    p = d * (1.0 + f)[:, None]
    tris = (np.arange(len(prim.triangles))[:, None, None] * len(bary) + local[None]).reshape(-1, 3)
    return Primitive(positions=p.astype(np.float32), triangles=tris.astype(np.int32),
                     normals=exact_normal(p, amplitude).astype(np.float32), name="high")


def spot_pair(level=3, amplitude=0.006, frequency=25.0):
    """The fixture cow (low) and a copy of it subdivided level^2 times per triangle and displaced
    along its interpolated normals by a*sin(kx)sin(ky)sin(kz) (high, normals from its geometry)."""
    from pathlib import Path

    from bumpkit.io.meshio import load_mesh
    from bumpkit.mesh.geometry import vertex_normals

    path = Path(__file__).resolve().parent.parent / "fixtures" / "meshes" / "spot_triangulated.obj"
    low = load_mesh(path).primitives[0]
    normals = vertex_normals(low.positions, low.triangles)
    low = Primitive(positions=low.positions, triangles=low.triangles, normals=normals, uvs=low.uvs, name="spot")
    bary, local = barycentric_grid(level)
    p = np.einsum("gk,mkc->mgc", bary, low.positions.astype(np.float64)[low.triangles]).reshape(-1, 3)
    n = np.einsum("gk,mkc->mgc", bary, normals.astype(np.float64)[low.triangles]).reshape(-1, 3)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    k = frequency
    f = amplitude * np.sin(k * p[:, 0]) * np.sin(k * p[:, 1]) * np.sin(k * p[:, 2])
    q = (p + f[:, None] * n).astype(np.float32)
    tris = (np.arange(len(low.triangles))[:, None, None] * len(bary) + local[None]).reshape(-1, 3).astype(np.int32)
    high = Primitive(positions=q, triangles=tris, normals=vertex_normals(q, tris), name="spot-high")
    return low, high


def noisy_spot_pair(amplitude=0.003, frequency=80.0, octaves=3, seed=3):
    """Spot (low) and a copy subdivided twice at edge midpoints (16 triangles each) and displaced
    along its interpolated normals by fine noise (octaves of random plane waves, wavelengths
    0.08 down to 0.02 of a ~1.5-unit cow): the kind of bake (Keenan Crane's bob or blub from a
    noise-displaced copy) whose relief has detail a map holds only down to its texel and whose
    parallax at 60 degrees is a good part of its wavelength. A function of position, so the
    displaced surface stays closed."""
    low, _ = spot_pair(level=1)
    rng = np.random.default_rng(seed)
    waves = [(frequency * 2 ** o, 0.6 ** o, rng.normal(size=3), rng.uniform(0, 2 * np.pi))
             for o in range(octaves) for _ in range(8)]
    bary, local = barycentric_grid(4)
    p = np.einsum("gk,mkc->mgc", bary, low.positions.astype(np.float64)[low.triangles]).reshape(-1, 3)
    n = np.einsum("gk,mkc->mgc", bary, low.normals.astype(np.float64)[low.triangles]).reshape(-1, 3)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    f = sum(w * np.sin(k * p @ (d / np.linalg.norm(d)) + phase) for k, w, d, phase in waves)
    q = (p + (amplitude / np.sqrt(8)) * f[:, None] * n).astype(np.float32)
    from bumpkit.mesh.geometry import vertex_normals

    tris = (np.arange(len(low.triangles))[:, None, None] * len(bary) + local[None]).reshape(-1, 3).astype(np.int32)
    return low, Primitive(positions=q, triangles=tris, normals=vertex_normals(q, tris), name="spot-noisy")


def _cube_faces():
    """(normal axis, sign, u axis, v axis) per face and its cell in a cross layout (col, row)."""
    return [((2, +1), (0, +1), (1, +1), (1, 1)),   # +z front
            ((0, +1), (2, -1), (1, +1), (2, 1)),   # +x right
            ((2, -1), (0, -1), (1, +1), (3, 1)),   # -z back
            ((0, -1), (2, +1), (1, +1), (0, 1)),   # -x left
            ((1, +1), (0, +1), (2, -1), (1, 2)),   # +y top
            ((1, -1), (0, +1), (2, +1), (1, 0))]   # -y bottom


def cross_cube() -> Primitive:
    """A 12-triangle cube with smoothed (averaged) normals and a cross UV layout: the faces of
    the cross share their vertices along its inner edges, the rest are chart seams. The corners
    join faces split into differently many triangles, so per-vertex tangent methods that weight
    triangles differently (MikkTSpace by angle, the course's formula by triangle) disagree."""
    from bumpkit.mesh.geometry import vertex_normals

    keys, pos, uv, tris = {}, [], [], []
    cell = 0.24
    for (na, ns), (ua, us), (va, vs), (col, row) in _cube_faces():
        ids = []
        for a, b in ((0, 0), (1, 0), (1, 1), (0, 1)):
            p = np.zeros(3)
            p[na] = ns
            p[ua] = us * (2 * a - 1)
            p[va] = vs * (2 * b - 1)
            t = (0.02 + cell * (col + a), 0.14 + cell * (row + b))
            key = (tuple(p), t)
            if key not in keys:
                keys[key] = len(pos)
                pos.append(p)
                uv.append(t)
            ids.append(keys[key])
        tris += [(ids[0], ids[1], ids[2]), (ids[0], ids[2], ids[3])]
    pos = np.array(pos, np.float32)
    tri = np.array(tris, np.int32)
    return Primitive(positions=pos, triangles=tri, normals=vertex_normals(pos, tri), uvs=np.array(uv, np.float32),
                     name="cube")


def _cube_grid(g):
    """Each cube face a grid over the coordinates ``g`` (in [-1, 1]): (k, 3) float64 points on the
    unit cube, (k, 3) their face's normal, (t, 3) triangles counter-clockwise seen from outside."""
    level = len(g) - 1
    a, b = np.meshgrid(g, g, indexing="ij")
    pos, nrm, tris = [], [], []
    for (na, ns), (ua, us), (va, vs), _ in _cube_faces():
        p = np.zeros((level + 1, level + 1, 3))
        p[..., na] = ns
        p[..., ua] = us * a
        p[..., va] = vs * b
        n = np.zeros(3)
        n[na] = ns
        base = len(pos) and sum(len(x) for x in pos)
        idx = np.arange((level + 1) ** 2).reshape(level + 1, level + 1) + base
        q0, q1, q2, q3 = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
        t = np.concatenate([np.stack([q0, q1, q2], -1).reshape(-1, 3), np.stack([q0, q2, q3], -1).reshape(-1, 3)])
        # counter-clockwise seen from outside: flip where the (u, v) frame is left-handed about n
        if np.dot(np.cross(np.eye(3)[ua] * us, np.eye(3)[va] * vs), n) < 0:
            t = t[:, [0, 2, 1]]
        pos.append(p.reshape(-1, 3))
        nrm.append(np.tile(n, ((level + 1) ** 2, 1)))
        tris.append(t)
    return np.concatenate(pos), np.concatenate(nrm), np.concatenate(tris)


def hard_cube(level=16, scale=1.002) -> Primitive:
    """The same cube, slightly larger, each face a level x level grid with the face's own normal:
    the hard-edged high-poly a smoothed low-poly cube is baked from."""
    pos, nrm, tris = _cube_grid(np.linspace(-1, 1, level + 1))
    return Primitive(positions=(pos * scale).astype(np.float32), triangles=tris.astype(np.int32),
                     normals=nrm.astype(np.float32), name="hard cube")


def hard_low_cube() -> Primitive:
    """The cross cube with hard edges: every face its own four vertices with the face's normal
    (split normals at every edge), UVs in the same cross layout."""
    pos, nrm, uv, tris = [], [], [], []
    cell = 0.24
    for (na, ns), (ua, us), (va, vs), (col, row) in _cube_faces():
        base = len(pos)
        n = np.zeros(3)
        n[na] = ns
        for a, b in ((0, 0), (1, 0), (1, 1), (0, 1)):
            p = np.zeros(3)
            p[na] = ns
            p[ua] = us * (2 * a - 1)
            p[va] = vs * (2 * b - 1)
            pos.append(p)
            nrm.append(n)
            uv.append((0.02 + cell * (col + a), 0.14 + cell * (row + b)))
        tris += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return Primitive(positions=np.array(pos, np.float32), triangles=np.array(tris, np.int32),
                     normals=np.array(nrm, np.float32), uvs=np.array(uv, np.float32), name="hard low cube")


def rounded_cube(radius=0.2, half=1.0, level=24):
    """The cube [-half, half]^3 with edges and corners rounded to ``radius``: every point of a
    level x level grid per face moved to distance ``radius`` from the inner box
    [-(half - radius), half - radius]^3; normals the exact ones (from the inner box's nearest
    point). Returns the Primitive (a closed surface)."""
    g = np.linspace(-1, 1, level + 1)
    g = np.sign(g) * np.abs(g) ** 0.5  # denser towards the edges, where the rounding is
    p, _, tris = _cube_grid(g)
    p = p * half
    inner = half - radius
    core = np.clip(p, -inner, inner)
    d = p - core
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    q = core + radius * d
    return Primitive(positions=q.astype(np.float32), triangles=tris.astype(np.int32),
                     normals=d.astype(np.float32), name="rounded cube")
