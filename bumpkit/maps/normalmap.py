"""Height maps to tangent-space normal maps, and the encoding of normal maps in images.

Pure array functions. Height ``(H, W)`` in, unit normals ``(H, W, 3)`` float32 out,
or encoded texels (``uint8``/``uint16``/``float32``) in one fused pass.

Units
    A height map's values are fractions of its *height range*: integer heights are
    divided by the dtype's maximum (255 or 65535) so they span [0, 1]; float heights
    are used as they are. ``height_range`` is the world-space height those [0, 1]
    span; ``texel_size`` is the world-space size of one texel (or give
    ``texture_size``, the world width of the whole texture). The slope applied is
    ``strength * height_range / texel_size`` times the per-texel derivative, so the
    same surface gives the same normals at every resolution. With neither size given
    a texel is one world unit (the per-pixel scale of GIMP/GEGL/NVTT).

Kernels (all with unit gain: a ramp of slope s gives slope s)
    ``central``  [-1, 0, 1] / 2
    ``central4`` [1, -8, 0, 8, -1] / 12 (4th-order accurate)
    ``sobel``    [-1, 0, 1] / 2 along, [1, 2, 1] / 4 across
    ``scharr``   [-1, 0, 1] / 2 along, [3, 10, 3] / 16 across
    ``prewitt``  [-1, 0, 1] / 2 along, [1, 1, 1] / 3 across
    ``spectral`` FFT derivative i*k (exact for band-limited tileable input; the
                 Nyquist bin of even sizes is zeroed). Needs ``wrap`` or ``reflect``.
    Reference gains differ wildly (scipy's ``ndimage.sobel`` has gain 8, OpenCV's
    5x5 Sobel 128), which is why they are normalised here.

Edges
    ``wrap`` (textures tile: a rolled input gives exactly the rolled output),
    ``clamp`` (edge texel repeated), ``reflect`` (half-sample mirror, the layout
    GL_MIRRORED_REPEAT samples; scipy.ndimage ``mode='reflect'``).

Encoding
    Image value = round((n + 1) / 2 * max) with halves rounded up, so a flat normal
    is (128, 128, 255) in 8 bits and (32768, 32768, 65535) in 16 bits. Float images
    store (n + 1) / 2 as well, so every bit depth decodes the same way. Green follows
    :data:`bumpkit.conventions.GREEN_SIGN`.
"""

from __future__ import annotations

import warnings

import numpy as np

from .. import _native
from ..conventions import DEFAULT_CONVENTION, GREEN_SIGN, LUMA_WEIGHTS
from ..errors import InputError
from . import normalmap_kernels

# the options, their defaults, checks and record are defined once, there
from .normalmap_options import (  # noqa: F401
    BITS,
    CHANNELS,
    DEFAULT_BITS,
    DEFAULT_BLUR,
    DEFAULT_CHANNEL,
    DEFAULT_EDGE,
    DEFAULT_HEIGHT_RANGE,
    DEFAULT_KERNEL,
    DEFAULT_NORMALIZE_PERCENTILE,
    DEFAULT_NORMALIZE_TILT_DEG,
    DEFAULT_STRENGTH,
    EDGES,
    KERNELS,
    MAX_BLUR,
    MAX_SLOPE_SCALE,
    NORMAL_MAP_DEFAULTS,
    PREFILTER_OPS,
    NormalMapOptions,
    check_blur,
    check_choice,
    slope_scale,
)

#: Cross-axis smoothing [a, b, a] of the 3x3 kernels; 2a + b = 1 keeps unit gain.
SMOOTHING = {"central": (0.0, 1.0), "sobel": (0.25, 0.5), "scharr": (3 / 16, 10 / 16),
             "prewitt": (1 / 3, 1 / 3)}

_NP_PAD = {"wrap": "wrap", "clamp": "edge", "reflect": "symmetric"}
_NDIMAGE_MODE = {"wrap": "wrap", "clamp": "nearest", "reflect": "reflect"}


# --------------------------------------------------------------------------- parameters

_check_choice = check_choice
_PRESCALE_ABOVE = 2.0 ** 100
_PRESCALE = 2.0 ** 64


def normalizing_strength(height, *, percentile: float = DEFAULT_NORMALIZE_PERCENTILE,
                         tilt_deg: float = DEFAULT_NORMALIZE_TILT_DEG, kernel: str = DEFAULT_KERNEL,
                         height_range: float = DEFAULT_HEIGHT_RANGE, texel_size: float | None = None,
                         texture_size: float | None = None, edge: str = DEFAULT_EDGE,
                         blur: float = DEFAULT_BLUR) -> float:
    """The ``strength`` at which the ``percentile``-th percentile of the slopes tilts by ``tilt_deg``.

    For a height map of unknown units: with the returned strength (and the same
    other options), ``percentile`` percent of the texels of :func:`height_to_normal`
    tilt by at most ``tilt_deg`` degrees from +Z. A normal's tilt is
    ``atan(strength * slope_scale * |gradient|)``, so the strength is
    ``tan(tilt_deg) / (slope_scale(strength=1) * P(|gradient|))``, with the gradient
    taken by the same kernel, edge mode and pre-blur as the map.

    Parameters
    ----------
    height : ``(H, W)`` height, as for :func:`height_to_normal`.
    percentile : in (0, 100]: which slope is mapped (100: the steepest).
    tilt_deg : in (0, 90): the tilt it is mapped to.
    kernel, height_range, texel_size, texture_size, edge, blur : as for :func:`height_to_normal`.

    Returns
    -------
    float
        The strength (positive).

    Raises
    ------
    InputError
        Out-of-range ``percentile`` or ``tilt_deg``, or a height whose slope at that
        percentile is zero (a flat map, or one flat almost everywhere: pass a higher
        percentile).

    Examples
    --------
    >>> import numpy as np
    >>> ramp = np.tile(np.arange(8, dtype=np.float32) * 0.5, (8, 1))  # slope 0.5 per texel
    >>> k = normalizing_strength(ramp, percentile=50, tilt_deg=45, edge="clamp")
    >>> round(k, 6)
    2.0
    """
    if not 0.0 < percentile <= 100.0:
        raise InputError(f"percentile={percentile}: must be in (0, 100]")
    if not 0.0 < tilt_deg < 90.0:
        raise InputError(f"tilt_deg={tilt_deg}: must be in (0, 90) degrees")
    h, unit = _as_height(height)
    h = smooth_height(h.astype(np.float32), blur, edge)
    gx, gy = height_gradient(h, kernel=kernel, edge=edge)
    slope = np.hypot(gx, gy, out=gx)
    del gy
    at = float(np.percentile(slope, percentile)) / unit
    if not at > 0:
        raise InputError(f"the height is flat at the {percentile:g}th percentile of its slopes "
                         "(nothing to scale); pass a higher percentile")
    unit_scale = slope_scale(h.shape[1], height_range=height_range, texel_size=texel_size,
                             texture_size=texture_size, strength=1.0)
    return float(np.tan(np.radians(tilt_deg)) / (abs(unit_scale) * at))


def height_from_image(image: np.ndarray, *, channel: str | None = None) -> np.ndarray:
    """The height field stored in an image, without rescaling.

    Parameters
    ----------
    image
        ``(H, W)`` or ``(H, W, C)``, uint8, uint16 or float.
    channel
        ``None`` or ``"luma"``: gray images as they are, gray+alpha uses gray, RGB(A)
        uses BT.601 luma (:data:`bumpkit.conventions.LUMA_WEIGHTS`, alpha ignored);
        ``"r"``, ``"g"``, ``"b"``, ``"a"``: one channel.

    Returns
    -------
    numpy.ndarray
        ``(H, W)``: a view in the stored dtype for one channel (so 8/16-bit inputs keep
        their exact values), float32 in stored units for luma.
    """
    image = np.asarray(image)
    if image.ndim == 2:
        if channel not in (None, "luma", "r", "g", "b"):
            raise InputError(f"channel={channel!r}: a grayscale image has no such channel")
        return image
    if image.ndim != 3 or image.shape[2] not in (2, 3, 4):
        raise InputError(f"height image of shape {image.shape}: expected (H, W) or (H, W, 2..4)")
    c = image.shape[2]
    if channel in (None, "luma"):
        if c == 2:
            return image[:, :, 0]
        return np.tensordot(image[:, :, :3], LUMA_WEIGHTS, axes=([2], [0])).astype(np.float32)
    names = {2: "ya", 3: "rgb", 4: "rgba"}[c]
    if c == 2 and channel in ("r", "g", "b"):
        channel = "y"
    if channel is None or channel not in names:
        raise InputError(f"channel={channel!r}: image has channels {', '.join(names)}")
    return image[:, :, names.index(channel)]


def unit_height(image, *, channel: str | None = None, name: str = "height map") -> np.ndarray:
    """(H, W) float32 height in units of [0, 1], as ``bumpkit normals`` reads an image.

    The image's height field (:func:`height_from_image`: a channel, or the luma), integer
    values over their type's range (uint8 / 255, uint16 / 65535, the luma of an integer
    image likewise), float values as they are. InputError naming ``name`` on NaN or Inf,
    an unsupported pixel type or shape.
    """
    image = np.asarray(image)
    if image.dtype not in (np.uint8, np.uint16) and image.dtype.kind != "f":
        raise InputError(f"{name}: unsupported pixel type {image.dtype} (expected 8-bit, 16-bit or float)")
    try:
        h = height_from_image(image, channel=channel)
        h, unit = _as_height(h if image.dtype.kind == "f" or h.dtype == image.dtype
                             else h / np.float32(np.iinfo(image.dtype).max))
    except InputError as exc:
        raise InputError(f"{name}: {exc}") from None
    return np.asarray(h, np.float32) / np.float32(unit) if unit != 1.0 else np.asarray(h, np.float32)


def smooth_height(height: np.ndarray, blur: float, edge: str = DEFAULT_EDGE) -> np.ndarray:
    """``height`` (float32) under the Gaussian pre-blur of sigma ``blur`` texels that the normal-map
    options define, with the edge mode's border (``blur`` 0: unchanged)."""
    check_blur(blur)
    if not blur > 0:
        return height
    from scipy import ndimage

    return ndimage.gaussian_filter(np.asarray(height, np.float32), blur, mode=_NDIMAGE_MODE[edge])


def _as_height(height) -> tuple[np.ndarray, float]:
    """(array, value per unit height): integer heights span [0, 1] over the dtype range."""
    h = np.asarray(height)
    if h.ndim != 2 or h.size == 0:
        raise InputError(f"height of shape {h.shape}: expected a non-empty (H, W) array")
    if h.dtype == np.uint8 or h.dtype == np.uint16:
        return h, float(np.iinfo(h.dtype).max)
    if h.dtype.kind == "b" or h.dtype.kind in "iu":
        return h.astype(np.float32), 1.0
    if h.dtype.kind != "f":
        raise InputError(f"height of dtype {h.dtype}: expected an integer or float array")
    if h.dtype != np.float32 and h.dtype != np.float64:
        h = h.astype(np.float32)
    if not np.isfinite(h).all():
        raise InputError("height contains NaN or Inf")
    return h, 1.0


def neighbour_index(n: int, edge: str, radius: int = 2) -> np.ndarray:
    """Source index of ``i + k`` for ``k`` in ``-radius..radius``: array (2*radius+1, n)."""
    padded = np.pad(np.arange(n, dtype=np.int64), radius, mode=_NP_PAD[edge])
    return np.stack([padded[k:k + n] for k in range(2 * radius + 1)])


# --------------------------------------------------------------------------- gradients

def height_gradient(height, *, kernel: str = DEFAULT_KERNEL, edge: str = DEFAULT_EDGE) -> tuple[np.ndarray, np.ndarray]:
    """Per-texel height derivatives (reference numpy implementation, float64).

    Returns ``(d/dcolumn, d/drow)``, each ``(H, W)`` float64, in the height's own
    units (no rescaling of integer heights): row index grows down the image.
    """
    _check_choice("kernel", kernel, KERNELS)
    _check_choice("edge", edge, EDGES)
    h = np.asarray(height, dtype=np.float64)
    if kernel == "spectral":
        return _spectral_gradient(h, edge)
    p = np.pad(h, 2, mode=_NP_PAD[edge])
    H, W = h.shape

    def at(dy, dx):
        return p[2 + dy:2 + dy + H, 2 + dx:2 + dx + W]

    if kernel == "central4":
        gx = (8 * (at(0, 1) - at(0, -1)) - (at(0, 2) - at(0, -2))) / 12
        gy = (8 * (at(1, 0) - at(-1, 0)) - (at(2, 0) - at(-2, 0))) / 12
        return gx, gy
    a, b = SMOOTHING[kernel]
    gx = (a * (at(-1, 1) - at(-1, -1) + at(1, 1) - at(1, -1)) + b * (at(0, 1) - at(0, -1))) / 2
    gy = (a * (at(1, -1) - at(-1, -1) + at(1, 1) - at(-1, 1)) + b * (at(1, 0) - at(-1, 0))) / 2
    return gx, gy


def _spectral_gradient(h: np.ndarray, edge: str) -> tuple[np.ndarray, np.ndarray]:
    from scipy import fft

    if edge == "clamp":
        raise InputError("kernel='spectral' needs edge='wrap' or 'reflect' (clamped edges are not periodic)")
    H, W = h.shape
    # Precision follows the input: float64 heights get a float64 transform; 8/16-bit and
    # float32 heights a float32 one, faster and within 1e-3 degrees of exact.
    h = np.asarray(h, np.float64 if h.dtype == np.float64 else np.float32)
    h = h - h.flat[0]  # the derivative ignores offsets; this makes a constant map exactly flat
    if edge == "reflect":  # the half-sample mirror image is periodic with period 2N
        h = np.concatenate([h, h[::-1]], axis=0)
        h = np.concatenate([h, h[:, ::-1]], axis=1)
    n0, n1 = h.shape
    workers = _native.threads()  # this process's share of the CPUs, as the C kernels use
    F = fft.rfft2(h, workers=workers)
    kx = (2j * np.pi * fft.rfftfreq(n1)).astype(F.dtype)
    ky = (2j * np.pi * fft.fftfreq(n0)).astype(F.dtype)
    if n1 % 2 == 0:
        kx[-1] = 0  # the Nyquist cosine has no well-defined derivative on the grid
    if n0 % 2 == 0:
        ky[n0 // 2] = 0
    gx = fft.irfft2(F * kx[None, :], s=h.shape, workers=workers)
    gy = fft.irfft2(F * ky[:, None], s=h.shape, workers=workers)
    return gx[:H, :W], gy[:H, :W]


def normals_from_gradient(gx, gy, *, scale: float = 1.0, convention: str = DEFAULT_CONVENTION) -> np.ndarray:
    """Unit normals from per-texel derivatives (numpy; float32 (H, W, 3)).

    ``n = normalize(-scale * gx, green_sign * scale * gy, 1)``: image rows run down,
    so a height rising down the image tilts the normal towards the top (+Y).
    """
    _check_choice("convention", convention, GREEN_SIGN)
    nx = -scale * np.asarray(gx, dtype=np.float64)
    ny = GREEN_SIGN[convention] * scale * np.asarray(gy, dtype=np.float64)
    inv = 1.0 / np.sqrt(nx * nx + ny * ny + 1.0)
    return np.stack([nx * inv, ny * inv, inv], axis=-1).astype(np.float32)


# --------------------------------------------------------------------------- height -> normals

def height_to_normal(height, options: NormalMapOptions | None = None, **overrides) -> np.ndarray:
    """Tangent-space unit normals of a height field.

    Parameters
    ----------
    height
        ``(H, W)``: uint8/uint16 (spanning [0, 1] over the dtype range) or float
        (fractions of ``height_range``).
    options : NormalMapOptions, optional
        Kernel, physical scale, edges, convention, invert, blur (default: the defaults).
    **overrides
        Any :class:`NormalMapOptions` field by name (``height_range=0.02``), replacing
        the one in ``options``.

    Returns
    -------
    numpy.ndarray
        ``(H, W, 3)`` float32 unit vectors, +Z out of the surface.

    Examples
    --------
    >>> import numpy as np
    >>> n = height_to_normal(np.zeros((4, 4), np.float32))
    >>> n[0, 0].tolist()
    [0.0, 0.0, 1.0]
    """
    return _height_to_output(height, NormalMapOptions.of(options, overrides, "height_to_normal"),
                             bits=None, alpha=False)


def height_to_normal_map(height, options: NormalMapOptions | None = None, *, bits: int = DEFAULT_BITS,
                         alpha: bool = False, **overrides) -> np.ndarray:
    """Encoded normal-map texels straight from a height field, in one fused pass.

    Same ``options`` and ``**overrides`` as :func:`height_to_normal`, plus

    bits
        8 -> uint8, 16 -> uint16, 32 -> float32 (encoded as (n + 1) / 2 too).
    alpha
        Add the height as a 4th channel: integer heights keep their exact values
        (rescaled when the bit depth differs), inverted with ``invert``; float heights
        are stored as they are in 32-bit output and mapped min..max -> 0..max
        (with a warning) when they leave [0, 1] in 8/16-bit output.

    Returns
    -------
    numpy.ndarray
        ``(H, W, 3)`` or ``(H, W, 4)``; equal to ``encode_normals(height_to_normal(...))``
        up to one code value where float rounding differs.
    """
    _check_choice("bits", bits, BITS)
    return _height_to_output(height, NormalMapOptions.of(options, overrides, "height_to_normal_map"),
                             bits=bits, alpha=alpha)


def _height_to_output(height, options: NormalMapOptions, *, bits, alpha):
    kernel, edge, convention, invert, blur = (options.kernel, options.edge, options.convention, options.invert,
                                              options.blur)

    options.check()  # the choices first: they need no height
    h, unit = _as_height(height)
    H, W = h.shape
    options.check(W)  # and the slope scale, which depends on the width through texture_size
    if kernel == "spectral" and h.dtype == np.uint8 and blur == 0:
        warnings.warn("8-bit height with the spectral kernel amplifies quantisation steps "
                      "(about 4 degrees mean error); use blur of about 1 texel or another kernel",
                      stacklevel=3)
    raw = h
    if blur > 0:
        h = smooth_height(h.astype(np.float32), blur, edge)

    s = options.slope_per_texel(W) / unit
    if invert:
        s = -s
    # Float heights past 2^100 overflow the float32 kernels' differences and the FFT:
    # the kernels then see h * 2^-64 (exact in binary) and the slope scale grows by 2^64,
    # which leaves every slope as it was (the normalisation itself runs in double).
    if h.dtype.kind == "f" and max(float(h.max()), -float(h.min())) > _PRESCALE_ABOVE:
        h = h * h.dtype.type(1.0 / _PRESCALE)
        s *= _PRESCALE
    sx = np.float32(s)
    sy = np.float32(s * GREEN_SIGN[convention])

    if bits is None:
        out = np.empty((H, W, 3), np.float32)
        mul, add, quantize, maxval = 1.0, 0.0, False, 1.0
    elif bits == 32:
        out = np.empty((H, W, 4 if alpha else 3), np.float32)
        mul, add, quantize, maxval = 0.5, 0.5, False, 1.0
    else:
        maxval = float((1 << bits) - 1)
        out = np.empty((H, W, 4 if alpha else 3), np.uint8 if bits == 8 else np.uint16)
        mul, add, quantize = maxval / 2, maxval / 2 + 0.5, True
    amul, aadd = _alpha_mapping(raw, unit, bits, invert) if (alpha and bits is not None) else (0.0, 0.0)
    if alpha and h is not raw:
        h_alpha = raw  # alpha keeps the unblurred, unscaled height
    else:
        h_alpha = None

    f32 = np.float32
    enc = normalmap_kernels.Encoding(f32(mul), f32(add), bool(quantize), f32(maxval), f32(amul),
                                     f32(aadd))
    if kernel == "spectral":
        gx, gy = _spectral_gradient(h, edge)
        normalmap_kernels.encode_from_gradient(gx, gy, out, height=_kernel_input(raw) if alpha else None,
                                               sx=sx, sy=sy, encoding=enc)
    else:
        rows = neighbour_index(H, edge)
        cols = np.pad(np.arange(W, dtype=np.int64), 2, mode=_NP_PAD[edge])  # (W + 4,)
        kind = normalmap_kernels.K5 if kernel == "central4" else normalmap_kernels.K3
        a, b = SMOOTHING.get(kernel, (0.0, 1.0))
        normalmap_kernels.encode_from_height(_kernel_input(h), rows, cols, out, kernel=kind,
                                             a=f32(a), b=f32(b), sx=sx, sy=sy, encoding=enc)
        if h_alpha is not None:
            _overwrite_alpha(out, h_alpha, amul, aadd, quantize, maxval)
    return out


def _kernel_dtype(h: np.ndarray) -> np.dtype:
    return h.dtype if h.dtype in (np.uint8, np.uint16, np.float32) else np.dtype(np.float32)


def _kernel_input(h: np.ndarray) -> np.ndarray:
    """A C-contiguous uint8/uint16/float32 copy of ``h`` (no copy if it is one)."""
    return np.ascontiguousarray(h, dtype=_kernel_dtype(h))


def _alpha_mapping(raw: np.ndarray, unit: float, bits: int, invert: bool) -> tuple[float, float]:
    """(amul, aadd) with alpha = raw * amul + aadd before the encoder's truncation."""
    target = 1.0 if bits == 32 else float((1 << bits) - 1)
    half = 0.0 if bits == 32 else 0.5  # truncation after +0.5 rounds
    m, c = 1.0 / unit, 0.0  # u = raw * m + c in [0, 1]
    if raw.dtype.kind == "f" and bits != 32:
        lo, hi = float(raw.min()), float(raw.max())
        if lo < 0 or hi > 1:
            warnings.warn(f"height alpha: float heights span [{lo:g}, {hi:g}], outside [0, 1]; "
                          f"stored rescaled so that {lo:g} -> 0 and {hi:g} -> 1", stacklevel=4)
            span = hi - lo if hi > lo else 1.0
            m, c = 1.0 / span, -lo / span
    if invert:
        m, c = -m, 1.0 - c
    return m * target, c * target + half


def _overwrite_alpha(out, raw, amul, aadd, quantize, maxval):
    v = raw.astype(np.float32) * np.float32(amul) + np.float32(aadd)
    if quantize:
        np.clip(v, 0, maxval, out=v)
        out[:, :, 3] = np.floor(v)
    else:
        out[:, :, 3] = v


# --------------------------------------------------------------------------- encode / decode

def encode_normals(normals, bits: int = DEFAULT_BITS) -> np.ndarray:
    """Encode unit normals ``(H, W, 3)`` as image texels.

    ``bits`` 8 -> uint8, 16 -> uint16: round((n + 1) / 2 * max), halves up, clipped;
    flat (0, 0, 1) -> (128, 128, 255) / (32768, 32768, 65535). 32 -> float32 (n + 1) / 2.
    """
    _check_choice("bits", bits, BITS)
    n = np.asarray(normals)
    if n.ndim != 3 or n.shape[2] != 3:
        raise InputError(f"normals of shape {n.shape}: expected (H, W, 3)")
    if n.dtype.kind != "f":
        raise InputError(f"normals of dtype {n.dtype}: expected float unit vectors")
    if not np.isfinite(n).all():
        raise InputError("normals contain NaN or Inf")
    f32 = np.float32
    if bits == 32:
        return n.astype(f32) * f32(0.5) + f32(0.5)
    maxval = (1 << bits) - 1
    v = n.astype(f32) * f32(maxval / 2)
    v += f32(maxval / 2 + 0.5)
    np.clip(v, 0, maxval, out=v)
    return v.astype(np.uint8 if bits == 8 else np.uint16)  # truncation after +0.5: round half up


def decode_normals(image, *, normalize: bool = True) -> np.ndarray:
    """Unit normals ``(H, W, 3)`` float32 from an encoded normal map.

    ``image``: ``(H, W, 3|4)`` uint8, uint16 or float ((n + 1) / 2); alpha is ignored.
    Quantised texels are not exactly unit length, so they are renormalised unless
    ``normalize=False`` (then ``encode_normals(decode_normals(x, normalize=False))``
    gives ``x`` back bit for bit). Texels that decode to a zero vector come back as
    (0, 0, 1).
    """
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise InputError(f"normal map of shape {img.shape}: expected (H, W, 3) or (H, W, 4)")
    rgb = img[:, :, :3]
    if img.dtype in (np.uint8, np.uint16):
        maxval = np.float32(np.iinfo(img.dtype).max)
        v = rgb.astype(np.float32) * (np.float32(2.0) / maxval) - np.float32(1.0)
    elif img.dtype.kind == "f":
        if not np.isfinite(rgb).all():
            raise InputError("normal map contains NaN or Inf")
        v = rgb.astype(np.float32) * np.float32(2.0) - np.float32(1.0)
    else:
        raise InputError(f"normal map of dtype {img.dtype}: expected uint8, uint16 or float")
    if not normalize:
        return v
    norm = np.sqrt(np.einsum("...i,...i->...", v, v))
    zero = norm < 1e-12
    if zero.any():
        v[zero] = (0.0, 0.0, 1.0)
        norm[zero] = 1.0
    v /= norm[..., None]
    return v


#: :func:`normal_map_share` at or above which an image is taken for a normal map
NORMAL_MAP_SHARE = 0.95
#: how far from unit length a decoded texel may be and still count as a normal: 8-bit
#: quantisation moves it by at most 0.007, but authored maps are looser (SheetMetal002's
#: NormalGL: 97% of texels within 0.077, 99% within 0.12)
NORMAL_LENGTH_TOLERANCE = 0.1
#: texels sampled (on a regular grid) to tell; enough for a share to 0.1%
_SHARE_SAMPLES = 1 << 20


def normal_map_share(image) -> float:
    """The share of an image's texels that decode to unit vectors with z > 0: how much it
    looks like a tangent-space normal map (about 1.0 for one) rather than a height map.

    ``image``: as :func:`decode_normals` takes it. Gray and gray+alpha images, and RGB(A)
    images whose three channels are equal everywhere sampled, give 0.0 (a gray picture is
    not a map of normals). Large images are sampled on a regular grid of about
    ``2**20`` texels.
    """
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] not in (3, 4) or img.size == 0:
        return 0.0
    step = max(1, int(np.sqrt(img.shape[0] * img.shape[1] / _SHARE_SAMPLES)))
    sample = img[::step, ::step, :3]
    if (sample == sample[:, :, :1]).all():
        return 0.0
    if sample.dtype.kind == "f" and not (np.isfinite(sample).all() and 0 <= sample.min() and sample.max() <= 1):
        return 0.0  # float images outside [0, 1] are not encoded normals
    try:
        v = decode_normals(sample, normalize=False)
    except InputError:
        return 0.0
    length = np.sqrt(np.einsum("...i,...i->...", v, v))
    unit = (np.abs(length - 1.0) <= NORMAL_LENGTH_TOLERANCE) & (v[..., 2] > 0)
    return float(unit.mean())
