/* Stage 6 kernel: frames for degenerate triangles (see degenerate.py). */
#include "bk.h"

/* Each corner of a degenerate triangle copies the frame of the first corner, in
 * triangle then corner order over the good triangles, with the same welded id. */
static int copy_degenerate(const int64_t *tw, const int64_t *good, int64_t n_good,
                           const int64_t *degen, int64_t n_degen, int64_t n_ids,
                           float *tangent, float *bitangent, bool *orient, bool *reached)
{
    int64_t *first = (int64_t *)malloc((size_t)(n_ids > 0 ? n_ids : 1) * sizeof(int64_t));
    if (first == NULL)
        return -1;
    for (int64_t v = 0; v < n_ids; v++)
        first[v] = -1;
    for (int64_t r = 0; r < n_good; r++) {
        int64_t f = good[r];
        for (int k = 0; k < 3; k++) {
            int64_t v = tw[3 * f + k];
            if (first[v] < 0)
                first[v] = 3 * f + k;
        }
    }
    for (int64_t r = 0; r < n_degen; r++) {
        int64_t f = degen[r];
        for (int k = 0; k < 3; k++) {
            int64_t j = first[tw[3 * f + k]];
            if (j < 0)
                continue;
            for (int d = 0; d < 3; d++) {
                tangent[3 * (3 * f + k) + d] = tangent[3 * j + d];
                bitangent[3 * (3 * f + k) + d] = bitangent[3 * j + d];
            }
            orient[3 * f + k] = orient[j];
            reached[3 * f + k] = reached[j];
        }
    }
    free(first);
    return 0;
}

static PyObject *py_copy_degenerate(PyObject *self, PyObject *args)
{
    PyObject *o_tw, *o_good, *o_degen, *o_t, *o_b, *o_orient, *o_reached;
    Py_ssize_t m, n_good, n_degen, n_ids;
    if (!PyArg_ParseTuple(args, "OOOnOOOOnnn", &o_tw, &o_good, &o_degen, &n_ids, &o_t, &o_b,
                          &o_orient, &o_reached, &m, &n_good, &n_degen))
        return NULL;
    bk_args a = {.n = 0};
    const int64_t *tw = bk_in(&a, o_tw, BK_I64, 3 * m, "tw");
    const int64_t *good = tw ? bk_in(&a, o_good, BK_I64, n_good, "good") : NULL;
    const int64_t *degen = good ? bk_in(&a, o_degen, BK_I64, n_degen, "degenerate") : NULL;
    float *tangent = degen ? bk_out(&a, o_t, BK_F32, 9 * m, "tangent") : NULL;
    float *bitangent = tangent ? bk_out(&a, o_b, BK_F32, 9 * m, "bitangent") : NULL;
    bool *orient = bitangent ? bk_out(&a, o_orient, BK_BOOL, 3 * m, "orient") : NULL;
    bool *reached = orient ? bk_out(&a, o_reached, BK_BOOL, 3 * m, "reached") : NULL;
    if (reached == NULL) {
        bk_release(&a);
        return NULL;
    }
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = copy_degenerate(tw, good, n_good, degen, n_degen, n_ids, tangent, bitangent, orient, reached);
    Py_END_ALLOW_THREADS
    return bk_done(&a, rc);
}

PyMethodDef bk_degenerate_methods[] = {
    {"copy_degenerate", py_copy_degenerate, METH_VARARGS,
     "copy_degenerate(tw, good, degenerate, n_ids, tangent, bitangent, orient, reached, m, n_good, n_degen)"},
    {NULL, NULL, 0, NULL}};
