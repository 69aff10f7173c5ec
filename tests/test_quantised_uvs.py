"""UVs quantised by gltfpack -cc (KHR_mesh_quantization, dequantised by a KHR_texture_transform on
the material's textures) are read as the UVs they stand for, so everything bumpkit does in UV
space sees the texture as a viewer maps it."""

import subprocess

import numpy as np
import pytest
from conftest import NODE_TOOLS
from gltf_validator import assert_valid
from scipy.spatial import cKDTree

from bumpkit.cli import main
from bumpkit.io.gltf_read import read_gltf
from bumpkit.mesh.scene import scene_arrays

GLTFPACK = NODE_TOOLS / "node_modules" / ".bin" / "gltfpack"


@pytest.fixture(scope="module")
def gltfpacked(fixtures_dir, tmp_path_factory):
    if not GLTFPACK.exists():
        pytest.fail("gltfpack is required: run `npm ci --prefix tools/node`")
    src = fixtures_dir / "gltf" / "NormalTangentMirrorTest.glb"
    out = tmp_path_factory.mktemp("gltfpack") / "packed.glb"
    subprocess.run([str(GLTFPACK), "-i", str(src), "-o", str(out), "-cc"], check=True, capture_output=True)
    return src, out


def test_gltfpack_uvs_read_as_the_source_uvs(gltfpacked):
    src, packed = gltfpacked
    mesh = read_gltf(packed)
    doc = mesh.document
    # gltfpack put a non-uniform scale on the textures; the reader moved it into the UVs
    assert "KHR_texture_transform" not in (doc.extensionsUsed or [])
    assert all(not (m.normalTexture.extensions or {}) for m in doc.materials if m.normalTexture)
    a, b = scene_arrays(read_gltf(src)), scene_arrays(mesh)
    _, match = cKDTree(a.positions).query(b.positions)
    # within gltfpack's 12-bit UV step over the texture set's UV box (about 15 units wide here)
    assert np.abs(b.uvs - a.uvs[match]).max() < 16 / 4095


def test_verify_and_tangents_on_a_gltfpack_file(gltfpacked, tmp_path, capsys):
    _, packed = gltfpacked
    # verify's texel checks read the UVs the texture is mapped with: PASS, as on the source file
    # (read raw, the quantised UVs made the map look like mixed conventions: FAIL)
    assert main(["verify", str(packed), "--size", "96", "-o", str(tmp_path / "report")]) == 0
    assert "verify PASS (convention: opengl" in capsys.readouterr().err
    out = tmp_path / "t.glb"
    assert main(["tangents", str(packed), "-o", str(out)]) == 0
    assert_valid(out)  # written back as plain float UVs and no transform: still valid
    assert "KHR_texture_transform" not in (read_gltf(out).document.extensionsUsed or [])


def test_a_dequantising_transform_leaves_every_texture_of_the_material():
    """Core slots and textures inside material extensions carry the same transform: it is moved into the
    UVs once and taken off all of them (left on the clearcoat texture, a viewer would apply it twice)."""
    import pygltflib

    from bumpkit.io.gltf_textures import apply_dequantising_transforms, texture_transform_matrix
    from bumpkit.mesh.model import Primitive

    t = {"offset": [0.25, -0.5], "scale": [4.0, 2.0], "texCoord": 0}
    mat = pygltflib.Material(
        normalTexture=pygltflib.NormalMaterialTexture(index=0, texCoord=1, extensions={"KHR_texture_transform": t}),
        extensions={"KHR_materials_clearcoat": {"clearcoatTexture": {
            "index": 1, "extensions": {"KHR_texture_transform": dict(t)}}}})
    doc = pygltflib.GLTF2(materials=[mat], extensionsUsed=["KHR_texture_transform", "KHR_materials_clearcoat"])
    uv = np.float32([[0, 0], [1, 0], [0, 1]])
    prim = Primitive(positions=np.zeros((3, 3), np.float32), triangles=np.int32([[0, 1, 2]]), uvs=uv, material=0)
    assert apply_dequantising_transforms(doc, [prim], [{0}]) == 1
    m = texture_transform_matrix(t)
    assert np.allclose(prim.uvs, uv @ m[:2, :2].T + m[:2, 2])
    assert mat.normalTexture.extensions is None and mat.normalTexture.texCoord == 0  # the override kept
    assert "extensions" not in mat.extensions["KHR_materials_clearcoat"]["clearcoatTexture"]
    assert doc.extensionsUsed == ["KHR_materials_clearcoat"]
    # a set stored as float is left alone: its transform is the artist's, not a dequantisation
    prim2 = Primitive(positions=np.zeros((3, 3), np.float32), triangles=np.int32([[0, 1, 2]]), uvs=uv, material=0)
    mat.normalTexture.extensions = {"KHR_texture_transform": dict(t)}
    assert apply_dequantising_transforms(doc, [prim2], [set()]) == 0 and np.array_equal(prim2.uvs, uv)
