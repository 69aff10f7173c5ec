/* bumpkit's one UV rasteriser (texels.c): for each texel of an image, the triangle a
 * sub-texel sample lies in and its barycentric weights, and how many triangles contain
 * it strictly. The bake samples with it (bake.c, bake/texels.py), the atlas checks count
 * coverage with it (mesh/uvraster.py). Edge functions in double, in the order the numpy
 * reference used. */
#ifndef BUMPKIT_TEXELS_H
#define BUMPKIT_TEXELS_H

#include <stdint.h>

/* A sample lies in a triangle when every barycentric weight exceeds -RASTER_EDGE_EPS;
 * the bake counts it strictly inside (for the overlap count) when every weight exceeds
 * RASTER_INTERIOR_EPS. The module exports both (bake/texels.py reads them there). */
#define BK_RASTER_EDGE_EPS 1e-9
#define BK_RASTER_INTERIOR_EPS 1e-6

typedef struct {
    double kb[3], kc[3];
    int64_t c0, c1, r0, r1;
} raster_tri;

/* Each triangle's barycentric weights as affine functions of the sample point, and the
 * texels whose sample may lie inside for any sub-texel offset in [ox_lo, ox_hi] x
 * [oy_lo, oy_hi]. Texel-space corners: x = u w and y = (1 - v) h where flip (image rows,
 * row 0 at v = 1), y = v h otherwise. Returns 0, or BK_OUT_OF_RANGE for an index outside
 * the n UVs. */
int64_t raster_prepare(const double *uv, const int64_t *tris, int64_t n, int64_t m, int64_t h, int64_t w,
                       int flip, double ox_lo, double ox_hi, double oy_lo, double oy_hi, raster_tri *T);

/* The triangles of each band of rows: band b is rows [edges[b], edges[b + 1]), n bands
 * (edges ascending, n + 1 of them); its triangles, those whose texel box reaches into it,
 * are ids[start[b] .. start[b + 1]) in ascending order. Rasterising a band then tests its
 * own triangles only: the cost is the triangles' boxes (each box row once per pass), not
 * triangles x bands. */
typedef struct {
    int64_t n;
    int64_t *start; /* (n + 1,) */
    int32_t *ids;   /* (start[n],) */
} raster_bins;

/* Fills B (raster_bins_free releases it); returns 0 or BK_NO_MEMORY. */
int64_t raster_bin(const raster_tri *T, int64_t m, const int64_t *edges, int64_t n, raster_bins *B);
void raster_bins_free(raster_bins *B);

/* Rows [row0, row1) of one sample pass (offset ox, oy), into arrays indexed
 * (row - row0) * w + col, testing the n_ids triangles ids (ascending; NULL: 0 .. n_ids - 1).
 * Where triangle is not NULL: the lowest-numbered triangle each texel's sample lies in
 * (-1: none), its weights into bary (3 per texel), and the return value counts the texels
 * covered. Where count is not NULL: each triangle whose weights all exceed count_eps
 * (>= -RASTER_EDGE_EPS) there adds 1 (count is not cleared first). */
int64_t raster_rows(const raster_tri *T, const int32_t *ids, int64_t n_ids, int64_t row0, int64_t row1, int64_t w,
                    double ox, double oy, int32_t *triangle, float *bary, int32_t *count, double count_eps);

#endif
