"""Fused numba kernels behind :mod:`bumpkit.normalmap`: height -> gradient -> unit
normal -> encoded texel in one pass over the image, no full-size temporaries.

Plain numpy needs about ten full-size float temporaries for the same work and runs
at ~12 Mpx/s on 4096^2; this runs row blocks in parallel and keeps every
intermediate in a few row buffers per thread.

Each output row is made in three stages: the rows a kernel needs are copied into
float32 buffers padded by two texels on each side (edges come from index tables
built in numpy, ``rows``/``cols``, so no loop has a branch); the gradient and the
unit normal are computed into three float32 row buffers; the normal is encoded
into the output row.

Compile time: numba compiles one machine-code version per combination of argument
types, ~3 s each for a parallel kernel. Inputs and outputs are therefore passed
as C-contiguous *byte* arrays with a dtype code (``U8``, ``U16``, ``F32``) and
re-viewed inside, so each kernel compiles once for every dtype combination
(``cache=True`` keeps it on disk after the first run).

Imported only when a normal map is computed: numba is slow to import.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

#: Kernel ids understood by :func:`encode_from_height`.
K3 = 0  # 3x3 family: derivative [-1, 0, 1] / 2, cross smoothing [a, b, a] (2a + b = 1)
K5 = 1  # 4th-order central difference [1, -8, 0, 8, -1] / 12, no smoothing
#: dtype codes for byte-viewed arrays.
U8, U16, F32 = 0, 1, 2
DTYPE_CODE = {np.dtype(np.uint8): U8, np.dtype(np.uint16): U16, np.dtype(np.float32): F32}

PAD = 2  # widest kernel radius
#: LLVM fast-math flags without "arcp"/"afn": an approximate reciprocal square root
#: would make a flat normal's z 0.99999994 instead of exactly 1.
_FASTMATH = {"nnan", "ninf", "nsz", "contract"}


@njit(cache=True, inline="always")
def _gather(src, cols, dst):
    for j in range(cols.shape[0]):
        dst[j] = src[cols[j]]


@njit(cache=True)
def _read_row(src, code, cols, dst):
    """dst[j] = row value at column cols[j], as float32, for a byte-viewed row."""
    if code == U8:
        _gather(src, cols, dst)
    elif code == U16:
        _gather(src.view(np.uint16), cols, dst)
    else:
        _gather(src.view(np.float32), cols, dst)


@njit(cache=True, inline="always")
def _normalise(nrm, x, dx, dy, sx, sy):
    nx = -sx * dx
    ny = sy * dy
    inv = np.float32(1.0) / np.sqrt(nx * nx + ny * ny + np.float32(1.0))
    nrm[0, x] = nx * inv
    nrm[1, x] = ny * inv
    nrm[2, x] = inv


@njit(cache=True, inline="always")
def _put(o, channels, nrm, hrow, hoff, mul, add, quantize, maxval, amul, aadd):
    W = nrm.shape[1]
    lo = np.float32(0.0)
    for x in range(W):
        for c in range(3):
            v = nrm[c, x] * mul + add
            if quantize:  # add holds maxval/2 + 0.5: truncating a non-negative value rounds half up
                v = min(max(v, lo), maxval)
            o[x * channels + c] = v
    if channels == 4:
        for x in range(W):
            v = hrow[x + hoff] * amul + aadd
            if quantize:
                v = min(max(v, lo), maxval)
            o[x * 4 + 3] = v


@njit(cache=True)
def _write_row(orow, code, channels, nrm, hrow, hoff, mul, add, quantize, maxval, amul, aadd):
    if code == U8:
        _put(orow, channels, nrm, hrow, hoff, mul, add, quantize, maxval, amul, aadd)
    elif code == U16:
        _put(orow.view(np.uint16), channels, nrm, hrow, hoff, mul, add, quantize, maxval, amul, aadd)
    else:
        _put(orow.view(np.float32), channels, nrm, hrow, hoff, mul, add, quantize, maxval, amul, aadd)


@njit(cache=True, parallel=True, fastmath=_FASTMATH)
def encode_from_height(hbytes, hcode, rows, cols, kind, a, b, sx, sy, obytes, ocode, channels,
                       mul, add, quantize, maxval, amul, aadd):
    """Fill the byte-viewed output image from a byte-viewed (H, W) height.

    hbytes : (H, W * itemsize) uint8, C-contiguous; hcode its dtype code.
    rows : (5, H) int64, rows[k, y] = source row of y + k - 2 under the edge mode.
    cols : (W + 4,) int64, cols[x + 2 + k] = source column of x + k.
    kind : K3 or K5; a, b: K3 cross-smoothing weights (float32).
    sx, sy : float32 factors turning per-texel derivatives along +column / +row
        into the normal's x / y components (slope scale, green sign).
    obytes : (H, W * channels * itemsize) uint8; ocode its dtype code; channels 3 or 4.
    mul, add, quantize, maxval : encoding (quantize clamps, then the store truncates).
    amul, aadd : alpha = height * amul + aadd when channels == 4.
    """
    H = hbytes.shape[0]
    W = cols.shape[0] - 2 * PAD
    nblocks = min(H, 512)
    step = (H + nblocks - 1) // nblocks
    nblocks = (H + step - 1) // step
    half = np.float32(0.5)
    twelfth = np.float32(1.0 / 12.0)
    eight = np.float32(8.0)
    for blk in prange(nblocks):
        buf = np.zeros((5, W + 2 * PAD), dtype=np.float32)
        nrm = np.empty((3, W), dtype=np.float32)
        for y in range(blk * step, min(H, (blk + 1) * step)):
            for k in range(5):
                if kind == K3 and (k == 0 or k == 4):
                    continue
                _read_row(hbytes[rows[k, y]], hcode, cols, buf[k])
            up2 = buf[0]
            up = buf[1]
            mid = buf[2]
            dn = buf[3]
            dn2 = buf[4]
            if kind == K3:
                if a == 0.0:
                    for x in range(W):
                        c = x + PAD
                        _normalise(nrm, x, (mid[c + 1] - mid[c - 1]) * half, (dn[c] - up[c]) * half, sx, sy)
                else:
                    for x in range(W):
                        c = x + PAD
                        dx = (a * (up[c + 1] - up[c - 1] + dn[c + 1] - dn[c - 1])
                              + b * (mid[c + 1] - mid[c - 1])) * half
                        dy = (a * (dn[c - 1] - up[c - 1] + dn[c + 1] - up[c + 1])
                              + b * (dn[c] - up[c])) * half
                        _normalise(nrm, x, dx, dy, sx, sy)
            else:
                for x in range(W):
                    c = x + PAD
                    dx = (eight * (mid[c + 1] - mid[c - 1]) - (mid[c + 2] - mid[c - 2])) * twelfth
                    dy = (eight * (dn[c] - up[c]) - (dn2[c] - up2[c])) * twelfth
                    _normalise(nrm, x, dx, dy, sx, sy)
            _write_row(obytes[y], ocode, channels, nrm, mid, PAD, mul, add, quantize, maxval, amul, aadd)
    return obytes


@njit(cache=True, parallel=True, fastmath=_FASTMATH)
def encode_from_gradient(gx, gy, hbytes, hcode, sx, sy, obytes, ocode, channels,
                         mul, add, quantize, maxval, amul, aadd):
    """Like :func:`encode_from_height` for precomputed (H, W) float32 gradients (spectral kernel)."""
    H, W = gx.shape
    ident = np.arange(W)
    for y in prange(H):
        nrm = np.empty((3, W), dtype=np.float32)
        hrow = np.zeros(W, dtype=np.float32)
        if channels == 4:
            _read_row(hbytes[y], hcode, ident, hrow)
        for x in range(W):
            _normalise(nrm, x, np.float32(gx[y, x]), np.float32(gy[y, x]), sx, sy)
        _write_row(obytes[y], ocode, channels, nrm, hrow, 0, mul, add, quantize, maxval, amul, aadd)
    return obytes
