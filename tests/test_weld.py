"""bumpkit.mesh.weld: exact welding of per-corner attributes into indexed vertices."""

import numpy as np
import pytest

from bumpkit.mesh.weld import weld, weld_by_vertex


def test_weld_numbers_vertices_by_first_appearance():
    vid = np.array([3, 3, 5, 3, 5])
    t = np.array([[0, 1], [0, 1], [0, 1], [0, 2], [0, 1]], np.float32)
    index, rep = weld(vid, t)
    np.testing.assert_array_equal(index, [0, 0, 1, 2, 1])
    np.testing.assert_array_equal(rep, [0, 2, 3])
    np.testing.assert_array_equal(index[rep], np.arange(len(rep)))


def test_weld_splits_only_where_some_key_differs():
    rng = np.random.default_rng(1)
    m = 2000
    a = rng.integers(0, 40, m)
    b = rng.integers(0, 3, (m, 2)).astype(np.float32)
    c = rng.random(m) < 0.5
    index, rep = weld(a, b, c)
    # two rows share an output vertex exactly when every key matches
    key = np.stack([a, b[:, 0], b[:, 1], c], 1)
    _, expect = np.unique(key, axis=0, return_inverse=True)
    same = index[:, None] == index[None, :]
    np.testing.assert_array_equal(same, expect.reshape(-1)[:, None] == expect.reshape(-1)[None, :])
    np.testing.assert_array_equal(index[rep], np.arange(len(rep)))
    assert (np.diff(rep) > 0).all()


def test_weld_compares_floats_by_value():
    index, _ = weld(np.array([[0.0, 1.0], [-0.0, 1.0], [np.nan, 1.0], [np.nan, 1.0]]))
    np.testing.assert_array_equal(index, [0, 0, 1, 1])


def test_weld_rejects_mismatched_keys():
    with pytest.raises(ValueError, match="rows"):
        weld(np.zeros(3), np.zeros((4, 2)))


def test_weld_by_vertex_keeps_indices_when_nothing_differs():
    vid = np.array([0, 1, 2, 0, 2, 3])
    vals = np.ones((6, 4), np.float32)
    index, source, corner = weld_by_vertex(vid, vals, 5)
    np.testing.assert_array_equal(index, vid)
    np.testing.assert_array_equal(source, np.arange(5))
    np.testing.assert_array_equal(corner, [0, 1, 2, 5, -1])     # vertex 4 is unused


def test_weld_by_vertex_appends_split_copies():
    vid = np.array([0, 1, 0, 1, 0, 2])
    vals = np.array([[1], [1], [2], [1], [2], [5]], np.float32)
    index, source, corner = weld_by_vertex(vid, vals, 3)
    np.testing.assert_array_equal(index, [0, 1, 3, 1, 3, 2])
    np.testing.assert_array_equal(source, [0, 1, 2, 0])
    np.testing.assert_array_equal(vals[corner], [[1], [1], [5], [2]])


def test_weld_by_vertex_agrees_with_weld():
    rng = np.random.default_rng(2)
    vid = rng.integers(0, 50, 3000)
    vals = rng.integers(0, 3, (3000, 2)).astype(np.float32)
    index, source, _ = weld_by_vertex(vid, vals, 60)
    i2, _ = weld(vid, vals)
    # same partition of the rows
    pairs = set(zip(index.tolist(), i2.tolist()))
    assert len(pairs) == len(set(index.tolist())) == len(set(i2.tolist()))
    np.testing.assert_array_equal(source[index], vid)
