"""glTF with external .bin and image files (as glTF-Transform writes them) through bumpkit tangents."""

import subprocess

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.io.gltf_write import write_glb
from bumpkit.mesh.model import FileMaterial, Primitive
from bumpkit.io.meshio import load_mesh
from bumpkit.mesh import meshgen

from conftest import NODE_TOOLS
from gltf_validator import assert_valid

GLTF_TRANSFORM = NODE_TOOLS / "node_modules" / ".bin" / "gltf-transform"


@pytest.fixture()
def external_gltf(fixtures_dir, tmp_path):
    if not GLTF_TRANSFORM.exists():
        pytest.fail("gltf-transform is required: run `npm ci --prefix tools/node`")
    out = tmp_path / "src" / "mirror.gltf"
    out.parent.mkdir()
    subprocess.run([str(GLTF_TRANSFORM), "copy", str(fixtures_dir / "gltf" / "NormalTangentMirrorTest.glb"),
                    str(out)], check=True, capture_output=True)
    return out


def test_external_resources_are_embedded(external_gltf, tmp_path, capsys):
    out = tmp_path / "mirror.glb"
    assert main(["tangents", str(external_gltf), "-o", str(out)]) == 0, capsys.readouterr().err
    assert_valid(out)
    src, dst = load_mesh(external_gltf), load_mesh(out)
    assert all(img.uri is None and img.bufferView is not None for img in dst.document.images)
    for a, b in zip(src.document.images, dst.document.images):
        view = dst.document.bufferViews[b.bufferView]
        data = dst.buffers[0][view.byteOffset:view.byteOffset + view.byteLength]
        assert data == (external_gltf.parent / a.uri).read_bytes()
    assert [m.to_dict() for m in src.document.materials] == [m.to_dict() for m in dst.document.materials]


def test_gltf_input_default_output_is_gltf_beside_it(external_gltf, capsys):
    assert main(["tangents", str(external_gltf)]) == 0, capsys.readouterr().err
    out = external_gltf.with_name("mirror_tangents.gltf")
    assert_valid(out)
    assert load_mesh(out).primitives[0].tangents is not None


def test_glb_with_several_primitives_and_textured_material(tmp_path, capsys, fixtures_dir):
    p, n, uv, t = meshgen.uv_sphere(10, 20)
    q = meshgen.height_field(6, 4, mirrored_uv=True)
    png = (fixtures_dir / "textures" / "SheetMetal002" / "SheetMetal002_1K-PNG_Color.png").read_bytes()
    mat = FileMaterial(name="metal", base_color_texture=png)
    prims = [Primitive(positions=p, triangles=t, normals=n, uvs=uv, name="sphere", material=mat),
             Primitive(positions=q[0], triangles=q[3], normals=q[1], uvs=q[2], name="field")]
    src = write_glb(tmp_path / "two.glb", prims)
    assert_valid(src)
    assert main(["tangents", str(src)]) == 0, capsys.readouterr().err
    out = tmp_path / "two_tangents.glb"
    assert_valid(out)
    before, after = load_mesh(src), load_mesh(out)
    assert len(after.primitives) == 2
    assert [m.to_dict() for m in before.document.materials] == [m.to_dict() for m in after.document.materials]
    for a, b in zip(before.primitives, after.primitives):
        assert b.tangents is not None and a.material == b.material
        np.testing.assert_array_equal(a.positions[a.triangles], b.positions[b.triangles])
