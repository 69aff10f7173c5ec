"""Detail blending: each method against the published formula (Barre-Brisebois & Hill 2012)."""

import numpy as np
import pytest

from bumpkit.maps.detail_blend import METHODS, blend_formula, blend_normals


def unit(rng, n=2000, zmin=0.05):
    v = rng.standard_normal((n, 3))
    v[:, 2] = np.abs(v[:, 2]) + zmin
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def published(n1, n2, method):
    """The formulas as printed in "Blending in Detail" (REFERENCE.md section 10), written out here."""
    def nrm(v):
        return v / np.linalg.norm(v, axis=-1, keepdims=True)
    x1, y1, z1 = n1.T
    x2, y2, z2 = n2.T
    if method == "partial-derivative":
        return nrm(np.stack([x1 * z2 + x2 * z1, y1 * z2 + y2 * z1, z1 * z2], -1))
    if method == "whiteout":
        return nrm(np.stack([x1 + x2, y1 + y2, z1 * z2], -1))
    if method == "udn":
        return nrm(np.stack([x1 + x2, y1 + y2, z1], -1))
    t = np.stack([x1, y1, z1 + 1], -1)
    u = np.stack([-x2, -y2, z2], -1)
    return t * (np.sum(t * u, -1) / t[:, 2])[:, None] - u


@pytest.mark.parametrize("method", METHODS)
def test_each_method_is_its_published_formula(method):
    rng = np.random.default_rng(7)
    n1, n2 = unit(rng), unit(rng)
    np.testing.assert_allclose(blend_formula(n1, n2, method), published(n1, n2, method), atol=1e-12)
    got = blend_normals(n1.reshape(40, 50, 3), n2.reshape(40, 50, 3), method=method)
    np.testing.assert_allclose(got.reshape(-1, 3), published(n1, n2, method), atol=1e-6)  # float32: a few ulp


def test_rnm_result_is_unit_and_rotates_the_detail_onto_the_base():
    rng = np.random.default_rng(8)
    n1, n2 = unit(rng), unit(rng)
    r = published(n1, n2, "rnm")
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), 1, atol=1e-12)  # RNM needs no normalisation
    # a rotation keeps angles: angle(r, n1) == angle(n2, +Z)
    np.testing.assert_allclose(np.sum(r * n1, 1), n2[:, 2], atol=1e-12)


def test_rnm_with_a_flat_detail_is_the_base_exactly():
    rng = np.random.default_rng(9)
    base = unit(rng).reshape(40, 50, 3).astype(np.float32)
    flat = np.zeros((8, 8, 3), np.float32)
    flat[..., 2] = 1
    np.testing.assert_array_equal(blend_normals(base, flat), base)
    np.testing.assert_array_equal(blend_normals(base, unit(rng, 64).reshape(8, 8, 3), detail_strength=0), base)


def test_conventions_and_tiling():
    rng = np.random.default_rng(10)
    base = unit(rng, 16 * 16).reshape(16, 16, 3)
    detail = unit(rng, 4 * 4).reshape(4, 4, 3)
    flip = np.array([1, -1, 1])
    gl = blend_normals(base, detail, detail_scale=4)
    # the same maps stored in DirectX give the same blend, flipped
    np.testing.assert_allclose(blend_normals(base * flip, detail * flip, detail_scale=4, convention="directx"),
                               gl * flip, atol=1e-6)
    # a DirectX detail is converted to the base's convention first
    np.testing.assert_allclose(blend_normals(base, detail * flip, detail_scale=4, detail_convention="directx"),
                               gl, atol=1e-6)
    # tiled 4 times over a base 4 times its size: texel for texel the detail, repeated
    np.testing.assert_allclose(gl, blend_normals(base, np.tile(detail, (4, 4, 1))), atol=1e-6)
