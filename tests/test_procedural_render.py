"""Each procedural pattern rendered on a sphere equals the numpy formula at the surface point of sampled pixels."""

import numpy as np
import pytest

from bumpkit.mesh.meshgen import uv_sphere
from bumpkit.maps.patterns import PATTERNS, evaluate

from render_helpers_course import gl_context, ortho_camera, pixel_rays, ray_cast

SIZE = (128, 128)


@pytest.fixture(scope="module")
def sphere():
    from bumpkit.render.gpumesh import GpuMesh

    ctx = gl_context()
    pos, nrm, uv, tri = uv_sphere(24, 48)
    return ctx, GpuMesh(ctx, pos, tri, normals=nrm, uvs=uv), pos, tri


def stable(pattern, v, eps):
    """True where the pattern does not change within eps of v (not on a pattern edge)."""
    c = evaluate(pattern, v)
    ok = np.ones(len(v), bool)
    for axis in range(3):
        for s in (-eps, eps):
            dv = v.copy()
            dv[:, axis] += s
            ok &= np.abs(evaluate(pattern, dv) - c).max(axis=1) < 1e-4
    return ok


@pytest.mark.parametrize("view", [(30.0, 25.0), (200.0, -40.0)])
@pytest.mark.parametrize("pattern", PATTERNS)
def test_pattern_matches_numpy(sphere, pattern, view):
    from bumpkit.render.pattern_pass import render_procedural
    from bumpkit.maps.colour import linear_to_srgb

    ctx, mesh, pos, tri = sphere
    camera = ortho_camera(*view)
    image = render_procedural(ctx, mesh, camera, SIZE, pattern)
    assert ctx.error == "GL_NO_ERROR"
    rng = np.random.default_rng(7)
    rows, cols = rng.integers(0, SIZE[1], 300), rng.integers(0, SIZE[0], 300)
    origins, dirs = pixel_rays(camera, SIZE, rows, cols)
    hits = ray_cast(pos, tri, origins, dirs)
    covered = image[rows, cols, 3] > 0.5
    hit = ~np.isnan(hits[:, 0])
    # coverage agrees with the ray cast except on a pixel or two straddling the silhouette
    assert np.count_nonzero(covered != hit) <= 3
    keep = hit & covered
    keep[keep] = stable(pattern, hits[keep].astype(np.float32), 0.01)  # 0.01 ~ half a pixel
    assert keep.sum() > 60
    expected = evaluate(pattern, hits[keep].astype(np.float32))
    got = linear_to_srgb(image[rows[keep], cols[keep], :3])
    err = np.abs(got - expected).max()
    assert err <= 1.5 / 255, f"{pattern}: max error {err * 255:.2f}/255"
    # the pattern really varies over the samples (the comparison cannot pass on a flat colour)
    assert len(np.unique(np.round(expected, 3), axis=0)) >= 2


def test_lit_pattern_is_base_colour_under_lambert(sphere):
    """Pipeline shading mode "procedural": sRGB-decoded pattern x (ambient + max(0, N.L)) with no specular."""
    from bumpkit.render.materials import Material
    from bumpkit.mesh.model import MeshArrays
    from bumpkit.render.pipeline import make_scene, render_scene
    from bumpkit.render.frame import Light
    from bumpkit.maps.colour import srgb_to_linear

    ctx, _, pos, tri = sphere
    from bumpkit.mesh.meshgen import uv_sphere

    p, n, uv, t = uv_sphere(24, 48)
    light = Light(direction=(0.2, 0.5, 0.8), color=(1, 1, 1), ambient=(0.05, 0.05, 0.05))
    scene = make_scene(ctx, MeshArrays(p, t, n, uv), Material(specular=0.0), light)
    camera = ortho_camera(40.0, 10.0)
    try:
        image = render_scene(scene, [camera], SIZE, shading="procedural", msaa=0,
                             shading_options={"pattern": "beachball"})[0]
    finally:
        scene.release()
    rng = np.random.default_rng(11)
    rows, cols = rng.integers(0, SIZE[1], 300), rng.integers(0, SIZE[0], 300)
    hits = ray_cast(pos, tri, *pixel_rays(camera, SIZE, rows, cols))
    keep = ~np.isnan(hits[:, 0]) & (image[rows, cols, 3] == 1.0)
    keep[keep] = stable("beachball", hits[keep].astype(np.float32), 0.01)
    v = hits[keep]
    nrm = v / np.linalg.norm(v, axis=1, keepdims=True)
    shade = 0.05 + np.maximum(0.0, nrm @ light.unit_direction())
    expected = srgb_to_linear(evaluate("beachball", v.astype(np.float32))) * shade[:, None]
    np.testing.assert_allclose(image[rows[keep], cols[keep], :3], expected, atol=0.02)


def test_center_option_in_the_render(sphere):
    from bumpkit.render.gpumesh import GpuMesh
    from bumpkit.render.pattern_pass import draw_procedural
    from bumpkit.render.frame import Light
    from bumpkit.render.targets import RenderTarget
    from bumpkit.maps.colour import linear_to_srgb
    from bumpkit.render.camera import Camera

    ctx, _, pos, tri = sphere
    shift = np.float32([0.0, 0.0, 2.0])
    from bumpkit.mesh.meshgen import uv_sphere

    p, n, uv, t = uv_sphere(24, 48)
    mesh = GpuMesh(ctx, p + shift, t, normals=n, uvs=uv)
    cam = ortho_camera(30.0, 25.0)
    # the same camera moved with the mesh, so the pixels line up with the unshifted render
    model_cam = Camera(cam.view @ _translate(-shift), cam.proj, cam.position + shift)
    target = RenderTarget(ctx, SIZE, "rgba32f")
    try:
        target.use()
        draw_procedural(ctx, mesh, model_cam, Light(), "star", center=True)
        image = target.read()
    finally:
        target.release()
        mesh.release()
    rng = np.random.default_rng(3)
    rows, cols = rng.integers(0, SIZE[1], 300), rng.integers(0, SIZE[0], 300)
    hits = ray_cast(pos, tri, *pixel_rays(cam, SIZE, rows, cols))
    keep = ~np.isnan(hits[:, 0]) & (image[rows, cols, 3] > 0.5)
    keep[keep] = stable("star", hits[keep].astype(np.float32), 0.01)
    assert keep.sum() > 60
    got = linear_to_srgb(image[rows[keep], cols[keep], :3])
    assert np.abs(got - evaluate("star", hits[keep].astype(np.float32))).max() <= 1.5 / 255


def _translate(t):
    m = np.eye(4, dtype=np.float32)
    m[:3, 3] = t
    return m
