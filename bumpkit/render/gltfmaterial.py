"""A glTF 2.0 material -> :class:`~bumpkit.render.materials.Material` (its maps decoded).

Mapping (glTF 2.0 spec, 3.9 Materials):

- ``pbrMetallicRoughness.baseColorTexture`` x ``baseColorFactor`` -> base map / colour (sRGB)
- ``normalTexture`` (+ ``scale``) -> normal map, OpenGL convention as glTF requires
- ``pbrMetallicRoughness.metallicRoughnessTexture`` green channel = roughness, so
  gloss map = 1 - G, times ``1 - roughnessFactor``; its blue channel = metallic map,
  times ``metallicFactor`` (default 1; read by the "pbr" look only)
- ``emissiveTexture`` x ``emissiveFactor`` (x ``KHR_materials_emissive_strength``'s
  ``emissiveStrength``) -> emissive
- ``occlusionTexture`` (red channel, ``strength``) -> occlusion map, on the ambient light
- ``alphaMode`` / ``alphaCutoff`` (default 0.5) / ``doubleSided``

glTF keeps no light map or displacement map: those come from flags only. Each map keeps
its ``texCoord`` (0 or 1; others are refused) and its ``KHR_texture_transform``
(:func:`texture_transform_matrix`), in ``Material.uv_sets`` / ``Material.uv_transforms``.
"""

from __future__ import annotations

import contextlib
import contextvars
import hashlib
import warnings

import numpy as np

from ..errors import InputError
from ..io.gltf_textures import TEXTURE_TRANSFORM, texcoord_set, texture_source, texture_transform_matrix
from ..io.images import decode_image
from ..io.uris import read_uri
from .materials import Material
from ..mesh.model import FileMaterial


def _image_bytes(doc, buffers, image_index: int, mesh_file, where: str) -> bytes:
    try:
        image = doc.images[image_index]
    except (IndexError, TypeError):
        raise InputError(f"{where}: image {image_index} does not exist") from None
    if image.bufferView is not None:
        view = doc.bufferViews[image.bufferView]
        start = view.byteOffset or 0
        return bytes(buffers[view.buffer][start:start + view.byteLength])
    if not image.uri:
        raise InputError(f"{where}: image {image_index} has neither a uri nor a bufferView")
    # under the URI policy of bumpkit.io.uris: inside the file's folder unless allowed
    data, _ = read_uri(image.uri, mesh_file.path.parent, allow_external=getattr(mesh_file, "allow_external", False),
                       what=f"images[{image_index}].uri", where=str(mesh_file.path))
    return data


_DECODED: contextvars.ContextVar[dict | None] = contextvars.ContextVar("bumpkit_decoded", default=None)


@contextlib.contextmanager
def decode_once():
    """Within it, an image many materials use is decoded once and shared (read-only)."""
    token = _DECODED.set({})
    try:
        yield
    finally:
        _DECODED.reset(token)


def _decode(data: bytes, where: str) -> np.ndarray:
    # the one image path: header checks and the current pixel limit before decoding
    cache = _DECODED.get()
    if cache is None:
        return decode_image(data, where)
    key = hashlib.sha256(data).digest()
    if key not in cache:
        image = decode_image(data, where)
        image.flags.writeable = False
        cache[key] = image
    return cache[key]


def texture_bytes(mesh_file, texture_index: int, where: str = "glTF"):
    """(encoded image bytes, pygltflib texture) of texture ``texture_index`` of a glTF MeshFile."""
    doc = mesh_file.document
    try:
        texture = doc.textures[texture_index]
    except (IndexError, TypeError):
        raise InputError(f"{where}: texture {texture_index} does not exist") from None
    source = texture_source(texture)
    if source is None:
        raise InputError(f"{where}: texture {texture_index} has no image")
    return _image_bytes(doc, mesh_file.buffers or [], source, mesh_file, where), texture


def _texture(doc, buffers, info, mesh_file, where: str, what: str):
    if info is None or info.index is None:
        return None
    try:
        texture = doc.textures[info.index]
    except (IndexError, TypeError):
        raise InputError(f"{where}: {what} points at missing texture {info.index}") from None
    source = texture_source(texture)
    if source is None:
        raise InputError(f"{where}: {what} texture {info.index} has no image")
    return _decode(_image_bytes(doc, buffers, source, mesh_file, where), f"{where} {what}")


def check_normal_transform(ext: dict | None, where: str) -> None:
    """Warn when a normal texture's KHR_texture_transform rotates it.

    Tangents follow the untransformed UVs (MikkTSpace, or the file's TANGENT), so a
    rotated texture turns the normal map's x/y axes against the tangent frame by the
    rotation angle; the extension leaves the tangent space as it is (its spec says so).
    bumpkit's shaders turn the decoded x/y back by the transform's rotation
    (:func:`bumpkit.render.materials.normal_uv_frame`), so its renders light the relief
    as the texture shows it; a viewer that applies the transform only to the UVs lights
    it turned by the angle. The portable fix is to bake the rotation into the texture.
    """
    r = float((ext or {}).get("rotation", 0.0))
    if r != 0.0:
        warnings.warn(f"{where}: KHR_texture_transform rotates the normal texture by {np.degrees(r):.1f} deg; "
                      "its tangent frame follows the untransformed UVs, so viewers that only transform "
                      "the UVs light the relief turned by that angle (bumpkit turns the map's x/y back; "
                      "bake the rotation into the texture for the same look everywhere)",
                      UserWarning, stacklevel=2)


def _uv_of(info, where: str, what: str):
    """(UV set, transform matrix or None, the extension's dict) of a glTF textureInfo."""
    ext = (info.extensions or {}).get(TEXTURE_TRANSFORM) if info.extensions else None
    tex_coord = texcoord_set(info)  # the extension's texCoord overrides the textureInfo's
    if tex_coord not in (0, 1):
        raise InputError(f"{where}: the {what} uses TEXCOORD_{tex_coord}; only TEXCOORD_0 and TEXCOORD_1 "
                         "are supported")
    return int(tex_coord), (None if ext is None else texture_transform_matrix(ext)), ext


def material_from_gltf(mesh_file, material_index, *, where: str = "glTF") -> Material:
    """The bumpkit material of glTF material ``material_index`` of ``mesh_file`` (a MeshFile).

    ``material_index`` None gives glTF's default material (white, roughness 1).
    """
    doc = getattr(mesh_file, "document", None)
    if doc is None or material_index is None or not isinstance(material_index, int):
        return Material(base_color=(1.0, 1.0, 1.0, 1.0), gloss=0.0, metallic=1.0)
    try:
        m = doc.materials[material_index]
    except (IndexError, TypeError):
        raise InputError(f"{where}: material {material_index} does not exist") from None
    buffers = mesh_file.buffers or []
    pbr = m.pbrMetallicRoughness
    base_factor = tuple(pbr.baseColorFactor) if pbr and pbr.baseColorFactor else (1.0, 1.0, 1.0, 1.0)
    # glTF base colour factors are linear already
    kwargs = {"base_color": base_factor, "names": {}}
    if pbr is not None:
        kwargs["base_map"] = _texture(doc, buffers, pbr.baseColorTexture, mesh_file, where, "base colour texture")
        rough = pbr.roughnessFactor if pbr.roughnessFactor is not None else 1.0
        kwargs["metallic"] = float(pbr.metallicFactor if pbr.metallicFactor is not None else 1.0)
        mr = _texture(doc, buffers, pbr.metallicRoughnessTexture, mesh_file, where, "metallic-roughness texture")
        if mr is not None and mr.ndim == 3 and mr.shape[2] >= 2:
            g = mr[:, :, 1]
            maxval = {np.dtype(np.uint8): 255, np.dtype(np.uint16): 65535}.get(g.dtype, 1)
            if rough == 1.0 and g.dtype.kind == "u":
                # exact in the map's own integer type: 8-bit maps stay 8-bit on the GPU (a
                # quarter of a float texture's upload and mipmap work)
                kwargs["gloss_map"] = np.subtract(maxval, g, dtype=g.dtype)
            else:
                kwargs["gloss_map"] = (1.0 - (g.astype(np.float32) / maxval) * rough).astype(np.float32)
            kwargs["gloss"] = 1.0
            if mr.shape[2] >= 3:
                kwargs["metallic_map"] = mr[:, :, 2]  # x metallicFactor in the shader (u_metallic)
        else:
            kwargs["gloss"] = 1.0 - float(rough)
    normal = m.normalTexture
    if normal is not None and normal.index is not None:
        kwargs["normal_map"] = _texture(doc, buffers, normal, mesh_file, where, "normal texture")
        kwargs["normal_scale"] = float(normal.scale if normal.scale is not None else 1.0)
        kwargs["normal_convention"] = "opengl"
    emissive = tuple(m.emissiveFactor) if m.emissiveFactor else (0.0, 0.0, 0.0)
    strength = ((m.extensions or {}).get("KHR_materials_emissive_strength") or {}).get("emissiveStrength", 1.0)
    if not isinstance(strength, (int, float)) or not 0.0 <= float(strength) < float("inf"):
        raise InputError(f"{where}: KHR_materials_emissive_strength.emissiveStrength {strength!r}: "
                         "expected a finite number >= 0")
    emissive = tuple(float(c) * float(strength) for c in emissive)
    kwargs["emissive"] = emissive
    kwargs["emissive_map"] = _texture(doc, buffers, m.emissiveTexture, mesh_file, where, "emissive texture")
    occlusion = m.occlusionTexture
    if occlusion is not None and occlusion.index is not None:
        kwargs["occlusion_map"] = _texture(doc, buffers, occlusion, mesh_file, where, "occlusion texture")
        strength = float(occlusion.strength if occlusion.strength is not None else 1.0)
        if not 0.0 <= strength <= 1.0:
            raise InputError(f"{where}: occlusionTexture.strength {strength} outside [0, 1]")
        kwargs["occlusion_strength"] = strength
    mode = (m.alphaMode or "OPAQUE").lower()
    kwargs["alpha_mode"] = mode if mode in ("mask", "blend") else "opaque"
    kwargs["alpha_cutoff"] = float(m.alphaCutoff if m.alphaCutoff is not None else 0.5)
    kwargs["double_sided"] = bool(m.doubleSided)
    label = m.name or f"material {material_index}"
    kwargs["names"] = {k: f"({label} in {where})"
                       for k in ("base_map", "normal_map", "gloss_map", "emissive_map", "occlusion_map",
                                 "metallic_map")}
    uv_sets, uv_transforms = {}, {}
    for fld, info, what in (("base_map", pbr.baseColorTexture if pbr else None, "base colour texture"),
                            ("gloss_map", pbr.metallicRoughnessTexture if pbr else None, "metallic-roughness texture"),
                            ("metallic_map", pbr.metallicRoughnessTexture if pbr else None,
                             "metallic-roughness texture"),
                            ("normal_map", normal, "normal texture"),
                            ("emissive_map", m.emissiveTexture, "emissive texture"),
                            ("occlusion_map", occlusion, "occlusion texture")):
        if info is None or info.index is None or kwargs.get(fld) is None:
            continue
        uv_sets[fld], transform, ext = _uv_of(info, where, what)
        if transform is not None:
            uv_transforms[fld] = transform
        if fld == "normal_map":
            check_normal_transform(ext, f"{where} ({label})")
    return Material(**kwargs, uv_sets=uv_sets, uv_transforms=uv_transforms)


def material_for_primitive(mesh_file, prim, *, where: str = "mesh") -> Material:
    """The material a loaded primitive carries: glTF materials decoded, an OBJ's base colour."""

    material = prim.material
    if isinstance(material, FileMaterial):
        base_map = _decode(material.base_color_texture, f"{where} base colour texture") \
            if material.base_color_texture is not None else None
        return Material(base_color=tuple(material.base_color_factor), base_map=base_map,
                        uv_sets={"base_map": material.tex_coord} if base_map is not None else {})
    if getattr(mesh_file, "document", None) is not None:
        return material_from_gltf(mesh_file, material, where=where)
    return Material()
