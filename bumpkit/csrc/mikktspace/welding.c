/* Stage 1: weld corners whose position, normal and UV are equal.
 *
 * MikkTSpace runs on an unindexed corner list and first merges corners whose position,
 * normal and texture coordinate compare equal with float ``==``
 * (``GenerateSharedVerticesIndexList``). Only welded corners can share an edge, so the
 * weld decides the connectivity every later stage sees: corners that differ in any
 * attribute (a UV seam, a hard edge) never join a group.
 *
 * Which corner of a welded class names the class matters too: the neighbour stage
 * sorts edges by these names, and the reference's edge sort leaves its last run
 * unsorted (see neighbors.c), so the names decide which edges pair there. This
 * module therefore reproduces the reference's weld exactly: the corners are bucketed
 * into 2048 cells along the longest axis of their bounding box (``FindGridCell``),
 * each cell is split recursively at the middle of its own longest axis
 * (``MergeVertsFast``, an in-place partition), and in each leaf every corner takes
 * the name of the first equal corner before it in the leaf's order.
 *
 * All compares are float compares on the float32 attributes.
 */
#include "mikktspace.h"
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#define CELLS 2048
#define N_CHUNKS 16 /* fixed chunking: the result never depends on thread count */

typedef struct {
    const float *P, *N, *UV; /* (n, 3), (n, 3), (n, 2) */
    const int64_t *flat;     /* vertex of each corner */
    int64_t *wid;            /* naming corner of each corner */
    int64_t *tw;             /* its vertex, flat[wid] */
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
 * before it in the leaf's order. The leaf holds cell slots ti[lo..hi]; slot e is
 * vertex vert[e] and corner name[e], which becomes that corner's name (in place: a
 * class's first corner keeps its own id, so the later ones read it from there).
 * All-equal leaves are one pass, small mixed ones the reference's O(k^2) scan, big
 * mixed ones are grouped by hash first. Returns 0, or -1 when scratch memory could
 * not be allocated. */
static int merge_leaf(const weld_ctx *c, const int32_t *vert, int32_t *name, const int64_t *ti,
                      int64_t lo, int64_t hi)
{
    int64_t first = vert[ti[lo]];
    bool uniform = true;
    for (int64_t l = lo + 1; l <= hi; l++) {
        if (!same_vertex(c, first, vert[ti[l]])) {
            uniform = false;
            break;
        }
    }
    if (uniform) {
        int32_t head = name[ti[lo]];
        for (int64_t l = lo + 1; l <= hi; l++)
            name[ti[l]] = head;
        return 0;
    }
    int64_t k = hi - lo + 1;
    if (k <= 64) {
        for (int64_t l = lo; l <= hi; l++) {
            int64_t e = ti[l];
            for (int64_t l2 = lo; l2 < l; l2++) {
                int64_t e2 = ti[l2];
                if (same_vertex(c, vert[e], vert[e2])) {
                    name[e] = name[e2];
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
        h[j] = vertex_hash(c, vert[ti[lo + j]]);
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
            int64_t e = ti[lo + pos[j]];
            bool found = false;
            for (int64_t q = 0; q < n_heads; q++) {
                if (same_vertex(c, vert[e], vert[heads[q]])) {
                    name[e] = name[heads[q]];
                    found = true;
                    break;
                }
            }
            if (!found)
                heads[n_heads++] = e;
        }
        a = b;
    }
    free(mem);
    return 0;
}

/* Bounding box of (tx, ty, tz)[lo..hi] into lo3, hi3. Over finite floats min and
 * max do not depend on the order they are taken in (but for the sign of a zero,
 * which changes no later sum or comparison), so four lanes run side by side. */
static void range_bbox(const float *tx, const float *ty, const float *tz, int64_t lo, int64_t hi,
                       float *lo3, float *hi3)
{
    const float *t[3] = {tx, ty, tz};
    for (int d = 0; d < 3; d++) {
        const float *x = t[d];
        float x0 = x[lo], x1 = x0;
        int64_t l = lo + 1;
#if defined(__SSE2__)
        if (hi - l + 1 >= 8) {
            __m128 m0 = _mm_loadu_ps(x + l), m1 = m0;
            for (l += 4; l + 3 <= hi; l += 4) {
                __m128 v = _mm_loadu_ps(x + l);
                m0 = _mm_min_ps(m0, v);
                m1 = _mm_max_ps(m1, v);
            }
            float a0[4], a1[4];
            _mm_storeu_ps(a0, m0);
            _mm_storeu_ps(a1, m1);
            for (int k = 0; k < 4; k++) {
                x0 = a0[k] < x0 ? a0[k] : x0;
                x1 = a1[k] > x1 ? a1[k] : x1;
            }
        }
#endif
        for (; l <= hi; l++) {
            float v = x[l];
            x0 = v < x0 ? v : x0;
            x1 = v > x1 ? v : x1;
        }
        lo3[d] = x0;
        hi3[d] = x1;
    }
}

/* MergeVertsFast on one cell (coordinates tx, ty, tz, corner ids ti), with an
 * explicit stack of (lo, hi) pairs (count + 2 rows) instead of recursion; the
 * sub-ranges are independent, so their order does not change the result. */
static int merge_cell(const weld_ctx *c, const int32_t *vert, int32_t *name, float *tx,
                      float *ty, float *tz, int64_t *ti, int64_t count, int64_t *stack)
{
    stack[0] = 0;
    stack[1] = count - 1;
    int64_t sp = 1;
    while (sp > 0) {
        sp--;
        int64_t lo = stack[2 * sp], hi = stack[2 * sp + 1];
        float b0[3], b1[3];
        range_bbox(tx, ty, tz, lo, hi, b0, b1);
        const float x0 = b0[0], y0 = b0[1], z0 = b0[2], x1 = b1[0], y1 = b1[1], z1 = b1[2];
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
            if (merge_leaf(c, vert, name, ti, lo, hi) != 0)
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

/* The tasks of one weld. The bounding box, cell count and table fill run over
 * N_CHUNKS fixed chunks of corners; the cells are merged in CELL_TASKS tasks of
 * consecutive cells. Cells are independent (each writes only its own corners'
 * names), so neither the result nor the task order depends on the thread count. */
#define CELL_TASKS 256         /* CELLS / CELL_TASKS cells per task */
#define PARALLEL_MIN 32768     /* fewer corners: one thread, no thread start-up */

typedef struct {
    const weld_ctx *c;
    int64_t nv, nc;
    float cmin[N_CHUNKS][3], cmax[N_CHUNKS][3];
    int axis;
    float fmin, fmax;
    int32_t *cell, *vcell;
    int64_t *counts, *offset, *start;
    int32_t *table, *tvert; /* corner and vertex ids: below 2^31 (MIKK_MAX_*) */
    mikk_scratch big;       /* where cell, vcell, table and tvert come from */
    cell_scratch scratch[BK_MAX_WORKERS]; /* one per worker */
} weld_pass;

static inline int64_t chunk_begin(int64_t nc, int64_t ck)
{
    return nc * ck / N_CHUNKS;
}

/* bounding box of chunk ck's corners (an empty chunk starts from its first
 * corner, which lies in the box anyway); -2 when a corner's vertex is out of range */
static int bbox_task(void *ctx, int64_t ck, int worker)
{
    (void)worker;
    weld_pass *W = (weld_pass *)ctx;
    const float *P = W->c->P;
    const int64_t *flat = W->c->flat;
    const int64_t nv = W->nv;
    const int64_t i0 = chunk_begin(W->nc, ck), i1 = chunk_begin(W->nc, ck + 1);
    int64_t p = flat[i0];
    if ((uint64_t)p >= (uint64_t)nv)
        return -2;
    float lo[3] = {P[3 * p], P[3 * p + 1], P[3 * p + 2]};
    float hi[3] = {lo[0], lo[1], lo[2]};
    for (int64_t i = i0; i < i1; i++) {
        p = flat[i];
        if ((uint64_t)p >= (uint64_t)nv)
            return -2;
        for (int d = 0; d < 3; d++) {
            float v = P[3 * p + d];
            lo[d] = v < lo[d] ? v : lo[d];
            hi[d] = v > hi[d] ? v : hi[d];
        }
    }
    for (int d = 0; d < 3; d++) {
        W->cmin[ck][d] = lo[d];
        W->cmax[ck][d] = hi[d];
    }
    return 0;
}

/* cell of each vertex of chunk ck of the vertices: a corner's cell is its vertex's
 * (computed once per vertex rather than once per corner) */
static int vcell_task(void *ctx, int64_t ck, int worker)
{
    (void)worker;
    weld_pass *W = (weld_pass *)ctx;
    const float *P = W->c->P;
    const int axis = W->axis;
    const float fmin = W->fmin, fmax = W->fmax;
    int32_t *vcell = W->vcell;
    const int64_t v0 = chunk_begin(W->nv, ck), v1 = chunk_begin(W->nv, ck + 1);
    for (int64_t v = v0; v < v1; v++)
        vcell[v] = grid_cell(fmin, fmax, P[3 * v + axis]);
    return 0;
}

/* cell of each corner of chunk ck, counted in the chunk's own row of counts */
static int count_task(void *ctx, int64_t ck, int worker)
{
    (void)worker;
    weld_pass *W = (weld_pass *)ctx;
    const float *P = W->c->P;
    const int64_t *flat = W->c->flat;
    const int32_t *vcell = W->vcell;
    const int axis = W->axis;
    const float fmin = W->fmin, fmax = W->fmax;
    int32_t *cell = W->cell;
    int64_t *cnt = W->counts + ck * CELLS;
    const int64_t i0 = chunk_begin(W->nc, ck), i1 = chunk_begin(W->nc, ck + 1);
    for (int64_t i = i0; i < i1; i++) {
        int k = vcell != NULL ? vcell[flat[i]] : grid_cell(fmin, fmax, P[3 * flat[i] + axis]);
        cell[i] = k;
        cnt[k]++;
    }
    return 0;
}

/* chunk ck's corners into their cells, from the chunk's own offsets: slot j of the
 * table gets the corner (table) and its vertex (tvert), the corner its slot (wid,
 * until name_task) */
static int fill_task(void *ctx, int64_t ck, int worker)
{
    (void)worker;
    weld_pass *W = (weld_pass *)ctx;
    int64_t *fill = W->offset + ck * CELLS;
    const int32_t *cell = W->cell;
    const int64_t *flat = W->c->flat;
    int32_t *table = W->table, *tvert = W->tvert;
    int64_t *wid = W->c->wid;
    const int64_t i0 = chunk_begin(W->nc, ck), i1 = chunk_begin(W->nc, ck + 1);
    for (int64_t i = i0; i < i1; i++) {
        int64_t j = fill[cell[i]]++;
        table[j] = (int32_t)i;
        tvert[j] = (int32_t)flat[i];
        wid[i] = j;
    }
    return 0;
}

/* chunk ck's corners: from their slot to the name merge_leaf left in it, and that
 * name's vertex. Read in
 * corner order, each cell's slots come in ascending order, so these reads stream
 * where merge_leaf writing into wid directly would scatter over all of it. */
static int name_task(void *ctx, int64_t ck, int worker)
{
    (void)worker;
    weld_pass *W = (weld_pass *)ctx;
    const int32_t *table = W->table;
    const int64_t *flat = W->c->flat;
    int64_t *wid = W->c->wid, *tw = W->c->tw;
    const int64_t i0 = chunk_begin(W->nc, ck), i1 = chunk_begin(W->nc, ck + 1);
    for (int64_t i = i0; i < i1; i++) {
        wid[i] = table[wid[i]];
        tw[i] = flat[wid[i]];
    }
    return 0;
}

/* MergeVertsFast on cells [CELLS t / CELL_TASKS, CELLS (t + 1) / CELL_TASKS),
 * in the worker's scratch; -1 when scratch memory could not be allocated */
static int cell_task(void *ctx, int64_t t, int worker)
{
    weld_pass *W = (weld_pass *)ctx;
    const float *P = W->c->P;
    const int64_t *start = W->start;
    cell_scratch *s = &W->scratch[worker];
    for (int64_t k = CELLS * t / CELL_TASKS; k < CELLS * (t + 1) / CELL_TASKS; k++) {
        int64_t count = start[k + 1] - start[k];
        if (count < 2)
            continue;
        if (scratch_reserve(s, count) != 0)
            return -1;
        const int32_t *vert = W->tvert + start[k];
        float *tx = s->tx, *ty = s->ty, *tz = s->tz;
        int64_t *ti = s->ti;
        for (int64_t e = 0; e < count; e++) {
            int64_t p = vert[e];
#if defined(__GNUC__)
            /* a cell's vertices are scattered when the mesh is in no spatial order */
            if (e + 16 < count)
                __builtin_prefetch(P + 3 * (int64_t)vert[e + 16]);
#endif
            tx[e] = P[3 * p];
            ty[e] = P[3 * p + 1];
            tz[e] = P[3 * p + 2];
            ti[e] = e;
        }
        if (merge_cell(W->c, vert, W->table + start[k], tx, ty, tz, ti, count, s->stack) != 0)
            return -1;
    }
    return 0;
}

/* The whole weld. wid gets the naming corner of every corner.
 * Returns 0, -1 (out of memory) or -2 (a corner's vertex is out of range). */
static int weld(const weld_ctx *c, int64_t nv, int64_t nc, mikk_scratch scratch)
{
    const int64_t *flat = c->flat;
    if (nc < 2) {
        for (int64_t i = 0; i < nc; i++) {
            if ((uint64_t)flat[i] >= (uint64_t)nv)
                return -2;
            c->wid[i] = i;
            c->tw[i] = flat[i];
        }
        return 0;
    }
    weld_pass *W = (weld_pass *)calloc(1, sizeof(weld_pass));
    if (W == NULL)
        return -1;
    W->c = c;
    W->big = scratch;
    W->nv = nv;
    W->nc = nc;
    const bool parallel = nc >= PARALLEL_MIN;
    const int chunk_workers = parallel ? bk_workers(N_CHUNKS) : 1;
    int rc = bk_parallel_for(N_CHUNKS, chunk_workers, bbox_task, W);
    if (rc != 0)
        goto done;
    float vmin[3], vmax[3];
    for (int d = 0; d < 3; d++) {
        vmin[d] = W->cmin[0][d];
        vmax[d] = W->cmax[0][d];
    }
    for (int ck = 1; ck < N_CHUNKS; ck++) {
        for (int d = 0; d < 3; d++) { /* Python's min / max: the later one only if strictly beyond */
            vmin[d] = W->cmin[ck][d] < vmin[d] ? W->cmin[ck][d] : vmin[d];
            vmax[d] = W->cmax[ck][d] > vmax[d] ? W->cmax[ck][d] : vmax[d];
        }
    }
    float dim[3] = {vmax[0] - vmin[0], vmax[1] - vmin[1], vmax[2] - vmin[2]};
    int axis = 0;
    if (dim[1] > dim[0] && dim[1] > dim[2])
        axis = 1;
    else if (dim[2] > dim[0])
        axis = 2;
    W->axis = axis;
    W->fmin = vmin[axis];
    W->fmax = vmax[axis];

    W->cell = (int32_t *)mikk_take(&W->big, nc, sizeof(int32_t));
    /* per-vertex cells when there are fewer vertices than corners (indexed meshes) */
    const bool per_vertex = nv <= nc;
    if (per_vertex)
        W->vcell = (int32_t *)mikk_take(&W->big, nv, sizeof(int32_t));
    W->counts = (int64_t *)calloc((size_t)N_CHUNKS * CELLS, sizeof(int64_t));
    W->offset = (int64_t *)malloc((size_t)N_CHUNKS * CELLS * sizeof(int64_t));
    W->start = (int64_t *)malloc((size_t)(CELLS + 1) * sizeof(int64_t));
    W->table = (int32_t *)mikk_take(&W->big, nc, sizeof(int32_t));
    W->tvert = (int32_t *)mikk_take(&W->big, nc, sizeof(int32_t));
    if (!W->cell || (per_vertex && !W->vcell) || !W->counts || !W->offset || !W->start || !W->table ||
        !W->tvert) {
        rc = -1;
        goto done;
    }
    if (per_vertex)
        bk_parallel_for(N_CHUNKS, chunk_workers, vcell_task, W);
    bk_parallel_for(N_CHUNKS, chunk_workers, count_task, W);
    int64_t *start = W->start;
    int64_t max_count = 0;
    start[0] = 0;
    for (int k = 0; k < CELLS; k++) {
        int64_t s = start[k];
        for (int ck = 0; ck < N_CHUNKS; ck++) { /* chunk order keeps corner order per cell */
            W->offset[(int64_t)ck * CELLS + k] = s;
            s += W->counts[(int64_t)ck * CELLS + k];
        }
        start[k + 1] = s;
        if (s - start[k] > max_count)
            max_count = s - start[k];
    }
    bk_parallel_for(N_CHUNKS, chunk_workers, fill_task, W);
    if (max_count >= 2 &&
        (rc = bk_parallel_for(CELL_TASKS, parallel ? bk_workers(CELL_TASKS) : 1, cell_task, W)) != 0)
        goto done;
    bk_parallel_for(N_CHUNKS, chunk_workers, name_task, W);
done:
    for (int w = 0; w < BK_MAX_WORKERS; w++)
        scratch_free(&W->scratch[w]);
    mikk_free(&W->big, W->cell);
    mikk_free(&W->big, W->vcell);
    free(W->counts);
    free(W->offset);
    free(W->start);
    mikk_free(&W->big, W->table);
    mikk_free(&W->big, W->tvert);
    free(W);
    return rc;
}

int mikk_weld(const float *P, const float *N, const float *UV, const int64_t *flat, int64_t *wid,
              int64_t *tw, int64_t nv, int64_t nc, mikk_scratch scratch)
{
    weld_ctx c = {.P = P, .N = N, .UV = UV, .flat = flat, .wid = wid, .tw = tw};
    return weld(&c, nv, nc, scratch);
}
