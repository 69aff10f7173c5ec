/* The divergence of an encoded normal map's tangent-plane components (maps/curvature.py
 * normal_map_curvature): decode, normalise and difference in one pass, no full-size
 * temporaries.
 *
 * Each texel decodes as maps/normalmap.py decode_normals does: v = s * (2 / max) - 1 for
 * uint8/uint16 samples, v = 2 s - 1 for float32, normalised (a zero vector reads as
 * (0, 0, 1)). The output is scale * ((nx(y, x+1) - nx(y, x-1)) - green * (ny(y+1, x) -
 * ny(y-1, x))), the neighbours taken from the caller's row and column tables (edge modes
 * decided in numpy, as normalmap.c does). Work is split into fixed blocks of rows; float
 * arithmetic only, so the result does not depend on the thread count. */
#include "bk.h"
#include <math.h>

#define DIV_ROWS_PER_TASK 16

enum { S_U8, S_U16, S_F32 };

typedef struct {
    const void *texels;
    int kind, channels;
    const int64_t *rows; /* (3, H) */
    const int64_t *cols; /* (3, W) */
    float green, scale;
    float *out;   /* (H, W) */
    float *rowbuf; /* (workers, 2, DIV_ROWS_PER_TASK + 2, W): nx and ny of a block's rows */
    int64_t H, W;
} div_ctx;

static inline void decode(const div_ctx *c, int64_t y, int64_t x, float *nx, float *ny)
{
    const int64_t i = (y * c->W + x) * c->channels;
    float v[3];
    if (c->kind == S_U8) {
        const uint8_t *t = (const uint8_t *)c->texels + i;
        for (int k = 0; k < 3; k++)
            v[k] = (float)t[k] * (2.0f / 255.0f) - 1.0f;
    } else if (c->kind == S_U16) {
        const uint16_t *t = (const uint16_t *)c->texels + i;
        for (int k = 0; k < 3; k++)
            v[k] = (float)t[k] * (2.0f / 65535.0f) - 1.0f;
    } else {
        const float *t = (const float *)c->texels + i;
        for (int k = 0; k < 3; k++)
            v[k] = t[k] * 2.0f - 1.0f;
    }
    const float norm = sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (norm < 1e-12f) {
        *nx = 0.0f;
        *ny = 0.0f;
        return;
    }
    *nx = v[0] / norm;
    *ny = v[1] / norm;
}

static int div_task(void *p, int64_t task, int worker)
{
    div_ctx *c = (div_ctx *)p;
    const int64_t W = c->W, y0 = task * DIV_ROWS_PER_TASK;
    const int64_t y1 = y0 + DIV_ROWS_PER_TASK < c->H ? y0 + DIV_ROWS_PER_TASK : c->H;
    /* the block's rows and one more on each side, each decoded once: slot j holds row
     * y0 + j - 1 (inside the image) or the row table's neighbour (at the block's ends) */
    float *nx = c->rowbuf + (int64_t)worker * 2 * (DIV_ROWS_PER_TASK + 2) * W;
    float *ny = nx + (DIV_ROWS_PER_TASK + 2) * W;
    const int64_t n = y1 - y0;
    for (int64_t j = 0; j < n + 2; j++) {
        const int64_t src = j == 0 ? c->rows[y0] : j == n + 1 ? c->rows[2 * c->H + y1 - 1] : y0 + j - 1;
        for (int64_t x = 0; x < W; x++)
            decode(c, src, x, &nx[j * W + x], &ny[j * W + x]);
    }
    for (int64_t j = 1; j <= n; j++) {
        const float *row = nx + j * W, *up = ny + (j - 1) * W, *down = ny + (j + 1) * W;
        float *o = c->out + (y0 + j - 1) * W;
        for (int64_t x = 0; x < W; x++) {
            const float dx = row[c->cols[2 * W + x]] - row[c->cols[x]];
            const float dy = down[x] - up[x];
            o[x] = (dx - c->green * dy) * c->scale;
        }
    }
    return 0;
}

/* normal_divergence(texels, *, rows, cols, green, scale, out)
 *   in: texels (H, W, C >= 3) u8, u16 or f32; rows (3, H) i64; cols (3, W) i64
 *   out: (H, W) f32 */
static PyObject *py_normal_divergence(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"texels", "rows", "cols", "green", "scale", "out", NULL};
    PyObject *ot, *orows = NULL, *ocols = NULL, *oout = NULL;
    float green = 1.0f, scale = 1.0f;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O|$OOffO", kwlist, &ot, &orows, &ocols, &green, &scale, &oout))
        return NULL;
    PyObject *const objs[] = {orows, ocols, oout};
    const char *const names[] = {"rows", "cols", "out"};
    if (!bk_required(objs, names, 3, "normal_divergence"))
        return NULL;
    static const enum bk_type types[] = {BK_U8, BK_U16, BK_F32};
    Py_buffer v;
    if (PyObject_GetBuffer(ot, &v, PyBUF_RECORDS_RO) != 0)
        return NULL;
    int kind = -1;
    for (int k = 0; k < 3 && kind < 0; k++)
        if (v.itemsize == bk_itemsize(types[k]) && bk_format_ok(v.format, types[k]))
            kind = k;
    PyBuffer_Release(&v);
    if (kind < 0) {
        PyErr_SetString(PyExc_TypeError, "texels: samples must be uint8, uint16 or float32");
        return NULL;
    }
    bk_args a = {.n = 0};
    Py_ssize_t st[3];
    const void *tex = bk_array(&a, ot, types[kind], 0, "texels", 3, BK_SHAPE(BK_ANY, BK_ANY, BK_ANY), st);
    const int64_t *rows = tex ? bk_array(&a, orows, BK_I64, 0, "rows", 2, BK_SHAPE(3, st[0]), NULL) : NULL;
    const int64_t *cols = rows ? bk_array(&a, ocols, BK_I64, 0, "cols", 2, BK_SHAPE(3, st[1]), NULL) : NULL;
    float *out = cols ? bk_array(&a, oout, BK_F32, 1, "out", 2, BK_SHAPE(st[0], st[1]), NULL) : NULL;
    if (out == NULL) {
        bk_release(&a);
        return NULL;
    }
    if (st[2] < 3) {
        bk_release(&a);
        PyErr_SetString(PyExc_ValueError, "texels: need 3 or more channels");
        return NULL;
    }
    const int64_t H = st[0], W = st[1];
    int64_t rc = 0;
    Py_BEGIN_ALLOW_THREADS
    for (int64_t i = 0; i < 3 * H && rc == 0; i++)
        if (rows[i] < 0 || rows[i] >= H)
            rc = BK_OUT_OF_RANGE;
    for (int64_t i = 0; i < 3 * W && rc == 0; i++)
        if (cols[i] < 0 || cols[i] >= W)
            rc = BK_OUT_OF_RANGE;
    if (rc == 0) {
        const int64_t n_tasks = (H + DIV_ROWS_PER_TASK - 1) / DIV_ROWS_PER_TASK;
        const int workers = bk_workers(n_tasks);
        div_ctx c = {tex, kind, (int)st[2], rows, cols, green, scale, out,
                     malloc((size_t)workers * 2 * (DIV_ROWS_PER_TASK + 2) * (size_t)W * sizeof(float)), H, W};
        if (c.rowbuf == NULL)
            rc = BK_NO_MEMORY;
        else
            rc = bk_parallel_for(n_tasks, workers, div_task, &c);
        free(c.rowbuf);
    }
    Py_END_ALLOW_THREADS
    if (bk_status(&a, rc, PyExc_IndexError, "normal_divergence: a row or column index is out of range") != 0)
        return NULL;
    Py_RETURN_NONE;
}

PyMethodDef bk_curvature_methods[] = {
    {"normal_divergence", (PyCFunction)(void (*)(void))py_normal_divergence, METH_VARARGS | METH_KEYWORDS,
     "normal_divergence(texels, *, rows, cols, green, scale, out): divergence of an encoded normal map"},
    {NULL, NULL, 0, NULL}};
