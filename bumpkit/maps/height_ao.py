"""Ambient occlusion of a height field: horizon-based (fast, C), and a ray-marched reference.

Pure array functions: height ``(H, W)`` in (as :func:`bumpkit.maps.normalmap.height_to_normal`
takes it: integer maps span [0, 1], ``height_range`` world units), AO ``(H, W)`` float32
in [0, 1] out, 1 where nothing occludes.

What is computed
    The cosine-weighted share of the sky (the hemisphere about +Z, the texture's
    up: the flat map's normal) that a texel sees, looking no further than ``radius``
    world units across the texture. In a direction phi of the texture plane, a height
    field hides every elevation below its *horizon*, the largest
    ``atan((h(p + r u) - h(p)) / r)`` for 0 < r <= radius (heights and distances in world
    units: ``strength * height_range`` per height unit, ``texel_size`` per texel). With
    the zenith angle a, the cosine-weighted visible part of that half-plane is
    ``integral_0^(pi/2 - horizon) cos a sin a da / (1/2) = cos^2(horizon) = 1 / (1 + t^2)``,
    ``t = tan(horizon)`` floored at 0. AO is the mean over ``directions`` evenly spaced
    azimuths. A flat map gives exactly 1.

Horizon-based (``method="horizon"``, C: ``bumpkit/csrc/height_ao.c``)
    Each direction is sampled at ``steps`` distances spaced geometrically from 1 texel
    to the radius (fine near the texel, where the horizon changes fastest), rounded to
    whole-texel offsets; each tangent uses the exact length of its rounded offset.
Ray-marched reference (``method="raymarch"``, numpy: slow, for tests)
    Independent of the horizon formula: for each of ``directions`` azimuths it casts
    ``elevations`` rays, stratified to be cosine-weighted about +Z (sin^2 of the zenith
    angle uniform), marches each in half-texel steps to ``radius`` with bilinear height
    samples, and counts the share of rays that no sample rises above.

Edges: ``wrap`` (tiling), ``clamp`` or ``reflect``, as for normal maps.
"""

from __future__ import annotations

import numpy as np

from .. import _native
from ..errors import InputError
from .normalmap import (
    _NDIMAGE_MODE,
    DEFAULT_EDGE,
    DEFAULT_HEIGHT_RANGE,
    DEFAULT_STRENGTH,
    EDGES,
    _as_height,
    neighbour_index,
    slope_scale,
)

METHODS = ("horizon", "raymarch")
DEFAULT_METHOD = "horizon"
DEFAULT_DIRECTIONS = 16
#: samples per direction of the horizon search
DEFAULT_STEPS = 12
#: search radius in texels when none is given in world units
DEFAULT_RADIUS_TEXELS = 32.0
#: largest search radius, in texels
MAX_RADIUS_TEXELS = 512
MAX_DIRECTIONS = 256
MAX_STEPS = 256
#: rays per direction of the ray-marched reference
DEFAULT_ELEVATIONS = 16


def radius_texels(radius: float | None, texel_size: float) -> float:
    """The search radius in texels: ``radius`` world units, or :data:`DEFAULT_RADIUS_TEXELS`."""
    if radius is None:
        return DEFAULT_RADIUS_TEXELS
    r = float(radius) / texel_size
    if not (np.isfinite(r) and 1.0 <= r <= MAX_RADIUS_TEXELS):
        raise InputError(f"radius={radius}: must span 1 to {MAX_RADIUS_TEXELS} texels "
                         f"(texel size {texel_size:g}), it spans {r:g}")
    return r


def horizon_offsets(directions: int, steps: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample offsets ``(D, S, 2)`` int64 (dx along columns, dy along rows) and their
    lengths ``(D, S)`` float64: distances 1 .. radius texels spaced geometrically."""
    phi = 2 * np.pi * (np.arange(directions) + 0.5) / directions
    dist = radius ** (np.arange(steps) / max(steps - 1, 1)) if steps > 1 else np.array([radius])
    off = np.rint(np.stack([np.cos(phi)[:, None] * dist, np.sin(phi)[:, None] * dist], axis=-1)).astype(np.int64)
    zero = (off == 0).all(axis=-1)  # a short step rounded onto the texel itself: one texel along the axis
    if zero.any():
        major = np.where(np.abs(np.cos(phi)) >= np.abs(np.sin(phi)), 0, 1)
        for d, s in zip(*np.nonzero(zero)):
            v = (np.cos(phi[d]), np.sin(phi[d]))[major[d]]
            off[d, s, major[d]] = 1 if v >= 0 else -1
    return off, np.hypot(off[..., 0], off[..., 1])


def _options(height, *, radius, directions, steps, height_range, texel_size, texture_size, strength, edge):
    if edge not in EDGES:
        raise InputError(f"edge={edge!r}: expected one of {', '.join(EDGES)}")
    for name, value, hi in (("directions", directions, MAX_DIRECTIONS), ("steps", steps, MAX_STEPS)):
        if not (isinstance(value, (int, np.integer)) and 1 <= value <= hi):
            raise InputError(f"{name}={value!r}: must be an integer in [1, {hi}]")
    h, unit = _as_height(height)
    W = h.shape[1]
    scale = slope_scale(W, height_range=height_range, texel_size=texel_size, texture_size=texture_size,
                        strength=strength) / unit  # world height per texel of distance, per stored unit
    texel = 1.0 / slope_scale(W, texel_size=texel_size, texture_size=texture_size)  # world units per texel
    return h.astype(np.float32), scale, radius_texels(radius, texel)


def height_ao(height, *, radius: float | None = None, directions: int = DEFAULT_DIRECTIONS,
              steps: int = DEFAULT_STEPS, height_range: float = DEFAULT_HEIGHT_RANGE,
              texel_size: float | None = None, texture_size: float | None = None,
              strength: float = DEFAULT_STRENGTH, edge: str = DEFAULT_EDGE, method: str = DEFAULT_METHOD,
              elevations: int = DEFAULT_ELEVATIONS) -> np.ndarray:
    """Ambient occlusion of a height field (module notes).

    Parameters
    ----------
    height : ``(H, W)`` uint8/uint16 (spanning [0, 1]) or float (fractions of ``height_range``).
    radius : how far occluders are searched, in world units (default
        :data:`DEFAULT_RADIUS_TEXELS` texels).
    directions : azimuths averaged.
    steps : horizon samples per direction (``method="horizon"``).
    height_range, texel_size, texture_size, strength : physical units, as for
        :func:`bumpkit.maps.normalmap.slope_scale`.
    edge : wrap, clamp or reflect.
    method : ``"horizon"`` or ``"raymarch"`` (the reference).
    elevations : rays per direction (``method="raymarch"``).

    Returns
    -------
    ``(H, W)`` float32 in [0, 1].

    Examples
    --------
    >>> import numpy as np
    >>> float(height_ao(np.zeros((8, 8), np.float32), radius=4).min())
    1.0
    """
    if method not in METHODS:
        raise InputError(f"method={method!r}: expected one of {', '.join(METHODS)}")
    h, scale, r = _options(height, radius=radius, directions=directions, steps=steps, height_range=height_range,
                           texel_size=texel_size, texture_size=texture_size, strength=strength, edge=edge)
    if method == "raymarch":
        return _raymarch(h, scale, r, directions, elevations, edge)
    H, W = h.shape
    off, dist = horizon_offsets(directions, steps, r)
    R = int(np.abs(off).max())
    rows = neighbour_index(H, edge, R)
    ci = neighbour_index(W, edge, R)
    p = np.arange(-R, W + R)
    x = np.clip(p, 0, W - 1)
    cols = ci[p - x + R, x]  # source column of each padded position -R .. W + R - 1
    out = np.empty((H, W), np.float32)
    _native.height_ao(np.ascontiguousarray(h), rows=rows, cols=np.ascontiguousarray(cols), offsets=off,
                      factor=(scale / dist).astype(np.float32), out=out)
    return out


def _raymarch(h: np.ndarray, scale: float, radius: float, directions: int, elevations: int, edge: str):
    from scipy import ndimage

    H, W = h.shape
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    h64 = h.astype(np.float64) * scale  # world height per texel of distance
    r = np.arange(1, int(np.ceil(2 * radius)) + 1) * 0.5
    r = r[r <= radius]
    u = (np.arange(elevations) + 0.5) / elevations  # sin^2(zenith): uniform for cosine weighting
    tan_elev = np.sqrt(1 - u) / np.sqrt(u)
    mode = "grid-wrap" if edge == "wrap" else _NDIMAGE_MODE[edge]
    visible = np.zeros((H, W))
    for k in range(directions):
        phi = 2 * np.pi * (k + 0.5) / directions
        blocked = np.zeros((elevations, H, W), bool)
        for dist in r:
            sample = ndimage.map_coordinates(h64, [yy + dist * np.sin(phi), xx + dist * np.cos(phi)], order=1,
                                             mode=mode)
            rise = sample - h64
            blocked |= rise[None] > dist * tan_elev[:, None, None]
        visible += (~blocked).mean(axis=0)
    return (visible / directions).astype(np.float32)
