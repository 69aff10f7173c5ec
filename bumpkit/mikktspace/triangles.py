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

import numba
import numpy as np

from ._f32 import FLT_MIN, MINUS_ONE, ONE


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _same_position(P, a, b):
    return P[a, 0] == P[b, 0] and P[a, 1] == P[b, 1] and P[a, 2] == P[b, 2]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def triangle_info(P, UV, tw):
    """Per-triangle data in float32, as the reference computes it.

    Parameters
    ----------
    P : (n, 3) float32 positions; UV : (n, 2) float32
    tw : (m, 3) int64 welded corner ids (representative vertices)

    Returns
    -------
    degenerate, with_any, orient : (m,) bool
    vOs, vOt : (m, 3) float32 (zero where undefined)
    """
    m = tw.shape[0]
    degenerate = np.zeros(m, np.bool_)
    with_any = np.ones(m, np.bool_)
    orient = np.zeros(m, np.bool_)
    vOs = np.zeros((m, 3), np.float32)
    vOt = np.zeros((m, 3), np.float32)
    for f in range(m):
        a = tw[f, 0]
        b = tw[f, 1]
        c = tw[f, 2]
        if _same_position(P, a, b) or _same_position(P, a, c) or _same_position(P, b, c):
            degenerate[f] = True
            continue
        t21x = UV[b, 0] - UV[a, 0]
        t21y = UV[b, 1] - UV[a, 1]
        t31x = UV[c, 0] - UV[a, 0]
        t31y = UV[c, 1] - UV[a, 1]
        d1x = P[b, 0] - P[a, 0]
        d1y = P[b, 1] - P[a, 1]
        d1z = P[b, 2] - P[a, 2]
        d2x = P[c, 0] - P[a, 0]
        d2y = P[c, 1] - P[a, 1]
        d2z = P[c, 2] - P[a, 2]
        area = t21x * t31y - t21y * t31x
        osx = t31y * d1x - t21y * d2x
        osy = t31y * d1y - t21y * d2y
        osz = t31y * d1z - t21y * d2z
        otx = -t31x * d1x + t21x * d2x
        oty = -t31x * d1y + t21x * d2y
        otz = -t31x * d1z + t21x * d2z
        o = area > 0
        orient[f] = o
        abs_area = abs(area)
        if abs_area > FLT_MIN:
            len_os = np.sqrt(osx * osx + osy * osy + osz * osz)
            len_ot = np.sqrt(otx * otx + oty * oty + otz * otz)
            sign = ONE if o else MINUS_ONE
            if len_os > FLT_MIN:
                s = sign / len_os
                vOs[f, 0] = s * osx
                vOs[f, 1] = s * osy
                vOs[f, 2] = s * osz
            if len_ot > FLT_MIN:
                s = sign / len_ot
                vOt[f, 0] = s * otx
                vOt[f, 1] = s * oty
                vOt[f, 2] = s * otz
            if len_os / abs_area > FLT_MIN and len_ot / abs_area > FLT_MIN:
                with_any[f] = False
    return degenerate, with_any, orient, vOs, vOt
