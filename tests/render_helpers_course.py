"""Test helpers for the course passes: a GL context fixture, an orthographic camera, CPU ray casting."""

import numpy as np


def gl_context():
    """The shared EGL context; render tests fail (never skip) when none can be made."""
    from bumpkit.render.context import get_context

    return get_context()


def ortho_camera(azimuth=30.0, elevation=25.0, half=1.25, distance=5.0):
    """Orthographic camera looking at the origin; the view spans [-half, half] in x and y."""
    from bumpkit.render.camera import Camera, direction_from_angles, look_at, orthographic

    eye = direction_from_angles(azimuth, elevation) * distance
    view = look_at(eye, (0.0, 0.0, 0.0))
    proj = orthographic(-half, half, -half, half, 0.1, 2 * distance)
    return Camera(view, proj, eye.astype(np.float32), "ortho")


def pixel_rays(camera, size, rows, cols):
    """World-space origins and the shared direction of orthographic rays through pixel centres."""
    w, h = size
    x = (cols + 0.5) / w * 2 - 1
    y = 1 - (rows + 0.5) / h * 2
    inv = np.linalg.inv(camera.proj.astype(np.float64) @ camera.view.astype(np.float64))
    near = np.stack([x, y, -np.ones_like(x), np.ones_like(x)], -1) @ inv.T
    far = np.stack([x, y, np.ones_like(x), np.ones_like(x)], -1) @ inv.T
    near = near[:, :3] / near[:, 3:]
    far = far[:, :3] / far[:, 3:]
    d = far - near
    return near, d / np.linalg.norm(d, axis=1, keepdims=True)


def ray_cast(positions, triangles, origins, directions):
    """Nearest hit of each ray on a triangle mesh (Moller-Trumbore, float64).

    Returns (k, 3) hit points (NaN where missed).
    """
    p = positions.astype(np.float64)[triangles]
    v0, e1, e2 = p[:, 0], p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    hits = np.full(origins.shape, np.nan)
    for i, (o, d) in enumerate(zip(origins, directions)):
        pv = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, pv)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tv = o - v0
        u = np.einsum("ij,ij->i", tv, pv) * inv
        qv = np.cross(tv, e1)
        v = (qv @ d) * inv
        t = np.einsum("ij,ij->i", e2, qv) * inv
        good = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        if good.any():
            hits[i] = o + d * t[good].min()
    return hits
