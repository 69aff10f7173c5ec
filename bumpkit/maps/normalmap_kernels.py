"""Fused kernels behind :mod:`bumpkit.maps.normalmap`: height -> gradient -> unit normal ->
encoded texel in one pass over the image, no full-size temporaries (C, in
``bumpkit/csrc/normalmap.c``).

Plain numpy needs about ten full-size float temporaries for the same work and runs
at ~12 Mpx/s on 4096^2; this runs fixed row blocks in parallel (the result does not
depend on the thread count) and keeps every intermediate in a few row buffers per
thread.

Each output row is made in three stages: the rows a kernel needs are copied into
float32 buffers padded by two texels on each side (edges come from index tables
built in numpy, ``rows``/``cols``, so no loop has a branch); the gradient and the
unit normal are computed into three float32 row buffers; the normal is encoded
into the output row. All arithmetic is float32, without fused multiply-adds or
approximate reciprocals, so a flat normal is exactly (0, 0, 1).

Inputs and outputs are passed as C-contiguous *byte* arrays with a dtype code
(``U8``, ``U16``, ``F32``).
"""

from __future__ import annotations

import numpy as np

from .. import _native

#: Kernel ids understood by :func:`encode_from_height`.
K3 = 0  # 3x3 family: derivative [-1, 0, 1] / 2, cross smoothing [a, b, a] (2a + b = 1)
K5 = 1  # 4th-order central difference [1, -8, 0, 8, -1] / 12, no smoothing
#: dtype codes for byte-viewed arrays.
U8, U16, F32 = 0, 1, 2
DTYPE_CODE = {np.dtype(np.uint8): U8, np.dtype(np.uint16): U16, np.dtype(np.float32): F32}
_ITEMSIZE = {U8: 1, U16: 2, F32: 4}

PAD = 2  # widest kernel radius


def _bytes(name, arr, shape):
    if not (isinstance(arr, np.ndarray) and arr.dtype == np.uint8 and arr.flags.c_contiguous
            and arr.shape == shape):
        raise ValueError(f"{name}: expected a C-contiguous uint8 array of shape {shape}")
    return arr


def _codes(hcode, ocode, channels, quantize):
    if hcode not in _ITEMSIZE or ocode not in _ITEMSIZE or channels not in (3, 4):
        raise ValueError(f"dtype codes {hcode}, {ocode} / channels {channels}: unknown")
    if ocode != F32 and not quantize:
        raise ValueError("integer outputs need quantize=True")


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
    mul, add, quantize, maxval : encoding (quantize clamps to [0, maxval], then the
        store truncates; integer outputs need it).
    amul, aadd : alpha = height * amul + aadd when channels == 4.
    """
    _codes(hcode, ocode, channels, quantize)
    if kind not in (K3, K5):
        raise ValueError(f"kernel id {kind}: expected K3 or K5")
    cols = np.ascontiguousarray(cols, dtype=np.int64)
    if cols.ndim != 1 or cols.shape[0] <= 2 * PAD:
        raise ValueError("cols: expected (W + 4,) with W >= 1")
    W = cols.shape[0] - 2 * PAD
    H = hbytes.shape[0] if isinstance(hbytes, np.ndarray) and hbytes.ndim == 2 else 0
    _bytes("hbytes", hbytes, (H, W * _ITEMSIZE[hcode]))
    if H < 1:
        raise ValueError("hbytes: expected at least one row")
    rows = np.ascontiguousarray(rows, dtype=np.int64)
    if rows.shape != (5, H):
        raise ValueError(f"rows: expected shape (5, {H})")
    _bytes("obytes", obytes, (H, W * channels * _ITEMSIZE[ocode]))
    # the C checks that every row and column index is in range
    _native.encode_from_height(hbytes, hcode, rows, cols, H, W, kind, a, b, sx, sy,
                                          obytes, ocode, channels, mul, add, bool(quantize),
                                          maxval, amul, aadd)
    return obytes


def encode_from_gradient(gx, gy, hbytes, hcode, sx, sy, obytes, ocode, channels,
                         mul, add, quantize, maxval, amul, aadd):
    """Like :func:`encode_from_height` for precomputed (H, W) float32 gradients (spectral kernel).

    hbytes is read only when channels == 4 (the alpha source).
    """
    _codes(hcode, ocode, channels, quantize)
    gx = np.ascontiguousarray(gx, dtype=np.float32)
    gy = np.ascontiguousarray(gy, dtype=np.float32)
    if gx.ndim != 2 or gx.shape != gy.shape or gx.size == 0:
        raise ValueError("gx, gy: expected non-empty (H, W) arrays of one shape")
    H, W = gx.shape
    if channels == 4:
        _bytes("hbytes", hbytes, (H, W * _ITEMSIZE[hcode]))
    elif not (isinstance(hbytes, np.ndarray) and hbytes.dtype == np.uint8):
        raise ValueError("hbytes: expected a uint8 array")
    _bytes("obytes", obytes, (H, W * channels * _ITEMSIZE[ocode]))
    _native.encode_from_gradient(gx, gy, hbytes, hcode, H, W, sx, sy, obytes, ocode, channels,
                                            mul, add, bool(quantize), maxval, amul, aadd)
    return obytes
