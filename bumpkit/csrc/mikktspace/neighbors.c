/* Stage 3: match triangles across shared welded edges.
 *
 * Reference ``BuildNeighborsFast``: every edge (a -> b) of every non-degenerate
 * triangle becomes an entry keyed by (min, max) of its welded names; the entries are
 * sorted by min (quicksort), each run of equal min is sorted by max, and each run of
 * equal (min, max) by triangle. Walking the entries in that order, an entry whose edge
 * slot is still free pairs with the first later entry of the same key that runs the
 * other way (b -> a, consistent winding) and whose slot is also free. So on a
 * non-manifold edge the lowest-numbered triangles pair first, and triangles with
 * flipped winding never become neighbours.
 *
 * The reference's run loops only sort a run when the next one starts, so the *last*
 * run of equal min (and the last run of equal (min, max)) keep the order the first
 * quicksort left them in. There, equal keys need not be adjacent and some edges that
 * should pair do not: the fan around that one vertex can split. bumpkit reproduces
 * this: every other key is paired from a counting sort (order (key, triangle), O(m)),
 * and the entries of the last run are placed by replaying the reference's quicksort
 * (same pivots, same seed) on just the ranges that contain them.
 *
 * Edge slot k of a triangle is the edge from corner k to corner (k + 1) % 3.
 *
 * Every edge entry outside the reference's last run of equal min is paired from a
 * counting sort by lower welded vertex; the entries of that last run are placed by
 * replaying the reference's quicksort and paired in that order.
 */
#include "mikktspace.h"

#define CHUNKS 4
#define SEED 39871946u
#define MASK32 0xFFFFFFFFu
/* below this many triangles the parallel loops run on one thread (same result) */
#define PARALLEL_MIN 4096

static const int next_slot[3] = {1, 2, 0};

static int64_t *big_alloc(size_t n, bool zero)
{
    return (int64_t *)mikk_alloc((int64_t)n, sizeof(int64_t), zero);
}

static inline int64_t min64(int64_t a, int64_t b) { return a < b ? a : b; }
static inline int64_t max64(int64_t a, int64_t b) { return a > b ? a : b; }

/* An edge entry is one uint64: its key (the higher welded name) above, its corner
 * 3 f + k (the edge from corner k of triangle f) below; names and corners are
 * below 2^32 (mikktspace.c refuses bigger meshes, as the reference's int indices
 * do). Sorting entries sorts by (key, triangle), the order the reference's edge
 * sort gives every run but its last. */
static inline uint64_t entry(int64_t key, int64_t corner)
{
    return (uint64_t)key << 32 | (uint64_t)corner;
}
static inline int64_t entry_key(uint64_t e) { return (int64_t)(e >> 32); }
static inline int64_t entry_corner(uint64_t e) { return (int64_t)(e & MASK32); }

/* ascending order of a[0:n] (distinct values) */
static int cmp_u64(const void *x, const void *y)
{
    uint64_t a = *(const uint64_t *)x, b = *(const uint64_t *)y;
    return (a > b) - (a < b);
}
static void sort_entries(uint64_t *a, int64_t n)
{
    if (n > 32) {
        qsort(a, (size_t)n, sizeof(uint64_t), cmp_u64);
        return;
    }
    for (int64_t i = 1; i < n; i++) {
        uint64_t x = a[i];
        int64_t j = i - 1;
        while (j >= 0 && a[j] > x) {
            a[j + 1] = a[j];
            j--;
        }
        a[j + 1] = x;
    }
}

/* Runs of equal key up to this long are paired by the reference's forward scan;
 * longer ones (many triangles on one edge) from per-direction queues. */
#define SCAN_RUN_MAX 32

/* The reference's pairing of one run r0..r1 of equal key: in order, an entry
 * whose slot is free pairs with the first later entry of the run whose edge runs
 * the other way (b -> a) and whose slot is also free. O(L^2) when no pair forms. */
static void scan_run(const int64_t *tw, int64_t *nb, const uint64_t *ent, int64_t r0, int64_t r1)
{
    for (int64_t i = r0; i < r1; i++) {
        int64_t ci = entry_corner(ent[i]);
        if (nb[ci] != -1)
            continue;
        int64_t f = ci / 3, k = ci - 3 * f;
        int64_t a = tw[ci], b = tw[3 * f + next_slot[k]];
        for (int64_t j = i + 1; j < r1; j++) {
            int64_t cj = entry_corner(ent[j]);
            int64_t t = cj / 3, kb = cj - 3 * t;
            if (tw[cj] == b && tw[3 * t + next_slot[kb]] == a && nb[cj] == -1) {
                nb[ci] = t;
                nb[cj] = f;
                break;
            }
        }
    }
}

/* The same pairing in O(L log L). The entries are grouped by directed edge
 * (a, b), each group in run order. When entry i is reached with a free slot, every
 * entry of the opposite group before i is already paired (it would have taken i
 * or an earlier free entry of i's group), so i's partner is the first free entry
 * of the opposite group after i: a front pointer per group that only moves
 * forward finds it. Returns 0, or -1 when out of memory. */
static int queue_run(const int64_t *tw, int64_t *nb, const uint64_t *ent, int64_t r0, int64_t r1)
{
    const int64_t L = r1 - r0;
    int64_t *mem = big_alloc((size_t)(7 * L), false);
    if (mem == NULL)
        return -1;
    int64_t *ea = mem, *eb = mem + L, *ep = mem + 2 * L; /* edge a, edge b, entry */
    int64_t *group = mem + 3 * L, *head = mem + 4 * L, *front = mem + 5 * L, *opp = mem + 6 * L;
    for (int64_t j = 0; j < L; j++) {
        int64_t c = entry_corner(ent[r0 + j]), f = c / 3;
        ea[j] = tw[c];
        eb[j] = tw[3 * f + next_slot[c - 3 * f]];
        ep[j] = r0 + j;
    }
    /* sorted by (a, b, entry): stable by b, then stable by a */
    if (bk_stable_sort3(eb, ea, ep, 0, L) != 0 || bk_stable_sort3(ea, eb, ep, 0, L) != 0) {
        free(mem);
        return -1;
    }
    /* group g: sorted positions head[g] to head[g + 1] (L for the last);
     * group[e - r0]: the group of entry e; front[g]: its first entry maybe free */
    int64_t n_groups = 0;
    for (int64_t s = 0; s < L; s++) {
        if (s == 0 || ea[s] != ea[s - 1] || eb[s] != eb[s - 1]) {
            head[n_groups] = s;
            front[n_groups] = s;
            n_groups++;
        }
        group[ep[s] - r0] = n_groups - 1;
    }
    /* the opposite group of g (edge (b, a)), by binary search over the group heads */
    for (int64_t g = 0; g < n_groups; g++) {
        int64_t a = eb[head[g]], b = ea[head[g]], lo = 0, hi = n_groups;
        while (lo < hi) {
            int64_t mid = lo + (hi - lo) / 2, s = head[mid];
            if (ea[s] < a || (ea[s] == a && eb[s] < b))
                lo = mid + 1;
            else
                hi = mid;
        }
        opp[g] = lo < n_groups && ea[head[lo]] == a && eb[head[lo]] == b ? lo : -1;
    }
    for (int64_t i = r0; i < r1; i++) {
        int64_t ci = entry_corner(ent[i]);
        int64_t o = opp[group[i - r0]];
        if (nb[ci] != -1 || o < 0)
            continue;
        int64_t end = o + 1 < n_groups ? head[o + 1] : L;
        while (front[o] < end) {
            int64_t j = ep[front[o]];
            if (j > i && nb[entry_corner(ent[j])] == -1)
                break;
            front[o]++;
        }
        if (front[o] < end) {
            int64_t cj = entry_corner(ent[ep[front[o]]]);
            nb[ci] = cj / 3;
            nb[cj] = ci / 3;
        }
    }
    free(mem);
    return 0;
}

/* Pair entries s0..s1 in order; only consecutive entries of equal key can pair,
 * so each maximal run of equal key pairs on its own. Returns 0, or -1 when out of
 * memory. */
static int pair_run(const int64_t *tw, int64_t *nb, const uint64_t *ent, int64_t s0, int64_t s1)
{
    for (int64_t r0 = s0; r0 < s1;) {
        int64_t r1 = r0 + 1;
        while (r1 < s1 && entry_key(ent[r1]) == entry_key(ent[r0]))
            r1++;
        if (r1 - r0 <= SCAN_RUN_MAX)
            scan_run(tw, nb, ent, r0, r1);
        else if (queue_run(tw, nb, ent, r0, r1) != 0)
            return -1;
        r0 = r1;
    }
    return 0;
}

/* Entry ids of the reference's last min-run, in its post-quicksort order: the
 * reference's quicksort (same pivots, same seed) replayed on the ranges that hold
 * an entry of that run. k holds entry(key, id) of every entry, the keys the
 * reference sorts with the ids along, and is permuted in place. Sets *order
 * (malloc'd) and *count; returns 0 or -1. */
static int last_run_order(uint64_t *k, int64_t e, int64_t max_key, int64_t **order,
                          int64_t *count)
{
    int64_t cap = 256;
    /* (lo, hi, seed, may_hold): may_hold 0 when the range is known to hold no
     * entry of the last run */
    int64_t *stack = (int64_t *)malloc((size_t)(4 * cap) * sizeof(int64_t));
    int64_t *out = NULL;
    if (stack == NULL)
        goto fail;
    stack[0] = 0;
    stack[1] = e - 1;
    stack[2] = SEED;
    stack[3] = 1;
    int64_t sp = 1;
    while (sp > 0) {
        sp--;
        int64_t lo = stack[4 * sp], hi = stack[4 * sp + 1];
        uint64_t seed = (uint64_t)stack[4 * sp + 2];
        bool may_hold = stack[4 * sp + 3] != 0;
        int64_t n = hi - lo + 1;
        uint64_t tmp;
        if (n < 2)
            continue;
        if (n == 2) {
            if (entry_key(k[lo]) > entry_key(k[hi])) {
                tmp = k[lo]; k[lo] = k[hi]; k[hi] = tmp;
            }
            continue;
        }
        /* ranges without a last-run entry cannot move one: skip them. After a
         * partition around a pivot below max_key the left part holds only keys
         * <= pivot, so it is known to hold none; otherwise look */
        bool has = false;
        for (int64_t i = hi; may_hold && i >= lo; i--) { /* they gather on the right */
            if (entry_key(k[i]) == max_key) {
                has = true;
                break;
            }
        }
        if (!has)
            continue;
        /* seed < 2^32, so these 64-bit shifts never lose bits before the mask */
        uint64_t t = seed & 31u;
        t = ((seed << t) | (seed >> (32u - t))) & MASK32;
        seed = (seed + t + 3u) & MASK32;
        int64_t mid = entry_key(k[lo + (int64_t)(seed % (uint64_t)n)]);
        int64_t il = lo, ir = hi;
        for (;;) {
            while (entry_key(k[il]) < mid)
                il++;
            while (entry_key(k[ir]) > mid)
                ir--;
            if (il <= ir) {
                tmp = k[il]; k[il] = k[ir]; k[ir] = tmp;
                il++;
                ir--;
            }
            if (!(il <= ir))
                break;
        }
        if (sp + 2 > cap) {
            int64_t *grown = (int64_t *)realloc(stack, (size_t)(8 * cap) * sizeof(int64_t));
            if (grown == NULL)
                goto fail;
            stack = grown;
            cap *= 2;
        }
        if (lo < ir) {
            stack[4 * sp] = lo;
            stack[4 * sp + 1] = ir;
            stack[4 * sp + 2] = (int64_t)seed;
            stack[4 * sp + 3] = mid == max_key;
            sp++;
        }
        if (il < hi) {
            stack[4 * sp] = il;
            stack[4 * sp + 1] = hi;
            stack[4 * sp + 2] = (int64_t)seed;
            stack[4 * sp + 3] = 1;
            sp++;
        }
    }
    int64_t c = 0;
    while (c < e && entry_key(k[e - 1 - c]) == max_key) /* the largest keys: at the end */
        c++;
    out = big_alloc((size_t)c, false);
    if (out == NULL)
        goto fail;
    for (int64_t i = 0; i < c; i++)
        out[i] = entry_corner(k[e - c + i]);
    free(stack);
    *order = out;
    *count = c;
    return 0;
fail:
    free(stack);
    return -1;
}

typedef struct {
    const int64_t *tw, *wc, *good;
    int64_t g, n_ids, max_key, n_chunks, e;
    int32_t *counts; /* per chunk and bucket: a count, then a fill offset (< 2^31) */
    int64_t *start, *nb;
    uint64_t *key0; /* entry(min welded name, 3 r + slot) of every edge entry */
    uint64_t *ent;
    int64_t cmax[CHUNKS];
    int64_t *last_order, last_count; /* last_run_task's result */
} neighbor_pass;

/* chunk c of the triangles: min welded name of every edge entry and their maximum */
static int key_task(void *ctx, int64_t c, int worker)
{
    (void)worker;
    neighbor_pass *F = (neighbor_pass *)ctx;
    const int64_t *wc = F->wc, *good = F->good;
    const int64_t g = F->g;
    uint64_t *key0 = F->key0;
    int64_t best = -1;
    for (int64_t r = g * c / CHUNKS; r < g * (c + 1) / CHUNKS; r++) {
        int64_t f = good[r];
        for (int s = 0; s < 3; s++) {
            int64_t key = min64(wc[3 * f + s], wc[3 * f + next_slot[s]]);
            key0[3 * r + s] = entry(key, 3 * r + s);
            best = max64(best, key);
        }
    }
    F->cmax[c] = best;
    return 0;
}

/* chunk c of the triangles: its own bucket counts of the entries outside the last run */
static int count_task(void *ctx, int64_t c, int worker)
{
    (void)worker;
    neighbor_pass *F = (neighbor_pass *)ctx;
    const int64_t *tw = F->tw, *good = F->good;
    const uint64_t *key0 = F->key0;
    const int64_t g = F->g, max_key = F->max_key;
    int32_t *cnt = F->counts + c * F->n_ids;
    for (int64_t r = g * c / CHUNKS; r < g * (c + 1) / CHUNKS; r++) {
        int64_t f = good[r];
        for (int s = 0; s < 3; s++)
            if (entry_key(key0[3 * r + s]) != max_key)
                cnt[min64(tw[3 * f + s], tw[3 * f + next_slot[s]])]++;
    }
    return 0;
}

/* chunk c of the triangles: its entries placed from its own bucket offsets */
static int fill_task(void *ctx, int64_t c, int worker)
{
    (void)worker;
    neighbor_pass *F = (neighbor_pass *)ctx;
    const int64_t *tw = F->tw, *good = F->good;
    const uint64_t *key0 = F->key0;
    const int64_t g = F->g, max_key = F->max_key;
    int32_t *fill = F->counts + c * F->n_ids;
    uint64_t *ent = F->ent;
    for (int64_t r = g * c / CHUNKS; r < g * (c + 1) / CHUNKS; r++) {
        int64_t f = good[r];
        for (int s = 0; s < 3; s++) {
            if (entry_key(key0[3 * r + s]) == max_key)
                continue;
            int64_t a = tw[3 * f + s], b = tw[3 * f + next_slot[s]];
            int64_t lo = min64(a, b);
            ent[fill[lo]++] = entry(max64(a, b), 3 * f + s);
        }
    }
    return 0;
}

/* bucket range c of n_chunks: sort and pair each bucket; -1 when out of memory */
static int pair_task(void *ctx, int64_t c, int worker)
{
    (void)worker;
    neighbor_pass *F = (neighbor_pass *)ctx;
    const int64_t n_ids = F->n_ids, n_chunks = F->n_chunks;
    const int64_t *start = F->start;
    for (int64_t lo = n_ids * c / n_chunks; lo < n_ids * (c + 1) / n_chunks; lo++) {
        int64_t s0 = start[lo], s1 = start[lo + 1];
        sort_entries(F->ent + s0, s1 - s0);
        if (pair_run(F->tw, F->nb, F->ent, s0, s1) != 0)
            return -1;
    }
    return 0;
}

/* task 0: the order of the last run (last_run_order); task t > 0: pair_task(t - 1) */
static int pair_or_last_task(void *ctx, int64_t t, int worker)
{
    neighbor_pass *F = (neighbor_pass *)ctx;
    if (t > 0)
        return pair_task(ctx, t - 1, worker);
    return last_run_order(F->key0, F->e, F->max_key, &F->last_order, &F->last_count);
}

/* nb arrives filled with -1; g > 0. Returns 0, or -1 when out of memory. */
int mikk_build_neighbors(const int64_t *tw, const int64_t *wc, const int64_t *good, int64_t g,
                           int64_t n_ids, int64_t *nb, mikk_scratch scratch)
{
    int64_t e = 3 * g;
    int rc = -1;
    uint64_t *key0 = (uint64_t *)mikk_take(&scratch, e, sizeof(uint64_t));
    /* the entries outside the last run, at most e, are placed once counted */
    uint64_t *ent = (uint64_t *)mikk_take(&scratch, e, sizeof(uint64_t));
    int32_t *counts = (int32_t *)mikk_take(&scratch, CHUNKS * n_ids, sizeof(int32_t));
    int64_t *start = (int64_t *)mikk_take(&scratch, n_ids + 1, sizeof(int64_t));
    int64_t *order = NULL;
    uint64_t *last = NULL;
    if (key0 == NULL || ent == NULL || counts == NULL || start == NULL)
        goto done;
    memset(counts, 0, (size_t)(CHUNKS * n_ids) * sizeof(int32_t));

    /* the triangles in CHUNKS fixed chunks: a result independent of the thread count */
    neighbor_pass F = {.tw = tw, .wc = wc, .good = good, .g = g, .n_ids = n_ids,
                       .key0 = key0, .counts = counts, .start = start, .nb = nb};
    int workers = g >= PARALLEL_MIN ? bk_workers(CHUNKS) : 1;

    /* min welded name of every edge entry (3 r + slot) and their maximum */
    bk_parallel_for(CHUNKS, workers, key_task, &F);
    int64_t max_key = F.cmax[0];
    for (int c = 1; c < CHUNKS; c++)
        max_key = max64(max_key, F.cmax[c]);
    F.max_key = max_key;

    /* entries outside the last run, bucketed by their lower welded vertex in
     * ascending triangle order (chunks of triangles, counted and filled in parallel) */
    bk_parallel_for(CHUNKS, workers, count_task, &F);
    start[0] = 0;
    for (int64_t v = 0; v < n_ids; v++) {
        int64_t acc = start[v];
        for (int c = 0; c < CHUNKS; c++) { /* chunk order keeps triangle order per bucket */
            int64_t n_c = counts[c * n_ids + v];
            counts[c * n_ids + v] = (int32_t)acc;
            acc += n_c;
        }
        start[v + 1] = acc;
    }
    F.ent = ent;
    bk_parallel_for(CHUNKS, workers, fill_task, &F);

    /* sort and pair every bucket; each edge slot lives in exactly one bucket, so
     * buckets are independent: ranges of them, handed out dynamically. The replay
     * that orders the last run permutes only key0, so it runs beside them (task 0) */
    F.n_chunks = min64(64, max64(1, n_ids / 8192));
    F.e = e;
    F.last_order = NULL;
    F.last_count = 0;
    int64_t n_tasks = F.n_chunks + 1;
    int pair_rc = bk_parallel_for(n_tasks, g >= PARALLEL_MIN ? bk_workers(n_tasks) : 1,
                                  pair_or_last_task, &F);
    order = F.last_order;
    if (pair_rc != 0)
        goto done;

    /* the last run, in the order the reference leaves it */
    int64_t c = F.last_count;
    if ((last = (uint64_t *)mikk_alloc(c, sizeof(uint64_t), false)) == NULL)
        goto done;
    for (int64_t i = 0; i < c; i++) {
        int64_t r = order[i] / 3, s = order[i] - 3 * r, f = good[r];
        last[i] = entry(max64(wc[3 * f + s], wc[3 * f + next_slot[s]]), 3 * f + s);
    }
    /* runs of equal (min, max) are sorted by triangle, except the very last one */
    int64_t s0 = 0;
    for (int64_t i = 1; i <= c; i++) {
        if (i == c || entry_key(last[i]) != entry_key(last[s0])) {
            if (i < c)
                sort_entries(last + s0, i - s0);
            s0 = i;
        }
    }
    if (pair_run(tw, nb, last, 0, c) != 0)
        goto done;
    rc = 0;
done:
    mikk_free(&scratch, key0);
    mikk_free(&scratch, counts);
    mikk_free(&scratch, start);
    mikk_free(&scratch, ent);
    free(order);
    free(last);
    return rc;
}
