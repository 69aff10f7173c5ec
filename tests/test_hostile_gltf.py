"""Hostile glTF: out-of-range accessors and views, malformed JSON, broken references.

Each file is the valid document of ``hostile_gltf.base_gltf`` with one field broken
the way a malicious or corrupt asset breaks it. Every one must be refused with one
``bumpkit: error: FILE: problem`` line and exit status 1 (never a crash, exit 70,
bytes from outside the buffer in the output, or an output that the Khronos validator
rejects), and nothing is written.
"""

import json
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.errors import InputError
from bumpkit.io.gltf_checks import MAX_JSON_DEPTH, MAX_ZERO_ELEMENTS
from bumpkit.io.meshio import load_mesh

from gltf_validator import assert_valid, validate_many
from hostile_gltf import LEAK, base_gltf, glb, mutated


def _write(tmp_path, gltf, blob, name="hostile.glb", json_text=None):
    path = tmp_path / name
    path.write_bytes(glb(gltf, blob, json_text=json_text))
    return path


def _refused(tmp_path, capsys, path, match: str, command=("tangents",)):
    """Run ``bumpkit COMMAND path -o out.glb``; assert one error line naming the file and ``match``."""
    out = tmp_path / "out.glb"
    rc = main([*command, str(path), "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"bumpkit: error: {path}"), err
    assert match in lines[0], lines[0]
    assert not out.exists()
    return lines[0]


def test_base_file_is_valid_and_round_trips(tmp_path, capsys):
    """The document every case below breaks is itself accepted, and its output validates."""
    path = _write(tmp_path, *base_gltf(), name="base.glb")
    assert_valid(path)
    out = tmp_path / "out.glb"
    assert main(["tangents", str(path), "-o", str(out)]) == 0, capsys.readouterr().err
    assert_valid(out)
    prim = load_mesh(out).primitives[0]
    np.testing.assert_array_equal(prim.extra["_LEAK"].data, LEAK)
    np.testing.assert_allclose(prim.targets[0]["POSITION"][:, 2], [0, 0, 0.25, 0])


# --------------------------------------------------------------------------- accessors and views

def test_negative_stride_does_not_crash_the_process(tmp_path):
    """byteStride -4000000 used to segfault (exit 139): run it in a child process."""
    gltf, blob = mutated(lambda g: g["bufferViews"][0].update(byteStride=-4000000))
    path = _write(tmp_path, gltf, blob)
    proc = subprocess.run([sys.executable, "-m", "bumpkit", "tangents", str(path), "-o", str(tmp_path / "o.glb")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, (proc.returncode, proc.stderr)
    assert proc.stderr.count("\n") == 1 and "bufferViews[0].byteStride" in proc.stderr, proc.stderr


def test_negative_stride_on_custom_attribute_leaks_nothing(tmp_path, capsys):
    """-64 on the uint8 VEC4 _LEAK attribute used to copy heap bytes before the buffer."""
    gltf, blob = mutated(lambda g: g["bufferViews"][3].update(byteStride=-64))
    _refused(tmp_path, capsys, _write(tmp_path, gltf, blob), "bufferViews[3].byteStride must be")


@pytest.mark.parametrize("where, field, value, match", [
    ("accessors", "byteOffset", -4, "accessors[0].byteOffset must be an integer >= 0 and a multiple of 4 (got -4)"),
    ("accessors", "byteOffset", 4, "accessors[0] reads bytes 4..52 of a 48-byte buffer view"),
    ("accessors", "byteOffset", 2, "multiple of 4"),
    ("accessors", "byteOffset", 1.5, "accessors[0].byteOffset must be an integer"),
    ("accessors", "byteOffset", "0", "accessors[0].byteOffset must be an integer"),
    ("accessors", "count", 5, "accessors[0] reads bytes 0..60 of a 48-byte buffer view"),
    ("accessors", "count", 0, "accessors[0].count must be an integer >= 1"),
    ("accessors", "count", -1, "accessors[0].count must be an integer >= 1"),
    ("accessors", "count", None, "accessors[0].count must be an integer >= 1 (got None)"),
    ("accessors", "count", 2 ** 64, "accessors[0] reads bytes"),
    ("accessors", "componentType", 5124, "accessors[0].componentType is invalid (5124)"),
    ("accessors", "type", "VEC7", "accessors[0].type is invalid"),
    ("bufferViews", "byteOffset", -8, "bufferViews[0].byteOffset must be an integer >= 0"),
    ("bufferViews", "byteLength", None, "bufferViews[0] has no byteLength"),
    ("bufferViews", "byteLength", 0, "bufferViews[0].byteLength must be an integer >= 1"),
    ("bufferViews", "byteLength", 10 ** 9, "bufferViews[0] spans bytes 0..1000000000 of buffers[0]"),
    ("bufferViews", "byteStride", 2, "bufferViews[0].byteStride must be an integer in 4..252"),
    ("bufferViews", "byteStride", 256, "bufferViews[0].byteStride must be an integer in 4..252"),
    ("bufferViews", "byteStride", 6, "bufferViews[0].byteStride must be a multiple of 4"),
    ("bufferViews", "byteStride", 4, "elements are 12 bytes but bufferViews[0].byteStride is 4"),
    ("bufferViews", "buffer", 3, "bufferViews[0].buffer points at buffers[3], which does not exist"),
    ("buffers", "byteLength", None, "buffers[0] has no byteLength"),
    ("buffers", "byteLength", 8, "bufferViews[0] spans bytes 0..48 of buffers[0], which has 8"),
])
def test_out_of_bounds_accessor_or_view_is_refused(tmp_path, capsys, where, field, value, match):
    def change(g):
        obj = g[where][0]
        if value is None:
            obj.pop(field, None)
        else:
            obj[field] = value
    _refused(tmp_path, capsys, _write(tmp_path, *mutated(change)), match)


@pytest.mark.parametrize("field, value, match", [
    ("count", 5, "sparse.count must be an integer in 1..4"),
    ("count", 0, "sparse.count must be an integer in 1..4"),
    ("indices.componentType", 9999, "sparse.indices.componentType must be one of 5121, 5123, 5125"),
    ("indices.componentType", 5126, "sparse.indices.componentType must be one of"),
    ("indices.bufferView", 99, "sparse.indices.bufferView points at buffer view 99"),
    ("indices.byteOffset", 4, "sparse.indices reads bytes 4..5 of a 1-byte buffer view"),
    ("indices.byteOffset", -1, "sparse.indices.byteOffset must be an integer >= 0"),
    ("values.bufferView", -1, "sparse.values.bufferView points at buffer view -1"),
    ("values.byteOffset", 4, "sparse.values reads bytes 4..16 of a 12-byte buffer view"),
])
def test_out_of_bounds_sparse_accessor_is_refused(tmp_path, capsys, field, value, match):
    def change(g):
        sparse = g["accessors"][5]["sparse"]
        if "." in field:
            part, key = field.split(".")
            sparse[part][key] = value
        else:
            sparse[field] = value
    _refused(tmp_path, capsys, _write(tmp_path, *mutated(change)), f"accessors[5].{match}")


def test_sparse_index_out_of_range_is_refused(tmp_path, capsys):
    gltf, blob = base_gltf()
    view = gltf["bufferViews"][5]
    blob = bytearray(blob)
    blob[view["byteOffset"]] = 200  # element 200 of a 4-element accessor
    _refused(tmp_path, capsys, _write(tmp_path, gltf, bytes(blob)), "sparse accessor 5 has indices out of range")


def test_zero_accessor_with_huge_count_is_refused_before_allocating(tmp_path):
    """count 2e8 without a bufferView in a GLB of a few hundred bytes used to allocate 7-9 GB."""
    gltf = {"asset": {"version": "2.0"},
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}}]}],
            "accessors": [{"componentType": 5126, "count": 200_000_000, "type": "VEC3"}] * 2}
    path = _write(tmp_path, gltf, None)
    assert path.stat().st_size < 1000
    tracemalloc.start()
    try:
        with pytest.raises(InputError, match=f"more than the {MAX_ZERO_ELEMENTS} zero elements"):
            load_mesh(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20 * 2 ** 20, peak


def test_attribute_count_must_match_position(tmp_path, capsys):
    """A zero accessor as NORMAL may not be larger than POSITION (checked before reading it)."""
    def change(g):
        g["accessors"][1] = {"componentType": 5126, "count": 1000, "type": "VEC3"}
    _refused(tmp_path, capsys, _write(tmp_path, *mutated(change)),
             "attributes.NORMAL has 1000 elements but POSITION has 4")


# --------------------------------------------------------------------------- JSON and references

def test_json_nested_2000_deep(tmp_path, capsys):
    gltf, blob = base_gltf()
    text = json.dumps(gltf)[:-1] + ', "extras": ' + "[" * 2000 + "]" * 2000 + "}"
    path = _write(tmp_path, None, blob, json_text=text.encode())
    _refused(tmp_path, capsys, path, f"nested more than {MAX_JSON_DEPTH} levels deep")


def test_json_nested_just_over_the_limit(tmp_path, capsys):
    gltf, blob = base_gltf()
    gltf["extras"] = {"a": json.loads("[" * MAX_JSON_DEPTH + "]" * MAX_JSON_DEPTH)}
    _refused(tmp_path, capsys, _write(tmp_path, gltf, blob), "nested more than")


@pytest.mark.parametrize("literal", ["Infinity", "-Infinity", "NaN", "1e400"])
def test_non_finite_json_numbers(tmp_path, capsys, literal):
    gltf, blob = base_gltf()
    text = json.dumps(gltf).replace('"count": 4', f'"count": {literal}', 1)
    _refused(tmp_path, capsys, _write(tmp_path, None, blob, json_text=text.encode()), "not valid glTF JSON")


def test_null_count(tmp_path, capsys):
    gltf, blob = base_gltf()
    text = json.dumps(gltf).replace('"count": 4', '"count": null', 1)
    _refused(tmp_path, capsys, _write(tmp_path, None, blob, json_text=text.encode()),
             "accessors[0].count must be an integer >= 1 (got None)")


@pytest.mark.parametrize("asset", ['"2.0"', "null", "[]", '{"version": 2}'])
def test_asset_not_an_object(tmp_path, capsys, asset):
    gltf, blob = base_gltf()
    text = json.dumps(gltf).replace('"asset": {"version": "2.0", "generator": "bumpkit tests"}', f'"asset": {asset}')
    _refused(tmp_path, capsys, _write(tmp_path, None, blob, json_text=text.encode()), "asset")


@pytest.mark.parametrize("path, value, match", [
    (("meshes", 0, "primitives", 0, "indices"), "0", "primitives[0].indices must be an integer index"),
    (("meshes", 0, "primitives", 0, "indices"), 1.5, "primitives[0].indices must be an integer index"),
    (("meshes", 0, "primitives", 0, "indices"), True, "primitives[0].indices must be an integer index"),
    (("meshes", 0, "primitives", 0, "indices"), -1, "points at accessors[-1], which does not exist"),
    (("meshes", 0, "primitives", 0, "indices"), 0, "primitives[0].indices must be a SCALAR accessor"),
    (("meshes", 0, "primitives", 0, "material"), -1, "points at materials[-1], which does not exist"),
    (("meshes", 0, "primitives", 0, "material"), 99, "points at materials[99], which does not exist"),
    (("meshes", 0, "primitives", 0, "attributes", "POSITION"), 99, "points at accessors[99]"),
    (("meshes", 0, "primitives", 0, "attributes", "NORMAL"), 2, "attributes.NORMAL must be a VEC3 accessor"),
    (("meshes", 0, "primitives", 0, "targets", 0, "POSITION"), 2, "targets[0].POSITION must be a VEC3 accessor"),
    (("meshes", 0, "primitives", 0, "mode"), 9, "primitives[0].mode must be an integer in 0..6"),
    (("meshes", 0, "primitives"), [], "meshes[0].primitives must be a non-empty array"),
    (("scene",), 7, "scene points at scenes[7], which does not exist"),
    (("scenes", 0, "nodes", 0), 5, "scenes[0].nodes[0] points at nodes[5]"),
    (("nodes", 0, "mesh"), 3, "nodes[0].mesh points at meshes[3]"),
    (("nodes", 0, "children"), [-1], "nodes[0].children[0] points at nodes[-1]"),
    (("nodes", 0, "matrix"), [1, 0], "nodes[0].matrix must be an array of 16 numbers"),
    (("nodes", 1, "children"), [1], "nodes[1] is its own ancestor"),
    (("nodes", 0, "children"), [1, 1], "nodes[0].children[1] is node 1, already a child of nodes[0]"),
    (("animations", 0, "samplers", 0, "input"), 40, "animations[0].samplers[0].input points at accessors[40]"),
    (("animations", 0, "samplers", 0, "output"), "7", "animations[0].samplers[0].output must be an integer"),
    (("animations", 0, "channels", 0, "sampler"), 1, "animations[0].channels[0].sampler must be an integer in 0..0"),
    (("animations", 0, "channels", 0, "target", "node"), 9, "channels[0].target.node points at nodes[9]"),
    (("accessors", 6, "bufferView"), 99, "accessors[6].bufferView points at bufferViews[99]"),  # animation input
    (("accessors", 8, "bufferView"), 99, "accessors[8].bufferView points at bufferViews[99]"),  # skin matrices
    (("skins", 0, "joints", 0), 9, "skins[0].joints[0] points at nodes[9]"),
    (("skins", 0, "inverseBindMatrices"), 12, "skins[0].inverseBindMatrices points at accessors[12]"),
    (("images", 0, "bufferView"), 99, "images[0].bufferView points at bufferViews[99]"),
    (("textures", 0, "source"), 1, "textures[0].source points at images[1]"),
    (("materials", 0, "pbrMetallicRoughness", "baseColorTexture", "index"), 4,
     "baseColorTexture.index points at textures[4]"),
    (("materials", 0, "pbrMetallicRoughness", "baseColorFactor"), [1, 1, 1], "must be an array of 4 numbers"),
    (("materials", 0, "extensions"), {"KHR_materials_clearcoat": {"clearcoatTexture": {"index": 3}}},
     "materials[0].extensions.KHR_materials_clearcoat.clearcoatTexture.index points at textures[3]"),
    (("textures", 0, "extensions"), {"EXT_texture_webp": {"source": 2}},
     "textures[0].extensions.EXT_texture_webp.source points at images[2]"),
    (("meshes", 0, "primitives", 0, "extensions"), {"KHR_materials_variants": {"mappings": [{"material": 5,
                                                                                              "variants": [0]}]}},
     "KHR_materials_variants.mappings[0].material points at materials[5]"),
    (("materials", 0, "alphaMode"), "GLASS", "materials[0].alphaMode must be a string"),
    (("extensionsUsed",), "KHR_materials_unlit", "extensionsUsed must be an array of strings"),
    (("accessors",), {"0": {}}, "accessors must be an array of objects"),
])
def test_bad_reference_or_value_is_refused(tmp_path, capsys, path, value, match):
    def change(g):
        obj = g
        for key in path[:-1]:
            obj = obj[key]
        obj[path[-1]] = value
    _refused(tmp_path, capsys, _write(tmp_path, *mutated(change)), match)


@pytest.mark.parametrize("command", [("unwrap",), ("render",), ("verify", "--height", "H"),
                                     ("bake", "--pattern", "bands")])
def test_every_command_that_reads_gltf_refuses(tmp_path, capsys, command, fixtures_dir):
    gltf, blob = mutated(lambda g: g["bufferViews"][0].update(byteStride=-64))
    path = _write(tmp_path, gltf, blob)
    height = fixtures_dir / "textures" / "SheetMetal002" / "SheetMetal002_1K-PNG_Displacement.png"
    command = tuple(str(height) if c == "H" else c for c in command)
    out = tmp_path / ("out.glb" if command[0] == "unwrap" else "out.png" if command[0] != "verify" else "rep")
    args = [command[0], str(path), *command[1:], "-o", str(out)]
    rc = main(args)
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if "error" in line or "Traceback" in line]
    # (verify may print a progress line before it reads the mesh)
    assert rc == 1 and len(errors) == 1 and f"{path}: bufferViews[0].byteStride" in errors[0], err
    assert not out.exists()  # no output at all, not even verify's report directory


# --------------------------------------------------------------------------- fuzz

FUZZ_SEED, FUZZ_CASES = 20261216, 300


def _validate_skipping_crashes(paths):
    """Validator reports, None for a file the validator itself crashes on (some corrupt
    embedded PNGs make it throw 'Future already completed')."""
    try:
        return validate_many(paths)
    except RuntimeError:
        if len(paths) == 1:
            return [None]
        half = len(paths) // 2
        return _validate_skipping_crashes(paths[:half]) + _validate_skipping_crashes(paths[half:])


@pytest.mark.slow
def test_fuzz_the_reader_and_writer(tmp_path):
    """Mutated GLBs (fixed seed): every case is a result or an InputError, never another
    exception, a crash or a hang; each accepted input the validator finds valid gives an
    output it finds valid too."""
    keep = tmp_path / "kept"
    script = Path(__file__).with_name("fuzz_gltf.py")
    proc = subprocess.run([sys.executable, str(script), "--seed", str(FUZZ_SEED), "--cases", str(FUZZ_CASES),
                           "--keep", str(keep)], capture_output=True, text=True, timeout=300)
    last = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    assert proc.returncode in (0, 1), f"fuzz process died ({proc.returncode}) after {last}: {proc.stderr[-2000:]}"
    summary = json.loads(last)
    assert summary["failures"] == [], summary["failures"]
    assert summary["accepted"] > 30 and summary["refused"] > 100, summary  # the mutations reach both outcomes
    outputs = sorted(keep.glob("accepted_*.glb"))
    inputs = [p.with_name(p.name.replace("accepted_", "input_")) for p in outputs]
    reports = _validate_skipping_crashes(inputs)
    valid = [out for out, report in zip(outputs, reports) if report is not None and report["numErrors"] == 0]
    assert len(valid) > 10
    for report in validate_many(valid):
        assert report["numErrors"] == 0, [(m["code"], m["pointer"]) for m in report["messages"] if m["severity"] == 0]


def test_a_gltf_file_over_the_size_limit_is_refused_before_it_is_read(tmp_path, monkeypatch):
    from bumpkit.io import gltf_read
    from bumpkit.io.meshio import load_mesh

    path = tmp_path / "big.gltf"
    path.write_bytes(b'{"asset": {"version": "2.0"}}' + b" " * 4096)
    monkeypatch.setattr(gltf_read, "MAX_RESOURCE_BYTES", 1024)
    with pytest.raises(InputError, match=r"big.gltf: 4125 bytes, over the 0 MiB limit"):
        load_mesh(path)


class _CountingList(list):
    """A JSON array that counts how often it is walked whole."""

    walks = 0

    def __iter__(self):
        type(self).walks += 1
        return super().__iter__()


def test_the_structure_check_walks_each_array_once_not_once_per_index():
    # 20,000 nodes in a chain, each naming the next as its child: before, every child index
    # re-checked the whole nodes array (20,000 walks of 20,000 objects: 29 s to refuse)
    from bumpkit.io.gltf_checks import check_document

    gltf, _ = base_gltf()
    n = 20000
    nodes = _CountingList({"children": [i + 1]} for i in range(n - 1))
    nodes.append({"children": [n]})  # the last one points past the end
    _CountingList.walks = 0
    gltf["nodes"] = nodes
    gltf["scenes"] = [{"nodes": [0]}]
    with pytest.raises(InputError, match=rf"nodes\[{n - 1}\]\.children\[0\] points at nodes\[{n}\], which does "
                                         rf"not exist \({n} in the file\)"):
        check_document(gltf, "chain.gltf")
    assert _CountingList.walks <= 3, _CountingList.walks
