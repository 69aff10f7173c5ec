"""Telling a normal map from a height (or colour) map by its pixels, before using it as one.

A tangent-space normal map decodes ((v * 2 - 1) per channel, :func:`bumpkit.maps.normalmap.decode_normals`)
to vectors of length about 1 with z > 0 almost everywhere; a height map stored as RGB has
R = G = B, which decodes to (a, a, a) * 2 - 1, of length sqrt(3) |2a - 1|: unit only where
a = 0.5 +- 0.29. So a map is taken as a normal map when at least :data:`MIN_UNIT_SHARE` of
its texels decode to within :data:`UNIT_TOLERANCE` of unit length with z > 0 (the
"height map stored where a normal map belongs" check of Haines' NormalTextureProcessor,
REFERENCE.md section 10). A 1- or 2-channel image is never a normal map.

Every ``bumpkit maps`` command checks its inputs here, so a wrong kind is refused with one
line that names the file and what it looks like instead.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

#: largest | |v| - 1 | of a texel counted as a unit vector (8-bit quantisation moves it by < 0.01)
UNIT_TOLERANCE = 0.1
#: share of texels that must decode to unit vectors with z > 0 for a normal map
MIN_UNIT_SHARE = 0.9
#: texels sampled for the check (a regular subsample: the check is a statistic)
SAMPLE_TEXELS = 1 << 16


def _finite(image: np.ndarray, name: str) -> None:
    if image.dtype.kind == "f" and not np.isfinite(image).all():
        raise InputError(f"{name}: contains NaN or Inf values")


def _subsample(image: np.ndarray) -> np.ndarray:
    step = max(1, int(np.sqrt(image.shape[0] * image.shape[1] / SAMPLE_TEXELS)))
    return image[::step, ::step]


def unit_share(image: np.ndarray) -> float:
    """Share of (a regular subsample of) an RGB(A) image's texels that decode to unit
    vectors with z > 0, as a normal map's do."""
    img = _subsample(np.asarray(image))[..., :3]
    if img.dtype in (np.uint8, np.uint16):
        v = img.astype(np.float32) * np.float32(2.0 / np.iinfo(img.dtype).max) - 1
    else:
        v = img.astype(np.float32) * 2 - 1
    length = np.sqrt(np.einsum("...i,...i->...", v, v))
    ok = (np.abs(length - 1) <= UNIT_TOLERANCE) & (v[..., 2] > 0)
    return float(ok.mean())


def is_gray(image: np.ndarray) -> bool:
    """True for a 1/2-channel image, or an RGB(A) one whose R, G and B are equal everywhere."""
    img = np.asarray(image)
    if img.ndim == 2 or img.shape[2] < 3:
        return True
    return bool((img[..., 0] == img[..., 1]).all() and (img[..., 1] == img[..., 2]).all())


def looks_like_normal_map(image) -> bool:
    """True for an RGB(A) image, not gray, whose texels decode to unit normals (module notes)."""
    img = np.asarray(image)
    return img.ndim == 3 and img.shape[2] >= 3 and not is_gray(img) and unit_share(img) >= MIN_UNIT_SHARE


def check_normal_map(image, name: str) -> np.ndarray:
    """``image`` if it is a normal map, else :class:`InputError` saying what it looks like."""
    img = np.asarray(image)
    _finite(img, name)
    if img.ndim == 2 or img.shape[2] < 3:
        channels = 1 if img.ndim == 2 else img.shape[2]
        raise InputError(f"{name}: a {channels}-channel image (a height or mask map?) where a normal map "
                         "(3 channels) is needed")
    share = unit_share(img)
    if share < MIN_UNIT_SHARE:
        what = "a gray (height?) map stored as RGB" if is_gray(img) else "not a normal map (a colour map?)"
        raise InputError(f"{name}: {what}: only {100 * share:.0f}% of its texels decode to unit normals "
                         f"with z > 0 (a normal map has at least {100 * MIN_UNIT_SHARE:.0f}%)")
    return img


def check_height_map(image, name: str) -> np.ndarray:
    """``image`` if it can be a height map (any gray image, or an RGB one that is not a normal
    map), else :class:`InputError`."""
    img = np.asarray(image)
    _finite(img, name)
    if looks_like_normal_map(img):
        raise InputError(f"{name}: a normal map where a height map is needed (its texels decode to "
                         "unit normals); give the normal map to the normal-map input instead")
    return img


def check_gray(image, name: str) -> np.ndarray:
    """The ``(H, W)`` gray channel of a 1-channel image (or of an RGB(A) one with R = G = B),
    else :class:`InputError` (a mask or packed channel must be one channel)."""
    img = np.asarray(image)
    _finite(img, name)
    if img.ndim == 2:
        return img
    if img.shape[2] == 2:
        return img[..., 0]
    if is_gray(img):
        return img[..., 0]
    raise InputError(f"{name}: a {img.shape[2]}-channel colour image where a 1-channel map is needed")
