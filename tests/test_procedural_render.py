"""Each procedural pattern rendered on a sphere equals the numpy formula at the surface point of sampled pixels."""

import numpy as np
import pytest

from bumpkit.meshgen import uv_sphere
from bumpkit.procedural import PATTERNS, evaluate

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
    from bumpkit.render.procedural import render_procedural
    from bumpkit.render.textures import linear_to_srgb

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
