/* The six stages of the MikkTSpace port, run in order by mikktspace.c's one entry
 * point (bumpkit._native.mikktspace). Each stage is one file here, named after the
 * reference function it ports; arrays are C-contiguous, row-major, triangle f's
 * corner k at 3 f + k. Every stage returns 0, BK_NO_MEMORY, or (the weld)
 * BK_OUT_OF_RANGE for a triangle index >= n. */
#ifndef BUMPKIT_MIKKTSPACE_H
#define BUMPKIT_MIKKTSPACE_H

#include "bk.h"

/* The reference names corner k of triangle f by the int f << 2 | k: the port takes
 * what it takes, and keeps corner and vertex ids below 2^32 where it packs them. */
#define MIKK_MAX_TRIANGLES ((int64_t)1 << 29)
#define MIKK_MAX_VERTICES ((int64_t)1 << 31)

/* count items of size bytes (at least one), zeroed or not, or NULL. Big buffers
 * ask for transparent huge pages (bk_hint_huge): the stages' intermediates are
 * tens of MB each on a million triangles, and first touching them in 4 KiB pages
 * cost as much as the stages' own loops. Free with free(). */
static inline void *mikk_alloc(int64_t count, size_t size, bool zero)
{
    size_t n = count > 0 ? (size_t)count : 1;
    void *p = zero ? calloc(n, size) : malloc(n * size);
    bk_hint_huge(p, n * size);
    return p;
}

/* Memory a stage may use as scratch: the tangent and bitangent outputs, written
 * only by the tspace stage, are free before it (36 bytes a triangle each). A
 * stage takes its big temporaries from them first (mikk_take) and mallocs the
 * rest: memory that is there anyway costs no new pages to clear. */
typedef struct {
    char *base[2], *at[2], *end[2];
} mikk_scratch;

static inline mikk_scratch mikk_scratch_of(void *a, size_t a_bytes, void *b, size_t b_bytes)
{
    mikk_scratch s = {{(char *)a, (char *)b}, {(char *)a, (char *)b},
                      {(char *)a + a_bytes, (char *)b + b_bytes}};
    return s;
}

/* count items of size bytes from s (64-byte aligned), or else from mikk_alloc;
 * free either with mikk_free. Each stage gets its own copy of the driver's s, so
 * what one stage took is the next one's again. */
static inline void *mikk_take(mikk_scratch *s, int64_t count, size_t size)
{
    size_t bytes = (count > 0 ? (size_t)count : 1) * size;
    for (int k = 0; k < 2; k++) {
        uintptr_t a = ((uintptr_t)s->at[k] + 63) & ~(uintptr_t)63;
        if (s->at[k] != NULL && a <= (uintptr_t)s->end[k] &&
            bytes <= (uintptr_t)s->end[k] - a) {
            s->at[k] = (char *)(a + bytes);
            return (void *)a;
        }
    }
    return mikk_alloc(count, size, false);
}

static inline void mikk_free(const mikk_scratch *s, void *p)
{
    for (int k = 0; k < 2; k++)
        if ((char *)p >= s->base[k] && (char *)p < s->end[k])
            return;
    free(p);
}

/* 1. welding.c (GenerateSharedVerticesIndexList): wid[c] = the corner that names
 * corner c's class of equal (position, normal, uv), tw[c] = its vertex flat[wid[c]];
 * flat[c] = vertex of corner c. */
int mikk_weld(const float *P, const float *N, const float *UV, const int64_t *flat, int64_t *wid,
              int64_t *tw, int64_t nv, int64_t nc, mikk_scratch scratch);

/* 2. triangles.c (InitTriInfo): per-triangle flags and seed directions. The outputs
 * arrive initialised: degenerate and orient false, with_any true, vOs and vOt zero. */
void mikk_triangle_info(const float *P, const float *UV, const int64_t *tw, int64_t m,
                        bool *degenerate, bool *with_any, bool *orient, float *vOs, float *vOt);

/* 3. neighbors.c (BuildNeighborsFast): nb (3 m, arrives -1) = triangle across each
 * edge slot; good = the g > 0 non-degenerate triangles, ascending; ids < n_ids. */
int mikk_build_neighbors(const int64_t *tw, const int64_t *wc, const int64_t *good, int64_t g,
                         int64_t n_ids, int64_t *nb, mikk_scratch scratch);

/* 4. groups.c (Build4RuleGroups): grouped (3 m) arrives false; group_vertex,
 * group_orient, members (corners 3 f + k) hold 3 g entries and group_start 3 g + 1. */
int mikk_build_groups(const int64_t *tw, const int64_t *nb, const int64_t *good, int64_t g,
                      const bool *with_any, bool *orient, bool *grouped,
                      int64_t *group_vertex, bool *group_orient, int64_t *group_start,
                      int64_t *members, int64_t *n_groups, int64_t *n_members);

/* 5. tspace.c (GenerateTSpaces): the frame of every grouped corner, the default frame
 * elsewhere. orient and reached arrive false. */
typedef struct {
    const float *P, *N, *vOs, *vOt;
    const int64_t *tw, *group_vertex, *group_start, *members;
    const bool *with_any, *group_orient;
    float *tangent, *bitangent;
    bool *orient, *reached;
} tspace_args;
int mikk_eval_tspaces(const tspace_args *A, int64_t m, int64_t n_groups);

/* 6. degenerate.c (DegenEpilogue): corners of degenerate triangles copy a twin's frame. */
int mikk_copy_degenerate(const int64_t *tw, const int64_t *good, int64_t n_good,
                         const int64_t *degen, int64_t n_degen, int64_t n_ids, float *tangent,
                         float *bitangent, bool *orient, bool *reached);

#endif
