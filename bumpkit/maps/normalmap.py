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

import dataclasses
import warnings

import numpy as np

from .. import _native
from ..conventions import DEFAULT_CONVENTION, GREEN_SIGN, LUMA_WEIGHTS
from ..errors import InputError
from . import normalmap_kernels

KERNELS = ("central", "central4", "sobel", "scharr", "prewitt", "spectral")
EDGES = ("wrap", "clamp", "reflect")
BITS = (8, 16, 32)


@dataclasses.dataclass(frozen=True)
class NormalMapOptions:
    """How a height field becomes normals: the one definition of these options and their
    defaults, read by :func:`height_to_normal`, :func:`height_to_normal_map`, the CLI's
    ``bumpkit normals`` and batch recipes.

    Attributes
    ----------
    kernel : one of :data:`KERNELS`
        Derivative kernel, every one with unit gain (see the module notes).
    height_range : float
        World-space height spanned by the full height range (see :func:`slope_scale`).
    texel_size, texture_size : float or None
        World size of one texel, or of the texture's width (at most one of them).
    strength : float
        Artist multiplier on the slope.
    edge : one of :data:`EDGES`
        Border handling: wrap (tiling), clamp, reflect (half-sample mirror).
    convention : ``"opengl"`` or ``"directx"``
        Green channel direction (:mod:`bumpkit.conventions`).
    invert : bool
        The map is depth (high values are low).
    blur : float
        Gaussian pre-blur sigma in texels (0: none), with the edge mode's boundary.
    """

    kernel: str = "central"
    height_range: float = 1.0
    texel_size: float | None = None
    texture_size: float | None = None
    strength: float = 1.0
    edge: str = "wrap"
    convention: str = DEFAULT_CONVENTION
    invert: bool = False
    blur: float = 0.0

    @classmethod
    def of(cls, options: NormalMapOptions | None, overrides: dict, where: str) -> NormalMapOptions:
        """``options`` (default: the defaults) with ``overrides`` replacing fields; unknown names are InputError."""
        base = cls() if options is None else options
        if not isinstance(base, cls):
            raise InputError(f"{where}: options must be a NormalMapOptions, not {type(base).__name__}")
        unknown = sorted(set(overrides) - {f.name for f in dataclasses.fields(cls)})
        if unknown:
            raise InputError(f"{where}: unknown option {', '.join(map(repr, unknown))} (options: "
                             f"{', '.join(f.name for f in dataclasses.fields(cls))})")
        return dataclasses.replace(base, **overrides)


#: the defaults, as glTF-Transform's DEFAULTS: ``NORMAL_MAP_DEFAULTS.kernel`` ...
NORMAL_MAP_DEFAULTS = NormalMapOptions()
DEFAULT_KERNEL = NORMAL_MAP_DEFAULTS.kernel
DEFAULT_EDGE = NORMAL_MAP_DEFAULTS.edge
DEFAULT_HEIGHT_RANGE = NORMAL_MAP_DEFAULTS.height_range
DEFAULT_STRENGTH = NORMAL_MAP_DEFAULTS.strength
DEFAULT_BLUR = NORMAL_MAP_DEFAULTS.blur
DEFAULT_BITS = 8
#: height sources in RGB(A) images: BT.601 luma, or one channel
CHANNELS = ("luma", "r", "g", "b", "a")
DEFAULT_CHANNEL = "luma"

#: Cross-axis smoothing [a, b, a] of the 3x3 kernels; 2a + b = 1 keeps unit gain.
SMOOTHING = {"central": (0.0, 1.0), "sobel": (0.25, 0.5), "scharr": (3 / 16, 10 / 16),
             "prewitt": (1 / 3, 1 / 3)}

_NP_PAD = {"wrap": "wrap", "clamp": "edge", "reflect": "symmetric"}
_NDIMAGE_MODE = {"wrap": "wrap", "clamp": "nearest", "reflect": "reflect"}


# --------------------------------------------------------------------------- parameters

def _check_choice(name: str, value: str, choices) -> str:
    if value not in choices:
        raise InputError(f"{name}={value!r}: expected one of {', '.join(map(str, choices))}")
    return value


#: largest ``strength * height_range / texel_size`` accepted (see _height_to_output)
MAX_SLOPE_SCALE = 1e15
#: Largest Gaussian pre-blur sigma, in texels (a wider one flattens any map it is useful on).
MAX_BLUR = 256.0
_PRESCALE_ABOVE = 2.0 ** 100
_PRESCALE = 2.0 ** 64


def slope_scale(width: int, *, height_range: float = DEFAULT_HEIGHT_RANGE,
                texel_size: float | None = None, texture_size: float | None = None,
                strength: float = DEFAULT_STRENGTH) -> float:
    """World slope per unit of per-texel height derivative (heights in [0, 1] units).

    ``strength * height_range / texel_size``; ``texel_size`` defaults to
    ``texture_size / width`` when a texture size is given, else 1.
    """
    if texel_size is not None and texture_size is not None:
        raise InputError("give texel_size or texture_size, not both")
    if texture_size is not None:
        if not texture_size > 0 or not np.isfinite(texture_size):
            raise InputError(f"texture_size={texture_size}: must be a positive number")
        texel_size = texture_size / width
    if texel_size is None:
        texel_size = 1.0
    if not texel_size > 0 or not np.isfinite(texel_size):
        raise InputError(f"texel_size={texel_size}: must be a positive number")
    for name, value in (("height_range", height_range), ("strength", strength)):
        if not np.isfinite(value):
            raise InputError(f"{name}={value}: must be finite")
        if value == 0:
            raise InputError(f"{name}=0 makes every normal +Z (a flat map, the same for any height); "
                             "give a non-zero value")
    return float(strength) * float(height_range) / float(texel_size)


#: :func:`normalizing_strength`'s default: the strength that tilts the normals of the
#: 99th percentile of the slopes by 25 degrees (the rule verification uses for its
#: default displacement, so the two describe the same relief).
DEFAULT_NORMALIZE_PERCENTILE = 99.0
DEFAULT_NORMALIZE_TILT_DEG = 25.0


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
    if not (blur >= 0 and np.isfinite(blur)):
        raise InputError(f"blur={blur}: must be a non-negative number of texels")
    h, unit = _as_height(height)
    h = h.astype(np.float32)
    if blur > 0:
        from scipy import ndimage
        h = ndimage.gaussian_filter(h, blur, mode=_NDIMAGE_MODE[edge])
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
    kernel, height_range, texel_size, texture_size, strength, edge, convention, invert, blur = (
        dataclasses.astuple(options))

    _check_choice("kernel", kernel, KERNELS)
    _check_choice("edge", edge, EDGES)
    _check_choice("convention", convention, GREEN_SIGN)
    if kernel == "spectral" and edge == "clamp":
        raise InputError("kernel='spectral' needs edge='wrap' or 'reflect' (clamped edges are not periodic)")
    h, unit = _as_height(height)
    H, W = h.shape
    if not (blur >= 0 and np.isfinite(blur)):
        raise InputError(f"blur={blur}: must be a non-negative number of texels")
    if not blur <= MAX_BLUR:
        # the work grows with the Gaussian's 8-sigma support, and 1e308 overflows its radius
        raise InputError(f"blur={blur:g}: must be at most {MAX_BLUR:g} texels")
    if kernel == "spectral" and h.dtype == np.uint8 and blur == 0:
        warnings.warn("8-bit height with the spectral kernel amplifies quantisation steps "
                      "(about 4 degrees mean error); use blur of about 1 texel or another kernel",
                      stacklevel=3)
    raw = h
    if blur > 0:
        from scipy import ndimage
        h = ndimage.gaussian_filter(h.astype(np.float32), blur, mode=_NDIMAGE_MODE[edge])

    s = slope_scale(W, height_range=height_range, texel_size=texel_size, texture_size=texture_size,
                    strength=strength) / unit
    if not abs(s) * unit <= MAX_SLOPE_SCALE:
        # the float32 kernels square the slope: far beyond this it overflows into NaN or zero
        # normals, and already at it every sloped texel is horizontal to 1e-15 rad
        raise InputError(f"slope scale strength * height_range / texel_size = {abs(s) * unit:.3g}: "
                         f"must be at most {MAX_SLOPE_SCALE:g}")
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
