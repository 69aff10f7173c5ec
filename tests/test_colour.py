"""Colour conversions: the course's constants, checked on hand-computed pixels."""

import numpy as np
import pytest

from bumpkit.maps.colour import HEAT_COLOURS, HEAT_STOPS, gray, heat, heat_ramp, luma, sepia
from bumpkit.conventions import LUMA_WEIGHTS
from bumpkit.maps.filters import apply_filters


def test_gray_uses_ntsc_weights():
    assert LUMA_WEIGHTS.tolist() == pytest.approx([0.299, 0.587, 0.114])
    px = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.2, 0.4, 0.6]], np.float32)
    np.testing.assert_allclose(luma(px), [0.299, 0.587, 0.114, 0.0598 + 0.2348 + 0.0684], atol=1e-6)
    g = gray(px)
    assert g.shape == (4, 3) and np.all(g[:, 0] == g[:, 1]) and np.all(g[:, 1] == g[:, 2])


def test_sepia_modulates_and_clamps():
    np.testing.assert_allclose(sepia(np.array([0.5, 0.5, 0.5], np.float32)), [0.6, 0.5, 0.4], atol=1e-6)
    np.testing.assert_allclose(sepia(np.array([1.0, 1.0, 1.0], np.float32)), [1.0, 1.0, 0.8], atol=1e-6)


def test_heat_ramp_stops_and_monotone_hotness():
    np.testing.assert_allclose(heat_ramp(HEAT_STOPS), HEAT_COLOURS, atol=1e-6)
    mid = 0.5 * (HEAT_STOPS[1] + HEAT_STOPS[2])
    np.testing.assert_allclose(heat_ramp(mid), 0.5 * (HEAT_COLOURS[1] + HEAT_COLOURS[2]), atol=1e-6)
    np.testing.assert_allclose(heat_ramp(np.array([-1.0, 2.0])), HEAT_COLOURS[[0, -1]])
    # black is coldest (blue dominant), white is white-hot
    np.testing.assert_allclose(heat(np.zeros(3, np.float32)), HEAT_COLOURS[0])
    np.testing.assert_allclose(heat(np.ones(3, np.float32)), [1, 1, 1], atol=1e-6)


def test_colour_ops_in_pipeline_uint8():
    img = np.array([[[255, 0, 0, 128], [10, 200, 30, 255]]], np.uint8)
    g = apply_filters(img, "gray")
    assert g.shape == img.shape
    assert g[0, 0, 0] == round(0.299 * 255) and g[0, 0, 3] == 128
    s = apply_filters(img, "sepia")
    y = (0.299 * 10 + 0.587 * 200 + 0.114 * 30) / 255
    np.testing.assert_array_equal(s[0, 1, :3], np.rint(np.clip(np.array([1.2, 1.0, 0.8]) * y, 0, 1) * 255))
    # a gray height map: gray keeps one channel, sepia/heat make RGB
    h = np.full((2, 2), 0.5, np.float32)
    assert apply_filters(h, "gray").shape == (2, 2)
    assert apply_filters(h, "sepia").shape == (2, 2, 3)
    np.testing.assert_allclose(apply_filters(h, "heat")[0, 0], heat_ramp(0.5), atol=1e-6)
