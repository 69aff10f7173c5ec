/* Horizon-based ambient occlusion of a height field (maps/height_ao.py height_ao).
 *
 * For each texel and each of D directions, the horizon is the largest elevation
 * tangent t = (h(p + o) - h(p)) * factor[d][s] over the direction's S sample offsets
 * o = offsets[d][s] (integer texels; factor = slope scale / |o| is computed by the
 * caller), floored at 0 (the tangent plane of the flat map). The texel's AO is the
 * cosine-weighted share of the sky above every horizon, mean over d of 1 / (1 + t^2)
 * (= cos^2 of the horizon's elevation; the derivation is in height_ao.py).
 *
 * The image is first copied into rows padded by R texels on each side through the
 * caller's column table (edge modes decided in numpy), so every sample run is a
 * contiguous load the compiler vectorises; source rows come from the row table.
 * Work is split into fixed blocks of rows; every texel is computed by the same
 * arithmetic whatever the thread count. */
#include "bk.h"

#define AO_ROWS_PER_TASK 8

typedef struct {
    const float *h;        /* (H, W) */
    const int64_t *rows;   /* (2R + 1, H): source row of y + k - R */
    const int64_t *cols;   /* (W + 2R,): source column of x - R */
    const int64_t *offsets; /* (D, S, 2): dx, dy */
    const float *factor;   /* (D, S) */
    float *padded;         /* (H, W + 2R) scratch */
    float *horizon;        /* (workers, D, W) scratch */
    float *out;            /* (H, W) */
    int64_t H, W, R, D, S;
} ao_ctx;

static int pad_task(void *p, int64_t task, int worker)
{
    (void)worker;
    ao_ctx *c = (ao_ctx *)p;
    const int64_t wp = c->W + 2 * c->R;
    for (int64_t y = task * AO_ROWS_PER_TASK; y < c->H && y < (task + 1) * AO_ROWS_PER_TASK; y++) {
        const float *src = c->h + y * c->W;
        float *dst = c->padded + y * wp;
        for (int64_t x = 0; x < wp; x++)
            dst[x] = src[c->cols[x]];
    }
    return 0;
}

static int ao_task(void *p, int64_t task, int worker)
{
    ao_ctx *c = (ao_ctx *)p;
    const int64_t W = c->W, R = c->R, D = c->D, S = c->S, wp = W + 2 * R;
    float *hz = c->horizon + (int64_t)worker * D * W;
    for (int64_t y = task * AO_ROWS_PER_TASK; y < c->H && y < (task + 1) * AO_ROWS_PER_TASK; y++) {
        const float *centre = c->padded + y * wp + R;
        for (int64_t d = 0; d < D; d++) {
            float *m = hz + d * W;
            for (int64_t x = 0; x < W; x++)
                m[x] = 0.0f;
            for (int64_t s = 0; s < S; s++) {
                const int64_t dx = c->offsets[(d * S + s) * 2], dy = c->offsets[(d * S + s) * 2 + 1];
                const int64_t sy = c->rows[(dy + R) * c->H + y];
                const float *src = c->padded + sy * wp + R + dx;
                const float f = c->factor[d * S + s];
                for (int64_t x = 0; x < W; x++) {
                    const float t = (src[x] - centre[x]) * f;
                    m[x] = t > m[x] ? t : m[x];
                }
            }
        }
        float *o = c->out + y * W;
        for (int64_t x = 0; x < W; x++)
            o[x] = 0.0f;
        for (int64_t d = 0; d < D; d++) {
            const float *m = hz + d * W;
            for (int64_t x = 0; x < W; x++)
                o[x] += 1.0f / (1.0f + m[x] * m[x]);
        }
        const float inv = 1.0f / (float)D;
        for (int64_t x = 0; x < W; x++)
            o[x] *= inv;
    }
    return 0;
}

/* height_ao(height, *, rows, cols, offsets, factor, out)
 *   in: height (H, W) f32; rows (2R + 1, H) i64; cols (W + 2R,) i64 (values < W);
 *       offsets (D, S, 2) i64 with |dx|, |dy| <= R; factor (D, S) f32
 *   out: (H, W) f32 */
static PyObject *py_height_ao(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"height", "rows", "cols", "offsets", "factor", "out", NULL};
    PyObject *oh, *orows = NULL, *ocols = NULL, *ooff = NULL, *ofac = NULL, *oout = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O|$OOOOO", kwlist, &oh, &orows, &ocols, &ooff, &ofac, &oout))
        return NULL;
    PyObject *const objs[] = {orows, ocols, ooff, ofac, oout};
    const char *const names[] = {"rows", "cols", "offsets", "factor", "out"};
    if (!bk_required(objs, names, 5, "height_ao"))
        return NULL;
    bk_args a = {.n = 0};
    Py_ssize_t sh[2], sr[2], so[3];
    const float *h = bk_array(&a, oh, BK_F32, 0, "height", 2, BK_SHAPE(BK_ANY, BK_ANY), sh);
    const int64_t *rows = h ? bk_array(&a, orows, BK_I64, 0, "rows", 2, BK_SHAPE(BK_ANY, sh[0]), sr) : NULL;
    const int64_t R = rows ? (sr[0] - 1) / 2 : 0;
    const int64_t *cols = rows ? bk_array(&a, ocols, BK_I64, 0, "cols", 1, BK_SHAPE(sh[1] + 2 * R), NULL) : NULL;
    const int64_t *off = cols ? bk_array(&a, ooff, BK_I64, 0, "offsets", 3, BK_SHAPE(BK_ANY, BK_ANY, 2), so) : NULL;
    const float *fac = off ? bk_array(&a, ofac, BK_F32, 0, "factor", 2, BK_SHAPE(so[0], so[1]), NULL) : NULL;
    float *out = fac ? bk_array(&a, oout, BK_F32, 1, "out", 2, BK_SHAPE(sh[0], sh[1]), NULL) : NULL;
    if (out == NULL) {
        bk_release(&a);
        return NULL;
    }
    const int64_t H = sh[0], W = sh[1], D = so[0], S = so[1];
    if (sr[0] % 2 != 1 || D < 1) {
        bk_release(&a);
        PyErr_SetString(PyExc_ValueError, "height_ao: rows must have 2R + 1 entries and offsets one direction or more");
        return NULL;
    }
    int64_t rc = 0;
    Py_BEGIN_ALLOW_THREADS
    for (int64_t i = 0; i < (2 * R + 1) * H && rc == 0; i++)
        if (rows[i] < 0 || rows[i] >= H)
            rc = BK_OUT_OF_RANGE;
    for (int64_t i = 0; i < W + 2 * R && rc == 0; i++)
        if (cols[i] < 0 || cols[i] >= W)
            rc = BK_OUT_OF_RANGE;
    for (int64_t i = 0; i < D * S * 2 && rc == 0; i++)
        if (off[i] < -R || off[i] > R)
            rc = BK_OUT_OF_RANGE;
    if (rc == 0) {
        const int64_t n_tasks = (H + AO_ROWS_PER_TASK - 1) / AO_ROWS_PER_TASK;
        const int workers = bk_workers(n_tasks);
        const size_t pbytes = (size_t)H * (size_t)(W + 2 * R) * sizeof(float);
        ao_ctx c = {h, rows, cols, off, fac, malloc(pbytes), malloc((size_t)workers * D * W * sizeof(float)),
                    out, H, W, R, D, S};
        if (c.padded == NULL || c.horizon == NULL) {
            rc = BK_NO_MEMORY;
        } else {
            bk_hint_huge(c.padded, pbytes);
            rc = bk_parallel_for(n_tasks, workers, pad_task, &c);
            if (rc == 0)
                rc = bk_parallel_for(n_tasks, workers, ao_task, &c);
        }
        free(c.padded);
        free(c.horizon);
    }
    Py_END_ALLOW_THREADS
    if (bk_status(&a, rc, PyExc_IndexError, "height_ao: a row, column or offset is out of range") != 0)
        return NULL;
    Py_RETURN_NONE;
}

PyMethodDef bk_height_ao_methods[] = {
    {"height_ao", (PyCFunction)(void (*)(void))py_height_ao, METH_VARARGS | METH_KEYWORDS,
     "height_ao(height, *, rows, cols, offsets, factor, out): horizon-based AO of a height field"},
    {NULL, NULL, 0, NULL}};
