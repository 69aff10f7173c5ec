"""Texel-coverage rasteriser used to check UV atlases for overlap (C, in ``bumpkit/csrc/uvraster.c``).

Imported only when an atlas is checked.
"""

import numpy as np

from .. import _native


def raster(uv, tris, count):
    """Add to ``count[y, x]`` the number of triangles covering each texel centre.

    uv : (n, 2) float64 in texel units (u * width, v * height); tris : (m, 3) int64
    indices into uv; count : (height, width) integer array, updated in place. The
    centre of texel (y, x) is (x + 0.5, y + 0.5); it counts for a triangle when all
    three barycentric weights exceed 1e-9 (so centres on a shared edge count for
    neither triangle). Triangles of zero signed area are skipped.
    """
    uv = np.ascontiguousarray(uv, dtype=np.float64)     # the C checks the shapes
    tris = np.ascontiguousarray(tris, dtype=np.int64)
    if count.ndim != 2:
        raise ValueError(f"raster: count must be 2-D, got shape {count.shape}")
    h, w = count.shape
    direct = count.dtype == np.int32 and count.flags.c_contiguous and count.flags.writeable
    target = count if direct else np.zeros((h, w), np.int32)
    _native.uv_raster(uv, tris, target)
    if not direct:
        count += target
