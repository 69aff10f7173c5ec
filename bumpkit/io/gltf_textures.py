"""The texture side of a glTF being written: the normal map's checks and bytes, and the
references that tie materials to textures, textures to images and samplers, and images
and accessors to buffer views, so that objects can be dropped and the rest renumbered.
"""

from __future__ import annotations

import os
import struct
import warnings
from pathlib import Path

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
