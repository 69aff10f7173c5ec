"""GPU post-process passes against the CPU filters: within 1/255 on 8-bit images."""

import numpy as np
import pytest

from bumpkit.maps.filters import OPS, apply_filters

from bumpkit.render import context as render


@pytest.fixture(scope="module")
def ctx():
    c = render.get_context()
    yield c
    assert c.error == "GL_NO_ERROR"


def noise_image(shape, seed=3):
    rng = np.random.default_rng(seed)
    img = rng.integers(0, 256, shape, dtype=np.uint8)
    # smooth structure plus noise, so every filter sees both flat areas and edges
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    wave = (127 + 120 * np.sin(xx / 3.0) * np.cos(yy / 5.0)).astype(np.uint8)
    img[..., 0] = wave
    return img


@pytest.mark.parametrize("edge", ["wrap", "clamp", "mirror", "reflect"])
@pytest.mark.parametrize("op", OPS)
def test_gpu_matches_cpu_rgba8(ctx, op, edge):
    from bumpkit.render.post import post_process_image

    img = noise_image((23, 37, 4))
    cpu = apply_filters(img, op, edge=edge)
    gpu = post_process_image(img, op, edge=edge, ctx=ctx)
    assert gpu.shape == cpu.shape and gpu.dtype == np.uint8
    diff = np.abs(gpu.astype(int) - cpu.astype(int))
    assert diff.max() <= 1, f"{op}/{edge}: max difference {diff.max()}/255"
    np.testing.assert_array_equal(gpu[..., 3], img[..., 3])  # alpha passes through


def test_gpu_chain_and_iterations_rgb8(ctx):
    from bumpkit.render.post import post_process_image

    img = noise_image((32, 32, 3), seed=5)
    ops = "blur,sharpen,dilate,sobel,sepia"
    cpu = apply_filters(img, ops, iterations=2, edge="clamp")
    gpu = post_process_image(img, ops, iterations=2, edge="clamp", ctx=ctx)
    assert np.abs(gpu.astype(int) - cpu.astype(int)).max() <= 1


def test_gpu_float_height_unclamped(ctx):
    from bumpkit.render.post import post_process_image

    h = np.random.default_rng(2).normal(size=(16, 16)).astype(np.float32) * 3
    for op in ("blur", "erode", "laplacian", "prewitt"):
        np.testing.assert_allclose(post_process_image(h, op, edge="wrap", ctx=ctx),
                                   apply_filters(h, op, edge="wrap"), atol=1e-5)


def test_apply_post_leaves_source(ctx):
    from bumpkit.render.post import apply_post

    img = np.zeros((8, 8, 4), np.float32)
    img[4, 4] = 1
    src = ctx.texture((8, 8), 4, img.tobytes(), dtype="f4")
    out = apply_post(ctx, src, ["dilate"], iterations=2)
    res = np.frombuffer(out.read(), np.float32).reshape(8, 8, 4)
    assert res[..., 0].sum() == 25  # 5x5 block after two 3x3 dilations
    np.testing.assert_array_equal(np.frombuffer(src.read(), np.float32).reshape(8, 8, 4), img)
    out.release()
    src.release()


def frame_texture(ctx, srgb8_rgba):
    """A pipeline frame (linear, premultiplied by coverage) holding an sRGB8 RGBA image."""
    from bumpkit.maps.colour import srgb_to_linear

    f = srgb8_rgba.astype(np.float32) / 255
    lin = np.empty_like(f)
    lin[..., :3] = srgb_to_linear(f[..., :3]) * f[..., 3:]
    lin[..., 3] = f[..., 3]
    h, w = f.shape[:2]
    return ctx.texture((w, h), 4, np.ascontiguousarray(lin[::-1]).tobytes(), dtype="f4")


def read_frame(tex):
    from bumpkit.render.pipeline import encode_srgb8

    w, h = tex.size
    return encode_srgb8(np.frombuffer(tex.read(), np.float32).reshape(h, w, 4)[::-1])


@pytest.mark.parametrize("ops", ["sobel", "blur,heat", "sharpen", "gray"])
def test_frame_post_equals_cpu_filter_on_the_displayed_image(ctx, ops):
    from bumpkit.render.post import apply_post

    img = noise_image((20, 24, 4), seed=8)
    img[..., 3] = 255
    src = frame_texture(ctx, img)
    out = apply_post(ctx, src, ops)           # the pipeline's call: frame mode, clamp-to-edge
    got = read_frame(out)
    expected = apply_filters(img, ops, edge="clamp")
    assert np.abs(got.astype(int) - expected.astype(int)).max() <= 1
    out.release()
    src.release()


def test_frame_post_alpha_rules(ctx):
    from bumpkit.render.post import apply_post

    img = noise_image((8, 8, 4), seed=9)
    img[..., 3] = 0
    img[2:6, 2:6, 3] = 255
    img[img[..., 3] == 0, :3] = 0
    src = frame_texture(ctx, img)
    gray = read_frame(apply_post(ctx, src, "gray"))
    np.testing.assert_array_equal(gray[..., 3], img[..., 3])   # pointwise: coverage kept
    blur = read_frame(apply_post(ctx, src, "blur"))
    assert (blur[..., 3] == 255).all()                        # filtered: flattened over black, opaque
    flat = img.copy()
    flat[..., 3] = 255
    assert np.abs(blur.astype(int) - apply_filters(flat, "blur", edge="clamp").astype(int)).max() <= 1
    src.release()
