"""Per-map UV sets and KHR_texture_transform in every pass, on GLBs written with pygltflib.

Each file is checked by the Khronos validator. Ground truth: the same texture on the other
UV set with the sets swapped (the same pixels), the transform baked into the UVs by numpy
(the same pixels), and for a rotated normal map the render of the same relief with the
rotation baked into the UVs and the tangents made from them.
"""

from __future__ import annotations

import numpy as np
import pygltflib
import pytest

from bumpkit.cli import main
from bumpkit.io.images import encode_png, read_image
from bumpkit.io.gltf_write import write_glb as bumpkit_write_glb
from bumpkit.io.meshio import load_mesh
from bumpkit.mesh import meshgen
from bumpkit.mesh.model import FileMaterial, MeshArrays, Primitive
from bumpkit.mesh.tangents.primitive import primitive_tangents
from bumpkit.render.camera import Camera, look_at, orthographic
from bumpkit.render.gltfmaterial import material_for_primitive, texture_transform_matrix
from bumpkit.render.materials import normal_uv_frame
from bumpkit.render.pipeline import render_mesh
from bumpkit.render.prepare import prepare_primitive

from gltf_validator import assert_valid, validate_many

#: the validator's warning for a normal map without TANGENT; these files leave the tangents to
#: the renderer (MikkTSpace, as glTF specifies), which is what the tests check
GENERATED_TANGENTS = "MESH_PRIMITIVE_GENERATED_TANGENT_SPACE"


def assert_valid_without_tangents(*paths):
    for report in validate_many(paths):
        bad = [m for m in report["messages"] if m["severity"] <= 1 and m["code"] != GENERATED_TANGENTS]
        assert report["numErrors"] == 0 and not bad, f"{report['path']}: {bad}"
        assert GENERATED_TANGENTS in {m["code"] for m in report["messages"]}

N = 48  # render size

# a quad over the frame, normal +Z; internal (v-up) UV layouts
POSITIONS = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
NORMALS = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
TRIANGLES = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
PLAIN = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)  # u along +X, v along +Y
OTHER = np.array([[0.25, 0.0], [0.25, 1.0], [0.75, 1.0], [0.75, 0.0]], np.float32)  # u along Y, v along X


@pytest.fixture(autouse=True)
def gl(ctx):
    yield


def checker(n=8, cells=4):
    y, x = np.mgrid[:n, :n] * cells // n
    img = np.where(((x + y) % 2)[..., None] == 0, [230, 40, 20], [20, 60, 240]).astype(np.uint8)
    img[0, 0] = (250, 250, 0)  # one odd texel: a mirror or rotation would move it
    return img


def camera():
    return Camera(look_at((0, 0, 5), (0, 0, 0)), orthographic(-1, 1, -1, 1, 0.1, 10),
                  np.array([0, 0, 5], np.float32))


def write_glb(path, uv0, uv1, material: dict, images: list[np.ndarray], *, extensions=()):
    """A one-quad GLB: TEXCOORD_0 = uv0, TEXCOORD_1 = uv1 (internal v-up, stored v-down)."""
    arrays = [POSITIONS, NORMALS]
    if uv0 is not None:
        arrays.append(np.column_stack([uv0[:, 0], 1.0 - uv0[:, 1]]).astype(np.float32))
    if uv1 is not None:
        arrays.append(np.column_stack([uv1[:, 0], 1.0 - uv1[:, 1]]).astype(np.float32))
    blob = b""
    views, accessors = [], []
    for a in arrays:
        views.append(pygltflib.BufferView(buffer=0, byteOffset=len(blob), byteLength=a.nbytes,
                                          target=pygltflib.ARRAY_BUFFER))
        accessors.append(pygltflib.Accessor(bufferView=len(views) - 1, componentType=pygltflib.FLOAT,
                                            count=len(a), type="VEC3" if a.shape[1] == 3 else "VEC2",
                                            min=a.min(0).tolist() if a is POSITIONS else None,
                                            max=a.max(0).tolist() if a is POSITIONS else None))
        blob += a.tobytes()
    idx = TRIANGLES.astype(np.uint16).tobytes()
    views.append(pygltflib.BufferView(buffer=0, byteOffset=len(blob), byteLength=len(idx),
                                      target=pygltflib.ELEMENT_ARRAY_BUFFER))
    accessors.append(pygltflib.Accessor(bufferView=len(views) - 1, componentType=pygltflib.UNSIGNED_SHORT,
                                        count=TRIANGLES.size, type="SCALAR"))
    blob += idx + b"\0" * (-len(idx) % 4)
    index_accessor = len(accessors) - 1
    gl_images = []
    for img in images:
        png = encode_png(img)
        views.append(pygltflib.BufferView(buffer=0, byteOffset=len(blob), byteLength=len(png)))
        gl_images.append(pygltflib.Image(bufferView=len(views) - 1, mimeType="image/png"))
        blob += png + b"\0" * (-len(png) % 4)
    attrs = {"POSITION": 0, "NORMAL": 1}
    k = 2
    if uv0 is not None:
        attrs["TEXCOORD_0"] = k
        k += 1
    if uv1 is not None:
        attrs["TEXCOORD_1"] = k
    doc = pygltflib.GLTF2(
        asset=pygltflib.Asset(version="2.0"), scene=0, scenes=[pygltflib.Scene(nodes=[0])],
        nodes=[pygltflib.Node(mesh=0)],
        meshes=[pygltflib.Mesh(primitives=[pygltflib.Primitive(attributes=pygltflib.Attributes(**attrs),
                                                               indices=index_accessor, material=0)])],
        materials=[pygltflib.Material(**material)], textures=[pygltflib.Texture(source=i) for i in range(len(images))],
        images=gl_images, accessors=accessors, bufferViews=views, buffers=[pygltflib.Buffer(byteLength=len(blob))],
        extensionsUsed=list(extensions))
    doc.set_binary_blob(blob)
    doc.save_binary(str(path))
    return path


def base_material(tex_coord=0, ext=None, **extra):
    info = {"index": 0, "texCoord": tex_coord}
    if ext is not None:
        info["extensions"] = {"KHR_texture_transform": ext}
    return {"pbrMetallicRoughness": {"baseColorTexture": info, "metallicFactor": 0.0, "roughnessFactor": 1.0},
            "doubleSided": True, **extra}


def draw(path, **kwargs):
    mesh = load_mesh(path)
    prim = mesh.primitives[0]
    material = material_for_primitive(mesh, prim).with_(specular=0.0)
    return render_mesh(mesh, material, cameras=[camera()], size=(N, N), msaa=0, **kwargs)[0]


@pytest.mark.parametrize("shading", ["standard", "cel"])
def test_checker_on_texcoord1_equals_texcoord0_with_the_sets_swapped(tmp_path, shading):
    a = write_glb(tmp_path / "uv1.glb", PLAIN, OTHER, base_material(1), [checker()])
    b = write_glb(tmp_path / "uv0.glb", OTHER, PLAIN, base_material(0), [checker()])
    c = write_glb(tmp_path / "wrong.glb", OTHER, PLAIN, base_material(1), [checker()])
    assert_valid(a, b, c)
    img_a, img_b, img_c = (draw(p, shading=shading) for p in (a, b, c))
    assert img_a[..., 3].min() == 255
    assert np.abs(img_a.astype(int) - img_b.astype(int)).max() <= 1
    # the other layout really is another picture (the test can fail)
    assert np.abs(img_a.astype(int) - img_c.astype(int)).mean() > 20


@pytest.mark.parametrize("ext", [{"offset": [0.25, 0.125]}, {"rotation": 0.7}, {"scale": [2.0, 0.5]},
                                 {"offset": [0.1, -0.3], "rotation": -2.0, "scale": [1.5, 3.0], "texCoord": 1}],
                         ids=["offset", "rotation", "scale", "all+texCoord"])
def test_texture_transform_equals_the_transform_baked_into_the_uvs(tmp_path, ext):
    """The extension's maths (glTF v-down, T R S) applied by numpy to the file's UVs gives the
    same pixels as the renderer's transform."""
    src = write_glb(tmp_path / "t.glb", PLAIN, OTHER, base_material(0, ext), [checker(16)],
                    extensions=["KHR_texture_transform"])
    uv = OTHER if ext.get("texCoord") == 1 else PLAIN
    g = np.column_stack([uv[:, 0], 1.0 - uv[:, 1], np.ones(4)])  # glTF's UVs of the file
    c, s = np.cos(ext.get("rotation", 0.0)), np.sin(ext.get("rotation", 0.0))
    ox, oy = ext.get("offset", (0, 0))
    sx, sy = ext.get("scale", (1, 1))
    m = np.array([[1, 0, ox], [0, 1, oy], [0, 0, 1]]) @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) \
        @ np.diag([sx, sy, 1.0])  # KHR_texture_transform's GLSL, row-major here
    t = g @ m.T
    baked = write_glb(tmp_path / "baked.glb", np.column_stack([t[:, 0], 1.0 - t[:, 1]]), None,
                      base_material(0), [checker(16)])
    assert_valid(src, baked)
    a, b = draw(src), draw(baked)
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 1
    untransformed = draw(write_glb(tmp_path / "plain.glb", uv, None, base_material(0), [checker(16)]))
    assert np.abs(a.astype(int) - untransformed.astype(int)).mean() > 10


def test_the_internal_matrix_is_the_flipped_extension_matrix():
    ext = {"offset": [0.3, -0.2], "rotation": 0.9, "scale": [1.7, 0.4]}
    m = texture_transform_matrix(ext)
    rng = np.random.default_rng(1)
    uv = rng.uniform(-1, 2, (20, 2))
    c, s = np.cos(0.9), np.sin(0.9)
    g = np.column_stack([uv[:, 0], 1 - uv[:, 1]])  # internal -> glTF
    g = g * [1.7, 0.4]
    g = np.column_stack([c * g[:, 0] - s * g[:, 1], s * g[:, 0] + c * g[:, 1]]) + [0.3, -0.2]
    want = np.column_stack([g[:, 0], 1 - g[:, 1]])  # glTF -> internal
    got = (np.column_stack([uv, np.ones(20)]) @ m.T)[:, :2]
    assert np.allclose(got, want)


def test_normal_uv_frame_is_the_transposed_rotation_and_ignores_scale():
    for r in (0.0, 0.5, -2.0):
        f = normal_uv_frame(texture_transform_matrix({"rotation": r, "scale": [3.0, 3.0], "offset": [0.2, 0.1]}))
        # internal UVs are v-up, so glTF's counter-clockwise rotation by r turns by -r here
        c, s = np.cos(-r), np.sin(-r)
        assert np.allclose(f, np.array([[c, -s], [s, c]]).T, atol=1e-6)
    assert np.allclose(normal_uv_frame(None), np.eye(2))
    assert np.allclose(normal_uv_frame(texture_transform_matrix({"scale": [2.0, 0.5]})), np.eye(2))


def tilted_normal_map(n=8):
    """A constant tangent-space normal leaning towards +u (the texture's +x), OpenGL encoding."""
    v = np.array([0.5, 0.2, 0.84])
    v /= np.linalg.norm(v)
    return np.tile(np.round((v * 0.5 + 0.5) * 255).astype(np.uint8), (n, n, 1))


def normal_material(tex_coord=0, ext=None):
    info = {"index": 0, "texCoord": tex_coord}
    if ext is not None:
        info["extensions"] = {"KHR_texture_transform": ext}
    return {"pbrMetallicRoughness": {"metallicFactor": 0.0}, "normalTexture": info}


def test_a_rotated_normal_texture_is_lit_as_the_rotation_baked_into_uvs_and_tangents(tmp_path):
    r = 1.1
    src = write_glb(tmp_path / "rot.glb", PLAIN, None, normal_material(0, {"rotation": r}), [tilted_normal_map()],
                    extensions=["KHR_texture_transform"])
    g = np.column_stack([PLAIN[:, 0], 1 - PLAIN[:, 1]])
    c, s = np.cos(r), np.sin(r)
    t = np.column_stack([c * g[:, 0] - s * g[:, 1], s * g[:, 0] + c * g[:, 1]])
    baked = write_glb(tmp_path / "baked.glb", np.column_stack([t[:, 0], 1 - t[:, 1]]), None, normal_material(0),
                      [tilted_normal_map()])
    assert_valid_without_tangents(src, baked)
    with pytest.warns(UserWarning, match="rotates the normal texture by 63.0 deg"):
        a = draw(src, output="normal", encoding="linear")
    b = draw(baked, output="normal", encoding="linear")  # tangents by MikkTSpace from the baked UVs
    assert np.abs(a[..., :3] - b[..., :3]).max() < 2e-3
    # the relief really leans another way than the unrotated map's
    plain = draw(write_glb(tmp_path / "plain.glb", PLAIN, None, normal_material(0), [tilted_normal_map()]),
                 output="normal", encoding="linear")
    assert np.abs(a[..., :2] - plain[..., :2]).max() > 0.2


def test_tangents_for_a_normal_texture_on_texcoord1_come_from_that_set(tmp_path):
    path = write_glb(tmp_path / "n1.glb", PLAIN, OTHER, normal_material(1), [tilted_normal_map()])
    assert_valid_without_tangents(path)
    mesh = load_mesh(path)
    prim = mesh.primitives[0]
    material = material_for_primitive(mesh, prim)
    assert material.uv_set("normal_map") == 1
    arrays, notices = prepare_primitive(prim, material)
    assert any("tangents" in line for line in notices)
    # OTHER: u runs along +Y, v along +X (mirrored), so T = +Y, w = -1 per MikkTSpace
    assert np.allclose(arrays.tangents[:, :3], [0, 1, 0], atol=1e-6)
    assert np.allclose(arrays.tangents[:, 3], -1)
    want, _ = primitive_tangents(prim, uv_set=1, allow_unwrap=False)
    assert np.allclose(arrays.tangents, want.tangents)
    # lit as the same map on TEXCOORD_0 with the sets swapped
    swapped = write_glb(tmp_path / "n0.glb", OTHER, PLAIN, normal_material(0), [tilted_normal_map()])
    a, b = draw(path, output="normal", encoding="linear"), draw(swapped, output="normal", encoding="linear")
    assert np.abs(a - b).max() < 2e-3


def test_displacement_pass_samples_the_base_map_on_its_own_set(tmp_path):
    height = np.full((8, 8), 0.5, np.float32)
    imgs = []
    for uv0, uv1, tex in ((PLAIN, OTHER, 1), (OTHER, PLAIN, 0)):
        path = write_glb(tmp_path / f"d{tex}.glb", uv0, uv1, base_material(tex), [checker()])
        mesh = load_mesh(path)
        prim = mesh.primitives[0]
        material = material_for_primitive(mesh, prim).with_(specular=0.0, height_map=height, displace_scale=0.01)
        arrays = MeshArrays(prim.positions, prim.triangles, normals=prim.normals, uvs=prim.uvs, uvs1=prim.uvs1)
        imgs.append(render_mesh(arrays, material, cameras=[camera()], size=(N, N), msaa=0)[0])
    assert np.abs(imgs[0].astype(int) - imgs[1].astype(int)).max() <= 1


def test_render_cli_prints_the_rotated_normal_texture_warning(tmp_path, capsys):
    src = write_glb(tmp_path / "rot.glb", PLAIN, None, normal_material(0, {"rotation": 0.5}), [tilted_normal_map()],
                    extensions=["KHR_texture_transform"])
    assert main(["render", str(src), "--size", "32", "-o", str(tmp_path / "r.png")]) == 0
    err = capsys.readouterr().err
    assert "bumpkit: warning: " in err and "rotates the normal texture by 28.6 deg" in err
    plain = write_glb(tmp_path / "plain.glb", PLAIN, None, normal_material(0, {"offset": [0.5, 0.0]}),
                      [tilted_normal_map()], extensions=["KHR_texture_transform"])
    assert main(["render", str(plain), "--size", "32", "-o", str(tmp_path / "p.png")]) == 0
    assert "rotates" not in capsys.readouterr().err


def test_unwrap_of_a_textured_glb_renders_like_the_original(tmp_path, capsys):
    """bumpkit unwrap moves the file's UVs (and the texture painted on them) to TEXCOORD_1;
    render draws the same texture on the same surface, lit."""
    p, n, uv, t = meshgen.uv_sphere(12, 24)
    prim = Primitive(p, t, normals=n, uvs=uv,
                     material=FileMaterial(base_color_texture=encode_png(checker(32, 8))))
    src = bumpkit_write_glb(tmp_path / "m.glb", [prim])
    assert main(["unwrap", str(src), "-o", str(tmp_path / "u.glb")]) == 0
    assert_valid(src, tmp_path / "u.glb")
    mesh = load_mesh(tmp_path / "u.glb")
    assert material_for_primitive(mesh, mesh.primitives[0]).uv_set("base_map") == 1
    for name in ("m.glb", "u.glb"):
        assert main(["render", str(tmp_path / name), "--size", "96", "-o", str(tmp_path / f"{name}.png")]) == 0
    a = read_image(tmp_path / "m.glb.png").astype(float)
    b = read_image(tmp_path / "u.glb.png").astype(float)
    assert np.array_equal(a[..., 3] > 0, b[..., 3] > 0)
    cover = a[..., 3] > 0
    diff = np.abs(a - b)[cover][:, :3]
    # the same texture on the same surface: the welded, re-split vertices interpolate alike
    assert diff.mean() < 2.0
    assert a[cover][:, :3].std(axis=0).min() > 20  # the checker shows (a lost texture would differ)
