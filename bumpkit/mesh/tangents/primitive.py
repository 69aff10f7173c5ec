"""Tangent frames for a loaded mesh primitive: normals, UVs, tangents, welding.

The array core (:func:`bumpkit.mesh.tangents.compute.compute_tangents`) works on bare
arrays; this module applies it to a :class:`~bumpkit.io.meshio.Primitive` with all
its attributes: it settles the normals (the file's, repaired, or computed),
unwraps a mesh without UVs when allowed, splits vertices where the tangent frame
needs it, carries every other attribute along, and welds vertices that ended up
identical in every attribute.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ..model import Primitive
from .compute import DEFAULT_METHOD, METHODS
from ..geometry import repair_normals, vertex_normals
from ..unwrap import unwrap
from ..weld import weld
from .compute import compute_tangents


@dataclass
class TangentStats:
    """What :func:`primitive_tangents` did to one primitive."""

    vertices_in: int
    vertices_out: int
    triangles: int
    split_vertices: int  # extra vertices the tangent frames needed (mirror seams...)
    repaired_corners: int  # corners where the reference method gives no valid tangent
    repaired_normals: int  # zero/NaN file normals replaced by computed ones
    computed_normals: bool
    unwrapped: bool
    uv_set: int  # 0 = TEXCOORD_0, 1 = TEXCOORD_1


def primitive_tangents(prim: Primitive, *, method: str = DEFAULT_METHOD, recompute_normals: bool = False,
                       allow_unwrap: bool = True, uv_set: int = 0,
                       where: str = "mesh") -> tuple[Primitive, TangentStats]:
    """Add glTF tangents (``tangents`` (k, 4) float32) to a primitive.

    Parameters
    ----------
    prim : input primitive; not modified.
    method : "mikktspace" or "lengyel" (see :func:`bumpkit.mesh.tangents.compute.compute_tangents`).
    recompute_normals : ignore the file's normals and compute angle-weighted ones.
    allow_unwrap : give a mesh without UVs an xatlas unwrap; when False that is an InputError.
    uv_set : the UV set the normal map uses (glTF normalTexture.texCoord): 0 or 1.
    where : the file/primitive named in error messages.

    Returns
    -------
    (Primitive, TangentStats)
        The output primitive shares the input's attribute arrays where they need
        no change (no vertex was split); copy them before modifying either in place.
    """

    if method not in METHODS:
        raise InputError(f"unknown tangent method {method!r} (choose from {', '.join(METHODS)})")
    n_in = prim.n_vertices
    unwrapped = False
    if prim.uvs is None and prim.uvs1 is None:
        if not allow_unwrap:
            raise InputError(f"{where}: mesh has no UVs, so no tangent frame is defined",
                             option="allow_unwrap", advice="to unwrap it with xatlas first")

        prim = unwrap(prim)
        unwrapped = True
    if uv_set == 1 and prim.uvs1 is None:
        uv_set = 0
    uvs = prim.uvs if uv_set == 0 else prim.uvs1
    if uvs is None:  # only a second set: use it
        uvs, uv_set = prim.uvs1, 1

    repaired_normals = 0
    computed = recompute_normals or prim.normals is None
    if computed:
        normals = vertex_normals(prim.positions, prim.triangles)
    else:
        normals, repaired_normals = repair_normals(prim.normals, prim.positions, prim.triangles)
    result = compute_tangents(prim.positions, normals, uvs, prim.triangles, method=method, name=where)
    k = len(result.source_vertex)
    if result.n_split == 0:
        # output vertex v is input vertex v: keep the attribute arrays as they are
        out = dataclasses.replace(prim, normals=normals, tangents=result.tangents,
                                  triangles=result.triangles)
    else:
        out = dataclasses.replace(prim, normals=normals).take_vertices(
            result.source_vertex, result.triangles, tangents=result.tangents)
    if not result.distinct:
        # vertices equal in every attribute (e.g. repeated OBJ vertices) become one;
        # MikkTSpace's own weld already proved there are none when ``distinct``
        out = weld_primitive(out)
    stats = TangentStats(vertices_in=n_in, vertices_out=out.n_vertices, triangles=out.n_triangles,
                         split_vertices=k - prim.n_vertices, repaired_corners=int(result.n_repaired),
                         repaired_normals=repaired_normals, computed_normals=computed,
                         unwrapped=unwrapped, uv_set=uv_set)
    return out, stats


def weld_primitive(prim: Primitive) -> Primitive:
    """Merge vertices that are equal in every attribute (extras and morph targets included)."""

    keys = [getattr(prim, f) for f in Primitive.VERTEX_FIELDS if getattr(prim, f) is not None]
    keys += [a.data for a in prim.extra.values()]
    keys += [v for t in prim.targets for v in t.values()]
    index, rep = weld(*keys)
    if len(rep) == prim.n_vertices:
        return prim
    return prim.take_vertices(rep, index[prim.triangles.astype(np.int64)])
