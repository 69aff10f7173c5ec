"""bumpkit.maps.normalmap: signs and conventions, unit gain, edges, encoding, the fused path.

Accuracy against analytic height fields and the real SheetMetal002 maps is in
test_normalmap_accuracy.py.
"""

import warnings

import numpy as np
import pytest
from scipy import ndimage

from bumpkit.errors import InputError
from bumpkit.maps.normalmap import (EDGES, KERNELS, decode_normals, encode_normals, height_from_image,
                               height_gradient, height_to_normal, height_to_normal_map,
                               normals_from_gradient, slope_scale)

RNG = np.random.default_rng(3)
FINITE_KERNELS = [k for k in KERNELS if k != "spectral"]
COMBOS = [(k, e) for k in KERNELS for e in EDGES if not (k == "spectral" and e == "clamp")]


def smooth_field(shape=(48, 64), sigma=3.0, seed=0):
    h = ndimage.gaussian_filter(np.random.default_rng(seed).standard_normal(shape), sigma, mode="wrap")
    return ((h - h.min()) / np.ptp(h)).astype(np.float32)


def hill(n=33):
    y, x = np.mgrid[0:n, 0:n] - n // 2
    return np.exp(-(x * x + y * y) / (2 * (n / 8) ** 2)).astype(np.float32)


# --------------------------------------------------------------------------- flat, signs

@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64])
@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (5, 1), (16, 16)])
def test_constant_height_gives_flat_normals(dtype, shape):
    h = np.full(shape, 77, dtype=dtype)
    for kernel in KERNELS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # 8-bit meets spectral
            n = height_to_normal(h, kernel=kernel, height_range=100.0)
        assert n.dtype == np.float32 and n.shape == shape + (3,)
        assert np.array_equal(n, np.broadcast_to([0, 0, 1], n.shape).astype(np.float32))
    assert np.all(height_to_normal_map(h) == [128, 128, 255])
    assert np.all(height_to_normal_map(h, bits=16) == [32768, 32768, 65535])


@pytest.mark.parametrize("kernel", KERNELS)
def test_hill_signs_in_opengl_and_directx(kernel):
    """glTF/opengl: the side of a hill towards row 0 has green > 128, its right side red > 128."""
    h = hill()
    c = h.shape[0] // 2
    gl = height_to_normal_map(h, kernel=kernel, height_range=8.0)
    dx = height_to_normal_map(h, kernel=kernel, height_range=8.0, convention="directx")
    top, bottom, left, right = (c - 4, c), (c + 4, c), (c, c - 4), (c, c + 4)
    assert gl[top][1] > 128 and gl[bottom][1] < 128
    assert gl[right][0] > 128 and gl[left][0] < 128
    assert dx[top][1] < 128 and dx[bottom][1] > 128
    assert dx[right][0] > 128
    # red and blue never depend on the convention; green is mirrored about 127.5
    assert np.array_equal(gl[..., 0], dx[..., 0]) and np.array_equal(gl[..., 2], dx[..., 2])
    assert np.abs(255 - gl[..., 1].astype(int) - dx[..., 1]).max() <= 1


def test_invert_is_negated_height():
    h = smooth_field()
    assert np.array_equal(height_to_normal(h, invert=True, height_range=5), height_to_normal(-h, height_range=5))


# --------------------------------------------------------------------------- gain and scale

@pytest.mark.parametrize("kernel", FINITE_KERNELS)
@pytest.mark.parametrize("axis", [0, 1])
def test_unit_gain_on_a_ramp(kernel, axis):
    """A ramp of slope s (height units per texel) gives slope s: n = normalize(-s, 0, 1)."""
    s = 0.37
    y, x = np.mgrid[0:24, 0:24].astype(np.float64)
    h = s * (x if axis == 1 else y)
    gx, gy = height_gradient(h, kernel=kernel, edge="clamp")
    inner = (slice(3, -3), slice(3, -3))
    assert np.allclose((gx if axis == 1 else gy)[inner], s, atol=1e-12)
    assert np.allclose((gy if axis == 1 else gx)[inner], 0, atol=1e-12)
    n = height_to_normal(h, kernel=kernel, edge="clamp")[inner]
    expect = np.array([-s, 0, 1]) if axis == 1 else np.array([0, s, 1])  # rows down: +y tilt
    assert np.allclose(n, expect / np.linalg.norm(expect), atol=1e-6)


def test_spectral_unit_gain_on_a_periodic_ramp_component():
    # the spectral derivative of sin(2 pi x / L) is exactly 2 pi / L cos(...)
    L, N = 32, 64
    x = np.arange(N)
    h = np.tile(np.sin(2 * np.pi * x / L), (8, 1))
    gx, _ = height_gradient(h, kernel="spectral")
    assert np.allclose(gx, 2 * np.pi / L * np.cos(2 * np.pi * x / L), atol=1e-12)


def test_strength_height_range_and_texel_size_combine_as_one_slope():
    h = smooth_field()
    ref = height_to_normal(h, height_range=6.0)
    assert np.allclose(height_to_normal(h, strength=3.0, height_range=2.0), ref, atol=1e-6)
    assert np.allclose(height_to_normal(h, height_range=12.0, texel_size=2.0), ref, atol=1e-6)
    assert np.allclose(height_to_normal(h, height_range=6.0 * 64, texture_size=64.0 * 64), ref, atol=1e-6)
    assert slope_scale(64, height_range=6.0, texture_size=32.0) == pytest.approx(12.0)
    # 8- and 16-bit heights span [0, 1] over their range
    h16 = np.round(h * 65535).astype(np.uint16)
    assert np.allclose(height_to_normal(h16, height_range=6.0),
                       height_to_normal(h16 / 65535.0, height_range=6.0), atol=1e-6)


# --------------------------------------------------------------------------- edges

@pytest.mark.parametrize("kernel", KERNELS)
def test_wrap_rolled_input_gives_rolled_output(kernel):
    h = smooth_field((40, 56))
    n = height_to_normal_map(h, kernel=kernel, height_range=20.0, bits=16)
    rolled = height_to_normal_map(np.roll(h, (7, -13), axis=(0, 1)), kernel=kernel, height_range=20.0, bits=16)
    if kernel == "spectral":  # FFT rounding is not shift-invariant to the last bit
        assert np.abs(np.roll(n, (7, -13), axis=(0, 1)).astype(int) - rolled).max() <= 1
    else:
        assert np.array_equal(np.roll(n, (7, -13), axis=(0, 1)), rolled)


@pytest.mark.parametrize("kernel", KERNELS)
def test_wrap_is_seamless_when_tiled(kernel):
    """The map of a tile equals the middle of the map of the 3x3 tiled texture."""
    h = smooth_field((32, 40))
    tile = height_to_normal(h, kernel=kernel, height_range=15.0)
    big = height_to_normal(np.tile(h, (3, 3)), kernel=kernel, height_range=15.0)
    assert np.allclose(big[32:64, 40:80], tile, atol=2e-6)


def test_clamp_and_reflect_differ_only_near_the_border():
    h = smooth_field((32, 32))
    w = height_to_normal(h, kernel="central4", edge="wrap", height_range=9.0)
    for edge in ("clamp", "reflect"):
        e = height_to_normal(h, kernel="central4", edge=edge, height_range=9.0)
        assert np.array_equal(e[2:-2, 2:-2], w[2:-2, 2:-2])
        assert not np.array_equal(e, w)
    # reflect: a half-sample mirror makes the border slope across the edge half a central difference
    gx, _ = height_gradient(h, kernel="central", edge="reflect")
    assert np.allclose(gx[:, 0], (h[:, 1] - h[:, 0]) / 2)


# --------------------------------------------------------------------------- the fused path

@pytest.mark.parametrize("kernel,edge", COMBOS)
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64])
def test_fused_path_equals_numpy_reference(kernel, edge, dtype):
    h = smooth_field((23, 31))
    if np.dtype(dtype).kind == "u":
        h = np.round(h * np.iinfo(dtype).max).astype(dtype)
        unit = np.iinfo(dtype).max
    else:
        h, unit = h.astype(dtype), 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        n = height_to_normal(h, kernel=kernel, edge=edge, height_range=7.0, convention="directx")
        enc = height_to_normal_map(h, kernel=kernel, edge=edge, height_range=7.0, convention="directx")
    gx, gy = height_gradient(h, kernel=kernel, edge=edge)
    ref = normals_from_gradient(gx, gy, scale=7.0 / unit, convention="directx")
    assert np.abs(n - ref).max() < (5e-6 if kernel == "spectral" else 1e-6)  # float32 FFT
    ref_enc = np.floor(ref.astype(np.float64) * 127.5 + 128)
    assert np.abs(enc.astype(int) - ref_enc).max() <= 1
    assert np.mean(enc == ref_enc) > 0.999


def test_fused_path_reads_strided_channels():
    rgb = np.round(np.stack([smooth_field(seed=s) for s in range(3)], -1) * 65535).astype(np.uint16)
    g = height_from_image(rgb, channel="g")
    assert not g.flags.c_contiguous
    assert np.array_equal(height_to_normal_map(g, height_range=30.0, bits=16),
                          height_to_normal_map(np.ascontiguousarray(g), height_range=30.0, bits=16))


def test_encode_of_normals_matches_fused_encoding():
    h = smooth_field()
    for bits in (8, 16):
        a = encode_normals(height_to_normal(h, height_range=25.0), bits)
        b = height_to_normal_map(h, height_range=25.0, bits=bits)
        assert a.dtype == b.dtype and np.abs(a.astype(int) - b).max() <= 1


# --------------------------------------------------------------------------- encoding

def test_encoding_rounds_half_up_not_truncating():
    n = np.array([[[0, 0, 1], [1, 0, 0], [-1, 0, 0], [0, -1, 0]]], np.float32)
    assert encode_normals(n).tolist() == [[[128, 128, 255], [255, 128, 128], [0, 128, 128], [128, 0, 128]]]
    assert encode_normals(n, 16)[0, 0].tolist() == [32768, 32768, 65535]
    assert np.allclose(encode_normals(n, 32), (n + 1) / 2)


@pytest.mark.parametrize("bits,dtype", [(8, np.uint8), (16, np.uint16)])
def test_decode_then_encode_is_bit_exact(bits, dtype):
    img = RNG.integers(0, np.iinfo(dtype).max + 1, (32, 32, 3)).astype(dtype)
    assert np.array_equal(encode_normals(decode_normals(img, normalize=False), bits), img)


def test_decode_gives_unit_vectors_and_handles_black():
    img = RNG.integers(0, 256, (16, 16, 4)).astype(np.uint8)
    img[0, 0, :3] = 127.5  # (127, 127, 127) decodes to nearly zero; exact zero only via float
    n = decode_normals(img)
    assert n.shape == (16, 16, 3) and np.allclose(np.linalg.norm(n, axis=-1), 1, atol=1e-6)
    zero = decode_normals(np.full((1, 1, 3), 0.5, np.float32))
    assert zero.tolist() == [[[0.0, 0.0, 1.0]]]
    for bits in (8, 16, 32):
        unit = decode_normals(encode_normals(height_to_normal(smooth_field(), height_range=10.0), bits))
        assert np.abs(unit - height_to_normal(smooth_field(), height_range=10.0)).max() < (0.01 if bits == 8 else 1e-4)


@pytest.mark.parametrize("bits", [8, 16, 32])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_height_in_alpha_is_exact(bits, dtype):
    h = RNG.integers(0, np.iinfo(dtype).max + 1, (12, 9)).astype(dtype)
    unit = np.iinfo(dtype).max
    for invert in (False, True):
        out = height_to_normal_map(h, bits=bits, alpha=True, invert=invert, height_range=2.0)
        expect = (unit - h.astype(np.float64)) if invert else h.astype(np.float64)
        if bits == 32:
            assert np.allclose(out[..., 3], expect / unit, atol=1e-7)
        else:
            maxval = (1 << bits) - 1
            assert np.array_equal(out[..., 3], np.floor(expect * maxval / unit + 0.5).astype(out.dtype))


def test_float_height_in_alpha_outside_unit_range_is_rescaled_with_a_warning():
    h = smooth_field() * 4 - 1
    with pytest.warns(UserWarning, match="outside"):
        out = height_to_normal_map(h, alpha=True)
    assert out[..., 3].min() == 0 and out[..., 3].max() == 255


# --------------------------------------------------------------------------- height sources

def test_height_sources():
    rgb = RNG.integers(0, 256, (6, 7, 4)).astype(np.uint8)
    luma = height_from_image(rgb)
    assert np.allclose(luma, rgb[..., :3] @ np.array([0.299, 0.587, 0.114]), atol=1e-4)
    assert np.array_equal(height_from_image(rgb, channel="b"), rgb[..., 2])
    assert np.array_equal(height_from_image(rgb, channel="a"), rgb[..., 3])
    assert np.array_equal(height_from_image(rgb[..., 0]), rgb[..., 0])
    with pytest.raises(InputError, match="channel='a'"):
        height_from_image(rgb[..., :3], channel="a")


def test_blur_is_a_gaussian_with_the_edge_mode():
    h = smooth_field(sigma=1.0)
    blurred = ndimage.gaussian_filter(h, 1.5, mode="wrap")
    assert np.allclose(height_to_normal(h, blur=1.5, height_range=9.0),
                       height_to_normal(blurred, height_range=9.0), atol=1e-6)


def test_spectral_on_8bit_warns_unless_blurred():
    h = np.round(smooth_field() * 255).astype(np.uint8)
    with pytest.warns(UserWarning, match="8-bit height with the spectral kernel"):
        height_to_normal(h, kernel="spectral")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        height_to_normal(h, kernel="spectral", blur=1.0)
        height_to_normal(h.astype(np.uint16) * 257, kernel="spectral")


@pytest.mark.parametrize("kwargs,match", [
    (dict(kernel="sobel5"), "kernel='sobel5'"),
    (dict(edge="mirror"), "edge='mirror'"),
    (dict(convention="vulkan"), "convention='vulkan'"),
    (dict(kernel="spectral", edge="clamp"), "needs edge='wrap' or 'reflect'"),
    (dict(texel_size=0.0), "texel_size=0.0"),
    (dict(texel_size=1.0, texture_size=2.0), "not both"),
    (dict(blur=-1.0), "blur=-1.0"),
    (dict(height_range=float("nan")), "height_range=nan"),
])
def test_bad_parameters_raise_input_error(kwargs, match):
    with pytest.raises(InputError, match=match):
        height_to_normal(smooth_field(), **kwargs)


def test_bad_arrays_raise_input_error():
    h = smooth_field()
    h[2, 2] = np.nan
    with pytest.raises(InputError, match="NaN"):
        height_to_normal(h)
    with pytest.raises(InputError, match="expected a non-empty"):
        height_to_normal(np.zeros((0, 4)))
    with pytest.raises(InputError, match=r"\(H, W\)"):
        height_to_normal(np.zeros((4, 4, 3)))
    with pytest.raises(InputError, match="bits"):
        height_to_normal_map(smooth_field(), bits=12)


def test_gray_alpha_heights_use_gray_or_the_named_channel():
    ga = RNG.integers(0, 65536, (5, 6, 2)).astype(np.uint16)
    assert np.array_equal(height_from_image(ga), ga[..., 0])
    assert np.array_equal(height_from_image(ga, channel="r"), ga[..., 0])
    assert np.array_equal(height_from_image(ga, channel="a"), ga[..., 1])


def test_options_object_and_keywords_are_one_definition():
    """NormalMapOptions is the one definition: keywords override its fields, unknown names
    are an InputError naming the function, and both spellings give the same map."""
    from bumpkit.maps.normalmap import NormalMapOptions, height_to_normal

    h = np.random.default_rng(3).random((16, 16), dtype=np.float32)
    opts = NormalMapOptions(kernel="sobel", height_range=3.0, edge="clamp")
    a = height_to_normal(h, opts)
    b = height_to_normal(h, kernel="sobel", height_range=3.0, edge="clamp")
    c = height_to_normal(h, NormalMapOptions(kernel="sobel"), height_range=3.0, edge="clamp")
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)
    assert not np.array_equal(a, height_to_normal(h))  # the options do change the result
    with pytest.raises(InputError, match=r"height_to_normal: unknown option 'kernal'"):
        height_to_normal(h, kernal="sobel")
    with pytest.raises(InputError, match=r"options must be a NormalMapOptions"):
        height_to_normal(h, {"kernel": "sobel"})
