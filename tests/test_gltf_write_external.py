"""`-o OUT.gltf` writes OUT.gltf + OUT.bin + one file per image, as glTF-Transform does."""

import json
import subprocess

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.io.gltf_write import normal_map_bytes, write_glb
from bumpkit.io.meshio import load_mesh
from bumpkit.mesh import meshgen
from bumpkit.mesh.model import Primitive

from conftest import NODE_TOOLS
from gltf_validator import assert_valid

GLTF_TRANSFORM = NODE_TOOLS / "node_modules" / ".bin" / "gltf-transform"
NORMAL_MAP = ("textures", "SheetMetal002", "SheetMetal002_1K-PNG_NormalGL.png")


def _files(folder):
    return sorted(p.name for p in folder.iterdir())


def test_tangents_gltf_has_its_bin_and_images_beside_it(fixtures_dir, tmp_path, capsys):
    mesh = fixtures_dir / "meshes" / "spot_triangulated.obj"
    normal_map = fixtures_dir.joinpath(*NORMAL_MAP)
    out = tmp_path / "out" / "spot.gltf"
    out.parent.mkdir()
    assert main(["tangents", str(mesh), "-o", str(out), "--normal-map", str(normal_map)]) == 0
    assert _files(out.parent) == ["spot.bin", "spot.gltf", "spot_normal.png"]
    assert_valid(out)
    doc = json.loads(out.read_text())
    assert doc["buffers"] == [{"byteLength": (out.parent / "spot.bin").stat().st_size, "uri": "spot.bin"}]
    assert doc["images"][0]["uri"] == "spot_normal.png" and "bufferView" not in doc["images"][0]
    assert (out.parent / "spot_normal.png").read_bytes() == normal_map_bytes(normal_map)[0]
    # the same mesh as the GLB holds
    assert main(["tangents", str(mesh), "-o", str(tmp_path / "spot.glb"), "--normal-map", str(normal_map)]) == 0
    (a,), (b,) = load_mesh(out).primitives, load_mesh(tmp_path / "spot.glb").primitives
    for name in ("positions", "normals", "uvs", "tangents", "triangles"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_glb_to_gltf_round_trip_through_gltf_transform(fixtures_dir, tmp_path, capsys):
    if not GLTF_TRANSFORM.exists():
        pytest.fail("gltf-transform is required: run `npm ci --prefix tools/node`")
    src = fixtures_dir / "gltf" / "NormalTangentMirrorTest.glb"
    out = tmp_path / "m.gltf"
    assert main(["tangents", str(src), "-o", str(out)]) == 0, capsys.readouterr().err
    images = [n for n in _files(tmp_path) if n.endswith(".png")]
    assert len(images) == len(load_mesh(src).document.images) and "m.bin" in _files(tmp_path)
    assert_valid(out)
    # glTF-Transform reads ours; its GLB holds the same image bytes
    back = tmp_path / "back.glb"
    subprocess.run([str(GLTF_TRANSFORM), "copy", str(out), str(back)], check=True, capture_output=True)
    assert_valid(back)
    theirs = load_mesh(back)
    blobs = []
    for image in theirs.document.images:
        view = theirs.document.bufferViews[image.bufferView]
        blobs.append(bytes(theirs.buffers[0][view.byteOffset or 0:(view.byteOffset or 0) + view.byteLength]))
    assert sorted(blobs) == sorted((tmp_path / n).read_bytes() for n in images)


def test_an_existing_companion_blocks_the_whole_set(tmp_path, capsys):
    p, n, uv, t = meshgen.height_field(8, 8)
    prim = Primitive(positions=p, triangles=t, normals=n, uvs=uv)
    (tmp_path / "x.bin").write_bytes(b"keep")
    with pytest.raises(Exception, match="x.bin: output exists"):
        write_glb(tmp_path / "x.gltf", [prim])
    assert _files(tmp_path) == ["x.bin"] and (tmp_path / "x.bin").read_bytes() == b"keep"
    write_glb(tmp_path / "x.gltf", [prim], force=True)
    assert _files(tmp_path) == ["x.bin", "x.gltf"]
    assert_valid(tmp_path / "x.gltf")


def test_embedded_gltf_is_still_one_file(tmp_path):
    p, n, uv, t = meshgen.height_field(8, 8)
    write_glb(tmp_path / "e.gltf", [Primitive(positions=p, triangles=t, normals=n, uvs=uv)], embed=True)
    assert _files(tmp_path) == ["e.gltf"]
    assert json.loads((tmp_path / "e.gltf").read_text())["buffers"][0]["uri"].startswith("data:")
    assert_valid(tmp_path / "e.gltf")
