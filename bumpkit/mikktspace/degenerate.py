"""Stage 6: frames for degenerate triangles (reference ``DegenEpilogue``).

A triangle with two bitwise-equal corner positions took part in nothing so far.
Each of its corners copies the frame (tangent, bitangent, orientation) of the first
corner, in triangle then corner order over the non-degenerate triangles, that has
the same welded id. A corner with no such twin keeps the default frame
(T = (1, 0, 0), w = -1); bumpkit repairs those afterwards (:mod:`bumpkit.tangents`).
Quads are not involved: bumpkit feeds triangles only.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, error_model="numpy")
def copy_degenerate(tw, good, degenerate_list, n_ids, tangent, bitangent, orient, reached):
    """Fill the corners of degenerate triangles in place."""
    if degenerate_list.shape[0] == 0:
        return
    first = np.full(n_ids, -1, np.int64)
    for f in good:
        for k in range(3):
            v = tw[f, k]
            if first[v] < 0:
                first[v] = 3 * f + k
    for f in degenerate_list:
        for k in range(3):
            j = first[tw[f, k]]
            if j < 0:
                continue
            src_f = j // 3
            src_k = j % 3
            for d in range(3):
                tangent[f, k, d] = tangent[src_f, src_k, d]
                bitangent[f, k, d] = bitangent[src_f, src_k, d]
            orient[f, k] = orient[src_f, src_k]
            reached[f, k] = reached[src_f, src_k]
