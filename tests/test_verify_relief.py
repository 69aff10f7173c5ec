"""Uneven UV density: the reference relief stays a surface, and the report says where the
map cannot be represented.

A flat grid whose u runs as x^4 has texels about 70x larger at one end than at the other
(texel size ~ dx/du). Unbounded, the relief a normal map stands for there is 70x taller
than where texels are small; bounded, no vertex of the reference moves by more than
MAX_RELIEF_FRACTION of the grid's diagonal, and the bounded part is left out and reported.
"""

import numpy as np

from bumpkit.mesh import meshgen
from bumpkit.mesh.model import MeshArrays
from bumpkit.mesh.tangents.compute import compute_tangents
from bumpkit.render.displace import local_texel_scale, texels_per_unit
from bumpkit.verify.height_check import verify_mesh
from bumpkit.verify.relief import MAX_RELIEF_FRACTION, bounded_scales


def uneven_grid(n=48):
    p, nrm, uv, t = meshgen.height_field(n, n, lambda x, y: 0.0 * x)
    x01 = (p[:, 0] - p[:, 0].min()) / np.ptp(p[:, 0])
    uv = uv.copy()
    uv[:, 0] = (0.04 + 0.96 * x01) ** 4  # du/dx spans 4 (0.04)^3 .. 4: texels far larger at small u
    r = compute_tangents(p, nrm, uv, t)
    s = r.source_vertex
    return MeshArrays(p[s], r.triangles, normals=nrm[s], uvs=uv[s], tangents=r.tangents)


def height(n=64):
    y, x = np.mgrid[0:n, 0:n] / n
    return (0.5 + 0.5 * np.sin(2 * np.pi * 4 * x) * np.sin(2 * np.pi * 4 * y)).astype(np.float32)


def test_texel_size_variation_is_detected_and_the_relief_bounded(ctx):
    a, h = uneven_grid(), height()
    tpu = texels_per_unit(a.positions, a.uvs, a.triangles, h.shape)
    scale = 0.05
    sigma = local_texel_scale(a.positions, a.uvs, a.triangles, tpu, h.shape)
    diag = float(np.linalg.norm(np.ptp(a.positions, axis=0)))
    assert sigma.max() * scale > 3 * MAX_RELIEF_FRACTION * diag  # unbounded: far off the surface
    scales, bad, info = bounded_scales(a.positions, a.uvs, a.triangles, h, scale, tpu)
    assert info["texel_size_ratio"] > 70
    assert (scales * scale * h.max()).max() <= MAX_RELIEF_FRACTION * diag * (1 + 1e-6)
    assert 0 < info["bounded_area_share"] < 0.9 and bad.any() and not bad.all()
    # the bounded triangles are the large-texel end (small u, where x^4 is flat: few texels per unit)
    centre_u = a.uvs[a.triangles].mean(axis=1)[:, 0]
    assert centre_u[bad].max() < centre_u[~bad].mean()

    result = verify_mesh(a, h, scale=scale, views=[(0.0, 60.0)], size=(128, 128), keep_images=True)
    assert result.relief["bounded_area_share"] == info["bounded_area_share"]
    view = result.views[0]
    # the masked pixels are the bounded part: fewer compared pixels than with no bound at all
    free = verify_mesh(a, h, scale=scale, views=[(0.0, 60.0)], size=(128, 128), keep_images=False,
                       relative=False)
    assert view.pixels < free.views[0].pixels
    assert np.isfinite(view.mean)


def test_uv_distortion_is_zero_for_a_similarity_and_reported():
    from bumpkit.verify.relief import DISTORTION_LIMIT, uv_distortion

    p, n, uv, t = meshgen.height_field(8, 8, lambda x, y: 0.0 * x)
    assert uv_distortion(p, uv, t, (64, 64))["median"] < 1e-9  # square texels, v at right angles
    sheared = uv.copy()
    sheared[:, 0] += 0.5 * uv[:, 1]  # u runs diagonally: a shear of 0.5
    d = uv_distortion(p, sheared, t, (64, 64))
    assert d["median"] > DISTORTION_LIMIT and d["share_over_limit"] == 1.0 and d["texels_x"] is not None
