"""Padding for baked maps: baked texels spread outwards past every chart, the rest a background.

Bilinear filtering and mipmaps read texels just outside a chart; left unbaked they
bleed the background into the chart's border (a visible seam). Both bakes pad here:
the high-poly bake (:mod:`bumpkit.bake.highpoly`) and the pattern bake
(:mod:`bumpkit.bake.pattern_atlas`).
"""

from __future__ import annotations

import numpy as np

from .. import _native

#: padding value meaning "fill every texel of the image"
FILL_ALL = -1
MAX_PADDING = 256


def pad_map(values: np.ndarray, baked: np.ndarray, padding: int, background=None, *,
            in_place: bool = False) -> np.ndarray:
    """Fill the texels within ``padding`` of a baked texel with the value of the nearest one.

    Parameters
    ----------
    values : (H, W) or (H, W, C) float; only the ``baked`` texels are read
    baked : (H, W) bool, texels holding a baked value (inside a chart)
    padding : texels (chessboard rings) to fill around the charts, or :data:`FILL_ALL`;
        0 or less (other than FILL_ALL) fills nothing
    background : scalar or (C,) value for texels outside the band (and all of them when
        nothing is baked); None leaves those texels as they are in ``values``
    in_place : fill ``values`` itself (it must be a C-contiguous float32 (H, W, C) array)

    Returns
    -------
    float32 array of ``values``' shape; baked texels unchanged.

    Notes
    -----
    Nearest in chessboard distance, the image wrapping at its edges as a repeat sampler
    reads it (a chart at one edge is padded across the opposite edge too): a
    breadth-first search from every chart texel at once, one 8-connected ring per step,
    in C (``bumpkit/csrc/dilate.c``), so the work is the size of the band, not of the image.
    """
    baked = np.ascontiguousarray(baked, bool)
    if in_place:
        out = values
        if out.dtype != np.float32 or out.ndim != 3 or not out.flags.c_contiguous:
            raise ValueError("pad_map in place: values must be a C-contiguous float32 (H, W, C) array")
    else:
        v = np.asarray(values, np.float32)
        out = np.array(v[..., None] if v.ndim == 2 else v, np.float32, order="C")
    if background is not None:
        out[~baked] = np.asarray(background, np.float32)
    # FILL_ALL: every ring there is (the search stops when the rings run out)
    _native.dilate(out, baked, max(baked.shape) if padding == FILL_ALL else int(padding))
    return out if in_place or np.ndim(values) == 3 else out[..., 0]
