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
    poses = morph_poses(prim, normals, computed, where)
    result = compute_tangents(prim.positions, normals, uvs, prim.triangles, method=method, name=where,
                              poses=poses)
    k = len(result.source_vertex)
    if result.n_split == 0:
        # output vertex v is input vertex v: keep the attribute arrays as they are
        out = dataclasses.replace(prim, normals=normals, tangents=result.tangents,
                                  triangles=result.triangles)
    else:
        out = dataclasses.replace(prim, normals=normals).take_vertices(
            result.source_vertex, result.triangles, tangents=result.tangents)
    if prim.targets:
        out = dataclasses.replace(out, targets=_with_tangent_deltas(out.targets, result.pose_deltas))
    if not result.distinct:
        # vertices equal in every attribute (e.g. repeated OBJ vertices) become one;
        # MikkTSpace's own weld already proved there are none when ``distinct``
        out = weld_primitive(out)
    stats = TangentStats(vertices_in=n_in, vertices_out=out.n_vertices, triangles=out.n_triangles,
                         split_vertices=k - prim.n_vertices, repaired_corners=int(result.n_repaired),
                         repaired_normals=repaired_normals, computed_normals=computed,
                         unwrapped=unwrapped, uv_set=uv_set)
    return out, stats


def morph_poses(prim: Primitive, normals: np.ndarray, computed_normals: bool, where: str) -> list:
    """The shape of each morph target at weight 1, or None for a target that moves
    neither positions nor normals (it gets no TANGENT delta).

    POSITION and NORMAL deltas add to the base (glTF 2.0, section 3.7.2.2, "Morph
    Targets"); the morphed normal is renormalised, as renderers do before shading
    and as MikkTSpace expects unit normals. Normals bumpkit computed (the file had
    none, or they were recomputed) are computed on the morphed positions too.
    """
    poses = []
    n = prim.n_vertices
    for k, target in enumerate(prim.targets):
        d_pos, d_nrm = target.get("POSITION"), target.get("NORMAL")
        for label, d in (("POSITION", d_pos), ("NORMAL", d_nrm)):
            if d is None:
                continue
            if d.shape != (n, 3):
                raise InputError(f"{where}: morph target {k} {label} has shape {d.shape}, "
                                 f"expected ({n}, 3) (one delta per vertex)")
            bad = ~np.isfinite(d).all(axis=1)
            if bad.any():
                raise InputError(f"{where}: morph target {k} {label} has NaN or Inf deltas "
                                 f"({int(bad.sum())} of {n} vertices, first {int(np.flatnonzero(bad)[0])})")
        moves_p = d_pos is not None and bool(np.any(d_pos))
        moves_n = d_nrm is not None and bool(np.any(d_nrm)) and not computed_normals
        if not (moves_p or moves_n):
            poses.append(None)
            continue
        positions = prim.positions + d_pos if moves_p else prim.positions
        if computed_normals:
            pose_normals = vertex_normals(positions, prim.triangles)
        else:
            pose_normals = normals.astype(np.float64) + (d_nrm if moves_n else 0.0)
            length = np.linalg.norm(pose_normals, axis=1, keepdims=True)
            pose_normals = np.divide(pose_normals, length, out=np.zeros_like(pose_normals),
                                     where=length > 0)
        poses.append((np.asarray(positions, np.float32), np.asarray(pose_normals, np.float32)))
    return poses


def _with_tangent_deltas(targets: list, deltas: list) -> list:
    """Targets with their TANGENT deltas set (computed ones) or removed (targets that
    move nothing: a stale delta from the file would belong to other base tangents)."""
    out = []
    for target, delta in zip(targets, deltas):
        target = {k: v for k, v in target.items() if k != "TANGENT"}
        if delta is not None:
            target["TANGENT"] = np.ascontiguousarray(delta, np.float32)
        out.append(target)
    return out


def weld_primitive(prim: Primitive) -> Primitive:
    """Merge vertices that are equal in every attribute (extras and morph targets included)."""

    keys = [getattr(prim, f) for f in Primitive.VERTEX_FIELDS if getattr(prim, f) is not None]
    keys += [a.data for a in prim.extra.values()]
    keys += [v for t in prim.targets for v in t.values()]
    index, rep = weld(*keys)
    if len(rep) == prim.n_vertices:
        return prim
    return prim.take_vertices(rep, index[prim.triangles.astype(np.int64)])
