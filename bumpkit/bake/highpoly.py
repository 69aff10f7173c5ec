"""Bake a high-poly mesh's detail into maps over a low-poly's UV atlas, in the low-poly's own frame.

For every texel of the low-poly's atlas, rays start on the low surface at
``samples`` sub-texel points (:mod:`bumpkit.bake.texels`) and travel along the
interpolated low-poly normal averaged over coincident positions (``projection``,
:mod:`bumpkit.bake.projection`), forwards up to ``ray_front`` and backwards up to
``ray_back`` (or from the cage -- a mesh, or LOW pushed out by ``cage_offset`` -- towards
the low surface and ``ray_back`` past it); the high-poly hit nearest to the low surface
wins (:mod:`bumpkit.bake.rays`). Each bake group (:mod:`bumpkit.bake.groups`: LOW and HIGH
parts matched by name) traces against its own HIGH parts only; a UDIM layout bakes one
tile per call (``udim``). At the hit:

- ``normal``: the high-poly's interpolated vertex normal, encoded in the low-poly's
  MikkTSpace frame -- the frame ``bumpkit tangents`` writes
  (:func:`bumpkit.mesh.tangents.primitive.primitive_tangents`) -- by the exact inverse of
  the per-pixel reconstruction (``encode`` in ``bumpkit/csrc/bake.c``), so the map is *synced*:
  decoded as glTF viewers, Blender, Unity and Unreal decode it, it gives the high-poly
  normal back, with no seam at mirrored UVs or chart borders.
- ``object-normal``: the same normal in object space.
- ``height``: the signed distance from the low surface to the hit along the ray
  (positive outwards).
- ``ao``: ambient occlusion of the high-poly at the hit (:mod:`bumpkit.bake.ao`).
- the map set of :mod:`bumpkit.bake.mapset` (curvature, thickness, position, bent normal,
  ID, vertex colour) and base colour (:mod:`bumpkit.bake.basecolor`); definitions in the
  README.

Samples are averaged per texel (tangent-space vectors, then normalised). A texel
none of whose rays hit is counted and left to the padding
(:mod:`bumpkit.bake.padding`), never filled with garbage.

The per-texel work runs in C, one call per band of rows (``bumpkit/csrc/bake.c``, with
the rasteriser in ``texels.c`` and Embree reached through ``rays.c``); this module
prepares the meshes, checks the options and pads and reports the result.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from .. import _native
from ..conventions import GREEN_SIGN
from ..errors import InputError
from ..progress import report
from ..maps.curvature import curvature_map
from ..mesh.model import ExtraAttribute, Primitive, validate_primitive
from ..mesh.scene import SceneArrays
from .basecolor import colour_sources, part_colours
from .groups import match_groups, placement_names
from .mapset import (ATTRIBUTE_MAPS, BACKGROUNDS, CURVATURE_DIAGONAL_SHARE, VECTOR_MAPS, high_attributes,  # noqa: F401
                     id_colours, id_parts)
from .scenes import (MAX_UV_DEPTH, LowScene, check_uv_depth, low_scene, low_udim_tiles, object_space_cage,  # noqa: F401
                     part_where, placed_scene, source_primitives)
from .projection import averaged_directions, cage_positions
from .ao import ORIGIN_LIFT, cosine_directions, mixed_seed
from .padding import pad_map
from .texels import sample_offsets
from ..mesh.geometry import repair_normals, vertex_normals
from ..mesh.tangents.primitive import primitive_tangents
from .rays import RayScene
from .extents import Extent, check_distances, extent_warnings, local_origin, robust_box
from .options import (
    AO_DIAGONAL_SHARE,
    DEFAULTS,
    RAY_BOX_FACTOR,
    RAY_DIAGONAL_SHARE,
    TRACE_ROWS,
    BakeOptions,
    check_options,
)

_CAGE = "_BUMPKIT_BAKE_CAGE"

@dataclass
class BakeResult:
    """Baked maps, row 0 = top, padded, and what the bake did.

    Attributes
    ----------
    normal : (H, W, 3) float32 unit tangent-space normals (y in ``convention``), or None
    object_normal : (H, W, 3) float32 unit object-space normals, or None
    height : (H, W) float32 signed distance low -> high along the ray, or None
    ao : (H, W) float32 in [0, 1] (1 = unoccluded), or None
    baked : (H, W) bool, texels with at least one ray hit
    covered : (H, W) bool, texels with at least one sample inside a chart
    low : the low-poly primitives with the normals and tangents the maps were baked in
    rays : ray samples (texel sub-samples inside a chart); missed_rays of them hit nothing
    traced_rays : rays handed to Embree (about one per sample, more past stacked layers; and the AO rays)
    warnings : what may be wrong with the maps; notes : what the bake did to its input (e.g. UVs
        moved by whole tiles)
    object_space : the space of ``object_normal``: "LOW" (LOW's own, when one matrix places all of
        it) or "world" (LOW's primitives placed by different matrices: the scene's space)
    groups : one dict per bake group: name, low and high part names, texels, missed_texels, rays,
        missed_rays, ray_front, ray_back
    extra : the other maps by name ("curvature", "thickness", "position", "bent-normal", "id",
        "vertex-color"): (H, W) or (H, W, 3) float32 in [0, 1] (bent-normal: unit tangent-space vectors)
    position_box : (2, 3) the world-space box ``position`` is normalised to (HIGH's bounds)
    curvature_distance, thickness_distance : the scales the two maps were made with
    id_parts : the ID map's parts (HIGH material or placement names), colour k for part k
    cage : LOW's primitives with the automatic cage's positions (in their own space), or None
    """

    normal: np.ndarray | None
    object_normal: np.ndarray | None
    height: np.ndarray | None
    ao: np.ndarray | None
    baked: np.ndarray
    covered: np.ndarray
    low: list
    options: BakeOptions
    ray_front: float
    ray_back: float
    ao_distance: float
    rays: int = 0
    traced_rays: int = 0
    missed_rays: int = 0
    missed_texels: int = 0
    overlapping_texels: int = 0
    seconds: float = 0.0
    warnings: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    object_space: str = "LOW"
    groups: list = field(default_factory=list)
    cage: list | None = None
    extra: dict = field(default_factory=dict)
    position_box: list | None = None
    curvature_distance: float | None = None
    thickness_distance: float | None = None
    id_parts: list = field(default_factory=list)

    @property
    def height_range(self) -> tuple[float, float]:
        """(lowest, highest) signed distance over the baked texels; (0, 0) without a height map."""
        if self.height is None or not self.baked.any():
            return (0.0, 0.0)
        h = self.height[self.baked]
        return (float(h.min()), float(h.max()))

    @property
    def miss_share(self) -> float:
        return self.missed_rays / self.rays if self.rays else 0.0


def prepare_low(low, *, tangents: str = DEFAULTS.tangents, unwrap: bool = DEFAULTS.unwrap, cage=None,
                name: str = "LOW") -> tuple[list[Primitive], list[np.ndarray] | None]:
    """The low-poly primitives with the frames the bake encodes in, and the cage at their vertices.

    Returns (primitives with normals and tangents, per-primitive (n, 3) cage positions or None).
    """

    prims, label = source_primitives(low, name)
    if not prims:
        raise InputError(f"{label}: empty mesh (no primitives)")
    cages = None
    if cage is not None:
        cages, cage_label = source_primitives(cage, "cage")
        if len(cages) != len(prims):
            raise InputError(f"{cage_label}: the cage has {len(cages)} primitives but {label} has {len(prims)}")
    out, cage_out = [], []
    for i, prim in enumerate(prims):
        where = part_where(label, i, len(prims))
        validate_primitive(prim, where=where)
        if prim.uvs is None and prim.uvs1 is None and not unwrap:
            raise InputError(f"{where}: has no UVs to bake into; unwrap it first (bumpkit.unwrap)",
                             option="unwrap", advice="to give it an xatlas atlas")
        if cages is not None:
            c = cages[i]
            cw = part_where(cage_label, i, len(cages))
            validate_primitive(c, where=cw)
            if c.n_vertices != prim.n_vertices or c.triangles.shape != prim.triangles.shape \
                    or not np.array_equal(c.triangles, prim.triangles):
                raise InputError(f"{cw}: the cage must have the topology of {where} "
                                 f"({c.n_vertices} vertices / {c.n_triangles} triangles against "
                                 f"{prim.n_vertices} / {prim.n_triangles}, same triangles)")
            prim = dataclasses.replace(prim, extra={**prim.extra, _CAGE: ExtraAttribute(
                np.asarray(c.positions, np.float32), "VEC3")})
        if tangents == "file":
            if prim.tangents is None:
                raise InputError(f"{where}: has no tangents of its own to bake in "
                                 "(bake in its MikkTSpace frame instead)")
            if prim.normals is None:
                raise InputError(f"{where}: has tangents but no normals")
            baked = prim
        else:
            baked, _ = primitive_tangents(prim, method=tangents, allow_unwrap=unwrap, where=where)
        if cages is not None:
            extra = dict(baked.extra)
            cage_out.append(extra.pop(_CAGE).data)
            baked = dataclasses.replace(baked, extra=extra)
        out.append(baked)
    return out, (cage_out if cages is not None else None)


def _highsource_primitives(high, name: str = "HIGH") -> tuple[list[Primitive], str]:
    """HIGH's primitives with unit vertex normals: the file's (repaired where NaN or zero), or
    area-weighted ones where it has none, computed per primitive in its own space."""
    prims, label = source_primitives(high, name)
    if not prims:
        raise InputError(f"{label}: empty mesh (no primitives)")
    with_normals = []
    for i, prim in enumerate(prims):
        validate_primitive(prim, where=part_where(label, i, len(prims)))
        if prim.normals is None:
            n = vertex_normals(prim.positions, prim.triangles)
        else:
            n, _ = repair_normals(prim.normals, prim.positions, prim.triangles)
        with_normals.append(dataclasses.replace(prim, normals=np.asarray(n, np.float32)))
    return with_normals, label


def default_ray_distance(low_box: np.ndarray, high_box: np.ndarray) -> float:
    """RAY_BOX_FACTOR x the largest difference between the two (2, 3) boxes' corners, and at
    least RAY_DIAGONAL_SHARE of the low-poly's diagonal (the boxes of :func:`robust_box`)."""
    (lo_min, lo_max), (hi_min, hi_max) = low_box, high_box
    with np.errstate(over="ignore", invalid="ignore"):  # past float32: infinite, refused by check_distances
        gap = float(max(np.abs(hi_min - lo_min).max(), np.abs(hi_max - lo_max).max()))
        diagonal = float(np.linalg.norm(lo_max - lo_min))
    return max(RAY_BOX_FACTOR * gap, RAY_DIAGONAL_SHARE * diagonal) or 1.0


def _group_extent(positions: np.ndarray, triangles: np.ndarray, used) -> Extent:
    """:func:`robust_box` of one bake group's LOW (its vertices ``used``, its ``triangles``)."""
    if isinstance(used, slice):
        return robust_box(positions, triangles)
    return robust_box(positions[used], np.searchsorted(used, triangles))


def _boxes_apart(a: np.ndarray, b: np.ndarray, margin: float) -> bool:
    """True when the (2, 3) bounding boxes a and b (min, max), grown by ``margin``, do not meet."""
    return bool(((a[0] - margin > b[1]) | (b[0] - margin > a[1])).any())


def bake_maps(low, high, options: BakeOptions = DEFAULTS, *, cage=None, progress=None,
              threads: int | None = None, udim: int | None = None) -> BakeResult:
    """Bake ``high``'s normals, height and occlusion into maps over ``low``'s UV atlas.

    Parameters
    ----------
    low : Primitive, list of Primitive, or MeshFile; the game mesh, with UVs (v-up)
    high : Primitive, list of Primitive, or MeshFile; the detailed mesh (vertex normals are
        computed where it has none)
    options : BakeOptions (see its fields; :data:`DEFAULTS`)
    cage : like ``low`` with the same vertices and triangles, optional: rays start on the cage
        and travel towards the low surface (then ``ray_back`` is how far past it they look)
    progress : callable(done_rows, total_rows), optional: texel rows baked
    threads : threads; default: ``BUMPKIT_THREADS`` if set, else the CPUs this process may use
        (the maps do not depend on it)
    udim : a UDIM tile number (1001 ...): bake the charts of that tile only, into [0, 1]
        (:func:`low_udim_tiles` lists a layout's tiles; each tile is padded on its own)

    Returns
    -------
    BakeResult (its ``low`` holds the primitives with the tangents the maps were baked in:
    write those, not the input, next to the maps)
    """

    t0 = time.perf_counter()
    opts = check_options(options)
    if cage is not None and (opts.cage_offset is not None or opts.cage_share is not None):
        raise InputError("a cage mesh and an automatic cage offset: give one")
    low_prims, cages = prepare_low(low, tangents=opts.tangents, unwrap=opts.unwrap, cage=cage)
    high_prims, high_label = _highsource_primitives(high)
    lowa, notes = low_scene(low, low_prims, cages, udim)
    origin = local_origin(robust_box(lowa.positions, lowa.triangles))
    if origin is not None:  # far from the origin for its size: LOW and HIGH in a frame centred on LOW
        lowa, notes = low_scene(low, low_prims, cages, udim, origin=origin)
    check_uv_depth(lowa.uvs, lowa.triangles, opts.size)
    match = match_groups(placement_names(low), placement_names(high), opts.match,
                         low_suffix=opts.low_suffix, high_suffix=opts.high_suffix)
    if not match.groups:
        raise InputError("no LOW part matches a HIGH part by name (" + "; ".join(match.warnings[:3])
                         + "): name the parts NAME_low / NAME_high, or bake every LOW from all of HIGH "
                         "(match none)", option="match", advice="none to bake every LOW from all of HIGH")
    overrides = {str(e[0]).lower(): (tuple(e) + (None,))[1:3] for e in opts.group_rays}
    unknown = sorted(set(overrides) - {g.name for g in match.groups})
    if unknown:
        raise InputError(f"bake group_rays: no bake group is named {unknown[0]!r} "
                         f"(groups: {', '.join(repr(g.name) for g in match.groups) or 'one, unnamed'})")
    workers = int(threads or 0)  # 0: the C kernels choose (bumpkit/csrc/bk.h)
    size = opts.size
    # channels: the maps in their order, those read from HIGH's vertices last (one block for the C)
    layout = [m for m in opts.maps if m not in ATTRIBUTE_MAPS] + [m for m in ATTRIBUTE_MAPS if m in opts.maps]
    widths = [3 if name in VECTOR_MAPS else 1 for name in layout]
    at = dict(zip(layout, np.cumsum([0] + widths[:-1]).tolist()))
    whole_high_bounds = None
    single = len(match.groups) == 1 and len(match.groups[0].low) == len(lowa.scene.placements)
    totals = {"rays": 0, "traced": 0, "missed": 0, "overlap": 0}
    image = hits = covered = None
    apart, warnings = [], []
    whole_high = placed_scene(high, high_prims, high_label, origin=origin)
    n_high = len(whole_high.placements)
    high_extent = robust_box(whole_high.positions, whole_high.triangles)
    hi_diag = high_extent.diagonal or 1.0
    ao_distance = float(opts.ao_distance) if opts.ao_distance is not None else AO_DIAGONAL_SHARE * hi_diag
    thickness_distance = float(opts.thickness_distance) if opts.thickness_distance is not None else ao_distance
    curvature_distance = (float(opts.curvature_distance) if opts.curvature_distance is not None
                          else CURVATURE_DIAGONAL_SHARE * hi_diag)
    check_distances(ao_distance=ao_distance, thickness_distance=thickness_distance,
                    curvature_distance=curvature_distance)
    id_of_placement, id_names = id_parts(high, high_prims, whole_high) if "id" in opts.maps else (None, [])
    sources = colour_sources(high, high_prims, high_label) if "base-color" in opts.maps else None
    whole_high_bounds = high_extent.box.astype(np.float64)
    occluders = (RayScene(whole_high.positions, whole_high.triangles, threads=workers)
                 if opts.ao_include_low and len(match.groups) > 1 and set(opts.maps) & {"ao", "bent-normal"}
                 else None)
    cage_world = None if lowa.cage is None else lowa.cage
    for gi, group in enumerate(match.groups):
        placed = (whole_high if len(group.high) == n_high
                  else placed_scene(high, high_prims, high_label, group.high, origin=origin))
        mask = None if single else np.isin(lowa.placement, np.asarray(group.low, np.int64))
        tri = lowa.triangles if mask is None else lowa.triangles[mask]
        used = slice(None) if mask is None and udim is None else np.unique(tri)
        g_front, g_back = overrides.get(group.name, (None, None))
        low_extent = _group_extent(lowa.positions, tri, used)
        g_high = high_extent if placed is whole_high else robust_box(placed.positions, placed.triangles)
        warnings.extend(w for w in extent_warnings(low_extent, g_high) if w not in warnings)
        front = g_front if g_front is not None else opts.ray_front
        front = float(front) if front is not None else default_ray_distance(low_extent.box, g_high.box)
        back = g_back if g_back is not None else opts.ray_back
        back = float(back) if back is not None else front
        check_distances(ray_front=front, ray_back=back)
        directions = None
        if opts.projection == "averaged":
            d = averaged_directions(lowa.positions[used], lowa.normals[used])
            if not np.array_equal(d.view(np.uint32), lowa.normals[used].view(np.uint32)):
                directions = np.array(lowa.normals, np.float32)
                directions[used] = d
        g_cage = lowa.cage
        if opts.cage_offset is not None or opts.cage_share is not None:
            p = lowa.positions[used]
            offset = opts.cage_offset if opts.cage_offset is not None else opts.cage_share * low_extent.diagonal
            if cage_world is None:
                cage_world = np.array(lowa.positions, np.float32)
            cage_world[used] = cage_positions(p, lowa.normals[used] if directions is None else directions[used],
                                              offset, where=source_primitives(low, "LOW")[1])
            g_cage = cage_world
        attributes = high_attributes(layout, placed, high_label,
                                      None if id_of_placement is None else
                                      id_of_placement[np.asarray(group.high if len(group.high) < n_high
                                                                 else range(n_high), np.int64)])
        traced = _trace_group(placed, lowa, tri, lowa.face_normals if mask is None else lowa.face_normals[mask],
                              opts, at, sum(widths), front, back, ao_distance, directions, g_cage, workers,
                              progress if len(match.groups) == 1 else None, attributes=attributes,
                              thickness_distance=thickness_distance, occluders=occluders)
        g_image, g_hits, g_covered, stats = traced
        if sources is not None:
            c = at["base-color"]
            g_image[..., c:c + 3] = _base_colour_group(placed, high_prims, sources, lowa, tri, mask, opts, front,
                                                       back, directions, g_cage, workers)
        for k in totals:
            totals[k] += stats[k]
        g_baked = g_hits > 0
        summary = {"name": group.name, "low": list(group.low_names), "high": list(group.high_names),
                   "texels": int(g_covered.sum()), "missed_texels": int((g_covered & ~g_baked).sum()),
                   "rays": stats["rays"], "missed_rays": stats["missed"], "ray_front": front, "ray_back": back}
        apart.append(_boxes_apart(low_extent.raw, g_high.raw, max(front, back)))  # every vertex's boxes
        if image is None:
            image, hits, covered, groups = g_image, g_hits, g_covered, [summary]
        else:
            # a texel goes to the group whose rays hit there (the first such), else stays the first covering one's
            take = g_covered & ~(hits > 0) & (g_baked | ~covered)
            totals["overlap"] += int((g_covered & covered).sum())
            image[take] = g_image[take]
            hits[take] = g_hits[take]
            covered |= g_covered
            groups.append(summary)
        if len(match.groups) > 1:
            report(progress, gi + 1, len(match.groups))
    hw = size * size
    hits, covered = hits.reshape(-1), covered.reshape(-1)
    image = image.reshape(hw, -1)
    baked = hits > 0
    shape2 = (size, size)
    baked2, covered2 = baked.reshape(shape2), covered.reshape(shape2)
    want = set(opts.maps)
    if "object-normal" in want and lowa.linear is not None and not np.array_equal(lowa.linear, np.eye(3)):
        # baked in world space; one matrix places all of LOW, so its object space is defined:
        # a world normal is L^-T n, so n is L^T times it (renormalised)
        c = at["object-normal"]
        block = image[:, c:c + 3][baked]
        back_n = block.astype(np.float64) @ lowa.linear
        back_n /= np.maximum(np.linalg.norm(back_n, axis=1, keepdims=True), 1e-30)
        image[np.flatnonzero(baked), c:c + 3] = back_n.astype(np.float32)
    if "position" in want:
        c = at["position"]
        lo, hi = whole_high_bounds
        span = np.where(hi > lo, hi - lo, 1.0)
        image[:, c:c + 3] = np.clip((image[:, c:c + 3] - lo) / span, 0.0, 1.0)
    if "curvature" in want:
        c = at["curvature"]
        image[:, c] = curvature_map(image[:, c], 1.0 / curvature_distance)  # range: a sphere of radius d
    padded = pad_map(image.reshape(size, size, -1), baked2, opts.padding,
                     np.array([b for name in layout for b in BACKGROUNDS[name]], np.float32), in_place=True)
    maps = {}
    for name, width in zip(layout, widths):
        c = at[name]
        maps[name] = np.ascontiguousarray(padded[..., c:c + width] if width == 3 else padded[..., c])
    missed_texels = int((covered & ~baked).sum())
    result = BakeResult(maps.get("normal"), maps.get("object-normal"), maps.get("height"), maps.get("ao"),
                        baked2, covered2, low_prims, opts, groups[0]["ray_front"], groups[0]["ray_back"],
                        ao_distance,
                        rays=totals["rays"], traced_rays=totals["traced"], missed_rays=totals["missed"],
                        missed_texels=missed_texels, overlapping_texels=totals["overlap"],
                        notes=notes + match.notes, object_space="LOW" if lowa.linear is not None else "world",
                        groups=groups if len(groups) > 1 or groups[0]["name"] else [],
                        extra={k: v for k, v in maps.items() if k not in ("normal", "object-normal", "height", "ao")},
                        position_box=(whole_high_bounds + (0.0 if origin is None else origin)).tolist()
                        if "position" in want else None,
                        curvature_distance=curvature_distance if "curvature" in want else None,
                        thickness_distance=thickness_distance if "thickness" in want else None,
                        id_parts=id_names)
    result.warnings.extend(match.warnings + warnings)
    if cage_world is not None and cage is None:
        result.cage = object_space_cage(low_prims, lowa, cage_world if origin is None else cage_world + origin)
    if totals["overlap"]:
        result.warnings.append(f"UV charts overlap: {totals['overlap']} texels lie in two or more "
                               "triangles and are baked from one of them only (mirrored or stacked charts)")
    if result.miss_share > opts.miss_warning:
        result.warnings.append(f"{100 * result.miss_share:.1f}% of the rays missed the high-poly "
                               f"(front {result.ray_front:.4g}, back {result.ray_back:.4g}); larger ray "
                               "distances may reach it")
    if not baked.any():
        if all(apart):
            raise InputError("no ray hit the high-poly: the meshes do not overlap (their bounding boxes are "
                             f"further apart than the ray distances, front {result.ray_front:.4g}, "
                             f"back {result.ray_back:.4g})")
        raise InputError("no ray hit the high-poly although the meshes overlap: larger ray distances may "
                         f"reach it (front {result.ray_front:.4g}, back {result.ray_back:.4g}), or LOW's "
                         "normals point away from it")
    result.seconds = time.perf_counter() - t0
    return result


def _trace_group(high: SceneArrays, lowa: LowScene, triangles, face_normals_, opts: BakeOptions, at: dict,
                 channels: int, front: float, back: float, ao_distance: float, directions, cage, workers: int,
                 progress, attributes=None, thickness_distance: float = 0.0, occluders=None, offsets=None,
                 attributes_at=None):
    """One bake group's rays: LOW's ``triangles`` against ``high`` only, every map in one
    (size, size, channels) image; AO rays see ``high`` only too, or ``occluders`` (a RayScene).
    Returns (image, hits, covered, counts)."""
    hp, ht, hn = high.positions, high.triangles, high.normals
    size = opts.size
    scene = RayScene(hp, ht, threads=workers)
    frame = np.ascontiguousarray(np.concatenate([lowa.positions, lowa.normals, lowa.tangents], axis=1),
                                 np.float32)
    want = set(at)
    ao_rays = max(1, -(-opts.ao_rays // opts.samples))
    image = np.empty((size, size, channels), np.float32)
    hits = np.empty((size, size), np.int32)
    covered = np.empty((size, size), bool)
    stats = {"rays": 0, "traced": 0, "missed": 0, "overlap": 0}
    offsets = np.ascontiguousarray(sample_offsets(opts.samples) if offsets is None else offsets, np.float64)
    uvs = np.ascontiguousarray(lowa.uvs, np.float64)
    hemisphere = want & {"ao", "thickness", "bent-normal"}
    occlusion = ({"high_positions": hp, "ao_dirs": np.ascontiguousarray(cosine_directions(ao_rays)),
                  "ao_distance": ao_distance, "ao_lift": ORIGIN_LIFT * ao_distance,
                  "ao_seed": mixed_seed(opts.seed)} if hemisphere else {})
    extra = {"directions": np.ascontiguousarray(directions, np.float32)} if directions is not None else {}
    if attributes is not None:
        extra.update(attributes=attributes, attributes_at=attributes_at if attributes_at is not None else
                     min(at[m] for m in ATTRIBUTE_MAPS if m in at))
    if "thickness" in want:
        extra.update(thickness_at=at["thickness"], thickness_distance=thickness_distance)
    if "bent-normal" in want:
        extra["bent_at"] = at["bent-normal"]
    if occluders is not None:
        extra["ao_scene"] = occluders.handle
    triangles = np.ascontiguousarray(triangles, np.int64)
    face_normals_ = np.ascontiguousarray(face_normals_, np.float32)
    # one C call (bumpkit/csrc/bake.c) for every row: bands of rows rasterised, then for each
    # sample -- frame, ray, hit normal, encoding -- and each texel's maps, averaged over its
    # samples in pass order by one thread (so they do not depend on the thread count). The
    # calling thread reports progress every TRACE_ROWS rows and lets signal handlers run
    n, missed, overlap, traced = _native.bake_trace(
        scene.handle, frame, triangles, face_normals_, uvs, offsets, hn, ht,
        rows=(0, size), front=front, back=back,
        green=float(GREEN_SIGN[opts.convention]), cage=cage, image=image,
        channels=(at.get("normal", -1), at.get("object-normal", -1), at.get("height", -1), at.get("ao", -1)),
        hits=hits, covered=covered, threads=workers,
        progress=None if progress is None else (lambda done: report(progress, done, size)),
        progress_rows=TRACE_ROWS, **occlusion, **extra)
    stats["rays"] += n
    stats["traced"] += traced
    stats["missed"] += missed
    stats["overlap"] += overlap
    report(progress, size, size)
    stats["traced"] += int(hits.sum()) * ao_rays * len(hemisphere)  # every sample that hit traced them
    return image, hits, covered, stats


def _base_colour_group(placed: SceneArrays, high_prims: list[Primitive], sources, lowa: LowScene, tri, mask,
                       opts: BakeOptions, front: float, back: float, directions, cage, workers: int) -> np.ndarray:
    """(size, size, 3) float32 linear base colour of one group's texels (:mod:`bumpkit.bake.basecolor`):
    the rays traced once per sample, each hit's texture coordinate looked up on its own, averaged."""
    uv_cols, part_cols = [], []
    for j, inst in enumerate(placed.placements):
        prim, src = high_prims[inst.primitive], sources[inst.primitive]
        n = int(placed.vertex_offsets[j + 1] - placed.vertex_offsets[j])
        uv = (prim.uvs if src.uv_set == 0 else prim.uvs1) if src.image is not None else None
        uv_cols.append(np.zeros((n, 2), np.float32) if uv is None else np.asarray(uv, np.float32))
        part_cols.append(np.full((n, 1), inst.primitive, np.float32))
    columns = [np.concatenate(uv_cols), np.concatenate(part_cols)]
    if placed.colors is not None:
        columns.append(placed.colors[:, :3])
    attributes = np.ascontiguousarray(np.concatenate(columns, axis=1), np.float32)
    width = attributes.shape[1]
    total = np.zeros((opts.size * opts.size, 3))
    count = np.zeros(opts.size * opts.size)
    fn = lowa.face_normals if mask is None else lowa.face_normals[mask]
    for offset in sample_offsets(opts.samples):
        image, hits, _, _ = _trace_group(placed, lowa, tri, fn, opts, {"base-color": 0}, width, front, back, 1.0,
                                         directions, cage, workers, None, attributes=attributes,
                                         offsets=np.asarray(offset, np.float64)[None], attributes_at=0)
        hit = np.flatnonzero(hits.reshape(-1) > 0)
        values = image.reshape(-1, width)[hit].astype(np.float64)
        total[hit] += part_colours(sources, np.rint(values[:, 2]).astype(np.int64), values[:, :2],
                                   values[:, 3:6] if width > 3 else None)
        count[hit] += 1
    out = total / np.maximum(count, 1)[:, None]
    return out.reshape(opts.size, opts.size, 3).astype(np.float32)
