"""Seamless textures: Moisan's periodic component against an independent solve, and the seam energy."""

import numpy as np
import pytest

from bumpkit.maps import tileable as T


def free_laplacian(u):
    """Moisan's Delta_i u: the sum over each texel's neighbours *inside* the image of (neighbour - texel)."""
    out = np.zeros_like(u)
    out[1:] += u[:-1] - u[1:]
    out[:-1] += u[1:] - u[:-1]
    out[:, 1:] += u[:, :-1] - u[:, 1:]
    out[:, :-1] += u[:, 1:] - u[:, :-1]
    return out


def independent_periodic(u):
    """p solves Delta_periodic p = Delta_free u with mean(p) = mean(u) (Moisan 2011, Theorem 1),
    the periodic Laplacian's symbol taken as the FFT of its 5-point stencil."""
    H, W = u.shape
    stencil = np.zeros((H, W))
    stencil[0, 0] = -4
    stencil[1, 0] = stencil[-1, 0] = stencil[0, 1] = stencil[0, -1] = 1
    L = np.fft.fft2(stencil)
    F = np.fft.fft2(free_laplacian(u))
    P = np.zeros_like(F)
    nz = np.abs(L) > 1e-12
    P[nz] = F[nz] / L[nz]
    P[0, 0] = u.sum()
    return np.fft.ifft2(P).real


def test_periodic_component_is_the_moisan_solution():
    rng = np.random.default_rng(4)
    y, x = np.mgrid[0:37, 0:50]
    u = 0.01 * x + 0.02 * y + 0.1 * rng.standard_normal((37, 50))  # a ramp: a strong seam
    np.testing.assert_allclose(T.periodic_smooth(u), independent_periodic(u), atol=1e-10)
    s = T.smooth_component(u)
    assert abs(s.mean()) < 1e-12


def test_seam_energy_falls_to_the_interiors():
    from scipy import ndimage

    _y, x = np.mgrid[0:64, 0:64]
    u = 0.5 * x / 64 + 0.2 * ndimage.gaussian_filter(np.random.default_rng(5).standard_normal((64, 64)), 2)
    seam, inner = T.seam_energy(u)
    assert seam > 20 * inner
    for mode in T.MODES:
        p = T.make_tileable(u, mode=mode, band=8)
        seam, inner = T.seam_energy(p)
        assert seam <= 1.5 * inner, mode


def test_colour_channels_and_normals():
    rng = np.random.default_rng(6)
    rgb = rng.random((20, 24, 3))
    p = T.periodic_smooth(rgb)
    for c in range(3):
        np.testing.assert_allclose(p[..., c], T.periodic_smooth(rgb[..., c]), atol=1e-12)
    n = rng.standard_normal((20, 24, 3))
    n[..., 2] = np.abs(n[..., 2]) + 2
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    out = T.make_tileable(n, normals=True)
    np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1, atol=1e-12)


def test_bad_band_is_refused():
    from bumpkit.errors import InputError

    with pytest.raises(InputError, match="band"):
        T.offset_blend(np.zeros((8, 8)), band=100)
