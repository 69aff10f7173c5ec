"""Texel samples of a UV atlas: which triangle, at which barycentrics, each sample falls in.

A bake shoots its rays from points of the low-poly surface; this module finds
those points. Every texel gets ``samples`` sub-texel positions (a rook pattern:
no two share a row or column, so edges at any angle are anti-aliased); a
sample belongs to the triangle whose UV image contains it, with the sample's
barycentric weights in that triangle.

Conventions: UVs are internal v-up (:mod:`bumpkit.conventions`); images are row
0 = top, so texel (row, col) spans u in [col, col + 1] / W and v in
[1 - (row + 1) / H, 1 - row / H]. UVs outside [0, 1] are not wrapped: the parts of
triangles outside the unit square are not baked.

A sample on an edge two triangles share counts for the lower-numbered triangle
only, so every sample is taken once. Samples strictly inside two triangles at
once (overlapping or stacked UV charts) are counted: such texels are baked by
only one of the triangles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .sampling import hammersley

#: candidate (triangle, texel) pairs tested at once; bounds the rasteriser's scratch memory
CANDIDATE_CHUNK = 1 << 20
#: a sample is inside a triangle when every barycentric weight exceeds -EDGE_EPS
EDGE_EPS = 1e-9
#: ... and strictly inside (for the overlap count) when every weight exceeds this
INTERIOR_EPS = 1e-6


def sample_offsets(samples: int) -> np.ndarray:
    """Sub-texel positions of ``samples`` samples, (samples, 2) float64 in (0, 1).

    Column ``i`` is (x, y) = ((i + 0.5) / s, (radical_inverse_2(i) + 0.5 / s) mod 1): one
    sample per row and column of an s x s grid (a rook pattern, Hammersley's set shifted to
    the cell centres). One sample sits at the texel centre (0.5, 0.5).
    """
    s = int(samples)
    h = hammersley(s)
    return np.stack([h[:, 0], (h[:, 1] + 0.5 / s) % 1.0], axis=1)


@dataclass
class TexelSamples:
    """The samples of one sub-texel offset.

    Attributes
    ----------
    texel : (k,) int64, flat texel index row * W + col (row 0 = top)
    triangle : (k,) int64, the low-poly triangle each sample lies in
    bary : (k, 3) float32, barycentric weights of the triangle's three corners
    overlapping : int, texels whose sample lies strictly inside two or more triangles
    """

    texel: np.ndarray
    triangle: np.ndarray
    bary: np.ndarray
    overlapping: int = 0


def rasterize_samples(uvs: np.ndarray, triangles: np.ndarray, size: tuple[int, int],
                      offset: tuple[float, float] = (0.5, 0.5)) -> TexelSamples:
    """Find, for each texel of a ``size`` = (H, W) image, the triangle its sample lies in.

    Parameters
    ----------
    uvs : (n, 2) float, internal v-up texture coordinates
    triangles : (m, 3) int
    size : (H, W)
    offset : the sample's position inside each texel, (x, y) in [0, 1), y downwards
        (texel row direction); (0.5, 0.5) is the texel centre.

    Returns
    -------
    TexelSamples, ordered by triangle then texel. Texels no triangle covers are absent.
    Triangles of zero UV area cover nothing.
    """
    return rasterize_offsets(uvs, triangles, size, np.array([offset], np.float64))[0]


def rasterize_offsets(uvs: np.ndarray, triangles: np.ndarray, size: tuple[int, int],
                      offsets: np.ndarray) -> list[TexelSamples]:
    """:func:`rasterize_samples` for several sub-texel offsets (s, 2) at once, one result each.

    The candidate (triangle, texel) pairs are generated once for all offsets; the edge
    functions are affine, so each offset only adds a constant to them.
    """
    h, w = int(size[0]), int(size[1])
    offsets = np.asarray(offsets, np.float64).reshape(-1, 2)
    uv = np.asarray(uvs, np.float64)
    tri = np.asarray(triangles, np.int64)
    # texel-space corners: x = u W, y = (1 - v) H (rows downwards)
    px = uv[:, 0] * w
    py = (1.0 - uv[:, 1]) * h
    ax, bx, cx = px[tri[:, 0]], px[tri[:, 1]], px[tri[:, 2]]
    ay, by, cy = py[tri[:, 0]], py[tri[:, 1]], py[tri[:, 2]]
    area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    # barycentric weights as affine functions of the sample point (x, y):
    # w_b = kb . (x, y, 1), w_c = kc . (x, y, 1); zero-area triangles are skipped below
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / area
        kb = np.stack([(cy - ay) * inv, -(cx - ax) * inv, ((cx - ax) * ay - (cy - ay) * ax) * inv], axis=1)
        kc = np.stack([-(by - ay) * inv, (bx - ax) * inv, ((by - ay) * ax - (bx - ax) * ay) * inv], axis=1)
    # every texel whose samples may fall inside the bounding box
    lo_x, hi_x = offsets[:, 0].min(), offsets[:, 0].max()
    lo_y, hi_y = offsets[:, 1].min(), offsets[:, 1].max()
    c0 = np.maximum(np.ceil(np.minimum(np.minimum(ax, bx), cx) - hi_x), 0)
    c1 = np.minimum(np.floor(np.maximum(np.maximum(ax, bx), cx) - lo_x), w - 1)
    r0 = np.maximum(np.ceil(np.minimum(np.minimum(ay, by), cy) - hi_y), 0)
    r1 = np.minimum(np.floor(np.maximum(np.maximum(ay, by), cy) - lo_y), h - 1)
    ok = (area != 0) & np.isfinite(area) & (c1 >= c0) & (r1 >= r0)
    ids = np.flatnonzero(ok)
    widths = (c1[ids] - c0[ids] + 1).astype(np.int64)
    counts = widths * (r1[ids] - r0[ids] + 1).astype(np.int64)
    parts = [([], [], [], []) for _ in offsets]
    start = 0
    ends = np.cumsum(counts)
    while start < len(ids):
        # triangles [start, stop) whose candidates fit one chunk (at least one triangle)
        base = ends[start - 1] if start else 0
        stop = max(start + 1, int(np.searchsorted(ends, base + CANDIDATE_CHUNK, side="right")))
        sel = ids[start:stop]
        cnt = counts[start:stop]
        owner = np.repeat(np.arange(len(sel)), cnt)
        local = np.arange(int(cnt.sum()), dtype=np.int64) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        t = sel[owner]
        row_off, col_off = np.divmod(local, widths[start:stop][owner])
        col = c0[t].astype(np.int64) + col_off
        row = r0[t].astype(np.int64) + row_off
        fb = kb[t]
        fc = kc[t]
        # the weights at the texel's corner (col, row); each offset adds k . (ox, oy, 0)
        wb0 = fb[:, 0] * col + fb[:, 1] * row + fb[:, 2]
        wc0 = fc[:, 0] * col + fc[:, 1] * row + fc[:, 2]
        texel = row * w + col
        for (ox, oy), (tex_l, tri_l, bary_l, strict_l) in zip(offsets, parts):
            wb = wb0 + (fb[:, 0] * ox + fb[:, 1] * oy)
            wc = wc0 + (fc[:, 0] * ox + fc[:, 1] * oy)
            wa = 1.0 - wb - wc
            inside = (wa > -EDGE_EPS) & (wb > -EDGE_EPS) & (wc > -EDGE_EPS)
            tex_l.append(texel[inside])
            tri_l.append(t[inside])
            bary_l.append(np.stack([wa[inside], wb[inside], wc[inside]], axis=1).astype(np.float32))
            strict_l.append(((wa > INTERIOR_EPS) & (wb > INTERIOR_EPS) & (wc > INTERIOR_EPS))[inside])
        start = stop
    return [_one_per_texel(p, h * w) for p in parts]


def _one_per_texel(part, n_texels: int) -> TexelSamples:
    tex_l, tri_l, bary_l, strict_l = part
    if not tex_l:
        return TexelSamples(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3), np.float32))
    texel = np.concatenate(tex_l)
    triangle = np.concatenate(tri_l)
    bary = np.concatenate(bary_l)
    interior = np.concatenate(strict_l)
    overlapping = int((np.bincount(texel[interior], minlength=n_texels) > 1).sum())
    # one sample per texel: the lowest-numbered triangle. Texels found more than once (shared
    # edges, overlapping charts) are few: only those are sorted (a stable sort keeps the
    # triangle order, so the first of each run is the lowest-numbered triangle)
    repeated = np.bincount(texel, minlength=n_texels)[texel] > 1
    if repeated.any():
        dup = np.flatnonzero(repeated)
        order = dup[np.argsort(texel[dup], kind="stable")]
        sorted_texels = texel[order]
        first_of_run = np.ones(len(order), bool)
        first_of_run[1:] = sorted_texels[1:] != sorted_texels[:-1]
        keep = ~repeated
        keep[order[first_of_run]] = True
        texel, triangle, bary = texel[keep], triangle[keep], bary[keep]
    return TexelSamples(texel, triangle, bary, overlapping)
