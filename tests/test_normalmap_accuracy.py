"""Accuracy of height_to_normal against analytic truth and against a real asset's own maps.

Angles are measured with atan2(|a x b|, a . b): arccos of a dot product near 1 is
ill-conditioned and would report ~0.01 degrees for float32 rounding alone.
"""

import numpy as np
import pytest

from bumpkit.io.images import read_image
from bumpkit.maps.integrate import normal_slopes
from bumpkit.maps.normalmap import KERNELS, SMOOTHING, decode_normals, height_gradient, height_to_normal

N = 256


def angle_deg(a, b):
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)))


def exact_normals(gx, gy, scale=1.0):
    """Normals of a surface with per-texel slopes gx (along columns), gy (down rows), opengl."""
    n = np.stack([-scale * gx, scale * gy, np.ones_like(gx)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def wave(wavelength, angle):
    """A periodic plane wave on the N x N torus with max slope 1 (45 degrees) and its exact gradient."""
    k = N / wavelength
    kx, ky = (k, 0.0) if angle == 0 else (round(k / np.sqrt(2)), round(k / np.sqrt(2)))
    y, x = np.mgrid[0:N, 0:N].astype(np.float64)
    w = 2 * np.pi / N
    amp = 1.0 / (w * np.hypot(kx, ky))
    phase = w * (kx * x + ky * y)
    return (amp * np.sin(phase), amp * w * kx * np.cos(phase), amp * w * ky * np.cos(phase), (w * kx, w * ky))


def kernel_response(kernel, wx, wy):
    """What a kernel's x/y derivative returns for e^{i(wx x + wy y)}, divided by i (analytic)."""
    if kernel == "spectral":
        return wx, wy
    if kernel == "central4":
        return (8 * np.sin(wx) - np.sin(2 * wx)) / 6, (8 * np.sin(wy) - np.sin(2 * wy)) / 6
    a, b = SMOOTHING[kernel]
    return np.sin(wx) * (b + 2 * a * np.cos(wy)), np.sin(wy) * (b + 2 * a * np.cos(wx))


# Mean-error bounds in degrees on float input, (kernel, wavelength) -> bound. The first
# four are the required ones; the others follow from each kernel's transfer function
# (cross smoothing costs accuracy on diagonal waves) with ~20 % margin.
BOUNDS = {
    ("central", 64): 0.05, ("central", 16): 0.75, ("central4", 16): 0.05, ("spectral", 64): 0.001,
    ("spectral", 16): 0.001, ("spectral", 8): 0.001, ("central", 8): 2.6, ("central4", 64): 0.001,
    ("central4", 8): 0.3, ("sobel", 64): 0.065, ("sobel", 16): 0.85, ("scharr", 64): 0.055,
    ("scharr", 16): 0.72, ("prewitt", 64): 0.08, ("prewitt", 16): 1.0,
}


@pytest.mark.parametrize("wavelength", [64, 16, 8])
@pytest.mark.parametrize("angle", [0, 45])
@pytest.mark.parametrize("kernel", KERNELS)
def test_plane_waves_against_exact_normals(kernel, wavelength, angle):
    h, gx, gy, (wx, wy) = wave(wavelength, angle)
    n = height_to_normal(h.astype(np.float32), kernel=kernel)
    err = angle_deg(n, exact_normals(gx, gy)).mean()
    bound = BOUNDS.get((kernel, wavelength))
    if bound is not None:
        assert err < bound, f"{kernel} at wavelength {wavelength}, {angle} deg: {err:.4f} deg"
    # Stronger: the result is exactly the kernel's analytic response to this wave.
    rx, ry = kernel_response(kernel, wx, wy)
    amp_scale_x = rx / wx if wx else 0.0
    amp_scale_y = ry / wy if wy else 0.0
    predicted = exact_normals(gx * amp_scale_x, gy * amp_scale_y)
    # float32 arithmetic: the FFT (float32 for float32 input) rounds a little more
    assert angle_deg(n, predicted).max() < (1e-3 if kernel == "spectral" else 2e-4)


def test_required_bounds_hold_at_the_measured_figures():
    """The figures in the docs: central 0.036/0.57 deg at 64/16 px, central4 0.017 at 16 px."""
    got = {}
    for kernel, lam in [("central", 64), ("central", 16), ("central4", 16), ("spectral", 16)]:
        h, gx, gy, _ = wave(lam, 0)
        got[kernel, lam] = angle_deg(height_to_normal(h.astype(np.float32), kernel=kernel),
                                     exact_normals(gx, gy)).mean()
    assert got["central", 64] < 0.05 and got["central", 16] < 0.75
    assert got["central4", 16] < 0.05 and got["spectral", 16] < 0.001


def gaussian_bump(sigma=12.0, size=N):
    y, x = np.mgrid[0:size, 0:size].astype(np.float64) - (size - 1) / 2
    h = 20.0 * np.exp(-(x * x + y * y) / (2 * sigma ** 2))
    return h, -x / sigma ** 2 * h, -y / sigma ** 2 * h


@pytest.mark.parametrize("kernel,bound", [("central", 0.15), ("central4", 0.01), ("sobel", 0.2),
                                          ("scharr", 0.2), ("prewitt", 0.25), ("spectral", 0.001)])
def test_gaussian_bump(kernel, bound):
    h, gx, gy = gaussian_bump()
    err = angle_deg(height_to_normal(h.astype(np.float32), kernel=kernel), exact_normals(gx, gy))
    assert err.mean() < bound
    # the hill rises towards the centre: the top half tilts up (+Y), the right half right (+X)
    n = height_to_normal(h, kernel=kernel)
    c = N // 2
    assert n[c - 20, c, 1] > 0.1 and n[c + 20, c, 1] < -0.1 and n[c, c + 20, 0] > 0.1


def band_limited(seed=0, kmax=N // 16):
    """Random periodic field with wave numbers <= kmax (wavelength >= 16 px) and its exact gradient."""
    rng = np.random.default_rng(seed)
    ky = np.fft.fftfreq(N) * N
    kx = np.fft.rfftfreq(N) * N
    spec = (rng.standard_normal((N, N // 2 + 1)) + 1j * rng.standard_normal((N, N // 2 + 1)))
    spec[np.hypot(ky[:, None], kx[None, :]) > kmax] = 0
    spec[0, 0] = 0
    w = 2 * np.pi / N
    h = np.fft.irfft2(spec, s=(N, N))
    gx = np.fft.irfft2(spec * 1j * w * kx[None, :], s=(N, N))
    gy = np.fft.irfft2(spec * 1j * w * ky[:, None], s=(N, N))
    s = 1.0 / np.abs(np.hypot(gx, gy)).max()  # steepest slope 45 degrees
    return h * s, gx * s, gy * s


@pytest.mark.parametrize("kernel,bound", [("central", 0.25), ("central4", 0.01), ("sobel", 0.36),
                                          ("scharr", 0.33), ("prewitt", 0.4), ("spectral", 0.001)])
def test_random_band_limited_field(kernel, bound):
    h, gx, gy = band_limited()
    err = angle_deg(height_to_normal(h.astype(np.float32), kernel=kernel), exact_normals(gx, gy))
    assert err.mean() < bound


def test_8bit_height_reverses_the_ranking():
    """On 8-bit height, spectral amplifies the steps most and a sigma ~ 1 pre-blur helps most
    (measured: 2.4, 0.97 and 0.37 degrees mean on wavelengths >= 32 px)."""
    h, gx, gy = band_limited(seed=1, kmax=N // 32)
    span = np.ptp(h)
    h8 = np.round((h - h.min()) / span * 255).astype(np.uint8)
    truth = exact_normals(gx, gy)
    err = {}
    with pytest.warns(UserWarning):
        err["spectral"] = angle_deg(height_to_normal(h8, kernel="spectral", height_range=span), truth).mean()
    err["central"] = angle_deg(height_to_normal(h8, height_range=span), truth).mean()
    err["central+blur"] = angle_deg(height_to_normal(h8, height_range=span, blur=1.0), truth).mean()
    assert err["spectral"] > 2 * err["central"] > 4 * err["central+blur"]


def surface(u, v):
    """A tileable surface over a texture of world size 1, world heights, and its exact slopes."""
    h = 0.004 * np.sin(2 * np.pi * 3 * u) * np.cos(2 * np.pi * 5 * v) + 0.002 * np.sin(2 * np.pi * (4 * u + 2 * v))
    hu = (0.004 * 2 * np.pi * 3 * np.cos(2 * np.pi * 3 * u) * np.cos(2 * np.pi * 5 * v)
          + 0.002 * 2 * np.pi * 4 * np.cos(2 * np.pi * (4 * u + 2 * v)))
    hv = (-0.004 * 2 * np.pi * 5 * np.sin(2 * np.pi * 3 * u) * np.sin(2 * np.pi * 5 * v)
          + 0.002 * 2 * np.pi * 2 * np.cos(2 * np.pi * (4 * u + 2 * v)))
    return h, hu, hv


def test_physical_units_are_resolution_independent():
    """The same surface at 128, 256 and 1024 px gives the same normals with texture_size set."""
    for n in (128, 256, 1024):
        c = (np.arange(n) + 0.5) / n  # texel centres, u to the right, rows going down
        u, v_down = np.meshgrid(c, c)
        h, hu, hv = surface(u, v_down)
        lo, hi = h.min(), h.max()
        height01 = (h - lo) / (hi - lo)
        normals = height_to_normal(height01.astype(np.float32), kernel="central4",
                                   height_range=hi - lo, texture_size=1.0)
        # exact: world slopes; per-texel derivative * (1/texel) = world slope
        truth = exact_normals(hu, hv)
        assert angle_deg(normals, truth).max() < 0.02, n
        if n == 128:
            per_pixel_128 = angle_deg(height_to_normal(height01.astype(np.float32), height_range=hi - lo),
                                      [0, 0, 1]).max()
        if n == 1024:
            per_pixel_1024 = angle_deg(height_to_normal(height01.astype(np.float32), height_range=hi - lo),
                                       [0, 0, 1]).max()
    # per-texel scaling (no texel/texture size) is not: 8x the texels, ~1/8 the tilt
    assert per_pixel_128 / per_pixel_1024 > 7


# --------------------------------------------------------------------------- real data

SHEET = "textures/SheetMetal002/SheetMetal002_1K-PNG_"


def test_sheetmetal_reproduces_the_authors_normal_maps(fixtures_dir):
    """ambientCG's own NormalGL/NormalDX from its 16-bit height, with one fitted strength."""
    height = read_image(fixtures_dir / f"{SHEET}Displacement.png")
    assert height.dtype == np.uint16 and height.ndim == 2
    gl = decode_normals(read_image(fixtures_dir / f"{SHEET}NormalGL.png"))
    dx = decode_normals(read_image(fixtures_dir / f"{SHEET}NormalDX.png"))
    # One strength, fitted in closed form: least squares between our per-texel slopes
    # (heights in [0, 1]) and the slopes the author's map encodes.
    gx, gy = height_gradient(height / 65535.0, kernel="central")
    ax, ay = normal_slopes(gl)
    strength = float((gx * ax + gy * ay).sum() / (gx * gx + gy * gy).sum())
    assert 5 < strength < 50
    ours_gl = height_to_normal(height, height_range=strength)
    err_gl = angle_deg(ours_gl, gl)
    assert np.median(err_gl) <= 0.5
    assert err_gl.mean() < 2.5  # the median alone would also pass a flat map: 59 % of texels are flat
    ours_dx = height_to_normal(height, height_range=strength, convention="directx")
    err_dx = angle_deg(ours_dx, dx)
    assert np.median(err_dx) <= 0.5
    # and the conventions really differ on this asset: the opengl result is wrong for the DX map
    assert np.median(angle_deg(ours_gl, dx)[angle_deg(gl, dx) > 1]) > 1
