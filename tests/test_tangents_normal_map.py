"""`bumpkit tangents --normal-map`: the image must be a normal map, and one that replaces a
file's own normal texture leaves nothing behind (the Khronos validator's verdict)."""

import numpy as np
import pytest
from gltf_validator import assert_valid, codes

from bumpkit.cli import main
from bumpkit.errors import InputError
from bumpkit.io.gltf_read import read_gltf
from bumpkit.io.gltf_write import normal_map_bytes
from bumpkit.io.images import read_image, write_image
from bumpkit.maps.normalmap import height_to_normal_map

SHEET = "textures/SheetMetal002/SheetMetal002_1K-PNG_"
MIRROR = "gltf/NormalTangentMirrorTest.glb"


@pytest.fixture(scope="module")
def normal_png(tmp_path_factory, fixtures_dir):
    path = tmp_path_factory.mktemp("nmap") / "n.png"
    write_image(path, height_to_normal_map(read_image(fixtures_dir / f"{SHEET}Displacement.png")[::4, ::4]))
    return path


def test_a_height_map_is_refused_as_a_normal_map(fixtures_dir, capsys, tmp_path):
    height = fixtures_dir / f"{SHEET}Displacement.png"
    out = tmp_path / "spot.glb"
    status = main(["tangents", str(fixtures_dir / "meshes/spot_triangulated.obj"), "--normal-map", str(height),
                   "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 1 and len(err) == 1, err
    assert err[0].startswith(f"bumpkit: error: {height}: a normal map needs 3 or 4 channels") and "gray" in err[0]
    assert not out.exists()
    gray_alpha = tmp_path / "ga.png"
    write_image(gray_alpha, np.full((8, 8, 2), 200, np.uint8))
    with pytest.raises(InputError, match="gray\\+alpha"):
        normal_map_bytes(gray_alpha)


def test_replacing_a_files_normal_texture_says_so_and_leaves_no_unused_object(fixtures_dir, normal_png, capsys,
                                                                              tmp_path):
    src = fixtures_dir / MIRROR
    before = read_gltf(src).document
    old = before.materials[0].normalTexture.index
    assert old is not None
    out = tmp_path / "mirror.glb"
    assert main(["tangents", str(src), "--normal-map", str(normal_png), "-o", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    warned = [line for line in err if "already had a normal texture" in line]
    assert len(warned) == 1 and warned[0].startswith(f"bumpkit: warning: {src}: material 0"), err
    report = assert_valid(out)[0]
    assert "UNUSED_OBJECT" not in codes(report), [m for m in report["messages"] if m["code"] == "UNUSED_OBJECT"]
    doc = read_gltf(out).document
    # one image and texture fewer: the old normal map's, and the new one in its place
    assert len(doc.images) == len(before.images) and len(doc.textures) == len(before.textures)
    new = doc.textures[doc.materials[0].normalTexture.index]
    assert doc.images[new.source].name == "normal"
    # the base colour the file had still points at its own image
    if before.materials[0].pbrMetallicRoughness.baseColorTexture is not None:
        kept = doc.textures[doc.materials[0].pbrMetallicRoughness.baseColorTexture.index]
        assert doc.images[kept.source].name != "normal"


def test_a_mesh_without_a_normal_texture_gets_one_without_a_warning(fixtures_dir, normal_png, capsys, tmp_path):
    out = tmp_path / "spot.glb"
    assert main(["tangents", str(fixtures_dir / "meshes/spot_triangulated.obj"), "--normal-map", str(normal_png),
                 "-o", str(out)]) == 0
    assert "warning" not in capsys.readouterr().err
    assert_valid(out)
