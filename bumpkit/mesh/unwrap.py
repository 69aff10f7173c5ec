"""Automatic UV unwrapping with xatlas, keeping every vertex attribute.

xatlas cuts the surface into charts and packs them without overlap into the
unit square; it returns, per output vertex, the input vertex it came from
(``vmapping``). Every attribute of the primitive (normals, colours, existing
UVs, joints, morph targets...) is carried through that mapping, so only the
new seams split vertices.

Two uses: :func:`unwrap` gives a mesh without UVs its TEXCOORD_0 (an existing
set moves to TEXCOORD_1), :func:`lightmap_uvs` adds a non-overlapping second
set (TEXCOORD_1) for light maps and keeps TEXCOORD_0 as it is.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from ..conventions import internal_uv_to_gltf
from ..errors import InputError
from .forked import ChildFailed, run_forked
from .geometry import position_groups
from .model import ExtraAttribute, Primitive
from .uvraster import rasterize_coverage
from .weld import weld

#: Atlas resolution xatlas packs for (texels per side, roughly) and the gap
#: between charts in texels; 2 keeps bilinear filtering of one chart from
#: reading its neighbour at full resolution and one mip level down.
DEFAULT_RESOLUTION = 1024
DEFAULT_PADDING = 2
#: accepted ranges: xatlas's packing time grows with the resolution (1e8 took minutes)
RESOLUTION_RANGE = (16, 16384)
PADDING_RANGE = (0, 256)
#: xatlas chart cost limits tried in turn until no texel is covered twice
#: (2.0 is xatlas's default; lower values give more, flatter charts).
MAX_COST_STEPS = (2.0, 1.0, 0.5)


@dataclass
class AtlasInfo:
    """What xatlas made: atlas size in texels and the chart of each output triangle."""

    width: int
    height: int
    n_charts: int
    chart_of_triangle: np.ndarray  # (m,) int32
    overlapping_texels: int = 0  # texels two triangles cover (0 unless every retry failed)


#: xatlas's tolerances are absolute: geometry whose extent lies outside this range (or that lies
#: far from the origin for its size) is scaled by a power of two and centred first
XATLAS_EXTENT_RANGE = (2.0 ** -6, 2.0 ** 10)


def xatlas_positions(positions: np.ndarray) -> np.ndarray:
    """``positions`` as xatlas is given them: float32, scaled by a power of two (exact in
    floating point) to an extent of about 1 when theirs is outside :data:`XATLAS_EXTENT_RANGE`,
    and centred when they lie far from the origin for their size.

    xatlas works with absolute tolerances, so a quad of side 1e20 made it spin for ever (at
    2.1 GB) and one of side 1e-4 gave NaN UVs. Its UVs are scale-free (the atlas is packed into
    the unit square), so nothing needs unscaling after; a mesh already in the range is given
    to it unchanged (its charts, tuned on such meshes, stay as they were).
    """
    pos = np.asarray(positions, dtype=np.float64)
    if not np.isfinite(pos).all():
        raise InputError("cannot unwrap: positions contain NaN or Inf")
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    extent = float(np.max(hi - lo))
    lo_ok, hi_ok = XATLAS_EXTENT_RANGE
    if extent > 0 and not lo_ok <= extent <= hi_ok:
        pos = pos * 2.0 ** -round(np.log2(extent))
        lo, hi, extent = pos.min(axis=0), pos.max(axis=0), float(np.max(pos.max(axis=0) - pos.min(axis=0)))
    if float(np.max(np.abs(pos))) > hi_ok * max(extent, 1.0):
        pos = pos - (lo + hi) * 0.5
    return np.ascontiguousarray(pos, dtype=np.float32)


def _xatlas_atlas(positions: np.ndarray, triangles: np.ndarray, resolution: int, padding: int):
    """xatlas's atlas of a welded mesh, as plain arrays (it runs in a child process,
    :func:`run_forked`): (overlapping texels, width, height, atlas count, triangles, uvs,
    each chart's faces).

    xatlas's charts can fold over themselves along their boundary (seen on the cow fixture at
    its default max_cost of 2): checked by rasterising and, if any texel is covered twice,
    retried with cheaper (smaller, flatter) charts; the best try is kept.
    """
    import xatlas

    best = None
    for max_cost in MAX_COST_STEPS:
        atlas = xatlas.Atlas()
        atlas.add_mesh(positions, triangles)
        chart_options = xatlas.ChartOptions()
        chart_options.max_cost = max_cost
        pack_options = xatlas.PackOptions()
        pack_options.resolution = resolution
        pack_options.padding = padding
        pack_options.bilinear = True
        atlas.generate(chart_options, pack_options)
        if atlas.atlas_count > 1:
            return 0, 0, 0, int(atlas.atlas_count), None, None, []
        _vmap, xa_tri, xa_uv = atlas[0]
        overlap = int((rasterize_coverage(xa_uv, xa_tri, atlas.width, atlas.height) > 1).sum())
        if best is None or overlap < best[0]:
            charts = [np.asarray(atlas.get_mesh_chart(0, c).faces, dtype=np.int64)
                      for c in range(atlas.get_mesh_chart_count(0))]
            best = (overlap, int(atlas.width), int(atlas.height), 1, xa_tri, xa_uv, charts)
        if overlap == 0:
            break
    return best


def _atlas_uvs(primitive: Primitive, resolution: int, padding: int):
    """Run xatlas on the position-welded mesh (in a child process a signal can end, so Ctrl-C
    works during a long unwrap); returns (vertex map, triangles, uvs, info)."""
    p = primitive
    if p.n_triangles == 0:
        raise InputError(f"{p.name or 'mesh'}: cannot unwrap a mesh without triangles")
    for label, value, (lo, hi) in (("resolution", resolution, RESOLUTION_RANGE),
                                   ("padding", padding, PADDING_RANGE)):
        if not lo <= int(value) <= hi:
            raise InputError(f"unwrap {label} {value}: must be in [{lo}, {hi}]")
    # weld bitwise-equal positions first: xatlas builds charts from connectivity,
    # and a file split at normal creases or old UV seams (or an STL, split everywhere)
    # would otherwise give one chart per fragment
    group, n_groups = position_groups(p.positions)
    first = np.full(n_groups, -1, dtype=np.int64)
    first[group[::-1]] = np.arange(p.n_vertices)[::-1]
    welded_pos = xatlas_positions(p.positions[first])
    welded_tri = np.ascontiguousarray(group[p.triangles], dtype=np.uint32)

    try:
        overlap, width, height, atlas_count, xa_tri, xa_uv, charts = run_forked(
            _xatlas_atlas, welded_pos, welded_tri, int(resolution), int(padding))
    except ChildFailed as exc:
        raise InputError(f"{p.name or 'mesh'}: xatlas failed: {exc}") from None
    if atlas_count > 1:
        raise InputError(f"{p.name or 'mesh'}: xatlas needed {atlas_count} atlases; raise the resolution")
    xa_tri = xa_tri.astype(np.int64)
    if xa_tri.shape != p.triangles.shape:
        raise InputError(f"{p.name or 'mesh'}: xatlas changed the triangle count "
                         f"({p.n_triangles} -> {len(xa_tri)})")
    # one output vertex per distinct (xatlas vertex, input vertex) pair: new seams
    # split vertices, and input splits (normals, colours) are kept
    corner_index, rep = weld(xa_tri.ravel(), p.triangles.ravel().astype(np.int64))
    source_vertex = p.triangles.ravel()[rep].astype(np.int64)
    uvs = np.ascontiguousarray(xa_uv[xa_tri.ravel()[rep]], dtype=np.float32)
    # xatlas's image convention puts v = 0 at the top row; bumpkit is v-up
    uvs[:, 1] = 1.0 - uvs[:, 1]
    # xatlas gives zero-area triangles (it cannot chart them) NaN UVs: a point at the origin
    # instead, a zero-area UV triangle the tangent code handles like any other
    np.nan_to_num(uvs, copy=False, nan=0.0, posinf=1.0, neginf=0.0)
    np.clip(uvs, 0.0, 1.0, out=uvs)
    chart = np.full(p.n_triangles, -1, dtype=np.int32)
    for c, faces in enumerate(charts):
        chart[faces] = c
    info = AtlasInfo(width, height, len(charts), chart, overlapping_texels=overlap)
    triangles = corner_index.reshape(-1, 3).astype(np.int32)
    return source_vertex, triangles, uvs, info


def unwrap(primitive: Primitive, *, resolution: int = DEFAULT_RESOLUTION, padding: int = DEFAULT_PADDING,
           return_atlas: bool = False):
    """New TEXCOORD_0 from xatlas; an existing one becomes ``uvs1`` (TEXCOORD_1).

    Parameters
    ----------
    primitive : mesh to unwrap (any attributes).
    resolution, padding : xatlas packing (texels), see :data:`DEFAULT_RESOLUTION`.
    return_atlas : also return an :class:`AtlasInfo`.

    Returns
    -------
    Primitive (and AtlasInfo): vertices split along the new seams, every
    attribute carried through xatlas's vertex mapping, ``uvs`` (k, 2) float32
    in [0, 1], v-up, charts not overlapping.
    """
    source_vertex, triangles, uvs, info = _atlas_uvs(primitive, resolution, padding)
    out = primitive.take_vertices(source_vertex, triangles)
    if primitive.uvs1 is not None:
        # a third set has no field of its own; keep it as a raw (v-down) glTF attribute
        extra = dict(out.extra)
        extra.setdefault("TEXCOORD_2", ExtraAttribute(internal_uv_to_gltf(out.uvs1), "VEC2"))
        out.extra = extra
    out.uvs1 = out.uvs
    out.uvs = uvs
    return (out, info) if return_atlas else out


def lightmap_uvs(primitive: Primitive, *, resolution: int = DEFAULT_RESOLUTION,
                 padding: int = DEFAULT_PADDING, return_atlas: bool = False):
    """A non-overlapping second UV set for light maps in ``uvs1`` (glTF TEXCOORD_1).

    ``uvs`` (TEXCOORD_0) is kept unchanged (vertices are split where the light-map
    charts need it); a previous ``uvs1`` is replaced.
    """
    source_vertex, triangles, uvs, info = _atlas_uvs(primitive, resolution, padding)
    out = primitive.take_vertices(source_vertex, triangles, uvs1=uvs)
    return (out, info) if return_atlas else out


class _CallableModule(type(sys.modules[__name__])):
    """``bumpkit.mesh.unwrap`` is both this module and the public function :func:`unwrap`.

    Importing a submodule sets it as an attribute of its package, replacing the
    lazily exported function of the same name; making the module callable keeps
    ``bumpkit.mesh.unwrap(primitive)`` working either way.
    """

    def __call__(self, *args, **kwargs):
        return unwrap(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
