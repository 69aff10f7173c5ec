"""`bumpkit unwrap` never drops a mesh's own UVs without being told to, and says what it did."""

import dataclasses

import numpy as np
import pytest
from PIL import Image

from bumpkit.cli import main
from bumpkit.io.gltf_read import read_gltf
from bumpkit.io.meshio import load_mesh
from bumpkit.mesh.unwrap import unwrap
from bumpkit.render.gltfmaterial import material_for_primitive
from gltf_validator import assert_valid

GRID = 6  # a (GRID x GRID)-quad sheet, folded so xatlas cuts it into more than one chart


def _sheet(path, *, uvs=True, mtllib=None):
    lines = [f"mtllib {mtllib}"] if mtllib else []
    for j in range(GRID + 1):
        for i in range(GRID + 1):
            x, y = i / GRID, j / GRID
            lines.append(f"v {x} {y} {0.3 * np.sin(3 * x) * np.cos(2 * y):.6f}")
            if uvs:
                lines.append(f"vt {0.1 + 0.8 * x:.6f} {0.05 + 0.9 * y:.6f}")
    if mtllib:
        lines.append("usemtl paint")
    for j in range(GRID):
        for i in range(GRID):
            a = j * (GRID + 1) + i + 1
            b, c, d = a + 1, a + GRID + 2, a + GRID + 1
            lines += [f"f {a}/{a} {b}/{b} {c}/{c}", f"f {a}/{a} {c}/{c} {d}/{d}"] if uvs else \
                     [f"f {a} {b} {c}", f"f {a} {c} {d}"]
    path.write_text("\n".join(lines) + "\n")
    return path


def _corner_uvs(prim, uvs):
    """Per-corner UVs keyed by the corner's position, independent of vertex order."""
    keys = [tuple(np.round(p, 5)) for p in prim.positions[prim.triangles.reshape(-1)]]
    return dict(zip(keys, map(tuple, np.round(uvs[prim.triangles.reshape(-1)], 5))))


def test_obj_with_uvs_goes_to_glb_keeping_them_as_texcoord1(tmp_path, capsys):
    src = _sheet(tmp_path / "sheet.obj")
    assert main(["unwrap", str(src)]) == 0
    err = capsys.readouterr().err
    out = tmp_path / "sheet_unwrapped.glb"
    assert f"{out}:" in err and "the mesh's own UVs kept as TEXCOORD_1" in err, err
    assert not (tmp_path / "sheet_unwrapped.obj").exists()
    assert_valid(out)
    (before,), (after,) = load_mesh(src).primitives, load_mesh(out).primitives
    assert after.uvs is not None and after.uvs1 is not None
    assert _corner_uvs(after, after.uvs1) == _corner_uvs(before, before.uvs)  # the originals, exactly
    assert after.uvs.min() >= 0 and after.uvs.max() <= 1


def test_obj_output_of_a_mesh_with_uvs_is_refused_unless_replace(tmp_path, capsys):
    src = _sheet(tmp_path / "sheet.obj")
    out = tmp_path / "flat.obj"
    assert main(["unwrap", str(src), "-o", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"bumpkit: error: {out}: OBJ holds one UV set") and ".glb" in err
    assert "--replace-uvs" in err and not out.exists()
    assert main(["unwrap", str(src), "-o", str(out), "--replace-uvs"]) == 0
    assert "own UVs dropped (--replace-uvs)" in capsys.readouterr().err
    (prim,) = load_mesh(out).primitives
    assert prim.uvs is not None and prim.uvs1 is None


def test_obj_without_uvs_stays_obj(tmp_path, capsys):
    src = _sheet(tmp_path / "bare.obj", uvs=False)
    assert main(["unwrap", str(src)]) == 0
    assert "atlas in the UVs" in capsys.readouterr().err
    assert load_mesh(tmp_path / "bare_unwrapped.obj").primitives[0].uvs is not None


def test_obj_texture_follows_the_original_uvs(tmp_path, capsys):
    Image.fromarray(np.full((4, 4, 3), 180, np.uint8)).save(tmp_path / "paint.png")
    (tmp_path / "sheet.mtl").write_text("newmtl paint\nmap_Kd paint.png\n")
    src = _sheet(tmp_path / "sheet.obj", mtllib="sheet.mtl")
    out = tmp_path / "u.glb"
    assert main(["unwrap", str(src), "-o", str(out)]) == 0
    assert_valid(out)
    doc = read_gltf(out).document
    (material,) = doc.materials
    assert material.pbrMetallicRoughness.baseColorTexture.texCoord == 1


def test_lightmap_and_replace_contradict(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["unwrap", "m.obj", "--lightmap", "--replace-uvs"])
    assert exc.value.code == 2
    assert capsys.readouterr().err.startswith("bumpkit: error: argument --replace-uvs: ")


def test_render_material_samples_the_uv_set_the_texture_follows(tmp_path):
    Image.fromarray(np.full((4, 4, 3), 180, np.uint8)).save(tmp_path / "paint.png")
    (tmp_path / "sheet.mtl").write_text("newmtl paint\nmap_Kd paint.png\n")
    mesh = load_mesh(_sheet(tmp_path / "sheet.obj", mtllib="sheet.mtl"))
    (prim,) = mesh.primitives
    assert material_for_primitive(mesh, prim).uv_set("base_map") == 0
    moved = unwrap(prim)
    moved.material = dataclasses.replace(moved.material, tex_coord=1)  # as `bumpkit unwrap` does
    assert material_for_primitive(mesh, moved).uv_set("base_map") == 1
