"""Hostile files, round two: what a file costs is bounded by the file (issue 23, sections 3 and 4)."""

import io
import json
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import pygltflib
from PIL import Image

from bumpkit.bake.highpoly import BakeOptions, bake_maps
from bumpkit.io import images as images_module
from bumpkit.io.gltf_write import gltf_bytes
from bumpkit.io.meshio import load_mesh

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
from bench_raster import piled_low, plane  # noqa: E402


def _shared_texture_obj(folder, k=60, size=64):
    """An OBJ whose ``k`` materials all paint the same texture file (one quad each)."""
    rng = np.random.default_rng(1)
    Image.fromarray(rng.integers(0, 255, (size, size, 3), dtype=np.uint8)).save(folder / "shared.png")
    (folder / "m.mtl").write_text("".join(f"newmtl m{i}\nKd 1 1 1\nmap_Kd shared.png\n" for i in range(k)))
    lines = ["mtllib m.mtl", "vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1"]
    for i in range(k):
        lines += [f"v {i} 0 0", f"v {i + 1} 0 0", f"v {i + 1} 1 0", f"v {i} 1 0", f"o part{i}", f"usemtl m{i}",
                  f"f {4 * i + 1}/1 {4 * i + 2}/2 {4 * i + 3}/3", f"f {4 * i + 1}/1 {4 * i + 3}/3 {4 * i + 4}/4"]
    (folder / "scene.obj").write_text("\n".join(lines) + "\n")
    return folder / "scene.obj"


def test_one_texture_shared_by_many_obj_materials_is_read_and_embedded_once(tmp_path, monkeypatch):
    path = _shared_texture_obj(tmp_path)
    saves = []
    original = Image.Image.save
    monkeypatch.setattr(Image.Image, "save", lambda self, *a, **k: (saves.append(1), original(self, *a, **k))[1])
    mesh = load_mesh(path)
    assert len(mesh.primitives) == 60
    textures = {id(p.material.base_color_texture) for p in mesh.primitives}
    assert len(textures) == 1 and len(saves) == 1  # one decode and re-encode for the 60 materials
    data = gltf_bytes(mesh.primitives, source=mesh)
    doc = pygltflib.GLTF2.load_from_bytes(data)
    assert len(doc.materials) == 60 and len(doc.images) == 1 and len(doc.textures) == 1
    assert {m.pbrMetallicRoughness.baseColorTexture.index for m in doc.materials} == {0}
    one = len(mesh.primitives[0].material.base_color_texture)
    blob = doc.binary_blob()
    assert one < len(blob) < one + 60 * 300  # the image once (60 quads' vertices beside it), not 60 times
    # the embedded image is the texture's pixels
    view = doc.bufferViews[doc.images[0].bufferView]
    embedded = np.asarray(Image.open(io.BytesIO(blob[view.byteOffset:view.byteOffset + view.byteLength])))
    assert np.array_equal(embedded, np.asarray(Image.open(tmp_path / "shared.png")))


def test_render_decodes_a_texture_shared_by_many_materials_once(tmp_path, monkeypatch):
    from bumpkit.render import gltfmaterial
    from bumpkit.render.prepare import prepare_file

    mesh = load_mesh(_shared_texture_obj(tmp_path))
    calls = []
    decode = images_module.decode_image
    monkeypatch.setattr(gltfmaterial, "decode_image", lambda *a, **k: (calls.append(1), decode(*a, **k))[1])
    scene = prepare_file(mesh)
    assert len(scene.materials) == 60 and len(calls) == 1
    assert all(m.base_map is scene.materials[0].base_map for m in scene.materials)
    assert np.array_equal(scene.materials[0].base_map.shape[:2], (64, 64))


def _glb_with_image_view(tmp_path, payload: bytes, mime: str = "image/png"):
    from hostile_gltf import base_gltf, glb

    gltf, blob = base_gltf()
    view = gltf["bufferViews"][gltf["images"][0]["bufferView"]]
    start = len(blob)
    blob = blob + payload
    view.update(byteOffset=start, byteLength=len(payload))
    gltf["buffers"][0]["byteLength"] = len(blob)
    gltf["images"][0]["mimeType"] = mime
    path = tmp_path / "in.glb"
    path.write_bytes(glb(gltf, blob))
    return path


def test_embedded_image_that_is_not_an_image_is_refused_as_a_uri_image_is(tmp_path, capsys):
    from bumpkit.cli import main
    from bumpkit.errors import InputError

    html = b"<!doctype html><html><script>alert(1)</script></html>"
    path = _glb_with_image_view(tmp_path, html)
    mesh = load_mesh(path)
    with pytest.raises(InputError, match=r"images\[0\] \(bufferView \d+\) is not a PNG, JPEG, KTX2, WebP or AVIF"):
        gltf_bytes(mesh.primitives, source=mesh)
    for out in (tmp_path / "out.glb", tmp_path / "out.gltf"):
        assert main(["tangents", str(path), "-o", str(out)]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "is not a PNG, JPEG" in err[0], err
        assert not out.exists() and not (tmp_path / "out_image0.png").exists()


def test_embedded_image_with_a_wrong_mime_type_gets_the_one_its_bytes_carry(tmp_path):
    buf = io.BytesIO()
    Image.new("RGB", (4, 4), (10, 20, 30)).save(buf, format="JPEG")
    mesh = load_mesh(_glb_with_image_view(tmp_path, buf.getvalue(), mime="image/png"))
    doc = pygltflib.GLTF2.load_from_bytes(gltf_bytes(mesh.primitives, source=mesh))
    assert doc.images[0].mimeType == "image/jpeg"


def test_every_json_written_is_valid_json():
    """No json.dump/json.dumps call in the package without allow_nan=False (Python's default
    writes NaN and Infinity, which no JSON reader accepts)."""
    import ast
    from pathlib import Path

    import bumpkit

    loose = []
    for path in Path(bumpkit.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr in ("dump", "dumps") and getattr(node.func.value, "id", None) == "json"):
                nan = [k for k in node.keywords if k.arg == "allow_nan"]
                if not nan or not (isinstance(nan[0].value, ast.Constant) and nan[0].value.value is False):
                    loose.append(f"{path.name}:{node.lineno}")
    assert not loose, loose


def test_json_writer_refuses_or_nulls_non_finite_numbers():
    from bumpkit.errors import InputError
    from bumpkit.io.jsontext import json_bytes

    data = {"ao_distance": float("inf"), "height_range": [0.0, float("nan")], "n": 3}
    with pytest.raises(InputError, match=r"^out/bake.json: ao_distance is inf; JSON has no NaN or Infinity"):
        json_bytes(data, where="out/bake.json")
    with pytest.raises(InputError, match=r"height_range\[1\] is nan"):
        json_bytes({"height_range": [0.0, float("nan")]}, where="r.json")
    assert json.loads(json_bytes(data, where="r.json", nulls=True)) == {
        "ao_distance": None, "height_range": [0.0, None], "n": 3}


def test_batch_report_and_task_key_write_no_infinity(tmp_path):
    from bumpkit.batch.manifest import task_key
    from bumpkit.batch.report import REPORT_FORMAT, write_report
    from bumpkit.errors import InputError

    write_report(tmp_path / "report.json", {"wall_s": float("inf")}, [{"peak_rss_mib": float("nan")}])
    text = (tmp_path / "report.json").read_text()
    assert json.loads(text) == {"format": REPORT_FORMAT, "summary": {"wall_s": None}, "tasks": [{"peak_rss_mib": None}]}
    with pytest.raises(InputError, match="options.size is nan"):
        task_key("normals", {"size": float("nan")}, [])


@pytest.mark.parametrize("flag, value", [("--ao-distance", "1e-300"), ("--ray-front", "1e300"),
                                         ("--ray-back", "1e13"), ("--ray-front", "inf"), ("--ao-distance", "0")])
def test_bake_distances_are_bounded_when_parsed(tmp_path, capsys, flag, value):
    from bumpkit.cli import main

    args = ["bake", str(tmp_path / "low.obj"), "--high", str(tmp_path / "high.obj"), "-o", str(tmp_path / "out"),
            f"{flag}={value}"]
    try:
        rc = main(args)
    except SystemExit as exc:
        rc = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) >= 1 and f"argument {flag}" in err[-1], err
    assert "1e-12" in err[-1] or "positive" in err[-1], err
    assert not (tmp_path / "out").exists()


def test_distance_type_takes_the_documented_range():
    import argparse

    from bumpkit.cli.argtypes import MAX_DISTANCE, MIN_DISTANCE, distance

    assert distance("1e-12") == MIN_DISTANCE and distance("1e12") == MAX_DISTANCE and distance("0.25") == 0.25
    for text in ("9.9e-13", "1.0001e12", "nan", "-1", "x"):
        with pytest.raises(argparse.ArgumentTypeError):
            distance(text)


def _many_placements(tmp_path, k=600):
    """A GLB placing one 2-triangle quad (with UVs and tangents) ``k`` times."""
    from bumpkit.mesh import meshgen
    from bumpkit.mesh.model import Primitive
    from bumpkit.mesh.tangents.primitive import primitive_tangents

    positions, normals, uvs, triangles = meshgen.quad()
    quad, _ = primitive_tangents(Primitive(positions=positions, triangles=triangles, normals=normals, uvs=uvs))
    doc = pygltflib.GLTF2.load_from_bytes(gltf_bytes([quad]))
    doc.nodes = [pygltflib.Node(mesh=0, translation=[float(i), 0.0, 0.0]) for i in range(k)]
    doc.scenes = [pygltflib.Scene(nodes=list(range(k)))]
    path = tmp_path / "many.glb"
    doc.save_binary(str(path))
    Image.fromarray(np.full((16, 16), 128, np.uint8)).save(tmp_path / "h.png")
    return path, int(quad.triangles.shape[0]) * k


def test_instanced_triangles_count_into_a_limit(tmp_path):
    from bumpkit.errors import InputError
    from bumpkit.mesh.scene import DEFAULT_MAX_TRIANGLES, scene_arrays, triangle_limit
    from bumpkit.render.prepare import prepare_file

    path, total = _many_placements(tmp_path)
    mesh = load_mesh(path)
    assert scene_arrays(mesh).triangles.shape[0] == total <= DEFAULT_MAX_TRIANGLES
    with triangle_limit(total):
        prepare_file(mesh)
    with triangle_limit(total - 1):
        for call in (scene_arrays, prepare_file):
            with pytest.raises(InputError, match=rf"places {total} triangles \(600 placements\), more than "
                                                 rf"the limit of {total - 1}"):
                call(mesh)


@pytest.mark.parametrize("command", ["render", "verify"])
def test_render_and_verify_refuse_a_scene_past_max_triangles(tmp_path, capsys, command):
    from bumpkit.cli import main

    path, total = _many_placements(tmp_path)
    args = ([command, str(path), "-o", str(tmp_path / "out.png")] if command == "render"
            else [command, str(path), "--height", str(tmp_path / "h.png"), "--height-range", "0.1",
                  "--texel-size", "0.01", "--normal-map", str(tmp_path / "h.png")])
    assert main(args + ["--max-triangles", str(total - 1)]) == 1
    err = [line for line in capsys.readouterr().err.strip().splitlines() if "error" in line]
    assert len(err) == 1 and f"places {total} triangles" in err[0] and f"use --max-triangles {total}" in err[0], err
    assert not (tmp_path / "out.png").exists()


def test_triangles_piled_in_one_texel_cost_the_texel_not_every_band():
    """200,000 LOW triangles inside one texel, 1024 x 1024 at 64 samples: before, every band of
    16 rows tested every triangle for every sample (64 bands x 64 x 2e5 = 8e8 box tests, about
    7 s per 256 rows here, 35 s in all); binned by band, a band tests its own triangles only.
    Timed between the first and the last progress report (the C bands only, not the Python
    preparation, which is linear in the triangles)."""
    size, reports = 1024, []
    opts = BakeOptions(maps=("normal",), size=size, samples=64, ray_front=0.1, ray_back=0.1, padding=0,
                       tangents="lengyel")
    r = bake_maps(piled_low(200_000, size), plane(), opts,
                  progress=lambda done, total: reports.append((done, time.monotonic())))
    # the calling thread reports at least every TRACE_ROWS rows it sees done (the other thread's
    # rows may arrive in one report), in order, the last one for every row
    done, stamps = [d for d, _ in reports], [t for _, t in reports]
    assert len(done) >= 2 and done == sorted(done) and done[-1] == size
    assert stamps[-1] - stamps[0] < 5.0, reports
    texel = (size - 1 - size // 2, size // 2)  # row 0 at v = 1
    assert np.flatnonzero(r.baked.reshape(-1)).tolist() == [texel[0] * size + texel[1]]
    np.testing.assert_allclose(r.normal[texel], [0, 0, 1], atol=1e-6)
