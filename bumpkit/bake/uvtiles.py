"""Which UV tile a bake covers, and the triangles that wrap around its border.

A bake fills one texture, the UV square [0, 1] x [0, 1]. Real files do not always keep
their charts there: glTF's default sampler repeats, so a mesh whose UVs lie in
v in [1, 2] (DamagedHelmet) reads the same texels as one in [0, 1], and charts that
reach a little past a border (Spot's u starts at -0.05) read the texels at the
opposite edge. A bake must fill the texels the renderer will read:

- the *tile* of each UV chart (triangles connected through shared vertices) is the
  unit square holding its area-weighted UV centroid; all charts must share one tile
  (several tiles are a UDIM layout, baked one image per tile: ``tile_layout(...,
  tile=(u, v))`` keeps the charts of one tile, :func:`udim_tiles` lists them), which is
  moved to [0, 1] (a whole-tile shift changes no texel a repeating sampler reads);
- a triangle reaching past the tile's border gets copies shifted by whole tiles, so
  the part a repeating sampler reads at the opposite edge is baked too (the
  rasteriser clips every copy to the square).

Pure arrays: (n, 2) float UVs, (m, 3) int triangles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: copies of border-crossing triangles allowed per triangle of the mesh (a chart repeating
#: over many tiles is not a layout a bake can fill)
MAX_WRAP_COPIES = 4
#: UDIM numbering (REFERENCE.md 11): tile = 1001 + u + 10 v, u in 0..9, v in 0..9 (up to 1100)
UDIM_FIRST, UDIM_LAST = 1001, 1100


def udim_number(u: int, v: int) -> int:
    return UDIM_FIRST + int(u) + 10 * int(v)


def udim_tile(number: int) -> tuple[int, int]:
    """(u, v) of a UDIM tile number."""
    if not UDIM_FIRST <= int(number) <= UDIM_LAST:
        raise InputError(f"UDIM tile {number}: must be in {UDIM_FIRST} .. {UDIM_LAST}")
    k = int(number) - UDIM_FIRST
    return (k % 10, k // 10)


@dataclass(frozen=True)
class TileLayout:
    """How a mesh's UVs map into the bake's one tile.

    Attributes
    ----------
    tile : (u, v) whole-tile offset of the charts' tile (subtracted to bake it as [0, 1])
    source : (k,) int64, the original triangle of each triangle copy added
    offsets : (k, 2) float64, the whole-tile shift applied to each copy's UVs (after ``tile``)
    keep : (m,) bool, the triangles of the charts in the tile (a UDIM tile), or None (all)
    """

    tile: tuple[int, int]
    source: np.ndarray
    offsets: np.ndarray
    keep: np.ndarray | None = None

    @property
    def wrapped(self) -> int:
        """Distinct triangles that reach past the tile's border."""
        return int(np.unique(self.source).size)


def charts(triangles: np.ndarray, n_vertices: int) -> np.ndarray:
    """(m,) int: the chart (connected component through shared vertices) of each triangle."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    tri = np.asarray(triangles, np.int64)
    m = tri.shape[0]
    rows = np.repeat(np.arange(m), 3)
    graph = coo_matrix((np.ones(3 * m, np.int8), (rows, tri.reshape(-1) + m)), shape=(m + n_vertices,) * 2)
    _, labels = connected_components(graph, directed=False)
    return labels[:m]


def _chart_tiles(uv: np.ndarray, tri: np.ndarray):
    """(chart label per triangle, (charts, 2) int64 tile of each chart)."""
    corners = uv[tri]  # (m, 3, 2)
    e1, e2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    centroid = corners.mean(axis=1)
    label = charts(tri, uv.shape[0])
    n_charts = int(label.max()) + 1
    weight = np.bincount(label, area, n_charts)
    count = np.bincount(label, minlength=n_charts).astype(np.float64)
    # area-weighted centroid per chart (the plain mean for a chart of zero UV area)
    cu = np.where(weight > 0, np.bincount(label, area * centroid[:, 0], n_charts) / np.maximum(weight, 1e-300),
                  np.bincount(label, centroid[:, 0], n_charts) / count)
    cv = np.where(weight > 0, np.bincount(label, area * centroid[:, 1], n_charts) / np.maximum(weight, 1e-300),
                  np.bincount(label, centroid[:, 1], n_charts) / count)
    return label, np.floor(np.stack([cu, cv], 1)).astype(np.int64)


def udim_tiles(uvs: np.ndarray, triangles: np.ndarray, where: str = "LOW") -> list[int]:
    """The UDIM tile numbers of a layout whose charts lie in several tiles, sorted; [] for one tile.

    Raises
    ------
    InputError
        A chart in a tile outside 1001 .. 1100 (negative u or v, u past 9 or v past 9).
    """
    uv, tri = np.asarray(uvs, np.float64), np.asarray(triangles, np.int64)
    # A chart's tile is the floor of its (area-weighted) centroid, a convex combination of its
    # triangles' centroids: when those all lie well inside one tile, so do the charts', and the
    # connected-components pass (and its scipy import, about 0.5 s a process) is not needed.
    if tri.size:
        centroid = uv[tri].mean(axis=1)
        base = np.floor(centroid.min(axis=0))
        if (centroid.max(axis=0) - base < 1.0 - 1e-9).all() and (centroid.min(axis=0) - base > 1e-9).all():
            return []
    _, chart_tile = _chart_tiles(uv, tri)
    tiles = np.unique(chart_tile, axis=0)
    if len(tiles) < 2:
        return []
    bad = [(int(u), int(v)) for u, v in tiles if not (0 <= u <= 9 and 0 <= v <= 9)]
    if bad:
        u, v = bad[0]
        raise InputError(f"{where}: a UV chart lies in the tile u {u} .. {u + 1}, v {v} .. {v + 1}, outside the "
                         f"UDIM tiles {UDIM_FIRST} .. {UDIM_LAST} (u and v in 0 .. 10)")
    return sorted(udim_number(u, v) for u, v in tiles)


def tile_layout(uvs: np.ndarray, triangles: np.ndarray, where: str = "LOW", tile=None) -> TileLayout:
    """The one tile ``uvs`` occupy, and the whole-tile copies of triangles that cross its border;
    or, with ``tile`` (u, v), the charts of that tile (a UDIM tile) alone.

    Raises
    ------
    InputError
        Charts in different tiles (a UDIM layout) without ``tile``; charts repeating over so many
        tiles that more than MAX_WRAP_COPIES copies per triangle would be needed; with ``tile``, a
        chart of it that crosses the tile's border (named by a triangle of it), or no chart there.
    """
    uv = np.asarray(uvs, np.float64)
    tri = np.asarray(triangles, np.int64)
    if tile is None and uv.size and uv.min() >= 0.0 and uv.max() <= 1.0:
        # the common case: every UV inside the unit square, no chart elsewhere, nothing to wrap
        # (and no connected-components pass, whose scipy import alone costs about 0.5 s)
        return TileLayout((0, 0), np.zeros(0, np.int64), np.zeros((0, 2)))
    corners = uv[tri]
    label, chart_tile = _chart_tiles(uv, tri)
    if tile is not None:
        tile = (int(tile[0]), int(tile[1]))
        keep = (chart_tile[label] == np.array(tile)).all(axis=1)
        if not keep.any():
            raise InputError(f"{where}: no UV chart lies in the tile u {tile[0]} .. {tile[0] + 1}, "
                             f"v {tile[1]} .. {tile[1] + 1} (UDIM {udim_number(*tile)})")
        local = corners[keep] - np.array(tile, np.float64)
        out = (local.min(axis=1) < 0).any(axis=1) | (local.max(axis=1) > 1).any(axis=1)
        if out.any():
            t = int(np.flatnonzero(keep)[np.flatnonzero(out)[0]])
            chart = int(label[t])
            raise InputError(f"{where}: UV chart {chart} (triangle {t}, {int((label == chart).sum())} triangles) "
                             f"crosses the border of UDIM tile {udim_number(*tile)}: a UDIM layout needs every "
                             "chart inside one tile")
        return TileLayout(tile, np.zeros(0, np.int64), np.zeros((0, 2)), keep)
    tiles = np.unique(chart_tile, axis=0)
    if len(tiles) > 1:
        lo, hi = uv.min(axis=0), uv.max(axis=0)
        names = ", ".join(f"({u:+d}, {v:+d})" for u, v in tiles[:6]) + (", ..." if len(tiles) > 6 else "")
        raise InputError(f"{where}: its UV charts lie in {len(tiles)} different tiles (u {lo[0]:.4g} .. {hi[0]:.4g}, "
                         f"v {lo[1]:.4g} .. {hi[1]:.4g}; tiles {names}): a UDIM layout; bake it one "
                         "tile at a time")
    tile = (int(tiles[0][0]), int(tiles[0][1]))
    local = corners - np.array(tile, np.float64)
    lo_t = np.floor(local.min(axis=1)).astype(np.int64)  # (m, 2) lowest tile each triangle reaches
    hi_t = np.ceil(local.max(axis=1)).astype(np.int64) - 1  # highest (a corner on 1.0 stays in tile 0)
    hi_t = np.maximum(hi_t, lo_t)
    cross = np.flatnonzero((lo_t != 0).any(axis=1) | (hi_t != 0).any(axis=1))
    sources, offsets = [], []
    total = 0
    for t in cross:  # each step adds the copies of one crossing triangle (bounded below)
        us = range(int(lo_t[t, 0]), int(hi_t[t, 0]) + 1)
        vs = range(int(lo_t[t, 1]), int(hi_t[t, 1]) + 1)
        total += len(us) * len(vs)
        if total > MAX_WRAP_COPIES * len(tri) + 64:
            raise InputError(f"{where}: its UV charts repeat over many tiles (triangle {int(t)} spans u "
                             f"{local[t, :, 0].min():.4g} .. {local[t, :, 0].max():.4g}): a bake of one tile "
                             "cannot hold them")
        for du in us:
            for dv in vs:
                if du or dv:
                    sources.append(t)
                    offsets.append((-du, -dv))
    return TileLayout(tile, np.asarray(sources, np.int64), np.asarray(offsets, np.float64).reshape(-1, 2))
