"""Baking a 4x4 world matrix into vertex data (what a node transform does to a mesh).

The rules the renderer's vertex shaders follow (``bumpkit/shaders/lib_transform.glsl``),
here on arrays:

- positions: ``M @ (p, 1)``;
- normals: the inverse transpose of M's 3x3 part, renormalised (a non-uniform scale
  would otherwise tilt them off the surface);
- tangents: M's 3x3 part (they lie in the surface), renormalised; the handedness w
  is multiplied by sign(det M). A mirroring matrix maps the bitangent B to M B, but
  cross(M^-T N, M T) = det(M) M (N x T) for a rotation-reflection, so w must flip
  for ``w cross(N', T')`` to stay M B (MikkTSpace run on the mirrored mesh gives
  that flipped w; tests/test_scene.py checks it);
- triangles: a negative determinant reverses the winding (glTF 2.0, 3.7.4: "the
  determinant of the node's global transform defines the winding order"), so
  counter-clockwise stays front-facing.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import InputError


def _unit(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return np.divide(v, length, out=np.zeros_like(v), where=length > 0)


def normal_matrix(matrix: np.ndarray) -> np.ndarray:
    """(3, 3) float64 inverse transpose of ``matrix[:3, :3]``; InputError if singular.

    A stack of matrices (..., 4, 4) gives the stack of theirs (..., 3, 3).
    """
    m = np.asarray(matrix, np.float64)[..., :3, :3]
    det = np.linalg.det(m)
    bad = ~np.isfinite(det) | (np.abs(det) < 1e-30)
    if bad.any():
        first = float(np.asarray(det)[bad][0]) if np.ndim(det) else float(det)
        raise InputError(f"transform matrix is singular (determinant {first:.3g}): it collapses the mesh")
    return np.swapaxes(np.linalg.inv(m), -1, -2)


def transform_arrays(arrays, matrix):
    """A copy of ``arrays`` (a MeshArrays or Primitive) with ``matrix`` baked in.

    Parameters
    ----------
    arrays : object with ``positions`` (n, 3), ``triangles`` (m, 3) and optional
        ``normals`` (n, 3), ``tangents`` (n, 4) float32 fields (MeshArrays, Primitive)
    matrix : (4, 4) world matrix, column-vector convention

    Returns
    -------
    The same type, float32 arrays in world space (see the module notes for the rules).
    """
    m = np.asarray(matrix, np.float64)
    if m.shape != (4, 4) or not np.isfinite(m).all():
        raise InputError(f"transform matrix: expected a finite (4, 4) matrix, got shape {m.shape}")
    if np.allclose(m, np.eye(4), rtol=0, atol=0):
        return arrays
    linear = m[:3, :3]
    nm = normal_matrix(m)
    flip = np.linalg.det(linear) < 0
    changes = {"positions": (np.asarray(arrays.positions, np.float64) @ linear.T + m[:3, 3]).astype(np.float32)}
    if getattr(arrays, "normals", None) is not None:
        changes["normals"] = _unit(np.asarray(arrays.normals, np.float64) @ nm.T).astype(np.float32)
    if getattr(arrays, "tangents", None) is not None:
        t = np.asarray(arrays.tangents, np.float64)
        xyz = _unit(t[:, :3] @ linear.T)
        w = -t[:, 3:4] if flip else t[:, 3:4]
        changes["tangents"] = np.concatenate([xyz, w], axis=1).astype(np.float32)
    if flip:
        changes["triangles"] = np.ascontiguousarray(np.asarray(arrays.triangles)[:, ::-1])
    return dataclasses.replace(arrays, **changes)


def transformed_bounds(positions: np.ndarray, matrix) -> np.ndarray:
    """(2, 3) float64 world-space min/max of ``positions`` (n, 3) under ``matrix``."""
    m = np.asarray(matrix, np.float64)
    p = np.asarray(positions, np.float64) @ m[:3, :3].T + m[:3, 3]
    return np.stack([p.min(axis=0), p.max(axis=0)])


def box_corners(bounds) -> np.ndarray:
    """(8, 3) corners of a (2, 3) min/max box."""
    lo, hi = np.asarray(bounds, np.float64)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


#: points transformed at once when bounding the placements (about 24 bytes each, a few times over)
_CHUNK_POINTS = 1 << 17


def placement_bounds(points: np.ndarray, models: np.ndarray) -> np.ndarray:
    """(2, 3) float64 world box of ``points`` (n, 3) placed by each of ``models`` (k, 4, 4):
    the union of each placement's exact box (every point transformed, in chunks)."""
    p = np.asarray(points, np.float64)
    models = np.asarray(models, np.float64)
    chunk = max(1, _CHUNK_POINTS // max(len(p), 1))
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for start in range(0, len(models), chunk):
        m = models[start:start + chunk]
        world = p @ m[:, :3, :3].transpose(0, 2, 1) + m[:, None, :3, 3]
        lo = np.minimum(lo, world.min(axis=(0, 1)))
        hi = np.maximum(hi, world.max(axis=(0, 1)))
    return np.stack([lo, hi])
