"""Stage 1: weld corners whose position, normal and UV are equal.

MikkTSpace runs on an unindexed corner list and first merges corners whose position,
normal and texture coordinate compare equal with float ``==``
(``GenerateSharedVerticesIndexList``). Only welded corners can share an edge, so the
weld decides the connectivity every later stage sees: corners that differ in any
attribute (a UV seam, a hard edge) never join a group.

Which corner of a welded class names the class matters too: the neighbour stage
sorts edges by these names, and the reference's edge sort leaves its last run
unsorted (see :mod:`.neighbors`), so the names decide which edges pair there. This
module therefore reproduces the reference's weld exactly: the corners are bucketed
into 2048 cells along the longest axis of their bounding box (``FindGridCell``),
each cell is split recursively at the middle of its own longest axis
(``MergeVertsFast``, an in-place partition), and in each leaf every corner takes
the name of the first equal corner before it in the leaf's order.
"""

from __future__ import annotations

import numpy as np

from .... import _native


def reference_weld(P, N, UV, flat):
    """Welded name of every corner, exactly as the reference computes it.

    Parameters
    ----------
    P, N : (n, 3) float32 vertex positions and normals; UV : (n, 2) float32
    flat : (c,) int64 vertex of each corner (c = 3 m, corner 3 f + k), < n

    Returns
    -------
    wid : (c,) int64, the corner that names each corner's class (wid[wid] == wid)

    The bounding box and the cell table are built over 16 fixed chunks of corners
    and the cells are merged in parallel; cells are independent, so the result
    does not depend on the number of threads. A very large mixed leaf (many
    corners at one position) is grouped by a hash of the vertex's float bits
    (-0.0 hashed as +0.0) in O(k log k) instead of the reference's O(k^2) scan.
    """
    P = np.ascontiguousarray(P, dtype=np.float32)
    N = np.ascontiguousarray(N, dtype=np.float32)
    UV = np.ascontiguousarray(UV, dtype=np.float32)
    flat = np.ascontiguousarray(flat, dtype=np.int64)
    if P.ndim != 2 or P.shape[1] != 3 or N.ndim != 2 or N.shape[1] != 3 \
            or UV.ndim != 2 or UV.shape[1] != 2 or flat.ndim != 1:
        raise ValueError("expected (n, 3) positions and normals, (n, 2) uvs, (c,) corners")
    n = min(P.shape[0], N.shape[0], UV.shape[0])
    wid = np.empty(flat.shape[0], np.int64)
    _native.mikk_weld(P, N, UV, flat, wid, n, flat.shape[0])
    return wid


def weld_corners(positions, normals, uvs, triangles):
    """Welded names per corner.

    Returns
    -------
    wc : (m, 3) int64, the naming corner (3 f + k) of each corner's class
    wv : (m, 3) int64, the vertex of that naming corner: equal ids <=> welded, and
        usable to look up the class's position, normal and UV
    """
    flat = np.ascontiguousarray(triangles.reshape(-1), dtype=np.int64)
    wid = reference_weld(positions, normals, uvs, flat)
    wc = wid.reshape(-1, 3)
    return wc, flat[wc]
