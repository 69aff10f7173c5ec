"""The glTF scene graph: node transforms are read, and render draws the scene as viewers do.

Ground truth for the renders is the same mesh with the transform baked into its
vertices (positions by M, normals by M's inverse transpose, tangents recomputed by
MikkTSpace on the baked mesh, winding reversed where M mirrors), drawn with the
identity. The instanced file must render the same image.
"""

import json
import struct

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.errors import InputError
from bumpkit.io.gltf_scene import node_matrix, quaternion_matrix
from bumpkit.io.gltf_write import write_glb
from bumpkit.io.images import read_image
from bumpkit.io.meshio import load_mesh
from bumpkit.mesh import meshgen
from bumpkit.mesh.model import MeshArrays, Primitive
from bumpkit.mesh.tangents.compute import compute_tangents
from bumpkit.mesh.transform import transform_arrays
from bumpkit.render.materials import Material
from bumpkit.render.pipeline import render_mesh

from gltf_validator import assert_valid


def glb_with_nodes(src, dst, nodes, roots) -> None:
    """Rewrite a GLB's node list and default scene (JSON chunk only; the binary chunk is kept)."""
    data = src.read_bytes()
    jlen = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + jlen])
    rest = data[20 + jlen:]
    doc["nodes"] = nodes
    doc["scenes"] = [{"nodes": roots}]
    doc["scene"] = 0
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text + rest
    dst.write_bytes(b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body)


def quat(axis, degrees):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    half = np.radians(degrees) / 2
    return [*(axis * np.sin(half)), float(np.cos(half))]


PARENT = {"translation": [0.3, -0.2, 0.1], "rotation": quat([1, 0, 0], -60.0)}
CHILD = {"rotation": quat([0, 1, 1], 40.0), "scale": [1.5, 0.7, 1.0]}
MIRROR = {"matrix": [-1.2, 0, 0, 0, 0, 0.9, 0, 0, 0, 0, 1.0, 0, 2.8, 0.4, 0, 1]}


def bumpy_normal_map(n=64):
    """A normal map with strong slopes in both u and v (a wrong bitangent shows)."""
    from bumpkit.maps.normalmap import encode_normals, height_to_normal

    y, x = np.mgrid[0:n, 0:n] / n
    h = (np.sin(2 * np.pi * 4 * x) * 0.5 + np.cos(2 * np.pi * 3 * y)).astype(np.float32)
    return encode_normals(height_to_normal(h, height_range=0.4, texel_size=1 / n * 0.5))


@pytest.fixture(scope="module")
def sphere():
    p, n, uv, t = meshgen.uv_sphere(24, 48)
    r = compute_tangents(p, n, uv, t)
    s = r.source_vertex
    return Primitive(p[s], r.triangles, normals=n[s], uvs=uv[s], tangents=r.tangents)


@pytest.fixture(scope="module")
def scene_glb(tmp_path_factory, sphere):
    d = tmp_path_factory.mktemp("scene")
    nmap = bumpy_normal_map()
    from bumpkit.io.images import write_image

    write_image(d / "n.png", nmap)
    flat = write_glb(d / "flat.glb", [sphere], normal_map=d / "n.png")
    out = d / "scene.glb"
    glb_with_nodes(flat, out, [{**PARENT, "children": [1, 2]}, {**CHILD, "mesh": 0}, {**MIRROR, "mesh": 0}], [0])
    return out, nmap


def world(*local):
    m = np.eye(4)
    for node in local:
        m = m @ node_matrix(type("Node", (), {"matrix": None, "translation": None, "rotation": None,
                                              "scale": None, **node})())
    return m


def test_trs_and_matrix_nodes_compose_parent_first():
    rot = quaternion_matrix(quat([0, 0, 1], 90.0))
    assert np.allclose(rot @ [1, 0, 0], [0, 1, 0])  # +90 about z turns x into y
    m = world({"translation": [1, 2, 3], "rotation": quat([0, 0, 1], 90.0)}, {"scale": [2, 1, 1]})
    # scale first, then rotate, then translate (glTF T * R * S), the parent's after the child's
    assert np.allclose(m @ [1, 0, 0, 1], [1, 4, 3, 1])
    col_major = world({"matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 5, 6, 7, 1]})
    assert np.allclose(col_major[:3, 3], [5, 6, 7])


def test_reader_gives_one_instance_per_node_with_its_world_matrix(scene_glb):
    path, _ = scene_glb
    assert_valid(path)
    mesh = load_mesh(path)
    assert len(mesh.primitives) == 1 and len(mesh.instances) == 2
    a, b = mesh.instances
    assert (a.primitive, a.node, b.primitive, b.node) == (0, 1, 0, 2)
    assert np.allclose(a.matrix, world(PARENT, CHILD))
    assert np.allclose(b.matrix, world(PARENT, MIRROR))
    assert not a.mirrored and b.mirrored


def test_formats_without_a_scene_graph_draw_each_primitive_once(fixtures_dir):
    mesh = load_mesh(fixtures_dir / "meshes/spot_triangulated.obj")
    assert [(i.primitive, i.matrix.tolist()) for i in mesh.instances] == [(0, np.eye(4).tolist())]


def test_node_cycles_and_bad_indices_are_input_errors(tmp_path, scene_glb):
    path, _ = scene_glb
    cases = {"cycle": ([{"children": [1]}, {"children": [0], "mesh": 0}], [0]),
             "missing": ([{"children": [7]}], [0]),
             "nan": ([{"mesh": 0, "translation": [0, float("nan"), 0]}], [0])}
    for name, (nodes, roots) in cases.items():
        bad = tmp_path / f"{name}.glb"
        glb_with_nodes(path, bad, nodes, roots)
        with pytest.raises(InputError, match=str(bad)):
            load_mesh(bad)


def test_baked_tangents_match_mikktspace_on_the_transformed_mesh(sphere):
    """transform_arrays' rules (w flipped under a mirror) against MikkTSpace run on the baked mesh."""
    for m in (world(PARENT, CHILD), world(PARENT, MIRROR)):
        baked = transform_arrays(sphere, m)
        ref = compute_tangents(baked.positions, baked.normals, baked.uvs, baked.triangles)
        assert np.array_equal(ref.source_vertex, np.arange(len(baked.positions)))  # no new splits
        assert np.array_equal(ref.tangents[:, 3], baked.tangents[:, 3])
        cos = np.einsum("ij,ij->i", ref.tangents[:, :3], baked.tangents[:, :3])
        assert np.median(cos) > 0.999


def _render(arrays, material, instances=None, views=("front", "-130,20")):
    return render_mesh(arrays, material, views=views, size=(160, 160), msaa=0, instances=instances)


def test_instanced_scene_renders_as_the_pretransformed_mesh(scene_glb, sphere):
    path, nmap = scene_glb
    mesh = load_mesh(path)
    material = Material(normal_map=nmap, base_color=(0.8, 0.7, 0.6, 1.0))
    arrays = MeshArrays(sphere.positions, sphere.triangles, normals=sphere.normals, uvs=sphere.uvs,
                        tangents=sphere.tangents)
    got = _render([arrays], [material], instances=mesh.instances)

    def truth(flip_w_rule=True):
        parts = []
        for inst in mesh.instances:
            baked = transform_arrays(arrays, inst.matrix)
            t = compute_tangents(baked.positions, baked.normals, baked.uvs, baked.triangles).tangents
            if not flip_w_rule:  # what keeping w unchanged under the mirror would draw
                t = t * np.array([1, 1, 1, -1 if inst.mirrored else 1], np.float32)
            parts.append(MeshArrays(baked.positions, baked.triangles, normals=baked.normals, uvs=baked.uvs,
                                    tangents=t))
        return _render(parts, [material] * len(parts))

    want = truth()
    for g, w in zip(got, want):
        assert (g[..., 3] > 0).mean() > 0.1
        assert np.array_equal(g[..., 3] > 0, w[..., 3] > 0)  # same silhouette: same positions, framing
        diff = np.abs(g[..., :3].astype(int) - w[..., :3].astype(int))
        assert diff.mean() < 0.3 and np.percentile(diff, 99.9) <= 6, (diff.mean(), diff.max())
    wrong = truth(flip_w_rule=False)
    assert max(np.abs(g[..., :3].astype(int) - w[..., :3].astype(int)).mean()
               for g, w in zip(got, wrong)) > 1.0  # the test sees a wrong bitangent


def test_render_cli_draws_the_scene(tmp_path, scene_glb, capsys):
    path, nmap = scene_glb
    out = tmp_path / "r.png"
    assert main(["render", str(path), "--view", "front", "--size", "96", "--shading", "standard", "-o", str(out)]) == 0
    image = read_image(out)
    mesh = load_mesh(path)
    p = mesh.primitives[0]
    arrays = MeshArrays(p.positions, p.triangles, normals=p.normals, uvs=p.uvs, tangents=p.tangents)
    from bumpkit.render.gltfmaterial import material_for_primitive

    ref = render_mesh([arrays], [material_for_primitive(mesh, p)], views=["front"], size=(96, 96),
                      instances=mesh.instances)[0]
    assert np.array_equal(image, ref)
