"""Raw per-corner tangents -> valid glTF tangents (unit, perpendicular to N, w = +-1).

Every corner's tangent is made perpendicular to its unit normal and normalised in
float64 (a no-op to float32 rounding for the valid ones). A corner marked invalid
(the method produced no frame, a zero vector or a default) is rebuilt, first
option that works:

1. the finished frame (tangent and w) of the first valid corner with the same
   welded vertex: same position, normal and UV, so the frame fits it exactly;
2. the method's own tangent made perpendicular to N, if it has a usable length;
3. w * (B x N) from the method's own bitangent;
4. (1, 0, 0) made perpendicular to N (MikkTSpace's default direction), or, when
   that is nearly parallel to N, the world axis least aligned with N.

A zero normal constrains nothing: the tangent is then any unit vector.
"""

from __future__ import annotations

import numpy as np

from ... import _native


def _raw(a):
    """float64 stays float64, anything else is computed from float32."""
    a = np.asarray(a)
    if a.dtype != np.float64:
        a = a.astype(np.float32, copy=False)
    return np.ascontiguousarray(a)


def finish_frames(N, tri, tangent, bitangent, positive, reached, twins, check):
    """Valid tangents per corner.

    Parameters
    ----------
    N : (n, 3) float32 normals; tri : (m, 3) int64
    tangent, bitangent : (m, 3, 3) float32 or float64 raw vectors (bitangent may be
        an empty array: option 3 is skipped)
    positive : (m, 3) bool, the raw w > 0
    reached : (m, 3) bool, False where the method produced no frame: those corners are
        invalid, and options 2 and 3 are skipped for them
    twins : (m, 3) int64 welded-vertex ids (< n), or an empty array (option 1 skipped)
    check : bool, also mark invalid corners whose raw tangent is not unit (+-1e-3) or
        not perpendicular to N (|cos| > 1e-2)

    Returns
    -------
    out : (m, 3, 4) float32
    bad : (m, 3) bool, the corners that were rebuilt
    """
    N = np.ascontiguousarray(N, dtype=np.float32)
    tri = np.ascontiguousarray(tri, dtype=np.int64)
    m = tri.shape[0]
    tangent = _raw(tangent)
    bitangent = _raw(bitangent)
    twins = np.ascontiguousarray(twins, dtype=np.int64)
    positive = np.ascontiguousarray(positive, dtype=np.bool_)
    reached = np.ascontiguousarray(reached, dtype=np.bool_)
    use_twins = twins.shape[0] == m
    use_b = bitangent.shape[0] == m
    out = np.empty((m, 3, 4), np.float32)
    bad = np.empty((m, 3), np.bool_)
    _native.finish_frames(N, tri, tangent, positive, reached, out=out, bad=bad,
                          bitangent=bitangent if use_b else None,
                          twins=twins if use_twins else None, check=bool(check))
    return out, bad


def axis_frames(N):
    """A valid tangent (w = +1) for each normal, e.g. for vertices no triangle uses."""
    N = np.ascontiguousarray(N, dtype=np.float32)
    out = np.empty((N.shape[0], 4), np.float32)
    _native.axis_frames(N, out)
    return out
