"""``bumpkit bake LOW --high HIGH`` and ``bumpkit verify LOW --normal-map MAP --high HIGH`` end to
end: maps that decode right, a GLB the Khronos validator passes, bad input refused cleanly."""

import dataclasses
import json

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.io.images import read_image
from bumpkit.io.meshio import load_mesh
from bumpkit.io.obj import write_obj

from bake_fixtures import mirrored_sphere, subdivide_displace
from gltf_validator import assert_valid


def _run(argv, capsys):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def meshes(tmp_path_factory):
    d = tmp_path_factory.mktemp("bake_meshes")
    low = mirrored_sphere()
    high = subdivide_displace(low, 6, amplitude=0.03)
    write_obj(d / "low.obj", [low])
    write_obj(d / "high.obj", [high])
    return d / "low.obj", d / "high.obj", low, high


FAST = ["--size", 64, "--samples", 1]


def test_bake_writes_maps_report_and_a_valid_glb(meshes, tmp_path, capsys):
    low, high, _, _ = meshes
    out = tmp_path / "maps"
    glb = tmp_path / "low.glb"
    rc, _, err = _run(["bake", low, "--high", high, "--maps", "normal,ao,height,object-normal", *FAST,
                       "--ao-rays", 4, "--bits", 16, "-o", out, "--glb", glb], capsys)
    assert rc == 0, err
    assert "height range" in err and "rays front" in err
    names = sorted(p.name for p in out.iterdir())
    assert names == ["ao.png", "bake.json", "height.png", "normal.png", "object_normal.png"]
    normal = read_image(out / "normal.png")
    assert normal.shape == (64, 64, 3) and normal.dtype == np.uint16
    report = json.loads((out / "bake.json").read_text())
    lo, hi = report["height_range"]
    assert lo < 0 < hi and report["missed_texels"] == 0 and report["convention"] == "opengl"
    assert_valid(glb)
    written = load_mesh(glb).primitives[0]
    assert written.tangents is not None and written.uvs is not None
    import pygltflib

    doc = pygltflib.GLTF2().load(str(glb))
    material = doc.materials[doc.meshes[0].primitives[0].material]
    assert material.normalTexture is not None and material.occlusionTexture is not None
    # the renderer reads both back: the baked AO is the occlusion map it shades with
    from bumpkit.render.gltfmaterial import material_for_primitive

    mesh = load_mesh(glb)
    shading = material_for_primitive(mesh, mesh.primitives[0])
    ao = np.asarray(shading.occlusion_map)
    np.testing.assert_array_equal(ao if ao.ndim == 2 else ao[..., 0], read_image(out / "ao.png"))
    assert shading.occlusion_strength == 1.0 and shading.normal_map is not None
    rc, _, err = _run(["render", glb, "--size", 64, "-o", tmp_path / "shaded.png"], capsys)
    assert rc == 0, err


def test_glb_keeps_the_low_polys_material(meshes, tmp_path, capsys):
    """--glb adds the baked maps to LOW's own material (an OBJ's .mtl colour, then that same
    file as glTF), instead of a fresh one."""
    import pygltflib

    low, high, _, _ = meshes
    (tmp_path / "m.mtl").write_text("newmtl skin\nKd 0.8 0.2 0.4\n")
    obj = tmp_path / "low_mtl.obj"
    obj.write_text("mtllib m.mtl\nusemtl skin\n" + low.read_text())
    gltf_low = tmp_path / "low_mtl.glb"
    for src, out in ((obj, tmp_path / "a.glb"), (gltf_low, tmp_path / "b.glb")):
        if src == gltf_low:
            rc, _, err = _run(["tangents", obj, "-o", gltf_low], capsys)
            assert rc == 0, err
        rc, _, err = _run(["bake", src, "--high", high, "--maps", "normal,ao", *FAST, "--ao-rays", 4,
                           "-o", tmp_path / f"maps_{out.stem}", "--glb", out], capsys)
        assert rc == 0, err
        assert_valid(out)
        doc = pygltflib.GLTF2().load(str(out))
        assert len(doc.materials) == 1
        material = doc.materials[doc.meshes[0].primitives[0].material]
        assert material.name == "skin"
        np.testing.assert_allclose(material.pbrMetallicRoughness.baseColorFactor[:3], [0.8, 0.2, 0.4], atol=1e-6)
        assert material.normalTexture is not None and material.occlusionTexture is not None


def test_float_maps_are_exr(meshes, tmp_path, capsys):
    low, high, _, _ = meshes
    rc, _, err = _run(["bake", low, "--high", high, "--maps", "normal,height", *FAST, "--bits", 32,
                       "-o", tmp_path / "f"], capsys)
    assert rc == 0, err
    h = read_image(tmp_path / "f" / "height.exr")
    assert h.dtype == np.float32 and np.abs(h).max() < 0.1


def test_bake_is_byte_identical_twice(meshes, tmp_path, capsys):
    low, high, _, _ = meshes
    for name in ("a", "b"):
        assert _run(["bake", low, "--high", high, "--maps", "normal,ao", *FAST, "--ao-rays", 4,
                     "-o", tmp_path / name], capsys)[0] == 0
    for f in ("normal.png", "ao.png"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()


def test_existing_outputs_need_force(meshes, tmp_path, capsys):
    low, high, _, _ = meshes
    out = tmp_path / "maps"
    argv = ["bake", low, "--high", high, *FAST, "-o", out]
    assert _run(argv, capsys)[0] == 0
    before = (out / "normal.png").read_bytes()
    (out / "normal.png").write_bytes(b"keep")
    rc, _, err = _run(argv, capsys)
    assert rc == 1 and err.count("\n") == 1 and "exists" in err and "--force" in err
    assert (out / "normal.png").read_bytes() == b"keep"
    assert _run(argv + ["-f"], capsys)[0] == 0
    assert (out / "normal.png").read_bytes() == before


def _one_error(rc, err, *words):
    assert rc != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bumpkit: error:"), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], lines[0]


def test_bad_input(meshes, tmp_path, capsys):
    low, high, low_prim, _ = meshes
    out = tmp_path / "out"
    garbage = tmp_path / "garbage.obj"
    garbage.write_bytes(b"\x00\x01 not a mesh \xff" * 10)
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing\nv 0 0 0\n")
    missing = tmp_path / "missing.obj"
    no_uv = tmp_path / "no_uv.obj"
    write_obj(no_uv, [dataclasses.replace(low_prim, uvs=None)])
    cage = tmp_path / "cage.obj"
    write_obj(cage, [mirrored_sphere(8, 16)])
    cases = [
        (["bake", low, "--high", missing], ["missing.obj"]),
        (["bake", missing, "--high", high], ["missing.obj"]),
        (["bake", low, "--high", garbage], ["garbage.obj"]),
        (["bake", low, "--high", empty], ["empty.obj"]),
        (["bake", empty, "--high", high], ["empty.obj"]),
        (["bake", no_uv, "--high", high], ["no UVs", "bumpkit unwrap", "--unwrap"]),
        (["bake", low, "--high", high, "--cage", cage], ["topology"]),
    ]
    for argv, words in cases:
        rc, _, err = _run(argv + ["--size", 16, "-o", out], capsys)
        _one_error(rc, err, *words)
        assert not out.exists()
    for bad in (["--size", 100000], ["--size", 0], ["--samples", 0], ["--samples", 10**6], ["--maps", "spec"],
                ["--ray-front", -1], ["--ray-back", "nan"], ["--bits", 12]):
        with pytest.raises(SystemExit) as exit_info:
            main([str(a) for a in ["bake", low, "--high", high, "-o", out, *bad]])
        err = capsys.readouterr().err
        assert exit_info.value.code == 2 and err.startswith("bumpkit: error:") and not out.exists(), (bad, err)


def test_nan_positions_refused(meshes, tmp_path, capsys):
    low, high, _, _ = meshes
    text = low.read_text().splitlines()
    first_v = next(i for i, line in enumerate(text) if line.startswith("v "))
    text[first_v] = "v nan 0 0"
    bad = tmp_path / "nan.obj"
    bad.write_text("\n".join(text) + "\n")
    rc, _, err = _run(["bake", bad, "--high", high, *FAST, "-o", tmp_path / "o"], capsys)
    _one_error(rc, err, "NaN")
    assert not (tmp_path / "o").exists()


def test_short_rays_warn(meshes, tmp_path, capsys):
    low, high, _, _ = meshes
    rc, _, err = _run(["bake", low, "--high", high, *FAST, "--ray-front", 0.002, "--ray-back", 0.002,
                       "-o", tmp_path / "o"], capsys)
    assert rc == 0
    assert "warning" in err and "missed the high-poly" in err and "--ray-front" in err


def test_overlapping_charts_warn(meshes, tmp_path, capsys):
    low, high, low_prim, _ = meshes
    uv = low_prim.uvs.copy()
    right = uv[:, 0] > 0.5
    uv[right, 0] = 1.0 - uv[right, 0]
    stacked = tmp_path / "stacked.obj"
    write_obj(stacked, [dataclasses.replace(low_prim, uvs=uv)])
    rc, _, err = _run(["bake", stacked, "--high", high, *FAST, "-o", tmp_path / "o"], capsys)
    assert rc == 0 and "warning: UV charts overlap" in err


def test_pattern_bake_still_reads_naturally(meshes, tmp_path, capsys):
    low, _, _, _ = meshes
    rc, _, err = _run(["bake", low, "--size", 32, "-o", tmp_path / "star.png"], capsys)
    assert rc == 0 and (tmp_path / "star.png").exists(), err


@pytest.mark.parametrize("extra, flag", [
    (["--high", "{high}", "--pattern", "checker"], "--pattern"),
    (["--high", "{high}", "--center"], "--center"),
    (["--samples", "2"], "--samples"),
    (["--high", "{high}", "--unwrap"], "--unwrap"),
    (["--padding", "full"], "--padding"),
])
def test_contradicting_flags_are_usage_errors(meshes, tmp_path, capsys, extra, flag):
    """Options that contradict exit 2 naming the option, as every command's do (README: Errors)."""
    low, high, _, _ = meshes
    argv = ["bake", low, *[a.format(high=high) for a in extra], "-o", tmp_path / "out.png"]
    with pytest.raises(SystemExit) as stop:
        main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and f"argument {flag}" in err and err.count("\n") == 1, err
    assert not (tmp_path / "out.png").exists()
