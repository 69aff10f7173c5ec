/* The high-poly bake's per-texel work (bake/highpoly.py): for each band of image rows,
 * its sub-texel samples (texels.h), and per sample the low-poly frame, one Embree ray
 * (embree.h: bk_nearest_on_line8), the high-poly normal at the hit, its tangent-space
 * encoding (encode below), the occlusion there (bake/ao.py), and each texel's maps
 * averaged over its samples.
 *
 * Arithmetic follows the numpy reference it replaced: the frame, the hit normal and the
 * encoding in float, occlusion's basis and the averages in double. Tasks are fixed
 * bands of rows (their height set by the image and the passes alone), each texel's
 * samples are summed in pass order by the one task that owns it, so the maps do not
 * depend on the thread count. */
#include "bk.h"
#include "embree.h"
#include "texels.h"

#include <math.h>
#include <stdatomic.h>

#define TRACE_BAND 16    /* rows per trace task, at most ... */
#define TRACE_SCRATCH (16 << 20) /* ... and fewer where a band's samples would need more bytes */

/* ---- tracing -------------------------------------------------------------------- */

#define ATTR_MAX 16 /* interpolated HIGH vertex attributes per texel, at most */

/* one texel's sums, over its samples in pass order; the bent normal's and the attributes'
 * sums, which most bakes do not make, are in trace_scratch.more (80 bytes a texel here, not
 * 232: a band's sums stay in cache) */
typedef struct {
    double normal[3], object[3], height, ao, thick;
    int32_t hits;
    bool covered;
} texel_sum;

/* a worker's scratch for one band: every pass's samples, and the band's sums */
typedef struct {
    int32_t *triangle; /* (passes, band_rows * w) */
    float *bary;       /* (passes, band_rows * w, 3) */
    int32_t *interior; /* (band_rows * w): triangles strictly containing the first pass's sample */
    texel_sum *sums;   /* (band_rows * w) */
    double *more;      /* (band_rows * w, more_k): bent normal (3), then attributes (attr_k); or NULL */
} trace_scratch;

typedef struct {
    RTCScene scene;
    RTCScene ao_scene;            /* what occlusion and bent-normal rays see: scene, or another */
    const float *frame;           /* (nv, 10): position, normal, tangent (xyz w) */
    const float *cage;            /* (nv, 3) or NULL */
    const float *dirs;            /* (nv, 3) projection directions, or NULL: along the frame's normal */
    const int64_t *low_tri;       /* (m, 3) */
    const float *face_normal;     /* (m, 3) */
    const raster_tri *raster;     /* (m,) the low-poly's UV triangles */
    raster_bins bins;             /* the triangles of each task's band of rows */
    const double *offsets;        /* (passes, 2) sub-texel sample positions */
    const float *high_normal;     /* (nh, 3) unit */
    const float *high_pos;        /* (nh, 3) */
    const int32_t *high_tri;      /* (mh, 3) */
    int64_t width, passes, m, mh, row_begin, row_end, band_rows;
    float front, back, green;
    float *image;                 /* (hw, channels): the maps, averaged and normalised */
    int64_t channels, normal_at, object_at, height_at, ao_at; /* where each map is in image, -1: not baked */
    const double (*ao_dirs)[3];   /* (ao_rays, 3) cosine-weighted directions about +z (ao.py) */
    int ao_rays;
    float ao_distance, ao_lift;   /* ray length; how far the origin is lifted off the hit */
    uint64_t ao_seed;             /* the seed, mixed (ao.py) */
    const float *attr;            /* (nh, attr_k) HIGH vertex attributes interpolated at the hit, or NULL */
    int64_t attr_k, attr_at, thick_at, bent_at; /* their channels (attr_k of them); thickness; bent normal */
    int64_t more_k;               /* sums per texel in trace_scratch.more: 3 for a bent normal, + attr_k */
    float thick_distance;         /* thickness rays' length (the map's 1) */
    int32_t *hits;                /* (hw,): samples that hit */
    bool *covered;                /* (hw,): texels with a sample inside a chart */
    trace_scratch *scratch;       /* one per worker */
    int64_t *counts;              /* (n_tasks, 4): samples, misses, overlapping texels, rays */
    PyObject *progress;           /* callable(done_rows), or NULL */
    int64_t progress_rows;        /* call it each time this many more rows are done */
    PyThreadState *thread;        /* the calling thread's state while it runs without the GIL */
    atomic_llong rows_done;       /* rows of finished tasks */
    int64_t rows_reported;        /* rows done at the last call (worker 0 only) */
    bool interrupted;             /* progress raised, or a signal handler did: a Python error is set */
} trace_args;

static inline float dot3(const float *a, const float *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void cross3(const float *a, const float *b, float *out)
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* Tangent-space encoding: the exact inverse of the MikkTSpace per-pixel reconstruction.
 * A renderer following MikkTSpace (glTF viewers, Blender, Unity, Unreal) rebuilds the
 * shading normal from the interpolated, *unnormalised* vertex tangent T (xyz) and normal
 * N and the vertex sign w: B = w cross(N, T), n = normalize(x T + y B + z N)
 * (mikktspace.h, "pixel shader" notes; glTF 2.0 3.7.2.1 for B). So the baker solves
 * [T B N] (x, y, z) = n_high with the same T, B, N -- not an orthonormalised frame -- and
 * normalises: decoding gives n_high back (up to quantisation). Cramer's rule: (x, y, z) is
 * parallel to (n . (B x N), n . (N x T), n . (T x B)) / det [T B N]. A frame with
 * |det| <= MIN_FRAME_DET |T| |B| |N| is none: the sample encodes flat, (0, 0, 1). Float
 * throughout: its rounding (~1e-7) is far below a 16-bit encoding's step. green: +1
 * (opengl) or -1 (directx), conventions.GREEN_SIGN. */
#define MIN_FRAME_DET 1e-6
static void encode(const float *n, const float *nn, const float *tan, float green, float *xyz)
{
    const float *t = tan;
    float sign = tan[3] < 0.0f ? -1.0f : 1.0f, nxt[3], b[3], bxn[3], txb[3];
    cross3(nn, t, nxt);
    b[0] = sign * nxt[0];
    b[1] = sign * nxt[1];
    b[2] = sign * nxt[2];
    cross3(b, nn, bxn);
    float det = dot3(t, bxn);
    /* |det| > MIN_FRAME_DET |T| |B| |N|, squared: no square roots */
    if (!((double)det * det > MIN_FRAME_DET * MIN_FRAME_DET * ((double)dot3(t, t) * dot3(b, b) * dot3(nn, nn)))) {
        xyz[0] = 0.0f;
        xyz[1] = 0.0f;
        xyz[2] = 1.0f;
        return;
    }
    float s = det < 0.0f ? -1.0f : 1.0f;
    cross3(t, b, txb);
    float x = dot3(n, bxn) * s, y = dot3(n, nxt) * s, z = dot3(n, txb) * s;
    float len = sqrtf(x * x + y * y + z * z), inv = 1.0f / (len > 1e-30f ? len : 1e-30f);
    xyz[0] = x * inv;
    xyz[1] = y * inv * green;
    xyz[2] = z * inv;
}

/* one sample on its way through trace_task */
typedef struct {
    int64_t texel, index, pass; /* texel index in the band, in the image, and the sample's pass */
    float f[10]; /* position, normal, tangent (xyz w), interpolated */
    float dir[3];
} sample;

/* ao.py: the key's rotation, splitmix64 of key + the mixed seed, as a share of a turn */
static double hash_unit(uint64_t key, uint64_t seed)
{
    uint64_t z = key + seed;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z = z ^ (z >> 31);
    return (double)(z >> 11) / 9007199254740992.0; /* 2^53 */
}

/* The hemisphere rays of ao.py at the hit: the origin (the hit point lifted along the
 * triangle's geometric normal, facing side * n_high) and a basis (t, bt, n) about
 * n = side * n_high (Duff et al. 2017) turned about it by the key's hashed angle. side: +1
 * outwards (occlusion, bent normal), -1 inwards (thickness). */
typedef struct {
    float o[3];
    double t[3], bt[3], n[3];
} hemisphere;

static hemisphere hemisphere_at(const trace_args *A, const int32_t *hc, const float *hb, const float *n_high,
                                uint64_t key, double side)
{
    const float *p0 = A->high_pos + 3 * (int64_t)hc[0], *p1 = A->high_pos + 3 * (int64_t)hc[1],
                *p2 = A->high_pos + 3 * (int64_t)hc[2];
    float e1[3], e2[3], g[3], point[3];
    for (int j = 0; j < 3; j++) {
        point[j] = p0[j] * hb[0] + p1[j] * hb[1] + p2[j] * hb[2];
        e1[j] = p1[j] - p0[j];
        e2[j] = p2[j] - p0[j];
    }
    cross3(e1, e2, g);
    hemisphere H;
    double geo[3] = {g[0], g[1], g[2]};
    double *n = H.n;
    for (int j = 0; j < 3; j++)
        n[j] = side * n_high[j];
    double gl = sqrt(geo[0] * geo[0] + geo[1] * geo[1] + geo[2] * geo[2]);
    gl = gl > 1e-30 ? gl : 1e-30;
    double flip = geo[0] * n[0] + geo[1] * n[1] + geo[2] * n[2] < 0.0 ? -1.0 : 1.0;
    for (int j = 0; j < 3; j++)
        geo[j] *= flip / gl;
    const double sign = n[2] >= 0.0 ? 1.0 : -1.0, a = -1.0 / (sign + n[2]), b = n[0] * n[1] * a;
    const double t0[3] = {1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0]};
    const double s0[3] = {b, sign + n[1] * n[1] * a, -n[1]};
    const double angle = 2.0 * 3.14159265358979323846 * hash_unit(key, A->ao_seed);
    const double c = cos(angle), s = sin(angle);
    for (int j = 0; j < 3; j++) {
        H.t[j] = c * t0[j] + s * s0[j];
        H.bt[j] = -s * t0[j] + c * s0[j];
    }
    const double lift = A->ao_lift;
    for (int j = 0; j < 3; j++)
        H.o[j] = (float)(point[j] + lift * geo[j]);
    return H;
}

/* ray k of the hemisphere */
static void hemisphere_dir(const trace_args *A, const hemisphere *H, int k, float *dir)
{
    const double *l = A->ao_dirs[k];
    for (int j = 0; j < 3; j++)
        dir[j] = (float)(l[0] * H->t[j] + l[1] * H->bt[j] + l[2] * H->n[j]);
}

/* Ambient occlusion at the hit (ao.py): the share of the hemisphere rays that travel
 * ao_distance free. */
static float occlusion(const trace_args *A, const int32_t *hc, const float *hb, const float *n_high, uint64_t key)
{
    const hemisphere H = hemisphere_at(A, hc, hb, n_high, key, 1.0);
    float dirs[64][3];
    int blocked = 0;
    for (int k = 0; k < A->ao_rays; k += 64) {
        const int m = A->ao_rays - k < 64 ? A->ao_rays - k : 64;
        for (int r = 0; r < m; r++)
            hemisphere_dir(A, &H, k + r, dirs[r]);
        blocked += bk_occluded_from(A->ao_scene, H.o, m, (const float (*)[3])dirs, A->ao_distance);
    }
    return 1.0f - (float)blocked / (float)A->ao_rays;
}

/* Bent normal at the hit: the mean of the hemisphere rays that travel ao_distance free
 * (world space, unit), or n_high where every ray is blocked. */
static void bent_normal(const trace_args *A, const int32_t *hc, const float *hb, const float *n_high, uint64_t key,
                        float *out)
{
    const hemisphere H = hemisphere_at(A, hc, hb, n_high, key, 1.0);
    double sum[3] = {0.0, 0.0, 0.0};
    float dirs[64][3], t[64];
    for (int k = 0; k < A->ao_rays; k += 64) {
        const int m = A->ao_rays - k < 64 ? A->ao_rays - k : 64;
        for (int r = 0; r < m; r++)
            hemisphere_dir(A, &H, k + r, dirs[r]);
        bk_hit_distances_from(A->ao_scene, H.o, m, (const float (*)[3])dirs, A->ao_distance, t);
        for (int r = 0; r < m; r++)
            if (!(t[r] < A->ao_distance))
                for (int j = 0; j < 3; j++)
                    sum[j] += dirs[r][j];
    }
    double len = sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]);
    for (int j = 0; j < 3; j++)
        out[j] = len > 1e-12 ? (float)(sum[j] / len) : n_high[j];
}

/* Thickness at the hit: the mean distance, along the hemisphere rays about -n_high, to the
 * HIGH's own far side, each capped at thick_distance, as a share of thick_distance. */
static double thickness(const trace_args *A, const int32_t *hc, const float *hb, const float *n_high, uint64_t key)
{
    const hemisphere H = hemisphere_at(A, hc, hb, n_high, key, -1.0);
    const float D = A->thick_distance;
    double sum = 0.0;
    float dirs[64][3], t[64];
    for (int k = 0; k < A->ao_rays; k += 64) {
        const int m = A->ao_rays - k < 64 ? A->ao_rays - k : 64;
        for (int r = 0; r < m; r++)
            hemisphere_dir(A, &H, k + r, dirs[r]);
        bk_hit_distances_from(A->scene, H.o, m, (const float (*)[3])dirs, D, t);
        for (int r = 0; r < m; r++)
            sum += t[r] < D ? t[r] : D;
    }
    return sum / ((double)A->ao_rays * D);
}

/* the hit's normal into the texel's sums (or the sample counted as missed) */
static void finish(const trace_args *A, texel_sum *T, double *more, const sample *S, bk_line_hit h,
                   int64_t *missed)
{
    if (h.triangle < 0 || h.triangle >= A->mh) {
        (*missed)++;
        return;
    }
    const int32_t *hc = A->high_tri + 3 * h.triangle;
    const float hb[3] = {1.0f - h.u - h.v, h.u, h.v};
    const float *n0 = A->high_normal + 3 * (int64_t)hc[0], *n1 = A->high_normal + 3 * (int64_t)hc[1],
                *n2 = A->high_normal + 3 * (int64_t)hc[2];
    float n[3];
    for (int j = 0; j < 3; j++)
        n[j] = n0[j] * hb[0] + n1[j] * hb[1] + n2[j] * hb[2];
    float nl = sqrtf(dot3(n, n)), inv = 1.0f / (nl > 1e-30f ? nl : 1e-30f);
    n[0] *= inv;
    n[1] *= inv;
    n[2] *= inv;
    T->hits++;
    if (A->normal_at >= 0) {
        float xyz[3];
        encode(n, S->f + 3, S->f + 6, A->green, xyz);
        for (int j = 0; j < 3; j++)
            T->normal[j] += xyz[j];
    }
    for (int j = 0; j < 3; j++)
        T->object[j] += n[j];
    T->height += h.t;
    if (A->ao_at < 0 && A->thick_at < 0 && A->bent_at < 0 && A->attr == NULL)
        return;
    const uint64_t key = (uint64_t)S->index * (uint64_t)A->passes + (uint64_t)S->pass;
    if (A->ao_at >= 0)
        T->ao += occlusion(A, hc, hb, n, key);
    if (A->thick_at >= 0)
        T->thick += thickness(A, hc, hb, n, key);
    if (A->bent_at >= 0) {
        float bent[3], xyz[3];
        bent_normal(A, hc, hb, n, key, bent);
        encode(bent, S->f + 3, S->f + 6, A->green, xyz);
        for (int j = 0; j < 3; j++)
            more[j] += xyz[j];
    }
    if (A->attr != NULL) {
        double *attr = more + (A->bent_at >= 0 ? 3 : 0);
        const float *a0 = A->attr + A->attr_k * hc[0], *a1 = A->attr + A->attr_k * hc[1],
                    *a2 = A->attr + A->attr_k * hc[2];
        for (int64_t j = 0; j < A->attr_k; j++)
            attr[j] += (double)(a0[j] * hb[0] + a1[j] * hb[1] + a2[j] * hb[2]);
    }
}

/* a unit vector, or (0, 0, 1) for a texel nothing hit */
static void put_unit(float *out, const double *v, int32_t hits)
{
    double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (hits == 0) {
        out[0] = 0.0f;
        out[1] = 0.0f;
        out[2] = 1.0f;
        return;
    }
    len = len > 1e-30 ? len : 1e-30;
    for (int j = 0; j < 3; j++)
        out[j] = (float)(v[j] / len);
}

/* from the cage towards the low surface, and back past it: one ray */
static bk_line_hit cage_ray(const trace_args *A, const int64_t *c, const float *w, const sample *S)
{
    const float *p = S->f;
    const float *q0 = A->cage + 3 * c[0], *q1 = A->cage + 3 * c[1], *q2 = A->cage + 3 * c[2];
    float q[3], d[3], big = 1.0f;
    for (int j = 0; j < 3; j++) {
        q[j] = q0[j] * w[0] + q1[j] * w[1] + q2[j] * w[2];
        d[j] = p[j] - q[j];
        big = fmaxf(big, fabsf(p[j]));
    }
    float length = sqrtf(dot3(d, d));
    bk_line_hit h;
    if (length < 1e-12f * big) {
        const float back_dir[3] = {-S->dir[0], -S->dir[1], -S->dir[2]};
        h = bk_first_hit(A->scene, p, back_dir, length + A->back);
    } else {
        const float unit[3] = {d[0] / length, d[1] / length, d[2] / length};
        h = bk_first_hit(A->scene, q, unit, length + A->back);
    }
    if (h.triangle >= 0)
        h.t = length - h.t;
    return h;
}

/* Trace a packet; side[r] is where lane r's last hit was (see bk_nearest_on_line8). */
static void flush(const trace_args *A, const trace_scratch *W, const sample *S, int n, int *side,
                  int64_t *missed, int64_t *traced)
{
    float p[8][3], d[8][3];
    bk_line_hit h[8];
    for (int r = 0; r < n; r++) {
        memcpy(p[r], S[r].f, sizeof(p[r]));
        memcpy(d[r], S[r].dir, sizeof(d[r]));
    }
    *traced += bk_nearest_on_line8(A->scene, n, (const float (*)[3])p, (const float (*)[3])d, side, A->front,
                                   A->back, h);
    for (int r = 0; r < n; r++)
        finish(A, &W->sums[S[r].texel], W->more != NULL ? W->more + S[r].texel * A->more_k : NULL, &S[r], h[r],
               missed);
}

/* After each of its tasks, the calling thread (worker 0) takes the GIL back for a moment:
 * Python's signal handlers run (a Ctrl-C stops the bake within a task's time) and progress
 * hears the rows done, every progress_rows of them. A nonzero return stops the tasks. */
static int between_tasks(trace_args *A, int64_t rows)
{
    const int64_t done = (int64_t)atomic_fetch_add(&A->rows_done, rows) + rows;
    PyEval_RestoreThread(A->thread);
    int failed = PyErr_CheckSignals() != 0;
    if (!failed && A->progress != NULL && done - A->rows_reported >= A->progress_rows) {
        A->rows_reported = done;
        PyObject *r = PyObject_CallFunction(A->progress, "L", (long long)done);
        failed = r == NULL;
        Py_XDECREF(r);
    }
    A->thread = PyEval_SaveThread();
    A->interrupted |= failed;
    return failed;
}

/* One band of band_rows rows: its samples rasterised for every pass, then traced texel
 * by texel, every pass of a texel after the other (they are nearly the same ray), in
 * packets of 8, and each texel's maps written out. */
static int trace_task(void *ctx, int64_t task, int worker)
{
    const trace_args *A = (const trace_args *)ctx;
    const trace_scratch *W = &A->scratch[worker];
    const int64_t w = A->width, row0 = A->row_begin + task * A->band_rows;
    const int64_t row1 = row0 + A->band_rows < A->row_end ? row0 + A->band_rows : A->row_end;
    const int64_t band = (row1 - row0) * w;
    int64_t samples = 0, missed = 0, overlapping = 0, traced = 0;
    memset(W->interior, 0, (size_t)band * sizeof(int32_t));
    for (int64_t s = 0; s < A->passes; s++)
        raster_rows(A->raster, A->bins.ids + A->bins.start[task], A->bins.start[task + 1] - A->bins.start[task],
                    row0, row1, w, A->offsets[2 * s], A->offsets[2 * s + 1],
                    W->triangle + s * band, W->bary + 3 * s * band, s == 0 ? W->interior : NULL,
                    BK_RASTER_INTERIOR_EPS);
    for (int64_t i = 0; i < band; i++)
        overlapping += W->interior[i] >= 2;
    memset(W->sums, 0, (size_t)band * sizeof(texel_sum));
    if (W->more != NULL)
        memset(W->more, 0, (size_t)(band * A->more_k) * sizeof(double));
    sample packet[8]; /* neighbouring samples, traced together */
    int n = 0, side[8] = {0};
    for (int64_t local = 0; local < band; local++) {
        const int64_t i = row0 * w + local;
        for (int64_t s = 0; s < A->passes; s++) {
            int32_t k = W->triangle[s * band + local];
            if (k < 0)
                continue;
            samples++;
            W->sums[local].covered = true;
            sample *S = &packet[n];
            S->texel = local;
            S->index = i;
            S->pass = s;
            const int64_t *c = A->low_tri + 3 * (int64_t)k;
            const float *bw = W->bary + 3 * (s * band + local);
            const float *f0 = A->frame + 10 * c[0], *f1 = A->frame + 10 * c[1], *f2 = A->frame + 10 * c[2];
            for (int j = 0; j < 10; j++) {
                S->f[j] = f0[j] * bw[0];
                S->f[j] += f1[j] * bw[1];
                S->f[j] += f2[j] * bw[2];
            }
            const float *nrm = S->f + 3;
            float proj[3];
            if (A->dirs != NULL) {
                /* averaged projection (bake/projection.py): cast along these, encode in the frame */
                const float *d0 = A->dirs + 3 * c[0], *d1 = A->dirs + 3 * c[1], *d2 = A->dirs + 3 * c[2];
                for (int j = 0; j < 3; j++) {
                    proj[j] = d0[j] * bw[0];
                    proj[j] += d1[j] * bw[1];
                    proj[j] += d2[j] * bw[2];
                }
                nrm = proj;
            }
            float len = sqrtf(dot3(nrm, nrm));
            if (len > 1e-12f) {
                const float inv = 1.0f / len;
                S->dir[0] = nrm[0] * inv;
                S->dir[1] = nrm[1] * inv;
                S->dir[2] = nrm[2] * inv;
            } else {
                memcpy(S->dir, A->face_normal + 3 * (int64_t)k, sizeof(S->dir));
            }
            if (A->cage != NULL) {
                finish(A, &W->sums[local], W->more != NULL ? W->more + local * A->more_k : NULL, S,
                       cage_ray(A, c, bw, S), &missed);
                traced++;
            } else if (++n == 8) {
                flush(A, W, packet, n, side, &missed, &traced);
                n = 0;
            }
        }
    }
    if (n > 0)
        flush(A, W, packet, n, side, &missed, &traced);
    /* the band's texels: averaged and normalised as the maps hold them */
    for (int64_t local = 0; local < band; local++) {
        const int64_t i = row0 * w + local;
        const texel_sum *T = &W->sums[local];
        const double *more = W->more != NULL ? W->more + local * A->more_k : NULL;
        float *px = A->image + i * A->channels;
        A->hits[i] = T->hits;
        A->covered[i] = T->covered;
        if (A->normal_at >= 0)
            put_unit(px + A->normal_at, T->normal, T->hits);
        if (A->object_at >= 0)
            put_unit(px + A->object_at, T->object, T->hits);
        if (A->height_at >= 0)
            px[A->height_at] = (float)(T->height / (T->hits > 0 ? T->hits : 1));
        if (A->ao_at >= 0)
            px[A->ao_at] = T->hits > 0 ? (float)(T->ao / T->hits) : 1.0f;
        if (A->thick_at >= 0)
            px[A->thick_at] = T->hits > 0 ? (float)(T->thick / T->hits) : 0.0f;
        if (A->bent_at >= 0)
            put_unit(px + A->bent_at, more, T->hits);
        for (int64_t j = 0; A->attr != NULL && j < A->attr_k; j++)
            px[A->attr_at + j] = T->hits > 0 ? (float)(more[(A->bent_at >= 0 ? 3 : 0) + j] / T->hits) : 0.0f;
    }
    A->counts[4 * task] = samples;
    A->counts[4 * task + 1] = missed;
    A->counts[4 * task + 2] = overlapping;
    A->counts[4 * task + 3] = traced;
    trace_args *shared = (trace_args *)ctx; /* the progress fields */
    if (worker == 0)
        return between_tasks(shared, row1 - row0);
    atomic_fetch_add(&shared->rows_done, row1 - row0);
    return 0;
}

/* bake_trace(scene, frame, low_triangles, face_normals, uv, offsets, high_normals,
 *            high_triangles, *, rows=(0, H), front, back, green, cage=None, image,
 *            channels=(normal, object, height, ao), hits, covered, high_positions=None,
 *            ao_dirs=None, ao_distance=0, ao_lift=0, ao_seed=0, threads=0, directions=None,
 *            attributes=None, attributes_at=-1, thickness_at=-1, thickness_distance=0, bent_at=-1,
 *            ao_scene=None, progress=None, progress_rows=1)
 *     -> (samples, missed, overlapping, rays)
 *   in: frame (nv, 10) f32; low_triangles (m, 3) i64; face_normals (m, 3) f32; uv (nv, 2)
 *       f64 (v up); offsets (s, 2) f64, the sub-texel samples (x, y); high_normals (nh, 3)
 *       f32; high_triangles (mh, 3) i32 (the scene's); cage (nv, 3) f32; rows: the image
 *       rows to trace, [r0, r1); channels: where image holds the tangent-space normal, the
 *       object-space normal, the height and the occlusion (-1: not baked); for occlusion,
 *       high_positions (nh, 3) f32 (the scene's), ao_dirs (r, 3) f64 about +z, the ray
 *       length, how far origins are lifted off the surface, and the seed as ao.py mixes it;
 *       directions (nv, 3) f32, the rays' directions at the vertices (interpolated and
 *       normalised per sample; default: the frame's normal); attributes (nh, k) f32, k <= 16,
 *       HIGH vertex attributes whose interpolation at the hit goes into channels
 *       attributes_at .. + k; thickness_at, bent_at: the thickness and the tangent-space bent
 *       normal's channels (they use the occlusion inputs: its rays, seed and, for the bent
 *       normal, its distance; thickness_distance the thickness rays' length); ao_scene: the
 *       ray scene occlusion and bent-normal rays see (default: scene); progress: called as
 *       progress(rows_done) each time progress_rows more rows of [r0, r1) are done (in any
 *       order); an exception it raises, or one a signal handler raises (checked after each of
 *       the calling thread's tasks), stops the tasks and is raised
 *   out (the rows' texels): image (H, W, c) f32, the average of each map ((0, 0, 1), 0
 *       and 1 where nothing hit); hits (H, W) i32; covered (H, W) bool
 *   returns the samples inside a chart, those of them that missed, the texels whose first
 *   sample lies strictly inside two triangles, and the rays traced */
static PyObject *py_bake_trace(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"scene", "frame", "low_triangles", "face_normals", "uv", "offsets",
                             "high_normals", "high_triangles", "rows", "front", "back", "green", "cage",
                             "image", "channels", "hits", "covered", "high_positions", "ao_dirs",
                             "ao_distance", "ao_lift", "ao_seed", "threads", "directions", "attributes", "attributes_at",
                             "thickness_at", "thickness_distance", "bent_at", "ao_scene", "progress",
                             "progress_rows", NULL};
    PyObject *o_scene, *o_frame, *o_lt, *o_fn, *o_uv, *o_off, *o_hn, *o_ht, *o_cage = Py_None;
    PyObject *o_img = NULL, *o_hits = NULL, *o_cov = NULL, *o_hp = Py_None, *o_dirs = Py_None, *o_proj = Py_None, *o_attr = Py_None, *o_ao_scene = Py_None;
    PyObject *o_progress = Py_None;
    long long progress_rows = 1;
    float front = 0, back = 0, green = 1, ao_distance = 0, ao_lift = 0;
    unsigned long long ao_seed = 0;
    int threads = 0;
    long long r0 = 0, r1 = -1, at_n = -1, at_o = -1, at_h = -1, at_a = -1, at_x = -1, at_t = -1, at_b = -1;
    float thick_distance = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOOOOOOO|$(LL)fffOO(LLLL)OOOOffKiOOLLfLOOL", kwlist, &o_scene,
                                     &o_frame, &o_lt, &o_fn, &o_uv, &o_off, &o_hn, &o_ht, &r0, &r1, &front,
                                     &back, &green, &o_cage, &o_img, &at_n, &at_o, &at_h, &at_a, &o_hits,
                                     &o_cov, &o_hp, &o_dirs, &ao_distance, &ao_lift, &ao_seed, &threads, &o_proj, &o_attr, &at_x, &at_t,
                                     &thick_distance, &at_b, &o_ao_scene, &o_progress, &progress_rows))
        return NULL;
    PyObject *req[] = {o_img, o_hits, o_cov};
    if (!bk_required(req, (const char *const[]){"image", "hits", "covered"}, 3, "bake_trace"))
        return NULL;
    if (o_progress != Py_None && !PyCallable_Check(o_progress)) {
        PyErr_SetString(PyExc_TypeError, "bake_trace: progress must be callable or None");
        return NULL;
    }
    trace_args A = {0};
    A.progress = o_progress != Py_None ? o_progress : NULL;
    A.progress_rows = progress_rows > 1 ? progress_rows : 1;
    atomic_init(&A.rows_done, 0);
    if ((A.scene = bk_scene_from(o_scene)) == NULL)
        return NULL;
    A.ao_scene = A.scene;
    if (o_ao_scene != Py_None && (A.ao_scene = bk_scene_from(o_ao_scene)) == NULL)
        return NULL;
    bk_args a = {.n = 0};
    Py_ssize_t sf[2], sl[2], sh[2], st[2], so[2], si[3], sd[2];
    int failed = 0;
    const double *uv = NULL;
    A.frame = bk_array(&a, o_frame, BK_F32, 0, "frame", 2, BK_SHAPE(BK_ANY, 10), sf);
    A.low_tri = A.frame ? bk_array(&a, o_lt, BK_I64, 0, "low_triangles", 2, BK_SHAPE(BK_ANY, 3), sl) : NULL;
    A.face_normal = A.low_tri ? bk_array(&a, o_fn, BK_F32, 0, "face_normals", 2, BK_SHAPE(sl[0], 3), NULL)
                              : NULL;
    uv = A.face_normal ? bk_array(&a, o_uv, BK_F64, 0, "uv", 2, BK_SHAPE(sf[0], 2), NULL) : NULL;
    A.offsets = uv ? bk_array(&a, o_off, BK_F64, 0, "offsets", 2, BK_SHAPE(BK_ANY, 2), so) : NULL;
    A.high_normal = A.offsets ? bk_array(&a, o_hn, BK_F32, 0, "high_normals", 2, BK_SHAPE(BK_ANY, 3), sh)
                              : NULL;
    A.high_tri = A.high_normal ? bk_array(&a, o_ht, BK_I32, 0, "high_triangles", 2, BK_SHAPE(BK_ANY, 3), st)
                               : NULL;
    if (A.high_tri != NULL && o_cage != Py_None)
        A.cage = bk_array(&a, o_cage, BK_F32, 0, "cage", 2, BK_SHAPE(sf[0], 3), NULL);
    A.image = (A.high_tri && (o_cage == Py_None || A.cage))
                  ? bk_array(&a, o_img, BK_F32, 1, "image", 3, BK_SHAPE(BK_ANY, BK_ANY, BK_ANY), si)
                  : NULL;
    A.hits = A.image ? bk_array(&a, o_hits, BK_I32, 1, "hits", 2, BK_SHAPE(si[0], si[1]), NULL) : NULL;
    A.covered = A.hits ? bk_array(&a, o_cov, BK_BOOL, 1, "covered", 2, BK_SHAPE(si[0], si[1]), NULL) : NULL;
    failed = A.covered == NULL;
    if (!failed && o_proj != Py_None) {
        A.dirs = bk_array(&a, o_proj, BK_F32, 0, "directions", 2, BK_SHAPE(sf[0], 3), NULL);
        failed = A.dirs == NULL;
    }
    if (!failed && (at_a != -1 || at_t != -1 || at_b != -1)) {
        A.high_pos = bk_array(&a, o_hp, BK_F32, 0, "high_positions", 2, BK_SHAPE(sh[0], 3), NULL);
        A.ao_dirs = A.high_pos ? bk_array(&a, o_dirs, BK_F64, 0, "ao_dirs", 2, BK_SHAPE(BK_ANY, 3), sd) : NULL;
        failed = A.ao_dirs == NULL;
        if (!failed && (sd[0] < 1 || sd[0] > 1 << 20 || !(ao_distance > 0.0f))) {
            PyErr_SetString(PyExc_ValueError, "bake_trace: occlusion needs 1 to 2^20 rays and a distance > 0");
            failed = 1;
        }
        A.ao_rays = failed ? 0 : (int)sd[0];
        if (!failed && at_t != -1 && !(thick_distance > 0.0f)) {
            PyErr_SetString(PyExc_ValueError, "bake_trace: thickness needs a distance > 0");
            failed = 1;
        }
    }
    Py_ssize_t sa[2] = {0, 0};
    if (!failed && o_attr != Py_None) {
        A.attr = bk_array(&a, o_attr, BK_F32, 0, "attributes", 2, BK_SHAPE(sh[0], BK_ANY), sa);
        failed = A.attr == NULL;
        if (!failed && (sa[1] < 1 || sa[1] > ATTR_MAX || at_x < 0)) {
            PyErr_SetString(PyExc_ValueError, "bake_trace: 1 to 16 attributes, with their channel");
            failed = 1;
        }
    }
    if (!failed && r1 < 0)
        r1 = si[0];
    if (!failed && (r0 < 0 || r0 > r1 || r1 > si[0])) {
        PyErr_SetString(PyExc_ValueError, "bake_trace: rows out of range");
        failed = 1;
    }
    if (!failed && ((at_n != -1 && (at_n < 0 || at_n + 3 > si[2])) ||
                    (at_o != -1 && (at_o < 0 || at_o + 3 > si[2])) ||
                    (at_h != -1 && (at_h < 0 || at_h + 1 > si[2])) ||
                    (at_a != -1 && (at_a < 0 || at_a + 1 > si[2])) ||
                    (at_t != -1 && (at_t < 0 || at_t + 1 > si[2])) ||
                    (at_b != -1 && (at_b < 0 || at_b + 3 > si[2])) ||
                    (A.attr != NULL && at_x + sa[1] > si[2]))) {
        PyErr_SetString(PyExc_ValueError, "bake_trace: a channel is outside the image");
        failed = 1;
    }
    if (failed) {
        bk_release(&a);
        return NULL;
    }
    const int64_t nv = sf[0], m = sl[0], nh = sh[0], h = si[0], w = si[1];
    A.passes = so[0];
    A.width = w;
    A.row_begin = r0;
    A.row_end = r1;
    A.m = m;
    A.mh = st[0];
    A.front = front;
    A.back = back;
    A.green = green;
    A.channels = si[2];
    A.normal_at = at_n;
    A.object_at = at_o;
    A.height_at = at_h;
    A.ao_at = at_a;
    A.attr_k = A.attr != NULL ? sa[1] : 0;
    A.attr_at = at_x;
    A.thick_at = at_t;
    A.bent_at = at_b;
    A.thick_distance = thick_distance;
    A.more_k = (at_b != -1 ? 3 : 0) + A.attr_k;
    A.ao_distance = ao_distance;
    A.ao_lift = ao_lift;
    A.ao_seed = ao_seed;
    /* rows per task: a power of two (so 16 divides a band's start), fixed by the image and
     * the passes alone, never by the threads */
    A.band_rows = TRACE_BAND;
    while (A.band_rows > 1 && A.band_rows * w * A.passes * (int64_t)(sizeof(int32_t) + 3 * sizeof(float)) > TRACE_SCRATCH)
        A.band_rows /= 2;
    const int64_t n_tasks = (r1 - r0 + A.band_rows - 1) / A.band_rows;
    const int workers = n_tasks < 1 ? 1 : threads > 0 ? (threads < n_tasks ? threads : (int)n_tasks)
                                                      : bk_workers(n_tasks);
    int64_t rc = 0, samples = 0, missed = 0, overlapping = 0, traced = 0;
    double ox_lo = 1.0, ox_hi = 0.0, oy_lo = 1.0, oy_hi = 0.0;
    for (int64_t s = 0; s < A.passes; s++) {
        ox_lo = fmin(ox_lo, A.offsets[2 * s]);
        ox_hi = fmax(ox_hi, A.offsets[2 * s]);
        oy_lo = fmin(oy_lo, A.offsets[2 * s + 1]);
        oy_hi = fmax(oy_hi, A.offsets[2 * s + 1]);
    }
    A.thread = PyEval_SaveThread();
    raster_tri *T = malloc((size_t)(m > 0 ? m : 1) * sizeof(raster_tri));
    A.counts = calloc((size_t)(n_tasks > 0 ? n_tasks : 1) * 4, sizeof(int64_t));
    A.scratch = calloc((size_t)workers, sizeof(trace_scratch));
    if (T == NULL || A.counts == NULL || A.scratch == NULL)
        rc = BK_NO_MEMORY;
    const size_t band = (size_t)A.band_rows * (size_t)w, passes = (size_t)(A.passes > 0 ? A.passes : 1);
    for (int k = 0; rc == 0 && k < workers; k++) {
        trace_scratch *W = &A.scratch[k];
        W->triangle = malloc(passes * band * sizeof(int32_t));
        W->bary = malloc(passes * band * 3 * sizeof(float));
        W->interior = malloc(band * sizeof(int32_t));
        W->sums = malloc(band * sizeof(texel_sum));
        W->more = A.more_k > 0 ? malloc(band * (size_t)A.more_k * sizeof(double)) : NULL;
        if (W->triangle == NULL || W->bary == NULL || W->interior == NULL || W->sums == NULL ||
            (A.more_k > 0 && W->more == NULL))
            rc = BK_NO_MEMORY;
    }
    if (rc == 0)
        rc = raster_prepare(uv, A.low_tri, nv, m, h, w, 1, ox_lo, ox_hi, oy_lo, oy_hi, T);
    for (int64_t i = 0; rc == 0 && i < 3 * A.mh; i++)
        if (A.high_tri[i] < 0 || A.high_tri[i] >= nh)
            rc = BK_OUT_OF_RANGE;
    A.raster = T;
    int64_t *edges = rc == 0 ? malloc((size_t)(n_tasks + 1) * sizeof(int64_t)) : NULL;
    if (rc == 0 && edges == NULL)
        rc = BK_NO_MEMORY;
    for (int64_t t = 0; rc == 0 && t <= n_tasks; t++)
        edges[t] = t < n_tasks ? r0 + t * A.band_rows : r1;
    if (rc == 0)
        rc = raster_bin(T, m, edges, n_tasks, &A.bins);
    free(edges);
    if (rc == 0 && n_tasks > 0)
        bk_parallel_for(n_tasks, workers, trace_task, &A);
    raster_bins_free(&A.bins);
    for (int64_t t = 0; rc == 0 && t < n_tasks; t++) {
        samples += A.counts[4 * t];
        missed += A.counts[4 * t + 1];
        overlapping += A.counts[4 * t + 2];
        traced += A.counts[4 * t + 3];
    }
    for (int k = 0; A.scratch != NULL && k < workers; k++) {
        free(A.scratch[k].triangle);
        free(A.scratch[k].bary);
        free(A.scratch[k].interior);
        free(A.scratch[k].sums);
        free(A.scratch[k].more);
    }
    free(A.scratch);
    free(A.counts);
    free(T);
    PyEval_RestoreThread(A.thread);
    if (A.interrupted) {
        bk_release(&a);
        return NULL;
    }
    if (bk_status(&a, rc, PyExc_IndexError, "bake_trace: index out of range") != 0)
        return NULL;
    return Py_BuildValue("LLLL", (long long)samples, (long long)missed, (long long)overlapping,
                         (long long)traced);
}

PyMethodDef bk_bake_methods[] = {
    {"bake_trace", (PyCFunction)(void (*)(void))py_bake_trace, METH_VARARGS | METH_KEYWORDS,
     "bake_trace(scene, frame, low_triangles, face_normals, uv, offsets, high_normals, high_triangles, "
     "*, rows, front, back, green, cage=None, image, channels, hits, covered, high_positions=None, "
     "ao_dirs=None, ao_distance=0, ao_lift=0, ao_seed=0, threads=0, directions=None, attributes=None, attributes_at=-1, thickness_at=-1, "
     "thickness_distance=0, bent_at=-1, ao_scene=None, progress=None, progress_rows=1) "
     "-> (samples, missed, overlapping, rays)"},
    {NULL, NULL, 0, NULL}};
