"""LOW and HIGH as a bake places them: the meshes' primitives, their scenes in world space
(:func:`bumpkit.mesh.scene.scene_arrays`), LOW's UVs moved into the bake's tile (or one UDIM
tile's charts, :mod:`bumpkit.bake.uvtiles`), and the automatic cage taken back to LOW's space.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..mesh.geometry import face_normals
from ..mesh.model import Instance, MeshFile, Primitive, validate_primitive
from ..mesh.scene import SceneArrays, scene_arrays
from .uvtiles import tile_layout, udim_tile, udim_tiles

#: the UV triangles' bounding boxes may cover the atlas this many times over, at most: the
#: rasteriser tests every texel of every box (a legitimate atlas covers it about twice)
MAX_UV_DEPTH = 64


def source_primitives(mesh, what: str) -> tuple[list[Primitive], str]:
    if isinstance(mesh, MeshFile):
        return list(mesh.primitives), str(mesh.path)
    if isinstance(mesh, Primitive):
        return [mesh], mesh.name or what
    prims = list(mesh)
    return prims, (prims[0].name if prims and prims[0].name else what)


def part_where(name: str, i: int, n: int) -> str:
    return name + (f" primitive {i}" if n > 1 else "")


def placed_scene(source, prims: list[Primitive], label: str, placements=None, origin=None) -> SceneArrays:
    """``prims`` (the source's primitives, changed) placed as the source's scene places them
    (or by ``placements``, indices into its placements: one bake group's); with ``origin``
    ((3,) float64), in a frame centred there (each placement's matrix moved by -origin in float64
    before the positions are rounded to float32: the bake's local frame)."""
    every = list(source.instances) if isinstance(source, MeshFile) else None
    if placements is None and origin is None:
        if isinstance(source, MeshFile):
            return scene_arrays(source, primitives=prims, where=label)
        return scene_arrays(prims, where=label)
    if placements is None:
        placements = range(len(every) if every is not None else len(prims))
    chosen = [every[i] for i in placements] if every is not None else [(i, np.eye(4)) for i in placements]
    if origin is not None:
        shift = np.eye(4)
        shift[:3, 3] = -np.asarray(origin, np.float64)
        chosen = [(i.primitive, shift @ np.asarray(i.matrix, np.float64)) if isinstance(i, Instance)
                  else (i[0], shift @ i[1]) for i in chosen]
    return scene_arrays(source if isinstance(source, MeshFile) else prims, instances=chosen,
                        primitives=prims if isinstance(source, MeshFile) else None, where=label)


def check_uv_depth(uvs: np.ndarray, triangles: np.ndarray, size: int) -> None:
    """Refuse UVs whose triangles' texel boxes cover a size x size atlas more than
    MAX_UV_DEPTH times over (hostile or degenerate layouts: every face over the whole
    texture), before the rasteriser spends triangles x texels on them."""
    px = np.clip(np.asarray(uvs, np.float64)[triangles] * size, 0.0, size)  # (m, 3, 2)
    extent = px.max(axis=1) - px.min(axis=1) + 1.0
    depth = float(np.prod(extent, axis=1).sum()) / float(size) ** 2
    if depth > MAX_UV_DEPTH:
        raise InputError(f"LOW: its UV triangles' boxes cover the {size}x{size} atlas {depth:.0f} times over "
                         f"(at most {MAX_UV_DEPTH}): the charts overlap far more than a bake can use; "
                         "check the UVs (a new atlas: bumpkit unwrap)")


@dataclass
class LowScene:
    """LOW's placed scene as the C kernel takes it (world space)."""

    positions: np.ndarray
    normals: np.ndarray
    tangents: np.ndarray
    uvs: np.ndarray
    triangles: np.ndarray
    face_normals: np.ndarray
    cage: np.ndarray | None
    linear: np.ndarray | None  # (3, 3) the one matrix placing every LOW primitive, or None (several)
    placement: np.ndarray  # (m,) int64, the placement each triangle (copies included) came from
    scene: SceneArrays  # the placed scene before the tile copies (its vertices come first)


def bake_uvs(low, prims: list[Primitive], origin=None) -> tuple[SceneArrays, list[Primitive], str]:
    """LOW placed (in the frame centred on ``origin``), with the UVs a bake reads (set 0, set 1
    where a primitive has no set 0)."""
    label = source_primitives(low, "LOW")[1]
    flat = [dataclasses.replace(p, uvs=p.uvs if p.uvs is not None else p.uvs1) for p in prims]
    sc = placed_scene(low, flat, label, origin=origin)
    if sc.uvs is None or not np.isfinite(sc.uvs).all():
        raise InputError(f"{label}: UVs contain NaN or Inf")
    return sc, flat, label


def low_udim_tiles(low) -> list[int]:
    """The UDIM tiles LOW's charts lie in (sorted), or [] when they lie in one tile (one image)."""
    prims, label = source_primitives(low, "LOW")
    for i, prim in enumerate(prims):
        validate_primitive(prim, where=part_where(label, i, len(prims)))
    if any(p.uvs is None and p.uvs1 is None for p in prims):
        return []  # refused (or unwrapped into one tile) by the bake itself
    sc, _, label = bake_uvs(low, prims)
    return udim_tiles(sc.uvs, sc.triangles, label)


def low_scene(low, prims: list[Primitive], cages, udim: int | None = None,
              origin=None) -> tuple[LowScene, list[str]]:
    """LOW in world space (:func:`scene_arrays`), UVs of set 0 (set 1 where a primitive has no set 0)
    moved into tile (0, 0) with copies of the triangles that wrap around its border
    (:mod:`bumpkit.bake.uvtiles`), or only the charts of UDIM tile ``udim``, and what was done to
    them (notes); with ``origin``, positions in the frame centred there (:func:`placed_scene`)."""
    sc, flat, label = bake_uvs(low, prims, origin)
    notes = []
    layout = tile_layout(sc.uvs, sc.triangles, label, tile=None if udim is None else udim_tile(udim))
    uvs = np.asarray(sc.uvs, np.float64) - layout.tile
    if layout.tile != (0, 0) and udim is None:
        u, v = layout.tile
        notes.append(f"{label}: its UVs lie in the tile u {u} .. {u + 1}, v {v} .. {v + 1}; baked as [0, 1] "
                     "(a repeating sampler reads the same texels)")
    cage_world = None
    if cages is not None:
        caged = [dataclasses.replace(p, positions=np.asarray(c, np.float32)) for p, c in zip(flat, cages)]
        cage_world = placed_scene(low, caged, label, origin=origin).positions
    positions, normals, tangents, triangles = sc.positions, sc.normals, sc.tangents, sc.triangles
    placement = sc.triangle_placement
    if layout.keep is not None:  # one UDIM tile: its charts only
        triangles, placement = triangles[layout.keep], placement[layout.keep]
    if layout.source.size:
        placement = np.concatenate([placement, placement[layout.source]])
        # whole-tile copies of the triangles that reach past the border, on copies of their vertices
        corners = triangles[layout.source].reshape(-1)
        n = positions.shape[0]
        positions = np.concatenate([positions, positions[corners]])
        normals = np.concatenate([normals, normals[corners]])
        tangents = np.concatenate([tangents, tangents[corners]])
        uvs = np.concatenate([uvs, uvs[corners] + np.repeat(layout.offsets, 3, axis=0)])
        if cage_world is not None:
            cage_world = np.concatenate([cage_world, cage_world[corners]])
        triangles = np.concatenate([triangles, (n + np.arange(corners.size, dtype=np.int64)).reshape(-1, 3)
                                    .astype(np.int32)])
        notes.append(f"{label}: {layout.wrapped} triangles reach past the UV tile's border; the texels they "
                     "cover at the opposite edge are baked too (as a repeating sampler reads them)")
    mats = [np.asarray(p.matrix, np.float64)[:3, :3] for p in sc.placements]
    linear = mats[0] if all(np.array_equal(m, mats[0]) for m in mats) else None
    fn, _ = face_normals(positions, triangles)
    return LowScene(positions, normals, tangents, uvs.astype(np.float32), triangles.astype(np.int64),
                np.asarray(fn, np.float32), cage_world, linear, placement, sc), notes


def object_space_cage(low_prims: list[Primitive], lowa: LowScene, cage_world: np.ndarray) -> list[Primitive]:
    """LOW's primitives with the automatic cage's positions, each in its own space (taken back
    through the inverse of its first placement's matrix; a primitive the scene does not place
    keeps its positions)."""
    sc = lowa.scene
    out = [dataclasses.replace(p) for p in low_prims]
    seen = set()
    for j, inst in enumerate(sc.placements):
        if inst.primitive in seen:
            continue
        seen.add(inst.primitive)
        block = np.asarray(cage_world[sc.vertex_offsets[j]:sc.vertex_offsets[j + 1]], np.float64)
        m = np.linalg.inv(np.asarray(inst.matrix, np.float64))
        local = block @ m[:3, :3].T + m[:3, 3]
        out[inst.primitive] = dataclasses.replace(out[inst.primitive], positions=local.astype(np.float32))
    return out
