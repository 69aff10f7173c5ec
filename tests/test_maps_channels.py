"""ORM packing (glTF: R occlusion, G roughness, B metallic) and the normal-map utilities."""

import numpy as np
import pytest

from bumpkit.errors import InputError
from bumpkit.io.images import read_image
from bumpkit.maps import channels, image_kinds, normal_utils
from bumpkit.maps.normalmap import decode_normals, encode_normals, height_to_normal

SHEET = "textures/SheetMetal002/SheetMetal002_1K-PNG_"


def test_pack_and_split_orm():
    rng = np.random.default_rng(1)
    ao, rough = rng.random((6, 5)), rng.random((6, 5))
    orm, filled = channels.pack_orm(ao, rough, None, fill={"metallic": 0.25})
    assert filled == ["metallic"]
    np.testing.assert_array_equal(orm[..., 0], ao.astype(np.float32))
    np.testing.assert_array_equal(orm[..., 1], rough.astype(np.float32))
    assert np.all(orm[..., 2] == 0.25)
    parts = channels.split_orm(orm)
    np.testing.assert_array_equal(parts["roughness"], orm[..., 1])
    with pytest.raises(InputError, match="differ in size"):
        channels.pack_orm(ao, rough[:5])
    with pytest.raises(InputError, match="channel"):
        channels.split_orm(ao)


def test_flip_green_turns_the_opengl_map_into_the_directx_one(fixtures_dir):
    gl = read_image(fixtures_dir / (SHEET + "NormalGL.png"))
    dx = read_image(fixtures_dir / (SHEET + "NormalDX.png"))
    flipped = normal_utils.flip_green(gl)
    assert np.abs(flipped.astype(int) - dx).max() <= 1  # the set's two files differ by rounding only
    np.testing.assert_array_equal(normal_utils.flip_green(flipped), gl)
    n = decode_normals(gl, normalize=False)
    np.testing.assert_allclose(decode_normals(flipped, normalize=False), n * [1, -1, 1], atol=1e-6)


def test_checks_count_each_defect():
    img = encode_normals(height_to_normal(np.zeros((10, 10), np.float32)))
    img[0, 0] = (128, 128, 0)  # z < 0
    img[0, 1] = (255, 255, 200)  # |xy| > 1
    img[0, 2] = (128, 128, 128)  # (almost) zero vector
    c = normal_utils.normal_checks(img)
    assert (c.below_surface, c.xy_over_one, c.zero, c.looks_like_height) == (1, 1, 1, False)
    n = normal_utils.renormalize(img)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1, atol=1e-6)
    assert n[0, 2].tolist() == [0, 0, 1] and n[0, 0, 2] >= 0


def test_a_height_map_is_not_a_normal_map_and_the_reverse(fixtures_dir):
    height = read_image(fixtures_dir / (SHEET + "Displacement.png"))
    gl = read_image(fixtures_dir / (SHEET + "NormalGL.png"))
    for bad in (height, np.dstack([height] * 3)):
        with pytest.raises(InputError, match="height|channel"):
            image_kinds.check_normal_map(bad, "h.png")
    assert normal_utils.normal_checks(np.dstack([height] * 3)).looks_like_height
    with pytest.raises(InputError, match="a normal map where a height map"):
        image_kinds.check_height_map(gl, "n.png")
    image_kinds.check_normal_map(gl, "n.png")
    image_kinds.check_height_map(np.dstack([height] * 3), "h.png")  # a gray map stored as RGB is a height


def test_resize_keeps_unit_vectors_and_a_constant_tilt():
    x = np.tile(np.arange(64, dtype=np.float64) * 0.3, (48, 1))  # a ramp: one normal everywhere
    n = height_to_normal(x, edge="clamp")
    small = normal_utils.resize_normals(n, (12, 16), edge="clamp")
    assert small.shape == (12, 16, 3)
    np.testing.assert_allclose(small[2:-2, 2:-2], np.broadcast_to(n[10, 10], (8, 12, 3)), atol=1e-6)
    big = normal_utils.resize_normals(decode_normals(encode_normals(n)), (96, 128))
    np.testing.assert_allclose(np.linalg.norm(big, axis=-1), 1, atol=1e-6)


def test_a_colour_image_is_not_a_normal_map():
    rgb = np.random.default_rng(2).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    with pytest.raises(InputError, match="not a normal map"):
        image_kinds.check_normal_map(rgb, "c.png")
    image_kinds.check_height_map(rgb, "c.png")  # its luma is a height
    with pytest.raises(InputError, match="3-channel colour image"):
        image_kinds.check_gray(rgb, "c.png")
