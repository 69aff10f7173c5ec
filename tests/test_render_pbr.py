"""The pbr look against analytic truth: white furnaces, Fresnel at grazing angles, metal vs dielectric.

A white furnace (a sphere in an environment of radiance 1 from every direction) must
reflect 1: for a rough white dielectric, diffuse + specular with the multiple-scattering
compensation of lib_pbr.glsl (within a few percent; the sample viewer's formula
leaves 1 + 2 FmsEms), and exactly for a white metal (Ess + Ems = 1).
"""

from __future__ import annotations

import numpy as np
import pytest

from bumpkit.errors import InputError
from bumpkit.mesh import meshgen
from bumpkit.mesh.model import MeshArrays
from bumpkit.render import ibl
from bumpkit.render.environment import Environment, default_environment, uniform_environment
from bumpkit.render.materials import Material
from bumpkit.render.pbr_render import render_pbr
from bumpkit.render.pipeline import cameras_for, make_scene, render_scene
from bumpkit.render.tonemap import aces_hill, auto_exposure, display_frame, pbr_neutral

SIZE = (96, 96)


@pytest.fixture(autouse=True)
def gl(ctx):
    yield


@pytest.fixture(scope="module")
def sphere():
    p, n, uv, t = meshgen.uv_sphere(48, 96)
    return MeshArrays(p, t, normals=n, uvs=uv)


def _linear(sphere, material, environment, **kwargs):
    kwargs.setdefault("views", ["front"])
    result = render_pbr(sphere, material, environment=environment, tonemap="none", exposure=0.0,
                        size=SIZE, encoding="linear", msaa=0, **kwargs)
    image = result.images[0]
    return image[..., :3], image[..., 3] > 0.999


@pytest.mark.parametrize("roughness", [1.0, 0.5])
def test_white_furnace_dielectric(sphere, roughness):
    rgb, covered = _linear(sphere, Material(base_color=(1, 1, 1, 1), gloss=1 - roughness, metallic=0.0),
                           uniform_environment((1.0, 1.0, 1.0)))
    assert covered.mean() > 0.3
    values = rgb[covered]
    assert abs(values.mean() - 1.0) < 0.02 and np.abs(values - 1.0).max() < 0.04


@pytest.mark.parametrize("roughness", [1.0, 0.3])
def test_white_furnace_metal(sphere, roughness):
    rgb, covered = _linear(sphere, Material(base_color=(1, 1, 1, 1), gloss=1 - roughness, metallic=1.0),
                           uniform_environment((2.0, 2.0, 2.0)))
    assert np.abs(rgb[covered] - 2.0).max() < 0.02  # radiance 2 in, 2 out


def _n_dot_v(camera, size):
    """Per pixel: n.v on the unit sphere at the origin (NaN off the sphere), row 0 = top."""
    w, h = size
    inv = np.linalg.inv(np.asarray(camera.proj, np.float64) @ np.asarray(camera.view, np.float64))
    x = (np.arange(w) + 0.5) / w * 2 - 1
    y = 1 - (np.arange(h) + 0.5) / h * 2
    xx, yy = np.meshgrid(x, y)
    far = np.stack([xx, yy, np.ones_like(xx), np.ones_like(xx)], -1) @ inv.T
    far = far[..., :3] / far[..., 3:]
    eye = np.asarray(camera.position, np.float64)
    d = far - eye
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    b = d @ eye
    disc = b * b - (eye @ eye - 1.0)
    t = -b - np.sqrt(np.where(disc > 0, disc, np.nan))
    n = eye + t[..., None] * d
    return np.sum(n * -d, axis=-1)


def test_fresnel_at_grazing_angles_matches_the_cpu_formula(sphere):
    # black mirror dielectric: all that is seen is the specular term, k_S A + B (the viewer's
    # roughness-dependent Schlick Fresnel through the split-sum LUT) times the radiance 1
    rgb, covered = _linear(sphere, Material(base_color=(0, 0, 0, 1), gloss=1.0, metallic=0.0),
                           uniform_environment())
    camera = cameras_for(sphere_bounds(sphere), ["front"], SIZE)[0]
    nv = _n_dot_v(camera, SIZE)
    inside = covered & (nv > 0.08)
    lut = ibl.brdf_lut()
    a, b = np.interp(nv[inside], (np.arange(64) + 0.5) / 64, lut[0, :, 0]), \
        np.interp(nv[inside], (np.arange(64) + 0.5) / 64, lut[0, :, 1])
    schlick = 0.04 + 0.96 * (1 - nv[inside]) ** 5
    expected = schlick * a + b
    got = rgb[inside][:, 0]
    assert np.abs(got - expected).max() < 0.03
    grazing = nv[inside] < 0.2
    assert grazing.sum() > 20 and got[grazing].mean() > 0.3  # Fresnel rises towards grazing
    head_on = nv[inside] > 0.95
    assert abs(got[head_on].mean() - 0.04) < 0.005  # F0 of ior 1.5 at normal incidence


def sphere_bounds(sphere):
    return np.stack([sphere.positions.min(0), sphere.positions.max(0)])


def test_metal_tints_its_reflection_a_dielectric_does_not(sphere):
    env = default_environment()
    red = (1.0, 0.02, 0.02, 1.0)
    metal, cm = _linear(sphere, Material(base_color=red, gloss=0.7, metallic=1.0), env)
    plastic, cp = _linear(sphere, Material(base_color=red, gloss=0.7, metallic=0.0), env)

    def highlight(rgb, covered):
        lum = rgb[..., 0] + rgb[..., 1] + rgb[..., 2]
        top = covered & (lum >= np.percentile(lum[covered], 99))
        return rgb[top].mean(axis=0)

    m, p = highlight(metal, cm), highlight(plastic, cp)
    assert m[1] / m[0] < 0.1  # the metal's highlight is its own colour (F0 = base colour)
    assert p[1] / p[0] > 0.3  # the dielectric's is the light's (F0 = 0.04, achromatic)
    # a dielectric's body is lit diffusely: its darkest lit pixels are red, the metal's darker
    assert np.median(plastic[cp][:, 0]) > np.median(metal[cm][:, 0]) * 0.5


def test_metallic_map_multiplies_the_factor(sphere):
    # glTF: metallic = metallicFactor x the texture's blue channel (decoded to metallic_map)
    env = default_environment()
    red = (1.0, 0.02, 0.02, 1.0)
    plastic, covered = _linear(sphere, Material(base_color=red, gloss=0.7, metallic=0.0), env)
    mapped, _ = _linear(sphere, Material(base_color=red, gloss=0.7, metallic=1.0,
                                         metallic_map=np.zeros((4, 4), np.float32)), env)
    assert np.abs(mapped[covered] - plastic[covered]).max() < 1e-4


def test_prefilter_keeps_a_uniform_environment_and_caches(tmp_path):
    env = uniform_environment((0.5, 1.0, 2.0), size=(32, 16))
    first = ibl.prefilter(env.radiance, cache_dir=tmp_path)
    for level in first.specular + [first.irradiance]:
        assert np.allclose(level, (0.5, 1.0, 2.0), rtol=1e-5)
    files = list(tmp_path.glob("ibl-*.npz"))
    assert len(files) == 1
    again = ibl.prefilter(env.radiance, cache_dir=tmp_path)
    assert np.array_equal(again.lut, first.lut) and len(again.specular) == len(first.specular)


def test_prefilter_blurs_with_roughness():
    # a bright spot spreads over more of the sphere at each rougher level, energy kept
    radiance = np.full((32, 64, 3), 0.1, np.float32)
    radiance[10:12, 30:32] = 50.0
    pre = ibl.prefilter(radiance)
    spread = [float((lvl[..., 0] > 0.2).mean()) for lvl in pre.specular]
    assert all(b >= a for a, b in zip(spread, spread[1:])) and spread[-1] > 3 * spread[0]


def test_brdf_lut_limits():
    lut = ibl.brdf_lut(32, 256)
    # a mirror (roughness -> 0): A + B = 1, B = (1 - n.v)^5
    nv = (np.arange(32) + 0.5) / 32
    assert np.allclose(lut[0, :, 0] + lut[0, :, 1], 1.0, atol=0.02)
    assert np.allclose(lut[0, :, 1], (1 - nv) ** 5, atol=0.02)
    # A + B is the directional albedo E(v) = integral of D Vis n.l over the hemisphere (F = 1):
    # brute force on a fine grid of directions, at n.v and roughness of one texel
    i, j = 12, 22  # n.v = 0.39, roughness = 0.70
    nv_i, alpha = nv[i], nv[j] ** 2
    theta, phi = np.meshgrid((np.arange(400) + 0.5) * (np.pi / 2) / 400, (np.arange(800) + 0.5) * 2 * np.pi / 800)
    ldir = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1)
    v = np.array([np.sqrt(1 - nv_i ** 2), 0.0, nv_i])
    h = ldir + v
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    nh = h[..., 2]
    d = alpha ** 2 / (np.pi * (nh ** 2 * (alpha ** 2 - 1) + 1) ** 2)
    nl = ldir[..., 2]
    e = np.sum(d * ibl.visibility_ggx(nl, nv_i, alpha) * nl * np.sin(theta)) * (np.pi / 2 / 400) * (2 * np.pi / 800)
    assert abs(lut[j, i].sum() - e) < 0.02


def test_tonemaps():
    grey = np.array([[0.5, 0.5, 0.5]], np.float32)
    assert np.allclose(pbr_neutral(grey), 0.46, atol=1e-6)  # below the compression: x - 0.04
    ramp = np.linspace(0, 100, 200, dtype=np.float32)[:, None].repeat(3, 1)
    for op in (pbr_neutral, aces_hill):
        out = op(ramp)[:, 0]
        assert (np.diff(out) >= -1e-6).all() and out[0] < 0.01 and 0.97 < out[-1] <= 1.0
    frame = np.ones((4, 4, 4), np.float32)
    frame[..., :3] = 4.0
    assert auto_exposure([frame]) == pytest.approx(-2.0)


def test_environment_checks():
    with pytest.raises(InputError, match="NaN|finite"):
        Environment(np.full((8, 16, 3), np.nan, np.float32))
    with pytest.raises(InputError, match="equirectangular"):
        Environment(np.ones((16, 16, 3), np.float32))


def test_integer_maps_render_as_the_values_they_stand_for(sphere):
    # an 8-bit gloss/metallic map (what glTF files hold, uploaded as one 8-bit channel) and
    # the same values as float maps give the same picture
    env = default_environment()
    ramp = np.tile(np.arange(0, 256, 4, dtype=np.uint8), (64, 1))
    as_float = ramp.astype(np.float32) / 255.0
    common = dict(base_color=(0.9, 0.5, 0.2, 1.0), gloss=1.0, metallic=1.0)
    small, covered = _linear(sphere, Material(gloss_map=ramp, metallic_map=ramp.T.copy(), **common), env)
    exact, _ = _linear(sphere, Material(gloss_map=as_float, metallic_map=as_float.T.copy(), **common), env)
    assert covered.mean() > 0.3
    assert np.abs(small[covered] - exact[covered]).max() < 0.01


def test_a_map_only_another_look_reads_is_not_uploaded(ctx, sphere):
    material = Material(base_color=(1, 1, 1, 1), metallic=1.0, metallic_map=np.zeros((4, 4), np.uint8),
                        gloss_map=np.full((4, 4), 128, np.uint8))
    scene = make_scene(ctx, sphere, material)
    try:
        camera = cameras_for(sphere_bounds(sphere), ["front"], SIZE)
        render_scene(scene, camera, SIZE, msaa=0)
        assert set(scene.textures.textures) == {"u_gloss_map"}  # the standard look has no metallic
        render_scene(scene, camera, SIZE, msaa=0, shading="pbr", shading_options={"environment": default_environment()})
        assert set(scene.textures.textures) == {"u_gloss_map", "u_metallic_map"}
        assert scene.textures.textures["u_metallic_map"].components == 1
    finally:
        scene.release()


def test_display_frame_tone_maps_the_covered_pixels_only():
    frame = np.zeros((2, 3, 4), np.float32)
    frame[0, :, :3] = [[0.25, 0.5, 1.0], [2.0, 2.0, 2.0], [8.0, 1.0, 0.1]]
    frame[0, :, 3] = [1.0, 0.5, 0.25]
    frame[0, :, :3] *= frame[0, :, 3:]  # premultiplied, as rendered
    out = display_frame(frame, "neutral", 1.0)
    straight = frame[0, :, :3] / frame[0, :, 3:]
    assert np.allclose(out[0, :, :3], pbr_neutral(straight * 2.0), atol=1e-6)
    assert np.array_equal(out[..., 3], frame[..., 3]) and not out[1].any()
