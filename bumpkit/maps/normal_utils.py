"""Fixing normal maps that came from elsewhere: flip the green channel, renormalise with checks, resize.

Pure array functions on encoded normal-map texels ``(H, W, 3|4)`` (uint8, uint16, or float
storing (n + 1) / 2, :mod:`bumpkit.maps.normalmap`'s encoding) or on unit vectors.

``flip_green`` converts between OpenGL and DirectX (:data:`bumpkit.conventions.GREEN_SIGN`):
decoded y -> -y is, on stored samples, g -> max - g (1 - g for floats), exact and its own
inverse; alpha and the other channels are untouched.

``normal_checks`` counts what Haines' NormalTextureProcessor checks (REFERENCE.md section 10):
texels whose vector points into the surface (z < 0), whose tangent-plane part is longer than
1 (|xy| > 1: no unit vector has it), that decode to (almost) zero vectors, and whether the
image looks like a height map stored where a normal map belongs
(:mod:`bumpkit.maps.image_kinds`). ``renormalize`` returns unit vectors: zero vectors
become +Z, z < 0 is clamped to 0 before normalising (a normal below the surface's horizon
has no meaning in tangent space).

``resize_normals`` resamples the unit vectors component by component (a whole-number shrink
averages each block; other sizes are bilinear, with a Gaussian pre-filter of sigma
0.5 / factor per axis when shrinking, against aliasing) and renormalises,
never the encoded colours' mean alone: averaging then renormalising is the mean direction.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import InputError
from .image_kinds import MIN_UNIT_SHARE, is_gray, unit_share
from .normalmap import _NDIMAGE_MODE, DEFAULT_EDGE, EDGES

#: |v| below this is a zero vector (8-bit (128, 128, 128), the nearest to zero, decodes to 0.0068)
ZERO_LENGTH = 0.01


def flip_green(image) -> np.ndarray:
    """The normal map with its green channel flipped (OpenGL <-> DirectX), same dtype and shape."""
    img = np.array(image, copy=True)
    if img.ndim != 3 or img.shape[2] < 3:
        raise InputError(f"normal map of shape {img.shape}: expected (H, W, 3) or (H, W, 4)")
    if img.dtype in (np.uint8, np.uint16):
        img[..., 1] = np.iinfo(img.dtype).max - img[..., 1]
    elif img.dtype.kind == "f":
        img[..., 1] = 1 - img[..., 1]
    else:
        raise InputError(f"normal map of dtype {img.dtype}: expected uint8, uint16 or float")
    return img


@dataclasses.dataclass(frozen=True)
class NormalChecks:
    """What :func:`normal_checks` found: texel counts, and the unit share."""

    texels: int
    below_surface: int  # z < 0
    xy_over_one: int  # |xy| > 1
    zero: int  # |v| < ZERO_LENGTH
    unit_share: float  # share decoding to unit vectors with z > 0
    looks_like_height: bool  # gray, or too few unit texels

    def summary(self) -> str:
        text = (f"{self.below_surface} texels with z < 0, {self.xy_over_one} with |xy| > 1, "
                f"{self.zero} zero vectors of {self.texels}")
        if self.looks_like_height:
            text += f"; looks like a height map, not a normal map ({100 * self.unit_share:.0f}% unit texels)"
        return text


def _vectors(image) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] < 3:
        raise InputError(f"normal map of shape {img.shape}: expected (H, W, 3) or (H, W, 4)")
    rgb = img[..., :3]
    if img.dtype in (np.uint8, np.uint16):
        return rgb.astype(np.float32) * np.float32(2.0 / np.iinfo(img.dtype).max) - 1
    if img.dtype.kind != "f" or not np.isfinite(rgb).all():
        raise InputError("normal map: expected uint8, uint16 or finite float samples")
    return rgb.astype(np.float32) * 2 - 1


def normal_checks(image) -> NormalChecks:
    """Count the texels of an encoded normal map that no unit normal could have (module notes)."""
    return _checked(image)[1]


def renormalize(image, *, checks: bool = False):
    """Unit normals ``(H, W, 3)`` float32 from an encoded map: z clamped to >= 0, zero vectors +Z.
    With ``checks=True``, ``(normals, NormalChecks)`` from the one decode."""
    v, found = _checked(image) if checks else (_vectors(image), None)
    np.maximum(v[..., 2], 0, out=v[..., 2])
    n = _unit(v)
    return (n, found) if checks else n


def _checked(image) -> tuple[np.ndarray, NormalChecks]:
    v = _vectors(image)
    length2 = np.einsum("...i,...i->...", v, v)
    xy2 = np.einsum("...i,...i->...", v[..., :2], v[..., :2])
    share = unit_share(image)
    found = NormalChecks(texels=int(length2.size), below_surface=int(np.count_nonzero(v[..., 2] < 0)),
                         xy_over_one=int(np.count_nonzero(xy2 > 1)),
                         zero=int(np.count_nonzero(length2 < ZERO_LENGTH * ZERO_LENGTH)), unit_share=share,
                         looks_like_height=bool(is_gray(image) or share < MIN_UNIT_SHARE))
    return v, found


def resize_normals(normals, size: tuple[int, int], *, edge: str = DEFAULT_EDGE) -> np.ndarray:
    """Unit normals ``(H, W, 3)`` resampled to ``size`` = (height, width), renormalised; float32."""
    from scipy import ndimage

    n = np.asarray(normals, np.float32)
    if n.ndim != 3 or n.shape[2] != 3:
        raise InputError(f"normals of shape {n.shape}: expected (H, W, 3)")
    if edge not in EDGES:
        raise InputError(f"edge={edge!r}: expected one of {', '.join(EDGES)}")
    h, w = (int(s) for s in size)
    if h < 1 or w < 1:
        raise InputError(f"size {w}x{h}: must be at least 1x1")
    H, W = n.shape[:2]
    fy, fx = h / H, w / W
    if H % h == 0 and W % w == 0:  # a whole-number shrink: the mean of each block (area filter)
        out = n.reshape(h, H // h, w, W // w, 3).mean(axis=(1, 3), dtype=np.float32)
        return _unit(out)
    mode = "grid-wrap" if edge == "wrap" else _NDIMAGE_MODE[edge]
    out = np.empty((h, w, 3), np.float32)
    sigma = (0.5 / fy if fy < 1 else 0.0, 0.5 / fx if fx < 1 else 0.0)
    for c in range(3):
        comp = n[..., c]
        if any(sigma):
            comp = ndimage.gaussian_filter(comp, sigma, mode=_NDIMAGE_MODE[edge])
        out[..., c] = ndimage.zoom(comp, (fy, fx), order=1, mode=mode, grid_mode=True)
    return _unit(out)


def _unit(v: np.ndarray) -> np.ndarray:
    """``v`` normalised, zero vectors (a block whose normals cancel) as +Z."""
    length = np.sqrt(np.einsum("...i,...i->...", v, v))
    zero = length < ZERO_LENGTH
    v[zero] = (0.0, 0.0, 1.0)
    length[zero] = 1.0
    return v / length[..., None]
