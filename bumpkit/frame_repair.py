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

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, error_model="numpy")
def unit_normal(N, v):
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
def _gs(x, y, z, nx, ny, nz):
    d = x * nx + y * ny + z * nz
    x -= d * nx
    y -= d * ny
    z -= d * nz
    return x, y, z, np.sqrt(x * x + y * y + z * z)


@numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)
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
    m = tri.shape[0]
    n = N.shape[0]
    out = np.empty((m, 3, 4), np.float32)
    bad = ~reached
    use_twins = twins.shape[0] == m
    use_b = bitangent.shape[0] == m
    n_bad = 0
    for t in numba.prange(m):
        for k in range(3):
            v = tri[t, k]
            nx, ny, nz = unit_normal(N, v)
            x = np.float64(tangent[t, k, 0])
            y = np.float64(tangent[t, k, 1])
            z = np.float64(tangent[t, k, 2])
            if check and not bad[t, k]:
                length = np.sqrt(x * x + y * y + z * z)
                if abs(length - 1.0) > 1e-3 or abs(x * nx + y * ny + z * nz) > 1e-2 * length:
                    bad[t, k] = True
            if bad[t, k]:
                n_bad += 1
                continue
            x, y, z, length = _gs(x, y, z, nx, ny, nz)
            out[t, k, 0] = x / length
            out[t, k, 1] = y / length
            out[t, k, 2] = z / length
            out[t, k, 3] = 1.0 if positive[t, k] else -1.0
    if n_bad == 0:
        return out, bad
    # donor for option 1: the first valid corner of each welded vertex
    donor = np.full(n if use_twins else 0, -1, np.int64)
    if use_twins:
        for t in range(m):
            for k in range(3):
                if not bad[t, k] and donor[twins[t, k]] < 0:
                    donor[twins[t, k]] = 3 * t + k
    for t in range(m):
        for k in range(3):
            if not bad[t, k]:
                continue
            if use_twins:
                d = donor[twins[t, k]]
                if d >= 0:
                    for j in range(4):
                        out[t, k, j] = out[d // 3, d % 3, j]
                    continue
            v = tri[t, k]
            nx, ny, nz = unit_normal(N, v)
            sign = 1.0 if positive[t, k] else -1.0
            done = False
            if reached[t, k]:
                x, y, z, length = _gs(np.float64(tangent[t, k, 0]), np.float64(tangent[t, k, 1]),
                                      np.float64(tangent[t, k, 2]), nx, ny, nz)
                done = length > 1e-3
                if not done and use_b:
                    bx, by, bz, bl = _gs(np.float64(bitangent[t, k, 0]),
                                         np.float64(bitangent[t, k, 1]),
                                         np.float64(bitangent[t, k, 2]), nx, ny, nz)
                    if bl > 0:
                        # T = w * (B x N)
                        x = sign * (by * nz - bz * ny) / bl
                        y = sign * (bz * nx - bx * nz) / bl
                        z = sign * (bx * ny - by * nx) / bl
                        length = np.sqrt(x * x + y * y + z * z)
                        done = length > 1e-3
            if not done:
                x, y, z, length = _gs(1.0, 0.0, 0.0, nx, ny, nz)
                if length <= 0.1:
                    ax = abs(nx)
                    ay = abs(ny)
                    az = abs(nz)
                    if ay <= ax and ay <= az:
                        x, y, z, length = _gs(0.0, 1.0, 0.0, nx, ny, nz)
                    else:
                        x, y, z, length = _gs(0.0, 0.0, 1.0, nx, ny, nz)
            out[t, k, 0] = x / length
            out[t, k, 1] = y / length
            out[t, k, 2] = z / length
            out[t, k, 3] = sign
    return out, bad


@numba.njit(cache=True, nogil=True, error_model="numpy")
def axis_frames(N):
    """A valid tangent (w = +1) for each normal, e.g. for vertices no triangle uses."""
    n = N.shape[0]
    out = np.empty((n, 4), np.float32)
    for v in range(n):
        nx, ny, nz = unit_normal(N, v)
        x, y, z, length = _gs(1.0, 0.0, 0.0, nx, ny, nz)
        if length <= 0.1:
            if abs(ny) <= abs(nz):
                x, y, z, length = _gs(0.0, 1.0, 0.0, nx, ny, nz)
            else:
                x, y, z, length = _gs(0.0, 0.0, 1.0, nx, ny, nz)
        out[v, 0] = x / length
        out[v, 1] = y / length
        out[v, 2] = z / length
        out[v, 3] = 1.0
    return out
