"""The mesh data model every layer shares: primitives, mesh files, draw arrays.

A :class:`Primitive` is one triangle mesh with per-vertex attributes as a file
defines them; a :class:`MeshFile` is what a reader returns; :class:`MeshArrays`
is the vertex data one draw needs. This module imports nothing else of bumpkit
but the error family, so readers, writers, tangents, render and bake all build
on it without cycles.

UVs are stored v-up (see :mod:`bumpkit.conventions`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError


@dataclass
class ExtraAttribute:
    """A per-vertex glTF attribute bumpkit does not interpret but carries along.

    ``data`` is (n, c) in the stored dtype (e.g. JOINTS_0 uint8/uint16, WEIGHTS_0
    float32 or normalised integers); it is remapped with the vertices and written
    back with the same component type, ``normalized`` flag and ``type``.
    """

    data: np.ndarray
    type: str
    normalized: bool = False


@dataclass
class FileMaterial:
    """A material from a non-glTF file (e.g. an OBJ .mtl), enough to write a glTF material.

    ``base_color_texture`` holds encoded PNG/JPEG bytes; ``mime_type`` says which;
    ``tex_coord`` is the UV set it is painted on (0: ``uvs``, 1: ``uvs1``; glTF texCoord).
    """

    name: str = ""
    base_color_factor: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    base_color_texture: bytes | None = None
    mime_type: str = "image/png"
    tex_coord: int = 0


@dataclass
class Primitive:
    """One triangle mesh with per-vertex attributes.

    Attributes
    ----------
    positions : (n, 3) float32
    triangles : (m, 3) int32, indices into the vertices
    normals : (n, 3) float32 or None
    uvs : (n, 2) float32 or None, v-up (internal convention)
    uvs1 : (n, 2) float32 or None, second UV set (glTF TEXCOORD_1; light maps), v-up
    colors : (n, 4) float32 in [0, 1] or None (glTF COLOR_0, linear)
    tangents : (n, 4) float32 or None, as stored in the file (glTF w convention)
    name : str
    material : int (a material index into ``MeshFile.document``), :class:`FileMaterial`, or None
    extra : dict of glTF attribute name -> :class:`ExtraAttribute` (JOINTS_0, WEIGHTS_0, ...)
    targets : list of dicts ``{"POSITION"|"NORMAL"|"TANGENT": (n, 3) float32}`` (morph targets)
    source_ref : (mesh index, primitive index) in the glTF document it came from, or None
    """

    positions: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray | None = None
    uvs: np.ndarray | None = None
    uvs1: np.ndarray | None = None
    colors: np.ndarray | None = None
    tangents: np.ndarray | None = None
    name: str = ""
    material: Any = None
    extra: dict[str, ExtraAttribute] = field(default_factory=dict)
    targets: list[dict[str, np.ndarray]] = field(default_factory=list)
    source_ref: tuple[int, int] | None = None

    #: per-vertex array fields, in the order they are written
    VERTEX_FIELDS = ("positions", "normals", "uvs", "uvs1", "colors", "tangents")

    @property
    def n_vertices(self) -> int:
        return int(self.positions.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    def take_vertices(self, index: np.ndarray, triangles: np.ndarray, **replace) -> "Primitive":
        """A new primitive whose vertex ``i`` is this one's vertex ``index[i]``.

        Every per-vertex attribute (including extras and morph targets) is
        remapped, so nothing is lost when vertices are split (tangents, unwrap)
        or merged (welding). ``triangles`` index the new vertices; keyword
        arguments replace fields afterwards (e.g. ``uvs=new_uvs``).
        """
        index = np.asarray(index, dtype=np.int64)
        changes: dict[str, Any] = {}
        for name in self.VERTEX_FIELDS:
            value = getattr(self, name)
            changes[name] = None if value is None else value[index]
        changes["extra"] = {k: dataclasses.replace(a, data=a.data[index]) for k, a in self.extra.items()}
        changes["targets"] = [{k: v[index] for k, v in t.items()} for t in self.targets]
        changes["triangles"] = np.ascontiguousarray(triangles, dtype=np.int32)
        changes.update(replace)
        return dataclasses.replace(self, **changes)


@dataclass
class Instance:
    """One placement of a primitive in the file's scene.

    Attributes
    ----------
    primitive : int, index into ``MeshFile.primitives``
    matrix : (4, 4) float64 world matrix (column vectors: ``world = matrix @ (x, y, z, 1)``)
    node : int or None, the glTF node that places it (None: no scene graph)
    """

    primitive: int
    matrix: np.ndarray
    node: int | None = None

    @property
    def mirrored(self) -> bool:
        """True when the matrix flips handedness (negative determinant): the winding reverses."""
        return bool(np.linalg.det(self.matrix[:3, :3]) < 0.0)


def identity_instances(n_primitives: int) -> list[Instance]:
    """Each of ``n_primitives`` primitives once, untransformed (OBJ, PLY, STL)."""
    return [Instance(i, np.eye(4)) for i in range(n_primitives)]


@dataclass
class MeshFile:
    """A loaded mesh file.

    ``document`` and ``buffers`` are set for glTF/GLB input (a ``pygltflib.GLTF2``
    and the bytes of each of its buffers) so :func:`bumpkit.io.gltf_write.write_glb` can
    write the file back with its materials, textures, nodes, animations and
    extensions preserved, replacing only the primitives' vertex data.

    ``instances`` is the scene as a viewer draws it: for glTF, every node of the
    default scene that holds a mesh gives one :class:`Instance` per triangle
    primitive of that mesh, with the node's world matrix (so a primitive may be drawn
    several times, or not at all); formats without a scene graph draw each primitive
    once with the identity (the default when ``instances`` is None).

    ``allow_external``: the file may refer to files outside its folder (its reader was
    told so); images read later (embedded by the writer, decoded by the render) follow it.
    """

    path: Path
    format: str
    primitives: list[Primitive]
    document: Any = None
    buffers: list[bytes] | None = None
    instances: list[Instance] | None = None
    allow_external: bool = False

    def __post_init__(self):
        if self.instances is None:
            self.instances = identity_instances(len(self.primitives))

    @property
    def n_vertices(self) -> int:
        return sum(p.n_vertices for p in self.primitives)

    @property
    def n_triangles(self) -> int:
        return sum(p.n_triangles for p in self.primitives)


@dataclass
class MeshArrays:
    """The vertex data a draw needs (internal v-up UVs, glTF tangents)."""

    positions: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray | None = None
    uvs: np.ndarray | None = None
    uvs1: np.ndarray | None = None
    tangents: np.ndarray | None = None
    colors: np.ndarray | None = None
    scales: np.ndarray | None = None  # (n,) displacement scale factor per vertex


def validate_primitive(prim: Primitive, *, where: str = "mesh") -> None:
    """Check shapes, finiteness and index range; raise InputError naming ``where``.

    Degenerate triangles, zero-area UVs and repeated positions pass: they are
    valid geometry that later stages handle.
    """
    n = prim.n_vertices
    if prim.positions.ndim != 2 or prim.positions.shape[1] != 3:
        raise InputError(f"{where}: positions must be (n, 3), got {prim.positions.shape}")
    if prim.triangles.ndim != 2 or prim.triangles.shape[1] != 3:
        raise InputError(f"{where}: triangles must be (m, 3), got {prim.triangles.shape}")
    if n == 0 or prim.n_triangles == 0:
        raise InputError(f"{where}: empty mesh (no vertices or no triangles)")
    lo, hi = int(prim.triangles.min()), int(prim.triangles.max())
    if lo < 0 or hi >= n:
        raise InputError(f"{where}: face indices out of range (indices {lo}..{hi}, {n} vertices)")
    for name, cols in (("positions", 3), ("normals", 3), ("uvs", 2), ("uvs1", 2), ("colors", 4),
                       ("tangents", 4)):
        value = getattr(prim, name)
        if value is None:
            continue
        if value.shape != (n, cols):
            raise InputError(f"{where}: {name} must be ({n}, {cols}), got {value.shape}")
        if name == "normals":
            continue  # NaN or zero normals are repaired (geometry.repair_normals), not fatal
        bad = ~np.isfinite(value).all(axis=1)
        if bad.any():
            raise InputError(f"{where}: {int(bad.sum())} vertices have NaN or Inf {name} "
                             f"(first: vertex {int(np.argmax(bad))})")
