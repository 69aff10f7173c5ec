"""3x3 filters and the filter pipeline against hand-computed small examples."""

import numpy as np
import pytest

from bumpkit.errors import InputError
from bumpkit.maps.filters import KERNELS, OPS, apply_filters, filter3x3, parse_ops


def impulse(value=1.0, shape=(5, 5), at=(2, 2)):
    img = np.zeros(shape, np.float32)
    img[at] = value
    return img


def test_course_blur_weights_exactly_as_written():
    # 1 2 1 / 2 1 2 / 1 2 1, divided by 13: the sum is 13, centre weight 1
    assert np.array_equal(KERNELS["blur"] * 13, [[1, 2, 1], [2, 1, 2], [1, 2, 1]])
    assert KERNELS["blur"].sum() == pytest.approx(1.0)


def test_blur_impulse_spreads_course_weights():
    out = apply_filters(impulse(13.0), "blur")
    expected = np.zeros((5, 5), np.float32)
    expected[1:4, 1:4] = [[1, 2, 1], [2, 1, 2], [1, 2, 1]]
    np.testing.assert_allclose(out, expected, atol=1e-6)


def test_blur_flat_image_unchanged_and_checkerboard_inverted():
    np.testing.assert_allclose(apply_filters(np.full((4, 4), 0.25, np.float32), "blur"), 0.25, atol=1e-7)
    checker = (np.indices((4, 4)).sum(0) % 2).astype(np.float32)  # 0/1, mean 0.5
    out = apply_filters(checker, "blur")
    # response at the finest checkerboard is (1 - 8 + 4)/13 = -3/13 around the mean
    np.testing.assert_allclose(out, 0.5 + (checker - 0.5) * (-3 / 13), atol=1e-6)


def test_sharpen_and_laplacian_impulse():
    sharp = apply_filters(impulse(), "sharpen")
    lap = apply_filters(impulse(), "laplacian")
    exp_s = np.zeros((5, 5), np.float32)
    exp_s[1:4, 1:4] = -1
    exp_s[2, 2] = 9
    exp_l = exp_s.copy()
    exp_l[2, 2] = 8
    np.testing.assert_array_equal(sharp, exp_s)
    np.testing.assert_array_equal(lap, exp_l)
    # Laplacian kills constants, sharpen keeps them
    np.testing.assert_array_equal(apply_filters(np.full((3, 3), 0.5, np.float32), "laplacian"), 0)
    np.testing.assert_allclose(apply_filters(np.full((3, 3), 0.5, np.float32), "sharpen"), 0.5)


def test_dilate_erode_impulse_and_negative_floats():
    d = apply_filters(impulse(), "dilate")
    exp = np.zeros((5, 5), np.float32)
    exp[1:4, 1:4] = 1
    np.testing.assert_array_equal(d, exp)
    e = apply_filters(1.0 - impulse(), "erode")
    np.testing.assert_array_equal(e, 1.0 - exp)
    # float data outside [0, 1] is not clipped by the course's 0/1 start values
    neg = np.full((3, 3), -2.0, np.float32)
    neg[1, 1] = -1.0
    np.testing.assert_array_equal(apply_filters(neg, "dilate"), np.full((3, 3), -1.0))
    np.testing.assert_array_equal(apply_filters(neg + 5, "erode"), np.full((3, 3), 3.0))


def test_wrap_clamp_mirror_borders():
    row = np.array([[0, 0, 0, 1]], np.float32).repeat(3, axis=0)  # 3x4, vertical line at right
    # wrap: the right column's neighbour across the border is column 0
    np.testing.assert_array_equal(apply_filters(row, "dilate", edge="wrap")[1], [1, 0, 1, 1])
    np.testing.assert_array_equal(apply_filters(row, "dilate", edge="clamp")[1], [0, 0, 1, 1])
    np.testing.assert_array_equal(apply_filters(row, "dilate", edge="mirror")[1], [0, 0, 1, 1])
    ramp = np.array([[0, 1, 2, 3]], np.float32).repeat(3, axis=0)
    # laplacian of a ramp at the left border: clamp -> 8*0 - (3*0 + 3*1 + 2*0) ... by hand:
    # clamp: left neighbours are column 0 (value 0): 8*0 - (0+1)*3 - 0*2 = -3
    assert apply_filters(ramp, "laplacian", edge="clamp")[1, 0] == -3
    # mirror: left neighbours are column 1 (value 1): 8*0 - 3*1 - 3*1 - 2*0 = -6
    assert apply_filters(ramp, "laplacian", edge="mirror")[1, 0] == -6
    # wrap: left neighbours are column 3: 0 - 3*3 - 3*1 = -12
    assert apply_filters(ramp, "laplacian", edge="wrap")[1, 0] == -12
    # reflect (half-sample): the left neighbour is column 0 itself, as with clamp
    assert apply_filters(ramp, "laplacian", edge="reflect")[1, 0] == -3
    np.testing.assert_array_equal(apply_filters(ramp, "sobel", edge="reflect"),
                                  apply_filters(ramp, "sobel", edge="clamp"))


def test_sobel_prewitt_on_vertical_step():
    step = np.array([[0, 0, 1, 1]], np.float32).repeat(4, axis=0)
    sob = apply_filters(step, "sobel", edge="clamp")
    pre = apply_filters(step, "prewitt", edge="clamp")
    # columns 1 and 2 straddle the step: gx = (1+2+1)*1 = 4 (Sobel), 3 (Prewitt); gy = 0
    np.testing.assert_array_equal(sob, np.array([[0, 4, 4, 0]]).repeat(4, 0))
    np.testing.assert_array_equal(pre, np.array([[0, 3, 3, 0]]).repeat(4, 0))
    # a diagonal corner: magnitude combines both directions
    img = np.zeros((3, 3), np.float32)
    img[2, 2] = 1.0
    # at the centre, gx = gy = 1 (corner weight) -> sqrt(2)
    assert filter3x3(img[:, :, None], "sobel", edge="clamp")[1, 1, 0] == pytest.approx(np.sqrt(2))


def test_uint8_rounding_clamping_and_alpha_passthrough():
    img = np.zeros((3, 3, 4), np.uint8)
    img[..., 3] = 77
    img[1, 1, :3] = 255
    out = apply_filters(img, "blur")
    assert out.dtype == np.uint8
    # every pixel of a 3x3 wrapped image sees the impulse once: corners of the kernel -> 255/13,
    # edges -> 510/13; rounded
    assert out[0, 0, 0] == round(255 / 13) == 20
    assert out[0, 1, 0] == round(510 / 13) == 39
    assert out[1, 1, 0] == 20
    assert (out[..., 3] == 77).all()
    # sharpen overshoots and is clamped to 255 / 0
    s = apply_filters(img, "sharpen")
    assert s[1, 1, 0] == 255 and s[0, 0, 0] == 0


def test_uint16_keeps_depth():
    img = np.full((4, 4), 1000, np.uint16)
    img[0, 0] = 14000
    out = apply_filters(img, "blur", edge="clamp")
    assert out.dtype == np.uint16
    # pixel (1,1) sees (0,0) as a corner (weight 1): (13*1000 + 13000) / 13
    assert out[1, 1] == 2000


def test_iterations_repeat_each_filter():
    once = apply_filters(apply_filters(impulse(), "dilate"), "dilate")
    np.testing.assert_array_equal(apply_filters(impulse(), "dilate", iterations=2), once)
    np.testing.assert_array_equal(apply_filters(impulse(shape=(7, 7), at=(3, 3)), "dilate", iterations=2)[1:6, 1:6], 1)


def test_chain_order_and_aliases():
    a = apply_filters(impulse(), "dilation,erosion")
    b = apply_filters(apply_filters(impulse(), "dilate"), "erode")
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, impulse())  # closing of an isolated point restores it
    assert parse_ops(["Blur", " sobel "]) == ["blur", "sobel"]


@pytest.mark.parametrize("bad, match", [
    (dict(ops="median"), "unknown filter op 'median'"),
    (dict(ops=""), "unknown filter op"),
    (dict(ops="blur", iterations=0), "iterations"),
    (dict(ops="blur", edge="zero"), "edge mode"),
])
def test_bad_arguments(bad, match):
    with pytest.raises(InputError, match=match):
        apply_filters(np.zeros((3, 3), np.float32), **bad)


def test_bad_images():
    with pytest.raises(InputError, match="NaN"):
        apply_filters(np.full((3, 3), np.nan, np.float32), "blur")
    with pytest.raises(InputError, match="shape"):
        apply_filters(np.zeros((3, 3, 5), np.float32), "blur")
    with pytest.raises(InputError, match="dtype"):
        apply_filters(np.zeros((3, 3), np.int32), "blur")
    with pytest.raises(InputError, match="empty"):
        apply_filters(np.zeros((0, 3), np.float32), "blur")


def test_every_op_keeps_input_untouched():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (6, 5, 3), dtype=np.uint8)
    ref = img.copy()
    for op in OPS:
        out = apply_filters(img, op)
        assert out.shape == img.shape and out.dtype == np.uint8
    np.testing.assert_array_equal(img, ref)
