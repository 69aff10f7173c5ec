"""numpy images -> GL textures, oriented once for v-up texture coordinates.

bumpkit stores images with row 0 = the *top* of the picture and keeps UVs
internally v-up (v = 0 at the bottom of the image, the OBJ convention; see
:mod:`bumpkit.conventions`). ``glTexImage2D`` puts the first row it is given
at t = 0, so uploading rows bottom-first (``image[::-1]``) makes
``texture(sampler, uv)`` with internal UVs land on the right texel. This is the
only place the flip happens; ``tests/test_render_orientation.py`` pins it.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..maps.colour import srgb_to_linear

GL_SRGB8_ALPHA8 = 0x8C43
GL_SRGB8 = 0x8C41
GL_LINEAR_MIPMAP_LINEAR = 0x2703
GL_LINEAR = 0x2601
GL_NEAREST = 0x2600


def _as_float(a: np.ndarray, name: str) -> np.ndarray:
    """(H, W, C) uint8/uint16/float -> float32 in [0, 1] (integers scaled by their maximum)."""
    if a.dtype == np.uint8:
        return a.astype(np.float32) / 255.0
    if a.dtype == np.uint16:
        return a.astype(np.float32) / 65535.0
    if a.dtype.kind == "f":
        f = a.astype(np.float32)
        if not np.isfinite(f).all():
            raise InputError(f"{name}: contains NaN or Inf")
        return f
    raise InputError(f"{name}: unsupported dtype {a.dtype} (expected uint8, uint16 or float)")


def as_rgba_float(image: np.ndarray, name: str = "image") -> np.ndarray:
    """(H, W[, C]) uint8/uint16/float -> (H, W, 4) float32 in [0, 1] (gray -> RGB, alpha 1).

    Gray+alpha (C = 2) becomes gray RGB with that alpha.
    """
    a = np.asarray(image)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3 or a.shape[2] not in (1, 2, 3, 4) or a.shape[0] < 1 or a.shape[1] < 1:
        raise InputError(f"{name}: expected an (H, W) or (H, W, 1..4) image, got shape {a.shape}")
    f = _as_float(a, name)
    c = f.shape[2]
    out = np.ones(f.shape[:2] + (4,), np.float32)
    if c in (1, 2):
        out[..., :3] = f[..., :1]
        if c == 2:
            out[..., 3] = f[..., 1]
    else:
        out[..., :c] = f
    return out


def _texel_data(a: np.ndarray, srgb: bool, scalar: bool, name: str) -> tuple[np.ndarray, str, dict]:
    """(texels, moderngl dtype, texture kwargs) of an image already flipped bottom row first."""
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (1, 2, 3, 4)) or 0 in a.shape[:2]:
        raise InputError(f"{name}: expected an (H, W) or (H, W, 1..4) image, got shape {a.shape}")
    if scalar and a.ndim == 2:
        # sampled as .r only: one channel (a quarter of RGBA's upload and mipmap work)
        texels = a if a.dtype == np.uint8 else _as_float(a[:, :, None], name)[..., 0]
        return texels, "f1" if a.dtype == np.uint8 else "f4", {}
    if a.dtype == np.uint8 and (a.ndim == 2 or a.shape[2] != 2):
        # 8-bit stays 8-bit on the GPU (exact texel values; sRGB decoded in hardware); RGB
        # as RGB (alpha reads 1), gray and RGBA as RGBA
        if a.ndim == 3 and a.shape[2] == 3:
            return a, "f1", {"internal_format": GL_SRGB8} if srgb else {}
        rgba = np.empty(a.shape[:2] + (4,), np.uint8)
        if a.ndim == 2 or a.shape[2] == 1:
            rgba[..., :3] = a.reshape(a.shape[:2] + (1,))
            rgba[..., 3] = 255
        else:
            rgba[...] = a
        return rgba, "f1", {"internal_format": GL_SRGB8_ALPHA8} if srgb else {}
    rgba = as_rgba_float(a, name)
    if srgb:
        rgba[..., :3] = srgb_to_linear(rgba[..., :3])
    return rgba, "f4", {}


def upload_texture(ctx, image: np.ndarray, *, srgb: bool = False, mipmaps: bool = True,
                   repeat: bool = True, anisotropy: float = 1.0, scalar: bool = False, name: str = "image"):
    """Upload an image as a texture sampled with internal (v-up) UVs.

    Parameters
    ----------
    ctx : moderngl.Context
    image : (H, W) or (H, W, C) uint8, uint16 or float, row 0 = top
        Sampled as RGBA: gray is (g, g, g, 1), RGB has alpha 1.
    srgb : bool
        Colour data (base colour, emissive): uint8 input is stored as
        ``SRGB8(_ALPHA8)`` so sampling returns linear values. Other dtypes with
        ``srgb`` are decoded on the CPU.
    mipmaps : bool
        Trilinear filtering with mipmaps (else bilinear).
    repeat : bool
        Wrap (else clamp to edge).
    anisotropy : float
        Maximum anisotropic filtering ratio. Off (1) by default: Mesa llvmpipe's
        anisotropic filter blurs even at 1:1 magnification, which breaks the
        texel-exact tests and verification.
    scalar : bool
        Only the red channel is sampled: a 2-D image is stored as one channel (its
        green and blue then read 0).

    Returns
    -------
    moderngl.Texture
    """
    a = np.asarray(image)
    texels, dtype, kwargs = _texel_data(a[::-1], srgb, scalar, name)
    components = 1 if texels.ndim == 2 else texels.shape[2]
    tex = ctx.texture((a.shape[1], a.shape[0]), components, np.ascontiguousarray(texels).tobytes(),
                      dtype=dtype, **kwargs)
    tex.repeat_x = tex.repeat_y = bool(repeat)
    if mipmaps:
        tex.build_mipmaps()
        tex.filter = (GL_LINEAR_MIPMAP_LINEAR, GL_LINEAR)
        tex.anisotropy = float(anisotropy)
    else:
        tex.filter = (GL_LINEAR, GL_LINEAR)
    return tex


def upload_mip_chain(ctx, levels, *, repeat_x: bool = True):
    """Upload float images as the mip levels of one texture (level i = ``levels[i]``, each half the last).

    Rows are flipped as :func:`upload_texture` flips them (row 0 = top at t = 1);
    sampled with trilinear filtering up to the last level given (``textureLod``).
    """
    first = np.asarray(levels[0])
    h, w = first.shape[:2]
    tex = ctx.texture((w, h), 4, dtype="f4")
    tex.build_mipmaps(base=0, max_level=len(levels) - 1)
    for level, image in enumerate(levels):
        image = np.asarray(image)
        if image.shape[:2] != (max(h >> level, 1), max(w >> level, 1)):
            raise InputError(f"mip level {level}: {image.shape[1]}x{image.shape[0]} is not half of the level above")
        tex.write(np.ascontiguousarray(as_rgba_float(image[::-1], f"mip level {level}")).tobytes(), level=level)
    tex.repeat_x, tex.repeat_y = bool(repeat_x), False
    tex.filter = (GL_LINEAR_MIPMAP_LINEAR, GL_LINEAR)
    return tex
