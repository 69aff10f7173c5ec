"""Base-colour transfer: HIGH's base colour at each ray hit, sampled as a renderer samples it.

glTF 2.0 (3.9.2) defines the base colour as ``baseColorFactor`` x ``baseColorTexture``
(sRGB-encoded, decoded to linear before filtering) x ``COLOR_0`` where present. The
texture is read at the hit's texture coordinate (the textureInfo's ``texCoord``, through
its ``KHR_texture_transform``) with the texture's own sampler: ``wrapS``/``wrapT``
REPEAT (10497, the default), CLAMP_TO_EDGE (33071) or MIRRORED_REPEAT (33648), and
``magFilter`` NEAREST (9728) or LINEAR (9729, the default; a bake reads one texel's
footprint of HIGH, so no mip level below the base). Bilinear sampling follows OpenGL:
texel centres at half-integers, v = 0 at the image's bottom row in bumpkit's v-up UVs.

The bake traces the rays once per sample for this map (:func:`bumpkit.bake.highpoly.bake_maps`)
so that every sample is looked up at its own coordinate, then averages the linear colours.

Pure arrays, except :func:`colour_sources`, which reads HIGH's materials.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..render.gltfmaterial import material_for_primitive
from ..maps.colour import srgb_to_linear

from ..errors import InputError

REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT = 10497, 33071, 33648
NEAREST = 9728  # magFilter; anything else (LINEAR, 9729, the default) filters bilinearly


@dataclass(frozen=True)
class ColourSource:
    """One HIGH primitive's base colour: a factor, and optionally a texture with its sampler.

    Attributes
    ----------
    factor : (4,) linear RGBA
    image : (h, w, 4) float32 linear RGBA (row 0 = top), or None (the factor alone)
    uv_set : 0 or 1 (TEXCOORD_n)
    transform : (3, 3) on v-up UVs (KHR_texture_transform), or None
    wrap : (wrapS, wrapT) GL codes
    nearest : magFilter NEAREST
    """

    factor: tuple
    image: np.ndarray | None = None
    uv_set: int = 0
    transform: np.ndarray | None = None
    wrap: tuple = (REPEAT, REPEAT)
    nearest: bool = False


def _wrap(i: np.ndarray, n: int, mode: int) -> np.ndarray:
    if mode == CLAMP_TO_EDGE:
        return np.clip(i, 0, n - 1)
    if mode == MIRRORED_REPEAT:
        period = np.mod(i, 2 * n)
        return np.where(period < n, period, 2 * n - 1 - period)
    return np.mod(i, n)


def sample_texture(image: np.ndarray, uv: np.ndarray, wrap=(REPEAT, REPEAT), nearest: bool = False) -> np.ndarray:
    """(k, c) float64: ``image`` (h, w, c), row 0 = top, sampled at (k, 2) v-up ``uv`` as OpenGL does."""
    img = np.asarray(image, np.float64)
    h, w = img.shape[:2]
    uv = np.asarray(uv, np.float64)
    x = uv[:, 0] * w - 0.5
    y = (1.0 - uv[:, 1]) * h - 0.5  # rows from the top
    if nearest:
        col = _wrap(np.floor(x + 0.5).astype(np.int64), w, wrap[0])
        row = _wrap(np.floor(y + 0.5).astype(np.int64), h, wrap[1])
        return img[row, col]
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    c0 = _wrap(x0.astype(np.int64), w, wrap[0])
    c1 = _wrap(x0.astype(np.int64) + 1, w, wrap[0])
    r0 = _wrap(y0.astype(np.int64), h, wrap[1])
    r1 = _wrap(y0.astype(np.int64) + 1, h, wrap[1])
    return ((1 - fy) * ((1 - fx) * img[r0, c0] + fx * img[r0, c1])
            + fy * ((1 - fx) * img[r1, c0] + fx * img[r1, c1]))


def _sampler(mesh_file, material_index) -> tuple[tuple, bool]:
    doc = getattr(mesh_file, "document", None)
    try:
        info = doc.materials[material_index].pbrMetallicRoughness.baseColorTexture
        sampler = doc.samplers[doc.textures[info.index].sampler]
    except (AttributeError, IndexError, TypeError):
        return (REPEAT, REPEAT), False
    wrap = tuple(int(m) if m in (REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT) else REPEAT
                 for m in (sampler.wrapS or REPEAT, sampler.wrapT or REPEAT))
    return wrap, sampler.magFilter == NEAREST


def colour_sources(high, prims: list, label: str = "HIGH") -> list[ColourSource]:
    """Each HIGH primitive's :class:`ColourSource` (its material: glTF's, or an OBJ's .mtl).

    Raises
    ------
    InputError
        No primitive has a base colour texture (nothing to transfer: the ID or vertex-colour map
        holds flat colours); a textured primitive without the UV set its texture is painted on.
    """
    out = []
    for i, prim in enumerate(prims):
        where = label + (f" primitive {i}" if len(prims) > 1 else "")
        material = material_for_primitive(high, prim, where=where)
        factor = tuple(float(x) for x in material.base_color)
        image = material.base_map
        if image is None:
            out.append(ColourSource(factor))
            continue
        uv_set = int(material.uv_sets.get("base_map", 0))
        if (prim.uvs if uv_set == 0 else prim.uvs1) is None:
            raise InputError(f"{where}: its base colour texture is painted on TEXCOORD_{uv_set}, which it does "
                             "not have: nothing to look the texture up with")
        img = np.asarray(image)
        scale = {np.dtype(np.uint8): 255.0, np.dtype(np.uint16): 65535.0}.get(img.dtype, 1.0)
        img = img.astype(np.float32) / scale
        if img.ndim == 2:
            img = img[..., None]
        if img.shape[2] < 3:
            img = np.concatenate([np.repeat(img[..., :1], 3, axis=2), img[..., 1:2]], axis=2)
        if img.shape[2] == 3:
            img = np.concatenate([img, np.ones(img.shape[:2] + (1,), np.float32)], axis=2)
        img = np.concatenate([srgb_to_linear(img[..., :3]), img[..., 3:4]], axis=2)
        wrap, nearest = _sampler(high, prim.material) if isinstance(prim.material, int) else ((REPEAT, REPEAT),
                                                                                             False)
        out.append(ColourSource(factor, img, uv_set, material.uv_transforms.get("base_map"), wrap, nearest))
    if not any(s.image is not None for s in out):
        raise InputError(f"{label}: has no base colour texture to transfer (base-color map); its flat colours "
                         "are what the id or vertex-color maps hold")
    return out


def part_colours(sources: list[ColourSource], part: np.ndarray, uv: np.ndarray,
                 vertex_colour: np.ndarray | None = None) -> np.ndarray:
    """(k, 3) float64 linear base colour of k samples: ``part`` (k,) the source index, ``uv`` (k, 2)
    the hit's coordinate in that source's UV set, ``vertex_colour`` (k, 3) COLOR_0 or None."""
    out = np.zeros((len(part), 3))
    for i, src in enumerate(sources):
        sel = np.flatnonzero(part == i)
        if sel.size == 0:
            continue
        colour = np.broadcast_to(np.asarray(src.factor[:3], np.float64), (sel.size, 3)).copy()
        if src.image is not None:
            coords = uv[sel]
            if src.transform is not None:
                coords = coords @ src.transform[:2, :2].T + src.transform[:2, 2]
            colour *= sample_texture(src.image, coords, src.wrap, src.nearest)[:, :3]
        out[sel] = colour
    if vertex_colour is not None:
        out *= vertex_colour
    return out
