"""Make ``fixtures/gltf/spot_placed.glb``: Spot placed by a node transform, its UVs one tile up.

The two things real glTF files do that a bake must honour (DamagedHelmet does both): the
mesh sits under a node with a rotation (here 90 degrees about x, as the helmet's), a
uniform scale of 1.5 and a translation, so its world-space geometry is not its vertex
data; and its TEXCOORD_0 lies in v in [1, 2] (glTF's v-down coordinates), a whole tile
away from [0, 1], which a REPEAT sampler reads as the same texels.

The vertex data is Spot's (``fixtures/meshes/spot_triangulated.obj``) with its
area-weighted vertex normals, so a test can bake the placed file against the plain OBJ
and expect the same maps. Deterministic: running it again writes the same bytes.

Usage::

    python tools/make_placed_fixture.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pygltflib

from bumpkit.io.meshio import load_mesh
from bumpkit.mesh.geometry import vertex_normals

ROOT = Path(__file__).resolve().parent.parent
SOURCE = ROOT / "fixtures" / "meshes" / "spot_triangulated.obj"
TARGET = ROOT / "fixtures" / "gltf" / "spot_placed.glb"
#: the node's transform (glTF TRS): 90 degrees about +x, scale 1.5, a translation
ROTATION = [float(np.sin(np.pi / 4)), 0.0, 0.0, float(np.cos(np.pi / 4))]
SCALE = [1.5, 1.5, 1.5]
TRANSLATION = [0.25, -0.5, 2.0]
#: whole tiles added to glTF's v
V_TILE = 1


def make() -> pygltflib.GLTF2:
    spot = load_mesh(SOURCE).primitives[0]
    pos = np.ascontiguousarray(spot.positions, np.float32)
    nrm = np.ascontiguousarray(vertex_normals(spot.positions, spot.triangles), np.float32)
    uv = np.ascontiguousarray(np.stack([spot.uvs[:, 0], 1.0 - spot.uvs[:, 1] + V_TILE], 1), np.float32)
    idx = np.ascontiguousarray(spot.triangles, np.uint32).reshape(-1)
    blobs, views, accessors = [], [], []

    def add(array, kind, component, target, minmax=False):
        offset = sum(len(b) for b in blobs)
        data = array.tobytes()
        blobs.append(data + b"\0" * (-len(data) % 4))
        views.append(pygltflib.BufferView(buffer=0, byteOffset=offset, byteLength=len(data), target=target))
        acc = pygltflib.Accessor(bufferView=len(views) - 1, componentType=component,
                                 count=len(array) if array.ndim > 1 else array.size, type=kind)
        if minmax:
            acc.min = [float(x) for x in array.min(axis=0)]
            acc.max = [float(x) for x in array.max(axis=0)]
        accessors.append(acc)
        return len(accessors) - 1

    a_pos = add(pos, "VEC3", pygltflib.FLOAT, pygltflib.ARRAY_BUFFER, minmax=True)
    a_nrm = add(nrm, "VEC3", pygltflib.FLOAT, pygltflib.ARRAY_BUFFER)
    a_uv = add(uv, "VEC2", pygltflib.FLOAT, pygltflib.ARRAY_BUFFER)
    a_idx = add(idx, "SCALAR", pygltflib.UNSIGNED_INT, pygltflib.ELEMENT_ARRAY_BUFFER)
    blob = b"".join(blobs)
    doc = pygltflib.GLTF2(
        asset=pygltflib.Asset(version="2.0", generator="bumpkit tools/make_placed_fixture.py"),
        scene=0, scenes=[pygltflib.Scene(nodes=[0])],
        nodes=[pygltflib.Node(name="spot", mesh=0, rotation=ROTATION, scale=SCALE, translation=TRANSLATION)],
        meshes=[pygltflib.Mesh(name="spot", primitives=[pygltflib.Primitive(
            attributes=pygltflib.Attributes(POSITION=a_pos, NORMAL=a_nrm, TEXCOORD_0=a_uv), indices=a_idx,
            material=0)])],
        materials=[pygltflib.Material(name="spot", pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
            baseColorFactor=[0.8, 0.8, 0.8, 1.0], metallicFactor=0.0, roughnessFactor=0.6))],
        samplers=[pygltflib.Sampler(wrapS=pygltflib.REPEAT, wrapT=pygltflib.REPEAT)],
        accessors=accessors, bufferViews=views, buffers=[pygltflib.Buffer(byteLength=len(blob))])
    doc.set_binary_blob(blob)
    return doc


def main() -> None:
    TARGET.parent.mkdir(parents=True, exist_ok=True)
    make().save_binary(str(TARGET))
    print(f"wrote {TARGET} ({TARGET.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
