/* Frame repair kernels: raw per-corner tangents -> valid glTF tangents (see
 * frame_repair.py for the options tried, in order). All arithmetic is double. */
#include "bk.h"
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
} finish_args;

#define FINISH_TASKS 64 /* fixed: the result does not depend on the thread count */

typedef struct {
    const finish_args *A;
    int64_t n_bad[FINISH_TASKS];
    int out_of_range[FINISH_TASKS];
} finish_pass;

/* the first pass over corners [3m t / T, 3m (t + 1) / T): valid corners finished */
static int finish_task(void *ctx, int64_t t, int worker)
{
    (void)worker;
    finish_pass *F = (finish_pass *)ctx;
    const finish_args *A = F->A;
    const int64_t m = A->m, n = A->n;
    const float *N = A->N;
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
        unit_normal(N, v, nv);
        double x = raw(A->tangent, A->t_double, 3 * i);
        double y = raw(A->tangent, A->t_double, 3 * i + 1);
        double z = raw(A->tangent, A->t_double, 3 * i + 2);
        if (A->check && !bad[i]) {
            double length = sqrt(x * x + y * y + z * z);
            if (fabs(length - 1.0) > 1e-3 || fabs(x * nv[0] + y * nv[1] + z * nv[2]) > 1e-2 * length)
                bad[i] = true;
        }
        if (bad[i]) {
            n_bad += 1;
            continue;
        }
        double length = gs(&x, &y, &z, nv);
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
    const float *N = A->N;
    const int64_t *tri = A->tri;
    float *out = A->out;
    bool *bad = A->bad;
    finish_pass F = {.A = A};
    bk_parallel_for(FINISH_TASKS, 3 * m >= 65536 ? bk_workers(FINISH_TASKS) : 1, finish_task, &F);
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
        unit_normal(N, tri[i], nv);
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
        if (!done)
            length = axis_tangent(nv, &x, &y, &z); /* option 4 */
        out[4 * i + 0] = (float)(x / length);
        out[4 * i + 1] = (float)(y / length);
        out[4 * i + 2] = (float)(z / length);
        out[4 * i + 3] = (float)sign;
    }
    free(donor);
    return 0;
}

static PyObject *py_finish_frames(PyObject *self, PyObject *args)
{
    PyObject *o_N, *o_tri, *o_t, *o_b, *o_pos, *o_reached, *o_twins, *o_out, *o_bad;
    Py_ssize_t n, m;
    int t_double, b_double, use_b, use_twins, check;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOnnppppp", &o_N, &o_tri, &o_t, &o_b, &o_pos, &o_reached,
                          &o_twins, &o_out, &o_bad, &n, &m, &t_double, &b_double, &use_b,
                          &use_twins, &check))
        return NULL;
    bk_args a = {.n = 0};
    finish_args A = {.n = n, .m = m, .t_double = t_double, .b_double = b_double,
                     .use_b = use_b, .use_twins = use_twins, .check = check,
                     .bitangent = NULL, .twins = NULL};
    bool ok = (A.N = bk_in(&a, o_N, BK_F32, 3 * n, "N")) &&
              (A.tri = bk_in(&a, o_tri, BK_I64, 3 * m, "tri")) &&
              (A.tangent = bk_in(&a, o_t, t_double ? BK_F64 : BK_F32, 9 * m, "tangent")) &&
              (!use_b || (A.bitangent = bk_in(&a, o_b, b_double ? BK_F64 : BK_F32, 9 * m,
                                              "bitangent"))) &&
              (A.positive = bk_in(&a, o_pos, BK_BOOL, 3 * m, "positive")) &&
              (A.reached = bk_in(&a, o_reached, BK_BOOL, 3 * m, "reached")) &&
              (!use_twins || (A.twins = bk_in(&a, o_twins, BK_I64, 3 * m, "twins"))) &&
              (A.out = bk_out(&a, o_out, BK_F32, 12 * m, "out")) &&
              (A.bad = bk_out(&a, o_bad, BK_BOOL, 3 * m, "bad"));
    if (!ok) {
        bk_release(&a);
        return NULL;
    }
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = finish_frames(&A);
    Py_END_ALLOW_THREADS
    if (bk_status(&a, rc, PyExc_ValueError, "finish_frames: vertex index out of range") != 0)
        return NULL;
    Py_RETURN_NONE;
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

static PyObject *py_axis_frames(PyObject *self, PyObject *args)
{
    PyObject *o_N, *o_out;
    Py_ssize_t n;
    if (!PyArg_ParseTuple(args, "OOn", &o_N, &o_out, &n))
        return NULL;
    bk_args a = {.n = 0};
    const float *N = bk_in(&a, o_N, BK_F32, 3 * n, "N");
    float *out = N ? bk_out(&a, o_out, BK_F32, 4 * n, "out") : NULL;
    if (out == NULL) {
        bk_release(&a);
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS
    axis_frames(N, n, out);
    Py_END_ALLOW_THREADS
    bk_release(&a);
    Py_RETURN_NONE;
}

PyMethodDef bk_frame_repair_methods[] = {
    {"finish_frames", py_finish_frames, METH_VARARGS,
     "finish_frames(N, tri, tangent, bitangent, positive, reached, twins, out, bad, n, m, "
     "t_double, b_double, use_b, use_twins, check)"},
    {"axis_frames", py_axis_frames, METH_VARARGS, "axis_frames(N, out, n)"},
    {NULL, NULL, 0, NULL}};
