"""Texel coverage of a UV layout: how many triangles cover each texel centre.

The atlas checks use it (an unwrap's overlap, :mod:`bumpkit.verify.relief`'s masks). The
rasteriser is the bake's own (``bumpkit/csrc/texels.c``, one for the package), counting
the triangles at each texel centre instead of keeping the first.
"""

from __future__ import annotations

import numpy as np

from .. import _native


def rasterize_coverage(uvs: np.ndarray, triangles: np.ndarray, width: int, height: int) -> np.ndarray:
    """(height, width) int32: how many triangles cover each texel centre (strictly inside).

    Parameters
    ----------
    uvs : (n, 2) float, texture coordinates (u, v) in [0, 1] across the image
    triangles : (m, 3) int, indices into uvs
    width, height : the image in texels

    Notes
    -----
    Texel (i, j) has its centre at u = (j + 0.5) / width, v = (i + 0.5) / height (v-up or
    v-down alike: the count does not depend on it). A centre counts for a triangle when
    all three barycentric weights exceed ``bumpkit._native.RASTER_EDGE_EPS`` (1e-9), so
    centres on a shared edge count for neither triangle and neighbours never count
    twice: on a valid atlas no texel is covered twice. Triangles of zero area cover nothing.
    """
    count = np.zeros((int(height), int(width)), dtype=np.int32)
    _native.uv_raster(np.ascontiguousarray(uvs, dtype=np.float64), np.ascontiguousarray(triangles, dtype=np.int64),
                      flip=False, count=count, count_eps=_native.RASTER_EDGE_EPS)
    return count
