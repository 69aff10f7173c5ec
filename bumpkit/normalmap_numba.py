"""Fused numba kernels behind :mod:`bumpkit.normalmap`: height -> gradient -> unit
normal -> encoded texel in one pass over the image, no full-size temporaries.

Plain numpy needs about ten full-size float temporaries for the same work and runs
at ~12 Mpx/s on 4096^2; this runs row blocks in parallel and keeps every
intermediate in registers or in a few padded row buffers per thread.

Edges are handled by index tables built in numpy (``neighbour_index``) so the hot
loops have no branches: each thread copies the rows it needs into buffers padded
by two texels on each side (converting the stored dtype to float32 on the way),
then runs straight-line loops over the columns.

Imported only when a normal map is computed: numba is slow to import.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

#: Kernel ids understood by :func:`encode_from_height`.
K3 = 0  # 3x3 family: derivative [-1, 0, 1] / 2, cross smoothing [a, b, a] (2a + b = 1)
K5 = 1  # 4th-order central difference [1, -8, 0, 8, -1] / 12, no smoothing

PAD = 2  # widest kernel radius


@njit(cache=True, inline="always")
def _store(out, y, x, dx, dy, sx, sy, mul, add, quantize, maxval):
    nx = -sx * dx
    ny = sy * dy
    inv = 1.0 / np.sqrt(nx * nx + ny * ny + np.float32(1.0))
    vx = nx * inv * mul + add
    vy = ny * inv * mul + add
    vz = inv * mul + add
    if quantize:
        # add holds maxval/2 + 0.5, so truncation of a non-negative value is round-half-up
        out[y, x, 0] = min(max(vx, np.float32(0.0)), maxval)
        out[y, x, 1] = min(max(vy, np.float32(0.0)), maxval)
        out[y, x, 2] = min(max(vz, np.float32(0.0)), maxval)
    else:
        out[y, x, 0] = vx
        out[y, x, 1] = vy
        out[y, x, 2] = vz


@njit(cache=True, inline="always")
def _store_alpha(out, y, x, h, amul, aadd, quantize, maxval):
    v = h * amul + aadd
    if quantize:
        out[y, x, 3] = min(max(v, np.float32(0.0)), maxval)
    else:
        out[y, x, 3] = v


@njit(cache=True, parallel=True, fastmath=True)
def encode_from_height(height, rows, cols, kind, a, b, sx, sy, out, mul, add, quantize,
                       maxval, amul, aadd):
    """Fill ``out`` (H, W, 3|4) from ``height`` (H, W) of any real dtype.

    rows : (5, H) int64, rows[k, y] = source row of y + k - 2 under the edge mode.
    cols : (W + 4,) int64, cols[x + 2 + k] = source column of x + k.
    kind : K3 or K5; a, b: K3 cross-smoothing weights.
    sx, sy : float32 factors turning per-texel derivatives along +column / +row
        into the normal's x / y components (slope scale, green sign).
    mul, add, quantize, maxval : encoding (quantize truncates after ``add``).
    amul, aadd : alpha = height * amul + aadd when out has 4 channels.
    """
    H, W = height.shape
    nblocks = min(H, 64 * 8)
    step = (H + nblocks - 1) // nblocks
    nblocks = (H + step - 1) // step
    has_alpha = out.shape[2] == 4
    fa = np.float32(a)
    fb = np.float32(b)
    half = np.float32(0.5)
    twelfth = np.float32(1.0 / 12.0)
    eight = np.float32(8.0)
    for blk in prange(nblocks):
        buf = np.empty((5, W + 2 * PAD), dtype=np.float32)
        for y in range(blk * step, min(H, (blk + 1) * step)):
            for k in range(5):
                if kind == K3 and (k == 0 or k == 4):
                    continue
                src = height[rows[k, y]]
                row = buf[k]
                for j in range(W + 2 * PAD):
                    row[j] = src[cols[j]]
            up2 = buf[0]
            up = buf[1]
            mid = buf[2]
            dn = buf[3]
            dn2 = buf[4]
            if kind == K3:
                if fa == 0.0:
                    for x in range(W):
                        c = x + PAD
                        dx = (mid[c + 1] - mid[c - 1]) * half
                        dy = (dn[c] - up[c]) * half
                        _store(out, y, x, dx, dy, sx, sy, mul, add, quantize, maxval)
                else:
                    for x in range(W):
                        c = x + PAD
                        dx = (fa * (up[c + 1] - up[c - 1] + dn[c + 1] - dn[c - 1])
                              + fb * (mid[c + 1] - mid[c - 1])) * half
                        dy = (fa * (dn[c - 1] - up[c - 1] + dn[c + 1] - up[c + 1])
                              + fb * (dn[c] - up[c])) * half
                        _store(out, y, x, dx, dy, sx, sy, mul, add, quantize, maxval)
            else:
                for x in range(W):
                    c = x + PAD
                    dx = (eight * (mid[c + 1] - mid[c - 1]) - (mid[c + 2] - mid[c - 2])) * twelfth
                    dy = (eight * (dn[c] - up[c]) - (dn2[c] - up2[c])) * twelfth
                    _store(out, y, x, dx, dy, sx, sy, mul, add, quantize, maxval)
            if has_alpha:
                for x in range(W):
                    _store_alpha(out, y, x, mid[x + PAD], amul, aadd, quantize, maxval)
    return out


@njit(cache=True, parallel=True, fastmath=True)
def encode_from_gradient(gx, gy, height, sx, sy, out, mul, add, quantize, maxval, amul, aadd):
    """Like :func:`encode_from_height` for precomputed gradients (the spectral kernel)."""
    H, W = gx.shape
    has_alpha = out.shape[2] == 4
    for y in prange(H):
        for x in range(W):
            _store(out, y, x, np.float32(gx[y, x]), np.float32(gy[y, x]), sx, sy,
                   mul, add, quantize, maxval)
        if has_alpha:
            for x in range(W):
                _store_alpha(out, y, x, np.float32(height[y, x]), amul, aadd, quantize, maxval)
    return out


@njit(cache=True, parallel=True, fastmath=True)
def quantize_unit(normals, out, mul, add, maxval):
    """Encode unit vectors (H, W, 3) float into ``out`` (round half up, clipped)."""
    H, W, C = normals.shape
    for y in prange(H):
        for x in range(W):
            for c in range(C):
                v = np.float32(normals[y, x, c]) * mul + add
                out[y, x, c] = min(max(v, np.float32(0.0)), maxval)
    return out
