/* Texel-coverage rasteriser (see uvraster.py). Coordinates are float64 in texel
 * units; a texel centre counts for a triangle when all three barycentric weights
 * exceed 1e-9. Rows are split into a fixed number of bands, one task each: every
 * texel is written by one task only, and integer counts do not depend on order. */
#include "bk.h"
#include <math.h>

/* float -> int64 as the x86 conversion does it: NaN and values out of range give
 * INT64_MIN (so a triangle reaching that far covers no column or row). */
static inline int64_t to_i64(double x)
{
    if (!(x >= -9223372036854775808.0 && x < 9223372036854775808.0))
        return INT64_MIN;
    return (int64_t)x;
}

static inline double min3(double a, double b, double c)
{
    double m = a;
    if (b < m)
        m = b;
    if (c < m)
        m = c;
    return m;
}

static inline double max3(double a, double b, double c)
{
    double m = a;
    if (b > m)
        m = b;
    if (c > m)
        m = c;
    return m;
}

typedef struct {
    const double *uv;
    const int64_t *tris;
    int32_t *count;
    int64_t n, m, h, w, n_tasks;
} raster_args;

#define RASTER_TASKS 16 /* at most; fixed: the split does not depend on the thread count */

static int raster_task(void *ctx, int64_t task, int worker)
{
    (void)worker;
    const raster_args *A = (const raster_args *)ctx;
    const double *uv = A->uv;
    const int64_t *tris = A->tris;
    const int64_t h = A->h, w = A->w;
    const int64_t band0 = h * task / A->n_tasks;           /* rows [band0, band1] */
    const int64_t band1 = h * (task + 1) / A->n_tasks - 1;
    const double eps = 1e-9;
    for (int64_t k = 0; k < A->m; k++) {
        int64_t ia = tris[3 * k], ib = tris[3 * k + 1], ic = tris[3 * k + 2];
        double ax = uv[2 * ia], ay = uv[2 * ia + 1];
        double bx = uv[2 * ib], by = uv[2 * ib + 1];
        double cx = uv[2 * ic], cy = uv[2 * ic + 1];
        double area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
        if (area == 0.0)
            continue;
        int64_t y0 = to_i64(floor(min3(ay, by, cy) - 0.5));
        int64_t y1 = to_i64(ceil(max3(ay, by, cy) - 0.5));
        if (y0 < band0)
            y0 = band0;
        if (y1 > band1)
            y1 = band1;
        if (y0 > y1)
            continue;
        int64_t x0 = to_i64(floor(min3(ax, bx, cx) - 0.5));
        int64_t x1 = to_i64(ceil(max3(ax, bx, cx) - 0.5));
        if (x0 < 0)
            x0 = 0;
        if (x1 > w - 1)
            x1 = w - 1;
        for (int64_t y = y0; y <= y1; y++) {
            double py = (double)y + 0.5;
            int32_t *row = A->count + y * w;
            for (int64_t x = x0; x <= x1; x++) {
                double px = (double)x + 0.5;
                double w0 = ((bx - px) * (cy - py) - (by - py) * (cx - px)) / area;
                double w1 = ((cx - px) * (ay - py) - (cy - py) * (ax - px)) / area;
                if (w0 > eps && w1 > eps && 1.0 - w0 - w1 > eps)
                    row[x] += 1;
            }
        }
    }
    return 0;
}

static PyObject *py_raster(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"uv", "triangles", "count", NULL};
    PyObject *o_uv, *o_tris, *o_count;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOO", kwlist, &o_uv, &o_tris, &o_count))
        return NULL;
    bk_args a = {.n = 0};
    raster_args A;
    Py_ssize_t s[2] = {0, 0};
    bool ok = (A.uv = bk_array(&a, o_uv, BK_F64, 0, "uv", 2, BK_SHAPE(BK_ANY, 2), s)) &&
              ((A.n = s[0]), (A.tris = bk_array(&a, o_tris, BK_I64, 0, "triangles", 2,
                                                BK_SHAPE(BK_ANY, 3), s))) &&
              ((A.m = s[0]), (A.count = bk_array(&a, o_count, BK_I32, 1, "count", 2,
                                                 BK_SHAPE(BK_ANY, BK_ANY), s)));
    if (!ok) {
        bk_release(&a);
        return NULL;
    }
    A.h = s[0];
    A.w = s[1];
    const int64_t n = A.n, m = A.m, h = A.h, w = A.w;
    int out_of_range = 0;
    Py_BEGIN_ALLOW_THREADS
    for (int64_t i = 0; i < 3 * m; i++)
        if (A.tris[i] < 0 || A.tris[i] >= n)
            out_of_range = 1;
    if (!out_of_range && h > 0 && w > 0) {
        A.n_tasks = h < RASTER_TASKS ? h : RASTER_TASKS;
        bk_parallel_for(A.n_tasks, h * w >= 65536 ? bk_workers(A.n_tasks) : 1, raster_task, &A);
    }
    Py_END_ALLOW_THREADS
    bk_release(&a);
    if (out_of_range) {
        PyErr_SetString(PyExc_ValueError, "raster: vertex index out of range");
        return NULL;
    }
    Py_RETURN_NONE;
}

PyMethodDef bk_uvraster_methods[] = {
    {"uv_raster", (PyCFunction)(void (*)(void))py_raster, METH_VARARGS | METH_KEYWORDS,
     "uv_raster(uv, triangles, count): add each triangle's covered texel centres to count"},
    {NULL, NULL, 0, NULL}};
