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
from .model import Instance, MeshArrays, MeshFile, Primitive
from .transform import placement_bounds, transform_arrays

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

    def mesh_arrays(self) -> MeshArrays:
        """The concatenated vertex data as one MeshArrays (positions, triangles, normals, uvs,
        tangents), what a draw or a check of the whole scene takes."""
        return MeshArrays(self.positions, self.triangles, normals=self.normals, uvs=self.uvs,
                          tangents=self.tangents)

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


def _placed(source, instances, primitives, where: str):
    """(primitives, placements) checked as :func:`scene_arrays` and :func:`scene_placements` need them."""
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
    for inst in placed:
        if not 0 <= inst.primitive < len(prims):
            raise InputError(f"{where}: a placement names primitive {inst.primitive} "
                             f"({len(prims)} primitives)")
    return prims, placed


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
    prims, placed = _placed(source, instances, primitives, where)
    parts = [_transformed(prims[inst.primitive], inst, inst.matrix, where) for inst in placed]
    return _concatenated(parts, placed, where)


def _transformed(prim, inst: Instance, matrix, where: str):
    try:
        return transform_arrays(prim, matrix)
    except InputError as exc:
        node = f" node {inst.node}" if inst.node is not None else ""
        raise InputError(f"{where}{node}: {exc}") from None


def _concatenated(parts, placed, where: str) -> SceneArrays:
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


@dataclass(frozen=True)
class PlacedScene:
    """A scene as its distinct meshes, each drawn at one or more rigid placements.

    What a viewer draws when a file places one mesh many times (a forest, bolts, tiles),
    without flattening every copy: :func:`scene_placements` splits each placement's matrix
    ``M = [R S | t]`` (polar decomposition: ``R`` a rotation or reflection, ``S``
    symmetric positive definite) and groups placements of one primitive with one stretch
    ``S``. A group's mesh is the primitive with ``S`` baked in (a placement on its own
    gets its whole matrix baked, so a scene of single placements is :func:`scene_arrays`'
    concatenation exactly); its placements keep the rigid rest ``[R | t]``. Lengths,
    areas and UV-to-surface ratios of a group's mesh are therefore those of each of its
    copies in the world.

    Attributes
    ----------
    arrays : SceneArrays
        The groups' meshes concatenated, each once, in their own (stretched) frame;
        ``vertex_offsets`` / ``triangle_offsets`` delimit group j.
    models : tuple of (k_j, 4, 4) float64
        Group j's rigid placements (the identity for a group of one).
    bounds : (2, 3) float64 world-space box of every placement.
    """

    arrays: SceneArrays
    models: tuple
    bounds: np.ndarray

    @property
    def counts(self) -> np.ndarray:
        """(g,) int64: placements of each group."""
        return np.array([len(m) for m in self.models], np.int64)

    @property
    def triangle_weights(self) -> np.ndarray:
        """(m,) float64: how many placements draw each triangle of ``arrays``."""
        return np.repeat(self.counts.astype(np.float64), np.diff(self.arrays.triangle_offsets))

    @property
    def n_placed_triangles(self) -> int:
        return int((self.counts * np.diff(self.arrays.triangle_offsets)).sum())

    def group(self, j: int, arrays=None):
        """Group j's slice of ``arrays`` (default :attr:`arrays`; any object with its
        per-vertex fields and triangles), triangles re-indexed from 0."""
        a = self.arrays if arrays is None else arrays
        v0, v1 = (int(x) for x in self.arrays.vertex_offsets[j:j + 2])
        t0, t1 = (int(x) for x in self.arrays.triangle_offsets[j:j + 2])
        changes = {name: (None if getattr(a, name, None) is None else getattr(a, name)[v0:v1])
                   for name in ("positions", *FIELDS, "scales") if hasattr(a, name)}
        changes["triangles"] = np.asarray(a.triangles[t0:t1]) - v0
        return changes


#: stretches (S of the polar decomposition) within this of the identity count as none
_RIGID_TOLERANCE = 1e-9


def _stretch(linear: np.ndarray) -> np.ndarray:
    """S of the polar decomposition ``linear = R @ S`` for a stack (k, 3, 3) (R orthogonal):
    symmetric positive definite, the identity where ``linear`` is already orthogonal."""
    _, sigma, vt = np.linalg.svd(linear)
    s = np.swapaxes(vt, -1, -2) @ (sigma[..., None] * vt)
    s[np.abs(s - np.eye(3)).max(axis=(1, 2)) <= _RIGID_TOLERANCE] = np.eye(3)
    return s


def scene_placements(source, instances=None, *, primitives=None, where: str = "mesh") -> PlacedScene:
    """The scene's placed primitives as distinct meshes with rigid placements (see
    :class:`PlacedScene`); arguments, checks and errors as :func:`scene_arrays`."""
    prims, placed = _placed(source, instances, primitives, where)
    matrices = np.stack([np.asarray(inst.matrix, np.float64) for inst in placed])
    if not np.isfinite(matrices).all():
        bad = next(inst for inst in placed if not np.isfinite(inst.matrix).all())
        _transformed(prims[bad.primitive], bad, bad.matrix, where)  # raises, naming the node
    for inst, det in zip(placed, np.linalg.det(matrices[:, :3, :3])):
        if not abs(det) >= 1e-30:
            _transformed(prims[inst.primitive], inst, inst.matrix, where)  # raises: singular
    stretch = _stretch(matrices[:, :3, :3])
    groups: dict[tuple, list[int]] = {}
    for k, inst in enumerate(placed):
        groups.setdefault((inst.primitive, stretch[k].astype(np.float32).tobytes()), []).append(k)
    parts, models, first = [], [], []
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for members in groups.values():
        head = placed[members[0]]
        if len(members) == 1:
            part, rigid = _transformed(prims[head.primitive], head, head.matrix, where), np.eye(4)[None]
        else:
            s = np.eye(4)
            s[:3, :3] = stretch[members[0]]
            part = _transformed(prims[head.primitive], head, s, where)
            rigid = matrices[members].copy()  # R = M S^-1, S the group's (its first member's)
            rigid[:, :3, :3] = matrices[members, :3, :3] @ np.linalg.inv(s[:3, :3])
        box = placement_bounds(part.positions, rigid)
        lo, hi = np.minimum(lo, box[0]), np.maximum(hi, box[1])
        parts.append(part)
        models.append(rigid)
        first.append(Instance(head.primitive, np.eye(4), head.node))
    bounds = np.stack([lo, hi])
    if not np.isfinite(bounds).all() or not np.isfinite(np.float32(bounds)).all():
        raise InputError(f"{where}: the scene's world-space positions are not finite (a node transform "
                         "places the mesh beyond float range)")
    return PlacedScene(_concatenated(parts, first, where), tuple(models), bounds)
