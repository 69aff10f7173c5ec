"""Tangent-space encoding: the exact inverse of the MikkTSpace per-pixel reconstruction.

A renderer following MikkTSpace (glTF viewers, Blender, Unity, Unreal) rebuilds the
shading normal at a pixel from the interpolated, *unnormalised* vertex tangent T
(xyz) and normal N and the vertex sign w:

    B = w * cross(N, T),    n = normalize(x T + y B + z N)

(mikktspace.h, "pixel shader" notes; glTF 2.0 3.7.2.1 for B). So the baker solves
[T B N] (x, y, z) = n_high for (x, y, z) with the same T, B, N -- not an
orthonormalised frame -- and normalises; decoding then returns n_high exactly
(up to quantisation). Cramer's rule gives the inverse without a 3x3 solve per sample:
(x, y, z) is parallel to (n . (B x N), n . (N x T), n . (T x B)) / det[T B N].
"""

from __future__ import annotations

import numpy as np

from ..conventions import GREEN_SIGN

#: |det [T B N]| below this (relative to |T| |B| |N|) is no frame: the sample encodes flat
MIN_FRAME_DET = 1e-6


def _unit(v: np.ndarray) -> np.ndarray:
    length = np.sqrt(np.einsum("...i,...i->...", v, v))
    return v / np.maximum(length, 1e-30)[..., None]


def frame_bitangent(normal: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """B = w * cross(N, T) for (k, 3) normals and (k, 4) tangents (xyz, w)."""
    sign = np.where(tangent[:, 3] < 0.0, -1.0, 1.0).astype(normal.dtype)
    return sign[:, None] * np.cross(normal, tangent[:, :3])


def encode_tangent_space(n_high: np.ndarray, normal: np.ndarray, tangent: np.ndarray, *,
                         convention: str = "opengl") -> np.ndarray:
    """Tangent-space unit vectors whose MikkTSpace decode is ``n_high``.

    Parameters
    ----------
    n_high : (k, 3) float, the target normals (object space)
    normal : (k, 3) float, the interpolated low-poly vertex normal N, not normalised
    tangent : (k, 4) float, the interpolated vertex tangent (T xyz, not normalised; w by sign)
    convention : "opengl" (+Y = the bitangent) or "directx" (green flipped), see
        :mod:`bumpkit.conventions`

    Returns
    -------
    (k, 3) float32 unit vectors (x, y, z), y already in ``convention``. Samples whose
    frame is degenerate (det [T B N] ~ 0) encode (0, 0, 1).
    """
    # float32 throughout: its rounding (~1e-7) is far below the 16-bit encoding's step
    n = np.asarray(n_high, np.float32)
    nn = np.asarray(normal, np.float32)
    tt = np.asarray(tangent, np.float32)
    t = tt[:, :3]
    b = frame_bitangent(nn, tt)
    bxn = np.cross(b, nn)
    det = np.einsum("ij,ij->i", t, bxn)
    scale = (np.linalg.norm(t, axis=1) * np.linalg.norm(b, axis=1) * np.linalg.norm(nn, axis=1))
    ok = np.abs(det) > MIN_FRAME_DET * scale
    sign = np.where(det < 0.0, np.float32(-1.0), np.float32(1.0))
    xyz = np.stack([np.einsum("ij,ij->i", n, bxn),
                    np.einsum("ij,ij->i", n, np.cross(nn, t)),
                    np.einsum("ij,ij->i", n, np.cross(t, b))], axis=1) * sign[:, None]
    xyz[~ok] = (0.0, 0.0, 1.0)
    xyz = _unit(xyz)
    xyz[:, 1] *= GREEN_SIGN[convention]
    return xyz.astype(np.float32)


def decode_tangent_space(xyz: np.ndarray, normal: np.ndarray, tangent: np.ndarray, *,
                         convention: str = "opengl") -> np.ndarray:
    """The MikkTSpace per-pixel reconstruction: normalize(x T + y B + z N), (k, 3) float64.

    The reference :func:`encode_tangent_space` inverts; tests and verification use it.
    """
    v = np.asarray(xyz, np.float64).copy()
    v[:, 1] *= GREEN_SIGN[convention]
    nn = np.asarray(normal, np.float64)
    tt = np.asarray(tangent, np.float64)
    b = frame_bitangent(nn, tt)
    return _unit(v[:, :1] * tt[:, :3] + v[:, 1:2] * b + v[:, 2:3] * nn)
