/* Stage 5: one tangent frame per group, from angle-weighted projected directions.
 *
 * Reference ``GenerateTSpaces`` / ``EvalTspace``. For a group around welded vertex v
 * with (unit) normal n, each member triangle's vOs and vOt are projected onto the
 * plane of n and normalised; each healthy member adds them weighted by its corner
 * angle at v, the angle between its two edges at v projected onto the same plane. The
 * sums are normalised (a zero sum stays zero: ``NormalizeSafe``). No area or magnitude
 * weighting.
 *
 * With the default angular threshold (180 degrees, cos = -1) a member is left out of
 * another member's sum only when their projected directions are exactly opposite
 * (cos <= -1 in float32). Groups where that never happens, nearly all of them, are
 * evaluated once; otherwise each member gets the sum over its own sub-group, as the
 * reference does. Sums run over members in ascending triangle order, the order of the
 * reference's sorted member lists, so rounding matches too.
 *
 * All arithmetic is float, in the reference's order and association; the corner
 * angle is (float)acos((double)cos) (corner_angle.h).
 */
#include "mikktspace.h" /* first: Python.h sets the feature macros */
#include "corner_angle.h"
#include <math.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

/* cosf(180 degrees) as the reference computes its default threshold: -1.0f */
#define THRESHOLD_COS (-1.0f)

/* v projected onto the plane of n and normalised (a zero vector stays zero) */
static inline void project_normalize(float vx, float vy, float vz, float nx, float ny, float nz,
                                     float *o)
{
    float d = nx * vx + ny * vy + nz * vz;
    float x = vx - d * nx;
    float y = vy - d * ny;
    float z = vz - d * nz;
    float length = sqrtf(x * x + y * y + z * z);
    /* the reference skips the scaling for a zero length; scaling by exactly 1 is
     * the same, and a select instead of a branch lets the four projections of a
     * member overlap their sqrt and division latencies */
    float inv = length != 0.0f ? 1.0f / length : 1.0f;
    o[0] = inv * x;
    o[1] = inv * y;
    o[2] = inv * z;
}

/* The four projections of one member, of vOs, vOt and its two edges at v, onto the
 * plane of n: lane k of (x, y, z) in, out[3 k .. 3 k + 2] out. Every lane runs the
 * float operations of project_normalize in its order (SSE arithmetic, sqrt and
 * division included, rounds each lane as the scalar instruction does), so the bits
 * are the same; the four sqrt and division latencies overlap. */
static inline void project_normalize4(const float *x, const float *y, const float *z, float nx,
                                      float ny, float nz, float *out)
{
#if defined(__SSE2__)
    const __m128 NX = _mm_set1_ps(nx), NY = _mm_set1_ps(ny), NZ = _mm_set1_ps(nz);
    const __m128 X = _mm_loadu_ps(x), Y = _mm_loadu_ps(y), Z = _mm_loadu_ps(z);
    __m128 d = _mm_add_ps(_mm_add_ps(_mm_mul_ps(NX, X), _mm_mul_ps(NY, Y)), _mm_mul_ps(NZ, Z));
    __m128 px = _mm_sub_ps(X, _mm_mul_ps(d, NX));
    __m128 py = _mm_sub_ps(Y, _mm_mul_ps(d, NY));
    __m128 pz = _mm_sub_ps(Z, _mm_mul_ps(d, NZ));
    __m128 length = _mm_sqrt_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(px, px), _mm_mul_ps(py, py)),
                                           _mm_mul_ps(pz, pz)));
    const __m128 one = _mm_set1_ps(1.0f);
    __m128 nonzero = _mm_cmpneq_ps(length, _mm_setzero_ps());
    __m128 inv = _mm_div_ps(one, length); /* inf where length is 0: replaced by 1 */
    inv = _mm_or_ps(_mm_and_ps(nonzero, inv), _mm_andnot_ps(nonzero, one));
    float ox[4], oy[4], oz[4];
    _mm_storeu_ps(ox, _mm_mul_ps(inv, px));
    _mm_storeu_ps(oy, _mm_mul_ps(inv, py));
    _mm_storeu_ps(oz, _mm_mul_ps(inv, pz));
    for (int k = 0; k < 4; k++) {
        out[3 * k] = ox[k];
        out[3 * k + 1] = oy[k];
        out[3 * k + 2] = oz[k];
    }
#else
    for (int k = 0; k < 4; k++)
        project_normalize(x[k], y[k], z[k], nx, ny, nz, out + 3 * k);
#endif
}

/* NormalizeSafe */
static inline void normalize(float *v)
{
    float length = sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    float inv = length != 0.0f ? 1.0f / length : 1.0f; /* as in project_normalize */
    v[0] = inv * v[0];
    v[1] = inv * v[1];
    v[2] = inv * v[2];
}

/* Weighted sums over the members flagged in use, in member order, normalised. */
static inline void sum_frame(const float *S, const float *T, const float *weight,
                             const bool *healthy, const bool *use, int64_t k, float *s, float *t)
{
    float sx = 0.0f, sy = 0.0f, sz = 0.0f, tx = 0.0f, ty = 0.0f, tz = 0.0f;
    for (int64_t j = 0; j < k; j++) {
        if (use[j] && healthy[j]) {
            float a = weight[j];
            sx = sx + a * S[3 * j + 0];
            sy = sy + a * S[3 * j + 1];
            sz = sz + a * S[3 * j + 2];
            tx = tx + a * T[3 * j + 0];
            ty = ty + a * T[3 * j + 1];
            tz = tz + a * T[3 * j + 2];
        }
    }
    s[0] = sx; s[1] = sy; s[2] = sz;
    t[0] = tx; t[1] = ty; t[2] = tz;
    normalize(s);
    normalize(t);
}

static inline float dot3(const float *a, const float *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* True when every healthy member's S and T lie within about 89.4 degrees of the
 * first healthy member's (float cos > 0.01; the vectors are unit to float
 * rounding, or zero, which fails). Any two members are then less than 178.9
 * degrees apart, their float cos above -0.9998, so none falls outside the
 * default threshold (cos <= -1) and the pairwise test can be skipped: O(k)
 * instead of O(k^2) for nearly every group. */
static bool all_within_quarter(const float *S, const float *T, const bool *healthy, int64_t k)
{
    int64_t a = 0;
    while (a < k && !healthy[a])
        a++;
    for (int64_t b = a; b < k; b++)
        if (healthy[b] && !(dot3(S + 3 * a, S + 3 * b) > 0.01f && dot3(T + 3 * a, T + 3 * b) > 0.01f))
            return false;
    return true;
}

/* A group's members are scattered over the mesh when its triangles are (scanned or
 * shuffled meshes): their triangle data is asked for a few groups ahead, so that
 * the loads of the group in hand overlap the misses of the next ones. Only a hint:
 * no result depends on it. */
#define PREFETCH_AHEAD 4
static inline void prefetch_group(const tspace_args *A, int64_t g)
{
#if defined(__GNUC__)
    for (int64_t s = A->group_start[g]; s < A->group_start[g + 1]; s++) {
        int64_t o = A->members[s], f = o / 3;
        __builtin_prefetch(A->vOs + 3 * f);
        __builtin_prefetch(A->vOt + 3 * f);
        __builtin_prefetch(A->tw + 3 * f);
        __builtin_prefetch(A->with_any + f);
        __builtin_prefetch(A->tangent + 3 * o, 1);
        __builtin_prefetch(A->bitangent + 3 * o, 1);
    }
#else
    (void)A;
    (void)g;
#endif
}

/* the positions and normal a group reads through tw, asked for once tw is near */
static inline void prefetch_group_vertices(const tspace_args *A, int64_t g)
{
#if defined(__GNUC__)
    int64_t v = A->group_vertex[g];
    __builtin_prefetch(A->P + 3 * v);
    __builtin_prefetch(A->N + 3 * v);
    for (int64_t s = A->group_start[g]; s < A->group_start[g + 1]; s++) {
        int64_t o = A->members[s], f = o / 3, c = o - 3 * f;
        __builtin_prefetch(A->P + 3 * A->tw[3 * f + (c + 1) % 3]);
        __builtin_prefetch(A->P + 3 * A->tw[3 * f + (c + 2) % 3]);
    }
#else
    (void)A;
    (void)g;
#endif
}

/* Whether groups' members lie far apart in the corner arrays (triangles in no
 * spatial order), so that prefetching pays: the mean corner span of up to 1024
 * groups spread over all of them beyond 2^18 corners. Where they lie close (a
 * grid, a mesh in scan order) the loads hit cache and the prefetch loops cost more
 * than they save. */
static bool members_scattered(const tspace_args *A, int64_t n_groups)
{
    const int64_t samples = n_groups < 1024 ? n_groups : 1024;
    double span = 0.0;
    for (int64_t k = 0; k < samples; k++) {
        int64_t g = n_groups * k / samples, lo = INT64_MAX, hi = -1;
        for (int64_t s = A->group_start[g]; s < A->group_start[g + 1]; s++) {
            int64_t o = A->members[s];
            lo = o < lo ? o : lo;
            hi = o > hi ? o : hi;
        }
        span += hi > lo ? (double)(hi - lo) : 0.0;
    }
    return samples > 0 && span / (double)samples > (double)(1 << 18);
}

/* Groups g0 .. g1-1. Returns 0, or -1 when scratch memory could not be allocated. */
static int eval_range(const tspace_args *A, int64_t kmax, int64_t g0, int64_t g1, bool prefetch)
{
    char *mem_block = (char *)malloc((size_t)kmax * (sizeof(int64_t) + 8 * sizeof(float) + 2));
    if (mem_block == NULL)
        return -1;
    int64_t *mem = (int64_t *)mem_block;
    float *S = (float *)(mem + kmax);
    float *T = S + 3 * kmax;
    float *weight = T + 3 * kmax;
    float *cosine = weight + kmax;
    bool *healthy = (bool *)(cosine + kmax);
    bool *use = healthy + kmax;
    const float *P = A->P, *N = A->N;
    const int64_t *tw = A->tw;
    for (int64_t g = g0; g < g1; g++) {
        if (prefetch && g + PREFETCH_AHEAD < g1)
            prefetch_group(A, g + PREFETCH_AHEAD);
        if (prefetch && g + PREFETCH_AHEAD / 2 < g1)
            prefetch_group_vertices(A, g + PREFETCH_AHEAD / 2);
        int64_t s0 = A->group_start[g];
        int64_t k = A->group_start[g + 1] - s0;
        for (int64_t j = 0; j < k; j++)
            mem[j] = A->members[s0 + j];
        for (int64_t i = 1; i < k; i++) {   /* ascending corner, so triangle, order */
            int64_t x = mem[i];
            int64_t j = i - 1;
            while (j >= 0 && mem[j] > x) {
                mem[j + 1] = mem[j];
                j--;
            }
            mem[j + 1] = x;
        }
        int64_t v = A->group_vertex[g];
        float nx = N[3 * v], ny = N[3 * v + 1], nz = N[3 * v + 2];
        for (int64_t j = 0; j < k; j++) {
            int64_t f = mem[j] / 3;
            int c = (int)(mem[j] - 3 * f);
            healthy[j] = !A->with_any[f];
            cosine[j] = 0.0f;
            int64_t i0 = tw[3 * f + (c + 2) % 3];
            int64_t i2 = tw[3 * f + (c + 1) % 3];
            /* lanes: vOs, vOt, the edge to the previous corner, the edge to the next */
            const float *os = A->vOs + 3 * f, *ot = A->vOt + 3 * f;
            const float *pv = P + 3 * v, *p0 = P + 3 * i0, *p2 = P + 3 * i2;
            float x[4] = {os[0], ot[0], p0[0] - pv[0], p2[0] - pv[0]};
            float y[4] = {os[1], ot[1], p0[1] - pv[1], p2[1] - pv[1]};
            float z[4] = {os[2], ot[2], p0[2] - pv[2], p2[2] - pv[2]};
            float o[12];
            project_normalize4(x, y, z, nx, ny, nz, o);
            for (int d = 0; d < 3; d++) {
                S[3 * j + d] = o[d];
                T[3 * j + d] = o[3 + d];
            }
            if (healthy[j]) {
                float cs = dot3(o + 6, o + 9);
                if (cs > 1.0f)
                    cs = 1.0f;
                else if (cs < -1.0f)
                    cs = -1.0f;
                cosine[j] = cs;
            }
        }
        /* the corner angles of the group at once; unhealthy members weigh nothing */
        mikk_corner_angles(cosine, weight, k);
        for (int64_t j = 0; j < k; j++)
            weight[j] = healthy[j] ? weight[j] : 0.0f;
        /* does any pair of members fall outside the angular threshold? */
        bool split = !all_within_quarter(S, T, healthy, k);
        for (int64_t a = 0; a < k && split; a++) {
            if (!healthy[a])
                continue;
            for (int64_t b = a + 1; b < k; b++) {
                if (!healthy[b])
                    continue;
                float cs = dot3(S + 3 * a, S + 3 * b);
                float ct = dot3(T + 3 * a, T + 3 * b);
                if (!(cs > THRESHOLD_COS && ct > THRESHOLD_COS))
                    goto split_found;
            }
        }
        split = false; /* the pairwise test found no such pair */
    split_found:;
        bool go = A->group_orient[g];
        float s[3] = {0.0f, 0.0f, 0.0f}, t[3] = {0.0f, 0.0f, 0.0f};
        if (!split) {
            for (int64_t j = 0; j < k; j++)
                use[j] = true;
            sum_frame(S, T, weight, healthy, use, k, s, t);
        }
        for (int64_t a = 0; a < k; a++) {
            if (split) {
                for (int64_t b = 0; b < k; b++) {
                    if (a == b || !healthy[a] || !healthy[b]) {
                        use[b] = true;
                    } else {
                        float cs = dot3(S + 3 * a, S + 3 * b);
                        float ct = dot3(T + 3 * a, T + 3 * b);
                        use[b] = cs > THRESHOLD_COS && ct > THRESHOLD_COS;
                    }
                }
                sum_frame(S, T, weight, healthy, use, k, s, t);
            }
            int64_t o = mem[a];
            for (int d = 0; d < 3; d++) {
                A->tangent[3 * o + d] = s[d];
                A->bitangent[3 * o + d] = t[d];
            }
            A->orient[o] = go;
            A->reached[o] = true;
        }
    }
    free(mem_block);
    return 0;
}

typedef struct {
    const tspace_args *A;
    int64_t kmax, n_groups, n_chunks, m;
    bool prefetch;
} tspace_pass;

/* chunk t of the groups; each chunk allocates its own scratch */
static int group_task(void *ctx, int64_t t, int worker)
{
    (void)worker;
    const tspace_pass *F = (const tspace_pass *)ctx;
    return eval_range(F->A, F->kmax, F->n_groups * t / F->n_chunks,
                      F->n_groups * (t + 1) / F->n_chunks, F->prefetch);
}

#define DEFAULT_TASKS 64 /* fixed split of the corners for the default fill */

/* corners [3m t / T, 3m (t + 1) / T) that no group reached keep the reference's
 * initial frame */
static int default_task(void *ctx, int64_t t, int worker)
{
    (void)worker;
    const tspace_pass *F = (const tspace_pass *)ctx;
    const tspace_args *A = F->A;
    const int64_t c = 3 * F->m;
    for (int64_t i = c * t / DEFAULT_TASKS; i < c * (t + 1) / DEFAULT_TASKS; i++) {
        if (!A->reached[i]) {
            float *tg = A->tangent + 3 * i, *bt = A->bitangent + 3 * i;
            tg[0] = 1.0f; tg[1] = 0.0f; tg[2] = 0.0f;
            bt[0] = 0.0f; bt[1] = 1.0f; bt[2] = 0.0f;
        }
    }
    return 0;
}

/* below this many corners the default fill runs on one thread (same result) */
#define PARALLEL_MIN_CORNERS 65536

int mikk_eval_tspaces(const tspace_args *A, int64_t m, int64_t n_groups)
{
    int64_t kmax = 1;
    for (int64_t g = 0; g < n_groups; g++) {
        int64_t k = A->group_start[g + 1] - A->group_start[g];
        if (k > kmax)
            kmax = k;
    }
    /* groups write disjoint corners: evaluate chunks of them in parallel (one chunk
     * per 4096 groups, at most 64: a split fixed by the mesh alone) */
    int64_t n_chunks = n_groups / 4096;
    if (n_chunks < 1)
        n_chunks = 1;
    if (n_chunks > 64)
        n_chunks = 64;
    tspace_pass F = {.A = A, .kmax = kmax, .n_groups = n_groups, .n_chunks = n_chunks, .m = m,
                     .prefetch = members_scattered(A, n_groups)};
    if (bk_parallel_for(n_chunks, bk_workers(n_chunks), group_task, &F) != 0)
        return -1;
    bk_parallel_for(DEFAULT_TASKS, 3 * m >= PARALLEL_MIN_CORNERS ? bk_workers(DEFAULT_TASKS) : 1,
                    default_task, &F);
    return 0;
}
