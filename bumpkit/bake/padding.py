"""Padding for baked maps: baked texels spread outwards past every chart, the rest a background.

Bilinear filtering and mipmaps read texels just outside a chart; left unbaked they
bleed the background into the chart's border (a visible seam). The filling itself is
:func:`bumpkit.bake.pattern.dilate_charts` (nearest chart texel, wrapping with the
texture); this module adds the background outside the band and the "fill the whole
image" choice.
"""

from __future__ import annotations

import numpy as np

from .pattern import dilate_charts

#: padding value meaning "fill every texel of the image"
FILL_ALL = -1
MAX_PADDING = 256


def pad_map(values: np.ndarray, baked: np.ndarray, padding: int, background) -> np.ndarray:
    """Fill the texels within ``padding`` of a baked texel; the rest get ``background``.

    Parameters
    ----------
    values : (H, W) or (H, W, C) float; only the ``baked`` texels are read
    baked : (H, W) bool, texels holding a baked value
    padding : texels (chessboard rings) to fill around the charts, or :data:`FILL_ALL`
    background : scalar or (C,) value for texels outside the band (and all of them when
        nothing is baked)

    Returns
    -------
    float32 array of ``values``' shape.
    """
    v = np.asarray(values, np.float32)
    flat = v.ndim == 2
    img = v[..., None] if flat else v
    out = np.empty_like(img)
    out[...] = np.asarray(background, np.float32)
    out[baked] = img[baked]
    h, w = baked.shape
    reach = max(h, w) if padding == FILL_ALL else int(padding)
    out = dilate_charts(out, baked, reach)
    return out[..., 0] if flat else out
