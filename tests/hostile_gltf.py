"""A small valid glTF document to break on purpose, and the GLB container to put it in.

``base_gltf()`` returns ``(gltf, blob)``: a JSON dict and its binary buffer holding a
textured, skinned, animated quad (two triangles) with every kind of reference the
readers follow: POSITION, NORMAL, TEXCOORD_0, a custom uint8 VEC4 ``_LEAK``
attribute, a morph target stored as a sparse accessor over zeros, uint16 indices,
a material with an embedded PNG, a skin and an animation. Tests mutate one field and
check the verdict; ``glb(gltf, blob)`` encodes it (GLB spec, glTF 2.0 section 4.4).
"""

from __future__ import annotations

import copy
import io
import json
import struct

import numpy as np

POSITIONS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
NORMALS = np.tile(np.array([[0, 0, 1]], np.float32), (4, 1))
UVS = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)  # glTF v-down
LEAK = np.array([[10, 20, 30, 40]] * 4, np.uint8)
INDICES = np.array([0, 1, 2, 0, 2, 3], np.uint16)


def _png(size: int = 4) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.new("RGB", (size, size), (200, 120, 40)).save(buf, format="PNG")
    return buf.getvalue()


def base_gltf() -> tuple[dict, bytes]:
    """A valid document (the Khronos validator: 0 errors, 0 warnings) and its buffer."""
    parts, views = [], []

    def add(data: bytes, **extra) -> int:
        offset = sum(len(p) for p in parts)
        parts.append(data + b"\0" * (-len(data) % 4))
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(data), **extra})
        return len(views) - 1

    v_pos = add(POSITIONS.tobytes(), target=34962)
    v_nrm = add(NORMALS.tobytes(), target=34962)
    v_uv = add(UVS.tobytes(), target=34962)
    v_leak = add(LEAK.tobytes(), byteStride=4, target=34962)
    v_idx = add(INDICES.tobytes(), target=34963)
    v_sp_idx = add(np.array([2], np.uint8).tobytes())
    v_sp_val = add(np.array([[0, 0, 0.25]], np.float32).tobytes())
    v_time = add(np.array([0.0, 1.0], np.float32).tobytes())
    v_trans = add(np.array([[0, 0, 0], [0, 0, 1]], np.float32).tobytes())
    v_ibm = add(np.eye(4, dtype=np.float32).reshape(-1).tobytes())
    v_joints = add(np.zeros((4, 4), np.uint8).tobytes(), target=34962)
    v_weights = add(np.tile(np.array([1, 0, 0, 0], np.float32), 4).tobytes(), target=34962)
    v_img = add(_png())
    blob = b"".join(parts)
    gltf = {
        "asset": {"version": "2.0", "generator": "bumpkit tests"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0, "skin": 0, "name": "quad"}, {"name": "joint"}],
        "meshes": [{"name": "quad", "primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2, "_LEAK": 3,
                           "JOINTS_0": 10, "WEIGHTS_0": 11},
            "indices": 4, "material": 0, "mode": 4,
            "targets": [{"POSITION": 5}]}], "weights": [0.0]}],
        "accessors": [
            {"bufferView": v_pos, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": v_nrm, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": v_uv, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": v_leak, "componentType": 5121, "normalized": True, "count": 4, "type": "VEC4"},
            {"bufferView": v_idx, "componentType": 5123, "count": 6, "type": "SCALAR"},
            {"componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0.25],
             "sparse": {"count": 1, "indices": {"bufferView": v_sp_idx, "componentType": 5121},
                        "values": {"bufferView": v_sp_val}}},
            {"bufferView": v_time, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1]},
            {"bufferView": v_trans, "componentType": 5126, "count": 2, "type": "VEC3"},
            {"bufferView": v_ibm, "componentType": 5126, "count": 1, "type": "MAT4"},
            {"componentType": 5126, "count": 1, "type": "SCALAR"},  # spare, unused by default
            {"bufferView": v_joints, "componentType": 5121, "count": 4, "type": "VEC4"},
            {"bufferView": v_weights, "componentType": 5126, "count": 4, "type": "VEC4"},
        ],
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob)}],
        "materials": [{"name": "orange", "pbrMetallicRoughness": {
            "baseColorTexture": {"index": 0}, "metallicFactor": 0.0}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9729, "minFilter": 9729}],
        "images": [{"bufferView": v_img, "mimeType": "image/png"}],
        "skins": [{"joints": [1], "inverseBindMatrices": 8}],
        "animations": [{"samplers": [{"input": 6, "output": 7}],
                        "channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}}]}],
    }
    return gltf, blob


def glb(gltf: dict, blob: bytes | None, *, json_text: bytes | None = None) -> bytes:
    """GLB bytes of ``gltf`` (or of raw ``json_text``) and ``blob``."""
    text = json_text if json_text is not None else json.dumps(gltf).encode()
    text += b" " * (-len(text) % 4)
    chunks = struct.pack("<I", len(text)) + b"JSON" + text
    if blob is not None:
        blob = blob + b"\0" * (-len(blob) % 4)
        chunks += struct.pack("<I", len(blob)) + b"BIN\0" + blob
    return b"glTF" + struct.pack("<II", 2, 12 + len(chunks)) + chunks


def mutated(change) -> tuple[dict, bytes]:
    """``base_gltf()`` with ``change(gltf)`` applied to a deep copy."""
    gltf, blob = base_gltf()
    gltf = copy.deepcopy(gltf)
    change(gltf)
    return gltf, blob


PNG = _png()


def external_gltf(folder, *, buffer_uri: str = "model.bin", image_uri: str = "tex.png", write_files=True):
    """``base_gltf()`` as ``folder/model.gltf`` naming its buffer and image by URI.

    With ``write_files`` the buffer and the PNG are written beside it under the
    default names (tests place them elsewhere for the hostile URIs).
    """
    from pathlib import Path

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    gltf, blob = base_gltf()
    gltf["buffers"][0]["uri"] = buffer_uri
    gltf["images"][0] = {"uri": image_uri}
    if write_files:
        (folder / "model.bin").write_bytes(blob)
        (folder / "tex.png").write_bytes(PNG)
    path = folder / "model.gltf"
    path.write_text(json.dumps(gltf))
    return path, blob
