"""The bake's map set against analytic truths: curvature of spheres, thickness of a slab,
position of a plane, the bent normal of a plane under a sphere, ID and vertex-colour transfer
exact on flat colours; today's maps keep their bytes when the new ones are baked beside them."""

import dataclasses

import numpy as np
import pytest

from bumpkit.bake.highpoly import BakeOptions, bake_maps, id_colours
from bumpkit.errors import InputError
from bumpkit.mesh.curvature import vertex_mean_curvature
from bumpkit.mesh.meshgen import quad, uv_sphere
from bumpkit.mesh.model import Primitive

from bake_fixtures import mirrored_sphere, subdivide_displace


def plane_low(size=2.0):
    pos, _, uv, tri = quad(size)
    return Primitive(positions=pos, triangles=tri, normals=np.tile([0, 0, 1], (4, 1)).astype(np.float32), uvs=uv)


def grid_plane(n=8, size=2.0, z=0.0, colour=None):
    """A closed-enough n x n grid plane facing +z (a high-poly)."""
    g = np.linspace(-size / 2, size / 2, n + 1)
    x, y = np.meshgrid(g, g, indexing="ij")
    p = np.stack([x.ravel(), y.ravel(), np.full(x.size, z)], 1).astype(np.float32)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    q0, q1, q2, q3 = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    t = np.concatenate([np.stack([q0, q1, q2], -1).reshape(-1, 3), np.stack([q0, q2, q3], -1).reshape(-1, 3)])
    colors = None if colour is None else np.tile(np.float32(list(colour) + [1.0]), (len(p), 1))
    return Primitive(positions=p, triangles=t.astype(np.int32), normals=np.tile([0, 0, 1], (len(p), 1))
                     .astype(np.float32), colors=colors)


def box(lo, hi):
    """A closed axis-aligned box, outward normals per face (split)."""
    pos, tri = [], []
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    for axis in range(3):
        for side in (0, 1):
            u, v = (axis + 1) % 3, (axis + 2) % 3
            corners = []
            for a, b in ((0, 0), (1, 0), (1, 1), (0, 1)):
                c = np.where(side, hi, lo).astype(np.float64).copy()
                c[axis] = (hi if side else lo)[axis]
                c[u] = (lo, hi)[a][u]
                c[v] = (lo, hi)[b][v]
                corners.append(c)
            base = len(pos)
            pos += corners
            t = [(base, base + 1, base + 2), (base, base + 2, base + 3)]
            if not side:
                t = [(a, c, b) for a, b, c in t]
            tri += t
    return Primitive(positions=np.array(pos, np.float32), triangles=np.array(tri, np.int32))


def test_curvature_of_spheres():
    """Mean curvature 1 / R, so the map is 0.5 + 0.5 d / R (d the curvature distance)."""
    low = mirrored_sphere()
    for radius in (1.0, 2.0):
        sphere = subdivide_displace(low, 6, amplitude=0.0)
        high = dataclasses.replace(sphere, positions=sphere.positions * np.float32(radius))
        lo = dataclasses.replace(low, positions=low.positions * np.float32(radius))
        h = vertex_mean_curvature(high.positions, high.triangles, high.normals)
        assert abs(np.median(h) - 1.0 / radius) < 0.005 / radius
        r = bake_maps(lo, high, BakeOptions(maps=("curvature",), size=64, samples=1, curvature_distance=0.5))
        value = r.extra["curvature"][r.baked]
        expected = 0.5 + 0.5 * 0.5 / radius
        assert abs(np.median(value) - expected) < 0.005 and np.percentile(np.abs(value - expected), 90) < 0.02
    flat = bake_maps(plane_low(), grid_plane(), BakeOptions(maps=("curvature",), size=16, samples=1))
    assert np.abs(flat.extra["curvature"][flat.baked] - 0.5).max() < 1e-6  # 50% grey where flat


def test_thickness_of_a_slab():
    """Cosine-weighted inward rays: cos^2 is uniform, a ray at cos c meets the far side at w / c,
    so the mean of min(w / c, D) / D is 2 (w / D) - (w / D)^2."""
    width, distance = 0.25, 1.0
    high = box((-20, -20, -width), (20, 20, 0))
    r = bake_maps(plane_low(), high, BakeOptions(maps=("thickness",), size=8, samples=1, ao_rays=256,
                                                 thickness_distance=distance, ray_front=0.1, ray_back=0.1))
    assert r.baked.all()
    k = width / distance
    assert np.abs(r.extra["thickness"] - (2 * k - k * k)).max() < 0.02, r.extra["thickness"].mean()


def test_position_of_a_plane():
    """position = (p - box min) / box size per axis: on the plane [-1, 1]^2 of UVs (x + 1, y + 1) / 2
    the map's red and green are u and v at the texel centres."""
    size = 16
    r = bake_maps(plane_low(), grid_plane(), BakeOptions(maps=("position",), size=size, samples=1,
                                                         padding=0))
    u = (np.arange(size) + 0.5) / size
    pos = r.extra["position"]
    assert np.abs(pos[..., 0] - u[None, :]).max() < 1e-5
    assert np.abs(pos[..., 1] - u[::-1, None]).max() < 1e-5  # row 0 = top = v near 1
    assert np.array_equal(r.position_box, [[-1, -1, 0], [1, 1, 0]])


def test_bent_normal_of_a_plane_under_a_sphere():
    """The mean unoccluded cosine-weighted direction: the whole hemisphere's (0, 0, 2/3) less the
    sphere's cone (half-angle a about d): (A (d.z) d + B (z - (d.z) d)) / pi, with
    A = 2 pi (1 - cos^3 a) / 3 and B = (2 pi (1 - cos a) - A) / 2."""
    centre, radius = np.array([0.0, 0.0, 1.0]), 0.6
    pos, nrm, _, tri = uv_sphere(24, 48, radius)
    ball = Primitive(positions=(pos + centre).astype(np.float32), triangles=tri, normals=nrm)
    floor = grid_plane(4, size=40.0)
    high = Primitive(positions=np.concatenate([floor.positions, ball.positions]),
                     triangles=np.concatenate([floor.triangles, ball.triangles + len(floor.positions)]),
                     normals=np.concatenate([floor.normals, ball.normals]))
    size = 16
    r = bake_maps(plane_low(), high, BakeOptions(maps=("bent-normal", "normal"), size=size, samples=1, ao_rays=1024,
                                                 ao_distance=10.0, ray_front=0.1, ray_back=0.1, padding=0))
    g = -1 + 2 * (np.arange(size) + 0.5) / size
    x, y = np.meshgrid(g, g[::-1])
    p = np.stack([x, y, np.zeros_like(x)], -1).reshape(-1, 3)
    to = centre - p
    dist = np.linalg.norm(to, axis=1)
    d = to / dist[:, None]
    cos_a = np.sqrt(1 - (radius / dist) ** 2)
    a_ = 2 * np.pi * (1 - cos_a ** 3) / 3
    b_ = (2 * np.pi * (1 - cos_a) - a_) / 2
    dz = d[:, 2:3]
    z = np.array([0.0, 0.0, 1.0])
    cap = (a_[:, None] * dz * d + b_[:, None] * (z - dz * d)) / np.pi
    expected = np.array([0.0, 0.0, 2.0 / 3.0]) - cap
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    got = r.extra["bent-normal"].reshape(-1, 3).astype(np.float64)
    err = np.degrees(np.arccos(np.clip((got * expected).sum(1), -1, 1)))
    tilt = np.degrees(np.arccos(expected[:, 2]))
    assert tilt.max() > 10  # the sphere bends them
    assert err.mean() < 0.5 and err.max() < 1.5, (err.mean(), err.max())
    assert np.abs(r.normal - np.float32([0, 0, 1])).max() < 1e-6  # the plain normal stays flat


def test_id_and_vertex_colours_are_exact_on_flat_parts():
    red, blue = (0.9, 0.1, 0.1), (0.1, 0.2, 0.8)
    left = grid_plane(4, size=1.0, colour=red)
    right = grid_plane(4, size=1.0, colour=blue)
    # x in [-1, 0] and [0, 1], y in [-1, 1]: the two halves of the low plane
    left = dataclasses.replace(left, positions=left.positions * np.float32([1, 2, 1]) - np.float32([0.5, 0, 0]),
                               name="left")
    right = dataclasses.replace(right, positions=right.positions * np.float32([1, 2, 1]) + np.float32([0.5, 0, 0]),
                                name="right")
    size = 32
    r = bake_maps(plane_low(), [left, right], BakeOptions(maps=("id", "vertex-color", "normal"), size=size,
                                                           samples=4, padding=0, match="none"))
    inner = np.zeros((size, size), bool)
    inner[:, 1:size // 2 - 1] = True
    colours = id_colours(2)
    assert np.abs(r.extra["id"][inner] - colours[0]).max() < 1e-6
    assert np.abs(r.extra["id"][:, size // 2 + 1:-1] - colours[1]).max() < 1e-6
    assert np.abs(r.extra["vertex-color"][inner] - np.float32(red)).max() < 1e-6
    assert np.abs(r.extra["vertex-color"][:, size // 2 + 1:-1] - np.float32(blue)).max() < 1e-6
    assert r.id_parts == ["left", "right"]
    # stable, documented colours: golden-ratio hues
    assert np.allclose(id_colours(3)[0], [0.95, 0.3325, 0.3325], atol=1e-6)
    with pytest.raises(InputError, match="no vertex colours"):
        bake_maps(plane_low(), grid_plane(), BakeOptions(maps=("vertex-color",), size=8, samples=1))


def test_todays_maps_keep_their_bytes_beside_the_new_ones():
    low = mirrored_sphere()
    high = subdivide_displace(low, 4)
    opts = BakeOptions(maps=("normal", "ao", "height"), size=48, samples=2, ao_rays=8)
    plain = bake_maps(low, high, opts)
    full = bake_maps(low, high, dataclasses.replace(opts, maps=("curvature", "normal", "position", "ao", "id",
                                                                  "thickness", "height", "bent-normal")))
    for name in ("normal", "ao", "height"):
        assert getattr(plain, name).tobytes() == getattr(full, name).tobytes(), name
    a = bake_maps(low, high, full.options, threads=1)
    b = bake_maps(low, high, full.options, threads=2)
    for name in a.extra:
        assert a.extra[name].tobytes() == b.extra[name].tobytes(), name


def _textured_plane(texture, uv_set=0):
    from bumpkit.io.images import encode_png
    from bumpkit.mesh.model import FileMaterial

    high = grid_plane(6)
    uv = ((high.positions[:, :2] + 1.0) / 2.0).astype(np.float32)
    material = FileMaterial(name="paint", base_color_texture=encode_png(texture), tex_coord=uv_set)
    return dataclasses.replace(high, uvs=uv, material=material)


def _bilinear_repeat(linear, u, v):
    """OpenGL's bilinear lookup with REPEAT on a (h, w, c) image whose row 0 is the top (v = 1)."""
    h, w = linear.shape[:2]
    x, y = u * w - 0.5, (1 - v) * h - 0.5
    x0, y0 = int(np.floor(x)), int(np.floor(y))
    fx, fy = x - x0, y - y0
    at = lambda r, c: linear[r % h, c % w].astype(np.float64)  # noqa: E731
    return (1 - fy) * ((1 - fx) * at(y0, x0) + fx * at(y0, x0 + 1)) + fy * ((1 - fx) * at(y0 + 1, x0)
                                                                           + fx * at(y0 + 1, x0 + 1))


def test_base_colour_transfer_is_the_bilinear_lookup():
    from bumpkit.maps.colour import srgb_to_linear

    rng = np.random.default_rng(4)
    texture = rng.integers(0, 256, (8, 8, 3), dtype=np.uint8)
    linear = srgb_to_linear(texture / 255.0)
    size = 16
    r = bake_maps(plane_low(), _textured_plane(texture), BakeOptions(maps=("base-color",), size=size, samples=1,
                                                                     padding=0))
    got = r.extra["base-color"]
    assert r.baked.all()
    worst = 0.0
    for row in range(size):
        for col in range(size):
            expected = _bilinear_repeat(linear, (col + 0.5) / size, 1 - (row + 0.5) / size)
            worst = max(worst, float(np.abs(got[row, col] - expected).max()))
    assert worst < 1e-5, worst
    # four samples: each looked up on its own and averaged (the lookup is bilinear within a cell,
    # so the mean of the four lookups, not the lookup of the mean coordinate across cells)
    four = bake_maps(plane_low(), _textured_plane(texture), BakeOptions(maps=("base-color",), size=size, samples=4,
                                                                        padding=0))
    from bumpkit.bake.texels import sample_offsets

    offsets = sample_offsets(4)
    row, col = 5, 9
    expected = np.mean([_bilinear_repeat(linear, (col + ox) / size, 1 - (row + oy) / size) for ox, oy in offsets],
                       axis=0)
    assert np.abs(four.extra["base-color"][row, col] - expected).max() < 1e-5
    flat = np.full((4, 4, 3), (200, 40, 90), np.uint8)
    r = bake_maps(plane_low(), _textured_plane(flat), BakeOptions(maps=("base-color",), size=8, samples=4))
    assert np.abs(r.extra["base-color"] - srgb_to_linear(np.float32([200, 40, 90]) / 255)).max() < 1e-6


def test_base_colour_transfer_refuses_what_it_cannot_read():
    with pytest.raises(InputError, match="no base colour texture"):
        bake_maps(plane_low(), grid_plane(), BakeOptions(maps=("base-color",), size=8, samples=1))
    no_uv = dataclasses.replace(_textured_plane(np.zeros((2, 2, 3), np.uint8)), uvs=None)
    with pytest.raises(InputError, match="TEXCOORD_0, which it does not have"):
        bake_maps(plane_low(), no_uv, BakeOptions(maps=("base-color",), size=8, samples=1))


def test_sampler_wrap_modes_and_filters():
    from bumpkit.bake.basecolor import CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT, sample_texture

    row = np.array([[[0.0], [1.0], [2.0], [3.0]]])  # (1, 4, 1): texel centres at u = 1/8, 3/8, ...
    uv = np.array([[1.0 / 8, 0.5], [-1.0 / 8, 0.5], [9.0 / 8, 0.5], [0.0, 0.5]])
    got = {mode: sample_texture(row, uv, (mode, mode))[:, 0] for mode in (REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT)}
    assert np.allclose(got[REPEAT], [0.0, 3.0, 0.0, 1.5])          # wraps to the far edge
    assert np.allclose(got[CLAMP_TO_EDGE], [0.0, 0.0, 3.0, 0.0])   # edge texel
    assert np.allclose(got[MIRRORED_REPEAT], [0.0, 0.0, 3.0, 0.0])  # mirrored: the edge texel again
    assert np.allclose(sample_texture(row, np.array([[0.3, 0.5]]), nearest=True)[:, 0], [1.0])
