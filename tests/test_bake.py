"""Baking a procedural pattern over a UV atlas: the texture at a vertex's UV is the pattern at its position."""

import numpy as np
import pytest
from render_helpers_course import gl_context

from bumpkit.bake.padding import pad_map
from bumpkit.bake.pattern_atlas import bake_pattern, sample_bilinear
from bumpkit.errors import InputError
from bumpkit.maps.patterns import PATTERNS, evaluate
from bumpkit.mesh.meshgen import uv_sphere


def stable(pattern, v, eps):
    """True where the pattern is constant over a disc of radius eps around v (all directions)."""
    c = evaluate(pattern, v)
    ok = np.ones(len(v), bool)
    directions = np.random.default_rng(0).normal(size=(64, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    for r in (eps / 3, 2 * eps / 3, eps):
        for d in directions:
            ok &= np.abs(evaluate(pattern, v + r * d) - c).max(axis=1) < 1e-4
    return ok


@pytest.mark.parametrize("pattern", PATTERNS)
def test_bake_round_trip_on_sphere(pattern):
    ctx = gl_context()
    pos, _, uv, tri = uv_sphere(24, 48)
    result = bake_pattern(pos, uv, tri, pattern, size=256, ctx=ctx)
    assert result.image.shape == (256, 256, 3) and result.image.dtype == np.uint8
    assert ctx.error == "GL_NO_ERROR"
    # one texel is 2 pi / 256 ~ 0.025 object units along the equator; stay 3 texels from pattern edges
    # with GL_REPEAT the rows at v = 0 and v = 1 (this sphere's poles) blend into each other: a
    # property of the mesh's layout, not of the bake, so the poles are left out
    keep = stable(pattern, pos, 0.08) & (uv[:, 1] > 0) & (uv[:, 1] < 1)
    assert keep.sum() > 100
    got = sample_bilinear(result.image, uv[keep]) / 255.0
    expected = evaluate(pattern, pos[keep])
    err = np.abs(got - expected).max()
    assert err <= 1.5 / 255, f"{pattern}: {err * 255:.2f}/255"
    # vertices on the seam (u = 0 and u = 1) sit on chart borders: their bilinear footprint
    # reaches across the texture's edge (the checker's edges run along the seam plane y = 0)
    border = keep & ((uv[:, 0] == 0) | (uv[:, 0] == 1))
    assert border.sum() >= 8 or pattern == "checker"


def test_padding_is_what_makes_borders_right():
    ctx = gl_context()
    pos, _, uv, tri = uv_sphere(24, 48)
    # scale the charts into the middle of the texture so the border texels have empty neighbours
    uv_small = 0.25 + 0.5 * uv
    bare = bake_pattern(pos, uv_small, tri, "bands", size=128, padding=0, ctx=ctx)
    padded = bake_pattern(pos, uv_small, tri, "bands", size=128, padding=4, ctx=ctx)
    keep = stable("bands", pos, 0.15) & (uv[:, 1] > 0) & (uv[:, 1] < 1) & ((uv[:, 0] == 0) | (uv[:, 0] == 1))
    expected = evaluate("bands", pos[keep])
    err_bare = np.abs(sample_bilinear(bare.image, uv_small[keep]) / 255 - expected).max()
    err_padded = np.abs(sample_bilinear(padded.image, uv_small[keep]) / 255 - expected).max()
    assert err_bare > 0.2          # the empty background bleeds in at the chart border
    assert err_padded <= 1.5 / 255


def test_padding_grows_rings():
    img = np.zeros((9, 9, 1), np.float32)
    cov = np.zeros((9, 9), bool)
    img[4, 4] = 1.0
    cov[4, 4] = True
    out = pad_map(img, cov, 2)
    np.testing.assert_array_equal(out[2:7, 2:7, 0], 1.0)  # two 8-connected rings
    assert out[..., 0].sum() == 25
    # a filled texel takes the colour of the nearest chart texel, across the texture's edge too
    img2 = np.zeros((1, 6, 1), np.float32)
    img2[0, 0], img2[0, 3] = 0.2, 0.6
    cov2 = np.array([[True, False, False, True, False, False]])
    out2 = pad_map(img2, cov2, 1)
    np.testing.assert_allclose(out2[0, :, 0], [0.2, 0.2, 0.6, 0.6, 0.6, 0.2])


def test_bad_bake_input():
    pos, _, uv, tri = uv_sphere(4, 8)
    with pytest.raises(InputError, match="no texture coordinates"):
        bake_pattern(pos, None, tri, "star")
    with pytest.raises(InputError, match="unit tiles"):
        bake_pattern(pos, uv * 10, tri, "star")
    with pytest.raises(InputError, match="bake size"):
        bake_pattern(pos, uv, tri, "star", size=0)
    with pytest.raises(InputError, match="unknown procedural pattern"):
        bake_pattern(pos, uv, tri, "plaid")


def test_uvs_outside_unit_square_wrap():
    ctx = gl_context()
    pos, _, uv, tri = uv_sphere(24, 48)
    ref = bake_pattern(pos, uv, tri, "star", size=128, ctx=ctx)
    shifted = bake_pattern(pos, uv + np.float32([1.0, -1.0]), tri, "star", size=128, ctx=ctx)
    # whole-tile shifts land on the same texels (a repeat sampler cannot tell them apart)
    np.testing.assert_array_equal(shifted.image, ref.image)
    half = bake_pattern(pos, uv + np.float32([0.5, 0.0]), tri, "star", size=128, ctx=ctx)
    np.testing.assert_array_equal(half.image, np.roll(ref.image, 64, axis=1))


def test_center_moves_the_pattern_with_the_mesh():
    ctx = gl_context()
    pos, _, uv, tri = uv_sphere(24, 48)
    ref = bake_pattern(pos, uv, tri, "beachball", size=128, ctx=ctx)
    moved = pos + np.float32([3.0, -1.0, 0.5])
    off = bake_pattern(moved, uv, tri, "beachball", size=128, ctx=ctx)              # the course's V
    centred = bake_pattern(moved, uv, tri, "beachball", size=128, center=True, ctx=ctx)
    assert np.abs(centred.image.astype(int) - ref.image.astype(int)).max() <= 1
    assert np.abs(off.image.astype(int) - ref.image.astype(int)).max() > 100
