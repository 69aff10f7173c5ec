"""The course's procedural patterns in numpy, against values worked out by hand from its GLSL."""

import numpy as np
import pytest

from bumpkit.errors import InputError
from bumpkit.maps.patterns import PATTERNS, evaluate, glsl_mod, glsl_smoothstep


def at(pattern, *v):
    return evaluate(pattern, np.array(v, np.float32))


def test_glsl_builtins():
    np.testing.assert_allclose(glsl_mod(np.float32(-0.5), 2.0), 1.5)  # GLSL mod, not fmod
    np.testing.assert_allclose(glsl_smoothstep(0.0, 0.005, np.array([-1, 0.0025, 1.0])), [0, 0.5, 1])


def test_bands_on_z():
    # z = 0 -> (1 * 8) / 2 = 4, mod 2 = 0 -> off (black); z = 0.3 -> 5.2 -> 1.2 -> on (white)
    np.testing.assert_array_equal(at("bands", 1, 0, 0), [0, 0, 0])
    np.testing.assert_array_equal(at("bands", np.sqrt(1 - 0.09), 0, 0.3), [1, 1, 1])
    # scale-invariant: V is normalised first
    np.testing.assert_array_equal(at("bands", 0, 0, 7.0), at("bands", 0, 0, 1.0))
    # numSquaresPerSide = 8: z in [-1, 1] maps to [0, 8], one band per unit -> 8 bands, 7 boundaries
    z = np.linspace(-0.999, 0.999, 4001, dtype=np.float32)
    v = np.stack([np.sqrt(1 - z * z), np.zeros_like(z), z], -1)
    assert np.count_nonzero(np.diff(evaluate("bands", v)[:, 0])) == 7


def test_checker_three_way_xor():
    # (0.6, 0, 0.8): x -> 6.4 mod 2 = 0.4 -> 0; y -> 4 -> 0; z -> 7.2 -> 1.2 -> 1: one on -> white
    np.testing.assert_array_equal(at("checker", 0.6, 0, 0.8), [1, 1, 1])
    # (0.3, 0, 0.954): x -> 5.2 -> 1; y -> 0; z -> 7.8 -> 1: two on -> black
    np.testing.assert_array_equal(at("checker", 0.3, 0, 0.954), [0, 0, 0])


def test_beachball_gores_and_caps():
    np.testing.assert_allclose(at("beachball", 0, 1, 0), [1, 1, 1])      # white cap (|y| > 0.97)
    np.testing.assert_allclose(at("beachball", 0, -1, 0), [1, 1, 1])
    np.testing.assert_allclose(at("beachball", 1, 0, 1), [1, 1, 0], atol=1e-3)  # red + green
    np.testing.assert_allclose(at("beachball", 0, 0, -1), [0, 0, 1])     # south: blue
    np.testing.assert_allclose(at("beachball", -1, 0, -1), at("beachball", 1, 0, 1))  # mirrored
    # smooth edge: halfway through the 0.005 tolerance of the cap
    y = 1 - 0.03 + 0.0025
    c = at("beachball", np.sqrt(1 - y * y), y, 0)
    assert 0.3 < c[1] < 0.7 or 0.3 < c[0] < 0.7


def test_star_and_stripe():
    np.testing.assert_allclose(at("star", 0, 0, 1), [0.6, 0, 0])          # inside the star: red
    np.testing.assert_allclose(at("star", 1, 0, 0.8), [0.6, 0.5, 0])      # outside: yellow
    np.testing.assert_allclose(at("star", 1, 0, 0), [0, 0.3, 0.6])        # |z| < 0.4: blue stripe


def test_bad_pattern_and_shape():
    with pytest.raises(InputError, match="unknown procedural pattern 'stripes'"):
        evaluate("stripes", np.ones(3))
    with pytest.raises(InputError, match="shape"):
        evaluate("star", np.ones((4, 2)))


@pytest.mark.parametrize("pattern", PATTERNS)
def test_patterns_in_unit_range(pattern):
    v = np.random.default_rng(1).normal(size=(2000, 3)).astype(np.float32)
    c = evaluate(pattern, v)
    assert c.shape == (2000, 3) and c.dtype == np.float32
    assert c.min() >= 0 and c.max() <= 1.0 + 1e-6
