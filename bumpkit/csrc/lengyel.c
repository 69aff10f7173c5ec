/* The course's per-vertex tangent formula (see lengyel.py). All arithmetic is
 * double; inputs come as float or double arrays.
 *
 * Pass 1 (serial, triangle order, so every vertex sums its triangles in the same
 * order): per-triangle T and B, added to the sums of the triangle's UV orientation
 * at each of its corners. Pass 2 (parallel over a fixed split of the triangles,
 * each corner independent): Gram-Schmidt against the unit normal and handedness. */
#include "bk.h"
#include <math.h>
#include <float.h>

/* element i of a float or double array */
static inline double ld(const void *p, int is_double, int64_t i)
{
    return is_double ? ((const double *)p)[i] : (double)((const float *)p)[i];
}

typedef struct {
    const void *P, *N, *UV;
    int p_double, n_double, uv_double;
    const int64_t *tri;
    int64_t n, m;
    double *accT, *accB; /* (n, 2, 3): sums per vertex and orientation */
    int8_t *side;        /* (m,): 0 for det > 0, 1 for det < 0, -1 for no UV area */
    double *tangent, *w; /* (m, 3, 3), (m, 3) */
    bool *valid;         /* (m, 3) */
} lengyel_args;

static void accumulate(lengyel_args *A)
{
    const int64_t *tri = A->tri;
    const void *P = A->P, *UV = A->UV;
    const int pd = A->p_double, ud = A->uv_double;
    const double tiny = (double)FLT_MIN;
    for (int64_t t = 0; t < A->m; t++) {
        int64_t a = tri[3 * t], b = tri[3 * t + 1], c = tri[3 * t + 2];
        double du1 = ld(UV, ud, 2 * b) - ld(UV, ud, 2 * a);
        double dv1 = ld(UV, ud, 2 * b + 1) - ld(UV, ud, 2 * a + 1);
        double du2 = ld(UV, ud, 2 * c) - ld(UV, ud, 2 * a);
        double dv2 = ld(UV, ud, 2 * c + 1) - ld(UV, ud, 2 * a + 1);
        double det = du1 * dv2 - du2 * dv1;
        if (!(fabs(det) > tiny)) {
            A->side[t] = -1;
            continue;
        }
        double r = 1.0 / det;
        int h = det > 0 ? 0 : 1;
        A->side[t] = (int8_t)h;
        for (int d = 0; d < 3; d++) {
            double e1 = ld(P, pd, 3 * b + d) - ld(P, pd, 3 * a + d);
            double e2 = ld(P, pd, 3 * c + d) - ld(P, pd, 3 * a + d);
            double td = r * (dv2 * e1 - dv1 * e2);
            double bd = r * (-du2 * e1 + du1 * e2);
            for (int k = 0; k < 3; k++) {
                int64_t v = tri[3 * t + k];
                A->accT[6 * v + 3 * h + d] += td;
                A->accB[6 * v + 3 * h + d] += bd;
            }
        }
    }
}

#define FRAME_TASKS 64 /* fixed: the split does not depend on the thread count */

/* pass 2 over triangles [m t / T, m (t + 1) / T) */
static int frame_task(void *ctx, int64_t task, int worker)
{
    (void)worker;
    const lengyel_args *A = (const lengyel_args *)ctx;
    const int64_t m = A->m;
    const double *accT = A->accT, *accB = A->accB;
    for (int64_t t = m * task / FRAME_TASKS; t < m * (task + 1) / FRAME_TASKS; t++) {
        for (int k = 0; k < 3; k++) {
            const int64_t i = 3 * t + k;
            const int64_t v = A->tri[i];
            const double *T0 = accT + 6 * v;
            int h = A->side[t];
            if (h < 0) {
                double w0 = T0[0] * T0[0] + T0[1] * T0[1] + T0[2] * T0[2];
                double w1 = T0[3] * T0[3] + T0[4] * T0[4] + T0[5] * T0[5];
                h = w0 >= w1 ? 0 : 1;
            }
            /* unit normal; a zero normal stays zero */
            double nx = ld(A->N, A->n_double, 3 * v);
            double ny = ld(A->N, A->n_double, 3 * v + 1);
            double nz = ld(A->N, A->n_double, 3 * v + 2);
            double nl = sqrt(nx * nx + ny * ny + nz * nz);
            if (nl > 0) {
                nx /= nl;
                ny /= nl;
                nz /= nl;
            }
            const double *T = T0 + 3 * h;
            const double *B = accB + 6 * v + 3 * h;
            double tx = T[0], ty = T[1], tz = T[2];
            double d = tx * nx + ty * ny + tz * nz;
            tx -= d * nx;
            ty -= d * ny;
            tz -= d * nz;
            double tl = sqrt(tx * tx + ty * ty + tz * tz);
            double *out = A->tangent + 3 * i;
            if (!(tl > 1e-12 * (1.0 + fabs(d)))) {
                out[0] = 0.0;
                out[1] = 0.0;
                out[2] = 0.0;
                A->w[i] = h == 0 ? 1.0 : -1.0;
                A->valid[i] = false;
                continue;
            }
            tx /= tl;
            ty /= tl;
            tz /= tl;
            out[0] = tx;
            out[1] = ty;
            out[2] = tz;
            /* w = sign((N x T) . B) */
            double cx = ny * tz - nz * ty;
            double cy = nz * tx - nx * tz;
            double cz = nx * ty - ny * tx;
            double s = cx * B[0] + cy * B[1] + cz * B[2];
            if (s > 0)
                A->w[i] = 1.0;
            else if (s < 0)
                A->w[i] = -1.0;
            else
                A->w[i] = h == 0 ? 1.0 : -1.0;
            A->valid[i] = true;
        }
    }
    return 0;
}

/* Returns 0, -1 when memory could not be allocated, -2 for an index out of range. */
static int lengyel_corner_frames(lengyel_args *A)
{
    const int64_t n = A->n, m = A->m;
    for (int64_t i = 0; i < 3 * m; i++)
        if (A->tri[i] < 0 || A->tri[i] >= n)
            return -2;
    A->accT = (double *)calloc((size_t)(n > 0 ? 6 * n : 1), sizeof(double));
    A->accB = (double *)calloc((size_t)(n > 0 ? 6 * n : 1), sizeof(double));
    A->side = (int8_t *)malloc((size_t)(m > 0 ? m : 1));
    int rc = 0;
    if (A->accT == NULL || A->accB == NULL || A->side == NULL) {
        rc = -1;
    } else {
        accumulate(A);
        bk_parallel_for(FRAME_TASKS, 3 * m >= 65536 ? bk_workers(FRAME_TASKS) : 1, frame_task, A);
    }
    free(A->accT);
    free(A->accB);
    free(A->side);
    return rc;
}

static PyObject *py_lengyel_corner_frames(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"positions", "normals", "uvs", "triangles", "tangent", "w", "valid",
                             NULL};
    PyObject *o_P, *o_N, *o_UV, *o_tri, *out[3] = {NULL, NULL, NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOOO|$OOO", kwlist, &o_P, &o_N, &o_UV, &o_tri,
                                     &out[0], &out[1], &out[2]) ||
        !bk_required(out, (const char *const[]){"tangent", "w", "valid"}, 3, "lengyel_corner_frames"))
        return NULL;
    int tp = bk_float_type(o_P, "positions"), tn, tuv;
    if (tp < 0 || (tn = bk_float_type(o_N, "normals")) < 0 || (tuv = bk_float_type(o_UV, "uvs")) < 0)
        return NULL;
    bk_args a = {.n = 0};
    lengyel_args A = {.p_double = tp == BK_F64, .n_double = tn == BK_F64, .uv_double = tuv == BK_F64};
    Py_ssize_t s[2], sn[2], suv[2];
    if (!(A.P = bk_array(&a, o_P, tp, 0, "positions", 2, BK_SHAPE(BK_ANY, 3), s)) ||
        !(A.N = bk_array(&a, o_N, tn, 0, "normals", 2, BK_SHAPE(BK_ANY, 3), sn)) ||
        !(A.UV = bk_array(&a, o_UV, tuv, 0, "uvs", 2, BK_SHAPE(BK_ANY, 2), suv)))
        goto fail;
    A.n = s[0];
    if (sn[0] < A.n || suv[0] < A.n) {
        PyErr_SetString(PyExc_ValueError, "lengyel_corner_frames: normals and uvs need a row per position");
        goto fail;
    }
    if (!(A.tri = bk_array(&a, o_tri, BK_I64, 0, "triangles", 2, BK_SHAPE(BK_ANY, 3), s)))
        goto fail;
    A.m = s[0];
    if (!(A.tangent = bk_array(&a, out[0], BK_F64, 1, "tangent", 3, BK_SHAPE(A.m, 3, 3), NULL)) ||
        !(A.w = bk_array(&a, out[1], BK_F64, 1, "w", 2, BK_SHAPE(A.m, 3), NULL)) ||
        !(A.valid = bk_array(&a, out[2], BK_BOOL, 1, "valid", 2, BK_SHAPE(A.m, 3), NULL)))
        goto fail;
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = lengyel_corner_frames(&A);
    Py_END_ALLOW_THREADS
    if (bk_status(&a, rc, PyExc_ValueError, "lengyel_corner_frames: vertex index out of range") != 0)
        return NULL;
    Py_RETURN_NONE;
fail:
    bk_release(&a);
    return NULL;
}

PyMethodDef bk_lengyel_methods[] = {
    {"lengyel_corner_frames", (PyCFunction)(void (*)(void))py_lengyel_corner_frames,
     METH_VARARGS | METH_KEYWORDS,
     "lengyel_corner_frames(positions, normals, uvs, triangles, *, tangent, w, valid)"},
    {NULL, NULL, 0, NULL}};
