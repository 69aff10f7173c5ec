"""3x3 image filters from the course, and a pipeline that chains them with the colour conversions.

Every filter reads the 3x3 neighbourhood of each pixel (the course's nine
``tc_offset`` samples) and is one of three kinds (scipy.ndimage does the loops):

- *weighted*: a weighted sum of the nine samples (:data:`KERNELS`);
- *rank*: the maximum (dilation) or minimum (erosion) of the nine samples;
- *gradient*: the per-channel magnitude ``sqrt(gx**2 + gy**2)`` of two
  weighted sums (Sobel, Prewitt).

The GPU post pass (``bumpkit/shaders/post_filter.glsl``) receives the same
weight tables from this module as uniforms, so the CPU and GPU results agree.

Notes
-----
Kernels, rows top to bottom (correlation; every course kernel is symmetric)::

    blur (course)      sharpen           laplacian
    1 2 1              -1 -1 -1          -1 -1 -1
    2 1 2   / 13       -1  9 -1          -1  8 -1
    1 2 1              -1 -1 -1          -1 -1 -1

    sobel gx    sobel gy       prewitt gx   prewitt gy
    -1 0 1      -1 -2 -1       -1 0 1       -1 -1 -1
    -2 0 2       0  0  0       -1 0 1        0  0  0
    -1 0 1       1  2  1       -1 0 1        1  1  1

The course's blur is reproduced exactly as written: weights 1 2 1 / 2 1 2 /
1 2 1, which sum to 13, with 1 (not the largest weight) at the centre. It is
*not* the usual binomial blur 1 2 1 / 2 4 2 / 1 2 1 / 16. Dividing by 13 (the
sum of the weights) normalises it to unit DC gain: a flat region keeps its
value and the image mean is preserved (with ``edge="wrap"``). Because the
centre weighs less than its four edge neighbours, its response to the finest
checkerboard is (1 - 8 + 4) / 13 = -3/13: it inverts that pattern at reduced
contrast instead of removing it, as the binomial kernel (response 0) would.
Use it for the course's look; repeat it (``iterations``) for a stronger blur.

Sharpen has unit DC gain too (9 - 8 = 1); Laplacian has zero DC gain (8 - 8)
and, like Sobel and Prewitt, is unnormalised as in the course: edge responses
exceed 1 and are clamped when the result is stored in an 8/16-bit image.

Dilation and erosion take the max/min of the nine samples. The course's GLSL
starts the max at 0 and the min at 1, which changes nothing for images in
[0, 1] but would clip float (HDR, height) data; here the extremum is taken over
the samples alone.
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from .colour import COLOUR_FUNCTIONS, COLOUR_OPS
from ..errors import InputError

KERNELS: dict[str, np.ndarray] = {
    "blur": np.array([[1, 2, 1], [2, 1, 2], [1, 2, 1]], dtype=np.float32) / np.float32(13.0),
    "sharpen": np.array([[-1, -1, -1], [-1, 9, -1], [-1, -1, -1]], dtype=np.float32),
    "laplacian": np.array([[-1, -1, -1], [-1, 8, -1], [-1, -1, -1]], dtype=np.float32),
}
#: (gx, gy) weight tables of the gradient-magnitude filters; gy points down the image rows.
GRADIENT_KERNELS: dict[str, tuple[np.ndarray, np.ndarray]] = {
    "sobel": (np.array([[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]], dtype=np.float32),
              np.array([[-1, -2, -1], [0, 0, 0], [1, 2, 1]], dtype=np.float32)),
    "prewitt": (np.array([[-1, 0, 1], [-1, 0, 1], [-1, 0, 1]], dtype=np.float32),
                np.array([[-1, -1, -1], [0, 0, 0], [1, 1, 1]], dtype=np.float32)),
}
RANK_OPS = ("dilate", "erode")
FILTER_OPS = ("blur", "sharpen", "dilate", "erode", "laplacian", "sobel", "prewitt")
#: Every op :func:`apply_filters` accepts: 3x3 filters, then colour conversions.
OPS = FILTER_OPS + COLOUR_OPS
ALIASES = {"dilation": "dilate", "erosion": "erode", "grey": "gray", "grayscale": "gray",
           "greyscale": "gray", "heat-signature": "heat"}

#: Border handling: wrap (tileable textures, the default), clamp (repeat the edge
#: pixel, GL_CLAMP_TO_EDGE), mirror (reflect about the edge pixel: d c b | a b c d),
#: reflect (half-sample mirror, the edge pixel repeated: d c b a | a b c d, as
#: GL_MIRRORED_REPEAT samples and bumpkit.maps.normalmap's ``reflect``; for a 3x3
#: neighbourhood it reads the same pixels as clamp).
EDGE_MODES = ("wrap", "clamp", "mirror", "reflect")
DEFAULT_EDGE = "wrap"


def parse_ops(ops: str | Iterable[str], *, allowed: Sequence[str] = OPS) -> list[str]:
    """Normalise ``"blur,dilate"`` or ``["blur", "dilate"]`` to a list of canonical op names.

    Raises :class:`InputError` naming the unknown op and listing the valid ones.
    """
    if isinstance(ops, str):
        items = ops.split(",")
    else:
        items = list(ops)
    names = []
    for item in items:
        name = str(item).strip().lower()
        name = ALIASES.get(name, name)
        if name not in allowed:
            raise InputError(f"unknown filter op {str(item).strip()!r}; choose from {', '.join(allowed)}")
        names.append(name)
    if not names:
        raise InputError(f"no filter op given; choose from {', '.join(allowed)}")
    return names


_SCIPY_MODE = {"wrap": "wrap", "clamp": "nearest", "mirror": "mirror", "reflect": "reflect"}
_NP_PAD_MODE = {"wrap": "wrap", "clamp": "edge", "mirror": "reflect", "reflect": "symmetric"}


def _correlate(image: np.ndarray, weights: np.ndarray, mode: str) -> np.ndarray:
    from scipy import ndimage

    # one channel at a time with a 2-D kernel: scipy's C loop, one pass, no 9 shifted copies
    out = np.empty_like(image)
    for c in range(image.shape[2]):
        ndimage.correlate(image[:, :, c], weights, output=out[:, :, c], mode=mode)
    return out


def _rank(image: np.ndarray, combine, edge: str) -> np.ndarray:
    # in-place running max/min over the nine shifted views of one padded copy: faster
    # than scipy's maximum_filter on (H, W, C), and exact
    h, w = image.shape[:2]
    padded = np.pad(image, ((1, 1), (1, 1), (0, 0)), mode=_NP_PAD_MODE[edge])
    out = padded[1:h + 1, 1:w + 1].copy()
    for dy in range(3):
        for dx in range(3):
            if dy != 1 or dx != 1:
                combine(out, padded[dy:dy + h, dx:dx + w], out=out)
    return out


def filter3x3(image: np.ndarray, op: str, *, edge: str = DEFAULT_EDGE) -> np.ndarray:
    """Apply one 3x3 filter to a float image (no clamping).

    Parameters
    ----------
    image : (H, W, C) float32, any range.
    op : one of :data:`FILTER_OPS`.
    edge : one of :data:`EDGE_MODES`.

    Returns
    -------
    (H, W, C) float32.

    Examples
    --------
    >>> img = np.zeros((5, 5, 1), np.float32); img[2, 2] = 13
    >>> filter3x3(img, "blur")[1:4, 1:4, 0]
    array([[1., 2., 1.],
           [2., 1., 2.],
           [1., 2., 1.]], dtype=float32)
    """
    if edge not in _SCIPY_MODE:
        raise InputError(f"unknown edge mode {edge!r}; choose from {', '.join(EDGE_MODES)}")
    img = np.ascontiguousarray(image, dtype=np.float32)
    mode = _SCIPY_MODE[edge]
    if op in KERNELS:
        return _correlate(img, KERNELS[op], mode)
    if op in RANK_OPS:
        return _rank(img, np.maximum if op == "dilate" else np.minimum, edge)
    if op in GRADIENT_KERNELS:
        kx, ky = GRADIENT_KERNELS[op]
        gx = _correlate(img, kx, mode)
        gy = _correlate(img, ky, mode)
        return np.sqrt(gx * gx + gy * gy, out=gx)
    raise InputError(f"unknown filter op {op!r}; choose from {', '.join(FILTER_OPS)}")


def _to_float(image: np.ndarray, name: str) -> tuple[np.ndarray, float | None]:
    """(H, W, C) float32 in [0, 1] for integer images, plus the integer scale (None for float)."""
    arr = np.asarray(image)
    if arr.ndim not in (2, 3) or (arr.ndim == 3 and not 1 <= arr.shape[2] <= 4):
        raise InputError(f"{name}: expected an (H, W) or (H, W, C) image with C in 1..4, got shape {arr.shape}")
    if arr.shape[0] < 1 or arr.shape[1] < 1:
        raise InputError(f"{name}: image is empty (shape {arr.shape})")
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.dtype == np.uint8 or arr.dtype == np.uint16:
        scale = float(np.iinfo(arr.dtype).max)
        out = arr.astype(np.float32)
        return np.divide(out, np.float32(scale), out=out), scale  # in place: one float copy
    if arr.dtype.kind == "f":
        out = arr.astype(np.float32)
        if not np.isfinite(out).all():
            raise InputError(f"{name}: image contains NaN or infinite values")
        return out, None
    raise InputError(f"{name}: unsupported dtype {arr.dtype} (expected uint8, uint16 or float)")


def _split_alpha(img: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    c = img.shape[2]
    if c in (2, 4):  # gray+alpha, RGBA: alpha is coverage, not colour; it passes through
        return img[:, :, :c - 1], img[:, :, c - 1:]
    return img, None


def apply_filters(image: np.ndarray, ops: str | Iterable[str], *, iterations: int = 1,
                  edge: str = DEFAULT_EDGE, name: str = "image") -> np.ndarray:
    """Apply a chain of 3x3 filters and colour conversions to an image.

    Parameters
    ----------
    image : (H, W) or (H, W, C) array, C in 1..4; uint8, uint16 or float.
        Integer images are read as [0, 1]; float images are used as they are
        (any range, e.g. height maps). With 2 or 4 channels the last one is
        alpha: it is passed through untouched, the others are filtered.
    ops : ``"blur,dilate"`` or a sequence of names from :data:`OPS`
        (``blur, sharpen, dilate, erode, laplacian, sobel, prewitt, gray,
        sepia, heat``), applied in order.
    iterations : each 3x3 filter is applied this many times in a row (the
        course's repeated passes). Colour conversions are pointwise and applied
        once: repeating sepia or heat would compound the tint.
    edge : border handling, one of :data:`EDGE_MODES`: ``wrap`` (tileable,
        default), ``clamp``, ``mirror`` or ``reflect``.
    name : how error messages name the image (e.g. its file name).

    Returns
    -------
    Array of the input's height and width; uint8/uint16 in, same dtype out;
    float in, float32 out. Integer results are clamped to
    [0, 1] after every op (as storing each pass in an 8/16-bit target would) but
    kept at float precision between ops, and rounded once at the end; float
    results are not clamped. Gray keeps the channel count (R = G = B); sepia and
    heat turn a 1- or 2-channel image into RGB or RGBA. A 2-D input gives a 2-D
    output when the channel count stays 1.

    Raises
    ------
    InputError
        Unknown op or edge mode, iterations < 1, bad shape or dtype, NaN/Inf.
    """
    names = parse_ops(ops)
    if edge not in EDGE_MODES:
        raise InputError(f"unknown edge mode {edge!r}; choose from {', '.join(EDGE_MODES)}")
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 1:
        raise InputError(f"iterations must be a positive integer, got {iterations!r}")
    was_2d = np.ndim(image) == 2
    in_dtype = np.asarray(image).dtype
    img, scale = _to_float(image, name)
    clamp = scale is not None
    colour, alpha = _split_alpha(img)
    for op in names:
        if op in COLOUR_FUNCTIONS:
            rgb = colour if colour.shape[2] == 3 else np.repeat(colour[:, :, :1], 3, axis=2)
            converted = COLOUR_FUNCTIONS[op](rgb)
            colour = converted[:, :, :1] if (op == "gray" and colour.shape[2] == 1) else converted
        else:
            for _ in range(int(iterations)):
                colour = filter3x3(colour, op, edge=edge)  # a new array: clamped in place
                if clamp:
                    np.clip(colour, 0.0, 1.0, out=colour)
    out = colour if alpha is None else np.concatenate([colour, alpha], axis=2)
    if clamp:  # in place: out is this function's own array (every op returned a new one)
        np.clip(out, 0.0, 1.0, out=out)
        np.multiply(out, np.float32(scale), out=out)
        out = np.rint(out, out=out).astype(in_dtype)
    else:
        out = out.astype(np.float32)
    if was_2d and out.shape[2] == 1:
        out = out[:, :, 0]
    return out
