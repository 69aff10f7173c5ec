"""glTF 2.0 writing (.glb and .gltf) with pygltflib as the document model.

A file read by :mod:`bumpkit.io.gltf_read` is written back with its materials,
textures, nodes, skins, animations and extensions preserved: only the vertex
data of the triangle primitives is replaced (new accessors), the old accessors
are dropped when nothing else uses them, and all buffers are packed into one.

Conventions handled here (see :mod:`bumpkit.conventions`): glTF's TEXCOORD_n
have v pointing down the image, bumpkit's UVs point up, so v is flipped on read
and on write. TANGENT is VEC4 float with w = +-1 and bitangent =
w * cross(normal, tangent) (glTF 2.0 spec, 3.7.2.1), which is what
:func:`bumpkit.mesh.tangents.compute.compute_tangents` returns, so it is written as is.
"""

from __future__ import annotations

import base64
import copy
import hashlib
import os
import re
import struct
import urllib.parse
from pathlib import Path

import numpy as np

from .. import __version__
from ..conventions import internal_uv_to_gltf
from ..errors import InputError, OutputError
from ..mesh.model import FileMaterial, MeshFile, Primitive
from .gltf_checks import COMPONENT_DTYPES as _DTYPES
from .gltf_read import _TYPES, TRIANGLES
from .gltf_textures import compact as _compact
from .gltf_textures import drop_normal_textures, image_bytes, normal_map_bytes
from .gltf_textures import view_refs as _view_refs
from .mapmeta import KEY, record_from_png
from .outputs import atomic_output, check_output, write_bytes_atomic, write_files_atomic
from .png import PNG_SIGNATURE
from .uris import read_uri

_COMPONENT_TYPES = {np.dtype(v): k for k, v in _DTYPES.items()}
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963

#: Extensions that reference no accessors or buffer views beyond those bumpkit
#: tracks; with any other extension present, replaced accessors are kept (unused)
#: rather than risk renumbering something an extension points at.
_SAFE_EXTENSIONS = {
    "KHR_materials_clearcoat", "KHR_materials_emissive_strength", "KHR_materials_ior",
    "KHR_materials_iridescence", "KHR_materials_sheen", "KHR_materials_specular",
    "KHR_materials_transmission", "KHR_materials_unlit", "KHR_materials_variants",
    "KHR_materials_volume", "KHR_materials_anisotropy", "KHR_materials_dispersion",
    "KHR_materials_pbrSpecularGlossiness", "KHR_texture_transform", "KHR_texture_basisu",
    "EXT_texture_webp", "EXT_texture_avif", "KHR_lights_punctual", "KHR_mesh_quantization",
    "EXT_mesh_gpu_instancing",
}


# --------------------------------------------------------------------------- writing

class _Packer:
    """Collects buffer views into one binary buffer, each view 4-byte aligned.

    Views are laid out in index order with the same 4-byte padding
    pygltflib's GLB writer applies, so its repacking leaves them in place.
    """

    def __init__(self):
        self.parts: list[bytes] = []
        self.offset = 0
        self.views: list = []

    def add(self, data: bytes, *, target: int | None = None, stride: int | None = None) -> int:
        import pygltflib

        offset, length = self.append(data)
        self.views.append(pygltflib.BufferView(buffer=0, byteOffset=offset, byteLength=length,
                                               target=target, byteStride=stride))
        return len(self.views) - 1

    def append(self, data) -> tuple[int, int]:
        """Lay ``data`` into the buffer with no view of its own (e.g. the data an extension's
        view points at); its (byteOffset, byteLength)."""
        if isinstance(data, np.ndarray):  # the array's memory, copied once into the blob
            data = memoryview(np.ascontiguousarray(data)).cast("B")
        offset, pad = self.offset, -len(data) % 4
        self.parts += [data, b"\0" * pad]
        self.offset += len(data) + pad
        return offset, len(data)

    def blob(self) -> bytes:
        return b"".join(self.parts)


def _index_dtype(n_vertices: int):
    # the largest value of each type is the primitive-restart index some APIs reserve
    # (the validator flags it), so a type is used only while every index is below it
    if n_vertices <= 0xFF:
        return np.uint8
    if n_vertices <= 0xFFFF:
        return np.uint16
    return np.uint32


def _unit(name: str, v: np.ndarray, where: str) -> np.ndarray:
    """Unit vectors for NORMAL/TANGENT; ones already within 5e-4 of unit length are kept
    bit for bit (the validator allows ~0.0067), so unchanged data round-trips exactly."""
    v = np.asarray(v)
    # squared lengths in the input precision find the rows to fix (float32 rounding
    # is ~1e-7 against a 1e-3 band); only those rows are measured in float64
    sq = np.einsum("ij,ij->i", v, v)
    off = ~((sq >= (1 - 5e-4) ** 2) & (sq <= (1 + 5e-4) ** 2))
    out = np.array(v, dtype=np.float32)
    if off.any():
        bad = v[off].astype(np.float64)
        length = np.sqrt(np.einsum("ij,ij->i", bad, bad))
        if not (length > 1e-12).all():
            raise InputError(f"{where}: {int((length <= 1e-12).sum())} zero-length {name}; cannot write glTF")
        out[off] = (bad / length[:, None]).astype(np.float32)
    return out


def _prepare(prim: Primitive, where: str) -> list[tuple[str, np.ndarray, bool]]:
    """(glTF attribute name, array to store, normalized flag), validated for the validator."""
    for field in Primitive.VERTEX_FIELDS:
        value = getattr(prim, field)
        if value is not None and not np.isfinite(value).all():
            raise InputError(f"{where}: {field} contain NaN or Inf; refusing to write them")
    t = prim.triangles
    if t.ndim != 2 or t.shape[1] != 3 or not len(t):
        raise InputError(f"{where}: triangles must be a non-empty (m, 3) array, got {t.shape}")
    if t.min() < 0 or t.max() >= prim.n_vertices:
        raise InputError(f"{where}: face indices out of range (indices {int(t.min())}..{int(t.max())}, "
                         f"{prim.n_vertices} vertices)")
    out = [("POSITION", np.ascontiguousarray(prim.positions, np.float32), False)]
    if prim.normals is not None:
        out.append(("NORMAL", _unit("normals", prim.normals, where), False))
    if prim.tangents is not None:
        t = np.array(prim.tangents, dtype=np.float32)
        t[:, :3] = _unit("tangents", t[:, :3], where)
        t[:, 3] = np.where(t[:, 3] < 0, -1.0, 1.0)  # exactly +-1 (ACCESSOR_INVALID_SIGN)
        out.append(("TANGENT", t, False))
    if prim.uvs is not None:
        out.append(("TEXCOORD_0", internal_uv_to_gltf(prim.uvs), False))
    if prim.uvs1 is not None:
        out.append(("TEXCOORD_1", internal_uv_to_gltf(prim.uvs1), False))
    if prim.colors is not None:
        out.append(("COLOR_0", np.clip(prim.colors, 0.0, 1.0).astype(np.float32), False))
    for name, extra in prim.extra.items():
        out.append((name, np.ascontiguousarray(extra.data), extra.normalized))
    return out


def _add_accessor(doc, packer: _Packer, data: np.ndarray, *, target: int | None, normalized=False,
                  minmax=False, type_=None, zeros_without_view=False) -> int:
    """Append an accessor (and its buffer view) for ``data``.

    ``zeros_without_view``: all-zero data gets no buffer view (glTF reads it as
    zeros): how exporters store an unused morph target or attribute, and what a file
    read that way is written back as.
    """
    import pygltflib

    data = np.ascontiguousarray(data)
    data2 = data.reshape(len(data), -1)
    if zeros_without_view and len(data) and not data.any():
        view = None
    else:
        view = packer.add(data.astype(data.dtype.newbyteorder("<"), copy=False), target=target)
    acc = pygltflib.Accessor(bufferView=view, byteOffset=None if view is None else 0,
                             componentType=_COMPONENT_TYPES[data.dtype],
                             count=len(data), type=type_ or _TYPES[data2.shape[1]],
                             normalized=True if normalized else None)
    if minmax and len(data):
        acc.min = [float(x) for x in data2.min(axis=0)]
        acc.max = [float(x) for x in data2.max(axis=0)]
    doc.accessors.append(acc)
    return len(doc.accessors) - 1


def _accessor_refs(doc):
    """Yield (getter, setter) pairs for every accessor reference bumpkit knows about."""
    for mesh in doc.meshes or []:
        for p in mesh.primitives or []:
            attrs = p.attributes
            for name, value in list(vars(attrs).items()):
                if value is not None:
                    yield value, (lambda v, a=attrs, n=name: setattr(a, n, v))
            if p.indices is not None:
                yield p.indices, (lambda v, p=p: setattr(p, "indices", v))
            for t in p.targets or []:
                for name in list(t):
                    yield t[name], (lambda v, t=t, n=name: t.__setitem__(n, v))
    for skin in doc.skins or []:
        if skin.inverseBindMatrices is not None:
            yield skin.inverseBindMatrices, (lambda v, s=skin: setattr(s, "inverseBindMatrices", v))
    for anim in doc.animations or []:
        for s in anim.samplers or []:
            yield s.input, (lambda v, s=s: setattr(s, "input", v))
            yield s.output, (lambda v, s=s: setattr(s, "output", v))
    for node in doc.nodes or []:
        inst = (node.extensions or {}).get("EXT_mesh_gpu_instancing")
        if isinstance(inst, dict):
            attrs = inst.get("attributes", {})
            for name in list(attrs):
                yield attrs[name], (lambda v, a=attrs, n=name: a.__setitem__(n, v))


#: Leading bytes of the image formats glTF 2.0 and its texture extensions embed.
_IMAGE_SIGNATURES = ((PNG_SIGNATURE, "image/png"), (b"\xff\xd8\xff", "image/jpeg"),
                     (b"\xabKTX 20\xbb\r\n\x1a\n", "image/ktx2"))


def _image_mime(data: bytes) -> str | None:
    """The MIME type of encoded image bytes, from their signature (None if unknown)."""
    for signature, mime in _IMAGE_SIGNATURES:
        if data.startswith(signature):
            return mime
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "image/webp"
    if data[4:12] in (b"ftypavif", b"ftypavis"):
        return "image/avif"
    return None


def _load_image_bytes(index: int, image, source: MeshFile) -> tuple[bytes, str]:
    """The bytes and MIME type of an image the file names by URI, to embed it.

    Read under the URI policy of :mod:`bumpkit.io.uris`; the MIME type is the one
    the bytes carry (a wrong ``mimeType`` is corrected), and bytes that are no known
    image (an empty file, a text file) are refused rather than embedded.
    """
    what = f"images[{index}].uri"
    data, _ = read_uri(image.uri, source.path.parent, allow_external=source.allow_external, what=what,
                       where=str(source.path))
    if not data:
        raise InputError(f"{source.path}: {what} {image.uri[:80]!r} is empty")
    mime = _image_mime(data)
    if mime is None:
        raise InputError(f"{source.path}: {what} {image.uri[:80]!r} is not a PNG, JPEG, KTX2, WebP or AVIF image")
    return data, mime




def _embedded_image_mime(index: int, image, packer: _Packer, source: MeshFile) -> str:
    """The MIME type an image kept in a buffer view carries by its bytes (a wrong
    ``mimeType`` is corrected); bytes that are no known image (HTML, text) are refused."""
    data = bytes(memoryview(packer.parts[2 * image.bufferView])[:16])  # add() keeps (view, padding) pairs
    mime = _image_mime(data)
    if mime is None:
        raise InputError(f"{source.path}: images[{index}] (bufferView {image.bufferView}) is not a PNG, JPEG, "
                         "KTX2, WebP or AVIF image")
    return mime


def build_document(primitives, *, normal_map=None, occlusion_map=None, source: MeshFile | None = None):
    """The glTF document and its binary buffer for ``primitives``.

    Returns ``(doc, blob)``: a ``pygltflib.GLTF2`` whose single buffer is ``blob``.
    """
    doc, packer = _build(primitives, normal_map=normal_map, occlusion_map=occlusion_map, source=source)
    return doc, packer.blob()


def _build(primitives, *, normal_map=None, occlusion_map=None, source: MeshFile | None = None):
    """:func:`build_document` with the buffer left as the packer's parts (no joined copy).
    """
    import pygltflib

    packer = _Packer()
    if source is not None and source.document is not None:
        doc = copy.deepcopy(source.document)
        old_buffers = source.buffers or []
    else:
        doc = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0"))
        old_buffers = []
    doc.asset.generator = f"bumpkit {__version__}"
    for name in ("accessors", "bufferViews", "meshes", "nodes", "scenes", "materials", "textures",
                 "images", "samplers", "buffers"):
        if getattr(doc, name) is None:
            setattr(doc, name, [])

    # 1. detach the primitives being replaced and drop accessors/views only they used
    replaced = {p.source_ref for p in primitives if p.source_ref is not None and doc.meshes}
    candidates: set[int] = set()
    for mi, pi in replaced:
        p = doc.meshes[mi].primitives[pi]
        candidates.update(v for v in vars(p.attributes).values() if v is not None)
        if p.indices is not None:
            candidates.add(p.indices)
        for t in p.targets or []:
            candidates.update(t.values())
        p.attributes, p.indices, p.targets = pygltflib.Attributes(POSITION=None), None, None
    used = set(doc.extensionsUsed or []) | set(doc.extensionsRequired or [])
    if candidates and used <= _SAFE_EXTENSIONS:
        still = {v for v, _ in _accessor_refs(doc)}
        drop = candidates - still
        views_before = {v for v, _ in _view_refs(doc)}
        doc.accessors = _compact(doc.accessors, _accessor_refs(doc), drop)
        views_after = {v for v, _ in _view_refs(doc)}
        doc.bufferViews = _compact(doc.bufferViews, _view_refs(doc), views_before - views_after)

    if normal_map is not None and source is not None:
        # the materials that step 3 gives the new normal texture lose their old one first
        drop_normal_textures(doc, {p.material for p in primitives if isinstance(p.material, int)
                                    and p.source_ref is not None}, str(source.path),
                              str(normal_map) if isinstance(normal_map, (str, os.PathLike)) else "the new normal map",
                              renumber=used <= _SAFE_EXTENSIONS)
    for acc in doc.accessors:
        if acc.bufferView is None:
            acc.byteOffset = None  # pygltflib defaults it to 0; glTF allows it only with a bufferView
    # 2. copy the kept buffer views into the new buffer; embed external images
    for view in doc.bufferViews:
        data = old_buffers[view.buffer][(view.byteOffset or 0):(view.byteOffset or 0) + view.byteLength]
        packer.add(data, target=view.target, stride=view.byteStride)
    for old, new in zip(doc.bufferViews, packer.views):
        old.buffer, old.byteOffset = 0, new.byteOffset
    packer.views = doc.bufferViews
    for i, image in enumerate(doc.images):
        if image.uri is not None and image.bufferView is None:
            data, mime = _load_image_bytes(i, image, source)
            image.bufferView, image.mimeType, image.uri = packer.add(data), mime, None
        elif image.bufferView is not None:  # embedded: checked by its bytes as a URI image is
            image.mimeType = _embedded_image_mime(i, image, packer, source)

    shared: dict = {}  # (bytes, mime, role) -> texture: an image many materials use is embedded once

    def texture(data: bytes, mime: str, name: str) -> int:
        key = (hashlib.sha256(data).digest(), mime, name)
        if key in shared:
            return shared[key]
        if not doc.samplers:
            doc.samplers.append(pygltflib.Sampler(magFilter=9729, minFilter=9987, wrapS=10497, wrapT=10497))
        doc.images.append(pygltflib.Image(bufferView=packer.add(data), mimeType=mime, name=name))
        doc.textures.append(pygltflib.Texture(sampler=0, source=len(doc.images) - 1))
        shared[key] = len(doc.textures) - 1
        return shared[key]

    normal_texture = None
    if normal_map is not None:
        data, mime = normal_map_bytes(normal_map)
        normal_texture = texture(data, mime, "normal")
        # the options the map was made with travel with it (bumpkit.io.mapmeta)
        record = record_from_png(data, str(normal_map) if isinstance(normal_map, (str, os.PathLike)) else "normal map")
        if record:
            doc.textures[normal_texture].extras = {KEY: record}
    occlusion_texture = None
    if occlusion_map is not None:  # linear data like a normal map: the same checks and chunk stripping
        occlusion_texture = texture(*image_bytes(occlusion_map, "occlusion map")[:2], "occlusion")

    # 3. the primitives' vertex data
    new_meshes: list[int] = []
    own_materials: dict[int, int] = {}
    for k, prim in enumerate(primitives):
        where = prim.name or f"primitive {k}"
        attributes = pygltflib.Attributes(POSITION=None)
        for name, data, normalized in _prepare(prim, where):
            target = ARRAY_BUFFER
            setattr(attributes, name, _add_accessor(doc, packer, data, target=target, normalized=normalized,
                                                    minmax=name == "POSITION",
                                                    zeros_without_view=name in prim.extra))
        dtype = _index_dtype(prim.n_vertices)
        indices = _add_accessor(doc, packer, prim.triangles.reshape(-1).astype(dtype),
                                target=ELEMENT_ARRAY_BUFFER, type_="SCALAR")
        targets = None
        if prim.targets:
            targets = [{name: _add_accessor(doc, packer, np.asarray(v, np.float32), target=ARRAY_BUFFER,
                                            minmax=name == "POSITION", zeros_without_view=True)
                        for name, v in t.items()}
                       for t in prim.targets]
        material = prim.material
        if isinstance(material, FileMaterial):
            key = id(material)
            if key not in own_materials:
                pbr = pygltflib.PbrMetallicRoughness(baseColorFactor=list(material.base_color_factor),
                                                     metallicFactor=0.0, roughnessFactor=0.5)
                if material.base_color_texture is not None:
                    pbr.baseColorTexture = pygltflib.TextureInfo(
                        index=texture(material.base_color_texture, material.mime_type, "baseColor"),
                        texCoord=material.tex_coord or None)
                doc.materials.append(pygltflib.Material(name=material.name or None, pbrMetallicRoughness=pbr))
                own_materials[key] = len(doc.materials) - 1
            material = own_materials[key]
        elif not isinstance(material, int) or prim.source_ref is None:
            material = None
        if normal_texture is not None or occlusion_texture is not None:
            if normal_texture is not None and prim.tangents is None:
                # a normal texture without TANGENT makes every viewer generate its own
                # frames (validator: MESH_PRIMITIVE_GENERATED_TANGENT_SPACE)
                raise InputError(f"{where}: a normal map needs tangents; compute them first "
                                 "(bumpkit.compute_tangents or `bumpkit tangents`)")
            if material is None:
                doc.materials.append(pygltflib.Material(
                    name="bumpkit", pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
                        metallicFactor=0.0, roughnessFactor=0.5)))
                material = len(doc.materials) - 1
            # a primitive with only a second UV set has its tangents computed on that set
            texcoord = 0 if prim.uvs is not None else 1
            if normal_texture is not None:
                doc.materials[material].normalTexture = pygltflib.NormalMaterialTexture(
                    index=normal_texture, texCoord=texcoord)
            if occlusion_texture is not None:
                doc.materials[material].occlusionTexture = pygltflib.OcclusionTextureInfo(
                    index=occlusion_texture, texCoord=texcoord)
        if prim.source_ref is not None and prim.source_ref in replaced:
            p = doc.meshes[prim.source_ref[0]].primitives[prim.source_ref[1]]
            p.attributes, p.indices, p.targets, p.mode, p.material = (attributes, indices, targets,
                                                                       TRIANGLES, material)
        else:
            doc.meshes.append(pygltflib.Mesh(name=prim.name or None, primitives=[pygltflib.Primitive(
                attributes=attributes, indices=indices, targets=targets, mode=TRIANGLES, material=material)]))
            new_meshes.append(len(doc.meshes) - 1)
    if new_meshes:
        for mi in new_meshes:
            doc.nodes.append(pygltflib.Node(mesh=mi, name=doc.meshes[mi].name))
        if not doc.scenes:
            doc.scenes.append(pygltflib.Scene(nodes=[]))
            doc.scene = 0
        scene = doc.scenes[doc.scene or 0]
        scene.nodes = list(scene.nodes or []) + list(range(len(doc.nodes) - len(new_meshes), len(doc.nodes)))
    doc.buffers = [pygltflib.Buffer(byteLength=packer.offset)]
    return doc, packer


def _glb_parts(doc, packer: _Packer) -> list:
    """The GLB container (glTF 2.0 spec, section 4.4) as a list of byte chunks.

    The same bytes pygltflib's ``save_to_bytes`` gives for this document (its JSON,
    padded with spaces; the packer's views, already laid out as pygltflib would
    repack them), without its two full copies of the binary buffer.
    """
    json_blob = doc.gltf_to_json(separators=(",", ":"), indent=None).encode("utf-8")
    json_blob += b" " * (-len(json_blob) % 4)
    bin_length = packer.offset  # a multiple of 4: every view is padded
    total = 12 + 8 + len(json_blob) + 8 + bin_length
    return [b"glTF", struct.pack("<II", 2, total), struct.pack("<I", len(json_blob)), b"JSON", json_blob,
            struct.pack("<I", bin_length), b"BIN\0", *packer.parts]


def gltf_bytes(primitives, *, binary: bool = True, normal_map=None, occlusion_map=None,
               source: MeshFile | None = None) -> bytes:
    """Encoded .glb (``binary``) or self-contained .gltf (buffer as a data URI) bytes."""
    doc, packer = _build(primitives, normal_map=normal_map, occlusion_map=occlusion_map, source=source)
    if binary:
        return b"".join(_glb_parts(doc, packer))
    doc.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(packer.blob()).decode("ascii")
    return doc.gltf_to_json(separators=(",", ":"), indent=None).encode("utf-8")


_IMAGE_SUFFIX = {"image/png": ".png", "image/jpeg": ".jpg", "image/webp": ".webp", "image/ktx2": ".ktx2"}


def external_gltf_files(doc, packer: _Packer, stem: str) -> dict[str, bytes | list]:
    """``{file name: bytes}`` of a ``.gltf`` with its resources beside it, as glTF-Transform
    writes one: ``STEM.gltf``, ``STEM.bin`` (the views that are not images) and
    ``STEM_NAME.png``/``.jpg``... per image (NAME: its name made file-safe, else its index).
    Images stay in the .bin when an extension bumpkit does not track may point at views."""
    blob, files, by_view = packer.blob(), {}, {}
    if set(doc.extensionsUsed or []) | set(doc.extensionsRequired or []) <= _SAFE_EXTENSIONS:
        for i, image in enumerate(doc.images or []):
            if image.bufferView is None:
                continue
            if image.bufferView not in by_view:
                view, ext = doc.bufferViews[image.bufferView], _IMAGE_SUFFIX.get(image.mimeType, ".bin")
                label = re.sub(r"[^A-Za-z0-9_-]+", "_", image.name or "").strip("_")[:40] or f"image{i}"
                name = f"{stem}_{label}{ext}" if f"{stem}_{label}{ext}" not in files else f"{stem}_{label}_{i}{ext}"
                files[name] = blob[(view.byteOffset or 0):(view.byteOffset or 0) + view.byteLength]
                by_view[image.bufferView] = name
            image.uri, image.bufferView = urllib.parse.quote(by_view[image.bufferView]), None
    if by_view:  # the image views leave the buffer; the others close up, 4-byte aligned
        doc.bufferViews = _compact(doc.bufferViews, _view_refs(doc), set(by_view))
        repacked = _Packer()
        for view in doc.bufferViews:
            start, view.byteOffset = view.byteOffset or 0, repacked.offset
            repacked.add(blob[start:start + view.byteLength], target=view.target, stride=view.byteStride)
        blob = repacked.blob()
    import pygltflib

    doc.buffers = [pygltflib.Buffer(byteLength=len(blob), uri=urllib.parse.quote(f"{stem}.bin"))] if blob else []
    json_blob = doc.gltf_to_json(separators=(",", ":"), indent=None).encode("utf-8")
    return {f"{stem}.gltf": json_blob, **({f"{stem}.bin": blob} if blob else {}), **files}


def write_glb(path, primitives, *, normal_map=None, occlusion_map=None, force: bool = False,
              source: MeshFile | None = None, inputs=(), embed: bool = False) -> Path:
    """Write primitives as glTF 2.0: ``.glb`` (binary) or ``.gltf`` (JSON with its resources).

    A ``.gltf`` is written as glTF-Transform writes one: ``OUT.gltf``, ``OUT.bin`` and one
    file per image beside it (:func:`external_gltf_files`), all or none, none replacing an
    existing file unless ``force``; ``embed=True`` puts everything in the JSON as data URIs
    instead.

    Parameters
    ----------
    path : output file; the suffix picks the container.
    primitives : list of :class:`~bumpkit.io.meshio.Primitive`. Each is written with
        POSITION (with min/max), NORMAL, TANGENT, TEXCOORD_0/1, COLOR_0 where
        present, extra attributes and morph targets, and indices of the smallest
        sufficient type.
    normal_map : path or bytes of a PNG/JPEG to embed as every written material's
        normalTexture (colour-space chunks removed: normal maps are linear).
    occlusion_map : path or bytes of a PNG/JPEG to embed as every written material's
        occlusionTexture (ambient occlusion in the red channel, linear).
    force : overwrite an existing output.
    source : the :class:`~bumpkit.io.meshio.MeshFile` the primitives came from; for
        glTF input its materials, textures, nodes and animations are kept and
        primitives with a ``source_ref`` replace theirs.
    inputs : paths the output must not overwrite (``source.path`` is always one).
    """
    path = Path(path)
    if path.suffix.lower() not in (".glb", ".gltf"):
        raise OutputError(f"{path}: glTF output must end in .glb or .gltf")
    if not primitives:
        raise InputError(f"{path}: nothing to write (no primitives)")
    inputs = list(inputs) + ([source.path] if source is not None else [])
    for image in (normal_map, occlusion_map):
        if isinstance(image, (str, os.PathLike)):
            inputs.append(image)

    check_output(path, force=force, inputs=inputs)  # fail before the work
    if path.suffix.lower() != ".glb" and embed:
        data = gltf_bytes(primitives, binary=False, normal_map=normal_map, occlusion_map=occlusion_map,
                          source=source)
        return write_bytes_atomic(path, data, force=force, inputs=inputs)
    if path.suffix.lower() != ".glb":
        doc, packer = _build(primitives, normal_map=normal_map, occlusion_map=occlusion_map, source=source)
        files = external_gltf_files(doc, packer, path.stem)
        write_files_atomic({path.parent / name: data for name, data in files.items()}, force=force,
                           inputs=inputs)
        return path
    parts = _glb_parts(*_build(primitives, normal_map=normal_map, occlusion_map=occlusion_map, source=source))
    with atomic_output(path, force=force, inputs=inputs) as tmp, open(tmp, "wb") as fh:
        fh.writelines(parts)  # straight from the arrays' memory
    return path


def shift_texcoords(doc, materials, by: int = 1) -> None:
    """Point every texture of ``materials`` at TEXCOORD_(n + by).

    After :func:`bumpkit.mesh.unwrap.unwrap` moves the file's UVs from TEXCOORD_0 to
    TEXCOORD_1, the textures painted on them must follow.
    """

    def walk(obj):
        if isinstance(obj, dict):
            if "index" in obj and isinstance(obj.get("index"), int) and ("texCoord" in obj or len(obj) <= 4):
                obj["texCoord"] = int(obj.get("texCoord") or 0) + by
            for v in obj.values():
                walk(v)
        elif isinstance(obj, list):
            for v in obj:
                walk(v)

    for mi in sorted(set(materials)):
        mat = doc.materials[mi]
        pbr = mat.pbrMetallicRoughness
        infos = [mat.normalTexture, mat.occlusionTexture, mat.emissiveTexture]
        if pbr is not None:
            infos += [pbr.baseColorTexture, pbr.metallicRoughnessTexture]
        for info in infos:
            if info is not None:
                info.texCoord = int(info.texCoord or 0) + by
        walk(mat.extensions or {})
