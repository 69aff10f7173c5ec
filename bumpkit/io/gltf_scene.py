"""The glTF scene graph: node transforms -> one world matrix per drawn primitive.

glTF 2.0 (3.5 Nodes and Hierarchy): a node's local transform is either ``matrix``
(16 numbers, column-major) or ``translation`` x ``rotation`` (unit quaternion
x, y, z, w) x ``scale``, i.e. ``T @ R @ S``; its world matrix is its parent's world
matrix times its local one. A viewer draws the scene ``doc.scene`` (or, when it is
not set, the first scene, as three.js and the Khronos sample viewer do). A file
with meshes but no scenes is a library of meshes: each is drawn once, untransformed.

Skinned meshes: the spec says the transform of the node holding a skinned mesh is
ignored (the joints place it); bumpkit does not pose skeletons, so such a mesh is
drawn in its bind-space coordinates (the identity).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..mesh.model import Instance

#: deepest node hierarchy walked (a deeper one is far more likely a corrupt file)
MAX_DEPTH = 4096


def _floats(value, count: int, where: str, what: str) -> np.ndarray:
    try:
        a = np.asarray(value, np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{where}: {what} is not a list of numbers") from None
    if a.size != count or not np.isfinite(a).all():
        raise InputError(f"{where}: {what} must be {count} finite numbers")
    return a


def quaternion_matrix(q) -> np.ndarray:
    """(x, y, z, w) quaternion -> (3, 3) rotation matrix (normalised first, as glTF asks)."""
    x, y, z, w = np.asarray(q, np.float64) / max(float(np.linalg.norm(q)), 1e-300)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def node_matrix(node, where: str = "node") -> np.ndarray:
    """The (4, 4) float64 local matrix of a pygltflib node (``matrix`` or T @ R @ S)."""
    if node.matrix is not None:
        return _floats(node.matrix, 16, where, "matrix").reshape(4, 4).T  # column-major in the file
    m = np.eye(4)
    if node.scale is not None:
        m[:3, :3] = np.diag(_floats(node.scale, 3, where, "scale"))
    if node.rotation is not None:
        q = _floats(node.rotation, 4, where, "rotation")
        if not np.linalg.norm(q) > 0:
            raise InputError(f"{where}: rotation is a zero quaternion")
        m[:3, :3] = quaternion_matrix(q) @ m[:3, :3]
    if node.translation is not None:
        m[:3, 3] = _floats(node.translation, 3, where, "translation")
    return m


def _default_scene(doc):
    scenes = doc.scenes or []
    if not scenes:
        return None
    index = doc.scene if doc.scene is not None else 0
    if not isinstance(index, int) or not 0 <= index < len(scenes):
        raise InputError(f"scene {index!r} does not exist ({len(scenes)} scenes)")
    return scenes[index]


def scene_instances(doc, mesh_primitives: dict[int, list[int]], where: str = "glTF") -> list[Instance]:
    """The primitives of the default scene, each with its node's world matrix.

    Parameters
    ----------
    doc : pygltflib.GLTF2
    mesh_primitives : glTF mesh index -> indices of its primitives in ``MeshFile.primitives``
        (only the triangle primitives a reader kept)
    where : file name for messages

    Returns
    -------
    list of Instance, in scene order (depth first). A file without scenes draws every
    mesh once with the identity.

    Raises
    ------
    InputError
        A node index out of range, a node reached twice (a cycle or a node with two
        parents, both forbidden by the spec), non-finite or malformed transforms.
    """
    try:
        scene = _default_scene(doc)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    if scene is None:
        return [Instance(p, np.eye(4)) for mi in sorted(mesh_primitives) for p in mesh_primitives[mi]]
    nodes = doc.nodes or []
    skinned = {i for i, n in enumerate(nodes) if n.skin is not None}
    out: list[Instance] = []
    seen: set[int] = set()
    stack = [(int(r), np.eye(4), 0) for r in reversed(scene.nodes or [])]
    while stack:  # every step pops one node; each node is visited at most once
        index, parent, depth = stack.pop()
        if not isinstance(index, int) or not 0 <= index < len(nodes):
            raise InputError(f"{where}: node {index!r} does not exist ({len(nodes)} nodes)")
        if index in seen:
            raise InputError(f"{where}: node {index} is reached twice in the scene (a cycle, or two parents)")
        if depth > MAX_DEPTH:
            raise InputError(f"{where}: node hierarchy deeper than {MAX_DEPTH}")
        seen.add(index)
        node = nodes[index]
        world = parent @ node_matrix(node, f"{where} node {index}")
        if node.mesh is not None:
            placed = np.eye(4) if index in skinned else world
            for p in mesh_primitives.get(node.mesh, []):
                out.append(Instance(p, placed, index))
        for child in reversed(node.children or []):
            stack.append((child, world, depth + 1))
    return out
