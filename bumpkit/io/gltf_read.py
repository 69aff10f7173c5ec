"""glTF 2.0 reading (.glb and .gltf) into :class:`~bumpkit.io.meshio.MeshFile`, keeping the document.

The pygltflib document and the bytes of every buffer are kept so
:func:`bumpkit.io.gltf_write.write_glb` can write the file back with its materials,
textures, nodes, skins, animations and extensions preserved. TEXCOORD_n are
flipped from glTF's v-down to bumpkit's v-up on read (see
:mod:`bumpkit.conventions`); normalised integer attributes become float as the
spec defines; sparse accessors are applied.
"""

from __future__ import annotations

import json
import os
import struct
import warnings
from pathlib import Path

import numpy as np

from ..conventions import gltf_uv_to_internal
from ..errors import InputError
from ..mesh.model import ExtraAttribute, MeshFile, Primitive
from . import gltf_meshopt
from .gltf_checks import accessor_layout, check_document, parse_json
from .gltf_scene import scene_instances
from .gltf_textures import apply_dequantising_transforms
from .uris import MAX_RESOURCE_BYTES, read_uri

_TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}
TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN = 4, 5, 6
#: Extensions a file may require that bumpkit reads correctly: geometry it decodes or reads as
#: stored (meshopt, quantised attributes), texture and material data it keeps or passes on. A
#: file requiring any other is refused, naming them (its geometry could mean something else).
READABLE_REQUIRED = frozenset({
    *gltf_meshopt.NAMES, "KHR_mesh_quantization", "KHR_texture_transform", "KHR_texture_basisu",
    "EXT_texture_webp", "EXT_texture_avif", "KHR_materials_pbrSpecularGlossiness", "KHR_materials_unlit",
    "KHR_lights_punctual",
})


def _read_document(path: Path, allow_external: bool = False):
    import pygltflib

    size = path.stat().st_size
    if size > MAX_RESOURCE_BYTES:  # bounded before it is read, as every resource it names
        raise InputError(f"{path}: {size} bytes, over the {MAX_RESOURCE_BYTES >> 20} MiB limit of a glTF file")
    data = path.read_bytes()
    bin_chunk = None
    if data[:4] == b"glTF":
        if len(data) < 20:
            raise InputError(f"{path}: truncated GLB (header incomplete)")
        version, length = struct.unpack_from("<II", data, 4)
        if version != 2:
            raise InputError(f"{path}: GLB version {version}; only glTF 2.0 is supported")
        if length > len(data):
            raise InputError(f"{path}: truncated GLB ({len(data)} bytes, header says {length})")
        jlen, jtype = struct.unpack_from("<II", data, 12)
        if jtype != 0x4E4F534A or 20 + jlen > length:
            raise InputError(f"{path}: corrupt GLB (first chunk is not a complete JSON chunk)")
        text = data[20:20 + jlen]
        offset = 20 + jlen
        if offset + 8 <= length:
            blen, btype = struct.unpack_from("<II", data, offset)
            if btype == 0x004E4942:
                if offset + 8 + blen > length:
                    raise InputError(f"{path}: truncated GLB (binary chunk incomplete)")
                bin_chunk = data[offset + 8:offset + 8 + blen]
    elif path.suffix.lower() == ".glb":
        raise InputError(f"{path}: not a GLB file (bad magic bytes)")
    else:
        text = data
    parsed = parse_json(text, str(path))
    check_document(parsed, str(path))  # every index and byte range, before anything is read
    try:
        with warnings.catch_warnings():  # dataclasses_json warns about every defaulted field
            warnings.simplefilter("ignore")
            doc = pygltflib.GLTF2.from_json(json.dumps(parsed, allow_nan=False), infer_missing=True)
    except (ValueError, TypeError, KeyError, AttributeError) as exc:
        raise InputError(f"{path}: not valid glTF JSON ({type(exc).__name__}: {exc})") from None
    if not str(getattr(doc.asset, "version", "")).startswith("2."):
        raise InputError(f"{path}: glTF version {doc.asset.version!r}; only 2.0 is supported")
    used = set(doc.extensionsUsed or []) | set(doc.extensionsRequired or [])
    if "KHR_draco_mesh_compression" in used:
        raise InputError(f"{path}: KHR_draco_mesh_compression compressed geometry is not supported; decompress "
                         "it first (e.g. `gltf-transform copy in.glb out.glb`), or use EXT_meshopt_compression")
    unknown = sorted(set(doc.extensionsRequired or []) - READABLE_REQUIRED)
    if unknown:
        raise InputError(f"{path}: requires glTF extensions bumpkit does not read: {', '.join(unknown)}")
    buffers = []
    for i, buf in enumerate(doc.buffers or []):
        if buf.uri is None and gltf_meshopt.is_fallback_buffer(buf) and (i != 0 or bin_chunk is None):
            buffers.append(None)  # decoded into below
            continue
        if buf.uri is None:
            if i != 0 or bin_chunk is None:
                raise InputError(f"{path}: buffer {i} has no uri and there is no GLB binary chunk")
            blob = bin_chunk
            if len(blob) < buf.byteLength:
                raise InputError(f"{path}: buffer {i} is truncated ({len(blob)} of {buf.byteLength} bytes)")
        else:  # exactly byteLength bytes, under the URI policy of bumpkit.io.uris
            blob, _ = read_uri(buf.uri, path.parent, allow_external=allow_external, length=buf.byteLength,
                               what=f"buffers[{i}].uri", where=str(path))
        buffers.append(bytes(blob))
    if used & set(gltf_meshopt.NAMES) or None in buffers:
        buffers = gltf_meshopt.decode_views(doc, buffers, str(path))
    return doc, buffers


def _view_bytes(doc, buffers, view_index: int, where: str) -> memoryview:
    try:
        view = doc.bufferViews[view_index]
        buf = buffers[view.buffer]
    except (IndexError, TypeError):
        raise InputError(f"{where}: buffer view {view_index} does not exist") from None
    start, length = view.byteOffset or 0, view.byteLength
    if not (isinstance(start, int) and isinstance(length, int) and start >= 0 and length >= 1):
        raise InputError(f"{where}: buffer view {view_index} has an invalid byteOffset or byteLength")
    if start + length > len(buf):
        raise InputError(f"{where}: buffer view {view_index} runs past the end of its buffer")
    return memoryview(buf)[start:start + length]


def read_accessor(doc, buffers, index: int, where: str = "glTF") -> np.ndarray:
    """Accessor ``index`` as an (count, components) array in its stored dtype (sparse applied).

    Every offset, stride and count is checked against its buffer view before the view
    is read (:func:`bumpkit.io.gltf_checks.accessor_layout`); InputError otherwise.
    """
    layout = accessor_layout(doc.accessors, doc.bufferViews, index, where)
    count, ncomp, dtype = layout.count, layout.ncomp, layout.dtype
    elem = dtype.itemsize * ncomp
    if layout.view is None:
        out = np.zeros((count, ncomp), dtype)
    else:
        raw = np.frombuffer(_view_bytes(doc, buffers, layout.view, where), dtype=np.uint8)
        # bounds checked: offset >= 0, offset + stride * (count - 1) + elem <= len(raw), stride >= elem
        rows = np.lib.stride_tricks.as_strided(raw[layout.offset:], shape=(count, elem), strides=(layout.stride, 1))
        out = np.ascontiguousarray(rows).view(dtype).reshape(count, ncomp)
        if not out.flags.writeable:  # a view of the file's bytes: own the data
            out = out.copy()
    if layout.sparse is not None:
        scount, iview, ioffset, idx_dtype, vview, voffset = layout.sparse
        iv = _view_bytes(doc, buffers, iview, where)
        vv = _view_bytes(doc, buffers, vview, where)
        ids = np.frombuffer(iv, idx_dtype, scount, ioffset).astype(np.int64)
        vals = np.frombuffer(vv, dtype, scount * ncomp, voffset).reshape(-1, ncomp)
        if ids.min() < 0 or ids.max() >= count:
            raise InputError(f"{where}: sparse accessor {index} has indices out of range")
        out = out.copy()
        out[ids] = vals
    return out


def _to_float(values: np.ndarray, normalized: bool) -> np.ndarray:
    """Normalised integer -> float as the glTF spec defines (3.11, e.g. max(c / 127, -1))."""
    if values.dtype == np.float32 or not normalized:
        return values.astype(np.float32, copy=False)
    info = np.iinfo(values.dtype)
    out = values.astype(np.float32) / float(info.max)
    return np.maximum(out, -1.0) if info.min < 0 else out


def _triangles(mode: int, idx: np.ndarray) -> np.ndarray:
    if mode == TRIANGLES:
        return idx[: len(idx) // 3 * 3].reshape(-1, 3)
    if len(idx) < 3:
        return np.zeros((0, 3), np.int64)
    k = np.arange(len(idx) - 2)
    if mode == TRIANGLE_STRIP:  # odd triangles swap two corners to keep the winding
        a, b = np.where(k % 2 == 0, k, k + 1), np.where(k % 2 == 0, k + 1, k)
        return np.stack([idx[a], idx[b], idx[k + 2]], axis=1)
    return np.stack([np.full_like(k, idx[0]), idx[k + 1], idx[k + 2]], axis=1)  # fan


def _drop_unused_vertices(prim: Primitive) -> Primitive:
    """Keep only the vertices the triangles use.

    Exporters often share one set of vertex accessors between several primitives
    (each drawing a range of it); written back per primitive, the whole set would
    be copied once per primitive.
    """
    used = np.zeros(prim.n_vertices, dtype=bool)
    used[prim.triangles] = True
    if used.all():
        return prim
    keep = np.flatnonzero(used)
    new_index = np.full(prim.n_vertices, -1, dtype=np.int64)
    new_index[keep] = np.arange(len(keep))
    return prim.take_vertices(keep, new_index[prim.triangles])


def read_gltf(path: str | os.PathLike, *, allow_external: bool = False) -> MeshFile:
    """Read a .glb/.gltf into a :class:`MeshFile` keeping the document for write-back.

    Buffers and images named by URI are read under the policy of
    :mod:`bumpkit.io.uris`: relative to the file, inside its folder unless
    ``allow_external`` (kept in ``MeshFile.allow_external`` for the images read later).

    Every triangle primitive (modes TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN) becomes a
    :class:`Primitive`; point and line primitives stay in the document untouched.
    ``MeshFile.instances`` places them as the default scene does
    (:func:`bumpkit.io.gltf_scene.scene_instances`).
    """
    path = Path(path)
    doc, buffers = _read_document(path, allow_external)
    prims: list[Primitive] = []
    quantised: list[set[int]] = []  # per primitive, the UV sets stored as (normalised) integers
    mesh_primitives: dict[int, list[int]] = {}
    other_modes = 0
    for mi, mesh in enumerate(doc.meshes or []):
        for pi, p in enumerate(mesh.primitives or []):
            where = f"{path} (mesh {mi} {mesh.name or ''!s} primitive {pi})".replace("  ", " ")
            mode = TRIANGLES if p.mode is None else p.mode
            attrs = {k: v for k, v in vars(p.attributes).items() if v is not None}
            if mode not in (TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN) or "POSITION" not in attrs:
                other_modes += 1
                continue

            def get(name, _attrs=attrs, _where=where):
                acc = doc.accessors[_attrs[name]] if 0 <= _attrs[name] < len(doc.accessors or []) else None
                if acc is None:
                    raise InputError(f"{_where}: attribute {name} points at a missing accessor")
                return read_accessor(doc, buffers, _attrs[name], _where), bool(acc.normalized)

            positions, norm = get("POSITION")
            n = len(positions)
            if p.indices is not None:
                idx = read_accessor(doc, buffers, p.indices, where).reshape(-1).astype(np.int64)
            else:
                idx = np.arange(n, dtype=np.int64)
            quantised_sets: set[int] = set()
            prim = Primitive(positions=_to_float(positions, norm), triangles=_triangles(mode, idx),
                             name=mesh.name or f"mesh{mi}", material=p.material, source_ref=(mi, pi))
            if prim.triangles.size and (prim.triangles.min() < 0 or prim.triangles.max() >= n):
                raise InputError(f"{where}: face indices out of range (max {int(prim.triangles.max())}, "
                                 f"{n} vertices)")
            prim.triangles = prim.triangles.astype(np.int32)
            for name, value in attrs.items():
                if name == "POSITION":
                    continue
                data, normalized = get(name)
                if len(data) != n:
                    raise InputError(f"{where}: attribute {name} has {len(data)} values for {n} vertices")
                if name == "NORMAL":
                    prim.normals = _to_float(data, normalized)
                elif name == "TANGENT" and data.shape[1] == 4:
                    prim.tangents = _to_float(data, normalized)
                elif name in ("TEXCOORD_0", "TEXCOORD_1"):
                    if data.dtype != np.float32:  # KHR_mesh_quantization: its transform may dequantise it
                        quantised_sets.add(int(name[-1]))
                    uv = gltf_uv_to_internal(_to_float(data, normalized))
                    setattr(prim, "uvs" if name == "TEXCOORD_0" else "uvs1", uv)
                elif name == "COLOR_0":
                    c = _to_float(data, normalized)
                    if c.shape[1] == 3:
                        c = np.concatenate([c, np.ones((n, 1), np.float32)], axis=1)
                    prim.colors = c
                else:
                    prim.extra[name] = ExtraAttribute(data, _TYPES.get(data.shape[1], "VEC4"), normalized)
            for t in p.targets or []:
                target = {}
                for name, acc_index in t.items():
                    data = read_accessor(doc, buffers, acc_index, where)
                    target[name] = _to_float(data, bool(doc.accessors[acc_index].normalized))
                prim.targets.append(target)
            mesh_primitives.setdefault(mi, []).append(len(prims))
            prims.append(_drop_unused_vertices(prim))
            quantised.append(quantised_sets)
    apply_dequantising_transforms(doc, prims, quantised)
    if not prims:
        if other_modes:
            raise InputError(f"{path}: no triangles (only point or line primitives: a point cloud "
                             "or wireframe, not a triangle mesh)")
        raise InputError(f"{path}: empty glTF (no mesh primitives)")
    return MeshFile(path=path, format=path.suffix.lower()[1:], primitives=prims, document=doc,
                    buffers=buffers, instances=scene_instances(doc, mesh_primitives, str(path)),
                    allow_external=allow_external)
