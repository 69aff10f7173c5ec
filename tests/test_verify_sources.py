"""verify finds what to check by itself: the map's recorded strength, the mesh's normal
texture, or the relief integrated from a normal map alone.

The demo's own chain (``bumpkit normals`` -> ``bumpkit tangents --normal-map`` ->
``bumpkit verify``) passes with no strength flag, because ``normals`` records its options
in the PNG (a tEXt chunk) and ``tangents`` carries them into the GLB's texture extras; the
same map read with the wrong green convention fails with exit status 3.
"""

import json

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.io.gltf_read import read_gltf
from bumpkit.io.images import read_image_metadata, write_image
from bumpkit.io.mapmeta import KEY, decode_record
from bumpkit.maps.normalmap import NormalMapOptions, encode_normals, height_to_normal
from bumpkit.verify.sources import integrated_height

from gltf_validator import assert_valid

SHEET = "textures/SheetMetal002/SheetMetal002_1K-PNG_"


@pytest.fixture(scope="module")
def demo_chain(tmp_path_factory, fixtures_dir):
    d = tmp_path_factory.mktemp("chain")
    height = fixtures_dir / f"{SHEET}Displacement.png"
    assert main(["normals", str(height), "--height-range", "16.7", "-o", str(d / "gl.png")]) == 0
    assert main(["normals", str(height), "--height-range", "16.7", "--convention", "directx",
                 "-o", str(d / "dx.png")]) == 0
    assert main(["tangents", str(fixtures_dir / "meshes/spot_triangulated.obj"), "--normal-map",
                 str(d / "gl.png"), "-o", str(d / "spot.glb")]) == 0
    return d, height


def test_normals_records_its_options_and_tangents_carries_them(demo_chain):
    d, _ = demo_chain
    record = decode_record(read_image_metadata(d / "gl.png")[KEY])
    assert record["height_range"] == 16.7 and record["kernel"] == "central" and record["width"] == 1024
    assert NormalMapOptions.from_record(record).slope_per_texel(record["width"]) == pytest.approx(16.7)
    assert decode_record(read_image_metadata(d / "dx.png")[KEY])["convention"] == "directx"
    doc = read_gltf(d / "spot.glb").document
    texture = doc.textures[doc.materials[0].normalTexture.index]
    assert texture.extras[KEY]["height_range"] == 16.7
    assert_valid(d / "spot.glb")


def test_exr_maps_record_options_too(tmp_path):
    write_image(tmp_path / "n.exr", np.full((4, 4, 3), 0.5, np.float32), metadata={KEY: '{"strength":2}'})
    assert decode_record(read_image_metadata(tmp_path / "n.exr")[KEY]) == {"strength": 2.0}


def _verify(argv, capsys, tmp_path):
    status = main(["verify", *map(str, argv), "--views", "3", "--size", "160", "-o", str(tmp_path / "r"), "-f"])
    report = json.loads((tmp_path / "r" / "report.json").read_text())
    return status, report, capsys.readouterr().err


def test_the_demo_chain_passes_with_no_flag(demo_chain, capsys, tmp_path):
    d, height = demo_chain
    status, report, err = _verify([d / "spot.glb", "--height", height], capsys, tmp_path)
    assert status == 0 and report["passed"], err
    assert report["strength"] == {"slope_per_texel": pytest.approx(16.7), "source": "recorded in the normal map"}
    assert "normal texture" in report["normal_map"]
    assert report["overall"]["mean_deg"] < 2.0
    # Spot's conformal-ish layout is sheared over about half its area: reported, not held against the map
    assert 0.3 < report["uv_distortion"]["share_over_limit"] < 0.8


def test_a_recorded_directx_map_passes_and_misread_fails(demo_chain, fixtures_dir, capsys, tmp_path):
    d, height = demo_chain
    mesh = fixtures_dir / "meshes/spot_triangulated.obj"
    status, report, _ = _verify([mesh, "--height", height, "--normal-map", d / "dx.png"], capsys, tmp_path)
    assert status == 0 and report["convention"] == "directx"
    status, report, err = _verify([mesh, "--height", height, "--normal-map", d / "dx.png",
                                   "--normal-convention", "opengl"], capsys, tmp_path)
    assert status == 3 and "failed view" in err
    assert report["overall"]["mean_deg"] > 10


def test_strength_flags_named_as_for_normals_override_the_record(demo_chain, capsys, tmp_path):
    d, height = demo_chain
    status, report, _ = _verify([d / "spot.glb", "--height", height, "--height-range", "4"], capsys, tmp_path)
    assert report["strength"]["source"] == "options" and report["strength"]["slope_per_texel"] == 4
    assert status == 3  # the map holds 16.7 per texel: checked against a quarter of it, it fails


def test_a_real_normal_map_alone_is_integrated(fixtures_dir, capsys, tmp_path):
    """SheetMetal002's author maps, no height: the relief comes from the map itself."""
    mesh = fixtures_dir / "meshes/spot_triangulated.obj"
    gl, dx = fixtures_dir / f"{SHEET}NormalGL.png", fixtures_dir / f"{SHEET}NormalDX.png"
    status, report, err = _verify([mesh, "--normal-map", gl], capsys, tmp_path)
    assert status == 0, err
    assert report["height"] == "integrated from the normal map" and "integrated" in " ".join(report["notices"])
    status, report, _ = _verify([mesh, "--normal-map", dx], capsys, tmp_path)  # DirectX read as OpenGL
    assert status == 3
    status, _, _ = _verify([mesh, "--normal-map", dx, "--normal-convention", "directx"], capsys, tmp_path)
    assert status == 0


def test_integration_drops_a_mean_slope_instead_of_making_a_ramp():
    y, x = np.mgrid[0:64, 0:64] / 64
    h = np.sin(2 * np.pi * 3 * x) * np.cos(2 * np.pi * 2 * y)
    n = height_to_normal(h.astype(np.float32), height_range=4.0)
    bias = np.deg2rad(10.0)
    tilted = n.copy()
    tilted[..., 0] -= np.tan(bias) * tilted[..., 2]
    tilted /= np.linalg.norm(tilted, axis=-1, keepdims=True)
    h0, k0, s0 = integrated_height(encode_normals(n, 16), "opengl")
    h1, k1, s1 = integrated_height(encode_normals(tilted, 16), "opengl")
    assert s0 < 0.2 and s1 == pytest.approx(10.0, abs=1.0)
    assert k1 == pytest.approx(k0, rel=0.1)  # no ramp: the range stays the relief's
    assert np.corrcoef(h0.ravel(), h1.ravel())[0, 1] > 0.98


@pytest.mark.parametrize("text,problem", [
    ("{not json", "not JSON"),
    ("[" * 30000 + "]" * 30000, "not JSON"),  # deeper than json can parse, within the 64 KiB cap
    ("[1, 2]", "not an object"),
    ('{"strength": "2"}', "field 'strength' = '2': not a number"),
    ('{"strength": 1e999}', "field 'strength' = inf: not finite"),
])
def test_a_hostile_normals_record_is_one_input_error(text, problem):
    from bumpkit.errors import InputError
    from bumpkit.io.mapmeta import decode_record

    with pytest.raises(InputError, match=problem):
        decode_record(text, "n.png")
