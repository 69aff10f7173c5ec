"""bumpkit verify: it passes correct normal maps + tangent frames and fails real mistakes.

Each case renders both normal buffers (bump-mapped and displaced-surface) from three
views at 160 px; a verdict is the threshold rule (every judged view: mean <= 5 deg and
p95 <= 10 deg). "Clearly" means the failing cases are far over it, not borderline.
"""

import json

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.errors import InputError
from bumpkit.io.images import read_image
from bumpkit.io.meshio import load_mesh
from bumpkit.render.context import get_context
from bumpkit.render.displace import texels_per_unit
from bumpkit.render.materials import Material
from bumpkit.mesh.model import MeshArrays
from bumpkit.render.prepare import prepare_primitive
from bumpkit.verify.height_check import default_scale, verify_mesh

SIZE = (160, 160)
VIEWS = 3


@pytest.fixture(scope="module")
def height(fixtures_dir):
    return read_image(fixtures_dir / "textures/SheetMetal002/SheetMetal002_1K-PNG_Displacement.png")


@pytest.fixture(scope="module")
def spot(fixtures_dir):
    prim = load_mesh(fixtures_dir / "meshes/spot_triangulated.obj").primitives[0]
    arrays, notices = prepare_primitive(prim, Material(), need_tangents=True, where="spot")
    assert any("tangents" in n for n in notices)
    return prim, arrays


@pytest.fixture(scope="module")
def mirror_test(fixtures_dir):
    prim = load_mesh(fixtures_dir / "gltf/NormalTangentMirrorTest.glb").primitives[0]
    assert prim.tangents is not None and (prim.tangents[:, 3] < 0).any() and (prim.tangents[:, 3] > 0).any()
    arrays, _ = prepare_primitive(prim, Material(), need_tangents=True)
    return arrays


@pytest.fixture(autouse=True)
def gl_clean():
    ctx = get_context()
    assert ctx.error == "GL_NO_ERROR"
    yield
    assert ctx.error == "GL_NO_ERROR"


def judged(result):
    return [v for v in result.views if v.judged]


def assert_passes(result):
    assert result.passed, [v.stats() for v in result.views]
    assert len(judged(result)) >= 2
    assert all(v.mean < 2.0 for v in judged(result))


def assert_fails_clearly(result):
    assert not result.passed
    worst = max(v.mean for v in judged(result))
    assert worst > 2 * result.threshold or max(v.p95 for v in judged(result)) > 3 * result.threshold


def test_bumpkit_output_on_spot_passes(spot, height):
    _, arrays = spot
    result = verify_mesh(arrays, height, n_views=VIEWS, size=SIZE, keep_images=False)
    assert_passes(result)


def test_mirror_test_model_with_its_own_tangents_passes(mirror_test, height):
    result = verify_mesh(mirror_test, height, n_views=VIEWS, size=SIZE, keep_images=False)
    assert_passes(result)


def test_wrong_green_convention_fails(spot, height):
    from bumpkit.maps.normalmap import height_to_normal

    _, arrays = spot
    tpu = texels_per_unit(arrays.positions, arrays.uvs, arrays.triangles, height.shape)
    scale = default_scale(height, tpu, 2.5)
    # a DirectX-convention map (green = -Y) used as the OpenGL map glTF expects
    n = height_to_normal(height, kernel="central", height_range=scale, texel_size=1 / tpu,
                         edge="wrap", convention="directx")
    directx_map = (n * 0.5 + 0.5).astype(np.float32)
    result = verify_mesh(arrays, height, normal_map=directx_map, convention="opengl", scale=scale,
                         n_views=VIEWS, size=SIZE, keep_images=False)
    assert_fails_clearly(result)
    # declared correctly, the same map passes (so the failure is the convention)
    ok = verify_mesh(arrays, height, normal_map=directx_map, convention="directx", scale=scale,
                     n_views=VIEWS, size=SIZE, keep_images=False)
    assert_passes(ok)


def test_flipped_handedness_on_mirrored_uvs_fails(mirror_test, height):
    flipped = MeshArrays(**{**mirror_test.__dict__})
    flipped.tangents = mirror_test.tangents * np.array([1, 1, 1, -1], np.float32)
    assert_fails_clearly(verify_mesh(flipped, height, n_views=VIEWS, size=SIZE, keep_images=False))


def test_handedness_ignored_on_mirrored_height_field_fails(height):
    """A generated mirrored-UV grid: w forced to +1 breaks only the mirrored half."""
    from bumpkit.mesh import meshgen
    from bumpkit.mesh.tangents.compute import compute_tangents

    p, n, uv, t = meshgen.height_field(32, 32, lambda x, y: 0.0 * x, mirrored_uv=True)
    p[:, 1] *= 0.5  # the mirrored layout has texels twice as wide in v: make them square
    r = compute_tangents(p, n, uv, t)
    good = MeshArrays(p[r.source_vertex], r.triangles, normals=n[r.source_vertex], uvs=uv[r.source_vertex],
                      tangents=r.tangents)
    assert (r.tangents[:, 3] < 0).any()
    views = [(0.0, 0.0), (20.0, 15.0), (-20.0, -15.0)]
    assert_passes(verify_mesh(good, height, views=views, size=SIZE, keep_images=False))
    bad = MeshArrays(**{**good.__dict__})
    bad.tangents = np.abs(r.tangents)
    result = verify_mesh(bad, height, views=views, size=SIZE, keep_images=False)
    assert not result.passed
    assert min(v.p95 for v in result.views) > 3 * result.threshold


def test_tangents_from_the_wrong_uv_set_fail(spot, height):
    from bumpkit.mesh.tangents.primitive import primitive_tangents
    from bumpkit.mesh.unwrap import lightmap_uvs

    prim, _ = spot
    two_sets = lightmap_uvs(prim)  # TEXCOORD_1 from xatlas: a different layout
    wrong, stats = primitive_tangents(two_sets, uv_set=1)
    assert stats.uv_set == 1
    arrays = MeshArrays(wrong.positions, wrong.triangles, normals=wrong.normals, uvs=wrong.uvs,
                        tangents=wrong.tangents)
    assert_fails_clearly(verify_mesh(arrays, height, n_views=VIEWS, size=SIZE, keep_images=False))


def _flattened(n16, factor):
    """An encoded 16-bit map with its slopes scaled by ``factor`` (a gentler relief, same convention)."""
    v = n16.astype(np.float64) / 65535 * 2 - 1
    v[..., :2] *= factor
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    return np.round((v * 0.5 + 0.5) * 65535).astype(np.uint16)


def test_normal_map_alone_fails_a_wrong_green_convention_by_its_curl(tmp_path, fixtures_dir, capsys):
    """Issue 17: a gentle map read with the wrong green sign shades within the threshold of the
    relief integrated from it (the render alone passed it); its curl says it is no height's map."""
    from bumpkit.io.images import write_image

    mesh = fixtures_dir / "meshes/spot_triangulated.obj"
    dx = _flattened(read_image(fixtures_dir / "textures/SheetMetal002/SheetMetal002_1K-PNG_NormalDX.png"), 0.1)
    write_image(tmp_path / "dx.png", dx)
    argv = ["verify", str(mesh), "--normal-map", str(tmp_path / "dx.png"), "--views", "2", "--size", "128"]
    assert main(argv + ["--normal-convention", "directx", "-o", str(tmp_path / "ok")]) == 0
    report = json.loads((tmp_path / "ok" / "report.json").read_text())
    assert report["verdict"] == "PASS" and report["integrability"]["verdict"] == "directx"
    capsys.readouterr()
    assert main(argv + ["--normal-convention", "opengl", "-o", str(tmp_path / "bad")]) == 3
    report = json.loads((tmp_path / "bad" / "report.json").read_text())
    assert report["verdict"] == "FAIL" and report["overall"]["mean_deg"] < 5  # the render alone passes it
    integ = report["integrability"]
    assert integ["verdict"] == "directx" and integ["curl_opengl"] > 5 * integ["curl_directx"]
    err = capsys.readouterr().err
    assert "read as opengl it is not the normal map of any height" in err and "verify FAIL" in err


def test_normal_map_alone_with_relief_along_one_axis_cannot_tell(tmp_path, fixtures_dir, capsys):
    from bumpkit.io.images import write_image
    from bumpkit.maps.normalmap import encode_normals, height_to_normal

    x = np.arange(512)
    ridge = np.ascontiguousarray(np.broadcast_to(0.5 + 0.5 * np.sin(2 * np.pi * x / 16)[None, :], (512, 512)),
                                 np.float32)
    write_image(tmp_path / "ridge.png", encode_normals(height_to_normal(ridge, height_range=1.0, texel_size=1.0), 16))
    rc = main(["verify", str(fixtures_dir / "meshes/spot_triangulated.obj"),
               "--normal-map", str(tmp_path / "ridge.png"),
               "--views", "2", "--size", "128", "-o", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert rc == 4, err
    assert json.loads((tmp_path / "r" / "report.json").read_text())["verdict"] == "cannot tell"
    assert "verify cannot tell" in err and "one texture axis" in err


def test_cli_verify_writes_report_and_sheet_and_exit_status(tmp_path, fixtures_dir, capsys):
    mesh = fixtures_dir / "meshes/spot_triangulated.obj"
    h = fixtures_dir / "textures/SheetMetal002/SheetMetal002_1K-PNG_Displacement.png"
    out = tmp_path / "report"
    assert main(["verify", str(mesh), "--height", str(h), "--views", "2", "--size", "128", "-o", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["passed"] and len(report["views"]) == 2
    for key in ("mean_deg", "p95_deg", "max_deg", "share_over_5deg"):
        assert key in report["overall"] and key in report["views"][0]
    sheet = read_image(out / "contact_sheet.png")
    assert sheet.ndim == 3 and sheet.shape[0] > 256
    assert "PASS" in capsys.readouterr().err
    # the DirectX map of the asset used as an OpenGL map: exit 3; no overwrite without -f (exit 1)
    dx = fixtures_dir / "textures/SheetMetal002/SheetMetal002_1K-PNG_NormalDX.png"
    assert main(["verify", str(mesh), "--height", str(h), "--normal-map", str(dx), "--scale", "0.03",
                 "--views", "2", "--size", "128", "-o", str(out)]) == 1
    assert "exists" in capsys.readouterr().err
    assert main(["verify", str(mesh), "--height", str(h), "--normal-map", str(dx), "--scale", "0.03",
                 "--views", "2", "--size", "128", "-o", str(out), "-f"]) == 3  # FAIL, not an input error
    report = json.loads((out / "report.json").read_text())
    assert not report["passed"] and all(v["failed"] for v in report["views"])
    err = capsys.readouterr().err
    assert "FAIL" in err and "failed view0" in err and "mean" in err and "map texels x" in err


def test_verify_bad_input(tmp_path, fixtures_dir, capsys):
    h = fixtures_dir / "textures/SheetMetal002/SheetMetal002_1K-PNG_Displacement.png"
    assert main(["verify", str(fixtures_dir / "meshes/cow_no_uv.obj"), "--height", str(h)]) == 1
    err = capsys.readouterr().err
    assert "texture coordinates" in err and "Traceback" not in err
    assert main(["verify", str(fixtures_dir / "meshes/spot_triangulated.obj"),
                 "--height", str(tmp_path / "missing.png")]) == 1
    assert "missing.png" in capsys.readouterr().err
    arrays = MeshArrays(np.zeros((3, 3), np.float32), np.array([[0, 1, 2]]), normals=np.zeros((3, 3)),
                        uvs=np.zeros((3, 2)), tangents=np.zeros((3, 4)))
    with pytest.raises(InputError, match="pixel type"):
        verify_mesh(arrays, np.zeros((4, 4), np.int32))
    with pytest.raises(InputError, match="cannot describe the same texels"):
        verify_mesh(arrays, np.zeros((4, 4), np.float32), normal_map=np.zeros((4, 8, 3), np.uint8), scale=0.1)
    with pytest.raises(InputError, match="scale"):
        verify_mesh(arrays, np.zeros((4, 4), np.float32), scale=float("nan"))


@pytest.mark.parametrize("argv, message", [
    (["--views", "100000"], "argument --views: must be in [1, 64]"),  # ran for hours
    (["--views", "0"], "argument --views: must be in [1, 64]"),
    (["--threshold", "-1"], "argument --threshold: must be a positive number"),  # could never pass
])
def test_verify_absurd_options_are_usage_errors(argv, message, tmp_path, fixtures_dir, capsys):
    h = fixtures_dir / "textures/SheetMetal002/SheetMetal002_1K-PNG_Displacement.png"
    with pytest.raises(SystemExit) as exc:
        main(["verify", str(fixtures_dir / "meshes/spot_triangulated.obj"), "--height", str(h),
              "-o", str(tmp_path / "report"), *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("bumpkit: error: ") and message in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_views_face_a_flat_asset_and_orbit_a_round_one(mirror_test, spot):
    from bumpkit.render.camera import direction_from_angles
    from bumpkit.verify.height_check import choose_views

    flat = choose_views(mirror_test.positions, mirror_test.triangles, 6)
    dirs = np.array([direction_from_angles(a, e) for a, e in flat])
    assert np.allclose(dirs @ np.array([0, 0, 1.0]), np.cos(np.radians(35)), atol=1e-3)  # the test model faces +Z
    _, arrays = spot
    ring = choose_views(arrays.positions, arrays.triangles, 6)
    assert len({round(a) % 360 for a, _ in ring}) == 6 and max(abs(e) for _, e in ring) <= 20
