"""Mip chains of normal maps on their unit vectors, and the roughness their averaging implies.

A mip level of a normal map is an average of the level-0 *vectors* over each texel's
footprint, renormalised; averaging encoded texels (what image tools do) or the previous
level's renormalised vectors drifts the result and loses what the averaging says about
the surface. That is the length ``r`` of the averaged unit normals: 1 where the footprint
is flat, less where its normals spread. A renderer sampling a far-away level sees one
smooth normal where the surface is bumpy, and its highlight gets too sharp; the
roughness that keeps the specular energy comes from ``r`` (Karis 2018, "Normal map
filtering"; Filament's ``tools/roughness-prefilter``), through the von Mises-Fisher lobe
whose mean length is ``r``::

    kappa = (3 r - r^3) / (1 - r^2)          (r < 1; r = 1: no spread)
    alpha' = sqrt(alpha^2 + 2 / kappa)

with ``alpha`` the *linear* roughness. glTF's ``roughnessFactor`` and the G channel of
``metallicRoughnessTexture`` hold the perceptual roughness ``rho``, and its BRDF (glTF
2.0, appendix B) uses ``alpha = rho^2``, as Filament does; so ``rho' = sqrt(alpha')``.

Filters (per axis, separable, on the unnormalised mean vectors of the previous level):

- ``box``: each output texel is the exact area average of the input texels its
  footprint covers (for power-of-two sizes, the mean of each 2x2 block; odd sizes get
  fractional weights), so level k is the plain mean over its 2^k x 2^k footprint;
- ``kaiser``: a Kaiser-windowed sinc (half-width 3 output texels, alpha 4, NVTT's
  default), sharper, with negative lobes that the renormalisation absorbs.

Edges wrap (tileable maps) or clamp. Pure arrays: (H, W, 3) float unit vectors in,
lists of float32 arrays out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

FILTERS = ("box", "kaiser")
MIP_EDGES = ("wrap", "clamp")
DEFAULT_FILTER = "box"
DEFAULT_MIP_EDGE = "wrap"
#: Kaiser window: half-width in output texels and shape parameter (NVTT's defaults)
KAISER_WIDTH = 3.0
KAISER_ALPHA = 4.0
#: r this close to 1 means no spread (kappa would overflow)
FLAT_R = 1.0 - 1e-7


@dataclass(frozen=True)
class MipLevel:
    """One level of a normal map's chain.

    Attributes
    ----------
    normals : (h, w, 3) float32 unit vectors (a footprint whose normals cancel: +Z)
    length : (h, w) float32, r = |mean of the level-0 unit normals| over each footprint, in [0, 1]
    """

    normals: np.ndarray
    length: np.ndarray


def mip_sizes(height: int, width: int) -> list[tuple[int, int]]:
    """(h, w) of every level from (height, width) down to 1 x 1 (each side halved, rounded down, at least 1)."""
    if height < 1 or width < 1:
        raise InputError(f"mip chain of a {width}x{height} image: sides must be at least 1")
    sizes = [(int(height), int(width))]
    while sizes[-1] != (1, 1):
        h, w = sizes[-1]
        sizes.append((max(1, h // 2), max(1, w // 2)))
    return sizes


def reduction_weights(n: int, m: int, *, filter: str = DEFAULT_FILTER, edge: str = DEFAULT_MIP_EDGE):
    """(m, n) sparse (CSR) float64 weights taking n samples to m (m <= n) along one axis; rows sum to 1.

    Each output texel has only its footprint's taps (box: about n / m + 1; Kaiser: about
    2 x KAISER_WIDTH x n / m), so a 4096 -> 2048 step is thousands of weights, not millions.
    """
    from scipy import sparse

    if filter not in FILTERS:
        raise InputError(f"mip filter {filter!r}: choose from {', '.join(FILTERS)}")
    if edge not in MIP_EDGES:
        raise InputError(f"mip edge {edge!r}: choose from {', '.join(MIP_EDGES)}")
    scale = n / m  # input texels per output texel
    rows = np.arange(m)[:, None]
    if filter == "box":
        lo = rows * scale
        hi = lo + scale
        j = np.floor(lo).astype(np.int64) + np.arange(int(np.ceil(scale)) + 1)[None, :]
        taps = np.clip(np.minimum(hi, j + 1) - np.maximum(lo, j), 0.0, None) / scale
        keep = (j < n) & (taps > 0)
    else:  # Kaiser-windowed sinc at output-texel spacing, sampled at input texel centres
        centre = (rows + 0.5) * scale  # in input texel units
        reach = int(np.ceil(KAISER_WIDTH * scale))
        j = np.floor(centre).astype(np.int64) + np.arange(-reach, reach + 1)[None, :]
        x = ((j + 0.5) - centre) / scale  # in output texel units
        inside = np.abs(x) < KAISER_WIDTH
        window = np.i0(KAISER_ALPHA * np.sqrt(np.clip(1 - (x / KAISER_WIDTH) ** 2, 0, 1))) / np.i0(KAISER_ALPHA)
        taps = np.where(inside, np.sinc(x) * window, 0.0)
        j = np.mod(j, n) if edge == "wrap" else np.clip(j, 0, n - 1)
        keep = inside
    r = np.broadcast_to(rows, j.shape)[keep]
    w = sparse.csr_matrix((taps[keep], (r, j[keep])), shape=(m, n))  # repeated (row, col) pairs add up
    sums = np.asarray(w.sum(axis=1)).reshape(-1)
    return sparse.diags(1.0 / sums) @ w


def downsample(values: np.ndarray, size: tuple[int, int], *, filter: str = DEFAULT_FILTER,
               edge: str = DEFAULT_MIP_EDGE) -> np.ndarray:
    """(H, W) or (H, W, C) float values reduced to ``size`` = (h, w), h <= H and w <= W, float32.

    A box halving (H = 2h, W = 2w: every level of a power-of-two chain) is the mean of each 2 x 2
    block, summed in place in float32; other sizes and the Kaiser filter go through the separable
    sparse weights of :func:`reduction_weights`.
    """
    v = np.asarray(values, np.float32)
    H, W = v.shape[:2]
    h, w = size
    if h > H or w > W:
        raise InputError(f"downsample {W}x{H} to {w}x{h}: the size only shrinks here")
    if filter == "box" and (H, W) == (2 * h, 2 * w) and edge in MIP_EDGES:
        blocks = v.reshape((h, 2, w, 2) + v.shape[2:])
        out = blocks[:, 0, :, 0] + blocks[:, 0, :, 1]
        out += blocks[:, 1, :, 0]
        out += blocks[:, 1, :, 1]
        out *= np.float32(0.25)
        return out
    c = int(np.prod(v.shape[2:], dtype=np.int64)) if v.ndim > 2 else 1
    ry = reduction_weights(H, h, filter=filter, edge=edge).astype(np.float32)
    rx = reduction_weights(W, w, filter=filter, edge=edge).astype(np.float32)
    out = ry @ v.reshape(H, W * c)  # rows: (h, W * c)
    out = (rx @ out.reshape(h, W, c).transpose(1, 0, 2).reshape(W, h * c))  # columns: (w, h * c)
    out = np.ascontiguousarray(out.reshape(w, h, c).transpose(1, 0, 2), np.float32)
    return out.reshape((h, w) + v.shape[2:])


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit vectors, lengths) of (..., 3) float32 ``v``, in float32 with one temporary; a zero
    vector becomes +Z."""
    length = v[..., 0] * v[..., 0]  # per component: faster than einsum over an axis of 3
    length += v[..., 1] * v[..., 1]
    length += v[..., 2] * v[..., 2]
    np.sqrt(length, out=length)
    zero = length < 1e-12
    inv = np.divide(np.float32(1.0), length, out=np.zeros_like(length), where=~zero)
    out = v * inv[..., None]
    if zero.any():
        out[zero] = np.float32([0, 0, 1])
    return out, length


def normal_mip_chain(normals, *, filter: str = DEFAULT_FILTER, edge: str = DEFAULT_MIP_EDGE,
                     unit: bool = False) -> list[MipLevel]:
    """The mip chain of a normal map on its vectors, level 0 (the input, renormalised) to 1 x 1.

    Each level reduces the previous level's *mean* vectors (not the renormalised ones), so a
    level's length is that of the average of the level-0 unit normals over its footprint.
    ``unit=True`` says the input is unit already (e.g. :func:`bumpkit.maps.normal_utils.renormalize`'s
    output): level 0 is taken as it is, saving a pass over the largest level.

    Raises
    ------
    InputError
        Not (H, W, 3); NaN or Inf; an unknown filter or edge.
    """
    n = np.asarray(normals, np.float32)
    if n.ndim != 3 or n.shape[2] != 3 or n.size == 0:
        raise InputError(f"normals of shape {n.shape}: expected (H, W, 3)")
    if not np.isfinite(n).all():
        raise InputError("normals contain NaN or Inf")
    level0 = n if unit else _unit(n)[0]
    chain = [MipLevel(level0, np.ones(n.shape[:2], np.float32))]
    mean = level0
    for size in mip_sizes(*n.shape[:2])[1:]:
        mean = downsample(mean, size, filter=filter, edge=edge)
        u, r = _unit(mean)
        chain.append(MipLevel(u, np.minimum(r, 1.0)))
    return chain


def prefilter_roughness(roughness, length) -> np.ndarray:
    """glTF (perceptual) roughness widened by the normals' spread ``length`` (r), float32.

    ``rho' = sqrt(sqrt(rho^4 + 2 / kappa))``, ``kappa = (3 r - r^3) / (1 - r^2)`` (module
    notes); r = 1 leaves ``rho`` as it is; the result is at most 1.
    """
    rho = np.clip(np.asarray(roughness, np.float64), 0.0, 1.0)
    r = np.clip(np.asarray(length, np.float64), 0.0, 1.0)
    spread = r < FLAT_R
    rs = np.where(spread, r, 0.5)
    kappa = (3.0 * rs - rs ** 3) / (1.0 - rs * rs)
    alpha = rho * rho
    widened = np.sqrt(alpha * alpha + np.where(spread, 2.0 / np.maximum(kappa, 1e-300), 0.0))
    return np.sqrt(np.minimum(widened, 1.0)).astype(np.float32)


def roughness_mip_chain(roughness, chain: list[MipLevel], *, filter: str = DEFAULT_FILTER,
                        edge: str = DEFAULT_MIP_EDGE, widen: bool = True) -> list[np.ndarray]:
    """The roughness of every level of ``chain`` (a :func:`normal_mip_chain`), float32 (h, w).

    ``roughness`` is (H, W) perceptual roughness at the normal map's level-0 size (or a
    scalar: a material's ``roughnessFactor``). Each level's linear roughness is the mean of
    level 0's over the footprint (by ``filter``), then widened by that level's normal
    spread (:func:`prefilter_roughness`; ``widen=False`` skips it).
    """
    h0, w0 = chain[0].length.shape
    rho = np.asarray(roughness, np.float32)
    if rho.ndim == 0:
        rho = np.full((h0, w0), float(rho), np.float32)
    if rho.shape != (h0, w0):
        raise InputError(f"roughness of shape {rho.shape}: expected the normal map's {(h0, w0)}")
    if not np.isfinite(rho).all():
        raise InputError("roughness contains NaN or Inf")
    alpha = np.clip(rho, 0.0, 1.0) ** 2
    out = []
    for k, level in enumerate(chain):
        if k:
            alpha = np.clip(downsample(alpha, level.length.shape, filter=filter, edge=edge), 0.0, 1.0)
        rho_k = np.sqrt(alpha)
        out.append(prefilter_roughness(rho_k, level.length) if widen else rho_k.astype(np.float32))
    return out
