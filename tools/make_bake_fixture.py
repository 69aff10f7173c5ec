"""Make ``fixtures/meshes/spot_high.obj``: the high-poly Spot the demo bakes onto Spot.

Spot (``fixtures/meshes/spot_triangulated.obj``) with its vertices welded by position (the
file splits them at UV seams), every triangle split into four at its edge midpoints
(shared midpoints, so the surface stays closed), and each vertex moved along the smooth
vertex normal by ``AMPLITUDE * sin(k x) sin(k y) sin(k z)``: a bumpy hide whose detail the
low-poly Spot does not have. Positions and triangles only; the bake computes the normals.
Deterministic: running it again writes the same bytes.

Usage::

    python tools/make_bake_fixture.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bumpkit.io.meshio import load_mesh
from bumpkit.io.obj import write_obj
from bumpkit.mesh.geometry import vertex_normals
from bumpkit.mesh.model import Primitive

ROOT = Path(__file__).resolve().parent.parent
SOURCE = ROOT / "fixtures" / "meshes" / "spot_triangulated.obj"
TARGET = ROOT / "fixtures" / "meshes" / "spot_high.obj"
AMPLITUDE = 0.006
FREQUENCY = 25.0


def make() -> Primitive:
    low = load_mesh(SOURCE).primitives[0]
    positions, welded = np.unique(low.positions.astype(np.float64), axis=0, return_inverse=True)
    tri = welded.reshape(-1)[low.triangles]
    edges = np.sort(np.stack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]], axis=1).reshape(-1, 2), axis=1)
    unique_edges, edge_index = np.unique(edges, axis=0, return_inverse=True)
    mid = len(positions) + edge_index.reshape(-1, 3)  # midpoints of edges ab, bc, ca
    points = np.concatenate([positions, 0.5 * (positions[unique_edges[:, 0]] + positions[unique_edges[:, 1]])])
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, bc, ca = mid[:, 0], mid[:, 1], mid[:, 2]
    fine = np.concatenate([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1), np.stack([ca, bc, c], 1),
                           np.stack([ab, bc, ca], 1)])
    normals = vertex_normals(points, fine).astype(np.float64)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    k = FREQUENCY
    lift = AMPLITUDE * np.sin(k * points[:, 0]) * np.sin(k * points[:, 1]) * np.sin(k * points[:, 2])
    moved = points + lift[:, None] * normals
    return Primitive(positions=moved.astype(np.float32), triangles=fine.astype(np.int32), name="spot_high")


def main() -> int:
    high = make()
    write_obj(TARGET, [high], force=True)
    print(f"wrote {TARGET.relative_to(ROOT)}: {high.n_vertices} vertices, {high.n_triangles} triangles, "
          f"{TARGET.stat().st_size / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
