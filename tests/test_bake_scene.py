"""Bakes of placed scenes: node transforms and whole-tile UV shifts (what real glTF files do).

``fixtures/gltf/spot_placed.glb`` is Spot under a node that rotates it 90 degrees about x,
scales it 1.5 and moves it, with its TEXCOORD_0 one tile up (v in [1, 2]): the
DamagedHelmet case. Baked against a high-poly in world space, it must give the maps the
plain Spot gives against the same high-poly in Spot's own space: tangent-space normals
do not change under a rotation, object-space normals come back in LOW's own space, and
heights scale with the node.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from bumpkit.bake.files import bake_files
from bumpkit.bake.highpoly import BakeOptions, bake_maps
from bumpkit.bake.uvtiles import tile_layout
from bumpkit.errors import InputError
from bumpkit.io.gltf_scene import node_matrix
from bumpkit.io.images import read_image, read_image_metadata
from bumpkit.io.mapmeta import KEY, decode_record
from bumpkit.io.meshio import load_mesh
from bumpkit.io.obj import write_obj
from bumpkit.maps.normalmap import decode_normals
from bumpkit.maps.normalmap_options import NormalMapOptions, recorded_strength
from bumpkit.mesh.model import Instance, MeshFile, Primitive
from bumpkit.mesh.scene import scene_arrays
from bumpkit.mesh.transform import transform_arrays
from bumpkit.verify.sources import mesh_normal_texture

from bake_fixtures import spot_pair

ROOT = Path(__file__).resolve().parent.parent
PLACED = ROOT / "fixtures" / "gltf" / "spot_placed.glb"
OPTS = BakeOptions(maps=("normal", "object-normal", "height"), size=256, samples=1)


def _angles(a, b, mask):
    cos = np.clip((a[mask] * b[mask]).sum(-1) / np.linalg.norm(a[mask], axis=-1) / np.linalg.norm(b[mask], axis=-1),
                  -1, 1)
    return np.degrees(np.arccos(cos))


@pytest.fixture(scope="module")
def placed():
    low_file = load_mesh(PLACED)
    (inst,) = low_file.instances
    assert not np.allclose(inst.matrix, np.eye(4))  # the fixture is placed
    _, high = spot_pair(level=2)
    world_high = transform_arrays(high, inst.matrix)
    return low_file, high, world_high, inst.matrix


@pytest.fixture(scope="module")
def reference(placed):
    low_file, high, _, _ = placed
    spot = low_file.primitives[0]
    tile = tile_layout(spot.uvs, spot.triangles).tile
    plain = dataclasses.replace(spot, uvs=(spot.uvs - np.float32(tile)).astype(np.float32))
    return bake_maps(plain, high, OPTS)


def test_the_fixture_is_the_helmet_case(placed):
    low_file = placed[0]
    doc = low_file.document
    m = node_matrix(doc.nodes[0])
    assert np.allclose(m[:3, :3] @ np.array([0, 1.0, 0]), [0, 0, 1.5], atol=1e-6)  # rotated 90 about x
    prim = low_file.primitives[0]
    assert tile_layout(prim.uvs, prim.triangles).tile == (0, -1)  # glTF v in [1, 2] is v-up [-1, 0]


def test_placed_low_bakes_as_in_its_own_space(placed, reference):
    low_file, _, world_high, matrix = placed
    result = bake_maps(low_file, world_high, OPTS)
    mask = result.baked & reference.baked
    assert mask.sum() > 0.95 * reference.baked.sum()
    assert result.miss_share < 0.01, result.miss_share
    t = _angles(result.normal, reference.normal, mask)
    assert t.mean() < 0.02 and np.percentile(t, 99) < 0.2, (t.mean(), np.percentile(t, 99))
    o = _angles(result.object_normal, reference.object_normal, mask)
    assert o.mean() < 0.02 and np.percentile(o, 99) < 0.2, (o.mean(), np.percentile(o, 99))
    assert result.object_space == "LOW"
    scale = float(np.cbrt(np.linalg.det(matrix[:3, :3])))
    np.testing.assert_allclose(result.height[mask], scale * reference.height[mask], atol=2e-4)
    assert any("tile" in n for n in result.notes)


def test_high_placed_by_its_own_node(placed, reference, tmp_path):
    """HIGH in a glTF under the same node as LOW: both placed, same maps."""
    low_file, high, _, _ = placed
    high_file = MeshFile(path=tmp_path / "high.glb", format="glb", primitives=[high],
                         instances=[dataclasses.replace(low_file.instances[0], primitive=0)])
    result = bake_maps(low_file, high_file, OPTS)
    mask = result.baked & reference.baked
    t = _angles(result.normal, reference.normal, mask)
    assert t.mean() < 0.02, t.mean()


def test_files_bake_of_the_placed_glb(placed, tmp_path):
    """The CLI's path: GLB LOW, OBJ HIGH in world space; the normal map carries its record."""
    _, _, world_high, _ = placed
    high_path = tmp_path / "high.obj"
    write_obj(high_path, [world_high])
    opts = dataclasses.replace(OPTS, maps=("normal",), convention="directx")
    result, written = bake_files(PLACED, high_path, tmp_path / "out", opts, glb=tmp_path / "out.glb")
    assert result.miss_share < 0.01
    record = decode_record(read_image_metadata(written["normal"])[KEY])
    assert record["convention"] == "directx" and record["width"] == 256 and record["source"] == "bake"
    assert not recorded_strength(record)  # a bake has no strength: verify must not read one from it
    assert recorded_strength(NormalMapOptions().to_record(width=8))
    data = json.loads(written["report"].read_text())
    assert any("tile" in n for n in data["notes"])
    assert any("OpenGL" in n for n in data["notes"])
    # the GLB's normalTexture is OpenGL: its green is the DirectX file's flipped
    tex = mesh_normal_texture(load_mesh(tmp_path / "out.glb"))
    assert tex["record"]["convention"] == "opengl"
    dx = decode_normals(read_image(written["normal"]))
    gl = decode_normals(tex["image"][..., :3])
    mask = result.baked
    np.testing.assert_allclose(gl[mask][:, 1], -dx[mask][:, 1], atol=0.01)
    np.testing.assert_allclose(gl[mask][:, [0, 2]], dx[mask][:, [0, 2]], atol=0.01)


def _quad(u0, v0, u1, v1):
    uvs = np.array([[u0, v0], [u1, v0], [u1, v1], [u0, v1]], np.float64)
    return uvs, np.array([[0, 1, 2], [0, 2, 3]])


def test_tile_of_a_shifted_layout_and_copies_across_the_border():
    uvs, tri = _quad(0.0, 0.0, 1.0, 1.0)
    layout = tile_layout(uvs, tri)
    assert layout.tile == (0, 0) and layout.source.size == 0  # corners on 1.0 stay inside
    uvs, tri = _quad(2.1, -0.9, 2.9, -0.0005)
    assert tile_layout(uvs, tri).tile == (2, -1)
    uvs, tri = _quad(-0.05, 0.2, 0.5, 0.6)  # reaches past u = 0 (Spot does)
    layout = tile_layout(uvs, tri)
    assert layout.tile == (0, 0) and layout.wrapped == 2
    np.testing.assert_array_equal(layout.offsets, [[1, 0], [1, 0]])


def test_charts_in_two_tiles_are_a_udim_layout():
    uvs = np.concatenate([_quad(0.1, 0.1, 0.9, 0.9)[0], _quad(1.1, 0.1, 1.9, 0.9)[0]])
    tri = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    with pytest.raises(InputError, match="2 different tiles"):
        tile_layout(uvs, tri)


def test_udim_layout_is_refused_with_its_range(placed):
    _, high, _, _ = placed
    low = placed[0].primitives[0]
    uvs = (low.uvs - np.float32(tile_layout(low.uvs, low.triangles).tile)).astype(np.float32)
    right = low.triangles[uvs[low.triangles].mean(axis=1)[:, 0] > 0.5].reshape(-1)
    uvs[np.unique(right), 0] += 1.0  # the charts on the right move to tile 1002 (a chart across it: both)
    with pytest.raises(InputError, match=r"UV charts lie in \d+ different tiles"):
        bake_maps(dataclasses.replace(low, uvs=uvs), high, OPTS)


def test_meshes_apart_say_so_and_overlapping_ones_do_not(placed):
    low_file, high, _, _ = placed
    low = low_file.primitives[0]
    far = dataclasses.replace(high, positions=high.positions + np.float32(100.0))
    with pytest.raises(InputError, match="do not overlap"):
        bake_maps(low, far, dataclasses.replace(OPTS, ray_front=0.01, ray_back=0.01))
    centre = high.positions.mean(axis=0)
    inner = dataclasses.replace(high, positions=(high.positions - centre) * np.float32(0.01) + centre)
    with pytest.raises(InputError, match="although the meshes overlap"):
        bake_maps(low, inner, dataclasses.replace(OPTS, ray_front=0.001, ray_back=0.001))


def test_scene_arrays_flip_w_and_winding_under_a_mirror():
    p = Primitive(positions=np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32),
                  triangles=np.array([[0, 1, 2]], np.int32),
                  normals=np.tile(np.float32([0, 0, 1]), (3, 1)),
                  tangents=np.tile(np.float32([1, 0, 0, 1]), (3, 1)),
                  uvs=np.array([[0, 0], [1, 0], [0, 1]], np.float32))
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    f = MeshFile(path=Path("m.glb"), format="glb", primitives=[p],
                 instances=[Instance(0, mirror), Instance(0, np.eye(4))])
    s = scene_arrays(f)
    assert s.n_vertices == 6 and s.n_triangles == 2
    assert list(s.vertex_offsets) == [0, 3, 6] and list(s.triangle_offsets) == [0, 1, 2]
    np.testing.assert_array_equal(s.tangents[:3, 3], -1)  # mirrored: w flips
    np.testing.assert_array_equal(s.tangents[3:, 3], 1)
    np.testing.assert_array_equal(s.triangles[0], [2, 1, 0])  # winding reversed
    np.testing.assert_array_equal(s.triangles[1], [3, 4, 5])
    np.testing.assert_allclose(s.positions[1], [-1, 0, 0])
    np.testing.assert_array_equal(s.triangle_placement, [0, 1])


def test_scene_arrays_refuse_what_places_nothing_or_overflows():
    p = Primitive(positions=np.eye(3, dtype=np.float32), triangles=np.array([[0, 1, 2]], np.int32))
    with pytest.raises(InputError, match="places no mesh"):
        scene_arrays(MeshFile(path=Path("m.glb"), format="glb", primitives=[p], instances=[]))
    huge = np.eye(4) * 1e38
    huge[3, 3] = 1
    with pytest.raises(InputError, match="not finite"):
        scene_arrays(MeshFile(path=Path("m.glb"), format="glb", primitives=[p], instances=[Instance(0, huge * 1e3)]))


def test_verify_high_checks_the_placed_bake(placed, tmp_path, capsys):
    """verify --high places both meshes as bake does: the placed GLB's bake passes against the
    world-space high-poly (before, verify drew LOW unplaced, away from HIGH)."""
    from bumpkit.cli import main

    _, _, world_high, _ = placed
    high_path = tmp_path / "high.obj"
    write_obj(high_path, [world_high])
    glb = tmp_path / "baked.glb"
    assert main(["bake", str(PLACED), "--high", str(high_path), "--size", "256", "--samples", "1",
                 "-o", str(tmp_path / "maps"), "--glb", str(glb)]) == 0
    capsys.readouterr()
    rc = main(["verify", str(glb), "--high", str(high_path), "--views", "2", "--size", "160"])
    err = capsys.readouterr().err
    assert rc == 0 and "PASS" in err, err


def _udim_sphere():
    """The mirrored sphere with its second chart moved to u + 1: charts in UDIM 1001 and 1002."""
    from bake_fixtures import mirrored_sphere

    low = mirrored_sphere()
    uvs = low.uvs.copy()
    second = uvs[:, 0] > 0.5  # the charts do not share vertices
    uvs[second, 0] += 1.0
    return dataclasses.replace(low, uvs=uvs), second


def test_udim_tiles_bake_as_each_half_alone(tmp_path, capsys):
    from bake_fixtures import subdivide_displace
    from bumpkit.bake.files import bake_files
    from bumpkit.bake.highpoly import low_udim_tiles
    from bumpkit.io.gltf_write import write_glb
    from bumpkit.io.images import read_image

    low, second = _udim_sphere()
    high = subdivide_displace(low, 6)
    assert low_udim_tiles(low) == [1001, 1002]
    opts = dataclasses.replace(OPTS, maps=("normal", "height"))
    for tile, side in ((1001, ~second), (1002, second)):
        keep = side[low.triangles].all(axis=1)
        uvs = low.uvs - np.float32([tile - 1001, 0])
        used, tri = np.unique(low.triangles[keep], return_inverse=True)
        half = dataclasses.replace(low, uvs=uvs).take_vertices(used, tri.reshape(-1, 3))
        alone = bake_maps(half, high, opts)
        tiled = bake_maps(low, high, opts, udim=tile)
        assert tiled.missed_texels == 0 and tiled.baked.sum() > 1000
        assert tiled.normal.tobytes() == alone.normal.tobytes() and tiled.height.tobytes() == alone.height.tobytes()
    # the files: one image per tile and map, <map>.<UDIM>.png, one bake.json
    write_glb(tmp_path / "low.glb", [low])
    write_glb(tmp_path / "high.glb", [high])
    results, written = bake_files(tmp_path / "low.glb", tmp_path / "high.glb", tmp_path / "out", opts)
    assert sorted(results) == [1001, 1002]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "bake.json", "height.1001.png", "height.1002.png", "normal.1001.png", "normal.1002.png"]
    assert np.array_equal(read_image(tmp_path / "out" / "normal.1002.png").shape[:2], (OPTS.size, OPTS.size))


def test_udim_bad_layouts(tmp_path):
    from bumpkit.bake.highpoly import low_udim_tiles

    low, second = _udim_sphere()
    high = low
    across = low.uvs.copy()
    across[second, 0] -= 0.7  # the second chart (u 1.53 .. 1.98) now straddles u = 1, its centre in 1002
    straddling = dataclasses.replace(low, uvs=across)
    assert low_udim_tiles(straddling) == [1001, 1002]
    with pytest.raises(InputError, match=r"UV chart \d+ \(triangle \d+, \d+ triangles\) crosses the border "
                                         r"of UDIM tile 1002"):
        bake_maps(straddling, high, OPTS, udim=1002)
    for shift, words in (((-2.0, 0.0), "outside the UDIM tiles"), ((0.0, 10.0), "outside the UDIM tiles")):
        moved = low.uvs.copy()
        moved[second] += np.float32(shift)
        with pytest.raises(InputError, match=words):
            low_udim_tiles(dataclasses.replace(low, uvs=moved))
    with pytest.raises(InputError, match="must be in 1001 .. 1100"):
        bake_maps(low, high, OPTS, udim=1101)
    with pytest.raises(InputError, match="no UV chart lies in the tile"):
        bake_maps(low, high, OPTS, udim=1005)


def test_udim_name_patterns(tmp_path, capsys):
    from bake_fixtures import subdivide_displace
    from bumpkit.cli import main
    from bumpkit.io.gltf_write import write_glb

    low, _ = _udim_sphere()
    write_glb(tmp_path / "low.glb", [low])
    write_glb(tmp_path / "high.glb", [subdivide_displace(low, 4)])
    common = ["bake", tmp_path / "low.glb", "--high", tmp_path / "high.glb", "--size", 32, "--samples", 1]
    assert main([str(a) for a in common + ["--name", "helmet_<UDIM>_<map>", "-o", tmp_path / "a"]]) == 0
    err = capsys.readouterr().err
    assert "UDIM 1001" in err and "UDIM 1002" in err
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["bake.json", "helmet_1001_normal.png",
                                                                  "helmet_1002_normal.png"]
    for pattern, words in (("<map>", "needs <UDIM>"), ("x_<UDIM>", "needs <map>"), ("a/<map>.<UDIM>", "no folders")):
        rc = main([str(a) for a in common + ["--name", pattern, "-o", tmp_path / "b"]])
        err = capsys.readouterr().err
        assert rc != 0 and words in err and len(err.strip().splitlines()) == 1, err
        assert not (tmp_path / "b").exists()
