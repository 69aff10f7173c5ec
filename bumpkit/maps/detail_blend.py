"""Blending a detail normal map into a base normal map: the four methods of "Blending in Detail".

Pure array functions on unit normals ``(H, W, 3)`` float (decoded to [-1, 1],
:func:`bumpkit.maps.normalmap.decode_normals`), after Barre-Brisebois and Hill,
"Blending in Detail" (2012), with n1 the base and n2 the detail (REFERENCE.md section 10):

``rnm`` (Reoriented Normal Mapping, the default: the detail is rotated by the rotation
that takes +Z to the base normal)
    t = n1 + (0, 0, 1), u = n2 * (-1, -1, 1), r = t * dot(t, u) / t.z - u
``partial-derivative``
    normalize(n1.xy * n2.z + n2.xy * n1.z, n1.z * n2.z)
``whiteout``
    normalize(n1.xy + n2.xy, n1.z * n2.z)
``udn``
    normalize(n1.xy + n2.xy, n1.z)

Every formula is equivariant under flipping the green sign of both inputs (y enters each
linearly, or through products that keep its sign), so the blend is the same in either
convention as long as base and detail are in the same one: a detail in the other
convention is converted to the base's first (``detail_convention``).

Detail strength S scales the detail's tangent-plane part (n2.xy * S, renormalised), so
S = 0 is a flat detail and RNM gives the base back exactly. The detail is tiled
``scale`` times across the base (bilinear, wrapping), and an optional mask in [0, 1]
multiplies the strength per texel.
"""

from __future__ import annotations

import numpy as np

from ..conventions import DEFAULT_CONVENTION, GREEN_SIGN
from ..errors import InputError

METHODS = ("rnm", "udn", "whiteout", "partial-derivative")
DEFAULT_METHOD = "rnm"
DEFAULT_DETAIL_STRENGTH = 1.0
DEFAULT_DETAIL_SCALE = 1.0


def _normalize(v: np.ndarray) -> np.ndarray:
    return v / np.sqrt(np.einsum("...i,...i->...", v, v))[..., None]


def blend_formula(n1: np.ndarray, n2: np.ndarray, method: str = DEFAULT_METHOD) -> np.ndarray:
    """One of the four blends on unit vectors ``(..., 3)`` (float64 or float32); see the module notes."""
    if method == "rnm":
        t = n1 + np.array([0.0, 0.0, 1.0], n1.dtype)
        u = n2 * np.array([-1.0, -1.0, 1.0], n2.dtype)
        r = t * (np.einsum("...i,...i->...", t, u) / t[..., 2])[..., None] - u
        return _normalize(r)  # unit already for unit inputs; this removes rounding
    if method == "partial-derivative":
        xy = n1[..., :2] * n2[..., 2:] + n2[..., :2] * n1[..., 2:]
        z = n1[..., 2:] * n2[..., 2:]
    elif method == "whiteout":
        xy, z = n1[..., :2] + n2[..., :2], n1[..., 2:] * n2[..., 2:]
    elif method == "udn":
        xy, z = n1[..., :2] + n2[..., :2], n1[..., 2:]
    else:
        raise InputError(f"method={method!r}: expected one of {', '.join(METHODS)}")
    return _normalize(np.concatenate([xy, z], axis=-1))


def tile_detail(detail: np.ndarray, shape: tuple[int, int], scale: float) -> np.ndarray:
    """``detail`` ``(h, w, C)`` tiled ``scale`` times across an ``(H, W)`` image, bilinear and
    wrapping (texel centres: base texel (y, x) reads detail at ((y + 0.5) * scale * h / H - 0.5, ...))."""
    H, W = shape
    h, w = detail.shape[:2]
    if (h, w) == (H, W) and scale == 1:
        return detail
    if float(scale).is_integer() and H == scale * h and W == scale * w:
        return np.tile(detail, (int(scale), int(scale), 1))  # texel for texel: no resampling
    from scipy import ndimage

    ys = (np.arange(H) + 0.5) * (scale * h / H) - 0.5
    xs = (np.arange(W) + 0.5) * (scale * w / W) - 0.5
    Y, X = np.meshgrid(ys, xs, indexing="ij")
    return np.stack([ndimage.map_coordinates(detail[..., c], [Y, X], order=1, mode="grid-wrap")
                     for c in range(detail.shape[2])], axis=-1).astype(detail.dtype)


def blend_normals(base, detail, *, method: str = DEFAULT_METHOD, detail_strength: float = DEFAULT_DETAIL_STRENGTH,
                  detail_scale: float = DEFAULT_DETAIL_SCALE, mask=None, convention: str = DEFAULT_CONVENTION,
                  detail_convention: str | None = None) -> np.ndarray:
    """The base normal map with the detail blended in.

    Parameters
    ----------
    base : ``(H, W, 3)`` float unit normals.
    detail : ``(h, w, 3)`` float unit normals (any size: tiled to the base).
    method : one of :data:`METHODS`.
    detail_strength : multiplier on the detail's tangent-plane part (0: no detail).
    detail_scale : times the detail repeats across the base (> 0).
    mask : ``(H, W)`` in [0, 1] (or ``(h, w)`` of the detail's size: it is tiled with it),
        multiplying the strength per texel; optional.
    convention : green convention of ``base`` (and of the result).
    detail_convention : of ``detail``; default: the same as ``base``.

    Returns
    -------
    ``(H, W, 3)`` float32 unit normals in ``convention``.
    """
    if method not in METHODS:
        raise InputError(f"method={method!r}: expected one of {', '.join(METHODS)}")
    detail_convention = convention if detail_convention is None else detail_convention
    for name, value in (("convention", convention), ("detail_convention", detail_convention)):
        if value not in GREEN_SIGN:
            raise InputError(f"{name}={value!r}: expected one of {', '.join(GREEN_SIGN)}")
    if not (np.isfinite(detail_strength) and detail_strength >= 0):
        raise InputError(f"detail_strength={detail_strength}: must be >= 0")
    if not (np.isfinite(detail_scale) and detail_scale > 0):
        raise InputError(f"detail_scale={detail_scale}: must be > 0")
    n1 = np.asarray(base, np.float32)
    n2 = np.asarray(detail, np.float32)
    for name, n in (("base", n1), ("detail", n2)):
        if n.ndim != 3 or n.shape[2] != 3:
            raise InputError(f"{name} normals of shape {n.shape}: expected (H, W, 3)")
    H, W = n1.shape[:2]
    if mask is not None:
        m = np.asarray(mask, np.float32)
        if m.shape == n2.shape[:2] and m.shape != (H, W):
            m = tile_detail(m[..., None], (H, W), detail_scale)[..., 0]
        if m.shape != (H, W):
            raise InputError(f"mask of shape {m.shape}: expected the base's {(H, W)} or the detail's "
                             f"{n2.shape[:2]}")
    n2 = tile_detail(n2, (H, W), detail_scale)
    if detail_convention != convention:
        n2 = n2 * np.array([1.0, -1.0, 1.0], np.float32)
    k = np.float32(detail_strength) if mask is None else np.float32(detail_strength) * np.clip(m, 0, 1)[..., None]
    if not (np.ndim(k) == 0 and k == 1):
        n2 = _normalize(np.concatenate([n2[..., :2] * k, n2[..., 2:]], axis=-1))
    out = blend_formula(n1, n2, method)  # float32 throughout: the output is float32
    if method == "rnm":  # a flat detail rotates nothing: the base exactly, not base + Z - Z in floats
        flat = (n2[..., 0] == 0) & (n2[..., 1] == 0)
        out[flat] = n1[flat]
    return out.astype(np.float32)
