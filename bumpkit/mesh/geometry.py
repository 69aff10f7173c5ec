"""Per-triangle and per-vertex geometry on plain arrays: normals, corner angles, validity.

Degenerate input gives a mask or a fallback value, never an exception or NaN:
a zero-area triangle contributes nothing to its vertices' normals, and a vertex
no valid triangle touches gets :data:`FALLBACK_NORMAL`.
"""

from __future__ import annotations

import numpy as np

#: Normal given to vertices that no non-degenerate triangle touches.
FALLBACK_NORMAL = np.array([0.0, 0.0, 1.0], dtype=np.float32)


def _edges_and_cross(positions, triangles):
    """Edge vectors e0 = p1 - p0, e1 = p2 - p1, e2 = p0 - p2 and the cross product e0 x (p2 - p0)."""
    p = np.asarray(positions, dtype=np.float64)
    t = np.asarray(triangles)
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    e0, e1, e2 = b - a, c - b, a - c
    f = -e2
    cross = np.empty_like(e0)  # written out: np.cross is several times slower on (m, 3)
    cross[:, 0] = e0[:, 1] * f[:, 2] - e0[:, 2] * f[:, 1]
    cross[:, 1] = e0[:, 2] * f[:, 0] - e0[:, 0] * f[:, 2]
    cross[:, 2] = e0[:, 0] * f[:, 1] - e0[:, 1] * f[:, 0]
    return e0, e1, e2, cross


def _unit_rows(v):
    length = np.sqrt(np.einsum("ij,ij->i", v, v))
    valid = length > 0.0
    out = np.zeros_like(v)
    np.divide(v, length[:, None], out=out, where=valid[:, None])
    return out, valid, length


def face_normals(positions: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals and a validity mask.

    Parameters
    ----------
    positions : (n, 3) float
    triangles : (m, 3) int

    Returns
    -------
    normals : (m, 3) float64, zero where the triangle is degenerate
    valid : (m,) bool, False for zero-area triangles
    """
    normals, valid, _ = _unit_rows(_edges_and_cross(positions, triangles)[3])
    return normals, valid


def _angles(e0, e1, e2, twice_area):
    # atan2(|a x b|, a . b): accurate for the near-0 and near-pi angles of slivers,
    # where acos of a normalised dot product loses all precision; |a x b| is twice
    # the triangle's area at every corner
    dots = np.stack([-np.einsum("ij,ij->i", e0, e2), -np.einsum("ij,ij->i", e1, e0),
                     -np.einsum("ij,ij->i", e2, e1)], axis=1)
    return np.arctan2(twice_area[:, None], dots)


def corner_angles(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Interior angle at each corner, (m, 3) float64 radians (0 for a zero-length edge)."""
    e0, e1, e2, cross = _edges_and_cross(positions, triangles)
    return _angles(e0, e1, e2, np.sqrt(np.einsum("ij,ij->i", cross, cross)))


def position_groups(positions: np.ndarray) -> tuple[np.ndarray, int]:
    """Group vertices with bitwise-equal positions: (n,) group id per vertex, group count.

    UV seams and hard edges in a file duplicate vertices at one position; grouping
    lets smooth normals ignore such splits.
    """
    p = np.ascontiguousarray(positions, dtype=np.float32)
    # +0.0 and -0.0 are the same position
    bits = (p + np.float32(0.0)).view(np.uint32).astype(np.uint64)
    key_hi = (bits[:, 0] << np.uint64(32)) | bits[:, 1]
    order = np.lexsort((bits[:, 2], key_hi))
    hs, zs = key_hi[order], bits[order, 2]
    new = np.empty(len(order), dtype=bool)
    new[:1] = True
    new[1:] = (hs[1:] != hs[:-1]) | (zs[1:] != zs[:-1])
    group_sorted = np.cumsum(new) - 1
    groups = np.empty(len(order), dtype=np.int64)
    groups[order] = group_sorted
    return groups, int(group_sorted[-1] + 1) if len(order) else 0


def vertex_normals(positions: np.ndarray, triangles: np.ndarray, *, weld: bool = True) -> np.ndarray:
    """Angle-weighted smooth vertex normals.

    Each triangle adds its unit normal times its interior angle at the corner
    (Thürmer and Wüthrich 1998, "Computing vertex normals from polygonal facets"),
    which, unlike area weighting, does not depend on how a surface is triangulated.

    Parameters
    ----------
    positions : (n, 3) float
    triangles : (m, 3) int
    weld : accumulate over vertices with bitwise-equal positions, so vertices split
        only for UVs get one normal (no lighting seam along UV seams).

    Returns
    -------
    (n, 3) float32 unit normals; :data:`FALLBACK_NORMAL` where no non-degenerate
    triangle touches the vertex.
    """
    positions = np.asarray(positions)
    triangles = np.asarray(triangles, dtype=np.int64)
    n = len(positions)
    e0, e1, e2, cross = _edges_and_cross(positions, triangles)
    fn, valid, twice_area = _unit_rows(cross)
    angles = _angles(e0, e1, e2, twice_area)
    if weld:
        group, n_groups = position_groups(positions)
    else:
        group, n_groups = np.arange(n), n
    corner_group = group[triangles].ravel()
    weights = (angles * valid[:, None]).ravel()
    acc = np.empty((n_groups, 3), dtype=np.float64)
    for c in range(3):
        acc[:, c] = np.bincount(corner_group, weights=weights * np.repeat(fn[:, c], 3), minlength=n_groups)
    acc = acc[group]
    length = np.linalg.norm(acc, axis=1)
    ok = length > 1e-30
    out = np.empty((n, 3), dtype=np.float32)
    out[ok] = acc[ok] / length[ok, None]
    out[~ok] = FALLBACK_NORMAL
    return out


def repair_normals(normals: np.ndarray, positions: np.ndarray,
                   triangles: np.ndarray) -> tuple[np.ndarray, int]:
    """Normalise file normals; replace zero, NaN or Inf ones with computed smooth normals.

    Returns
    -------
    normals : (n, 3) float32 unit
    n_repaired : number of vertices whose normal was replaced
    """
    v = np.asarray(normals, dtype=np.float64)
    length = np.sqrt(np.einsum("ij,ij->i", v, v))
    bad = ~np.isfinite(length) | (length < 1e-12)
    n_bad = int(np.count_nonzero(bad))
    if not n_bad:  # the usual case: one pass, no masked copies
        return (v / length[:, None]).astype(np.float32), 0
    out = np.empty(v.shape, dtype=np.float32)
    out[~bad] = v[~bad] / length[~bad, None]
    out[bad] = vertex_normals(positions, triangles)[bad]
    return out, n_bad


def degenerate_triangles(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(m,) bool: triangles with zero area (repeated or collinear positions)."""
    return ~face_normals(positions, triangles)[1]


def uv_degenerate_triangles(uvs: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(m,) bool: triangles with zero signed UV area (no tangent direction defined)."""
    uv = np.asarray(uvs, dtype=np.float64)
    t = np.asarray(triangles)
    d1 = uv[t[:, 1]] - uv[t[:, 0]]
    d2 = uv[t[:, 2]] - uv[t[:, 0]]
    return (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) == 0.0
