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

from .. import _native
from .sampling import hammersley

#: a sample is inside a triangle when every barycentric weight exceeds -EDGE_EPS ...
#: (the rasteriser is C, ``bumpkit/csrc/texels.h`` holds both values)
EDGE_EPS = _native.RASTER_EDGE_EPS
#: ... and strictly inside (for the overlap count) when every weight exceeds this
INTERIOR_EPS = _native.RASTER_INTERIOR_EPS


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
class TexelPass:
    """The samples of one sub-texel offset, one row per texel of the image.

    Attributes
    ----------
    triangle : (H * W,) int32, the low-poly triangle each texel's sample lies in, -1 for none
    bary : (H * W, 3) float32, its barycentric weights there (rows of uncovered texels unset)
    overlapping : int, texels whose sample lies strictly inside two or more triangles
        (counted only when asked for)
    covered : int, texels whose sample lies in a triangle
    """

    triangle: np.ndarray
    bary: np.ndarray
    overlapping: int = 0
    covered: int = 0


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


def rasterize_pass(uvs: np.ndarray, triangles: np.ndarray, size: tuple[int, int],
                   offset: tuple[float, float] = (0.5, 0.5), *, count_overlap: bool = False,
                   threads: int = 0, out: tuple[np.ndarray, np.ndarray] | None = None) -> TexelPass:
    """Find, for each texel of a ``size`` = (H, W) image, the triangle its sample lies in.

    Parameters
    ----------
    uvs : (n, 2) float, internal v-up texture coordinates
    triangles : (m, 3) int
    size : (H, W)
    offset : the sample's position inside each texel, (x, y) in [0, 1), y downwards
        (texel row direction); (0.5, 0.5) is the texel centre.
    count_overlap : count the texels whose sample lies strictly inside two triangles
    threads : threads to use, 0 for all the CPUs
    out : (triangle (H * W,) int32, bary (H * W, 3) float32) to fill instead of new arrays

    Triangles of zero UV area cover nothing.
    """
    h, w = int(size[0]), int(size[1])
    triangle, bary = out if out is not None else (np.empty(h * w, np.int32), np.zeros((h * w, 3), np.float32))
    triangle, bary = triangle.reshape(h, w), bary.reshape(h, w, 3)
    interior = np.zeros((h, w), np.int32) if count_overlap else None
    covered = _native.uv_raster(np.ascontiguousarray(uvs, np.float64), np.ascontiguousarray(triangles, np.int64),
                                offset=(float(offset[0]), float(offset[1])), triangle=triangle, bary=bary,
                                count=interior, count_eps=INTERIOR_EPS, threads=threads)
    overlapping = int(np.count_nonzero(interior >= 2)) if count_overlap else 0
    return TexelPass(triangle.reshape(-1), bary.reshape(-1, 3), overlapping, covered)


def rasterize_samples(uvs: np.ndarray, triangles: np.ndarray, size: tuple[int, int],
                      offset: tuple[float, float] = (0.5, 0.5)) -> TexelSamples:
    """:func:`rasterize_pass` as a list of the covered texels, in texel order."""
    ps = rasterize_pass(uvs, triangles, size, offset, count_overlap=True)
    texel = np.flatnonzero(ps.triangle >= 0)
    return TexelSamples(texel, ps.triangle[texel].astype(np.int64), ps.bary[texel], ps.overlapping)
