"""bumpkit.mesh.meshgen: shapes, dtypes, winding and the UV layouts the generators promise."""

import numpy as np
import pytest

from bumpkit.mesh import meshgen

GENERATORS = {
    "quad": lambda: meshgen.quad(),
    "uv_sphere": lambda: meshgen.uv_sphere(8, 12),
    "uv_sphere_shared": lambda: meshgen.uv_sphere(8, 12, shared_poles=True),
    "height_field": lambda: meshgen.height_field(6, 4),
    "height_field_mirrored": lambda: meshgen.height_field(6, 4, mirrored_uv=True),
    "zero_area_uv": meshgen.zero_area_uv,
    "slivers": meshgen.slivers,
    "repeated_positions": meshgen.repeated_positions,
    "nonmanifold_fan": meshgen.nonmanifold_fan,
    "all_degenerate": meshgen.all_degenerate,
    "random_soup": meshgen.random_soup,
}


def _face_normals(p, t):
    p = p.astype(np.float64)
    return np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])


def _uv_area2(uv, t):
    uv = uv.astype(np.float64)
    a, b = uv[t[:, 1]] - uv[t[:, 0]], uv[t[:, 2]] - uv[t[:, 0]]
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


@pytest.mark.parametrize("name", GENERATORS)
def test_arrays_have_the_contract_shapes_and_dtypes(name):
    p, n, uv, t = GENERATORS[name]()
    assert p.dtype == n.dtype == uv.dtype == np.float32 and t.dtype == np.int32
    assert p.shape[1] == 3 and n.shape == p.shape and uv.shape == (len(p), 2)
    assert t.ndim == 2 and t.shape[1] == 3 and len(t) > 0
    assert t.min() >= 0 and t.max() < len(p)
    assert np.isfinite(p).all() and np.isfinite(uv).all()
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-6)


@pytest.mark.parametrize("name", ["quad", "uv_sphere", "uv_sphere_shared", "height_field",
                                  "height_field_mirrored"])
def test_regular_meshes_wind_counter_clockwise_around_their_normals(name):
    p, n, uv, t = GENERATORS[name]()
    fn = _face_normals(p, t)
    vn = n[t].sum(axis=1)
    assert (np.einsum("ij,ij->i", fn, vn) > 0).all()


def test_quad_uv_axes():
    p, n, uv, t = meshgen.quad(size=2.0)
    # u grows along +X and v along +Y: uv is an affine function of xy
    np.testing.assert_allclose(uv, (p[:, :2] + 1.0) / 2.0)
    assert (n == [0, 0, 1]).all()


def test_uv_sphere_has_poles_and_a_seam():
    p, n, uv, t = meshgen.uv_sphere(8, 12)
    assert len(t) == 2 * 12 * 8 - 2 * 12  # quads between rings + two fans
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 1.0, atol=1e-6)
    assert np.isclose(p[:, 2].max(), 1.0) and np.isclose(p[:, 2].min(), -1.0)
    # seam: vertices with equal position but u = 0 and u = 1
    u0, u1 = np.flatnonzero(uv[:, 0] == 0.0), np.flatnonzero(uv[:, 0] == 1.0)
    assert len(u0) == len(u1) == 7
    np.testing.assert_array_equal(p[u0], p[u1])
    assert (_uv_area2(uv, t) > 0).all()


def test_height_field_mirrored_uv_flips_orientation_across_x0():
    p, n, uv, t = meshgen.height_field(6, 4, mirrored_uv=True)
    cx = p[t][:, :, 0].mean(axis=1)
    area = _uv_area2(uv, t)
    assert (area[cx < 0] < 0).all() and (area[cx > 0] > 0).all()
    p2, *_ = meshgen.height_field(6, 4)
    np.testing.assert_array_equal(p, p2)
    with pytest.raises(ValueError):
        meshgen.height_field(5, 4, mirrored_uv=True)


def test_height_field_normals_match_the_surface():
    p, n, uv, t = meshgen.height_field(40, 40, lambda x, y: 0.3 * x + 0.0 * y)
    np.testing.assert_allclose(n, np.tile(np.array([-0.3, 0, 1]) / np.hypot(0.3, 1), (len(n), 1)),
                               atol=1e-5)
    assert (_uv_area2(uv, t) > 0).all()


def test_degenerate_meshes_contain_their_degeneracies():
    _, _, uv, t = meshgen.zero_area_uv()
    assert (_uv_area2(uv, t) == 0).sum() >= 8
    p, _, _, t = meshgen.repeated_positions()
    eq = (p[t[:, 0]] == p[t[:, 1]]).all(1) | (p[t[:, 1]] == p[t[:, 2]]).all(1)
    assert eq.sum() >= 3
    p, _, _, t = meshgen.slivers()
    area = np.linalg.norm(_face_normals(p, t), axis=1)
    assert area.min() < 1e-6 * area.max()
    _, _, _, t = meshgen.nonmanifold_fan()
    edges = np.sort(t[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert counts.max() >= 3
    p, _, uv, t = meshgen.all_degenerate()
    area = np.linalg.norm(_face_normals(p, t), axis=1)
    assert ((area == 0) | (_uv_area2(uv, t) == 0)).all()


def test_scan_like_has_what_scans_have():
    """Irregular valence, degenerate (two equal corner positions) and zero-UV-area
    triangles, mirrored UV islands and seams, ~2 triangles per point."""
    p, n, uv, t = meshgen.scan_like(4000, seed=1, charts=4)
    assert 1.9 * 4000 < len(t) < 2.0 * 4000
    used = np.bincount(t.ravel(), minlength=len(p))
    assert used.min() >= 1                                   # no unused vertices
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    degenerate = (a == b).all(1) | (a == c).all(1) | (b == c).all(1)
    d1, d2 = uv[t[:, 1]] - uv[t[:, 0]], uv[t[:, 2]] - uv[t[:, 0]]
    area = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    assert 0.01 < degenerate.mean() < 0.1
    assert (area == 0).mean() > 0.01 and (area < 0).mean() > 0.1
    # valence of the positions (seams split vertices, so count by position)
    _, pos_id = np.unique(p, axis=0, return_inverse=True)
    edges = np.unique(np.sort(pos_id.reshape(-1)[t][:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), 1), axis=0)
    valence = np.bincount(edges.ravel())
    assert valence.max() - valence.min() >= 6
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
