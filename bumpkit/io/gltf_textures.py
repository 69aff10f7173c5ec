"""The texture side of a glTF being written: the normal map's checks and bytes, and the
references that tie materials to textures, textures to images and samplers, and images
and accessors to buffer views, so that objects can be dropped and the rest renumbered.
"""

from __future__ import annotations

import os
import struct
import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError
from .images import decode_image
from .png import PNG_SIGNATURE

#: the texture extension whose ``source`` is a KTX2 image (Basis Universal); :func:`decode_image`
#: transcodes it, so every reader of a texture can follow it
BASISU = "KHR_texture_basisu"


def texture_source(texture, *, plain_first: bool = False) -> int | None:
    """The image index a pygltflib texture samples, or None.

    A reader shows what a viewer with ``KHR_texture_basisu`` shows: the extension's KTX2 image,
    else the core ``source`` (the PNG/JPEG fallback, when there is one). ``plain_first`` takes the
    core source first: what packing re-encodes (never a compressed image twice).
    """
    ext = (texture.extensions or {}).get(BASISU)
    ktx = ext.get("source") if isinstance(ext, dict) and isinstance(ext.get("source"), int) else None
    first, second = (texture.source, ktx) if plain_first else (ktx, texture.source)
    return first if first is not None else second


def view_refs(doc):
    for acc in doc.accessors or []:
        if acc.bufferView is not None:
            yield acc.bufferView, (lambda v, a=acc: setattr(a, "bufferView", v))
        if acc.sparse is not None:
            for part in (acc.sparse.indices, acc.sparse.values):
                yield part.bufferView, (lambda v, p=part: setattr(p, "bufferView", v))
    for image in doc.images or []:
        if image.bufferView is not None:
            yield image.bufferView, (lambda v, i=image: setattr(i, "bufferView", v))


def compact(items: list, refs, drop: set[int]) -> list:
    """Remove ``drop`` from ``items`` and renumber every reference."""
    if not drop:
        return items
    remap, kept = {}, []
    for i, item in enumerate(items):
        if i not in drop:
            remap[i] = len(kept)
            kept.append(item)
    for value, setter in list(refs):
        setter(remap[value])
    return kept


def linear_png(data: bytes) -> bytes:
    """Drop the colour-space chunks (sRGB, gAMA, cHRM, iCCP) of a PNG: normal maps are linear data."""
    out, i = [data[:8]], 8
    while i + 8 <= len(data):
        (length,) = struct.unpack(">I", data[i:i + 4])
        ctype = data[i + 4:i + 8]
        end = i + 12 + length
        if ctype not in (b"sRGB", b"gAMA", b"cHRM", b"iCCP"):
            out.append(data[i:end])
        i = end
    return b"".join(out)


def image_bytes(image, what: str) -> tuple[bytes, str, tuple]:
    """Encoded bytes, MIME type and decoded shape of ``image`` (a path to a PNG/JPEG, or bytes)."""
    name = what
    if isinstance(image, (str, os.PathLike)):
        name = str(image)
        try:
            data = Path(image).read_bytes()
        except OSError as exc:
            raise InputError(f"{name}: cannot read {what} ({exc.strerror})") from None
    else:
        data = bytes(image)
    if data.startswith(PNG_SIGNATURE):
        mime = "image/png"
    elif data.startswith(b"\xff\xd8\xff"):
        mime = "image/jpeg"
    else:
        raise InputError(f"{name}: {what} must be a PNG or JPEG image (glTF 2.0 core formats)")
    # decoded once through the one image path: catches truncated files, applies the
    # header checks and the current pixel limit
    shape = decode_image(data, name).shape
    return (linear_png(data) if mime == "image/png" else data), mime, shape


def normal_map_bytes(normal_map) -> tuple[bytes, str]:
    """Encoded image bytes and MIME type for ``normal_map`` (a path to a PNG/JPEG, or bytes).

    A normal texture's RGB holds the normal's x, y, z (glTF 2.0, 3.9.3): a gray image (a
    height map, the usual mix-up) is refused rather than embedded as one.
    """
    data, mime, shape = image_bytes(normal_map, "normal map")
    if len(shape) == 2 or shape[2] < 3:
        name = str(normal_map) if isinstance(normal_map, (str, os.PathLike)) else "normal map"
        kind = "gray" if len(shape) == 2 else "gray+alpha"
        raise InputError(f"{name}: a normal map needs 3 or 4 channels (RGB: the normal's x, y, z), this image is "
                         f"{kind}: a height map? make its normal map first")
    return data, mime


def texture_refs(doc):
    """Yield (texture index, setter) for every texture reference of the materials, their
    extensions included (texture infos there are objects with an integer ``index``)."""
    def walk(obj):
        if isinstance(obj, dict):
            if isinstance(obj.get("index"), int):
                yield obj["index"], (lambda v, o=obj: o.__setitem__("index", v))
            for v in obj.values():
                yield from walk(v)
        elif isinstance(obj, list):
            for v in obj:
                yield from walk(v)

    for mat in doc.materials or []:
        pbr = mat.pbrMetallicRoughness
        infos = [mat.normalTexture, mat.occlusionTexture, mat.emissiveTexture]
        if pbr is not None:
            infos += [pbr.baseColorTexture, pbr.metallicRoughnessTexture]
        for info in infos:
            if info is not None and info.index is not None:
                yield info.index, (lambda v, i=info: setattr(i, "index", v))
        yield from walk(mat.extensions or {})


def image_refs(doc):
    """(image index, setter) of every texture's source, its extensions' sources included
    (KHR_texture_basisu, EXT_texture_webp, EXT_texture_avif)."""
    for tex in doc.textures or []:
        if tex.source is not None:
            yield tex.source, (lambda v, t=tex: setattr(t, "source", v))
        for ext in (tex.extensions or {}).values():
            if isinstance(ext, dict) and isinstance(ext.get("source"), int):
                yield ext["source"], (lambda v, e=ext: e.__setitem__("source", v))


def sampler_refs(doc):
    for tex in doc.textures or []:
        if tex.sampler is not None:
            yield tex.sampler, (lambda v, t=tex: setattr(t, "sampler", v))


def drop_normal_textures(doc, materials: set[int], where: str, replacement: str, renumber: bool) -> None:
    """Take the normal texture off ``materials`` (a new one replaces it), say so, and (with
    ``renumber``) drop the texture, image, sampler and buffer view nothing references any more."""
    old = {}
    for m in sorted(materials):
        info = doc.materials[m].normalTexture if 0 <= m < len(doc.materials) else None
        if info is not None and info.index is not None:
            old[m] = info.index
            doc.materials[m].normalTexture = None
    if not old:
        return
    listed = ", ".join(f"material {m} (texture {t})" for m, t in old.items())
    warnings.warn(f"{where}: {listed} already had a normal texture; replaced by {replacement}", stacklevel=3)
    if not renumber:  # an extension bumpkit does not know may point at them: kept, unused
        return
    textures = set(old.values()) - {i for i, _ in texture_refs(doc)}
    images = {doc.textures[t].source for t in textures if doc.textures[t].source is not None}
    samplers = {doc.textures[t].sampler for t in textures if doc.textures[t].sampler is not None}
    doc.textures = compact(doc.textures, texture_refs(doc), textures)
    images -= {i for i, _ in image_refs(doc)}
    samplers -= {i for i, _ in sampler_refs(doc)}
    views = {doc.images[i].bufferView for i in images if doc.images[i].bufferView is not None}
    doc.images = compact(doc.images, image_refs(doc), images)
    doc.samplers = compact(doc.samplers, sampler_refs(doc), samplers)
    views -= {v for v, _ in view_refs(doc)}
    doc.bufferViews = compact(doc.bufferViews, view_refs(doc), views)


#: the glTF UV flip (u, v) -> (u, 1 - v) as an affine matrix; it is its own inverse
_FLIP_V = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, 1.0]])


def texture_transform_matrix(ext: dict | None) -> np.ndarray:
    """KHR_texture_transform (offset, rotation, scale) -> (3, 3) float64 acting on internal v-up UVs.

    The extension defines ``uv' = T(offset) R(rotation) S(scale) uv`` on glTF's v-down UVs,
    with R = mat3(cos, sin, 0, -sin, cos, 0, 0, 0, 1) in GLSL's column order; bumpkit's
    UVs are (u, 1 - v), so the matrix returned is F T R S F with F that flip.
    """
    ext = ext or {}
    ox, oy = (float(x) for x in ext.get("offset", (0.0, 0.0)))
    r = float(ext.get("rotation", 0.0))
    sx, sy = (float(x) for x in ext.get("scale", (1.0, 1.0)))
    c, s = np.cos(r), np.sin(r)
    t = np.array([[1.0, 0.0, ox], [0.0, 1.0, oy], [0.0, 0.0, 1.0]])
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    m = _FLIP_V @ t @ rot @ np.diag([sx, sy, 1.0]) @ _FLIP_V
    if not np.isfinite(m).all():
        raise InputError("KHR_texture_transform: offset, rotation and scale must be finite")
    return m


TEXTURE_TRANSFORM = "KHR_texture_transform"


def material_texture_infos(material) -> list:
    """Every textureInfo a material reads: its core slots (pygltflib objects) and those inside its
    extensions (dicts, e.g. KHR_materials_clearcoat's), in that order."""
    pbr = material.pbrMetallicRoughness
    core = [material.normalTexture, material.occlusionTexture, material.emissiveTexture]
    if pbr is not None:
        core += [pbr.baseColorTexture, pbr.metallicRoughnessTexture]
    out = [i for i in core if i is not None]

    def walk(obj):
        if isinstance(obj, dict):
            if isinstance(obj.get("index"), int):
                out.append(obj)
            for v in obj.values():
                walk(v)
        elif isinstance(obj, list):
            for v in obj:
                walk(v)

    walk(material.extensions or {})
    return out


def info_get(info, key):
    """A field of a textureInfo, a pygltflib object or an extension's dict."""
    return info.get(key) if isinstance(info, dict) else getattr(info, key)


def info_set(info, key, value):
    """Set (or, with None, remove) a field of a textureInfo, a pygltflib object or a dict."""
    if isinstance(info, dict):
        if value is None:
            info.pop(key, None)
        else:
            info[key] = value
    else:
        setattr(info, key, value)


def texcoord_set(info) -> int:
    """The TEXCOORD_n a textureInfo reads: KHR_texture_transform's ``texCoord`` overrides its own."""
    ext = (info_get(info, "extensions") or {}).get(TEXTURE_TRANSFORM)
    if isinstance(ext, dict) and isinstance(ext.get("texCoord"), int):
        return ext["texCoord"]
    return int(info_get(info, "texCoord") or 0)


def apply_dequantising_transforms(doc, prims, quantised: list[set[int]]) -> int:
    """Move the KHR_texture_transform that dequantises quantised UVs into the UVs themselves.

    A KHR_mesh_quantization writer (gltfpack ``-cc``) stores TEXCOORD_n as normalised integers
    and puts the scale and offset that restore them on every textureInfo of the material that
    reads set n (core slots and those inside material extensions alike). What bumpkit computes
    in UV space outside the shaders (verify's texel checks and convention test, the bake's
    charts and UDIM tiles, texel densities) must see the restored UVs: read raw, a gltfpack
    file's normal map failed verify as "mixed conventions". (MikkTSpace tangents do not change:
    a scale per axis changes the lengths of dP/du and dP/dv, not their directions.) So where
    every textureInfo of a material on set n carries the same transform without rotation, and
    every primitive drawn with that material stores set n quantised (``quantised[k]`` holds the
    sets primitive k stores so), the transform is applied to those primitives' UVs (internal
    v-up, :func:`texture_transform_matrix`) and removed from the textureInfos: what a viewer
    draws is unchanged. Returns how many (material, set) pairs were moved.
    """
    moved = 0
    for mi, mat in enumerate(doc.materials or []):
        users = [k for k, p in enumerate(prims) if p.material == mi]
        if not users:
            continue
        by_set: dict[int, list] = {}
        for info in material_texture_infos(mat):
            by_set.setdefault(texcoord_set(info), []).append(info)
        for n, infos in by_set.items():
            exts = [(info_get(i, "extensions") or {}).get(TEXTURE_TRANSFORM) for i in infos]
            first = exts[0]
            if (first is None or any(e != first for e in exts) or float(first.get("rotation", 0.0)) != 0.0
                    or not all(n in quantised[k] for k in users) or n not in (0, 1)):
                continue
            m = texture_transform_matrix(first)
            for k in users:
                name = "uvs" if n == 0 else "uvs1"
                uv = getattr(prims[k], name)
                if uv is not None:
                    setattr(prims[k], name, (uv.astype(np.float64) @ m[:2, :2].T + m[:2, 2]).astype(np.float32))
            for info in infos:
                rest = {k: v for k, v in info_get(info, "extensions").items() if k != TEXTURE_TRANSFORM}
                info_set(info, "extensions", rest or None)
                info_set(info, "texCoord", n)  # the transform's texCoord, which overrode it, is gone with it
            moved += 1
    if moved and not any(TEXTURE_TRANSFORM in (info_get(i, "extensions") or {}) for mat in doc.materials or []
                         for i in material_texture_infos(mat)):
        doc.extensionsUsed = [e for e in doc.extensionsUsed or [] if e != TEXTURE_TRANSFORM] or None
        doc.extensionsRequired = [e for e in doc.extensionsRequired or [] if e != TEXTURE_TRANSFORM] or None
    return moved
