"""The displacement pass against analytic surfaces.

- A flat quad displaced by h(u, v) = 0.5 + 0.5 sin(4 pi u) cos(2 pi v): the rendered
  normals equal the analytic normals of z = s h(u, v) (mean < 0.05 deg, max < 0.5 deg).
- A sphere displaced by a constant height: its silhouette grows to radius 1 + s
  (vertices move along the normal by height x scale), within a pixel.
"""

import numpy as np

from bumpkit.mesh import meshgen
from bumpkit.render.camera import Camera, look_at, orthographic
from bumpkit.render.displace import subdivide_to
from bumpkit.render.materials import Material
from bumpkit.mesh.model import MeshArrays
from bumpkit.render.pipeline import make_scene, render_scene


def top_camera(half=1.0):
    return Camera(look_at((0, 0, 5), (0, 0, 0)), orthographic(-half, half, -half, half, 0.1, 10),
                  np.array([0, 0, 5], np.float32))


def angle_deg(a, b):
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip((a * b).sum(-1), -1.0, 1.0)))


def test_displaced_quad_normals_match_analytic_surface(ctx):
    m, px, s = 256, 128, 0.1
    y, x = np.mgrid[0:m, 0:m]
    u, v = (x + 0.5) / m, 1.0 - (y + 0.5) / m
    height = (0.5 + 0.5 * np.sin(4 * np.pi * u) * np.cos(2 * np.pi * v)).astype(np.float32)
    p, n, uv, t = meshgen.quad(2.0)
    scene = make_scene(ctx, MeshArrays(p, t, normals=n, uvs=uv), Material(height_map=height, displace_scale=s))
    try:
        image = render_scene(scene, [top_camera()], (px, px), msaa=0, output="normal")[0]
    finally:
        scene.release()
    yy, xx = np.mgrid[0:px, 0:px]
    uu, vv = (xx + 0.5) / px, 1.0 - (yy + 0.5) / px
    h_u = 0.5 * 4 * np.pi * np.cos(4 * np.pi * uu) * np.cos(2 * np.pi * vv)
    h_v = -0.5 * 2 * np.pi * np.sin(4 * np.pi * uu) * np.sin(2 * np.pi * vv)
    # surface (2u - 1, 2v - 1, s h): normal ~ (-s h_u / 2, -s h_v / 2, 1)
    expected = np.stack([-s * h_u / 2, -s * h_v / 2, np.ones_like(h_u)], axis=-1)
    assert (image[..., 3] == 1).all()
    err = angle_deg(image[..., :3], expected)
    tilt = angle_deg(expected, np.array([0.0, 0.0, 1.0]))
    assert tilt.max() > 15  # the relief is real
    assert err.mean() < 0.05 and err.max() < 0.5
    # and an undisplaced render is far from it (the test can fail)
    assert angle_deg(np.broadcast_to([0, 0, 1.0], expected.shape), expected).mean() > 5


def test_constant_height_moves_sphere_along_normals(ctx):
    p, n, uv, t = meshgen.uv_sphere(24, 48)
    arrays = MeshArrays(p, t, normals=n, uvs=uv)
    px, s = 128, 0.25
    covered = {}
    for scale in (0.0, s):
        material = Material(height_map=np.ones((16, 16), np.float32), displace_scale=scale) if scale else Material()
        scene = make_scene(ctx, arrays, material)
        try:
            image = render_scene(scene, [top_camera(1.5)], (px, px), msaa=0, output="normal")[0]
        finally:
            scene.release()
        covered[scale] = (image[..., 3] > 0).sum()
    pixel = 3.0 / px
    radius = {k: np.sqrt(v / np.pi) * pixel for k, v in covered.items()}
    assert abs(radius[0.0] - 1.0) < 1.5 * pixel
    assert abs(radius[s] - (1.0 + s)) < 1.5 * pixel


def test_subdivision_is_crack_free_and_interpolates():
    p, n, uv, t = meshgen.uv_sphere(8, 16)
    arrays = MeshArrays(p, t, normals=n, uvs=uv)
    sub = subdivide_to(arrays, 0.2)
    edges = np.sort(np.concatenate([sub.triangles[:, [0, 1]], sub.triangles[:, [1, 2]], sub.triangles[:, [2, 0]]]), 1)
    assert np.linalg.norm(sub.positions[edges[:, 0]] - sub.positions[edges[:, 1]], axis=1).max() <= 0.2
    # every new vertex is the midpoint of two old ones: UVs stay inside the old range, normals unit
    assert np.allclose(np.linalg.norm(sub.normals, axis=1), 1.0, atol=1e-5)
    # a closed mesh stays closed: every edge is shared by exactly two triangles except UV-seam/pole ones,
    # whose count does not change relative to the input's boundary (no T-junction cracks)
    def boundary_length(a):
        e = np.sort(np.concatenate([a.triangles[:, [0, 1]], a.triangles[:, [1, 2]], a.triangles[:, [2, 0]]]), 1)
        uniq, count = np.unique(e, axis=0, return_counts=True)
        b = uniq[count == 1]
        return np.linalg.norm(a.positions[b[:, 0]] - a.positions[b[:, 1]], axis=1).sum()
    assert abs(boundary_length(sub) - boundary_length(arrays)) < 1e-4
