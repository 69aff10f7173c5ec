/* PNG row filtering for bumpkit/io/png.py: every row Paeth-filtered, with the filter
 * type byte (4) in front, ready for one deflate call over the whole image. */
#include "bk.h"

typedef struct {
    const uint8_t *rows; /* (H, n) bytes as stored */
    uint8_t *out;        /* (H, 1 + n) */
    int64_t H, n, bpp, step;
    int swap;            /* swap each byte pair: little-endian 16-bit -> PNG's big-endian */
} paeth_args;

/* The PNG Paeth predictor, branch-free so that the loop vectorises. */
static inline uint8_t paeth(int a, int b, int c, int x)
{
    int pa = b - c, pb = a - c, pc = a + b - c - c;
    pa = pa < 0 ? -pa : pa;
    pb = pb < 0 ? -pb : pb;
    pc = pc < 0 ? -pc : pc;
    int bc = pb <= pc ? b : c;
    int pred = ((pa <= pb) & (pa <= pc)) ? a : bc;
    return (uint8_t)((x - pred) & 255);
}

/* One filtered row o[0..n) from the row cur and the row above prev (NULL for the
 * first row: all zeros, so Paeth reduces to Sub as the PNG spec defines). Bytes
 * before the row start count as zero. */
static void filter_row(const uint8_t *restrict cur, const uint8_t *restrict prev, uint8_t *restrict o,
                       int64_t n, int64_t bpp)
{
    int64_t head = bpp < n ? bpp : n;
    if (prev == NULL) {
        for (int64_t i = 0; i < head; i++)
            o[i] = paeth(0, 0, 0, cur[i]);
        for (int64_t i = head; i < n; i++)
            o[i] = paeth(cur[i - bpp], 0, 0, cur[i]);
        return;
    }
    for (int64_t i = 0; i < head; i++)
        o[i] = paeth(0, prev[i], 0, cur[i]);
    for (int64_t i = head; i < n; i++)
        o[i] = paeth(cur[i - bpp], prev[i], prev[i - bpp], cur[i]);
}

static inline void swap_pairs(const uint8_t *restrict src, uint8_t *restrict dst, int64_t n)
{
    for (int64_t i = 0; i < n; i += 2) {
        dst[i] = src[i + 1];
        dst[i + 1] = src[i];
    }
}

/* rows [task * step, (task + 1) * step) */
static int paeth_task(void *ctx, int64_t task, int worker)
{
    (void)worker;
    const paeth_args *A = (const paeth_args *)ctx;
    const int64_t n = A->n, y0 = task * A->step;
    const int64_t y1 = y0 + A->step < A->H ? y0 + A->step : A->H;
    uint8_t *buf = NULL, *cur = NULL, *prev = NULL;
    if (A->swap && n > 0) {
        buf = (uint8_t *)malloc((size_t)(2 * n));
        if (buf == NULL)
            return -1;
        cur = buf;
        prev = buf + n;
        if (y0 > 0)
            swap_pairs(A->rows + (y0 - 1) * n, prev, n);
    }
    for (int64_t r = y0; r < y1; r++) {
        uint8_t *o = A->out + r * (n + 1);
        o[0] = 4;
        const uint8_t *c, *p;
        if (buf != NULL) {
            swap_pairs(A->rows + r * n, cur, n);
            c = cur;
            p = r > 0 ? prev : NULL;
        } else {
            c = A->rows + r * n;
            p = r > 0 ? c - n : NULL;
        }
        filter_row(c, p, o + 1, n, A->bpp);
        if (buf != NULL) {
            uint8_t *t = cur;
            cur = prev;
            prev = t;
        }
    }
    free(buf);
    return 0;
}

#define PAETH_MAX_TASKS 256 /* fixed split: the result does not depend on the thread count */

static PyObject *py_paeth_filter(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"rows", "out", "bpp", "swap", NULL};
    PyObject *o_rows, *o_out;
    Py_ssize_t bpp = 0;
    int swap = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OO|$np", kwlist, &o_rows, &o_out, &bpp, &swap))
        return NULL;
    bk_args a = {.n = 0};
    Py_ssize_t s[2] = {0, 0};
    paeth_args A = {.bpp = bpp, .swap = swap};
    if (!(A.rows = bk_array(&a, o_rows, BK_U8, 0, "rows", 2, BK_SHAPE(BK_ANY, BK_ANY), s))) {
        bk_release(&a);
        return NULL;
    }
    const int64_t H = A.H = s[0], n = A.n = s[1];
    if (!(A.out = bk_array(&a, o_out, BK_U8, 1, "out", 2, BK_SHAPE(H, n + 1), NULL))) {
        bk_release(&a);
        return NULL;
    }
    if (bpp < 0 || (swap && n % 2 != 0)) {
        bk_release(&a);
        PyErr_SetString(PyExc_ValueError, "paeth_filter: bpp < 0, or an odd row length to byte-swap");
        return NULL;
    }
    int64_t n_tasks = H < PAETH_MAX_TASKS ? H : PAETH_MAX_TASKS;
    int rc = 0;
    if (n_tasks > 0) {
        A.step = (H + n_tasks - 1) / n_tasks;
        n_tasks = (H + A.step - 1) / A.step;
        int workers = H * n >= (1 << 18) ? bk_workers(n_tasks) : 1;
        Py_BEGIN_ALLOW_THREADS
        rc = bk_parallel_for(n_tasks, workers, paeth_task, &A);
        Py_END_ALLOW_THREADS
    }
    return bk_done(&a, rc);
}

PyMethodDef bk_png_methods[] = {
    {"paeth_filter", (PyCFunction)(void (*)(void))py_paeth_filter, METH_VARARGS | METH_KEYWORDS,
     "paeth_filter(rows, out, *, bpp, swap=False): rows (H, n) uint8 -> out (H, n + 1) uint8"},
    {NULL, NULL, 0, NULL}};
