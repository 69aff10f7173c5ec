"""Bounding the reference relief where the UV layout's texel size varies too much.

A tangent-space normal map holds slopes per texel, so where texels are large the relief
it stands for is proportionally taller (:func:`bumpkit.render.displace.local_texel_scale`).
On a layout whose texel size varies 70x, that relief grows into a shell far off the
surface: not a surface detail any more, and not something a normal map can stand for.
So the reference displacement is bounded: no vertex moves by more than
:data:`MAX_RELIEF_FRACTION` of the mesh's bounding-box diagonal. The triangles touching a
bounded vertex are where the map cannot be represented as a relief of this mesh; their
pixels are left out of the comparison and the report says how much of the surface that
is and where it lies in the map.
"""

from __future__ import annotations

import numpy as np

from ..mesh.uvraster import raster
from ..render.displace import local_texel_scale

#: largest reference displacement, as a fraction of the mesh's bounding-box diagonal
MAX_RELIEF_FRACTION = 0.1
#: resolution of the UV-space mask of the bounded triangles
MASK_SIZE = 512


def bounded_scales(positions, uvs, triangles, height01, scale: float, texels_per_unit: float,
                   *, fraction: float = MAX_RELIEF_FRACTION):
    """Per-vertex displacement factors, bounded, and where the bound applies.

    Returns
    -------
    scales : (n,) float32
        ``local_texel_scale`` capped so that ``|scale| x factor x max height`` stays within
        ``fraction`` of the bounding-box diagonal.
    bad : (m,) bool
        Triangles with a capped vertex.
    info : dict
        ``texel_size_ratio`` (99th / 1st percentile of the per-vertex texel size),
        ``max_relief_fraction``, ``bounded_area_share`` and ``bounded_vertex_share``.
    """
    p = np.asarray(positions, np.float64)
    sigma = local_texel_scale(positions, uvs, triangles, texels_per_unit, np.shape(height01))
    diag = float(np.linalg.norm(p.max(0) - p.min(0)))
    hmax = max(float(np.abs(height01).max()), 1e-12)
    cap = fraction * diag / max(abs(float(scale)) * hmax, 1e-300)
    capped = sigma > cap
    scales = np.minimum(sigma, cap).astype(np.float32)
    bad = capped[triangles].any(axis=1)
    q = p[triangles]
    area = 0.5 * np.linalg.norm(np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]), axis=1)
    lo, hi = np.percentile(sigma, [1, 99])
    info = {"texel_size_ratio": float(hi / max(lo, 1e-12)), "max_relief_fraction": float(fraction),
            "bounded_area_share": float(area[bad].sum() / max(area.sum(), 1e-300)),
            "bounded_vertex_share": float(capped.mean())}
    return scales, bad, info


def uv_mask(uvs, triangles, bad, size: int = MASK_SIZE) -> np.ndarray:
    """(size, size) bool, row = floor(v x size) (v-up): texels covered by the ``bad`` triangles."""
    count = np.zeros((size, size), np.int32)
    raster(np.asarray(uvs, np.float64) * size, np.asarray(triangles)[bad], count)
    return count > 0


def masked_pixels(mask: np.ndarray, uv_image: np.ndarray) -> np.ndarray:
    """Per pixel of a UV render ((H, W, 2), v-up): True where ``mask`` (from :func:`uv_mask`) is set."""
    size = mask.shape[0]
    u = np.clip((np.mod(uv_image[..., 0], 1.0) * size).astype(np.int64), 0, size - 1)
    v = np.clip((np.mod(uv_image[..., 1], 1.0) * size).astype(np.int64), 0, size - 1)
    return mask[v, u]
