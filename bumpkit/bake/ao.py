"""Ambient occlusion: the share of a cosine-weighted hemisphere that is open within a distance.

AO at a point p with normal n is the cosine-weighted fraction of directions whose ray
from p travels ``distance`` without hitting anything:
AO = (1 / pi) * integral over the hemisphere of V(p, w) cos(theta) dw, in [0, 1]
(1 = open sky). It is estimated with a fixed stratified set of directions
(Hammersley points mapped to the hemisphere by Malley's method: uniform on the disc,
projected up, which is cosine-weighted), rotated about the normal by an angle drawn
from a hash of each sample's key and the seed: deterministic, independent of how
the work is split, and free of the banding one shared rotation would give.
"""

from __future__ import annotations

import numpy as np

from .sampling import hammersley

DEFAULT_AO_RAYS = 32
MAX_AO_RAYS = 1024
#: the AO ray origin is lifted off the surface by this share of the AO distance
ORIGIN_LIFT = 1e-4


def cosine_directions(n: int) -> np.ndarray:
    """(n, 3) float64 local directions (z = up), cosine-weighted and stratified."""
    h = hammersley(int(n))
    r = np.sqrt(h[:, 0])
    phi = 2.0 * np.pi * h[:, 1]
    return np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(0.0, 1.0 - h[:, 0]))], axis=1)


def hash_unit(keys: np.ndarray, seed: int) -> np.ndarray:
    """(k,) float64 in [0, 1): splitmix64 of each integer key mixed with ``seed``."""
    with np.errstate(over="ignore"):
        z = np.asarray(keys, np.uint64) + np.uint64((int(seed) * 0x9E3779B97F4A7C15 + 1) % (1 << 64))
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) / float(1 << 53)


def orthonormal_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing unit normals (k, 3) to a right-handed frame (Duff et al. 2017)."""
    sign = np.where(n[:, 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.stack([1.0 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]], axis=1)
    s = np.stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]], axis=1)
    return t, s


def ambient_occlusion(scene, points: np.ndarray, normals: np.ndarray, lift_normals: np.ndarray,
                      keys: np.ndarray, *, rays: int = DEFAULT_AO_RAYS, distance: float,
                      seed: int = 0) -> np.ndarray:
    """AO at surface points, (k,) float32 in [0, 1].

    Parameters
    ----------
    scene : bumpkit.bake.rays.RayScene, the occluders
    points : (k, 3) float, points on the surface
    normals : (k, 3) float, unit shading normals (the hemisphere's axis)
    lift_normals : (k, 3) float, unit geometric normals the ray origins are lifted along
        (so a ray does not hit the triangle it starts on)
    keys : (k,) int, one integer per point (e.g. texel * samples + sample) choosing its rotation
    rays : directions per point
    distance : how far a ray looks for an occluder (> 0)
    seed : varies the rotations
    """
    k = len(points)
    if k == 0:
        return np.zeros(0, np.float32)
    local = cosine_directions(rays)
    angle = 2.0 * np.pi * hash_unit(keys, seed)
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    n = np.asarray(normals, np.float64)
    t, b = orthonormal_basis(n)
    # rotate the basis about n by the sample's angle, then place the fixed directions
    t, b = c * t + s * b, -s * t + c * b
    dirs = (local[None, :, 0:1] * t[:, None, :] + local[None, :, 1:2] * b[:, None, :]
            + local[None, :, 2:3] * n[:, None, :])
    origins = np.asarray(points, np.float64) + ORIGIN_LIFT * distance * np.asarray(lift_normals, np.float64)
    origins = np.broadcast_to(origins[:, None, :], dirs.shape).reshape(-1, 3)
    blocked = scene.occluded(origins.astype(np.float32), dirs.reshape(-1, 3).astype(np.float32),
                             np.float32(distance)).reshape(k, rays)
    return (1.0 - blocked.mean(axis=1)).astype(np.float32)
