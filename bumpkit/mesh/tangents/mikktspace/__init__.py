"""A port of the MikkTSpace reference tangent generator (mikktspace.c, M. S. Mikkelsen).

One module per stage of the reference algorithm, run in this order by
:func:`corner_frames`:

1. :mod:`.welding`     corners with equal position, normal and UV are one vertex
2. :mod:`.triangles`   per-triangle tangent directions, orientation, health flags
3. :mod:`.neighbors`   triangles matched across shared welded edges
4. :mod:`.groups`      groups of same-orientation triangles around each vertex
5. :mod:`.tspace`      angle-weighted projected sums per group
6. :mod:`.degenerate`  degenerate triangles copy a frame from a healthy twin corner

It reproduces ``genTangSpaceDefault`` on a triangle list (the default 180 degree
threshold, no quads), including its float32 arithmetic, its weld order and the
quirks of its edge sort, so on every mesh in the test suite its raw output equals
the reference's bit for bit (tests/test_mikktspace.py). That raw output keeps the
reference's defaults and zero vectors; :mod:`bumpkit.mesh.tangents.compute` turns those into
valid frames. Each stage's loops are C (``bumpkit/csrc/mikktspace/NAME.c``, in ``bumpkit._native``,
in float arithmetic as the reference's); the weld, the edge pairing and the
per-group sums run on all cores.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from .degenerate import copy_degenerate
from .groups import build_groups
from .neighbors import build_neighbors
from .triangles import triangle_info
from .tspace import eval_tspaces
from .welding import weld_corners


class MikkFrames(NamedTuple):
    """Raw per-corner output of the reference algorithm.

    tangent, bitangent : (m, 3, 3) float32 (may be zero or the (1,0,0)/(0,1,0) default)
    orient : (m, 3) bool, the reference's w > 0
    reached : (m, 3) bool, False where the reference left the default frame
    welded : (m, 3) int64 welded vertex of each corner (equal ids: welded corners)
    degenerate : (m,) bool, triangles with two equal corner positions
    """

    tangent: np.ndarray
    bitangent: np.ndarray
    orient: np.ndarray
    reached: np.ndarray
    welded: np.ndarray
    degenerate: np.ndarray


def corner_frames(positions: np.ndarray, normals: np.ndarray, uvs: np.ndarray,
                  triangles: np.ndarray) -> MikkFrames:
    """Run the reference algorithm on an indexed triangle mesh.

    Parameters
    ----------
    positions, normals : (n, 3) float32
    uvs : (n, 2) float32
    triangles : (m, 3) integer, indices < n

    The result is what the reference returns for the unindexed corner list
    ``positions[triangles]`` etc.; arrays are assumed validated (finite, in range).
    """

    P = np.ascontiguousarray(positions, dtype=np.float32)
    N = np.ascontiguousarray(normals, dtype=np.float32)
    UV = np.ascontiguousarray(uvs, dtype=np.float32)
    tri = np.ascontiguousarray(triangles, dtype=np.int64)
    n = P.shape[0]
    wc, tw = weld_corners(P, N, UV, tri)
    degenerate, with_any, orient_t, vOs, vOt = triangle_info(P, UV, tw)
    good = np.flatnonzero(~degenerate)
    nb = build_neighbors(tw, wc, good, n)
    _, group_vertex, group_orient, group_start, members = build_groups(
        tw, nb, good, with_any, orient_t)
    tangent, bitangent, orient, reached = eval_tspaces(
        P, N, tw, vOs, vOt, with_any, group_vertex, group_orient, group_start, members)
    copy_degenerate(tw, good, np.flatnonzero(degenerate), n, tangent, bitangent, orient,
                    reached)
    return MikkFrames(tangent, bitangent, orient, reached, tw, degenerate)
