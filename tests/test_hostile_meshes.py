"""Meshes built to make the tangent and OBJ kernels do quadratic work, or to overflow float32.

The results are checked (against the npm MikkTSpace reference, trimesh, or the
properties every tangent must have); the time they take is measured by
tools/bench_hostile.py, not here.
"""

import numpy as np
import pytest

from bumpkit.io.meshio import _load_trimesh
from bumpkit.io.obj import read_obj_fast
from bumpkit.io.objparse import index_vertices
from bumpkit.mesh.tangents.compute import corner_tangents
from bumpkit.mesh.tangents.mikktspace import corner_frames

from mikktspace_ref import available, reference_corner_tangents
from test_meshio import corner_table


def _reference():
    reason = available()
    if reason is not None:
        pytest.fail(reason)  # the comparison is the point: never skip


def test_index_vertices_numbers_distinct_triples_by_first_appearance():
    # few positions, many UVs each: long per-position runs of distinct vertices
    rng = np.random.default_rng(3)
    c = 200_000
    fv = rng.integers(0, 7, c)
    ft = rng.integers(0, 5000, c)
    fn = np.where(rng.random(c) < 0.5, -1, rng.integers(0, 3, c))
    inverse, first = index_vertices(fv, ft, fn, 7)
    keys = np.stack([fv, ft, fn], 1)
    _, first_ref, inv_ref = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first_ref)  # numbered by first appearance
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    np.testing.assert_array_equal(first, first_ref[order])
    np.testing.assert_array_equal(inverse, rank[inv_ref.reshape(-1)])


def test_obj_whose_faces_share_three_positions_with_a_uv_each(tmp_path):
    k = 3000
    obj = tmp_path / "shared.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\n"
                   + "".join(f"vt {i / k:.6f} 0.5\n" for i in range(k))
                   + "".join(f"f 1/{i}/1 2/{i}/1 3/{i}/1\n" for i in range(1, k + 1)))
    fast = read_obj_fast(obj, chunks=3).primitives[0]
    assert fast.n_vertices == 3 * k and fast.n_triangles == k
    np.testing.assert_array_equal(corner_table(fast), corner_table(_load_trimesh(obj, "obj").primitives[0]))


def _edge_fan(k, rng):
    """k triangles on the edge 0-1, a random half of them wound the other way."""
    i = np.arange(k)
    a = 2 * np.pi * i / k
    p = np.concatenate([[[0, 0, 0], [1, 0, 0]], np.stack([0.5 + 0 * a, np.cos(a), np.sin(a)], 1)])
    uv = np.concatenate([[[0, 0], [1, 0]], np.stack([0.5 + 0 * a, 0.1 + i / k], 1)])
    n = np.tile([0.0, 0.0, 1.0], (k + 2, 1))
    flip = rng.random(k) < 0.5
    tri = np.where(flip[:, None], np.stack([i + 2, 0 * i + 1, 0 * i], 1), np.stack([0 * i, 0 * i + 1, i + 2], 1))
    return p.astype(np.float32), n.astype(np.float32), uv.astype(np.float32), tri.astype(np.int32)


def _soup(seed):
    """300 triangles on 6 grid vertices: every edge is shared by ~60 triangles both
    ways round, in the counting-sort buckets and in the reference's unsorted last run."""
    rng = np.random.default_rng(seed)
    p = rng.integers(0, 3, (6, 3)).astype(np.float32)
    n = rng.normal(size=(6, 3))
    n = (n / np.linalg.norm(n, axis=1, keepdims=True)).astype(np.float32)
    uv = rng.integers(0, 3, (6, 2)).astype(np.float32)
    return p, n, uv, rng.integers(0, 6, (300, 3)).astype(np.int32)


@pytest.mark.parametrize("case", ["fan", "soup0", "soup1", "soup2"])
def test_many_triangles_on_one_edge_pair_as_the_reference_does(case):
    _reference()
    mesh = _edge_fan(700, np.random.default_rng(1)) if case == "fan" else _soup(int(case[-1]))
    ref, _ = reference_corner_tangents(*mesh)
    fr = corner_frames(*mesh)
    np.testing.assert_allclose(fr.tangent, ref[..., :3], rtol=0, atol=2e-6)
    np.testing.assert_array_equal(np.where(fr.orient, 1.0, -1.0), ref[..., 3])


# ------------------------------------------------ finite input near float32's limits

def _huge_mesh(seed):
    """Random triangles with finite positions up to ~3.4e38 (every scale from 1e30
    on), unit normals, UVs in [0, 1] or, one mesh in four, huge too."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(3, 30)), int(rng.integers(1, 40))
    scale = 10.0 ** rng.uniform(30, 38.53, (n, 1))
    p = np.clip(rng.uniform(-1, 1, (n, 3)) * scale, -3.4e38, 3.4e38).astype(np.float32)
    normals = rng.normal(size=(n, 3))
    normals = (normals / np.linalg.norm(normals, axis=1, keepdims=True)).astype(np.float32)
    uv = rng.random((n, 2))
    if seed % 4 == 3:
        uv = uv * 3e38
    return p, normals, uv.astype(np.float32), rng.integers(0, n, (m, 3))


def _assert_valid_frames(t, normals, triangles):
    t = t.astype(np.float64)
    nrm = normals[triangles].astype(np.float64)
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    assert np.isfinite(t).all()
    np.testing.assert_allclose(np.linalg.norm(t[..., :3], axis=-1), 1.0, atol=1e-6)
    assert np.abs(np.sum(t[..., :3] * nrm, axis=-1)).max() <= 1e-6
    assert np.isin(t[..., 3], (-1.0, 1.0)).all()


@pytest.mark.parametrize("method", ["mikktspace", "lengyel"])
def test_huge_finite_positions_give_valid_tangents(method):
    # these gave [nan, nan, nan, -1] tangents: finish_frames' checks let NaN through
    for seed in range(300):
        p, n, uv, t = _huge_mesh(seed)
        ct = corner_tangents(p, n, uv, t, method=method)
        _assert_valid_frames(ct.tangents, n, t)


def test_mikktspace_on_a_mesh_scaled_by_a_power_of_two_is_unchanged():
    # scaling positions by 2^120 (near float32's limit) or UVs by 2^100 changes no
    # direction: the tangents must be the unscaled mesh's, bit for bit
    from bumpkit.mesh import meshgen

    p, n, uv, t = meshgen.height_field(20, 16, mirrored_uv=True)
    base = corner_tangents(p, n, uv, t).tangents
    big = corner_tangents(p * np.float32(2.0 ** 120), n, uv * np.float32(2.0 ** 100), t)
    np.testing.assert_array_equal(big.tangents, base)
    assert big.n_repaired == 0


def test_cli_writes_valid_tangents_for_a_mesh_near_float32_limits(tmp_path, capsys):
    from bumpkit.cli import main
    from bumpkit.io.meshio import load_mesh
    from bumpkit.mesh import meshgen
    from gltf_validator import assert_valid

    p, n, uv, t = meshgen.uv_sphere(8, 16)
    text = "".join(f"v {a:.9g} {b:.9g} {c:.9g}\n" for a, b, c in p.astype(np.float64) * 3.0e38)
    text += "".join(f"vt {a:.9g} {b:.9g}\n" for a, b in uv)
    text += "".join(f"f {a + 1}/{a + 1} {b + 1}/{b + 1} {c + 1}/{c + 1}\n" for a, b, c in t)
    (tmp_path / "huge.obj").write_text(text)
    assert main(["tangents", str(tmp_path / "huge.obj")]) == 0, capsys.readouterr().err
    assert_valid(tmp_path / "huge.glb")
    prim = load_mesh(tmp_path / "huge.glb").primitives[0]
    _assert_valid_frames(prim.tangents[prim.triangles], prim.normals, prim.triangles)
