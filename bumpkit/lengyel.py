"""The course's per-vertex tangent formula (often called Lengyel's method).

For each triangle with edges E1 = P1 - P0, E2 = P2 - P0 and texture deltas
(dU1, dV1) = uv1 - uv0, (dU2, dV2) = uv2 - uv0::

    [T]        1          [ dV2  -dV1] [E1]
    [B] = ------------- * [-dU2   dU1] [E2]
          dU1 dV2 - dU2 dV1

T and B (un-normalised, so larger UV-space triangles weigh less and larger
object-space triangles more, as the formula gives) are summed per vertex; the
vertex tangent is T Gram-Schmidt-orthogonalised against the unit normal N,
T <- normalize(T - (T.N) N), with handedness w = sign((N x T) . B).

Two deliberate additions the course leaves implicit, both needed for correct output:
- A vertex's sums are kept separately for triangles of positive and negative UV
  orientation (sign of the determinant), so vertices split where triangles
  disagree on handedness (mirror seams) instead of averaging T across the seam.
- Triangles whose determinant is zero (no UV area, |det| <= FLT_MIN) are ignored:
  their inverse does not exist. Their corners take the vertex's sums of the
  orientation with more weight.
All arithmetic is float64.
"""

from __future__ import annotations

import numba
import numpy as np

_TINY = float(np.finfo(np.float32).tiny)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _unit_normal(N, v):
    """Normal ``N[v]`` normalised in float64; a zero normal stays zero."""
    nx = np.float64(N[v, 0])
    ny = np.float64(N[v, 1])
    nz = np.float64(N[v, 2])
    nl = np.sqrt(nx * nx + ny * ny + nz * nz)
    if nl > 0:
        nx /= nl
        ny /= nl
        nz /= nl
    return nx, ny, nz


@numba.njit(cache=True, nogil=True, error_model="numpy")
def lengyel_corner_frames(P, N, UV, tri):
    """Per-corner tangent (m, 3, 3) float64, w (m, 3) float64, valid (m, 3) bool.

    Corners marked invalid got no usable sum (every adjacent triangle has zero UV
    area, or the summed T is parallel to N); the caller repairs them.
    """
    n = P.shape[0]
    m = tri.shape[0]
    accT = np.zeros((n, 2, 3))
    accB = np.zeros((n, 2, 3))
    side = np.full(m, -1, np.int64)
    for t in range(m):
        a = tri[t, 0]
        b = tri[t, 1]
        c = tri[t, 2]
        du1 = np.float64(UV[b, 0]) - UV[a, 0]
        dv1 = np.float64(UV[b, 1]) - UV[a, 1]
        du2 = np.float64(UV[c, 0]) - UV[a, 0]
        dv2 = np.float64(UV[c, 1]) - UV[a, 1]
        det = du1 * dv2 - du2 * dv1
        if not abs(det) > _TINY:
            continue
        r = 1.0 / det
        h = 0 if det > 0 else 1
        side[t] = h
        for d in range(3):
            e1 = np.float64(P[b, d]) - P[a, d]
            e2 = np.float64(P[c, d]) - P[a, d]
            td = r * (dv2 * e1 - dv1 * e2)
            bd = r * (-du2 * e1 + du1 * e2)
            for k in range(3):
                v = tri[t, k]
                accT[v, h, d] += td
                accB[v, h, d] += bd
    tangent = np.zeros((m, 3, 3))
    w = np.ones((m, 3))
    valid = np.zeros((m, 3), np.bool_)
    for t in range(m):
        for k in range(3):
            v = tri[t, k]
            h = side[t]
            if h < 0:
                w0 = accT[v, 0, 0] ** 2 + accT[v, 0, 1] ** 2 + accT[v, 0, 2] ** 2
                w1 = accT[v, 1, 0] ** 2 + accT[v, 1, 1] ** 2 + accT[v, 1, 2] ** 2
                h = 0 if w0 >= w1 else 1
            nx, ny, nz = _unit_normal(N, v)
            tx = accT[v, h, 0]
            ty = accT[v, h, 1]
            tz = accT[v, h, 2]
            d = tx * nx + ty * ny + tz * nz
            tx -= d * nx
            ty -= d * ny
            tz -= d * nz
            tl = np.sqrt(tx * tx + ty * ty + tz * tz)
            if not tl > 1e-12 * (1.0 + abs(d)):
                w[t, k] = 1.0 if h == 0 else -1.0
                continue
            tx /= tl
            ty /= tl
            tz /= tl
            tangent[t, k, 0] = tx
            tangent[t, k, 1] = ty
            tangent[t, k, 2] = tz
            # w = sign((N x T) . B)
            cx = ny * tz - nz * ty
            cy = nz * tx - nx * tz
            cz = nx * ty - ny * tx
            s = cx * accB[v, h, 0] + cy * accB[v, h, 1] + cz * accB[v, h, 2]
            if s > 0:
                w[t, k] = 1.0
            elif s < 0:
                w[t, k] = -1.0
            else:
                w[t, k] = 1.0 if h == 0 else -1.0
            valid[t, k] = True
    return tangent, w, valid
