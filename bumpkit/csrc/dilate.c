/* Chart padding (bake/padding.py pad_map): texels near a chart take the value of
 * the nearest chart texel, in chessboard distance, the image wrapping at its edges as a
 * repeat sampler reads it. A breadth-first search from every chart texel at once, one
 * 8-connected ring per step: a texel reached in ring r copies the texel of ring r - 1
 * that reached it first, whose value came from a chart texel r - 1 away from that one,
 * so r away at most from this one (and no chart texel is nearer, or it would have been
 * reached sooner). The first ring is found by a scan, the others from the ring before.
 * Single-threaded and in a fixed order, so the result is fixed; the
 * work is the size of the band. */
#include "bk.h"

typedef struct {
    int64_t *cur, *next;
    int64_t n_cur, n_next;
} frontier;

/* dilate(image, coverage, padding) -> filled texels
 *   in/out: image (h, w, c) f32; in: coverage (h, w) bool; padding >= 0 rings */
static PyObject *py_dilate(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"image", "coverage", "padding", NULL};
    PyObject *o_img, *o_cov;
    long long padding;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOL", kwlist, &o_img, &o_cov, &padding))
        return NULL;
    bk_args a = {.n = 0};
    Py_ssize_t si[3];
    float *img = bk_array(&a, o_img, BK_F32, 1, "image", 3, BK_SHAPE(BK_ANY, BK_ANY, BK_ANY), si);
    const bool *cov = img ? bk_array(&a, o_cov, BK_BOOL, 0, "coverage", 2, BK_SHAPE(si[0], si[1]), NULL) : NULL;
    if (cov == NULL) {
        bk_release(&a);
        return NULL;
    }
    const int64_t h = si[0], w = si[1], c = si[2], hw = h * w;
    int64_t rc = 0, filled = 0;
    Py_BEGIN_ALLOW_THREADS
    /* only texels outside the charts are filled, each once: the frontiers never hold more */
    int64_t outside = 0;
    for (int64_t i = 0; i < hw; i++)
        outside += !cov[i];
    const int work = padding > 0 && outside > 0 && outside < hw; /* else nothing to fill, or no source */
    uint8_t *seen = work ? malloc((size_t)hw) : NULL;
    frontier F = {work ? malloc((size_t)outside * sizeof(int64_t)) : NULL,
                  work ? malloc((size_t)outside * sizeof(int64_t)) : NULL, 0, 0};
    if (work && (seen == NULL || F.cur == NULL || F.next == NULL)) {
        rc = BK_NO_MEMORY;
    } else if (work) {
        /* ring 1: every texel outside the charts with a chart texel among its 8 neighbours
         * copies the first of them (found by a scan: the charts may be most of the image) */
        memcpy(seen, cov, (size_t)hw);
        for (int64_t dst = 0; dst < hw; dst++) {
            if (cov[dst])
                continue;
            const int64_t y = dst / w, x = dst % w;
            for (int k = 0; k < 9; k++) {
                const int64_t src = ((y + k / 3 - 1 + h) % h) * w + (x + k % 3 - 1 + w) % w;
                if (cov[src]) {
                    memcpy(img + dst * c, img + src * c, (size_t)c * sizeof(float));
                    seen[dst] = 1;
                    F.cur[F.n_cur++] = dst;
                    break;
                }
            }
        }
        filled = F.n_cur;
        for (long long ring = 1; ring < padding && F.n_cur > 0; ring++) {
            F.n_next = 0;
            for (int64_t q = 0; q < F.n_cur; q++) {
                const int64_t src = F.cur[q], y = src / w, x = src % w;
                for (int dy = -1; dy <= 1; dy++) {
                    const int64_t yy = (y + dy + h) % h;
                    for (int dx = -1; dx <= 1; dx++) {
                        const int64_t dst = yy * w + (x + dx + w) % w;
                        if (seen[dst])
                            continue;
                        seen[dst] = 1;
                        memcpy(img + dst * c, img + src * c, (size_t)c * sizeof(float));
                        F.next[F.n_next++] = dst;
                    }
                }
            }
            filled += F.n_next;
            int64_t *t = F.cur;
            F.cur = F.next;
            F.next = t;
            F.n_cur = F.n_next;
        }
    }
    free(seen);
    free(F.cur);
    free(F.next);
    Py_END_ALLOW_THREADS
    if (bk_status(&a, rc, NULL, NULL) != 0)
        return NULL;
    return PyLong_FromLongLong((long long)filled);
}

PyMethodDef bk_dilate_methods[] = {
    {"dilate", (PyCFunction)(void (*)(void))py_dilate, METH_VARARGS | METH_KEYWORDS,
     "dilate(image, coverage, padding) -> texels filled: chart padding, nearest chart texel"},
    {NULL, NULL, 0, NULL}};
