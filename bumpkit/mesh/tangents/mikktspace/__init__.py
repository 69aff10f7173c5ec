"""A port of the MikkTSpace reference tangent generator (mikktspace.c, M. S. Mikkelsen).

:func:`corner_frames` runs the reference algorithm in one call into C
(``bumpkit._native.mikktspace``); its six stages are one C file each in
``bumpkit/csrc/mikktspace/``, named after the reference functions they port and run
in this order:

1. ``welding.c``     corners with equal position, normal and UV are one vertex
   (``GenerateSharedVerticesIndexList``)
2. ``triangles.c``   per-triangle tangent directions, orientation, health flags
   (``InitTriInfo``)
3. ``neighbors.c``   triangles matched across shared welded edges (``BuildNeighborsFast``)
4. ``groups.c``      groups of same-orientation triangles around each vertex
   (``Build4RuleGroups``)
5. ``tspace.c``      angle-weighted projected sums per group (``GenerateTSpaces``)
6. ``degenerate.c``  degenerate triangles copy a frame from a healthy twin corner
   (``DegenEpilogue``)

Each file's header explains its stage; ``mikktspace.h`` gives their interfaces and
``mikktspace.c`` the driver. It reproduces ``genTangSpaceDefault`` on a triangle list
(the default 180 degree threshold, no quads), including its float32 arithmetic, its
weld order and the quirks of its edge sort, so on every mesh in the test suite its
raw output equals the reference's bit for bit (tests/test_mikktspace.py). That raw
output keeps the reference's defaults and zero vectors;
:mod:`bumpkit.mesh.tangents.compute` turns those into valid frames. The stages
compute in float arithmetic as the reference does; the weld, the edge pairing and
the per-group sums run on all cores.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .... import _native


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


#: The six stages in run order, as :func:`corner_frames` times them.
STAGES = ("weld", "triangles", "neighbors", "groups", "tspace", "degenerate")


def corner_frames(positions: np.ndarray, normals: np.ndarray, uvs: np.ndarray,
                  triangles: np.ndarray, *, stage_seconds: np.ndarray | None = None
                  ) -> MikkFrames:
    """Run the reference algorithm on an indexed triangle mesh.

    Parameters
    ----------
    positions, normals : (n, 3) float32
    uvs : (n, 2) float32
    triangles : (m, 3) integer, indices < n

    The result is what the reference returns for the unindexed corner list
    ``positions[triangles]`` etc.; arrays are assumed validated (finite, in range;
    :func:`bumpkit.mesh.tangents.compute_tangents` validates them).
    ``stage_seconds``, a (6,) float64 array, receives the wall time of each stage
    (in :data:`STAGES` order) for profiling. Meshes of more than 2**29 triangles or
    2**31 vertices raise ValueError (the reference names corners by an int).
    """
    P = np.ascontiguousarray(positions, dtype=np.float32)
    N = np.ascontiguousarray(normals, dtype=np.float32)
    UV = np.ascontiguousarray(uvs, dtype=np.float32)
    tri = np.ascontiguousarray(triangles, dtype=np.int64)
    m = tri.shape[0] if tri.ndim == 2 else 0
    fr = MikkFrames(tangent=np.empty((m, 3, 3), np.float32),
                    bitangent=np.empty((m, 3, 3), np.float32),
                    orient=np.empty((m, 3), np.bool_), reached=np.empty((m, 3), np.bool_),
                    welded=np.empty((m, 3), np.int64), degenerate=np.empty(m, np.bool_))
    _native.mikktspace(P, N, UV, tri, **fr._asdict(), stage_seconds=stage_seconds)
    return fr
