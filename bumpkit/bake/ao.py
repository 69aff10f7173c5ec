"""Ambient occlusion: the share of a cosine-weighted hemisphere that is open within a distance.

AO at a point p with normal n is the cosine-weighted fraction of directions whose ray
from p travels ``distance`` without hitting anything:
AO = (1 / pi) * integral over the hemisphere of V(p, w) cos(theta) dw, in [0, 1]
(1 = open sky). It is estimated with a fixed stratified set of directions
(Hammersley points mapped to the hemisphere by Malley's method: uniform on the disc,
projected up, which is cosine-weighted), rotated about the normal by an angle drawn
from a hash of each sample's key and the seed: deterministic, independent of how
the work is split, and free of the banding one shared rotation would give.

The per-hit work is C, beside the bake's rays (``bumpkit/csrc/bake.c``, ``occlusion``):
the shading normal's basis (Duff et al. 2017, "Building an orthonormal basis,
revisited"), turned by the hashed angle, the directions placed in it, and the rays
traced from the hit point lifted by ORIGIN_LIFT x the distance along the triangle's
geometric normal (so a ray does not hit the triangle it starts on). This module holds
the directions and the seed's mixing.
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


def mixed_seed(seed: int) -> int:
    """The seed as the rotation hash takes it: seed * 0x9E3779B97F4A7C15 + 1, mod 2^64.

    A sample's rotation is splitmix64(key + mixed_seed) / 2^64 of a turn, key = texel *
    samples + sample (``bumpkit/csrc/bake.c``, ``hash_unit``).
    """
    return (int(seed) * 0x9E3779B97F4A7C15 + 1) % (1 << 64)
