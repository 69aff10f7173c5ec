"""``bumpkit tangents`` and ``bumpkit unwrap`` end to end: outputs the Khronos validator passes, bad input."""

import shutil
import subprocess
import sys

import numpy as np
import pytest

from bumpkit.mesh import meshgen
from bumpkit.cli import main
from bumpkit.mesh.model import Primitive
from bumpkit.io.meshio import load_mesh
from bumpkit.io.obj import write_obj

from gltf_validator import assert_valid, codes

NORMAL_MAP = ("textures", "SheetMetal002", "SheetMetal002_1K-PNG_NormalGL.png")


def _copy(fixtures_dir, tmp_path, *parts):
    dst = tmp_path / parts[-1]
    shutil.copy(fixtures_dir.joinpath(*parts), dst)
    return dst


def _check_frames(prim):
    """Every written tangent: unit, perpendicular to the normal, w exactly +-1."""
    t, n = prim.tangents, prim.normals
    assert np.isfinite(t).all()
    np.testing.assert_allclose(np.linalg.norm(t[:, :3], axis=1), 1.0, atol=1e-5)
    assert np.abs(np.sum(t[:, :3] * n, axis=1)).max() < 1e-4
    assert set(np.unique(t[:, 3])) <= {-1.0, 1.0}


def _run(argv, capsys):
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_obj_to_glb_default_name(fixtures_dir, tmp_path, capsys):
    src = _copy(fixtures_dir, tmp_path, "meshes", "spot_triangulated.obj")
    before = src.read_bytes()
    rc, out, err = _run(["tangents", str(src)], capsys)
    assert rc == 0, err
    glb = tmp_path / "spot_triangulated.glb"
    assert_valid(glb)
    assert out == ""  # summaries go to stderr, one line per output
    line = err.strip()
    assert "\n" not in line and str(glb) in line and "5,856 triangles" in line and "split vertices" in line
    (prim,) = load_mesh(glb).primitives
    assert prim.n_triangles == 5856 and prim.n_vertices >= 3225
    _check_frames(prim)
    assert src.read_bytes() == before


def test_mesh_without_uvs_is_unwrapped_with_a_notice(fixtures_dir, tmp_path, capsys):
    src = _copy(fixtures_dir, tmp_path, "meshes", "cow_no_uv.obj")
    rc, out, err = _run(["tangents", str(src), "-o", str(tmp_path / "cow.glb")], capsys)
    assert rc == 0 and "no UVs" in err and "xatlas" in err
    assert_valid(tmp_path / "cow.glb")
    (prim,) = load_mesh(tmp_path / "cow.glb").primitives
    assert prim.uvs is not None and prim.uvs.min() >= 0 and prim.uvs.max() <= 1
    _check_frames(prim)


def test_no_unwrap_makes_missing_uvs_an_error(fixtures_dir, tmp_path, capsys):
    src = _copy(fixtures_dir, tmp_path, "meshes", "cow_no_uv.obj")
    rc, out, err = _run(["tangents", str(src), "--no-unwrap"], capsys)
    assert rc == 1 and err.count("\n") == 1 and err.startswith("bumpkit: error:")
    assert str(src) in err and "no UVs" in err
    assert not (tmp_path / "cow_no_uv.glb").exists()


def _angles_deg(a, b):
    cos = np.sum(a * b, axis=-1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def test_glb_rewrite_keeps_materials_and_matches_stored_tangents(fixtures_dir, tmp_path, capsys):
    src = _copy(fixtures_dir, tmp_path, "gltf", "NormalTangentMirrorTest.glb")
    rc, out, err = _run(["tangents", str(src)], capsys)
    assert rc == 0, err
    dst = tmp_path / "NormalTangentMirrorTest_tangents.glb"
    report = assert_valid(dst)[0]
    assert "MESH_PRIMITIVE_GENERATED_TANGENT_SPACE" not in codes(report)
    before, after = load_mesh(src), load_mesh(dst)
    assert [m.to_dict() for m in before.document.materials] == [m.to_dict() for m in after.document.materials]
    assert len(after.document.images) == len(before.document.images)
    (a,), (b,) = before.primitives, after.primitives
    # per corner: the stored (Blender, MikkTSpace) tangents against ours
    ta, tb = a.tangents[a.triangles], b.tangents[b.triangles]
    np.testing.assert_array_equal(a.positions[a.triangles], b.positions[b.triangles])
    assert _angles_deg(ta[..., :3], tb[..., :3]).max() < 0.1
    np.testing.assert_array_equal(ta[..., 3], tb[..., 3])


def test_normal_map_and_gltf_output(fixtures_dir, tmp_path, capsys):
    src = _copy(fixtures_dir, tmp_path, "meshes", "spot_triangulated.obj")
    out = tmp_path / "spot.gltf"
    rc, _, err = _run(["tangents", str(src), "-o", str(out), "--normal-map",
                       str(fixtures_dir.joinpath(*NORMAL_MAP))], capsys)
    assert rc == 0, err
    report = assert_valid(out)[0]
    assert not codes(report) & {"UNUSED_MESH_TANGENT", "MESH_PRIMITIVE_GENERATED_TANGENT_SPACE"}
    mesh = load_mesh(out)
    assert mesh.document.materials[mesh.primitives[0].material].normalTexture.index is not None


@pytest.mark.parametrize("method", ["mikktspace", "lengyel"])
def test_methods_and_recomputed_normals(tmp_path, capsys, method):
    p, n, uv, t = meshgen.height_field(16, 12, mirrored_uv=True)
    tilted = np.tile(np.float32([[0.6, 0.0, 0.8]]), (len(p), 1))
    write_obj(tmp_path / "hf.obj", [Primitive(positions=p, triangles=t, normals=tilted, uvs=uv)])
    out = tmp_path / f"hf_{method}.glb"
    rc, text, err = _run(["tangents", str(tmp_path / "hf.obj"), "-o", str(out), "--method", method,
                          "--recompute-normals"], capsys)
    assert rc == 0, err
    assert_valid(out)
    prim = load_mesh(out).primitives[0]
    _check_frames(prim)
    assert np.abs(prim.normals - [0.6, 0, 0.8]).max() > 0.1  # not the file's normals
    # the mirror line needs split vertices: both handedness signs are present
    assert set(np.unique(prim.tangents[:, 3])) == {-1.0, 1.0}


def test_several_primitives_each_get_tangents(tmp_path, capsys):
    (tmp_path / "m.mtl").write_text("newmtl a\nKd 1 0 0\nnewmtl b\nKd 0 0 1\n")
    (tmp_path / "two.obj").write_text(
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "usemtl a\nf 1/1 2/2 3/3 4/4\nusemtl b\nf 1/1 5/4 2/2\n")
    rc, out, err = _run(["tangents", str(tmp_path / "two.obj")], capsys)
    assert rc == 0, err
    assert_valid(tmp_path / "two.glb")
    prims = load_mesh(tmp_path / "two.glb").primitives
    assert len(prims) == 2
    for prim in prims:
        _check_frames(prim)


@pytest.mark.parametrize("gen", ["all_degenerate", "zero_area_uv", "repeated_positions", "slivers"])
def test_degenerate_geometry_gives_valid_tangents(tmp_path, capsys, gen):
    p, n, uv, t = getattr(meshgen, gen)()
    write_obj(tmp_path / "d.obj", [Primitive(positions=p, triangles=t, normals=n, uvs=uv)])
    rc, out, err = _run(["tangents", str(tmp_path / "d.obj")], capsys)
    assert rc == 0, err
    assert_valid(tmp_path / "d.glb")
    _check_frames(load_mesh(tmp_path / "d.glb").primitives[0])


def test_existing_output_needs_force(fixtures_dir, tmp_path, capsys):
    src = _copy(fixtures_dir, tmp_path, "meshes", "spot_triangulated.obj")
    out = tmp_path / "spot_triangulated.glb"
    out.write_bytes(b"keep me")
    rc, _, err = _run(["tangents", str(src)], capsys)
    assert rc == 1 and "--force" in err and out.read_bytes() == b"keep me"
    rc, _, err = _run(["tangents", str(src), "-f"], capsys)
    assert rc == 0 and out.read_bytes()[:4] == b"glTF"
    rc, _, err = _run(["tangents", str(out), "-o", str(out), "-f"], capsys)
    assert rc == 1 and "input" in err


BAD = {
    "missing": (None, "not found"),
    "unsupported.fbx": (b"Kaydara FBX Binary  \x00", "unsupported mesh format"),
    "empty.obj": (b"", "empty"),
    "points.obj": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "point cloud"),
    "nan.obj": (b"v 0 0 0\nv 1 nan 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n", "NaN"),
    "nan_uv.obj": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 inf\nf 1/1 2/1 3/1\n", "NaN or Inf uvs"),
    "range.obj": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 9/1\n", "out of range"),
    "truncated.glb": (b"glTF\x02\x00\x00\x00\xff\xff\x00\x00", "truncated"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, name):
    data, message = BAD[name]
    src = tmp_path / name
    if data is not None:
        src.write_bytes(data)
    rc, out, err = _run(["tangents", str(src), "-o", str(tmp_path / "out.glb")], capsys)
    assert rc == 1
    assert err.count("\n") == 1 and err.startswith("bumpkit: error:") and str(src) in err
    assert message in err
    assert not (tmp_path / "out.glb").exists()
    assert [p.name for p in tmp_path.iterdir()] == ([name] if data is not None else [])


def test_bad_normal_map(fixtures_dir, tmp_path, capsys):
    src = _copy(fixtures_dir, tmp_path, "meshes", "spot_triangulated.obj")
    bad = tmp_path / "nm.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 20)
    rc, _, err = _run(["tangents", str(src), "--normal-map", str(bad)], capsys)
    assert rc == 1 and str(bad) in err and err.count("\n") == 1
    assert not (tmp_path / "spot_triangulated.glb").exists()


def test_errors_have_no_traceback_in_a_real_process(tmp_path):
    (tmp_path / "p.obj").write_text("v 0 0 0\n")
    proc = subprocess.run([sys.executable, "-m", "bumpkit", "tangents", str(tmp_path / "p.obj")],
                          capture_output=True, text=True)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]


# ----------------------------------------------------------------- unwrap

def test_unwrap_cli_obj_and_glb(fixtures_dir, tmp_path, capsys):
    src = _copy(fixtures_dir, tmp_path, "meshes", "cow_no_uv.obj")
    rc, out, err = _run(["unwrap", str(src)], capsys)
    assert rc == 0, err
    obj = tmp_path / "cow_no_uv_unwrapped.obj"
    (prim,) = load_mesh(obj).primitives
    assert prim.uvs is not None and "charts" in err
    rc, out, err = _run(["unwrap", str(src), "-o", str(tmp_path / "cow.glb")], capsys)
    assert rc == 0, err
    assert_valid(tmp_path / "cow.glb")


def test_unwrap_lightmap_keeps_texcoord0(fixtures_dir, tmp_path, capsys):
    src = _copy(fixtures_dir, tmp_path, "gltf", "NormalTangentMirrorTest.glb")
    rc, out, err = _run(["unwrap", str(src), "--lightmap"], capsys)
    assert rc == 0, err
    dst = tmp_path / "NormalTangentMirrorTest_unwrapped.glb"
    assert_valid(dst)
    (a,), (b,) = load_mesh(src).primitives, load_mesh(dst).primitives
    np.testing.assert_allclose(b.uvs[b.triangles], a.uvs[a.triangles], atol=6e-8)
    assert b.uvs1 is not None


def test_nan_and_zero_file_normals_are_repaired(tmp_path, capsys):
    (tmp_path / "n.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                                    "vn 0 0 1\nvn nan 0 0\nvn 0 0 0\n"
                                    "f 1/1/1 2/2/2 3/3/1\nf 1/1/1 3/3/1 4/4/3\n")
    rc, out, err = _run(["tangents", str(tmp_path / "n.obj")], capsys)
    assert rc == 0, err
    assert "2 normals repaired" in err
    assert_valid(tmp_path / "n.glb")
    prim = load_mesh(tmp_path / "n.glb").primitives[0]
    np.testing.assert_allclose(prim.normals, [[0, 0, 1]] * prim.n_vertices, atol=1e-6)
    rc, out, err = _run(["unwrap", str(tmp_path / "n.obj"), "-o", str(tmp_path / "u.glb")], capsys)
    assert rc == 0, err
    assert_valid(tmp_path / "u.glb")


def test_obj_fast_path_loads_no_scipy_trimesh_or_pillow(tmp_path):
    """The OBJ path (compiled reader, MikkTSpace, GLB writer) needs none of them:
    each would add a tenth of a second or more to every run."""
    p, n, uv, t = meshgen.height_field(160, 160)
    src = tmp_path / "big.obj"
    write_obj(src, [Primitive(positions=p, triangles=t, normals=n, uvs=uv)])
    code = ("import sys; from bumpkit.cli import main; rc = main(['tangents', sys.argv[1]]); "
            "print(rc, sorted(m for m in ('scipy.linalg', 'trimesh', 'PIL') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code, str(src)], capture_output=True, text=True)
    assert proc.stdout.split() == ["0", "[]"], proc.stdout + proc.stderr
    assert_valid(tmp_path / "big.glb")


@pytest.mark.parametrize("flag,value", [("--resolution", "8"), ("--resolution", "100000000"),
                                        ("--padding", "-3"), ("--padding", "1000")])
def test_unwrap_absurd_packing_options_are_usage_errors(fixtures_dir, tmp_path, capsys, flag, value):
    # --resolution 1e8 used to run xatlas's packer for minutes
    src = _copy(fixtures_dir, tmp_path, "meshes", "cow_no_uv.obj")
    with pytest.raises(SystemExit) as exc:
        main(["unwrap", str(src), flag, value, "-o", str(tmp_path / "u.glb")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"bumpkit: error: argument {flag}")
    assert not (tmp_path / "u.glb").exists()
