"""Cel shading: ramp levels exactly, bands where L.N puts them, outlines on the sphere's silhouette."""

import numpy as np
import pytest

from bumpkit.errors import InputError
from bumpkit.mesh.meshgen import quad, uv_sphere

from render_helpers_course import gl_context, ortho_camera, pixel_rays, ray_cast

SIZE = (128, 128)
HALF = 1.25                     # orthographic half-extent: the unit sphere's radius is 64 / 1.25 px
RADIUS_PX = SIZE[0] / 2 / HALF
AMBIENT = 0.1


@pytest.fixture(scope="module")
def sphere_scene():
    from bumpkit.render.materials import Material
    from bumpkit.mesh.model import MeshArrays
    from bumpkit.render.pipeline import make_scene
    from bumpkit.render.frame import Light

    ctx = gl_context()
    pos, nrm, uv, tri = uv_sphere(32, 64)
    scene = make_scene(ctx, MeshArrays(pos, tri, nrm, uv), Material(base_color=(1, 1, 1, 1)),
                       Light(direction=(0.9, 0.3, 0.4), color=(1, 1, 1), ambient=(AMBIENT,) * 3))
    yield scene, pos, tri
    scene.release()


def render(scene, **kwargs):
    from bumpkit.render.pipeline import render_scene

    image = render_scene(scene, [ortho_camera(0.0, 0.0, half=HALF)], SIZE, shading="cel", msaa=0, **kwargs)[0]
    assert scene.ctx.error == "GL_NO_ERROR"
    return image


def test_banded_render_has_exactly_the_ramp_levels(sphere_scene):
    scene, pos, tri = sphere_scene
    bands = 4
    image = render(scene, shading_options={"ramp": "bands", "bands": bands})
    covered = image[..., 3] == 1.0
    values = image[covered][:, :3]
    levels = AMBIENT + np.arange(bands) / (bands - 1)
    nearest = np.abs(values[..., None] - levels).min(axis=-1)
    assert nearest.max() < 1e-6                           # every pixel is one of the levels
    seen = {int(np.argmin(np.abs(v - levels))) for v in values[:, 0]}
    assert seen == set(range(bands))                      # and every level is used

    # each pixel's band is the one s = max(0, L.N) falls in (away from band boundaries)
    rng = np.random.default_rng(4)
    rows, cols = rng.integers(0, SIZE[1], 400), rng.integers(0, SIZE[0], 400)
    hits = ray_cast(pos, tri, *pixel_rays(ortho_camera(0.0, 0.0, half=HALF), SIZE, rows, cols))
    ok = ~np.isnan(hits[:, 0]) & covered[rows, cols]
    light = scene.light.unit_direction()
    s = np.maximum(0.0, (hits[ok] / np.linalg.norm(hits[ok], axis=1, keepdims=True)) @ light)
    band = np.minimum(np.floor(s * bands), bands - 1)
    far_from_edge = np.abs(s * bands - np.round(s * bands)) > 0.05
    got = np.argmin(np.abs(image[rows[ok], cols[ok], 0][:, None] - levels), axis=1)
    assert far_from_edge.sum() > 100
    np.testing.assert_array_equal(got[far_from_edge], band[far_from_edge])


def test_classic_ramp_is_lambert(sphere_scene):
    scene, pos, tri = sphere_scene
    image = render(scene, shading_options={"ramp": "classic"})
    rng = np.random.default_rng(5)
    rows, cols = rng.integers(0, SIZE[1], 300), rng.integers(0, SIZE[0], 300)
    hits = ray_cast(pos, tri, *pixel_rays(ortho_camera(0.0, 0.0, half=HALF), SIZE, rows, cols))
    ok = ~np.isnan(hits[:, 0]) & (image[rows, cols, 3] == 1.0)
    s = np.maximum(0.0, (hits[ok] / np.linalg.norm(hits[ok], axis=1, keepdims=True)) @ scene.light.unit_direction())
    # interpolated vertex normals of a 32 x 64 sphere stay within ~0.01 of the true normal
    np.testing.assert_allclose(image[rows[ok], cols[ok], 0], AMBIENT + s, atol=0.012)


def test_user_ramp_image_levels(sphere_scene):
    from bumpkit.maps.colour import srgb_to_linear

    scene, _, _ = sphere_scene
    ramp = np.array([[[20, 10, 60], [90, 60, 120], [200, 150, 90], [255, 250, 230]]], np.uint8)
    image = render(scene, shading_options={"ramp": ramp})
    levels = AMBIENT + srgb_to_linear(ramp[0] / 255.0)
    vals = image[image[..., 3] == 1.0][:, :3]
    d = np.abs(vals[:, None, :] - levels[None]).max(axis=2).min(axis=1)
    assert d.max() < 1e-5
    assert len(np.unique(np.round(vals, 4), axis=0)) == 4


def radii_of(mask):
    yy, xx = np.nonzero(mask)
    return np.hypot(yy + 0.5 - SIZE[1] / 2, xx + 0.5 - SIZE[0] / 2), np.arctan2(yy + 0.5 - SIZE[1] / 2,
                                                                                 xx + 0.5 - SIZE[0] / 2)


def outline_mask(image):
    return (image[..., 3] > 0.99) & (image[..., :3].max(axis=2) == 0.0)  # cel pixels are >= ambient


@pytest.mark.parametrize("width", [1.0, 3.0])
def test_culling_outline_lies_on_the_silhouette(sphere_scene, width):
    scene, _, _ = sphere_scene
    image = render(scene, shading_options={"ramp": "bands"}, outline="culling",
                   outline_options={"width": width})
    r, angle = radii_of(outline_mask(image))
    assert r.size > 0
    # a band from the sphere's projected radius outwards, width pixels wide
    assert r.min() >= RADIUS_PX - 1.0 and r.max() <= RADIUS_PX + width + 1.0
    # closed all the way round
    sectors = np.unique(np.floor((angle + np.pi) / (2 * np.pi) * 64).astype(int))
    assert len(sectors) == 64
    # nothing but outline outside the sphere, nothing of it inside
    inside = radii_of(image[..., 3] > 0.99)[0]
    assert inside.max() <= RADIUS_PX + width + 1.0


@pytest.mark.parametrize("method", ["laplacian", "sobel", "prewitt"])
def test_edge_filter_outline_lies_on_the_silhouette(sphere_scene, method):
    scene, _, _ = sphere_scene
    width = 2.0
    image = render(scene, shading_options={"ramp": "bands"}, outline=method,
                   outline_options={"width": width})
    r, angle = radii_of(outline_mask(image))
    assert r.size > 0
    assert r.min() >= RADIUS_PX - 2 * width - 2 and r.max() <= RADIUS_PX + width + 1.0
    sectors = np.unique(np.floor((angle + np.pi) / (2 * np.pi) * 64).astype(int))
    assert len(sectors) == 64


def test_threshold_controls_interior_lines(sphere_scene):
    scene, _, _ = sphere_scene
    low = outline_mask(render(scene, outline="sobel", outline_options={"threshold": 0.01}))
    high = outline_mask(render(scene, outline="sobel", outline_options={"threshold": 0.5}))
    assert low.sum() > high.sum()
    assert radii_of(low)[0].min() < RADIUS_PX * 0.8 < radii_of(high)[0].min()


def test_normal_map_feeds_the_ramp():
    from bumpkit.render.materials import Material
    from bumpkit.mesh.model import MeshArrays
    from bumpkit.render.pipeline import make_scene, render_scene
    from bumpkit.render.frame import Light

    ctx = gl_context()
    pos, nrm, uv, tri = quad(2.0)
    tangents = np.tile([1.0, 0.0, 0.0, 1.0], (4, 1)).astype(np.float32)
    tilted = np.array([0.8, 0.0, 0.6], np.float32)      # tangent-space normal tilted towards +u
    nmap = np.broadcast_to((tilted + 1) / 2, (8, 8, 3)).astype(np.float32).copy()
    arrays = MeshArrays(pos, tri, nrm, uv, tangents=tangents)
    cam = ortho_camera(0.0, 0.0, half=1.5)
    light = Light(direction=(0, 0, 1), color=(1, 1, 1), ambient=(AMBIENT,) * 3)
    out = {}
    for name, material in {"flat": Material(base_color=(1, 1, 1, 1)),
                           "bumped": Material(base_color=(1, 1, 1, 1), normal_map=nmap)}.items():
        scene = make_scene(ctx, arrays, material, light)
        try:
            img = render_scene(scene, [cam], (32, 32), shading="cel", msaa=0,
                               shading_options={"ramp": "bands", "bands": 4})[0]
        finally:
            scene.release()
        out[name] = img[16, 16, 0]
    assert out["flat"] == pytest.approx(AMBIENT + 1.0)          # s = 1: top band
    assert out["bumped"] == pytest.approx(AMBIENT + 2.0 / 3.0)  # s = 0.6: band 2 of 0..3


def test_bad_options(sphere_scene):
    scene, _, _ = sphere_scene
    with pytest.raises(InputError, match="bands"):
        render(scene, shading_options={"ramp": "bands", "bands": 0})
    with pytest.raises(InputError, match="ramp 'wobbly'"):
        render(scene, shading_options={"ramp": "wobbly"})
    with pytest.raises(InputError, match="outline width"):
        render(scene, outline="culling", outline_options={"width": -2})
    with pytest.raises(InputError, match="outline threshold"):
        render(scene, outline="sobel", outline_options={"threshold": float("nan")})


def test_edge_outline_of_several_primitives_uses_one_depth_buffer():
    """A primitive hidden behind another is not outlined through it."""
    from bumpkit.render.materials import Material
    from bumpkit.mesh.model import MeshArrays
    from bumpkit.render.pipeline import make_scene, render_scene
    from bumpkit.render.frame import Light

    ctx = gl_context()
    light = Light(direction=(0, 0, 1), ambient=(AMBIENT,) * 3)
    pos, nrm, uv, tri = uv_sphere(16, 32)
    front = make_scene(ctx, MeshArrays(pos, tri, nrm, uv), Material(base_color=(1, 1, 1, 1)), light)
    back = make_scene(ctx, MeshArrays(pos * 0.5 - np.float32([0, 0, 2]), tri, nrm, uv),
                      Material(base_color=(1, 1, 1, 1)), light)
    try:
        for method in ("sobel", "culling"):
            image = render_scene([front, back], [ortho_camera(0.0, 0.0, half=HALF)], SIZE, shading="cel",
                                 msaa=0, outline=method)[0]
            r, _ = radii_of(outline_mask(image))
            assert r.size > 0 and r.min() > 0.8 * RADIUS_PX, method  # only the front sphere's rim
    finally:
        front.release()
        back.release()


@pytest.mark.parametrize("passes", [{"shading": "cel"}, {"outline": "culling"}, {"outline": "sobel"},
                                    {"shading": "procedural", "shading_options": {"pattern": "star"}}])
def test_displaced_material_is_refused_not_ignored(passes):
    from bumpkit.render.materials import Material
    from bumpkit.mesh.model import MeshArrays
    from bumpkit.render.pipeline import make_scene, render_scene

    ctx = gl_context()
    pos, nrm, uv, tri = uv_sphere(8, 16)
    height = np.random.default_rng(0).random((16, 16)).astype(np.float32)
    scene = make_scene(ctx, MeshArrays(pos, tri, nrm, uv), Material(height_map=height, displace_scale=0.1))
    try:
        with pytest.raises(InputError, match="undisplaced"):
            render_scene(scene, [ortho_camera()], (32, 32), msaa=0, **passes)
    finally:
        scene.release()


def flat_cube(half=0.6):
    """24-vertex cube with one normal per face: every corner is a hard edge."""
    pos, nrm, uv, tri = [], [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            v = np.cross(n, u)
            base = len(pos)
            for a, b in [(-1, -1), (1, -1), (1, 1), (-1, 1)]:
                pos.append(half * (n + a * u + b * v))
                nrm.append(n)
                uv.append([(a + 1) / 2, (b + 1) / 2])
            tri += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return (np.array(pos, np.float32), np.array(nrm, np.float32), np.array(uv, np.float32),
            np.array(tri, np.int32))


def test_outline_normals_average_hard_edges():
    from bumpkit.render.cel import outline_normals

    pos, nrm, _, _ = flat_cube()
    smooth = outline_normals(pos, nrm)
    np.testing.assert_allclose(np.abs(smooth), 1 / np.sqrt(3), atol=1e-6)   # corner diagonals
    np.testing.assert_allclose(np.sign(smooth), np.sign(pos))
    p, n, _, _ = uv_sphere(8, 16)
    # the sphere's seam vertices share positions and normals too: nothing to average
    assert outline_normals(p, n) is None


def test_culling_outline_closes_around_hard_edges():
    from scipy import ndimage

    from bumpkit.render.materials import Material
    from bumpkit.mesh.model import MeshArrays
    from bumpkit.render.pipeline import make_scene, render_scene
    from bumpkit.render.frame import Light

    ctx = gl_context()
    pos, nrm, uv, tri = flat_cube()
    scene = make_scene(ctx, MeshArrays(pos, tri, nrm, uv), Material(base_color=(1, 1, 1, 1)),
                       Light(direction=(0.3, 0.8, 0.5), ambient=(AMBIENT,) * 3))
    camera = ortho_camera(35.0, 30.0)
    try:
        plain = render_scene(scene, [camera], SIZE, shading="cel", msaa=0)[0]
        lined = render_scene(scene, [camera], SIZE, shading="cel", msaa=0, outline="culling",
                             outline_options={"width": 3})[0]
    finally:
        scene.release()
    silhouette = plain[..., 3] > 0.5
    ring = ndimage.binary_dilation(silhouette) & ~silhouette    # the pixels just outside the cube
    assert ring.sum() > 100
    assert (ring & ~outline_mask(lined)).sum() == 0              # all of them outline: no gaps
