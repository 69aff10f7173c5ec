"""Stage 6: frames for degenerate triangles (reference ``DegenEpilogue``).

A triangle with two bitwise-equal corner positions took part in nothing so far.
Each of its corners copies the frame (tangent, bitangent, orientation) of the first
corner, in triangle then corner order over the non-degenerate triangles, that has
the same welded id. A corner with no such twin keeps the default frame
(T = (1, 0, 0), w = -1); bumpkit repairs those afterwards (:mod:`bumpkit.mesh.tangents.compute`).
Quads are not involved: bumpkit feeds triangles only.
"""

from __future__ import annotations

import numpy as np

from .... import _native


def copy_degenerate(tw, good, degenerate_list, n_ids, tangent, bitangent, orient, reached):
    """Fill the corners of degenerate triangles in place.

    tw : (m, 3) int64 welded ids (< n_ids); good, degenerate_list : int64 triangle ids;
    tangent, bitangent : (m, 3, 3) float32; orient, reached : (m, 3) bool (all C-contiguous).
    """
    if len(degenerate_list) == 0:
        return
    good = np.ascontiguousarray(good, dtype=np.int64)
    degenerate_list = np.ascontiguousarray(degenerate_list, dtype=np.int64)
    _native.copy_degenerate(tw, good, degenerate_list, int(n_ids), tangent, bitangent,
                                orient, reached, tw.shape[0], len(good), len(degenerate_list))
