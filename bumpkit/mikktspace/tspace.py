"""Stage 5: one tangent frame per group, from angle-weighted projected directions.

Reference ``GenerateTSpaces`` / ``EvalTspace``. For a group around welded vertex v
with (unit) normal n, each member triangle's vOs and vOt are projected onto the
plane of n and normalised; each healthy member adds them weighted by its corner
angle at v, the angle between its two edges at v projected onto the same plane. The
sums are normalised (a zero sum stays zero: ``NormalizeSafe``). No area or magnitude
weighting.

With the default angular threshold (180 degrees, cos = -1) a member is left out of
another member's sum only when their projected directions are exactly opposite
(cos <= -1 in float32). Groups where that never happens, nearly all of them, are
evaluated once; otherwise each member gets the sum over its own sub-group, as the
reference does. Sums run over members in ascending triangle order, the order of the
reference's sorted member lists, so rounding matches too.
"""

from __future__ import annotations

import numba
import numpy as np

from ._f32 import MINUS_ONE, ONE, THRESHOLD_COS, ZERO


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _project_normalize(vx, vy, vz, nx, ny, nz):
    d = nx * vx + ny * vy + nz * vz
    x = vx - d * nx
    y = vy - d * ny
    z = vz - d * nz
    length = np.sqrt(x * x + y * y + z * z)
    if length != ZERO:
        inv = ONE / length
        x = inv * x
        y = inv * y
        z = inv * z
    return x, y, z


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _normalize(x, y, z):
    length = np.sqrt(x * x + y * y + z * z)
    if length != ZERO:
        inv = ONE / length
        return inv * x, inv * y, inv * z
    return x, y, z


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _sum_frame(S, T, weight, healthy, use, k):
    sx = ZERO
    sy = ZERO
    sz = ZERO
    tx = ZERO
    ty = ZERO
    tz = ZERO
    for j in range(k):
        if use[j] and healthy[j]:
            a = weight[j]
            sx = sx + a * S[j, 0]
            sy = sy + a * S[j, 1]
            sz = sz + a * S[j, 2]
            tx = tx + a * T[j, 0]
            ty = ty + a * T[j, 1]
            tz = tz + a * T[j, 2]
    sx, sy, sz = _normalize(sx, sy, sz)
    tx, ty, tz = _normalize(tx, ty, tz)
    return sx, sy, sz, tx, ty, tz


@numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def eval_tspaces(P, N, tw, vOs, vOt, with_any, group_vertex, group_orient, group_start,
                 members):
    """Frame of every grouped corner.

    Returns
    -------
    tangent, bitangent : (m, 3, 3) float32
        Default (1, 0, 0) and (0, 1, 0) where no group reached the corner, as the
        reference initialises them.
    orient : (m, 3) bool, False (w = -1) where no group reached the corner
    reached : (m, 3) bool
    """
    m = tw.shape[0]
    # grouped corners are written once below; the rest get the default frame after
    tangent = np.empty((m, 3, 3), np.float32)
    bitangent = np.empty((m, 3, 3), np.float32)
    orient = np.zeros((m, 3), np.bool_)
    reached = np.zeros((m, 3), np.bool_)
    n_groups = group_vertex.shape[0]
    kmax = 1
    for g in range(n_groups):
        kmax = max(kmax, group_start[g + 1] - group_start[g])
    # groups write disjoint corners: evaluate chunks of them in parallel
    n_chunks = min(64, max(1, n_groups // 4096))
    for chunk in numba.prange(n_chunks):
        _eval_range(P, N, tw, vOs, vOt, with_any, group_vertex, group_orient, group_start,
                    members, kmax, n_groups * chunk // n_chunks,
                    n_groups * (chunk + 1) // n_chunks, tangent, bitangent, orient, reached)
    for t in numba.prange(m):
        for k in range(3):
            if not reached[t, k]:
                tangent[t, k, 0] = ONE
                tangent[t, k, 1] = ZERO
                tangent[t, k, 2] = ZERO
                bitangent[t, k, 0] = ZERO
                bitangent[t, k, 1] = ONE
                bitangent[t, k, 2] = ZERO
    return tangent, bitangent, orient, reached


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _eval_range(P, N, tw, vOs, vOt, with_any, group_vertex, group_orient, group_start,
                members, kmax, g0, g1, tangent, bitangent, orient, reached):
    mem = np.empty(kmax, np.int64)
    S = np.empty((kmax, 3), np.float32)
    T = np.empty((kmax, 3), np.float32)
    weight = np.empty(kmax, np.float32)
    healthy = np.empty(kmax, np.bool_)
    use = np.empty(kmax, np.bool_)
    for g in range(g0, g1):
        s0 = group_start[g]
        k = group_start[g + 1] - s0
        for j in range(k):
            mem[j] = members[s0 + j]
        for i in range(1, k):           # ascending triangle order (insertion sort)
            x = mem[i]
            j = i - 1
            while j >= 0 and mem[j] > x:
                mem[j + 1] = mem[j]
                j -= 1
            mem[j + 1] = x
        v = group_vertex[g]
        nx = N[v, 0]
        ny = N[v, 1]
        nz = N[v, 2]
        for j in range(k):
            f = mem[j]
            S[j, 0], S[j, 1], S[j, 2] = _project_normalize(vOs[f, 0], vOs[f, 1], vOs[f, 2],
                                                           nx, ny, nz)
            T[j, 0], T[j, 1], T[j, 2] = _project_normalize(vOt[f, 0], vOt[f, 1], vOt[f, 2],
                                                           nx, ny, nz)
            healthy[j] = not with_any[f]
            weight[j] = ZERO
            if healthy[j]:
                c = 0 if tw[f, 0] == v else (1 if tw[f, 1] == v else 2)
                i0 = tw[f, (c + 2) % 3]
                i2 = tw[f, (c + 1) % 3]
                ax, ay, az = _project_normalize(P[i0, 0] - P[v, 0], P[i0, 1] - P[v, 1],
                                                P[i0, 2] - P[v, 2], nx, ny, nz)
                bx, by, bz = _project_normalize(P[i2, 0] - P[v, 0], P[i2, 1] - P[v, 1],
                                                P[i2, 2] - P[v, 2], nx, ny, nz)
                cos = ax * bx + ay * by + az * bz
                if cos > ONE:
                    cos = ONE
                elif cos < MINUS_ONE:
                    cos = MINUS_ONE
                weight[j] = np.float32(np.arccos(np.float64(cos)))  # (float)acos(double)
        # does any pair of members fall outside the angular threshold?
        split = False
        for a in range(k):
            if not healthy[a]:
                continue
            for b in range(a + 1, k):
                if not healthy[b]:
                    continue
                cs = S[a, 0] * S[b, 0] + S[a, 1] * S[b, 1] + S[a, 2] * S[b, 2]
                ct = T[a, 0] * T[b, 0] + T[a, 1] * T[b, 1] + T[a, 2] * T[b, 2]
                if not (cs > THRESHOLD_COS and ct > THRESHOLD_COS):
                    split = True
                    break
            if split:
                break
        go = group_orient[g]
        if not split:
            use[:k] = True
            sx, sy, sz, tx, ty, tz = _sum_frame(S, T, weight, healthy, use, k)
        for a in range(k):
            if split:
                for b in range(k):
                    if a == b or not healthy[a] or not healthy[b]:
                        use[b] = True
                    else:
                        cs = S[a, 0] * S[b, 0] + S[a, 1] * S[b, 1] + S[a, 2] * S[b, 2]
                        ct = T[a, 0] * T[b, 0] + T[a, 1] * T[b, 1] + T[a, 2] * T[b, 2]
                        use[b] = cs > THRESHOLD_COS and ct > THRESHOLD_COS
                sx, sy, sz, tx, ty, tz = _sum_frame(S, T, weight, healthy, use, k)
            f = mem[a]
            c = 0 if tw[f, 0] == v else (1 if tw[f, 1] == v else 2)
            tangent[f, c, 0] = sx
            tangent[f, c, 1] = sy
            tangent[f, c, 2] = sz
            bitangent[f, c, 0] = tx
            bitangent[f, c, 1] = ty
            bitangent[f, c, 2] = tz
            orient[f, c] = go
            reached[f, c] = True
