"""Normal-map mip chains on unit vectors and the roughness their spread implies (bumpkit.maps.mips):
exact box means, unit vectors at every level, the vMF roughness formula on a map of known spread."""

from __future__ import annotations

import numpy as np
import pytest

from bumpkit.errors import InputError
from bumpkit.maps.mips import (
    downsample,
    mip_sizes,
    normal_mip_chain,
    prefilter_roughness,
    reduction_weights,
    roughness_mip_chain,
)


def _random_normals(h, w, seed=0, spread=0.6):
    rng = np.random.default_rng(seed)
    v = np.concatenate([rng.normal(0, spread, (h, w, 2)), np.ones((h, w, 1))], axis=2)
    return (v / np.linalg.norm(v, axis=2, keepdims=True)).astype(np.float32)


def _tilt_checker(size, theta):
    """Texels tilted by +theta and -theta about y, in a checkerboard: every 2x2 block averages to
    (0, 0, cos theta), so level 1's r is cos(theta) exactly."""
    i, j = np.indices((size, size))
    s = np.where((i + j) % 2 == 0, 1.0, -1.0)
    return np.stack([s * np.sin(theta), np.zeros_like(s), np.full_like(s, np.cos(theta))], -1).astype(np.float32)


def test_sizes_halve_to_one_texel():
    assert mip_sizes(8, 8) == [(8, 8), (4, 4), (2, 2), (1, 1)]
    assert mip_sizes(6, 10) == [(6, 10), (3, 5), (1, 2), (1, 1)]
    with pytest.raises(InputError):
        mip_sizes(0, 4)


@pytest.mark.parametrize("filter", ["box", "kaiser"])
@pytest.mark.parametrize("n, m", [(8, 4), (7, 3), (10, 5), (5, 1)])
def test_weights_keep_constants(filter, n, m):
    w = reduction_weights(n, m, filter=filter)
    assert w.shape == (m, n)
    np.testing.assert_allclose(np.asarray(w.sum(axis=1)).reshape(-1), 1.0, atol=1e-12)


def test_box_levels_are_the_mean_over_their_footprint():
    n = _random_normals(16, 16)
    chain = normal_mip_chain(n, filter="box")
    for k, level in enumerate(chain):
        f = 2 ** k
        mean = n.astype(np.float64).reshape(16 // f, f, 16 // f, f, 3).mean(axis=(1, 3))
        r = np.linalg.norm(mean, axis=-1)
        np.testing.assert_allclose(level.length, r, atol=2e-6)
        np.testing.assert_allclose(level.normals, mean / r[..., None], atol=2e-6)


def test_odd_sizes_weigh_by_area():
    v = np.arange(5, dtype=np.float32)[None, :, None].repeat(2, 0)
    out = downsample(v, (1, 2), filter="box")  # 5 texels -> 2: [0, 2.5) and [2.5, 5)
    np.testing.assert_allclose(out[0, :, 0], [(0 + 1 + 0.5 * 2) / 2.5, (0.5 * 2 + 3 + 4) / 2.5], rtol=1e-6)


@pytest.mark.parametrize("filter", ["box", "kaiser"])
def test_every_level_is_unit(filter):
    for level in normal_mip_chain(_random_normals(24, 40, seed=3), filter=filter):
        np.testing.assert_allclose(np.linalg.norm(level.normals, axis=-1), 1.0, atol=1e-5)
        assert (level.length >= 0).all() and (level.length <= 1).all()


def test_flat_map_keeps_its_roughness_and_constant_maps_stay():
    flat = np.zeros((8, 8, 3), np.float32)
    flat[..., 2] = 1
    chain = normal_mip_chain(flat, filter="kaiser")
    assert all(np.allclose(level.length, 1.0) for level in chain)
    for rho in roughness_mip_chain(0.4, chain):
        np.testing.assert_allclose(rho, 0.4, atol=1e-6)


@pytest.mark.parametrize("theta_deg", [5.0, 20.0, 45.0])
@pytest.mark.parametrize("rho", [0.0, 0.3, 0.8])
def test_roughness_of_a_known_spread_is_the_vmf_formula(theta_deg, rho):
    """Karis 2018 / Filament: kappa = (3r - r^3) / (1 - r^2), alpha' = sqrt(alpha^2 + 2/kappa), alpha = rho^2."""
    theta = np.radians(theta_deg)
    chain = normal_mip_chain(_tilt_checker(8, theta), filter="box")
    r = np.cos(theta)
    np.testing.assert_allclose(chain[1].length, r, atol=1e-6)
    np.testing.assert_allclose(chain[1].normals, np.broadcast_to([0, 0, 1], (4, 4, 3)), atol=1e-6)
    kappa = (3 * r - r ** 3) / (1 - r * r)
    expected = np.sqrt(min(1.0, np.sqrt(rho ** 4 + 2 / kappa)))
    levels = roughness_mip_chain(np.full((8, 8), rho, np.float32), chain)
    np.testing.assert_allclose(levels[0], rho, atol=1e-6)  # level 0: no spread
    np.testing.assert_allclose(levels[1], expected, rtol=1e-5)


def test_roughness_rises_with_the_spread():
    rhos = []
    for theta in (2, 10, 30, 60):
        chain = normal_mip_chain(_tilt_checker(4, np.radians(theta)))
        rhos.append(float(roughness_mip_chain(0.2, chain)[1].mean()))
    assert rhos == sorted(rhos) and rhos[0] > 0.2 and rhos[-1] <= 1.0


def test_bad_input():
    with pytest.raises(InputError, match="expected"):
        normal_mip_chain(np.zeros((4, 4), np.float32))
    bad = _random_normals(4, 4)
    bad[0, 0, 0] = np.nan
    with pytest.raises(InputError, match="NaN"):
        normal_mip_chain(bad)
    with pytest.raises(InputError, match="filter"):
        normal_mip_chain(_random_normals(4, 4), filter="lanczos")
    with pytest.raises(InputError, match="roughness of shape"):
        roughness_mip_chain(np.zeros((3, 3)), normal_mip_chain(_random_normals(4, 4)))
    assert prefilter_roughness(0.5, 1.0) == pytest.approx(0.5)
