/* Fused height -> gradient -> unit normal -> encoded texel kernels (see
 * bumpkit/maps/normalmap_kernels.py). All arithmetic is float32, in the order the reference
 * expressions give it. Row blocks run in parallel; each worker keeps a few row
 * buffers, so there are no full-size temporaries. */
#include "bk.h"
#include <math.h>

enum { K3 = 0, K5 = 1 };            /* kernel ids */
enum { U8 = 0, U16 = 1, F32 = 2 };  /* dtype codes */
#define PAD 2                       /* widest kernel radius */
#define MAX_BLOCKS 512              /* fixed row-block split: results never depend on the thread count */
#define SERIAL_TEXELS 65536         /* below this, one thread */

typedef struct {
    const uint8_t *h;        /* (H, W) heights of type hcode, C-contiguous */
    int hcode;
    const int64_t *rows;     /* (5, H): rows[k * H + y] = source row of y + k - 2 */
    const int64_t *cols;     /* (W + 4,): cols[x + 2 + k] = source column of x + k */
    const float *gx, *gy;    /* (H, W) precomputed gradients (encode_from_gradient) */
    int64_t H, W, step;
    int kind;
    float a, b, sx, sy;
    uint8_t *o;              /* (H, W, channels) of type ocode */
    int ocode, channels, quantize;
    float mul, add, maxval, amul, aadd;
    float **buf;             /* per worker: 5 * (W + 4) gathered rows, then 3 * W normal components */
} enc_args;

static inline int64_t itemsize(int code)
{
    return code == U8 ? 1 : code == U16 ? 2 : 4;
}

/* dst[j] = value at column cols[j] of a row of type code, as float32 (identity when cols is NULL) */
static void read_row(const uint8_t *src, int code, const int64_t *cols, int64_t n, float *dst)
{
#define GATHER(T)                                                 \
    do {                                                          \
        const T *s = (const T *)src;                              \
        if (cols != NULL)                                         \
            for (int64_t j = 0; j < n; j++) dst[j] = (float)s[cols[j]]; \
        else                                                      \
            for (int64_t j = 0; j < n; j++) dst[j] = (float)s[j]; \
    } while (0)
    switch (code) {
    case U8: GATHER(uint8_t); break;
    case U16: GATHER(uint16_t); break;
    default: GATHER(float); break;
    }
#undef GATHER
}

/* normalize(-sx dx, sy dy, 1) in double: a float slope of 1e20 or more squares past
 * FLT_MAX (zero or NaN normals in float); in double every finite float slope times a
 * float scale stays finite. */
static inline void normalise(float *nrm, int64_t W, int64_t x, float dx, float dy, float sx, float sy)
{
    double nx = -(double)sx * (double)dx;
    double ny = (double)sy * (double)dy;
    double inv = 1.0 / sqrt(nx * nx + ny * ny + 1.0);
    nrm[x] = (float)(nx * inv);
    nrm[W + x] = (float)(ny * inv);
    nrm[2 * W + x] = (float)inv;
}

/* v clamped to [0, maxval]; NaN -> 0 (a defined value for the integer store) */
static inline float clamp(float v, float maxval)
{
    if (!(v > 0.0f))
        v = 0.0f;
    return v < maxval ? v : maxval;
}

/* Encode one row: nrm (3, W) planar components, alpha from hrow[x] (channels == 4). */
static void write_row(uint8_t *orow, const enc_args *A, const float *nrm, const float *hrow)
{
    const int64_t W = A->W;
    const int ch = A->channels;
    const float mul = A->mul, add = A->add, maxval = A->maxval, amul = A->amul, aadd = A->aadd;
    const int q = A->quantize;
#define PUT(T)                                                    \
    do {                                                          \
        T *o = (T *)orow;                                         \
        for (int64_t x = 0; x < W; x++)                           \
            for (int c = 0; c < 3; c++) {                         \
                float v = nrm[c * W + x] * mul + add;             \
                if (q) v = clamp(v, maxval);                      \
                o[x * ch + c] = (T)v;                             \
            }                                                     \
        if (ch == 4)                                              \
            for (int64_t x = 0; x < W; x++) {                     \
                float v = hrow[x] * amul + aadd;                  \
                if (q) v = clamp(v, maxval);                      \
                o[x * 4 + 3] = (T)v;                              \
            }                                                     \
    } while (0)
    switch (A->ocode) {
    case U8: PUT(uint8_t); break;
    case U16: PUT(uint16_t); break;
    default: PUT(float); break;
    }
#undef PUT
}

static int height_task(void *ctx, int64_t blk, int worker)
{
    const enc_args *A = (const enc_args *)ctx;
    const int64_t H = A->H, W = A->W, WP = W + 2 * PAD;
    const int64_t hstride = W * itemsize(A->hcode), ostride = W * A->channels * itemsize(A->ocode);
    float *buf = A->buf[worker];
    float *nrm = buf + 5 * WP;
    const float *up2 = buf, *up = buf + WP, *mid = buf + 2 * WP, *dn = buf + 3 * WP, *dn2 = buf + 4 * WP;
    const float a = A->a, b = A->b, sx = A->sx, sy = A->sy;
    const float half = 0.5f, twelfth = (float)(1.0 / 12.0), eight = 8.0f;
    int64_t y1 = (blk + 1) * A->step < H ? (blk + 1) * A->step : H;
    for (int64_t y = blk * A->step; y < y1; y++) {
        for (int k = 0; k < 5; k++) {
            if (A->kind == K3 && (k == 0 || k == 4))
                continue;
            read_row(A->h + A->rows[k * H + y] * hstride, A->hcode, A->cols, WP, buf + k * WP);
        }
        if (A->kind == K3) {
            if (a == 0.0f) {
                for (int64_t x = 0; x < W; x++) {
                    int64_t c = x + PAD;
                    normalise(nrm, W, x, (mid[c + 1] - mid[c - 1]) * half, (dn[c] - up[c]) * half, sx, sy);
                }
            } else {
                for (int64_t x = 0; x < W; x++) {
                    int64_t c = x + PAD;
                    float dx = (a * (up[c + 1] - up[c - 1] + dn[c + 1] - dn[c - 1])
                                + b * (mid[c + 1] - mid[c - 1])) * half;
                    float dy = (a * (dn[c - 1] - up[c - 1] + dn[c + 1] - up[c + 1])
                                + b * (dn[c] - up[c])) * half;
                    normalise(nrm, W, x, dx, dy, sx, sy);
                }
            }
        } else {
            for (int64_t x = 0; x < W; x++) {
                int64_t c = x + PAD;
                float dx = (eight * (mid[c + 1] - mid[c - 1]) - (mid[c + 2] - mid[c - 2])) * twelfth;
                float dy = (eight * (dn[c] - up[c]) - (dn2[c] - up2[c])) * twelfth;
                normalise(nrm, W, x, dx, dy, sx, sy);
            }
        }
        write_row(A->o + y * ostride, A, nrm, mid + PAD);
    }
    return 0;
}

static int gradient_task(void *ctx, int64_t blk, int worker)
{
    const enc_args *A = (const enc_args *)ctx;
    const int64_t H = A->H, W = A->W;
    const int64_t hstride = W * itemsize(A->hcode), ostride = W * A->channels * itemsize(A->ocode);
    float *hrow = A->buf[worker];
    float *nrm = hrow + W;
    int64_t y1 = (blk + 1) * A->step < H ? (blk + 1) * A->step : H;
    for (int64_t y = blk * A->step; y < y1; y++) {
        if (A->channels == 4)
            read_row(A->h + y * hstride, A->hcode, NULL, W, hrow);
        const float *gx = A->gx + y * W, *gy = A->gy + y * W;
        for (int64_t x = 0; x < W; x++)
            normalise(nrm, W, x, gx[x], gy[x], A->sx, A->sy);
        write_row(A->o + y * ostride, A, nrm, hrow);
    }
    return 0;
}

/* Run fn over the fixed row blocks with per-worker buffers of per_worker floats.
 * Returns 0, or -1 when memory could not be allocated. */
static int run_blocks(enc_args *A, bk_task_fn fn, int64_t per_worker)
{
    int64_t H = A->H;
    int64_t nblocks = H < MAX_BLOCKS ? H : MAX_BLOCKS;
    A->step = (H + nblocks - 1) / nblocks;
    nblocks = (H + A->step - 1) / A->step;
    int workers = H * A->W >= SERIAL_TEXELS ? bk_workers(nblocks) : 1;
    float *bufs[BK_MAX_WORKERS] = {NULL};
    int rc = 0;
    for (int w = 0; w < workers; w++) {
        bufs[w] = (float *)malloc((size_t)per_worker * sizeof(float));
        if (bufs[w] == NULL) {
            rc = -1;
            break;
        }
    }
    if (rc == 0) {
        A->buf = bufs;
        rc = bk_parallel_for(nblocks, workers, fn, A);
    }
    for (int w = 0; w < workers; w++)
        free(bufs[w]);
    return rc;
}


static const enum bk_type SAMPLE_TYPE[] = {BK_U8, BK_U16, BK_F32}; /* by dtype code */

/* The dtype code of an image array: uint8, uint16 or float32 samples; -1 with
 * TypeError set otherwise. */
static int sample_code(PyObject *obj, const char *name)
{
    Py_buffer v;
    if (PyObject_GetBuffer(obj, &v, PyBUF_RECORDS_RO) != 0)
        return -1;
    int code = -1;
    for (int c = U8; c <= F32 && code < 0; c++)
        if (v.itemsize == bk_itemsize(SAMPLE_TYPE[c]) && bk_format_ok(v.format, SAMPLE_TYPE[c]))
            code = c;
    PyBuffer_Release(&v);
    if (code < 0)
        PyErr_Format(PyExc_TypeError, "%s: samples must be uint8, uint16 or float32", name);
    return code;
}

/* out: (H, W, 3 or 4) of uint8, uint16 (both need quantize) or float32. */
static void *get_out(bk_args *a, PyObject *o_out, enc_args *A)
{
    Py_ssize_t s[3];
    if ((A->ocode = sample_code(o_out, "out")) < 0)
        return NULL;
    if (!(A->o = bk_array(a, o_out, SAMPLE_TYPE[A->ocode], 1, "out", 3, BK_SHAPE(A->H, A->W, BK_ANY), s)))
        return NULL;
    A->channels = (int)s[2];
    if ((A->channels != 3 && A->channels != 4) || (A->ocode != F32 && !A->quantize)) {
        PyErr_SetString(PyExc_ValueError, "out: 3 or 4 channels; integer samples need quantize=True");
        return NULL;
    }
    return A->o;
}

#define ENCODING_KEYWORDS "mul", "add", "quantize", "maxval", "amul", "aadd"
#define ENCODING_DEFAULTS .mul = 1.0f, .add = 0.0f, .quantize = 0, .maxval = 1.0f, .amul = 0.0f, .aadd = 0.0f

static PyObject *py_encode_from_height(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"height", "out", "rows", "cols", "kernel", "a", "b", "sx", "sy",
                             ENCODING_KEYWORDS, NULL};
    PyObject *o_h, *o_out, *o_rows = NULL, *o_cols = NULL;
    enc_args A = {.gx = NULL, .gy = NULL, .kind = K3, .a = 0.0f, .b = 1.0f, .sx = 1.0f, .sy = 1.0f,
                  ENCODING_DEFAULTS};
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OO|$OOiffffffpfff", kwlist, &o_h, &o_out,
                                     &o_rows, &o_cols, &A.kind, &A.a, &A.b, &A.sx, &A.sy, &A.mul,
                                     &A.add, &A.quantize, &A.maxval, &A.amul, &A.aadd))
        return NULL;
    if (o_rows == NULL || o_cols == NULL || (A.kind != K3 && A.kind != K5)) {
        PyErr_SetString(PyExc_ValueError,
                        "encode_from_height: needs rows, cols and kernel 0 (3x3) or 1 (5-tap)");
        return NULL;
    }
    bk_args a = {.n = 0};
    Py_ssize_t s[2];
    if ((A.hcode = sample_code(o_h, "height")) < 0 ||
        !(A.h = bk_array(&a, o_h, SAMPLE_TYPE[A.hcode], 0, "height", 2, BK_SHAPE(BK_ANY, BK_ANY), s)))
        goto fail;
    A.H = s[0];
    A.W = s[1];
    if (A.H < 1 || A.W < 1) {
        PyErr_SetString(PyExc_ValueError, "height: empty image");
        goto fail;
    }
    if (!(A.rows = bk_array(&a, o_rows, BK_I64, 0, "rows", 2, BK_SHAPE(5, A.H), NULL)) ||
        !(A.cols = bk_array(&a, o_cols, BK_I64, 0, "cols", 1, BK_SHAPE(A.W + 2 * PAD), NULL)) ||
        !get_out(&a, o_out, &A))
        goto fail;
    bool ok = true;
    for (int64_t i = 0; i < 5 * A.H; i++)
        ok = ok && A.rows[i] >= 0 && A.rows[i] < A.H;
    for (int64_t i = 0; i < A.W + 2 * PAD; i++)
        ok = ok && A.cols[i] >= 0 && A.cols[i] < A.W;
    if (!ok) {
        PyErr_SetString(PyExc_ValueError, "encode_from_height: row or column index out of range");
        goto fail;
    }
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = run_blocks(&A, height_task, 5 * (A.W + 2 * PAD) + 3 * A.W);
    Py_END_ALLOW_THREADS
    return bk_done(&a, rc);
fail:
    bk_release(&a);
    return NULL;
}

static PyObject *py_encode_from_gradient(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"gx", "gy", "out", "height", "sx", "sy", ENCODING_KEYWORDS, NULL};
    PyObject *o_gx, *o_gy, *o_out, *o_h = Py_None;
    enc_args A = {.rows = NULL, .cols = NULL, .h = NULL, .hcode = U8, .kind = K3, .a = 0.0f,
                  .b = 1.0f, .sx = 1.0f, .sy = 1.0f, ENCODING_DEFAULTS};
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOO|$Offffpfff", kwlist, &o_gx, &o_gy, &o_out,
                                     &o_h, &A.sx, &A.sy, &A.mul, &A.add, &A.quantize, &A.maxval,
                                     &A.amul, &A.aadd))
        return NULL;
    bk_args a = {.n = 0};
    Py_ssize_t s[2];
    if (!(A.gx = bk_array(&a, o_gx, BK_F32, 0, "gx", 2, BK_SHAPE(BK_ANY, BK_ANY), s)))
        goto fail;
    A.H = s[0];
    A.W = s[1];
    if (A.H < 1 || A.W < 1) {
        PyErr_SetString(PyExc_ValueError, "gx: empty image");
        goto fail;
    }
    if (!(A.gy = bk_array(&a, o_gy, BK_F32, 0, "gy", 2, BK_SHAPE(A.H, A.W), NULL)) ||
        !get_out(&a, o_out, &A))
        goto fail;
    if (A.channels == 4) { /* the alpha source */
        if (o_h == Py_None) {
            PyErr_SetString(PyExc_ValueError, "encode_from_gradient: 4 channels need the height");
            goto fail;
        }
        if ((A.hcode = sample_code(o_h, "height")) < 0 ||
            !(A.h = bk_array(&a, o_h, SAMPLE_TYPE[A.hcode], 0, "height", 2, BK_SHAPE(A.H, A.W), NULL)))
            goto fail;
    }
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = run_blocks(&A, gradient_task, 4 * A.W);
    Py_END_ALLOW_THREADS
    return bk_done(&a, rc);
fail:
    bk_release(&a);
    return NULL;
}

PyMethodDef bk_normalmap_methods[] = {
    {"encode_from_height", (PyCFunction)(void (*)(void))py_encode_from_height,
     METH_VARARGS | METH_KEYWORDS,
     "encode_from_height(height, out, *, rows, cols, kernel, a, b, sx, sy, mul, add, quantize, "
     "maxval, amul, aadd)"},
    {"encode_from_gradient", (PyCFunction)(void (*)(void))py_encode_from_gradient,
     METH_VARARGS | METH_KEYWORDS,
     "encode_from_gradient(gx, gy, out, *, height=None, sx, sy, mul, add, quantize, maxval, amul, "
     "aadd)"},
    {NULL, NULL, 0, NULL}};
