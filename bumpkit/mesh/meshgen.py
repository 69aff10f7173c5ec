"""Small analytic meshes for tests, benchmarks and demos.

Every generator is a pure function returning the same four arrays::

    positions  (n, 3) float32
    normals    (n, 3) float32, unit length
    uvs        (n, 2) float32, internal v-up convention (see bumpkit.conventions)
    triangles  (m, 3) int32, counter-clockwise seen from the normal side

The regular meshes (``quad``, ``uv_sphere``, ``height_field``) have a known
tangent frame; the degenerate ones (``zero_area_uv``, ``slivers``,
``repeated_positions``, ``nonmanifold_fan``, ``all_degenerate``,
``random_soup``) exercise the corner cases of tangent generation that real
assets contain, and ``scan_like`` has all of them at once at benchmark size.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .geometry import vertex_normals

Mesh = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _pack(positions, normals, uvs, triangles) -> Mesh:
    normals = np.asarray(normals, dtype=np.float64)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
    return (
        np.ascontiguousarray(positions, dtype=np.float32),
        np.ascontiguousarray(normals, dtype=np.float32),
        np.ascontiguousarray(uvs, dtype=np.float32),
        np.ascontiguousarray(triangles, dtype=np.int32),
    )


def _grid_triangles(nx: int, ny: int) -> np.ndarray:
    """Two CCW triangles per cell of an (ny+1) x (nx+1) row-major vertex grid."""
    j, i = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    v00 = (j * (nx + 1) + i).ravel()
    v10 = v00 + 1
    v01 = v00 + (nx + 1)
    v11 = v01 + 1
    tri = np.empty((2 * v00.size, 3), dtype=np.int64)
    tri[0::2] = np.stack([v00, v10, v11], axis=1)
    tri[1::2] = np.stack([v00, v11, v01], axis=1)
    return tri


def quad(size: float = 2.0) -> Mesh:
    """Unit-UV square in the XY plane centred on the origin, normal +Z.

    u runs along +X and v along +Y, so the MikkTSpace tangent is (1, 0, 0, +1).
    4 vertices, 2 triangles.
    """
    h = 0.5 * float(size)
    positions = [[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]]
    uvs = [[0, 0], [1, 0], [1, 1], [0, 1]]
    normals = [[0, 0, 1]] * 4
    return _pack(positions, normals, uvs, [[0, 1, 2], [0, 2, 3]])


def uv_sphere(n_lat: int = 32, n_lon: int = 64, radius: float = 1.0, *,
              shared_poles: bool = False) -> Mesh:
    """Latitude/longitude sphere with poles on the Z axis and a UV seam at u = 0 / 1.

    u = longitude / 2 pi (the first and last vertex columns coincide in position
    and normal but differ in u: the seam), v = 1 - latitude_index / n_lat (v up,
    north pole at v = 1). The pole rows are triangle fans.

    Parameters
    ----------
    n_lat, n_lon : int
        Number of latitude bands (>= 2) and longitude segments (>= 3).
    radius : float
    shared_poles : bool
        False (default, as most modelling tools do): one pole vertex per longitude
        segment, each with u at the segment's centre. True: a single vertex per
        pole shared by the whole fan (u = 0.5), the harder case where the fan's
        tangents disagree around the pole.
    """
    if n_lat < 2 or n_lon < 3:
        raise ValueError("uv_sphere needs n_lat >= 2 and n_lon >= 3")
    theta = np.linspace(0.0, np.pi, n_lat + 1)[1:-1]          # interior rings
    phi = np.linspace(0.0, 2.0 * np.pi, n_lon + 1)             # seam duplicated
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)
    ring[:, -1] = ring[:, 0]   # seam columns share position and normal bit for bit
    ring_uv = np.stack([p / (2 * np.pi), 1.0 - t / np.pi], axis=-1)
    nr, nc = n_lat - 1, n_lon + 1
    normals = [ring.reshape(-1, 3)]
    uvs = [ring_uv.reshape(-1, 2)]
    tris = []
    # bands between interior rings
    if nr > 1:
        g = _grid_triangles(n_lon, nr - 1)
        # grid rows run with increasing theta (downwards); flip winding so it is CCW
        # seen from outside
        tris.append(g[:, [0, 2, 1]])
    base = nr * nc
    first, last = np.arange(n_lon), (nr - 1) * nc + np.arange(n_lon)
    if shared_poles:
        normals += [[[0, 0, 1]], [[0, 0, -1]]]
        uvs += [[[0.5, 1.0]], [[0.5, 0.0]]]
        north = np.full(n_lon, base)
        south = np.full(n_lon, base + 1)
    else:
        uc = (np.arange(n_lon) + 0.5) / n_lon
        normals += [np.tile([0, 0, 1], (n_lon, 1)), np.tile([0, 0, -1], (n_lon, 1))]
        uvs += [np.stack([uc, np.ones(n_lon)], 1), np.stack([uc, np.zeros(n_lon)], 1)]
        north = base + np.arange(n_lon)
        south = base + n_lon + np.arange(n_lon)
    tris.append(np.stack([north, first, first + 1], axis=1))
    tris.append(np.stack([south, last + 1, last], axis=1))
    normals = np.concatenate(normals)
    return _pack(normals * radius, normals, np.concatenate(uvs), np.concatenate(tris))


def _default_height(x, y):
    return 0.15 * np.sin(2.0 * np.pi * x) * np.cos(1.5 * np.pi * y) + 0.1 * x * y


def height_field(nx: int, ny: int, height_fn: Callable | None = None, *,
                 mirrored_uv: bool = False, size: float = 2.0) -> Mesh:
    """Grid of nx x ny cells over [-size/2, size/2]^2 in XY, z = height_fn(x, y).

    (nx+1)*(ny+1) vertices, 2*nx*ny triangles. Normals are the analytic surface
    normals (-dz/dx, -dz/dy, 1) from central differences of ``height_fn``.

    Parameters
    ----------
    nx, ny : int
        Cells along X and Y (>= 1). ``mirrored_uv`` needs an even nx.
    height_fn : callable (x, y) -> z on float64 arrays, optional
        Defaults to a smooth sine bump plus a saddle.
    mirrored_uv : bool
        False: u = (x + h) / size, v = (y + h) / size. True: the left half is
        mirrored onto the right, u = |x| / h (the usual way to share texture
        between symmetric halves); triangles left of x = 0 have negative UV area,
        so tangent frames must split along the mirror line.
    """
    if nx < 1 or ny < 1:
        raise ValueError("height_field needs nx >= 1 and ny >= 1")
    if mirrored_uv and nx % 2:
        raise ValueError("height_field(mirrored_uv=True) needs an even nx")
    fn = _default_height if height_fn is None else height_fn
    h = 0.5 * float(size)
    x, y = np.meshgrid(np.linspace(-h, h, nx + 1), np.linspace(-h, h, ny + 1))
    z = np.asarray(fn(x, y), dtype=np.float64) * np.ones_like(x)
    eps = 1e-4 * size
    dzdx = (fn(x + eps, y) - fn(x - eps, y)) / (2 * eps)
    dzdy = (fn(x, y + eps) - fn(x, y - eps)) / (2 * eps)
    normals = np.stack([-dzdx * np.ones_like(x), -dzdy * np.ones_like(x), np.ones_like(x)], -1)
    if mirrored_uv:
        u = np.abs(x) / h
    else:
        u = (x + h) / size
    uvs = np.stack([u, (y + h) / size], -1)
    positions = np.stack([x, y, z], -1)
    return _pack(positions.reshape(-1, 3), normals.reshape(-1, 3), uvs.reshape(-1, 2),
                 _grid_triangles(nx, ny))


# ----------------------------------------------------------------- degenerate meshes

def zero_area_uv(nx: int = 8, ny: int = 8) -> Mesh:
    """Height field whose UV map has zero-area triangles.

    Column 3 of vertices takes the u of column 4, so the cells between them are
    squashed to zero width in UV; one cell's four vertices share one UV (a fully
    collapsed island); and row 5 takes the v of row 4.
    """
    p, n, uv, t = height_field(nx, ny)
    grid = uv.reshape(ny + 1, nx + 1, 2)
    grid[:, 3, 0] = grid[:, 4, 0]
    grid[5, :, 1] = grid[4, :, 1]
    grid[1:3, 6:8] = grid[1, 6]
    return p, n, np.ascontiguousarray(grid.reshape(-1, 2)), t


def slivers(n: int = 24) -> Mesh:
    """Needle and cap triangles: a fan whose apex angles shrink geometrically to ~1e-7 rad
    plus triangles whose third vertex sits 1e-6 off the opposite edge.
    """
    ang = 0.5 * np.pi * np.concatenate([[0.0], np.cumsum(0.5 ** np.arange(n))]) / 2.0
    ang = np.minimum(ang, np.pi / 2)
    rim = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], 1)
    positions = [np.zeros((1, 3)), rim]
    uvs = [np.array([[0.0, 0.0]]), rim[:, :2] * 0.5 + 0.25]
    fan = np.stack([np.zeros(n, int), 1 + np.arange(n), 2 + np.arange(n)], 1)
    base = 1 + len(rim)
    caps = []
    for k in range(n):
        eps = 10.0 ** (-1 - 5 * k / n)
        x0 = 2.0 + k
        positions.append([[x0, 0, 0], [x0 + 1, 0, 0], [x0 + 0.3, eps, 0]])
        uvs.append([[0.1 * k, 0], [0.1 * k + 0.1, 0.02], [0.1 * k + 0.03, 0.05]])
        caps.append(base + 3 * k + np.arange(3))
    positions = np.concatenate([np.asarray(a, float).reshape(-1, 3) for a in positions])
    uvs = np.concatenate([np.asarray(a, float).reshape(-1, 2) for a in uvs])
    normals = np.tile([0.0, 0.0, 1.0], (len(positions), 1))
    return _pack(positions, normals, uvs, np.concatenate([fan, np.array(caps)]))


def repeated_positions(nx: int = 6, ny: int = 6) -> Mesh:
    """Height field plus triangles with two bitwise-equal positions.

    Extra vertices duplicate existing ones exactly (position, normal and UV), and
    triangles (a, a', b) are added along a row, where a' is a's duplicate: these
    have a repeated position and so take their frame from a good corner of the
    same welded vertex. A few vertices are duplicated with a different UV (same
    position and normal), which must *not* weld.
    """
    p, n, uv, t = height_field(nx, ny)
    row = np.arange(1, nx)                      # a few interior vertices of row 2
    src = 2 * (nx + 1) + row
    dup = len(p) + np.arange(len(src))
    extra = np.stack([src, dup, src + 1], 1)
    p2, n2, uv2 = p[src], n[src], uv[src].copy()
    # same position and normal, different UV: a separate corner that stays unwelded
    src_b = 4 * (nx + 1) + row
    dup_b = len(p) + len(src) + np.arange(len(src_b))
    uvb = uv[src_b] + np.float32(0.01)
    extra_b = np.stack([dup_b, src_b + 1, src_b + (nx + 1)], 1)
    return _pack(np.concatenate([p, p2, p[src_b]]), np.concatenate([n, n2, n[src_b]]),
                 np.concatenate([uv, uv2, uvb]), np.concatenate([t, extra, extra_b]))


def nonmanifold_fan(n_fins: int = 5) -> Mesh:
    """Several triangles sharing one edge (a "book" of fins), plus a bow-tie vertex.

    Fins all use the edge (0, 1) on the Z axis, each with its own normal;
    the shared edge vertices have one normal, so their corners weld across
    every fin. Two more triangles touch at a single vertex only.
    """
    ang = np.linspace(0.0, 1.5 * np.pi, n_fins)
    tips = np.stack([np.cos(ang), np.sin(ang), np.full(n_fins, 0.5)], 1)
    positions = np.concatenate([[[0, 0, 0], [0, 0, 1]], tips])
    uvs = np.concatenate([[[0, 0], [0, 1]], np.stack([np.linspace(0.2, 1, n_fins),
                                                      np.full(n_fins, 0.5)], 1)])
    normals = np.concatenate([[[1, 1, 0], [1, 1, 0]],
                              np.stack([np.sin(ang), -np.cos(ang), np.zeros(n_fins)], 1)])
    tris = [[0, 2 + k, 1] for k in range(n_fins)]
    # bow-tie: two triangles sharing only vertex c
    c = len(positions)
    positions = np.concatenate([positions, [[3, 0, 0], [4, 1, 0], [4, -1, 0],
                                            [2, 1, 0], [2, -1, 0]]])
    uvs = np.concatenate([uvs, [[0.5, 0.5], [0.9, 0.9], [0.9, 0.1], [0.1, 0.9], [0.1, 0.1]]])
    normals = np.concatenate([normals, np.tile([0, 0, 1], (5, 1))])
    tris += [[c, c + 2, c + 1], [c, c + 3, c + 4]]
    return _pack(positions, normals, uvs, tris)


def all_degenerate(m: int = 6) -> Mesh:
    """Only degenerate triangles: collapsed to a point, to a segment, or with no UV area."""
    rng = np.random.default_rng(7)
    positions, uvs, tris = [], [], []
    for k in range(m):
        a, b = rng.normal(size=3), rng.normal(size=3)
        kind = k % 3
        if kind == 0:      # all three corners at one point
            pos = [a, a, a]
            uv = rng.random((3, 2))
        elif kind == 1:    # two corners equal
            pos = [a, b, a]
            uv = rng.random((3, 2))
        else:              # proper triangle, all UVs identical
            pos = [a, b, rng.normal(size=3)]
            uv = np.repeat(rng.random((1, 2)), 3, axis=0)
        positions += pos
        uvs += list(uv)
        tris.append([3 * k, 3 * k + 1, 3 * k + 2])
    normals = np.tile([0.0, 0.0, 1.0], (len(positions), 1))
    return _pack(positions, normals, uvs, tris)


def random_soup(m: int = 200, n: int = 120, seed: int = 0, *, degenerate_fraction=0.2) -> Mesh:
    """Random indexed triangles over n random vertices (random unit normals, random UVs).

    A ``degenerate_fraction`` of the triangles repeat a vertex index or reuse a
    position; some UVs are snapped to a coarse lattice so exact UV collisions and
    zero UV areas occur.
    """
    rng = np.random.default_rng(seed)
    positions = rng.normal(size=(n, 3))
    normals = rng.normal(size=(n, 3))
    uvs = rng.random((n, 2))
    uvs[: n // 3] = np.round(uvs[: n // 3] * 4) / 4
    positions[n - n // 10:] = positions[: n // 10]
    tris = rng.integers(0, n, size=(m, 3))
    bad = rng.random(m) < degenerate_fraction
    tris[bad, 1] = tris[bad, 0]
    return _pack(positions, normals, uvs, tris)


def scan_like(n_points: int = 500_000, seed: int = 0, *, charts: int = 12) -> Mesh:
    """An irregular mesh as a 3D scan gives it: ~2 n_points triangles.

    The Delaunay triangulation of random points (irregular valence, slivers) on a
    bumpy surface, cut into ``charts`` x ``charts`` UV islands (vertices split along
    the seams; a third of the islands mirrored, so orientation changes there); 4 %
    of the points collapsed onto a neighbour (degenerate triangles), and the UVs of
    a fifth of the islands snapped to a coarse lattice (many zero-UV-area triangles).
    Normals are the angle-weighted vertex normals. The scan-like mesh of the tangent
    benchmark (tools/bench_tangents.py).
    """
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    xy = rng.random((n_points, 2))
    tri = Delaunay(xy).simplices.astype(np.int64)
    z = _default_height(2 * xy[:, 0] - 1, 2 * xy[:, 1] - 1) + 0.002 * rng.normal(size=n_points)
    positions = np.column_stack([2 * xy - 1, z])
    collapse = rng.choice(len(tri), int(0.04 * n_points), replace=False)
    positions[tri[collapse, 1]] = positions[tri[collapse, 0]]
    normals = vertex_normals(positions.astype(np.float32), tri.astype(np.int32))
    # UV islands: each triangle in the island of its centroid; a vertex gets one copy
    # per island that uses it
    centre = xy[tri].mean(axis=1)
    cell = np.minimum((centre * charts).astype(np.int64), charts - 1)
    island = cell[:, 0] * charts + cell[:, 1]
    key = tri * (charts * charts) + island[:, None]
    uniq, inverse = np.unique(key.ravel(), return_inverse=True)
    vertex, vertex_island = uniq // (charts * charts), uniq % (charts * charts)
    local = xy[vertex] * charts - np.column_stack([vertex_island // charts, vertex_island % charts])
    mirrored = rng.random(charts * charts) < 1 / 3
    local[:, 0] = np.where(mirrored[vertex_island], 1.0 - local[:, 0], local[:, 0])
    snapped = rng.random(charts * charts) < 1 / 5
    coarse = np.round(local * 24) / 24
    local = np.where(snapped[vertex_island][:, None], coarse, local)
    uvs = (local + np.column_stack([vertex_island // charts, vertex_island % charts])) / charts
    return _pack(positions[vertex], normals[vertex], uvs, inverse.reshape(-1, 3))
