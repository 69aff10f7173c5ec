"""Scene placements drawn as GL instances (bumpkit.render.instancing) against the flattened scene.

The flattened scene (every placement baked into one mesh by bumpkit.mesh.scene.scene_arrays:
positions, normals and tangents transformed on the CPU, winding and tangent w flipped for
mirrors) drawn once is the reference; the instanced draw must give the same pixels, with
mirrored placements, single-sided culling and a normal map (whose bitangent depends on the
tangent w), in both surface looks. 5,000 placements of one mesh then render in bounded CPU
time and memory, with one draw per winding instead of one per placement.
"""

from __future__ import annotations

import time
import tracemalloc

import numpy as np
import pytest

from bumpkit.mesh import meshgen
from bumpkit.mesh.model import Instance, MeshArrays, Primitive
from bumpkit.mesh.scene import scene_arrays
from bumpkit.render import instancing
from bumpkit.render.environment import default_environment
from bumpkit.render.materials import Material
from bumpkit.render.pipeline import (cameras_for, make_scene, place, place_all, placed_scenes, render_mesh,
                                     render_scene)
from bumpkit.verify.compare import render_normals

SIZE = (160, 120)


def _sphere(n_lat=12, n_lon=24):
    p, n, uv, t = meshgen.uv_sphere(n_lat, n_lon)
    # tangent along +u (longitude, about +Z); at the poles any vector in the plane
    tangent = np.cross(np.array([0.0, 0.0, 1.0]), n)
    flat = np.linalg.norm(tangent, axis=1) < 1e-6
    tangent[flat] = (1.0, 0.0, 0.0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    tangents = np.concatenate([tangent, np.ones((len(p), 1))], axis=1).astype(np.float32)
    return MeshArrays(p, t, normals=n, uvs=uv, tangents=tangents)


def _normal_map(size=64, slope=0.6):
    y, x = np.mgrid[0:size, 0:size] * (2 * np.pi * 3 / size)
    n = np.stack([-slope * np.cos(x), -slope * np.cos(y), np.ones_like(x)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.round((n * 0.5 + 0.5) * 255).astype(np.uint8)


def _placements(count, seed=0, scale=0.3):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        m = np.eye(4)
        m[:3, :3] = q * scale * rng.uniform(0.6, 1.2)
        if i % 3 == 0:
            m[:3, 0] *= -1.0  # a mirror
        m[:3, 3] = rng.uniform(-1.0, 1.0, 3) * (1.0, 0.7, 0.5)
        out.append(m)
    return out


def _flattened(mesh: MeshArrays, matrices) -> MeshArrays:
    prim = Primitive(mesh.positions, mesh.triangles, normals=mesh.normals, uvs=mesh.uvs, tangents=mesh.tangents)
    flat = scene_arrays([prim], [Instance(0, m) for m in matrices])
    return flat.mesh_arrays()


@pytest.mark.parametrize("shading", ["standard", "pbr"])
def test_instanced_placements_render_as_the_flattened_scene(ctx, shading):
    mesh = _sphere()
    matrices = _placements(24)
    assert sum(np.linalg.det(m[:3, :3]) < 0 for m in matrices) == 8
    material = Material(base_color=(0.8, 0.6, 0.4, 1.0), normal_map=_normal_map(), gloss=0.6, double_sided=False)
    flat = _flattened(mesh, matrices)
    cameras = cameras_for(np.stack([flat.positions.min(0), flat.positions.max(0)]), ["front", "30,20"], SIZE)
    options = {"environment": default_environment()} if shading == "pbr" else {}
    common = dict(cameras=cameras, size=SIZE, encoding="linear", shading=shading, shading_options=options)
    instanced = render_mesh([mesh], [material], instances=[(0, m) for m in matrices], **common)
    reference = render_mesh([flat], [material], **common)
    for got, want in zip(instanced, reference):
        assert (want[..., 3] > 0).mean() > 0.1
        diff = np.abs(got - want).max(axis=-1)
        # float32 on the GPU vs float64 on the CPU moves an edge pixel now and then
        assert (diff > 2e-3).mean() < 0.003 and np.median(diff) == 0.0


@pytest.mark.parametrize("move", [True, False])
def test_instanced_displacement_renders_as_one_placement_at_a_time(ctx, move):
    """The displacement pass drawn instanced (tessellated, or not where nothing would be added)
    against the same uploaded mesh drawn once per placement."""
    mesh = _sphere(10, 20)
    matrices = _placements(12)
    y, x = np.mgrid[0:32, 0:32] * (2 * np.pi / 32)
    height = (0.5 + 0.4 * np.sin(2 * x) * np.cos(3 * y)).astype(np.float32)
    scene = make_scene(ctx, mesh, Material(height_map=height, displace_scale=0.15), target_size=SIZE)
    try:
        one_by_one = [place(scene, m) for m in matrices]
        box = np.stack([np.min([s.bounds[0] for s in one_by_one], 0), np.max([s.bounds[1] for s in one_by_one], 0)])
        cameras = cameras_for(box, ["front", "30,20"], SIZE)
        instanced = place_all(scene, matrices)
        if move:
            got = render_scene(instanced, cameras, SIZE, msaa=0, output="normal")
            want = render_scene(one_by_one, cameras, SIZE, msaa=0, output="normal")
        else:
            got = [np.dstack(render_normals(instanced, c, SIZE, move=False, depth=False)[:2]) for c in cameras]
            want = [np.dstack(render_normals(one_by_one, c, SIZE, move=False, depth=False)[:2]) for c in cameras]
    finally:
        scene.release()
    for g, w in zip(got, want):
        assert (w[..., 3] > 0).mean() > 0.05
        diff = np.abs(g - w).max(axis=-1)
        assert (diff > 2e-3).mean() < 0.003 and np.median(diff) == 0.0


def test_placements_of_one_mesh_become_one_instanced_scene(ctx):
    mesh = _sphere(6, 12)
    matrices = _placements(10)
    opaque = make_scene(ctx, mesh, Material())
    blended = make_scene(ctx, mesh, Material(alpha_mode="blend", base_color=(1, 1, 1, 0.5)))
    try:
        drawn = placed_scenes([opaque, blended], [(0, m) for m in matrices] + [(1, m) for m in matrices[:3]])
        assert len(drawn) == 1 + 3  # blended placements keep their order: one scene each
        assert drawn[0].instance_models.shape == (10, 4, 4)
        corners = _flattened(mesh, matrices).positions
        assert np.allclose(drawn[0].bounds, [corners.min(0), corners.max(0)], atol=1e-5)
        groups = instancing.winding_groups(drawn[0].instance_models)
        assert [len(g) for g in groups] == [6, 4]  # one draw per winding
    finally:
        opaque.release()
        blended.release()


def test_five_thousand_placements_render_in_bounded_time_and_memory(ctx):
    mesh = _sphere(6, 12)  # 144 triangles: 720,000 placed
    matrices = _placements(5000, scale=0.02)
    render_mesh([mesh], [Material()], instances=[(0, m) for m in matrices[:2]], size=(128, 128), msaa=0)
    tracemalloc.start()
    cpu = time.process_time()
    try:
        image = render_mesh([mesh], [Material()], instances=[(0, m) for m in matrices], size=(128, 128), msaa=0)[0]
        spent = time.process_time() - cpu  # llvmpipe's threads included
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert (image[..., 3] > 0).mean() > 0.2
    # measured here: 0.4-0.6 s CPU and 10 MiB traced; drawn one placement at a time, 8-12 s CPU
    assert spent < 3.0 and peak < 64 * 2 ** 20
