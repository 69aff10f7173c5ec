"""Curvature, cavity and edge masks: analytic truth on spherical caps, the sign, and the conventions."""

import numpy as np
import pytest

from bumpkit.maps import curvature as C
from bumpkit.maps.normalmap import height_to_normal


def cap(n=160, radius_texels=120.0, sign=1.0):
    """Height field of a spherical cap (bump, sign +1, or dent, -1), in texels, and the mask of
    texels well inside it (away from its rim and the image border)."""
    y, x = np.mgrid[0:n, 0:n] - n / 2 + 0.5
    r2 = x * x + y * y
    h = sign * np.sqrt(np.maximum(radius_texels ** 2 - r2, 0.0))
    return h, r2 < (0.4 * radius_texels) ** 2


@pytest.mark.parametrize("convention", ["opengl", "directx"])
@pytest.mark.parametrize("texel", [1.0, 0.01])
def test_spherical_cap_has_curvature_one_over_radius(convention, texel):
    # world radius R = 120 texels * texel; heights in world units via height_range = texel
    h, inside = cap()
    R = 120.0 * texel
    H = C.height_curvature(h, texel_size=texel, height_range=texel, edge="clamp", convention=convention)
    assert np.abs(H[inside] * R - 1).max() < 0.02


def test_bump_is_convex_and_dent_is_concave():
    for sign in (1.0, -1.0):
        h, inside = cap(sign=sign)
        H = C.height_curvature(h, edge="clamp", scales=(0,))
        assert np.all(np.sign(H[inside]) == sign)
        img = C.curvature_map(H, 1 / 60)
        assert np.all((img[inside] > 0.5) == (sign > 0))  # convex brighter than 50% grey
        cav, edge = C.cavity_map(H, 1 / 60), C.edge_mask(H, 1 / 60)
        if sign > 0:
            assert np.all(cav[inside] == 1) and np.all(edge[inside] > 0)
        else:
            assert np.all(cav[inside] < 1) and np.all(edge[inside] == 0)


def test_normal_map_route_equals_height_route_and_reads_the_green_sign():
    h, inside = cap()
    gl = height_to_normal(h, edge="clamp")
    dx = height_to_normal(h, edge="clamp", convention="directx")
    a = C.mean_curvature(gl, edge="clamp")
    b = C.mean_curvature(dx, edge="clamp", convention="directx")
    np.testing.assert_array_equal(a, C.height_curvature(h, edge="clamp"))
    np.testing.assert_allclose(a, b, atol=1e-6)
    # the DirectX map read as OpenGL: d ny / dy changes sign, so the cap's curvature is lost
    wrong = C.mean_curvature(dx, edge="clamp", convention="opengl")
    assert np.abs(wrong[inside]).max() < 0.05 * np.abs(a[inside]).min()


def test_flat_map_is_fifty_percent_grey():
    n = height_to_normal(np.zeros((16, 16), np.float32))
    H = C.mean_curvature(n)
    assert np.all(H == 0)
    assert np.all(C.curvature_map(H) == 0.5)


@pytest.mark.parametrize("edge", ["wrap", "reflect"])
def test_multiscale_is_the_mean_of_gaussian_blurs(edge):
    from scipy import ndimage

    rng = np.random.default_rng(3)
    h = ndimage.gaussian_filter(rng.standard_normal((64, 48)), 2, mode="wrap")
    n = height_to_normal(h * 10, edge=edge)
    d = C.mean_curvature(n, edge=edge, scales=(0,)).astype(np.float64)
    ref = np.mean([d] + [ndimage.gaussian_filter(d, s, mode=edge, truncate=8) for s in (1, 3)], axis=0)
    got = C.mean_curvature(n, edge=edge, scales=(0, 1, 3))
    np.testing.assert_allclose(got, ref, atol=1e-4 * np.abs(d).max())  # float32 transforms


def test_bad_input_is_refused():
    from bumpkit.errors import InputError

    with pytest.raises(InputError, match="expected \\(H, W, 3\\)"):
        C.mean_curvature(np.zeros((4, 4)))
    with pytest.raises(InputError, match="scales"):
        C.mean_curvature(np.dstack([np.zeros((4, 4))] * 2 + [np.ones((4, 4))]), scales=(-1,))


@pytest.mark.parametrize("bits", [8, 16, 32])
@pytest.mark.parametrize("edge", ["wrap", "clamp", "reflect"])
@pytest.mark.parametrize("convention", ["opengl", "directx"])
def test_the_fused_kernel_is_the_numpy_divergence(bits, edge, convention):
    from bumpkit.maps.normalmap import decode_normals, encode_normals

    rng = np.random.default_rng(11)
    from scipy import ndimage
    h = ndimage.gaussian_filter(rng.standard_normal((37, 53)), 2, mode="wrap") * 20
    img = encode_normals(height_to_normal(h, convention=convention), bits)
    if bits == 8:
        img = np.dstack([img, np.full(img.shape[:2], 7, np.uint8)])  # an alpha channel is skipped
    got = C.normal_map_curvature(img, texel_size=0.5, convention=convention, edge=edge, scales=(0,))
    want = C.mean_curvature(decode_normals(img), texel_size=0.5, convention=convention, edge=edge, scales=(0,))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
    assert np.abs(want).max() > 0.05
