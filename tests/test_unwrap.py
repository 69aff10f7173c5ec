"""xatlas unwrapping: attributes carried through the vertex mapping, charts that do not overlap."""

import numpy as np
import pytest

from bumpkit.mesh import meshgen
from bumpkit.mesh.geometry import vertex_normals
from bumpkit.mesh.model import ExtraAttribute, Primitive
from bumpkit.io.meshio import load_mesh
from bumpkit.mesh.unwrap import lightmap_uvs, rasterize_coverage, unwrap


def _colour_of(positions):
    """A colour that is a known function of position, to check it follows its vertex."""
    p = positions.astype(np.float64)
    c = (p - p.min(0)) / np.ptp(p, axis=0)
    return np.concatenate([c, np.ones((len(p), 1))], axis=1).astype(np.float32)


@pytest.fixture(scope="module")
def cow(fixtures_dir):
    (prim,) = load_mesh(fixtures_dir / "meshes" / "cow_no_uv.obj").primitives
    prim.normals = vertex_normals(prim.positions, prim.triangles)
    prim.colors = _colour_of(prim.positions)
    prim.extra["_ID"] = ExtraAttribute(np.arange(prim.n_vertices, dtype=np.float32)[:, None], "SCALAR")
    prim.targets = [{"POSITION": prim.positions * 0.5}]
    out, info = unwrap(prim, return_atlas=True)
    return prim, out, info


def test_cow_gets_uvs_in_unit_square(cow):
    prim, out, info = cow
    assert prim.uvs is None and out.uvs.shape == (out.n_vertices, 2) and out.uvs.dtype == np.float32
    assert out.uvs.min() >= 0.0 and out.uvs.max() <= 1.0
    assert out.n_vertices > prim.n_vertices  # seams split vertices
    assert 1 < info.n_charts < prim.n_triangles // 10
    assert (info.chart_of_triangle >= 0).all()


def test_every_attribute_follows_its_vertex(cow):
    prim, out, _ = cow
    src = out.extra["_ID"].data[:, 0].astype(np.int64)  # the input vertex each output vertex came from
    np.testing.assert_array_equal(out.positions, prim.positions[src])
    np.testing.assert_array_equal(out.normals, prim.normals[src])
    np.testing.assert_array_equal(out.colors, prim.colors[src])
    np.testing.assert_array_equal(out.targets[0]["POSITION"], prim.targets[0]["POSITION"][src])
    # same triangles, same order, same corners
    np.testing.assert_array_equal(src[out.triangles], prim.triangles)


def test_charts_do_not_overlap(cow):
    _, out, info = cow
    coverage = rasterize_coverage(out.uvs, out.triangles, info.width, info.height)
    assert coverage.max() == 1, f"{int((coverage > 1).sum())} texels covered twice"
    assert (coverage > 0).mean() > 0.3  # and the atlas is reasonably used


def test_triangles_of_one_chart_share_a_connected_uv_patch(cow):
    _, out, info = cow
    # in each chart no vertex is used by two charts: charts are cut along seams
    chart_of_vertex = np.full(out.n_vertices, -1)
    for c in range(3):
        chart_of_vertex[out.triangles[:, c]] = info.chart_of_triangle
    for c in range(3):
        assert (chart_of_vertex[out.triangles[:, c]] == info.chart_of_triangle).all()


def test_rasterizer_detects_overlap():
    uv = np.array([[0.1, 0.1], [0.9, 0.1], [0.1, 0.9], [0.2, 0.2], [0.8, 0.2], [0.2, 0.8]], np.float32)
    cov = rasterize_coverage(uv, np.array([[0, 1, 2], [3, 4, 5]]), 32, 32)
    assert cov.max() == 2


def test_existing_uvs_move_to_second_set(fixtures_dir):
    (spot,) = load_mesh(fixtures_dir / "meshes" / "spot_triangulated.obj").primitives
    out = unwrap(spot)
    np.testing.assert_array_equal(out.uvs1[out.triangles], spot.uvs[spot.triangles])
    np.testing.assert_array_equal(out.positions[out.triangles], spot.positions[spot.triangles])
    assert not np.array_equal(out.uvs[out.triangles], spot.uvs[spot.triangles])


def test_lightmap_uvs_keep_the_first_set():
    p, n, uv, t = meshgen.uv_sphere(12, 24)
    prim = Primitive(positions=p, triangles=t, normals=n, uvs=uv)
    out, info = lightmap_uvs(prim, return_atlas=True)
    np.testing.assert_array_equal(out.uvs[out.triangles], uv[t])
    np.testing.assert_array_equal(out.normals[out.triangles], n[t])
    assert rasterize_coverage(out.uvs1, out.triangles, info.width, info.height).max() == 1


def test_unshared_corners_are_welded_before_charting():
    # an STL-like soup: every triangle has its own three vertices
    p, n, uv, t = meshgen.uv_sphere(12, 24)
    soup = Primitive(positions=p[t].reshape(-1, 3), triangles=np.arange(3 * len(t)).reshape(-1, 3))
    out, info = unwrap(soup, return_atlas=True)
    assert info.n_charts < len(t) // 20
    np.testing.assert_array_equal(out.positions[out.triangles], soup.positions[soup.triangles])


def test_degenerate_triangles_do_not_break_unwrap():
    p, n, uv, t = meshgen.height_field(6, 6)
    t = np.concatenate([t, [[0, 0, 0], [1, 2, 1]]]).astype(np.int32)
    out = unwrap(Primitive(positions=p, triangles=t, normals=n))
    assert out.n_triangles == len(t) and np.isfinite(out.uvs).all()


def test_charts_keep_their_padding(cow):
    """No texel of one chart touches (8-neighbourhood) a texel of another: the padding is there."""
    _, out, info = cow
    owner = np.full((info.height, info.width), -1, dtype=np.int64)
    for c in range(info.n_charts):
        tris = out.triangles[info.chart_of_triangle == c]
        owner[rasterize_coverage(out.uvs, tris, info.width, info.height) > 0] = c
    padded = np.pad(owner, 1, constant_values=-1)
    h, w = owner.shape
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            nb = padded[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
            clash = (owner >= 0) & (nb >= 0) & (nb != owner)
            assert not clash.any(), f"charts touch at {int(clash.sum())} texels"


@pytest.mark.parametrize("kwargs", [{"resolution": 8}, {"resolution": 10**8}, {"padding": -1}])
def test_absurd_packing_options_are_refused(kwargs):
    from bumpkit.errors import InputError

    pos, nrm, uv, tri = meshgen.quad()
    prim = Primitive(positions=pos, normals=nrm, uvs=None, triangles=tri)
    with pytest.raises(InputError, match="must be in"):
        unwrap(prim, **kwargs)


UNWRAP_SCALES = r"""
import sys
import numpy as np
from bumpkit.mesh.model import Primitive
from bumpkit.mesh.unwrap import unwrap
quad = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
tri = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
ref = unwrap(Primitive(positions=quad, triangles=tri)).uvs
for scale in map(float, sys.argv[1:]):
    out = unwrap(Primitive(positions=quad * np.float32(scale) + np.float32(scale), triangles=tri)).uvs
    assert np.isfinite(out).all(), (scale, out)
    np.testing.assert_allclose(out, ref, atol=1e-3, err_msg=str(scale))  # the padding moves a little
print("ok")
"""


def test_a_quad_of_any_size_unwraps_to_the_unit_quads_uvs():
    # xatlas spun for ever on a quad of side 1e20 and gave NaN UVs for one of side 1e-4: it is
    # given the geometry in a unit box (a child process, so a hang is a failure, not a stuck run)
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", UNWRAP_SCALES, "1e-30", "1e-4", "1e20", "1e38"],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-2000:]


@pytest.mark.parametrize("positions", [np.zeros((3, 3)), [[0, 0, 0], [1, 0, 0], [2, 0, 0]]],
                         ids=["one point", "collinear"])
def test_an_all_degenerate_mesh_unwraps_to_finite_uvs(positions):
    out = unwrap(Primitive(positions=np.asarray(positions, np.float32), triangles=np.array([[0, 1, 2]], np.int32)))
    assert out.n_triangles == 1 and np.isfinite(out.uvs).all()
    assert (out.uvs >= 0).all() and (out.uvs <= 1).all()


@pytest.mark.parametrize("obj", ["v 0 0 0\nv 1e-4 0 0\nv 1e-4 1e-4 0\nv 0 1e-4 0\nf 1 2 3\nf 1 3 4\n",
                                 "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 3 2 1\n"], ids=["tiny quad", "degenerate"])
def test_tangents_on_a_uvless_tiny_or_degenerate_mesh_succeed(obj, tmp_path, capsys):
    from bumpkit.cli import main

    (tmp_path / "m.obj").write_text(obj)
    status = main(["tangents", str(tmp_path / "m.obj"), "-o", str(tmp_path / "m.glb")])
    err = capsys.readouterr().err
    assert status == 0 and "NaN" not in err, err
    (prim,) = load_mesh(tmp_path / "m.glb").primitives
    assert np.isfinite(prim.uvs).all() and np.isfinite(prim.tangents).all()
