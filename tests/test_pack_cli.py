"""``--pack`` on ``bumpkit tangents`` and ``bake --glb``, and ``pack`` as a batch operation: each
writes what ``bumpkit pack`` with its defaults (or the recipe's options) writes, checked by the
packed file's extensions, its decoded content and, for the batch, byte equality with the command."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
from batch_helpers import make_library

from bumpkit.cli import main
from bumpkit.io.gltf_read import read_gltf
from bumpkit.io.images import encode_png
from bumpkit.mesh.scene import scene_arrays
from bumpkit.pack import pack as pack_module

from gltf_validator import validate


def _json(path) -> dict:
    data = path.read_bytes()
    (length,) = struct.unpack_from("<I", data, 12)
    return json.loads(data[20:20 + length])


def _normal_png(path, size=16):
    y, x = np.mgrid[0:size, 0:size] / size
    n = np.dstack([0.3 * np.sin(2 * np.pi * x), 0.3 * np.cos(2 * np.pi * y), np.ones_like(x)])
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    path.write_bytes(encode_png(np.round((n * 0.5 + 0.5) * 255).astype(np.uint8)))
    return path


def test_tangents_pack_writes_the_packed_glb(fixtures_dir, tmp_path, capsys):
    mesh = fixtures_dir / "meshes" / "spot_triangulated.obj"
    normal = _normal_png(tmp_path / "n.png")
    plain, packed = tmp_path / "plain.glb", tmp_path / "packed.glb"
    assert main(["tangents", str(mesh), "--normal-map", str(normal), "-o", str(plain)]) == 0
    assert main(["tangents", str(mesh), "--normal-map", str(normal), "-o", str(packed), "--pack"]) == 0
    assert "packed" in capsys.readouterr().err
    doc = _json(packed)
    assert {"KHR_texture_basisu", "EXT_meshopt_compression", "KHR_mesh_quantization"} <= set(doc["extensionsRequired"])
    assert packed.stat().st_size < plain.stat().st_size
    a, b = scene_arrays(read_gltf(plain)), scene_arrays(read_gltf(packed))
    assert len(a.triangles) == len(b.triangles)
    extent = float(np.ptp(a.positions, axis=0).max())
    assert np.abs(np.sort(a.positions, 0) - np.sort(b.positions, 0)).max() <= extent / (2 ** 14 - 1)
    assert validate(packed)["numErrors"] == 0


def test_pack_refuses_a_gltf_output_before_the_work(fixtures_dir, tmp_path, capsys):
    out = tmp_path / "t.gltf"
    with pytest.raises(SystemExit) as exit_:
        main(["tangents", str(fixtures_dir / "meshes" / "spot_triangulated.obj"), "-o", str(out), "--pack"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "--pack" in err and ".glb" in err and "Traceback" not in err
    assert not out.exists()


def test_bake_glb_pack(fixtures_dir, tmp_path, capsys):
    glb = tmp_path / "star.glb"
    assert main(["bake", str(fixtures_dir / "meshes" / "spot_triangulated.obj"), "--size", "32",
                 "-o", str(tmp_path / "star.png"), "--glb", str(glb), "--pack"]) == 0
    capsys.readouterr()
    doc = _json(glb)
    assert "KHR_texture_basisu" in doc["extensionsRequired"] and {i["mimeType"] for i in doc["images"]} == {
        "image/ktx2"}
    assert (tmp_path / "star.png").exists()


def test_a_failed_pack_leaves_no_output(tmp_path, fixtures_dir, monkeypatch, capsys):
    def broken(*_args, **_kwargs):
        raise pack_module.InputError("broken on purpose")

    monkeypatch.setattr(pack_module, "pack_gltf", broken)
    out = tmp_path / "t.glb"
    assert main(["tangents", str(fixtures_dir / "meshes" / "spot_triangulated.obj"), "-o", str(out), "--pack"]) == 1
    assert "broken on purpose" in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.iterdir())


PACK_STEP = """
[[step]]
name = "pack"
op = "pack"
inputs = ["@tangents"]
output = "{stem}_packed.glb"
[step.options]
max-size = 8
quality = "low"
"""


@pytest.mark.parametrize("extra", [PACK_STEP])
def test_pack_as_a_batch_step_writes_what_the_command_writes(tmp_path, capsys, extra):
    recipe = make_library(tmp_path / "lib", n=1, size=16, extra=extra)
    assert main(["batch", str(recipe)]) == 0, capsys.readouterr().err
    out = recipe.parent / "out"
    single = tmp_path / "single.glb"
    assert main(["pack", str(out / "a0.glb"), "-o", str(single), "--max-size", "8", "--quality", "low"]) == 0
    capsys.readouterr()
    assert (out / "a0_packed.glb").read_bytes() == single.read_bytes()
    assert "EXT_meshopt_compression" in _json(single)["extensionsRequired"]


# --------------------------------------------------------------------------- bad input (issue 18, section 4)

def _glb_parts(path):
    data = path.read_bytes()
    (length,) = struct.unpack_from("<I", data, 12)
    doc = json.loads(data[20:20 + length])
    (blen,) = struct.unpack_from("<I", data, 20 + length)
    return doc, data[28 + length:28 + length + blen]


@pytest.mark.parametrize("required", [["EXT_foo_bar", "EXT_other_thing"], ["KHR_draco_mesh_compression"]])
def test_unknown_required_extensions_are_refused_by_name(fixtures_dir, tmp_path, capsys, required):
    from hostile_gltf import glb

    doc, blob = _glb_parts(fixtures_dir / "gltf" / "NormalTangentMirrorTest.glb")
    doc["extensionsUsed"] = doc["extensionsRequired"] = required
    src = tmp_path / "in.glb"
    src.write_bytes(glb(doc, blob))
    out = tmp_path / "out.glb"
    assert main(["pack", str(src), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert all(name in err for name in required) and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


def test_sides_not_multiples_of_4_are_resized_with_a_warning(tmp_path):
    from test_pack_textures import _textured_glb

    from bumpkit.pack.pack import pack_gltf

    result = pack_gltf(_textured_glb(tmp_path / "in.glb", size=30))
    assert any("resized 30x30 -> 28x28 on its unit vectors (sides must be multiples of 4)" in line
               for line in result.lines), result.lines
    assert any("KTX2 28x28, 5 levels" in line for line in result.lines)


def test_an_already_packed_file_is_decoded_and_packed_once_more_not_twice(fixtures_dir, tmp_path, capsys):
    """meshopt views are decoded and re-encoded (same geometry, about the same size); KTX2 images are
    kept byte for byte (never a second lossy encoding)."""
    once, twice = tmp_path / "once.glb", tmp_path / "twice.glb"
    assert main(["pack", str(fixtures_dir / "gltf" / "NormalTangentMirrorTest.glb"), "-o", str(once),
                 "--max-size", "64"]) == 0
    assert main(["pack", str(once), "-o", str(twice)]) == 0
    err = capsys.readouterr().err
    assert err.count("already KTX2, kept") == 4
    doc1, blob1 = _glb_parts(once)
    doc2, blob2 = _glb_parts(twice)

    def images(doc, blob):
        views = [doc["bufferViews"][im["bufferView"]] for im in doc["images"]]
        return sorted(blob[v.get("byteOffset", 0):v.get("byteOffset", 0) + v["byteLength"]] for v in views)

    assert images(doc1, blob1) == images(doc2, blob2)
    a, b = scene_arrays(read_gltf(once)), scene_arrays(read_gltf(twice))
    extent = float(np.ptp(a.positions, axis=0).max())
    assert len(a.triangles) == len(b.triangles)
    assert np.abs(np.sort(a.positions, 0) - np.sort(b.positions, 0)).max() <= extent / (2 ** 14 - 1)
    assert abs(twice.stat().st_size - once.stat().st_size) < 0.05 * once.stat().st_size
