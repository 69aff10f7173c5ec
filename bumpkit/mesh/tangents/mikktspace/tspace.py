"""Stage 5: one tangent frame per group, from angle-weighted projected directions.

Reference ``GenerateTSpaces`` / ``EvalTspace``. For a group around welded vertex v
with (unit) normal n, each member triangle's vOs and vOt are projected onto the
plane of n and normalised; each healthy member adds them weighted by its corner
angle at v, the angle between its two edges at v projected onto the same plane. The
sums are normalised (a zero sum stays zero: ``NormalizeSafe``). No area or magnitude
weighting.

With the default angular threshold (180 degrees, cos = -1) a member is left out of
another member's sum only when their projected directions are exactly opposite
(cos <= -1 in float32). Groups where that never happens, nearly all of them, are
evaluated once; otherwise each member gets the sum over its own sub-group, as the
reference does. Sums run over members in ascending triangle order, the order of the
reference's sorted member lists, so rounding matches too.
"""

from __future__ import annotations

import numpy as np

from .... import _native


def eval_tspaces(P, N, tw, vOs, vOt, with_any, group_vertex, group_orient, group_start,
                 members):
    """Frame of every grouped corner.

    P, N : (n, 3) float32; tw : (m, 3) int64 welded ids; vOs, vOt : (m, 3) float32;
    with_any : (m,) bool; group_vertex : (g,) int64; group_orient : (g,) bool;
    group_start : (g + 1,) int64 offsets into members (int64 triangle ids).

    Returns
    -------
    tangent, bitangent : (m, 3, 3) float32
        Default (1, 0, 0) and (0, 1, 0) where no group reached the corner, as the
        reference initialises them.
    orient : (m, 3) bool, False (w = -1) where no group reached the corner
    reached : (m, 3) bool
    """
    P = np.ascontiguousarray(P, dtype=np.float32)
    N = np.ascontiguousarray(N, dtype=np.float32)
    tw = np.ascontiguousarray(tw, dtype=np.int64)
    vOs = np.ascontiguousarray(vOs, dtype=np.float32)
    vOt = np.ascontiguousarray(vOt, dtype=np.float32)
    with_any = np.ascontiguousarray(with_any, dtype=np.bool_)
    group_vertex = np.ascontiguousarray(group_vertex, dtype=np.int64)
    group_orient = np.ascontiguousarray(group_orient, dtype=np.bool_)
    group_start = np.ascontiguousarray(group_start, dtype=np.int64)
    members = np.ascontiguousarray(members, dtype=np.int64)
    m = tw.shape[0]
    n_groups = group_vertex.shape[0]
    if group_start.shape[0] != n_groups + 1 or (n_groups and group_start[-1] > len(members)):
        raise ValueError("eval_tspaces: group_start does not match the groups")
    # grouped corners are written once; the rest get the default frame after
    tangent = np.empty((m, 3, 3), np.float32)
    bitangent = np.empty((m, 3, 3), np.float32)
    orient = np.zeros((m, 3), np.bool_)
    reached = np.zeros((m, 3), np.bool_)
    _native.eval_tspaces(P, N, tw, vOs, vOt, with_any, group_vertex, group_orient,
                         group_start, members, tangent, bitangent, orient, reached,
                         P.shape[0], m, n_groups, len(members))
    return tangent, bitangent, orient, reached
