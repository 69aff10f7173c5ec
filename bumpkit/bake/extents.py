"""The extents a bake takes its default distances from: the box of a mesh's bulk, not of every vertex.

The default ray distances, AO distance, curvature scale and position box are shares of the
meshes' boxes. A raw bounding box lets one stray vertex (an unreferenced ``v`` line at 1e5) or
one degenerate triangle far off (at x = 1e7) set them for the whole bake: rays 2e7 long whose
float32 hit distances are off by units (a height range of -2 .. 2 for a true 0.01), or AO
origins lifted past the ceiling they should see. :func:`robust_box` is the box of the vertices
that belong to the bulk instead:

1. the bulk: per axis, the area-weighted :data:`BULK_SHARE` and 1 - :data:`BULK_SHARE`
   quantiles of the triangles' lower and upper corners (a zero-area triangle weighs nothing;
   a mesh of one triangle is its own bulk);
2. the region: that box grown by :data:`REGION_GROWTH` times its diagonal on every side;
3. the box of the vertices of triangles (unreferenced vertices are no geometry) inside the region.

On a mesh without stray geometry every vertex lies in the region, so the box is the raw
bounding box, bit for bit (float32, as the positions), and the bake's defaults do not change.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: the share of the area (per axis and side) the bulk may leave out
BULK_SHARE = 1e-3
#: how far past the bulk's box (in its diagonals) geometry still counts as the mesh's own
REGION_GROWTH = 1.0
#: the bulk is found from at most this many triangles (an even stride through the rest)
MAX_BULK_TRIANGLES = 1 << 16
#: warn when the two meshes' extents differ by more than this factor
EXTENT_RATIO_WARNING = 100.0
#: LOW whose bulk lies further from the origin than this many of its diagonals is baked in a
#: frame centred on it (Embree intersects in float32 world coordinates: at 1e5 for a part of
#: size 2, heights were off by 3e-3)
FAR_ORIGIN = 16.0
#: the longest distance a bake traces (float32 rays, with room for origin + distance)
MAX_DISTANCE = float(np.finfo(np.float32).max) / 4


@dataclass(frozen=True)
class Extent:
    """box : (2, 3) float32 min/max of the bulk's vertices; raw : (2, 3) float32 of every vertex;
    left_out : vertices outside the bulk's region (referenced or not)."""

    box: np.ndarray
    raw: np.ndarray
    left_out: int

    @property
    def diagonal(self) -> float:
        """The box's diagonal: in float32 as the positions (the defaults stay what they were),
        in float64 where float32 overflows (a box spanning -3e38 .. 3e38)."""
        with np.errstate(over="ignore", invalid="ignore"):
            d = float(np.linalg.norm(self.box[1] - self.box[0]))
        return d if np.isfinite(d) else float(np.linalg.norm(np.asarray(self.box[1], np.float64) - self.box[0]))


def check_distances(**distances: float) -> None:
    """Refuse a distance the C kernels cannot trace (they take float32): a default made from
    extents past float32's range, named with its value."""
    for name, value in distances.items():
        if value is not None and not (np.isfinite(value) and 0 < value <= MAX_DISTANCE):
            raise InputError(f"bake {name} {value:.4g}: the meshes' extents give a distance past what float32 "
                             f"rays can trace ({MAX_DISTANCE:.3g}); give the distance, or check the meshes' "
                             "coordinates")


def _bulk_region(p: np.ndarray, triangles: np.ndarray) -> np.ndarray | None:
    """(2, 3) float64: the area-weighted bulk's box grown by REGION_GROWTH diagonals, or None
    when the triangles have no area at all."""
    step = -(-len(triangles) // MAX_BULK_TRIANGLES) if len(triangles) else 1
    corners = np.asarray(p[triangles[::step]], np.float64)  # (m, 3, 3)
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    total = float(area.sum())
    if not (np.isfinite(total) and total > 0):
        return None
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    box = np.empty((2, 3))
    for axis in range(3):
        order = np.argsort(lo[:, axis], kind="stable")
        cum = np.cumsum(area[order])
        box[0, axis] = lo[order[min(np.searchsorted(cum, BULK_SHARE * total), len(cum) - 1)], axis]
        order = np.argsort(hi[:, axis], kind="stable")
        cum = np.cumsum(area[order])
        box[1, axis] = hi[order[min(np.searchsorted(cum, (1 - BULK_SHARE) * total), len(cum) - 1)], axis]
    grow = REGION_GROWTH * float(np.linalg.norm(box[1] - box[0]))
    return np.stack([box[0] - grow, box[1] + grow])


def robust_box(positions: np.ndarray, triangles: np.ndarray) -> Extent:
    """The extent of a mesh's bulk (module notes).

    Parameters
    ----------
    positions : (n, 3) float32, finite
    triangles : (m, 3) int, indices into positions

    Returns
    -------
    Extent; its box is the raw box (every vertex) when no vertex lies outside the bulk's region
    """
    p = np.asarray(positions)
    raw = np.stack([p.min(axis=0), p.max(axis=0)])
    triangles = np.asarray(triangles).reshape(-1, 3)
    region = _bulk_region(p, triangles) if len(triangles) else None
    if region is None:
        return Extent(raw, raw, 0)
    keep = np.zeros(len(p), bool)
    keep[triangles.reshape(-1)] = True
    if not ((raw[0] >= region[0]).all() and (raw[1] <= region[1]).all()):  # else every vertex is inside
        keep &= ((p >= region[0]) & (p <= region[1])).all(axis=1)
    if keep.all():
        return Extent(raw, raw, 0)
    kept = p[keep]
    return Extent(np.stack([kept.min(axis=0), kept.max(axis=0)]), raw, int(len(p) - keep.sum()))


def local_origin(e: Extent) -> np.ndarray | None:
    """(3,) float64: the centre of a LOW's bulk when it lies far from the origin for its size
    (:data:`FAR_ORIGIN`), the origin of the frame the bake traces in; None: trace in world space."""
    centre = (np.asarray(e.box[0], np.float64) + e.box[1]) / 2
    return centre if float(np.abs(centre).max()) > FAR_ORIGIN * max(e.diagonal, 1e-30) else None


def extent_warnings(low: Extent, high: Extent) -> list[str]:
    """What the bake tells about stray geometry and meshes of different scales."""
    out = []
    for name, e in (("LOW", low), ("HIGH", high)):
        if e.left_out:
            raw = float(np.linalg.norm(np.asarray(e.raw[1], np.float64) - e.raw[0]))
            out.append(f"{name}: {e.left_out} vertices lie far from the rest of the mesh or in no triangle (its "
                       f"box's diagonal {raw:.4g}, {e.diagonal:.4g} without them); the default distances come "
                       "from the rest")
    a, b = low.diagonal, high.diagonal
    if min(a, b) > 0 and max(a, b) > EXTENT_RATIO_WARNING * min(a, b):
        out.append(f"LOW's extent ({a:.4g}) and HIGH's ({b:.4g}) differ by a factor of {max(a, b) / min(a, b):.3g}: "
                   "are they in the same units and place?")
    return out
