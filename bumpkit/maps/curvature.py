"""Curvature, cavity and edge (wear) masks from a normal map, or from a height map through its normals.

Pure array functions. Normals ``(H, W, 3)`` float unit vectors in, ``(H, W)`` float32 out.

Curvature
    The mean curvature of the surface the normal map describes,
    ``H = 1/2 div(n_xy)`` with ``n_xy`` the normals' tangent-plane components and the
    divergence in world units (``texel_size`` world units per texel), so the unit is
    1 / world unit: a spherical cap of radius R has H = 1/R, positive where the surface
    is convex (a bump), negative where it is concave (a dent). For a height field
    z = h(x, y) this is the classical ``div(grad h / sqrt(1 + |grad h|^2)) / 2`` with
    the sign of the outward normal. The divergence is taken with central differences
    as Materialize does (dx = nx(x+1) - nx(x-1), dy = ny(y+1) - ny(y-1), REFERENCE.md
    section 10), with image rows running down: world +y is towards the top of the image
    in the OpenGL convention and towards the bottom in DirectX
    (:data:`bumpkit.conventions.GREEN_SIGN`), so d/dy = -GREEN_SIGN / texel_size * d/drow.
    From a height map the normals come from :func:`bumpkit.maps.normalmap.height_to_normal`
    with the map's physical units, so there is one formula for both inputs.

Scales
    Materialize and Substance's curvature nodes sum the divergence over a blur pyramid
    so that broad forms and fine detail both show. Here ``scales`` are Gaussian sigmas in
    texels (0: unblurred); the curvature is the mean of the divergence blurred at each.
    Blurring a constant curvature leaves it unchanged, so the figure stays in 1 / world
    unit; only features narrower than a scale are damped.

Maps (values in [0, 1])
    ``curvature_map``: 0.5 + 0.5 * clip(H / range, -1, 1): flat is 50% grey, convex
    brighter (Substance's convention). ``cavity_map``: 1 - clip(-H / range, 0, 1):
    white where flat or convex, dark in creases. ``edge_mask``: clip(H / range, 0, 1):
    black where flat or concave, white on convex edges (where paint wears first).
    ``range`` is the curvature (1 / world unit) that saturates the map, a sphere of
    radius 1 / range; by default the 99th percentile of |H| (:func:`default_range`).
"""

from __future__ import annotations

import numpy as np

from ..conventions import DEFAULT_CONVENTION, GREEN_SIGN
from .. import _native
from ..errors import InputError
from .normalmap import (
    DEFAULT_EDGE,
    EDGES,
    NormalMapOptions,
    height_to_normal,
    neighbour_index,
)

#: Gaussian sigmas (texels) of the multi-scale curvature; 0 is the unblurred divergence
DEFAULT_SCALES = (0.0, 1.0, 2.0, 4.0)
#: largest scale accepted, in texels
MAX_SCALE = 256.0
#: percentile of |H| that saturates the maps when no range is given
RANGE_PERCENTILE = 99.0
RANGE_SAMPLES = 1 << 20


def _check(normals, convention: str, edge: str, texel_size: float) -> np.ndarray:
    n = np.asarray(normals)
    if n.ndim != 3 or n.shape[2] != 3 or n.dtype.kind != "f":
        raise InputError(f"normals of shape {n.shape} and dtype {n.dtype}: expected (H, W, 3) float unit vectors")
    if convention not in GREEN_SIGN:
        raise InputError(f"convention={convention!r}: expected one of {', '.join(GREEN_SIGN)}")
    if edge not in EDGES:
        raise InputError(f"edge={edge!r}: expected one of {', '.join(EDGES)}")
    if not (texel_size > 0 and np.isfinite(texel_size)):
        raise InputError(f"texel_size={texel_size}: must be a positive number")
    return n


def check_scales(scales) -> tuple[float, ...]:
    scales = tuple(float(s) for s in scales)
    if not scales or not all(0 <= s <= MAX_SCALE for s in scales):
        raise InputError(f"scales={scales}: give one or more Gaussian sigmas in [0, {MAX_SCALE:g}] texels")
    return scales


def mean_curvature(normals, *, texel_size: float = 1.0, convention: str = DEFAULT_CONVENTION,
                   edge: str = DEFAULT_EDGE, scales=DEFAULT_SCALES) -> np.ndarray:
    """Mean curvature ``H = 1/2 div(n_xy)`` of the surface a normal map describes.

    Parameters
    ----------
    normals : ``(H, W, 3)`` float unit normals (:func:`bumpkit.maps.normalmap.decode_normals`).
    texel_size : world size of one texel; H comes out per world unit.
    convention : green direction of ``normals``.
    edge : wrap (tiling), clamp or reflect, for the differences and the blurs.
    scales : Gaussian sigmas in texels; the result is the mean over them (module notes).

    Returns
    -------
    ``(H, W)`` float32, 1 / world unit, positive on convex relief.

    Examples
    --------
    >>> import numpy as np
    >>> mean_curvature(np.dstack([np.zeros((4, 4)), np.zeros((4, 4)), np.ones((4, 4))]), scales=(0,)).max()
    0.0
    """
    n = _check(normals, convention, edge, texel_size)
    scales = check_scales(scales)
    nx, ny = n[:, :, 0], n[:, :, 1]
    # div = d nx / dx + d ny / dy, world y = -GREEN_SIGN * row; central differences span 2 texels
    div = central_difference(nx, 1, edge)
    div -= np.float32(GREEN_SIGN[convention]) * central_difference(ny, 0, edge)
    div *= np.float32(0.25 / texel_size)  # 1/2 (mean curvature) * 1/2 (the difference's span)
    if scales == (0.0,):
        return div
    return _mean_of_blurs(div, scales, edge)


def _mean_of_blurs(image: np.ndarray, scales, edge: str) -> np.ndarray:
    """Mean over ``scales`` of ``image`` blurred by a Gaussian of that sigma (texels), in one
    transform: blurring is linear, so the mean of the blurs is one filter whose transfer function
    is the mean of the Gaussians' exp(-2 pi^2 sigma^2 f^2) (f in cycles per texel). ``wrap``
    uses the FFT (periodic); ``reflect`` and ``clamp`` the DCT-II, whose basis is the
    half-sample mirror extension (so clamp is treated as reflect, a difference confined to
    the one texel at the border)."""
    from scipy import fft

    H, W = image.shape
    workers = _native.threads()  # this process's share of the CPUs, as the C kernels use
    if edge == "wrap":
        fy, fx = fft.fftfreq(H)[:, None], fft.rfftfreq(W)[None, :]
    else:
        fy, fx = (np.arange(H) / (2 * H))[:, None], (np.arange(W) / (2 * W))[None, :]
    # separable: exp(-a (fy^2 + fx^2)) = exp(-a fy^2) exp(-a fx^2), summed over the scales
    transfer = sum(np.exp(-2 * np.pi ** 2 * s * s * fy * fy).astype(np.float32)
                   * np.exp(-2 * np.pi ** 2 * s * s * fx * fx).astype(np.float32) for s in scales)
    transfer *= np.float32(1 / len(scales))
    if edge == "wrap":
        spectrum = fft.rfft2(image, workers=workers)
        spectrum *= transfer
        return fft.irfft2(spectrum, s=(H, W), workers=workers).astype(np.float32)
    spectrum = fft.dctn(image, type=2, workers=workers)
    spectrum *= transfer
    return fft.idctn(spectrum, type=2, workers=workers).astype(np.float32)


def normal_map_curvature(image, *, texel_size: float = 1.0, convention: str = DEFAULT_CONVENTION,
                         edge: str = DEFAULT_EDGE, scales=DEFAULT_SCALES) -> np.ndarray:
    """:func:`mean_curvature` of an *encoded* normal map ``(H, W, 3|4)`` (uint8, uint16 or float
    (n + 1) / 2, as :func:`bumpkit.maps.normalmap.decode_normals` reads it), decoded,
    normalised and differenced in one pass in C (``bumpkit/csrc/curvature.c``), without the
    decoded map's full-size arrays. Same result as ``mean_curvature(decode_normals(image))``
    to float rounding."""
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise InputError(f"normal map of shape {img.shape}: expected (H, W, 3) or (H, W, 4)")
    if img.dtype.kind == "f":
        img = img.astype(np.float32, copy=False)
        if not np.isfinite(img[..., :3]).all():
            raise InputError("normal map contains NaN or Inf")
    elif img.dtype not in (np.uint8, np.uint16):
        raise InputError(f"normal map of dtype {img.dtype}: expected uint8, uint16 or float")
    _check(np.zeros((1, 1, 3), np.float32), convention, edge, texel_size)
    scales = check_scales(scales)
    H, W = img.shape[:2]
    div = np.empty((H, W), np.float32)
    _native.normal_divergence(np.ascontiguousarray(img), rows=neighbour_index(H, edge, 1),
                              cols=neighbour_index(W, edge, 1), green=float(GREEN_SIGN[convention]),
                              scale=0.25 / texel_size, out=div)
    return div if scales == (0.0,) else _mean_of_blurs(div, scales, edge)


def central_difference(a: np.ndarray, axis: int, edge: str) -> np.ndarray:
    """``a[i + 1] - a[i - 1]`` along ``axis`` (0: rows, 1: columns) of an (H, W) array, as
    float32, the neighbours past the border taken by ``edge``: wrap, or clamp and reflect
    (both repeat the border texel one step out)."""
    a = np.ascontiguousarray(a, np.float32)
    out = np.empty(a.shape, np.float32)
    if axis == 0:
        np.subtract(a[2:], a[:-2], out=out[1:-1])
        np.subtract(a[1], a[-1] if edge == "wrap" else a[0], out=out[0])
        np.subtract(a[0] if edge == "wrap" else a[-1], a[-2], out=out[-1])
    else:
        np.subtract(a[:, 2:], a[:, :-2], out=out[:, 1:-1])
        np.subtract(a[:, 1], a[:, -1] if edge == "wrap" else a[:, 0], out=out[:, 0])
        np.subtract(a[:, 0] if edge == "wrap" else a[:, -1], a[:, -2], out=out[:, -1])
    return out


def texel_size_of(options: NormalMapOptions, width: int) -> float:
    """World size of one texel under a height map's options (1 when neither size is given)."""
    if options.texel_size is not None:
        return float(options.texel_size)
    if options.texture_size is not None:
        return float(options.texture_size) / width
    return 1.0


def height_curvature(height, options: NormalMapOptions | None = None, *, scales=DEFAULT_SCALES,
                     **overrides) -> np.ndarray:
    """Mean curvature of a height map: :func:`mean_curvature` of its normals
    (:func:`bumpkit.maps.normalmap.height_to_normal` with ``options``: height range, texel
    size, kernel, edge; ``**overrides`` replace its fields by name, as there). Returns
    ``(H, W)`` float32 per world unit."""
    options = NormalMapOptions.of(options, overrides, "height_curvature")
    normals = height_to_normal(height, options)
    return mean_curvature(normals, texel_size=texel_size_of(options, normals.shape[1]),
                          convention=options.convention, edge=options.edge, scales=scales)


def default_range(curvature) -> float:
    """The curvature that saturates the maps by default: the 99th percentile of |H| (1 if flat),
    over a regular subsample of at most :data:`RANGE_SAMPLES` texels (a statistic: sorting all
    16 M texels of a 4096^2 map takes longer than the curvature)."""
    c = np.asarray(curvature)
    step = max(1, int(np.ceil(np.sqrt(c.size / RANGE_SAMPLES))))
    r = float(np.percentile(np.abs(c[::step, ::step]), RANGE_PERCENTILE))
    return r if r > 0 else 1.0


def resolve_range(curvature, value) -> float:
    """``value`` (a positive curvature, 1 / world unit), or :func:`default_range` when None."""
    value = default_range(curvature) if value is None else float(value)
    if not (value > 0 and np.isfinite(value)):
        raise InputError(f"curvature range={value}: must be a positive curvature (1 / world unit)")
    return value


def curvature_map(curvature, curvature_range: float | None = None) -> np.ndarray:
    """0.5 + 0.5 * clip(H / range, -1, 1): flat 50% grey, convex brighter. ``(H, W)`` float32."""
    r = resolve_range(curvature, curvature_range)
    return (np.clip(np.asarray(curvature, np.float32) * np.float32(1 / r), -1, 1) * 0.5 + 0.5).astype(np.float32)


def cavity_map(curvature, curvature_range: float | None = None) -> np.ndarray:
    """1 - clip(-H / range, 0, 1): white where flat or convex, dark in creases. ``(H, W)`` float32."""
    r = resolve_range(curvature, curvature_range)
    return (1 - np.clip(np.asarray(curvature, np.float32) * np.float32(-1 / r), 0, 1)).astype(np.float32)


def edge_mask(curvature, curvature_range: float | None = None) -> np.ndarray:
    """clip(H / range, 0, 1): white on convex edges, black where flat or concave. ``(H, W)`` float32."""
    r = resolve_range(curvature, curvature_range)
    return np.clip(np.asarray(curvature, np.float32) * np.float32(1 / r), 0, 1).astype(np.float32)
