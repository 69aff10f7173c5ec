/* Stage 4: groups of triangles around each welded vertex (the reference's "4 rules").
 *
 * Reference ``Build4RuleGroups`` / ``AssignRecur``: visiting triangles in order and
 * their corners in order, every corner of a healthy triangle not yet in a group starts
 * one, keyed by the corner's welded id and the triangle's orientation flag. The group
 * grows across the two edges of each member that touch the vertex, into neighbours
 * with the same orientation. A "group with any" triangle joins the first group that
 * reaches it while none of its corners is grouped yet, taking that group's
 * orientation (the reference's one order dependency), and otherwise only groups of
 * its own orientation. Vertices therefore split at mirror seams (orientation changes)
 * and where the fan around a vertex is broken by a seam or a non-manifold edge.
 *
 * Which triangles a group reaches does not depend on traversal order (each member is
 * tested once, against state that only earlier groups changed), so an explicit stack
 * replaces the reference's recursion.
 */
#include "mikktspace.h"

static inline int corner_of(const int64_t *tw, int64_t t, int64_t vid)
{
    if (tw[3 * t] == vid)
        return 0;
    if (tw[3 * t + 1] == vid)
        return 1;
    return 2;
}

/* grouped (3 m) arrives false: a corner's flag is set when a group takes it (which
 * group, no later stage asks; a byte a corner keeps the search in cache);
 * group_vertex, group_orient, members (the
 * grouped corners 3 f + k, each group's in the order it reached them) hold
 * 3 g entries and group_start 3 g + 1. Sets *n_groups and *n_members; returns 0,
 * or -1 when out of memory. */
int mikk_build_groups(const int64_t *tw, const int64_t *nb, const int64_t *good, int64_t g,
                        const bool *with_any, bool *orient, bool *grouped,
                        int64_t *group_vertex, bool *group_orient, int64_t *group_start,
                        int64_t *members, int64_t *n_groups, int64_t *n_members)
{
    int64_t cap = 3 * g;
    int64_t *stack = (int64_t *)mikk_alloc(2 * cap + 2, sizeof(int64_t), false);
    if (stack == NULL)
        return -1;
    int64_t ng = 0, off = 0;
    for (int64_t r = 0; r < g; r++) {
        int64_t f = good[r];
        if (with_any[f])
            continue;
        for (int i = 0; i < 3; i++) {
            if (grouped[3 * f + i])
                continue;
            int64_t grp = ng++;
            int64_t vid = tw[3 * f + i];
            bool go = orient[f];
            group_vertex[grp] = vid;
            group_orient[grp] = go;
            group_start[grp] = off;
            members[off++] = 3 * f + i;
            grouped[3 * f + i] = true;
            int64_t sp = 0;
            /* right first so that the left neighbour is expanded first, as in the reference */
            if (nb[3 * f + (i + 2) % 3] >= 0)
                stack[sp++] = nb[3 * f + (i + 2) % 3];
            if (nb[3 * f + i] >= 0)
                stack[sp++] = nb[3 * f + i];
            while (sp > 0) {
                int64_t t = stack[--sp];
                int c = corner_of(tw, t, vid);
                if (grouped[3 * t + c])
                    continue;
                if (with_any[t] && !grouped[3 * t] && !grouped[3 * t + 1] && !grouped[3 * t + 2])
                    orient[t] = go;
                if (orient[t] != go)
                    continue;
                members[off++] = 3 * t + c;
                grouped[3 * t + c] = true;
                if (nb[3 * t + (c + 2) % 3] >= 0)
                    stack[sp++] = nb[3 * t + (c + 2) % 3];
                if (nb[3 * t + c] >= 0)
                    stack[sp++] = nb[3 * t + c];
            }
        }
    }
    group_start[ng] = off;
    free(stack);
    *n_groups = ng;
    *n_members = off;
    return 0;
}
