/* The MikkTSpace port's one entry point: all six stages in one call, GIL released.
 *
 * mikktspace(positions, normals, uvs, triangles, *, tangent, bitangent, orient,
 *            reached, welded, degenerate) -> None
 *
 *   positions, normals : (n, 3) float32      uvs : (n, 2) float32
 *   triangles          : (m, 3) int64, every index < n (IndexError otherwise)
 *   tangent, bitangent : (m, 3, 3) float32   written: the raw per-corner frame
 *   orient, reached    : (m, 3) bool         written: the reference's w > 0; a group
 *                                            (or a degenerate twin) set the frame
 *   welded             : (m, 3) int64        written: welded vertex of each corner
 *   degenerate         : (m,) bool           written: two equal corner positions
 *   stage_seconds      : (6,) float64, optional: written: wall time of each stage
 *                                            (for tools/bench_tangents.py's profile)
 *
 * The intermediate arrays (welded names, per-triangle data, neighbours, groups)
 * live in C memory for the length of the call. The stages are in this folder, one
 * file each (mikktspace.h); their order and data flow are the reference's
 * genTangSpace. */
/* mikktspace.h (so Python.h) first: Python.h sets the feature macros, and a system
 * header included before it hides MADV_HUGEPAGE from bk_hint_huge */
#include "mikktspace.h"

#include <math.h>

typedef struct {
    const float *P, *N, *UV;
    const int64_t *tri;
    int64_t n, m;
    float *tangent, *bitangent;
    bool *orient, *reached, *degenerate;
    int64_t *tw;
    double *seconds; /* (6,) stage wall times, or NULL */
} mikk_io;

#include <time.h>

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* stage k ended now: its time since the previous mark */
static void mark_stage(const mikk_io *io, int k, double *last)
{
    if (io->seconds == NULL)
        return;
    double t = now_seconds();
    io->seconds[k] = t - *last;
    *last = t;
}

static void fill_i64(int64_t *a, int64_t count, int64_t value)
{
    for (int64_t i = 0; i < count; i++)
        a[i] = value;
}

static int run_stages(const mikk_io *io)
{
    const int64_t n = io->n, m = io->m, c = 3 * m;
    int rc = BK_NO_MEMORY;
    int64_t *wc = mikk_alloc(c, sizeof(int64_t), false);
    bool *with_any = mikk_alloc(m, sizeof(bool), false);
    bool *orient_t = mikk_alloc(m, sizeof(bool), true);
    float *vOs = mikk_alloc(c, sizeof(float), true);
    float *vOt = mikk_alloc(c, sizeof(float), true);
    int64_t *good = mikk_alloc(m, sizeof(int64_t), false);
    int64_t *degen = mikk_alloc(m, sizeof(int64_t), false);
    double last = io->seconds != NULL ? now_seconds() : 0.0;
    if (io->seconds != NULL)
        for (int k = 0; k < 6; k++)
            io->seconds[k] = 0.0;
    int64_t *nb = NULL, *group_vertex = NULL, *group_start = NULL;
    bool *grouped = NULL;
    int64_t *members = NULL;
    bool *group_orient = NULL;
    if (!wc || !with_any || !orient_t || !vOs || !vOt || !good || !degen)
        goto done;

    /* 1. weld: wc names each corner's class by a corner, tw by that corner's vertex */
    /* tangent and bitangent are written from stage 5 on: scratch until then */
    const mikk_scratch scratch = mikk_scratch_of(io->tangent, (size_t)(9 * m) * sizeof(float),
                                                 io->bitangent, (size_t)(9 * m) * sizeof(float));
    if ((rc = mikk_weld(io->P, io->N, io->UV, io->tri, wc, io->tw, n, c, scratch)) != 0)
        goto done;
    mark_stage(io, 0, &last);

    /* 2. per-triangle data */
    memset(io->degenerate, 0, (size_t)m * sizeof(bool));
    memset(with_any, 1, (size_t)m * sizeof(bool));
    mikk_triangle_info(io->P, io->UV, io->tw, m, io->degenerate, with_any, orient_t, vOs, vOt);
    int64_t g = 0, n_degen = 0;
    for (int64_t f = 0; f < m; f++) {
        if (io->degenerate[f])
            degen[n_degen++] = f;
        else
            good[g++] = f;
    }
    mark_stage(io, 1, &last);

    /* 3. neighbours across welded edges */
    rc = BK_NO_MEMORY;
    if ((nb = mikk_alloc(c, sizeof(int64_t), false)) == NULL)
        goto done;
    fill_i64(nb, c, -1);
    if (g > 0 && (rc = mikk_build_neighbors(io->tw, wc, good, g, n, nb, scratch)) != 0)
        goto done;
    mark_stage(io, 2, &last);

    /* 4. vertex groups (capacity 3 g; the unwritten tails are never touched) */
    rc = BK_NO_MEMORY;
    grouped = mikk_alloc(c, sizeof(bool), true);
    group_vertex = mikk_alloc(3 * g, sizeof(int64_t), false);
    group_orient = mikk_alloc(3 * g, sizeof(bool), false);
    group_start = mikk_alloc(3 * g + 1, sizeof(int64_t), false);
    members = mikk_alloc(3 * g, sizeof(int64_t), false);
    if (!grouped || !group_vertex || !group_orient || !group_start || !members)
        goto done;
    int64_t n_groups = 0, n_members = 0;
    if ((rc = mikk_build_groups(io->tw, nb, good, g, with_any, orient_t, grouped,
                                group_vertex, group_orient, group_start, members, &n_groups,
                                &n_members)) != 0)
        goto done;
    free(nb);
    free(grouped);
    nb = NULL;
    grouped = NULL;
    mark_stage(io, 3, &last);

    /* 5. one frame per group */
    memset(io->orient, 0, (size_t)c * sizeof(bool));
    memset(io->reached, 0, (size_t)c * sizeof(bool));
    tspace_args A = {.P = io->P, .N = io->N, .vOs = vOs, .vOt = vOt, .tw = io->tw,
                     .group_vertex = group_vertex, .group_start = group_start,
                     .members = members, .with_any = with_any, .group_orient = group_orient,
                     .tangent = io->tangent, .bitangent = io->bitangent, .orient = io->orient,
                     .reached = io->reached};
    if ((rc = mikk_eval_tspaces(&A, m, n_groups)) != 0)
        goto done;
    mark_stage(io, 4, &last);

    /* 6. degenerate triangles copy a twin's frame */
    if (n_degen > 0)
        rc = mikk_copy_degenerate(io->tw, good, g, degen, n_degen, n, io->tangent, io->bitangent,
                                  io->orient, io->reached);
    mark_stage(io, 5, &last);
done:
    free(wc);
    free(with_any);
    free(orient_t);
    free(vOs);
    free(vOt);
    free(good);
    free(degen);
    free(nb);
    free(grouped);
    free(group_vertex);
    free(group_orient);
    free(group_start);
    free(members);
    return rc;
}

/* Index of the first non-finite value of x[0:count], or -1. The welding stage orders
 * vertices by position: with an infinity or NaN among them its comparisons are not an
 * order and the stage never ends, so such input is refused at the entry point. */
static Py_ssize_t first_non_finite(const float *x, Py_ssize_t count)
{
    for (Py_ssize_t i = 0; i < count; i++)
        if (!isfinite(x[i]))
            return i;
    return -1;
}

static PyObject *py_mikktspace(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"positions", "normals", "uvs", "triangles", "tangent", "bitangent",
                             "orient", "reached", "welded", "degenerate", "stage_seconds", NULL};
    PyObject *o_P, *o_N, *o_UV, *o_tri, *out[6] = {NULL, NULL, NULL, NULL, NULL, NULL};
    PyObject *o_sec = Py_None;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOOO|$OOOOOOO", kwlist, &o_P, &o_N, &o_UV,
                                     &o_tri, &out[0], &out[1], &out[2], &out[3], &out[4], &out[5],
                                     &o_sec) ||
        !bk_required(out, (const char *const *)kwlist + 4, 6, "mikktspace"))
        return NULL;
    PyObject *o_t = out[0], *o_b = out[1], *o_o = out[2], *o_r = out[3], *o_w = out[4], *o_d = out[5];
    bk_args a = {.n = 0};
    mikk_io io = {.seconds = NULL};
    Py_ssize_t s[2];
    if (!(io.P = bk_array(&a, o_P, BK_F32, 0, "positions", 2, BK_SHAPE(BK_ANY, 3), s)))
        goto fail;
    io.n = s[0];
    if (!(io.tri = bk_array(&a, o_tri, BK_I64, 0, "triangles", 2, BK_SHAPE(BK_ANY, 3), s)))
        goto fail;
    io.m = s[0];
    const Py_ssize_t n = io.n, m = io.m;
    if (m > MIKK_MAX_TRIANGLES || n > MIKK_MAX_VERTICES) {
        PyErr_Format(PyExc_ValueError, "mikktspace: %zd triangles and %zd vertices: at most 2^29 "
                     "triangles and 2^31 vertices (the reference's int indices)", m, n);
        goto fail;
    }
    if (!(io.N = bk_array(&a, o_N, BK_F32, 0, "normals", 2, BK_SHAPE(n, 3), NULL)) ||
        !(io.UV = bk_array(&a, o_UV, BK_F32, 0, "uvs", 2, BK_SHAPE(n, 2), NULL)) ||
        !(io.tangent = bk_array(&a, o_t, BK_F32, 1, "tangent", 3, BK_SHAPE(m, 3, 3), NULL)) ||
        !(io.bitangent = bk_array(&a, o_b, BK_F32, 1, "bitangent", 3, BK_SHAPE(m, 3, 3), NULL)) ||
        !(io.orient = bk_array(&a, o_o, BK_BOOL, 1, "orient", 2, BK_SHAPE(m, 3), NULL)) ||
        !(io.reached = bk_array(&a, o_r, BK_BOOL, 1, "reached", 2, BK_SHAPE(m, 3), NULL)) ||
        !(io.tw = bk_array(&a, o_w, BK_I64, 1, "welded", 2, BK_SHAPE(m, 3), NULL)) ||
        !(io.degenerate = bk_array(&a, o_d, BK_BOOL, 1, "degenerate", 1, BK_SHAPE(m), NULL)) ||
        (o_sec != Py_None &&
         !(io.seconds = bk_array(&a, o_sec, BK_F64, 1, "stage_seconds", 1, BK_SHAPE(6), NULL))))
        goto fail;
    const struct { const float *x; Py_ssize_t count; const char *name; } finite[] = {
        {io.P, 3 * n, "positions"}, {io.N, 3 * n, "normals"}, {io.UV, 2 * n, "uvs"}};
    for (int k = 0; k < 3; k++) {
        Py_ssize_t bad = first_non_finite(finite[k].x, finite[k].count);
        if (bad >= 0) {
            PyErr_Format(PyExc_ValueError, "mikktspace: %s contain NaN or Inf (vertex %zd)", finite[k].name,
                         bad / (k == 2 ? 2 : 3));
            goto fail;
        }
    }
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = run_stages(&io);
    Py_END_ALLOW_THREADS
    if (bk_status(&a, rc, PyExc_IndexError, "triangle index out of range") != 0)
        return NULL;
    Py_RETURN_NONE;
fail:
    bk_release(&a);
    return NULL;
}

PyMethodDef bk_mikktspace_methods[] = {
    {"mikktspace", (PyCFunction)(void (*)(void))py_mikktspace, METH_VARARGS | METH_KEYWORDS,
     "mikktspace(positions, normals, uvs, triangles, *, tangent, bitangent, orient, reached, "
     "welded, degenerate[, stage_seconds]): the reference's genTangSpaceDefault on a triangle list, into the "
     "six output arrays"},
    {NULL, NULL, 0, NULL}};
