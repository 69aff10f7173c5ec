"""``bumpkit maps`` on the command line: what it writes is the library's, and wrong image kinds are refused."""

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.io.images import read_image, write_image
from bumpkit.maps import curvature as C
from bumpkit.maps.normalmap import decode_normals, encode_normals, height_to_normal

SHEET = "textures/SheetMetal002/SheetMetal002_1K-PNG_"


@pytest.fixture
def sheet(fixtures_dir):
    return {k: fixtures_dir / (SHEET + f"{k}.png") for k in ("NormalGL", "NormalDX", "Displacement", "Roughness")}


def one_error_line(capsys, *words):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("bumpkit: error:"), err
    assert "Traceback" not in err[0]
    for w in words:
        assert w in err[0], err[0]


def test_make_from_the_gl_and_dx_maps_agrees(sheet, tmp_path, capsys):
    for name, conv in (("NormalGL", "opengl"), ("NormalDX", "directx")):
        assert main(["maps", str(sheet[name]), "--make", "curvature,cavity,edge", "--convention", conv,
                     "--curvature-range", "0.2", "-o", str(tmp_path)]) == 0
    gl = read_image(tmp_path / (SHEET.split("/")[-1] + "NormalGL_curvature.png")).astype(int)
    dx = read_image(tmp_path / (SHEET.split("/")[-1] + "NormalDX_curvature.png")).astype(int)
    assert np.abs(gl - dx).mean() < 0.05 and np.abs(gl - dx).max() <= 2  # the two files differ by rounding
    assert "normal map; opengl" in capsys.readouterr().err


def test_make_writes_the_library_maps(tmp_path, capsys):
    y, x = np.mgrid[0:64, 0:64]
    h = (0.5 + 0.25 * np.sin(2 * np.pi * x / 32) * np.cos(2 * np.pi * y / 16)).astype(np.float32)
    write_image(tmp_path / "h.exr", h)
    assert main(["maps", str(tmp_path / "h.exr"), "--make", "curvature,ao", "--height-range", "8",
                 "--ao-radius", "6", "--bits", "32", "--curvature-range", "0.5", "-o", str(tmp_path / "out")]) == 0
    H = C.height_curvature(h, height_range=8.0)
    np.testing.assert_allclose(read_image(tmp_path / "out" / "h_curvature.exr"), C.curvature_map(H, 0.5), atol=1e-6)
    from bumpkit.maps.height_ao import height_ao
    np.testing.assert_array_equal(read_image(tmp_path / "out" / "h_ao.exr"), height_ao(h, height_range=8.0, radius=6))
    assert "height map" in capsys.readouterr().err
    # the outputs exist now: refused without --force, before any work
    assert main(["maps", str(tmp_path / "h.exr"), "--make", "ao", "--bits", "32", "-o", str(tmp_path / "out")]) == 1
    one_error_line(capsys, "output exists", "--force")


def test_ao_of_a_normal_map_is_the_ao_of_its_height(tmp_path):
    y, x = np.mgrid[0:64, 0:64]
    h = (np.sin(2 * np.pi * x / 32) * np.cos(2 * np.pi * y / 32)).astype(np.float64) * 4
    write_image(tmp_path / "n.png", encode_normals(height_to_normal(h), 16))
    write_image(tmp_path / "h.exr", h.astype(np.float32))
    assert main(["maps", str(tmp_path / "n.png"), "--make", "ao", "--bits", "32", "-o", str(tmp_path)]) == 0
    assert main(["maps", str(tmp_path / "h.exr"), "--make", "ao", "--bits", "32", "-o", str(tmp_path)]) == 0
    a, b = read_image(tmp_path / "n_ao.exr"), read_image(tmp_path / "h_ao.exr")
    assert b.min() < 0.9
    assert np.abs(a - b).max() < 0.01  # integrated back exactly up to 16-bit rounding


def wrong_kind_cases(sheet, tmp_path):
    nan = np.full((16, 16, 3), 0.5, np.float32)
    nan[3, 3, 1] = np.nan
    import OpenEXR
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                 {"RGB": nan}).write(str(tmp_path / "nan.exr"))
    gray_rgb = tmp_path / "gray_rgb.png"
    write_image(gray_rgb, np.dstack([read_image(sheet["Displacement"])] * 3))
    out = str(tmp_path / "o.png")
    return [
        (["maps", "flip-green", str(sheet["Displacement"]), "-o", out], "1-channel"),
        (["maps", "renormalize", str(sheet["Displacement"]), "-o", out], "1-channel"),
        (["maps", "resize", str(gray_rgb), "--size", "64", "-o", out], "gray (height?) map stored as RGB"),
        (["maps", "blend", str(sheet["NormalGL"]), str(sheet["Displacement"]), "-o", out], "1-channel"),
        (["maps", "renormalize", str(gray_rgb), "-o", out], "looks like a height map"),
        (["maps", str(sheet["NormalGL"]), "--source", "height", "-o", str(tmp_path)], "a normal map where a height"),
        (["maps", str(sheet["Displacement"]), "--source", "normal", "-o", str(tmp_path)], "1-channel"),
        (["maps", str(sheet["NormalGL"]), "--height-range", "2", "-o", str(tmp_path)], "--source height"),
        (["maps", "pack-orm", str(sheet["NormalGL"]), "-", "-", "-o", out], "3-channel colour image"),
        (["maps", "split-orm", str(sheet["Roughness"]), "-o", str(tmp_path)], "1 channel"),
        (["maps", "flip-green", str(tmp_path / "nan.exr"), "-o", out], "NaN"),
        (["maps", str(tmp_path / "nan.exr"), "-o", str(tmp_path)], "NaN"),
    ]


def test_wrong_image_kinds_are_refused_in_one_line(sheet, tmp_path, capsys):
    for argv, words in wrong_kind_cases(sheet, tmp_path):
        assert main(argv) == 1, argv
        one_error_line(capsys, words)
    assert not (tmp_path / "o.png").exists()


def test_pack_split_flip_and_usage(sheet, tmp_path, capsys):
    orm = tmp_path / "orm.png"
    assert main(["maps", "pack-orm", "-", str(sheet["Roughness"]), "-", "--metallic-factor", "0", "-o", str(orm)]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "no occlusion map" in err and "no metallic map" in err
    rough = read_image(sheet["Roughness"])
    img = read_image(orm)
    np.testing.assert_array_equal(img[..., 1], rough)
    assert np.all(img[..., 0] == np.iinfo(img.dtype).max) and np.all(img[..., 2] == 0)
    assert main(["maps", "split-orm", str(orm), "-o", str(tmp_path)]) == 0
    np.testing.assert_array_equal(read_image(tmp_path / "orm_roughness.png"), rough)
    assert main(["maps", "flip-green", str(sheet["NormalGL"]), "-o", str(tmp_path / "dx.png")]) == 0
    assert np.abs(read_image(tmp_path / "dx.png").astype(int) - read_image(sheet["NormalDX"])).max() <= 1
    with pytest.raises(SystemExit) as exc:
        main(["maps", "blend", str(sheet["NormalGL"]), "-o", str(tmp_path / "b.png")])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["maps", "pack-orm", "-", "-", "-", "-o", str(tmp_path / "x.png")])
    assert exc.value.code == 2


def test_blend_and_tileable_write_the_library_result(sheet, tmp_path, capsys):
    from bumpkit.maps.detail_blend import blend_normals
    gl = read_image(sheet["NormalGL"])
    small = gl[::8, ::8]
    write_image(tmp_path / "d.png", small)
    assert main(["maps", "blend", str(sheet["NormalGL"]), str(tmp_path / "d.png"), "--detail-scale", "2",
                 "--method", "whiteout", "-o", str(tmp_path / "b.png")]) == 0
    want = encode_normals(blend_normals(decode_normals(gl), decode_normals(small), method="whiteout",
                                        detail_scale=2), 16)
    np.testing.assert_array_equal(read_image(tmp_path / "b.png"), want)
    assert main(["maps", "tileable", str(sheet["Roughness"]), "-o", str(tmp_path / "t.png")]) == 0
    err = capsys.readouterr().err
    assert "seam energy" in err
    from bumpkit.maps.tileable import seam_energy
    seam, inner = seam_energy(read_image(tmp_path / "t.png") / 65535.0)
    assert seam <= 1.5 * inner


def test_maps_is_a_batch_operation(sheet, tmp_path):
    from bumpkit.cli.batch_ops import CliOperations

    ops = CliOperations()
    prep = ops.prepare("maps", sheet["Displacement"], tmp_path / "m", {"make": "ao,cavity", "height-range": 0.02})
    assert [p.name for p in prep.outputs] == [SHEET.split("/")[-1] + "Displacement_ao.png",
                                             SHEET.split("/")[-1] + "Displacement_cavity.png"]
    status, text, _warnings = ops.run(prep.argv)
    assert status == 0, text
    assert all(p.exists() for p in prep.outputs)


def fbm(n=256, seed=0):
    """Isotropic fBm-like relief (power-law spectrum), tileable."""
    rng = np.random.default_rng(seed)
    f = np.hypot(np.fft.fftfreq(n)[:, None], np.fft.fftfreq(n)[None, :])
    f[0, 0] = 1
    spec = (rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))) / f ** 1.8
    spec[0, 0] = 0
    h = np.fft.ifft2(spec).real
    return (h - h.min()) / (h.max() - h.min())


def detect(capsys, path):
    assert main(["maps", "detect", str(path)]) == 0
    out = capsys.readouterr()
    return out.out.strip(), out.err


def test_detect_every_fixture_set_and_synthetic_maps(fixtures_dir, tmp_path, capsys):
    sets = sorted(fixtures_dir.glob("textures/**/*_NormalGL.png"))
    assert sets
    for gl in sets:
        assert detect(capsys, gl)[0] == "opengl"
        assert detect(capsys, gl.with_name(gl.name.replace("NormalGL", "NormalDX")))[0] == "directx"
    h = fbm()
    for conv in ("opengl", "directx"):
        write_image(tmp_path / f"{conv}.png", encode_normals(height_to_normal(h, height_range=40, convention=conv), 16))
        assert detect(capsys, tmp_path / f"{conv}.png")[0] == conv
    x = np.arange(256)
    ridges = np.tile(np.sin(2 * np.pi * x / 32) + 0.3 * np.sin(2 * np.pi * x / 7), (256, 1))
    write_image(tmp_path / "ridges.png", encode_normals(height_to_normal(ridges, height_range=4), 16))
    verdict, err = detect(capsys, tmp_path / "ridges.png")
    assert verdict == "cannot tell" and "one texture axis" in err


def test_detect_warns_when_the_record_disagrees(tmp_path, capsys):
    h = fbm(128, seed=3)
    assert main(["normals", "--height-range", "40", "--bits", "16", "-o", str(tmp_path / "n.png"),
                 _write_height(tmp_path, h)]) == 0
    capsys.readouterr()
    from bumpkit.maps.normal_utils import flip_green
    write_image(tmp_path / "lie.png", flip_green(read_image(tmp_path / "n.png")),
                metadata={"bumpkit:normals": '{"convention":"opengl","version":1}'})
    verdict, err = detect(capsys, tmp_path / "lie.png")
    assert verdict == "directx" and "record says opengl" in err


def _write_height(tmp_path, h) -> str:
    write_image(tmp_path / "h.png", np.floor(h * 65535 + 0.5).astype(np.uint16))
    return str(tmp_path / "h.png")
