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
