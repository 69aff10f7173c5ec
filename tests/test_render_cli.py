"""`bumpkit render` end to end: maps from the glTF material or flags, notices, outputs, bad input."""

import numpy as np
import pytest

import bumpkit.render.context as context_mod
from bumpkit.cli import main
from bumpkit.io.images import read_image

TEX = "textures/SheetMetal002/SheetMetal002_1K-PNG_"


@pytest.fixture
def paths(fixtures_dir):
    return {
        "glb": fixtures_dir / "gltf/NormalTangentMirrorTest.glb",
        "spot": fixtures_dir / "meshes/spot_triangulated.obj",
        "cow": fixtures_dir / "meshes/cow_no_uv.obj",
        "normal": fixtures_dir / f"{TEX}NormalGL.png",
        "height": fixtures_dir / f"{TEX}Displacement.png",
        "color": fixtures_dir / f"{TEX}Color.png",
        "rough": fixtures_dir / f"{TEX}Roughness.png",
        "opacity": fixtures_dir / f"{TEX}Opacity.png",
    }


def run(args, capsys):
    status = main(args)
    captured = capsys.readouterr()
    return status, captured.err


def test_gltf_material_and_summary(tmp_path, paths, capsys):
    out = tmp_path / "glb.png"
    status, err = run(["render", str(paths["glb"]), "--size", "96", "--view", "front", "-o", str(out)], capsys)
    assert status == 0 and "rendered NormalTangentMirrorTest.glb" in err
    assert "no tangents" not in err  # the file has its own
    image = read_image(out)
    assert image.shape == (96, 96, 4) and image.dtype == np.uint8
    assert 0.2 < (image[..., 3] > 0).mean() < 0.9


def test_flags_maps_and_notices(tmp_path, paths, capsys):
    out = tmp_path / "spot.png"
    status, err = run(["render", str(paths["spot"]), "--normal-map", str(paths["normal"]),
                       "--base", str(paths["color"]),
                       "--roughness", str(paths["rough"]), "--size", "64x48", "--view", "iso", "--view", "front",
                       "-o", str(out)], capsys)
    assert status == 0
    assert "computed mikktspace tangents" in err and "no normals" in err
    assert read_image(out).shape == (48, 128, 4)  # two views side by side


def test_alpha_mask_cuts_coverage(tmp_path, paths, capsys):
    full, cut = tmp_path / "full.png", tmp_path / "cut.png"
    base = ["render", str(paths["spot"]), "--size", "64", "--msaa", "0", "--view", "front"]
    assert run(base + ["-o", str(full)], capsys)[0] == 0
    assert run(base + ["--alpha", str(paths["opacity"]), "--alpha-cutoff", "0.5", "-o", str(cut)], capsys)[0] == 0
    a, b = (read_image(p)[..., 3] > 0 for p in (full, cut))
    assert b.sum() < 0.95 * a.sum() and not (b & ~a).any()


def test_displacement_and_lightmap(tmp_path, paths, capsys):
    out = tmp_path / "disp.png"
    status, _ = run(["render", str(paths["spot"]), "--height", str(paths["height"]), "--displace", "0.02",
                     "--size", "64", "-o", str(out)], capsys)
    assert status == 0 and (read_image(out)[..., 3] > 0).any()
    out2 = tmp_path / "lm.png"
    status, err = run(["render", str(paths["spot"]), "--lightmap", str(paths["color"]), "--size", "64",
                       "-o", str(out2)], capsys)
    assert status == 0 and "light-map UVs with xatlas" in err


def test_existing_output_and_input_are_protected(tmp_path, paths, capsys):
    out = tmp_path / "o.png"
    out.write_bytes(b"keep")
    status, err = run(["render", str(paths["spot"]), "--size", "32", "-o", str(out)], capsys)
    assert status == 1 and "exists" in err and out.read_bytes() == b"keep"
    assert run(["render", str(paths["spot"]), "--size", "32", "-o", str(out), "-f"], capsys)[0] == 0
    assert read_image(out).shape == (32, 32, 4)
    status, err = run(["render", str(paths["spot"]), "--base", str(out), "--size", "32", "-o", str(out), "-f"], capsys)
    assert status == 1 and err.count("\n") == 1


@pytest.mark.parametrize("extra, message", [
    (["--normal-map", "{height}"], "3 channels"),
    (["--height", "{height}"], "argument --height: --height IMG and --displace S go together"),
    (["--size", "0x10"], "argument --size: each side must be in [1, 16384] pixels"),
    (["--light", "0,0,0"], "argument --light: must not be zero"),
    (["--view", "sideways"], "view"),
    (["--gloss", "{missing}"], "missing.png"),
    # absurd values that used to render without complaint
    (["--ambient", "-1"], "argument --ambient: must be >= 0"),
    (["--specular", "-0.5"], "argument --specular: must be >= 0"),
    (["--msaa", "1000"], "argument --msaa: must be 0 (off) or a power of two up to 64"),
    (["--base-color", "2,0,0"], "argument --base-color: each component must be in [0, 1]: '2,0,0'"),
    (["--emissive-factor", "-1,0,0"], "argument --emissive-factor: each component must be >= 0: '-1,0,0'"),
    # refused before the render, not after it with the mesh's notices already printed
    (["-o", "{out_gif}"], "bad.gif: render writes sRGB .png, .jpg or .webp"),
])
def test_bad_arguments_are_one_line_errors(tmp_path, paths, capsys, extra, message):
    out = tmp_path / "bad.png"
    extra = [e.format(height=paths["height"], missing=tmp_path / "missing.png", out_gif=tmp_path / "bad.gif")
             for e in extra]
    try:
        status = main(["render", str(paths["spot"]), "-o", str(out), *extra])
    except SystemExit as exc:  # usage errors (bad option values)
        status = exc.code
    err = capsys.readouterr().err
    assert status in (1, 2) and message in err and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("bumpkit: error: ")
    assert list(tmp_path.iterdir()) == []


def test_mesh_without_uvs(tmp_path, paths, capsys):
    out = tmp_path / "cow.png"
    status, err = run(["render", str(paths["cow"]), "--normal-map", str(paths["normal"]), "-o", str(out)], capsys)
    assert status == 1 and "texture coordinates" in err and not out.exists()
    assert err.count("\n") == 1 and "(bumpkit unwrap MESH -o OUT.glb)" in err  # a command that exists
    # without maps no UVs are needed (documented): it renders, with computed normals
    status, err = run(["render", str(paths["cow"]), "--size", "32", "-o", str(out)], capsys)
    assert status == 0 and "no normals" in err


def test_no_gl_context_is_one_clear_error(tmp_path, paths, capsys, monkeypatch):
    import moderngl

    def fail(**kwargs):
        raise Exception("eglInitialize failed: EGL_NOT_INITIALIZED")

    monkeypatch.setattr(context_mod, "_context", None)
    monkeypatch.setattr(moderngl, "create_standalone_context", fail)
    out = tmp_path / "x.png"
    status, err = run(["render", str(paths["spot"]), "--size", "32", "-o", str(out)], capsys)
    assert status == 1 and err.startswith("bumpkit: error: cannot create an OpenGL")
    assert "apt-get install" in err and err.count("\n") == 1 and not out.exists()


def test_gltf_material_decoding(paths):
    """NormalTangentMirrorTest's material: base colour, normal and metallic-roughness textures."""
    from bumpkit.io.meshio import load_mesh
    from bumpkit.render.gltfmaterial import material_for_primitive
    from bumpkit.render.materials import check_material

    mesh = load_mesh(paths["glb"])
    m = check_material(material_for_primitive(mesh, mesh.primitives[0]))
    assert m.normal_map is not None and m.normal_map.shape[2] == 3 and m.normal_convention == "opengl"
    assert m.base_map is not None and m.double_sided and m.alpha_mode == "opaque"
    # roughness lives in green; gloss = 1 - roughness x roughnessFactor (1.0 here)
    doc = mesh.document
    mr_index = doc.materials[0].pbrMetallicRoughness.metallicRoughnessTexture.index
    import imagecodecs
    view = doc.bufferViews[doc.images[doc.textures[mr_index].source].bufferView]
    raw = imagecodecs.imread(bytes(mesh.buffers[view.buffer][view.byteOffset or 0:][:view.byteLength]))
    # an 8-bit map with roughnessFactor 1 stays 8-bit, exactly: gloss = 1 - G/255 = (255 - G)/255
    assert m.gloss_map.dtype == np.uint8
    np.testing.assert_array_equal(m.gloss_map, 255 - raw[..., 1])
    # metallic is the blue channel as stored (metallicFactor multiplies it in the shader)
    np.testing.assert_array_equal(m.metallic_map, raw[..., 2])


def test_16_bit_and_float_output(tmp_path, paths, capsys):
    base = ["render", str(paths["spot"]), "--size", "32", "--msaa", "0", "--view", "front"]
    assert run(base + ["-o", str(tmp_path / "a.png")], capsys)[0] == 0
    assert run(base + ["--bits", "16", "-o", str(tmp_path / "b.png")], capsys)[0] == 0
    assert run(base + ["--bits", "32", "-o", str(tmp_path / "c.exr")], capsys)[0] == 0
    a, b, c = (read_image(tmp_path / n) for n in ("a.png", "b.png", "c.exr"))
    assert (a.dtype, b.dtype, c.dtype) == (np.uint8, np.uint16, np.float32)
    # the same frame at three depths: 16-bit rounds to the 8-bit value, float is its linear colour
    assert np.abs(b.astype(np.int64) / 257.0 - a).max() <= 0.51
    from bumpkit.maps.colour import linear_to_srgb
    assert np.abs(np.round(linear_to_srgb(c[..., :3]) * 255) - a[..., :3]).max() <= 1
    status, err = run(base + ["--bits", "32", "-o", str(tmp_path / "d.png")], capsys)
    assert status == 1 and ".exr" in err
