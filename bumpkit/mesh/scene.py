"""A file's scene as one set of world-space arrays: the one place primitives are concatenated.

A :class:`~bumpkit.mesh.model.MeshFile` holds primitives in their own (object) space
and, in ``instances``, where its scene places them (glTF node world matrices; the
identity for formats without a scene graph). Everything that needs the scene as a
viewer sees it -- the bake's high- and low-poly, verify's meshes, a pattern bake over
several primitives -- takes it from :func:`scene_arrays`: every placement's vertex data
with its matrix baked in (:func:`bumpkit.mesh.transform.transform_arrays`: normals by
the inverse transpose, tangents' w flipped under a mirroring matrix, winding reversed
with it), concatenated in placement order, with the offsets that say which vertices and
triangles came from which placement.

A primitive the scene does not place is left out (viewers do not draw it); one placed
twice appears twice.
"""

from __future__ import annotations

import contextlib
import contextvars
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .model import Instance, MeshFile, Primitive
from .transform import transform_arrays

#: The most triangles a scene may place, every placement counted (a mesh placed 5,000 times
#: is 5,000 meshes to draw or flatten); a scene beyond it is refused before any work.
#: ``--max-triangles`` of render and verify; :func:`triangle_limit` in the library.
DEFAULT_MAX_TRIANGLES = 50_000_000
_TRIANGLE_LIMIT: contextvars.ContextVar[int] = contextvars.ContextVar("triangle_limit",
                                                                      default=DEFAULT_MAX_TRIANGLES)


@contextlib.contextmanager
def triangle_limit(max_triangles: int):
    """Within the block, a scene placing more than ``max_triangles`` triangles is refused."""
    token = _TRIANGLE_LIMIT.set(int(max_triangles))
    try:
        yield
    finally:
        _TRIANGLE_LIMIT.reset(token)


def check_placed_triangles(prims, placed, where: str = "mesh") -> int:
    """The number of triangles the placements draw (each placement counted); InputError past
    the current :func:`triangle_limit`, before anything is flattened or drawn."""
    limit = _TRIANGLE_LIMIT.get()
    counts = [int(np.shape(p.triangles)[0]) for p in prims]
    total = sum(counts[i.primitive] for i in placed if 0 <= i.primitive < len(counts))
    if total > limit:
        raise InputError(f"{where}: its scene places {total} triangles ({len(placed)} placements), more than "
                         f"the limit of {limit}", option="max_triangles", value=total,
                         advice="if this is intended")
    return total


#: the per-vertex fields carried into the scene arrays (each None unless every placed primitive has it)
FIELDS = ("normals", "tangents", "uvs", "uvs1", "colors")


@dataclass(frozen=True)
class SceneArrays:
    """World-space vertex data of every placed primitive, concatenated.

    Attributes
    ----------
    positions : (n, 3) float32
    triangles : (m, 3) int32, indexing the concatenated vertices
    normals : (n, 3) float32 unit, or None (not every placed primitive has normals)
    tangents : (n, 4) float32 (xyz unit, w = +-1 as glTF), or None
    uvs, uvs1 : (n, 2) float32 v-up texture coordinates (sets 0 and 1), or None
    colors : (n, 4) float32, or None
    vertex_offsets : (k + 1,) int64, placement j owns vertices [vertex_offsets[j], vertex_offsets[j + 1])
    triangle_offsets : (k + 1,) int64, likewise for triangles
    placements : the k Instances, in order (``primitive`` indexes the source's primitives)
    """

    positions: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray | None
    tangents: np.ndarray | None
    uvs: np.ndarray | None
    uvs1: np.ndarray | None
    colors: np.ndarray | None
    vertex_offsets: np.ndarray
    triangle_offsets: np.ndarray
    placements: tuple

    @property
    def n_vertices(self) -> int:
        return int(self.positions.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def triangle_placement(self) -> np.ndarray:
        """(m,) int64: the placement each triangle came from."""
        return np.repeat(np.arange(len(self.placements)), np.diff(self.triangle_offsets))

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) float64 world-space min/max."""
        p = np.asarray(self.positions, np.float64)
        return np.stack([p.min(axis=0), p.max(axis=0)])


def scene_primitives(source) -> tuple[list[Primitive], list[Instance]]:
    """(primitives, placements) of a MeshFile (its scene), a list of Primitive or one Primitive (each once)."""
    if isinstance(source, MeshFile):
        return list(source.primitives), list(source.instances)
    prims = [source] if isinstance(source, Primitive) else list(source)
    return prims, [Instance(i, np.eye(4)) for i in range(len(prims))]


def scene_arrays(source, instances=None, *, primitives=None, where: str = "mesh") -> SceneArrays:
    """The scene's placed primitives in world space, concatenated.

    Parameters
    ----------
    source : MeshFile (placed by its ``instances``), list of Primitive or Primitive (identity)
    instances : sequence of Instance, optional: placements to use instead of the source's
    primitives : list of Primitive, optional: use these in place of the source's primitives
        (same count and order; e.g. the primitives with computed tangents), keeping the
        source's placements
    where : name for messages

    Returns
    -------
    SceneArrays

    Raises
    ------
    InputError
        The scene places nothing; a placement names a primitive that does not exist; a
        matrix is singular or not finite; the placed geometry's world bounds are not finite.
    """
    prims, placed = scene_primitives(source)
    if primitives is not None:
        if len(primitives) != len(prims):
            raise InputError(f"{where}: {len(primitives)} primitives given for a scene of {len(prims)}")
        prims = list(primitives)
    if instances is not None:
        placed = [i if isinstance(i, Instance) else Instance(int(i[0]), np.asarray(i[1], np.float64))
                  for i in instances]
    if not placed:
        raise InputError(f"{where}: its scene places no mesh")
    check_placed_triangles(prims, placed, where)
    parts = []
    for inst in placed:
        if not 0 <= inst.primitive < len(prims):
            raise InputError(f"{where}: a placement names primitive {inst.primitive} "
                             f"({len(prims)} primitives)")
        try:
            parts.append(transform_arrays(prims[inst.primitive], inst.matrix))
        except InputError as exc:
            node = f" node {inst.node}" if inst.node is not None else ""
            raise InputError(f"{where}{node}: {exc}") from None
    counts = np.array([p.positions.shape[0] for p in parts], np.int64)
    tri_counts = np.array([p.triangles.shape[0] for p in parts], np.int64)
    vertex_offsets = np.concatenate([[0], np.cumsum(counts)])
    triangle_offsets = np.concatenate([[0], np.cumsum(tri_counts)])
    if vertex_offsets[-1] >= 2 ** 31:
        raise InputError(f"{where}: the scene places {vertex_offsets[-1]} vertices (at most 2^31 - 1)")
    positions = np.concatenate([p.positions for p in parts]).astype(np.float32, copy=False)
    if not np.isfinite(positions).all():
        raise InputError(f"{where}: the scene's world-space positions are not finite (a node transform "
                         "places the mesh beyond float range)")
    triangles = np.concatenate([np.asarray(p.triangles, np.int64) + o
                                for p, o in zip(parts, vertex_offsets[:-1])]).astype(np.int32)

    def joined(name):
        values = [getattr(p, name, None) for p in parts]
        if any(v is None for v in values):
            return None
        return np.concatenate(values).astype(np.float32, copy=False)

    fields = {name: joined(name) for name in FIELDS}
    return SceneArrays(positions, triangles, vertex_offsets=vertex_offsets, triangle_offsets=triangle_offsets,
                       placements=tuple(placed), **fields)
