"""Vertex normals and validity helpers against analytic geometry."""

import numpy as np
import pytest

from bumpkit.mesh import meshgen
from bumpkit.mesh.geometry import (FALLBACK_NORMAL, corner_angles, degenerate_triangles, face_normals,
                              position_groups, repair_normals, uv_degenerate_triangles, vertex_normals)


def _cube():
    """Unit cube, 8 shared vertices, 12 triangles; faces split along different diagonals."""
    p = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=np.float32) - 0.5
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    tris = []
    for a, b, c, d in quads:
        tris += [(a, b, c), (a, c, d)]
    return p, np.array(tris, dtype=np.int32)


def test_angle_weighted_cube_corners_point_along_diagonals():
    # every corner has 90 degrees of each of three faces, however the faces are split,
    # so angle weighting gives exactly the diagonal (area weighting would not)
    p, t = _cube()
    n = vertex_normals(p, t)
    expected = p / np.linalg.norm(p, axis=1, keepdims=True)
    np.testing.assert_allclose(n, expected, atol=1e-6)
    assert n.dtype == np.float32 and n.shape == (8, 3)


def test_sphere_normals_are_radial():
    p, _, _, t = meshgen.uv_sphere(32, 64)
    n = vertex_normals(p, t)
    radial = p / np.linalg.norm(p, axis=1, keepdims=True)
    angle = np.degrees(np.arccos(np.clip(np.sum(n * radial, axis=1), -1, 1)))
    assert angle.max() < 0.5
    assert np.isfinite(n).all()


def test_uv_seam_duplicates_share_one_normal_when_welded():
    p, _, _, t = meshgen.uv_sphere(16, 32)  # has a seam: duplicated positions
    groups, n_groups = position_groups(p)
    assert n_groups < len(p)
    welded = vertex_normals(p, t, weld=True)
    for g in np.unique(groups):
        members = np.flatnonzero(groups == g)
        assert np.ptp(welded[members], axis=0).max() == 0.0
    unwelded = vertex_normals(p, t, weld=False)
    seam = np.bincount(groups) > 1
    dup = np.isin(groups, np.flatnonzero(seam))
    assert np.abs(unwelded[dup] - welded[dup]).max() > 1e-3


def test_degenerate_triangles_contribute_nothing_and_isolated_vertices_get_fallback():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [5, 5, 5], [9, 9, 9]], np.float32)
    t = np.array([[0, 1, 2], [0, 1, 3], [4, 4, 4]], np.int32)  # collinear, repeated
    n = vertex_normals(p, t)
    assert np.isfinite(n).all()
    np.testing.assert_allclose(n[:3], [[0, 0, 1]] * 3, atol=1e-7)
    np.testing.assert_array_equal(n[3], FALLBACK_NORMAL)  # only in a zero-area triangle
    np.testing.assert_array_equal(n[5], FALLBACK_NORMAL)  # in no triangle
    np.testing.assert_array_equal(degenerate_triangles(p, t), [False, True, True])


def test_corner_angles_sum_to_pi():
    p, _, _, t = meshgen.uv_sphere(8, 16)
    fn, valid = face_normals(p, t)
    s = corner_angles(p, t).sum(axis=1)
    np.testing.assert_allclose(s[valid], np.pi, atol=1e-9)


def test_repair_normals_replaces_only_bad_ones():
    p, t = _cube()
    n = vertex_normals(p, t).astype(np.float64) * 3.0
    n[1] = 0.0
    n[2] = np.nan
    out, k = repair_normals(n, p, t)
    assert k == 2
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-6)
    np.testing.assert_allclose(out, vertex_normals(p, t), atol=1e-6)


def test_uv_degenerate_mask():
    uv = np.array([[0, 0], [1, 0], [0, 1], [2, 0]], np.float32)
    t = np.array([[0, 1, 2], [0, 1, 3]])
    np.testing.assert_array_equal(uv_degenerate_triangles(uv, t), [False, True])


@pytest.mark.parametrize("zero", [0.0, -0.0])
def test_position_groups_treat_signed_zeros_as_equal(zero):
    p = np.array([[0.0, 1, 2], [zero, 1, 2], [1, 1, 2]], np.float32)
    groups, n = position_groups(p)
    assert n == 2 and groups[0] == groups[1] != groups[2]
