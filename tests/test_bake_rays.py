"""The bake's two C kernels against brute force: the UV rasteriser (which triangle, which
weights, per sub-texel sample) and Embree's nearest hits and occlusion (Moller-Trumbore
over every triangle, in float64)."""

import numpy as np
import pytest

from bumpkit.bake.rays import RayScene
from bumpkit.bake.texels import EDGE_EPS, INTERIOR_EPS, rasterize_pass, sample_offsets
from bumpkit.mesh.meshgen import uv_sphere


def brute_raster(uv, tri, size, offset):
    """Every texel's sample against every triangle: the lowest-numbered one containing it."""
    h, w = size
    col, row = np.meshgrid(np.arange(w), np.arange(h))
    x = (col + offset[0]).ravel()
    y = (row + offset[1]).ravel()
    px, py = uv[:, 0] * w, (1.0 - uv[:, 1]) * h
    triangle = np.full(h * w, -1)
    bary = np.zeros((h * w, 3))
    inside_count = np.zeros(h * w, int)
    for k, (a, b, c) in enumerate(tri):
        ax, ay, bx, by, cx, cy = px[a], py[a], px[b], py[b], px[c], py[c]
        area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        if area == 0:
            continue
        wb = ((x - ax) * (cy - ay) - (y - ay) * (cx - ax)) / area
        wc = ((bx - ax) * (y - ay) - (by - ay) * (x - ax)) / area
        wa = 1.0 - wb - wc
        inside = (wa > -EDGE_EPS) & (wb > -EDGE_EPS) & (wc > -EDGE_EPS)
        inside_count += (wa > INTERIOR_EPS) & (wb > INTERIOR_EPS) & (wc > INTERIOR_EPS)
        new = inside & (triangle < 0)
        triangle[new] = k
        bary[new] = np.stack([wa, wb, wc], axis=1)[new]
    return triangle, bary, int((inside_count >= 2).sum())


@pytest.mark.parametrize("seed", [0, 1])
def test_rasteriser_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    uv = rng.random((60, 2)) * 1.2 - 0.1  # some corners outside the unit square
    tri = rng.integers(0, 60, (80, 3))
    size = (37, 53)
    for offset in sample_offsets(4):
        got = rasterize_pass(uv, tri, size, offset, count_overlap=True)
        triangle, bary, overlapping = brute_raster(uv, tri, size, offset)
        np.testing.assert_array_equal(got.triangle, triangle)
        covered = triangle >= 0
        np.testing.assert_allclose(got.bary[covered], bary[covered], atol=1e-6)
        assert got.overlapping == overlapping > 0
        assert got.covered == covered.sum()


def brute_hits(pos, tri, origins, dirs, tfar):
    """Nearest hit in [0, tfar] of each ray: (triangle or -1, t)."""
    a, b, c = (pos[tri[:, i]].astype(np.float64) for i in range(3))
    e1, e2 = b - a, c - a
    best_t = np.full(len(origins), np.inf)
    best = np.full(len(origins), -1)
    for k in range(len(tri)):
        pvec = np.cross(dirs, e2[k])
        det = pvec @ e1[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            s = origins - a[k]
            u = (s * pvec).sum(1) * inv
            q = np.cross(s, e1[k])
            v = (dirs * q).sum(1) * inv
            t = (q @ e2[k]) * inv
        ok = (np.abs(det) > 1e-12) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= tfar) & (t < best_t)
        best_t[ok] = t[ok]
        best[ok] = k
    return best, best_t


def test_nearest_hits_and_occlusion_match_brute_force():
    pos, _, _, tri = uv_sphere(8, 16)
    rng = np.random.default_rng(3)
    k = 400
    origins = rng.normal(size=(k, 3)) * 0.4
    dirs = rng.normal(size=(k, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    tfar = rng.uniform(0.2, 2.0, k)
    scene = RayScene(pos, tri)
    hits = scene.intersect(origins, dirs, tfar)
    want_tri, want_t = brute_hits(pos, tri, origins, dirs, tfar)
    hit = want_tri >= 0
    assert 0.2 < hit.mean() < 1.0
    np.testing.assert_array_equal(hits.hit, hit)
    np.testing.assert_allclose(hits.t[hit], want_t[hit], atol=1e-5)
    same = hits.triangle[hit] == want_tri[hit]
    assert same.mean() > 0.99  # others: hits on an edge, given to either triangle
    # the reported (u, v) give the hit point
    a, b, c = (pos[tri[hits.triangle[hit], i]] for i in range(3))
    u, v = hits.u[hit, None], hits.v[hit, None]
    point = (1 - u - v) * a + u * b + v * c
    np.testing.assert_allclose(point, origins[hit] + hits.t[hit, None] * dirs[hit], atol=1e-5)
    np.testing.assert_array_equal(scene.occluded(origins, dirs, tfar), hit)
    # the same answers from one thread
    one = RayScene(pos, tri, threads=1).intersect(origins, dirs, tfar)
    assert one.triangle.tobytes() == hits.triangle.tobytes() and one.t.tobytes() == hits.t.tobytes()
