"""8-bit JPEG and WebP outputs where the output name asks for them (render, filter, normals)."""

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.cli.render import over_black
from bumpkit.errors import OutputError
from bumpkit.io.images import read_image, write_image
from bumpkit.maps.normalmap import decode_normals
from bumpkit.mesh import meshgen
from bumpkit.mesh.model import Primitive
from bumpkit.io.obj import write_obj


def _smooth_rgb(h=48, w=64):
    y, x = np.mgrid[0:h, 0:w]
    return np.stack([x * 255 // (w - 1), y * 255 // (h - 1), (x + y) * 255 // (w + h - 2)],
                    axis=-1).astype(np.uint8)


def test_webp_is_lossless_and_keeps_alpha(tmp_path):
    rng = np.random.default_rng(1)
    rgba = rng.integers(0, 256, (20, 30, 4), dtype=np.uint8)
    rgba[::3, ::3, 3] = 0  # colour under transparent pixels is kept too
    write_image(tmp_path / "a.webp", rgba)
    np.testing.assert_array_equal(read_image(tmp_path / "a.webp"), rgba)


def test_jpeg_is_close_on_smooth_content(tmp_path):
    rgb = _smooth_rgb()
    write_image(tmp_path / "a.jpg", rgb)
    back = read_image(tmp_path / "a.jpg")
    assert back.shape == rgb.shape and back.dtype == np.uint8
    assert np.abs(back.astype(int) - rgb).mean() < 1.0


@pytest.mark.parametrize("name, array, message", [
    ("a.jpg", np.zeros((4, 4, 4), np.uint8), "JPEG has no alpha channel"),
    ("a.jpg", np.zeros((4, 4, 3), np.uint16), "8-bit samples"),
    ("a.webp", np.zeros((4, 4), np.float32), "float images are written as .exr or .tif"),
    ("a.webp", np.zeros((4, 4, 2), np.uint8), r"not gray\+alpha"),
])
def test_what_jpeg_and_webp_cannot_hold_is_refused(tmp_path, name, array, message):
    with pytest.raises(OutputError, match=message):
        write_image(tmp_path / name, array)
    assert not (tmp_path / name).exists()


def test_filter_writes_the_named_format(tmp_path, capsys):
    src = tmp_path / "c.png"
    write_image(src, _smooth_rgb())
    for name in ("o.png", "o.webp", "o.jpg"):
        assert main(["filter", str(src), "--op", "sepia", "-o", str(tmp_path / name)]) == 0
    png = read_image(tmp_path / "o.png")
    np.testing.assert_array_equal(read_image(tmp_path / "o.webp"), png)
    assert np.abs(read_image(tmp_path / "o.jpg").astype(int) - png).mean() < 1.0
    write_image(tmp_path / "h16.png", np.zeros((4, 4), np.uint16))
    assert main(["filter", str(tmp_path / "h16.png"), "--op", "blur", "-o", str(tmp_path / "h.jpg")]) == 1
    assert "8-bit samples" in capsys.readouterr().err and not (tmp_path / "h.jpg").exists()


def test_normals_webp_exact_and_jpeg_with_its_error_measured(tmp_path, capsys):
    y, x = np.mgrid[0:64, 0:64]
    write_image(tmp_path / "h.png", (np.sin(x / 5.0) * np.cos(y / 7.0) * 30000 + 32768).astype(np.uint16))
    for name in ("n.png", "n.webp", "n.jpg"):
        assert main(["normals", str(tmp_path / "h.png"), "-o", str(tmp_path / name), "--strength", "40"]) == 0
    err = capsys.readouterr().err
    np.testing.assert_array_equal(read_image(tmp_path / "n.webp"), read_image(tmp_path / "n.png"))
    (warning,) = [line for line in err.splitlines() if line.startswith("bumpkit: warning: ")]
    assert "n.jpg: JPEG is lossy" in warning
    mean, worst = map(float, __import__("re").search(r"off by ([0-9.]+) deg on average, ([0-9.]+) at most",
                                                      warning).groups())
    exact = decode_normals(read_image(tmp_path / "n.png"))
    stored = decode_normals(read_image(tmp_path / "n.jpg"))
    angle = np.degrees(np.arccos(np.clip(np.sum(exact * stored, axis=-1), -1, 1)))
    assert abs(angle.mean() - mean) < 0.01 and abs(angle.max() - worst) < 0.1
    # 16-bit and the height in alpha do not fit: refused before any work
    assert main(["normals", str(tmp_path / "h.png"), "-o", str(tmp_path / "x.jpg"), "--bits", "16"]) == 1
    assert "8-bit samples" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["normals", str(tmp_path / "h.png"), "-o", str(tmp_path / "x.jpg"), "--alpha", "height"])
    assert not (tmp_path / "x.jpg").exists()


@pytest.fixture(scope="module")
def sphere(tmp_path_factory):
    pos, nrm, uv, tri = meshgen.uv_sphere(16, 32)
    path = tmp_path_factory.mktemp("mesh") / "s.obj"
    write_obj(path, [Primitive(positions=pos, triangles=tri.astype(np.int32), normals=nrm, uvs=uv)])
    return path


def test_render_webp_is_the_png_and_jpeg_is_it_over_black(sphere, tmp_path, capsys):
    base = ["render", str(sphere), "--size", "64", "--view", "front"]
    for name in ("r.png", "r.webp", "r.jpg"):
        assert main([*base, "-o", str(tmp_path / name)]) == 0, capsys.readouterr().err
    png = read_image(tmp_path / "r.png")
    assert png.shape[2] == 4 and (png[..., 3] == 0).any()  # a background to flatten
    np.testing.assert_array_equal(read_image(tmp_path / "r.webp"), png)
    jpg = read_image(tmp_path / "r.jpg")
    assert jpg.shape == png.shape[:2] + (3,)
    assert np.abs(jpg.astype(int) - over_black(png)).mean() < 1.5
    assert jpg[png[..., 3] == 0].max() < 16  # the background is black, not the cleared colour
    assert main([*base, "-o", str(tmp_path / "x.jpg"), "--bits", "16"]) == 1
    assert "holds 8 bits" in capsys.readouterr().err


def test_over_black_is_linear_light_compositing():
    half = np.array([[[255, 255, 255, 128]]], np.uint8)  # white at 50% coverage
    # linear 0.502 -> sRGB 0.736, not the 0.5 an sRGB-space multiply gives
    assert over_black(half)[0, 0].tolist() == [188, 188, 188]
    assert over_black(np.array([[[10, 20, 30, 255]]], np.uint8))[0, 0].tolist() == [10, 20, 30]
