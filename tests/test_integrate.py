"""bumpkit.maps.integrate: height -> normals -> height round trips, and real data."""

import numpy as np
import pytest

from bumpkit.errors import InputError
from bumpkit.io.images import read_image
from bumpkit.maps.integrate import normal_slopes, normal_to_height
from bumpkit.maps.normalmap import KERNELS, height_to_normal, height_to_normal_map

N = 96


def band_limited(shape=(N, 128), kmax_fraction=0.25, seed=0):
    """Periodic random field without the highest frequencies (central differences cannot see Nyquist)."""
    rng = np.random.default_rng(seed)
    H, W = shape
    spec = rng.standard_normal((H, W // 2 + 1)) + 1j * rng.standard_normal((H, W // 2 + 1))
    fy = np.abs(np.fft.fftfreq(H))[:, None]
    fx = np.fft.rfftfreq(W)[None, :]
    spec[(fy > kmax_fraction / 2) | (fx > kmax_fraction / 2)] = 0
    h = np.fft.irfft2(spec, s=shape)
    return (h - h.mean()) / np.ptp(h)


def angle_deg(a, b):
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)))


@pytest.mark.parametrize("kernel", KERNELS)
def test_fft_inverts_each_kernel_exactly_on_tileable_maps(kernel):
    h = band_limited()
    normals = height_to_normal(h, kernel=kernel, height_range=12.0)
    back = normal_to_height(normals, kernel=kernel, height_range=12.0)
    assert back.dtype == np.float32 and back.shape == h.shape
    assert abs(float(back.mean())) < 1e-6
    assert np.abs(back - h).max() < 2e-5  # float32 normals; the height is recovered up to a constant


def test_round_trip_through_a_16bit_image_with_physical_units():
    h = band_limited(seed=1)
    params = dict(height_range=0.02, texture_size=0.5)  # 2 cm of relief over a 50 cm texture
    image = height_to_normal_map(h, bits=16, **params)
    back = normal_to_height(image, **params)  # encoded input is decoded
    assert np.abs(back - (h - h.mean())).max() < 2e-3


def test_normal_to_height_to_normal_round_trip():
    h = band_limited(seed=2)
    normals = height_to_normal(h, height_range=30.0)  # steep: up to ~70 degrees
    again = height_to_normal(normal_to_height(normals), height_range=1.0)
    assert angle_deg(normals, again).max() < 1e-3


def test_directx_convention_round_trip():
    h = band_limited(seed=3)
    dx = height_to_normal(h, height_range=10.0, convention="directx")
    assert np.abs(normal_to_height(dx, convention="directx", height_range=10.0) - h).max() < 2e-5
    # read with the wrong convention the y-slopes flip: not the same height
    assert np.abs(normal_to_height(dx, height_range=10.0) - h).max() > 0.1


@pytest.mark.parametrize("edge", ["clamp", "reflect"])
def test_lsq_integrates_maps_with_free_edges(edge):
    # not periodic: a tilted plane plus a bump
    y, x = np.mgrid[0:64, 0:80].astype(np.float64)
    h = 0.01 * x - 0.02 * y + np.exp(-((x - 30) ** 2 + (y - 40) ** 2) / 60.0)
    normals = height_to_normal(h, edge=edge, height_range=4.0)
    back = normal_to_height(normals, method="lsq", height_range=4.0)
    assert np.abs(back - (h - h.mean())).max() < 1e-3
    # the periodic solver cannot represent the ramp: it is worse by orders of magnitude
    assert np.abs(normal_to_height(normals, method="fft", height_range=4.0) - (h - h.mean())).max() > 0.1
    # the DCT start alone is the nearby Poisson problem's exact answer: close, not exact
    start = normal_to_height(normals, method="lsq", height_range=4.0, iterations=0)
    assert 1e-3 < np.abs(start - (h - h.mean())).max() < 0.1


def test_recovers_the_real_displacement_from_its_authors_normal_map(fixtures_dir):
    base = fixtures_dir / "textures/SheetMetal002/SheetMetal002_1K-PNG_"
    truth = read_image(base.with_name(base.name + "Displacement.png")).astype(np.float64)
    normal_map = read_image(base.with_name(base.name + "NormalGL.png"))
    recovered = normal_to_height(normal_map, method="fft")
    assert np.corrcoef(recovered.ravel(), truth.ravel())[0, 1] > 0.995
    crop = (slice(100, 484), slice(300, 684))  # not tileable: the free-edge solver
    recovered = normal_to_height(normal_map[crop], method="lsq")
    assert np.corrcoef(recovered.ravel(), truth[crop].ravel())[0, 1] > 0.995


def test_flat_and_tiny_maps():
    flat = np.zeros((5, 7, 3), np.float32)
    flat[..., 2] = 1
    for method in ("fft", "lsq"):
        assert np.array_equal(normal_to_height(flat, method=method), np.zeros((5, 7), np.float32))
        assert normal_to_height(flat[:1, :1], method=method).shape == (1, 1)
    assert np.all(normal_to_height(np.full((4, 4, 3), (128, 128, 255), np.uint8)) == 0)


def test_slopes_of_grazing_normals_stay_finite():
    n = np.zeros((3, 3, 3))
    n[..., 0] = 1.0  # at the horizon
    gx, gy = normal_slopes(n)
    assert np.isfinite(gx).all() and gx.min() <= -99


def test_bad_input():
    with pytest.raises(InputError, match="expected"):
        normal_to_height(np.zeros((4, 4)))
    bad = np.zeros((4, 4, 3))
    bad[1, 1, 0] = np.nan
    with pytest.raises(InputError, match="NaN"):
        normal_to_height(bad)
    with pytest.raises(InputError, match="method="):
        normal_to_height(np.dstack([np.zeros((2, 2, 2)), np.ones((2, 2))]), method="poisson")
