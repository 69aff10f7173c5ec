/* Driver for the native MikkTSpace reference (mmikk/MikkTSpace mikktspace.c), for
 * tools/bench_tangents.py only: compiled there together with a fetched copy of
 * mikktspace.c, never part of the package.
 *
 * mikk_ref_corners(P, N, UV, tri, m, out): genTangSpaceDefault on the unindexed
 * corner list of an indexed triangle mesh (P, N (n, 3), UV (n, 2) float32, tri (m, 3)
 * int32), out (m, 3, 4) float32 = the tangent and sign m_setTSpaceBasic reports for
 * each corner. Returns genTangSpaceDefault's result (1 on success). */
#include "mikktspace.h"

typedef struct {
    const float *P, *N, *UV;
    const int *tri;
    int m;
    float *out;
} mesh;

static int n_faces(const SMikkTSpaceContext *c) { return ((const mesh *)c->m_pUserData)->m; }
static int n_verts(const SMikkTSpaceContext *c, const int f) { (void)c; (void)f; return 3; }

static void get_pos(const SMikkTSpaceContext *c, float o[], const int f, const int k)
{
    const mesh *M = (const mesh *)c->m_pUserData;
    const float *p = M->P + 3 * M->tri[3 * f + k];
    o[0] = p[0]; o[1] = p[1]; o[2] = p[2];
}

static void get_nrm(const SMikkTSpaceContext *c, float o[], const int f, const int k)
{
    const mesh *M = (const mesh *)c->m_pUserData;
    const float *p = M->N + 3 * M->tri[3 * f + k];
    o[0] = p[0]; o[1] = p[1]; o[2] = p[2];
}

static void get_uv(const SMikkTSpaceContext *c, float o[], const int f, const int k)
{
    const mesh *M = (const mesh *)c->m_pUserData;
    const float *p = M->UV + 2 * M->tri[3 * f + k];
    o[0] = p[0]; o[1] = p[1];
}

static void set_basic(const SMikkTSpaceContext *c, const float t[], const float sign, const int f,
                      const int k)
{
    const mesh *M = (const mesh *)c->m_pUserData;
    float *o = M->out + 4 * (3 * f + k);
    o[0] = t[0]; o[1] = t[1]; o[2] = t[2]; o[3] = sign;
}

int mikk_ref_corners(const float *P, const float *N, const float *UV, const int *tri, int m,
                     float *out)
{
    mesh M = {P, N, UV, tri, m, out};
    SMikkTSpaceInterface I = {0};
    I.m_getNumFaces = n_faces;
    I.m_getNumVerticesOfFace = n_verts;
    I.m_getPosition = get_pos;
    I.m_getNormal = get_nrm;
    I.m_getTexCoord = get_uv;
    I.m_setTSpaceBasic = set_basic;
    SMikkTSpaceContext C = {&I, &M};
    return genTangSpaceDefault(&C);
}
