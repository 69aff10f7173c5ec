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

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _corner_of(tw, t, vid):
    if tw[t, 0] == vid:
        return 0
    if tw[t, 1] == vid:
        return 1
    return 2


@numba.njit(cache=True, nogil=True, error_model="numpy")
def build_groups(tw, nb, good, with_any, orient):
    """Assign every reachable corner to a group.

    ``orient`` is updated in place for "group with any" triangles.

    Returns
    -------
    corner_group : (m, 3) int64, -1 for corners in no group
    group_vertex : (G,) int64 welded id of each group
    group_orient : (G,) bool
    group_start : (G + 1,) int64 offsets into ``members``
    members : (sum of group sizes,) int64 triangle ids
    """
    m = tw.shape[0]
    cap = 3 * good.shape[0]
    corner_group = np.full((m, 3), -1, np.int64)
    group_vertex = np.empty(cap, np.int64)
    group_orient = np.empty(cap, np.bool_)
    group_start = np.empty(cap + 1, np.int64)
    members = np.empty(cap, np.int64)
    stack = np.empty(2 * cap + 2, np.int64)
    ng = 0
    off = 0
    for f in good:
        if with_any[f]:
            continue
        for i in range(3):
            if corner_group[f, i] != -1:
                continue
            g = ng
            ng += 1
            vid = tw[f, i]
            go = orient[f]
            group_vertex[g] = vid
            group_orient[g] = go
            group_start[g] = off
            members[off] = f
            off += 1
            corner_group[f, i] = g
            sp = 0
            # right first so that the left neighbour is expanded first, as in the reference
            if nb[f, (i + 2) % 3] >= 0:
                stack[sp] = nb[f, (i + 2) % 3]
                sp += 1
            if nb[f, i] >= 0:
                stack[sp] = nb[f, i]
                sp += 1
            while sp > 0:
                sp -= 1
                t = stack[sp]
                c = _corner_of(tw, t, vid)
                if corner_group[t, c] != -1:
                    continue
                if with_any[t] and corner_group[t, 0] == -1 and corner_group[t, 1] == -1 \
                        and corner_group[t, 2] == -1:
                    orient[t] = go
                if orient[t] != go:
                    continue
                members[off] = t
                off += 1
                corner_group[t, c] = g
                if nb[t, (c + 2) % 3] >= 0:
                    stack[sp] = nb[t, (c + 2) % 3]
                    sp += 1
                if nb[t, c] >= 0:
                    stack[sp] = nb[t, c]
                    sp += 1
    group_start[ng] = off
    return (corner_group, group_vertex[:ng].copy(), group_orient[:ng].copy(),
            group_start[:ng + 1].copy(), members[:off].copy())
