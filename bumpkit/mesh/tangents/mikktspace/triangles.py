"""Stage 2: per-triangle tangent directions, orientation and health flags.

For each triangle (reference ``InitTriInfo``), with d1 = p1 - p0, d2 = p2 - p0 and
texture deltas (s1, t1) = uv1 - uv0, (s2, t2) = uv2 - uv0:

    A   = s1 t2 - t1 s2                  (twice the signed UV area)
    vOs = t2 d1 - t1 d2                  (the seed formula's T times A)
    vOt = -s2 d1 + s1 d2                 (the seed formula's B times A)

each normalised and multiplied by sign(A), so both point along +u / +v whatever the
orientation. The orientation flag is (A > 0). A triangle is "group with any" (it
takes its orientation from the first group that reaches it and adds nothing to the
sums) unless |A| > FLT_MIN and both |vOs| / |A| and |vOt| / |A| exceed FLT_MIN.
A triangle with two bitwise-equal corner positions is *degenerate*: it is left out
of every stage until the epilogue (see :mod:`.degenerate`).
"""

from __future__ import annotations

import numpy as np

from .... import _native


def triangle_info(P, UV, tw):
    """Per-triangle data in float32, as the reference computes it.

    Parameters
    ----------
    P : (n, 3) float32 positions; UV : (n, 2) float32
    tw : (m, 3) int64 welded corner ids (representative vertices, < n)

    Returns
    -------
    degenerate, with_any, orient : (m,) bool
    vOs, vOt : (m, 3) float32 (zero where undefined)
    """
    P = np.ascontiguousarray(P, dtype=np.float32)
    UV = np.ascontiguousarray(UV, dtype=np.float32)
    tw = np.ascontiguousarray(tw, dtype=np.int64)
    m = tw.shape[0]
    degenerate = np.zeros(m, np.bool_)
    with_any = np.ones(m, np.bool_)
    orient = np.zeros(m, np.bool_)
    vOs = np.zeros((m, 3), np.float32)
    vOt = np.zeros((m, 3), np.float32)
    _native.triangle_info(P, UV, tw, degenerate, with_any, orient, vOs, vOt, P.shape[0], m)
    return degenerate, with_any, orient, vOs, vOt
