"""A loaded primitive -> the vertex data its material needs, saying what was computed.

Missing normals are computed (angle-weighted), missing tangents for a normal map
are computed with MikkTSpace (the glTF default), a light map without TEXCOORD_1
gets an xatlas light-map unwrap. Every such step is reported as a notice line
(the CLI prints them), never done silently.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .gltfmaterial import decode_once, material_for_primitive
from .materials import Material
from ..mesh.model import MeshArrays, MeshFile
from ..mesh.scene import check_placed_triangles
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


@dataclass
class PreparedScene:
    """A file's placed primitives as the render draws them.

    Attributes
    ----------
    meshes : MeshArrays of each primitive the scene places (once each, in file order)
    materials : the Material of each
    instances : (index into ``meshes``, (4, 4) world matrix) per placement
    warnings : what was left out or changed in the materials (a missing texture, ...)
    notices : what was computed (normals, tangents, light-map UVs)
    """

    meshes: list
    materials: list
    instances: list
    warnings: list = field(default_factory=list)
    notices: list = field(default_factory=list)


def prepare_file(loaded, *, materials=None, changes: dict | None = None, where: str | None = None) -> PreparedScene:
    """A MeshFile (or one Primitive) -> what :func:`bumpkit.render.pipeline.render_mesh` draws.

    Each primitive the file's scene places is prepared once (:func:`prepare_primitive`) with its
    own material (:func:`bumpkit.render.gltfmaterial.material_for_primitive`) unless ``materials``
    gives one (for all, or a list per primitive); ``changes`` are Material fields set on every
    material (their ``names`` merged). A primitive the scene does not place is not drawn, as
    viewers do not draw it.

    Raises
    ------
    InputError
        The scene places nothing; ``materials`` does not match the primitives.
    """
    mesh_file = loaded if isinstance(loaded, MeshFile) else None
    prims = list(mesh_file.primitives) if mesh_file is not None else [loaded]
    label = where or (str(mesh_file.path) if mesh_file is not None else (loaded.name or "mesh"))
    placed = mesh_file.instances if mesh_file is not None else None
    given = list(materials) if isinstance(materials, (list, tuple)) else [materials] * len(prims)
    if len(given) != len(prims):
        raise InputError(f"{label}: {len(given)} materials for {len(prims)} primitives")
    used = {inst.primitive for inst in placed} if placed is not None else {0}
    if not used:
        raise InputError(f"{label}: its scene places no mesh (nothing to draw)")
    if placed is not None:  # counted before anything is decoded or drawn
        check_placed_triangles(prims, placed, label)
    changes = dict(changes or {})
    out = PreparedScene([], [], [])
    slot = {}
    with decode_once():  # a texture many materials share is decoded once
        for i, (prim, material) in enumerate(zip(prims, given)):
            if i not in used:
                continue
            name = f"{label}" + (f" primitive {i} ({prim.name})" if len(prims) > 1 else "")
            if material is None:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    material = material_for_primitive(mesh_file, prim, where=name)
                out.warnings.extend(str(w.message) for w in caught)
            if changes:
                material = material.with_(**{**changes, "names": {**material.names, **changes.get("names", {})}})
            arrays, notices = prepare_primitive(prim, material, where=name)
            out.notices.extend(notices)
            slot[i] = len(out.meshes)
            out.meshes.append(arrays)
            out.materials.append(material)
    out.instances = ([(slot[inst.primitive], np.asarray(inst.matrix, np.float64)) for inst in placed]
                     if placed is not None else [(0, np.eye(4))])
    return out

