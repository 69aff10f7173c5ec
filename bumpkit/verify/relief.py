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

from ..mesh.uvraster import rasterize_coverage
from ..render.displace import local_texel_scale

#: largest reference displacement, as a fraction of the mesh's bounding-box diagonal
MAX_RELIEF_FRACTION = 0.1
#: resolution of the UV-space mask of the bounded triangles
MASK_SIZE = 512


def bounded_scales(positions, uvs, triangles, height01, scale: float, texels_per_unit: float,
                   *, fraction: float = MAX_RELIEF_FRACTION, weights=None, diagonal: float | None = None):
    """Per-vertex displacement factors, bounded, and where the bound applies.

    ``weights`` (m,): how many placements draw each triangle (a
    :class:`bumpkit.mesh.scene.PlacedScene`'s meshes, each once); the shares and the
    texel-size percentiles count each placement. ``diagonal``: the scene's bounding-box
    diagonal (default: the mesh's).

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
    diag = float(np.linalg.norm(p.max(0) - p.min(0))) if diagonal is None else float(diagonal)
    hmax = max(float(np.abs(height01).max()), 1e-12)
    cap = fraction * diag / max(abs(float(scale)) * hmax, 1e-300)
    capped = sigma > cap
    scales = np.minimum(sigma, cap).astype(np.float32)
    bad = capped[triangles].any(axis=1)
    q = p[triangles]
    area = 0.5 * np.linalg.norm(np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]), axis=1)
    if weights is None:
        lo, hi = np.percentile(sigma, [1, 99])
        vertex_share = float(capped.mean())
    else:
        weights = np.asarray(weights, np.float64)
        area = area * weights
        per_vertex = np.zeros(len(sigma))
        per_vertex[np.asarray(triangles)] = weights[:, None]  # a vertex belongs to one placed mesh
        lo, hi = np.percentile(sigma, [1, 99], weights=per_vertex, method="inverted_cdf")
        vertex_share = float(per_vertex[capped].sum() / max(per_vertex.sum(), 1e-300))
    info = {"texel_size_ratio": float(hi / max(lo, 1e-12)), "max_relief_fraction": float(fraction),
            "bounded_area_share": float(area[bad].sum() / max(area.sum(), 1e-300)),
            "bounded_vertex_share": vertex_share}
    return scales, bad, info


#: UV distortion (see uv_distortion) above which the report counts a triangle as sheared/stretched
DISTORTION_LIMIT = 0.2


def uv_distortion(positions, uvs, triangles, map_shape, weights=None) -> dict:
    """How far the UV layout is from conformal: what a tangent-space map cannot encode.

    Per triangle, J maps texel steps to the surface in the frame (dP/du direction, its
    perpendicular on the UV orientation's side); ``d = ||J / sqrt|det J| - I||_2`` is 0 for a
    similarity (square texels, v at right angles to u) and grows with stretch and shear.
    Verification compares against the closest conformal layout, so this is reported, not
    held against the map. Returns the area-weighted median, the share of the surface over
    :data:`DISTORTION_LIMIT`, and that part's texel box in the map (None when none).
    ``weights`` (m,): how many placements draw each triangle (default once each).
    """
    h, w = map_shape[:2]
    ok, d, area, t = _triangle_distortion(positions, uvs, triangles, map_shape)
    if weights is not None:
        area = area * np.asarray(weights, np.float64)[ok]
    if not ok.any():
        return {"median": None, "share_over_limit": None, "limit": DISTORTION_LIMIT, "texels_x": None,
                "texels_y": None}
    order = np.argsort(d)
    cum = np.cumsum(area[order]) / area.sum()
    over = d > DISTORTION_LIMIT
    box = {"texels_x": None, "texels_y": None}
    if over.any():
        centre = t[ok][over].mean(axis=1)
        counted = {} if weights is None else {"weights": np.asarray(weights, np.float64)[ok][over],
                                               "method": "inverted_cdf"}
        x0, x1 = np.percentile(np.mod(centre[:, 0], w), [5, 95], **counted)
        y0, y1 = np.percentile(h - np.mod(centre[:, 1], h), [5, 95], **counted)  # image rows from the top
        box = {"texels_x": [int(x0), int(np.ceil(x1))], "texels_y": [int(y0), int(np.ceil(y1))]}
    return {"median": float(d[order][np.searchsorted(cum, 0.5)]),
            "share_over_limit": float(area[over].sum() / area.sum()), "limit": DISTORTION_LIMIT, **box}


def chart_mask(positions, uvs, triangles, map_shape) -> np.ndarray:
    """(H, W) bool in image rows (top first): texels inside the charts of triangles whose UV
    distortion is at most :data:`DISTORTION_LIMIT` (where the map's slopes are the relief's)."""
    h, w = map_shape[:2]
    ok, d, _, _ = _triangle_distortion(positions, uvs, triangles, map_shape)
    keep = np.flatnonzero(ok)[d <= DISTORTION_LIMIT]
    if not keep.size:
        return np.zeros((h, w), bool)
    count = rasterize_coverage(np.mod(np.asarray(uvs, np.float64), 1.0), np.asarray(triangles)[keep], w, h)
    return count[::-1] > 0


def _triangle_distortion(positions, uvs, triangles, map_shape):
    """(ok (m,) bool, d (k,), area (k,), texel corners (m, 3, 2)) for the k ok triangles."""
    p = np.asarray(positions, np.float64)[triangles]
    h, w = map_shape[:2]
    t = np.asarray(uvs, np.float64)[triangles] * np.array([w, h])
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    d1, d2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    cross = np.cross(e1, e2)
    area = 0.5 * np.linalg.norm(cross, axis=1)
    ok = (np.abs(det) > 1e-12) & (area > 0)
    if not ok.any():
        return ok, np.zeros(0), np.zeros(0), t
    e1, e2, d1, d2, det, cross, area = e1[ok], e2[ok], d1[ok], d2[ok], det[ok], cross[ok], area[ok]
    pu = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) / det[:, None]
    pv = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) / det[:, None]
    n = cross / np.linalg.norm(cross, axis=1, keepdims=True)
    tu = pu / np.maximum(np.linalg.norm(pu, axis=1, keepdims=True), 1e-300)
    bv = np.cross(n, tu) * np.sign(det)[:, None]
    j = np.stack([np.stack([(pu * tu).sum(1), (pv * tu).sum(1)], 1),
                  np.stack([(pu * bv).sum(1), (pv * bv).sum(1)], 1)], 1)
    c = np.sqrt(np.abs(np.linalg.det(j)))
    d = np.linalg.norm(j / np.maximum(c, 1e-300)[:, None, None] - np.eye(2), ord=2, axis=(1, 2))
    return ok, d, area, t


def uv_mask(uvs, triangles, bad, size: int = MASK_SIZE) -> np.ndarray:
    """(size, size) bool, row = floor(v x size) (v-up): texels covered by the ``bad`` triangles."""
    return rasterize_coverage(uvs, np.asarray(triangles)[bad], size, size) > 0


def masked_pixels(mask: np.ndarray, uv_image: np.ndarray) -> np.ndarray:
    """Per pixel of a UV render ((H, W, 2), v-up): True where ``mask`` (from :func:`uv_mask`) is set."""
    size = mask.shape[0]
    u = np.clip((np.mod(uv_image[..., 0], 1.0) * size).astype(np.int64), 0, size - 1)
    v = np.clip((np.mod(uv_image[..., 1], 1.0) * size).astype(np.int64), 0, size - 1)
    return mask[v, u]
