"""Where a bake's rays go: averaged projection directions and the automatic cage.

A low-poly with hard edges has split normals: two or three vertices at one position
with different normals. Rays cast along those normals leave the high-poly's rounded
edge between two faces unseen from both and reach past the ray distances near the
edge, where the faces' rays point away from it; a cage pushed out along them tears
open at every hard edge. The standard fix (xNormal's "averaged normals", Substance's
"average normals", Marmoset's default cage; REFERENCE.md 11) is to *cast* along
normals averaged over coincident positions and to *shade* (encode the tangent-space
normal) with the low-poly's own split normals: the rays of the two faces then meet
along the edge, as a smooth low's do, and the map still decodes with the mesh's frame.

- :func:`averaged_directions`: per vertex, the normalised sum of the distinct normals
  found at its (bitwise equal) position. A vertex whose position holds one distinct
  normal keeps it bit for bit, so a smooth low-poly casts exactly the rays it did.
- :func:`cage_positions`: the low-poly's vertices pushed out by a distance along those
  directions: a cage of the low's own topology that never tears.

Pure arrays: (n, 3) float32 positions and unit normals.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

#: an automatic cage offset larger than this multiple of LOW's bounding-box diagonal is refused
MAX_CAGE_SHARE = 1.0
PROJECTIONS = ("averaged", "mesh-normals")


def averaged_directions(positions: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(n, 3) float32 unit projection directions: each vertex's normal averaged over the distinct
    normals at its position.

    Parameters
    ----------
    positions : (n, 3) float, vertices compared bitwise
    normals : (n, 3) float, unit

    Notes
    -----
    Each distinct normal at a position counts once, however many vertices (UV seams) carry it:
    a hard cube's corner, shared by three faces split into any number of vertices each, casts
    along (1, 1, 1) / sqrt(3). Where the distinct normals cancel (the two sides of a sheet), the
    vertex keeps its own normal.
    """
    p = np.ascontiguousarray(positions, np.float32)
    n = np.ascontiguousarray(normals, np.float32)
    out = n.copy()
    if p.shape[0] == 0:
        return out
    _, where = np.unique(p.view(np.dtype((np.void, 12))).reshape(-1), return_inverse=True)
    where = where.reshape(-1)
    keys = np.concatenate([where[:, None].astype(np.int64).view(np.uint8).reshape(-1, 8),
                           n.view(np.uint8).reshape(-1, 12)], axis=1)
    first = np.unique(keys.view(np.dtype((np.void, 20))).reshape(-1), return_index=True)[1]
    distinct = np.bincount(where[first], minlength=int(where.max()) + 1)
    mixed = np.flatnonzero(distinct[where] > 1)  # vertices at a position with several normals
    if mixed.size == 0:
        return out
    sums = np.zeros((distinct.size, 3), np.float64)
    np.add.at(sums, where[first], n[first].astype(np.float64))
    s = sums[where[mixed]]
    length = np.linalg.norm(s, axis=1)
    ok = length > 1e-6
    out[mixed[ok]] = (s[ok] / length[ok, None]).astype(np.float32)
    return out


def cage_positions(positions: np.ndarray, directions: np.ndarray, offset: float, *,
                   where: str = "LOW") -> np.ndarray:
    """(n, 3) float32: ``positions`` pushed out by ``offset`` along the unit ``directions``.

    Raises
    ------
    InputError
        ``offset`` not finite or <= 0, or more than MAX_CAGE_SHARE of the points' bounding-box
        diagonal (a cage that far out sees other parts of the mesh, not the surface under it).
    """
    p = np.asarray(positions, np.float64)
    diagonal = float(np.linalg.norm(p.max(0) - p.min(0))) if p.size else 0.0
    if not (np.isfinite(offset) and offset > 0):
        raise InputError(f"{where}: cage offset {offset!r}: must be a finite distance > 0")
    if diagonal > 0 and offset > MAX_CAGE_SHARE * diagonal:
        raise InputError(f"{where}: cage offset {offset:.4g} is more than {MAX_CAGE_SHARE:g} x its "
                         f"bounding-box diagonal ({diagonal:.4g}): a cage that far out does not follow the mesh")
    return (p + offset * np.asarray(directions, np.float64)).astype(np.float32)
