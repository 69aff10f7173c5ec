"""bumpkit.pack.geometry: quantised and meshopt-compressed geometry, read back by bumpkit.

Properties checked on real fixtures: decoded positions within half a quantisation step of the
float input (world space, through the dequantising node transforms), decoded tangents within
MikkTSpace tolerance of the float input's, the Khronos validator's verdict (0 errors, 0 warnings,
and exactly which infos remain), and glTF-Transform reading the output.
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from bumpkit.cli import main
from bumpkit.io.gltf_read import read_gltf
from bumpkit.io.gltf_write import _build, _glb_parts
from bumpkit.io.meshio import load_mesh
from bumpkit.mesh.scene import scene_arrays
from bumpkit.mesh.tangents.primitive import primitive_tangents
from bumpkit.pack.geometry import pack_geometry
from bumpkit.pack.options import PackOptions

from gltf_validator import codes, validate
from hostile_gltf import glb


def _packed(source, prims, tmp_path, **options):
    doc, packer = _build(prims, source=source)
    doc, packer, lines, figures = pack_geometry(doc, packer, PackOptions(**options))
    out = tmp_path / f"packed_{options.get('geometry', 'meshopt')}.glb"
    out.write_bytes(b"".join(_glb_parts(doc, packer)))
    return out, lines, figures


@pytest.fixture(scope="module")
def spot(fixtures_dir):
    mesh = load_mesh(fixtures_dir / "meshes" / "spot_triangulated.obj")
    return [primitive_tangents(p)[0] for p in mesh.primitives]


def _angle_deg(a, b):
    cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


@pytest.mark.parametrize("geometry", ["quantize", "meshopt"])
def test_spot_round_trip_within_quantisation(spot, tmp_path, geometry):
    out, lines, figures = _packed(None, spot, tmp_path, geometry=geometry)
    src = scene_arrays(spot)
    got = scene_arrays(read_gltf(out))
    extent = float((src.positions.max(0) - src.positions.min(0)).max())
    step = extent / (2 ** 14 - 1)
    # each decoded vertex is an input vertex moved by at most half a step per axis: matched on
    # position and UV, the triangles are the input's (up to the corner rotation the codec may apply)
    # (vertices split by MikkTSpace share position and UV: their normal and tangent tell them apart)
    def key(s):
        return np.concatenate([s.positions, s.uvs, 0.01 * s.normals, 0.01 * s.tangents], axis=1)

    _, match = cKDTree(key(src)).query(key(got))
    assert np.abs(got.positions - src.positions[match]).max() <= 0.5 * step * 1.001
    assert np.abs(got.uvs - src.uvs[match]).max() <= 0.5 / 4095 * 1.001
    canon = {tuple(np.roll(t, -int(np.argmin(t)))) for t in match[got.triangles]}
    assert canon == {tuple(np.roll(t, -int(np.argmin(t)))) for t in src.triangles}
    angles = _angle_deg(got.tangents[:, :3], src.tangents[match, :3])
    assert angles.mean() <= 0.5 and angles.max() <= 2.0, (angles.mean(), angles.max())
    assert (got.tangents[:, 3] == src.tangents[match, 3]).all()
    assert figures["geometry_bytes_out"] < figures["geometry_bytes_in"] / (3 if geometry == "meshopt" else 1.5)
    report = validate(out)
    assert report["numErrors"] == 0 and report["numWarnings"] == 0, report["messages"][:5]
    expected = {"UNUSED_MESH_TANGENT", "UNUSED_OBJECT"}  # no normal texture on this material-less mesh
    if geometry == "meshopt":  # the validator does not know the extension: it cannot see buffer 0 is used
        expected.add("UNSUPPORTED_EXTENSION")
    assert codes(report) == expected


# --------------------------------------------------------------------------- fixtures with materials and nodes

def _meshopt_views(doc):
    return [v for v in doc["bufferViews"] if "EXT_meshopt_compression" in (v.get("extensions") or {})]


@pytest.mark.parametrize("name", ["NormalTangentMirrorTest.glb", "spot_placed.glb"])
def test_gltf_fixtures_round_trip_and_second_opinions(fixtures_dir, tmp_path, name):
    """Quantised + meshopt output of the glTF fixtures: world positions within half a step, the
    validator's verdict (the infos that remain are listed), and glTF-Transform (another meshopt
    decoder) reads and rewrites it."""
    from conftest import NODE_TOOLS

    source = read_gltf(fixtures_dir / "gltf" / name)
    out, lines, figures = _packed(source, source.primitives, tmp_path, geometry="meshopt")
    doc = _json(out)
    assert {"EXT_meshopt_compression", "KHR_mesh_quantization"} <= set(doc["extensionsRequired"])
    views = _meshopt_views(doc)
    assert {v["extensions"]["EXT_meshopt_compression"]["mode"] for v in views} == {"ATTRIBUTES", "TRIANGLES"}
    assert {v["extensions"]["EXT_meshopt_compression"].get("filter") for v in views} >= {"OCTAHEDRAL"}
    assert all(v["byteStride"] % 4 == 0 for v in views if v.get("target") == 34962)
    src, got = scene_arrays(source), scene_arrays(read_gltf(out))
    extent = float((src.positions.max(0) - src.positions.min(0)).max())
    _, match = cKDTree(np.concatenate([src.positions, src.uvs, 0.01 * src.normals], 1)).query(
        np.concatenate([got.positions, got.uvs, 0.01 * got.normals], 1))
    # the step of the mesh's own box (before its node's scale), so at most the world box's step
    assert np.abs(got.positions - src.positions[match]).max() <= 0.5 * extent / (2 ** 14 - 1) * 1.01
    if src.tangents is not None:  # spot_placed has none
        angles = _angle_deg(got.tangents[:, :3], src.tangents[match, :3])
        assert angles.mean() <= 0.5 and angles.max() <= 2.0, (angles.mean(), angles.max())
    report = validate(out)
    assert report["numErrors"] == 0 and report["numWarnings"] == 0, report["messages"][:5]
    remaining = {"UNSUPPORTED_EXTENSION"}  # the validator cannot check EXT_meshopt_compression
    if name == "spot_placed.glb":
        # already in the input: its UVs feed no texture, its sampler no texture; and with no image
        # in buffer 0 only the extension points at it, which the validator does not read
        remaining |= {"UNUSED_OBJECT"}
    assert codes(report) == remaining, report["messages"]
    tool = NODE_TOOLS / "node_modules" / ".bin" / "gltf-transform"
    for argv in (["inspect", str(out)], ["copy", str(out), str(tmp_path / "copy.glb")]):
        proc = subprocess.run([str(tool), *argv], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0 and "error" not in proc.stderr.lower(), proc.stderr[-500:]
    copied = scene_arrays(read_gltf(tmp_path / "copy.glb"))
    assert len(copied.triangles) == len(src.triangles)
    assert np.abs(np.sort(copied.positions, 0) - np.sort(got.positions, 0)).max() <= 1e-5 * extent


def _json(path) -> dict:
    data = path.read_bytes()
    (length,) = struct.unpack_from("<I", data, 12)
    return json.loads(data[20:20 + length])


def test_verify_tangents_and_render_read_the_packed_file(fixtures_dir, tmp_path, capsys):
    """``bumpkit verify`` passes the packed NormalTangentMirrorTest as it passes the float one;
    ``tangents`` and ``render`` run on it."""
    source = read_gltf(fixtures_dir / "gltf" / "NormalTangentMirrorTest.glb")
    out, _, _ = _packed(source, source.primitives, tmp_path, geometry="meshopt")
    verdicts = []
    for src in (fixtures_dir / "gltf" / "NormalTangentMirrorTest.glb", out):
        report = tmp_path / f"report_{src.stem}"
        assert main(["verify", str(src), "--views", "2", "--size", "128", "-o", str(report)]) == 0
        verdicts.append(json.loads((report / "report.json").read_text()))
    assert [v["passed"] for v in verdicts] == [True, True]
    assert abs(verdicts[1]["overall"]["mean_deg"] - verdicts[0]["overall"]["mean_deg"]) < 0.2
    assert main(["tangents", str(out), "-o", str(tmp_path / "t.glb")]) == 0
    assert main(["render", str(out), "-o", str(tmp_path / "r.png"), "--size", "64"]) == 0
    capsys.readouterr()


# --------------------------------------------------------------------------- bad input

def _packed_parts(spot, tmp_path):
    out, _, _ = _packed(None, spot, tmp_path, geometry="meshopt")
    data = out.read_bytes()
    (length,) = struct.unpack_from("<I", data, 12)
    doc = json.loads(data[20:20 + length])
    (blen,) = struct.unpack_from("<I", data, 20 + length)
    return doc, data[28 + length:28 + length + blen]


def _refused(spot, tmp_path, capsys, change, match):
    doc, blob = _packed_parts(spot, tmp_path)
    blob = change(doc, bytearray(blob)) or blob
    path = tmp_path / "bad.glb"
    path.write_bytes(glb(doc, bytes(blob)))
    assert main(["tangents", str(path), "-o", str(tmp_path / "o.glb")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err and match in err, err
    assert not (tmp_path / "o.glb").exists()


def _ext(doc, mode="ATTRIBUTES"):
    return next(v["extensions"]["EXT_meshopt_compression"] for v in _meshopt_views(doc)
                if v["extensions"]["EXT_meshopt_compression"]["mode"] == mode)


def _corrupt_stream(doc, blob):
    e = _ext(doc, "TRIANGLES")
    e["byteLength"] = 8  # the stream cut short: the decoder runs out of bytes


def _past_the_buffer(doc, blob):
    _ext(doc)["byteOffset"] = len(blob) - 4


def _count_mismatch(doc, blob):
    _ext(doc)["count"] += 1


def _huge_fallback(doc, blob):
    doc["buffers"][1]["byteLength"] = 1 << 40


def _triangles_not_threes(doc, blob):
    _ext(doc, "TRIANGLES")["count"] -= 1


def _unknown_required(doc, blob):
    doc["extensionsUsed"] += ["EXT_future_geometry", "KHR_draco_mesh_compression_x"]
    doc["extensionsRequired"] += ["EXT_future_geometry", "KHR_draco_mesh_compression_x"]


def _draco(doc, blob):
    doc["extensionsUsed"] += ["KHR_draco_mesh_compression"]


@pytest.mark.parametrize("change, match", [
    (_corrupt_stream, "corrupt meshopt stream"),
    (_past_the_buffer, "byteLength must be an integer"),
    (_count_mismatch, "but the view is"),
    (_huge_fallback, "meshopt fallback buffers declare"),
    (_triangles_not_threes, "TRIANGLES need a multiple of 3"),
    (_unknown_required, "does not read: EXT_future_geometry, KHR_draco_mesh_compression_x"),
    (_draco, "KHR_draco_mesh_compression compressed geometry is not supported"),
])
def test_bad_packed_input_is_one_line(spot, tmp_path, capsys, change, match):
    _refused(spot, tmp_path, capsys, change, match)


def test_fuzz_the_meshopt_decoder(tmp_path):
    """Mutated meshopt-packed GLBs: each a result or an InputError, never a crash or a hang."""
    script = Path(__file__).with_name("fuzz_gltf.py")
    proc = subprocess.run([sys.executable, str(script), "--base", "meshopt", "--seed", "7", "--cases", "150"],
                          capture_output=True, text=True, timeout=300)
    last = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    assert proc.returncode in (0, 1), f"fuzz process died ({proc.returncode}) after {last}: {proc.stderr[-2000:]}"
    summary = json.loads(last)
    assert summary["failures"] == [], summary["failures"]
    assert summary["accepted"] > 10 and summary["refused"] > 50, summary
