"""The texture stage of packing: every material texture re-encoded for delivery, by its role.

- Normal maps: decoded to unit vectors (z < 0 clamped, lengths renormalised, both counted in a
  warning), brought to sides that are multiples of 4 and within ``max_size`` on their vectors
  (:func:`bumpkit.maps.normal_utils.resize_normals`), a full mip chain built on the vectors
  (:func:`bumpkit.maps.mips.normal_mip_chain`), UASTC in KTX2 with a linear DFD. With
  ``normal_codec="bc5"`` a two-channel BC5 KTX2 of the same chain is made as well, as a separate
  file (engines that rebuild z load it; glTF's ``normalTexture`` cannot be BC5, so the glTF keeps
  the UASTC map).
- Roughness: per mip level, the material's roughness (``roughnessFactor`` times the G channel of
  its metallicRoughness texture, or the factor alone: a derived texture) is widened by the spread
  of that level's averaged normals (:func:`bumpkit.maps.mips.roughness_mip_chain`), at the normal
  map's size, into a new metallicRoughness texture; the factor becomes 1.
- baseColor, emissive: sRGB (ETC1S by default, UASTC when asked), mips averaged in linear light.
  occlusion, metallicRoughness: linear UASTC.

Images are marked ``KHR_texture_basisu`` (the texture's ``source`` dropped and the extension
required, or, with ``fallback``, the PNG kept as ``source`` and the extension only used). A KTX2
image in the input is kept as it is (never encoded twice); its PNG fallback, where it has one, is
what gets packed. With ``textures="png"`` the same level 0 (:func:`normal_base`, :func:`colour_base`)
is written as PNG instead, no chain and no roughness filter. The helpers are pure array
functions; only :func:`pack_textures` touches the document.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..io.gltf_textures import BASISU, compact, image_refs, texture_refs, texture_source, view_refs
from ..io.gltf_write import _SAFE_EXTENSIONS, _Packer
from ..io.images import decode_image, encode_png, quantise, unit_samples
from ..io.png import PNG_SIGNATURE
from ..io.ktx2 import encode_basis, encode_bc5
from ..maps.colour import linear_to_srgb, srgb_to_linear
from ..maps.mips import downsample, mip_sizes, normal_mip_chain, roughness_mip_chain
from ..maps.normal_utils import renormalize, resize_normals
from .options import PackOptions, check_options

KTX2_MIME = "image/ktx2"
COLOUR_ROLES = ("baseColor", "emissive")
LINEAR_ROLES = ("normal", "occlusion", "metallicRoughness")
#: bytes a texel takes on the GPU after transcoding: UASTC -> BC7/ASTC 4x4 (8 bpp); ETC1S -> BC1/ETC1
#: (4 bpp) without alpha, BC3/ETC2 EAC (8 bpp) with it; BC5 8 bpp
GPU_BYTES_PER_TEXEL = {"uastc": 1.0, "etc1s": 0.5, "etc1s+alpha": 1.0, "bc5": 1.0}


@dataclass
class PackedTexture:
    """One texture's packed levels and what was done to it."""

    data: bytes
    codec: str
    size: tuple[int, int]  # (width, height) of level 0
    levels: int
    gpu_bytes: int
    rgba8_bytes: int
    notes: list[str] = field(default_factory=list)


# --------------------------------------------------------------------------- arrays

def storage_size(height: int, width: int, max_size: int | None) -> tuple[int, int]:
    """(h, w) a texture is packed at: within ``max_size`` (aspect kept) and multiples of 4
    (rounded down, at least 4), as KHR_texture_basisu requires of level 0."""
    h, w = height, width
    if max_size is not None and max(h, w) > max_size:
        scale = max_size / max(h, w)
        h, w = max(1, int(h * scale)), max(1, int(w * scale))
    return max(4, h // 4 * 4), max(4, w // 4 * 4)


def _resample(values: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Linear data (H, W[, C]) to ``size``: the exact area mean when shrinking, bilinear otherwise."""
    from scipy import ndimage

    v = np.asarray(values, np.float32)
    if v.shape[:2] == tuple(size):
        return v
    if size[0] <= v.shape[0] and size[1] <= v.shape[1]:
        return downsample(v, size)
    zoom = (size[0] / v.shape[0], size[1] / v.shape[1]) + (1,) * (v.ndim - 2)
    return ndimage.zoom(v, zoom, order=1, mode="grid-wrap", grid_mode=True).astype(np.float32)


def _gpu_bytes(codec: str, sizes) -> int:
    return int(sum(GPU_BYTES_PER_TEXEL[codec] * (-(-h // 4) * 4) * (-(-w // 4) * 4) for h, w in sizes))


def _encoded(levels_u8, codec: str, *, srgb: bool, options: PackOptions, notes) -> PackedTexture:
    sizes = [a.shape[:2] for a in levels_u8]
    alpha = bool((levels_u8[0][..., 3] < 255).any())
    data = encode_basis(levels_u8, codec=codec, srgb=srgb, uastc_level=options.uastc_level,
                        uastc_rdo=options.uastc_rdo, etc1s_quality=options.etc1s_quality)
    gpu = _gpu_bytes(codec + ("+alpha" if codec == "etc1s" and alpha else ""), sizes)
    h, w = sizes[0]
    return PackedTexture(data, codec, (w, h), len(sizes), gpu, int(sum(4 * a * b for a, b in sizes)), notes)


def _rgba(levels: list[np.ndarray]) -> list[np.ndarray]:
    """[0, 1] float levels (h, w, C) -> RGBA8 (C = 1: gray; 2: gray + alpha; 3: opaque)."""
    out = []
    for v in levels:
        v = v[..., None] if v.ndim == 2 else v
        c = v.shape[2]
        rgba = np.empty(v.shape[:2] + (4,), np.uint8)
        rgba[..., :3] = quantise(v[..., :1] if c <= 2 else v[..., :3], 8)  # gray broadcast to RGB
        rgba[..., 3] = quantise(v[..., -1], 8) if c in (2, 4) else 255
        out.append(rgba)
    return out


def normal_base(image: np.ndarray, options: PackOptions, name: str = "normal map"):
    """An encoded normal map as unit vectors at its packed size, and the notes said about it.

    Returns ``(normals, notes)``: (h, w, 3) float32 unit vectors (z < 0 clamped, lengths
    renormalised, resized on the vectors within ``max_size`` and to multiples of 4).
    """
    normals, checks = renormalize(image, checks=True)
    notes = []
    off = checks.texels - int(round(checks.unit_share * checks.texels))
    if checks.below_surface or off:
        notes.append(f"{name}: warning: renormalised {off} of {checks.texels} texels that were not unit "
                     f"vectors with z > 0 ({checks.below_surface} with z < 0, clamped to 0)")
    H, W = normals.shape[:2]
    h, w = storage_size(H, W, options.max_size)
    if (h, w) != (H, W):
        why = []
        if options.max_size is not None and max(H, W) > options.max_size:
            why.append(f"max_size {options.max_size}")
        if H % 4 or W % 4:
            why.append("sides must be multiples of 4")
        notes.append(f"{name}: warning: resized {W}x{H} -> {w}x{h} on its unit vectors ({', '.join(why)})")
        normals = resize_normals(normals, (h, w))
    return normals, notes


def normal_levels(image: np.ndarray, options: PackOptions, name: str = "normal map"):
    """The unit-vector mip chain of an encoded normal map at its packed size, and the notes said about it.

    Returns ``(chain, notes)``: :func:`bumpkit.maps.mips.normal_mip_chain` levels of :func:`normal_base`.
    """
    normals, notes = normal_base(image, options, name)
    return normal_mip_chain(normals, filter=options.mip_filter, unit=True), notes


def encode_normal_chain(chain, options: PackOptions) -> PackedTexture:
    """UASTC KTX2 of a normal chain (xyz encoded as (n + 1) / 2, 8 bits, alpha 255), linear."""
    levels = _rgba([lv.normals * 0.5 + 0.5 for lv in chain])
    return _encoded(levels, "uastc", srgb=False, options=options, notes=[])


def encode_normal_bc5(chain) -> PackedTexture:
    """Two-channel BC5 KTX2 of a normal chain (x, y; z rebuilt by the engine)."""
    levels = [np.ascontiguousarray(quantise(lv.normals[..., :2] * 0.5 + 0.5, 8)) for lv in chain]
    sizes = [a.shape[:2] for a in levels]
    h, w = sizes[0]
    return PackedTexture(encode_bc5(levels), "bc5", (w, h), len(sizes), _gpu_bytes("bc5", sizes),
                         int(sum(4 * a * b for a, b in sizes)))


def roughness_levels(chain, roughness, other=None, *, options: PackOptions) -> list[np.ndarray]:
    """metallicRoughness levels (h, w, 3) in [0, 1] for ``chain``: G the prefiltered roughness,
    R and B ``other``'s (H, W, 2) R and B averaged per level (1 where there is no texture)."""
    rough = roughness_mip_chain(roughness, chain, filter=options.mip_filter, widen=options.roughness_filter)
    out, rb = [], None
    for k, g in enumerate(rough):
        size = g.shape
        if other is None:
            rb = np.ones(size + (2,), np.float32)
        else:
            rb = other if k == 0 else downsample(rb, size, filter=options.mip_filter)
        out.append(np.dstack([rb[..., 0], g, rb[..., 1]]))
    return out


def colour_base(image: np.ndarray, options: PackOptions, *, srgb: bool, name: str):
    """A colour or data texture as float [0, 1] samples at its packed size, and the notes said
    about it; sRGB colour comes back in linear light (resized there)."""
    v = unit_samples(image)
    notes = []
    H, W = v.shape[:2]
    h, w = storage_size(H, W, options.max_size)
    linear = v.copy()
    if srgb:
        linear[..., :3] = srgb_to_linear(np.clip(v[..., :3], 0, 1)) if v.ndim == 3 else srgb_to_linear(v)
    if (h, w) != (H, W):
        notes.append(f"{name}: warning: resized {W}x{H} -> {w}x{h} (max_size or sides not multiples of 4)")
        linear = _resample(linear, (h, w))
    return linear, notes


def _to_srgb(level: np.ndarray) -> None:
    if level.ndim == 3:
        level[..., :3] = linear_to_srgb(level[..., :3])
    else:
        level[...] = linear_to_srgb(level)


def colour_levels(image: np.ndarray, options: PackOptions, *, srgb: bool, name: str):
    """Float [0, 1] mip levels of a colour or data texture at its packed size (sRGB: averaged in linear light)."""
    linear, notes = colour_base(image, options, srgb=srgb, name=name)
    levels = [linear]
    for size in mip_sizes(*linear.shape[:2])[1:]:
        levels.append(downsample(levels[-1], size, filter="box"))
    if srgb:
        for lv in levels:
            _to_srgb(lv)
    return levels, notes


# --------------------------------------------------------------------------- the document

def _view_bytes(packer: _Packer, view: int) -> bytes:
    return bytes(memoryview(packer.parts[2 * view]))  # add() keeps (data, padding) pairs


def _roles(doc) -> dict[int, list[tuple[str, int]]]:
    """texture index -> [(role, material index)] over the materials' core texture slots."""
    roles: dict[int, list] = {}
    for mi, mat in enumerate(doc.materials or []):
        pbr = mat.pbrMetallicRoughness
        for role, info in (("normal", mat.normalTexture), ("occlusion", mat.occlusionTexture),
                           ("emissive", mat.emissiveTexture),
                           ("baseColor", pbr.baseColorTexture if pbr else None),
                           ("metallicRoughness", pbr.metallicRoughnessTexture if pbr else None)):
            if info is not None and info.index is not None:
                roles.setdefault(info.index, []).append((role, mi))
    return roles


def _source(doc, packer, tex: int) -> tuple[int | None, bytes | None, bool]:
    """(image index, bytes, already KTX2) of a texture's packable source: its plain source, or a
    KHR_texture_basisu image when that is all it has."""
    image = texture_source(doc.textures[tex], plain_first=True)
    if image is None or doc.images[image].bufferView is None:
        return None, None, False
    data = _view_bytes(packer, doc.images[image].bufferView)
    return image, data, doc.images[image].mimeType == KTX2_MIME


def _add_texture(doc, packer, packed: PackedTexture, *, like: int, png: bytes | None, name: str,
                 options: PackOptions) -> int:
    """A new texture for ``packed`` with the sampler of texture ``like``; PNG fallback if given."""
    import pygltflib

    doc.images.append(pygltflib.Image(bufferView=packer.add(packed.data), mimeType=KTX2_MIME, name=name))
    ktx = len(doc.images) - 1
    fallback = None
    if png is not None and options.fallback:
        doc.images.append(pygltflib.Image(bufferView=packer.add(png), mimeType="image/png", name=name))
        fallback = len(doc.images) - 1
    doc.textures.append(pygltflib.Texture(sampler=doc.textures[like].sampler, source=fallback,
                                          extensions={BASISU: {"source": ktx}}))
    return len(doc.textures) - 1


def _retarget(doc, tex: int, ktx_image: int, fallback: bool) -> None:
    t = doc.textures[tex]
    t.extensions = dict(t.extensions or {})
    t.extensions[BASISU] = {"source": ktx_image}
    if not fallback:
        t.source = None


def _prune(doc, packer: _Packer) -> _Packer:
    """Drop the textures no material uses, the images no texture uses and the buffer views nothing
    uses; repack the buffer."""
    used_ext = set(doc.extensionsUsed or []) | set(doc.extensionsRequired or [])
    if not used_ext <= _SAFE_EXTENSIONS | {BASISU}:
        return packer  # an extension bumpkit does not track may point at views
    used = {i for i, _ in texture_refs(doc)}
    doc.textures = compact(doc.textures, texture_refs(doc), set(range(len(doc.textures))) - used)
    used = {i for i, _ in image_refs(doc)}
    doc.images = compact(doc.images, image_refs(doc), set(range(len(doc.images))) - used)
    keep = {v for v, _ in view_refs(doc)}
    old = [_view_bytes(packer, v) for v in range(len(doc.bufferViews))]
    drop = set(range(len(doc.bufferViews))) - keep
    kept = [i for i in range(len(doc.bufferViews)) if i not in drop]
    views = compact(doc.bufferViews, view_refs(doc), drop)
    fresh = _Packer()
    for i, view in zip(kept, views):
        fresh.add(old[i], target=view.target, stride=view.byteStride)
        view.buffer, view.byteOffset = 0, fresh.views[-1].byteOffset
    fresh.views = views
    doc.bufferViews = views
    doc.buffers[0].byteLength = fresh.offset
    return fresh


def pack_textures(doc, packer: _Packer, source=None, options: PackOptions | None = None):
    """Re-encode the material textures of ``doc`` for delivery (module notes).

    Parameters
    ----------
    doc, packer : what :func:`bumpkit.io.gltf_write._build` returns (every image embedded).
    source : the :class:`~bumpkit.mesh.model.MeshFile` read, named in messages (or None).
    options : :class:`~bumpkit.pack.options.PackOptions` (default :data:`~bumpkit.pack.options.DEFAULTS`).

    Returns
    -------
    (doc, packer, lines, figures) : the document and packer changed; one summary line per
        texture (warnings included); ``figures`` with ``textures`` (per texture: role, codec,
        size, levels, bytes, GPU bytes, RGBA8 bytes, seconds) and ``side_files`` (name -> bytes:
        the BC5 normal maps, which no glTF may carry).
    """
    options = check_options(options or PackOptions())
    where = str(source.path) if source is not None and getattr(source, "path", None) else "glTF"
    lines: list[str] = []
    figures: dict = {"textures": [], "side_files": {}}
    if options.textures == "keep" or not doc.textures:
        lines.append(f"{where}: textures kept as they are" if doc.textures else f"{where}: no textures")
        return doc, packer, lines, figures
    if options.textures == "png":
        return _pack_png(doc, packer, options, where, lines, figures)
    roles = _roles(doc)
    done: dict[int, int] = {}  # texture -> its KTX2 image
    first_new = len(doc.textures)  # textures from here on are the derived ones made below
    encoded_any = False

    def record(tex, role, packed: PackedTexture, seconds, source_bytes):
        figures["textures"].append(dict(texture=tex, role=role, codec=packed.codec, size=list(packed.size),
                                        levels=packed.levels, bytes=len(packed.data), source_bytes=source_bytes,
                                        gpu_bytes=packed.gpu_bytes, rgba8_bytes=packed.rgba8_bytes,
                                        seconds=round(seconds, 3)))
        lines.extend(packed.notes)
        w, h = packed.size
        lines.append(f"{where}: texture {tex} ({role}): {packed.codec.upper()} KTX2 {w}x{h}, {packed.levels} levels, "
                     f"{len(packed.data)} bytes (was {source_bytes})")

    # 1. normal maps, and the roughness their mips imply
    for tex, uses in sorted(roles.items()):
        if not any(r == "normal" for r, _ in uses):
            continue
        if any(r != "normal" for r, _ in uses):
            other = sorted({r for r, _ in uses} - {"normal"})
            lines.append(f"{where}: texture {tex} is a normal map and also {', '.join(other)}: kept as it is")
            continue
        image, data, is_ktx2 = _source(doc, packer, tex)
        if data is None or is_ktx2:
            lines.append(f"{where}: texture {tex} (normal): {'already KTX2, kept' if is_ktx2 else 'no image'}")
            continue
        t0 = time.perf_counter()
        name = f"texture {tex} (normal)"
        pixels = decode_image(data, f"{where}: {name}")
        if pixels.ndim != 3 or pixels.shape[2] < 3:
            channels = 1 if pixels.ndim == 2 else pixels.shape[2]
            raise InputError(f"{where}: {name} has {channels} channel(s); a normal map has 3")
        chain, notes = normal_levels(pixels, options, f"{where}: {name}")
        packed = encode_normal_chain(chain, options)
        packed.notes = notes
        done[tex] = _new_image(doc, packer, packed.data, f"normal{tex}")
        record(tex, "normal", packed, time.perf_counter() - t0, len(data))
        encoded_any = True
        if options.normal_codec == "bc5":
            bc5 = encode_normal_bc5(chain)
            figures["side_files"][f"normal{tex}.bc5.ktx2"] = bc5.data
            lines.append(f"{where}: texture {tex} (normal): BC5 KTX2 {bc5.size[0]}x{bc5.size[1]}, {bc5.levels} levels, "
                         f"{len(bc5.data)} bytes, a separate file (glTF's normalTexture cannot be BC5; the glTF "
                         "keeps the UASTC map)")
        for _, mi in uses:
            _filter_roughness(doc, packer, mi, tex, chain, options, lines, figures, where)

    # 2. the other textures by their colour space (a metallicRoughness texture that step 1 replaced
    # everywhere is used no more: packed by nobody, dropped)
    for tex, uses in sorted(_roles(doc).items()):
        kinds = {r for r, _ in uses}
        if "normal" in kinds or tex in done or tex >= first_new:
            continue
        srgb = bool(kinds & set(COLOUR_ROLES))
        if srgb and kinds & set(LINEAR_ROLES):
            lines.append(f"{where}: texture {tex} is both colour and data ({', '.join(sorted(kinds))}): kept as it is")
            continue
        image, data, is_ktx2 = _source(doc, packer, tex)
        if data is None or is_ktx2:
            lines.append(f"{where}: texture {tex}: {'already KTX2, kept' if is_ktx2 else 'no image'}")
            continue
        t0 = time.perf_counter()
        role = "/".join(sorted(kinds))
        levels, notes = colour_levels(decode_image(data, f"{where}: texture {tex}"), options, srgb=srgb,
                                      name=f"{where}: texture {tex} ({role})")
        codec = options.colour_codec if srgb else options.data_codec
        packed = _encoded(_rgba(levels), codec, srgb=srgb, options=options, notes=notes)
        done[tex] = _new_image(doc, packer, packed.data, f"{role}{tex}")
        record(tex, role, packed, time.perf_counter() - t0, len(data))
        encoded_any = True

    for tex, image in done.items():
        _retarget(doc, tex, image, options.fallback)
    if encoded_any or any(BASISU in (t.extensions or {}) for t in doc.textures):
        doc.extensionsUsed = sorted(set(doc.extensionsUsed or []) | {BASISU})
        required = set(doc.extensionsRequired or [])
        if options.fallback:
            required.discard(BASISU)
        elif all(t.source is None for t in doc.textures if BASISU in (t.extensions or {})):
            required.add(BASISU)
        doc.extensionsRequired = sorted(required) or None
    packer = _prune(doc, packer)
    return doc, packer, lines, figures


def _new_image(doc, packer: _Packer, data: bytes, name: str, mime: str = KTX2_MIME) -> int:
    import pygltflib

    doc.images.append(pygltflib.Image(bufferView=packer.add(data), mimeType=mime, name=name))
    return len(doc.images) - 1


def _pack_png(doc, packer: _Packer, options: PackOptions, where: str, lines: list, figures: dict):
    """``textures="png"``: every material texture at its packed size as PNG, normal maps renormalised
    and resized on their unit vectors, colour resized in linear light; 16 bits where the source had
    more than 8. A PNG holds no mip chain, so the roughness filter has nowhere to go: not applied."""
    for tex, uses in sorted(_roles(doc).items()):
        kinds = {r for r, _ in uses}
        role = "/".join(sorted(kinds))
        image, data, is_ktx2 = _source(doc, packer, tex)
        if data is None or is_ktx2:
            lines.append(f"{where}: texture {tex}: {'already KTX2, kept' if is_ktx2 else 'no image'}")
            continue
        normal, srgb = kinds == {"normal"}, bool(kinds & set(COLOUR_ROLES))
        if ("normal" in kinds and not normal) or (srgb and kinds & set(LINEAR_ROLES)):
            lines.append(f"{where}: texture {tex} has roles of different kinds ({role}): kept as it is")
            continue
        t0 = time.perf_counter()
        name = f"{where}: texture {tex} ({role})"
        pixels = decode_image(data, name)
        bits = 8 if pixels.dtype == np.uint8 else 16
        if normal:
            if pixels.ndim != 3 or pixels.shape[2] < 3:
                raise InputError(f"{name} has {1 if pixels.ndim == 2 else pixels.shape[2]} channel(s); "
                                 "a normal map has 3")
            values, notes = normal_base(pixels, options, name)
            values = values * 0.5 + 0.5
        else:
            values, notes = colour_base(pixels, options, srgb=srgb, name=name)
            if srgb:
                _to_srgb(values)
        if not notes and data.startswith(PNG_SIGNATURE):
            lines.append(f"{name}: PNG {pixels.shape[1]}x{pixels.shape[0]}, nothing to change: kept")
            continue
        png = encode_png(quantise(values, bits))
        doc.textures[tex].source = _new_image(doc, packer, png, f"{role}{tex}", "image/png")
        h, w = values.shape[:2]
        figures["textures"].append(dict(texture=tex, role=role, codec="png", size=[w, h], levels=1, bytes=len(png),
                                        source_bytes=len(data), seconds=round(time.perf_counter() - t0, 3)))
        lines.extend(notes)
        lines.append(f"{name}: PNG {w}x{h}, {bits} bits, {len(png)} bytes (was {len(data)})")
    if options.roughness_filter and any(r == "normal" for uses in _roles(doc).values() for r, _ in uses):
        lines.append(f"{where}: roughness not filtered (a PNG holds no mip chain to filter it for)")
    return doc, _prune(doc, packer), lines, figures


def _filter_roughness(doc, packer, mi: int, normal_tex: int, chain, options, lines, figures, where) -> None:
    """Give material ``mi`` a metallicRoughness texture at the normal map's size whose G channel is
    its roughness widened per mip by the normal map's spread (the factor folded in, then 1)."""
    import pygltflib

    mat = doc.materials[mi]
    if not options.roughness_filter:
        return
    if mat.pbrMetallicRoughness is None:
        mat.pbrMetallicRoughness = pygltflib.PbrMetallicRoughness()
    pbr = mat.pbrMetallicRoughness
    factor = 1.0 if pbr.roughnessFactor is None else float(pbr.roughnessFactor)
    info = pbr.metallicRoughnessTexture
    normal_info = mat.normalTexture
    h0, w0 = chain[0].length.shape
    t0 = time.perf_counter()
    if info is not None:
        if (info.texCoord or 0) != (normal_info.texCoord or 0) or info.extensions or normal_info.extensions:
            lines.append(f"{where}: material {mi}: roughness not filtered (its metallicRoughness texture uses "
                         "another UV set or a texture transform)")
            return
        _, data, is_ktx2 = _source(doc, packer, info.index)
        if data is None or is_ktx2:
            lines.append(f"{where}: material {mi}: roughness not filtered (metallicRoughness texture already KTX2)")
            return
        mr = unit_samples(decode_image(data, f"{where}: texture {info.index} (metallicRoughness)"))
        mr = np.repeat(mr[..., None], 3, axis=2) if mr.ndim == 2 else mr[..., :3]
        mr = _resample(mr, (h0, w0))
        rough, other = factor * mr[..., 1], mr[..., [0, 2]]
        what = f"metallicRoughness texture {info.index} (x roughnessFactor {factor:g})"
    else:
        rough, other = np.float32(factor), None
        what = f"roughnessFactor {factor:g} (a derived texture)"
    levels = roughness_levels(chain, rough, other, options=options)
    packed = _encoded(_rgba(levels), options.data_codec, srgb=False, options=options, notes=[])
    png = encode_png(_rgba(levels[:1])[0][..., :3]) if options.fallback else None
    tex = _add_texture(doc, packer, packed, like=normal_tex, png=png, name=f"roughness{mi}", options=options)
    pbr.metallicRoughnessTexture = pygltflib.TextureInfo(index=tex, texCoord=normal_info.texCoord)
    pbr.roughnessFactor = 1.0
    figures["textures"].append(dict(texture=tex, role="metallicRoughness (prefiltered)", codec=packed.codec,
                                    size=list(packed.size), levels=packed.levels, bytes=len(packed.data),
                                    source_bytes=0, gpu_bytes=packed.gpu_bytes, rgba8_bytes=packed.rgba8_bytes,
                                    seconds=round(time.perf_counter() - t0, 3)))
    lines.append(f"{where}: material {mi}: metallicRoughness texture {tex} from {what}, G widened per mip by "
                 f"normal texture {normal_tex}'s spread, {packed.levels} levels, {len(packed.data)} bytes; "
                 "roughnessFactor set to 1")
