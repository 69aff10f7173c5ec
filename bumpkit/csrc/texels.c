/* The UV rasteriser (texels.h says what it computes). Its callers: the trace kernel
 * (bake.c) rasterises each band of rows it traces; uv_raster below rasterises a whole
 * image for one sub-texel offset, for the bake's samples (bake/texels.py) and the
 * atlas coverage counts (mesh/uvraster.py). Rows are split into a fixed number of
 * bands, one task each: every texel is written by one task only. */
#include "bk.h"
#include "texels.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define RASTER_BANDS 64 /* row bands of uv_raster, one task each (at most) */

/* floor/ceil results clamped to [lo, hi] before the conversion (no overflow) */
static inline int64_t clamp_i64(double x, int64_t lo, int64_t hi)
{
    if (!(x >= (double)lo))
        return lo;
    if (x >= (double)hi)
        return hi;
    return (int64_t)x;
}

int64_t raster_prepare(const double *uv, const int64_t *tris, int64_t n, int64_t m, int64_t h, int64_t w,
                       int flip, double ox_lo, double ox_hi, double oy_lo, double oy_hi, raster_tri *T)
{
    for (int64_t i = 0; i < 3 * m; i++)
        if (tris[i] < 0 || tris[i] >= n)
            return BK_OUT_OF_RANGE;
    for (int64_t k = 0; k < m; k++) {
        const int64_t *t = tris + 3 * k;
        /* texel-space corners: x = u W, y = (1 - v) H (rows downwards) or v H */
        double ax = uv[2 * t[0]] * (double)w, ay = (flip ? 1.0 - uv[2 * t[0] + 1] : uv[2 * t[0] + 1]) * (double)h;
        double bx = uv[2 * t[1]] * (double)w, by = (flip ? 1.0 - uv[2 * t[1] + 1] : uv[2 * t[1] + 1]) * (double)h;
        double cx = uv[2 * t[2]] * (double)w, cy = (flip ? 1.0 - uv[2 * t[2] + 1] : uv[2 * t[2] + 1]) * (double)h;
        double area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
        raster_tri *R = &T[k];
        R->c0 = 1;
        R->c1 = 0; /* empty unless set below */
        R->r0 = 1;
        R->r1 = 0;
        if (!(area != 0.0 && isfinite(area)))
            continue;
        double inv = 1.0 / area;
        R->kb[0] = (cy - ay) * inv;
        R->kb[1] = -(cx - ax) * inv;
        R->kb[2] = ((cx - ax) * ay - (cy - ay) * ax) * inv;
        R->kc[0] = -(by - ay) * inv;
        R->kc[1] = (bx - ax) * inv;
        R->kc[2] = ((by - ay) * ax - (bx - ax) * ay) * inv;
        /* the box, widened by a hair so that samples the edge tolerance admits are tested */
        double x_lo = fmin(fmin(ax, bx), cx) - ox_hi - 1e-6, x_hi = fmax(fmax(ax, bx), cx) - ox_lo + 1e-6;
        double y_lo = fmin(fmin(ay, by), cy) - oy_hi - 1e-6, y_hi = fmax(fmax(ay, by), cy) - oy_lo + 1e-6;
        R->c0 = clamp_i64(ceil(x_lo), 0, w);
        R->c1 = clamp_i64(floor(x_hi), -1, w - 1);
        R->r0 = clamp_i64(ceil(y_lo), 0, h);
        R->r1 = clamp_i64(floor(y_hi), -1, h - 1);
        if (R->r0 > R->r1 || R->c0 > R->c1) {
            R->c0 = 1;
            R->c1 = 0;
        }
    }
    return 0;
}

/* the first band whose rows end after row (edges ascending) */
static int64_t band_of(const int64_t *edges, int64_t n, int64_t row)
{
    int64_t lo = 0, hi = n - 1;
    while (lo < hi) {
        int64_t mid = lo + (hi - lo) / 2;
        if (edges[mid + 1] > row)
            hi = mid;
        else
            lo = mid + 1;
    }
    return lo;
}

/* the bands triangle R reaches into: [*b0, *b1], or 0 when none */
static int tri_bands(const raster_tri *R, const int64_t *edges, int64_t n, int64_t *b0, int64_t *b1)
{
    if (n < 1 || R->c0 > R->c1 || R->r1 < edges[0] || R->r0 >= edges[n])
        return 0;
    *b0 = band_of(edges, n, R->r0 > edges[0] ? R->r0 : edges[0]);
    *b1 = band_of(edges, n, R->r1 < edges[n] - 1 ? R->r1 : edges[n] - 1);
    return 1;
}

int64_t raster_bin(const raster_tri *T, int64_t m, const int64_t *edges, int64_t n, raster_bins *B)
{
    B->n = n;
    B->ids = NULL;
    B->start = calloc((size_t)(n > 0 ? n : 0) + 1, sizeof(int64_t));
    if (B->start == NULL)
        return BK_NO_MEMORY;
    int64_t b0, b1;
    for (int64_t k = 0; k < m; k++) /* counts, then their prefix sums: a counting sort by band */
        if (tri_bands(&T[k], edges, n, &b0, &b1))
            for (int64_t b = b0; b <= b1; b++)
                B->start[b + 1]++;
    for (int64_t b = 0; b < n; b++)
        B->start[b + 1] += B->start[b];
    B->ids = malloc((size_t)(B->start[n] > 0 ? B->start[n] : 1) * sizeof(int32_t));
    int64_t *fill = malloc((size_t)(n > 0 ? n : 1) * sizeof(int64_t));
    if (B->ids == NULL || fill == NULL) {
        free(fill);
        raster_bins_free(B);
        return BK_NO_MEMORY;
    }
    memcpy(fill, B->start, (size_t)n * sizeof(int64_t));
    for (int64_t k = 0; k < m; k++) /* ascending k: each band's list stays in triangle order */
        if (tri_bands(&T[k], edges, n, &b0, &b1))
            for (int64_t b = b0; b <= b1; b++)
                B->ids[fill[b]++] = (int32_t)k;
    free(fill);
    return 0;
}

void raster_bins_free(raster_bins *B)
{
    free(B->start);
    free(B->ids);
    B->start = NULL;
    B->ids = NULL;
}

int64_t raster_rows(const raster_tri *T, const int32_t *ids, int64_t n_ids, int64_t row0, int64_t row1, int64_t w,
                    double ox, double oy, int32_t *triangle, float *bary, int32_t *count, double count_eps)
{
    const double eps = BK_RASTER_EDGE_EPS;
    int64_t covered = 0;
    for (int64_t i = 0; triangle != NULL && i < (row1 - row0) * w; i++)
        triangle[i] = -1;
    for (int64_t j = 0; j < n_ids; j++) {
        const int64_t k = ids != NULL ? ids[j] : j;
        const raster_tri *R = &T[k];
        if (R->c0 > R->c1 || R->r1 < row0 || R->r0 >= row1)
            continue;
        int64_t r0 = R->r0 > row0 ? R->r0 : row0, r1 = R->r1 < row1 - 1 ? R->r1 : row1 - 1;
        const double db = R->kb[0] * ox + R->kb[1] * oy, dc = R->kc[0] * ox + R->kc[1] * oy;
        for (int64_t row = r0; row <= r1; row++) {
            for (int64_t col = R->c0; col <= R->c1; col++) {
                double wb = (R->kb[0] * (double)col + R->kb[1] * (double)row + R->kb[2]) + db;
                double wc = (R->kc[0] * (double)col + R->kc[1] * (double)row + R->kc[2]) + dc;
                double wa = 1.0 - wb - wc;
                if (!(wa > -eps && wb > -eps && wc > -eps))
                    continue;
                int64_t at = (row - row0) * w + col;
                if (triangle != NULL && triangle[at] < 0) { /* the lowest-numbered triangle keeps it */
                    covered++;
                    triangle[at] = (int32_t)k;
                    bary[3 * at] = (float)wa;
                    bary[3 * at + 1] = (float)wb;
                    bary[3 * at + 2] = (float)wc;
                }
                if (count != NULL && wa > count_eps && wb > count_eps && wc > count_eps)
                    count[at]++;
            }
        }
    }
    return covered;
}

typedef struct {
    const raster_tri *tri;
    const raster_bins *bins;
    int64_t m, h, w, n_bands;
    double ox, oy, count_eps;
    int32_t *triangle;
    float *bary;
    int32_t *count;
    int64_t *covered; /* per band */
} raster_args;

static int raster_band(void *ctx, int64_t band, int worker)
{
    (void)worker;
    const raster_args *A = (const raster_args *)ctx;
    const int64_t row0 = A->h * band / A->n_bands, row1 = A->h * (band + 1) / A->n_bands, off = row0 * A->w;
    const raster_bins *B = A->bins;
    A->covered[band] = raster_rows(A->tri, B->ids + B->start[band], B->start[band + 1] - B->start[band], row0, row1,
                                   A->w, A->ox, A->oy,
                                   A->triangle ? A->triangle + off : NULL, A->bary ? A->bary + 3 * off : NULL,
                                   A->count ? A->count + off : NULL, A->count_eps);
    return 0;
}

/* uv_raster(uv, triangles, *, offset=(0.5, 0.5), flip=True, triangle=None, bary=None,
 *           count=None, count_eps=RASTER_EDGE_EPS, threads=0) -> texels covered
 *   in: uv (n, 2) f64 (v up), triangles (m, 3) i64, offset (x, y) in [0, 1) (y down the
 *       rows); flip: row 0 at v = 1 (images) or, False, at v = 0
 *   out: triangle (h, w) i32 (-1: no triangle) with bary (h, w, 3) f32; in/out: count
 *        (h, w) i32, incremented per triangle whose weights all exceed count_eps there.
 *   At least one of triangle and count; the image size is theirs. Returns the texels
 *   whose sample lies in a triangle (0 without triangle). */
static PyObject *py_uv_raster(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"uv", "triangles", "offset", "flip", "triangle", "bary", "count", "count_eps",
                             "threads", NULL};
    PyObject *o_uv, *o_tri, *o_out_tri = Py_None, *o_bary = Py_None, *o_count = Py_None;
    double ox = 0.5, oy = 0.5, count_eps = BK_RASTER_EDGE_EPS;
    int flip = 1, threads = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OO|$(dd)pOOOdi", kwlist, &o_uv, &o_tri, &ox, &oy, &flip,
                                     &o_out_tri, &o_bary, &o_count, &count_eps, &threads))
        return NULL;
    if (o_out_tri == Py_None && o_count == Py_None) {
        PyErr_SetString(PyExc_TypeError, "uv_raster: needs triangle (with bary) or count");
        return NULL;
    }
    if ((o_out_tri == Py_None) != (o_bary == Py_None)) {
        PyErr_SetString(PyExc_TypeError, "uv_raster: triangle and bary go together");
        return NULL;
    }
    bk_args a = {.n = 0};
    Py_ssize_t su[2], st[2], so[2] = {BK_ANY, BK_ANY};
    const double *uv = bk_array(&a, o_uv, BK_F64, 0, "uv", 2, BK_SHAPE(BK_ANY, 2), su);
    const int64_t *tris = uv ? bk_array(&a, o_tri, BK_I64, 0, "triangles", 2, BK_SHAPE(BK_ANY, 3), st) : NULL;
    raster_args A = {0};
    int ok = tris != NULL;
    if (ok && o_out_tri != Py_None) {
        ok = (A.triangle = bk_array(&a, o_out_tri, BK_I32, 1, "triangle", 2, BK_SHAPE(BK_ANY, BK_ANY), so)) &&
             (A.bary = bk_array(&a, o_bary, BK_F32, 1, "bary", 3, BK_SHAPE(so[0], so[1], 3), NULL));
    }
    if (ok && o_count != Py_None)
        ok = (A.count = bk_array(&a, o_count, BK_I32, 1, "count", 2, BK_SHAPE(so[0], so[1]), so)) != NULL;
    if (!ok) {
        bk_release(&a);
        return NULL;
    }
    const int64_t n = su[0], m = st[0], h = so[0], w = so[1];
    A.m = m;
    A.h = h;
    A.w = w;
    A.ox = ox;
    A.oy = oy;
    A.count_eps = count_eps;
    int64_t rc = 0, covered = 0, edges[RASTER_BANDS + 1];
    raster_bins bins = {0};
    Py_BEGIN_ALLOW_THREADS
    raster_tri *T = malloc((size_t)(m > 0 ? m : 1) * sizeof(raster_tri));
    A.covered = calloc(RASTER_BANDS, sizeof(int64_t));
    if (T == NULL || A.covered == NULL)
        rc = BK_NO_MEMORY;
    if (rc == 0)
        rc = raster_prepare(uv, tris, n, m, h, w, flip, ox, ox, oy, oy, T);
    A.n_bands = h < RASTER_BANDS ? h : RASTER_BANDS;
    for (int64_t b = 0; b <= A.n_bands; b++)
        edges[b] = h * b / (A.n_bands > 0 ? A.n_bands : 1);
    if (rc == 0)
        rc = raster_bin(T, m, edges, A.n_bands, &bins);
    if (rc == 0) {
        A.tri = T;
        A.bins = &bins;
        if (A.n_bands > 0 && w > 0)
            bk_parallel_for(A.n_bands, threads > 0 ? threads : bk_workers(A.n_bands), raster_band, &A);
    }
    for (int64_t b = 0; rc == 0 && b < A.n_bands; b++)
        covered += A.covered[b];
    raster_bins_free(&bins);
    free(T);
    free(A.covered);
    Py_END_ALLOW_THREADS
    if (bk_status(&a, rc, PyExc_IndexError, "uv_raster: vertex index out of range") != 0)
        return NULL;
    return PyLong_FromLongLong((long long)covered);
}

PyMethodDef bk_texels_methods[] = {
    {"uv_raster", (PyCFunction)(void (*)(void))py_uv_raster, METH_VARARGS | METH_KEYWORDS,
     "uv_raster(uv, triangles, *, offset=(0.5, 0.5), flip=True, triangle=None, bary=None, count=None, "
     "count_eps=RASTER_EDGE_EPS, threads=0) -> texels covered"},
    {NULL, NULL, 0, NULL}};

/* the rasteriser's tolerances, for the Python side (bake/texels.py) */
int bk_texels_constants(PyObject *module)
{
    return PyModule_AddObject(module, "RASTER_EDGE_EPS", PyFloat_FromDouble(BK_RASTER_EDGE_EPS)) < 0 ||
                   PyModule_AddObject(module, "RASTER_INTERIOR_EPS", PyFloat_FromDouble(BK_RASTER_INTERIOR_EPS)) < 0
               ? -1
               : 0;
}
