"""Fused kernels behind :mod:`bumpkit.maps.normalmap`: height -> gradient -> unit normal ->
encoded texel in one pass over the image, no full-size temporaries (C, in
``bumpkit/csrc/height_normals.c``).

Plain numpy needs about ten full-size float temporaries for the same work; this runs
fixed row blocks in parallel (the result does not depend on the thread count) and
keeps every intermediate in a few row buffers per thread.

Each output row is made in three stages: the rows a kernel needs are copied into
float32 buffers padded by two texels on each side (edges come from index tables
built in numpy, ``rows``/``cols``, so no loop has a branch); the gradient and the
unit normal are computed into three float32 row buffers; the normal is encoded
into the output row. All arithmetic is float32, without fused multiply-adds or
approximate reciprocals, so a flat normal is exactly (0, 0, 1).

The arrays cross into C as they are: the C reads their shapes and sample types
(uint8, uint16 or float32) from the buffers and refuses any other, so the caller
(:func:`bumpkit.maps.normalmap.height_to_normal_map`, which validates the options)
passes C-contiguous arrays and the options by keyword.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import _native

#: Kernel ids understood by :func:`encode_from_height`.
K3 = 0  # 3x3 family: derivative [-1, 0, 1] / 2, cross smoothing [a, b, a] (2a + b = 1)
K5 = 1  # 4th-order central difference [1, -8, 0, 8, -1] / 12, no smoothing


class Encoding(NamedTuple):
    """How a unit normal component n becomes a stored sample (float32 arithmetic).

    ``n * mul + add``, then, with ``quantize``, clamped to [0, maxval] and truncated
    by the store (integer outputs need it). A 4th channel stores
    ``height * amul + aadd`` the same way.
    """

    mul: float
    add: float
    quantize: bool
    maxval: float
    amul: float = 0.0
    aadd: float = 0.0


def encode_from_height(height, rows, cols, out, *, kernel, a, b, sx, sy, encoding: Encoding):
    """Fill ``out`` with the encoded normal map of ``height`` and return it.

    height : (H, W) uint8, uint16 or float32, C-contiguous.
    rows : (5, H) int64, rows[k, y] = source row of y + k - 2 under the edge mode.
    cols : (W + 4,) int64, cols[x + 2 + k] = source column of x + k.
    out : (H, W, 3 or 4) uint8, uint16 or float32, C-contiguous, writable.
    kernel : K3 or K5; a, b: K3 cross-smoothing weights (float32).
    sx, sy : float32 factors turning per-texel derivatives along +column / +row
        into the normal's x / y components (slope scale, green sign).
    encoding : :class:`Encoding`.
    """
    _native.encode_from_height(height, out, rows=np.ascontiguousarray(rows, dtype=np.int64),
                               cols=np.ascontiguousarray(cols, dtype=np.int64), kernel=kernel,
                               a=a, b=b, sx=sx, sy=sy, **encoding._asdict())
    return out


def encode_from_gradient(gx, gy, out, *, height=None, sx, sy, encoding: Encoding):
    """Like :func:`encode_from_height` for precomputed (H, W) float32 gradients (spectral kernel).

    ``height`` ((H, W) uint8, uint16 or float32) is read only for a 4-channel ``out``
    (the alpha source).
    """
    _native.encode_from_gradient(np.ascontiguousarray(gx, dtype=np.float32),
                                 np.ascontiguousarray(gy, dtype=np.float32), out, height=height,
                                 sx=sx, sy=sy, **encoding._asdict())
    return out
