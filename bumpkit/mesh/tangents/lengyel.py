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
All arithmetic is float64 (C, in ``bumpkit/csrc/lengyel.c``).
"""

from __future__ import annotations

import numpy as np

from ... import _native


def _floats(a):
    """float32 stays float32, anything else becomes float64 (the kernel computes in float64)."""
    a = np.asarray(a)
    if a.dtype != np.float32:
        a = a.astype(np.float64, copy=False)
    return np.ascontiguousarray(a)


def lengyel_corner_frames(P, N, UV, tri):
    """Per-corner tangent (m, 3, 3) float64, w (m, 3) float64, valid (m, 3) bool.

    P, N : (n, 3) and UV : (n, 2), float32 or float64 (N and UV may have more rows);
    tri : (m, 3) vertex indices in [0, n) (ValueError otherwise).

    Corners marked invalid got no usable sum (every adjacent triangle has zero UV
    area, or the summed T is parallel to N); the caller repairs them. Their tangent
    is zero and w is the sign of the orientation whose sums they took.
    """
    tri = np.ascontiguousarray(tri, dtype=np.int64)
    m = len(tri)  # the C checks every shape
    tangent = np.empty((m, 3, 3))
    w = np.empty((m, 3))
    valid = np.empty((m, 3), np.bool_)
    _native.lengyel_corner_frames(_floats(P), _floats(N), _floats(UV), tri, tangent=tangent, w=w,
                                  valid=valid)
    return tangent, w, valid
