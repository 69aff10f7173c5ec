"""normals_files: the library entry behind `bumpkit normals` (read -> compute -> write),
and the wrong-kind input it warns about: a normal map given as the height."""

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.errors import InputError
from bumpkit.io.images import read_image, read_image_metadata, write_image
from bumpkit.io.mapmeta import KEY, decode_record
from bumpkit.io.normals_files import normals_files
from bumpkit.maps.normalmap import (
    NormalMapOptions,
    decode_normals,
    encode_normals,
    height_to_normal,
    height_to_normal_map,
    normal_map_share,
)

SHEET = "textures/SheetMetal002/SheetMetal002_1K-PNG_"


def test_the_library_entry_writes_what_the_array_functions_compute(fixtures_dir, tmp_path):
    src = fixtures_dir / f"{SHEET}Displacement.png"
    options = NormalMapOptions(height_range=16.7, convention="directx")
    done = normals_files(src, tmp_path / "n.png", options, bits=16)
    assert np.array_equal(read_image(tmp_path / "n.png"), height_to_normal_map(read_image(src), options, bits=16))
    record = decode_record(read_image_metadata(tmp_path / "n.png")[KEY])
    assert NormalMapOptions.from_record(record) == options == done.options
    # the max tilt is the steepest stored normal's angle from +Z
    stored = decode_normals(read_image(tmp_path / "n.png"), normalize=False)
    assert done.max_tilt_deg == pytest.approx(np.degrees(np.arccos(stored[..., 2].min())), abs=1e-3)
    assert done.warnings == [] and done.jpeg_error_deg is None


def test_normalize_chooses_the_strength_that_tilts_the_percentile(tmp_path):
    ramp = np.tile(np.arange(64, dtype=np.float32) / 64, (64, 1))  # slope 1/64 per texel everywhere
    write_image(tmp_path / "ramp.exr", ramp)
    done = normals_files(tmp_path / "ramp.exr", tmp_path / "n.exr", NormalMapOptions(edge="clamp"), bits=32,
                         normalize=(50.0, 30.0))
    assert done.options.strength == pytest.approx(np.tan(np.radians(30)) * 64, rel=1e-5)
    n = decode_normals(read_image(tmp_path / "n.exr"))
    assert np.degrees(np.arccos(n[32, 32, 2])) == pytest.approx(30.0, abs=1e-3)


def test_a_jpeg_output_reports_the_angle_it_loses(fixtures_dir, tmp_path):
    done = normals_files(fixtures_dir / f"{SHEET}Displacement.png", tmp_path / "n.jpg")
    exact = decode_normals(height_to_normal_map(read_image(fixtures_dir / f"{SHEET}Displacement.png")))
    angle = np.degrees(np.arccos(np.clip(np.sum(exact * decode_normals(read_image(tmp_path / "n.jpg")), -1), -1, 1)))
    assert done.jpeg_error_deg == pytest.approx((angle.mean(), angle.max()))
    assert 0.1 < done.jpeg_error_deg[0] < 2.0


def test_normal_map_share_tells_normal_maps_from_heights(fixtures_dir):
    assert normal_map_share(read_image(fixtures_dir / f"{SHEET}NormalGL.png")) > 0.95  # authored, 16-bit
    assert normal_map_share(read_image(fixtures_dir / f"{SHEET}Displacement.png")) == 0.0  # gray
    y, x = np.mgrid[0:64, 0:64] / 64
    h = (np.sin(2 * np.pi * x) * np.cos(2 * np.pi * 3 * y)).astype(np.float32)
    n = height_to_normal(h, height_range=20.0)
    assert normal_map_share(encode_normals(n, 8)) == 1.0
    assert normal_map_share(encode_normals(n, 32)) == 1.0
    gray_rgb = np.repeat(np.full((8, 8, 1), 201, np.uint8), 3, axis=2)  # |decoded| = 1 but gray: a height
    assert normal_map_share(gray_rgb) == 0.0
    colours = np.random.default_rng(1).integers(0, 256, (64, 64, 3), dtype=np.uint8)  # a colour image
    assert normal_map_share(colours) < 0.5


def test_a_normal_map_given_as_height_warns_and_strict_refuses(fixtures_dir, capsys, tmp_path):
    src = fixtures_dir / f"{SHEET}NormalGL.png"
    assert main(["normals", str(src), "-o", str(tmp_path / "n.png")]) == 0
    err = capsys.readouterr().err.splitlines()
    warned = [line for line in err if "looks like a normal map" in line]
    assert len(warned) == 1 and warned[0].startswith(f"bumpkit: warning: {src}: "), err
    assert main(["normals", str(src), "-o", str(tmp_path / "s.png"), "--strict"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("bumpkit: error: ") and "looks like a normal map" in err[0], err
    assert not (tmp_path / "s.png").exists()
    with pytest.raises(InputError, match="looks like a normal map"):
        normals_files(src, tmp_path / "s.png", strict=True)


def test_a_height_map_gives_no_such_warning(fixtures_dir, capsys, tmp_path):
    for name in ("Displacement", "Roughness"):
        assert main(["normals", str(fixtures_dir / f"{SHEET}{name}.png"), "-o", str(tmp_path / f"{name}.png"),
                     "--strict"]) == 0
    assert "normal map" not in capsys.readouterr().err
