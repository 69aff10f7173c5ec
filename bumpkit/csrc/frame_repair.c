/* Frame repair kernels: raw per-corner tangents -> valid glTF tangents (see
 * frame_repair.py for the options tried, in order). All arithmetic is double.
 * Every validity test is written so that NaN fails it (!(x <= limit), never
 * x > limit): a NaN raw tangent is repaired, never passed on. */
#include "bk.h"
#include <float.h>
#include <math.h>

/* N[v] normalised; a zero normal stays zero */
static inline void unit_normal(const float *N, int64_t v, double *n)
{
    double nx = (double)N[3 * v], ny = (double)N[3 * v + 1], nz = (double)N[3 * v + 2];
    double nl = sqrt(nx * nx + ny * ny + nz * nz);
    if (nl > 0) {
        nx /= nl;
        ny /= nl;
        nz /= nl;
    }
    n[0] = nx;
    n[1] = ny;
    n[2] = nz;
}

/* (x, y, z) made perpendicular to the unit n, in place; returns its length */
static inline double gs(double *x, double *y, double *z, const double *n)
{
    double d = *x * n[0] + *y * n[1] + *z * n[2];
    *x -= d * n[0];
    *y -= d * n[1];
    *z -= d * n[2];
    return sqrt(*x * *x + *y * *y + *z * *z);
}

/* The last resort (option 4): (1, 0, 0) made perpendicular to the unit n, or, when
 * n is within ~6 degrees of the x axis, the one of y and z least aligned with n.
 * Sets (x, y, z) and returns its length (> 0.99 for a unit n, 1 for a zero n). */
static inline double axis_tangent(const double *n, double *x, double *y, double *z)
{
    *x = 1.0; *y = 0.0; *z = 0.0;
    double length = gs(x, y, z, n);
    if (length <= 0.1) {
        *x = 0.0;
        if (fabs(n[1]) <= fabs(n[2])) {
            *y = 1.0; *z = 0.0;
        } else {
            *y = 0.0; *z = 1.0;
        }
        length = gs(x, y, z, n);
    }
    return length;
}

/* raw vectors come as float or double */
static inline double raw(const void *p, int is_double, int64_t i)
{
    return is_double ? ((const double *)p)[i] : (double)((const float *)p)[i];
}

typedef struct {
    const float *N;
    const int64_t *tri, *twins;
    const void *tangent, *bitangent;
    int t_double, b_double;
    const bool *positive, *reached;
    float *out;
    bool *bad;
    int64_t n, m;
    int use_twins, use_b, check;
    double *unit; /* (n, 3) unit normals, or NULL: computed per corner */
} finish_args;

/* corner i's unit normal: from the per-vertex table when there is one (the same
 * doubles unit_normal computes) */
static inline void corner_normal(const finish_args *A, int64_t v, double *nv)
{
    if (A->unit != NULL) {
        nv[0] = A->unit[3 * v];
        nv[1] = A->unit[3 * v + 1];
        nv[2] = A->unit[3 * v + 2];
    } else {
        unit_normal(A->N, v, nv);
    }
}

#define FINISH_TASKS 64 /* fixed: the result does not depend on the thread count */

typedef struct {
    const finish_args *A;
    int64_t n_bad[FINISH_TASKS];
    int out_of_range[FINISH_TASKS];
} finish_pass;

/* unit normals of vertices [n t / T, n (t + 1) / T) */
static int unit_task(void *ctx, int64_t t, int worker)
{
    (void)worker;
    const finish_args *A = ((finish_pass *)ctx)->A;
    for (int64_t v = A->n * t / FINISH_TASKS; v < A->n * (t + 1) / FINISH_TASKS; v++)
        unit_normal(A->N, v, A->unit + 3 * v);
    return 0;
}

/* the first pass over corners [3m t / T, 3m (t + 1) / T): valid corners finished */
static int finish_task(void *ctx, int64_t t, int worker)
{
    (void)worker;
    finish_pass *F = (finish_pass *)ctx;
    const finish_args *A = F->A;
    const int64_t m = A->m, n = A->n;
    const int64_t *tri = A->tri;
    float *out = A->out;
    bool *bad = A->bad;
    int64_t n_bad = 0;
    int out_of_range = 0;
    for (int64_t i = 3 * m * t / FINISH_TASKS; i < 3 * m * (t + 1) / FINISH_TASKS; i++) {
        int64_t v = tri[i];
        bad[i] = !A->reached[i];
        if (v < 0 || v >= n || (A->use_twins && (A->twins[i] < 0 || A->twins[i] >= n))) {
            out_of_range = 1;
            continue;
        }
        double nv[3];
        corner_normal(A, v, nv);
        double x = raw(A->tangent, A->t_double, 3 * i);
        double y = raw(A->tangent, A->t_double, 3 * i + 1);
        double z = raw(A->tangent, A->t_double, 3 * i + 2);
        if (A->check && !bad[i]) {
            double length = sqrt(x * x + y * y + z * z);
            if (!(fabs(length - 1.0) <= 1e-3) || !(fabs(x * nv[0] + y * nv[1] + z * nv[2]) <= 1e-2 * length))
                bad[i] = true;
        }
        double length = bad[i] ? 0.0 : gs(&x, &y, &z, nv);
        if (!(length > 0.0 && length <= DBL_MAX)) /* zero, inf or NaN: rebuild it */
            bad[i] = true;
        if (bad[i]) {
            n_bad += 1;
            continue;
        }
        out[4 * i + 0] = (float)(x / length);
        out[4 * i + 1] = (float)(y / length);
        out[4 * i + 2] = (float)(z / length);
        out[4 * i + 3] = A->positive[i] ? 1.0f : -1.0f;
    }
    F->n_bad[t] = n_bad;
    F->out_of_range[t] = out_of_range;
    return 0;
}

/* Returns 0, -1 when memory could not be allocated, -2 for an index out of range. */
static int finish_frames(const finish_args *A)
{
    const int64_t m = A->m, n = A->n;
    const int64_t *tri = A->tri;
    float *out = A->out;
    bool *bad = A->bad;
    finish_pass F = {.A = A};
    const int workers = 3 * m >= 65536 ? bk_workers(FINISH_TASKS) : 1;
    if (A->unit != NULL)
        bk_parallel_for(FINISH_TASKS, workers, unit_task, &F);
    bk_parallel_for(FINISH_TASKS, workers, finish_task, &F);
    int64_t n_bad = 0;
    int out_of_range = 0;
    for (int t = 0; t < FINISH_TASKS; t++) {
        n_bad += F.n_bad[t];
        out_of_range |= F.out_of_range[t];
    }
    if (out_of_range)
        return -2;
    if (n_bad == 0)
        return 0;
    /* donor for option 1: the first valid corner of each welded vertex */
    int64_t *donor = NULL;
    if (A->use_twins) {
        donor = (int64_t *)malloc((size_t)(n > 0 ? n : 1) * sizeof(int64_t));
        if (donor == NULL)
            return -1;
        for (int64_t v = 0; v < n; v++)
            donor[v] = -1;
        for (int64_t i = 0; i < 3 * m; i++)
            if (!bad[i] && donor[A->twins[i]] < 0)
                donor[A->twins[i]] = i;
    }
    for (int64_t i = 0; i < 3 * m; i++) {
        if (!bad[i])
            continue;
        if (donor != NULL) {
            int64_t d = donor[A->twins[i]];
            if (d >= 0) {
                for (int j = 0; j < 4; j++)
                    out[4 * i + j] = out[4 * d + j];
                continue;
            }
        }
        double nv[3];
        corner_normal(A, tri[i], nv);
        double sign = A->positive[i] ? 1.0 : -1.0;
        double x = 0.0, y = 0.0, z = 0.0, length = 0.0;
        bool done = false;
        if (A->reached[i]) {
            /* option 2: the method's own tangent */
            x = raw(A->tangent, A->t_double, 3 * i);
            y = raw(A->tangent, A->t_double, 3 * i + 1);
            z = raw(A->tangent, A->t_double, 3 * i + 2);
            length = gs(&x, &y, &z, nv);
            done = length > 1e-3;
            if (!done && A->use_b) {
                /* option 3: T = w * (B x N) */
                double bx = raw(A->bitangent, A->b_double, 3 * i);
                double by = raw(A->bitangent, A->b_double, 3 * i + 1);
                double bz = raw(A->bitangent, A->b_double, 3 * i + 2);
                double bl = gs(&bx, &by, &bz, nv);
                if (bl > 0) {
                    x = sign * (by * nv[2] - bz * nv[1]) / bl;
                    y = sign * (bz * nv[0] - bx * nv[2]) / bl;
                    z = sign * (bx * nv[1] - by * nv[0]) / bl;
                    length = sqrt(x * x + y * y + z * z);
                    done = length > 1e-3;
                }
            }
        }
        if (!done || !(length <= DBL_MAX)) /* inf / NaN from option 2 or 3 */
            length = axis_tangent(nv, &x, &y, &z); /* option 4 */
        out[4 * i + 0] = (float)(x / length);
        out[4 * i + 1] = (float)(y / length);
        out[4 * i + 2] = (float)(z / length);
        out[4 * i + 3] = (float)sign;
    }
    free(donor);
    return 0;
}

static PyObject *py_finish_frames(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"normals", "triangles", "tangent", "positive", "reached", "out", "bad",
                             "bitangent", "twins", "check", NULL};
    PyObject *o_N, *o_tri, *o_t, *o_pos, *o_reached, *out[2] = {NULL, NULL};
    PyObject *o_b = Py_None, *o_twins = Py_None;
    int check = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOOOO|$OOOOp", kwlist, &o_N, &o_tri, &o_t,
                                     &o_pos, &o_reached, &out[0], &out[1], &o_b, &o_twins, &check) ||
        !bk_required(out, (const char *const[]){"out", "bad"}, 2, "finish_frames"))
        return NULL;
    int tt = bk_float_type(o_t, "tangent"), tb = BK_F32;
    if (tt < 0 || (o_b != Py_None && (tb = bk_float_type(o_b, "bitangent")) < 0))
        return NULL;
    bk_args a = {.n = 0};
    finish_args A = {.unit = NULL, .t_double = tt == BK_F64, .b_double = tb == BK_F64, .use_b = o_b != Py_None,
                     .use_twins = o_twins != Py_None, .check = check, .bitangent = NULL,
                     .twins = NULL};
    Py_ssize_t s[2];
    if (!(A.N = bk_array(&a, o_N, BK_F32, 0, "normals", 2, BK_SHAPE(BK_ANY, 3), s)))
        goto fail;
    A.n = s[0];
    if (!(A.tri = bk_array(&a, o_tri, BK_I64, 0, "triangles", 2, BK_SHAPE(BK_ANY, 3), s)))
        goto fail;
    const Py_ssize_t m = A.m = s[0];
    if (!(A.tangent = bk_array(&a, o_t, tt, 0, "tangent", 3, BK_SHAPE(m, 3, 3), NULL)) ||
        (A.use_b && !(A.bitangent = bk_array(&a, o_b, tb, 0, "bitangent", 3, BK_SHAPE(m, 3, 3), NULL))) ||
        !(A.positive = bk_array(&a, o_pos, BK_BOOL, 0, "positive", 2, BK_SHAPE(m, 3), NULL)) ||
        !(A.reached = bk_array(&a, o_reached, BK_BOOL, 0, "reached", 2, BK_SHAPE(m, 3), NULL)) ||
        (A.use_twins && !(A.twins = bk_array(&a, o_twins, BK_I64, 0, "twins", 2, BK_SHAPE(m, 3), NULL))) ||
        !(A.out = bk_array(&a, out[0], BK_F32, 1, "out", 3, BK_SHAPE(m, 3, 4), NULL)) ||
        !(A.bad = bk_array(&a, out[1], BK_BOOL, 1, "bad", 2, BK_SHAPE(m, 3), NULL)))
        goto fail;
    int rc;
    Py_BEGIN_ALLOW_THREADS
    /* fewer vertices than corners (an indexed mesh): each normal normalised once */
    if (A.n <= 3 * A.m && A.n > 0) {
        A.unit = (double *)malloc((size_t)A.n * 3 * sizeof(double));
        bk_hint_huge(A.unit, (size_t)A.n * 3 * sizeof(double));
    }
    rc = finish_frames(&A);
    free(A.unit);
    Py_END_ALLOW_THREADS
    if (bk_status(&a, rc, PyExc_ValueError, "finish_frames: vertex index out of range") != 0)
        return NULL;
    Py_RETURN_NONE;
fail:
    bk_release(&a);
    return NULL;
}

/* a valid tangent (w = +1) for each normal */
static void axis_frames(const float *N, int64_t n, float *out)
{
    for (int64_t v = 0; v < n; v++) {
        double nv[3];
        unit_normal(N, v, nv);
        double x, y, z;
        double length = axis_tangent(nv, &x, &y, &z);
        out[4 * v + 0] = (float)(x / length);
        out[4 * v + 1] = (float)(y / length);
        out[4 * v + 2] = (float)(z / length);
        out[4 * v + 3] = 1.0f;
    }
}

static PyObject *py_axis_frames(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"normals", "out", NULL};
    PyObject *o_N, *o_out;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OO", kwlist, &o_N, &o_out))
        return NULL;
    bk_args a = {.n = 0};
    Py_ssize_t s[2];
    const float *N = bk_array(&a, o_N, BK_F32, 0, "normals", 2, BK_SHAPE(BK_ANY, 3), s);
    float *out = N ? bk_array(&a, o_out, BK_F32, 1, "out", 2, BK_SHAPE(s[0], 4), NULL) : NULL;
    if (out == NULL) {
        bk_release(&a);
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS
    axis_frames(N, s[0], out);
    Py_END_ALLOW_THREADS
    bk_release(&a);
    Py_RETURN_NONE;
}

PyMethodDef bk_frame_repair_methods[] = {
    {"finish_frames", (PyCFunction)(void (*)(void))py_finish_frames, METH_VARARGS | METH_KEYWORDS,
     "finish_frames(normals, triangles, tangent, positive, reached, *, out, bad, bitangent=None, "
     "twins=None, check=False)"},
    {"axis_frames", (PyCFunction)(void (*)(void))py_axis_frames, METH_VARARGS | METH_KEYWORDS,
     "axis_frames(normals, out)"},
    {NULL, NULL, 0, NULL}};
