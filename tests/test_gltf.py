"""glTF writing and reading: round trips, the Khronos validator's verdict, bad files."""

import json
import struct

import numpy as np
import pytest
import trimesh

from bumpkit.mesh import meshgen
from bumpkit.errors import InputError, OutputError
from bumpkit.io.gltf_write import build_document, gltf_bytes, write_glb
from bumpkit.mesh.model import ExtraAttribute, Primitive
from bumpkit.io.meshio import load_mesh

from gltf_validator import assert_valid, codes


def _frame_prim(nx=6, ny=5):
    p, n, uv, t = meshgen.height_field(nx, ny, mirrored_uv=True)
    rng = np.random.default_rng(0)
    tangent = np.zeros((len(p), 4), np.float32)
    # any unit vector perpendicular to the normal, w = +-1
    a = np.cross(n, [0.3, 0.5, 0.8])
    tangent[:, :3] = a / np.linalg.norm(a, axis=1, keepdims=True)
    tangent[:, 3] = np.where(rng.random(len(p)) < 0.5, -1.0, 1.0)
    colors = rng.random((len(p), 4)).astype(np.float32)
    return Primitive(positions=p, triangles=t, normals=n, uvs=uv, uvs1=uv[:, ::-1].copy(),
                     colors=colors, tangents=tangent, name="field",
                     extra={"_TEMPERATURE": ExtraAttribute(rng.random((len(p), 1)).astype(np.float32),
                                                           "SCALAR")},
                     targets=[{"POSITION": rng.normal(size=(len(p), 3)).astype(np.float32) * 0.01}])


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_round_trip_keeps_every_attribute(tmp_path, suffix):
    prim = _frame_prim()
    out = write_glb(tmp_path / f"rt{suffix}", [prim])
    assert_valid(out)
    (back,) = load_mesh(out).primitives
    np.testing.assert_array_equal(back.positions, prim.positions)
    np.testing.assert_array_equal(back.triangles, prim.triangles)
    np.testing.assert_allclose(back.normals, prim.normals, atol=1e-7)
    np.testing.assert_array_equal(back.tangents, prim.tangents)
    np.testing.assert_array_equal(back.colors, prim.colors)
    # v is flipped to glTF's v-down on write and back on read (1 - (1 - v) rounds)
    np.testing.assert_allclose(back.uvs, prim.uvs, atol=6e-8)
    np.testing.assert_allclose(back.uvs1, prim.uvs1, atol=6e-8)
    np.testing.assert_array_equal(back.extra["_TEMPERATURE"].data, prim.extra["_TEMPERATURE"].data)
    np.testing.assert_array_equal(back.targets[0]["POSITION"], prim.targets[0]["POSITION"])


def test_uv_convention_matches_trimesh(tmp_path, fixtures_dir):
    # trimesh's glTF loader also flips v to the bottom-left origin: an independent check
    path = fixtures_dir / "gltf" / "NormalTangentMirrorTest.glb"
    (ours,) = load_mesh(path).primitives
    scene = trimesh.load(path, process=False)
    (theirs,) = scene.geometry.values()
    np.testing.assert_allclose(ours.uvs, theirs.visual.uv, atol=1e-7)
    np.testing.assert_allclose(ours.positions, theirs.vertices, atol=0)


def test_accessors_are_well_formed():
    prim = _frame_prim()
    doc, blob = build_document([prim])
    p = doc.meshes[0].primitives[0]
    pos = doc.accessors[p.attributes.POSITION]
    assert pos.min == prim.positions.min(axis=0).tolist() and pos.max == prim.positions.max(axis=0).tolist()
    tan = doc.accessors[p.attributes.TANGENT]
    assert (tan.type, tan.componentType) == ("VEC4", 5126)
    for view in doc.bufferViews:
        assert view.byteOffset % 4 == 0
    assert doc.bufferViews[doc.accessors[p.indices].bufferView].target == 34963


@pytest.mark.parametrize("nx,component", [(10, 5121), (100, 5123), (300, 5125)])
def test_smallest_index_type(tmp_path, nx, component):
    p, n, uv, t = meshgen.height_field(nx, nx)
    prim = Primitive(positions=p, triangles=t, normals=n, uvs=uv)
    doc, _ = build_document([prim])
    assert doc.accessors[doc.meshes[0].primitives[0].indices].componentType == component
    out = write_glb(tmp_path / "i.glb", [prim])
    report = assert_valid(out)[0]
    np.testing.assert_array_equal(load_mesh(out).primitives[0].triangles, t)
    assert "ACCESSOR_INDEX_PRIMITIVE_RESTART" not in codes(report)


def test_rewriting_a_glb_preserves_materials_and_textures(tmp_path, fixtures_dir):
    src = fixtures_dir / "gltf" / "NormalTangentMirrorTest.glb"
    mesh = load_mesh(src)
    out = write_glb(tmp_path / "mirror.glb", mesh.primitives, source=mesh)
    assert_valid(out)
    back = load_mesh(out)
    a, b = mesh.document, back.document
    for name in ("materials", "textures", "samplers", "nodes", "scenes"):
        assert [x.to_dict() for x in getattr(a, name)] == [x.to_dict() for x in getattr(b, name)], name
    for ia, ib in zip(a.images, b.images):
        va, vb = a.bufferViews[ia.bufferView], b.bufferViews[ib.bufferView]
        ba = mesh.buffers[va.buffer][va.byteOffset or 0:(va.byteOffset or 0) + va.byteLength]
        bb = back.buffers[vb.buffer][vb.byteOffset or 0:(vb.byteOffset or 0) + vb.byteLength]
        assert ba == bb and ia.mimeType == ib.mimeType
    for pa, pb in zip(mesh.primitives, back.primitives):
        for field in ("positions", "normals", "tangents", "triangles"):
            np.testing.assert_array_equal(getattr(pa, field), getattr(pb, field))
        np.testing.assert_allclose(pa.uvs, pb.uvs, atol=6e-8)
    # the replaced vertex data is not kept twice
    assert out.stat().st_size <= src.stat().st_size + 1024


def test_normal_map_is_embedded_as_linear_normal_texture(tmp_path, fixtures_dir):
    nm = fixtures_dir / "textures" / "SheetMetal002" / "SheetMetal002_1K-PNG_NormalGL.png"
    prim = _frame_prim()
    out = write_glb(tmp_path / "nm.glb", [prim], normal_map=nm)
    report = assert_valid(out)[0]
    assert "UNUSED_MESH_TANGENT" not in codes(report)
    back = load_mesh(out)
    doc = back.document
    mat = doc.materials[back.primitives[0].material]
    image = doc.images[doc.textures[mat.normalTexture.index].source]
    view = doc.bufferViews[image.bufferView]
    data = back.buffers[0][view.byteOffset:view.byteOffset + view.byteLength]
    assert image.mimeType == "image/png" and data.startswith(b"\x89PNG")
    assert b"sRGB" not in data[:200] and b"iCCP" not in data[:200]


def test_normal_map_without_tangents_is_refused(tmp_path, fixtures_dir):
    nm = fixtures_dir / "textures" / "SheetMetal002" / "SheetMetal002_1K-PNG_NormalGL.png"
    prim = _frame_prim()
    prim.tangents = None
    with pytest.raises(InputError, match="needs tangents"):
        write_glb(tmp_path / "nm.glb", [prim], normal_map=nm)
    assert not (tmp_path / "nm.glb").exists()


def test_tangents_without_normal_map_is_only_an_info(tmp_path):
    report = assert_valid(write_glb(tmp_path / "t.glb", [_frame_prim()]))[0]
    assert "UNUSED_MESH_TANGENT" in codes(report)


def test_several_primitives(tmp_path):
    a = _frame_prim(4, 3)
    p, n, uv, t = meshgen.uv_sphere(8, 16)
    b = Primitive(positions=p, triangles=t, normals=n, uvs=uv, name="sphere")
    out = write_glb(tmp_path / "two.glb", [a, b])
    assert_valid(out)
    back = load_mesh(out).primitives
    assert [x.name for x in back] == ["field", "sphere"]
    np.testing.assert_array_equal(back[1].positions, p)


def test_write_refuses_bad_arrays_and_existing_output(tmp_path):
    good = _frame_prim(4, 3)
    bad_nan = Primitive(**{**good.__dict__, "positions": good.positions.copy()})
    bad_nan.positions[0, 0] = np.nan
    bad_index = Primitive(**{**good.__dict__, "triangles": good.triangles + 100})
    bad_normal = Primitive(**{**good.__dict__, "normals": np.zeros_like(good.normals)})
    for prim, message in ((bad_nan, "NaN"), (bad_index, "out of range"), (bad_normal, "zero-length")):
        with pytest.raises(InputError, match=message):
            write_glb(tmp_path / "bad.glb", [prim])
        assert not (tmp_path / "bad.glb").exists()
    out = write_glb(tmp_path / "x.glb", [good])
    assert_valid(out)
    before = out.read_bytes()
    with pytest.raises(OutputError, match="exists"):
        write_glb(out, [_frame_prim(4, 4)])
    assert out.read_bytes() == before
    mesh = load_mesh(out)
    with pytest.raises(OutputError, match="input"):
        write_glb(out, mesh.primitives, source=mesh, force=True)


# ----------------------------------------------------------------- bad glTF input

def _glb(doc: dict, blob: bytes) -> bytes:
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    blob += b"\0" * (-len(blob) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text + struct.pack("<II", len(blob), 0x004E4942) + blob
    return b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body


def _triangle_doc(indices=(0, 1, 2), mode=4, positions=None):
    pos = np.array(positions if positions is not None else [[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    idx = np.array(indices, np.uint16).tobytes()
    idx += b"\0" * (-len(idx) % 4)
    blob = pos.tobytes() + idx
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(blob)}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": pos.nbytes},
                        {"buffer": 0, "byteOffset": pos.nbytes, "byteLength": 2 * len(indices)}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": len(pos), "type": "VEC3"},
                      {"bufferView": 1, "componentType": 5123, "count": len(indices), "type": "SCALAR"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": mode}]}],
    }
    return doc, blob


def test_triangle_strips_and_fans_are_read(tmp_path):
    quad = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    for mode, idx, expected in ((5, (0, 1, 2, 3), [[0, 1, 2], [2, 1, 3]]),
                                (6, (0, 1, 3, 2), [[0, 1, 3], [0, 3, 2]])):
        doc, blob = _triangle_doc(idx, mode, quad)
        path = tmp_path / f"m{mode}.glb"
        path.write_bytes(_glb(doc, blob))
        np.testing.assert_array_equal(load_mesh(path).primitives[0].triangles, expected)


def _bad_files():
    doc, blob = _triangle_doc()
    good = _glb(doc, blob)
    out = {
        "truncated": (good[: len(good) // 2], "truncated"),
        "bad_magic": (b"glTX" + good[4:], "not a GLB"),
        "garbage_json": (b"{not json", "not valid glTF JSON"),
    }
    d, b = _triangle_doc(indices=(0, 1, 5))
    out["out_of_range"] = (_glb(d, b), "out of range")
    d, b = _triangle_doc(positions=[[0, 0, np.nan], [1, 0, 0], [0, 1, 0]])
    out["nan"] = (_glb(d, b), "NaN or Inf positions")
    d, b = _triangle_doc(mode=0)
    out["points"] = (_glb(d, b), "point cloud")
    d, b = _triangle_doc()
    d["extensionsUsed"] = d["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    out["draco"] = (_glb(d, b), "not supported")
    d, b = _triangle_doc()
    d["buffers"][0]["uri"] = "missing.bin"
    out["missing_buffer"] = (json.dumps(d).encode(), "buffers[0].uri")
    d, b = _triangle_doc()
    d["meshes"] = []
    out["empty"] = (_glb(d, b), "empty glTF")
    return out


@pytest.mark.parametrize("case", sorted(_bad_files()))
def test_bad_gltf_is_one_clear_error(tmp_path, case):
    data, message = _bad_files()[case]
    suffix = ".gltf" if case in ("garbage_json", "missing_buffer") else ".glb"
    path = tmp_path / f"{case}{suffix}"
    path.write_bytes(data)
    with pytest.raises(InputError) as info:
        load_mesh(path)
    msg = str(info.value)
    assert str(path) in msg and message in msg and "\n" not in msg


def test_gltf_bytes_json_is_self_contained(tmp_path):
    data = gltf_bytes([_frame_prim(2, 2)], binary=False)
    (tmp_path / "s.gltf").write_bytes(data)
    assert_valid(tmp_path / "s.gltf")
    doc = json.loads(data)
    assert doc["buffers"][0]["uri"].startswith("data:application/octet-stream;base64,")
    assert doc["asset"]["generator"].startswith("bumpkit")


def test_rewrite_renumbers_accessors_other_objects_use(tmp_path):
    """An animation whose accessors follow the mesh's must still read the same data after a rewrite."""
    import pygltflib

    from bumpkit.io.gltf_write import _add_accessor, _Packer

    prim = _frame_prim(4, 3)
    doc, blob = build_document([prim])
    packer = _Packer()
    packer.add(blob)
    packer.views = list(doc.bufferViews)
    times = np.array([[0.0], [0.5], [1.0]], np.float32)
    moves = np.array([[0, 0, 0], [0, 1, 0], [0, 0, 0]], np.float32)
    t_acc = _add_accessor(doc, packer, times, target=None, minmax=True)
    m_acc = _add_accessor(doc, packer, moves, target=None)
    # _add_accessor offsets views within the packer's single buffer; append its new views
    doc.bufferViews = packer.views
    for v in doc.bufferViews[-2:]:
        v.target = None
    doc.animations = [pygltflib.Animation(
        samplers=[pygltflib.AnimationSampler(input=t_acc, output=m_acc)],
        channels=[pygltflib.AnimationChannel(sampler=0, target=pygltflib.AnimationChannelTarget(
            node=0, path="translation"))])]
    new_blob = packer.blob()
    doc.buffers = [pygltflib.Buffer(byteLength=len(new_blob))]
    doc.set_binary_blob(new_blob)
    src = tmp_path / "anim.glb"
    src.write_bytes(b"".join(doc.save_to_bytes()))
    assert_valid(src)

    mesh = load_mesh(src)
    out = write_glb(tmp_path / "anim_out.glb", mesh.primitives, source=mesh)
    assert_valid(out)
    back = load_mesh(out)
    from bumpkit.io.gltf_read import read_accessor
    s = back.document.animations[0].samplers[0]
    np.testing.assert_array_equal(read_accessor(back.document, back.buffers, s.input), times)
    np.testing.assert_array_equal(read_accessor(back.document, back.buffers, s.output), moves)
    # exactly the accessors in use: the old vertex data was dropped
    assert len(back.document.accessors) == len(mesh.document.accessors)


def test_primitives_sharing_vertex_accessors_keep_only_their_vertices(tmp_path):
    quad = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [5, 5, 5]]  # the last one no triangle uses
    doc, blob = _triangle_doc((0, 1, 2, 0, 2, 3), 4, quad)
    doc["accessors"][1]["count"] = 3
    doc["accessors"].append({"bufferView": 1, "byteOffset": 6, "componentType": 5123, "count": 3,
                             "type": "SCALAR"})
    doc["meshes"][0]["primitives"].append({"attributes": {"POSITION": 0}, "indices": 2, "mode": 4})
    src = tmp_path / "shared.glb"
    src.write_bytes(_glb(doc, blob))
    mesh = load_mesh(src)
    assert [p.n_vertices for p in mesh.primitives] == [3, 3]
    np.testing.assert_array_equal(mesh.primitives[1].positions[mesh.primitives[1].triangles],
                                  np.float32([[[0, 0, 0], [1, 1, 0], [0, 1, 0]]]))
    out = write_glb(tmp_path / "shared_out.glb", mesh.primitives, source=mesh)
    assert_valid(out)


def test_glb_container_is_the_one_pygltflib_writes(fixtures_dir, tmp_path):
    """bumpkit assembles the GLB chunks itself (no extra buffer copies); the bytes must
    equal pygltflib's own GLB writer on the same document, here with odd-length views
    (uint8 indices, an embedded PNG) and a source file's buffers carried along."""
    from bumpkit.io.gltf_write import _build, _glb_parts

    small = _frame_prim(2, 2)  # 9 vertices: uint8 indices, 24 bytes
    odd = Primitive(positions=small.positions, triangles=small.triangles[:1], normals=small.normals,
                    uvs=small.uvs, tangents=small.tangents, name="one")  # 3 index bytes: padded
    src = load_mesh(fixtures_dir / "gltf" / "NormalTangentMirrorTest.glb")
    normal_map = (fixtures_dir / "textures" / "SheetMetal002" / "SheetMetal002_1K-PNG_NormalGL.png")
    for prims, kw in (([_frame_prim(), odd], {"normal_map": normal_map}),
                      (src.primitives, {"source": src})):
        doc, packer = _build(prims, **kw)
        ours = b"".join(_glb_parts(doc, packer))
        doc.set_binary_blob(packer.blob())
        assert ours == b"".join(doc.save_to_bytes())
        path = write_glb(tmp_path / "x.glb", prims, force=True, **kw)
        assert path.read_bytes() == ours
        assert_valid(path)
