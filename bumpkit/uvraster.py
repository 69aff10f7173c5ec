"""Compiled (numba) texel-coverage rasteriser used to check UV atlases for overlap.

Top-level so numba's on-disk cache applies; imported only when an atlas is checked.
"""

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def raster(uv, tris, count):
    h, w = count.shape
    eps = 1e-9
    for k in range(tris.shape[0]):
        ax, ay = uv[tris[k, 0], 0], uv[tris[k, 0], 1]
        bx, by = uv[tris[k, 1], 0], uv[tris[k, 1], 1]
        cx, cy = uv[tris[k, 2], 0], uv[tris[k, 2], 1]
        area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        if area == 0.0:
            continue
        x0 = max(int(np.floor(min(ax, bx, cx) - 0.5)), 0)
        x1 = min(int(np.ceil(max(ax, bx, cx) - 0.5)), w - 1)
        y0 = max(int(np.floor(min(ay, by, cy) - 0.5)), 0)
        y1 = min(int(np.ceil(max(ay, by, cy) - 0.5)), h - 1)
        for y in range(y0, y1 + 1):
            py = y + 0.5
            for x in range(x0, x1 + 1):
                px = x + 0.5
                w0 = ((bx - px) * (cy - py) - (by - py) * (cx - px)) / area
                w1 = ((cx - px) * (ay - py) - (cy - py) * (ax - px)) / area
                if w0 > eps and w1 > eps and 1.0 - w0 - w1 > eps:
                    count[y, x] += 1
