"""Making textures tile: periodic-plus-smooth decomposition (Moisan 2011), and offset-and-blend.

Pure array functions on ``(H, W)`` or ``(H, W, C)`` float images (each channel alone).

Periodic plus smooth (``periodic_smooth``)
    L. Moisan, "Periodic plus smooth image decomposition", J. Math. Imaging Vis. 39 (2011):
    u = p + s with p periodic and s smooth; s is the solution of the periodic Poisson
    problem driven only by the jumps across the image's borders. With v the boundary
    image (v[0, :] = u[-1, :] - u[0, :], v[-1, :] = u[0, :] - u[-1, :], and the same for
    columns, added where they meet), s_hat(q, r) = v_hat(q, r) / (2 cos(2 pi q / H) +
    2 cos(2 pi r / W) - 4), s_hat(0, 0) = 0 (s has mean zero, so p keeps u's mean). p has
    the same interior Laplacian as u and no seam. FFT: exact and O(N log N).
Offset and blend (``offset_blend``)
    The image rolled by half its size (its old borders now meet in a cross through the
    centre, and its new borders are the old interior, so it tiles). Over a band ``band``
    texels either side of each arm of the cross, faded with a smoothstep, it is replaced
    by a copy that is continuous there: the image rolled along the other axis only for
    the vertical arm, along the first only for the horizontal arm, and the original where
    the arms meet; each of those copies has its own seams where its weight is zero. The
    result is in the rolled frame (the old centre is at the corners); the copies hold
    different content, so the band shows a soft double image, as in every offset-and-blend.
Normal maps are made tileable on their unit vectors: each component is decomposed, and
the periodic part renormalised (the smooth part is a slowly varying tilt; removing it keeps
the detail's slopes).

``seam_energy`` measures a seam: the mean squared difference between the last and first
rows and columns (the wrap-around neighbours), beside the mean squared difference
between neighbours inside the image.
"""

from __future__ import annotations

import numpy as np

from .. import _native
from ..errors import InputError

DEFAULT_BAND = 32
MODES = ("periodic-smooth", "offset-blend")
DEFAULT_MODE = "periodic-smooth"


def _channels(image) -> tuple[np.ndarray, bool]:
    u = np.asarray(image)
    u = u.astype(np.float32 if u.dtype == np.float32 else np.float64, copy=False)
    if u.ndim == 2:
        return u[..., None], True
    if u.ndim != 3 or u.shape[0] < 2 or u.shape[1] < 2:
        raise InputError(f"image of shape {u.shape}: expected (H, W) or (H, W, C), at least 2x2")
    if not np.isfinite(u).all():
        raise InputError("image contains NaN or Inf")
    return u, False


def smooth_component(image) -> np.ndarray:
    """Moisan's smooth component s of ``image`` (same shape, mean zero per channel; float32 for
    float32 input, else float64)."""
    from scipy import fft

    u, flat = _channels(image)
    workers = _native.threads()  # this process's share of the CPUs, as the C kernels use
    H, W = u.shape[:2]
    planes = np.ascontiguousarray(np.moveaxis(u, 2, 0))  # (C, H, W): each transform on contiguous rows
    v = np.zeros(planes.shape, u.dtype)
    v[:, 0] += planes[:, -1] - planes[:, 0]
    v[:, -1] += planes[:, 0] - planes[:, -1]
    v[:, :, 0] += planes[:, :, -1] - planes[:, :, 0]
    v[:, :, -1] += planes[:, :, 0] - planes[:, :, -1]
    q = np.cos(2 * np.pi * np.arange(H) / H)[:, None]
    r = np.cos(2 * np.pi * np.arange(W // 2 + 1) / W)[None, :]
    denom = 2 * q + 2 * r - 4  # the half spectrum of a real image
    denom[0, 0] = 1.0
    S = fft.rfft2(v, workers=workers)
    S /= denom.astype(u.dtype)
    S[:, 0, 0] = 0
    s = np.moveaxis(fft.irfft2(S, s=(H, W), workers=workers).astype(u.dtype, copy=False), 0, 2)
    return s[..., 0] if flat else s


def periodic_smooth(image) -> np.ndarray:
    """Moisan's periodic component p = u - s (the shape of ``image``, dtype as :func:`smooth_component`)."""
    s = smooth_component(image)
    return np.asarray(image, s.dtype) - s


def offset_blend(image, band: int = DEFAULT_BAND) -> np.ndarray:
    """Roll by half the size and blend the original over the seam cross (module notes)."""
    u, flat = _channels(image)
    H, W = u.shape[:2]
    if not (isinstance(band, (int, np.integer)) and 1 <= band <= min(H, W) // 2):
        raise InputError(f"band={band!r}: must be a whole number of texels in [1, {min(H, W) // 2}]")
    rolled = np.roll(u, (H // 2, W // 2), axis=(0, 1))
    rows_rolled = np.roll(u, H // 2, axis=0)  # seamless across the vertical seam line
    cols_rolled = np.roll(u, W // 2, axis=1)  # seamless across the horizontal one

    def weight(n, centre):  # 1 on the seam line, smoothstep to 0 at `band` texels away
        d = np.abs(np.arange(n) + 0.5 - centre) / band
        t = np.clip(1 - d, 0, 1)
        return t * t * (3 - 2 * t)

    wy = weight(H, H // 2)[:, None, None]
    wx = weight(W, W // 2)[None, :, None]
    wy, wx = wy.astype(u.dtype), wx.astype(u.dtype)
    out = (rolled * (1 - wx) * (1 - wy) + rows_rolled * wx * (1 - wy) + cols_rolled * (1 - wx) * wy
           + u * wx * wy)
    return out[..., 0] if flat else out


def seam_energy(image) -> tuple[float, float]:
    """(seam, interior): mean squared wrap-around difference across the borders, and the mean
    squared difference between neighbours inside the image (all channels)."""
    u, _ = _channels(image)
    def sum_sq(d):
        return float(np.einsum("ijk,ijk->", d, d, dtype=np.float64))

    rows, cols = u[:1] - u[-1:], u[:, :1] - u[:, -1:]
    seam = (sum_sq(rows) + sum_sq(cols)) / (rows.size + cols.size)
    dy, dx = u[1:] - u[:-1], u[:, 1:] - u[:, :-1]
    return seam, (sum_sq(dy) + sum_sq(dx)) / (dy.size + dx.size)


def make_tileable(image, *, mode: str = DEFAULT_MODE, band: int = DEFAULT_BAND, normals: bool = False) -> np.ndarray:
    """``image`` made tileable by ``mode``; ``normals=True`` for ``(H, W, 3)`` unit vectors
    (decomposed per component, then renormalised). Returns the input's shape (float32 for
    float32 input, else float64)."""
    if mode not in MODES:
        raise InputError(f"mode={mode!r}: expected one of {', '.join(MODES)}")
    out = periodic_smooth(image) if mode == "periodic-smooth" else offset_blend(image, band)
    if normals:
        out /= np.sqrt(np.einsum("...i,...i->...", out, out))[..., None]
    return out
