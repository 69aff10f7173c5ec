"""AO from a height field: the horizon kernel against the ray-marched reference, and exact cases."""

import numpy as np
import pytest

from bumpkit.maps.height_ao import height_ao, horizon_offsets


def field(n=64, seed=1):
    from scipy import ndimage

    h = ndimage.gaussian_filter(np.random.default_rng(seed).standard_normal((n, n)), 4, mode="wrap")
    return ((h - h.min()) / (h.max() - h.min())).astype(np.float32)


@pytest.mark.parametrize("height_range", [10.0, 30.0])
def test_horizon_matches_the_ray_marched_reference(height_range):
    h = field()
    fast = height_ao(h, radius=8, height_range=height_range)
    ref = height_ao(h, radius=8, height_range=height_range, method="raymarch", directions=32, elevations=32)
    assert ref.min() < 0.85  # the field occludes: the comparison means something
    assert np.abs(fast - ref).mean() <= 0.03


def test_flat_map_is_one():
    for dtype in (np.float32, np.uint8, np.uint16):
        assert np.all(height_ao(np.full((20, 24), 7, dtype), radius=5) == 1.0)


def test_wrap_rolls_with_the_input_and_pits_are_darker_than_peaks():
    h = field(48, seed=2)
    a = height_ao(h, radius=6, height_range=10)
    b = height_ao(np.roll(h, (5, -7), axis=(0, 1)), radius=6, height_range=10)
    np.testing.assert_array_equal(np.roll(a, (5, -7), axis=(0, 1)), b)
    assert a.flat[np.argmax(h)] == 1.0  # nothing rises above the highest point
    assert a.flat[np.argmin(h)] < 0.9


def test_one_step_wall_gives_the_closed_form():
    # a wall of height t one texel east of the texel: that direction's horizon is atan(t), so
    # along that one azimuth the sky share is 1 / (1 + t^2); the other azimuths see no rise
    h = np.zeros((9, 9), np.float32)
    h[:, 5] = 1.0
    ao = height_ao(h, radius=1, directions=4, steps=1, height_range=2.0, edge="clamp")
    off, _ = horizon_offsets(4, 1, 1.0)
    assert off[:, 0].tolist() == [[1, 1], [-1, 1], [-1, -1], [1, -1]]
    # diagonal offsets of length sqrt(2): two of the four directions reach the wall, t = 2 / sqrt(2)
    assert ao[4, 4] == pytest.approx((2 * 1 / (1 + 2.0) + 2) / 4, rel=1e-6)


def test_bad_options_are_refused():
    from bumpkit.errors import InputError

    with pytest.raises(InputError, match="radius"):
        height_ao(np.zeros((8, 8)), radius=1e6)
    with pytest.raises(InputError, match="directions"):
        height_ao(np.zeros((8, 8)), directions=0)
    with pytest.raises(InputError, match="NaN"):
        height_ao(np.full((8, 8), np.nan))
