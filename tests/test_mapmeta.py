"""The record of a normal map's options: one schema (NormalMapOptions.to_record /
from_record), every field range-checked on read, and a crafted record ignored with one
warning by the commands that read it (verify, tangents) instead of an internal error."""

import json
import warnings

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.errors import InputError
from bumpkit.io.gltf_read import read_gltf
from bumpkit.io.images import read_image, read_image_metadata, write_image
from bumpkit.io.mapmeta import KEY, decode_record, read_record, record_metadata
from bumpkit.maps.normalmap import (
    NormalMapOptions,
    height_to_normal,
    height_to_normal_map,
    slope_scale,
)

SHEET = "textures/SheetMetal002/SheetMetal002_1K-PNG_"


def test_a_record_round_trips_the_options_it_was_made_with(tmp_path):
    options = NormalMapOptions(kernel="sobel", height_range=0.02, texture_size=2.0, strength=-1.5,
                               edge="reflect", convention="directx", invert=True, blur=1.25)
    record = options.to_record(width=512, height=256, channel="g", prefilter=["blur", "erode"], alpha="height")
    write_image(tmp_path / "n.png", np.full((4, 4, 3), 128, np.uint8), metadata=record_metadata(record))
    back = decode_record(read_image_metadata(tmp_path / "n.png")[KEY])
    assert back == {**record, "version": 1} and back["prefilter"] == "blur,erode"
    assert NormalMapOptions.from_record(back) == options
    # the slope the record stands for is the one the computation applies: 2 / 512 world units per texel
    assert options.slope_per_texel(512) == pytest.approx(-1.5 * 0.02 * 512 / 2.0)
    assert options.slope_per_texel(512) == slope_scale(512, height_range=0.02, texture_size=2.0, strength=-1.5)
    # fields a record lacks take the defaults
    assert NormalMapOptions.from_record({"convention": "directx"}) == NormalMapOptions(convention="directx")


def test_the_record_describes_the_slope_of_the_map_it_rides_on():
    """A ramp of 1/64 per texel with the recorded options tilts atan(k / 64) degrees."""
    options = NormalMapOptions(height_range=3.0, texture_size=0.5, edge="clamp")
    ramp = np.tile(np.arange(64, dtype=np.float32) / 64, (8, 1))
    n = height_to_normal(ramp, options)
    k = NormalMapOptions.from_record(options.to_record(width=64)).slope_per_texel(64)
    assert np.degrees(np.arccos(n[4, 32, 2])) == pytest.approx(np.degrees(np.arctan(k / 64)), abs=1e-3)


@pytest.mark.parametrize("record,problem", [
    ({"width": int("9" * 4000), "texture_size": 1.0}, "field 'width'"),
    ({"blur": 1e300}, "blur=1e+300: must be at most 256"),
    ({"blur": -1}, "blur=-1.0: must be a non-negative"),
    ({"width": 0}, "field 'width' = 0"),
    ({"height": 2.5}, "field 'height'"),
    ({"kernel": "gaussian"}, "field 'kernel'"),
    ({"convention": ["opengl"]}, "field 'convention'"),
    ({"invert": 1}, "field 'invert' = 1: not true or false"),
    ({"strength": 0}, "field 'strength' = 0: zero"),
    ({"height_range": True}, "field 'height_range' = True: not a number"),
    ({"texel_size": -2.0}, "field 'texel_size' = -2.0: not positive"),
    ({"prefilter": "blur,sharpen"}, "field 'prefilter'"),
    ({"alpha": "depth"}, "field 'alpha'"),
    ({"version": 2}, "field 'version' = 2"),
    ({"texel_size": 1.0, "texture_size": 1.0}, "not both"),
    ({"kernel": "spectral", "edge": "clamp"}, "spectral"),
    ({"strength": 1e300, "height_range": 1e300}, "must be at most"),
    ([1, 2], "not an object"),
])
def test_every_field_of_a_crafted_record_is_range_checked(record, problem):
    with pytest.raises(InputError, match="n.png: corrupt bumpkit:normals record") as info:
        NormalMapOptions.from_record(record, "n.png")
    assert problem in str(info.value) and "\n" not in str(info.value) and len(str(info.value)) < 200
    with pytest.warns(UserWarning, match="ignored"):
        assert read_record(json.dumps(record), "n.png") is None  # as read from a file: ignored
    with pytest.raises(InputError):
        record_metadata(record)  # and never written


def test_a_good_record_is_read_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert read_record('{"strength": 2, "unknown": [1]}') == {"strength": 2.0}
        assert read_record(None) is None


@pytest.fixture(scope="module")
def crafted_maps(tmp_path_factory, fixtures_dir):
    d = tmp_path_factory.mktemp("crafted")
    n = height_to_normal_map(read_image(fixtures_dir / f"{SHEET}Displacement.png"), height_range=4.0)
    texts = {"width": '{"width": %s, "texture_size": 1}' % ("9" * 4000), "blur_huge": '{"blur": 1e300}',
             "blur_negative": '{"blur": -1}'}
    for name, text in texts.items():
        write_image(d / f"{name}.png", n, metadata={KEY: text})
    return d, sorted(texts)


@pytest.mark.parametrize("name", ["width", "blur_huge", "blur_negative"])
def test_verify_ignores_a_crafted_record_with_one_warning(crafted_maps, name, fixtures_dir, capsys, tmp_path):
    d, _ = crafted_maps
    mesh, height = fixtures_dir / "meshes/spot_triangulated.obj", fixtures_dir / f"{SHEET}Displacement.png"
    status = main(["verify", str(mesh), "--height", str(height), "--normal-map", str(d / f"{name}.png"),
                   "--views", "1", "--size", "64", "-o", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert status == 0, err  # the map is checked (its strength fitted), not an internal error (exit 70)
    lines = [line for line in err.splitlines() if "corrupt bumpkit:normals record" in line]
    assert len(lines) == 1 and lines[0].startswith("bumpkit: warning:") and "ignored" in lines[0], err
    report = json.loads((tmp_path / "r" / "report.json").read_text())
    assert report["strength"]["source"] == "fitted to the map's x slopes"
    assert report["strength"]["slope_per_texel"] == pytest.approx(4.0, rel=0.05)


def test_tangents_does_not_copy_a_crafted_record_into_the_glb(crafted_maps, fixtures_dir, capsys, tmp_path):
    from gltf_validator import assert_valid

    d, _ = crafted_maps
    out = tmp_path / "spot.glb"
    assert main(["tangents", str(fixtures_dir / "meshes/spot_triangulated.obj"), "--normal-map",
                 str(d / "blur_negative.png"), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.count("corrupt bumpkit:normals record") == 1 and "bumpkit: warning:" in err
    doc = read_gltf(out).document
    assert KEY not in (doc.textures[doc.materials[0].normalTexture.index].extras or {})
    assert_valid(out)
