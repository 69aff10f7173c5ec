/* Stage 2 kernel: per-triangle tangent directions, orientation and health flags
 * (see triangles.py). All arithmetic is float, in the reference's order. */
#include "bk.h"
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
static void triangle_info(const float *P, const float *UV, const int64_t *tw, int64_t m,
                          bool *degenerate, bool *with_any, bool *orient, float *vOs, float *vOt)
{
    triangle_args A = {.P = P, .UV = UV, .tw = tw, .m = m, .degenerate = degenerate,
                       .with_any = with_any, .orient = orient, .vOs = vOs, .vOt = vOt};
    bk_parallel_for(TRIANGLE_TASKS, m >= PARALLEL_MIN ? bk_workers(TRIANGLE_TASKS) : 1,
                    triangle_task, &A);
}

static PyObject *py_triangle_info(PyObject *self, PyObject *args)
{
    PyObject *o_P, *o_UV, *o_tw, *o_degen, *o_any, *o_orient, *o_os, *o_ot;
    Py_ssize_t n, m;
    if (!PyArg_ParseTuple(args, "OOOOOOOOnn", &o_P, &o_UV, &o_tw, &o_degen, &o_any, &o_orient,
                          &o_os, &o_ot, &n, &m))
        return NULL;
    bk_args a = {.n = 0};
    const float *P = bk_in(&a, o_P, BK_F32, 3 * n, "P");
    const float *UV = P ? bk_in(&a, o_UV, BK_F32, 2 * n, "UV") : NULL;
    const int64_t *tw = UV ? bk_in(&a, o_tw, BK_I64, 3 * m, "tw") : NULL;
    bool *degenerate = tw ? bk_out(&a, o_degen, BK_BOOL, m, "degenerate") : NULL;
    bool *with_any = degenerate ? bk_out(&a, o_any, BK_BOOL, m, "with_any") : NULL;
    bool *orient = with_any ? bk_out(&a, o_orient, BK_BOOL, m, "orient") : NULL;
    float *vOs = orient ? bk_out(&a, o_os, BK_F32, 3 * m, "vOs") : NULL;
    float *vOt = vOs ? bk_out(&a, o_ot, BK_F32, 3 * m, "vOt") : NULL;
    if (vOt == NULL) {
        bk_release(&a);
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS
    triangle_info(P, UV, tw, m, degenerate, with_any, orient, vOs, vOt);
    Py_END_ALLOW_THREADS
    bk_release(&a);
    Py_RETURN_NONE;
}

PyMethodDef bk_triangles_methods[] = {
    {"triangle_info", py_triangle_info, METH_VARARGS,
     "triangle_info(P, UV, tw, degenerate, with_any, orient, vOs, vOt, n, m)"},
    {NULL, NULL, 0, NULL}};
