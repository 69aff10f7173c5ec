/* The bake's UV rasteriser (texels.c; bake/texels.py): for each texel of an image, the
 * low-poly triangle a sub-texel sample lies in and its barycentric weights. Edge
 * functions in double, in the order the numpy reference used. */
#ifndef BUMPKIT_TEXELS_H
#define BUMPKIT_TEXELS_H

#include <stdint.h>

typedef struct {
    double kb[3], kc[3];
    int64_t c0, c1, r0, r1;
} raster_tri;

/* Each triangle's barycentric weights as affine functions of the sample point, and the
 * texels whose sample may lie inside for any sub-texel offset in [ox_lo, ox_hi] x
 * [oy_lo, oy_hi]. Returns 0, or BK_OUT_OF_RANGE for an index outside the n UVs. */
int64_t raster_prepare(const double *uv, const int64_t *tris, int64_t n, int64_t m, int64_t h, int64_t w,
                       double ox_lo, double ox_hi, double oy_lo, double oy_hi, raster_tri *T);

/* Rows [row0, row1) of one sample pass (offset ox, oy): the triangle each texel's sample
 * lies in (-1: none) and its weights, into arrays indexed (row - row0) * w + col, and the
 * count of triangles strictly containing it (up to 2, when interior is not NULL).
 * Returns the texels covered. */
int64_t raster_rows(const raster_tri *T, int64_t m, int64_t row0, int64_t row1, int64_t w, double ox,
                    double oy, int32_t *triangle, float *bary, uint8_t *interior);

#endif
