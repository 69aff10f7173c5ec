"""Geometry for delivery: ``KHR_mesh_quantization`` and ``EXT_meshopt_compression``.

:func:`pack_geometry` rewrites the vertex and index data of a document that
:func:`bumpkit.io.gltf_write.build_document` built, as gltfpack ``-cc`` stores it:

- POSITION: unsigned integers of ``position_bits`` (uint16, uint8 at 8 bits) over the mesh's
  bounding box with one uniform step; the dequantisation (translation = box minimum, uniform
  scale = step) goes into the node that places the mesh, or a child node made for it when the
  node has children or is animated (KHR_mesh_quantization: "the quantization transform can be
  applied through the node transform"). A uniform scale keeps MikkTSpace tangents unchanged.
  Positions stay float where no node can carry the transform: skinned, instanced, morphed or
  unplaced meshes, and POSITION accessors other meshes share.
- NORMAL, TANGENT: normalized signed bytes (8 bits) or shorts (more), tangent w exactly +-1;
  with meshopt, the octahedral filter (EXT_meshopt_compression, "OCTAHEDRAL").
- TEXCOORD_n: normalized uint16 on a grid of ``texcoord_bits``. Inside [0, 1] with no transform
  (the grid's steps with their bits replicated, see :func:`_uv_stream`); outside it, steps over
  the UV box of the material's texture set, dequantised by a ``KHR_texture_transform``
  offset/scale on every texture of the material that reads the set (composed with a transform
  already there, unless it rotates); a set outside [0, 1] that no texture reads stays float.
- indices: their type; with meshopt, triangles reordered for the vertex cache and fetch (the
  strip-friendly order gltfpack -cc uses) and coded in mode TRIANGLES.

Each vertex attribute is a view of its own with ``byteStride`` a multiple of 4 (both
extensions require 4-byte aligned elements). With meshopt, the compressed bytes live in the
GLB's buffer 0 and the views in a second buffer marked ``fallback`` with no data (the
extension then required), or, with ``options.fallback``, in buffer 0 beside the compressed
bytes (the extension only used). Codec: meshoptimizer's encoder through the ``meshopt``
package, vertex codec version 0 (the one EXT_meshopt_compression defines).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..io.gltf_checks import COMPONENT_DTYPES
from ..io.gltf_read import TRIANGLES, read_accessor
from ..io.gltf_textures import (TEXTURE_TRANSFORM, compact, info_get, info_set, material_texture_infos, texcoord_set,
                               view_refs)
from ..io.gltf_write import _SAFE_EXTENSIONS, ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, _accessor_refs, _index_dtype, _Packer
from .options import PackOptions, check_options

QUANTIZATION = "KHR_mesh_quantization"
MESHOPT = "EXT_meshopt_compression"
_COMPONENT_TYPES = {np.dtype(v): k for k, v in COMPONENT_DTYPES.items()}
_TYPE_NAMES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}
#: attributes whose integer storage KHR_mesh_quantization introduces
_QUANTIZED_NAMES = ("POSITION", "NORMAL", "TANGENT", "TEXCOORD_0", "TEXCOORD_1")


@dataclass
class _Stream:
    """One accessor's new storage: ``rows`` (count, width) with each row 4-byte aligned, of which
    the accessor reads the first ``components``."""

    rows: np.ndarray
    components: int
    normalized: bool = False
    filter: str | None = None  # the meshopt filter the rows were encoded with
    index: bool = False
    quantized: bool = False  # stored as KHR_mesh_quantization allows, not as core glTF does


def _padded(values: np.ndarray) -> np.ndarray:
    """Rows zero-padded to a multiple of 4 bytes (KHR_mesh_quantization's alignment rule)."""
    values = np.ascontiguousarray(values.reshape(len(values), -1))
    width = values.shape[1]
    while (width * values.dtype.itemsize) % 4:
        width += 1
    if width == values.shape[1]:
        return values
    out = np.zeros((len(values), width), values.dtype)
    out[:, :values.shape[1]] = values
    return out


def _snorm(unit: np.ndarray, bits: int) -> tuple[np.ndarray, np.dtype]:
    """Unit vectors on the grid of ``bits`` signed bits, stored as normalized int8 (8 bits) or
    int16: the grid value is scaled to the full type range so the stored vector decodes to unit
    length (a 10-bit grid in an int16 is not 511/32767 long as gltfpack leaves it)."""
    steps = (1 << (bits - 1)) - 1
    grid = np.round(np.clip(unit, -1.0, 1.0) * steps)
    if bits <= 8:
        return grid.astype(np.int8), np.dtype(np.int8)
    return np.round(grid * (32767.0 / steps)).astype(np.int16), np.dtype(np.int16)


def _unit_stream(values: np.ndarray, bits: int, meshopt_codec, tangent: bool) -> _Stream:
    """NORMAL (VEC3) or TANGENT (VEC4, w = +-1) as normalized integers, octahedral with meshopt."""
    xyz = values[:, :3].astype(np.float64)
    length = np.linalg.norm(xyz, axis=1, keepdims=True)
    xyz = np.where(length > 0, xyz / np.where(length > 0, length, 1), [[0.0, 0.0, 1.0]])
    w = np.where(values[:, 3] < 0, -1.0, 1.0) if tangent else np.zeros(len(values))
    comps = 4 if tangent else 3
    if meshopt_codec is not None:
        four = np.concatenate([xyz, w[:, None]], axis=1).astype(np.float32)
        stride = 4 if bits <= 8 else 8
        rows = meshopt_codec.encode_filter_oct(four, stride, bits).view(np.int8 if stride == 4 else np.int16)
        return _Stream(rows, comps, normalized=True, filter="OCTAHEDRAL", quantized=True)
    q, dtype = _snorm(xyz, bits)
    full = np.iinfo(dtype).max
    rows = np.concatenate([q, (w * full).astype(dtype)[:, None]], axis=1)
    return _Stream(rows, comps, normalized=True, quantized=True)


# --------------------------------------------------------------------------- the plan

def _primitive_accessors(p) -> list[int]:
    out = [v for v in vars(p.attributes).values() if v is not None]
    return out + ([p.indices] if p.indices is not None else [])


def _eligible(doc, p) -> bool:
    """A triangle list without morph targets or sparse accessors: what is rewritten."""
    if (TRIANGLES if p.mode is None else p.mode) != TRIANGLES or p.attributes.POSITION is None or p.targets:
        return False
    return all(doc.accessors[a].sparse is None for a in _primitive_accessors(p))


def _uv_plan(doc, eligible, float_access):
    """{(material, set): (lo, hi) UV box, or None where the set must stay float} for the texture
    sets that textures read. A set stays float where a primitive that is not rewritten reads it, an
    accessor serves two sets, or a texture reading it rotates (the offset/scale would not compose)."""
    boxes: dict[tuple[int, int], tuple | None] = {}
    keys_of: dict[int, set] = {}
    for mi, mesh in enumerate(doc.meshes or []):
        for pi, p in enumerate(mesh.primitives or []):
            for name, acc in vars(p.attributes).items():
                if acc is None or not name.startswith("TEXCOORD_") or p.material is None:
                    continue
                key = (p.material, int(name[9:]))
                keys_of.setdefault(acc, set()).add(key)
                uv = float_access(acc) if (mi, pi) in eligible else None
                if uv is None or (key in boxes and boxes[key] is None):
                    boxes[key] = None
                    continue
                lo, hi = uv.min(axis=0), uv.max(axis=0)
                if key in boxes:
                    lo, hi = np.minimum(boxes[key][0], lo), np.maximum(boxes[key][1], hi)
                boxes[key] = (lo, hi)
    for keys in keys_of.values():
        if len(keys) > 1:
            boxes.update(dict.fromkeys(keys))
    plans = {}
    for (mat, n), box in boxes.items():
        infos = [i for i in material_texture_infos(doc.materials[mat]) if texcoord_set(i) == n]
        if not infos:
            continue
        rotated = any(float(((info_get(i, "extensions") or {}).get(TEXTURE_TRANSFORM) or {}).get("rotation", 0.0))
                      for i in infos)
        plans[(mat, n)] = None if rotated else box
    return plans


# --------------------------------------------------------------------------- node transforms

def _quat_rotate(q, v):
    x, y, z, w = q
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def _place(doc, mesh_index: int, offset, step: float, animated: set[int]) -> int:
    """Put the dequantisation (translate ``offset``, scale ``step``) under every node placing the
    mesh; the number of nodes added."""
    import pygltflib

    added = 0
    for ni, node in enumerate(list(doc.nodes)):
        if node.mesh != mesh_index:
            continue
        if node.children or ni in animated:
            doc.nodes.append(pygltflib.Node(mesh=mesh_index, name=node.name, translation=[float(x) for x in offset],
                                            scale=[step] * 3))
            node.mesh = None
            node.children = list(node.children or []) + [len(doc.nodes) - 1]
            added += 1
        elif node.matrix is not None:
            m = np.array(node.matrix, np.float64).reshape(4, 4).T  # glTF stores column-major
            d = np.diag([step, step, step, 1.0])
            d[:3, 3] = offset
            node.matrix = [float(x) for x in (m @ d).T.reshape(-1)]
        else:
            t = np.array(node.translation or [0.0, 0.0, 0.0], np.float64)
            r = node.rotation or [0.0, 0.0, 0.0, 1.0]
            s = np.array(node.scale or [1.0, 1.0, 1.0], np.float64)
            node.translation = [float(x) for x in t + _quat_rotate(r, s * np.asarray(offset))]
            node.scale = [float(x) for x in s * step]
    return added


def _placeable_meshes(doc, prims, shared_outside) -> set[int]:
    """Meshes whose positions can be dequantised by their nodes."""
    by_mesh: dict[int, list] = {}
    for mi, pi, p in prims:
        by_mesh.setdefault(mi, []).append(p)
    nodes_of: dict[int, list] = {}
    for node in doc.nodes or []:
        if node.mesh is not None:
            nodes_of.setdefault(node.mesh, []).append(node)
    out = set()
    for mi, mesh in enumerate(doc.meshes or []):
        nodes = nodes_of.get(mi, [])
        if (not nodes or len(by_mesh.get(mi, [])) != len(mesh.primitives or [])
                or any(n.skin is not None or "EXT_mesh_gpu_instancing" in (n.extensions or {}) for n in nodes)
                or any(p.attributes.POSITION in shared_outside for p in by_mesh[mi])
                or any(doc.accessors[p.attributes.POSITION].componentType != 5126 for p in by_mesh[mi])):
            continue
        out.add(mi)
    return out


# --------------------------------------------------------------------------- the stage

def pack_geometry(doc, packer: _Packer, options: PackOptions):
    """Quantise (and with ``options.geometry == "meshopt"`` compress) the document's triangle geometry.

    Parameters
    ----------
    doc, packer : what :func:`bumpkit.io.gltf_write.build_document`'s engine returns (one
        buffer, the packer's parts); ``doc`` is changed in place.
    options : :class:`~bumpkit.pack.options.PackOptions` (``geometry``, ``*_bits``, ``fallback``)

    Returns
    -------
    (doc, packer, lines, figures) : the document and a new packer holding buffer 0; summary lines;
        ``{"geometry_bytes_in", "geometry_bytes_out", "primitives", "float_positions"}`` (bytes of the
        rewritten accessors' data before and after).
    """
    options = check_options(options)
    if options.geometry == "float" or not doc.meshes:
        return doc, packer, [f"geometry: {options.geometry}: vertex data kept as it is"], {}
    codec = None
    if options.geometry == "meshopt":
        import meshopt as codec
    if len(doc.buffers or []) != 1:
        raise InputError(f"pack geometry: the document has {len(doc.buffers or [])} buffers; expected the one "
                         "build_document writes")
    blob = packer.blob()
    buffers = [blob]
    prims = [(mi, pi, p) for mi, m in enumerate(doc.meshes) for pi, p in enumerate(m.primitives or [])
             if _eligible(doc, p)]
    uses: dict[int, int] = {}
    for value, _ in _accessor_refs(doc):
        uses[value] = uses.get(value, 0) + 1
    mesh_of = {}
    for mi, pi, p in prims:
        for a in _primitive_accessors(p):
            mesh_of.setdefault(a, set()).add(mi)
    shared_outside = {a for a, n in uses.items() if n > 1 and len(mesh_of.get(a, ())) != 1}
    cache: dict[int, np.ndarray] = {}

    def raw(acc: int) -> np.ndarray:
        if acc not in cache:
            cache[acc] = read_accessor(doc, buffers, acc, "pack geometry")
        return cache[acc]

    def float_access(acc):
        return raw(acc).astype(np.float64) if doc.accessors[acc].componentType == 5126 else None

    placeable = _placeable_meshes(doc, prims, shared_outside)
    uv_plans = _uv_plan(doc, {(mi, pi) for mi, pi, _ in prims}, float_access)
    pos_domains = {}
    for mi in placeable:
        pts = np.concatenate([raw(p.attributes.POSITION) for m2, _, p in prims if m2 == mi]).astype(np.float64)
        lo, extent = pts.min(axis=0), float((pts.max(axis=0) - pts.min(axis=0)).max())
        pos_domains[mi] = (lo, extent / ((1 << options.position_bits) - 1) if extent > 0 else 1.0)

    streams: dict[int, _Stream] = {}
    bytes_in = 0
    float_positions = 0
    uv_transforms: dict[tuple[int, int], tuple] = {}
    for mi, pi, p in prims:
        accs = [a for a in _primitive_accessors(p) if a not in streams]  # a shared one is rewritten once
        data = {a: raw(a) for a in accs}
        bytes_in += sum(d.nbytes for d in data.values())
        idx = data[p.indices].reshape(-1).astype(np.int64) if p.indices in data else None
        order, n = None, doc.accessors[p.attributes.POSITION].count
        if (codec is not None and idx is not None and len(idx) and len(accs) == len(_primitive_accessors(p))
                and all(uses.get(a, 0) == 1 for a in accs)):
            new_idx, remap, n = codec.reorder_mesh(idx.astype(np.uint32), True, True)
            order = np.argsort(remap, kind="stable")[:n]  # each new place's old vertex
            idx = new_idx.astype(np.int64)
        for name, a in vars(p.attributes).items():
            if a is None or a not in data:
                continue
            values = data[a] if order is None else data[a][order]
            acc = doc.accessors[a]
            is_float = acc.componentType == 5126
            if name == "POSITION" and is_float and mi in pos_domains:
                lo, step = pos_domains[mi]
                q = np.clip(np.round((values - lo) / step), 0, (1 << options.position_bits) - 1)
                q = q.astype(np.uint8 if options.position_bits <= 8 else np.uint16)
                streams[a] = _Stream(_padded(q), 3, quantized=True)
            elif name == "NORMAL" and is_float:
                streams[a] = _unit_stream(values, options.normal_bits, codec, tangent=False)
            elif name == "TANGENT" and is_float and values.shape[1] == 4:
                streams[a] = _unit_stream(values, options.tangent_bits, codec, tangent=True)
            elif not (name.startswith("TEXCOORD_") and is_float and _uv_stream(
                    streams, a, values, (p.material, int(name[9:])), uv_plans, uv_transforms, options.texcoord_bits)):
                float_positions += name == "POSITION" and is_float
                streams[a] = _Stream(_padded(values), values.shape[1], normalized=bool(acc.normalized),
                                     quantized=not is_float and name in _QUANTIZED_NAMES)
        if idx is not None:
            dtype = _index_dtype(n) if order is not None else COMPONENT_DTYPES[doc.accessors[p.indices].componentType]
            if codec is not None and dtype == np.uint8:
                dtype = np.uint16  # meshopt index streams are 2 or 4 bytes a value
            streams[p.indices] = _Stream(idx.astype(dtype)[:, None], 1, index=True)
    for (mat, n), (offset, scale) in uv_transforms.items():
        _add_uv_transform(doc.materials[mat], n, offset, scale)
    for mi, (lo, step) in pos_domains.items():
        animated = {ch.target.node for an in doc.animations or [] for ch in an.channels or []
                    if ch.target is not None and ch.target.node is not None}
        _place(doc, mi, lo, step, animated)
    new_packer, bytes_out = _lay_out(doc, blob, streams, codec, options.fallback)
    _mark_extensions(doc, streams, codec is not None, options.fallback, bool(uv_transforms))
    mode = "meshopt (EXT_meshopt_compression over KHR_mesh_quantization)" if codec else "KHR_mesh_quantization"
    ratio = bytes_in / bytes_out if bytes_out else 0.0
    lines = [f"geometry: {mode}: {len({(m, i) for m, i, _ in prims})} primitives, "
             f"{bytes_in} -> {bytes_out} bytes ({ratio:.2f}x smaller); positions {options.position_bits} bits, "
             f"normals {options.normal_bits}, tangents {options.tangent_bits}, texcoords {options.texcoord_bits}"]
    if float_positions:
        lines.append(f"geometry: {float_positions} POSITION accessors kept float (skinned, instanced, unplaced "
                     "or shared meshes: no node can carry their dequantisation)")
    skipped = sum(len(m.primitives or []) for m in doc.meshes) - len(prims)
    if skipped:
        lines.append(f"geometry: {skipped} primitives kept as they are (not triangle lists, morph targets "
                     "or sparse accessors)")
    figures = {"geometry_bytes_in": bytes_in, "geometry_bytes_out": bytes_out, "primitives": len(prims),
               "float_positions": float_positions}
    return doc, new_packer, lines, figures


def _uv_stream(streams, a, values, key, plans, transforms, bits) -> bool:
    """TEXCOORD as normalized uint16 on a grid of ``bits``; False where it stays float.

    UVs inside [0, 1] need no transform: step k of the grid is stored with its bits replicated
    into the low bits (k << (16 - bits) | k >> (2 bits - 16)), which decodes to k / (2**bits - 1)
    within 2e-5 at both ends, so every reader (bumpkit's UV-space checks included) gets the UVs.
    Outside [0, 1], the steps over the set's UV box with a KHR_texture_transform on the textures.
    """
    steps = (1 << bits) - 1
    if values.min() >= 0 and values.max() <= 1:
        k = np.round(values * steps).astype(np.uint32)
        streams[a] = _Stream(((k << (16 - bits)) | (k >> (2 * bits - 16))).astype(np.uint16), 2, normalized=True,
                             quantized=True)
        return True
    box = plans.get(key)
    if box is None:
        return False
    lo, hi = box
    rng = np.where(hi > lo, hi - lo, 1.0)
    q = np.round((values - lo) / rng * steps)
    transforms[key] = (lo, rng * 65535.0 / steps)
    streams[a] = _Stream(np.clip(q, 0, steps).astype(np.uint16), 2, normalized=True, quantized=True)
    return True


def _add_uv_transform(material, n: int, offset, scale) -> None:
    """Dequantise texture set ``n`` in every texture of the material reading it: uv = offset +
    scale * stored, composed after a transform already there (rotation 0: checked by the plan)."""
    for info in material_texture_infos(material):
        if texcoord_set(info) != n:
            continue
        exts = dict(info_get(info, "extensions") or {})
        old = dict(exts.get(TEXTURE_TRANSFORM) or {})
        o_off = np.array(old.get("offset", [0.0, 0.0]), np.float64)
        o_scale = np.array(old.get("scale", [1.0, 1.0]), np.float64)
        old["offset"] = [float(x) for x in o_off + o_scale * offset]
        old["scale"] = [float(x) for x in o_scale * scale]
        exts[TEXTURE_TRANSFORM] = old
        info_set(info, "extensions", exts)


def _lay_out(doc, blob: bytes, streams: dict[int, _Stream], codec, fallback: bool):
    """The new buffer 0: kept views copied, each rewritten accessor a view of its own (compressed
    with meshopt); returns (packer, bytes of the rewritten accessors' data)."""
    import pygltflib

    first_new = len(doc.bufferViews)
    new_views = {}
    for a, s in streams.items():
        acc = doc.accessors[a]
        acc.bufferView, acc.byteOffset = first_new + len(new_views), 0
        acc.componentType = _COMPONENT_TYPES[s.rows.dtype]
        acc.count = len(s.rows)
        acc.type = "SCALAR" if s.index else _TYPE_NAMES[s.components]
        acc.normalized = True if s.normalized else None
        if acc.min is not None or acc.max is not None or a == _position_of(doc, a):
            stored = s.rows[:, :s.components]
            acc.min = [float(x) for x in stored.min(axis=0)]
            acc.max = [float(x) for x in stored.max(axis=0)]
        new_views[a] = s
    doc.bufferViews = list(doc.bufferViews) + [None] * len(new_views)
    used = set(doc.extensionsUsed or []) | set(doc.extensionsRequired or [])
    referenced = {v for v, _ in view_refs(doc)}
    if used <= _SAFE_EXTENSIONS:  # else an extension may point at a view bumpkit does not track
        drop = set(range(first_new)) - referenced
        doc.bufferViews = compact(doc.bufferViews, view_refs(doc), drop)
        first_new -= len(drop)
    packer = _Packer()
    fallback_parts, fallback_offset, bytes_out = [], 0, 0
    for view in doc.bufferViews[:first_new]:
        start = view.byteOffset or 0
        packer.add(blob[start:start + view.byteLength], target=view.target, stride=view.byteStride)
        view.buffer, view.byteOffset = 0, packer.views[-1].byteOffset
        packer.views[-1] = view
    for s in new_views.values():
        plain = np.ascontiguousarray(s.rows).astype(s.rows.dtype.newbyteorder("<"), copy=False)
        target = ELEMENT_ARRAY_BUFFER if s.index else ARRAY_BUFFER
        stride = None if s.index else plain.itemsize * plain.shape[1]
        if codec is None:
            packer.add(plain, target=target, stride=stride)
            bytes_out += plain.nbytes
            continue
        if s.index:
            encoded = codec.encode_gltf_buffer(plain.reshape(-1), "TRIANGLES")
            ext = {"byteStride": plain.itemsize, "mode": "TRIANGLES", "count": len(plain)}
        else:
            encoded = codec.encode_gltf_buffer(plain, "ATTRIBUTES")
            ext = {"byteStride": stride, "mode": "ATTRIBUTES", "count": len(plain)}
            if s.filter:
                ext["filter"] = s.filter
        offset, length = packer.append(encoded)
        bytes_out += length
        ext.update(buffer=0, byteOffset=offset, byteLength=length)
        if fallback:
            view_offset, _ = packer.append(plain)
            buffer = 0
        else:
            view_offset, buffer = fallback_offset, 1
            fallback_offset += plain.nbytes + (-plain.nbytes % 4)
        packer.views.append(pygltflib.BufferView(buffer=buffer, byteOffset=view_offset, byteLength=plain.nbytes,
                                                 byteStride=stride, target=target, extensions={MESHOPT: ext}))
        fallback_parts.append(plain.nbytes)
    doc.bufferViews = packer.views
    doc.buffers = [pygltflib.Buffer(byteLength=packer.offset)]
    if codec is not None and not fallback and fallback_parts:
        doc.buffers.append(pygltflib.Buffer(byteLength=fallback_offset, extensions={MESHOPT: {"fallback": True}}))
    return packer, bytes_out


def _position_of(doc, a):
    for m in doc.meshes or []:
        for p in m.primitives or []:
            if p.attributes.POSITION == a:
                return a
    return None


def _mark_extensions(doc, streams, meshopt_used: bool, fallback: bool, transforms: bool) -> None:
    used, required = list(doc.extensionsUsed or []), list(doc.extensionsRequired or [])

    def mark(name, req):
        if name not in used:
            used.append(name)
        if req and name not in required:
            required.append(name)

    if any(s.quantized for s in streams.values()):
        mark(QUANTIZATION, True)
    if meshopt_used and streams:
        mark(MESHOPT, not fallback)
    if transforms:
        mark(TEXTURE_TRANSFORM, False)
    doc.extensionsUsed, doc.extensionsRequired = used or None, required or None
