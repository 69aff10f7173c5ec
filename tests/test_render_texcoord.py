"""Textures on either UV set, through KHR_texture_transform, against a CPU computation.

A quad carries two different UV sets; an emissive-only material (its output is the
texture itself) shows a quadrant image on TEXCOORD_1 with an offset, rotation and scale.
For pixels well inside one quadrant, the expected colour is found in numpy: the pixel's
TEXCOORD_1 (affine over the quad), the transform applied in glTF's UV space exactly as
the extension's GLSL does (translation * rotation * scale), then the quadrant it lands in.
"""

import json
import struct

import numpy as np
import pytest

from bumpkit.io.gltf_write import write_glb
from bumpkit.io.meshio import load_mesh
from bumpkit.mesh import meshgen
from bumpkit.mesh.model import MeshArrays, Primitive
from bumpkit.render.camera import Camera, look_at, orthographic
from bumpkit.render.gltfmaterial import material_for_primitive, texture_transform_matrix
from bumpkit.render.pipeline import render_mesh

N = 64  # render size


@pytest.fixture(autouse=True)
def gl(ctx):
    yield


def quadrants(n=16):
    img = np.zeros((n, n, 3), np.uint8)
    h = n // 2
    img[:h, :h] = (255, 0, 0)
    img[:h, h:] = (0, 255, 0)
    img[h:, :h] = (0, 0, 255)
    img[h:, h:] = (255, 255, 255)
    return img


def camera():
    return Camera(look_at((0, 0, 5), (0, 0, 0)), orthographic(-1, 1, -1, 1, 0.1, 10), np.array([0, 0, 5], np.float32))


def quad_with_two_uv_sets():
    p, n, uv, t = meshgen.quad()  # positions in [-1, 1]^2, uv = (x + 1) / 2 (v up)
    uv1 = np.stack([uv[:, 1] * 0.5 + 0.25, uv[:, 0]], axis=1).astype(np.float32)  # another layout
    return p, n, uv, uv1, t


def expected(uv1_internal, offset, rotation, scale, img):
    """Colour the extension's maths picks for internal (v-up) UVs: glTF UV = (u, 1 - v)."""
    g = np.stack([uv1_internal[..., 0], 1.0 - uv1_internal[..., 1], np.ones(uv1_internal.shape[:-1])], -1)
    c, s = np.cos(rotation), np.sin(rotation)
    T = np.array([[1, 0, offset[0]], [0, 1, offset[1]], [0, 0, 1]])
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])  # GLSL mat3(c, s, 0, -s, c, 0, 0, 0, 1)
    S = np.diag([scale[0], scale[1], 1.0])
    t = g @ (T @ R @ S).T
    u, v = np.mod(t[..., 0], 1.0), np.mod(t[..., 1], 1.0)  # REPEAT; v measured from the image top
    h, w = img.shape[:2]
    return img[np.clip((v * h).astype(int), 0, h - 1), np.clip((u * w).astype(int), 0, w - 1)], u, v


def glb_with_transform(tmp_path, ext):
    p, n, uv, uv1, t = quad_with_two_uv_sets()
    from bumpkit.io.images import encode_png

    from bumpkit.mesh.model import FileMaterial

    prim = Primitive(p, t, normals=n, uvs=uv, uvs1=uv1,
                     material=FileMaterial(base_color_factor=(0, 0, 0, 1), base_color_texture=encode_png(quadrants())))
    path = write_glb(tmp_path / "q.glb", [prim])
    data = path.read_bytes()
    jlen = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + jlen])
    info = doc["materials"][0]["pbrMetallicRoughness"].pop("baseColorTexture")
    doc["materials"][0]["emissiveTexture"] = {**info, "texCoord": 0, "extensions": {"KHR_texture_transform": ext}}
    doc["materials"][0]["emissiveFactor"] = [1, 1, 1]
    doc["materials"][0]["pbrMetallicRoughness"]["metallicFactor"] = 0
    doc["extensionsUsed"] = ["KHR_texture_transform"]
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text + data[20 + jlen:]
    path.write_bytes(b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body)
    return path


@pytest.mark.parametrize("offset, rotation, scale", [((0.0, 0.0), 0.0, (1.0, 1.0)),
                                                      ((0.3, -0.1), 0.5, (1.5, 0.8)),
                                                      ((0.0, 0.25), -1.2, (2.0, 2.0))])
def test_texcoord1_with_texture_transform_matches_numpy(tmp_path, offset, rotation, scale):
    ext = {"offset": list(offset), "rotation": rotation, "scale": list(scale), "texCoord": 1}
    path = glb_with_transform(tmp_path, ext)
    mesh = load_mesh(path)
    prim = mesh.primitives[0]
    material = material_for_primitive(mesh, prim).with_(specular=0.0)
    assert material.uv_sets["emissive_map"] == 1  # the extension's texCoord overrides the info's 0
    arrays = MeshArrays(prim.positions, prim.triangles, normals=prim.normals, uvs=prim.uvs, uvs1=prim.uvs1)
    image = render_mesh(arrays, material, cameras=[camera()], size=(N, N), msaa=0)[0]
    # each pixel centre's TEXCOORD_1: the quad spans the frame, uv1 is affine in x, y
    xs = (np.arange(N) + 0.5) / N
    ys = 1.0 - (np.arange(N) + 0.5) / N
    X, Y = np.meshgrid(xs, ys)
    uv1 = np.stack([Y * 0.5 + 0.25, X], -1)
    want, u, v = expected(uv1, offset, rotation, scale, quadrants())
    # away from quadrant edges and the repeat seam (bilinear blends there)
    margin = 1.5 / 16
    inside = ((np.abs(u - 0.5) > margin) & (np.abs(v - 0.5) > margin) & (u > margin) & (u < 1 - margin)
              & (v > margin) & (v < 1 - margin))
    assert inside.mean() > 0.3
    assert np.abs(image[..., :3][inside].astype(int) - want[inside].astype(int)).max() <= 1


def test_texture_transform_matrix_is_the_extension_order():
    m = texture_transform_matrix({"offset": [0.5, 0.0], "rotation": np.pi / 2, "scale": [2.0, 1.0]})
    # glTF UV (1, 0): scaled to (2, 0), rotated +90 deg as the extension's GLSL does -> (0, 2)... then
    # offset; returned for internal v-up UVs, so check through the flip
    g = np.array([1.0, 0.0, 1.0])
    c, s = 0.0, 1.0
    want = (np.array([[1, 0, 0.5], [0, 1, 0], [0, 0, 1]]) @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
            @ np.diag([2, 1, 1]) @ g)
    flip = np.array([[1, 0, 0], [0, -1, 1], [0, 0, 1]])
    assert np.allclose(flip @ m @ flip @ g, want)


def test_a_rotated_normal_texture_transform_warns(tmp_path):
    from bumpkit.render.gltfmaterial import check_normal_transform

    with pytest.warns(UserWarning, match="rotat"):
        check_normal_transform({"rotation": 0.3}, "mesh.glb normal texture")


def test_render_reads_unwraps_output(tmp_path, capsys):
    """`bumpkit unwrap` moves the original UVs and their textures to TEXCOORD_1; render draws it
    exactly as the original (emissive-only: the pixels are the texture's)."""
    from bumpkit.cli import main
    from bumpkit.io.images import read_image

    src = glb_with_transform(tmp_path, {})  # an identity transform: TEXCOORD_0
    assert main(["unwrap", str(src), "-o", str(tmp_path / "u.glb")]) == 0
    mesh = load_mesh(tmp_path / "u.glb")
    material = material_for_primitive(mesh, mesh.primitives[0])
    assert material.uv_sets["emissive_map"] == 1
    for name in ("q.glb", "u.glb"):
        assert main(["render", str(tmp_path / name), "--view", "front", "--size", "48", "--msaa", "0",
                     "-o", str(tmp_path / f"{name}.png")]) == 0
    a, b = read_image(tmp_path / "q.glb.png"), read_image(tmp_path / "u.glb.png")
    assert np.array_equal(a[..., 3] > 0, b[..., 3] > 0)
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 1
