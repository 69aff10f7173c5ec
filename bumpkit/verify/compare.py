"""The comparison core both verify modes share: renders of world-space normals -> angles, masks, verdict.

Both modes draw two normal buffers with the same camera (:mod:`bumpkit.render.surface`,
``output="normal"``) and compare them per pixel in degrees, under the same masks: both
renders cover the pixel, it is :data:`SILHOUETTE_PX` away from a silhouette, and the
undisplaced surface is not seen at a grazing angle (``|N.V| >= GRAZING_COS``). A view is
judged when at least :data:`MIN_VIEW_SHARE` of its pixels survive, and the verdict is one
rule (:func:`view_failures`): a judged view fails when its mean exceeds the mean limit
or its p95 the p95 limit.

The bake mode compares a surface with a *different* surface (the high-poly), and a
normal map of finite size cannot hold everything the high-poly shows. Two things it
cannot hold are taken out before comparing (:func:`along_low_normals`, :func:`lowpass`):

- parallax: a pixel sees the high-poly where the *view* ray meets it, but the bake
  stores, for each low-poly point, the high-poly where the low-poly's *normal* ray meets
  it (the standard bake ray). On relief of amplitude ``a`` seen at angle ``theta`` the
  two points are ``a tan(theta)`` apart, which on fine noise is degrees of normal. So
  the high-poly's normals are read back at the point the low-poly's normal ray reaches
  (fixed-point iteration on the high-poly's depth buffer, as parallax occlusion mapping
  marches a height field).
- sub-texel detail: the map holds one normal per texel and the renderer interpolates
  them, so relief finer than a texel is absent from (b) but present in (a). Both
  buffers are low-passed with the same Gaussian of one texel's footprint in the view (at
  least one pixel), so the comparison sees what a map of that size can hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..render.surface import draw_surface
from ..render.targets import RenderTarget

SILHOUETTE_PX = 2
GRAZING_COS = 0.25
#: a view is judged only when at least this share of its pixels could be compared
MIN_VIEW_SHARE = 0.02
#: fixed-point steps when following the low-poly's normal rays to the high-poly
NORMAL_RAY_STEPS = 4


@dataclass
class ViewStats:
    """One view's angle statistics (degrees), as both verify modes report them."""

    name: str
    azimuth: float
    elevation: float
    pixels: int
    mean: float
    p95: float
    max: float
    judged: bool = True  # False: too few comparable pixels (e.g. a flat object seen edge-on)

    def stats(self) -> dict:
        """The view's entry in report.json (the modes add their own fields)."""
        return {"view": self.name, "azimuth_deg": self.azimuth, "elevation_deg": self.elevation,
                "pixels": self.pixels, "judged": self.judged, "mean_deg": self.mean, "p95_deg": self.p95,
                "max_deg": self.max}


def unit(v) -> np.ndarray:
    """Rows of ``v`` (..., 3) scaled to unit length (zero rows stay zero), float32."""
    v = np.asarray(v, np.float32)
    length = np.sqrt(np.einsum("...i,...i->...", v, v))
    return v / np.maximum(length, 1e-20)[..., None]


def eye_depth(depth: np.ndarray, proj: np.ndarray) -> np.ndarray:
    """Depth-buffer values in [0, 1] -> positive eye-space distance along -z (float32)."""
    z_ndc = np.asarray(depth, np.float64) * 2.0 - 1.0
    a, b = float(proj[2, 2]), float(proj[2, 3])
    return (b / (z_ndc + a)).astype(np.float32)


def view_rays(camera, size) -> np.ndarray:
    """(H, W, 3) float32 unit world-space directions from the eye through each pixel centre."""
    w, h = size
    inv = np.linalg.inv(camera.proj.astype(np.float64) @ camera.view.astype(np.float64))
    xs = (np.arange(w) + 0.5) / w * 2 - 1
    ys = 1 - (np.arange(h) + 0.5) / h * 2
    gx, gy = np.meshgrid(xs, ys)
    far = np.stack([gx, gy, np.ones_like(gx), np.ones_like(gx)], -1) @ inv.T
    far = far[..., :3] / far[..., 3:]
    return unit(far - np.asarray(camera.position, np.float64))


def render_normals(scene, camera, size, *, move: bool = True, depth: bool = True, output: str = "normal"):
    """(normals (H, W, 3), coverage (H, W), eye distance (H, W) or None) of one scene, or of
    several drawn into the same image (a scene's meshes).

    ``output="uv"`` gives the texture coordinates in the first two channels instead."""
    scenes = list(scene) if isinstance(scene, (list, tuple)) else [scene]
    ctx = scenes[0].ctx
    target = RenderTarget(ctx, size, "rgba32f", samples=0)
    try:
        target.use(clear=(0.0, 0.0, 0.0, 0.0))
        for item in scenes:
            draw_surface(item, camera, output=output, move=move)
        image = target.read()
        z = eye_depth(target.read_depth(), camera.proj) if depth else None
    finally:
        ctx.disable(ctx.DEPTH_TEST)
        target.release()
    return image[..., :3], image[..., 3], z


def base_mask(coverages, geom_normals, rays) -> np.ndarray:
    """Pixels every render covers, :data:`SILHOUETTE_PX` inside silhouettes, not grazing."""
    from scipy import ndimage

    covered = np.logical_and.reduce([c >= 1.0 for c in coverages])
    mask = ndimage.binary_erosion(covered, iterations=SILHOUETTE_PX)
    mask &= np.abs((unit(geom_normals) * rays).sum(-1)) >= GRAZING_COS
    return mask


def depth_edges(depth, covered, limit) -> np.ndarray:
    """Pixels next to a jump in depth over ``limit`` (scalar or (H, W)) within a 3x3 window."""
    from scipy import ndimage

    near = np.where(covered, depth, -np.inf)
    far = np.where(covered, depth, np.inf)
    jump = ndimage.maximum_filter(near, size=3) - ndimage.minimum_filter(far, size=3)
    return ndimage.binary_dilation(jump > limit, iterations=1)


def angles_deg(a, b) -> np.ndarray:
    """(H, W) float32 angle in degrees between the normals of two buffers."""
    cos = np.clip((unit(a) * unit(b)).sum(-1), -1.0, 1.0)
    return np.degrees(np.arccos(cos)).astype(np.float32)


def angle_stats(a: np.ndarray) -> dict:
    """Pixels, mean, p95 and max of angles in degrees (NaN for no pixels)."""
    if a.size == 0:
        return {"pixels": 0, "mean_deg": float("nan"), "p95_deg": float("nan"), "max_deg": float("nan")}
    return {"pixels": int(a.size), "mean_deg": float(a.mean()), "p95_deg": float(np.percentile(a, 95)),
            "max_deg": float(a.max())}


def judged(pixels: int, size) -> bool:
    """Whether a view with ``pixels`` comparable pixels out of ``size`` is judged."""
    return pixels >= MIN_VIEW_SHARE * size[0] * size[1]


def view_failures(mean: float, p95: float, mean_limit: float, p95_limit: float) -> list[str]:
    """The pass rule, one place: the criteria a judged view fails (empty: it passes)."""
    out = []
    if not mean <= mean_limit:
        out.append(f"mean {mean:.2f} deg > {mean_limit:g}")
    if not p95 <= p95_limit:
        out.append(f"p95 {p95:.2f} deg > {p95_limit:g}")
    return out


def world_points(camera, eye_distance, rays) -> np.ndarray:
    """(H, W, 3) float64 world points of a depth buffer (eye distance along -z)."""
    forward = -camera.view[2, :3].astype(np.float64)
    cos = np.asarray(rays, np.float64) @ forward
    return np.asarray(camera.position, np.float64) + rays * (eye_distance / cos)[..., None]


def pixel_coords(camera, points, size) -> tuple[np.ndarray, np.ndarray]:
    """(row, column) pixel-index coordinates (centres at integers) of world points (..., 3)."""
    w, h = size
    m = camera.proj.astype(np.float64) @ camera.view.astype(np.float64)
    flat = np.asarray(points, np.float64).reshape(-1, 3)
    clip = flat @ m[[0, 1, 3], :3].T + m[[0, 1, 3], 3]  # x, y and w of clip space (one BLAS call)
    shape = np.shape(points)[:-1]
    row = ((1 - clip[:, 1] / clip[:, 2]) / 2 * h - 0.5).reshape(shape)
    col = ((clip[:, 0] / clip[:, 2] + 1) / 2 * w - 0.5).reshape(shape)
    return row, col


def _sample(image, row, col) -> np.ndarray:
    """Bilinear samples of ``image`` (H, W) or (H, W, C) at fractional (row, col), coordinates
    clamped to the image (as ``scipy.ndimage.map_coordinates(order=1, mode="nearest")``)."""
    image = image[..., None] if image.ndim == 2 else image
    h, w = image.shape[:2]
    r = np.clip(row, 0.0, h - 1.0)
    c = np.clip(col, 0.0, w - 1.0)
    r0 = np.minimum(r.astype(np.intp), h - 1)
    c0 = np.minimum(c.astype(np.intp), w - 1)
    r1, c1 = np.minimum(r0 + 1, h - 1), np.minimum(c0 + 1, w - 1)
    fr, fc = (r - r0)[..., None], (c - c0)[..., None]
    top = image[r0, c0] * (1 - fc) + image[r0, c1] * fc
    bottom = image[r1, c0] * (1 - fc) + image[r1, c1] * fc
    return top * (1 - fr) + bottom * fr


def along_low_normals(camera, size, low_normals, low_depth, high_normals, high_coverage, high_depth, rays,
                      *, tolerance: float, where=None):
    """The high-poly's render read where each low-poly pixel's normal ray meets the high-poly.

    The low point L (from ``low_depth``) with unit normal n reaches the high-poly at
    L + t n; t starts at the view ray's offset (H - L).n and is refined by reading the
    high-poly's world points back at the projection of L + t n, :data:`NORMAL_RAY_STEPS`
    times. Returns (normals (H, W, 3), found (H, W) bool): found where the last point read
    back is within ``tolerance`` (world units) of L + t n and fully covered (elsewhere the
    point is hidden in this view or off the high-poly). ``where`` (H, W) bool, optional:
    the pixels to follow (others are not found), e.g. those the low-poly covers.
    """
    rays = np.asarray(rays, np.float64)
    h, w = rays.shape[:2]
    sel = np.flatnonzero(where) if where is not None else np.arange(h * w)
    high = world_points(camera, high_depth, rays)  # the whole frame: read back anywhere
    ray = rays.reshape(-1, 3)[sel]
    low = world_points(camera, np.asarray(low_depth).reshape(-1)[sel], ray)
    n = unit(np.asarray(low_normals).reshape(-1, 3)[sel]).astype(np.float64)
    t = ((high.reshape(-1, 3)[sel] - low) * n).sum(-1)
    for _ in range(NORMAL_RAY_STEPS):
        row, col = pixel_coords(camera, low + t[..., None] * n, size)
        t = ((_sample(high, row, col) - low) * n).sum(-1)
    target = low + t[..., None] * n
    row, col = pixel_coords(camera, target, size)
    # the points, coverage and normals read at the same place: one bilinear pass
    read = _sample(np.concatenate([high, np.asarray(high_coverage, np.float64)[..., None],
                                   np.asarray(high_normals, np.float64)], -1), row, col)
    normals = np.zeros((h * w, 3), np.float32)
    found = np.zeros(h * w, bool)
    normals[sel] = read[:, 4:7]
    found[sel] = (np.linalg.norm(read[:, :3] - target, axis=-1) <= tolerance) & (read[:, 3] >= 0.999)
    return normals.reshape(h, w, 3), found.reshape(h, w)


def texel_footprint_px(uv, mask, map_shape) -> float:
    """Median size in pixels of one texel of a (H, W) map over the ``mask``ed pixels of a UV render."""
    h, w = map_shape[:2]
    t = np.asarray(uv[..., :2], np.float64) * (w, h)
    du, dv = np.gradient(t, axis=1), np.gradient(t, axis=0)
    texels_per_px2 = np.abs(du[..., 0] * dv[..., 1] - du[..., 1] * dv[..., 0])[mask]
    texels_per_px2 = texels_per_px2[np.isfinite(texels_per_px2) & (texels_per_px2 > 0)]
    if texels_per_px2.size == 0:
        return 1.0
    return float(1.0 / np.sqrt(np.median(texels_per_px2)))


def lowpass(normals, covered, sigma_px: float) -> np.ndarray:
    """Normals averaged with a Gaussian of ``sigma_px`` over the ``covered`` pixels only
    (normalised convolution: nothing bleeds in from the background), then unit."""
    from scipy import ndimage

    if not sigma_px > 0:
        return unit(normals)
    m = covered.astype(np.float32)
    weight = ndimage.gaussian_filter(m, sigma_px)
    out = np.stack([ndimage.gaussian_filter(normals[..., i] * m, sigma_px) for i in range(3)], -1)
    return unit(out / np.maximum(weight, 1e-6)[..., None])
