"""Verification: does a normal map with its tangent frames shade like the relief it stands for?

Two renders of world-space normals from several views are compared per pixel:

(a) the *reference*: the mesh displaced along its normals by the height map x scale
    (:mod:`bumpkit.render.displace`), tessellated to a vertex per texel, with the
    displaced surface's normals recomputed from its partial derivatives. It uses
    positions, normals and UVs only: no tangents and no normal map. By default
    (``compare="surface"``) these normals are drawn at the undisplaced points they
    belong to, so each pixel compares the same surface point; ``"displaced"``
    draws the moved geometry (then parallax and self-occlusion add differences
    that are not the maps' fault; the masks below remove the worst of them).
(b) the *bump* render: the undisplaced mesh shaded through the normal map with its
    tangent frames (:mod:`bumpkit.render.surface`), exactly as an engine would.

When the normal map, its green convention and the tangents are right, the two
agree to a fraction of a degree wherever the UV layout is close to uniform scale
(a tangent-space normal map cannot encode UV stretch). A wrong green convention,
a flipped handedness w on mirrored UVs or tangents from another UV set rotate (b)
against (a) by tens of degrees.

Making the comparison fair:

- Density: the displaced mesh carries one vertex per texel (tessellation plus CPU
  splitting), so it resolves the map as finely as the normal map does.
- Filtering: both renders sample level 0 bilinearly (no mipmaps, no anisotropy,
  no MSAA), and the default normal map is made from the same height with the same
  central difference the displacement pass uses, at the physical scale that
  matches it (``height_range = scale``, ``texel_size`` = world size of a texel),
  kept in float (no 8-bit quantisation).
- Masks: pixels are compared only where both renders cover the surface, away from
  silhouettes (2 px erosion), away from depth discontinuities, where the two
  depths agree (the displaced relief can hide or reveal other parts), not at
  grazing view angles (|N.V| < 0.25) and not on triangles with degenerate UVs.
"""

from __future__ import annotations


import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..progress import report as report_progress
from ..render.defaults import DEFAULT_THRESHOLD_DEG, DEFAULT_VERIFY_SIZE, DEFAULT_VERIFY_VIEWS
from ..maps.mips import downsample
from ..maps.normalmap import height_to_normal, unit_height
from ..render.camera import frame_bounds, orbit_views
from ..render.context import get_context
from ..render.displace import displaced_bounds, texels_per_unit
from .relief import bounded_scales, masked_pixels, uv_distortion, uv_mask
from ..render.materials import Material
from ..mesh.model import MeshArrays
from ..mesh.scene import PlacedScene
from ..render.pipeline import encode_srgb8, make_scene, place_all, render_scene
from ..render.targets import check_size
from .compare import (
    ViewStats,
    MIN_VIEW_SHARE,
    angle_stats,
    angles_deg,
    base_mask,
    depth_edges,
    judged as view_judged,
    render_normals,
    view_failures,
    view_rays,
)

#: angle (degrees) whose share of pixels the report gives
OVER_DEG = 5.0
#: default displacement: the scale at which the 99th percentile of the relief's slope
#: tilts the normal by this much (degrees) -- strong enough that a wrong convention or
#: frame shows, gentle enough that UV stretch and skew (which a tangent-space normal map
#: cannot encode) stay well under the threshold
DEFAULT_TILT_DEG = 25.0
DEFAULT_SCALE_FRACTION = 0.005  # of the bounding-box diagonal, for a perfectly flat map
SHEET_PX = 256
COMPARE_MODES = ("surface", "displaced")
DEFAULT_COMPARE = "surface"


@dataclass
class ViewResult(ViewStats):
    """Per-view statistics (degrees) and, optionally, the images behind them."""

    share_over_5: float = float("nan")
    images: dict = field(default_factory=dict, repr=False)
    #: where this view's errors over twice the threshold sit in the normal map (texel box)
    region: dict | None = None

    def failed(self, threshold: float) -> list[str]:
        """The criteria this view fails (empty: it passes, or is not judged)."""
        if not self.judged:
            return []
        return view_failures(self.mean, self.p95, threshold, 2.0 * threshold)

    def stats(self, threshold: float | None = None) -> dict:
        out = {**super().stats(), "share_over_5deg": self.share_over_5, "error_region": self.region}
        if threshold is not None:
            out["failed"] = self.failed(threshold)
        return out


@dataclass
class VerifyResult:
    views: list[ViewResult]
    scale: float
    texels_per_unit: float
    threshold: float
    seconds: float = 0.0
    maps: dict = field(default_factory=dict, repr=False)
    #: where the reference relief was bounded (bumpkit.verify.relief), or None
    relief: dict | None = None
    #: how far the UV layout is from conformal (bumpkit.verify.relief.uv_distortion)
    uv_distortion: dict | None = None

    @property
    def pooled(self) -> dict:
        angles = [v.images["angles"] for v in self.views if "angles" in v.images]
        if not angles:
            return {}
        a = np.concatenate(angles)
        return _stats(a)

    @property
    def passed(self) -> bool:
        judged = [v for v in self.views if v.judged]
        return bool(judged) and not any(v.failed(self.threshold) for v in judged)


def _stats(a: np.ndarray) -> dict:
    """:func:`angle_stats` and the share of pixels over OVER_DEG."""
    return {**angle_stats(a), "share_over_5deg": float((a > OVER_DEG).mean()) if a.size else float("nan")}


def _height01(height: np.ndarray, name: str = "height map") -> np.ndarray:
    h = np.asarray(height)
    return unit_height(h[..., 0] if h.ndim == 3 else h, name=name)


def default_scale(height: np.ndarray, texels_per_unit: float, diagonal: float) -> float:
    """World displacement of height 1.0 that tilts the 99th-percentile slope by DEFAULT_TILT_DEG."""
    h = _height01(height).astype(np.float64)
    gx = (np.roll(h, -1, 1) - np.roll(h, 1, 1)) * 0.5
    gy = (np.roll(h, -1, 0) - np.roll(h, 1, 0)) * 0.5
    slope = np.hypot(gx, gy) * float(texels_per_unit)  # height units per world unit
    p99 = float(np.percentile(slope, 99))
    if not p99 > 0:
        return DEFAULT_SCALE_FRACTION * float(diagonal)
    return float(np.tan(np.radians(DEFAULT_TILT_DEG)) / p99)


def matching_normal_map(height: np.ndarray, scale: float, texels_per_unit: float) -> np.ndarray:
    """The normal map that displacement by ``height x scale`` stands for, encoded in [0, 1] float.

    (H, W) height -> (H, W, 3) float32, OpenGL convention; central differences with wrap
    edges (the kernel the displacement pass uses), physical scale: height range = scale,
    texel size = 1 / texels_per_unit.
    """

    n = height_to_normal(_height01(height), kernel="central", height_range=float(scale),
                         texel_size=1.0 / float(texels_per_unit), edge="wrap", convention="opengl", blur=0.0)
    return (n * 0.5 + 0.5).astype(np.float32)


def _facing(positions, triangles) -> tuple[np.ndarray, np.ndarray] | None:
    """(area-weighted sum of n n^T (3, 3), sum of the faces' area vectors x 2 (3,)), or None
    when every face is degenerate."""
    p = np.asarray(positions, np.float64)[triangles]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])  # area-weighted face normals x 2
    area = np.linalg.norm(cross, axis=1)
    ok = area > 0
    if not ok.any():
        return None
    unit = cross[ok] / area[ok, None]
    return (unit * area[ok, None]).T @ unit, cross[ok].sum(axis=0)


def choose_views(positions, triangles, n: int, *, elevation_deg: float = 20.0,
                 flat_share: float = 0.8, cone_deg: float = 35.0, placed=None) -> list[tuple[float, float]]:
    """``n`` (azimuth, elevation) views: an orbit around +Y, or, for a mostly flat mesh, a ring
    around the side its faces point to (an orbit would see a flat asset edge-on).

    Flatness: the largest eigenvalue of the area-weighted sum of n n^T over the faces holds
    at least ``flat_share`` of the trace. With ``placed`` (a
    :class:`bumpkit.mesh.scene.PlacedScene` whose meshes ``positions`` and ``triangles``
    are), the faces of every placement count, each turned by its placement's rotation.
    """

    if placed is None:
        facing = _facing(positions, triangles)
    else:
        groups = [placed.group(j) for j in range(len(placed.models))]
        parts = [(_facing(g["positions"], g["triangles"]), models[:, :3, :3])
                 for g, models in zip(groups, placed.models)]
        parts = [(f, r) for f, r in parts if f is not None]
        facing = None if not parts else (
            sum(np.einsum("kij,jl,kml->im", r, f[0], r) for f, r in parts),
            sum((r @ f[1]).sum(axis=0) for f, r in parts))
    if facing is None:
        return orbit_views(n, elevation_deg)
    m, total = facing
    w, v = np.linalg.eigh(m)
    if w[-1] < flat_share * w.sum():
        return orbit_views(n, elevation_deg)
    axis = v[:, -1]
    if total @ axis < 0:  # the side most faces point to
        axis = -axis
    helper = np.array([0.0, 1.0, 0.0]) if abs(axis[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    cone = np.radians(cone_deg)
    views = []
    for i in range(n):
        phi = 2 * np.pi * i / n
        d = np.cos(cone) * axis + np.sin(cone) * (np.cos(phi) * e1 + np.sin(phi) * e2)
        elevation = float(np.degrees(np.arcsin(np.clip(d[1], -1, 1))))
        azimuth = float(np.degrees(np.arctan2(d[0], d[2])))
        views.append((azimuth, float(np.clip(elevation, -89.0, 89.0))))
    return views


class _Uploader:
    """Uploads ``arrays`` with a material as the list of scenes that draw it: one scene, or
    with ``placed`` (a :class:`~bumpkit.mesh.scene.PlacedScene` whose meshes ``arrays``
    concatenates) one per placed mesh, drawn at all its placements in one instanced call.
    Every uploaded scene goes into ``owned`` (for the caller to release)."""

    def __init__(self, ctx, arrays, placed, owned: list, where: str):
        self.ctx, self.arrays, self.placed, self.owned, self.where = ctx, arrays, placed, owned, where

    def __call__(self, material, **kwargs) -> list:
        if self.placed is None:
            self.owned.append(make_scene(self.ctx, self.arrays, material, name=self.where, **kwargs))
            return [self.owned[-1]]
        if "target_size" in kwargs:  # as dense as the image of the whole scene shows
            kwargs["extent"] = float(np.linalg.norm(self.placed.bounds[1] - self.placed.bounds[0]))
        drawn = []
        for j, models in enumerate(self.placed.models):
            scene = make_scene(self.ctx, MeshArrays(**self.placed.group(j, self.arrays)), material,
                               name=self.where, **kwargs)
            self.owned.append(scene)
            drawn.append(scene if len(models) == 1 and np.array_equal(models[0], np.eye(4))
                         else place_all(scene, models))
        return drawn


def _error_region(angles, mask, uv, limit: float, map_shape) -> dict | None:
    """The texel box (5th..95th percentile) of the normal map holding the compared pixels
    whose error exceeds ``limit`` degrees, or None when there are none."""
    bad = mask & (angles > limit)
    n = int(bad.sum())
    if n == 0:
        return None
    h, w = map_shape[:2]
    u = np.mod(uv[bad][:, 0], 1.0) * w
    v = (1.0 - np.mod(uv[bad][:, 1], 1.0)) * h  # image rows from the top
    x0, x1 = np.percentile(u, [5, 95])
    y0, y1 = np.percentile(v, [5, 95])
    return {"pixels": n, "over_deg": float(limit), "texels_x": [int(x0), int(np.ceil(x1))],
            "texels_y": [int(y0), int(np.ceil(y1))], "map_size": [int(w), int(h)]}


def _render_uv(scene, camera, size) -> np.ndarray:
    return render_normals(scene, camera, size, depth=False, output="uv")[0][..., :2]


def _render_lit(scene, camera, size) -> np.ndarray:
    """A contact-sheet preview, at most SHEET_PX wide (displaced as densely as that shows).

    Antialiased by rendering 2 x 2 samples per pixel without MSAA and averaging them: Mesa
    llvmpipe's MSAA holds memory in proportion to the triangles drawn (2.3 GB for 20M placed
    triangles at 256 px, against 0.2 GB without)."""

    w, h = size
    k = min(1.0, SHEET_PX / max(w, h))
    small = (max(1, round(w * k)), max(1, round(h * k)))
    fine = render_scene(scene, [camera], (2 * small[0], 2 * small[1]), msaa=0)[0]
    return encode_srgb8(downsample(fine, (small[1], small[0]), filter="box"))


def compare_normals(bump, disp, geom, rays, depth_b, depth_d, cov_b, cov_d, cov_g, scale, *,
                    occlusion: bool = True) -> tuple:
    """(angles (H, W) float32 degrees, mask (H, W) bool) under the fairness masks.

    ``occlusion`` adds the depth masks (needed when the displaced geometry is drawn moved).
    """
    covered = (cov_b >= 1.0) & (cov_d >= 1.0) & (cov_g >= 1.0)
    mask = base_mask([cov_b, cov_d, cov_g], geom, rays)
    angles = angles_deg(bump, disp)
    if not occlusion:
        return angles, mask
    tol = 3.0 * abs(scale) + 1e-4 * np.nanmax(np.where(covered, depth_b, 0.0))
    mask &= np.abs(depth_d - depth_b) <= tol
    mask &= ~depth_edges(depth_b, covered, 8.0 * abs(scale) + 1e-3 * np.where(covered, depth_b, 0.0))
    return angles, mask


def verify_mesh(arrays, height, *, normal_map=None, convention: str = "opengl", scale: float | None = None,
                n_views: int = DEFAULT_VERIFY_VIEWS, size=(DEFAULT_VERIFY_SIZE, DEFAULT_VERIFY_SIZE),
                views=None, threshold: float = DEFAULT_THRESHOLD_DEG, compare: str = DEFAULT_COMPARE,
                relative: bool = True,
                keep_images: bool = True, lit_views: int | None = None, ctx=None,
                where: str = "mesh", progress=None) -> VerifyResult:
    """Compare bump-mapped normals with displaced-geometry normals.

    Parameters
    ----------
    arrays : bumpkit.render.pipeline.MeshArrays, or bumpkit.mesh.scene.PlacedScene
        With normals, uvs (v-up) and tangents (glTF w) -- the frames being checked. A
        PlacedScene (:func:`bumpkit.mesh.scene.scene_placements`) is verified as its
        world scene: each distinct mesh uploaded once and drawn at all its placements
        (GL instancing), the UV-space figures computed once per mesh and counted per
        placement.
    height : (H, W) uint8/uint16/float image in [0, 1]
    normal_map : (H, W, 3) image, optional
        The map being checked, in ``convention``; default: :func:`matching_normal_map`.
    scale : float, optional
        World displacement of height 1.0; default :func:`default_scale` (the relief's
        99th-percentile slope tilts normals by 25 degrees).
    n_views : int
        Views around the mesh (:func:`choose_views`), unless ``views`` (a list of
        (azimuth, elevation)) is given.
    size : (width, height) of each render
    threshold : float
        A view passes when its mean error <= threshold and its p95 <= 2 x threshold.
    relative : bool
        Scale the displacement by the local texel size over the mean
        (:func:`bumpkit.render.displace.local_texel_scale`): a tangent-space normal map
        holds slopes per texel, so on a UV layout whose scale varies (conformal layouts
        vary 10x) it stands for a relief that is higher where texels are larger. False:
        one world scale everywhere (then UV scale variation shows up as error).
    keep_images : bool
        Keep the per-view images (normals, angles, masks, lit renders) for the contact sheet.
    lit_views : int, optional
        With ``keep_images``, make lit renders for only the first ``lit_views`` views.
    compare : {"surface", "displaced"}
        "surface" (default): the reference normals are the displaced surface's, drawn at
        the undisplaced points they belong to, so both renders see the same surface
        point in each pixel. "displaced": the displaced geometry itself is drawn, and
        parallax (a pixel sees a point shifted by height x tan(view angle)) adds an
        error of order slope^2 x tan(angle) that has nothing to do with the maps.
    progress : callable, optional
        Called as ``progress(views_done, n_views)`` after each view (:mod:`bumpkit.progress`).

    Returns
    -------
    VerifyResult
    """

    t0 = time.perf_counter()
    size = check_size(size)
    if compare not in COMPARE_MODES:
        raise InputError(f"comparison {compare!r}: expected one of {', '.join(COMPARE_MODES)}")
    placed, weights = None, None
    if isinstance(arrays, PlacedScene):
        placed, weights, arrays = arrays, arrays.triangle_weights, arrays.arrays.mesh_arrays()
    if arrays.uvs is None:
        raise InputError(f"{where}: has no texture coordinates; verification needs the UVs the maps use")
    if arrays.tangents is None:
        raise InputError(f"{where}: has no tangents to verify")
    h01 = _height01(height)
    bounds = placed.bounds if placed is not None else np.stack([arrays.positions.min(0), arrays.positions.max(0)])
    diagonal = float(np.linalg.norm(bounds[1] - bounds[0]))
    tpu = texels_per_unit(arrays.positions, arrays.uvs, arrays.triangles, h01.shape, weights)
    if scale is None:
        scale = default_scale(h01, tpu, diagonal)
    if not np.isfinite(scale) or scale == 0:
        raise InputError(f"displacement scale {scale}: must be finite and non-zero")
    if normal_map is None:
        normal_map, convention = matching_normal_map(h01, scale, tpu), "opengl"
    else:
        nh, nw = np.shape(normal_map)[:2]
        hh, hw = h01.shape
        # both are sampled by UV, so sizes may differ, but not the texel grid's aspect
        if abs(nw / nh - hw / hh) > 1e-6:
            raise InputError(f"normal map is {nw}x{nh} but the height map is {hw}x{hh}: "
                             "they cannot describe the same texels")
    bad_uv = None
    relief = None
    if relative:
        # the relief a map stands for grows with the local texel size: bound it (verify.relief)
        scales, bad, relief = bounded_scales(arrays.positions, arrays.uvs, arrays.triangles, h01, float(scale), tpu,
                                             weights=weights, diagonal=diagonal)
        arrays = replace(arrays, scales=scales)
        if bad.any():
            bad_uv = uv_mask(arrays.uvs, arrays.triangles, bad)
    ctx = ctx or get_context()
    owned: list = []  # the uploaded scenes (the placed ones share their GPU objects)
    upload = _Uploader(ctx, arrays, placed, owned, where)
    results = []
    try:
        displaced = Material(height_map=h01, displace_scale=float(scale), displace_relative=relative)
        scenes = {
            "bump": upload(Material(normal_map=normal_map, normal_convention=convention), mipmaps=False),
            "disp": upload(displaced, mipmaps=False, subdivide=(compare == "displaced")),
            "geom": upload(Material(), mipmaps=False),
        }
        angles_list = views if views is not None else choose_views(arrays.positions, arrays.triangles,
                                                                    int(n_views), placed=placed)
        if not angles_list:
            raise InputError("verification needs at least one view")
        disp_bounds = displaced_bounds(bounds, displaced)  # the scene's exact box, grown by the relief
        for i, (az, el) in enumerate(angles_list):
            camera = frame_bounds(disp_bounds, az, el, size[0] / size[1], name=f"view{i}")
            moved = compare == "displaced"
            nb, cb, db = render_normals(scenes["bump"], camera, size, depth=moved)
            nd, cd, dd = render_normals(scenes["disp"], camera, size, move=moved, depth=moved)
            ng, cg, _ = render_normals(scenes["geom"], camera, size, depth=False)
            rays = view_rays(camera, size)
            angles, mask = compare_normals(nb, nd, ng, rays, db, dd, cb, cd, cg, scale,
                                           occlusion=(compare == "displaced"))
            uv_image = None
            if bad_uv is not None:  # where the map cannot be represented: left out
                uv_image = _render_uv(scenes["bump"], camera, size)
                mask &= ~masked_pixels(bad_uv, uv_image)
            sel = angles[mask]
            s = _stats(sel)
            view = ViewResult(camera.name, float(az), float(el), s["pixels"], s["mean_deg"], s["p95_deg"],
                              s["max_deg"], judged=view_judged(s["pixels"], size), share_over_5=s["share_over_5deg"])
            if view.failed(float(threshold)):
                view.region = _error_region(angles, mask, uv_image if uv_image is not None
                                            else _render_uv(scenes["bump"], camera, size),
                                            2.0 * float(threshold), np.shape(normal_map))
            view.images["angles"] = sel
            if keep_images:
                view.images.update(angle_map=angles, mask=mask, bump=nb, disp=nd, covered=(cb > 0) | (cd > 0),
                                   camera=camera)
                if lit_views is None or i < lit_views:
                    view.images["bump_lit"] = _render_lit(scenes["bump"], camera, size)
                    if "disp_lit" not in scenes:  # the moved, densely tessellated geometry
                        scenes["disp_lit"] = upload(displaced, target_size=(SHEET_PX, SHEET_PX))
                    view.images["disp_lit"] = _render_lit(scenes["disp_lit"], camera, size)
            results.append(view)
            report_progress(progress, i + 1, len(angles_list))
    finally:
        for scene in owned:
            scene.release()
    result = VerifyResult(results, float(scale), tpu, float(threshold), time.perf_counter() - t0, relief=relief)
    result.uv_distortion = uv_distortion(arrays.positions, arrays.uvs, arrays.triangles, np.shape(normal_map),
                                         weights)
    result.maps = {"height": h01, "normal_map": normal_map}
    return result


def report_dict(result: VerifyResult, **extra) -> dict:
    """The JSON report: thresholds, pooled and per-view statistics, verdict."""
    return {
        "passed": bool(result.passed),
        "threshold_deg": result.threshold,
        "criterion": (f"every judged view (>= {MIN_VIEW_SHARE:.1%} of its pixels comparable): "
                      "mean <= threshold and p95 <= 2 x threshold"),
        "scale": result.scale,
        "texels_per_unit": result.texels_per_unit,
        "overall": result.pooled,
        "views": [v.stats(result.threshold) for v in result.views],
        "relief_bound": result.relief,
        "uv_distortion": result.uv_distortion,
        "seconds": result.seconds,
        **extra,
    }


def _num(value, spec: str) -> str:
    """``value`` formatted, or "n/a" for a statistic that is undefined (no pixels)."""
    return "n/a" if value is None or value != value else format(value, spec)


def format_summary(report: dict) -> str:
    """One line: the verdict and pooled figures; on a FAIL, each failing view with the
    criteria it fails and where in the normal map its worst errors are."""
    o = report.get("overall") or {}
    judged = [v for v in report["views"] if v["judged"]] or report["views"]
    worst = max(judged, key=lambda v: v["mean_deg"] if v["pixels"] and v["mean_deg"] is not None
                else float("inf"))
    verdict = report.get("verdict") or ("PASS" if report["passed"] else "FAIL")
    share = o.get("share_over_5deg")
    integrability = report.get("integrability")
    if integrability:
        verdict += (f" (convention: {integrability['verdict']}; curl {_num(integrability['curl_opengl'], '.2f')} "
                    f"as opengl, {_num(integrability['curl_directx'], '.2f')} as directx)")
    line = (f"bumpkit: verify {verdict}: mean {_num(o.get('mean_deg'), '.2f')} deg, "
            f"p95 {_num(o.get('p95_deg'), '.2f')} deg, max {_num(o.get('max_deg'), '.1f')} deg, "
            f"{_num(None if share is None else 100 * share, '.1f')}% of {o.get('pixels', 0)} px over "
            f"{OVER_DEG:g} deg")
    failing = [v for v in report["views"] if v.get("failed")]
    if failing:
        parts = []
        for v in failing:
            text = (f"{v['view']} (az {v['azimuth_deg']:.0f}, el {v['elevation_deg']:.0f}): "
                    f"{', '.join(v['failed'])}, "
                    f"{_num(None if v['share_over_5deg'] is None else 100 * v['share_over_5deg'], '.0f')}% "
                    f"over {OVER_DEG:g} deg")
            r = v.get("error_region")
            if r:
                text += (f", errors over {r['over_deg']:g} deg in map texels x {r['texels_x'][0]}..{r['texels_x'][1]}"
                         f" y {r['texels_y'][0]}..{r['texels_y'][1]}")
            parts.append(text)
        line += "; failed " + "; ".join(parts)
    elif not any(v["judged"] for v in report["views"]):
        line += "; no view had enough comparable pixels to judge"
    else:
        line += f"; worst view {worst['view']} mean {_num(worst['mean_deg'], '.2f')} deg"
    return line + f" (threshold {report['threshold_deg']:g} deg) [{report['seconds']:.1f} s]"
