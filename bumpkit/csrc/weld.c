/* Welding kernels: rows equal in every key -> one indexed vertex (see weld.py). */
#include "bk.h"

/* Hash-weld rows of a (m, w) uint32 array: FNV-1a over the words, open addressing
 * with linear probing. Fills index (numbered by first appearance) and rep[0:k];
 * returns k, or -1 when the table could not be allocated. */
static int64_t first_occurrence_ids(const uint32_t *words, int64_t m, int64_t w, int64_t *index,
                                    int64_t *rep)
{
    int64_t size = 1;
    while (size < 2 * m)
        size *= 2;
    const uint64_t mask = (uint64_t)(size - 1);
    int64_t *table = (int64_t *)malloc((size_t)size * sizeof(int64_t));
    if (table == NULL)
        return -1;
    for (int64_t i = 0; i < size; i++)
        table[i] = -1;          /* row of the slot's first occurrence */
    int64_t k = 0;
    for (int64_t r = 0; r < m; r++) {
        const uint32_t *row = words + r * w;
        uint64_t h = UINT64_C(14695981039346656037);
        for (int64_t c = 0; c < w; c++)
            h = (h ^ (uint64_t)row[c]) * UINT64_C(1099511628211);
        h ^= h >> 29;
        uint64_t slot = h & mask;
        for (;;) {
            int64_t s = table[slot];
            if (s < 0) {
                table[slot] = r;
                index[r] = k;
                rep[k] = r;
                k++;
                break;
            }
            if (memcmp(words + s * w, row, (size_t)w * sizeof(uint32_t)) == 0) {
                index[r] = index[s];
                break;
            }
            slot = (slot + 1) & mask;
        }
    }
    free(table);
    return k;
}

static PyObject *py_first_occurrence_ids(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"words", "index", "representative", NULL};
    PyObject *o_words, *o_index = NULL, *o_rep = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O|$OO", kwlist, &o_words, &o_index, &o_rep) ||
        !bk_required((PyObject *const[]){o_index, o_rep},
                     (const char *const[]){"index", "representative"}, 2, "first_occurrence_ids"))
        return NULL;
    bk_args a = {.n = 0};
    Py_ssize_t s[2];
    const uint32_t *words = bk_array(&a, o_words, BK_U32, 0, "words", 2, BK_SHAPE(BK_ANY, BK_ANY), s);
    const Py_ssize_t m = s[0], w = s[1];
    int64_t *index = words ? bk_array(&a, o_index, BK_I64, 1, "index", 1, BK_SHAPE(m), NULL) : NULL;
    int64_t *rep = index ? bk_array(&a, o_rep, BK_I64, 1, "representative", 1, BK_SHAPE(m), NULL) : NULL;
    if (rep == NULL) {
        bk_release(&a);
        return NULL;
    }
    int64_t k;
    Py_BEGIN_ALLOW_THREADS
    k = first_occurrence_ids(words, m, w, index, rep);
    Py_END_ALLOW_THREADS
    if (bk_status(&a, k, NULL, NULL) != 0)
        return NULL;
    return PyLong_FromLongLong(k);
}

/* value rows compare with float == (NaN differs from everything), or bytewise for
 * integer values */
enum row_kind { ROW_F32 = 0, ROW_F64 = 1, ROW_BYTES = 2 };

static inline bool same_row(const void *values, int kind, int64_t w, int64_t a, int64_t b)
{
    if (kind == ROW_F32) {
        const float *x = (const float *)values + a * w, *y = (const float *)values + b * w;
        for (int64_t j = 0; j < w; j++)
            if (x[j] != y[j])
                return false;
        return true;
    }
    if (kind == ROW_F64) {
        const double *x = (const double *)values + a * w, *y = (const double *)values + b * w;
        for (int64_t j = 0; j < w; j++)
            if (x[j] != y[j])
                return false;
        return true;
    }
    const unsigned char *base = (const unsigned char *)values;
    return memcmp(base + a * w, base + b * w, (size_t)w) == 0;
}

/* Output vertex v < n is input vertex v with its first corner's value; corners
 * with other values get extra vertices n, n+1, ... in order of first appearance.
 * Fills index (m) and first (n) and extra_corner (m) and returns the number of
 * extra vertices; -1 when memory could not be allocated, -2 for a vertex out of
 * range. */
static int64_t weld_by_vertex(const int64_t *vertex, const void *values, int kind, int64_t m,
                              int64_t w, int64_t n, int64_t *index, int64_t *first,
                              int64_t *extra_corner)
{
    int64_t *head = (int64_t *)malloc((size_t)(n > 0 ? n : 1) * sizeof(int64_t));
    int64_t *nxt = (int64_t *)malloc((size_t)(m > 0 ? m : 1) * sizeof(int64_t));
    if (head == NULL || nxt == NULL) {
        free(head);
        free(nxt);
        return -1;
    }
    for (int64_t v = 0; v < n; v++) {
        first[v] = -1;          /* first corner of each input vertex */
        head[v] = -1;           /* first extra output vertex of each input vertex */
    }
    int64_t n_extra = 0;
    for (int64_t c = 0; c < m; c++) {
        int64_t v = vertex[c];
        if (v < 0 || v >= n) {
            n_extra = -2;
            break;
        }
        int64_t f = first[v];
        if (f < 0) {
            first[v] = c;
            index[c] = v;
            continue;
        }
        if (same_row(values, kind, w, c, f)) {
            index[c] = v;
            continue;
        }
        int64_t e = head[v], last = -1, found = -1;
        while (e >= 0) {
            if (same_row(values, kind, w, c, extra_corner[e])) {
                found = e;
                break;
            }
            last = e;
            e = nxt[e];
        }
        if (found < 0) {
            found = n_extra++;
            extra_corner[found] = c;
            nxt[found] = -1;
            if (last < 0)
                head[v] = found;
            else
                nxt[last] = found;
        }
        index[c] = n + found;
    }
    free(head);
    free(nxt);
    return n_extra;
}

static PyObject *py_weld_by_vertex(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"vertex", "values", "n_vertices", "index", "first", "extra_corner", NULL};
    PyObject *o_vertex, *o_values, *out[3] = {NULL, NULL, NULL};
    Py_ssize_t n;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOn|$OOO", kwlist, &o_vertex, &o_values, &n,
                                     &out[0], &out[1], &out[2]) ||
        !bk_required(out, (const char *const[]){"index", "first", "extra_corner"}, 3,
                     "weld_by_vertex"))
        return NULL;
    if (n < 0) {
        PyErr_SetString(PyExc_ValueError, "weld_by_vertex: negative n_vertices");
        return NULL;
    }
    /* float32 and float64 rows compare with ==, uint8 rows (any other dtype's bytes)
     * bytewise */
    Py_buffer v;
    if (PyObject_GetBuffer(o_values, &v, PyBUF_RECORDS_RO) != 0)
        return NULL;
    int kind = v.itemsize == 4 && bk_format_ok(v.format, BK_F32)   ? ROW_F32
               : v.itemsize == 8 && bk_format_ok(v.format, BK_F64) ? ROW_F64
               : v.itemsize == 1 && bk_format_ok(v.format, BK_U8)  ? ROW_BYTES
                                                                    : -1;
    PyBuffer_Release(&v);
    if (kind < 0) {
        PyErr_SetString(PyExc_TypeError, "weld_by_vertex: values must be float32, float64 or uint8");
        return NULL;
    }
    enum bk_type vt = kind == ROW_F32 ? BK_F32 : (kind == ROW_F64 ? BK_F64 : BK_U8);
    bk_args a = {.n = 0};
    Py_ssize_t s[2];
    const int64_t *vertex = bk_array(&a, o_vertex, BK_I64, 0, "vertex", 1, BK_SHAPE(BK_ANY), s);
    const Py_ssize_t m = s[0];
    const void *values = vertex ? bk_array(&a, o_values, vt, 0, "values", 2, BK_SHAPE(m, BK_ANY), s) : NULL;
    const Py_ssize_t w = s[1];
    int64_t *index = values ? bk_array(&a, out[0], BK_I64, 1, "index", 1, BK_SHAPE(m), NULL) : NULL;
    int64_t *first = index ? bk_array(&a, out[1], BK_I64, 1, "first", 1, BK_SHAPE(n), NULL) : NULL;
    int64_t *extra = first ? bk_array(&a, out[2], BK_I64, 1, "extra_corner", 1, BK_SHAPE(m), NULL) : NULL;
    if (extra == NULL) {
        bk_release(&a);
        return NULL;
    }
    int64_t n_extra;
    Py_BEGIN_ALLOW_THREADS
    n_extra = weld_by_vertex(vertex, values, kind, m, w, n, index, first, extra);
    Py_END_ALLOW_THREADS
    if (bk_status(&a, n_extra, PyExc_ValueError, "weld_by_vertex: vertex index out of range") != 0)
        return NULL;
    return PyLong_FromLongLong(n_extra);
}

PyMethodDef bk_weld_methods[] = {
    {"first_occurrence_ids", (PyCFunction)(void (*)(void))py_first_occurrence_ids,
     METH_VARARGS | METH_KEYWORDS, "first_occurrence_ids(words, *, index, representative) -> k"},
    {"weld_by_vertex", (PyCFunction)(void (*)(void))py_weld_by_vertex, METH_VARARGS | METH_KEYWORDS,
     "weld_by_vertex(vertex, values, n_vertices, *, index, first, extra_corner) -> n_extra"},
    {NULL, NULL, 0, NULL}};
