"""A loaded primitive -> the vertex data its material needs, saying what was computed.

Missing normals are computed (angle-weighted), missing tangents for a normal map
are computed with MikkTSpace (the glTF default), a light map without TEXCOORD_1
gets an xatlas light-map unwrap. Every such step is reported as a notice line
(the CLI prints them), never done silently.
"""

from __future__ import annotations

from .materials import Material
from ..mesh.model import MeshArrays
from ..errors import InputError
from ..mesh.geometry import vertex_normals
from ..mesh.tangents.primitive import primitive_tangents
from ..mesh.unwrap import lightmap_uvs


def prepare_primitive(prim, material: Material, *, where: str = "mesh",
                      tangent_method: str = "mikktspace",
                      need_tangents: bool | None = None) -> tuple[MeshArrays, list[str]]:
    """Return (MeshArrays, notices) ready for :func:`bumpkit.render.pipeline.make_scene`.

    Parameters
    ----------
    prim : bumpkit.io.meshio.Primitive (not modified)
    material : Material
    where : name for messages
    tangent_method : passed to :func:`bumpkit.mesh.tangents.primitive.primitive_tangents`
    need_tangents : compute missing tangents (default: when the material has a normal map)
    """
    notices = []
    if material.lightmap is not None and prim.uvs1 is None:

        prim = lightmap_uvs(prim)
        notices.append(f"{where}: no TEXCOORD_1; made light-map UVs with xatlas")
    if need_tangents is None:
        need_tangents = material.normal_map is not None
    if need_tangents and prim.tangents is None:
        uv_set = material.uv_set("normal_map") if material.normal_map is not None else 0
        if (prim.uvs if uv_set == 0 else prim.uvs1) is None:

            raise InputError(f"{where}: has no texture coordinates (TEXCOORD_{uv_set}), needed by the normal map; "
                             "unwrap it first (bumpkit unwrap MESH -o OUT.glb)")
        had_normals = prim.normals is not None
        prim, stats = primitive_tangents(prim, method=tangent_method, allow_unwrap=False, where=where,
                                         uv_set=uv_set)
        if stats.computed_normals and not had_normals:
            notices.append(f"{where}: no normals; computed angle-weighted vertex normals")
        notices.append(f"{where}: no tangents; computed {tangent_method} tangents "
                       f"({stats.vertices_out} vertices, {stats.split_vertices} split)")
    normals = prim.normals
    if normals is None:

        normals = vertex_normals(prim.positions, prim.triangles)
        notices.append(f"{where}: no normals; computed angle-weighted vertex normals")
    arrays = MeshArrays(prim.positions, prim.triangles, normals=normals, uvs=prim.uvs, uvs1=prim.uvs1,
                        tangents=prim.tangents, colors=prim.colors)
    return arrays, notices
