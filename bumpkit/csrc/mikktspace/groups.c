/* Stage 4 kernel: groups of triangles around each welded vertex, the reference's
 * "4 rules" (see groups.py). An explicit stack replaces the reference's recursion. */
#include "bk.h"

static inline int corner_of(const int64_t *tw, int64_t t, int64_t vid)
{
    if (tw[3 * t] == vid)
        return 0;
    if (tw[3 * t + 1] == vid)
        return 1;
    return 2;
}

/* corner_group arrives filled with -1; group_vertex, group_orient, members hold
 * 3 g entries and group_start 3 g + 1. Sets *n_groups and *n_members; returns 0,
 * or -1 when out of memory. */
static int build_groups(const int64_t *tw, const int64_t *nb, const int64_t *good, int64_t g,
                        const bool *with_any, bool *orient, int64_t *corner_group,
                        int64_t *group_vertex, bool *group_orient, int64_t *group_start,
                        int64_t *members, int64_t *n_groups, int64_t *n_members)
{
    int64_t cap = 3 * g;
    int64_t *stack = (int64_t *)malloc((size_t)(2 * cap + 2) * sizeof(int64_t));
    if (stack == NULL)
        return -1;
    int64_t ng = 0, off = 0;
    for (int64_t r = 0; r < g; r++) {
        int64_t f = good[r];
        if (with_any[f])
            continue;
        for (int i = 0; i < 3; i++) {
            if (corner_group[3 * f + i] != -1)
                continue;
            int64_t grp = ng++;
            int64_t vid = tw[3 * f + i];
            bool go = orient[f];
            group_vertex[grp] = vid;
            group_orient[grp] = go;
            group_start[grp] = off;
            members[off++] = f;
            corner_group[3 * f + i] = grp;
            int64_t sp = 0;
            /* right first so that the left neighbour is expanded first, as in the reference */
            if (nb[3 * f + (i + 2) % 3] >= 0)
                stack[sp++] = nb[3 * f + (i + 2) % 3];
            if (nb[3 * f + i] >= 0)
                stack[sp++] = nb[3 * f + i];
            while (sp > 0) {
                int64_t t = stack[--sp];
                int c = corner_of(tw, t, vid);
                if (corner_group[3 * t + c] != -1)
                    continue;
                if (with_any[t] && corner_group[3 * t] == -1 && corner_group[3 * t + 1] == -1 &&
                    corner_group[3 * t + 2] == -1)
                    orient[t] = go;
                if (orient[t] != go)
                    continue;
                members[off++] = t;
                corner_group[3 * t + c] = grp;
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

static PyObject *py_build_groups(PyObject *self, PyObject *args)
{
    PyObject *o_tw, *o_nb, *o_good, *o_any, *o_orient, *o_cg, *o_gv, *o_go, *o_gs, *o_mem;
    Py_ssize_t m, g;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOOnn", &o_tw, &o_nb, &o_good, &o_any, &o_orient, &o_cg,
                          &o_gv, &o_go, &o_gs, &o_mem, &m, &g))
        return NULL;
    bk_args a = {.n = 0};
    const int64_t *tw = bk_in(&a, o_tw, BK_I64, 3 * m, "tw");
    const int64_t *nb = tw ? bk_in(&a, o_nb, BK_I64, 3 * m, "nb") : NULL;
    const int64_t *good = nb ? bk_in(&a, o_good, BK_I64, g, "good") : NULL;
    const bool *with_any = good ? bk_in(&a, o_any, BK_BOOL, m, "with_any") : NULL;
    bool *orient = with_any ? bk_out(&a, o_orient, BK_BOOL, m, "orient") : NULL;
    int64_t *corner_group = orient ? bk_out(&a, o_cg, BK_I64, 3 * m, "corner_group") : NULL;
    int64_t *group_vertex = corner_group ? bk_out(&a, o_gv, BK_I64, 3 * g, "group_vertex") : NULL;
    bool *group_orient = group_vertex ? bk_out(&a, o_go, BK_BOOL, 3 * g, "group_orient") : NULL;
    int64_t *group_start = group_orient ? bk_out(&a, o_gs, BK_I64, 3 * g + 1, "group_start") : NULL;
    int64_t *members = group_start ? bk_out(&a, o_mem, BK_I64, 3 * g, "members") : NULL;
    if (members == NULL) {
        bk_release(&a);
        return NULL;
    }
    int rc;
    int64_t ng = 0, off = 0;
    Py_BEGIN_ALLOW_THREADS
    rc = build_groups(tw, nb, good, g, with_any, orient, corner_group, group_vertex, group_orient,
                      group_start, members, &ng, &off);
    Py_END_ALLOW_THREADS
    if (bk_status(&a, rc, NULL, NULL) != 0)
        return NULL;
    return Py_BuildValue("LL", (long long)ng, (long long)off);
}

PyMethodDef bk_groups_methods[] = {
    {"build_groups", py_build_groups, METH_VARARGS,
     "build_groups(tw, nb, good, with_any, orient, corner_group, group_vertex, group_orient,"
     " group_start, members, m, g) -> (n_groups, n_members)"},
    {NULL, NULL, 0, NULL}};
