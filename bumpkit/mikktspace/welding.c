/* Stage 1 kernel: weld corners whose position, normal and UV are equal, in the
 * reference's order (GenerateSharedVerticesIndexList; see welding.py for the
 * algorithm and why the order matters). All compares are float compares on the
 * float32 attributes. */
#include "bk.h"

#define CELLS 2048
#define N_CHUNKS 16 /* fixed chunking: the result never depends on thread count */

typedef struct {
    const float *P, *N, *UV; /* (n, 3), (n, 3), (n, 2) */
    const int64_t *flat;     /* vertex of each corner */
    int64_t *wid;            /* naming corner of each corner */
} weld_ctx;

/* FindGridCell: 0 / 0 (empty extent) and NaN map to cell 0, as Rust's `as` does. */
static inline int grid_cell(float fmin, float fmax, float fval)
{
    if (fmax == fmin)
        return 0;
    float x = (float)CELLS * ((fval - fmin) / (fmax - fmin));
    if (!(x >= 0.0f))
        return 0;
    if (x >= (float)CELLS)
        return CELLS - 1;
    return (int)x;
}

static inline bool same_vertex(const weld_ctx *c, int64_t a, int64_t b)
{
    const float *P = c->P, *N = c->N, *UV = c->UV;
    return a == b || (P[3 * a] == P[3 * b] && P[3 * a + 1] == P[3 * b + 1] && P[3 * a + 2] == P[3 * b + 2]
                      && N[3 * a] == N[3 * b] && N[3 * a + 1] == N[3 * b + 1] && N[3 * a + 2] == N[3 * b + 2]
                      && UV[2 * a] == UV[2 * b] && UV[2 * a + 1] == UV[2 * b + 1]);
}

/* FNV-1a style hash of a vertex's 8 float32 words, -0.0 hashed as +0.0 (it
 * compares equal), wrapping uint64 arithmetic, read back as int64. */
static inline int64_t vertex_hash(const weld_ctx *c, int64_t v)
{
    const float *src[3] = {c->P + 3 * v, c->N + 3 * v, c->UV + 2 * v};
    const int width[3] = {3, 3, 2};
    uint64_t h = 14695981039346656037ULL;
    for (int a = 0; a < 3; a++) {
        for (int k = 0; k < width[a]; k++) {
            uint32_t x;
            memcpy(&x, &src[a][k], sizeof x);
            if (x == 0x80000000u)
                x = 0;
            h = (h ^ (uint64_t)x) * 1099511628211ULL;
        }
    }
    return (int64_t)h;
}

/* Leaf of MergeVertsFast: each corner takes the name of the first equal corner
 * before it in the leaf's order. All-equal leaves are one pass, small mixed ones
 * the reference's O(k^2) scan, big mixed ones are grouped by hash first.
 * Returns 0, or -1 when scratch memory could not be allocated. */
static int merge_leaf(const weld_ctx *c, const int64_t *ti, int64_t lo, int64_t hi)
{
    const int64_t *flat = c->flat;
    int64_t *wid = c->wid;
    int64_t first = flat[ti[lo]];
    bool uniform = true;
    for (int64_t l = lo + 1; l <= hi; l++) {
        if (!same_vertex(c, first, flat[ti[l]])) {
            uniform = false;
            break;
        }
    }
    if (uniform) {
        int64_t name = wid[ti[lo]];
        for (int64_t l = lo + 1; l <= hi; l++)
            wid[ti[l]] = name;
        return 0;
    }
    int64_t k = hi - lo + 1;
    if (k <= 64) {
        for (int64_t l = lo; l <= hi; l++) {
            int64_t i = ti[l];
            for (int64_t l2 = lo; l2 < l; l2++) {
                int64_t i2 = ti[l2];
                if (same_vertex(c, flat[wid[i]], flat[wid[i2]])) {
                    wid[i] = wid[i2];
                    break;
                }
            }
        }
        return 0;
    }
    int64_t *mem = (int64_t *)malloc((size_t)(4 * k) * sizeof(int64_t));
    if (mem == NULL)
        return -1;
    int64_t *h = mem, *pos = mem + k, *dummy = mem + 2 * k, *heads = mem + 3 * k;
    for (int64_t j = 0; j < k; j++) {
        h[j] = vertex_hash(c, flat[ti[lo + j]]);
        pos[j] = j;
        dummy[j] = 0;
    }
    if (bk_stable_sort3(h, pos, dummy, 0, k) != 0) { /* by hash, then by leaf position */
        free(mem);
        return -1;
    }
    int64_t a = 0;
    while (a < k) {
        int64_t b = a + 1;
        while (b < k && h[b] == h[a])
            b++;
        int64_t n_heads = 0;
        for (int64_t j = a; j < b; j++) { /* ascending leaf position within the run */
            int64_t i = ti[lo + pos[j]];
            bool found = false;
            for (int64_t q = 0; q < n_heads; q++) {
                if (same_vertex(c, flat[i], flat[heads[q]])) {
                    wid[i] = wid[heads[q]];
                    found = true;
                    break;
                }
            }
            if (!found)
                heads[n_heads++] = i;
        }
        a = b;
    }
    free(mem);
    return 0;
}

/* MergeVertsFast on one cell (coordinates tx, ty, tz, corner ids ti), with an
 * explicit stack of (lo, hi) pairs (count + 2 rows) instead of recursion; the
 * sub-ranges are independent, so their order does not change the result. */
static int merge_cell(const weld_ctx *c, float *tx, float *ty, float *tz, int64_t *ti,
                      int64_t count, int64_t *stack)
{
    stack[0] = 0;
    stack[1] = count - 1;
    int64_t sp = 1;
    while (sp > 0) {
        sp--;
        int64_t lo = stack[2 * sp], hi = stack[2 * sp + 1];
        float x0 = tx[lo], x1 = x0, y0 = ty[lo], y1 = y0, z0 = tz[lo], z1 = z0;
        for (int64_t l = lo + 1; l <= hi; l++) {
            float v = tx[l];
            x0 = v < x0 ? v : x0;
            x1 = v > x1 ? v : x1;
            v = ty[l];
            y0 = v < y0 ? v : y0;
            y1 = v > y1 ? v : y1;
            v = tz[l];
            z0 = v < z0 ? v : z0;
            z1 = v > z1 ? v : z1;
        }
        float dx = x1 - x0, dy = y1 - y0, dz = z1 - z0;
        const float *ch;
        float cmin, cmax;
        if (dy > dx && dy > dz) {
            ch = ty; cmin = y0; cmax = y1;
        } else if (dz > dx) {
            ch = tz; cmin = z0; cmax = z1;
        } else {
            ch = tx; cmin = x0; cmax = x1;
        }
        float sep = 0.5f * (cmax + cmin);
        if (sep >= cmax || sep <= cmin) {
            if (merge_leaf(c, ti, lo, hi) != 0)
                return -1;
            continue;
        }
        int64_t iL = lo, iR = hi;
        while (iL < iR) {
            bool ready_l = false, ready_r = false;
            while (!ready_l && iL < iR) {
                ready_l = !(ch[iL] < sep);
                if (!ready_l)
                    iL++;
            }
            while (!ready_r && iL < iR) {
                ready_r = ch[iR] < sep;
                if (!ready_r)
                    iR--;
            }
            if (ready_l && ready_r) {
                float t = tx[iL]; tx[iL] = tx[iR]; tx[iR] = t;
                t = ty[iL]; ty[iL] = ty[iR]; ty[iR] = t;
                t = tz[iL]; tz[iL] = tz[iR]; tz[iR] = t;
                int64_t j = ti[iL]; ti[iL] = ti[iR]; ti[iR] = j;
                iL++;
                iR--;
            }
        }
        if (iL == iR) {
            if (ch[iR] < sep)
                iL++;
            else
                iR--;
        }
        if (lo < iR) {
            stack[2 * sp] = lo;
            stack[2 * sp + 1] = iR;
            sp++;
        }
        if (iL < hi) {
            stack[2 * sp] = iL;
            stack[2 * sp + 1] = hi;
            sp++;
        }
    }
    return 0;
}

/* Scratch of one thread for its cells, grown to the largest cell it meets. */
typedef struct {
    float *tx, *ty, *tz;
    int64_t *ti, *stack;
    int64_t cap;
} cell_scratch;

static void scratch_free(cell_scratch *s)
{
    free(s->tx);
    free(s->ty);
    free(s->tz);
    free(s->ti);
    free(s->stack);
    s->tx = s->ty = s->tz = NULL;
    s->ti = s->stack = NULL;
    s->cap = 0;
}

static int scratch_reserve(cell_scratch *s, int64_t count)
{
    if (count <= s->cap)
        return 0;
    scratch_free(s);
    s->tx = (float *)malloc((size_t)count * sizeof(float));
    s->ty = (float *)malloc((size_t)count * sizeof(float));
    s->tz = (float *)malloc((size_t)count * sizeof(float));
    s->ti = (int64_t *)malloc((size_t)count * sizeof(int64_t));
    s->stack = (int64_t *)malloc((size_t)(2 * (count + 2)) * sizeof(int64_t));
    if (!s->tx || !s->ty || !s->tz || !s->ti || !s->stack) {
        scratch_free(s);
        return -1;
    }
    s->cap = count;
    return 0;
}

/* The whole weld. wid gets the naming corner of every corner.
 * Returns 0, -1 (out of memory) or -2 (a corner's vertex is out of range). */
static int weld(const weld_ctx *c, int64_t nv, int64_t nc)
{
    const float *P = c->P;
    const int64_t *flat = c->flat;
    for (int64_t i = 0; i < nc; i++)
        c->wid[i] = i;
    if (nc < 2) {
        for (int64_t i = 0; i < nc; i++)
            if ((uint64_t)flat[i] >= (uint64_t)nv)
                return -2;
        return 0;
    }
    /* bounding box over chunks of corners (an empty chunk starts from its first
     * corner, which lies in the box anyway) */
    float cmin[N_CHUNKS][3], cmax[N_CHUNKS][3];
    int bad = 0;
#pragma omp parallel for reduction(| : bad)
    for (int ck = 0; ck < N_CHUNKS; ck++) {
        int64_t i0 = nc * ck / N_CHUNKS, i1 = nc * (ck + 1) / N_CHUNKS;
        int64_t p = flat[i0];
        if ((uint64_t)p >= (uint64_t)nv) {
            bad = 1;
            continue;
        }
        float lo[3] = {P[3 * p], P[3 * p + 1], P[3 * p + 2]};
        float hi[3] = {lo[0], lo[1], lo[2]};
        for (int64_t i = i0; i < i1; i++) {
            p = flat[i];
            if ((uint64_t)p >= (uint64_t)nv) {
                bad = 1;
                break;
            }
            for (int d = 0; d < 3; d++) {
                float v = P[3 * p + d];
                lo[d] = v < lo[d] ? v : lo[d];
                hi[d] = v > hi[d] ? v : hi[d];
            }
        }
        for (int d = 0; d < 3; d++) {
            cmin[ck][d] = lo[d];
            cmax[ck][d] = hi[d];
        }
    }
    if (bad)
        return -2;
    float vmin[3], vmax[3];
    for (int d = 0; d < 3; d++) {
        vmin[d] = cmin[0][d];
        vmax[d] = cmax[0][d];
    }
    for (int ck = 1; ck < N_CHUNKS; ck++) {
        for (int d = 0; d < 3; d++) { /* Python's min / max: the later one only if strictly beyond */
            vmin[d] = cmin[ck][d] < vmin[d] ? cmin[ck][d] : vmin[d];
            vmax[d] = cmax[ck][d] > vmax[d] ? cmax[ck][d] : vmax[d];
        }
    }
    float dim[3] = {vmax[0] - vmin[0], vmax[1] - vmin[1], vmax[2] - vmin[2]};
    int axis = 0;
    if (dim[1] > dim[0] && dim[1] > dim[2])
        axis = 1;
    else if (dim[2] > dim[0])
        axis = 2;
    float fmin = vmin[axis], fmax = vmax[axis];

    int32_t *cell = (int32_t *)malloc((size_t)nc * sizeof(int32_t));
    int64_t *counts = (int64_t *)calloc((size_t)N_CHUNKS * CELLS, sizeof(int64_t));
    int64_t *offset = (int64_t *)malloc((size_t)N_CHUNKS * CELLS * sizeof(int64_t));
    int64_t *start = (int64_t *)malloc((size_t)(CELLS + 1) * sizeof(int64_t));
    int64_t *table = (int64_t *)malloc((size_t)nc * sizeof(int64_t));
    int rc = 0;
    if (!cell || !counts || !offset || !start || !table) {
        rc = -1;
        goto done;
    }
#pragma omp parallel for
    for (int ck = 0; ck < N_CHUNKS; ck++) {
        int64_t *cnt = counts + (int64_t)ck * CELLS;
        for (int64_t i = nc * ck / N_CHUNKS; i < nc * (ck + 1) / N_CHUNKS; i++) {
            int k = grid_cell(fmin, fmax, P[3 * flat[i] + axis]);
            cell[i] = k;
            cnt[k]++;
        }
    }
    int64_t max_count = 0;
    start[0] = 0;
    for (int k = 0; k < CELLS; k++) {
        int64_t s = start[k];
        for (int ck = 0; ck < N_CHUNKS; ck++) { /* chunk order keeps corner order per cell */
            offset[(int64_t)ck * CELLS + k] = s;
            s += counts[(int64_t)ck * CELLS + k];
        }
        start[k + 1] = s;
        if (s - start[k] > max_count)
            max_count = s - start[k];
    }
#pragma omp parallel for
    for (int ck = 0; ck < N_CHUNKS; ck++) {
        int64_t *fill = offset + (int64_t)ck * CELLS;
        for (int64_t i = nc * ck / N_CHUNKS; i < nc * (ck + 1) / N_CHUNKS; i++)
            table[fill[cell[i]]++] = i;
    }
    if (max_count < 2)
        goto done;
    /* cells are independent: each writes only its own corners' names */
    int err = 0;
#pragma omp parallel reduction(| : err)
    {
        cell_scratch s = {NULL, NULL, NULL, NULL, NULL, 0};
#pragma omp for schedule(dynamic)
        for (int k = 0; k < CELLS; k++) {
            int64_t count = start[k + 1] - start[k];
            if (count < 2 || err)
                continue;
            if (scratch_reserve(&s, count) != 0) {
                err = 1;
                continue;
            }
            for (int64_t e = 0; e < count; e++) {
                int64_t i = table[start[k] + e];
                int64_t p = flat[i];
                s.tx[e] = P[3 * p];
                s.ty[e] = P[3 * p + 1];
                s.tz[e] = P[3 * p + 2];
                s.ti[e] = i;
            }
            if (merge_cell(c, s.tx, s.ty, s.tz, s.ti, count, s.stack) != 0)
                err = 1;
        }
        scratch_free(&s);
    }
    if (err)
        rc = -1;
done:
    free(cell);
    free(counts);
    free(offset);
    free(start);
    free(table);
    return rc;
}

static PyObject *py_weld(PyObject *self, PyObject *args)
{
    PyObject *o_p, *o_n, *o_uv, *o_flat, *o_wid;
    Py_ssize_t nv, nc;
    if (!PyArg_ParseTuple(args, "OOOOOnn", &o_p, &o_n, &o_uv, &o_flat, &o_wid, &nv, &nc))
        return NULL;
    if (nv < 0 || nc < 0) {
        PyErr_SetString(PyExc_ValueError, "negative size");
        return NULL;
    }
    bk_args a = {.n = 0};
    weld_ctx c;
    c.P = bk_in(&a, o_p, BK_F32, 3 * nv, "positions");
    c.N = c.P ? bk_in(&a, o_n, BK_F32, 3 * nv, "normals") : NULL;
    c.UV = c.N ? bk_in(&a, o_uv, BK_F32, 2 * nv, "uvs") : NULL;
    c.flat = c.UV ? bk_in(&a, o_flat, BK_I64, nc, "flat") : NULL;
    c.wid = c.flat ? bk_out(&a, o_wid, BK_I64, nc, "wid") : NULL;
    if (c.wid == NULL) {
        bk_release(&a);
        return NULL;
    }
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = weld(&c, nv, nc);
    Py_END_ALLOW_THREADS
    bk_release(&a);
    if (rc == -1)
        return PyErr_NoMemory();
    if (rc == -2) {
        PyErr_SetString(PyExc_IndexError, "triangle index out of range");
        return NULL;
    }
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"weld", py_weld, METH_VARARGS,
     "weld(positions, normals, uvs, flat, wid, n_vertices, n_corners): fill wid, the naming corner of each corner"},
    {NULL, NULL, 0, NULL}};

BK_MODULE(_welding, "Stage 1 kernel of the MikkTSpace port (corner welding).", methods)
