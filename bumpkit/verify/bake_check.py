"""Verification of a high-poly bake: does the low-poly with its baked map shade like the high-poly?

Two renders of world-space shading normals from several views, same camera and light,
are compared per pixel (:mod:`bumpkit.render.surface`, ``output="normal"``):

(a) the *high-poly* with its own interpolated vertex normals (what the bake encodes);
(b) the *low-poly* shaded through the baked normal map with its tangent frames, as an
    engine would draw it.

When the map was baked in the frame the low-poly is shaded with and decoded with the
right green convention, the two agree to a fraction of a degree away from silhouettes.
A wrong green convention, a flipped handedness w, or a map baked in another tangent
basis (the "unsynced" workflow) rotate (b) against (a) by degrees to tens of degrees.

What a map of its size can hold is compared (:mod:`bumpkit.verify.compare`): the
high-poly is read where the low-poly's normal rays meet it (as the bake's rays do, not
where the view ray does: parallax is no map's to hold), and both buffers are low-passed
to one texel's footprint (sub-texel relief is no map's to hold either).

Masks (:func:`bumpkit.verify.compare.base_mask`): both renders cover the pixel, 2 px
inside silhouettes, not at grazing angles, the two depths agree to :data:`DEPTH_SHARE`
of the bounding-box diagonal (elsewhere one occludes what the other shows), away from
depth discontinuities, and the low-poly's normal ray reaches a high-poly point this
view shows.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..io.meshio import load_mesh
from ..io.outputs import check_output
from ..mesh.geometry import vertex_normals
from ..mesh.model import MeshArrays
from ..mesh.scene import scene_arrays
from ..bake.projection import averaged_directions
from ..mesh.tangents.primitive import primitive_tangents
from ..progress import report
from ..render.camera import frame_bounds
from ..render.context import get_context
from ..render.defaults import DEFAULT_VERIFY_SIZE, DEFAULT_VERIFY_VIEWS
from ..render.materials import Material
from ..render.pipeline import make_scene
from ..render.targets import check_size
from .compare import (
    ViewStats,
    MIN_VIEW_SHARE,
    along_low_normals,
    angle_stats,
    angles_deg,
    base_mask,
    depth_edges,
    judged,
    lowpass,
    render_normals,
    texel_footprint_px,
    view_failures,
    view_rays,
)
from .height_check import choose_views
from .report_files import write_report_folder
from .sources import mesh_normal_texture, read_normal_map

#: a view passes when its mean angle <= MEAN_DEG and its 95th percentile <= P95_DEG
MEAN_DEG = 1.0
P95_DEG = 3.0
#: depths of the two renders must agree to this share of the diagonal
DEPTH_SHARE = 0.02
#: a jump of this share of the diagonal between neighbouring pixels is a depth edge
EDGE_SHARE = 0.01
#: a normal ray's end read back from the high-poly's depth must lie this close (share of the diagonal)
NORMAL_RAY_SHARE = 0.002


@dataclass
class BakeView(ViewStats):
    angles: np.ndarray = field(repr=False, default=None)
    #: the low-pass applied to both buffers: one texel's footprint in this view, in pixels
    sigma_px: float = 0.0
    images: dict = field(default_factory=dict, repr=False)
    failed: list = field(default_factory=list)

    def stats(self) -> dict:
        return {**super().stats(), "lowpass_px": round(self.sigma_px, 3), "failed": self.failed}


@dataclass
class BakeVerifyResult:
    views: list
    mean_threshold: float
    p95_threshold: float
    seconds: float = 0.0
    maps: dict = field(default_factory=dict, repr=False)

    @property
    def threshold(self) -> float:
        """The contact sheet's error scale (:mod:`bumpkit.render.contact`)."""
        return self.mean_threshold

    @property
    def passed(self) -> bool:
        judged_views = [v for v in self.views if v.judged]
        return bool(judged_views) and not any(v.failed for v in judged_views)

    @property
    def pooled(self) -> dict:
        return angle_stats(np.concatenate([v.angles for v in self.views if v.angles is not None and v.angles.size]
                                          or [np.zeros(0, np.float32)]))

    def report(self, **extra) -> dict:
        return {"passed": self.passed, "mean_threshold_deg": self.mean_threshold,
                "p95_threshold_deg": self.p95_threshold,
                "criterion": (f"every judged view (>= {MIN_VIEW_SHARE:.0%} of its pixels comparable): "
                              "mean <= mean threshold and p95 <= p95 threshold, after reading the high-poly "
                              "along the low-poly's normal rays and low-passing both to one texel"),
                "overall": self.pooled, "views": [v.stats() for v in self.views],
                "seconds": round(self.seconds, 3), **extra}


def compare_views(camera, size, low_map, low_geom, high, diagonal: float, map_shape, uv, projection=None):
    """(angles (H, W) degrees, mask (H, W) bool, images dict) for one view.

    low_map, low_geom, high : (normals, coverage, eye distance) of the low-poly with its map,
    the low-poly without it, and the high-poly; uv : the low-poly's UV render.
    The high-poly is read along the low-poly's normal rays and both buffers are
    low-passed to one texel (:mod:`bumpkit.verify.compare`). projection : (H, W, 3) the
    directions the bake cast along, rendered (its averaged normals), or None: the low-poly's normals.
    """
    (nb, cb, db), (ng, cg, dg), (nh, ch, dh) = low_map, low_geom, high
    rays = view_rays(camera, size)
    covered = (cb >= 1.0) & (ch >= 1.0) & (cg >= 1.0)
    mask = base_mask((cb, ch, cg), ng, rays)
    mask &= np.abs(db - dh) <= DEPTH_SHARE * diagonal
    mask &= ~depth_edges(db, covered, EDGE_SHARE * diagonal)
    reference, found = along_low_normals(camera, size, ng if projection is None else projection, dg, nh, ch, dh,
                                         rays,
                                         tolerance=NORMAL_RAY_SHARE * diagonal, where=covered)
    mask &= found
    sigma = max(1.0, texel_footprint_px(uv, mask, map_shape)) if mask.any() else 1.0
    bump, disp = lowpass(nb, covered, sigma), lowpass(reference, covered & found, sigma)
    angles = angles_deg(bump, disp)
    return angles, mask, {"bump": bump, "disp": disp, "covered": covered, "sigma_px": sigma}


def verify_bake(low, normal_map, high, *, convention: str = "opengl", n_views: int = DEFAULT_VERIFY_VIEWS,
                size=(DEFAULT_VERIFY_SIZE, DEFAULT_VERIFY_SIZE), views=None, mean_threshold: float = MEAN_DEG,
                p95_threshold: float = P95_DEG, ctx=None, progress=None, where: str = "LOW",
                keep_images: bool = False, projection: str = "averaged") -> BakeVerifyResult:
    """Compare the low-poly shaded with its baked map against the high-poly.

    Parameters
    ----------
    low : MeshArrays with positions, triangles, normals, uvs (v-up) and tangents (glTF w):
        the frames the map is decoded with
    normal_map : (H, W, 3) image (uint8/uint16, or float in [0, 1]), in ``convention``
    high : MeshArrays with positions, triangles and normals
    n_views / views : views around the mesh (:func:`bumpkit.verify.height_check.choose_views`),
        or explicit (azimuth, elevation) pairs
    size : (width, height) of each render
    mean_threshold, p95_threshold : a judged view passes when both hold
    progress : callable(done_views, total_views), optional
    keep_images : keep per-view buffers for :func:`bumpkit.render.contact.write_contact_sheet`
    projection : the directions the bake cast along (:mod:`bumpkit.bake.projection`): "averaged"
        (the bake's default) or "mesh-normals"; the high-poly is read along them

    Returns
    -------
    BakeVerifyResult
    """

    t0 = time.perf_counter()
    size = check_size(size)
    if low.uvs is None or low.tangents is None or low.normals is None:
        raise InputError(f"{where}: needs UVs, normals and tangents to be shaded with a normal map")
    if high.normals is None:
        raise InputError("HIGH: needs vertex normals")
    ctx = ctx or get_context()
    lo = np.minimum(low.positions.min(0), high.positions.min(0))
    hi = np.maximum(low.positions.max(0), high.positions.max(0))
    bounds = np.stack([lo, hi])
    diagonal = float(np.linalg.norm(hi - lo))
    scenes = {
        "map": make_scene(ctx, low,
                          Material(normal_map=normal_map, normal_convention=convention, normal_frame="mikktspace"),
                          mipmaps=False, name=where),
        "geom": make_scene(ctx, low, Material(), mipmaps=False, name=where),
        "high": make_scene(ctx, high, Material(), mipmaps=False, name="HIGH"),
    }
    if projection == "averaged":
        directions = averaged_directions(low.positions, low.normals)
        if not np.array_equal(directions, np.asarray(low.normals, np.float32)):  # hard edges: cast apart
            scenes["projection"] = make_scene(ctx, MeshArrays(low.positions, low.triangles, normals=directions),
                                              Material(), mipmaps=False, name=where)
    results = []
    try:
        angles_list = views if views is not None else choose_views(low.positions, low.triangles, int(n_views))
        if not angles_list:
            raise InputError("verification needs at least one view")
        for i, (az, el) in enumerate(angles_list):
            camera = frame_bounds(bounds, az, el, size[0] / size[1], name=f"view{i}")
            renders = [render_normals(scenes[k], camera, size) for k in ("map", "geom", "high")]
            uv = render_normals(scenes["geom"], camera, size, output="uv", depth=False)[0]
            cast = render_normals(scenes["projection"], camera, size)[0] if "projection" in scenes else None
            angles, mask, images = compare_views(camera, size, *renders, diagonal, np.shape(normal_map), uv,
                                                 projection=cast)
            sel = angles[mask]
            s = angle_stats(sel)
            view = BakeView(camera.name, float(az), float(el), s["pixels"], s["mean_deg"], s["p95_deg"],
                            s["max_deg"], judged(sel.size, size), sel, images["sigma_px"])
            if view.judged:
                view.failed = view_failures(view.mean, view.p95, float(mean_threshold), float(p95_threshold))
            if keep_images:
                view.images = {**images, "angle_map": angles, "mask": mask}
            results.append(view)
            report(progress, i + 1, len(angles_list))
    finally:
        for scene in scenes.values():
            scene.release()
    return BakeVerifyResult(results, float(mean_threshold), float(p95_threshold), time.perf_counter() - t0,
                            maps={"normal_map": normal_map})


def format_summary(data: dict) -> str:
    o = data["overall"]
    verdict = "PASS" if data["passed"] else "FAIL"
    judged = [v for v in data["views"] if v["judged"]] or data["views"]
    worst = max(judged, key=lambda v: v["mean_deg"] if v["pixels"] else float("inf"))
    return (f"bumpkit: verify bake {verdict}: mean {o['mean_deg']:.2f} deg, p95 {o['p95_deg']:.2f} deg, "
            f"max {o['max_deg']:.1f} deg over {o['pixels']} px; worst view {worst['view']} mean "
            f"{worst['mean_deg']:.2f} deg, p95 {worst['p95_deg']:.2f} deg (thresholds "
            f"{data['mean_threshold_deg']:g} / {data['p95_threshold_deg']:g} deg) [{data['seconds']:.1f} s]")


def _merged(mesh_file, where, *, tangents: str | None):
    """The file's scene in world space as one MeshArrays (:func:`bumpkit.mesh.scene.scene_arrays`);
    tangents: None = not needed, "file" = the file's or MikkTSpace where it has none, or a method
    to recompute them with."""
    placed = {inst.primitive for inst in mesh_file.instances}
    prims = []
    for i, prim in enumerate(mesh_file.primitives):
        w = where + (f" primitive {i}" if len(mesh_file.primitives) > 1 else "")
        if i in placed and tangents is not None and (tangents != "file" or prim.tangents is None):
            method = "mikktspace" if tangents == "file" else tangents
            if prim.uvs is None:  # a bake's map lies on LOW's UVs: a LOW without them is the wrong file
                raise InputError(f"{w}: has no texture coordinates, so no baked map lies on it "
                                 "(check the LOW the map was baked on, e.g. the bake's --glb)")
            prim, _ = primitive_tangents(prim, method=method, allow_unwrap=False, where=w)
        if prim.normals is None:
            prim = replace(prim, normals=vertex_normals(prim.positions, prim.triangles))
        if tangents is None:
            prim = replace(prim, uvs=None, uvs1=None, tangents=None, colors=None)
        prims.append(prim)
    sc = scene_arrays(mesh_file, primitives=prims, where=where)
    return sc.mesh_arrays()


def run_bake_verification(low_path, normal_map_path, high_path, *, convention: str | None = None,
                          tangents: str = "file", n_views: int = DEFAULT_VERIFY_VIEWS,
                          size=(DEFAULT_VERIFY_SIZE,) * 2, report_dir=None, force: bool = False,
                          progress=None, allow_external: bool = False) -> dict:
    """Load LOW, its baked normal map and HIGH, verify; with ``report_dir`` write report.json and
    contact_sheet.png; return the report.

    ``normal_map_path`` None: LOW's glTF normal texture. ``convention`` None: the one the map's
    ``bumpkit:normals`` record names (:mod:`bumpkit.io.mapmeta`), else opengl; one that
    disagrees with the record is used and said in ``notices``. ``allow_external`` lets the
    meshes refer to files outside their folders (:mod:`bumpkit.io.uris`)."""
    from pathlib import Path

    inputs = [Path(low_path), Path(high_path)] + ([Path(normal_map_path)] if normal_map_path else [])
    if report_dir is not None:
        report_dir = Path(report_dir)
        if report_dir.exists() and not report_dir.is_dir():
            raise InputError(f"{report_dir}: exists and is not a directory")
        if report_dir.is_dir():
            for name in ("report.json", "contact_sheet.png"):
                check_output(report_dir / name, force=force, inputs=inputs)
    low_file = load_mesh(low_path, allow_external=allow_external)
    notices = []
    if normal_map_path is not None:
        nmap, record = read_normal_map(normal_map_path)
        label = str(normal_map_path)
    else:
        found = mesh_normal_texture(low_file)
        if found is None:
            raise InputError(f"{low_path}: has no normal texture to check against HIGH; give the baked map")
        nmap, record, label = found["image"], found["record"], found["label"]
    if nmap.ndim != 3 or nmap.shape[2] < 3:
        raise InputError(f"{label}: a normal map needs three channels, got shape {nmap.shape}")
    recorded = (record or {}).get("convention")
    if convention is None:
        convention = recorded or "opengl"
    elif recorded is not None and recorded != convention:
        notices.append(f"warning: {label} records the {recorded} convention; checked as {convention} as asked")
    low = _merged(low_file, str(low_path), tangents=tangents)
    high = _merged(load_mesh(high_path, allow_external=allow_external), str(high_path), tangents=None)
    result = verify_bake(low, nmap[..., :3], high, convention=convention, n_views=n_views, size=size,
                         progress=progress, where=str(low_path), keep_images=report_dir is not None)
    data = result.report(low=str(low_path), normal_map=label, high=str(high_path),
                         convention=convention, tangents=tangents, size=list(size), notices=notices)
    if report_dir is not None:
        write_report_folder(report_dir, result, data, force=force, inputs=inputs)
    return data
