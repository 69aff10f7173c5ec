"""Stray geometry does not set a bake's distances: one far degenerate HIGH triangle or one
unreferenced far vertex gives the same maps as the mesh without it (``bumpkit.bake.extents``),
with a warning; meshes of different scales are warned about."""

from pathlib import Path

import numpy as np
import pytest

from bumpkit.bake.extents import robust_box
from bumpkit.bake.highpoly import BakeOptions, bake_maps
from bumpkit.mesh.meshgen import quad
from bumpkit.mesh.model import Instance, MeshFile, Primitive

from bake_fixtures import mirrored_sphere


def flat_low(scale=1.0):
    pos, _, uv, tri = quad(2.0)
    return Primitive(positions=pos * np.float32(scale), triangles=tri,
                     normals=np.tile([0, 0, 1], (4, 1)).astype(np.float32), uvs=uv)


def slab(z, size, up=True):
    s = size / 2
    p = np.array([[-s, -s, z], [s, -s, z], [s, s, z], [-s, s, z]], np.float32)
    t = np.array([[0, 1, 2], [0, 2, 3]] if up else [[0, 2, 1], [0, 3, 2]], np.int32)
    return p, t


def mesh(parts, extra_positions=None, extra_triangles=None):
    pos, tri, n = [], [], 0
    for p, t in parts:
        pos.append(p)
        tri.append(t + n)
        n += len(p)
    if extra_positions is not None:
        pos.append(np.asarray(extra_positions, np.float32))
        if extra_triangles is not None:
            tri.append(np.asarray(extra_triangles, np.int32) + n)
    return Primitive(positions=np.concatenate(pos), triangles=np.concatenate(tri))


def test_a_far_degenerate_high_triangle_does_not_set_the_ray_distances():
    """True height 0.01 everywhere; before, the triangle at x = 1e7 made the rays 4e7 long and
    the heights float32 noise of a few units (-2 .. 2)."""
    opts = BakeOptions(maps=("height", "normal"), size=16, samples=1, padding=0)
    clean = bake_maps(flat_low(), mesh([slab(0.01, 2.4)]), opts, threads=1)
    stray = bake_maps(flat_low(), mesh([slab(0.01, 2.4)], [[1e7, 0, 0], [1e7, 1, 0], [1e7, 2, 0]], [[0, 1, 2]]),
                      opts, threads=1)
    assert clean.baked.all() and stray.baked.all()
    np.testing.assert_allclose(stray.height, 0.01, atol=1e-6)
    assert stray.height.tobytes() == clean.height.tobytes()
    assert stray.ray_front == clean.ray_front < 1.0
    assert any("3 vertices lie far from the rest" in w for w in stray.warnings), stray.warnings
    assert not clean.warnings


def test_a_stray_vertex_does_not_open_the_ao():
    """A ceiling 0.49 above the floor occludes; before, an unreferenced vertex at 1e5 made the AO
    distance 3.5e4 and lifted the AO origins 3.5 past the ceiling, so AO read 1 (open)."""
    parts = [slab(-1e-4, 4.0), slab(0.49, 4.0, up=False)]
    opts = BakeOptions(maps=("ao",), size=8, samples=1, ao_rays=64, ray_front=0.1, ray_back=0.1, padding=0)
    clean = bake_maps(flat_low(), mesh(parts), opts, threads=1)
    stray = bake_maps(flat_low(), mesh(parts, [[1e5, 0, 0]]), opts, threads=1)
    assert clean.ao.max() < 0.5  # the ceiling is seen
    assert stray.ao_distance == clean.ao_distance
    assert stray.ao.tobytes() == clean.ao.tobytes()
    assert any("1 vertices lie far" in w for w in stray.warnings), stray.warnings


def test_meshes_of_different_scales_are_warned_about():
    high = mesh([slab(0.0, 2000.0)])
    r = bake_maps(flat_low(), high, BakeOptions(maps=("height",), size=8, samples=1, padding=0), threads=1)
    assert any("differ by a factor of 1e+03" in w for w in r.warnings), r.warnings


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_box_of_a_mesh_without_stray_geometry_is_its_bounding_box(seed):
    """Bit for bit: the defaults of every ordinary bake stay what they were."""
    prim = mirrored_sphere(seed=seed)
    rng = np.random.default_rng(seed)
    p = (prim.positions * rng.uniform(0.01, 100, 3) + rng.uniform(-50, 50, 3)).astype(np.float32)
    e = robust_box(p, prim.triangles)
    assert e.left_out == 0
    assert e.box.tobytes() == np.stack([p.min(0), p.max(0)]).tobytes()


def test_one_triangle_is_its_own_bulk():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [50, 50, 50]], np.float32)
    e = robust_box(p, [[0, 1, 2]])
    assert e.left_out == 1 and e.box.tolist() == [[0, 0, 0], [1, 1, 0]]


def placed(prim, offset, name):
    m = np.eye(4)
    m[:3, 3] = offset
    return MeshFile(path=Path(f"{name}.glb"), format="glb", primitives=[prim], instances=[Instance(0, m)])


@pytest.mark.parametrize("offset", [0.0, 1e5])
def test_a_part_placed_far_from_the_origin_is_baked_in_its_own_frame(offset):
    """LOW and HIGH placed by a translation of 1e5: Embree intersects in float32 world
    coordinates, so the heights of a tilted plane were off by 3e-3 there; in a frame centred on
    LOW (the placement moved in float64 before rounding) they are as at the origin."""
    size = 16
    p, t = slab(0.0, 2.4)
    p[:, 2] = 0.01 + 0.3 * p[:, 0]
    opts = BakeOptions(maps=("height", "position"), size=size, samples=1, padding=0, ray_front=1.0, ray_back=1.0)
    r = bake_maps(placed(flat_low(), [offset] * 3, "low"), placed(Primitive(positions=p, triangles=t), [offset] * 3,
                                                                   "high"), opts, threads=1)
    x = -1.0 + 2.0 * (np.arange(size) + 0.5) / size
    assert r.baked.all()
    np.testing.assert_allclose(r.height, np.broadcast_to(0.01 + 0.3 * x, (size, size)), atol=2e-6)
    np.testing.assert_allclose(r.position_box, [[offset - 1.2, offset - 1.2, offset + 0.01 - 0.36],
                                                [offset + 1.2, offset + 1.2, offset + 0.01 + 0.36]], rtol=0, atol=1e-6)
