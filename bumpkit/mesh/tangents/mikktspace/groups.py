"""Stage 4: groups of triangles around each welded vertex (the reference's "4 rules").

Reference ``Build4RuleGroups`` / ``AssignRecur``: visiting triangles in order and
their corners in order, every corner of a healthy triangle not yet in a group starts
one, keyed by the corner's welded id and the triangle's orientation flag. The group
grows across the two edges of each member that touch the vertex, into neighbours
with the same orientation. A "group with any" triangle joins the first group that
reaches it while none of its corners is grouped yet, taking that group's
orientation (the reference's one order dependency), and otherwise only groups of
its own orientation. Vertices therefore split at mirror seams (orientation changes)
and where the fan around a vertex is broken by a seam or a non-manifold edge.

Which triangles a group reaches does not depend on traversal order (each member is
tested once, against state that only earlier groups changed), so an explicit stack
replaces the reference's recursion.
"""

from __future__ import annotations

import numpy as np

from .... import _native


def build_groups(tw, nb, good, with_any, orient):
    """Assign every reachable corner to a group.

    ``orient`` ((m,) bool, C-contiguous) is updated in place for "group with any"
    triangles.

    Returns
    -------
    corner_group : (m, 3) int64, -1 for corners in no group
    group_vertex : (G,) int64 welded id of each group
    group_orient : (G,) bool
    group_start : (G + 1,) int64 offsets into ``members``
    members : (sum of group sizes,) int64 triangle ids
    """
    tw = np.ascontiguousarray(tw, dtype=np.int64)
    nb = np.ascontiguousarray(nb, dtype=np.int64)
    good = np.ascontiguousarray(good, dtype=np.int64)
    with_any = np.ascontiguousarray(with_any, dtype=np.bool_)
    m = tw.shape[0]
    cap = 3 * len(good)
    corner_group = np.full((m, 3), -1, np.int64)
    group_vertex = np.empty(cap, np.int64)
    group_orient = np.empty(cap, np.bool_)
    group_start = np.empty(cap + 1, np.int64)
    members = np.empty(cap, np.int64)
    ng, off = _native.build_groups(tw, nb, good, with_any, orient, corner_group, group_vertex,
                                   group_orient, group_start, members, m, len(good))
    # views, not copies: the unused tails of the capacity-sized buffers were never
    # written, so they hold no memory
    return (corner_group, group_vertex[:ng], group_orient[:ng], group_start[:ng + 1],
            members[:off])
