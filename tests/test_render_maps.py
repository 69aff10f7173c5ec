"""Rendered image = computed image, on a flat quad seen square-on.

The quad fills the frame under an orthographic camera and every map has the
frame's resolution, so pixel (r, c) samples exactly texel (r, c) (row 0 = top)
and the CPU reference needs no filtering model. Each test states its tolerance:
+-2/255 per pixel for the lit terms (8-bit read-back rounding plus float
differences), 1% for alpha coverage.
"""

import numpy as np
import pytest

from bumpkit.mesh import meshgen
from bumpkit.conventions import GREEN_SIGN
from bumpkit.errors import InputError
from bumpkit.render.camera import Camera, look_at, orthographic
from bumpkit.render.materials import Material
from bumpkit.mesh.model import MeshArrays
from bumpkit.render.pipeline import make_scene, render_mesh, render_scene
from bumpkit.render.frame import Light
from bumpkit.maps.colour import linear_to_srgb, srgb_to_linear

N = 128
TOL = 2.0 / 255.0


def quad_arrays(uvs1=None):
    p, n, uv, t = meshgen.quad(2.0)
    tangents = np.tile(np.array([1, 0, 0, 1], np.float32), (len(p), 1))
    return MeshArrays(p, t, normals=n, uvs=uv, uvs1=uvs1, tangents=tangents)


def square_camera():
    view = look_at((0, 0, 5), (0, 0, 0), (0, 1, 0))
    return Camera(view, orthographic(-1, 1, -1, 1, 0.1, 10), np.array([0, 0, 5], np.float32))


def smooth_field(seed, shape=(N, N), octaves=4):
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:shape[0], 0:shape[1]] / shape[0]
    f = np.zeros(shape)
    for k in range(1, octaves + 1):
        a, b, ph = rng.normal(size=3)
        f += np.sin(2 * np.pi * k * (a * x + b * y) + ph) / k
    return (f - f.min()) / (f.max() - f.min())


def bumpy_normal_map(seed=1):
    """An 8-bit OpenGL-convention normal map with tilts up to ~50 degrees."""
    h = smooth_field(seed) * 12.0
    gy, gx = np.gradient(h)
    # image rows go down, tangent-space +Y goes up the image
    n = np.stack([-gx, gy, np.ones_like(h)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.round((n * 0.5 + 0.5) * 255).astype(np.uint8)


def numpy_diffuse(normal_map, light_dir, convention="opengl"):
    n = normal_map.astype(np.float64) / 255.0 * 2.0 - 1.0
    n[..., 1] *= GREEN_SIGN[convention]
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    L = np.asarray(light_dir, np.float64) / np.linalg.norm(light_dir)
    # quad frame: T = +X, B = +Y, N = +Z, so tangent space = world space
    return np.clip(n @ L, 0.0, None)


LIGHT = (0.5, -0.3, 0.8)


@pytest.mark.parametrize("convention", ["opengl", "directx"])
def test_normal_mapped_diffuse_equals_numpy(ctx, convention):
    nmap = bumpy_normal_map()
    material = Material(normal_map=nmap, normal_convention=convention)
    scene = make_scene(ctx, quad_arrays(), material, Light(LIGHT))
    try:
        diffuse = render_scene(scene, [square_camera()], (N, N), msaa=0, output="diffuse")[0][..., 0]
    finally:
        scene.release()
    expected = numpy_diffuse(nmap, LIGHT, convention)
    assert np.abs(diffuse - expected).max() <= TOL
    # and it is not the other convention's answer (the test can fail)
    other = numpy_diffuse(nmap, LIGHT, "directx" if convention == "opengl" else "opengl")
    assert np.abs(diffuse - other).max() > 0.1


def test_normal_mapped_colour_equals_numpy_lighting(ctx):
    """Full colour path: white base, no ambient/specular -> sRGB(diffuse) in 8-bit."""
    nmap = bumpy_normal_map(3)
    material = Material(base_color=(1, 1, 1, 1), normal_map=nmap, specular=0.0)
    image = render_mesh(quad_arrays(), material, light=Light(LIGHT, ambient=(0, 0, 0)),
                        cameras=[square_camera()], size=(N, N), msaa=0)[0]
    expected = linear_to_srgb(numpy_diffuse(nmap, LIGHT))
    got = image[..., 0].astype(np.float64) / 255.0
    assert np.abs(got - expected).max() <= TOL
    assert (image[..., 3] == 255).all()


def test_alpha_mask_coverage_equals_texel_share(ctx):
    alpha = np.round(smooth_field(7) * 255).astype(np.uint8)
    cutoff = 0.4
    material = Material(alpha_map=alpha, alpha_mode="mask", alpha_cutoff=cutoff)
    image = render_mesh(quad_arrays(), material, cameras=[square_camera()], size=(N, N), msaa=0)[0]
    coverage = (image[..., 3] > 0).mean()
    expected = (alpha / 255.0 >= cutoff).mean()
    assert 0.2 < expected < 0.8
    assert abs(coverage - expected) <= 0.01
    # the pixels kept are the texels kept (orientation too), not just as many of them
    assert ((image[..., 3] > 0) == (alpha / 255.0 >= cutoff)).mean() > 0.99


def test_alpha_blend_output_alpha_equals_map(ctx):
    alpha = np.round(smooth_field(8) * 255).astype(np.uint8)
    material = Material(base_color=(1, 0.5, 0.25, 1), alpha_map=alpha, alpha_mode="blend", specular=0.0)
    image = render_mesh(quad_arrays(), material, light=Light(LIGHT, color=(0, 0, 0), ambient=(1, 1, 1)),
                        cameras=[square_camera()], size=(N, N), msaa=0)[0]
    assert np.abs(image[..., 3].astype(int) - alpha).max() <= 1
    visible = alpha > 8  # straight colour is well defined where there is some opacity
    expected = np.round(linear_to_srgb(np.array([1, 0.5, 0.25])) * 255)
    assert np.abs(image[visible][:, :3].astype(int) - expected).max() <= 2


def test_emissive_only_render_equals_emissive_texture(ctx):
    rng = np.random.default_rng(5)
    emissive = rng.integers(0, 256, size=(N, N, 3), dtype=np.uint8)
    emissive[: N // 2, : N // 2] = (255, 0, 0)  # a red top-left quadrant pins orientation
    material = Material(base_color=(0, 0, 0, 1), emissive_map=emissive, emissive=(1, 1, 1), specular=0.0)
    image = render_mesh(quad_arrays(), material, light=Light(LIGHT, color=(0, 0, 0), ambient=(0, 0, 0)),
                        cameras=[square_camera()], size=(N, N), msaa=0)[0]
    assert np.abs(image[..., :3].astype(int) - emissive).max() <= 1
    assert tuple(image[0, 0, :3]) == (255, 0, 0)


def test_emissive_is_added_after_lighting(ctx):
    emissive = np.full((N, N, 3), 64, np.uint8)
    base = Material(base_color=(0.5, 0.5, 0.5, 1), specular=0.0)
    light = Light((0, 0, 1), ambient=(0, 0, 0))
    lit = render_mesh(quad_arrays(), base, light=light, cameras=[square_camera()], size=(N, N), msaa=0)[0]
    both = render_mesh(quad_arrays(), base.with_(emissive_map=emissive, emissive=(1, 1, 1)), light=light,
                       cameras=[square_camera()], size=(N, N), msaa=0)[0]
    expected = linear_to_srgb(0.5 + srgb_to_linear(64 / 255.0))
    assert np.abs(both[..., 0] / 255.0 - expected).max() <= TOL
    assert np.abs(lit[..., 0] / 255.0 - linear_to_srgb(0.5)).max() <= TOL


@pytest.mark.parametrize("strength", [1.0, 0.5])
def test_occlusion_darkens_the_ambient_light_only(ctx, strength):
    """glTF occlusionTexture: colour = base x (ambient x (1 + strength (ao - 1)) + direct)."""
    ao = np.round(smooth_field(4) * 255).astype(np.uint8)
    ao[: N // 2, : N // 2] = 0  # a black top-left quadrant pins orientation
    base = Material(base_color=(0.6, 0.6, 0.6, 1), specular=0.0)
    light = Light((0, 0, 1), color=(0.3, 0.3, 0.3), ambient=(0.5, 0.5, 0.5))
    image = render_mesh(quad_arrays(), base.with_(occlusion_map=ao, occlusion_strength=strength), light=light,
                        cameras=[square_camera()], size=(N, N), msaa=0)[0]
    occlusion = 1.0 + strength * (ao / 255.0 - 1.0)
    expected = linear_to_srgb(0.6 * (0.5 * occlusion + 0.3))
    assert np.abs(image[..., 0] / 255.0 - expected).max() <= TOL
    # the direct light is untouched: with no ambient the map changes nothing
    dark = Light((0, 0, 1), color=(0.3, 0.3, 0.3), ambient=(0, 0, 0))
    plain = render_mesh(quad_arrays(), base, light=dark, cameras=[square_camera()], size=(N, N), msaa=0)[0]
    with_ao = render_mesh(quad_arrays(), base.with_(occlusion_map=ao), light=dark, cameras=[square_camera()],
                          size=(N, N), msaa=0)[0]
    assert np.array_equal(plain, with_ao)


def test_lightmap_render_equals_base_times_lightmap(ctx):
    rng = np.random.default_rng(9)
    base = rng.integers(0, 256, size=(N, N, 3), dtype=np.uint8)
    lightmap = np.round(np.stack([smooth_field(s) for s in (1, 2, 3)], -1) * 255).astype(np.uint8)
    # TEXCOORD_1 rotated 180 degrees against TEXCOORD_0: the light map must use the second set
    arrays = quad_arrays()
    arrays.uvs1 = 1.0 - arrays.uvs
    material = Material(base_color=(1, 1, 1, 1), base_map=base, lightmap=lightmap, specular=0.0)
    image = render_mesh(arrays, material, cameras=[square_camera()], size=(N, N), msaa=0)[0]
    expected = linear_to_srgb(srgb_to_linear(base / 255.0) * (lightmap[::-1, ::-1] / 255.0))
    assert np.abs(image[..., :3] / 255.0 - expected).max() <= TOL
    wrong = linear_to_srgb(srgb_to_linear(base / 255.0) * (lightmap / 255.0))
    assert np.abs(image[..., :3] / 255.0 - wrong).max() > 0.2


def test_bad_maps_are_clear_errors(ctx):
    arrays = quad_arrays()
    cam = [square_camera()]
    cases = [
        (Material(normal_map=np.zeros((8, 8), np.uint8)), "3 channels"),
        (Material(gloss_map=np.zeros((8, 8), np.int32)), "unsupported pixel type"),
        (Material(emissive_map=np.zeros((8, 8, 5), np.uint8)), "expected an"),
        (Material(alpha_map=np.zeros((0, 8), np.uint8)), "size"),
        (Material(height_map=np.full((8, 8), np.nan, np.float32)), "NaN"),
        (Material(alpha_mode="clip"), "alpha mode"),
    ]
    for material, message in cases:
        with pytest.raises(InputError, match=message):
            render_mesh(arrays, material, cameras=cam, size=(16, 16))


def test_mesh_without_uvs_or_tangents_is_a_clear_error(ctx):
    arrays = quad_arrays()
    no_uv = MeshArrays(arrays.positions, arrays.triangles, normals=arrays.normals)
    with pytest.raises(InputError, match="no texture coordinates"):
        render_mesh(no_uv, Material(normal_map=bumpy_normal_map()), cameras=[square_camera()], size=(16, 16))
    with pytest.raises(InputError, match="lightmap UVs"):
        render_mesh(arrays, Material(lightmap=np.zeros((4, 4), np.uint8)), cameras=[square_camera()],
                    size=(16, 16))
    # no maps: UVs are not needed and the mesh renders
    image = render_mesh(no_uv, Material(), cameras=[square_camera()], size=(16, 16))[0]
    assert (image[..., 3] == 255).all()


def test_double_sided_and_back_face_culling(ctx):
    """glTF doubleSided: false culls back faces; true lights them with the reversed normal."""
    behind = Camera(look_at((0, 0, -5), (0, 0, 0)), orthographic(-1, 1, -1, 1, 0.1, 10),
                    np.array([0, 0, -5], np.float32))
    results = {}
    for double_sided in (False, True):
        scene = make_scene(ctx, quad_arrays(), Material(double_sided=double_sided))
        try:
            results[double_sided] = render_scene(scene, [behind], (16, 16), msaa=0, output="normal")[0]
        finally:
            scene.release()
    assert (results[False][..., 3] == 0).all()
    assert (results[True][..., 3] == 1).all()
    np.testing.assert_allclose(results[True][..., :3], np.broadcast_to([0, 0, -1], (16, 16, 3)), atol=1e-6)
