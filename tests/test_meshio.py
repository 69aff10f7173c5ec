"""Mesh input: OBJ/PLY/STL through trimesh (process=False) and the compiled OBJ reader; bad input."""

import numpy as np
import pytest
import trimesh

from bumpkit.mesh import meshgen
from bumpkit.errors import InputError
from bumpkit.mesh.model import Primitive
from bumpkit.io.meshio import load_mesh, _load_trimesh
from bumpkit.io.obj import read_obj_fast, write_obj


def corner_table(prim, colors=True):
    """Sorted per-corner rows (position, uv, normal): independent of vertex numbering."""
    cols = [prim.positions[prim.triangles].reshape(-1, 3)]
    for a in (prim.uvs, prim.normals, prim.colors if colors else None):
        if a is not None:
            cols.append(a[prim.triangles].reshape(-1, a.shape[1]))
    rows = np.concatenate(cols, axis=1).astype(np.float32)
    return rows[np.lexsort(rows.T[::-1])]


def test_spot_keeps_uv_seams(fixtures_dir):
    mesh = load_mesh(fixtures_dir / "meshes" / "spot_triangulated.obj")
    (prim,) = mesh.primitives
    # 2,930 positions but 3,225 position/uv pairs: the seams must survive loading
    assert prim.n_vertices == 3225 and prim.n_triangles == 5856
    assert prim.uvs.shape == (3225, 2) and prim.normals is None
    assert len(np.unique(prim.positions, axis=0)) == 2930
    assert prim.positions.dtype == np.float32 and prim.triangles.dtype == np.int32


def test_quads_and_ngons_are_triangulated(tmp_path):
    obj = tmp_path / "poly.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\n"
                   "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0 0.5\n"
                   "f 1/1 2/2 3/3 4/4\nf 1/1 4/4 5/5\n")
    (prim,) = load_mesh(obj).primitives
    assert prim.n_triangles == 3
    # the triangles cover the polygon: total area 1 + 0.5
    p = prim.positions.astype(np.float64)
    t = prim.triangles
    area = 0.5 * np.linalg.norm(np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]), axis=1).sum()
    assert area == pytest.approx(1.5)


def test_file_normals_are_kept_not_recomputed(tmp_path):
    obj = tmp_path / "n.obj"
    # deliberately tilted normal: a loader that recomputed would give +Z
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0.6 0 0.8\nf 1//1 2//1 3//1\n")
    (prim,) = load_mesh(obj).primitives
    np.testing.assert_allclose(prim.normals, [[0.6, 0, 0.8]] * 3, atol=1e-7)


def _messy_obj(path):
    p, n, uv, t = meshgen.uv_sphere(6, 12)
    lines = ["# comment", "o sphere", "g body", "s 1"]
    lines += [f"v {a:.6f} {b:.6f} {c:.6f} {(a + 1) / 2:.6f} 0.5 1" for a, b, c in p]
    lines += [f"vt {a:.6f} {b:.6f}" for a, b in uv]
    lines += [f"vn {a:.6f} {b:.6f} {c:.6f}" for a, b, c in n]
    for k, (a, b, c) in enumerate(t):
        if k % 2:  # negative (relative) indices on every other face
            nv = len(p)
            a, b, c = a - nv, b - nv, c - nv
            lines.append(f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")
        else:
            lines.append(f"f {a + 1}/{a + 1}/{a + 1}  {b + 1}/{b + 1}/{b + 1}\t{c + 1}/{c + 1}/{c + 1}")
    lines.append("f 1/1/1 2/2/2 3/3/3 4/4/4 5/5/5")  # a pentagon
    path.write_text("\r\n".join(lines) + "\r\n")


def test_fast_obj_reader_agrees_with_trimesh(tmp_path):
    obj = tmp_path / "messy.obj"
    _messy_obj(obj)
    fast = read_obj_fast(obj).primitives[0]
    slow = _load_trimesh(obj, "obj").primitives[0]
    assert fast.n_triangles == slow.n_triangles
    # same corners (trimesh keys vertices on the index text, so "-91/-91/-91" and
    # "1/1/1" become two vertices there and one here; the corners are identical)
    np.testing.assert_array_equal(corner_table(fast, colors=False), corner_table(slow, colors=False))
    # trimesh bakes vertex colours into a texture when UVs exist; they stay COLOR_0 here
    x = fast.positions[:, 0]
    np.testing.assert_allclose(fast.colors[:, :3], np.stack([(x + 1) / 2, 0.5 + 0 * x, 1 + 0 * x], 1),
                               atol=2e-6)
    np.testing.assert_array_equal(fast.colors[:, 3], 1.0)


def test_fast_obj_reader_same_vertices_as_trimesh(fixtures_dir):
    for name in ("spot_triangulated.obj", "cow_no_uv.obj"):
        path = fixtures_dir / "meshes" / name
        fast = read_obj_fast(path).primitives[0]
        slow = _load_trimesh(path, "obj").primitives[0]
        assert (fast.n_vertices, fast.n_triangles) == (slow.n_vertices, slow.n_triangles)
        np.testing.assert_array_equal(corner_table(fast), corner_table(slow))


@pytest.mark.parametrize("chunks", [2, 3, 7, 40])
def test_fast_obj_reader_result_does_not_depend_on_the_pieces(tmp_path, chunks):
    # relative indices, n-gons, colours, CRLF and comments across piece boundaries
    obj = tmp_path / "messy.obj"
    _messy_obj(obj)
    one = read_obj_fast(obj, chunks=1).primitives[0]
    many = read_obj_fast(obj, chunks=chunks).primitives[0]
    for field in ("positions", "uvs", "normals", "colors", "triangles"):
        np.testing.assert_array_equal(getattr(many, field), getattr(one, field))


@pytest.mark.parametrize("chunks", [1, 5])
def test_fast_obj_reader_reports_the_first_problem_in_file_order(tmp_path, chunks):
    body = "".join(f"v {i} 0 {i % 3}\n" for i in range(40))
    faces = "".join(f"f {i + 1} {i + 2} {i + 3}\n" for i in range(30))
    obj = tmp_path / "x.obj"
    # a statement left to trimesh (lines, materials) before or after an
    # out-of-range face: every face is still checked, and the error wins
    for text in (body + faces + "f 1 2 99\n" + faces + "l 1 2\n" + faces,
                 body + faces + "l 1 2\n" + faces + "f 1 2 99\n" + faces):
        obj.write_text(text)
        with pytest.raises(InputError, match="out of range"):
            read_obj_fast(obj, chunks=chunks)
    obj.write_text(body + faces + "l 1 2\n" + faces)
    assert read_obj_fast(obj, chunks=chunks) is None
    # a line outside the grammar (v x y z w) stops the reader: trimesh's job,
    # the later bad index is not reached
    obj.write_text(body + faces + "v 0 0 0 1\n" + faces + "f 1 2 99\n" + faces)
    assert read_obj_fast(obj, chunks=chunks) is None
    # a face format that changes in a later piece is still "mixed"
    obj.write_text(body + "vt 0 0\n" + faces + faces.replace("f 1 2 3", "f 1/1 2/1 3/1"))
    assert read_obj_fast(obj, chunks=chunks) is None
    # a relative index in a later piece counts the positions of the pieces before it
    obj.write_text(body + faces + "f -1 -2 -3\n")
    prim = read_obj_fast(obj, chunks=chunks).primitives[0]
    np.testing.assert_array_equal(prim.positions[prim.triangles[-1], 0], [39, 38, 37])


@pytest.mark.parametrize("body", [
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nmtllib x.mtl\nusemtl a\nf 1 2 3\n",  # materials: trimesh's job
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2 3\n",  # mixed face formats
    "v 0 0 0 1\nv 1 0 0 1\nv 0 1 0 1\nf 1 2 3\n",  # homogeneous w
])
def test_fast_obj_reader_leaves_other_files_to_trimesh(tmp_path, body):
    obj = tmp_path / "x.obj"
    obj.write_text(body)
    assert read_obj_fast(obj) is None


def test_fast_obj_reader_reports_out_of_range_indices(tmp_path):
    obj = tmp_path / "oor.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n")
    with pytest.raises(InputError, match="out of range"):
        read_obj_fast(obj)


def test_obj_write_read_round_trip(tmp_path):
    p, n, uv, t = meshgen.height_field(5, 4)
    prim = Primitive(positions=p, triangles=t, normals=n, uvs=uv)
    write_obj(tmp_path / "hf.obj", [prim])
    back = load_mesh(tmp_path / "hf.obj").primitives[0]
    np.testing.assert_array_equal(corner_table(back), corner_table(prim))


@pytest.mark.parametrize("fmt", ["ply", "stl"])
def test_ply_and_stl(tmp_path, fmt):
    p, _, _, t = meshgen.uv_sphere(8, 16)
    path = tmp_path / f"s.{fmt}"
    trimesh.Trimesh(p, t, process=False).export(path)
    (prim,) = load_mesh(path).primitives
    assert prim.n_triangles == len(t)
    if fmt == "stl":  # STL stores unshared corners
        assert prim.n_vertices == 3 * len(t)
    np.testing.assert_allclose(np.sort(prim.positions[prim.triangles].reshape(-1, 3), axis=0),
                               np.sort(p[t].reshape(-1, 3), axis=0), atol=1e-6)


def test_several_objects_with_materials_are_several_primitives(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n")
    (tmp_path / "two.obj").write_text(
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\n"
        "usemtl red\nf 1/1 2/2 3/3\nusemtl blue\nf 1/1 2/2 4/3\n")
    prims = load_mesh(tmp_path / "two.obj").primitives
    assert len(prims) == 2 and all(p.n_triangles == 1 for p in prims)
    factors = sorted(p.material.base_color_factor[:3] for p in prims)
    np.testing.assert_allclose(factors, [(0, 0, 1), (1, 0, 0)], atol=1e-3)


def test_obj_without_material_library_has_no_material(fixtures_dir):
    # trimesh invents a 2x2 gray texture for an OBJ with UVs and no .mtl; renderers
    # would show it instead of their default material
    prims = load_mesh(fixtures_dir / "meshes" / "spot_triangulated.obj").primitives
    assert [p.material for p in prims] == [None]


# ----------------------------------------------------------------- bad input

BAD_OBJ = {
    "empty": ("", "empty"),
    "garbage": ("garbage\x00\x01\x02 not an obj\n", "no triangles"),
    "point_cloud": ("v 0 0 0\nv 1 0 0\nv 1 1 0\n", "point cloud"),
    "nan_position": ("v 0 0 nan\nv 1 0 0\nv 1 1 0\nf 1 2 3\n", "NaN or Inf positions"),
    "inf_position": ("v 0 0 inf\nv 1 0 0\nv 1 1 0\nf 1 2 3\n", "NaN or Inf positions"),
    "nan_uv": ("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 nan\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n", "NaN or Inf uvs"),
    "out_of_range": ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 7\n", "out of range"),
}


@pytest.mark.parametrize("case", sorted(BAD_OBJ))
@pytest.mark.parametrize("reader", ["trimesh", "compiled"])
def test_bad_obj_is_one_clear_error(tmp_path, monkeypatch, case, reader):
    text, message = BAD_OBJ[case]
    path = tmp_path / f"{case}.obj"
    path.write_text(text)
    if reader == "trimesh":  # as for a file the compiled reader leaves to trimesh
        monkeypatch.setattr("bumpkit.io.meshio.read_obj_fast", lambda path: None)
    with pytest.raises(InputError) as info:
        load_mesh(path)
    msg = str(info.value)
    assert str(path) in msg and message in msg and "\n" not in msg


def test_missing_directory_and_unsupported(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_mesh(tmp_path / "nope.obj")
    with pytest.raises(InputError, match="directory"):
        load_mesh(tmp_path)
    (tmp_path / "x.fbx").write_bytes(b"Kaydara FBX Binary")
    with pytest.raises(InputError, match="unsupported mesh format"):
        load_mesh(tmp_path / "x.fbx")


def test_corrupt_stl_and_ply(tmp_path):
    for name, data in (("bad.stl", b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n"),
                       ("bad.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n")):
        (tmp_path / name).write_bytes(data)
        with pytest.raises(InputError) as info:
            load_mesh(tmp_path / name)
        assert name in str(info.value)


def test_degenerate_geometry_is_not_an_error(tmp_path):
    obj = tmp_path / "degenerate.obj"
    obj.write_text("v 0 0 0\nv 0 0 0\nv 0 0 0\nvt 0 0\nf 1/1 2/1 3/1\n")
    (prim,) = load_mesh(obj).primitives
    assert prim.n_triangles == 1


def test_fast_obj_reader_grows_for_ngon_heavy_files(tmp_path):
    # 30 corners on one line: more triangles than the line-count estimate allows
    obj = tmp_path / "fan.obj"
    ring = np.linspace(0, 2 * np.pi, 30, endpoint=False)
    obj.write_text("".join(f"v {np.cos(a):.6f} {np.sin(a):.6f} 0\n" for a in ring)
                   + "f " + " ".join(str(i + 1) for i in range(30)) + "\n")
    fast = read_obj_fast(obj).primitives[0]
    slow = _load_trimesh(obj, "obj").primitives[0]
    assert fast.n_triangles == slow.n_triangles == 28
    np.testing.assert_array_equal(corner_table(fast), corner_table(slow))


def test_ply_with_normals_uvs_and_colours(tmp_path):
    ply = tmp_path / "q.ply"
    ply.write_text("ply\nformat ascii 1.0\nelement vertex 4\n"
                   + "".join(f"property float {c}\n" for c in ("x", "y", "z", "nx", "ny", "nz", "s", "t"))
                   + "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                   "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                   "0 0 0 0 0 1 0 0 255 0 0\n1 0 0 0 0 1 1 0 0 255 0\n"
                   "1 1 0 0 0 1 1 1 0 0 255\n0 1 0 0 0 1 0 1 255 255 255\n4 0 1 2 3\n")
    (prim,) = load_mesh(ply).primitives
    assert prim.n_triangles == 2
    np.testing.assert_array_equal(prim.normals, [[0, 0, 1]] * 4)
    np.testing.assert_array_equal(prim.uvs, [[0, 0], [1, 0], [1, 1], [0, 1]])
    np.testing.assert_array_equal(prim.colors, [[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1], [1, 1, 1, 1]])
