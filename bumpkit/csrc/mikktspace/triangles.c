/* Stage 2: per-triangle tangent directions, orientation and health flags.
 *
 * For each triangle (reference ``InitTriInfo``), with d1 = p1 - p0, d2 = p2 - p0 and
 * texture deltas (s1, t1) = uv1 - uv0, (s2, t2) = uv2 - uv0:
 *
 *     A   = s1 t2 - t1 s2                  (twice the signed UV area)
 *     vOs = t2 d1 - t1 d2                  (the seed formula's T times A)
 *     vOt = -s2 d1 + s1 d2                 (the seed formula's B times A)
 *
 * each normalised and multiplied by sign(A), so both point along +u / +v whatever the
 * orientation. The orientation flag is (A > 0). A triangle is "group with any" (it
 * takes its orientation from the first group that reaches it and adds nothing to the
 * sums) unless |A| > FLT_MIN and both |vOs| / |A| and |vOt| / |A| exceed FLT_MIN.
 * A triangle with two bitwise-equal corner positions is *degenerate*: it is left out
 * of every stage until the epilogue (see degenerate.c).
 *
 * All arithmetic is float, in the reference's order.
 */
#include "mikktspace.h"
#include <float.h>
#include <math.h>

/* below this many triangles the loop runs on one thread (same result) */
#define PARALLEL_MIN 65536
/* triangles are independent: any split gives the same result; a fixed one */
#define TRIANGLE_TASKS 64

static inline bool same_position(const float *P, int64_t a, int64_t b)
{
    return P[3 * a] == P[3 * b] && P[3 * a + 1] == P[3 * b + 1] && P[3 * a + 2] == P[3 * b + 2];
}

typedef struct {
    const float *P, *UV;
    const int64_t *tw;
    int64_t m;
    bool *degenerate, *with_any, *orient;
    float *vOs, *vOt;
} triangle_args;

/* Triangles [m t / T, m (t + 1) / T). The outputs arrive initialised: degenerate,
 * orient false, with_any true, vOs and vOt zero. */
static int triangle_task(void *ctx, int64_t t, int worker)
{
    (void)worker;
    const triangle_args *A = (const triangle_args *)ctx;
    const float *P = A->P, *UV = A->UV;
    const int64_t *tw = A->tw;
    const int64_t m = A->m;
    bool *degenerate = A->degenerate, *with_any = A->with_any, *orient = A->orient;
    float *vOs = A->vOs, *vOt = A->vOt;
    for (int64_t f = m * t / TRIANGLE_TASKS; f < m * (t + 1) / TRIANGLE_TASKS; f++) {
        int64_t a = tw[3 * f], b = tw[3 * f + 1], c = tw[3 * f + 2];
        if (same_position(P, a, b) || same_position(P, a, c) || same_position(P, b, c)) {
            degenerate[f] = true;
            continue;
        }
        float t21x = UV[2 * b] - UV[2 * a];
        float t21y = UV[2 * b + 1] - UV[2 * a + 1];
        float t31x = UV[2 * c] - UV[2 * a];
        float t31y = UV[2 * c + 1] - UV[2 * a + 1];
        float d1x = P[3 * b] - P[3 * a];
        float d1y = P[3 * b + 1] - P[3 * a + 1];
        float d1z = P[3 * b + 2] - P[3 * a + 2];
        float d2x = P[3 * c] - P[3 * a];
        float d2y = P[3 * c + 1] - P[3 * a + 1];
        float d2z = P[3 * c + 2] - P[3 * a + 2];
        float area = t21x * t31y - t21y * t31x;
        float osx = t31y * d1x - t21y * d2x;
        float osy = t31y * d1y - t21y * d2y;
        float osz = t31y * d1z - t21y * d2z;
        float otx = -t31x * d1x + t21x * d2x;
        float oty = -t31x * d1y + t21x * d2y;
        float otz = -t31x * d1z + t21x * d2z;
        bool o = area > 0.0f;
        orient[f] = o;
        float abs_area = fabsf(area);
        if (abs_area > FLT_MIN) {
            float len_os = sqrtf(osx * osx + osy * osy + osz * osz);
            float len_ot = sqrtf(otx * otx + oty * oty + otz * otz);
            float sign = o ? 1.0f : -1.0f;
            if (len_os > FLT_MIN) {
                float s = sign / len_os;
                vOs[3 * f] = s * osx;
                vOs[3 * f + 1] = s * osy;
                vOs[3 * f + 2] = s * osz;
            }
            if (len_ot > FLT_MIN) {
                float s = sign / len_ot;
                vOt[3 * f] = s * otx;
                vOt[3 * f + 1] = s * oty;
                vOt[3 * f + 2] = s * otz;
            }
            if (len_os / abs_area > FLT_MIN && len_ot / abs_area > FLT_MIN)
                with_any[f] = false;
        }
    }
    return 0;
}

/* Triangles are independent: large meshes split across threads. */
void mikk_triangle_info(const float *P, const float *UV, const int64_t *tw, int64_t m,
                          bool *degenerate, bool *with_any, bool *orient, float *vOs, float *vOt)
{
    triangle_args A = {.P = P, .UV = UV, .tw = tw, .m = m, .degenerate = degenerate,
                       .with_any = with_any, .orient = orient, .vOs = vOs, .vOt = vOt};
    bk_parallel_for(TRIANGLE_TASKS, m >= PARALLEL_MIN ? bk_workers(TRIANGLE_TASKS) : 1,
                    triangle_task, &A);
}
