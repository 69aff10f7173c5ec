/* Stage 6: frames for degenerate triangles (reference ``DegenEpilogue``).
 *
 * A triangle with two bitwise-equal corner positions took part in nothing so far.
 * Each of its corners copies the frame (tangent, bitangent, orientation) of the first
 * corner, in triangle then corner order over the non-degenerate triangles, that has
 * the same welded id. A corner with no such twin keeps the default frame
 * (T = (1, 0, 0), w = -1); bumpkit repairs those afterwards (:mod:`bumpkit.mesh.tangents.compute`).
 * Quads are not involved: bumpkit feeds triangles only.
 */
#include "mikktspace.h"

/* Each corner of a degenerate triangle copies the frame of the first corner, in
 * triangle then corner order over the good triangles, with the same welded id. */
int mikk_copy_degenerate(const int64_t *tw, const int64_t *good, int64_t n_good,
                           const int64_t *degen, int64_t n_degen, int64_t n_ids,
                           float *tangent, float *bitangent, bool *orient, bool *reached)
{
    int64_t *first = (int64_t *)mikk_alloc(n_ids, sizeof(int64_t), false);
    if (first == NULL)
        return -1;
    for (int64_t v = 0; v < n_ids; v++)
        first[v] = -1;
    for (int64_t r = 0; r < n_good; r++) {
        int64_t f = good[r];
        for (int k = 0; k < 3; k++) {
            int64_t v = tw[3 * f + k];
            if (first[v] < 0)
                first[v] = 3 * f + k;
        }
    }
    for (int64_t r = 0; r < n_degen; r++) {
        int64_t f = degen[r];
        for (int k = 0; k < 3; k++) {
            int64_t j = first[tw[3 * f + k]];
            if (j < 0)
                continue;
            for (int d = 0; d < 3; d++) {
                tangent[3 * (3 * f + k) + d] = tangent[3 * j + d];
                bitangent[3 * (3 * f + k) + d] = bitangent[3 * j + d];
            }
            orient[3 * f + k] = orient[j];
            reached[3 * f + k] = reached[j];
        }
    }
    free(first);
    return 0;
}
