"""``bumpkit render``'s pbr flags: the look chosen, --env, --tonemap/--exposure, --turntable, bad environments."""

from __future__ import annotations

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.io.hdr import encode_radiance, read_hdr_image
from bumpkit.io.images import read_image

pytestmark = pytest.mark.usefixtures("ctx")


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("BUMPKIT_CACHE_DIR", str(tmp_path / "cache"))


@pytest.fixture
def spot(fixtures_dir):
    return str(fixtures_dir / "meshes/spot_triangulated.obj")


def run(args, capsys):
    status = main([str(a) for a in args])
    return status, capsys.readouterr().err


def test_untextured_mesh_does_not_clip_and_says_its_exposure(tmp_path, spot, capsys):
    out = tmp_path / "spot.png"
    status, err = run(["render", spot, "--shading", "pbr", "--size", "128", "-o", out], capsys)
    assert status == 0 and "pbr look" in err and "exposure EV" in err and "auto" in err
    image = read_image(out)
    covered = image[..., 3] == 255
    white = (image[..., :3] >= 254).all(axis=-1) & covered
    assert covered.mean() > 0.1 and white.sum() / covered.sum() < 0.01


def test_gltf_metallic_roughness_defaults_to_pbr(tmp_path, fixtures_dir, capsys):
    out = tmp_path / "glb.png"
    status, err = run(["render", fixtures_dir / "gltf/NormalTangentMirrorTest.glb", "--size", "64",
                       "--view", "front", "--tonemap", "aces", "--exposure", "0", "-o", out], capsys)
    assert status == 0 and "pbr look" in err and "tonemap aces" in err and "EV +0.00 (given)" in err
    status, err = run(["render", fixtures_dir / "gltf/NormalTangentMirrorTest.glb", "--size", "64",
                       "--shading", "standard", "-o", tmp_path / "std.png"], capsys)
    assert status == 0 and "pbr look" not in err


def test_turntable_sheet_and_animations(tmp_path, spot, capsys):
    from PIL import Image

    sheet = tmp_path / "turn.png"
    assert run(["render", spot, "--shading", "pbr", "--size", "32", "--turntable", "4", "-o", sheet], capsys)[0] == 0
    frames = read_image(sheet)
    assert frames.shape == (32, 128, 4)
    views = [frames[:, 32 * i:32 * (i + 1)] for i in range(4)]
    assert not np.array_equal(views[0], views[1])  # the views differ: the mesh turned
    for suffix in (".gif", ".webp"):
        out = tmp_path / f"turn{suffix}"
        assert run(["render", spot, "--shading", "pbr", "--size", "32", "--turntable", "4", "-o", out],
                   capsys)[0] == 0
        with Image.open(out) as im:
            assert im.n_frames == 4 and im.size == (32, 32)


def test_env_file_lights_the_mesh(tmp_path, spot, capsys):
    env = tmp_path / "red.hdr"
    env.write_bytes(encode_radiance(np.tile(np.array([1.0, 0.1, 0.1], np.float32), (16, 32, 1))))
    assert np.allclose(read_hdr_image(env), (1.0, 0.1, 0.1), atol=1 / 128)  # RGBE: 8-bit mantissas
    out = tmp_path / "red.png"
    status, err = run(["render", spot, "--env", env, "--size", "48", "--exposure", "0", "-o", out], capsys)
    assert status == 0 and f"env {env}" in err
    image = read_image(out)
    lit = image[image[..., 3] == 255][:, :3].astype(float)
    assert lit[:, 0].mean() > 2 * lit[:, 1].mean()  # lit red


def _bad_env(tmp_path, kind):
    path = tmp_path / ("bad.exr" if kind == "nan" else "bad.hdr")
    if kind == "text":
        path.write_text("this is not an image\n")
    elif kind == "truncated":
        path.write_bytes(encode_radiance(np.random.default_rng(0).random((16, 32, 3), np.float32) * 5)[:60])
    elif kind == "huge":
        path.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 200000\n" + bytes(64))
    elif kind == "square":
        path.write_bytes(encode_radiance(np.ones((16, 16, 3), np.float32)))
    elif kind == "nan":
        import OpenEXR

        pixels = np.ones((8, 16, 3), np.float32)
        pixels[2, 3] = np.nan
        OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                     {"RGB": pixels}).write(str(path))
    return path


@pytest.mark.parametrize("kind, message", [
    ("text", "not a Radiance HDR"), ("truncated", "corrupt"), ("huge", "over the limit"),
    ("square", "equirectangular"), ("nan", "NaN"),
])
def test_bad_environment_is_one_line(tmp_path, spot, capsys, kind, message):
    env = _bad_env(tmp_path, kind)
    status, err = run(["render", spot, "--env", env, "--size", "32", "-o", tmp_path / "x.png"], capsys)
    assert status != 0 and message in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("args, flag, words", [
    (["--shading", "standard", "--exposure", "1"], "--exposure", "pbr look"),
    (["--shading", "cel", "--env", "sky.hdr"], "--env", "pbr look"),
    (["--view", "front", "--view", "iso", "--turntable", "3"], "--turntable", "one --view"),
])
def test_pbr_flags_refused_with_another_look(tmp_path, spot, capsys, args, flag, words):
    with pytest.raises(SystemExit) as exit_info:
        main(["render", spot, *args, "-o", str(tmp_path / "x.png")])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and flag in err and words in err and err.count("\n") == 1
